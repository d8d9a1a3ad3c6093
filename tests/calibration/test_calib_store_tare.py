"""Calibration files (round trip, keep previous, errors) and the tare procedure (fake sensors)."""

from __future__ import annotations

import dataclasses
import math
import struct
from pathlib import Path

import numpy as np
import pytest
import yaml

from graspctl.calibration.procedure import PressPlan, calibrate_fsr, tare
from graspctl.calibration.store import (
    FSR_FILE,
    FsrCalibration,
    build_fsr_file,
    build_tare_file,
    load_fsr_calibration,
    load_tare,
    read_previous_tare,
    write_fsr_calibration,
    write_tare,
)
from graspctl.errors import CalibrationError, ProfileError, RigError, SensorAbsentError
from graspctl.frames import FINGERS, SHADOW_ABSENT_PDC, BioTacFrame, FsrForces, FsrFrame
from graspctl.profiles import TareParams, load_rig
from graspctl.rig.sim.backend import fsr_calibration
from graspctl.rig.sim.press import PressProfile, SimPress

FAST = PressProfile(rest_s=0.5, ramp_up_s=1.5, hold_s=0.2, ramp_down_s=1.5)


def _run(pads: tuple[str, ...], seed: int = 0):  # type: ignore[no-untyped-def]
    press = SimPress(pads, seed=seed, profile=FAST)
    with press:
        return calibrate_fsr(press, press, press, guide=press, plan=PressPlan())


@pytest.fixture(scope="module")
def run_ff_mf():  # type: ignore[no-untyped-def]
    return _run(("ff", "mf"))


def test_round_trip_and_to_newtons(tmp_path: Path, run_ff_mf) -> None:  # type: ignore[no-untyped-def]
    data = build_fsr_file(run_ff_mf, rig="sim (sim seed 0)", reference="press")
    res = write_fsr_calibration(data, tmp_path)
    assert res.path == tmp_path / FSR_FILE and res.previous is None
    cal = load_fsr_calibration(tmp_path)
    assert cal.pads == ("ff", "mf") and len(cal.digest) == 64
    pc = cal.data.pads["ff"]
    assert pc.model == run_ff_mf.fits["ff"].chosen
    assert pc.n_samples == run_ff_mf.fits["ff"].n_samples
    assert set(pc.quality) == {"linear_counts", "linear_conductance", "power_law"}
    # Mapping in, mapping out; array in, array out; both equal the fitted model.
    m = run_ff_mf.fits["ff"].best.model
    forces = cal.to_newtons({"ff": 700, "mf": 0})
    assert forces["ff"] == pytest.approx(float(m.predict(700)))
    assert forces["mf"] == 0.0
    arr = cal.to_newtons(np.array([[700, 700], [900, 900]]))
    assert arr.shape == (2, 2) and arr[0, 0] == pytest.approx(forces["ff"])
    f = cal.convert(FsrFrame(stamp_ns=5, counts={"ff": 800, "mf": 800}))
    assert f.stamp_ns == 5 and f.force_n["ff"] > 1.0
    with pytest.raises(CalibrationError, match="no calibration for pad 'th'"):
        cal.to_newtons({"th": 500})


def test_keeps_previous_and_merges_same_rig(tmp_path: Path, run_ff_mf) -> None:  # type: ignore[no-untyped-def]
    write_fsr_calibration(build_fsr_file(run_ff_mf, rig="r1", reference="x"), tmp_path)
    again = _run(("ff",), seed=0)
    res = write_fsr_calibration(build_fsr_file(again, rig="r1", reference="x"), tmp_path)
    assert res.previous == tmp_path / "fsr.previous.yaml" and res.previous.exists()
    assert any(line.startswith("ff:") for line in res.changes)
    assert any("carried over" in line and "mf" in line for line in res.changes)
    assert load_fsr_calibration(tmp_path).pads == ("ff", "mf")
    # Another rig's file is not merged into.
    res = write_fsr_calibration(build_fsr_file(again, rig="r2", reference="x"), tmp_path)
    assert load_fsr_calibration(tmp_path).pads == ("ff",)
    assert any("rig changed" in line for line in res.changes)


def test_load_errors_name_file_and_field(tmp_path: Path, run_ff_mf) -> None:  # type: ignore[no-untyped-def]
    write_fsr_calibration(build_fsr_file(run_ff_mf, rig="r", reference="x"), tmp_path)
    p = tmp_path / FSR_FILE
    d = yaml.safe_load(p.read_text())
    d["pads"]["ff"]["model"] = "cubic"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ProfileError, match=r"fsr.yaml: pads.ff.model: 'cubic' is not allowed"):
        load_fsr_calibration(p)
    d["pads"]["ff"]["model"] = "power_law"
    d["pads"]["ff"]["coefficients"] = [1.0]
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ProfileError, match="pads.ff.coefficients: model power_law needs 2"):
        load_fsr_calibration(p)
    with pytest.raises(ProfileError, match="file not found"):
        load_fsr_calibration(tmp_path / "nope.yaml")


