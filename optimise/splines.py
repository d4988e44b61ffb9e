"""Clamped cubic splines on equally spaced knots, as linear maps of their parameters.

Each independent joint angle of a gait phase of duration ``T`` is a cubic spline on the
``n = n_knots`` equally spaced knots ``t_k = k T / (n - 1)``, ``k = 0 .. n-1``, twice continuously
differentiable, and fixed by its knot values and its end slopes (the clamped, or "complete",
cubic spline). Its parameter vector has ``n + 2`` entries, in this order:

    p = [y_0, y_1, ..., y_{n-1}, ydot_0, ydot_end]

- ``p[:n]``  the angle at the knots ``t_0 .. t_{n-1}``, in time order;
- ``p[n]``   its first time derivative at ``t = 0``;
- ``p[n+1]`` its first time derivative at ``t = T``.

Several coordinates share one basis: stack their vectors as the columns of an
``(n + 2, m)`` array.

For a fixed ``T`` the spline is linear in ``p``, so at given sample times its value, rate and
acceleration are matrix products ``value @ p``, ``rate @ p``, ``accel @ p`` with the matrices of
``SplineBasis``. They are built on the normalised time ``s = t / T`` in [0, 1], where the knots
are ``s_k = k / (n - 1)`` and the end slopes are ``T ydot``:

    y(t)      = sum_k y_k B_k(s) + T (ydot_0 C_0(s) + ydot_end C_1(s))
    dy/dt     = (1 / T)   d/ds    of the above
    d2y/dt2   = (1 / T^2) d2/ds2  of the above

with ``B_k``, ``C_0``, ``C_1`` the cardinal splines of the normalised problem, which depend on
``n`` only. The ``d*_dT`` matrices are the derivatives of these matrices with respect to ``T``
*at fixed s*, i.e. for sample times that stretch with the phase, ``t = s T``: the derivative of
a sampled quantity with respect to the phase duration is ``dvalue_dT @ p`` etc. (not the
derivative at a fixed absolute time).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

# Sample times may overshoot [0, T] by this fraction of T (float noise from e.g. k * T / N) and
# are clipped back; beyond it they are rejected.
END_TOLERANCE = 1e-12


@dataclass(frozen=True, eq=False)
class SplineBasis:
    """Linear maps from the ``n_knots + 2`` spline parameters to samples (module docstring).

    Every matrix has shape ``(n_samples, n_knots + 2)``; its columns follow the parameter layout
    ``[y_0, ..., y_{n-1}, ydot_0, ydot_end]``. The arrays are read-only.

    - ``value``, ``rate``, ``accel``: the spline and its first and second time derivatives at
      the samples.
    - ``dvalue_dT``, ``drate_dT``, ``daccel_dT``: derivatives of those three with respect to
      ``duration`` at fixed normalised sample times ``s`` (samples at ``t = s * duration``).
    - ``s``: the normalised sample times, shape ``(n_samples,)``, in [0, 1].
    """

    n_knots: int
    duration: float
    s: np.ndarray
    value: np.ndarray
    rate: np.ndarray
    accel: np.ndarray
    dvalue_dT: np.ndarray
    drate_dT: np.ndarray
    daccel_dT: np.ndarray

    @property
    def times(self) -> np.ndarray:
        """The sample times ``s * duration``, shape ``(n_samples,)``."""
        return self.s * self.duration

    @property
    def n_params(self) -> int:
        """Parameters per coordinate, ``n_knots + 2``."""
        return self.n_knots + 2


def spline_basis(n_knots: int, duration: float, times) -> SplineBasis:
    """Basis of the clamped cubic spline on ``n_knots`` knots over ``[0, duration]``.

    ``times``, shape ``(n_samples,)``, may lie anywhere in ``[0, duration]``; an excess of up to
    ``END_TOLERANCE * duration`` past either end is clipped. The ``d*_dT`` matrices treat the
    samples as ``times / duration`` fixed (see ``SplineBasis``).
    """
    n_knots = _check_n_knots(n_knots)
    duration = _check_duration(duration)
    times = _check_samples(times, "times", upper=duration, upper_name=f"duration={duration!r}")
    return _build_basis(n_knots, duration, np.clip(times / duration, 0.0, 1.0))


def spline_basis_normalised(n_knots: int, duration: float, s) -> SplineBasis:
    """``spline_basis`` at the normalised times ``s = t / duration``, shape ``(n_samples,)``.

    ``s`` may lie anywhere in ``[0, 1]``; an excess of up to ``END_TOLERANCE`` is clipped.
    """
    n_knots = _check_n_knots(n_knots)
    duration = _check_duration(duration)
    s = _check_samples(s, "s", upper=1.0, upper_name="1")
    return _build_basis(n_knots, duration, np.clip(s, 0.0, 1.0))


def evaluate(basis: SplineBasis, params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, rate and acceleration of the spline(s) with ``params`` at the basis' samples.

    ``params`` has shape ``(n_knots + 2,)`` for one coordinate or ``(n_knots + 2, m)`` for m of
    them (one per column); the three results have shape ``(n_samples,)`` or ``(n_samples, m)``.
    """
    params = np.asarray(params, dtype=float)
    if params.ndim not in (1, 2) or params.shape[0] != basis.n_params:
        raise ValueError(f"params must have shape (n_knots + 2,) or (n_knots + 2, m) with "
                         f"n_knots + 2 = {basis.n_params}, got shape {params.shape}")
    return basis.value @ params, basis.rate @ params, basis.accel @ params


