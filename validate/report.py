"""The validation's outputs: the printed table and the JSON report.

The JSON report (``reports/validation/gait{g}_v{speed:.2f}.json`` by default) holds the verdict,
every check (measured, planned, tolerance, status, per-step detail), the detected events per
step, the controller and the replay settings, and the gait file it came from.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from pathlib import Path

from gaitspec import TORQUE_LIMIT_JOINTS, torque_limit_suffix
from gaitspec.atomic import write_json_atomic

from .checks import Validation, pass_fraction
from .events import DROPOUT_LOAD_FRACTION, DROPOUT_MAX_TIME
from .gait_source import DEFAULT_PROFILE, profile_suffix
from .gaitfile import GaitPlan
from .replay import ReplayOptions, controller_for

REPORT_SCHEMA = "biped-validation/1"
DEFAULT_REPORT_DIR = Path("reports") / "validation"
COLUMNS = ("check", "measured", "planned", "tolerance", "result")


def report_path(plan: GaitPlan, *, profile: str = DEFAULT_PROFILE,
                report_dir: Path = DEFAULT_REPORT_DIR,
                torque_limits: dict[str, float] | None = None) -> Path:
    return Path(report_dir) / (f"gait{plan.gait}_v{plan.speed:.2f}{profile_suffix(profile)}"
                               f"{torque_limit_suffix(torque_limits)}.json")


def table(validation: Validation) -> str:
    """The checks as a fixed-width text table, one row per check."""
    rows = [(c.name, c.measured, c.planned, c.tolerance, c.status.value.upper())
            for c in validation.checks]
    widths = [max(len(str(r[i])) for r in rows + [COLUMNS]) for i in range(len(COLUMNS))]
    line = lambda r: "  ".join(str(v).ljust(w) for v, w in zip(r, widths, strict=True)).rstrip()  # noqa: E731
    out = [line(COLUMNS), line(["-" * w for w in widths])]
    out += [line(r) for r in rows]
    return "\n".join(out)


#: The printed summary lists this many contact dropouts at most (the JSON report has them all).
DROPOUTS_LISTED = 6


def dropout_summary(validation: Validation) -> str:
    """One line on the replay's contact dropouts (``events.ContactDropout``)."""
    drops = validation.dropouts
    head = (f"contact dropouts (a sole carrying >= {DROPOUT_LOAD_FRACTION:.0%} of the weight lost "
            f"its ground force for <= {DROPOUT_MAX_TIME * 1e3:.0f} ms: the soft contact's events, "
            f"not the plan's): {len(drops)}")
    if not drops:
        return head
    listed = ", ".join(f"foot {d.foot} at {d.start:.3f} s (step {d.step}, {d.duration * 1e3:.0f} ms, "
                       f"{d.load_before:.0f} N before)" for d in drops[:DROPOUTS_LISTED])
    more = f", and {len(drops) - DROPOUTS_LISTED} more" if len(drops) > DROPOUTS_LISTED else ""
    return f"{head}: {listed}{more}"


#: A sensitivity row lists measured values for this many failed checks at most (names beyond).
SENSITIVITY_DETAIL_MAX = 3


def _failed_text(validation: Validation) -> str:
    failed = validation.failed()
    if len(failed) > SENSITIVITY_DETAIL_MAX:
        return ", ".join(c.name for c in failed)
    return "; ".join(f"{c.name}: {c.measured}" for c in failed) or "-"


def sensitivity_table(rows) -> str:
    """``pipeline.contact_sensitivity`` rows as text: a verdict per contact variant, then the
    checks whose result depends on the variant."""
    head = ("variant", "verdict", "checks", "dropouts", "failed checks (measured)")
    body = [(r.variant, r.validation.status.value.upper(),
             f"{r.validation.passed_count}/{len(r.validation.checks)}",
             str(len(r.validation.dropouts)), _failed_text(r.validation)) for r in rows]
    widths = [max(len(x[i]) for x in body + [head]) for i in range(4)]
    line = lambda r: "  ".join([v.ljust(w) for v, w in zip(r[:4], widths, strict=True)] + [r[4]])  # noqa: E731
    out = ["contact sensitivity: the same plan and controller under each contact variant",
           line(head), line(["-" * w for w in widths] + ["-" * len(head[4])])]
    out += [line(b) for b in body]
    failed_sets = [{c.name for c in r.validation.failed()} for r in rows]
    varying = sorted(set.union(*failed_sets) - set.intersection(*failed_sets)) if rows else []
    always = sorted(set.intersection(*failed_sets)) if rows else []
    out.append("depends on the contact variant: " + (", ".join(varying) or "none"))
    out.append("fails under every variant: " + (", ".join(always) or "none"))
    out += [f"  {r.variant}: {r.reason}" for r in rows]
    return "\n".join(out)


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if hasattr(obj, "value") and hasattr(obj, "name"):  # enums
        return obj.value
    if hasattr(obj, "tolist"):
        return _clean(obj.tolist())
    return obj


