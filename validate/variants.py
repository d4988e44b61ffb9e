"""Gait documents made to fail, for showing that each check can fail (tests, demonstrations).

Each function takes a decoded gait document (``json.load`` of a gait file) and returns a new,
still well-formed ``biped-gait/1`` document (the input is not modified):

- ``shift_liftoff(doc, shift)``: the planned DS/SS boundary (liftoff, and gait 2's forefoot
  impact) moved by about ``shift`` seconds while the motion and torques stay as they were;
- ``relabel_gait(doc, gait)``: the same samples declared as the other gait;
- ``mark_infeasible(doc)``: ``"feasible": false``.

The other two failure cases are replay options, not documents: ``ReplayOptions(friction=...)``
(low friction on floor and feet) and ``ReplayOptions(feedforward=False)``.
"""

from __future__ import annotations

import copy

import numpy as np

_PER_SAMPLE = ("t", "phase", "q", "dq", "ddq", "torque", "grf1", "grf2", "contact1", "contact2")


def shift_liftoff(doc: dict, shift: float) -> dict:
    """Move the planned liftoff ``t_ds`` to the sample nearest ``t_ds + shift`` (s).

    The samples keep their values; only their phase and contact labels change on the moved
    stretch (the boundary sample is duplicated, the old duplicate dropped), and ``t_ds``,
    ``t_ss`` and gait 2's forefoot impact time follow. Returns the new document.
    """
    out = copy.deepcopy(doc)
    s = out["samples"]
    t = np.array(s["t"])
    k = s["phase"].index("ss")            # first SS sample; k - 1 is the DS copy of the boundary
    keep = [i for i in range(len(t)) if i != k]  # drop the SS copy of the old boundary
    rows = {key: [s[key][i] for i in keep] for key in _PER_SAMPLE}
    t_new = np.array(rows["t"])
    b = int(np.argmin(np.abs(t_new - (doc["t_ds"] + shift))))
    if b in (0, len(t_new) - 1):
        raise ValueError(f"shift {shift} s moves the liftoff outside the step")
    t_b = float(t_new[b])
    front_ds = doc["samples"]["contact1"][0]
    n = len(t_new)
    for i in range(n):
        ds = i <= b
        rows["phase"][i] = "ds" if ds else "ss"
        rows["contact1"][i] = front_ds if ds else "flat"
        rows["contact2"][i] = "toe" if ds else "none"
    # Duplicate the new boundary: last DS sample and first SS sample.
    for key in _PER_SAMPLE:
        rows[key].insert(b + 1, copy.deepcopy(rows[key][b]))
    rows["phase"][b + 1], rows["contact1"][b + 1], rows["contact2"][b + 1] = "ss", "flat", "none"
    rows["grf2"][b + 1] = [0.0, 0.0, 0.0]
    out["samples"] = rows
    out["t_ds"] = t_b
    out["t_ss"] = doc["step_time"] - t_b
    for impact in out["impacts"]:
        if impact["kind"] == "forefoot":
            impact["t"] = t_b
    return out


def relabel_gait(doc: dict, gait: int) -> dict:
    """The document declared as ``gait`` (its samples and impacts made to fit the schema)."""
    out = copy.deepcopy(doc)
    out["gait"] = gait
    landing = next(i for i in out["impacts"] if i["kind"] in ("flat", "heel"))
    landing = dict(landing, kind="flat" if gait == 1 else "heel")
    impacts = [landing]
    if gait == 2:
        zero = [0.0, 0.0, 0.0]
        impacts.insert(0, {"t": out["t_ds"], "kind": "forefoot", "dq_minus": landing["dq_minus"],
                           "dq_plus": landing["dq_minus"], "impulse1": zero, "impulse2": zero})
    out["impacts"] = impacts
    return out


def mark_infeasible(doc: dict) -> dict:
    out = copy.deepcopy(doc)
    out["feasible"] = False
    return out
