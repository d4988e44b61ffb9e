"""Exact first derivatives by the complex step.

For a function f that is real-analytic in x and evaluated in complex arithmetic,

    f(x + i h e_k) = f(x) + i h df/dx_k - h^2 / 2 d2f/dx_k^2 - i h^3 / 6 d3f/dx_k^3 + ...,

so df/dx_k = Im f(x + i h e_k) / h with an error of order h^2 |f'''| / 6 and no subtraction:
with h = ``STEP`` the error lies far below rounding, and the derivative is exact to the last
bits of the value (Squire and Trapp 1998; Martins, Sturdza and Alonso 2003, who show the
method is forward-mode automatic differentiation carried by complex numbers). All n
directions are evaluated in one vectorised call with a leading batch axis, as the forward
differences are.

The model's functions carry complex inputs through unchanged where numpy's complex functions
are the analytic continuation of the real ones (+, *, /, sqrt, sin, cos, linear solves); the
helpers here stand in for the few real-only functions they use (``atan2``, ``hypot``) and for
the decisions that must be taken on the real part alone (a comparison, a larger of two). Each helper
returns exactly the real function's value for real input.
"""

from __future__ import annotations

import numpy as np

#: Imaginary step: far below rounding (h^2 ~ 1e-60 of the third derivative), and far above the
#: smallest normal number, so that products of derivatives do not underflow.
STEP = 1e-30


def as_array(x) -> np.ndarray:
    """``x`` as a float array, or as a complex one when it is complex (a complex-step point)."""
    x = np.asarray(x)
    return x if np.iscomplexobj(x) else x.astype(float)


def dtype_of(*values) -> type:
    """complex if any of ``values`` is complex, else float: the dtype of arrays built from them."""
    return complex if any(np.iscomplexobj(v) for v in values) else float


def zeros(shape, *like) -> np.ndarray:
    """``np.zeros(shape)`` of ``dtype_of(*like)``: filled from ``like``, it keeps their steps."""
    return np.zeros(shape, dtype=dtype_of(*like))


def norm(x, axis=-1):
    """The Euclidean norm along ``axis``, analytic in complex arithmetic (``np.linalg.norm``
    takes the modulus)."""
    if not np.iscomplexobj(x):
        return np.linalg.norm(x, axis=axis)
    return np.sqrt(np.sum(x * x, axis=axis))


def atan2(y, x):
    """arctan2 extended analytically: the real angle plus i (x Im y - y Im x) / (x^2 + y^2)."""
    if not (np.iscomplexobj(y) or np.iscomplexobj(x)):
        return np.arctan2(y, x)
    yr, xr = np.real(y), np.real(x)
    return np.arctan2(yr, xr) + 1j * (xr * np.imag(y) - yr * np.imag(x)) / (xr**2 + yr**2)


def hypot(x, y):
    """sqrt(x^2 + y^2), analytic in complex arithmetic (``np.hypot`` takes the modulus)."""
    if not (np.iscomplexobj(y) or np.iscomplexobj(x)):
        return np.hypot(x, y)
    return np.sqrt(x * x + y * y)


def maximum(x, y):
    """``np.maximum`` decided on the real parts."""
    if not (np.iscomplexobj(x) or np.iscomplexobj(y)):
        return np.maximum(x, y)
    return np.where(np.real(x) >= np.real(y), x, y)


def directions(point: np.ndarray, scale: np.ndarray | float = 1.0) -> np.ndarray:
    """(n, n) complex points: ``point`` (n,) plus i STEP ``scale`` e_k in row k."""
    point = np.asarray(point, dtype=float)
    n = point.shape[-1]
    return point[None, :] + 1j * STEP * np.eye(n) * scale


def derivative(values: np.ndarray) -> np.ndarray:
    """d values / d variable from an evaluation at ``directions``: Im / STEP, same shape."""
    return np.imag(values) / STEP


__all__ = ["STEP", "as_array", "atan2", "derivative", "directions", "dtype_of", "hypot",
           "maximum", "norm", "zeros"]
