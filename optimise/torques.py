"""Joint torques and ground reactions from a motion, by inverse dynamics (Section 4.3, Eq. 28).

Every function takes samples q, qd, qdd of shape (..., 9) and returns torques Gamma (..., 6), in
the joint order ``[ankle1, knee1, hip1, hip2, knee2, ankle2]``, and the ground reactions on each
foot in contact: ``r1``, ``r2`` of shape (..., 3) for a flat foot (``[r_x, r_y, M]``, M about
the sole point) or (..., 2) for a heel or toe (``[r_x, r_y]`` at that point).

Single support (Eq. 28): ``D qdd + N + Q = B Gamma + J_f1^T r1`` has 9 equations and 9 unknowns.

Double support is over-actuated. The paper's closed form (Eqs. 14-19 for gait 1, 21-26 for gait
2) splits Eq. (1) with ``B_perp`` (3 x 9, ``B_perp B = 0``) and ``B_plus`` (6 x 9, ``B_plus B = I``)
into three equations free of Gamma, which fix the reactions given the free ones, and six that
give Gamma; the free reactions (gait 1: r2 = [r2x, r2y]; gait 2: r2x) then minimise
``Gamma^T Gamma`` without constraints (Eqs. 19, 26).

``split="limit_weighted"`` is the same closed form in another metric: the free reactions minimise
``sum_j (Gamma_j / Gamma_max,j)^2``, each torque as a fraction of its Table IV limit. The paper's
metric counts a newton-metre at the knee (limit 10 N*m) as one at the hip (30 N*m), so its split
loads the knees, the weakest joints, the most; this one spreads the load over the chain by the
joints' strength. Both satisfy Eq. (1) exactly; only the internal force between the feet differs.

``split="constrained"`` solves instead, at each sample, the same small least-squares problem with
the unilateral, friction and flat-foot ZMP constraints included (the Remark of Section 4.3.2):
``min Gamma^T Gamma`` over the free reactions subject to ``r_iy >= 0``, ``|r_ix| <= mu r_iy`` and
``-l_f r1y <= M1 <= (L_f - l_f) r1y``. With one or two free variables it is solved exactly by
enumerating active sets, vectorised over samples. Where no free reaction satisfies every
constraint, the least-violating unconstrained optimum is kept, and the optimiser's constraints
reject the motion as the paper's method does.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np
from scipy.linalg import null_space

from .complex_step import zeros
from .dynamics import inverse_dynamics_rhs
from .kinematics import INPUT_MATRIX, contact_jacobian
from .parameters import RobotParameters

SPLITS = ("closed_form", "constrained", "limit_weighted")


@functools.lru_cache(maxsize=1)
def _b_perp_and_plus() -> tuple[np.ndarray, np.ndarray]:
    b_perp = null_space(INPUT_MATRIX.T).T      # (3, 9): B_perp B = 0
    b_plus = np.linalg.pinv(INPUT_MATRIX)      # (6, 9): B_plus B = I
    return b_perp, b_plus


def single_support(robot: RobotParameters, q, dq, ddq):
    """Eq. (28) on foot 1 flat: returns (Gamma (..., 6), r1 (..., 3))."""
    rhs = inverse_dynamics_rhs(robot, q, dq, ddq)
    jac = contact_jacobian(robot, q, 1, "flat")
    lead = rhs.shape[:-1]
    a = np.concatenate([np.broadcast_to(INPUT_MATRIX, lead + (9, 6)), np.swapaxes(jac, -1, -2)], -1)
    sol = np.linalg.solve(a, rhs[..., None])[..., 0]
    return sol[..., :6], sol[..., 6:]


def _split_terms(rhs, j_fixed_t, j_free_t):
    """Gamma = M - K r_free and r_fixed = F - G r_free (Eqs. 14-16 / 22-25).

    j_fixed_t: (..., 9, 3) columns of the reactions fixed by B_perp; j_free_t: (..., 9, k).
    """
    b_perp, b_plus = _b_perp_and_plus()
    inv_bj = np.linalg.inv(b_perp @ j_fixed_t)                 # (..., 3, 3): (B_perp J^T)^-1
    f = (inv_bj @ (b_perp @ rhs[..., None]))[..., 0]          # F = (B_perp J^T)^-1 B_perp rhs
    g = inv_bj @ (b_perp @ j_free_t)                           # G, likewise for the free columns
    # With the projector P = I - J^T (B_perp J^T)^-1 B_perp: M = B_plus P rhs and
    # K = B_plus P J_free^T, applied without forming P (9 x 9 per sample).
    m = (b_plus @ (rhs - (j_fixed_t @ f[..., None])[..., 0])[..., None])[..., 0]
    k = b_plus @ (j_free_t - j_fixed_t @ g)
    return m, k, f, g


def double_support(robot: RobotParameters, q, dq, ddq, *, gait: int, split: str = "closed_form"):
    """Torques and reactions in double support.

    gait 1: foot 1 flat, foot 2 on its toe; returns (Gamma, r1 (..., 3), r2 (..., 2)).
    gait 2: foot 1 on its heel, foot 2 on its toe; returns (Gamma, r1 (..., 2), r2 (..., 2)).
    """
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    if gait not in (1, 2):
        raise ValueError(f"gait must be 1 or 2, got {gait!r}")
    rhs = inverse_dynamics_rhs(robot, q, dq, ddq)
    j2t = np.swapaxes(contact_jacobian(robot, q, 2, "toe"), -1, -2)  # (..., 9, 2)
    if gait == 1:
        j_fixed_t = np.swapaxes(contact_jacobian(robot, q, 1, "flat"), -1, -2)   # r1: 3 columns
        j_free_t = j2t                                                          # r2x, r2y free
    else:
        j1t = np.swapaxes(contact_jacobian(robot, q, 1, "heel"), -1, -2)
        j_fixed_t = np.concatenate([j1t, j2t[..., 1:2]], -1)   # r1x, r1y, r2y fixed (Eq. 22)
        j_free_t = j2t[..., 0:1]                               # r2x free
    m, k, f, g = _split_terms(rhs, j_fixed_t, j_free_t)
    # The metric the split minimises: Gamma^T Gamma, or each torque as a fraction of its limit.
    w = 1.0 / robot.limits.torque if split == "limit_weighted" else np.ones(6)
    mw, kw = w * m, w[:, None] * k
    # Unconstrained minimiser of |W (M - K r)|^2 (Eqs. 19, 26 with W = I).
    free = np.linalg.solve(np.einsum("...ki,...kj->...ij", kw, kw),
                           np.einsum("...ki,...k->...i", kw, mw)[..., None])[..., 0]
    if split == "constrained":
        free = _constrained_free(robot, gait, m, k, f, g, free)
    gamma = m - np.einsum("...ij,...j->...i", k, free)
    fixed = f - np.einsum("...ij,...j->...i", g, free)
    if gait == 1:
        return gamma, fixed, free
    r1 = fixed[..., :2]
    r2 = np.stack([free[..., 0], fixed[..., 2]], -1)
    return gamma, r1, r2


# ---------------------------------------------------------------------------------------------
# Constrained split
# ---------------------------------------------------------------------------------------------

def _contact_rows(robot: RobotParameters, gait: int):
    """Linear constraints ``c . r_all >= 0`` on the stacked reactions, as rows of a matrix.

    r_all = [r1 (3 or 2), r2 (2)] in the order the gait returns them.
    """
    mu, heel, toe = robot.friction, robot.heel_behind_ankle, robot.toe_ahead_of_ankle
    rows = []
    n1 = 3 if gait == 1 else 2
    for offset in (0, n1):
        x, y = offset, offset + 1
        for cx, cy in [(0.0, 1.0), (-1.0, mu), (1.0, mu)]:  # r_y >= 0, mu r_y -/+ r_x >= 0
            row = np.zeros(n1 + 2)
            row[x], row[y] = cx, cy
            rows.append(row)
    if gait == 1:  # ZMP inside the flat front foot: M + l_f r_y >= 0, (L_f - l_f) r_y - M >= 0
        rows.append(np.array([0.0, heel, 1.0, 0.0, 0.0]))
        rows.append(np.array([0.0, toe, -1.0, 0.0, 0.0]))
    return np.array(rows)


def _constrained_free(robot, gait, m, k, f, g, free_unconstrained):
    """Exact per-sample solution of min |M - K r|^2 s.t. the contact constraints (see module doc).

    All reactions are affine in the free ones: r_all = a + E r_free. Candidates are the
    unconstrained minimiser and the minimisers on every one or two active constraints; the best
    feasible candidate wins.
    """
    nfree = k.shape[-1]
    lead = m.shape[:-1]
    # r_all = a + E r_free, in the order [r1, r2].
    if gait == 1:
        a = np.concatenate([f, np.zeros(lead + (2,))], -1)
        e = np.concatenate([-g, np.broadcast_to(np.eye(2), lead + (2, 2))], -2)
    else:  # fixed = [r1x, r1y, r2y], free = [r2x]
        zero = np.zeros(lead + (1,))
        a = np.concatenate([f[..., :2], zero, f[..., 2:3]], -1)
        e = np.concatenate([-g[..., :2, :], np.ones(lead + (1, 1)), -g[..., 2:3, :]], -2)
    rows = _contact_rows(robot, gait)                       # (c, n_r)
    ca = np.einsum("cr,...r->...c", rows, a)                # constraint value at r_free = 0
    ce = np.einsum("cr,...rj->...cj", rows, e)              # its gradient in r_free
    hess = np.einsum("...ki,...kj->...ij", k, k)
    grad0 = -np.einsum("...ki,...k->...i", k, m)            # cost = r H r + 2 grad0 r + const

    def cost(r):
        res = m - np.einsum("...ij,...j->...i", k, r)
        return np.einsum("...i,...i->...", res, res)

    def feasible(r, tol=1e-9):
        vals = np.real(ca + np.einsum("...cj,...j->...c", ce, r))  # decided on the real part
        return np.all(vals >= -tol * (1 + np.abs(np.real(ca))), axis=-1)

    best = free_unconstrained.copy()
    best_cost = np.where(feasible(best), cost(best), np.inf)
    n_c = rows.shape[0]
    for size in range(1, nfree + 1):
        for active in itertools.combinations(range(n_c), size):
            act = list(active)
            a_act = ce[..., act, :]                                  # (..., s, nfree)
            b_act = -ca[..., act]
            # KKT of min r H r + 2 grad0 r s.t. a_act r = b_act.
            kkt = zeros(lead + (nfree + size, nfree + size), hess, a_act)
            kkt[..., :nfree, :nfree] = hess
            kkt[..., :nfree, nfree:] = np.swapaxes(a_act, -1, -2)
            kkt[..., nfree:, :nfree] = a_act
            rhs = np.concatenate([-grad0, b_act], -1)
            det = np.real(np.linalg.det(kkt))
            ok = np.abs(det) > 1e-12 * (1 + np.abs(np.real(hess)).max(axis=(-1, -2)) ** nfree)
            safe = np.where(ok[..., None, None], kkt, np.eye(nfree + size))
            sol = np.linalg.solve(safe, rhs[..., None])[..., 0][..., :nfree]
            c = np.where(ok & feasible(sol), cost(sol), np.inf)
            better = np.real(c) < np.real(best_cost)
            best = np.where(better[..., None], sol, best)
            best_cost = np.where(better, c, best_cost)
    return best
