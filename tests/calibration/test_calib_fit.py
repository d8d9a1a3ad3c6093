"""FSR model, load cell model, and fitting on the simulated press against the true force."""

from __future__ import annotations

import numpy as np
import pytest

from graspctl.calibration.fit import (
    FsrModel,
    SeriesCriteria,
    check_series,
    conductance_us,
    fit_pad,
)
from graspctl.calibration.procedure import PressPlan, calibrate_fsr, pair_series
from graspctl.errors import CalibrationError
from graspctl.frames import FINGERS, ForceSample, FsrFrame
from graspctl.rig.sim.fsr_model import FsrPadModel
from graspctl.rig.sim.loadcell import LoadCellModel
from graspctl.rig.sim.press import PressProfile, SimPress

# ----------------------------------------------------------------------------- models ---


def test_nominal_pad_follows_the_interlink_divider_table() -> None:
    m = FsrPadModel.nominal(("ff",))
    # Interlink FSR 400 guide, 10 kOhm divider at 5 V (docs/sensors.md, FSR pads).
    for force, r_ohm, volts in (
        (0.2, 30e3, 1.3),
        (1.0, 6e3, 3.1),
        (10.0, 1e3, 4.5),
        (100.0, 250, 4.9),
    ):
        r = float(m.resistance_ohm(np.array([force]))[0])
        assert r == pytest.approx(r_ohm, rel=0.05)
        assert float(m.voltage_v(np.array([force]))[0]) == pytest.approx(volts, abs=0.1)
    assert float(m.resistance_ohm(np.array([0.0]))[0]) > 1e6  # open circuit


def test_counts_shape_range_and_open_pad() -> None:
    m = FsrPadModel.from_seed(FINGERS, 1)
    rng = np.random.default_rng(0)
    f = np.linspace(0, 200, 400)[:, None] * np.ones(5)
    c = m.counts(f, rng)
    assert c.shape == f.shape and c.dtype == np.int32
    assert c.min() >= 0 and c.max() <= 1023
    assert (c[0] <= 3).all()  # unloaded: ~0 counts
    assert (np.diff(m.ideal_counts(f), axis=0) >= 0).all()  # monotone before noise


def test_pad_variation_depends_on_seed_and_name_only() -> None:
    a = FsrPadModel.from_seed(FINGERS, 7)
    b = FsrPadModel.from_seed(("th", "ff"), 7)
    assert b.r_scale[0] == a.r_scale[4] and b.r_scale[1] == a.r_scale[0]
    c = FsrPadModel.from_seed(FINGERS, 8)
    assert not np.allclose(a.r_scale, c.r_scale)
    spread = np.concatenate([FsrPadModel.from_seed(FINGERS, s).r_scale for s in range(40)])
    assert spread.min() > 0.78 and spread.max() < 1.28  # +-15-25 % part to part
    assert spread.std() > 0.05


def test_stream_hysteresis_reads_higher_on_the_way_down() -> None:
    m = FsrPadModel.nominal(("ff",))
    s = m.stream()
    up = np.linspace(0, 10, 500)[:, None]
    eff = s.effective_force_n(np.concatenate([up, up[::-1]]), 0.002)
    f_up, f_down = eff[250, 0], eff[749, 0]  # both near 5 N
    assert f_down > f_up * 1.03


def test_loadcell_tare_and_noise() -> None:
    lc = LoadCellModel.from_seed(3)
    rng = np.random.default_rng(0)
    assert lc.rate_hz == 80.0
    tare = float(lc.raw(np.zeros(200), rng).mean())
    f = lc.to_newtons(lc.raw(np.full(500, 10.0), rng), tare)
    assert abs(f.mean() - 10.0) < 0.05
    assert 0.001 < f.std() < 0.02
    assert abs(lc.offset_raw) > 0  # needs a tare


# -------------------------------------------------------------------- fitting on press ---


@pytest.fixture(scope="module")
def press_run() -> tuple[SimPress, object]:
    press = SimPress(("ff", "th"), seed=0, max_force_n=20.0)
    with press:
        run = calibrate_fsr(press, press, press, guide=press, plan=PressPlan(max_force_n=20.0))
    return press, run


def _errors_vs_truth(press: SimPress, run: object, pad: str) -> dict[str, tuple[float, float]]:
    s = run.series[pad]  # type: ignore[attr-defined]
    truth = press.true_force_n(s.stamps_ns)[:, press.pads.index(pad)]
    sel = (truth >= 0.2) & (truth <= 20.0)
    out = {}
    for kind, mf in run.fits[pad].fits.items():  # type: ignore[attr-defined]
        e = mf.model.predict(s.counts[sel]) - truth[sel]
        out[kind] = (float(np.sqrt(np.mean(e**2))), float(np.abs(e).max()))
    return out


