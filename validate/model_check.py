"""Physics sanity checks of ``models/biped_planar.xml`` on its own, with no gait plan.

Every check runs under the robot's servo (``servo``: sampled at 1 kHz, measurements ``delay``
old, torques clamped at the limits, the model's actuators as motors) and holds its reference
with the replay's feedback rule (``Regulator``: LQR by Bryson's rule with the weights of
``gains.weights``, the state predicted over the delay by the same linearisation). They pass
at each of ``CHECK_DELAYS``.

Standing (``standing_check``): the robot starts in the ``stand`` keyframe (both soles flat on the
floor, every link vertical) and holds that pose. After the settling time the floor must carry
the robot's weight through the soles only, without the feet sliding.

Ankle torque steps (``torque_step_check``): standing likewise, both ankles get an extra torque
that ramps to one value and then steps to another, each value keeping the static centre of
pressure inside the middle of the sole (``TORQUE_STEP_LEVELS``). A rigid sole under such a load
stays on the floor: its contact forces move between heel and toe (while the body sways, the
measured centre of pressure reaches the heel), and the sole as a whole keeps its load. A soft
contact whose loaded corner can rise through zero penetration between two steps loses the sole's
whole force for a step (a *contact dropout*, as the validator calls it in a replay). The check
asks that every sole keep a load above ``STEP_LOAD_FRACTION`` of the weight throughout.

Toe pivots (``toe_pivot_check``): the trunk is fixed in the air (its three joints removed) and
leg 2 presses its toe on the floor with a force ``F`` (feedforward ``J^T F`` plus the leg's own
inverse dynamics) while its foot pivots about the toe from flat to a pitch ``theta`` in time
``T``, all tracked by the regulator (``TOE_PIVOT_CASES``: 40-100 N, 0.3-0.5 rad, 0.15-0.6 s,
the rear foot's push-off in both gaits). A rigid contact pressed that way neither lifts nor
slides; the check asks that the toe keep a load above ``STEP_LOAD_FRACTION`` of the weight at
every sample and slide slower than ``PIVOT_SLIP_LIMIT``.

The checks, not any gait's verdict, chose the model's ``solimp``
(``design.model_builder.CONTACT_SOLIMP``, which writes the model): the largest impedance at
zero penetration, in steps of 0.1 from MuJoCo's default 0.9, with which both contact checks
pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .gains import weights
from .linear import linearise, steady_gain
from .mujoco_model import CONTACT_GEOMS, robot_weight, with_torque_limits
from .servo import Servo
from .status import CheckStatus

#: s: the servo delays every model check passes at: none, the servo's default, and the
#: ensemble's longest.
CHECK_DELAYS = (0.0, 0.001, 0.003)
#: m: the standing pose is linearised with its soles this deep in the floor (MuJoCo makes no
#: contact at a distance of exactly zero): 1 % of the solimp width.
LINEARISATION_DEPTH = 1e-5
STAND_DURATION = 2.0      # s: long enough for the 5 ms contacts and the PD loop to settle
SETTLE_TIME = 0.5         # s: transients before this are not judged
WEIGHT_TOLERANCE = 0.01   # relative: static normal force must equal m g to 1 %
SLIP_TOLERANCE = 1e-4     # m: sole drift allowed over the hold (0.1 mm)
SINK_TOLERANCE = 0.003    # m: soft-contact penetration allowed (solimp width is 1 mm)

#: Extra ankle torques, N*m (toe up positive, as acting on the foot from the shin), of the
#: torque-step check. With half the weight (220 N) on each sole the static centre of pressure
#: sits tau / 220 N behind the ankle: +10.8 N*m puts it 49 mm behind (the heel is 70 mm behind),
#: -26 N*m 118 mm ahead (the toe is 140 mm ahead), i.e. inside the sole's middle 80 %.
TORQUE_STEP_LEVELS = (10.8, 5.0, 0.0, -10.0, -20.0, -26.0)
TORQUE_STEP_MIN = 10.0     # N*m: each case steps by at least this (gait plans step by 10-20)
TORQUE_STEP_SETTLE = 0.4   # s: standing before the ramp (the stance has settled by then)
TORQUE_STEP_RAMP = 0.02    # s: ramp to the first level; the step comes while the feet still move
TORQUE_STEP_AFTER = 0.2    # s: judged after the step (40 contact time constants)
#: Each sole must keep this fraction of the weight (4.4 N) at every sample: any less is a lift.
STEP_LOAD_FRACTION = 0.01
#: Toe-pivot cases (F pressing force N, theta final pitch rad (toe down), T duration s).
TOE_PIVOT_CASES = tuple((force, pitch, duration) for force in (40.0, 70.0, 100.0)
                        for pitch in (-0.3, -0.5) for duration in (0.15, 0.3, 0.6))
PIVOT_TRUNK_HEIGHT = 0.78  # m: the fixed hip, low enough for leg 2 to reach every pose
PIVOT_TOE_X = -0.05        # m: where the toe is pinned, behind the hip like a rear foot's
#: rad: leg 1's (hip, knee, ankle) in the toe pivots: the knee folded back, so that its foot hangs
#: clear of the floor (its sole 7 cm above it at the fixed hip's height).
PIVOT_LIFTED_LEG = (0.3, -1.2, 0.3)
PIVOT_HOLD = 0.2           # s: before and after the pivot (the press settles in 40 time constants)
#: A pressed toe sliding faster than this is slipping: the validator's slip tolerance.
PIVOT_SLIP_LIMIT = 0.020   # m/s


@dataclass(frozen=True)
class HoldGains:
    """One linearisation of a model (A (2nv, 2nv), B (2nv, nu) of one sample at the state
    ``state`` with the torques ``ctrl`` held) and the regulator's gain K (nu, 2nv) there
    (``linear.steady_gain`` with ``gains.weights``)."""

    a: np.ndarray
    b: np.ndarray
    gain: np.ndarray
    ctrl: np.ndarray

    @classmethod
    def at(cls, model: mujoco.MjModel, state: np.ndarray, ctrl: np.ndarray) -> "HoldGains":
        ctrl = np.asarray(ctrl, float)
        a, b = linearise(model, state[None], ctrl[None])
        a, b = np.ascontiguousarray(a[0]), np.ascontiguousarray(b[0])
        q, r = weights(model.actuator_forcerange[:, 1], coordinates=model.nv)
        return cls(a=a, b=b, gain=steady_gain(a, b, q, r), ctrl=ctrl.copy())


class Regulator:
    """The robot's servo holding a reference with constant gains (``HoldGains``).

    At sample k, ``control(k, measured, reference, feedforward)`` returns

        u_k = clamp(feedforward + gain_scale K (reference - x_hat_k), +- limits)

    with x_hat_k the measurement of sample k - D (``measured`` is the state at sample k; the
    regulator keeps the history) predicted to k by A, B and the torques sent since. A
    ``gain_scale`` of 0 leaves the joints limp.
    """

    def __init__(self, model: mujoco.MjModel, hold: HoldGains, *, servo: Servo, capacity: int,
                 gain_scale: float = 1.0):
        self.hold = hold
        self.gain = np.ascontiguousarray(gain_scale * hold.gain)
        self.delay = servo.delay_samples
        self.limit = model.actuator_forcerange[:, 1].copy()
        nx = hold.a.shape[0]
        self.states = np.zeros((capacity, nx))
        self.references = np.zeros((capacity, nx))
        self.sent = np.zeros((capacity, model.nu))
        self._d, self._tmp, self._fb = np.empty(nx), np.empty(nx), np.empty(model.nu)

    def control(self, k: int, measured: np.ndarray, reference: np.ndarray,
                feedforward: np.ndarray) -> np.ndarray:
        self.states[k], self.references[k] = measured, reference
        m = max(k - self.delay, 0)
        d, hold = self._d, self.hold
        np.subtract(self.states[m], self.references[m], out=d)
        for j in range(m, k):
            mujoco.mju_mulMatVec(self._tmp, hold.a, d)
            mujoco.mju_mulMatVec(d, hold.b, self.sent[j] - hold.ctrl)
            d += self._tmp
        mujoco.mju_mulMatVec(self._fb, self.gain, -d)
        u = np.clip(feedforward + self._fb, -self.limit, self.limit)
        self.sent[k] = u
        return u


def _state(data: mujoco.MjData) -> np.ndarray:
    return np.concatenate([data.qpos, data.qvel])


@dataclass(frozen=True)
class StandingReport:
    """Outcome of ``standing_check``. Forces in N, lengths in m."""

    status: CheckStatus
    weight: float                 # m g
    mean_normal_force: float      # total floor normal force, mean after settling
    max_sole_slip: float          # largest horizontal drift of a sole site after settling
    max_sink: float               # deepest sole site below the floor
    non_sole_contacts: int        # contacts of any robot geom other than the soles
    messages: tuple[str, ...]


def _contact_normals(model: mujoco.MjModel, data: mujoco.MjData):
    """(contact, its normal force in N) of each active contact."""
    force = np.zeros(6)
    for i in range(data.ncon):
        mujoco.mj_contactForce(model, data, i, force)
        yield data.contact[i], force[0]


def floor_normal_force(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Sum of the normal forces of all active contacts, N."""
    total = 0.0
    for _, normal in _contact_normals(model, data):
        total += normal
    return total


