"""``make report``: rebuild ``reports/README.md``, the reproduction report.

Reads ``reports/golden_feasibility.json`` (the golden table, ``make golden``) and
``reports/envelope.json`` (the lower envelope of the paper's problem, ``make envelope``). The
costs compared with the paper's are the envelope's: Fig. 8 draws it beside the golden table's
cold solves, the claims are judged on it, and Figs. 9-14 show its points at 0.9 m/s (each solved
again from its own point on the problem it was found with, and written under ``reports/gaits/``).
A section lists the claims whose figures the envelope moved from the golden table's. Without
the envelope, the golden table and fresh solves from the shipped seeds stand in. The design
study, the validated range and the paper's shapes at 0.9 m/s (``reports/paper_shapes.json``,
``python -m optimise.shapes``) each add a section when their document is present.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from gaitspec.atomic import write_text_atomic

from .envelope import ENVELOPE_TOLERANCE, as_feasibility, resolve_row
from .feasibility import read_feasibility, speed_key
from .gaitfile import gait_document, write_gait_file
from .parameters import DEFAULT_ROBOT
from .problem import LANDING_POINT, GaitProblem, ProblemOptions, landing_velocity
from .report import plot_cost_vs_speed, plot_foot_orientations, plot_stick_diagram, plot_torques
from .solver import FEASIBILITY_TOL
from .study import UNITS, parameter_value
from .sweep import solve_speed

#: The golden table (``make golden``) under the reports directory: the report's input.
GOLDEN_TABLE = "golden_feasibility.json"
GOLDEN_VALIDATION = "golden_validation.json"  # validate table's verdicts on it
#: The design study the report shows (``make study``), and its heat map, under the reports folder.
STUDY_TABLE = "study_knee_torque.json"
STUDY_FIGURE = "figures/study_knee_torque.png"
#: The walkable profile's validated range (``make range``: ``design range``), drawn on Fig. 8.
VALIDATED_RANGE = "validated_range.json"
#: The report's sections on the validated ranges, as ``design range`` writes them beside its
#: documents (Table IV's robot first, then any robot with other torque limits).
RANGE_SECTIONS = "validated_range*.md"
#: The paper's shapes at 0.9 m/s beside the free optimum (``python -m optimise.shapes``).
PAPER_SHAPES = "paper_shapes.json"
#: The lower envelope of the paper's problem (``optimise envelope``, ``make envelope``).
ENVELOPE = "envelope.json"
#: Gait 1's frontier with each reading of the paper flipped (``python -m optimise.readings``).
READINGS = "readings.json"

REPORT_SPEED = 0.9  # m/s, the paper's Figs. 9-14


def _points(doc, gait):
    speeds = doc["gaits"][str(gait)]["speeds"]
    return sorted((float(v), e) for v, e in speeds.items() if e["feasible"])


def _fmt_range(r):
    return f"{r[0]:.2f}–{r[1]:.2f} m/s" if r else "none"


def _landing_foot_velocity(gdoc) -> str:
    """The landing foot's first contact point's velocity just before the landing impact, and the
    foot's spin rate (the swing foot is foot 2 in the step's labels)."""
    land = gdoc["impacts"][-1]
    q = np.asarray(gdoc["samples"]["q"][-1])
    dq = np.asarray(land["dq_minus"])
    point = LANDING_POINT[gdoc["gait"]]
    vx, vy = landing_velocity(DEFAULT_ROBOT, gdoc["gait"], q, dq)
    return (f"gait {gdoc['gait']} at {gdoc['speed']:.2f} m/s: {point[:-1]} ({vx:+.2f}, {vy:+.2f}) m/s, "
            f"sole spinning {dq[1]:+.1f} rad/s")


def claims_table(feas: dict, gait_docs: dict[int, dict | None]) -> list[tuple[str, str, str, str]]:
    rows = []
    r1, r2 = feas["gaits"]["1"]["feasible_range"], feas["gaits"]["2"]["feasible_range"]
    pts1, pts2 = _points(feas, 1), _points(feas, 2)
    rows.append(("Gait 1 feasible speeds", "0.22–1.0 m/s", _fmt_range(r1),
                 "Both bounds are where our solver stops finding a feasible, converged point; the "
                 "binding constraints at the first infeasible speeds are in golden_feasibility.json."))
    rows.append(("Gait 2 feasible speeds", "0.5–0.94 m/s", _fmt_range(r2), "As above."))
    if pts1:
        v_min = min(pts1, key=lambda p: p[1]["cost"])[0]
        rows.append(("Gait 1 cost minimum", "near 0.36 m/s", f"{v_min:.2f} m/s",
                     "Lowest-cost feasible grid speed."))
        above = [(v, e["cost"]) for v, e in pts1 if v >= v_min]
        if len(above) >= 3:
            v, c = np.array(above).T
            fit = np.polyfit(v, c, 1)
            resid = c - np.polyval(fit, v)
            r2fit = 1 - np.sum(resid**2) / max(np.sum((c - c.mean()) ** 2), 1e-12)
            rows.append(("Gait 1 cost above its minimum", "rises about linearly",
                         f"linear fit slope {fit[0]:.0f} N²·s, R² = {r2fit:.3f}", ""))
    common = sorted(set(v for v, _ in pts1) & set(v for v, _ in pts2))
    cheaper = [v for v in common if dict(pts2)[v]["cost"] < dict(pts1)[v]["cost"]]
    rows.append(("Gait 2 cheaper than gait 1", "above about 0.55 m/s",
                 (f"at {len(cheaper)} of {len(common)} common speeds"
                  + (f", from {min(cheaper):.2f} m/s" if cheaper else "")),
                 "Compared on the common feasible grid speeds."))
    g1, g2 = gait_docs.get(1), gait_docs.get(2)
    at = lambda d: f" (at {d['speed']:.2f} m/s)" if d and abs(d["speed"] - REPORT_SPEED) > 1e-9 else ""  # noqa: E731
    rows.append(("Gait 1 at 0.9 m/s: end of double support", "0.12 s",
                 f"{g1['t_ds']:.3f} s{at(g1)}" if g1 else "no feasible gait", ""))
    rows.append(("Gait 2 at 0.9 m/s: front foot flat", "0.04 s",
                 f"{g2['t_ds']:.3f} s{at(g2)}" if g2 else "no feasible gait",
                 "The front foot becomes flat at the forefoot impact that ends double support."))
    if g1 and g2:
        rows.append(("Gait 2's double support shorter than gait 1's at 0.9 m/s", "yes",
                     "yes" if g2["t_ds"] < g1["t_ds"] else "no",
                     f"{g2['t_ds']:.3f} s{at(g2)} against {g1['t_ds']:.3f} s{at(g1)}"))
    speeds = [_landing_foot_velocity(gd) for _, gd in sorted(gait_docs.items()) if gd]
    rows.append(("Landing foot's velocity just before impact", "small", "; ".join(speeds) or "n/a",
                 "Not reproduced: the vertical speed is small but the foot still moves forward fast "
                 "(see 'Landing' below)."))
    return rows


def split_comparison(closed: dict, constrained: dict) -> list[str]:
    """Report lines comparing two feasibility tables on the same grid: the paper's closed-form
    double-support split (Eqs. 19, 26) against the per-sample constrained split."""
    lines = ["| gait | closed-form split: feasible | constrained split: feasible | speeds that differ "
             "| cost change where both are feasible |", "|---|---|---|---|---|"]
    count = lambda g: sum(e["feasible"] for e in g["speeds"].values())  # noqa: E731
    for gait in ("1", "2"):
        a, b = closed["gaits"][gait], constrained["gaits"][gait]
        differ = [f"{v} ({'closed only' if a['speeds'][v]['feasible'] else 'constrained only'})"
                  for v in sorted(a["speeds"], key=float)
                  if v in b["speeds"] and a["speeds"][v]["feasible"] != b["speeds"][v]["feasible"]]
        both = [v for v in a["speeds"] if v in b["speeds"]
                and a["speeds"][v]["feasible"] and b["speeds"][v]["feasible"]]
        change = np.array([b["speeds"][v]["cost"] / a["speeds"][v]["cost"] - 1 for v in both])
        moved = change[np.abs(change) > 1e-3]
        cost = (f"equal (within 0.1 %) at {len(both) - moved.size} of {len(both)} speeds; elsewhere "
                f"{100 * moved.min():+.1f} % to {100 * moved.max():+.1f} %" if moved.size
                else f"equal (within 0.1 %) at all {len(both)}")
        lines.append(f"| {gait} | {_fmt_range(a['feasible_range'])} ({count(a)} speeds) | "
                     f"{_fmt_range(b['feasible_range'])} ({count(b)} speeds) | "
                     f"{', '.join(differ) or 'none'} | {cost} |")
    return lines


def study_section(study: dict) -> list[str]:
    """The report's section on the design study: each gait's feasible speeds against one
    parameter (the knee torque limit), from the study table ``study``."""
    (param,) = study["parameters"]
    name, grid = param["name"], study["grid"]
    paper = parameter_value(DEFAULT_ROBOT, name)
    unit = next((f" {u}" for k, u in UNITS.items() if name.endswith(k) and u), "")
    gaits = sorted(study["cells"][0]["gaits"], key=int)
    n_speeds = len(study["cells"][0]["gaits"][gaits[0]]["speeds"])
    lines = [
        f"## Design study: feasible speeds against the {name.replace('_', ' ')} limit",
        "",
        f"Regenerated by `make study` (`optimise study --param {name}=...`): each gait's "
        "continuation sweep (as `make sweep`) on the robot with",
        f"{name} set to each value, on the speed grid {grid['start']:g}:{grid['stop']:g}:"
        f"{grid['step']:g} m/s ({n_speeds} speeds); the table is `{STUDY_TABLE}`.",
        f"The paper's value (Table IV) is {paper:g}{unit}.",
        "",
        f"![design study]({STUDY_FIGURE})",
        "",
        f"| {name} | " + " | ".join(f"gait {g}: feasible speeds" for g in gaits) + " |",
        "|---|" + "---|" * len(gaits),
    ]
    for cell in study["cells"]:
        row = [f"{cell['values'][name]:g}"]
        for g in gaits:
            e = cell["gaits"][g]
            row.append(f"{_fmt_range(e['feasible_range'])} ({e['feasible_speeds']} of {n_speeds})")
        lines.append("| " + " | ".join(row) + " |")
    lines += ["", "A range's ends are its lowest and highest feasible grid speeds; the count is "
              "how many of the grid's speeds are feasible (fewer than the range spans where a "
              "speed inside it is not).", ""]
    return lines


def _shape_verdict(row: dict) -> str:
    return "feasible" if row["feasible"] else row["status"].replace("_", " ")


def _velocity(row: dict) -> str:
    return "({:+.2f}, {:+.2f})".format(*row["landing_velocity"])


def _change(row: dict, base: dict) -> str:
    return f"{100 * (row['cost'] / base['cost'] - 1):+.1f} %"


def _shortfall(row: dict, scales: dict) -> str:
    """Why a case is not feasible, and by how much its best point misses (its worst family's
    scaled units)."""
    family, miss = row["worst_family"], max(0.0, -row["worst_margin"])
    scale = scales.get(family)
    by = f"the {family} constraints by {miss:.4f}" + (f" (scaled by {scale})" if scale else "")
    binding = f"binding: {', '.join(row['binding'])}"
    if row["status"] == "not_converged":
        where = ("it holds on the re-check grid too" if miss == 0 else
                 f"between its samples it misses {by}")
        return (f"no converged solve from the starts tried: its last point holds on the solve "
                f"grid but is no optimum, and {where}; {binding}")
    if row["status"] == "recheck_failed":
        return f"converged on the solve grid, but between its samples it misses {by}; {binding}"
    solve_miss = row.get("solve_worst_margin")
    on_grids = ("" if solve_miss is None else
                f" by {max(0.0, -solve_miss):.4f} on the solve grid (within {FEASIBILITY_TOL:g} "
                "would hold) and, on the re-check grid,")
    return (f"no feasible point found from the starts tried: its best point misses{on_grids} "
            f"{by}; {binding}")


def _case(rows: dict, fixed_ds: bool, slow_landing: bool) -> dict | None:
    return next((r for r in rows.values()
                 if r["fixed_ds"] == fixed_ds and r["slow_landing"] == slow_landing), None)


def shapes_section(doc: dict) -> list[str]:
    """The paper's shapes at 0.9 m/s beside the free optimum (``optimise.shapes``' document)."""
    speed, limit = doc["speed"], doc["landing_speed_limit"]
    lines = [
        f"## The paper's shapes at {speed:.2f} m/s",
        "",
        f"The paper's gait 1 at {speed:.2f} m/s ends its double support at "
        f"{doc['paper_t_ds']['1']:.2f} s and its gait 2 has the front foot flat at "
        f"{doc['paper_t_ds']['2']:.2f} s, both with a landing foot that arrives slowly. Each is "
        "solved here as the paper's problem with the double support's duration fixed to the "
        f"paper's, alone and with each velocity component of the landing contact under {limit:g} "
        "m/s, beside the free optimum and the free optimum with that landing limit alone "
        "(`python -m optimise.shapes` writes `reports/paper_shapes.json`). Cost in N²·m·s "
        "(against the free optimum where both are feasible); the landing velocity (v_x, v_y) is "
        "the landing contact's just before the impact; worst margin: the smallest scaled margin "
        "on the re-check grid four times finer than the solve grid (negative: violated). "
        "*Infeasible* means that no feasible point was found from the starts tried (the case "
        "it adds a constraint to, the shipped seeds, the nominal walk), not that none exists; "
        "*not converged*: the last point holds on the solve grid but SLSQP did not converge; "
        "*recheck failed*: converged, but violated between the solve samples.",
        "",
        "| gait | problem | verdict | cost | T_DS (s) | landing velocity (m/s) | worst margin | binding |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for gait, rows in doc["gaits"].items():
        free = _case(rows, False, False)
        for name, r in rows.items():
            cost = f"{r['cost']:.1f}"
            if free and r is not free and r["feasible"] and free["feasible"]:
                cost += f" ({_change(r, free)})"
            lines.append(f"| {gait} | {name} | {_shape_verdict(r)} | {cost} | {r['t_ds']:.3f} | "
                         f"{_velocity(r)} | {r['worst_margin']:+.5f} | "
                         f"{', '.join(r['binding']) or '-'} |")
    lines.append("")
    for gait, rows in doc["gaits"].items():
        lines += [_shape_reading(gait, rows, doc["paper_t_ds"][gait], limit, doc.get("scales", {})),
                  ""]
    lines += [
        "Why the free optimum differs: the sthenic cost counts torque alone. A fast landing foot",
        "is stopped by the inelastic impact of Eqs. (4)-(5), which costs kinetic energy but no",
        "torque, so the free optimum swings the foot into the floor; a slow landing is a choice",
        "the criterion does not make by itself, and the table gives its price. Where the paper's",
        "double support is feasible and cheaper than our free optimum, our solves end on another",
        "local optimum of the same problem; where no feasible point was found, either none exists",
        "in our reading of the paper (docs/paper.md) or the starts tried do not reach one, and the",
        "table gives by how much the best point found misses.",
        "",
    ]
    return lines


def _shape_reading(gait: str, rows: dict, t_ds: float, limit: float, scales: dict) -> str:
    """One paragraph on a gait's paper shape against its free optimum, and the slow landing."""
    free, free_slow = _case(rows, False, False), _case(rows, False, True)
    fixed, fixed_slow = _case(rows, True, False), _case(rows, True, True)
    free_text = (f"the free optimum ({free['cost']:.1f}, T_DS {free['t_ds']:.3f} s)"
                 if free["feasible"] else
                 f"the free solve, which ends {_shape_verdict(free)} (T_DS {free['t_ds']:.3f} s)")
    where = f"Gait {gait} with the paper's double support ({t_ds:.2f} s)"
    if fixed["feasible"] and free["feasible"]:
        cheaper = fixed["cost"] < free["cost"]
        text = (f"{where} is feasible at {fixed['cost']:.1f}, {_change(fixed, free)} against "
                f"{free_text}: " + ("the paper's shape is the cheaper local optimum." if cheaper
                                    else "the free optimum is the cheaper one."))
    elif fixed["feasible"]:
        text = f"{where} is feasible at {fixed['cost']:.1f}, beside {free_text}."
    else:
        text = f"{where}: {_shortfall(fixed, scales)}. Beside it, {free_text}."
    for name, slow, base in (("the paper's shape", fixed_slow, fixed),
                             ("the free problem", free_slow, free)):
        if slow is None:
            continue
        if slow["feasible"]:
            price = f", {_change(slow, base)} against it without the limit" if base["feasible"] else ""
            text += (f" With the landing under {limit:g} m/s, {name} is feasible at "
                     f"{slow['cost']:.1f}{price} (landing velocity {_velocity(base)} -> "
                     f"{_velocity(slow)} m/s).")
        else:
            text += f" With the landing under {limit:g} m/s, {name}: {_shortfall(slow, scales)}."
    # Fixing the double support only adds constraints: a feasible fixed shape is a feasible
    # point of the free problem too, so a free solve that ends worse missed it.
    for fixed_row, free_row, landing in ((fixed, free, ""),
                                         (fixed_slow, free_slow, " with the slow landing")):
        if not (fixed_row and free_row and fixed_row["feasible"]):
            continue
        shape = (f" The paper's shape{landing} ({fixed_row['cost']:.1f}) is a feasible point of "
                 f"the free problem{landing} too (fixing the double support only adds constraints)")
        if not free_row["feasible"]:
            text += shape + ", which that problem's own starts do not reach."
        elif landing and fixed_row["cost"] < free_row["cost"]:
            text += shape + f", cheaper than where that problem's own starts end ({free_row['cost']:.1f})."
    return text


