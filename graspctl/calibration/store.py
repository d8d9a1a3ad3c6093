"""Calibration files: ``calibration/fsr.yaml`` and ``calibration/biotac_tare.yaml``.

Both are YAML with a schema version, loaded through :func:`graspctl.config.from_data`, so every
problem is one ``file: field: problem`` line. Writing is atomic (temp file + rename) and keeps the
file it replaces as ``<name>.previous.yaml``; the change is described in plain lines.

``fsr.yaml`` (one entry per pad)::

    schema_version: 1
    kind: fsr_calibration
    created_utc: '2025-01-01T12:00:00Z'
    rig: sim (seed 0)                   # rig identity: profile name, port, seed
    reference: sim-press load cell HX711 80 Hz
    divider_r_ohm: 10000.0
    adc_steps: 1024
    pads:
      ff:
        pad_id: sim/ff                   # which physical pad (rig + position, or a label)
        model: power_law                 # chosen by held-out RMSE, or forced (selection)
        selection: auto                  # auto (held-out RMSE) or forced (calibrate-fsr --model)
        coefficients: [1.93, 0.81]       # in the order the formula names them: [k, p]
        formula: F = k * G**p, G = 1e6*c/(R*(1024-c)) uS, R = 10000 ohm
        units: {force: N, counts: ADC counts, conductance: uS, k: N/uS**p, p: dimensionless}
        valid_force_n: [0.2, 20.0]       # reference force range the fit saw
        valid_counts: [250, 966]
        n_samples: 4381
        quality: {linear_counts: {r2: .., rmse_n: .., max_error_n: .., heldout_rmse_n: ..}, ...}
        warnings: []

:class:`FsrCalibration` is what a grasp trial uses: ``to_newtons`` and ``convert(FsrFrame)``,
plus ``digest`` (sha256 of the file) for the trial's log.

``formula``, ``units`` and ``selection`` are for the reader (what the coefficients mean without
this code); ``model`` and ``coefficients`` are what is evaluated. Files written before these
fields existed still load (they default to empty / ``auto``); a stated formula that is not the
model's is refused, so the text can never contradict what a trial computes.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import yaml

from graspctl.calibration.fit import (
    DEFAULT_ADC_STEPS,
    DEFAULT_DIVIDER_R_OHM,
    MODELS,
    N_COEFFICIENTS,
    FitQuality,
    FsrModel,
    ModelKind,
    model_formula,
    model_units,
)
from graspctl.calibration.procedure import FsrCalibrationRun
from graspctl.config import from_data, read_yaml, rng, to_data
from graspctl.control.tare import HandBaseline, TareBaseline
from graspctl.errors import CalibrationError, ProfileError
from graspctl.frames import FsrForces, FsrFrame, frozen_new

SCHEMA_VERSION = 1
FSR_FILE = "fsr.yaml"
TARE_FILE = "biotac_tare.yaml"
DEFAULT_DIR = Path("calibration")

FloatArray = npt.NDArray[np.float64]

_TABLE_MAX_STEPS = 1 << 14
"""ADCs up to 14 bits get a count -> force table per pad (16k floats); wider ones go through
force_n for every count."""


# ------------------------------------------------------------------------- file schema ---


@dataclass(frozen=True, kw_only=True)
class PadCalibration:
    # kw_only: the defaulted reader's fields sit next to the coefficients they explain.
    pad_id: str
    model: ModelKind
    selection: Literal["auto", "forced"] = "auto"
    coefficients: tuple[float, ...]
    formula: str = ""
    """Empty in files older than this field; else :func:`model_formula` of the model."""
    units: dict[str, str] = field(default_factory=dict)
    valid_force_n: tuple[float, float]
    valid_counts: tuple[int, int]
    n_samples: int = field(metadata=rng(1, None))
    quality: dict[str, FitQuality]
    warnings: tuple[str, ...] = ()

    def validate(self) -> tuple[str, str] | None:
        n = N_COEFFICIENTS[self.model]
        if len(self.coefficients) != n:
            return "coefficients", f"model {self.model} needs {n} coefficients"
        if not all(np.isfinite(self.coefficients)):
            return "coefficients", "must be finite numbers"
        if self.valid_force_n[0] > self.valid_force_n[1]:
            return "valid_force_n", "give [low, high] with low <= high"
        if self.valid_counts[0] > self.valid_counts[1]:
            return "valid_counts", "give [low, high] with low <= high"
        for k in self.quality:
            if k not in MODELS:
                return f"quality.{k}", f"unknown model; use one of: {', '.join(MODELS)}"
        return None


@dataclass(frozen=True)
class FsrCalibrationFile:
    schema_version: int
    kind: Literal["fsr_calibration"]
    created_utc: str
    rig: str
    reference: str
    pads: dict[str, PadCalibration]
    divider_r_ohm: float = field(default=DEFAULT_DIVIDER_R_OHM, metadata=rng(1, 1e7))
    adc_steps: int = field(default=DEFAULT_ADC_STEPS, metadata=rng(2, 1 << 24))

    def validate(self) -> tuple[str, str] | None:
        if self.schema_version != SCHEMA_VERSION:
            return "schema_version", f"{self.schema_version} is not supported; use {SCHEMA_VERSION}"
        if not self.pads:
            return "pads", "no pads"
        for pad, pc in self.pads.items():
            want = model_formula(pc.model, self.divider_r_ohm, self.adc_steps)
            if pc.formula and " ".join(pc.formula.split()) != want:
                return (
                    f"pads.{pad}.formula",
                    f"is not model {pc.model}'s; use {want!r} (or omit it)",
                )
        return None


@dataclass(frozen=True)
class TareFile:
    schema_version: int
    kind: Literal["biotac_tare"]
    created_utc: str
    rig: str
    samples: int
    fingers: dict[str, Any]
    """finger -> :meth:`graspctl.control.tare.TareBaseline.to_dict`."""

    def validate(self) -> tuple[str, str] | None:
        if self.schema_version != SCHEMA_VERSION:
            return "schema_version", f"{self.schema_version} is not supported; use {SCHEMA_VERSION}"
        return None


# -------------------------------------------------------------------- the usable object ---


class FsrCalibration:
    """Counts -> newtons for each pad, as a grasp trial uses it.

    Outside a pad's valid range the model is extrapolated (a power law does that sensibly, a
    straight line in counts does not); ``in_range`` tells whether a reading is covered.
    """

    def __init__(self, data: FsrCalibrationFile, source: str = "", digest: str = "") -> None:
        self.data = data
        self.source = source
        self.digest = digest
        self._models = {
            pad: FsrModel(
                kind=pc.model,
                coefficients=tuple(pc.coefficients),
                divider_r_ohm=data.divider_r_ohm,
                adc_steps=data.adc_steps,
            )
            for pad, pc in data.pads.items()
        }
        # pad -> {count: force_n(count)} over the ADC's range, built on a pad's first
        # conversion: the trial converts 5 pads a frame at 500 Hz, ~10 us a pad through
        # force_n on a loaded machine against a dict lookup here. The values are force_n's own
        # (the same floats); a count the table lacks (out of range, not an int) goes through
        # force_n. Bound to this object's models, which never change after
        # __init__ (tests/calibration/test_calib_store_tare.py: the table equals force_n).
        # The recorder's worker converts too: two threads building one pad's table at once
        # build the same table twice, and either may stay.
        self._tables: dict[str, dict[int, float]] = {}

    def _table(self, pad: str) -> dict[int, float]:
        m = self.model(pad)
        steps = m.adc_steps if m.adc_steps <= _TABLE_MAX_STEPS else 0
        table = {c: m.force_n(c) for c in range(steps)}
        self._tables[pad] = table
        return table

    @property
    def pads(self) -> tuple[str, ...]:
        return tuple(self.data.pads)

    def model(self, pad: str) -> FsrModel:
        try:
            return self._models[pad]
        except KeyError:
            raise CalibrationError(
                f"{self.source or 'FSR calibration'}: no calibration for pad {pad!r} "
                f"(it has {', '.join(self.pads)}); run graspctl calibrate-fsr --pads {pad}"
            ) from None

    def to_newtons(
        self, counts: Mapping[str, int] | npt.ArrayLike
    ) -> dict[str, float] | FloatArray:
        """A mapping pad -> counts gives pad -> newtons; an array (..., n_pads) in ``pads``
        order gives an array of the same shape."""
        if isinstance(counts, Mapping):
            return self._forces(counts)
        arr = np.asarray(counts, dtype=np.float64)
        if arr.shape[-1] != len(self.pads):
            raise CalibrationError(
                f"counts have {arr.shape[-1]} columns, the calibration has {len(self.pads)} pads"
            )
        out = np.empty_like(arr)
        for i, p in enumerate(self.pads):
            out[..., i] = self._models[p].predict(arr[..., i])
        return out

    def _forces(self, counts: Mapping[str, int]) -> dict[str, float]:
        """pad -> newtons: :meth:`FsrModel.force_n` of each count, through the pad's table."""
        tables = self._tables
        out: dict[str, float] = {}
        for p, c in counts.items():
            table = tables.get(p)
            if table is None:
                table = self._table(p)  # unknown pad: CalibrationError, as model() says
            # Integers only: a float count (-0.0, 700.0) goes through force_n as before.
            f = table.get(c) if type(c) is int else None
            out[p] = f if f is not None else self._models[p].force_n(c)
        return out

    def convert(self, frame: FsrFrame) -> FsrForces:
        # frozen_new: no per-field __init__ (5 pads at 500 Hz)
        return frozen_new(
            FsrForces, {"stamp_ns": frame.stamp_ns, "force_n": self._forces(frame.counts)}
        )

    def in_range(self, pad: str, counts: int) -> bool:
        lo, hi = self.data.pads[pad].valid_counts
        return lo <= counts <= hi