def test_each_model_against_true_force_0p2_to_20n(press_run: tuple[SimPress, object]) -> None:
    press, run = press_run
    for pad in ("ff", "th"):
        err = _errors_vs_truth(press, run, pad)
        fit = run.fits[pad]  # type: ignore[attr-defined]
        assert fit.chosen == "power_law"
        # The chosen model beats the paper's straight line in counts, by far.
        assert err["power_law"][0] < 0.25 * err["linear_counts"][0]
        assert err["linear_conductance"][0] < err["linear_counts"][0]
        assert err["power_law"][0] < 0.5  # N RMSE over 0.2-20 N, hysteresis included
        assert err["power_law"][1] < 2.0
        q = fit.best.quality
        assert q.r2 > 0.99 and q.heldout_rmse_n >= q.rmse_n
        assert fit.valid_force_n[0] == pytest.approx(0.2, abs=0.05)
        assert fit.valid_force_n[1] == pytest.approx(20.0, abs=0.5)


def test_series_are_time_aligned(press_run: tuple[SimPress, object]) -> None:
    press, run = press_run
    s = run.series["ff"]  # type: ignore[attr-defined]
    truth = press.true_force_n(s.stamps_ns)[:, 0]
    # The interpolated reference (centred HX711 readings) tracks the true force at FSR stamps.
    assert np.sqrt(np.mean((s.force_n - truth) ** 2)) < 0.1
    assert (np.diff(s.stamps_ns) > 0).all()


def test_saturation_is_warned_at_50n() -> None:
    press = SimPress(
        ("mf",), seed=1, max_force_n=50.0, profile=PressProfile(ramp_up_s=2, ramp_down_s=2)
    )
    with press:
        run = calibrate_fsr(press, press, press, guide=press, plan=PressPlan(max_force_n=50.0))
    assert any("saturates" in w for w in run.warnings)


# ------------------------------------------------------------------------ series checks ---


def _ramp(n: int = 1000, fmax: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    f = np.linspace(0, fmax, n)
    c = FsrPadModel.nominal(("ff",)).counts(f[:, None], np.random.default_rng(0))[:, 0]
    return c, f


def test_rejects_short_series() -> None:
    c, f = _ramp(50)
    with pytest.raises(CalibrationError, match="too short"):
        check_series("ff", c, f, SeriesCriteria())


def test_rejects_narrow_series() -> None:
    c, f = _ramp(1000, fmax=2.0)
    with pytest.raises(CalibrationError, match="too narrow"):
        check_series("ff", c, f, SeriesCriteria())


def test_rejects_non_monotonic_series() -> None:
    c, f = _ramp(1000)
    rng = np.random.default_rng(1)
    with pytest.raises(CalibrationError, match="do not follow"):
        check_series("ff", rng.permutation(c), f, SeriesCriteria())


def test_rejects_dead_pad() -> None:
    _, f = _ramp(1000)
    c = np.full(1000, 3)
    with pytest.raises(CalibrationError, match="counts span"):
        fit_pad("ff", c, f)


def test_fit_recovers_an_exact_power_law() -> None:
    c = np.linspace(150, 990, 600)
    f = 0.0004 * conductance_us(c) ** 1.4
    fit = fit_pad("ff", c, f)
    assert fit.chosen == "power_law"
    k, p = fit.best.model.coefficients
    assert k == pytest.approx(0.0004, rel=1e-3) and p == pytest.approx(1.4, rel=1e-3)


def test_model_never_negative() -> None:
    m = FsrModel("linear_counts", (-5.0, 0.02))
    assert (m.predict(np.array([0, 100, 1023])) >= 0).all()


def test_pair_series_skips_reference_gaps() -> None:
    fsr = [FsrFrame(stamp_ns=i * 2_000_000, counts={"ff": i}) for i in range(100)]
    ref = [
        ForceSample(stamp_ns=i * 12_500_000, force_n=float(i))
        for i in range(17)
        if i not in (8, 9, 10)
    ]
    s = pair_series("ff", fsr, ref, lag_s=0.0, max_gap_s=0.02)
    gap_lo, gap_hi = 7 * 12_500_000, 11 * 12_500_000
    assert not ((s.stamps_ns > gap_lo) & (s.stamps_ns < gap_hi)).any()
    assert len(s) > 50


def test_scalar_force_matches_vectorised_predict() -> None:
    from graspctl.calibration.fit import MODELS, FsrModel

    counts = np.array([0, 1, 40, 300, 700, 1000, 1023])
    for kind in MODELS:
        m = FsrModel(kind, (0.5, 0.02) if kind != "power_law" else (0.9, 1.1))
        vec = m.predict(counts)
        assert [m.force_n(int(c)) for c in counts] == pytest.approx(vec.tolist(), rel=1e-12)
