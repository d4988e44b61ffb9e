"""Closed-form inverse kinematics of one planar leg (hip -> knee -> ankle), vectorised.

Conventions (those of ``optimise.kinematics``)
-----------------------------------------------
Planar, x forward, y up, angles counterclockwise positive. Both leg angles are *absolute*,
measured against the downward vertical:

- thigh, length ``l2 = robot.thigh_length``: ``knee = hip + l2 * (sin q_thigh, -cos q_thigh)``;
- shin, length ``l1 = robot.shin_length``: ``ankle = knee + l1 * (sin q_shin, -cos q_shin)``.

For leg 1 these are ``q2`` (thigh) and ``q1`` (shin) of the state vector, for leg 2 ``q3`` and
``q4``. The relative knee angle is ``q_shin - q_thigh``.

Branch
------
For a hip-to-ankle distance strictly between ``|l1 - l2|`` and ``l1 + l2`` two knee positions
close the chain. This module always returns the **flexed** (human-like) one: the knee lies in
front of the hip-ankle line (to the left of the hip->ankle direction), i.e.
``q_shin - q_thigh <= 0``, with ``q_shin - q_thigh`` in ``[-pi, 0]``. The counterflexed branch
(``q_shin - q_thigh > 0``) is never produced. With ``phi = atan2(dx, -dy)`` the direction of
``d = ankle - hip`` against the downward vertical (in ``(-pi, pi]``), the angles are
``q_thigh = phi + (hip's interior angle)`` and ``q_shin = phi - (ankle's interior angle)``; they
are not wrapped further, so ``q_thigh`` lies in ``(-pi, 2 pi)`` and ``q_shin`` in
``(-2 pi, pi]``.

Reach margin (sign contract)
----------------------------
``reach_margin = (l1 + l2) - |ankle - hip|`` in metres. Positive means the leg is short of
full extension, zero is the straight leg, **negative means the ankle is out of reach**.
Nothing is clamped: where the ankle is out of reach (beyond ``l1 + l2``, closer than
``|l1 - l2|``, on the hip itself, or with a reach margin below the caller's
``min_reach_margin``), ``leg_angles`` returns NaN angles with the true reach margin, and
``leg_angles_strict`` raises ``LegReachError``. The comparison is exact: a straight leg whose
distance rounds one ulp beyond ``l1 + l2`` is out of reach.

Near full extension the angles stay well defined and accurate (they are computed with
``atan2`` of Heron's product, in which the reach margin appears as a factor, not with
``arccos``), but the leg Jacobian becomes singular: its determinant is
``l1 * l2 * sin(q_shin - q_thigh)``, and ``|sin(q_shin - q_thigh)|`` is about
``sqrt(2 (l1 + l2) reach_margin / (l1 l2))``, so leg rates grow like ``1 / sqrt(reach_margin)``.
That is what ``reach_margin`` is for: the optimiser constrains it away from zero.

Rates and accelerations
-----------------------
``leg_rates`` and ``leg_accels`` solve the chain's 2x2 velocity / acceleration equations in
closed form (Cramer's rule, no finite differences). Where the determinant is exactly zero
(straight or fully folded leg) they return non-finite values (+-inf where the requested motion
is infeasible, NaN where it is feasible but the thigh/shin split is undefined); near it they
return the true, large, rates. They never clamp, and emit no floating-point warnings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .complex_step import as_array, atan2, hypot
from .kinematics import ModelInputError, as_state
from .parameters import RobotParameters

PLANAR = 2  # entries (x, y) of a point, a velocity or an acceleration


class LegReachError(ValueError):
    """The ankle cannot be reached by the leg (raised by ``leg_angles_strict``)."""


@dataclass(frozen=True, eq=False)
class LegIK:
    """Inverse-kinematics solution of one leg, arrays of the samples' shape (...,).

    thigh, shin: absolute angles against the downward vertical, rad, flexed branch; NaN where
    the ankle is out of reach. reach_margin: ``(l1 + l2) - |ankle - hip|``, m; negative means
    the ankle is out of reach (always finite, also where the angles are NaN).
    """

    thigh: np.ndarray
    shin: np.ndarray
    reach_margin: np.ndarray

    @property
    def knee(self) -> np.ndarray:
        """Relative knee angle ``shin - thigh``, rad: in [-pi, 0] (flexed), NaN out of reach."""
        return self.shin - self.thigh


class ThighShin(NamedTuple):
    """A (thigh, shin) pair of arrays of the samples' shape: rates (rad/s) or accelerations."""

    thigh: np.ndarray
    shin: np.ndarray


