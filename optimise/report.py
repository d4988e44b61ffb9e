"""Figures of the reproduction report (matplotlib, Agg): Fig. 8 and Figs. 9-14 of the paper.

Degrees appear only here, in labelled axes.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gaitspec import Q5, QF1, QF2  # noqa: E402
from gaitspec.atomic import atomic_path  # noqa: E402

from .layout import GaitLayout  # noqa: E402

GAIT_COLOURS = {1: "tab:green", 2: "tab:red"}  # the paper's Fig. 8: gait 1 green, gait 2 red
#: A double support shorter than this many times its lower bound (``ds_fraction`` >= 1 % of the
#: step) has collapsed: the borderline instantaneous case, not the finite-time double support the
#: paper studies. Gait 2's continuation reaches such a branch at 0.68 m/s, at a third of the cost,
#: with 1.0-1.2 % up to 0.90 m/s; the golden table's shortest is 4.6 % (gait 1 at 0.80 m/s).
DS_COLLAPSE_FACTOR = 2.0


def collapse_fraction(gait: int) -> float:
    """T_DS / T below which ``gait``'s double support counts as collapsed."""
    layout = GaitLayout.for_gait(gait)
    return DS_COLLAPSE_FACTOR * float(layout.lower[layout.slices["ds_fraction"]][0])


def double_support_collapsed(gait: int, speed: float, entry: dict) -> bool:
    """Is this feasibility-table row's double support collapsed towards its lower bound?

    The fraction T_DS / T is recomputed from the row (T = step_length / speed, Eq. (9))."""
    return entry["t_ds"] * speed / entry["step_length"] < collapse_fraction(gait)


def _save(fig, path: str | Path) -> Path:
    """Lay out, write atomically (creating the folder) and close ``fig``."""
    fig.tight_layout()
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp)
    finally:
        plt.close(fig)
    return path


def _plot_cold(ax, cold: dict | None) -> None:
    """Fig. 8's cold solves beside the envelope: dotted, their validated points ringed."""
    for gait_key, gait in sorted((cold or {}).get("gaits", {}).items()):
        g = int(gait_key)
        rows = sorted((float(v), e) for v, e in gait["speeds"].items())
        ax.plot([v for v, _ in rows], [e["cost"] if e["feasible"] else np.nan for _, e in rows],
                ":", color=GAIT_COLOURS[g], lw=1.2, label=f"gait {g}: from the shipped seeds alone")
        val = [(v, e["cost"]) for v, e in rows if e.get("validated")]
        if val:
            v, c = zip(*val, strict=True)
            ax.plot(v, c, "s", mfc="none", mec="k", ms=8, label=f"gait {g}: validated in MuJoCo")


def plot_cost_vs_speed(doc: dict, path: str | Path, *, walkable: dict | None = None,
                       cold: dict | None = None) -> Path:
    """Fig. 8: sthenic cost against speed for each gait; feasible points filled, those whose
    double support collapsed towards its bound crossed, validated points (where the document has
    them) ringed, infeasible speeds ticked along the axis. ``walkable``: a ``validate range``
    document, whose feasible costs are drawn dashed and its validated points ringed too.
    ``cold``: a feasibility table of solves from the shipped seeds alone (the golden table, with
    ``doc`` the lower envelope), drawn dotted, its validated points ringed."""
    fig, ax = plt.subplots(figsize=(7.5, 5.8), dpi=120)
    _plot_cold(ax, cold)
    for gait_key, gait in sorted((walkable or {}).get("gaits", {}).items()):
        g = int(gait_key)
        rows = sorted((float(v), e) for v, e in gait["speeds"].items())
        pts = [(v, e) for v, e in rows if e.get("feasible")]
        if pts:  # broken where a tried speed is not feasible
            ax.plot([v for v, _ in rows], [e["cost"] if e.get("feasible") else np.nan for _, e in rows],
                    "--.", color=GAIT_COLOURS[g], alpha=0.6,
                    label=f"gait {g}: {walkable['profile']} profile, feasible")
        val = [(v, e["cost"]) for v, e in pts if e.get("validated")]
        if val:
            v, c = zip(*val, strict=True)
            ax.plot(v, c, "D", mfc="none", mec=GAIT_COLOURS[g], ms=8, mew=1.5,
                    label=f"gait {g}: {walkable['profile']}, validated in MuJoCo")
    for gait_key, gait in sorted(doc["gaits"].items()):
        g = int(gait_key)
        pts = sorted((float(v), e) for v, e in gait["speeds"].items())
        ok = [(v, e["cost"]) for v, e in pts if e["feasible"]]
        bad = [v for v, e in pts if not e["feasible"]]
        colour = GAIT_COLOURS[g]
        if ok:
            v, c = zip(*ok, strict=True)
            ax.plot(v, c, "-o", color=colour, ms=4, label=f"gait {g}: feasible")
        collapsed = [(v, e["cost"]) for v, e in pts
                     if e["feasible"] and double_support_collapsed(g, v, e)]
        if collapsed:
            v, c = zip(*collapsed, strict=True)
            ax.plot(v, c, "x", color="k", ms=6, mew=1.2,
                    label=f"gait {g}: double support collapsed "
                    f"(under {collapse_fraction(g):.0%} of the step)")
        val = [(float(v), e["cost"]) for v, e in pts if e.get("validated")]
        if val:
            v, c = zip(*val, strict=True)
            ax.plot(v, c, "s", mfc="none", mec="k", ms=8, label=f"gait {g}: validated in MuJoCo")
        if bad:
            # ticks just above (gait 1) or below (gait 2) the axis, so that they do not overlap
            ax.plot(bad, [40.0 * (1.5 - g)] * len(bad), "|", color=colour, ms=10, mew=1.5,
                    label=f"gait {g}: no feasible converged solution")
    ax.set_xlabel("mean hip speed (m/s)")
    ax.set_ylabel(r"sthenic cost $C_W$ (N$^2\cdot$m$\cdot$s)")
    ax.set_title("Cost against speed (paper Fig. 8)")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # an empty table draws an empty figure, no legend
        # Below the axes: inside, it hides points wherever the two gaits' curves run.
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
                  frameon=False)
    return _save(fig, path)