def write_unless_only_timing_changed(path: Path, document: dict) -> bool:
    """Write the gait file ``document`` to ``path`` unless the file there already holds it but
    for the solve's wall time (a measurement of the run, not of the gait), so that a regenerated
    report leaves shipped gait files alone. Returns whether it wrote."""
    def timeless(doc):
        solver = {k: v for k, v in doc.get("solver", {}).items() if k != "wall_time"}
        return {**doc, "solver": solver}

    if path.is_file():
        try:
            if timeless(json.loads(path.read_text())) == timeless(json.loads(json.dumps(document))):
                return False
        except (OSError, ValueError):
            pass
    write_gait_file(path, document)
    return True


def build_report(reports: Path, *, speed: float = REPORT_SPEED) -> Path:
    validation = reports / GOLDEN_VALIDATION
    golden = read_feasibility(reports / GOLDEN_TABLE, validation if validation.is_file() else None)
    envelope = (json.loads((reports / ENVELOPE).read_text())
                if (reports / ENVELOPE).is_file() else None)
    feas = as_feasibility(envelope) if envelope else golden
    figures = reports / "figures"
    walkable = (json.loads((reports / VALIDATED_RANGE).read_text())
                if (reports / VALIDATED_RANGE).is_file() else None)
    plot_cost_vs_speed(feas, figures / "cost_vs_speed_golden.png", walkable=walkable,
                       cold=golden if envelope else None)
    notes: list[str] = []
    gait_docs = {gait: _report_gait(reports, feas, gait, speed, notes, envelope=envelope)
                 for gait in (1, 2)}
    claims = claims_table(feas, gait_docs)
    lines = [
        *_cost_vs_speed_section(reports, feas, golden, speed),
        "## The paper's claims beside ours",
        "",
        "| claim | paper | ours | note |",
        "|---|---|---|---|",
        *[f"| {a} | {b} | {c} | {d} |" for a, b, c, d in claims],
        "",
        *notes,
        "",
    ]
    if envelope:
        cold_docs = {gait: _solution_document(_report_solution(golden, gait, speed, []))
                     for gait in (1, 2)}
        lines += envelope_section(envelope, claims, claims_table(golden, cold_docs))
    if (reports / STUDY_TABLE).is_file():
        lines += study_section(json.loads((reports / STUDY_TABLE).read_text()))
    constrained_path = reports / "feasibility_constrained.json"
    if constrained_path.is_file():
        lines += _split_section(feas, read_feasibility(constrained_path))
    for gait in (1, 2):
        if gait_docs.get(gait):
            lines += _gait_section(gait, gait_docs[gait])
    if (reports / READINGS).is_file():
        study = (json.loads((reports / STUDY_TABLE).read_text())
                 if (reports / STUDY_TABLE).is_file() else None)
        lines += readings_section(json.loads((reports / READINGS).read_text()), study)
    lines += _REAR_TOE_SECTION
    shapes = reports / PAPER_SHAPES
    if shapes.is_file():
        lines += shapes_section(json.loads(shapes.read_text()))
    lines += _LANDING_SECTION
    out = reports / "README.md"
    write_text_atomic(out, "\n".join(lines))
    return out