def test_unwritable_folder_is_one_line(tmp_path: Path, run_ff_mf) -> None:  # type: ignore[no-untyped-def]
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(CalibrationError, match="cannot write"):
        write_fsr_calibration(build_fsr_file(run_ff_mf, rig="r", reference="x"), blocker / "sub")


def test_a_previous_name_that_is_taken_names_it_and_leaves_no_temporary(  # type: ignore[no-untyped-def]
    tmp_path: Path, run_ff_mf
) -> None:
    """The file being replaced cannot be kept (its .previous name is a folder): the error says
    so, naming that path, the current file stays, and no temporary file is left behind."""
    calib = build_fsr_file(run_ff_mf, rig="r", reference="x")
    write_fsr_calibration(calib, tmp_path)
    before = (tmp_path / FSR_FILE).read_text()
    (tmp_path / "fsr.previous.yaml").mkdir()
    with pytest.raises(CalibrationError, match=r"cannot keep .*fsr\.previous\.yaml"):
        write_fsr_calibration(calib, tmp_path)
    assert (tmp_path / FSR_FILE).read_text() == before
    assert {p.name for p in tmp_path.iterdir()} == {FSR_FILE, "fsr.previous.yaml"}


def test_sim_backend_calibration_makes_then_reuses(tmp_path: Path) -> None:
    rig = dataclasses.replace(
        load_rig("sim"), sim=dataclasses.replace(load_rig("sim").sim, pad_seed=5)
    )
    seen: list[str] = []
    p = fsr_calibration(rig, tmp_path, lambda prog: seen.append(prog.phase))
    assert p == tmp_path / "sim" / "pads-5" / FSR_FILE
    assert load_fsr_calibration(p).pads == FINGERS
    assert seen.count("done") == len(FINGERS)  # progress reported while it was made
    mtime = p.stat().st_mtime_ns
    seen.clear()
    assert fsr_calibration(rig, tmp_path, lambda prog: seen.append(prog.phase)) == p
    assert p.stat().st_mtime_ns == mtime and seen == []


# ------------------------------------------------------------------------------- tare ---


class FakeClock:
    def __init__(self) -> None:
        self.t = 0

    def now_ns(self) -> int:
        return self.t

    def wait_until(self, t_ns: int) -> None:
        self.t = max(self.t, t_ns)


class FakeTactile:
    """100 Hz BioTac frames; ``pressed`` fingers read high PDC, ``shaky`` ones jitter, ``absent``
    ones report Shadow's -9784."""

    def __init__(
        self, clock: FakeClock, *, pressed=(), shaky=(), absent=(), pdc=2540.0, silent=False
    ):  # type: ignore[no-untyped-def]
        self.clock, self.pressed, self.shaky, self.absent = clock, pressed, shaky, absent
        self.pdc, self.silent = pdc, silent
        self.last = 0
        self.rng = np.random.default_rng(0)

    @property
    def fingers(self) -> tuple[str, ...]:
        return FINGERS

    def read_biotac(self) -> list[BioTacFrame]:
        out = []
        while not self.silent and self.last + 10_000_000 <= self.clock.t:
            self.last += 10_000_000
            for f in FINGERS:
                pdc = self.pdc + self.rng.normal(0, 2)
                if f in self.pressed:
                    pdc += 300
                if f in self.shaky:
                    pdc += self.rng.normal(0, 80)
                out.append(
                    BioTacFrame(
                        finger=f,
                        stamp_ns=self.last,
                        pdc=SHADOW_ABSENT_PDC if f in self.absent else int(pdc),
                        tdc=2500,
                        tac=2000,
                        electrodes=np.full(24, 3000, dtype=np.int32),
                        pac=np.full(20, 2048, dtype=np.int32),
                        pac_start_ns=self.last,
                        pac_rate_hz=2000.0,
                    )
                )
        return out