# --------------------------------------------------------------------------- building ---


def _now_utc() -> str:
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def _rounded(q: FitQuality) -> FitQuality:
    return FitQuality(*(float(f"{v:.6g}") for v in dataclasses.astuple(q)))


def build_fsr_file(
    run: FsrCalibrationRun,
    *,
    rig: str,
    reference: str,
    pad_ids: Mapping[str, str] | None = None,
    created_utc: str | None = None,
    selection: Literal["auto", "forced"] = "auto",
) -> FsrCalibrationFile:
    pads = {
        pad: PadCalibration(
            pad_id=(pad_ids or {}).get(pad, f"{rig.split()[0]}/{pad}"),
            model=fit.chosen,
            selection=selection,
            coefficients=tuple(float(c) for c in fit.best.model.coefficients),
            formula=model_formula(fit.chosen, run.divider_r_ohm, run.adc_steps),
            units=model_units(fit.chosen),
            valid_force_n=(round(fit.valid_force_n[0], 4), round(fit.valid_force_n[1], 4)),
            valid_counts=fit.valid_counts,
            n_samples=fit.n_samples,
            quality={k: _rounded(mf.quality) for k, mf in fit.fits.items()},
            warnings=fit.warnings,
        )
        for pad, fit in run.fits.items()
    }
    return FsrCalibrationFile(
        schema_version=SCHEMA_VERSION,
        kind="fsr_calibration",
        created_utc=created_utc or _now_utc(),
        rig=rig,
        reference=reference,
        pads=pads,
        divider_r_ohm=run.divider_r_ohm,
        adc_steps=run.adc_steps,
    )