# ---------------------------------------------------------------------------------------------
# Construction
# ---------------------------------------------------------------------------------------------

def _build_basis(n_knots: int, duration: float, s: np.ndarray) -> SplineBasis:
    """The basis at validated, clipped normalised times ``s``, shape ``(n_samples,)``."""
    value_s, slope_s, curv_s = _normalised_basis(n_knots, s)
    knots, slopes = slice(0, n_knots), slice(n_knots, n_knots + 2)
    T = duration

    # The slope parameters enter the normalised problem as T * ydot, so their columns carry one
    # more power of T than the knot columns: value ~ (1, T), rate ~ (1/T, 1), accel ~ (1/T^2, 1/T).
    value, rate, accel = value_s.copy(), slope_s / T, curv_s / T**2
    value[:, slopes] *= T
    rate[:, slopes] *= T
    accel[:, slopes] *= T

    dvalue_dT = np.zeros_like(value)
    dvalue_dT[:, slopes] = value_s[:, slopes]
    drate_dT = np.zeros_like(rate)
    drate_dT[:, knots] = -slope_s[:, knots] / T**2
    daccel_dT = np.empty_like(accel)
    daccel_dT[:, knots] = -2.0 * curv_s[:, knots] / T**3
    daccel_dT[:, slopes] = -curv_s[:, slopes] / T**2

    for array in (s, value, rate, accel, dvalue_dT, drate_dT, daccel_dT):
        array.flags.writeable = False
    return SplineBasis(n_knots=n_knots, duration=T, s=s, value=value, rate=rate, accel=accel,
                       dvalue_dT=dvalue_dT, drate_dT=drate_dT, daccel_dT=daccel_dT)


