"""Tare and normalisation of BioTac readings (paper "Initialization", docs/method.md sec. 2-3).

Tare: the baseline of each channel is the mean of N readings (N = ``tare.samples``, 50 in the
paper) taken while the finger touches nothing.

Normalisation, within a window of +-W counts (``tare.window_counts``, 200 in the paper) around the
baseline. With ``u = sign * (x - baseline) / W`` and ``sign`` = +1 for PDC (its counts rise with
pressure) and -1 for the electrodes (their counts fall as the skin presses on them,
docs/sensors.md):

- ``normalisation: signed`` (default): value ``S = clip(u, 0, 1)``; idle reads 0.
- ``normalisation: minmax``: the paper's literal min-max over [baseline - W, baseline + W],
  oriented so that contact raises it: ``m = clip((u + 1) / 2, 0, 1)``; idle reads 0.5.

Choice for minmax: the *contact signal* the controller uses for eq. 2 and for the termination
test ``S >= tau`` is always ``clip(2 * (m - 0.5), 0, 1)``, which equals the signed S, so the grasp
does not change with the option (feeding the idle 0.5 into eq. 2 would stop every finger at once).
What changes is the *slip channel* (:func:`channel_value`): with minmax it is ``m``, two-sided and
half as steep, so unloading below the baseline is seen too; slip thresholds are in those units.

Electrodes: the 24 per-electrode values are combined into one finger value as the mean of the
``tare.electrode_top_k`` largest (default 4). Contact is local: it moves a few electrodes by tens
to hundreds of counts (docs/sensors.md), so the mean of all 24 dilutes it ~6x, while the
single largest is as noisy as one electrode (~5 counts sample to sample).

PAC energy: one value per frame, the mean of ``(pac - pac_baseline)^2`` over the frame's PAC
samples (counts^2), stamped at the frame stamp; frames without PAC samples give no value.

An absent BioTac (Shadow reports pdc = -9784) raises SensorAbsentError; it never reads as idle.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from graspctl.control.params import TareParams
from graspctl.errors import SensorAbsentError
from graspctl.frames import N_ELECTRODES, SHADOW_ABSENT_PDC, BioTacFrame

Channel = Literal["pdc", "electrodes", "pac_energy"]
FloatArray = npt.NDArray[np.float64]

PDC_SIGN = 1.0
"""PDC counts rise with pressure."""
ELECTRODE_SIGN = -1.0
"""Electrode counts fall as the skin presses on them."""


@dataclass(frozen=True, eq=False)
class TareBaseline:
    """Per-channel baseline of one finger's BioTac: mean (and spread) of ``n`` readings."""

    finger: str
    pdc_mean: float
    pdc_std: float
    electrodes_mean: FloatArray  # (24,)
    electrodes_std: FloatArray  # (24,)
    pac_mean: float  # NaN if the tare frames held no PAC samples
    tdc_mean: float
    n: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "finger": self.finger,
            "pdc_mean": float(self.pdc_mean),
            "pdc_std": float(self.pdc_std),
            "electrodes_mean": [float(v) for v in self.electrodes_mean],
            "electrodes_std": [float(v) for v in self.electrodes_std],
            "pac_mean": float(self.pac_mean),
            "tdc_mean": float(self.tdc_mean),
            "n": int(self.n),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TareBaseline:
        em = np.asarray(d["electrodes_mean"], dtype=np.float64)
        es = np.asarray(d["electrodes_std"], dtype=np.float64)
        if em.shape != (N_ELECTRODES,) or es.shape != (N_ELECTRODES,):
            raise ValueError(f"baseline {d.get('finger')}: need {N_ELECTRODES} electrodes")
        return cls(
            finger=str(d["finger"]),
            pdc_mean=float(d["pdc_mean"]),
            pdc_std=float(d["pdc_std"]),
            electrodes_mean=em,
            electrodes_std=es,
            pac_mean=float(d["pac_mean"]),
            tdc_mean=float(d["tdc_mean"]),
            n=int(d["n"]),
        )


def check_present(frame: BioTacFrame) -> None:
    """Raise SensorAbsentError for an absent BioTac (pdc == -9784 on Shadow)."""
    if frame.absent:
        raise SensorAbsentError(
            f"BioTac {frame.finger}: sensor absent (pdc = {frame.pdc}) at {frame.stamp_ns} ns"
        )


