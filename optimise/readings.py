"""Gait 1's frontier against the readings of the paper: each reading the text admits another of,
flipped one at a time, solved at the speeds past our frontier.

The paper finds gait 1 feasible to 1.0 m/s; this project's solves stop at 0.85 m/s (the golden
table and the envelope, ``optimise.envelope``), and past 0.88 m/s its best points miss a limit
by thousandths of a percent. Where the difference lies in the problem as we read it, one of
these readings would restore the paper's frontier. Each ``Reading`` changes the robot or the
problem options, and nothing else:

- ``friction``: the paper calls its mu_f = 0.7 "arbitrary"; read as 1.0;
- ``power``: Table IV's caption names torques and velocities only, though it lists powers; read
  as no power limit;
- ``single support``: the paper sets no shortest single support (ours: 0.1 s,
  ``ProblemOptions.min_ss_duration``); read as none;
- ``reach``: the paper keeps no margin from a straight leg (ours: 0.2 mm,
  ``min_reach_margin``); read as none.

Readings the code has no switch for are not flipped here (``docs/paper.md`` lists what each
equation is read as): the ZMP's reference point and the impulses' friction cone at the landing.
The knee's 10 N*m is mapped by the design study (``make study``).

Per reading, a continuation (``optimise.chains``): the envelope's gait 1 point at
``START_SPEED`` solved on the flipped problem (then the cold starts), then each of ``SPEEDS``
from the last feasible point (secant, warm, then the cold starts: ``multistart.solve_speed``).
The paper's problem as we read it is solved the same way first, so that the flips are compared
with like. The document (``python -m optimise.readings``, ``make readings``;
``reports/readings.json``)::

    {"schema": "biped-readings/1", "gait": 1, "start_speed": 0.85, "speeds": [0.9, 0.95, 1.0],
     "readings": [{"name": .., "paper": what the paper says, "ours": our reading,
                   "flipped": the other reading,
                   "rows": {"0.90": {"status", "feasible", "cost", "t_ds", "binding",
                                     "worst_margin", "worst_family", "start"}, ...}}, ...]}

with ``"name": "as read"`` first (no flip). ``worst_margin``: the smallest scaled margin on the
re-check grid (negative: how far the best point misses).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitspec.atomic import write_json_atomic

from .chains import SolveRequest, run_chains
from .feasibility import rounded_margin, speed_entry, speed_key
from .parameters import DEFAULT_ROBOT, RobotParameters
from .problem import PAPER, ProblemOptions

SCHEMA = "biped-readings/1"
GAIT = 1
START_SPEED = 0.85   # m/s: gait 1's fastest feasible grid speed, where each continuation starts
SPEEDS = (0.90, 0.95, 1.0)
#: W: a power limit no joint reaches (Table IV's largest is 300 W), for "no power limit".
UNBOUNDED_POWER = 1e6
OUT = Path("reports") / "readings.json"
ENVELOPE = Path("reports") / "envelope.json"
EXIT_INTERRUPTED = 130


@dataclass(frozen=True)
class Reading:
    """One reading of the paper and the change of robot or options that flips it."""

    name: str
    paper: str
    ours: str
    flipped: str
    #: robot parameters by ``optimise.study``'s names (fields of the robot or its limits)
    robot: dict = dataclasses.field(default_factory=dict)
    options: dict = dataclasses.field(default_factory=dict)   # ProblemOptions fields

    def apply(self, robot: RobotParameters, options: ProblemOptions):
        """(robot, options) with this reading flipped."""
        from .study import with_values

        return with_values(robot, self.robot), dataclasses.replace(options, **self.options)


AS_READ = Reading("as read", "-", "the project's reading", "nothing flipped")
READINGS = (
    Reading("friction", "mu_f = 0.7, an arbitrary value", "0.7", "1.0", robot={"friction": 1.0}),
    Reading("power", "Table IV's caption names torques and velocities; its rows include powers",
            "the power limits hold", "no power limit",
            robot={f"{j}_power": UNBOUNDED_POWER for j in ("hip", "knee", "ankle")}),
    Reading("single support", "no shortest single support is stated", "at least 0.1 s", "none",
            options={"min_ss_duration": 0.0}),
    Reading("reach", "no margin from a straight leg is stated", "0.2 mm short of straight",
            "none", options={"min_reach_margin": 0.0}),
)


def reading_chain(reading: Reading, start: np.ndarray, *, robot: RobotParameters = DEFAULT_ROBOT,
                  options: ProblemOptions = PAPER, start_grid: tuple[int, int] | None = None,
                  progress: bool = False):
    """One reading's continuation as a chain: returns {speed: SpeedSolution}, ``START_SPEED``
    included."""
    robot, options = reading.apply(robot, options)
    request = dict(robot=robot, gait=GAIT, options=options)
    sol = yield SolveRequest(**request, speed=START_SPEED, warm=(START_SPEED, np.asarray(start, float)),
                             warm_grid=start_grid)
    out = {START_SPEED: sol}
    last, before = (sol if sol.result.feasible else None), None
    for speed in SPEEDS:
        warm = (last.speed, last.result.params) if last else None
        previous = (before.speed, before.result.params) if before and last else None
        grid = (last.result.options.n_ds_samples, last.result.options.n_ss_samples) if last else None
        sol = yield SolveRequest(**request, speed=speed, warm=warm, previous=previous, warm_grid=grid)
        out[speed] = sol
        if progress:
            print(f"readings: {reading.name} at {speed:.2f} m/s: {sol.result.status.value} "
                  f"C={sol.result.cost:.1f} ({sol.start})", file=sys.stderr, flush=True)
        if sol.result.feasible:
            before, last = last, sol
    return out


def _row(sol) -> dict:
    r = sol.result
    worst = min(r.margins, key=r.margins.get)
    entry = speed_entry(sol)
    return {**{k: entry[k] for k in ("status", "feasible", "cost", "t_ds", "binding")},
            "worst_margin": rounded_margin(r.margins[worst]), "worst_family": worst,
            "start": sol.start}


def solve_readings(envelope: dict, *, client=None, readings=(AS_READ, *READINGS),
                   progress: bool = False) -> dict:
    """Every reading's continuation from ``envelope``'s gait 1 point at ``START_SPEED``: the
    document of the module docstring."""
    row = envelope["gaits"][str(GAIT)]["speeds"][speed_key(START_SPEED)]
    start, grid = np.asarray(row["params"], float), tuple(row["grid"])
    chains = {r.name: reading_chain(r, start, start_grid=grid, progress=progress) for r in readings}
    done = run_chains(chains, client=client)
    return {"schema": SCHEMA, "gait": GAIT, "start_speed": START_SPEED, "speeds": list(SPEEDS),
            "readings": [{"name": r.name, "paper": r.paper, "ours": r.ours, "flipped": r.flipped,
                          "rows": {speed_key(v): _row(s) for v, s in sorted(done[r.name].items())}}
                         for r in readings]}


def frontier(reading_doc: dict) -> float | None:
    """m/s: the fastest of a reading's speeds up to which every row is feasible, or None."""
    fastest = None
    for key, row in sorted(reading_doc["rows"].items(), key=lambda kv: float(kv[0])):
        if not row["feasible"]:
            break
        fastest = float(key)
    return fastest


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m optimise.readings",
                                     description="Gait 1's frontier with each reading of the "
                                     "paper flipped, one at a time.")
    parser.add_argument("--out", type=Path, default=OUT, help=f"document to write (default {OUT})")
    parser.add_argument("--envelope", type=Path, default=ENVELOPE,
                        help=f"the envelope whose gait 1 point starts each reading (default {ENVELOPE})")
    args = parser.parse_args(argv)
    if not args.envelope.is_file():
        print(f"readings: error: {args.envelope} not found: run `make envelope` first", file=sys.stderr)
        return 2
    try:
        doc = solve_readings(json.loads(args.envelope.read_text()), progress=True)
    except KeyboardInterrupt:
        print(f"\nreadings: interrupted; {args.out} not written", file=sys.stderr)
        return EXIT_INTERRUPTED
    write_json_atomic(args.out, doc)
    for r in doc["readings"]:
        print(f"{r['name']}: feasible to {frontier(r) or '-'} m/s; "
              + ", ".join(f"{k} {row['status']}" for k, row in r["rows"].items()))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
