"""The validated range against the feasible range, per gait (``design range --figure``).

One row of markers per gait: every grid speed at which the paper profile is feasible (from the
golden feasibility table), at which the walkable profile is feasible, at which the nominal
robot passes every check over the design steps, and at which the design is validated (the
nominal robot and the model-error ensemble); the contiguous validated range is drawn as a bar
under its points.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

from gaitspec.atomic import atomic_path

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after choosing the headless backend


def _speeds(rows: dict, key: str) -> list[float]:
    return sorted(float(v) for v, r in rows.items() if r.get(key))


def plot_validated_range(doc: dict, path: str | Path, *, paper: dict | None = None) -> Path:
    """Draw the figure for a ``design range`` document (and the paper's feasibility table)."""
    gaits = sorted(doc["gaits"], key=int)
    fig, axes = plt.subplots(len(gaits), 1, figsize=(8, 1.9 * len(gaits) + 0.8), sharex=True,
                             squeeze=False)
    for ax, g in zip(axes[:, 0], gaits, strict=True):
        entry = doc["gaits"][g]
        rows = entry["speeds"]
        lines = []
        if paper is not None and g in paper.get("gaits", {}):
            lines.append(("paper: feasible", _speeds(paper["gaits"][g]["speeds"], "feasible"),
                          "o", "0.6"))
        lines.append((f"{doc['profile']}: feasible", _speeds(rows, "feasible"), "o", "tab:blue"))
        nominal = sorted(float(v) for v, r in rows.items()
                         if r.get("feasible") and r.get("checks_passed") == r.get("checks_total"))
        lines.append(("nominal robot passes", nominal, "D", "tab:olive"))
        lines.append(("validated (with the ensemble)", _speeds(rows, "validated"), "s", "tab:green"))
        for y, (_label, speeds, marker, color) in enumerate(lines):
            ax.plot(speeds, [y] * len(speeds), marker, color=color, ms=6, ls="none")
        # Speeds the range tried: not feasible (x on the feasible row), feasible but not
        # validated (x on the validated row).
        y_feasible, y_validated = len(lines) - 3, len(lines) - 1
        tried_infeasible = sorted(float(v) for v, r in rows.items() if not r.get("feasible"))
        not_validated = sorted(float(v) for v, r in rows.items()
                               if r.get("feasible") and not r.get("validated"))
        ax.plot(tried_infeasible, [y_feasible] * len(tried_infeasible), "x", color="0.4", ms=6)
        ax.plot(not_validated, [y_validated] * len(not_validated), "x", color="0.4", ms=6)
        rng = entry.get("validated_range")
        if rng:
            y = len(lines) - 1
            ax.plot(rng, [y - 0.3, y - 0.3], "-", color="tab:green", lw=4)
            ax.text(rng[1] + 0.01, y - 0.3, f"{rng[0]:.2f}-{rng[1]:.2f} m/s", va="center",
                    fontsize=8)
        ax.set_yticks(range(len(lines)), [label for label, *_ in lines])
        ax.set_ylim(-0.7, len(lines) - 0.4)
        ax.set_title(f"gait {g}", loc="left", fontsize=10)
        ax.grid(axis="x", alpha=0.3)
    axes[-1, 0].set_xlabel("speed (m/s)")
    fig.suptitle(figure_title(doc), fontsize=10)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


def figure_title(doc: dict) -> str:
    """The figure's title: what is judged, and the robot where its torque limits are not
    Table IV's (a range made with ``--torque-limit``)."""
    robot = ", ".join(f"{joint} {limit:g} N·m" for joint, limit in doc.get("torque_limits", {}).items())
    return (f"Validated in MuJoCo (every check over {doc['steps']} steps under the robot's servo, "
            f"and {doc.get('ensemble_size', 0)} robots with model errors)\nagainst feasible; "
            "x: tried, not so" + (f"; robot with {robot} instead of Table IV's" if robot else ""))


def plot_from_files(range_path: Path, figure: Path, paper_table: Path | None) -> Path:
    doc = json.loads(Path(range_path).read_text())
    paper = (json.loads(Path(paper_table).read_text())
             if paper_table is not None and Path(paper_table).is_file() else None)
    return plot_validated_range(doc, figure, paper=paper)