def build_tare_file(result_baseline: HandBaseline, *, rig: str, samples: int) -> TareFile:
    return TareFile(
        schema_version=SCHEMA_VERSION,
        kind="biotac_tare",
        created_utc=_now_utc(),
        rig=rig,
        samples=samples,
        fingers=result_baseline.to_dict(),
    )


# ------------------------------------------------------------------------ read / write ---


def plain_data(obj: Any) -> Any:
    """to_data, with numpy scalars made plain (YAML writes NaN as .nan and reads it back; the
    CLI's --json uses it too)."""
    data = to_data(obj)

    def fix(v: Any) -> Any:
        if isinstance(v, dict):
            return {k: fix(x) for k, x in v.items()}
        if isinstance(v, list):
            return [fix(x) for x in v]
        return v.item() if isinstance(v, np.generic) else v

    return fix(data)


@dataclass(frozen=True)
class WriteResult:
    path: Path
    previous: Path | None
    changes: tuple[str, ...]


def _write_atomic(path: Path, text: str) -> Path | None:
    """Write ``text`` to ``path``; the file it replaces becomes ``<stem>.previous.yaml``. On a
    failure the temporary file goes, and the error names the step and the file that failed."""
    tmp: str | None = None
    step = f"cannot write {path}"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        previous: Path | None = None
        if path.exists():
            previous = path.with_name(f"{path.stem}.previous{path.suffix}")
            step = f"cannot keep the file it replaces as {previous}"
            os.replace(path, previous)
            step = f"cannot write {path}"
        os.replace(tmp, path)
        tmp = None
    except OSError as e:
        raise CalibrationError(f"{step}: {e.strerror or e}") from None
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
    return previous


def _load(cls: type[Any], path: Path) -> tuple[Any, str]:
    from graspctl.yamlfile import read_bytes  # regular files only, size-capped (not /dev/zero)

    try:
        raw = read_bytes(path)
    except FileNotFoundError:
        hint = {FSR_FILE: "graspctl calibrate-fsr", TARE_FILE: "graspctl tare"}.get(path.name)
        raise ProfileError(
            str(path), None, "file not found" + (f"; make it with `{hint}`" if hint else "")
        ) from None
    except OSError as e:
        raise ProfileError(str(path), None, f"cannot read: {e.strerror or e}") from None
    return from_data(cls, read_yaml(path), str(path)), hashlib.sha256(raw).hexdigest()


def load_fsr_file(path: Path) -> FsrCalibrationFile:
    data, _ = _load(FsrCalibrationFile, path)
    return data  # type: ignore[no-any-return]


def load_fsr_calibration(path: Path | str = DEFAULT_DIR / FSR_FILE) -> FsrCalibration:
    """The FSR calibration in ``path`` (a file, or a folder holding ``fsr.yaml``)."""
    p = Path(path)
    if p.is_dir():
        p = p / FSR_FILE
    data, digest = _load(FsrCalibrationFile, p)
    return FsrCalibration(data, source=str(p), digest=digest)