def _report_gait(reports: Path, feas: dict, gait: int, speed: float, notes: list[str], *,
                 envelope: dict | None = None) -> dict | None:
    """The gait file of ``gait`` at ``speed`` (or, where it is infeasible there, at the fastest
    feasible grid speed below it, said in ``notes``), written with its figures; None where
    neither is feasible. With ``envelope``, the envelope's point there, solved again from itself
    on the problem it was found with (``envelope_solution``)."""
    sol = (envelope_solution(envelope, feas, gait, speed, notes) if envelope
           else _report_solution(feas, gait, speed, notes))
    doc = _solution_document(sol)
    if doc is None:
        return None
    figures = reports / "figures"
    write_unless_only_timing_changed(reports / "gaits" / f"gait{gait}_v{sol.speed:.2f}.json", doc)
    plot_stick_diagram(DEFAULT_ROBOT, doc, figures / f"stick_gait{gait}.png")
    plot_foot_orientations(doc, figures / f"feet_gait{gait}.png")
    plot_torques(doc, figures / f"torques_gait{gait}.png")
    return doc


def _solution_document(sol) -> dict | None:
    """The gait document of a feasible solve, or None."""
    if sol is None or not sol.result.feasible:
        return None
    problem = GaitProblem(DEFAULT_ROBOT, sol.gait, sol.speed, options=sol.result.options)
    return gait_document(problem, sol.result)


