"""The walking controller (validate.controller) on hand-made tables: its law, its prediction over
the delay (exact on a linear robot), its clock (event dating, the late limit, the plan clock) and
the relabelling of odd steps."""

import numpy as np
import pytest

from validate.controller import (
    CLOSURE_NOISE,
    OFFSET_PRIOR,
    SOLE_PITCH_NOISE,
    SWAP_STATE,
    SWAP_TORQUE,
    ControllerTables,
    LegGeometry,
    PhaseTable,
    WalkingController,
)
from validate.servo import EVENT_SIGNALS

N_DS, N_SS, LATE, SETTLE = 6, 12, 4, 3


def _phase(planned, rows, seed, *, predicts=False, a=None, b=None, flat=None):
    rng = np.random.default_rng(seed)
    return PhaseTable(reference=rng.standard_normal((rows, 18)),
                      feedforward=rng.standard_normal((rows, 6)),
                      gain=0.1 * rng.standard_normal((rows, 6, 18)), planned=planned,
                      a=None if not predicts else np.repeat(a[None], rows, 0),
                      b=None if not predicts else np.repeat(b[None], rows, 0),
                      u_nominal=None if not predicts else np.zeros((rows, 6)),
                      flat=None if flat is None else np.repeat(np.array(flat)[None], rows, 0))


def _tables(gait=1, clock="event", *, flat_ds=None, flat_ss=None, legs=None, **kw):
    return ControllerTables(kind="lqr", gait=gait, clock=clock, period=0.001, legs=legs,
                            ds=_phase(N_DS, N_DS + LATE + 1, 1, flat=flat_ds, **kw),
                            ss=_phase(N_SS, N_SS + LATE + 1, 2, flat=flat_ss, **kw), late=LATE,
                            touchdown_load=22.0, touchdown_onset=4.4, forefoot_height=0.001,
                            guard=0.5, step_length=0.3, settle=SETTLE)


def _events(load1=100.0, load2=0.0, toe1=0.0, toe2=0.05, x1=0.0, x2=0.3):
    return np.array([load1, load2, toe1, toe2, x1, x2], dtype=float)


def _controller(tables, delay=0, steps=3, scale=1.0, limit=1e3):
    return WalkingController(tables, delay_samples=delay, steps=steps, torque_scale=scale,
                             limits=np.full(6, limit), capacity=400)


def test_the_law_is_feedforward_plus_gain_times_the_error_clamped():
    tables = _tables()
    ctl = _controller(tables, scale=0.6, limit=1.5)
    ctl.begin(_events(x1=0.25))
    y = np.linspace(-1, 1, 18)
    u = ctl.control(0, y, _events())
    ref = tables.ds.reference[0].copy()
    ref[0] += 0.25  # the reference's x from the stance sole's x
    expected = 0.6 * tables.ds.feedforward[0] + tables.ds.gain[0] @ (ref - y)
    np.testing.assert_allclose(u, np.clip(expected, -1.5, 1.5), atol=1e-12)
    assert np.array_equal(ctl.sent[0], u) and np.allclose(ctl.feedforward[0], 0.6 * tables.ds.feedforward[0])


@pytest.mark.parametrize("delay", [1, 3])
def test_the_prediction_recovers_the_present_state_of_a_linear_robot(delay):
    rng = np.random.default_rng(7)
    a = np.eye(18) + 0.01 * rng.standard_normal((18, 18))
    b = 0.05 * rng.standard_normal((18, 6))
    tables = _tables(predicts=True, a=a, b=b)
    zero_reference = {p: PhaseTable(**{**getattr(tables, p).__dict__,
                                       "reference": np.zeros_like(getattr(tables, p).reference)})
                      for p in ("ds", "ss")}
    tables = ControllerTables(**{**tables.__dict__, **zero_reference})
    ctl = _controller(tables, delay=delay)
    ctl.begin(_events(x1=0.0))
    x = rng.standard_normal(18)
    history = []
    for k in range(N_DS - 1):  # inside the first double support: one row sequence, no events
        history.append(x.copy())
        m = max(k - delay, 0)
        u = ctl.control(k, history[m], _events())
        row = k
        # Were the estimate not the present state, the feedback would differ from K (0 - x).
        expected = np.clip(tables.ds.feedforward[row] + tables.ds.gain[row] @ (-x), -1e3, 1e3)
        if k >= delay:
            np.testing.assert_allclose(u, expected, atol=1e-9)
        x = a @ x + b @ u


