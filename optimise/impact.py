"""Inelastic impacts (Eqs. 3-6), the leg relabelling of Eq. (7), and flat-foot ZMP.

Impact model
------------
An impact is a velocity jump at fixed q: with the contact set after the impact stacked in J
(k rows),

    D(q) (qd+ - qd-) = J(q)^T i      (impulse balance)
    J(q) qd+        = 0              (the contacts after impact do not move)

solved as one (9 + k) linear system. ``i`` is the ground's impulse on the feet, in the rows of
J: ``[i_x, i_y, i_M]`` for a flat foot (moment about the sole point), ``[i_x, i_y]`` at a heel or
toe. The kinetic energy never grows (the jump is the projection of qd- onto the constraint
manifold in the metric D).

The paper's three impacts:

=============== ======= ================================ ===================================
name            Eq.     contacts after the impact        when
=============== ======= ================================ ===================================
``flat``        (4)     foot 1 flat, foot 2 on its toe   gait 1 landing
``heel``        (5)     foot 1 on its heel, foot 2 toe   gait 2 landing
``forefoot``    (6)     foot 1 flat, foot 2 lifts off    gait 2, end of double support
=============== ======= ================================ ===================================

Foot 1 is the landing (front) foot here, i.e. these are written *after* relabelling.

Relabelling (Eq. 7, docs/paper.md erratum 1)
--------------------------------------------
``relabel`` swaps qf1<->qf2, q1<->q4, q2<->q3, keeps q5 and y, permutes the rates the same
way, and measures the new x from the new stance origin: the ground point under the new stance
foot's ankle when that foot is flat, i.e. its heel's x plus l_f. Both gaits keep foot 1's heel
fixed for the whole step, so within a step that origin does not move; a state whose own stance
origin is at x = 0 relabels back to itself when relabelled twice.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from gaitspec import SWAP_COORDINATES

from .complex_step import zeros
from .dynamics import kinetic_energy, mass_matrix
from .kinematics import CONTACT_ROWS, ModelInputError, X, as_state, point_position, stacked_contact_jacobian
from .parameters import RobotParameters


class ImpactKind(str, enum.Enum):
    """The paper's impacts, named as in the gait file's ``impacts[].kind``."""

    FLAT = "flat"          # Eq. (4)
    HEEL = "heel"          # Eq. (5)
    FOREFOOT = "forefoot"  # Eq. (6)


#: Contact set just after each impact, as (foot, contact kind) pairs.
IMPACT_CONTACTS: dict[ImpactKind, tuple[tuple[int, str], ...]] = {
    ImpactKind.FLAT: ((1, "flat"), (2, "toe")),
    ImpactKind.HEEL: ((1, "heel"), (2, "toe")),
    ImpactKind.FOREFOOT: ((1, "flat"),),
}


@dataclass(frozen=True)
class ImpactResult:
    """Outcome of one impact.

    dq_plus: (..., 9) rates just after. impulse1: (..., 3) flat or (..., 2) heel/toe, ground on
    foot 1. impulse2: (..., 2) at foot 2's toe, or (..., 0) when foot 2 is not involved.
    energy_before, energy_after: (...) kinetic energies, J.
    """

    kind: ImpactKind
    dq_plus: np.ndarray
    impulse1: np.ndarray
    impulse2: np.ndarray
    energy_before: np.ndarray
    energy_after: np.ndarray

    @property
    def energy_loss(self) -> np.ndarray:
        """Kinetic energy dissipated by the impact, J (non-negative)."""
        return self.energy_before - self.energy_after


def solve_impact(inertia: np.ndarray, jac: np.ndarray, dq_minus: np.ndarray):
    """Solve D (qd+ - qd-) = J^T i, J qd+ = 0 for (qd+, i).

    inertia: (..., 9, 9); jac: (..., k, 9); dq_minus: (..., 9). Returns ((..., 9), (..., k)).
    """
    n, k = inertia.shape[-1], jac.shape[-2]
    lead = np.broadcast_shapes(inertia.shape[:-2], jac.shape[:-2], dq_minus.shape[:-1])
    kkt = zeros(lead + (n + k, n + k), inertia, jac)
    kkt[..., :n, :n] = inertia
    kkt[..., :n, n:] = -np.swapaxes(jac, -1, -2)
    kkt[..., n:, :n] = jac
    rhs = zeros(lead + (n + k,), inertia, dq_minus)
    rhs[..., :n] = np.einsum("...ij,...j->...i", inertia, dq_minus)
    sol = np.linalg.solve(kkt, rhs[..., None])[..., 0]
    return sol[..., :n], sol[..., n:]


def impact(robot: RobotParameters, q, dq_minus, kind: ImpactKind | str) -> ImpactResult:
    """Apply the impact ``kind`` (Eq. 4, 5 or 6) at configuration q to rates dq_minus."""
    try:
        kind = ImpactKind(kind)
    except ValueError:
        raise ModelInputError(f"impact kind must be one of {[k.value for k in ImpactKind]}, "
                              f"got {kind!r}") from None
    q, dq_minus = as_state(q, "q"), as_state(dq_minus, "dq_minus")
    contacts = IMPACT_CONTACTS[kind]
    inertia = mass_matrix(robot, q)
    dq_plus, impulse = solve_impact(inertia, stacked_contact_jacobian(robot, q, contacts), dq_minus)
    n1 = CONTACT_ROWS[contacts[0][1]]
    return ImpactResult(
        kind=kind,
        dq_plus=dq_plus,
        impulse1=impulse[..., :n1],
        impulse2=impulse[..., n1:],
        energy_before=kinetic_energy(robot, q, dq_minus),
        energy_after=kinetic_energy(robot, q, dq_plus),
    )


# Permutation of Eq. (7) (docs/paper.md, erratum 1): new[i] = old[_SWAP[i]].
_SWAP = np.array(SWAP_COORDINATES)


def stance_origin_x(robot: RobotParameters, q) -> np.ndarray:
    """x of foot 1's stance origin: its heel's x plus l_f (where its sole point sits when flat)."""
    return point_position(robot, q, "heel1")[..., 0] + robot.heel_behind_ankle


def relabel(robot: RobotParameters, q, dq) -> tuple[np.ndarray, np.ndarray]:
    """Swap the legs' labels (Eq. 7 as intended) and re-origin x on the new stance foot.

    q, dq: (..., 9) in the labels before the swap. Returns (q+, dq+) in the new labels, where
    the new foot 1 is the old foot 2 and x is measured from its stance origin.
    """
    q, dq = as_state(q, "q"), as_state(dq, "dq")
    new_origin = point_position(robot, q, "heel2")[..., 0] + robot.heel_behind_ankle
    q_new = q[..., _SWAP].copy()
    q_new[..., X] -= new_origin
    return q_new, dq[..., _SWAP].copy()


def flat_foot_zmp(wrench) -> np.ndarray:
    """Centre of pressure of a flat foot, l_ZMP = M / r_y, m forward of the sole point.

    wrench: (..., 3) = [r_x, r_y, M], M about the sole point (docs/conventions.md). Where r_y <= 0
    the foot carries no load and the CoP is undefined: NaN is returned there.
    """
    wrench = as_state(wrench, "wrench", size=3)
    ry = wrench[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ry > 0, wrench[..., 2] / np.where(ry > 0, ry, 1.0), np.nan)


def point_force_moment(robot: RobotParameters, q, foot: int, point: str, force) -> np.ndarray:
    """Moment about foot ``foot``'s sole point of a force applied at its heel or toe, (...).

    This is the M entry of the gait file's 3-component wrench for a heel or toe contact.
    """
    if point not in ("heel", "toe"):
        raise ModelInputError(f"point must be 'heel' or 'toe', got {point!r}")
    force = as_state(force, "force", size=2)
    arm = point_position(robot, q, f"{point}{foot}") - point_position(robot, q, f"sole{foot}")
    return arm[..., 0] * force[..., 1] - arm[..., 1] * force[..., 0]
