"""Paper eq. 1: the virtual joint J0 = J1 + J2, J2 first, never J1 > J2."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspctl.control.coupling import WrapJoint, j0_of, split_j0
from graspctl.profiles import load_rig

D = math.radians


@pytest.mark.parametrize(
    ("j0", "j1", "j2"),
    [(0, 0, 0), (45, 0, 45), (90, 0, 90), (120, 30, 90), (180, 90, 90), (200, 90, 90), (-10, 0, 0)],
)
def test_split_hand_values(j0: float, j1: float, j2: float) -> None:
    got1, got2 = split_j0(D(j0))
    assert got1 == pytest.approx(D(j1)) and got2 == pytest.approx(D(j2))


def test_round_trip_in_range() -> None:
    for deg in (0.0, 1.5, 89.9, 90.0, 90.1, 135.0, 180.0):
        j1, j2 = split_j0(D(deg))
        assert j0_of(j1, j2) == pytest.approx(D(deg))


def test_other_limits_and_vectorised() -> None:
    j1, j2 = split_j0(np.radians([0.0, 50.0, 80.0, 200.0]), j2_max=D(60), j1_max=D(30))
    assert np.allclose(np.degrees(j2), [0, 50, 60, 60])
    assert np.allclose(np.degrees(j1), [0, 0, 20, 30])
    # j1_max > j2_max: J1 is still capped at J2.
    j1, j2 = split_j0(D(150), j2_max=D(60), j1_max=D(90))
    assert j1 <= j2 and j2 == pytest.approx(D(60))


@settings(max_examples=100, deadline=None)
@given(st.floats(-10, 10), st.floats(0, 3), st.floats(0, 3))
def test_split_properties(j0: float, j2_max: float, j1_max: float) -> None:
    j1, j2 = split_j0(j0, j2_max, j1_max)
    assert 0 <= j2 <= j2_max and 0 <= j1 <= j1_max
    assert j1 <= j2
    if 0 <= j0 <= j2_max + min(j1_max, j2_max):
        assert j0_of(j1, j2) == pytest.approx(j0)
    if j0 <= j2_max:
        assert j1 == 0


def test_wrap_joint_from_profile() -> None:
    rig = load_rig("sim")
    ff = WrapJoint.from_profile(rig.hand.fingers["ff"], rig.hand)
    assert ff.coupled and ff.names == ("rh_FFJ2", "rh_FFJ1")
    assert ff.j0_max_rad == pytest.approx(D(180))
    t = ff.targets(D(120))
    assert t["rh_FFJ2"] == pytest.approx(D(90)) and t["rh_FFJ1"] == pytest.approx(D(30))
    assert ff.measured({"rh_FFJ2": 0.5, "rh_FFJ1": 0.25}) == 0.75
    th = WrapJoint.from_profile(rig.hand.fingers["th"], rig.hand)
    assert not th.coupled and th.j0_min_rad == pytest.approx(D(-15))
    assert th.targets(D(100)) == {"rh_THJ1": pytest.approx(D(90))}
    assert th.targets(D(-50)) == {"rh_THJ1": pytest.approx(D(-15))}