# --------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------

def _segment_lengths(robot: RobotParameters) -> tuple[float, float]:
    """(l1, l2) = (shin, thigh) lengths; both must be positive for the chain to be a leg."""
    shin_length, thigh_length = float(robot.shin_length), float(robot.thigh_length)
    if not (shin_length > 0 and thigh_length > 0):
        raise ModelInputError(
            f"leg IK needs positive segment lengths, got shin_length={shin_length!r}, "
            f"thigh_length={thigh_length!r}")
    return shin_length, thigh_length


def _points(hip, ankle) -> tuple[np.ndarray, np.ndarray]:
    """hip, ankle as finite (..., 2) arrays broadcast to one shape."""
    hip, ankle = as_state(hip, "hip", PLANAR), as_state(ankle, "ankle", PLANAR)
    try:
        return np.broadcast_arrays(hip, ankle)
    except ValueError:
        raise ModelInputError(
            f"hip and ankle sample shapes do not broadcast: {hip.shape} and {ankle.shape}"
        ) from None


def _sample_arrays(names: tuple[str, ...], values: tuple, vector_name: str,
                   vector: np.ndarray) -> list[np.ndarray]:
    """Angle-like inputs as float arrays of shape ``vector.shape[:-1]``.

    NaN and inf are allowed: they are this module's own out-of-reach and singularity markers
    and propagate sample by sample.
    """
    samples = vector.shape[:-1]
    arrays = []
    for name, value in zip(names, values, strict=True):
        try:
            arr = as_array(value)
        except (TypeError, ValueError) as exc:
            raise ModelInputError(f"{name} must be numeric: {exc}") from None
        if arr.shape != samples:
            raise ModelInputError(
                f"{name} must have the sample shape {samples} of {vector_name} "
                f"{vector.shape}, got {arr.shape}")
        arrays.append(arr)
    return arrays


def _check_min_reach_margin(min_reach_margin) -> float:
    try:
        value = float(min_reach_margin)
    except (TypeError, ValueError):
        raise ModelInputError(
            f"min_reach_margin must be a number, got {min_reach_margin!r}") from None
    if not (np.isfinite(value) and value >= 0):
        raise ModelInputError(
            f"min_reach_margin must be finite and non-negative (m), got {min_reach_margin!r}")
    return value


# --------------------------------------------------------------------------------------------
# Positions
# --------------------------------------------------------------------------------------------

def _solve_leg(robot: RobotParameters, hip, ankle, min_reach_margin: float):
    """The flexed solution, the hip-to-ankle distance and the in-reach mask."""
    shin_length, thigh_length = _segment_lengths(robot)
    hip, ankle = _points(hip, ankle)
    rel = ankle - hip
    distance = hypot(rel[..., 0], rel[..., 1])
    reach = shin_length + thigh_length
    folded_reach = abs(shin_length - thigh_length)
    reach_margin = reach - distance
    real_distance, real_margin = np.real(distance), np.real(reach_margin)  # the decisions' part
    in_reach = ((real_distance > 0) & (real_distance >= folded_reach)
                & (real_margin >= min_reach_margin))

    # Heron: (4 * triangle area)^2 = (L + D)(L - D)(D - |l1 - l2|)(D + |l1 - l2|). Every factor is
    # non-negative in reach, and (L - D) is the reach margin itself, so the interior angles
    # below stay accurate at full extension (where arccos of a cosine near 1 would not).
    heron = ((reach + distance) * reach_margin
             * (distance - folded_reach) * (distance + folded_reach))
    four_area = np.sqrt(np.where(in_reach, heron, 0.0))
    dist_sq = distance * distance
    hip_interior = atan2(four_area, dist_sq + thigh_length**2 - shin_length**2)
    ankle_interior = atan2(four_area, dist_sq + shin_length**2 - thigh_length**2)
    leg_direction = atan2(rel[..., 0], -rel[..., 1])  # hip->ankle against downward vertical

    thigh = np.where(in_reach, leg_direction + hip_interior, np.nan)
    shin = np.where(in_reach, leg_direction - ankle_interior, np.nan)
    return LegIK(thigh=thigh, shin=shin, reach_margin=reach_margin), distance, in_reach