def envelope_solution(envelope: dict, feas: dict, gait: int, speed: float, notes: list[str]):
    """The envelope's point of ``gait`` at ``speed`` (or at the fastest feasible grid speed below
    it, said in ``notes``) solved again from itself on the problem it was found with, or None."""
    rows = envelope["gaits"][str(gait)]["speeds"]
    below = [v for v, _ in _points(feas, gait) if v <= speed + 1e-9]
    if not below:
        notes.append(f"Gait {gait} has no feasible point in the envelope at or below {speed} m/s.")
        return None
    key = f"{below[-1]:.2f}"
    if abs(below[-1] - speed) > 1e-9:
        notes.append(f"Gait {gait} has no feasible point in the envelope at {speed} m/s; its "
                     f"figures below are at {key} m/s, the fastest feasible grid speed below it.")
    sol = resolve_row(gait, float(key), rows[key])
    if not sol.result.feasible:
        notes.append(f"Gait {gait}'s envelope point at {key} m/s, solved again from itself, "
                     f"ends {sol.result.status.value}.")
    return sol


def _report_solution(feas: dict, gait: int, speed: float, notes: list[str]):
    """The feasible solve the report shows for ``gait``, or None; a fallback speed is noted."""
    sol = solve_speed(DEFAULT_ROBOT, gait, speed, options=ProblemOptions())
    if sol.result.feasible:
        return sol
    notes.append(f"Gait {gait} has no feasible converged solution at {speed} m/s "
                 f"({sol.result.status.value}; binding {', '.join(sol.result.binding)}).")
    below = [v for v, _ in _points(feas, gait) if v <= speed]
    if below:
        sol = solve_speed(DEFAULT_ROBOT, gait, below[-1], options=ProblemOptions())
        notes.append(f"Its figures below are at {below[-1]:.2f} m/s, the fastest feasible "
                     "grid speed below it.")
    return sol if sol.result.feasible else None


