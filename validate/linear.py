"""MuJoCo's linearisation along a trajectory, and the discrete Riccati recursion for its gains.

``linearise`` gives, at each sample k of a trajectory of states x_k and torques u_k, the
discrete map of one servo sample (``servo.SERVO_PERIOD``)

    dx_{k+1} = A_k dx_k + B_k du_k,   A_k (18, 18), B_k (18, 6),

from MuJoCo's own finite differences (``mujoco.mjd_transitionFD``, centred), through the soft
contacts as they are at x_k. States are MuJoCo's nine coordinates and their rates (every joint
of the planar model is a hinge or a slide, so a state's tangent is its difference).

``riccati_gains`` runs the backward recursion of the finite-horizon linear-quadratic regulator
for the cost sum_k dx_k^T Q dx_k + du_k^T R du_k,

    K_k = (R + B_k^T S_{k+1} B_k)^-1 B_k^T S_{k+1} A_k,
    S_k = Q + A_k^T S_{k+1} (A_k - B_k K_k),

so that du_k = -K_k dx_k. A periodic gait closes the sequence on itself: the state after its
last sample is the first sample's of the next step with the legs relabelled, so S after the last
sample is the first sample's S permuted; the recursion is swept until the gains of a sweep equal
the last's to ``PERIODIC_TOLERANCE``.

Everything here runs in MuJoCo's own matrix routines (``mju_mulMatMat``, ``mju_cholFactor``,
...), not in numpy's BLAS: the gains, and every replay that uses them, come out bit for bit the
same whichever BLAS kernels a machine's CPU selects.
"""

from __future__ import annotations

import mujoco
import numpy as np

#: State size of the planar model: nine coordinates and nine rates.
NX = 18
#: Perturbation of ``mjd_transitionFD``: small against every state's scale, large against the
#: solver's rounding.
FD_EPS = 1e-6
#: A periodic recursion has converged when no gain of a sweep differs from the last sweep's by
#: more than this fraction of the largest gain.
PERIODIC_TOLERANCE = 1e-10
#: Sweeps of a periodic recursion at most (a gait's converges in a handful: each sweep is a
#: whole step of a stabilised gait).
MAX_SWEEPS = 30
#: Samples of the horizon of a constant system's regulator (``steady_gain``): 2 s of 1 ms
#: samples, longer than any of its controllable modes takes to settle. (A standing robot has a
#: neutral mode no torque moves, its sliding on the floor, whose cost grows with the horizon,
#: so the recursion has no infinite-horizon limit to converge to.)
STEADY_HORIZON = 2000


def linearise(model: mujoco.MjModel, states: np.ndarray, ctrls: np.ndarray,
              data: mujoco.MjData | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A (n, 18, 18), B (n, 18, nu) of one step of ``model`` at each of ``states`` (n, 18) with
    ``ctrls`` (n, nu) held. ``model``'s time step must be the servo's sample."""
    data = mujoco.MjData(model) if data is None else data
    n, nv = states.shape[0], model.nv
    a = np.zeros((n, 2 * nv, 2 * nv))
    b = np.zeros((n, 2 * nv, model.nu))
    for k in range(n):
        mujoco.mj_resetData(model, data)
        data.qpos[:], data.qvel[:] = states[k, :nv], states[k, nv:]
        data.ctrl[:] = ctrls[k]
        mujoco.mj_forward(model, data)
        mujoco.mjd_transitionFD(model, data, FD_EPS, True, a[k], b[k], None, None)
    return a, b


class _Riccati:
    """Work arrays of one backward step (sizes nx, nu), all C-contiguous."""

    def __init__(self, nx: int, nu: int, q: np.ndarray, r: np.ndarray):
        self.q, self.r = np.ascontiguousarray(q, float), np.ascontiguousarray(r, float)
        self.bs = np.empty((nu, nx))
        self.m = np.empty((nu, nu))
        self.n = np.empty((nu, nx))
        self.minv = np.empty((nu, nu))
        self.col = np.empty(nu)
        self.unit = np.eye(nu)
        self.bk = np.empty((nx, nx))
        self.sa = np.empty((nx, nx))
        self.ata = np.empty((nx, nx))

    def step(self, a: np.ndarray, b: np.ndarray, s: np.ndarray, k_out: np.ndarray) -> np.ndarray:
        """K into ``k_out`` and the new S (returned) from A, B and the next sample's S."""
        mujoco.mju_mulMatTMat(self.bs, b, s)            # B^T S
        mujoco.mju_mulMatMat(self.m, self.bs, b)        # B^T S B
        self.m += self.r
        mujoco.mju_mulMatMat(self.n, self.bs, a)        # B^T S A
        mujoco.mju_cholFactor(self.m, 0.0)
        for j in range(self.unit.shape[0]):
            mujoco.mju_cholSolve(self.col, self.m, self.unit[j])
            self.minv[:, j] = self.col
        mujoco.mju_mulMatMat(k_out, self.minv, self.n)  # K
        mujoco.mju_mulMatMat(self.bk, b, k_out)
        np.subtract(a, self.bk, out=self.bk)            # A - B K
        mujoco.mju_mulMatMat(self.sa, s, self.bk)
        mujoco.mju_mulMatTMat(self.ata, a, self.sa)     # A^T S (A - B K)
        new = self.q + self.ata
        return 0.5 * (new + new.T)


def riccati_gains(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray, *,
                  wrap: np.ndarray | None = None, terminal: np.ndarray | None = None) -> np.ndarray:
    """K (n, nu, nx) of the regulator along A (n, nx, nx), B (n, nx, nu) with weights Q (nx, nx),
    R (nu, nu).

    ``wrap``: a permutation of the state (nx,) for a periodic sequence (the sample after the last
    is the first with the state permuted); the recursion is swept until it converges. Without
    it the sequence ends with the cost-to-go ``terminal`` (default Q).
    """
    n, nx, nu = b.shape
    a = np.ascontiguousarray(a, float)
    b = np.ascontiguousarray(b, float)
    work = _Riccati(nx, nu, q, r)
    gains = np.empty((n, nu, nx))
    s = np.array(q if terminal is None else terminal, dtype=float)
    sweeps = 1 if wrap is None else MAX_SWEEPS
    previous = None
    for _ in range(sweeps):
        for k in range(n - 1, -1, -1):
            s = work.step(a[k], b[k], s, gains[k])
        if wrap is None:
            break
        s = np.ascontiguousarray(s[np.ix_(wrap, wrap)])
        if previous is not None:
            change = float(np.max(np.abs(gains - previous)))
            if change <= PERIODIC_TOLERANCE * float(np.max(np.abs(gains))):
                break
        previous = gains.copy()
    return gains


def steady_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray, *,
                horizon: int = STEADY_HORIZON) -> np.ndarray:
    """K (nu, nx) of the regulator of one constant A (nx, nx), B (nx, nu) over ``horizon``
    samples, at its start."""
    work = _Riccati(a.shape[0], b.shape[1], q, r)
    a, b = np.ascontiguousarray(a, float), np.ascontiguousarray(b, float)
    s = np.array(q, dtype=float)
    gain = np.empty((b.shape[1], a.shape[0]))
    for _ in range(horizon):
        s = work.step(a, b, s, gain)
    return gain


__all__ = ["FD_EPS", "MAX_SWEEPS", "NX", "PERIODIC_TOLERANCE", "STEADY_HORIZON", "linearise", "riccati_gains",
           "steady_gain"]