def leg_angles(robot: RobotParameters, hip, ankle, *, min_reach_margin: float = 0.0) -> LegIK:
    """Absolute thigh and shin angles placing the ankle at ``ankle`` from the hip at ``hip``.

    hip, ankle: positions (..., 2), m, finite; their leading (sample) axes broadcast.
    min_reach_margin: smallest accepted reach margin, m (>= 0). The default 0 accepts every
    geometrically reachable ankle, the straight leg included; a positive value also rejects
    nearly straight legs.

    Returns LegIK with ``thigh``, ``shin`` (flexed branch, ``shin - thigh`` in [-pi, 0]) and
    ``reach_margin = (l1 + l2) - |ankle - hip|`` (negative: out of reach). Samples that cannot
    be solved -- distance above ``l1 + l2`` (negative margin), below ``|l1 - l2|``, zero, or a
    margin below ``min_reach_margin`` -- get NaN angles (never clamped angles) and their true
    reach margin; the other samples are unaffected. Use ``leg_angles_strict`` to raise instead.

    Raises ModelInputError (a ValueError) for malformed input: non-numeric, NaN or infinite
    coordinates, a last axis other than 2, unbroadcastable shapes, a negative min_reach_margin.
    """
    min_reach_margin = _check_min_reach_margin(min_reach_margin)
    return _solve_leg(robot, hip, ankle, min_reach_margin)[0]


def _out_of_reach_message(robot: RobotParameters, distance: np.ndarray, reach_margin: np.ndarray,
                          in_reach: np.ndarray, min_reach_margin: float) -> str:
    out = ~in_reach
    first = tuple(int(i) for i in np.argwhere(out)[0])
    dist, margin = float(distance[first]), float(reach_margin[first])
    reach = robot.shin_length + robot.thigh_length
    folded_reach = abs(robot.shin_length - robot.thigh_length)
    if dist < folded_reach:
        reason = (f"hip-to-ankle distance {dist:.9g} m is below the folded-leg reach "
                  f"|l1 - l2| = {folded_reach:.9g} m")
    elif dist == 0:
        reason = ("hip and ankle coincide (hip-to-ankle distance 0 m), "
                  "so the leg direction is undefined")
    elif margin < 0:
        reason = (f"hip-to-ankle distance {dist:.9g} m exceeds the leg reach "
                  f"l1 + l2 = {reach:.9g} m by {-margin:.3g} m")
    else:
        reason = (f"hip-to-ankle distance {dist:.9g} m leaves a reach margin of {margin:.3g} m, "
                  f"below min_reach_margin = {min_reach_margin:.3g} m "
                  f"(leg reach l1 + l2 = {reach:.9g} m)")
    where = f" at sample {first}" if first else ""
    count = f" ({int(out.sum())} of {out.size} samples)" if out.size > 1 else ""
    return f"ankle out of reach{where}: {reason}{count}"


def leg_angles_strict(robot: RobotParameters, hip, ankle, *,
                      min_reach_margin: float = 0.0) -> LegIK:
    """``leg_angles``, but raise LegReachError if any sample is out of reach.

    The one-line message names the first offending sample (its index, for more than one
    sample), its hip-to-ankle distance and the reach it violates, and how many samples fail.
    On success every angle of the returned LegIK is finite. Malformed input raises
    ModelInputError as in ``leg_angles``.
    """
    min_reach_margin = _check_min_reach_margin(min_reach_margin)
    solution, distance, in_reach = _solve_leg(robot, hip, ankle, min_reach_margin)
    if not np.all(in_reach):
        raise LegReachError(_out_of_reach_message(robot, distance, solution.reach_margin,
                                                  in_reach, min_reach_margin))
    return solution


# --------------------------------------------------------------------------------------------
# Rates and accelerations
# --------------------------------------------------------------------------------------------