def _cost_vs_speed_section(reports: Path, feas: dict, golden: dict, speed: float) -> list[str]:
    """The report's head and Fig. 8 with the feasible (and validated) ranges, then the validated
    range's own sections, as ``design range`` wrote them. ``feas``: the costs compared with the
    paper's (the envelope's, or the golden table's without one); ``golden``: the golden table,
    with its MuJoCo verdicts where ``validate table`` made them."""
    enveloped = feas is not golden
    source = ("`reports/envelope.json` (the lower envelope, `make envelope`) and "
              "`reports/golden_feasibility.json` (the golden table, `make golden`)" if enveloped
              else "`reports/golden_feasibility.json` (the golden table, `make golden`)")
    ranges = (f"gait 1 {_fmt_range(feas['gaits']['1']['feasible_range'])} (paper 0.22–1.0 m/s), "
              f"gait 2 {_fmt_range(feas['gaits']['2']['feasible_range'])} (paper 0.5–0.94 m/s)")
    cold = (f" From the shipped seeds alone (the golden table, dotted): gait 1 "
            f"{_fmt_range(golden['gaits']['1']['feasible_range'])}, gait 2 "
            f"{_fmt_range(golden['gaits']['2']['feasible_range'])}." if enveloped else "")
    return [
        "# Reproduction report",
        "",
        f"Regenerated by `make report` from {source}",
        f"and solves at {speed} m/s. The paper and the claims compared here: `docs/paper.md`.",
        "",
        "## Cost against speed (Fig. 8)",
        "",
        "![cost vs speed](figures/cost_vs_speed_golden.png)",
        "",
        f"Feasible ranges{' (the envelope)' if enveloped else ''}: {ranges}, on the grid "
        f"{feas['grid']['start']}:{feas['grid']['stop']}:{feas['grid']['step']} m/s.{cold}",
        "",
        *([f"Validated in MuJoCo (every check passes over {golden['validation_steps']} steps; the "
           f"golden table's points): gait 1 {_fmt_range(golden['gaits']['1'].get('validated_range'))}, "
           f"gait 2 {_fmt_range(golden['gaits']['2'].get('validated_range'))}. The paper reports no "
           "validation; how the validator judges is in `docs/validation.md`.", ""]
          if "validation_steps" in golden else []),
        *[line for path in sorted(reports.glob(RANGE_SECTIONS))
          for line in path.read_text().splitlines()],
    ]


