"""Shipped initial guesses: converged decision vectors at a grid of speeds, per gait.

``optimise/seeds/gait{g}.json`` holds ``{"layout": {...}, "seeds": {"0.50": [P...], ...}}``,
written by ``optimise sweep --write-seeds`` from the feasible points of a sweep. A cold start at
speed v starts from the shipped seed nearest in speed (its step time rescaled by the speed
ratio, optimiser-notes.md) and, failing that, from the nominal walk (``optimise.nominal``).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np

from .layout import GaitLayout
from .nominal import nominal_parameters
from .parameters import RobotParameters

SEED_DIR = Path(__file__).resolve().parent / "seeds"


def seed_path(gait: int) -> Path:
    return SEED_DIR / f"gait{gait}.json"


def load_seeds(layout: GaitLayout) -> dict[float, np.ndarray]:
    """Shipped seeds for this layout's gait and knot counts, {speed: P}; empty if none fit."""
    try:
        text = resources.files("optimise").joinpath("seeds", f"gait{layout.gait}.json").read_text()
    except (FileNotFoundError, OSError):
        return {}
    data = json.loads(text)
    if (data.get("n_ss"), data.get("n_ds")) != (layout.n_ss, layout.n_ds):
        return {}
    return {float(v): np.asarray(p, float) for v, p in data["seeds"].items()
            if len(p) == layout.n_params}


def rescale_to_speed(layout: GaitLayout, params: np.ndarray, from_speed: float, to_speed: float) -> np.ndarray:
    """A neighbour's P moved to another speed: same geometry, rates scaled by the speed ratio."""
    out = np.array(params, float)
    ratio = to_speed / from_speed
    for name in ("ds_end_rates", "ss_end_rates"):
        out[layout.slices[name]] *= ratio
    return out


def start_points(robot: RobotParameters, layout: GaitLayout, speed: float) -> list[tuple[str, np.ndarray]]:
    """Start points for a cold solve at ``speed``, best first, each with a label."""
    starts = []
    seeds = load_seeds(layout)
    for v in sorted(seeds, key=lambda s: abs(s - speed))[:2]:
        starts.append((f"shipped seed at {v:.2f} m/s", rescale_to_speed(layout, seeds[v], v, speed)))
    starts.append(("nominal walk", nominal_parameters(robot, layout, speed)))
    return starts


def write_seeds(gait: int, layout: GaitLayout, seeds: dict[float, np.ndarray], path: Path | None = None) -> Path:
    path = seed_path(gait) if path is None else path
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {"gait": gait, "n_ss": layout.n_ss, "n_ds": layout.n_ds,
           "P_names": list(layout.entry_names),
           "seeds": {f"{v:.2f}": [round(float(x), 12) for x in p] for v, p in sorted(seeds.items())}}
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return path