def _normalised_basis(n_knots: int, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows mapping the normalised parameters ``[y_0..y_{n-1}, y'_0, y'_1]`` (slopes in d/ds) to
    the spline and its first two s-derivatives at ``s``; each of shape ``(n_samples, n + 2)``.

    On segment j, with h the knot spacing, a = (s_{j+1} - s) / h and b = 1 - a, the spline is
    ``a y_j + b y_{j+1} + h^2/6 ((a^3 - a) M_j + (b^3 - b) M_{j+1})`` with M the knot curvatures.
    """
    n_params = n_knots + 2
    h = 1.0 / (n_knots - 1)
    curvature_map = _knot_curvature_map(n_knots)  # (n, n + 2): params -> M

    segment = np.minimum((s / h).astype(np.intp), n_knots - 2)
    b = s / h - segment
    a = 1.0 - b
    rows = np.arange(len(s))
    left_value = np.zeros((len(s), n_params))   # the "a y_j + b y_{j+1}" part, as rows
    left_value[rows, segment] = a
    left_value[rows, segment + 1] = b
    chord_slope = np.zeros((len(s), n_params))
    chord_slope[rows, segment] = -1.0 / h
    chord_slope[rows, segment + 1] = 1.0 / h

    m_left = curvature_map[segment]       # (n_samples, n + 2)
    m_right = curvature_map[segment + 1]
    a, b = a[:, None], b[:, None]
    value = left_value + h**2 / 6.0 * ((a**3 - a) * m_left + (b**3 - b) * m_right)
    slope = chord_slope + h / 6.0 * (-(3.0 * a**2 - 1.0) * m_left + (3.0 * b**2 - 1.0) * m_right)
    curvature = a * m_left + b * m_right
    return value, slope, curvature


@functools.lru_cache(maxsize=None)
def _knot_curvature_map(n_knots: int) -> np.ndarray:
    """Matrix (n, n + 2) from normalised parameters to the knot second derivatives M_k.

    The standard clamped-spline equations on spacing h: slope continuity at interior knots,
    ``h M_{k-1} + 4 h M_k + h M_{k+1} = 6 (y_{k+1} - 2 y_k + y_{k-1}) / h``, and the end slopes
    ``2 h M_0 + h M_1 = 6 ((y_1 - y_0) / h - y'_0)``,
    ``h M_{n-2} + 2 h M_{n-1} = 6 (y'_1 - (y_{n-1} - y_{n-2}) / h)``. Read-only (it is shared).
    """
    n, h = n_knots, 1.0 / (n_knots - 1)
    lhs = np.zeros((n, n))
    rhs = np.zeros((n, n + 2))
    for k in range(1, n - 1):
        lhs[k, k - 1:k + 2] = h, 4.0 * h, h
        rhs[k, k - 1:k + 2] = 6.0 / h, -12.0 / h, 6.0 / h
    lhs[0, :2] = 2.0 * h, h
    rhs[0, :2] = -6.0 / h, 6.0 / h
    rhs[0, n] = -6.0
    lhs[n - 1, n - 2:] = h, 2.0 * h
    rhs[n - 1, n - 2:n] = 6.0 / h, -6.0 / h
    rhs[n - 1, n + 1] = 6.0
    curvature_map = np.linalg.solve(lhs, rhs)
    curvature_map.flags.writeable = False
    return curvature_map


# ---------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------

def _check_n_knots(n_knots) -> int:
    if isinstance(n_knots, bool) or not isinstance(n_knots, (int, np.integer)) or n_knots < 2:
        raise ValueError(f"n_knots must be an integer >= 2, got {n_knots!r}")
    return int(n_knots)


def _check_duration(duration) -> float:
    try:
        duration = float(duration)
    except (TypeError, ValueError):
        raise ValueError(f"duration must be a finite number > 0, got {duration!r}") from None
    if not math.isfinite(duration) or duration <= 0.0:
        raise ValueError(f"duration must be a finite number > 0, got {duration!r}")
    return duration


def _check_samples(samples, name: str, *, upper: float, upper_name: str) -> np.ndarray:
    """Float copy of 1-D ``samples``, checked to lie in [0, upper] up to END_TOLERANCE * upper."""
    samples = np.array(samples, dtype=float)
    if samples.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {samples.shape}")
    if np.isnan(samples).any():
        raise ValueError(f"{name} contain NaN")
    slack = END_TOLERANCE * upper
    if samples.size and (samples.min() < -slack or samples.max() > upper + slack):
        raise ValueError(f"{name} must lie in [0, {upper_name}], got values in "
                         f"[{float(samples.min())!r}, {float(samples.max())!r}]")
    return samples