def envelope_section(envelope: dict, claims: list[tuple], cold_claims: list[tuple]) -> list[str]:
    """The report's section on the lower envelope: where it is cheaper than the cold solves,
    which start won there, and the claims whose figures it moved from the golden table's."""
    starts = envelope["starts"]
    fractions = ", ".join(f"{f:g}" for f in starts["profile_fractions"])
    fill = starts["space_filling"]
    lines = [
        "## The lower envelope of the paper's problem",
        "",
        "SLSQP ends at a local optimum near its start, so a cost from one start bounds the "
        "problem's minimum from above and no more. `make envelope` (`optimise envelope`, "
        "`reports/envelope.json`) solves every grid speed from the shipped seeds (the golden "
        "table's cold solve), from the double support fixed at each of the fractions "
        f"{fractions} of the step time (walked out from the cold point's own), from the paper's "
        f"double support at its shape speed, from {fill['starts']} space-filling starts "
        f"(scrambled Halton, seed {fill['seed']}, each entry within {fill['radius']:g} of its "
        "block's scale of the shipped seed), along the continuations of both directions on the "
        + " and ".join(f"{step:g}" for step in starts.get("continuation_steps", ()))
        + " m/s grids (the study's and the sweep's) and from each neighbour's best point in an "
        "upward and a downward pass, and keeps the cheapest feasible point. A point found with its "
        "double support fixed is a feasible point of the paper's problem, not a stationary one: "
        "where the cost still falls as the double support shortens, the cost shown is the "
        "lowest found. `tests/test_envelope.py` re-evaluates every point on the paper's problem "
        "and fails if any feasible point the project holds (the golden table, the sweep, the "
        "paper's shapes, the study's Table IV row) is cheaper by more than 0.1 %.",
        "",
        f"The speeds where the envelope is cheaper than the cold solve by more than "
        f"{100 * ENVELOPE_TOLERANCE:g} %, or feasible where it is not:",
        "",
        "| gait | speed (m/s) | cold solve | envelope | change | T_DS (s) | won by |",
        "|---|---|---|---|---|---|---|",
    ]
    for gait, entry in sorted(envelope["gaits"].items()):
        for key, row in entry["speeds"].items():
            cold = row["candidates"][0]
            if not row["feasible"] or (cold[1] == "feasible"
                                       and row["cost"] >= cold[2] * (1.0 - ENVELOPE_TOLERANCE)):
                continue
            before = f"{cold[2]:.1f}" if cold[1] == "feasible" else cold[1].replace("_", " ")
            change = f"{100 * (row['cost'] / cold[2] - 1):+.1f} %" if cold[1] == "feasible" else "-"
            lines.append(f"| {gait} | {key} | {before} | {row['cost']:.1f} | {change} | "
                         f"{row['t_ds']:.4f} | {row['start']} |")
    moved = [(new[0], old[2], new[2]) for new, old in zip(claims, cold_claims, strict=False)
             if new[0] == old[0] and new[2] != old[2]]
    lines += ["", "Claims whose figures the envelope moved (golden table's cold solves → "
              "envelope):" if moved else "No claim's figures moved from the golden table's.", ""]
    lines += [f"- {name}: {old} → {new}" for name, old, new in moved]
    return lines + [""]


