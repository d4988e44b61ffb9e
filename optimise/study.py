"""Design study: which robot parameters buy which speeds (``optimise study``).

One or two robot parameters, each over a list of values: for every combination of values
(a cell) and every gait, the continuation sweep of ``optimise.sweep`` over the speed grid, on the
robot with those values. Every cell's gait and direction is an independent chain
(``optimise.chains``), so the whole study runs as one batch on the cluster, journaled and
resumable like a sweep.

A parameter is any field of ``RobotParameters`` (``friction``, ``trunk_mass``, ...) or of its
``ActuatorLimits`` (``knee_torque``, ``hip_power``, ...; also written ``limits.knee_torque``).

The study table (``study_document``, schema ``biped-study/1``)::

    {"schema": "biped-study/1", "grid": {"start": .., "stop": .., "step": ..},
     "parameters": [{"name": "knee_torque", "values": [5.0, 10.0, ...]}, ...],
     "cells": [{"values": {"knee_torque": 5.0},
                "gaits": {"1": {"feasible_range": [lo, hi] | null, "feasible_speeds": n,
                                "speeds": {"0.10": {feasible-table row}, ...}}, ...}}, ...]}

A caller may add a validated range per cell and gait (``study_document(...,
validated_range=f)``, ``f(robot, gait, solutions) -> (lo, hi) | None``): the optimiser does not
validate; a validator passes its own function and the table gains ``"validated_range"``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .parameters import ActuatorLimits, RobotParameters

# The solver's modules (scipy) are imported where the study runs: parsing and checking the
# parameters comes before the command connects to its cluster.

SCHEMA = "biped-study/1"
MAX_PARAMETERS = 2      # a heat map has two axes
MAX_VALUES = 50         # per parameter: more is a typo in the range

#: ``f(robot, gait, solutions) -> (lowest, highest) validated speed | None``: the hook through
#: which a caller adds a validated speed range to each cell (see the module docstring).
ValidatedRange = Callable[[RobotParameters, int, list], "tuple[float, float] | None"]


def parameter_names() -> dict[str, str]:
    """{name: "robot" or "limits"}: the fields a study can vary."""
    names = {f.name: "robot" for f in dataclasses.fields(RobotParameters) if f.name != "limits"}
    names.update({f.name: "limits" for f in dataclasses.fields(ActuatorLimits)})
    return names


def parameter_value(robot: RobotParameters, name: str) -> float:
    """The value of the field ``name`` (``parameter_names``) on ``robot``."""
    return float(getattr(robot.limits if parameter_names()[name] == "limits" else robot, name))


@dataclass(frozen=True, kw_only=True)
class StudyParameter:
    """One varied robot parameter and its values (in the order given)."""

    name: str
    values: tuple[float, ...]


def parse_parameter(text: str) -> StudyParameter:
    """``NAME=START:STOP:STEP`` (inclusive of STOP, to rounding) or ``NAME=V1,V2,...``;
    raises ValueError with a one-line message."""
    name, sep, spec = text.partition("=")
    name = name.strip().removeprefix("limits.")
    if not sep or not spec:
        raise ValueError(f"parameter must be NAME=START:STOP:STEP or NAME=V1,V2,..., got {text!r}")
    if name not in parameter_names():
        raise ValueError(f"unknown robot parameter {name!r} (one of: "
                         f"{', '.join(sorted(parameter_names()))})")
    try:
        if ":" in spec:
            start, stop, step = (float(x) for x in spec.split(":"))
            if not (math.isfinite(start) and math.isfinite(stop) and math.isfinite(step)) \
                    or step <= 0 or stop < start:
                raise ValueError
            count = int(math.floor((stop - start) / step + 1e-9)) + 1
            values = tuple(round(start + k * step, 9) for k in range(count))
        else:
            values = tuple(float(x) for x in spec.split(","))
    except ValueError:
        raise ValueError(f"parameter {name}: values must be START:STOP:STEP (STEP > 0, "
                         f"STOP >= START) or a comma list of numbers, got {spec!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"parameter {name}: values must be finite, got {spec!r}")
    if len(values) > MAX_VALUES:
        raise ValueError(f"parameter {name}: {len(values)} values, at most {MAX_VALUES}")
    if len(set(values)) != len(values):
        raise ValueError(f"parameter {name}: a value is repeated in {spec!r}")
    return StudyParameter(name=name, values=values)


def with_values(robot: RobotParameters, values: dict[str, float]) -> RobotParameters:
    """``robot`` with the given fields replaced; ValueError (one line) for a bad value."""
    kinds = parameter_names()
    limits = {k: v for k, v in values.items() if kinds[k] == "limits"}
    fields = {k: v for k, v in values.items() if kinds[k] == "robot"}
    if limits:
        if any(v <= 0 for v in limits.values()):
            bad = next(k for k, v in limits.items() if v <= 0)
            raise ValueError(f"actuator limit {bad} must be positive, got {limits[bad]:g}")
        fields["limits"] = dataclasses.replace(robot.limits, **limits)
    return dataclasses.replace(robot, **fields)


def cells(parameters: list[StudyParameter]) -> list[dict[str, float]]:
    """Every combination of the parameters' values, the first parameter varying slowest."""
    return [dict(zip((p.name for p in parameters), combo, strict=True))
            for combo in itertools.product(*(p.values for p in parameters))]


