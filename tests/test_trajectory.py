"""Decision-vector layout and the step it describes, from the nominal walk (no solve)."""

import numpy as np
import pytest

from optimise import kinematics
from optimise.impact import relabel
from optimise.layout import GaitLayout
from optimise.nominal import nominal_parameters
from optimise.parameters import DEFAULT_ROBOT
from optimise.trajectory import build_trajectory, reknot

ROBOT = DEFAULT_ROBOT
S_DS, S_SS = np.linspace(0, 1, 9), np.linspace(0, 1, 21)


@pytest.mark.parametrize("gait,n_ss,n_ds,expected", [(1, 4, 2, 31), (2, 3, 3, 32), (1, 5, 3, 41), (2, 4, 4, 43)])
def test_parameter_counts_follow_tables_ii_and_iii(gait, n_ss, n_ds, expected):
    layout = GaitLayout.for_gait(gait, n_ss=n_ss, n_ds=n_ds)
    assert layout.n_params == expected
    formula = (4 if gait == 1 else 5) * n_ds + 6 * n_ss - 1
    assert layout.n_params == formula
    assert len(layout.entry_names) == expected
    assert layout.describe().count("\n") == expected


@pytest.mark.parametrize("gait", [1, 2])
def test_pack_unpack_round_trip(gait):
    layout = GaitLayout.for_gait(gait)
    rng = np.random.default_rng(gait)
    params = rng.normal(size=(3, layout.n_params))
    blocks = layout.unpack(params)
    assert np.array_equal(layout.pack(blocks), params)
    assert sum(b.shape[-1] for b in blocks.values()) == layout.n_params
    with pytest.raises(ValueError, match="must have 31 entries"):
        GaitLayout.for_gait(1).unpack(np.zeros(30))
    with pytest.raises(ValueError, match="blocks missing"):
        layout.pack({"step_length": [0.4]})


def test_bad_layouts_rejected():
    with pytest.raises(ValueError, match="gait must be 1 or 2"):
        GaitLayout.for_gait(3)
    with pytest.raises(ValueError, match="knot counts must be at least 2"):
        GaitLayout.for_gait(1, n_ss=1)


@pytest.fixture(scope="module", params=[1, 2])
def step(request):
    gait = request.param
    layout = GaitLayout.for_gait(gait)
    params = nominal_parameters(ROBOT, layout, 0.6)
    return gait, build_trajectory(ROBOT, layout, params, 0.6, S_DS, S_SS)


def test_contacts_hold_in_every_phase(step):
    gait, tr = step
    pos = lambda q, p: kinematics.point_position(ROBOT, q, p)  # noqa: E731
    # Foot 1's heel never moves and sits at (-l_f, 0); in SS foot 1 is flat.
    for q in (tr.ds.q, tr.ss.q):
        assert np.allclose(pos(q, "heel1"), [-ROBOT.heel_behind_ankle, 0.0], atol=1e-12)
    assert np.allclose(tr.ss.q[:, kinematics.QF1], 0, atol=1e-12)
    # Foot 2's toe is fixed through double support, where the last step's stance foot left it.
    assert np.allclose(pos(tr.ds.q, "toe2"), pos(tr.start_q, "toe2"), atol=1e-12)
    # Velocities and accelerations of the contacts vanish (Eq. 2).
    contacts = [(1, "flat"), (2, "toe")] if gait == 1 else [(1, "heel"), (2, "toe")]
    for foot, kind in contacts:
        j = kinematics.contact_jacobian(ROBOT, tr.ds.q, foot, kind)
        assert np.max(np.abs(np.einsum("nij,nj->ni", j, tr.ds.dq))) < 1e-10
        acc = np.einsum("nij,nj->ni", j, tr.ds.ddq) + kinematics.contact_jdot_qdot(ROBOT, tr.ds.q, tr.ds.dq, foot, kind)
        assert np.max(np.abs(acc)) < 1e-8


def test_rates_are_time_derivatives_of_positions(step):
    _, tr = step
    for motion, times in ((tr.ds, tr.times_ds), (tr.ss, tr.times_ss)):
        dt = np.diff(times)
        mid_rate = np.diff(motion.q, axis=0) / dt[:, None]
        avg = 0.5 * (motion.dq[1:] + motion.dq[:-1])
        assert np.max(np.abs(mid_rate - avg)) < 2e-2 * max(1.0, np.max(np.abs(motion.dq)))
        mid_acc = np.diff(motion.dq, axis=0) / dt[:, None]
        avg_acc = 0.5 * (motion.ddq[1:] + motion.ddq[:-1])
        assert np.max(np.abs(mid_acc - avg_acc)) < 5e-2 * max(1.0, np.max(np.abs(motion.ddq)))