# MuJoCo state indices: the trunk pitch and leg 1's, leg 2's hip, knee and ankle angles.
PITCH, LEG1, LEG2 = 2, [3, 4, 5], [6, 7, 8]


def _measured(tables, phase, row, offsets):
    """A measurement equal to ``phase``'s reference row ``row`` (its x at anchor 0) but for
    each leg's angles, which read ``offsets`` (2, 3) more: a robot on its reference."""
    y = getattr(tables, phase).reference[row].copy()
    y[LEG1] += offsets[0]
    y[LEG2] += offsets[1]
    return y


def test_the_offset_estimate_is_each_legs_sum_read_from_its_flat_sole_and_corrects_the_law():
    # Sole 1 flat all along, sole 2 only in double support (read at the first sample alone).
    tables = _tables(flat_ds=[True, True], flat_ss=[True, False])
    offsets = np.array([[0.004, -0.002, 0.007], [0.001, 0.003, -0.006]])
    ctl = _controller(tables)
    ctl.begin(_events(x1=0.0))
    u = []
    for k in range(N_DS + N_SS - 2):  # step 0's double support, then most of its single support
        phase, row = ("ds", k) if k < N_DS else ("ss", k - N_DS)
        u.append(ctl.control(k, _measured(tables, phase, row, offsets), _events(x1=0.0)))
        if k == 0:  # both soles flat at the first sample: both sums read
            np.testing.assert_allclose(ctl.offset_estimate, offsets.sum(axis=1), atol=1e-15)
    np.testing.assert_allclose(ctl.offset_estimate, offsets.sum(axis=1), atol=1e-15)
    # The law reads each leg's angles less its share of the sum: a third, shrunk by the prior
    # (the posterior mean of three independent offsets given their sum read with noise).
    share = 1.0 / (3.0 + (SOLE_PITCH_NOISE / OFFSET_PRIOR) ** 2)
    k = N_DS + 5
    y = _measured(tables, "ss", 5, offsets)
    y[LEG1] -= offsets[0].sum() * share
    y[LEG2] -= offsets[1].sum() * share
    expected = tables.ss.feedforward[5] + tables.ss.gain[5] @ (tables.ss.reference[5] - y)
    np.testing.assert_allclose(u[k], expected, atol=1e-12)


LEGS = LegGeometry(thigh=0.4, shank=0.4, heel=(-0.07, -0.07), toe=(0.14, -0.07))


def _lowest_corner_height(state, leg):
    """Sole ``leg``'s lower corner below the hip, by rotation matrices about -y (MuJoCo's joint
    axis) chained link by link."""
    def turn(angle):
        c, s = np.cos(angle), np.sin(angle)
        return np.array([[c, -s], [s, c]])  # (x, z) turned forward by ``angle``
    first = 3 if leg == 1 else 6
    frame = turn(state[2] + state[first])
    knee = frame @ [0.0, -LEGS.thigh]
    frame = frame @ turn(state[first + 1])
    ankle = knee + frame @ [0.0, -LEGS.shank]
    frame = frame @ turn(state[first + 2])
    return min((ankle + frame @ np.array(corner))[1] for corner in (LEGS.heel, LEGS.toe))


def _closure(state):
    return _lowest_corner_height(state, 1) - _lowest_corner_height(state, 2)


def test_the_closure_and_its_gradient_are_the_chained_links_heights():
    state = np.zeros(18)
    state[2:9] = [0.05, 0.4, -0.3, -0.2, -0.25, -0.1, 0.38]  # sole 1 lowest at its toe, sole 2 at its heel
    assert LEGS.closure(state) == pytest.approx(_closure(state), abs=1e-15)
    step = 1e-6
    for j in range(6):
        up, down = state.copy(), state.copy()
        up[3 + j] += step
        down[3 + j] -= step
        assert LEGS.closure_gradient(state)[j] == pytest.approx((_closure(up) - _closure(down)) / (2 * step),
                                                                abs=1e-8)