def _limb_points(robot, q):
    """Polylines of the robot at configuration q: trunk, leg 1, leg 2 (with feet), (n, 2) each."""
    from .kinematics import point_position

    p = lambda name: point_position(robot, q, name)  # noqa: E731
    hip = p("hip")
    top = hip + robot.trunk_length * np.array([-np.sin(q[Q5]), np.cos(q[Q5])])
    legs = [np.array([hip, p(f"knee{i}"), p(f"ankle{i}"), p(f"heel{i}"), p(f"toe{i}"), p(f"ankle{i}")])
            for i in (1, 2)]
    return np.array([hip, top]), legs[0], legs[1]


def plot_stick_diagram(robot, doc: dict, path: str | Path, *, frames: int = 12) -> Path:
    """Figs. 9-10: stick diagram of one step from the gait file document."""
    q = np.asarray(doc["samples"]["q"])
    t = np.asarray(doc["samples"]["t"])
    idx = np.unique(np.round(np.linspace(0, len(t) - 1, frames)).astype(int))
    fig, ax = plt.subplots(figsize=(8, 4.2), dpi=120)
    for k, i in enumerate(idx):
        shade = 0.25 + 0.75 * k / max(len(idx) - 1, 1)
        trunk, leg1, leg2 = _limb_points(robot, q[i])
        ax.plot(*trunk.T, color=(0.2, 0.2, 0.2, shade), lw=2)
        ax.plot(*leg1.T, color=(0.85, 0.35, 0.2, shade), lw=1.5)
        ax.plot(*leg2.T, color=(0.2, 0.45, 0.85, shade), lw=1.5)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"Gait {doc['gait']} at {doc['speed']:.2f} m/s: one step "
                 f"(leg 1 orange = stance, leg 2 blue = swing)")
    return _save(fig, path)


def plot_foot_orientations(doc: dict, path: str | Path) -> Path:
    """Figs. 11, 13: the two feet's sole angles over the step (degrees)."""
    t = np.asarray(doc["samples"]["t"])
    q = np.asarray(doc["samples"]["q"])
    fig, ax = plt.subplots(figsize=(7, 3.6), dpi=120)
    ax.plot(t, np.degrees(q[:, QF1]), label="foot 1 (stance) $q_{f1}$")
    ax.plot(t, np.degrees(q[:, QF2]), label="foot 2 (rear, then swing) $q_{f2}$")
    ax.axvline(doc["t_ds"], color="k", ls="--", lw=0.8, label="end of double support")
    ax.set_xlabel("time from landing (s)")
    ax.set_ylabel("sole angle (deg, toe up +)")
    ax.set_title(f"Gait {doc['gait']} at {doc['speed']:.2f} m/s: foot orientations")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_torques(doc: dict, path: str | Path) -> Path:
    """Figs. 12, 14: the six joint torques over the step, with the Table IV limits."""
    t = np.asarray(doc["samples"]["t"])
    tau = np.asarray(doc["samples"]["torque"])
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    for j, name in enumerate(doc["joints"]):
        ax.plot(t, tau[:, j], label=name, lw=1.2)
    lim = doc["robot"]["limits"]
    for value, style in ((lim["knee_torque"], ":"), (lim["ankle_torque"], "-."), (lim["hip_torque"], "--")):
        ax.axhline(value, color="grey", ls=style, lw=0.7)
        ax.axhline(-value, color="grey", ls=style, lw=0.7)
    ax.axvline(doc["t_ds"], color="k", ls="--", lw=0.8)
    ax.set_xlabel("time from landing (s)")
    ax.set_ylabel("joint torque (N*m)")
    ax.set_title(f"Gait {doc['gait']} at {doc['speed']:.2f} m/s: torques (grey: limits)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    return _save(fig, path)