def _stand(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """``data`` reset to the stand keyframe; its state (the standing reference)."""
    mujoco.mj_resetDataKeyframe(model, data, model.keyframe("stand").id)
    mujoco.mj_forward(model, data)
    return _state(data)


def standing_gains(model: mujoco.MjModel) -> HoldGains:
    """The standing regulator: linearised at the stand keyframe with the soles
    ``LINEARISATION_DEPTH`` into the floor and no torque (every link vertical: gravity asks for
    none)."""
    pressed = _stand(model, mujoco.MjData(model))
    pressed[1] -= LINEARISATION_DEPTH
    return HoldGains.at(model, pressed, np.zeros(model.nu))


def standing_check(model: mujoco.MjModel, *, duration: float = STAND_DURATION,
                   servo: Servo = Servo(), gain_scale: float = 1.0) -> StandingReport:
    """Hold the stand keyframe under the servo and check weight, slip and contacts."""
    data = mujoco.MjData(model)
    n = int(round(duration / model.opt.timestep))
    regulator = Regulator(model, standing_gains(model), servo=servo, capacity=n,
                          gain_scale=gain_scale)
    reference = _stand(model, data)
    sole_sites = [model.site(f"sole{i}").id for i in (1, 2)]
    sole_geoms = {model.geom(f"foot{i}_sole").id for i in (1, 2)}
    floor = model.geom("floor").id
    start_x = None
    forces, slips, sinks, bad = [], [], [], 0
    zero = np.zeros(model.nu)
    for k in range(n):
        data.ctrl[:] = regulator.control(k, _state(data), reference, zero)
        mujoco.mj_step(model, data)
        if data.time < SETTLE_TIME:
            continue
        xs = data.site_xpos[sole_sites, 0].copy()
        start_x = xs if start_x is None else start_x
        slips.append(np.max(np.abs(xs - start_x)))
        sinks.append(max(0.0, -np.min(data.site_xpos[sole_sites, 2])))
        forces.append(floor_normal_force(model, data))
        for c in data.contact[: data.ncon]:
            other = c.geom2 if c.geom1 == floor else c.geom1
            bad += other not in sole_geoms
    weight = robot_weight(model)
    report = dict(weight=weight, mean_normal_force=float(np.mean(forces)),
                  max_sole_slip=float(np.max(slips)), max_sink=float(np.max(sinks)),
                  non_sole_contacts=int(bad))
    messages = []
    if abs(report["mean_normal_force"] / weight - 1) > WEIGHT_TOLERANCE:
        messages.append(f"floor carries {report['mean_normal_force']:.2f} N, weight is {weight:.2f} N")
    if report["max_sole_slip"] > SLIP_TOLERANCE:
        messages.append(f"soles slid {report['max_sole_slip'] * 1e3:.3f} mm")
    if report["max_sink"] > SINK_TOLERANCE:
        messages.append(f"soles sank {report['max_sink'] * 1e3:.2f} mm into the floor")
    if bad:
        messages.append(f"{bad} contact samples involve geoms other than the soles")
    status = CheckStatus.FAIL if messages else CheckStatus.PASS
    return StandingReport(status=status, messages=tuple(messages), **report)


@dataclass(frozen=True)
class TorqueStepReport:
    """Outcome of ``torque_step_check``.

    cases: ((first, second) extra ankle torque, N*m) tried; lifted: the cases in which a sole's
    normal force fell to ``STEP_LOAD_FRACTION`` of the weight or less, with the number of such
    samples; min_sole_force: the least normal force of either sole over all cases after the
    ramp began, N; cop_range: the (least, largest) centre of pressure of either sole ahead of
    its ankle over those samples, m (the heel is 0.07 m behind, the toe 0.14 m ahead).
    """

    status: CheckStatus
    cases: tuple[tuple[float, float], ...]
    lifted: tuple[tuple[tuple[float, float], int], ...]
    min_sole_force: float
    cop_range: tuple[float, float]
    messages: tuple[str, ...]


def torque_step_cases() -> tuple[tuple[float, float], ...]:
    """Every ordered pair of ``TORQUE_STEP_LEVELS`` at least ``TORQUE_STEP_MIN`` apart."""
    return tuple((a, b) for a in TORQUE_STEP_LEVELS for b in TORQUE_STEP_LEVELS
                 if abs(a - b) >= TORQUE_STEP_MIN)


def sole_normal_forces(model: mujoco.MjModel, data: mujoco.MjData, soles: tuple[int, int]
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Normal force of each of the two sole geoms ``soles`` on the floor, N, and its centre of
    pressure's world x (NaN when unloaded), m; each of shape (2,)."""
    out, moment = np.zeros(2), np.zeros(2)
    for c, normal in _contact_normals(model, data):
        for k, g in enumerate(soles):
            if g in (c.geom1, c.geom2):
                out[k] += normal
                moment[k] += normal * c.pos[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        return out, np.where(out > 0, moment / out, np.nan)


def torque_step_check(model: mujoco.MjModel, *, servo: Servo = Servo(),
                      cases: tuple[tuple[float, float], ...] | None = None) -> TorqueStepReport:
    """Standing, both ankles' torque ramps to ``a`` and steps to ``b`` for each case (a, b), as a
    feedforward on top of the standing regulator; every sole must stay loaded."""
    cases = torque_step_cases() if cases is None else tuple(cases)
    ankles = [a for a in range(model.nu) if model.actuator(a).name.startswith("ankle")]
    soles = (model.geom("foot1_sole").id, model.geom("foot2_sole").id)
    weight = robot_weight(model)
    threshold = STEP_LOAD_FRACTION * weight
    dt = model.opt.timestep
    n_settle = int(round(TORQUE_STEP_SETTLE / dt))
    n_ramp = int(round(TORQUE_STEP_RAMP / dt))
    n_after = int(round(TORQUE_STEP_AFTER / dt))
    n = n_settle + n_ramp + n_after
    ankle_sites = (model.site("sole1").id, model.site("sole2").id)
    data = mujoco.MjData(model)
    lifted, least, cop_lo, cop_hi = [], np.inf, np.inf, -np.inf
    feedforward = np.zeros(model.nu)
    hold = standing_gains(model)
    for first, second in cases:
        regulator = Regulator(model, hold, servo=servo, capacity=n)
        reference = _stand(model, data)
        low = 0
        for k in range(n):
            extra = 0.0 if k < n_settle else (
                first * (k - n_settle + 1) / n_ramp if k < n_settle + n_ramp else second)
            feedforward[:] = 0.0
            feedforward[ankles] = extra
            data.ctrl[:] = regulator.control(k, _state(data), reference, feedforward)
            mujoco.mj_step(model, data)
            if k >= n_settle:
                force, cop = sole_normal_forces(model, data, soles)
                least = min(least, float(force.min()))
                low += int(np.any(force <= threshold))
                ahead = cop - data.site_xpos[list(ankle_sites), 0]
                if np.all(np.isfinite(ahead)):
                    cop_lo, cop_hi = min(cop_lo, float(ahead.min())), max(cop_hi, float(ahead.max()))
        if low:
            lifted.append(((first, second), low))
    messages = tuple(f"a sole lifted ({count} samples at <= {threshold:.1f} N) when the ankle torques "
                     f"stepped from {a:+g} to {b:+g} N*m" for (a, b), count in lifted)
    return TorqueStepReport(status=CheckStatus.FAIL if lifted else CheckStatus.PASS, cases=cases,
                            lifted=tuple(lifted), min_sole_force=least,
                            cop_range=(cop_lo, cop_hi), messages=messages)


@dataclass(frozen=True)
class PivotReport:
    """Outcome of ``toe_pivot_check``: per case (F, theta, T) the samples the toe was unloaded
    (``lifted``, those cases only), and over all cases the least toe force (N) after the press
    began and the fastest toe slide (m/s)."""

    status: CheckStatus
    cases: tuple[tuple[float, float, float], ...]
    lifted: tuple[tuple[tuple[float, float, float], int], ...]
    slid: tuple[tuple[tuple[float, float, float], float], ...]
    min_toe_force: float
    max_toe_speed: float
    messages: tuple[str, ...]


def _fixed_trunk_model(path, solimp) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(path))
    trunk = spec.body("trunk")
    for joint in list(trunk.joints):
        spec.delete(joint)
    for key in list(spec.keys):
        spec.delete(key)  # keyframes hold the removed root coordinates
    trunk.pos = [0.0, 0.0, PIVOT_TRUNK_HEIGHT]
    if solimp is not None:
        for g in spec.geoms:
            if g.name in CONTACT_GEOMS:
                g.solimp = [*solimp, *list(g.solimp)[len(solimp):]]
    return spec.compile()


def _pivot_pose(model, data, pitch: float, guess: np.ndarray, *, depth: float = 0.0) -> np.ndarray:
    """Joint angles (hip1, knee1, ankle1 lifted; hip2, knee2, ankle2 solved) with foot 2's toe
    at (PIVOT_TOE_X, -depth) and its sole pitched ``pitch``."""
    from scipy.optimize import least_squares

    lifted = PIVOT_LIFTED_LEG

    def residual(leg2):
        data.qpos[:] = [*lifted, *leg2]
        mujoco.mj_kinematics(model, data)
        heel, toe = data.site("heel2").xpos, data.site("toe2").xpos
        return [toe[0] - PIVOT_TOE_X, toe[2] + depth, np.arctan2(toe[2] - heel[2], toe[0] - heel[0]) - pitch]

    sol = least_squares(residual, guess, xtol=1e-14, ftol=1e-14)
    if np.max(np.abs(sol.fun)) > 1e-6:  # 1 um: far below the contact penetration
        raise ValueError(f"toe pivot pose at pitch {pitch:+.2f} rad is out of reach")
    return np.array([*lifted, *sol.x])


def toe_pivot_check(path, *, solimp=None, servo: Servo = Servo(),
                    cases: tuple[tuple[float, float, float], ...] = TOE_PIVOT_CASES,
                    torque_limits: dict[str, float] | None = None) -> PivotReport:
    """Leg 2 of the model at ``path`` (trunk fixed) presses its toe with F and pivots about it to
    theta in T, for each case (F, theta, T), held by a regulator linearised at the case's first
    pose and press; ``solimp`` overrides the floor's and soles'; ``torque_limits`` the
    actuators' (``mujoco_model.with_torque_limits``)."""
    model = with_torque_limits(_fixed_trunk_model(path, solimp), torque_limits or {})
    threshold = STEP_LOAD_FRACTION * robot_weight(model)
    data, ref = mujoco.MjData(model), mujoco.MjData(model)
    lifted, slid, least, fastest = [], [], np.inf, 0.0
    holds: dict[float, HoldGains] = {}  # one regulator per press, at the flat first pose
    for case in cases:
        press, pitch, duration = case
        t, q, qd, poses = _pivot_motion(model, ref, pitch, duration)
        tau = _pivot_feedforward(model, ref, q, qd, t, press)
        reference = np.concatenate([q, qd], axis=1)
        if press not in holds:
            pressed = reference[0].copy()
            pressed[:model.nq] = _pivot_pose(model, ref, 0.0, poses[0, 3:], depth=LINEARISATION_DEPTH)
            holds[press] = HoldGains.at(model, pressed, tau[0])
        regulator = Regulator(model, holds[press], servo=servo, capacity=len(t))
        case_least, low, speed_max = _run_pivot(model, data, regulator, t, reference, tau, threshold)
        least = min(least, case_least)
        fastest = max(fastest, speed_max)
        if low:
            lifted.append((case, low))
        if speed_max > PIVOT_SLIP_LIMIT:
            slid.append((case, speed_max))
    messages = tuple(f"the toe lifted ({count} samples at <= {threshold:.1f} N) pressing {f:g} N "
                     f"and pivoting to {p:+g} rad in {d:g} s" for (f, p, d), count in lifted)
    messages += tuple(f"the toe slid at {v * 1e3:.0f} mm/s pressing {f:g} N and pivoting to "
                      f"{p:+g} rad in {d:g} s" for (f, p, d), v in slid)
    return PivotReport(status=CheckStatus.FAIL if messages else CheckStatus.PASS,
                       cases=tuple(cases), lifted=tuple(lifted), slid=tuple(slid),
                       min_toe_force=least, max_toe_speed=fastest, messages=messages)


def _pivot_motion(model: mujoco.MjModel, ref: mujoco.MjData, pitch: float, duration: float):
    """(t, q, qd, poses) of one pivot: held flat, pitched smoothly to ``pitch`` in ``duration``,
    held; the poses solved every 5 samples (``poses``) and interpolated between."""
    dt = model.opt.timestep
    n = int(round((2 * PIVOT_HOLD + duration) / dt))
    t = np.arange(n) * dt
    s = np.clip((t - PIVOT_HOLD) / duration, 0.0, 1.0)
    pitches = pitch * 0.5 * (1.0 - np.cos(np.pi * s))
    coarse = np.arange(0, n, 5)
    poses, guess = [], np.array([-0.2, -0.3, 0.5])
    for p in pitches[coarse]:
        poses.append(_pivot_pose(model, ref, float(p), guess))
        guess = poses[-1][3:]
    poses = np.array(poses)
    q = np.stack([np.interp(t, t[coarse], poses[:, j]) for j in range(model.nq)], 1)
    qd = np.gradient(q, t, axis=0)
    return t, q, qd, poses


def _pivot_feedforward(model: mujoco.MjModel, ref: mujoco.MjData, q: np.ndarray, qd: np.ndarray,
                       t: np.ndarray, press: float) -> np.ndarray:
    """(n, nu): the toe's press and the leg's inverse dynamics along the motion."""
    act_q = model.jnt_qposadr[model.actuator_trnid[:, 0]]
    toe_site = model.site("toe2").id
    jac, bias = np.zeros((3, model.nv)), np.zeros(model.nv)
    qdd = np.gradient(qd, t, axis=0)
    tau = np.empty((len(t), model.nu))
    for k in range(len(t)):
        ref.qpos[:], ref.qvel[:] = q[k], qd[k]
        mujoco.mj_forward(model, ref)
        mujoco.mj_jacSite(model, ref, jac, None, toe_site)
        ref.qacc[:] = qdd[k]
        mujoco.mj_rne(model, ref, 1, bias)
        tau[k] = (bias - press * jac[2])[act_q]
    return tau


def _run_pivot(model: mujoco.MjModel, data: mujoco.MjData, regulator: Regulator, t: np.ndarray,
               reference: np.ndarray, tau: np.ndarray, threshold: float) -> tuple[float, int, float]:
    """One pivot from its first pose at rest: (the least toe force, the samples it was at or
    below ``threshold``, the fastest toe speed), judged once the press has built up."""
    toe_site = model.site("toe2").id
    soles = (model.geom("foot1_sole").id, model.geom("foot2_sole").id)
    vel6 = np.zeros(6)
    data.qpos[:], data.qvel[:] = reference[0, :model.nq], 0.0
    mujoco.mj_forward(model, data)
    least, low, speed_max = np.inf, 0, 0.0
    for k in range(len(t)):
        data.ctrl[:] = regulator.control(k, _state(data), reference[k], tau[k])
        mujoco.mj_step(model, data)
        if t[k] < PIVOT_HOLD / 4:
            continue  # the press is still building up
        normal = float(sole_normal_forces(model, data, soles)[0][1])  # foot 1 is in the air
        least = min(least, normal)
        low += int(normal <= threshold)
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, toe_site, vel6, 0)
        speed_max = max(speed_max, float(np.hypot(vel6[3], vel6[4])))
    return least, low, speed_max
