"""The robust profile's design margins hold in the gait file the optimiser writes: checked on the
file's own contact forces, sample by sample, with the margins' definitions written out here."""

import json

import numpy as np

from optimise.kinematics import point_position
from optimise.parameters import DEFAULT_ROBOT
from optimise.problem import ROBUST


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


def test_robust_plan_keeps_friction_with_its_load_reserve(robust_gait1_path):
    doc = json.loads(robust_gait1_path.read_text())
    assert doc["solver"]["design_margins"]["friction_load_reserve"] == ROBUST.friction_load_reserve == 0.02
    # The solve grid holds the margin exactly; the file's finer grid to within half a newton.
    assert _friction_slack(doc, margin=ROBUST.friction_margin,
                           reserve=ROBUST.friction_load_reserve) > -0.5


def test_paper_plan_does_not_keep_that_reserve(optimised_gaits):
    doc = json.loads((optimised_gaits / "gait1_v0.500.json").read_text())
    # The paper's rear toe uses the whole friction cone on 13 N: far outside the robust margins.
    assert _friction_slack(doc, margin=0.0, reserve=0.0) > -1e-3 * 440
    assert _friction_slack(doc, margin=ROBUST.friction_margin,
                           reserve=ROBUST.friction_load_reserve) < -5.0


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


def test_robust_landings_arrive_under_their_limits(robust_gait1_path, robust_gait2_path):
    flat = _landing_speed(json.loads(robust_gait1_path.read_text()), "sole2")
    heel = _landing_speed(json.loads(robust_gait2_path.read_text()), "heel2")
    assert ROBUST.max_landing_speed == 0.2 and ROBUST.heel_landing_speed == 0.4
    # The solve grid holds the limits; the file's finer samples differentiate to within 1 cm/s.
    assert np.all(flat <= ROBUST.max_landing_speed + 0.01), flat
    assert np.all(heel <= ROBUST.heel_landing_speed + 0.01), heel
    # Gait 2's heel uses its looser limit: it lands faster than gait 1's flat limit allows.
    assert np.max(heel) > ROBUST.max_landing_speed
