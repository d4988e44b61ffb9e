"""The validated-range map: every grid speed of each gait designed (``speed``) and judged, by
continuation outward from an anchor, with the designs kept as gait files.

Per gait, the anchor speed (the middle grid speed unless given) is designed first, then two
chains (``optimise.chains``) walk out from its design, one up and one down the grid; each speed
is designed from the last feasible design of its chain (its decision vector rescaled to the
speed, and its solve grid), then from the shipped seeds. The anchors, and then the chains, are
independent, so they run side by side on the Dask
cluster that sweeps use (``optimise.cluster``: one worker per core); each chain is sequential
and every design is a deterministic function of its request, so the map does not depend on
where or in which order the chains run.

Outputs, rewritten (atomically) as speeds finish, so an interrupted run keeps what it did:

- the range document (``reports/validated_range.json``, ``SCHEMA``): per gait the feasible and
  the validated ranges (the longest run of contiguous validated grid speeds) and per speed the
  row of ``speed.verdict_row`` with the design's cost against the paper profile's optimum, its
  margins, raises and radii, its solution and its gait file;
- the gait file of every feasible designed speed, validated or not, gzip-compressed
  (``reports/gaits/gait{G}_v{V:.3f}_walkable.json.gz``): what ``validate --gait G --speed V``
  replays at a speed of the table, and what the regression test replays. An earlier run's file
  at a speed now without a design is removed. Neither holds a wall time, so a second run
  writes the same bytes.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

from gaitspec import RANGE_SCHEMA, gait_file_name
from gaitspec.atomic import write_json_atomic
from optimise.parameters import RobotParameters
from optimise.problem import ProblemOptions

from .judge import ENSEMBLE, LONG_DELAY, STEPS
from .speed import ROUNDS, SpeedDesign, SpeedRequest

SCHEMA = RANGE_SCHEMA
DEFAULT_OUT = Path("reports") / "validated_range.json"
DEFAULT_GAIT_DIR = Path("reports") / "gaits"
#: Significant digits the gait files are written with: far below the solver's tolerance and
#: the judge's resolution, and half the size of a full double's repr.
SIGNIFICANT_DIGITS = 10

_log = logging.getLogger("design")


def compact(value):
    """``value`` (a JSON-able document) with every float rounded to ``SIGNIFICANT_DIGITS``."""
    if isinstance(value, float):
        return float(f"{value:.{SIGNIFICANT_DIGITS}g}") if math.isfinite(value) else value
    if isinstance(value, dict):
        return {k: compact(v) for k, v in value.items()}
    if isinstance(value, list):
        return [compact(v) for v in value]
    return value


def contiguous_range(rows: dict[str, dict], key: str = "validated") -> list[float] | None:
    """[low, high] of the longest run of consecutive grid speeds whose row has ``key`` true
    (the lower run on a tie), or None."""
    best, run = [], []
    for v in sorted(float(k) for k in rows):
        if rows[f"{v:.2f}"].get(key):
            run.append(v)
            if len(run) > len(best):
                best = list(run)
        else:
            run = []
    return [best[0], best[-1]] if best else None


def chain_order(speeds, anchor: float | None) -> tuple[float, list[float], list[float]]:
    """(anchor, faster speeds upward, slower speeds downward). ``anchor`` defaults to the middle
    grid speed (the upper middle of an even count) and must be a grid speed."""
    grid = sorted(float(v) for v in speeds)
    anchor = grid[len(grid) // 2] if anchor is None else anchor
    matches = [i for i, v in enumerate(grid) if abs(v - anchor) < 1e-9]
    if not matches:
        raise ValueError(f"the anchor {anchor:g} m/s is not one of the grid speeds")
    i = matches[0]
    return grid[i], grid[i + 1:], list(reversed(grid[:i]))


@dataclass(frozen=True, kw_only=True)
class RangeSettings:
    """What a range is designed with: the robot, its profile, rounds, radii, torque limits."""

    robot: RobotParameters
    profile: ProblemOptions
    profile_name: str
    rounds: int = ROUNDS
    radii: bool = True
    torque_limits: tuple[tuple[str, float], ...] = ()

    def request(self, gait: int, speed: float, warm) -> SpeedRequest:
        return SpeedRequest(robot=self.robot, gait=gait, speed=speed, profile=self.profile,
                            profile_name=self.profile_name, warm=warm, rounds=self.rounds,
                            radii=self.radii, torque_limits=self.torque_limits)


def _warm(design: SpeedDesign | None):
    """What the next speed of a chain starts from: a feasible design's solution, else None."""
    if design is None or not design.feasible:
        return None
    return (design.speed, design.params, design.grid, design.knots)


def _chain(settings: RangeSettings, gait: int, speeds: list[float], done, after=None):
    """Design ``speeds`` of ``gait`` in order, each from the last feasible design before it
    (the first from ``after``, a design or None): a chain (``optimise.chains``) yielding
    ``SpeedRequest``s; ``done(design)`` is told of each."""
    warm, design = _warm(after), after
    for v in speeds:
        design: SpeedDesign = yield settings.request(gait, v, warm)
        done(design)
        warm = _warm(design) or warm
    return design