def compute_baseline(frames: Sequence[BioTacFrame]) -> TareBaseline:
    """Baseline of one finger: mean and standard deviation of each channel over ``frames``."""
    if not frames:
        raise ValueError("compute_baseline needs at least one frame")
    finger = frames[0].finger
    for f in frames:
        check_present(f)
        if f.finger != finger:
            raise ValueError(f"compute_baseline: frames of {finger} and {f.finger} mixed")
    pdc = np.array([f.pdc for f in frames], dtype=np.float64)
    el = np.stack([np.asarray(f.electrodes, dtype=np.float64) for f in frames])
    if el.shape[1] != N_ELECTRODES:
        raise ValueError(f"BioTac {finger}: {el.shape[1]} electrodes, expected {N_ELECTRODES}")
    pac_parts = [np.asarray(f.pac, dtype=np.float64) for f in frames if f.pac.shape[0] > 0]
    pac_mean = float(np.concatenate(pac_parts).mean()) if pac_parts else float("nan")
    return TareBaseline(
        finger=finger,
        pdc_mean=float(pdc.mean()),
        pdc_std=float(pdc.std()),
        electrodes_mean=el.mean(axis=0),
        electrodes_std=el.std(axis=0),
        pac_mean=pac_mean,
        tdc_mean=float(np.mean([f.tdc for f in frames])),
        n=len(frames),
    )


def check_baseline(b: TareBaseline, tare: TareParams) -> str | None:
    """Why a baseline must be refused (finger moving, pressed, or noisy), or None if fine."""
    if b.pdc_std > tare.max_spread_counts:
        return (
            f"BioTac {b.finger}: PDC spread {b.pdc_std:.1f} counts over {b.n} tare readings "
            f"exceeds max_spread_counts {tare.max_spread_counts:g} (finger moving or touching?)"
        )
    offset = b.pdc_mean - tare.idle_pdc_counts
    if abs(offset) > tare.max_offset_counts:
        return (
            f"BioTac {b.finger}: PDC baseline {b.pdc_mean:.0f} is {offset:+.0f} counts from idle "
            f"{tare.idle_pdc_counts:g} (max_offset_counts {tare.max_offset_counts:g}; pressed?)"
        )
    return None


@dataclass(frozen=True)
class HandBaseline(Mapping[str, TareBaseline]):
    """Baselines of all fingers, finger -> TareBaseline, with a plain-dict form for YAML/logs."""

    fingers: Mapping[str, TareBaseline]

    def __getitem__(self, finger: str) -> TareBaseline:
        return self.fingers[finger]

    def __iter__(self) -> Iterator[str]:
        return iter(self.fingers)

    def __len__(self) -> int:
        return len(self.fingers)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return {f: b.to_dict() for f, b in self.fingers.items()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Mapping[str, Any]]) -> HandBaseline:
        out = {}
        for f, bd in d.items():
            b = TareBaseline.from_dict(bd)
            if b.finger != f:
                raise ValueError(f"baseline under key {f!r} is for finger {b.finger!r}")
            out[f] = b
        return cls(out)


# ------------------------------------------------------------------------- normalisation ---


def _u(x: float | FloatArray, baseline: float | FloatArray, sign: float, window: float) -> Any:
    return sign * (np.asarray(x, dtype=np.float64) - baseline) / window


def _normalise_one(x: float, baseline: float, sign: float, tare: TareParams, clip: bool) -> float:
    """:func:`normalise` of one value (the controller, every frame of every finger): the same
    IEEE operations in Python floats, without numpy's per-call overhead. min/max clip as np.clip
    does, NaN and -0.0 included (tests/unit/test_control_scalar_paths.py: the two paths agree
    bit for bit)."""
    us = sign * (x - baseline) / tare.window_counts
    vs = us if tare.normalisation == "signed" else (us + 1) / 2
    if not clip:
        return float(vs)
    # min(max(vs, 0.0), 1.0) as comparisons (the same float, NaN and zeros' signs included:
    # max keeps its first argument unless the second is larger, min unless it is smaller),
    # without two builtin calls (~0.5 us a frame).
    v = 0.0 if vs < 0.0 else vs
    return float(1.0 if v > 1.0 else v)


def normalise(
    x: float | FloatArray,
    baseline: float | FloatArray,
    sign: float,
    tare: TareParams,
    clip: bool = True,
) -> float | FloatArray:
    """Normalised value in the profile's mode ('signed': idle 0; 'minmax': idle 0.5), clipped
    to [0, 1] unless ``clip`` is False (the slip signal, see SlipParams.clip_signal)."""
    if isinstance(x, float) and isinstance(baseline, float):
        return _normalise_one(x, baseline, sign, tare, clip)
    u = _u(x, baseline, sign, tare.window_counts)
    v = u if tare.normalisation == "signed" else (u + 1) / 2
    if clip:
        v = np.clip(v, 0.0, 1.0)
    return float(v) if np.ndim(v) == 0 else v


