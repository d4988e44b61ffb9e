"""optimise.problem: the sign and the scale of every constraint family, on hand-made violations.

Each test takes a shipped seed (a feasible plan), makes one thing violate its limit by a known
amount (torques scaled up, reactions bent outside the friction cone, a limit lowered, a margin
raised) and checks that the family goes negative by exactly the amount its documented scaling
says, while a feasible plan keeps every family at or above zero.
"""

import dataclasses

import numpy as np
import pytest

from optimise import problem as problem_module
from optimise.kinematics import joint_angles, joint_rates, point_position
from optimise.layout import GaitLayout
from optimise.parameters import DEFAULT_ROBOT as ROBOT
from optimise.parameters import ActuatorLimits
from optimise.problem import (
    ANGLE_SCALE,
    FAMILIES,
    HEIGHT_SCALE,
    MOMENT_ARM_SCALE,
    NORMAL_FORCE_FLOOR,
    PAPER,
    TIME_SCALE,
    GaitProblem,
    ProblemOptions,
)
from optimise.seeds import load_seeds

SPEED = 0.5
WEIGHT = ROBOT.total_mass * ROBOT.gravity
FEASIBLE = -1e-4  # scaled: what the solver's verdict allows (solver.FEASIBILITY_TOL)


def _seed(gait):
    seeds = load_seeds(GaitLayout.for_gait(gait))
    return seeds[min(seeds, key=lambda v: abs(v - SPEED))]


@pytest.fixture(scope="module", params=[1, 2])
def plan(request):
    gait = request.param
    problem = GaitProblem(ROBOT, gait, SPEED, options=PAPER)
    params = _seed(gait)
    return problem, params, problem.evaluate(params)


def _with(problem, **changes):
    return problem.with_options(dataclasses.replace(problem.options, **changes))


def test_every_family_is_present_and_the_seed_meets_it(plan):
    problem, _, ev = plan
    assert set(ev.constraints) == set(FAMILIES)
    worst = ev.worst()
    assert all(worst[f] >= FEASIBLE for f in FAMILIES if f != "clearance"), worst
    assert np.isfinite(ev.cost) and ev.cost > 0


def test_torque_is_one_minus_torque_over_limit(plan):
    problem, params, ev = plan
    tau = np.concatenate([ev.torques_ds, ev.torques_ss])
    worst_ratio = np.max(np.abs(tau) / ROBOT.limits.torque)
    # Half the Table IV limits: the torque family's worst entry is 1 - 2 |tau|/tau_max.
    half = dataclasses.replace(ROBOT, limits=ActuatorLimits(
        hip_torque=ROBOT.limits.hip_torque / 2, knee_torque=ROBOT.limits.knee_torque / 2,
        ankle_torque=ROBOT.limits.ankle_torque / 2))
    weak = GaitProblem(half, problem.gait, SPEED, options=problem.options).evaluate(params)
    assert weak.worst()["torque"] == pytest.approx(1 - 2 * worst_ratio, abs=1e-9)
    assert weak.worst()["torque"] < 0
    # A torque margin is the same limit scaled down.
    margin = _with(problem, torque_margin=0.5).evaluate(params)
    assert margin.worst()["torque"] == pytest.approx(1 - 2 * worst_ratio, abs=1e-9)


def test_the_double_support_reserve_lowers_only_the_double_support_limits(plan):
    problem, params, ev = plan
    limit = ROBOT.limits.torque
    base = _with(problem, torque_margin=0.1).evaluate(params).constraints["torque"]
    both = _with(problem, torque_margin=0.1, ds_torque_margin=0.2).evaluate(params).constraints["torque"]
    n_ds = 2 * ev.torques_ds.size  # each sample and joint: the upper and the lower bound
    # Single support keeps the 10 % reserve; double support plans with 1 - 0.1 - 0.2 of the limit.
    assert np.array_equal(both[n_ds:], base[n_ds:])
    ratio = ev.torques_ds / (0.7 * limit)                    # (samples, 6)
    expected = np.concatenate([1 - ratio, 1 + ratio], -1)    # per sample: upper bounds, lower
    assert np.allclose(both[:n_ds], expected.reshape(-1), atol=1e-12)