class RangeDocument:
    """The range document and gait files, written as designs come in."""

    def __init__(self, *, out: Path, gait_dir: Path, settings: RangeSettings, gaits, speeds,
                 anchor: float, paper_costs: dict, progress):
        self.out, self.gait_dir, self.settings = Path(out), Path(gait_dir), settings
        self.paper_costs, self.progress = paper_costs, progress
        self.doc = {
            "schema": SCHEMA, "profile": settings.profile_name, "steps": STEPS,
            "ensemble_size": ENSEMBLE, "rounds": settings.rounds, "anchor": anchor,
            "servo": {"delay": 0.001, "long_delay": LONG_DELAY}, "controller": "lqr",
            "torque_limits": dict(settings.torque_limits),
            "gaits": {str(g): {"speeds": {}} for g in gaits},
        }
        self.total, self.finished = len(list(gaits)) * len(list(speeds)), 0

    def add(self, design: SpeedDesign) -> None:
        key = f"{design.speed:.2f}"
        rows = self.doc["gaits"][str(design.gait)]["speeds"]
        row = dict(design.row)   # no wall time: the document is a function of the requests
        paper = self.paper_costs.get((design.gait, key))
        if paper is not None and row.get("cost") is not None and not self.settings.torque_limits:
            row["paper_cost"], row["cost_ratio"] = paper, row["cost"] / paper
        name = gait_file_name(design.gait, design.speed, self.settings.profile_name,
                              dict(self.settings.torque_limits)) + ".gz"
        if design.document is not None:
            write_json_atomic(self.gait_dir / name, design.document, indent=None)
            row["gait_file"] = str(self.gait_dir / name)
        else:   # a design of an earlier run at a speed now without one would replay as current
            (self.gait_dir / name).unlink(missing_ok=True)
        rows[key] = row
        entry = self.doc["gaits"][str(design.gait)]
        entry["feasible_range"] = contiguous_range(rows, "feasible")
        entry["validated_range"] = contiguous_range(rows, "validated")
        self.doc["gaits"][str(design.gait)]["speeds"] = dict(sorted(rows.items()))
        write_json_atomic(self.out, self.doc, sort_keys=True)
        self.finished += 1
        if self.progress:
            _log.info(_progress_line(design, self.finished, self.total))


def _progress_line(design: SpeedDesign, done: int, total: int) -> str:
    row = design.row
    head = f"[{done}/{total}] gait {design.gait} at {design.speed:.2f} m/s: {design.status.value}"
    if not design.feasible:
        return f"{head} ({row['stopped']})"
    ens = row["ensemble"]
    return (f"{head}, nominal {row['checks_passed']}/{row['checks_total']}, ensemble "
            f"{ens['stay_up']}/{ens['robots']} up and {ens['passed']}/{ens['robots']} pass, "
            f"margins {row['margins'] or '-'} ({design.wall_time:.0f} s)")


def paper_costs(path: Path | None) -> dict[tuple[int, str], float]:
    """{(gait, "V.VV"): cost} of the paper profile's feasible rows in a feasibility table."""
    if path is None or not Path(path).is_file():
        return {}
    doc = json.loads(Path(path).read_text())
    return {(int(g), f"{float(v):.2f}"): float(row["cost"])
            for g, gait in doc.get("gaits", {}).items() for v, row in gait.get("speeds", {}).items()
            if row.get("feasible") and row.get("cost") is not None}


#: The order the chains are served in when both want a worker (``optimise.chains``), longest
#: first so that none ends the run alone on one worker: gait 2 downwards (its slow speeds take
#: the most raises and the longest replays), the upward chains (knot refinements at their
#: infeasible top speeds), gait 1 downwards. Where they run does not change what they find.
SERVE_ORDER = (("down", 2), ("up", 1), ("up", 2), ("down", 1))


def run_range(settings: RangeSettings, gaits, speeds, *, out: Path = DEFAULT_OUT,
              gait_dir: Path = DEFAULT_GAIT_DIR, anchor: float | None = None,
              paper_table: Path | None = None, client=None, progress: bool = True) -> dict:
    """Design and judge every speed of every gait (the module docstring); the document."""
    from optimise.chains import run_chains

    speeds = sorted(float(v) for v in speeds)
    start, up, down = chain_order(speeds, anchor)
    document = RangeDocument(out=out, gait_dir=gait_dir, settings=settings, gaits=gaits,
                             speeds=speeds, anchor=start, paper_costs=paper_costs(paper_table),
                             progress=progress)
    # The anchors first (one per gait, side by side), then each gait's two chains from its
    # anchor's design: the anchor is designed once, not once per direction.
    anchors = run_chains({f"gait {g} anchor": _chain(settings, g, [start], document.add)
                          for g in gaits}, client=client)
    chains = {}
    for direction, g in (served for served in SERVE_ORDER if served[1] in gaits):
        chains[f"gait {g} {direction}"] = _chain(settings, g, up if direction == "up" else down,
                                                 document.add, after=anchors[f"gait {g} anchor"])
    run_chains(chains, client=client)
    return document.doc


__all__ = ["DEFAULT_GAIT_DIR", "DEFAULT_OUT", "RangeDocument", "RangeSettings", "SCHEMA",
           "SERVE_ORDER", "SIGNIFICANT_DIGITS", "chain_order", "compact", "contiguous_range", "paper_costs",
           "run_range"]