def describe_fsr_change(old: FsrCalibrationFile | None, new: FsrCalibrationFile) -> tuple[str, ...]:
    """Plain lines on what changed per pad: model, and how far the new law moved the reading."""
    if old is None:
        return ("no previous FSR calibration",)
    lines: list[str] = []
    for pad, pc in new.pads.items():
        was = old.pads.get(pad)
        if was is None:
            lines.append(f"{pad}: new pad")
            continue
        m_new = FsrModel(pc.model, tuple(pc.coefficients), new.divider_r_ohm, new.adc_steps)
        m_old = FsrModel(was.model, tuple(was.coefficients), old.divider_r_ohm, old.adc_steps)
        lo, hi = pc.valid_counts
        grid = np.linspace(lo, hi, 64)
        f_new, f_old = m_new.predict(grid), m_old.predict(grid)
        i = int(np.argmax(np.abs(f_new - f_old)))
        rel = abs(f_new[i] - f_old[i]) / max(f_old[i], 1e-9)
        model = pc.model if pc.model == was.model else f"{was.model} -> {pc.model}"
        lines.append(
            f"{pad}: {model}; largest change {f_old[i]:.2f} -> {f_new[i]:.2f} N "
            f"({rel:+.0%}) at {grid[i]:.0f} counts"
        )
    if old.rig != new.rig:
        lines.insert(0, f"rig changed: {old.rig!r} -> {new.rig!r}")
    return tuple(lines)


def write_fsr_calibration(
    data: FsrCalibrationFile, out_dir: Path | str = DEFAULT_DIR, *, merge: bool = True
) -> WriteResult:
    """Write ``out_dir/fsr.yaml``; the old file becomes ``fsr.previous.yaml``.

    With ``merge``, pads in the old file but not recalibrated now are carried over (a run over
    ``--pads ff`` does not forget the other four), if the old file is of the same rig.
    """
    path = Path(out_dir) / FSR_FILE
    old: FsrCalibrationFile | None = None
    if path.exists():
        try:
            old = load_fsr_file(path)
        except ProfileError:
            old = None  # an unreadable old file is replaced, and kept as .previous
    changes = describe_fsr_change(old, data)
    same_rig = old is not None and (old.rig, old.divider_r_ohm, old.adc_steps) == (
        data.rig,
        data.divider_r_ohm,
        data.adc_steps,
    )
    if merge and old is not None and same_rig:
        carried = {p: c for p, c in old.pads.items() if p not in data.pads}
        if carried:
            data = dataclasses.replace(data, pads={**data.pads, **carried})
            changes += (f"carried over from the previous file: {', '.join(carried)}",)
    text = "# graspctl FSR calibration (graspctl calibrate-fsr). Edit with care.\n"
    text += yaml.safe_dump(plain_data(data), sort_keys=False, width=100)
    previous = _write_atomic(path, text)
    return WriteResult(path, previous, changes)


def load_tare(path: Path | str = DEFAULT_DIR / TARE_FILE) -> HandBaseline:
    p = Path(path)
    if p.is_dir():
        p = p / TARE_FILE
    data, _ = _load(TareFile, p)
    try:
        return HandBaseline.from_dict(data.fingers)
    except (KeyError, ValueError, TypeError) as e:
        raise ProfileError(str(p), "fingers", f"invalid baseline: {e}") from None


def write_tare(data: TareFile, out_dir: Path | str = DEFAULT_DIR) -> WriteResult:
    path = Path(out_dir) / TARE_FILE
    text = "# graspctl BioTac tare (graspctl tare): per-finger baselines, raw counts.\n"
    text += yaml.safe_dump(plain_data(data), sort_keys=False, width=100)
    previous = _write_atomic(path, text)
    return WriteResult(path, previous, ())


def read_previous_tare(out_dir: Path | str = DEFAULT_DIR) -> Mapping[str, TareBaseline] | None:
    """The tare in ``out_dir`` if there is a readable one (for drift warnings), else None."""
    path = Path(out_dir) / TARE_FILE
    if not path.exists():
        return None
    try:
        return load_tare(path)
    except ProfileError:
        return None


__all__ = [
    "FSR_FILE",
    "TARE_FILE",
    "FsrCalibration",
    "FsrCalibrationFile",
    "PadCalibration",
    "TareFile",
    "WriteResult",
    "build_fsr_file",
    "build_tare_file",
    "describe_fsr_change",
    "load_fsr_calibration",
    "load_fsr_file",
    "load_tare",
    "plain_data",
    "read_previous_tare",
    "write_fsr_calibration",
    "write_tare",
]