def report_document(plan: GaitPlan, validation: Validation, options: ReplayOptions, *,
                    source: str, wall_time: float | None = None, sensitivity=(),
                    other_clock=None, ensemble=(), families=(), radii=()) -> dict:
    """The JSON report; ``sensitivity``: ``pipeline.contact_sensitivity`` rows, if it ran;
    ``other_clock``: (clock name, Validation) of the same replay on the other clock;
    ``ensemble``: (ModelError, Validation) per robot of the robustness ensemble;
    ``families``: ``pipeline.ensemble_by_family`` rows, if it ran; ``radii``:
    ``radii.Radius`` per family, if they were found."""
    return _clean({
        "schema": REPORT_SCHEMA,
        "verdict": validation.status.value,
        "gait": plan.gait,
        "speed": plan.speed,
        "gait_file": str(plan.path),
        "source": source,
        "steps": options.steps,
        "servo": {"delay": options.delay},
        "controller": {"kind": options.controller, "clock": options.clock,
                       "feedforward_scale": options.feedforward_scale,
                       "settings": controller_for(plan, options).settings,
                       "friction_override": options.friction},
        "model": str(options.model_path),
        # The plan's, which the replay checked are the robot's (mujoco_model.check_torque_limits).
        "torque_limits": {joint: float(plan.robot["limits"][f"{joint}_torque"])
                          for joint in TORQUE_LIMIT_JOINTS},
        "contact_variant": options.contact,
        "wall_time": wall_time,
        "failed": [c.name for c in validation.failed()],
        "checks": [asdict(c) for c in validation.checks],
        "events": [asdict(e) for e in validation.events],
        "contact_dropouts": [asdict(d) for d in validation.dropouts],
        "contact_sensitivity": [
            {"variant": r.variant, "verdict": r.validation.status.value,
             "passed": r.validation.passed_count,
             "checks": len(r.validation.checks), "failed": [c.name for c in r.validation.failed()],
             "contact_dropouts": len(r.validation.dropouts)}
            for r in sensitivity],
        "other_clock": None if other_clock is None else {
            "clock": other_clock[0], "verdict": other_clock[1].status.value,
            "passed": other_clock[1].passed_count, "checks": len(other_clock[1].checks),
            "failed": [c.name for c in other_clock[1].failed()]},
        "ensemble": {
            "size": len(ensemble),
            "pass_fraction": pass_fraction(v for _, v in ensemble),
            "robots": [{"error": asdict(e), "verdict": v.status.value, "passed": v.passed_count,
                        "failed": [c.name for c in v.failed()]} for e, v in ensemble],
            "by_family": [{"family": r.family, "stay_up_fraction": r.stay_up_fraction,
                           "pass_fraction": r.pass_fraction} for r in families]},
        "radii": [{"family": r.family, "size": r.size, "unit": r.unit, "at_least": r.at_least,
                   "evaluated": r.evaluated} for r in radii],
    })


def family_table(rows) -> str:
    """The ensemble by error family, one line per family (``pipeline.ensemble_by_family``)."""
    width = max(len(r.family) for r in rows)
    lines = [f"ensemble by model-error family (the same {rows[0].robots} robots, one family's "
             "errors at a time):"]
    for r in rows:
        lines.append(f"  {r.family:<{width}}  {r.stay_up}/{r.robots} stay up, "
                     f"{r.passed}/{r.robots} pass every check")
    return "\n".join(lines)


def write_report(path: Path, document: dict) -> Path:
    return write_json_atomic(path, document)