def test_the_lift_off_reserve_lowers_single_supports_first_limits_and_fades(plan):
    from optimise.problem import LIFTOFF_TRANSIENT

    problem, params, ev = plan
    limit = ROBOT.limits.torque
    base = _with(problem, torque_margin=0.1).evaluate(params).constraints["torque"]
    both = _with(problem, torque_margin=0.1, liftoff_torque_margin=0.2).evaluate(params)
    n_ds = 2 * ev.torques_ds.size
    assert np.array_equal(both.constraints["torque"][:n_ds], base[:n_ds])  # double support alone
    # Each single-support sample plans with 1 - 0.1 - 0.2 w of each limit, w = 1 for the first
    # 0.12 s after lift-off, 0 from 0.16 s, linear between (written out here by hand).
    full, gone = LIFTOFF_TRANSIENT
    since = ev.trajectory.times_ss - ev.trajectory.t_ds
    share = np.array([1.0 if t <= full else 0.0 if t >= gone else (gone - t) / (gone - full)
                      for t in since])
    assert share[0] == 1.0 and share[-1] == 0.0
    ratio = ev.torques_ss / ((0.9 - 0.2 * share[:, None]) * limit)
    expected = np.concatenate([1 - ratio, 1 + ratio], -1)
    assert np.allclose(both.constraints["torque"][n_ds:], expected.reshape(-1), atol=1e-12)


def test_the_lift_off_load_cap_bounds_only_the_rear_foot_at_its_planned_lift_off(plan):
    problem, params, ev = plan
    base = ev.constraints["unilateral"]
    rear_at_liftoff = ev.grf2_ds[-1, 1] / WEIGHT
    assert rear_at_liftoff > 0.05  # the seed lifts its rear foot under load
    capped = _with(problem, max_liftoff_load=0.05).evaluate(params).constraints["unilateral"]
    # One entry more, 0.05 less the rear foot's load there, in weights; the others unchanged.
    expected = np.append(base, 0.05 - rear_at_liftoff)
    assert np.allclose(np.sort(capped), np.sort(expected), atol=1e-12)
    assert capped.min() < FEASIBLE
    # Off (the default): no entry.
    assert problem.options.max_liftoff_load == float("inf")


def test_velocity_and_power_are_one_minus_value_over_limit(plan):
    problem, params, ev = plan
    tr = ev.trajectory
    rates = np.concatenate([joint_rates(tr.ds.dq), joint_rates(tr.ss.dq)])
    tau = np.concatenate([ev.torques_ds, ev.torques_ss])
    lim = ROBOT.limits
    slow = dataclasses.replace(ROBOT, limits=dataclasses.replace(
        lim, hip_velocity=lim.hip_velocity / 4, knee_velocity=lim.knee_velocity / 4,
        ankle_velocity=lim.ankle_velocity / 4, hip_power=lim.hip_power / 4,
        knee_power=lim.knee_power / 4, ankle_power=lim.ankle_power / 4))
    weak = GaitProblem(slow, problem.gait, SPEED, options=problem.options).evaluate(params).worst()
    assert weak["velocity"] == pytest.approx(1 - 4 * np.max(np.abs(rates) / lim.velocity), abs=1e-9)
    assert weak["power"] == pytest.approx(1 - 4 * np.max(np.abs(tau * rates) / lim.power), abs=1e-9)
    assert weak["velocity"] < ev.worst()["velocity"] and weak["power"] < ev.worst()["power"]


def _bent_reactions(monkeypatch, change):
    """Make problem.evaluate see the single-support reactions of foot 1 changed by ``change``."""
    original = problem_module.single_support

    def bent(robot, q, dq, ddq):
        tau, r1 = original(robot, q, dq, ddq)
        return tau, change(r1.copy())

    monkeypatch.setattr(problem_module, "single_support", bent)


def test_unilateral_is_normal_force_over_weight(plan, monkeypatch):
    problem, params, ev = plan

    def lifted(r1):
        r1[..., 1] = -0.5 * WEIGHT  # the ground pulling the foot down with half the weight
        return r1

    _bent_reactions(monkeypatch, lifted)
    assert problem.evaluate(params).worst()["unilateral"] == pytest.approx(-0.5 - NORMAL_FORCE_FLOOR, abs=1e-12)