def _combine_electrodes(values: FloatArray, top_k: int) -> float:
    k = max(1, min(top_k, values.shape[-1]))
    return float(np.mean(np.partition(values, values.shape[-1] - k)[-k:]))


def pdc_value(frame: BioTacFrame, b: TareBaseline, tare: TareParams, clip: bool = True) -> float:
    """PDC normalised in the profile's mode."""
    # Every finger's frame every tick (twice in the lift: contact signal and slip channel):
    # check_present's test and normalise's one-value path called directly, three Python calls
    # fewer (~0.3-0.5 us each on the loop's machine).
    if frame.pdc == SHADOW_ABSENT_PDC:
        check_present(frame)
    return _normalise_one(float(frame.pdc), b.pdc_mean, PDC_SIGN, tare, clip)


def electrode_value(
    frame: BioTacFrame, b: TareBaseline, tare: TareParams, clip: bool = True
) -> float:
    """Electrodes normalised per electrode in the profile's mode, mean of the top-k."""
    check_present(frame)
    e = np.asarray(frame.electrodes, dtype=np.float64)
    v = np.asarray(normalise(e, b.electrodes_mean, ELECTRODE_SIGN, tare, clip))
    return _combine_electrodes(v, tare.electrode_top_k)


def to_contact_signal(value: float, tare: TareParams) -> float:
    """Contact signal S in [0, 1], idle 0, from a normalised value in either mode."""
    if tare.normalisation == "signed":
        return value
    return min(max(2.0 * (value - 0.5), 0.0), 1.0)


def contact_signal(
    frame: BioTacFrame,
    b: TareBaseline,
    tare: TareParams,
    channel: Literal["pdc", "electrodes"] = "pdc",
) -> float:
    """The S of eq. 2 and of the termination test ``S >= tau`` (idle 0 in both modes)."""
    v = pdc_value(frame, b, tare) if channel == "pdc" else electrode_value(frame, b, tare)
    return v if tare.normalisation == "signed" else to_contact_signal(v, tare)


def pac_energy(frame: BioTacFrame, b: TareBaseline) -> float | None:
    """Mean of (pac - pac baseline)^2 over the frame's PAC samples; None if it has none."""
    check_present(frame)
    if frame.pac.shape[0] == 0:
        return None
    if not np.isfinite(b.pac_mean):
        raise ValueError(f"BioTac {b.finger}: baseline has no PAC mean (tare saw no PAC samples)")
    d = np.asarray(frame.pac, dtype=np.float64) - b.pac_mean
    return float(np.mean(d * d))


def channel_value(
    frames: BioTacFrame | Sequence[BioTacFrame],
    baseline: TareBaseline,
    channel: Channel,
    tare: TareParams,
    clip: bool = False,
) -> tuple[npt.NDArray[np.int64], FloatArray]:
    """The slip detector's input signal: (stamps_ns, values), one sample per frame.

    'pdc' and 'electrodes' give the normalised value (profile's mode) at the frame stamp,
    unclipped unless ``clip`` (SlipParams.clip_signal);
    'pac_energy' gives the frame's PAC energy at the frame stamp (frames without PAC samples are
    skipped). Depends only on the frames, the baseline and the params, so analysis can replay
    the controller's detector from a log.
    """
    seq = [frames] if isinstance(frames, BioTacFrame) else list(frames)
    stamps: list[int] = []
    values: list[float] = []
    for f in seq:
        v = channel_sample(f, baseline, channel, tare, clip)
        if v is not None:
            stamps.append(int(f.stamp_ns))
            values.append(v)
    return np.asarray(stamps, dtype=np.int64), np.asarray(values, dtype=np.float64)


def channel_sample(
    frame: BioTacFrame,
    baseline: TareBaseline,
    channel: Channel,
    tare: TareParams,
    clip: bool = False,
) -> float | None:
    """One frame's :func:`channel_value` sample as a Python float (None: the frame has none,
    e.g. no PAC samples): the live detector takes one a tick."""
    if frame.finger != baseline.finger:
        raise ValueError(f"frame of {frame.finger} given with the baseline of {baseline.finger}")
    if channel == "pdc":
        return pdc_value(frame, baseline, tare, clip)
    if channel == "electrodes":
        return electrode_value(frame, baseline, tare, clip)
    if channel == "pac_energy":
        return pac_energy(frame, baseline)
    raise ValueError(f"unknown slip channel {channel!r}")
