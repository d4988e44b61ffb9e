"""Shipped initial guesses: converged decision vectors at a grid of speeds, per gait.

``optimise/seeds/gait{g}.json`` holds ``{"n_ss": .., "n_ds": .., "seeds": {"0.50": [P...], ...},
"grids": {"0.50": [n_ds_samples, n_ss_samples], ...}}``, written by ``optimise sweep
--write-seeds`` or ``optimise table --write-seeds`` from feasible points; ``grids`` is the solve
grid each seed converged on (a solve from it starts on that grid). A cold start at
speed v starts from the shipped seed nearest in speed (its step time rescaled by the speed
ratio) and, failing that, from the nominal walk (``optimise.nominal``). The seeds are shipped on
the paper's knots; a layout with other knot counts starts from them moved onto its own knots
(``optimise.trajectory.reknot``).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np

from gaitspec.atomic import write_json_atomic

from .layout import GaitLayout
from .nominal import nominal_parameters
from .parameters import RobotParameters
from .trajectory import reknot

SEED_DIR = Path(__file__).resolve().parent / "seeds"


def seed_path(gait: int) -> Path:
    return SEED_DIR / f"gait{gait}.json"


def _seed_data(layout: GaitLayout) -> dict:
    try:
        text = resources.files("optimise").joinpath("seeds", f"gait{layout.gait}.json").read_text()
    except (FileNotFoundError, OSError):
        return {}
    data = json.loads(text)
    if (data.get("n_ss"), data.get("n_ds")) != (layout.n_ss, layout.n_ds):
        return {}
    return data


def load_seeds(layout: GaitLayout) -> dict[float, np.ndarray]:
    """Shipped seeds for this layout's gait and knot counts, {speed: P}; empty if none fit."""
    data = _seed_data(layout)
    return {float(v): np.asarray(p, float) for v, p in data.get("seeds", {}).items()
            if len(p) == layout.n_params}


def load_seed_grids(layout: GaitLayout) -> dict[float, tuple[int, int]]:
    """{speed: (n_ds_samples, n_ss_samples)} the shipped seeds converged on."""
    return {float(v): (int(g[0]), int(g[1])) for v, g in _seed_data(layout).get("grids", {}).items()}


def rescale_to_speed(layout: GaitLayout, params: np.ndarray, from_speed: float, to_speed: float) -> np.ndarray:
    """A neighbour's P moved to another speed: same geometry, rates scaled by the speed ratio."""
    out = np.array(params, float)
    ratio = to_speed / from_speed
    for name in ("ds_end_rates", "ss_end_rates"):
        out[layout.slices[name]] *= ratio
    return out


def start_points(robot: RobotParameters, layout: GaitLayout, speed: float
                 ) -> list[tuple[str, np.ndarray, tuple[int, int] | None]]:
    """Start points for a cold solve at ``speed``, best first: (label, P, solve grid or None)."""
    starts = []
    shipped = GaitLayout.for_gait(layout.gait)
    seeds, grids = load_seeds(shipped), load_seed_grids(shipped)
    for v in sorted(seeds, key=lambda s: abs(s - speed))[:2]:
        seed = seeds[v] if shipped == layout else reknot(robot, shipped, seeds[v], v, layout)
        starts.append((f"shipped seed at {v:.2f} m/s", rescale_to_speed(layout, seed, v, speed),
                       grids.get(v)))
    starts.append(("nominal walk", nominal_parameters(robot, layout, speed), None))
    return starts


def write_seeds(gait: int, layout: GaitLayout, seeds: dict[float, np.ndarray], path: Path | None = None,
                grids: dict[float, tuple[int, int]] | None = None) -> Path:
    path = seed_path(gait) if path is None else path
    doc = {"gait": gait, "n_ss": layout.n_ss, "n_ds": layout.n_ds,
           "P_names": list(layout.entry_names),
           "seeds": {f"{v:.2f}": [float(x) for x in p] for v, p in sorted(seeds.items())},
           "grids": {f"{v:.2f}": list(g) for v, g in sorted((grids or {}).items())}}
    return write_json_atomic(path, doc)