def _reading_cell(row: dict) -> str:
    if row["feasible"]:
        return f"feasible, {row['cost']:.1f}"
    miss = max(0.0, -row["worst_margin"])
    return (f"{row['status'].replace('_', ' ')} ({row['worst_family']} short by {miss:.5f})"
            if miss else f"{row['status'].replace('_', ' ')}")


def readings_section(doc: dict, study: dict | None = None) -> list[str]:
    """The report's section on gait 1's frontier with each reading of the paper flipped
    (``optimise.readings``' document); with the design ``study``, the smallest value of its
    parameter that reaches the paper's frontier."""
    from .readings import frontier

    keys = [speed_key(v) for v in doc["speeds"]]
    lines = [
        f"## Gait {doc['gait']}'s frontier and the paper's readings",
        "",
        f"The paper's gait {doc['gait']} walks to 1.0 m/s; ours stops at {doc['start_speed']:.2f} "
        "m/s. Each reading of the paper that its text admits another of, and that the code has a "
        "switch for, is flipped alone (`python -m optimise.readings`, `reports/readings.json`): "
        f"a continuation from the envelope's point at {doc['start_speed']:.2f} m/s on the flipped "
        "problem, each speed from the last feasible one, then from the shipped seeds. Not flipped "
        "here: the ZMP's reference point and the impulses' friction cone at the landing (no "
        "switch), the knee's limit (the design study above). A shortfall is the smallest scaled "
        "margin on the re-check grid.",
        "",
        "| reading | the paper | ours | flipped to | " + " | ".join(f"{k} m/s" for k in keys)
        + " | feasible to |",
        "|---|---|---|---|" + "---|" * len(keys) + "---|",
    ]
    restoring = []
    for r in doc["readings"]:
        reach = frontier(r)
        if reach is not None and reach >= 1.0 - 1e-9 and r["name"] != "as read":
            restoring.append(r["name"])
        cells = " | ".join(_reading_cell(r["rows"][k]) for k in keys)
        lines.append(f"| {r['name']} | {r['paper']} | {r['ours']} | {r['flipped']} | {cells} | "
                     f"{f'{reach:.2f} m/s' if reach else '-'} |")
    lines += ["", (f"Flipped alone, {', '.join(restoring)} restore{'s' if len(restoring) == 1 else ''} "
                   "the paper's 1.0 m/s." if restoring else
                   "No reading flipped alone restores the paper's 1.0 m/s, so the defaults keep "
                   "the readings of `docs/paper.md`: the difference lies elsewhere (in a reading "
                   "the code has no switch for, or in the starts)."), ""]
    if study is not None and len(study["parameters"]) == 1:
        (param,) = study["parameters"]
        reaching = [c["values"][param["name"]] for c in study["cells"]
                    if (c["gaits"].get(str(doc["gait"]), {}).get("feasible_range") or [0, 0])[1] >= 1.0 - 1e-9]
        name = param["name"]
        paper = parameter_value(DEFAULT_ROBOT, name)
        if reaching:
            lines += [f"The design study above reaches 1.0 m/s for gait {doc['gait']} from "
                      f"{name.replace('_', ' ')} {min(reaching):g} on (Table IV: {paper:g}).", ""]
    return lines


