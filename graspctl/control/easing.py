"""Wrap step size from the contact signal: the paper's Bezier easing (eq. 2) and range map (eq. 3).

During the wrap (docs/method.md section 5) each finger's virtual joint J0 advances by ``dtheta`` per
control tick. ``dtheta`` falls as the fingertip's contact signal S grows, so a finger far from
contact moves fast and slows down as it starts to press:

- eq. 2: ``theta_b = S^2 * (k1 - k2 * S)``; with k1 = 3, k2 = 2 this is the cubic Bezier
  smoothstep from 0 to 1;
- eq. 3: ``dtheta = B1 + (theta_b - A1) * (B2 - B1) / (A2 - A1)`` with [A1, A2] = [0, 1] and
  [B1, B2] = [theta_max, theta_min].

Every function works on Python floats and on numpy arrays alike.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np
import numpy.typing as npt

from graspctl.control.params import WrapParams

FloatArray = npt.NDArray[np.float64]


@overload
def bezier_easing(s: float, k1: float, k2: float) -> float: ...
@overload
def bezier_easing(s: FloatArray, k1: float, k2: float) -> FloatArray: ...
def bezier_easing(s: float | FloatArray, k1: float, k2: float) -> float | FloatArray:
    """Paper eq. 2: ``theta_b = s^2 * (k1 - k2 * s)`` (k1 = 3, k2 = 2: smoothstep)."""
    return s * s * (k1 - k2 * s)


@overload
def map_range(theta_b: float, a1: float, a2: float, b1: float, b2: float) -> float: ...
@overload
def map_range(theta_b: FloatArray, a1: float, a2: float, b1: float, b2: float) -> FloatArray: ...
def map_range(
    theta_b: float | FloatArray, a1: float, a2: float, b1: float, b2: float
) -> float | FloatArray:
    """Paper eq. 3: map ``theta_b`` linearly from [a1, a2] onto [b1, b2] (b1 > b2 allowed)."""
    if a1 == a2:
        raise ValueError("map_range needs a1 != a2")
    return b1 + (theta_b - a1) * (b2 - b1) / (a2 - a1)


@overload
def wrap_step_rad(s: float, wrap: WrapParams) -> float: ...
@overload
def wrap_step_rad(s: FloatArray, wrap: WrapParams) -> FloatArray: ...
def wrap_step_rad(s: float | FloatArray, wrap: WrapParams) -> float | FloatArray:
    """J0 step per tick (rad) for contact signal ``s``: eqs. 2-3 with [B1, B2] = [max, min].

    ``s`` is clipped into [0, 1] first, and the result is clamped into [theta_min, theta_max]:
    Bezier control points other than (3, 2) can overshoot, and a step must never reverse or
    exceed the profile's maximum.
    """
    lo = math.radians(wrap.theta_min_deg)
    hi = math.radians(wrap.theta_max_deg)
    if isinstance(s, float):
        # One finger's S (the controller, every tick): the same operations in Python floats;
        # np.clip on a scalar is min(max()), NaN and -0.0 alike
        # (tests/unit/test_control_scalar_paths.py).
        sc = min(max(s, 0.0), 1.0)
        tb_s = bezier_easing(sc, wrap.bezier_k1, wrap.bezier_k2)
        return float(min(max(map_range(tb_s, 0.0, 1.0, hi, lo), lo), hi))
    arr = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
    tb = bezier_easing(arr, wrap.bezier_k1, wrap.bezier_k2)
    d = np.clip(map_range(tb, 0.0, 1.0, hi, lo), lo, hi)
    if np.ndim(s) == 0:
        return float(d)
    return d