def cell_label(values: dict[str, float]) -> str:
    return " ".join(f"{k}={v:g}" for k, v in values.items())


@dataclass(frozen=True, kw_only=True)
class StudyCell:
    """One combination of values: the robot it makes and each gait's sweep on it."""

    values: dict[str, float]
    robot: RobotParameters
    solutions: dict[int, list]     # gait -> SpeedSolution per speed


@dataclass(frozen=True, kw_only=True)
class StudyResult:
    parameters: tuple[StudyParameter, ...]
    speeds: tuple[float, ...]
    gaits: tuple[int, ...]
    cells: tuple[StudyCell, ...]


def check_parameters(robot: RobotParameters, parameters: list[StudyParameter]) -> None:
    """ValueError (one line) unless 1-2 distinct parameters whose every cell makes a robot."""
    if not 1 <= len(parameters) <= MAX_PARAMETERS:
        raise ValueError(f"a study varies one or two parameters, got {len(parameters)}")
    if len({p.name for p in parameters}) != len(parameters):
        raise ValueError("a parameter is given twice")
    for values in cells(parameters):
        with_values(robot, values)


def run_study(robot: RobotParameters, gaits, speeds, parameters: list[StudyParameter], *,
              options=None, client=None, journal=None, progress: bool = True) -> StudyResult:
    """Sweep every gait on every cell's robot with ``options`` (a ``ProblemOptions``; None: the
    paper's); chains on ``client``'s cluster (None: here)."""
    from .chains import run_chains
    from .problem import ProblemOptions
    from .sweep import DIRECTIONS, merge_directions, sweep_chains

    options = ProblemOptions() if options is None else options

    check_parameters(robot, parameters)
    gaits, speeds = tuple(gaits), tuple(float(v) for v in speeds)
    plans = []
    chains = {}
    for values in cells(parameters):
        cell_robot = with_values(robot, values)
        part = sweep_chains(cell_robot, gaits, speeds, options=options, progress=progress,
                            prefix=f"{cell_label(values)} ")
        plans.append((values, cell_robot, part))
        chains.update({name: chain for name, chain in part.values()})
    done = run_chains(chains, client=client, journal=journal)
    out = []
    for values, cell_robot, part in plans:
        sols = {g: merge_directions({d: done[part[(g, d)][0]] for d in DIRECTIONS}, len(speeds))
                for g in gaits}
        out.append(StudyCell(values=values, robot=cell_robot, solutions=sols))
    return StudyResult(parameters=tuple(parameters), speeds=speeds, gaits=gaits, cells=tuple(out))


def _range(r):
    return [round(r[0], 2), round(r[1], 2)] if r else None


def study_document(result: StudyResult, *, validated_range: ValidatedRange | None = None,
                   extra: dict | None = None) -> dict:
    """The study table (module docstring); ``validated_range``: the caller's hook, or None."""
    from .feasibility import speed_entry, speed_key
    from .sweep import feasible_range

    speeds = result.speeds
    step = round(speeds[1] - speeds[0], 6) if len(speeds) > 1 else 0.0
    doc_cells = []
    for cell in result.cells:
        gaits = {}
        for g, sols in sorted(cell.solutions.items()):
            entry = {"feasible_range": _range(feasible_range(sols)),
                     "feasible_speeds": sum(s.result.feasible for s in sols),
                     "speeds": {speed_key(s.speed): speed_entry(s) for s in sols}}
            if validated_range is not None:
                entry["validated_range"] = _range(validated_range(cell.robot, g, sols))
            gaits[str(g)] = entry
        doc_cells.append({"values": dict(cell.values), "gaits": gaits})
    doc = {"schema": SCHEMA, "grid": {"start": speeds[0], "stop": speeds[-1], "step": step},
           "parameters": [{"name": p.name, "values": list(p.values)} for p in result.parameters],
           "cells": doc_cells}
    if extra:
        doc.update(extra)
    return doc


