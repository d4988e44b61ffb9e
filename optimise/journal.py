"""The journal of a sweep, table or study: every finished solve, appended as it finishes.

A run that writes ``OUT.json`` keeps ``OUT.journal.jsonl`` beside it while it runs (JSON Lines,
one object per line, appended and flushed to disk line by line):

- line 1, the header: ``{"schema": "biped-journal/1", "command": "sweep", "run": {...}}``, where
  ``run`` holds everything the result depends on (gaits, speeds, robot, options, ...);
- then one line per finished solve: ``{"chain": "gait 1 up", "step": k, "solution": {...}}``,
  ``step`` counting the solves of that chain from 0, ``solution`` a whole ``SpeedSolution``
  (floats written with Python's shortest round-trip repr, so they read back bit for bit).

``--resume`` reads it back: each chain replays its journaled solves in order instead of solving
them again (the chains are deterministic, so they ask for the same solves) and goes on from the
first one missing. A last line cut short by the interruption is dropped. The journal is removed
once the final file is in place.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

# The solver's modules are imported where solutions are read: a journal is opened before the
# command connects to its cluster, and that should not wait for scipy.

SCHEMA = "biped-journal/1"


class JournalError(ValueError):
    """A journal that cannot be used: one line, for the command line."""


def journal_path(out: str | Path) -> Path:
    """The journal kept beside the final file ``out``: ``OUT.journal.jsonl``."""
    out = Path(out)
    return out.with_name(f"{out.stem}.journal.jsonl")


def refusal(path: Path) -> str:
    """Why a run without --resume does not start over the journal ``path``."""
    return f"{path} holds an interrupted run: add --resume to continue it, or delete it to start again"


def solution_to_json(sol) -> dict:
    """A ``SpeedSolution`` as plain JSON data."""
    r = sol.result
    return {"gait": sol.gait, "speed": sol.speed, "start": sol.start, "wall_time": sol.wall_time,
            "starts_tried": sol.starts_tried,
            "result": {"status": r.status.value, "params": [float(x) for x in r.params],
                       "cost": float(r.cost), "iterations": int(r.iterations),
                       "evaluations": int(r.evaluations), "wall_time": float(r.wall_time),
                       "message": r.message,
                       "margins": {k: float(v) for k, v in r.margins.items()},
                       "solve_margins": {k: float(v) for k, v in r.solve_margins.items()},
                       "written_margins": {k: float(v) for k, v in r.written_margins.items()},
                       "backoff": {k: float(v) for k, v in r.backoff.items()},
                       "binding": list(r.binding), "options": dataclasses.asdict(r.options)}}


def solution_from_json(data: dict):
    """The ``SpeedSolution`` that ``solution_to_json`` wrote."""
    import numpy as np

    from .problem import ProblemOptions
    from .solver import SolveResult, SolveStatus
    from .sweep import SpeedSolution

    r = data["result"]
    result = SolveResult(status=SolveStatus(r["status"]), params=np.asarray(r["params"], float),
                         cost=r["cost"], iterations=r["iterations"], evaluations=r["evaluations"],
                         wall_time=r["wall_time"], message=r["message"], margins=r["margins"],
                         solve_margins=r["solve_margins"], binding=tuple(r["binding"]),
                         options=ProblemOptions(**r["options"]),
                         written_margins=r["written_margins"], backoff=r["backoff"])
    return SpeedSolution(gait=data["gait"], speed=data["speed"], result=result,
                         start=data["start"], wall_time=data["wall_time"],
                         starts_tried=data["starts_tried"])


def _canonical(run: dict) -> dict:
    """``run`` as it reads back from JSON (tuples become lists, and so on)."""
    return json.loads(json.dumps(run))


class Journal:
    """An open journal: ``records`` holds what an earlier, interrupted run finished (chain ->
    solutions in order); ``append`` adds a finished solve."""

    def __init__(self, path: str | Path, command: str, run: dict, *, resume: bool):
        self.path = Path(path)
        self.records: dict[str, list] = {}   # chain -> SpeedSolutions, in order
        self.finished: dict[str, list[float]] = {}   # chain -> speeds solved, journaled or now
        header = {"schema": SCHEMA, "command": command, "run": _canonical(run)}
        if self.path.exists() and not resume:
            raise JournalError(refusal(self.path))
        if resume and self.path.exists():
            self._read(header)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "w", encoding="utf-8") as f:
                f.write(json.dumps(header) + "\n")
                f.flush()
                os.fsync(f.fileno())
        # Open for the journal's life: each finished solve is appended and synced as it comes.
        self._file = open(self.path, "a", encoding="utf-8")  # noqa: SIM115

    def summary(self) -> str:
        """What the journal holds, in words: "12 solves (gait 1 up: 3, to 0.56 m/s; ...)"."""
        count = sum(len(v) for v in self.finished.values())
        chains = "; ".join(f"{name}: {len(v)}, last {v[-1]:.2f} m/s"
                           for name, v in self.finished.items() if v)
        return f"{count} solve{'s' if count != 1 else ''}" + (f" ({chains})" if chains else "")

    def _read(self, header: dict) -> None:
        text = self.path.read_text(encoding="utf-8")
        lines = text.split("\n")
        complete = lines[:-1]           # a last line without its newline was cut short
        if not complete:
            raise JournalError(f"{self.path} has no header: delete it to start again")
        try:
            first = json.loads(complete[0])
        except json.JSONDecodeError:
            raise JournalError(f"{self.path} is not a journal: delete it to start again") from None
        if first.get("schema") != SCHEMA:
            raise JournalError(f"{self.path} is not a {SCHEMA} journal")
        if first.get("command") != header["command"] or first.get("run") != header["run"]:
            raise JournalError(f"{self.path} was written by a different run (another command, "
                               "grid, robot or options): run that command with --resume, or "
                               "delete the journal")
        kept = len(complete[0]) + 1
        for line in complete[1:]:
            try:
                entry = json.loads(line)
                sol = solution_from_json(entry["solution"])
            except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                break                   # a damaged line: keep what came before it
            chain = self.records.setdefault(entry["chain"], [])
            if entry["step"] != len(chain):
                break
            chain.append(sol)
            self.finished.setdefault(entry["chain"], []).append(sol.speed)
            kept += len(line) + 1
        if kept < len(text):            # the header and records are ASCII: characters are bytes
            with open(self.path, "rb+") as f:
                f.truncate(kept)

    def append(self, chain: str, step: int, sol) -> None:
        """Record a finished solve (flushed to disk before returning)."""
        self._file.write(json.dumps({"chain": chain, "step": step,
                                     "solution": solution_to_json(sol)}) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self.finished.setdefault(chain, []).append(sol.speed)

    def close(self) -> None:
        self._file.close()

    def remove(self) -> None:
        """Close and delete: the final file is in place."""
        self.close()
        self.path.unlink(missing_ok=True)