def _split_section(closed: dict, constrained: dict) -> list[str]:
    """The closed-form double-support split's table beside the constrained split's."""
    return [
        "## Double-support torque split: closed form against constrained",
        "",
        "The paper splits the double-support reactions by least squares in closed form",
        "(Eqs. 14-19, 21-26) and then imposes Eq. (29) on the result; its Remark in Section 4.3.2",
        "invites a split that includes the unilateral and friction constraints. `--split",
        "constrained` solves, per sample, the least-squares split subject to the unilateral,",
        "friction and ZMP constraints (exact active-set enumeration of the small problem).",
        "Both tables are cold solves from the shipped seeds on the same grid (`make split-table`",
        "rebuilds the second).",
        "",
        *split_comparison(closed, constrained),
        "",
        "Where the closed-form split already meets Eq. (29) the two are the same problem and",
        "reach the same optimum. Elsewhere the constrained split may shift load between the",
        "feet inside the cones, which changes the problem and the local optimum SQP reaches",
        "(the table gives the range of the change). A speed where only one split is",
        "feasible is a cold solve that ended `not_converged` or infeasible there",
        "(statuses in the two tables), so a frontier read off one table alone can be off",
        "by one grid step. The constrained split's solves take about three times as long.",
        "",
    ]


def _gait_section(gait: int, doc: dict) -> list[str]:
    """One gait's solve at the report's speed: its numbers and Figs. 9-14."""
    return [
        f"## Gait {gait} at {doc['speed']:.2f} m/s (Figs. {9 if gait == 1 else 10}, "
        f"{11 if gait == 1 else 13}, {12 if gait == 1 else 14})",
        "",
        f"Cost {doc['cost']:.1f} N²·m·s, step length {doc['step_length']:.3f} m, step time "
        f"{doc['step_time']:.3f} s, T_DS {doc['t_ds']:.3f} s, T_SS {doc['t_ss']:.3f} s.",
        "",
        f"![stick diagram](figures/stick_gait{gait}.png)",
        f"![foot orientations](figures/feet_gait{gait}.png)",
        f"![torques](figures/torques_gait{gait}.png)",
        "",
    ]


_REAR_TOE_SECTION = [
    "## The rear toe's impulse at the landing",
    "",
    "At both gaits' landing, the old stance foot turns into a toe contact. During the impulse",
    "the finite joint torques do nothing, so the nearly massless rear foot is a link hinged at",
    "its ankle and pinned at its toe, and the toe's impulse passes (almost) through the ankle:",
    "along the toe-ankle line, atan(H_f / (L_f - l_f)) = 26.6° above the horizontal, i.e.",
    "|i_x / i_y| ≈ 2, far outside the μ = 0.7 friction cone of Eq. (30). With every impulse",
    "constraint of Eq. (30), a linear programme over 3000 random landing configurations finds",
    "no landing velocity other than zero that satisfies them all. So Eq. (30) holds only where",
    "the rear toe's impulse vanishes: the optimiser drives the landing velocity to (nearly)",
    "zero, which is the paper's own observation that \"the velocity of the landing foot is",
    "small\". We keep Eq. (30) and accept impulses below `IMPULSE_TOLERANCE` = 1e-3 N·s",
    "(a 2e-5 m/s change of the robot's velocity) as zero; without that tolerance SQP cannot",
    "converge to the degenerate corner where all impulse constraints are active at once.",
    "",
]

_LANDING_SECTION = [
    "## Landing",
    "",
    "The paper notes that the landing foot's velocity just before impact is small. Ours is",
    "small vertically but not horizontally: the optimum swings the foot forward fast and lets",
    "the inelastic impact of Eqs. (4)-(5) stop it, which costs kinetic energy but no torque,",
    "and the sthenic criterion counts only torque. Eq. (30) holds for the landing foot's",
    "impulse (it is mostly vertical). Whether such a landing survives soft contact is exactly",
    "what the MuJoCo validator checks.",
    "",
]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m optimise.reproduction",
                                     description="Rebuild reports/README.md.")
    parser.add_argument("--reports", type=Path, default=Path("reports"))
    args = parser.parse_args(argv)
    if not (args.reports / GOLDEN_TABLE).is_file():
        print(f"reproduction: error: {args.reports / GOLDEN_TABLE} not found: run "
              "`make golden` first", file=sys.stderr)
        return 2
    print(f"wrote {build_report(args.reports)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