def test_friction_is_cone_distance_over_weight(plan, monkeypatch):
    problem, params, ev = plan
    r_y = ev.grf1_ss[..., 1]

    def sliding(r1):
        r1[..., 0] = 2 * ROBOT.friction * r1[..., 1]  # twice the cone's tangential force
        return r1

    _bent_reactions(monkeypatch, sliding)
    # mu r_y - r_x = -mu r_y, scaled by the weight.
    expected = -ROBOT.friction * np.max(r_y) / WEIGHT
    assert problem.evaluate(params).worst()["friction"] == pytest.approx(expected, rel=1e-9)
    # The load reserve: friction must hold with r_y smaller by reserve * W.
    monkeypatch.undo()
    reserve = _with(problem, friction_load_reserve=1.0).evaluate(params).worst()["friction"]
    assert reserve < -0.5


def test_zmp_is_distance_beyond_the_sole_over_a_tenth_of_a_metre_of_weight(plan, monkeypatch):
    problem, params, ev = plan
    r_y = ev.grf1_ss[..., 1]
    toe = ROBOT.toe_ahead_of_ankle

    def tipping(r1):
        r1[..., 2] = (toe + 0.05) * r1[..., 1]  # centre of pressure 5 cm beyond the toe
        return r1

    _bent_reactions(monkeypatch, tipping)
    expected = -0.05 * np.max(r_y) / (MOMENT_ARM_SCALE * WEIGHT)
    assert problem.evaluate(params).worst()["zmp"] == pytest.approx(expected, rel=1e-9)


def test_clearance_is_height_above_the_profile_in_centimetres(plan):
    problem, params, ev = plan
    c = 0.5  # a clearance no swing foot can keep
    worst = _with(problem, swing_clearance=c).evaluate(params).constraints["clearance"]
    ss = ev.trajectory.ss
    s = problem.s_ss[1:-1]
    heights = np.concatenate([point_position(ROBOT, ss.q[1:-1], p)[..., 1] for p in ("heel2", "toe2")])
    profile = np.concatenate([c * np.sin(np.pi * s)] * 2)
    assert np.min(worst) == pytest.approx(np.min((heights - profile) / HEIGHT_SCALE), abs=1e-9)
    assert np.min(worst) < -30


def test_landing_speed_is_two_sided_over_the_limit(plan):
    problem, params, ev = plan
    limit = 1e-3  # m/s: slower than any landing
    worst = _with(problem, max_landing_speed=limit, heel_landing_speed=limit).evaluate(params)
    assert worst.worst()["clearance"] < -1.0
    assert ev.worst()["clearance"] > worst.worst()["clearance"]


def test_landing_descent_is_the_downward_speed_beyond_its_minimum(plan):
    problem, params, _ = plan
    point = "sole2" if problem.gait == 1 else "heel2"
    # The landing contact's vertical speed from its heights over the last solve samples of
    # single support (a second-order backward difference: other expressions than the code's
    # Jacobian), on a grid fine enough for 2 mm/s.
    fine = _with(problem, n_ss_samples=401).evaluate(params).trajectory
    t = np.asarray(fine.times_ss)[-3:]
    y = point_position(ROBOT, fine.ss.q[-3:], point)[:, 1]
    h = t[-1] - t[-2]
    v_y = (3 * y[-1] - 4 * y[-2] + y[-3]) / (2 * h)
    assert v_y < 0  # it comes down
    demand = 5.0  # m/s: faster than any landing, with no landing limit to cap it
    worst = _with(problem, min_landing_descent=demand, max_landing_speed=np.inf,
                  heel_landing_speed=None).evaluate(params).worst()["clearance"]
    assert worst == pytest.approx((-v_y - demand) / problem_module.FOOT_SPEED_SCALE, abs=0.02)
    # Capped by the landing limit: asking more than the limit asks the limit.
    capped = _with(problem, min_landing_descent=demand, max_landing_speed=4.0,
                   heel_landing_speed=4.0).evaluate(params).worst()["clearance"]
    assert capped == pytest.approx((-v_y - 4.0) / problem_module.FOOT_SPEED_SCALE, abs=0.02)
    assert capped > worst


def test_knee_is_minus_knee_angle_and_reach_margin(plan):
    problem, params, ev = plan
    tr = ev.trajectory
    knees = np.concatenate([joint_angles(tr.ds.q)[..., [1, 4]], joint_angles(tr.ss.q)[..., [1, 4]]])
    knee_part = -knees.ravel() / ANGLE_SCALE
    assert np.min(ev.constraints["knee"][:knee_part.size]) == pytest.approx(np.min(knee_part), abs=1e-12)
    # A reach margin of a whole leg length: every inverse-kinematics leg is "too straight".
    far = _with(problem, min_reach_margin=ROBOT.leg_reach).evaluate(params).worst()["knee"]
    assert far < -ROBOT.leg_reach / HEIGHT_SCALE * 0.9


