"""The optimisation problem of Section 4.4: the sthenic cost (Eq. 8) and every constraint.

``GaitProblem.evaluate(P)`` builds the step (``optimise.trajectory``), its torques and reactions
(``optimise.torques``), and returns the cost and the constraint families, all from one shared
computation, vectorised over any leading axes of P.

Sign contract: every constraint is written ``g >= 0`` (SLSQP's convention); negative means
violated. Each is scaled to be of order one: forces by the robot's weight
``W = m g``, impulses by ``m * 0.1 m/s``, moments by ``0.1 m * W``, heights by 1 cm, speeds by
0.1 m/s, angles by 0.1 rad, and actuator quantities as ``1 -+ value / limit``.

Each family is one function of the evaluated step, registered in ``FAMILY_REGISTRY`` with its
name and scale (tests/test_problem.py holds both tables below to the registry):

========== ==========================================================================
family     scaled by
========== ==========================================================================
unilateral W; impulses m x 0.1 m/s
friction   W; impulses m x 0.1 m/s
zmp        0.1 m x W; impulses 0.1 m x m x 0.1 m/s
clearance  1 cm; foot speeds 0.1 m/s; the toe's rise 1 m/s^2; landing speed its limit
knee       0.1 rad; reach 1 cm
torque     its limit
velocity   its limit
power      its limit
timing     0.1 s
========== ==========================================================================

========== ===================================================================================
family     constraints (on every solve sample unless said)
========== ===================================================================================
unilateral ``r_y / W >= NORMAL_FORCE_FLOOR`` for each foot in contact (Eq. 29); each impact
           impulse's normal component ``>= -IMPULSE_TOLERANCE`` (Eq. 30); with design margins
           ``r_y / W >= min_normal_load`` but at the rear foot's planned lift-off, and there
           ``r_y / W <= max_liftoff_load``
friction   ``mu r_y -+ r_x >= 0`` for each contact force, ``>= -IMPULSE_TOLERANCE`` for each
           impact impulse (Eqs. 29, 30); with design margins ``mu (1 - friction_margin)
           (r_y - friction_load_reserve W) -+ r_x >= 0`` for the forces
zmp        the flat foot's centre of pressure on its sole, ``-l_f r_y <= M <= (L_f - l_f) r_y``,
           in single support, in gait 1's double support, and for each flat-foot impulse (Eq. 31)
clearance  swing heel and toe heights ``>= 0`` inside single support (Eq. 32); the raised heel
           of a foot on its toe and the raised toe of a foot on its heel ``>= 0`` in double
           support; after each impact, the foot that leaves the ground moves up; in gait 1 the
           rear toe, leaving at rest, accelerates up, and at the flat landing the landing
           foot's heel and toe do not move up; with design
           margins the swing heights ``>= swing_clearance sin(pi s)``, each landing velocity
           component within ``landing_limit``, the landing downward speed
           ``>= min(min_landing_descent, landing_limit)``
knee       no counterflexion: each relative knee angle ``<= 0``; every inverse-kinematics leg at
           least ``min_reach_margin`` short of straight (straight knees are singular for the
           inverse kinematics)
torque     ``|Gamma_j| <= tau_max_j`` (Table IV), as two inequalities; with design margins
           ``tau_max_j (1 - torque_margin)``, in double support ``tau_max_j (1 -
           torque_margin - ds_torque_margin)``, and in single support's first moments ``tau_max_j
           (1 - torque_margin - liftoff_torque_margin w(t))`` (``liftoff_window``)
velocity   ``|relative rate_j| <= omega_max_j``, as two inequalities
power      ``|Gamma_j * rate_j| <= P_max_j``, as two inequalities
timing     single support at least ``min_ss_duration`` long; with design margins double
           support at least ``min_ds_duration``; double support at most ``max_ds_duration``
           when that is finite (equal to ``min_ds_duration``: a fixed double support)
========== ===================================================================================

Cost: ``C_W = (1 / step_length) * integral of Gamma^T Gamma dt`` over both phases (Eq. 8, with
the step length as the distance per step, docs/paper.md erratum 3), by composite Simpson quadrature on each
phase's uniform sample grid (so each phase needs an odd number of samples).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from gaitspec import landing_limit_field

from .complex_step import as_array
from .kinematics import joint_angles, joint_rates, point_jacobian, point_jdot_qdot, point_position
from .layout import GaitLayout
from .parameters import RobotParameters
from .torques import SPLITS, double_support, single_support
from .trajectory import StepTrajectory, build_trajectory

NORMAL_FORCE_FLOOR = 1e-3   # of the weight: "r_y > 0" as a margin SQP can hold
IMPULSE_SCALE_SPEED = 0.1   # m/s: impulses are scaled by m times this
MOMENT_ARM_SCALE = 0.1      # m: moments are scaled by this times the weight
HEIGHT_SCALE = 0.01         # m
FOOT_SPEED_SCALE = 0.1      # m/s
FOOT_ACCELERATION_SCALE = 1.0  # m/s^2
ANGLE_SCALE = 0.1           # rad
TIME_SCALE = 0.1            # s
COST_SCALE = 1000.0         # N^2*m*s: typical cost, so the solver sees O(1)
MAX_SAMPLE_SPACING = 0.004  # s: the gait file's grid, below the 5 ms docs/conventions.md requires
NON_FINITE_PENALTY = -1e3   # constraint value standing in for a non-finite one
#: N*s: impulses smaller than this are "zero" for Eqs. (29)-(30). It changes the 44.8 kg robot's
#: velocity by 2e-5 m/s. Needed because the rear toe's impulse at a landing passes almost exactly
#: through the (nearly massless, torque-free during the impulse) rear foot's ankle, 63 degrees
#: from vertical and outside the mu = 0.7 cone: Eq. (30) can then only hold by that impulse
#: vanishing, a degenerate corner that SQP cannot converge to exactly (see the report).
IMPULSE_TOLERANCE = 1e-3


#: The design-margin fields of ``ProblemOptions`` (all off in the paper's problem).
#: How the solver differentiates (``ProblemOptions.derivatives``).
DERIVATIVES = ("differences", "complex_step")

MARGIN_FIELDS = ("min_ds_duration", "swing_clearance", "max_landing_speed", "heel_landing_speed",
                 "min_landing_descent", "friction_margin", "friction_load_reserve", "torque_margin",
                 "zmp_margin", "min_normal_load", "ds_torque_margin", "liftoff_torque_margin",
                 "max_liftoff_load")

#: s: how long after the rear foot leaves the floor the lift-off reserve (``ProblemOptions.
#: liftoff_torque_margin``) holds in full, and by when it has faded out, linearly (continuous in
#: the phase's duration, so the solver's derivatives see no jump). The leaving leg's knee
#: feedback stays near 1 N*m RMS for 0.1-0.12 s after lift-off and then falls to a third of that
#: (docs/decisions.md).
LIFTOFF_TRANSIENT = (0.12, 0.16)


def liftoff_window(t):
    """(...) the share of the lift-off reserve in force at ``t`` s after single support starts:
    1 up to ``LIFTOFF_TRANSIENT[0]``, 0 from ``LIFTOFF_TRANSIENT[1]``, linear between."""
    full, gone = LIFTOFF_TRANSIENT
    share = (gone - as_array(t)) / (gone - full)
    level = share.real  # the branch on the real part: complex-step safe (optimise.complex_step)
    return np.where(level >= 1.0, 1.0, np.where(level <= 0.0, 0.0, share))


@dataclass(frozen=True)
class ProblemOptions:
    """Discretisation and modelling choices.

    n_ds_samples, n_ss_samples: solve-grid samples per phase, both ends included, odd (Simpson).
    split: double-support torque split (``optimise.torques.SPLITS``): "closed_form" (the paper's),
        "limit_weighted" (the same least squares in torques as fractions of their limits) or
        "constrained".
    min_reach_margin: m, how far short of straight an inverse-kinematics leg must stay.
    min_ss_duration: s.
    derivatives: how the solver differentiates cost and constraints (``DERIVATIVES``):
        "differences" (forward, or central for the constrained split; ``optimise.solver``) or
        "complex_step" (exact to rounding, ``optimise.complex_step``).
    """

    n_ds_samples: int = 11
    n_ss_samples: int = 31
    split: str = "closed_form"
    min_reach_margin: float = 2e-4
    min_ss_duration: float = 0.1
    # Design margins beyond the paper (all off by default; ``WALKABLE`` sets them). A plan that
    # sits exactly on its constraints cannot survive soft contact and tracking error.
    min_ds_duration: float = 0.0       # s: shortest double support
    swing_clearance: float = 0.0       # m: swing heel and toe above c * sin(pi s) in SS
    max_landing_speed: float = math.inf  # m/s: each velocity component of the landing contact
    heel_landing_speed: float | None = None  # m/s: the same for gait 2's heel landing (None: as above)
    #: m/s: the landing contact comes down at least this fast (or at the landing limit, if lower)
    min_landing_descent: float = 0.0
    friction_margin: float = 0.0       # plan with mu * (1 - margin)
    friction_load_reserve: float = 0.0  # of the weight: friction holds with r_y this much smaller
    torque_margin: float = 0.0         # plan with tau_max * (1 - margin)
    #: in double support, plan with tau_max * (1 - torque_margin - this): the landing
    #: transient's feedback acts there
    ds_torque_margin: float = 0.0
    #: in single support's first ``LIFTOFF_TRANSIENT``, plan with tau_max * (1 - torque_margin -
    #: this * liftoff_window(t)): the leaving leg's feedback transient acts there
    liftoff_torque_margin: float = 0.0
    zmp_margin: float = 0.0            # m: a flat foot's centre of pressure this far inside its sole
    min_normal_load: float = 0.0       # of the weight: every loaded contact carries at least this
    #: of the weight: the rear foot carries at most this at its planned lift-off (the last
    #: double-support sample), so that it leaves unloaded rather than being pulled off the floor
    max_liftoff_load: float = math.inf
    #: s: longest double support (off by default). Not a design margin: it fixes the paper's
    #: double support for a comparison (``optimise.shapes``, with ``min_ds_duration`` equal).
    max_ds_duration: float = math.inf
    derivatives: str = "differences"

    def __post_init__(self):
        for name in ("n_ds_samples", "n_ss_samples"):
            n = getattr(self, name)
            if n < 3 or n % 2 == 0:
                raise ValueError(f"{name} must be odd and at least 3 (Simpson's rule), got {n}")
        if self.split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {self.split!r}")
        if self.derivatives not in DERIVATIVES:
            raise ValueError(f"derivatives must be one of {DERIVATIVES}, got {self.derivatives!r}")
        if not self.max_ds_duration >= self.min_ds_duration:
            raise ValueError(f"max_ds_duration must be at least min_ds_duration "
                             f"({self.min_ds_duration:g} s), got {self.max_ds_duration!r}")

    def refined(self, factor: int) -> "ProblemOptions":
        """The same options on a grid ``factor`` times finer (for re-checks)."""
        return dataclasses.replace(self, n_ds_samples=(self.n_ds_samples - 1) * factor + 1,
                                   n_ss_samples=(self.n_ss_samples - 1) * factor + 1)

    def margins(self) -> dict:
        """The design-margin fields and their values (for gait files and reports)."""
        return {k: getattr(self, k) for k in MARGIN_FIELDS}

    def without_margins(self) -> "ProblemOptions":
        """The same grid, split and limits with every design margin off: the paper's
        constraints, the ones a gait must hold on every written sample (a margin is a reserve
        inside them, held on the solve grid)."""
        return dataclasses.replace(self, **{k: getattr(PAPER, k) for k in MARGIN_FIELDS})

    def landing_limit(self, gait: int) -> float:
        """m/s: the bound on each velocity component of ``gait``'s landing contact."""
        return getattr(self, landing_limit_field(gait, self.margins()))


@dataclass(frozen=True)
class Evaluation:
    """Everything the problem computes for P (leading axes ... of P).

    cost: (...) C_W in N^2*m*s. constraints: {family: (..., m_family)} scaled, >= 0 is feasible.
    torques_ds (..., N_ds, 6), torques_ss (..., N_ss, 6); reactions: grf1_ds, grf2_ds, grf1_ss
    in the layout of optimise.torques.
    """

    trajectory: StepTrajectory
    cost: np.ndarray
    constraints: dict[str, np.ndarray]
    torques_ds: np.ndarray
    torques_ss: np.ndarray
    grf1_ds: np.ndarray
    grf2_ds: np.ndarray
    grf1_ss: np.ndarray

    def stacked(self) -> np.ndarray:
        """All constraints in FAMILIES order, (..., m)."""
        return np.concatenate([self.constraints[f] for f in FAMILIES], -1)

    def worst(self) -> dict[str, float]:
        """Smallest scaled margin per family (negative: violated); for one P only."""
        return {f: float(np.min(v)) if v.size else float("inf") for f, v in self.constraints.items()}


def simpson_weights(n: int) -> np.ndarray:
    """Composite Simpson weights on n (odd) uniform samples of [0, 1]."""
    w = np.ones(n)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return w / (3.0 * (n - 1))


#: The landing contact of each gait, the point the landing limits bound: gait 1's sole lands
#: flat, gait 2's heel first (the swing foot is foot 2 in the step's labels).
LANDING_POINT = {1: "sole2", 2: "heel2"}


def landing_velocity(robot: RobotParameters, gait: int, q, dq_minus) -> np.ndarray:
    """(..., 2) m/s: (v_x, v_y) of ``gait``'s landing contact (``LANDING_POINT``) at the landing
    configuration ``q`` (..., 9) with the pre-impact rates ``dq_minus`` (..., 9)."""
    return np.einsum("...ij,...j->...i", point_jacobian(robot, q, LANDING_POINT[gait]), dq_minus)


def _pm(value, limit):
    """Two-sided bound |value| <= limit as [1 - v/l, 1 + v/l] along the last axis."""
    ratio = value / limit
    return np.concatenate([1.0 - ratio, 1.0 + ratio], -1)


#: The paper's problem, nothing added.
PAPER = ProblemOptions()
#: Margins for walking in physics, one value each for every speed, each from a physical reason
#: and none fitted to a plan:
#: - double support at least 30 ms: six 5 ms contact time constants, so the load can move from
#:   the rear toe to the front foot in the soft contact;
#: - 1 cm of swing clearance at mid-swing: a few times the swing foot's height error from joint
#:   tracking errors of a few milliradians over a 0.8 m leg;
#: - the landing contact under 0.2 m/s in each direction, vertical and horizontal (gait 2's heel:
#:   0.4 m/s, since the heel must still rotate the foot down): a foot brought to the floor, not
#:   swung into it and stopped by the impact;
#: - a flat foot's centre of pressure 2 cm inside both ends of its sole: the soft contact turns a
#:   corner that carries all the load into a pivot;
#: - every loaded contact carries at least 2 % of the weight (8.8 N) except the rear toe at its
#:   planned lift-off: twice the load at which a sole counts as touching, so no planned support
#:   grazes the floor;
#: - friction: 15 % reserve on mu, holding with each normal force 2 % of the weight smaller;
#: - the double-support split in torques as fractions of their limits ("limit_weighted"): the
#:   paper's split minimises Gamma^T Gamma and so puts the most load on the knees, whose limit is
#:   a third of the hips', leaving them no authority for feedback where the load changes feet;
#: - 10 % torque reserve: the feedback's RMS torque on the knees, the tightest joints, is 5-10 %
#:   of their limit on the validator's replays (``validate``'s feedback check measures it).
WALKABLE = ProblemOptions(split="limit_weighted", min_ds_duration=0.03, swing_clearance=0.01, max_landing_speed=0.2,
                          heel_landing_speed=0.4, friction_margin=0.15,
                          friction_load_reserve=0.02, torque_margin=0.10, zmp_margin=0.02,
                          min_normal_load=0.02)
PROFILES = {"walkable": WALKABLE, "paper": PAPER}


class GaitProblem:
    """Cost and constraints of one gait at one speed."""

    def __init__(self, robot: RobotParameters, gait: int, speed: float, *,
                 layout: GaitLayout | None = None, options: ProblemOptions = ProblemOptions(),
                 backoff: Mapping[tuple[str, str], np.ndarray] | None = None):
        """backoff: {(family, key): (n, c)} subtracted from that per-sample block (``Sampled``)
        on this problem's grid, so that the solver holds it ``>= backoff`` there (a tightening,
        ``optimise.solver``); the evaluation reports the tightened values."""
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number of m/s, got {speed!r}")
        self.robot, self.gait, self.speed = robot, gait, float(speed)
        self.layout = GaitLayout.for_gait(gait) if layout is None else layout
        if self.layout.gait != gait:
            raise ValueError(f"layout is for gait {self.layout.gait}, problem for gait {gait}")
        self.options = options
        self.s_ds = np.linspace(0.0, 1.0, options.n_ds_samples)
        self.s_ss = np.linspace(0.0, 1.0, options.n_ss_samples)
        self.w_ds, self.w_ss = simpson_weights(len(self.s_ds)), simpson_weights(len(self.s_ss))
        self.backoff = {k: np.asarray(v, float) for k, v in (backoff or {}).items()}

    def with_options(self, options: ProblemOptions) -> "GaitProblem":
        """The same gait with other options, and no back-off (it belongs to one grid)."""
        return GaitProblem(self.robot, self.gait, self.speed, layout=self.layout, options=options)

    def with_backoff(self, backoff: Mapping[tuple[str, str], np.ndarray] | None) -> "GaitProblem":
        return GaitProblem(self.robot, self.gait, self.speed, layout=self.layout,
                           options=self.options, backoff=backoff)

    def cost_gradient(self, batch: Evaluation, step: float) -> np.ndarray:
        """Forward-difference gradient of the cost through its torques, shape (n,).

        ``batch`` holds n + 1 evaluations: row 0 at P, row i at P displaced by ``step`` (in
        whatever variables the caller differentiates) in its i-th variable. Eq. (8) is
        C = (t_ds A_ds + t_ss A_ss) / L with A = sum_k w_k |tau_k|^2, so

            dC = (dt_ds A_ds + t_ds dA_ds + dt_ss A_ss + t_ss dA_ss - C dL) / L,
            dA = sum_k w_k 2 tau_k . dtau_k,

        with dtau, dt_ds, dt_ss, dL forward differences. The squares are differentiated
        exactly: a forward difference of C itself carries h C'' / 2, and C'' reaches ~1e5 in
        scaled variables (error ~6e-4 at h = 1e-8); through the torques the error is that of
        dtau only (~2e-6, as central differences of C). t_ds, t_ss and L are bilinear in the
        timing variables, so their forward differences along one variable are exact.
        """
        w_ds, w_ss = self.w_ds, self.w_ss
        traj, tau_ds, tau_ss = batch.trajectory, batch.torques_ds, batch.torques_ss
        diff = lambda a: (a[1:] - a[0]) / step  # noqa: E731 - forward difference, rows 1..n
        a_ds = np.einsum("n,nj->", w_ds, tau_ds[0] ** 2)
        a_ss = np.einsum("n,nj->", w_ss, tau_ss[0] ** 2)
        da_ds = 2.0 * np.einsum("n,nj,inj->i", w_ds, tau_ds[0], diff(tau_ds))
        da_ss = 2.0 * np.einsum("n,nj,inj->i", w_ss, tau_ss[0], diff(tau_ss))
        t_ds, t_ss, length = traj.t_ds, traj.t_ss, traj.step_length
        cost = (t_ds[0] * a_ds + t_ss[0] * a_ss) / length[0]
        grad = (diff(t_ds) * a_ds + t_ds[0] * da_ds + diff(t_ss) * a_ss + t_ss[0] * da_ss
                - cost * diff(length)) / length[0]
        if not np.all(np.isfinite(grad)):
            # A non-finite torque (outside the model's domain): the penalised cost's own
            # difference at least points back inside.
            return diff(batch.cost)
        return grad

    def cost_residuals(self, ev: Evaluation) -> np.ndarray:
        """Residuals r whose squares sum to the cost: C = sum(r**2), shape (..., m_r).

        Eq. (8) with Simpson's rule, C = (t_ds sum_k w_k |tau_k|^2 + t_ss sum_k w_k |tau_k|^2) / L,
        is a sum of squares of r_kj = sqrt(w_k t_phase / L) tau_kj (every w_k, t and L is
        positive). ``optimise.solver`` builds its Gauss-Newton model of the cost from their
        Jacobian. m_r = 6 (N_ds + N_ss).
        """
        traj = ev.trajectory
        lead = ev.torques_ss.shape[:-2]
        parts = []
        for tau, w, t in ((ev.torques_ds, self.w_ds, traj.t_ds), (ev.torques_ss, self.w_ss, traj.t_ss)):
            weight = np.sqrt(w * (np.asarray(t) / np.asarray(traj.step_length))[..., None])
            parts.append((weight[..., None] * tau).reshape(lead + (-1,)))
        return np.concatenate(parts, -1)

    def _step(self, params) -> "_Step":
        robot, gait = self.robot, self.gait
        traj = build_trajectory(robot, self.layout, params, self.speed, self.s_ds, self.s_ss)
        ds, ss = traj.ds, traj.ss
        tau_ds, r1_ds, r2_ds = double_support(robot, ds.q, ds.dq, ds.ddq, gait=gait,
                                              split=self.options.split)
        tau_ss, r1_ss = single_support(robot, ss.q, ss.dq, ss.ddq)
        return _Step(problem=self, trajectory=traj, torques_ds=tau_ds, torques_ss=tau_ss,
                     grf1_ds=r1_ds, grf2_ds=r2_ds, grf1_ss=r1_ss)

    def evaluate(self, params) -> Evaluation:
        step = self._step(params)
        traj, tau_ds, tau_ss = step.trajectory, step.torques_ds, step.torques_ss

        # Cost, Eq. (8).
        w_ds, w_ss = self.w_ds, self.w_ss
        effort = (traj.t_ds * np.einsum("n,...n->...", w_ds, np.sum(tau_ds**2, -1))
                  + traj.t_ss * np.einsum("n,...n->...", w_ss, np.sum(tau_ss**2, -1)))
        cost = effort / traj.step_length

        lead = cost.ndim
        constraints = {}
        for family in FAMILY_REGISTRY:
            values = []
            for block in family.blocks(step):
                if isinstance(block, Sampled):
                    block = block.values - self._backoff_of(family.name, block)
                values.append(np.reshape(block, block.shape[:lead] + (-1,)))
            constraints[family.name] = np.concatenate(values, -1)
        # SLSQP needs finite numbers everywhere inside the bounds.
        for f, v in constraints.items():
            constraints[f] = np.where(np.isfinite(v), v, NON_FINITE_PENALTY)
        cost = np.where(np.isfinite(cost), cost, 1e6 * COST_SCALE)
        return Evaluation(trajectory=traj, cost=cost, constraints=constraints, torques_ds=tau_ds,
                          torques_ss=tau_ss, grf1_ds=step.grf1_ds, grf2_ds=step.grf2_ds,
                          grf1_ss=step.grf1_ss)

    def _backoff_of(self, family: str, block: "Sampled"):
        offset = self.backoff.get((family, block.key))
        if offset is None:
            return 0.0
        if offset.shape != block.values.shape[-2:]:
            raise ValueError(f"back-off of {family} {block.key} has shape {offset.shape}, its "
                             f"block {block.values.shape[-2:]} on this grid")
        return offset

    def sampled(self, params) -> dict[tuple[str, str], "Sampled"]:
        """Every per-sample constraint block at one P (n_params,), by (family, key), before any
        back-off: what "holds on every sample" is judged on (``optimise.solver``)."""
        step = self._step(np.asarray(params, float))
        return {(family.name, block.key): block for family in FAMILY_REGISTRY
                for block in family.blocks(step) if isinstance(block, Sampled)}

    def on_written_grid(self, params) -> "GaitProblem":
        """This problem on the gait file's sample grid for P: each phase sampled uniformly at most
        ``MAX_SAMPLE_SPACING`` apart, both ends included (an odd count, for Simpson's rule)."""
        traj = build_trajectory(self.robot, self.layout, np.asarray(params, float), self.speed,
                                self.s_ds[[0, -1]], self.s_ss[[0, -1]])
        grid = dataclasses.replace(
            self.options,
            n_ds_samples=_odd_at_least(float(traj.t_ds) / MAX_SAMPLE_SPACING + 1),
            n_ss_samples=_odd_at_least(float(traj.t_ss) / MAX_SAMPLE_SPACING + 1))
        return self.with_options(grid)


def _odd_at_least(n: float) -> int:
    n = max(3, int(math.ceil(n)))
    return n if n % 2 else n + 1


@dataclass(frozen=True)
class _Step:
    """What the constraint families read: one evaluation's step, torques and reactions."""

    problem: GaitProblem
    trajectory: StepTrajectory
    torques_ds: np.ndarray
    torques_ss: np.ndarray
    grf1_ds: np.ndarray
    grf2_ds: np.ndarray
    grf1_ss: np.ndarray

    @property
    def weight(self) -> float:
        return self.problem.robot.total_mass * self.problem.robot.gravity

    @property
    def impulse_scale(self) -> float:
        return self.problem.robot.total_mass * IMPULSE_SCALE_SPEED

    @property
    def mu(self) -> float:
        return self.problem.robot.friction * (1.0 - self.problem.options.friction_margin)

    def forces(self) -> tuple[tuple[str, str, np.ndarray], ...]:
        """(key, phase, force) of each contact force, (..., N, 2 or 3: r_x, r_y and a flat foot's
        moment): both feet in double support, then the stance foot."""
        return (("foot1_ds", "ds", self.grf1_ds), ("foot2_ds", "ds", self.grf2_ds),
                ("foot1_ss", "ss", self.grf1_ss))

    def at_samples(self, key: str, phase: str, values, part: slice = slice(None)) -> Sampled:
        """values (..., n, c) on the samples ``part`` of the phase's grid."""
        grid = self.problem.s_ds if phase == "ds" else self.problem.s_ss
        return Sampled(key=key, phase=phase, s=grid[part], values=values)

    def impulses(self) -> list[np.ndarray]:
        """Each impact impulse, (..., 1, 2 or 3)."""
        traj = self.trajectory
        out = [traj.landing.impulse1[..., None, :2], traj.landing.impulse2[..., None, :]]
        if traj.forefoot is not None:
            out.append(traj.forefoot.impulse1[..., None, :2])
        return out


@dataclass(frozen=True)
class Sampled:
    """A block of per-sample constraints: values (..., n, c) at the normalised times s (n,) of one
    phase ("ds" or "ss"), flattened sample by sample into its family. key names the block within
    its family, the same with or without design margins."""

    key: str
    phase: str
    s: np.ndarray
    values: np.ndarray


#: A family's constraints: blocks of values (..., k), or per-sample blocks, concatenated in order.
Blocks = list["np.ndarray | Sampled"]


def _unilateral(st: _Step) -> Blocks:
    opts, weight = st.problem.options, st.weight
    floor = max(opts.min_normal_load, NORMAL_FORCE_FLOOR)
    blocks = []
    for key, phase, f in st.forces():
        load = f[..., 1] / weight - floor
        if f is st.grf2_ds:
            # The rear foot's last double-support sample is its planned lift-off, where its
            # load may fall to the paper's floor.
            load[..., -1] = f[..., -1, 1] / weight - NORMAL_FORCE_FLOOR
            if math.isfinite(opts.max_liftoff_load):
                blocks.append(opts.max_liftoff_load - f[..., -1:, 1] / weight)
        blocks.append(st.at_samples(key, phase, load[..., None]))
    for i in st.impulses():
        blocks.append((i[..., 1] + IMPULSE_TOLERANCE) / st.impulse_scale)
    return blocks


def _friction(st: _Step) -> Blocks:
    opts, weight, mu = st.problem.options, st.weight, st.mu
    blocks = []
    for key, phase, f in st.forces():
        held = f[..., 1] - opts.friction_load_reserve * weight
        blocks += [st.at_samples(key + "-", phase, ((mu * held - f[..., 0]) / weight)[..., None]),
                   st.at_samples(key + "+", phase, ((mu * held + f[..., 0]) / weight)[..., None])]
    for i in st.impulses():
        blocks.append((np.concatenate([mu * i[..., 1] - i[..., 0], mu * i[..., 1] + i[..., 0]], -1)
                       + IMPULSE_TOLERANCE) / st.impulse_scale)
    return blocks


def _zmp(st: _Step) -> Blocks:
    """The centre of pressure of each flat foot, and of each flat-foot impulse, on its sole."""
    robot, traj, weight = st.problem.robot, st.trajectory, st.weight
    impulse_moment = MOMENT_ARM_SCALE * st.impulse_scale
    force_moment = MOMENT_ARM_SCALE * weight
    d = st.problem.options.zmp_margin
    heel, toe = robot.heel_behind_ankle, robot.toe_ahead_of_ankle

    def sides(w, scale):  # (heel side, toe side), each (..., n)
        return ((w[..., 2] + (heel - d) * w[..., 1]) / scale,
                ((toe - d) * w[..., 1] - w[..., 2]) / scale)

    flat = [("foot1_ss", "ss", st.grf1_ss)]
    if st.problem.gait == 1:
        flat.append(("foot1_ds", "ds", st.grf1_ds))
    blocks = []
    for key, phase, w in flat:
        behind, ahead = sides(w, force_moment)
        blocks += [st.at_samples(key + " heel", phase, behind[..., None]),
                   st.at_samples(key + " toe", phase, ahead[..., None])]
    impulse = traj.landing.impulse1 if st.problem.gait == 1 else traj.forefoot.impulse1
    blocks.append(np.concatenate(sides(impulse[..., None, :], impulse_moment), -1))
    return blocks


def _clearance(st: _Step) -> Blocks:
    """Clearance and the direction of motion of feet at contact changes."""
    problem, traj = st.problem, st.trajectory
    robot, gait, opts = problem.robot, problem.gait, problem.options
    ds, ss = traj.ds, traj.ss
    inner = slice(1, -1)
    profile = opts.swing_clearance * np.sin(np.pi * problem.s_ss[inner])
    blocks = []

    def height(q, point, above=0.0):  # (..., n, 1) above ``above``, in units of HEIGHT_SCALE
        return ((point_position(robot, q, point)[..., 1] - above) / HEIGHT_SCALE)[..., None]

    for point in ("heel2", "toe2"):
        blocks.append(st.at_samples(point + "_ss", "ss", height(ss.q[..., inner, :], point, profile),
                                    inner))
    after_landing, before_forefoot = slice(1, None), slice(None, -1)
    blocks.append(st.at_samples("heel2_ds", "ds", height(ds.q[..., after_landing, :], "heel2"),
                                after_landing))
    if gait == 2:
        blocks.append(st.at_samples("toe1_ds", "ds", height(ds.q[..., before_forefoot, :], "toe1"),
                                    before_forefoot))

    def up(q, dq, point):  # vertical speed of a point
        return np.einsum("...j,...j->...", point_jacobian(robot, q, point)[..., 1, :], dq)

    lifts = [up(ds.q[..., 0, :], ds.dq[..., 0, :], "heel2")]  # rear heel rises after landing
    if gait == 2:
        lifts.append(up(ss.q[..., 0, :], ss.dq[..., 0, :], "toe2"))  # rear toe after forefoot
    blocks += [v[..., None] / FOOT_SPEED_SCALE for v in lifts]
    if gait == 1:
        # Eq. (32) held between samples at both ends of the swing, where a height is zero: the
        # rear toe leaves the floor at rest (pinned in double support), so it must accelerate
        # up; the flat landing's heel and toe arrive from above (a point rising onto the floor
        # was under it). The paper's optima lift off and land at almost no vertical speed, so
        # both bind; gait 2's toe leaves and its heel lands moving.
        rise = (up(ss.q[..., 0, :], ss.ddq[..., 0, :], "toe2")   # J_y ddq + (Jdot dq)_y
                + point_jdot_qdot(robot, ss.q[..., 0, :], ss.dq[..., 0, :], "toe2")[..., 1])
        blocks.append(rise[..., None] / FOOT_ACCELERATION_SCALE)
        blocks += [-up(traj.landing_q, traj.landing_dq_minus, point)[..., None] / FOOT_SPEED_SCALE
                   for point in ("heel2", "toe2")]
    landing_limit = opts.landing_limit(gait)
    descent = min(opts.min_landing_descent, landing_limit)
    if math.isfinite(landing_limit) or descent > 0:
        v = landing_velocity(robot, gait, traj.landing_q, traj.landing_dq_minus)
        if math.isfinite(landing_limit):
            blocks.append(_pm(v, landing_limit))
        if descent > 0:
            # Positive while the contact comes down faster than the minimum (v_y < 0: down).
            blocks.append(((-v[..., 1] - descent) / FOOT_SPEED_SCALE)[..., None])
    return blocks


def _knee(st: _Step) -> Blocks:
    """Knees and reach."""
    problem, traj = st.problem, st.trajectory
    min_reach = problem.options.min_reach_margin
    blocks = []
    for phase, q in (("ds", traj.ds.q), ("ss", traj.ss.q)):
        blocks.append(st.at_samples("knees_" + phase, phase, -joint_angles(q)[..., [1, 4]] / ANGLE_SCALE))
    blocks.append(st.at_samples("reach_ds", "ds",
                                ((traj.ds.reach_margin - min_reach) / HEIGHT_SCALE)[..., None]))
    blocks.append((traj.landing_reach - min_reach) / HEIGHT_SCALE)
    return blocks


def _actuator(quantity: str) -> Callable[[_Step], Blocks]:
    """Table IV's torque, velocity or power limit on both phases' samples, as 1 -+ value / limit;
    the torque limit less ``torque_margin``, in double support less ``ds_torque_margin`` too,
    and in single support's first moments less ``liftoff_torque_margin`` (``liftoff_window``)."""

    def blocks(st: _Step) -> Blocks:
        problem, traj = st.problem, st.trajectory
        lim, opts = problem.robot.limits, problem.options
        torque_limit = lim.torque * (1.0 - opts.torque_margin)
        ss_extra = 0.0
        if opts.liftoff_torque_margin > 0:  # (..., N_ss, 1): by time since single support began
            since = problem.s_ss * traj.t_ss[..., None]
            ss_extra = opts.liftoff_torque_margin * liftoff_window(since)[..., None]
        out = []
        for phase, tau, dq, extra in (("ds", st.torques_ds, traj.ds.dq, opts.ds_torque_margin),
                                      ("ss", st.torques_ss, traj.ss.dq, ss_extra)):
            if quantity == "torque":
                value, limit = tau, torque_limit - extra * lim.torque
            elif quantity == "velocity":
                value, limit = joint_rates(dq), lim.velocity
            else:
                value, limit = tau * joint_rates(dq), lim.power
            out.append(st.at_samples(phase, phase, _pm(value, limit)))   # (..., N, 12)
        return out

    return blocks


def _timing(st: _Step) -> Blocks:
    traj, opts = st.trajectory, st.problem.options
    blocks = [((traj.t_ss - opts.min_ss_duration) / TIME_SCALE)[..., None]]
    if opts.min_ds_duration > 0:
        blocks.append(((traj.t_ds - opts.min_ds_duration) / TIME_SCALE)[..., None])
    if math.isfinite(opts.max_ds_duration):
        blocks.append(((opts.max_ds_duration - traj.t_ds) / TIME_SCALE)[..., None])
    return blocks


@dataclass(frozen=True)
class Family:
    """One constraint family: its name, what its values are scaled by, and its constraints."""

    name: str
    scale: str
    blocks: Callable[[_Step], Blocks]


#: Every constraint family in ``Evaluation.stacked`` order (the module docstring's tables).
FAMILY_REGISTRY = (
    Family("unilateral", "W; impulses m x 0.1 m/s", _unilateral),
    Family("friction", "W; impulses m x 0.1 m/s", _friction),
    Family("zmp", "0.1 m x W; impulses 0.1 m x m x 0.1 m/s", _zmp),
    Family("clearance", "1 cm; foot speeds 0.1 m/s; the toe's rise 1 m/s^2; landing speed its limit",
           _clearance),
    Family("knee", "0.1 rad; reach 1 cm", _knee),
    Family("torque", "its limit", _actuator("torque")),
    Family("velocity", "its limit", _actuator("velocity")),
    Family("power", "its limit", _actuator("power")),
    Family("timing", "0.1 s", _timing),
)
FAMILIES = tuple(f.name for f in FAMILY_REGISTRY)