def test_a_double_supports_closure_joins_the_offsets_posterior():
    # No sole is flat: the closure, read from SETTLE on in double support with both soles
    # loaded, is the only reading; it joins at the first single-support measurement.
    tables = _tables(flat_ds=[False, False], flat_ss=[False, False], legs=LEGS)
    offsets = np.array([[0.004, -0.002, 0.007], [0.001, 0.003, -0.006]])
    ctl = _controller(tables)
    ctl.begin(_events(x1=0.0))
    loaded = _events(load1=100.0, load2=100.0)
    readings, states = [], []
    for k in range(N_DS + 1):
        phase, row = ("ds", k) if k < N_DS else ("ss", 0)
        y = _measured(tables, phase, row, offsets)
        ctl.control(k, y, loaded)
        if k < N_DS:
            assert np.array_equal(ctl.joint_offset_estimate, np.zeros(6))
            if k >= SETTLE:
                readings.append(_closure(y) - _closure(tables.ds.reference[row]))
                states.append(y)
    # The posterior mean in covariance form: prior * h (h' prior h + noise)^-1 z.
    mean = np.mean(states, axis=0)
    h = np.array([(_closure(mean + e) - _closure(mean - e)) / 2e-7
                  for e in 1e-7 * np.eye(18)[3:9]])
    expected = OFFSET_PRIOR ** 2 * h * np.mean(readings) / (OFFSET_PRIOR ** 2 * h @ h + CLOSURE_NOISE ** 2)
    np.testing.assert_allclose(ctl.joint_offset_estimate, expected, rtol=1e-6, atol=1e-12)
    assert ctl.closures_read == 1 and np.abs(expected).max() > 1e-4
    # The closure the correction predicts is the one read, less the prior's pull.
    assert h @ expected == pytest.approx(np.mean(readings), rel=0.05)


@pytest.mark.parametrize("case", ["double support", "settling", "unloaded"])
def test_the_offset_estimate_reads_no_sole_it_cannot_trust(case):
    # After the first sample: nothing in double support, in the first SETTLE samples of single
    # support, or from a sole below the touchdown load.
    tables = _tables(flat_ds=[True, True], flat_ss=[True, True])
    ctl = _controller(tables)
    ctl.begin(_events(x1=0.0))
    ctl.control(0, _measured(tables, "ds", 0, np.zeros((2, 3))), _events())
    offsets = np.full((2, 3), 0.004)
    samples = {"double support": range(1, N_DS), "settling": range(N_DS, N_DS + SETTLE),
               "unloaded": range(N_DS, N_DS + N_SS - 2)}[case]
    load = 10.0 if case == "unloaded" else 100.0
    for k in range(1, samples.stop):
        phase, row = ("ds", k) if k < N_DS else ("ss", k - N_DS)
        ctl.control(k, _measured(tables, phase, row, offsets if k in samples else np.zeros((2, 3))),
                    _events(load1=load, load2=load))
    np.testing.assert_array_equal(ctl.offset_estimate, np.zeros(2))


def test_tables_without_flat_soles_make_no_offset_estimate():
    tables = _tables()
    ctl = _controller(tables)
    ctl.begin(_events(x1=0.0))
    y = _measured(tables, "ds", 0, np.full((2, 3), 0.01))
    u = ctl.control(0, y, _events())
    expected = tables.ds.feedforward[0] + tables.ds.gain[0] @ (tables.ds.reference[0] - y)
    np.testing.assert_allclose(u, expected, atol=1e-12)
    assert not ctl.estimates and np.array_equal(ctl.offset_estimate, np.zeros(2))