def test_timing_is_duration_beyond_its_minimum_over_a_tenth_of_a_second(plan):
    problem, params, ev = plan
    tr = ev.trajectory
    long_ss = _with(problem, min_ss_duration=10.0).evaluate(params).worst()["timing"]
    assert long_ss == pytest.approx((float(tr.t_ss) - 10.0) / TIME_SCALE, abs=1e-9)
    long_ds = _with(problem, min_ds_duration=5.0).evaluate(params).worst()["timing"]
    assert long_ds == pytest.approx((float(tr.t_ds) - 5.0) / TIME_SCALE, abs=1e-9)


def test_the_longest_double_support_adds_one_timing_constraint_only_when_finite(plan):
    problem, params, ev = plan
    t_ds = float(ev.trajectory.t_ds)
    base = ev.constraints["timing"]
    # Off (the default): no entry, every family as it was.
    assert problem.options.max_ds_duration == float("inf")
    for longest in (t_ds + 0.05, 0.001):
        capped = _with(problem, max_ds_duration=longest).evaluate(params).constraints
        assert np.array_equal(capped["timing"][:-1], base)
        assert capped["timing"][-1] == pytest.approx((longest - t_ds) / TIME_SCALE, abs=1e-12)
        assert all(np.array_equal(capped[f], ev.constraints[f]) for f in FAMILIES if f != "timing")
    # A fixed double support: both bounds at the same duration, each side its own entry.
    fixed = _with(problem, min_ds_duration=0.12, max_ds_duration=0.12).evaluate(params)
    assert np.allclose(fixed.constraints["timing"][1:], [(t_ds - 0.12) / TIME_SCALE,
                                                         (0.12 - t_ds) / TIME_SCALE], atol=1e-12)
    with pytest.raises(ValueError, match="max_ds_duration"):
        ProblemOptions(min_ds_duration=0.05, max_ds_duration=0.04)


def test_cost_residuals_square_to_the_cost(plan):
    problem, _, ev = plan
    assert np.sum(problem.cost_residuals(ev) ** 2) == pytest.approx(float(ev.cost), rel=1e-12)


def test_options_are_checked():
    with pytest.raises(ValueError, match="odd"):
        ProblemOptions(n_ss_samples=30)
    with pytest.raises(ValueError, match="split"):
        ProblemOptions(split="magic")
    with pytest.raises(ValueError, match="speed"):
        GaitProblem(ROBOT, 1, -0.5)


def test_the_walkable_problem_solves_double_support_with_the_limit_weighted_split():
    from optimise.problem import PAPER, WALKABLE
    from optimise.torques import double_support

    assert (PAPER.split, WALKABLE.split) == ("closed_form", "limit_weighted")
    for gait in (1, 2):
        problem = GaitProblem(ROBOT, gait, 0.6, options=WALKABLE)
        ev = problem.evaluate(load_seeds(problem.layout)[0.6])
        ds = ev.trajectory.ds
        expected = double_support(ROBOT, ds.q, ds.dq, ds.ddq, gait=gait, split="limit_weighted")[0]
        assert np.allclose(ev.torques_ds, expected, rtol=0, atol=1e-12)


def test_the_docstring_tables_are_the_family_registry():
    """The module docstring's two tables (scales, constraints) list the registered families in
    their order, and the scale table gives each family's registered scale."""
    doc = problem_module.__doc__.splitlines()
    rules = [i for i, line in enumerate(doc) if line.startswith("==========")]
    assert len(rules) == 6   # two tables of three rules each
    scales = [line for line in doc[rules[1] + 1:rules[2]] if line.strip()]
    assert [line.split()[0] for line in scales] == list(FAMILIES)
    registry = {f.name: f.scale for f in problem_module.FAMILY_REGISTRY}
    assert {line[:10].strip(): line[11:].strip() for line in scales} == registry
    constraints = [line.split()[0] for line in doc[rules[4] + 1:rules[5]] if line[:1].strip()]
    assert constraints == list(FAMILIES)
    assert tuple(registry) == FAMILIES


