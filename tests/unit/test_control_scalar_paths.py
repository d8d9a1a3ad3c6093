"""The control core's one-value fast paths (Python floats) agree bit for bit with numpy's.

``normalise``, ``split_j0`` and ``wrap_step_rad`` take a scalar path on a Python float (the
controller calls them per finger per tick), and ``WrapJoint.put_targets`` / ``measured`` inline
``split_j0``'s and ``sum``'s. Each is compared here with the array path on the
same value, over edge values (signed zeros, bounds, ties, infinities, NaN) and a random sweep;
the sign of a zero is compared too, since a log would write it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from graspctl.control.coupling import HALF_PI, WrapJoint, split_j0
from graspctl.control.easing import wrap_step_rad
from graspctl.control.params import TareParams, WrapParams
from graspctl.control.tare import normalise


def _same(a: float, b: float) -> bool:
    """Equal as bits: NaN equals NaN, and 0.0 differs from -0.0."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


EDGES = [0.0, -0.0, 1e-300, -1e-300, 0.5, 1.0, -1.0, 2.0, math.inf, -math.inf, math.nan]
RNG = np.random.default_rng(7)
SWEEP = [float(v) for v in RNG.uniform(-4.0, 4.0, 300)]


@pytest.mark.parametrize("mode", ["signed", "minmax"])
@pytest.mark.parametrize("clip", [True, False])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_normalise_scalar_path_matches_the_array_path(mode: str, clip: bool, sign: float) -> None:
    tare = TareParams(window_counts=200.0, normalisation=mode)  # type: ignore[arg-type]
    baselines = [2540.0, 2540.25, 0.0, -0.0]
    xs = [2540.0, 2540.25, 2740.0, 2340.0, 2541.5, 0.0, -0.0, math.inf, math.nan]
    xs += [2540.0 + 400.0 * v for v in SWEEP]
    for b in baselines:
        for x in xs:
            fast = normalise(x, b, sign, tare, clip)
            slow = normalise(np.array([x]), b, sign, tare, clip)
            assert isinstance(fast, float)
            assert _same(fast, float(np.asarray(slow)[0])), (x, b)


@pytest.mark.parametrize(
    ("j2_max", "j1_max"), [(HALF_PI, HALF_PI), (1.2, 1.5), (0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
)
def test_split_j0_scalar_path_matches_the_array_path(j2_max: float, j1_max: float) -> None:
    xs = EDGES + [j2_max, j1_max, j2_max + j1_max, -j2_max, j2_max + 1e-12, j2_max - 1e-12]
    xs += [v * (j2_max + j1_max + 0.5) for v in SWEEP]
    for x in xs:
        f1, f2 = split_j0(x, j2_max, j1_max)
        a1, a2 = split_j0(np.array([x]), j2_max, j1_max)
        assert isinstance(f1, float) and isinstance(f2, float)
        assert _same(f1, float(np.asarray(a1)[0])), x
        assert _same(f2, float(np.asarray(a2)[0])), x


@pytest.mark.parametrize(
    "wrap",
    [
        WrapParams(),
        WrapParams(bezier_k1=5.0, bezier_k2=1.0),  # overshoots: the final clamp bites
        WrapParams(bezier_k1=-2.0, bezier_k2=3.0, theta_min_deg=0.0, theta_max_deg=0.0),
    ],
)
def test_wrap_step_scalar_path_matches_the_array_path(wrap: WrapParams) -> None:
    for s in EDGES + [v / 2 for v in SWEEP]:
        fast = wrap_step_rad(s, wrap)
        slow = wrap_step_rad(np.array([s]), wrap)
        assert isinstance(fast, float)
        assert _same(fast, float(np.asarray(slow)[0])), s


def _same_dict(a: dict[str, float], b: dict[str, float]) -> bool:
    return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)


@pytest.mark.parametrize(
    "wrap",
    [
        WrapJoint(("J2", "J1"), 0.0, math.pi, HALF_PI, HALF_PI),
        WrapJoint(("J2", "J1"), 0.0, 2.5, 1.5, 1.0),
        WrapJoint(("J2", "J1"), 0.0, 2.0, 1.0, 1.0),
        WrapJoint(("J",), -0.26, 1.57),
    ],
)
def test_put_targets_is_update_with_targets(wrap: WrapJoint) -> None:
    """The controller's in-place J0 split writes what ``update(targets(j0))`` would: the same
    floats (zeros' signs included), in the same order, into a dict holding other joints."""
    for j0 in [*EDGES, *SWEEP, HALF_PI, math.pi, 1, 0, -1, np.float64(0.7)]:
        base = {"X": 1.0, "J1": 0.25, "J2": 0.5, "J": 0.0}
        want, got = dict(base), dict(base)
        want.update(wrap.targets(j0))
        wrap.put_targets(j0, got)  # type: ignore[arg-type]
        assert _same_dict(got, want), j0
        fresh: dict[str, float] = {}  # joints not there yet: inserted in targets()' order
        wrap.put_targets(j0, fresh)  # type: ignore[arg-type]
        assert list(fresh) == list(wrap.targets(j0))
    bad = WrapJoint(("J2", "J1"), 0.0, 1.0, 1.0, -0.5)  # split_j0 refuses: so does put_targets
    with pytest.raises(ValueError, match="maxima"):
        bad.put_targets(0.5, {})


def test_measured_is_the_sum_of_its_joints() -> None:
    coupled = WrapJoint(("J2", "J1"), 0.0, math.pi, HALF_PI, HALF_PI)
    single = WrapJoint(("J",), -0.26, 1.57)
    values = [*EDGES, *SWEEP[:40], 3, -2, 0]
    for a in values:
        for b in values:
            pos = {"J2": a, "J1": b, "J": a}
            assert _same(coupled.measured(pos), float(sum([a, b]))), (a, b)
            assert type(coupled.measured(pos)) is float
        assert _same(single.measured({"J": a}), float(sum([a])))