def default_stem(parameters: list[StudyParameter]) -> str:
    """``study_knee_torque`` or ``study_knee_torque_friction``: the study's file names."""
    return "study_" + "_".join(p.name for p in parameters)


UNITS = {"torque": "N·m", "velocity": "rad/s", "power": "W", "mass": "kg", "length": "m",
         "inertia": "kg·m²", "friction": "", "gravity": "m/s²"}


def axis_label(name: str) -> str:
    unit = next((u for k, u in UNITS.items() if name.endswith(k)), "")
    return name.replace("_", " ") + (f" ({unit})" if unit else "")


def plot_study(doc: dict, path: str | Path) -> Path:
    """The study's heat map, one panel per gait.

    One parameter: its values across, the speed grid up; a cell is coloured by the sthenic cost
    where the gait is feasible and left grey where it is not. Two parameters: the first across,
    the second up; a cell is coloured by the highest feasible speed and labelled with the range.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .report import _save

    params = doc["parameters"]
    gaits = sorted(doc["cells"][0]["gaits"], key=int)
    fig, axes = plt.subplots(1, len(gaits), figsize=(5.2 * len(gaits), 4.6), dpi=120,
                             squeeze=False)
    grid = doc["grid"]
    for ax, g in zip(axes[0], gaits, strict=True):
        ax.set_facecolor("0.85")
        if len(params) == 1:
            _plot_cost_panel(fig, ax, doc, g)
        else:
            _plot_top_speed_panel(fig, ax, doc, g)
        ax.set_title(f"gait {g}: feasible speeds" + (" (grey: none)" if len(params) == 1 else ""))
    fig.suptitle(f"Design study: speeds {grid['start']:g}:{grid['stop']:g}:{grid['step']:g} m/s")
    return _save(fig, path)


def _plot_cost_panel(fig, ax, doc: dict, g: str) -> None:
    """One parameter: gait ``g``'s cost at each value (across) and speed (up), with the validated
    ranges as bars."""
    import numpy as np

    param = doc["parameters"][0]
    xs = param["values"]
    speeds = sorted({float(v) for c in doc["cells"] for v in c["gaits"][g]["speeds"]})
    cost = np.full((len(speeds), len(xs)), np.nan)
    for i, cell in enumerate(doc["cells"]):
        for v, e in cell["gaits"][g]["speeds"].items():
            if e["feasible"]:
                cost[speeds.index(float(v)), i] = e["cost"]
    dv = speeds[1] - speeds[0] if len(speeds) > 1 else 0.05
    im = ax.imshow(cost, origin="lower", aspect="auto", cmap="viridis",
                   extent=(-0.5, len(xs) - 0.5, speeds[0] - dv / 2, speeds[-1] + dv / 2))
    fig.colorbar(im, ax=ax, label=r"sthenic cost $C_W$ (N$^2\cdot$m$\cdot$s)")
    ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
    ax.set_xlabel(axis_label(param["name"]))
    ax.set_ylabel("mean hip speed (m/s)")
    for i, cell in enumerate(doc["cells"]):
        r = cell["gaits"][g].get("validated_range")
        if r:
            ax.plot([i, i], r, "k-", lw=3, solid_capstyle="butt",
                    label="validated range" if i == 0 else None)


def _plot_top_speed_panel(fig, ax, doc: dict, g: str) -> None:
    """Two parameters: gait ``g``'s highest feasible speed in each cell, labelled with its range."""
    import numpy as np

    params, grid = doc["parameters"], doc["grid"]
    xs, ys = params[0]["values"], params[1]["values"]
    top = np.full((len(ys), len(xs)), np.nan)
    for cell in doc["cells"]:
        i = xs.index(cell["values"][params[0]["name"]])
        j = ys.index(cell["values"][params[1]["name"]])
        r = cell["gaits"][g]["feasible_range"]
        if r:
            top[j, i] = r[1]
        ax.text(i, j, f"{r[0]:.2f}–\n{r[1]:.2f}" if r else "none", ha="center",
                va="center", fontsize=7, color="w" if r else "k")
    im = ax.imshow(top, origin="lower", aspect="auto", cmap="viridis",
                   vmin=grid["start"], vmax=grid["stop"])
    fig.colorbar(im, ax=ax, label="highest feasible speed (m/s)")
    ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
    ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
    ax.set_xlabel(axis_label(params[0]["name"]))
    ax.set_ylabel(axis_label(params[1]["name"]))
