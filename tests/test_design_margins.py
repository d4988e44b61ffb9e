"""The walkable profile's design margins hold in the designed gait files: checked on each file's
own contact forces and landing, sample by sample, with the margins' definitions written out here
and the values the file records (``solver.design_margins``)."""

import numpy as np

from gaitspec.atomic import read_json
from optimise.kinematics import point_position
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import WALKABLE


def _friction_slack(doc, *, margin, reserve):
    """Least of mu (1 - margin) (r_y - reserve W) - |r_x| over every loaded contact sample, N."""
    weight = DEFAULT_ROBOT.total_mass * DEFAULT_ROBOT.gravity
    mu = DEFAULT_ROBOT.friction * (1.0 - margin)
    slack = []
    for key in ("grf1", "grf2"):
        f = np.asarray(doc["samples"][key], dtype=float)  # (n, 3): r_x, r_y, M
        loaded = f[:, 1] > 0.0
        slack.append(mu * (f[loaded, 1] - reserve * weight) - np.abs(f[loaded, 0]))
    return float(np.min(np.concatenate(slack)))


def test_the_walkable_plan_keeps_friction_with_its_load_reserve(walkable_gait1_path):
    doc = read_json(walkable_gait1_path)
    margins = doc["solver"]["design_margins"]
    assert margins["friction_load_reserve"] == WALKABLE.friction_load_reserve == 0.02
    # The solve grid holds the margin exactly; the file's finer grid to within half a newton.
    assert _friction_slack(doc, margin=margins["friction_margin"],
                           reserve=margins["friction_load_reserve"]) > -0.5


def test_the_paper_plan_does_not_keep_that_reserve(gait1_path):
    doc = read_json(gait1_path)
    # The paper's rear toe uses the whole friction cone on 13 N: far outside the walkable margins.
    assert _friction_slack(doc, margin=0.0, reserve=0.0) > -1e-3 * 440
    assert _friction_slack(doc, margin=WALKABLE.friction_margin,
                           reserve=WALKABLE.friction_load_reserve) < -5.0


def _landing_speed(doc, point):
    """Each velocity component of ``point`` at the end of single support, from a one-sided
    difference of its positions over the file's last samples (m/s), shape (2,)."""
    t = np.asarray(doc["samples"]["t"], dtype=float)
    q = np.asarray(doc["samples"]["q"], dtype=float)
    p = point_position(DEFAULT_ROBOT, q[-3:], point)  # (3, 2)
    h1, h2 = t[-1] - t[-2], t[-2] - t[-3]
    # Second-order backward difference on a possibly uneven grid.
    v = (p[-1] * (2 * h1 + h2) / (h1 * (h1 + h2)) - p[-2] * (h1 + h2) / (h1 * h2)
         + p[-3] * h1 / (h2 * (h1 + h2)))
    return np.abs(v)


def test_the_walkable_landings_arrive_under_their_limits(walkable_gait1_path, walkable_gait2_path):
    flat_doc, heel_doc = read_json(walkable_gait1_path), read_json(walkable_gait2_path)
    flat_limit = flat_doc["solver"]["design_margins"]["max_landing_speed"]
    heel_limit = heel_doc["solver"]["design_margins"]["heel_landing_speed"]
    flat = _landing_speed(flat_doc, "sole2")
    heel = _landing_speed(heel_doc, "heel2")
    # The solve grid holds the limits; the file's finer samples differentiate to within 1 cm/s.
    assert np.all(flat <= flat_limit + 0.01), flat
    assert np.all(heel <= heel_limit + 0.01), heel
    # Gait 2's heel has its own, looser limit in the profile: it lands faster than the profile's
    # flat limit allows (a designed gait 1 may have had its own limit lifted with its descent).
    assert WALKABLE.heel_landing_speed > WALKABLE.max_landing_speed
    assert np.max(heel) > WALKABLE.max_landing_speed