def test_a_touchdown_is_dated_back_to_the_start_of_the_loads_rise():
    delay = 2
    ctl = _controller(_tables(), delay=delay)
    ctl.begin(_events())
    loads = np.zeros(200)
    rise = N_DS + 9            # inside single support, past its guard
    loads[rise:] = [5.0, 12.0] + [40.0] * (200 - rise - 2)   # above the onset at rise, sensed at rise + 2
    sensed_at = None
    for k in range(60):
        m = max(k - delay, 0)
        ctl.control(k, np.zeros(18), _events(load2=loads[m], x2=0.31))
        if sensed_at is None and len(ctl.step_start) > 1:
            sensed_at = k
    assert ctl.ss_start[0] == N_DS and ctl.step_start[1] == rise
    assert sensed_at == rise + 2 + delay
    # The samples from the onset on were re-dated to the new step, and its anchor is the new
    # stance sole's x.
    assert list(ctl.step[rise:rise + 3]) == [1, 1, 1] and ctl.index[rise] == 0
    assert ctl.anchor[rise] == 0.31 and ctl.step[rise - 1] == 0


def test_no_touchdown_before_the_guard_and_a_late_one_closes_the_phase():
    ctl = _controller(_tables())
    ctl.begin(_events())
    for k in range(N_DS + N_SS + LATE + 2):
        # A load at once in single support (before the guard), then nothing.
        load = 50.0 if N_DS <= k < N_DS + 2 else 0.0
        ctl.control(k, np.zeros(18), _events(load2=load))
    assert ctl.step_start == [0, N_DS + N_SS + LATE]
    assert ctl.anchor[N_DS + N_SS + LATE] == pytest.approx(0.0 + 0.3)  # a step length on


def test_the_plan_clock_keeps_the_planned_phases_and_advances_the_anchor():
    ctl = _controller(_tables(clock="plan"))
    ctl.begin(_events(x1=0.1))
    for k in range(2 * (N_DS + N_SS) + 1):
        ctl.control(k, np.zeros(18), _events(load2=80.0))  # a touchdown the plan clock ignores
    assert ctl.step_start == [0, N_DS + N_SS, 2 * (N_DS + N_SS)]
    assert ctl.ss_start == [N_DS, 2 * N_DS + N_SS]
    assert ctl.anchor[N_DS + N_SS] == pytest.approx(0.4)


def test_gait_2s_single_support_starts_at_the_sensed_forefoot_impact():
    ctl = _controller(_tables(gait=2), delay=1)
    ctl.begin(_events())
    for k in range(N_DS + 2):
        m = max(k - 1, 0)
        toe = 0.0005 if m >= N_DS - 2 else 0.004   # the front toe comes down before its plan
        ctl.control(k, np.zeros(18), _events(toe1=toe))
    assert ctl.ss_start == [N_DS - 2]


def test_odd_steps_run_the_even_rows_with_the_legs_swapped():
    tables = _tables()
    ctl = _controller(tables)
    ctl.begin(_events())
    k, y = 0, np.zeros(18)
    while len(ctl.step_start) < 2:
        ctl.control(k, y, _events(load2=50.0 if k > N_DS + N_SS // 2 else 0.0, x2=0.3))
        k += 1
    start = ctl.step_start[1]
    u = ctl.control(k, y, _events(load1=0.0, load2=200.0, x2=0.3))
    i = k - start
    ref = tables.ds.reference[i][SWAP_STATE].copy()
    ref[0] += 0.3
    gain = tables.ds.gain[i][SWAP_TORQUE][:, SWAP_STATE]
    np.testing.assert_allclose(u, tables.ds.feedforward[i][SWAP_TORQUE] + gain @ ref, atol=1e-12)
    assert ctl.step[k] == 1 and EVENT_SIGNALS[1] == "load2"


def test_the_swap_exchanges_the_legs_and_is_its_own_inverse():
    assert list(SWAP_STATE[:9]) == [0, 1, 2, 6, 7, 8, 3, 4, 5]
    assert np.array_equal(SWAP_STATE[SWAP_STATE], np.arange(18))
    assert np.array_equal(SWAP_TORQUE[SWAP_TORQUE], np.arange(6))