def _solve_leg_jacobian(robot: RobotParameters, thigh: np.ndarray, shin: np.ndarray,
                        rhs: np.ndarray) -> ThighShin:
    """Solve ``J [w_thigh, w_shin] = rhs``, J = d(ankle - hip) / d(q_thigh, q_shin) of the leg.

    J's columns are ``l2 (cos q_thigh, sin q_thigh)`` and ``l1 (cos q_shin, sin q_shin)``; its
    determinant is ``l1 l2 sin(q_shin - q_thigh)``. Cramer's rule, with inf/NaN where it is 0.
    """
    shin_length, thigh_length = _segment_lengths(robot)
    knee_sin = np.sin(shin - thigh)
    rhs_x, rhs_y = rhs[..., 0], rhs[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        thigh_rate = (np.sin(shin) * rhs_x - np.cos(shin) * rhs_y) / (thigh_length * knee_sin)
        shin_rate = (np.cos(thigh) * rhs_y - np.sin(thigh) * rhs_x) / (shin_length * knee_sin)
    return ThighShin(thigh=thigh_rate, shin=shin_rate)


def leg_rates(robot: RobotParameters, thigh, shin, rel_vel) -> ThighShin:
    """Thigh and shin angular rates (rad/s) giving the ankle's velocity relative to the hip.

    thigh, shin: absolute angles (...,), rad (e.g. from ``leg_angles``); rel_vel:
    ``d/dt (ankle - hip)``, (..., 2), m/s, finite, with the same sample shape.

    Solves ``rel_vel = l2 (cos q_thigh, sin q_thigh) w_thigh + l1 (cos q_shin, sin q_shin) w_shin``
    in closed form. The determinant is ``l1 l2 sin(q_shin - q_thigh)``: where it is exactly 0
    (straight or fully folded leg) the rates are +-inf (motion along the leg: infeasible) or NaN
    (indeterminate split); near it they are large and true. NaN angles (out of reach) give NaN
    rates. Nothing is clamped and no floating-point warning is emitted.

    Raises ModelInputError for non-numeric input, shape mismatch or a non-finite rel_vel.
    """
    rel_vel = as_state(rel_vel, "rel_vel", PLANAR)
    thigh, shin = _sample_arrays(("thigh", "shin"), (thigh, shin), "rel_vel", rel_vel)
    return _solve_leg_jacobian(robot, thigh, shin, rel_vel)


def leg_accels(robot: RobotParameters, thigh, shin, thigh_rate, shin_rate, rel_acc) -> ThighShin:
    """Thigh and shin angular accelerations (rad/s^2) giving the ankle's acceleration from the hip.

    thigh, shin: absolute angles (...,), rad; thigh_rate, shin_rate: their rates (...,), rad/s
    (e.g. from ``leg_rates``); rel_acc: ``d2/dt2 (ankle - hip)``, (..., 2), m/s^2, finite.

    Differentiating the velocity equation once more,
    ``rel_acc = J [a_thigh, a_shin] - l2 u(q_thigh) w_thigh^2 - l1 u(q_shin) w_shin^2`` with
    ``u(q) = (sin q, -cos q)`` (the centripetal terms), so the accelerations solve the same
    2x2 system as ``leg_rates`` with the centripetal terms moved to the right-hand side. The
    same singular behaviour applies (inf/NaN at a zero determinant, NaN inputs propagate).

    Raises ModelInputError for non-numeric input, shape mismatch or a non-finite rel_acc.
    """
    rel_acc = as_state(rel_acc, "rel_acc", PLANAR)
    thigh, shin, thigh_rate, shin_rate = _sample_arrays(
        ("thigh", "shin", "thigh_rate", "shin_rate"), (thigh, shin, thigh_rate, shin_rate),
        "rel_acc", rel_acc)
    shin_length, thigh_length = _segment_lengths(robot)
    with np.errstate(over="ignore", invalid="ignore"):  # inf rates of a singular leg propagate
        thigh_centripetal = thigh_length * thigh_rate**2
        shin_centripetal = shin_length * shin_rate**2
        rhs = rel_acc + np.stack(
            [thigh_centripetal * np.sin(thigh) + shin_centripetal * np.sin(shin),
             -thigh_centripetal * np.cos(thigh) - shin_centripetal * np.cos(shin)], axis=-1)
    return _solve_leg_jacobian(robot, thigh, shin, rhs)
