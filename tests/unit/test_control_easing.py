"""Paper eqs. 2-3: Bezier easing and the range map that sets the wrap step."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspctl.control.easing import bezier_easing, map_range, wrap_step_rad
from graspctl.profiles import WrapParams

WRAP = WrapParams()  # theta 0.05..1.0 deg, k1 = 3, k2 = 2


def test_bezier_hand_values() -> None:
    assert bezier_easing(0.0, 3, 2) == 0.0
    assert bezier_easing(1.0, 3, 2) == 1.0
    assert bezier_easing(0.5, 3, 2) == 0.5  # smoothstep midpoint
    assert bezier_easing(0.25, 3, 2) == pytest.approx(0.0625 * 2.5)  # 0.15625
    assert bezier_easing(0.1, 3, 2) == pytest.approx(0.01 * 2.8)
    assert bezier_easing(0.5, 4, 1) == pytest.approx(0.25 * 3.5)


def test_map_range_hand_values() -> None:
    assert map_range(0.0, 0, 1, 10, 2) == 10
    assert map_range(1.0, 0, 1, 10, 2) == 2
    assert map_range(0.25, 0, 1, 10, 2) == 8
    assert map_range(5.0, 0, 10, 0, 1) == 0.5
    with pytest.raises(ValueError):
        map_range(0.5, 1, 1, 0, 1)


def test_wrap_step_ends_and_middle() -> None:
    lo, hi = math.radians(0.05), math.radians(1.0)
    assert wrap_step_rad(0.0, WRAP) == pytest.approx(hi)  # far from contact: fast
    assert wrap_step_rad(1.0, WRAP) == pytest.approx(lo)  # full contact: slow
    assert wrap_step_rad(0.5, WRAP) == pytest.approx((lo + hi) / 2)
    # s = 0.25: theta_b = 0.15625 -> hi + 0.15625 * (lo - hi)
    assert wrap_step_rad(0.25, WRAP) == pytest.approx(hi + 0.15625 * (lo - hi))
    assert wrap_step_rad(-3.0, WRAP) == pytest.approx(hi)
    assert wrap_step_rad(7.0, WRAP) == pytest.approx(lo)


def test_wrap_step_vectorised_and_monotonic() -> None:
    s = np.linspace(0, 1, 101)
    d = wrap_step_rad(s, WRAP)
    assert isinstance(d, np.ndarray) and d.shape == s.shape
    assert np.all(np.diff(d) <= 1e-15)
    assert np.allclose(d, [wrap_step_rad(float(v), WRAP) for v in s])
    assert isinstance(wrap_step_rad(0.3, WRAP), float)


@settings(max_examples=100, deadline=None)
@given(
    s=st.floats(-10, 10, allow_nan=False),
    k1=st.floats(-10, 10),
    k2=st.floats(-10, 10),
    tmin=st.floats(0, 10),
    span=st.floats(0, 10),
)
def test_wrap_step_always_within_theta_range(
    s: float, k1: float, k2: float, tmin: float, span: float
) -> None:
    tmax = min(tmin + span, 10.0)
    wp = dataclasses.replace(
        WRAP, bezier_k1=k1, bezier_k2=k2, theta_min_deg=tmin, theta_max_deg=tmax
    )
    d = wrap_step_rad(s, wp)
    assert math.radians(tmin) - 1e-15 <= d <= math.radians(tmax) + 1e-15