def test_tare_ok_and_round_trip(tmp_path: Path) -> None:
    clock = FakeClock()
    res = tare(FakeTactile(clock), clock, TareParams())
    assert set(res.baseline) == set(FINGERS) and res.warnings == ()
    b = res.baseline["ff"]
    assert b.n == 50 and b.pdc_mean == pytest.approx(2540, abs=2)
    write_tare(build_tare_file(res.baseline, rig="fake", samples=50), tmp_path)
    back = load_tare(tmp_path)
    assert back["th"].pdc_mean == pytest.approx(res.baseline["th"].pdc_mean)
    # A second tare after drift warns, against the previous file.
    clock2 = FakeClock()
    res2 = tare(
        FakeTactile(clock2, pdc=2570.0), clock2, TareParams(), previous=read_previous_tare(tmp_path)
    )
    assert len(res2.warnings) == 5 and "drifted" in res2.warnings[0]
    w = write_tare(build_tare_file(res2.baseline, rig="fake", samples=50), tmp_path)
    assert w.previous is not None and w.previous.exists()


def test_tare_refuses_contact() -> None:
    clock = FakeClock()
    with pytest.raises(CalibrationError, match=r"tare refused: BioTac mf: PDC baseline"):
        tare(FakeTactile(clock, pressed=("mf",)), clock, TareParams())
    clock = FakeClock()
    with pytest.raises(CalibrationError, match=r"BioTac rf: PDC spread"):
        tare(FakeTactile(clock, shaky=("rf",)), clock, TareParams())


def test_tare_refuses_absent_sensor() -> None:
    clock = FakeClock()
    with pytest.raises(SensorAbsentError, match="BioTac lf is absent"):
        tare(FakeTactile(clock, absent=("lf",)), clock, TareParams())


def test_tare_times_out_without_frames() -> None:
    clock = FakeClock()
    with pytest.raises(RigError, match="too few BioTac frames"):
        tare(FakeTactile(clock, silent=True), clock, TareParams(), timeout_s=0.5)


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


@pytest.mark.parametrize("kind", ["linear_counts", "linear_conductance", "power_law"])
def test_convert_table_gives_force_n_bit_for_bit(run_ff_mf, kind: str) -> None:  # type: ignore[no-untyped-def]
    """convert() reads a per-pad table built from force_n: every count of the ADC's range, and
    every count outside it or not an int (force_n itself), gives force_n's own float."""
    data = build_fsr_file(run_ff_mf, rig="r", reference="x")
    coeffs = {"linear_counts": (-0.5, 0.01), "linear_conductance": (0.1, 0.05)}
    pads = {
        p: dataclasses.replace(
            pc, model=kind, coefficients=coeffs.get(kind, pc.coefficients), formula=""
        )
        for p, pc in data.pads.items()
    }
    cal = FsrCalibration(dataclasses.replace(data, pads=pads))
    m = cal.model("ff")
    odd: list[float] = [-5, -1, data.adc_steps, data.adc_steps + 7, 700.0, 700.5, -0.0, math.nan]
    for c in [*range(data.adc_steps), *odd]:
        got = cal.convert(FsrFrame(stamp_ns=c if isinstance(c, int) else 0, counts={"ff": c}))  # type: ignore[dict-item]
        want = m.force_n(c)
        assert _bits(got.force_n["ff"]) == _bits(want), c
        assert cal.to_newtons({"ff": c}) == {"ff": want} or math.isnan(want)  # type: ignore[dict-item]
    f = cal.convert(FsrFrame(stamp_ns=9, counts={"mf": 3, "ff": 500}))
    assert f == FsrForces(9, {"mf": cal.model("mf").force_n(3), "ff": m.force_n(500)})
    assert list(f.force_n) == ["mf", "ff"] and list(vars(f)) == ["stamp_ns", "force_n"]
    with pytest.raises(CalibrationError, match="no calibration for pad 'th'"):
        cal.convert(FsrFrame(stamp_ns=0, counts={"th": 500}))


def test_convert_tables_are_each_calibrations_own(run_ff_mf) -> None:  # type: ignore[no-untyped-def]
    """Two calibrations in one process (a recalibration, a sweep) never share a table: the
    second one's forces are its own model's, after the first one's table was built."""
    data = build_fsr_file(run_ff_mf, rig="r", reference="x")
    a = FsrCalibration(data)
    pc = data.pads["ff"]
    k, p = pc.coefficients if pc.model == "power_law" else (2.0, 0.8)
    other = dataclasses.replace(pc, model="power_law", coefficients=(2 * k, p), formula="")
    b = FsrCalibration(dataclasses.replace(data, pads={**data.pads, "ff": other}))
    frame = FsrFrame(stamp_ns=1, counts={"ff": 800, "mf": 800})
    fa, fb = a.convert(frame), b.convert(frame)
    assert fa.force_n["ff"] == a.model("ff").force_n(800)
    assert fb.force_n["ff"] == b.model("ff").force_n(800) != fa.force_n["ff"]
    assert fb.force_n["mf"] == fa.force_n["mf"]