def test_phases_join_and_the_step_is_periodic(step):
    gait, tr = step
    assert np.allclose(tr.ds.q[-1], tr.ss.q[0], atol=1e-12)
    if gait == 1:
        assert np.allclose(tr.ds.dq[-1], tr.ss.dq[0], atol=1e-10)  # no impact at toe-off
    else:
        assert np.allclose(tr.forefoot.dq_plus, tr.ss.dq[0], atol=1e-10)
    assert np.allclose(tr.ss.q[-1], tr.landing_q, atol=1e-12)
    q_next, _ = relabel(ROBOT, tr.ss.q[-1], tr.ss.dq[-1])
    assert np.allclose(q_next, tr.ds.q[0], atol=1e-12)
    assert np.allclose(tr.landing.dq_plus, tr.ds.dq[0], atol=1e-10)
    # The hip advances one step length per step: the speed is the true mean hip speed.
    advance = tr.ss.q[-1, kinematics.X] - tr.ds.q[0, kinematics.X]
    assert advance == pytest.approx(float(tr.step_length), abs=1e-12)
    assert advance / float(tr.step_time) == pytest.approx(0.6, abs=1e-12)


#: rad: how far a cubic spline on other knots strays from the old one between its knots, for a
#: converged step (interpolation error: a few milliradians on the shipped seeds).
REKNOT_ANGLE_TOLERANCE = 5e-3
#: relative: the cost (torques squared) of the re-knotted step against the old one's; the
#: accelerations change with the interpolation, by about 1 % on the shipped seeds.
REKNOT_COST_TOLERANCE = 0.015


def _seed_step(gait):
    from optimise.seeds import load_seeds

    layout = GaitLayout.for_gait(gait)
    return layout, load_seeds(layout)[0.6]


def test_a_step_on_a_superset_of_its_knots_is_the_same_step():
    # Gait 2's 3 knots per phase (s = 0, 1/2, 1) are among 5 (s = k/4): knot insertion, so the
    # cubic splines on 5 knots reproduce the old ones exactly, accelerations included.
    from optimise.problem import GaitProblem

    old, params = _seed_step(2)
    new = GaitLayout.for_gait(2, n_ss=5, n_ds=5)
    moved = reknot(ROBOT, old, params, 0.6, new)
    assert moved.shape == (new.n_params,)
    s = np.linspace(0, 1, 101)
    a, b = (build_trajectory(ROBOT, lay, p, 0.6, s, s) for lay, p in ((old, params), (new, moved)))
    for phase in ("ds", "ss"):
        for field in ("q", "dq", "ddq"):
            np.testing.assert_allclose(getattr(getattr(b, phase), field),
                                       getattr(getattr(a, phase), field), atol=1e-9)
    costs = [float(GaitProblem(ROBOT, 2, 0.6, layout=lay).evaluate(p).cost)
             for lay, p in ((old, params), (new, moved))]
    assert costs[1] == pytest.approx(costs[0], rel=1e-9)


@pytest.mark.parametrize("gait,n_ss,n_ds", [(1, 6, 3), (1, 5, 2), (2, 3, 4)])
def test_a_step_on_other_knots_passes_through_the_old_one_at_them(gait, n_ss, n_ds):
    from optimise.phases import DOUBLE_SUPPORT, SINGLE_SUPPORT
    from optimise.problem import GaitProblem

    old, params = _seed_step(gait)
    new = GaitLayout.for_gait(gait, n_ss=n_ss, n_ds=n_ds)
    moved = reknot(ROBOT, old, params, 0.6, new)
    # At the new knots, the independent coordinates are the old step's.
    knots_ds, knots_ss = np.linspace(0, 1, n_ds), np.linspace(0, 1, n_ss)
    a, b = (build_trajectory(ROBOT, lay, p, 0.6, knots_ds, knots_ss)
            for lay, p in ((old, params), (new, moved)))
    ds_ind, ss_ind = list(DOUBLE_SUPPORT[gait].independent), list(SINGLE_SUPPORT.independent)
    np.testing.assert_allclose(b.ds.q[:, ds_ind], a.ds.q[:, ds_ind], atol=1e-12)
    np.testing.assert_allclose(b.ss.q[:, ss_ind], a.ss.q[:, ss_ind], atol=1e-12)
    # The ends and their rates (landing, impacts, phase joins) are the same quantities.
    for phase in ("ds", "ss"):
        for end in (0, -1):
            np.testing.assert_allclose(getattr(b, phase).dq[end], getattr(a, phase).dq[end],
                                       atol=1e-9)
    assert b.step_time == pytest.approx(a.step_time) and b.t_ds == pytest.approx(a.t_ds)
    # Between them, the interpolation error only.
    s = np.linspace(0, 1, 201)
    a, b = (build_trajectory(ROBOT, lay, p, 0.6, s, s) for lay, p in ((old, params), (new, moved)))
    assert np.max(np.abs(b.ss.q - a.ss.q)) < REKNOT_ANGLE_TOLERANCE
    assert np.max(np.abs(b.ds.q - a.ds.q)) < REKNOT_ANGLE_TOLERANCE
    costs = [float(GaitProblem(ROBOT, gait, 0.6, layout=lay).evaluate(p).cost)
             for lay, p in ((old, params), (new, moved))]
    assert costs[1] == pytest.approx(costs[0], rel=REKNOT_COST_TOLERANCE)


def test_reknotting_onto_its_own_layout_gives_the_same_p_and_another_gait_is_refused():
    old, params = _seed_step(1)
    np.testing.assert_allclose(reknot(ROBOT, old, params, 0.6, old), params, atol=1e-12)
    with pytest.raises(ValueError, match="cannot move a gait 1 P onto a gait 2 layout"):
        reknot(ROBOT, old, params, 0.6, GaitLayout.for_gait(2))