def test_gait_1s_swing_leaves_the_floor_upwards_and_lands_from_above():
    problem = GaitProblem(ROBOT, 1, SPEED, options=PAPER)
    params = _seed(1)
    clearance = problem.evaluate(params).constraints["clearance"]
    # The rear toe leaves at rest: its vertical acceleration from a second difference of its
    # heights over the first fine samples of single support (the family's third-last entry,
    # over FOOT_ACCELERATION_SCALE).
    fine = _with(problem, n_ss_samples=2001).evaluate(params).trajectory
    h = float(fine.times_ss[1] - fine.times_ss[0])
    y = point_position(ROBOT, fine.ss.q[:3], "toe2")[:, 1]
    rise = (y[2] - 2 * y[1] + y[0]) / h**2
    assert clearance[-3] == pytest.approx(rise / problem_module.FOOT_ACCELERATION_SCALE, abs=0.05)
    assert abs(rise) > 0.5  # not a check of two zeros
    # Each point's vertical speed at the landing from its heights over the last samples of a
    # fine single support (a backward difference, not the code's Jacobian): without design
    # margins the clearance family ends with -v_y / FOOT_SPEED_SCALE of each.
    fine = _with(problem, n_ss_samples=401).evaluate(params).trajectory
    t = np.asarray(fine.times_ss)[-3:]
    h = t[-1] - t[-2]
    expected = []
    for point in ("heel2", "toe2"):
        y = point_position(ROBOT, fine.ss.q[-3:], point)[:, 1]
        expected.append(-(3 * y[-1] - 4 * y[-2] + y[-3]) / (2 * h) / problem_module.FOOT_SPEED_SCALE)
    np.testing.assert_allclose(clearance[-2:], expected, rtol=0, atol=0.02)
    assert min(expected) > 0.1  # this seed comes down: the check is not of two zeros


def test_sampled_blocks_are_the_family_entries_they_name(plan):
    """Each per-sample block lies on its phase's grid, and a back-off of it lowers exactly its
    own entries of its family, by exactly the back-off."""
    problem, params, ev = plan
    problem = _with(problem, swing_clearance=0.01, min_normal_load=0.02, max_liftoff_load=0.05,
                    torque_margin=0.1, ds_torque_margin=0.05, friction_margin=0.1, zmp_margin=0.01)
    base = problem.evaluate(params).constraints
    blocks = problem.sampled(params)
    assert {family for family, _ in blocks} == set(FAMILIES) - {"timing"}
    for (family, key), block in blocks.items():
        grid = problem.s_ds if block.phase == "ds" else problem.s_ss
        assert block.values.ndim == 2 and block.values.shape[0] == len(block.s)
        assert np.all(np.isin(block.s, grid)), (family, key)
        offset = np.arange(1, block.values.size + 1, dtype=float).reshape(block.values.shape)
        lowered = problem.with_backoff({(family, key): offset}).evaluate(params).constraints
        for f in FAMILIES:
            change = base[f] - lowered[f]
            if f != family:
                assert not np.any(change), (family, key, f)
            else:
                moved = change[change != 0]
                np.testing.assert_allclose(moved, offset.ravel(), rtol=0, atol=1e-9)


def test_a_back_off_must_fit_its_block(plan):
    problem, params, _ = plan
    key = next(iter(problem.sampled(params)))
    with pytest.raises(ValueError, match=r"back-off of .* has shape \(2, 2\), its block"):
        problem.with_backoff({key: np.zeros((2, 2))}).evaluate(params)


def test_the_written_grid_is_at_most_the_sample_spacing_apart(plan):
    problem, params, ev = plan
    written = problem.on_written_grid(params)
    tr = written.evaluate(params).trajectory
    assert (float(tr.t_ds), float(tr.t_ss)) == pytest.approx((float(ev.trajectory.t_ds),
                                                             float(ev.trajectory.t_ss)))
    for times in (tr.times_ds, tr.times_ss):
        spacing = np.diff(np.asarray(times))
        assert np.max(spacing) <= problem_module.MAX_SAMPLE_SPACING + 1e-12
        assert len(times) % 2 == 1 and np.max(spacing) > problem_module.MAX_SAMPLE_SPACING / 2


def test_without_margins_keeps_the_grid_and_the_split():
    from optimise.problem import MARGIN_FIELDS, WALKABLE

    bare = dataclasses.replace(WALKABLE, n_ss_samples=41).without_margins()
    assert all(getattr(bare, k) == getattr(PAPER, k) for k in MARGIN_FIELDS)
    assert (bare.n_ss_samples, bare.split) == (41, WALKABLE.split)
