"""The grasp controller's per-finger bookkeeping and the per-tick work it does on all fingers.

:class:`Finger` is one finger's mutable state inside :class:`~graspctl.control.grasp.
GraspController` (published each tick as a :class:`~graspctl.control.state.FingerState`). The
functions below are the controller's every-tick loops over its five fingers, each one call
for the hand: the measured J0 and the contact signal from the tick's frames
(:func:`sense`), the lead cap on the closing targets (:func:`enforce_lead`) and the published
finger states (:func:`finger_states`). The methods they replace (``WrapJoint.measured``,
``put_targets``, ``split_j0``, ``contact_signal``, ``_at_ceiling``, ``frozen_new``) are written
out in them with the same operations in the same order, so every float is the same bit for
bit: a Python call costs ~0.1 us warm and several times that in the trial, where the physics
steps in between leave the caches cold, and these loops made about 60 of them a tick
(tests/unit/test_control_finger_loops.py compares them with the methods).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

from graspctl.control.coupling import WrapJoint
from graspctl.control.params import SafetyParams, TareParams
from graspctl.control.slip_cues import FingerSlip
from graspctl.control.state import FingerState, FingerStatus
from graspctl.control.tare import TareBaseline, contact_signal
from graspctl.frames import BioTacFrame

_new = object.__new__
_put = object.__setattr__


def capped(target: float, cap: float, lo: float, hi: float) -> float:
    """``min(max(min(target, cap), lo), hi)``: a target held within its lead cap, then within
    its range. Written as comparisons, which give the same float for any input, NaN and the
    sign of a zero included (``min`` keeps its first argument unless the second is smaller,
    ``max`` unless it is larger), without three builtin calls (tests/unit/
    test_control_tick_paths.py); :func:`enforce_lead` writes it out twice a finger."""
    v = cap if cap < target else target
    v = lo if lo > v else v
    return hi if hi < v else v


class Fault(Exception):
    """A fault the controller ends the trial on, with the finger it concerns (if one)."""

    def __init__(self, reason: str, finger: str | None = None) -> None:
        super().__init__(reason)
        self.finger = finger


@dataclass
class Finger:
    """Mutable per-finger bookkeeping (private to the controller; published as FingerState)."""

    name: str
    contact_joint: str
    wrap: WrapJoint
    status: FingerStatus = FingerStatus.IDLE
    s: float = 0.0
    fsr_force_n: float = 0.0
    last_frame: BioTacFrame | None = None
    baseline: TareBaseline | None = None  # this finger's entry of the controller's tare baseline
    pdc_above: float | None = None
    contact_time_ns: int | None = None
    tip_time_ns: int | None = None
    j0_target: float = 0.0
    j0_measured: float = 0.0
    detector: FingerSlip | None = None
    slip_now: bool = False
    n_slips: int = 0
    n_tightens: int = 0
    tare_frames: list[BioTacFrame] = field(default_factory=list)
    stall_since_ns: int | None = None
    tip_stopped: bool = False
    pad_seen: bool = False  # its FSR read contact during this attempt's contact/wrap
    limit_no_pad: bool = False  # contact joint ended at its limit without pad contact
    tip_j0_fraction: float | None = None  # J0 (fraction of its range) when the tip touched
    joints: tuple[str, ...] = ()  # contact joint, then the wrap's: checked present every tick
    # The wrap joint's names, read every tick (the WrapJoint is frozen): J2 and J1 of a
    # coupled finger (a single joint, the thumb's: both), and whether split_j0 may be written
    # out (coupled, both maxima >= 0: split_j0 raises otherwise, and still does).
    j2_name: str = ""
    j1_name: str = ""
    coupled: bool = False
    single: bool = False
    split_inline: bool = False

    def __post_init__(self) -> None:
        w = self.wrap
        self.joints = (self.contact_joint, *w.names)
        self.coupled = w.coupled
        self.single = len(w.names) == 1
        self.j2_name = w.names[0]
        self.j1_name = w.names[-1]
        self.split_inline = w.coupled and w.j2_max_rad >= 0 and w.j1_max_rad >= 0

    def reset_attempt(self) -> None:
        """Forget one attempt's contact history (a re-grasp starts from the pre-grasp pose)."""
        self.contact_time_ns = self.tip_time_ns = self.stall_since_ns = None
        self.detector = None
        self.tip_stopped = self.pad_seen = self.limit_no_pad = False
        self.tip_j0_fraction = None


def sense(
    fingers: Sequence[Finger],
    pos: Mapping[str, float],
    complete: bool,
    latest: Mapping[str, BioTacFrame],
    tare: TareParams,
    channel: Literal["pdc", "electrodes"],
) -> None:
    """Each finger's measured J0 (``WrapJoint.measured``) and, from its latest frame of the
    tick, S (``contact_signal``) and the PDC above its baseline. ``complete``: every joint is
    in ``pos``; else each finger's are looked up in turn, the first missing one a
    :class:`Fault` once the fingers before it are updated."""
    # contact_signal of PDC in 'signed' mode is pdc_value's _normalise_one, clipped, which
    # is written out here (an absent frame never gets here: the controller faults on it first)
    inline = channel == "pdc" and tare.normalisation == "signed"
    window = tare.window_counts
    for fi in fingers:
        if not complete:
            for j in fi.joints:
                if j not in pos:
                    raise Fault(f"joint {j} missing from the joint state", fi.name)
        # measured(): sum()'s own order, 0 + J2 + J1, or 0 + J (0 + -0.0 is 0.0, as in sum)
        if fi.coupled:
            fi.j0_measured = float(0 + pos[fi.j2_name] + pos[fi.j1_name])
        elif fi.single:
            fi.j0_measured = float(0 + pos[fi.j2_name])
        else:
            fi.j0_measured = fi.wrap.measured(pos)
        new = latest.get(fi.name)
        if new is None:
            continue
        fi.last_frame = new
        b = fi.baseline
        if b is None:
            continue
        if inline:
            x = float(new.pdc)
            us = 1.0 * (x - b.pdc_mean) / window
            v = 0.0 if us < 0.0 else us
            fi.s = float(1.0 if v > 1.0 else v)
            fi.pdc_above = x - b.pdc_mean
        else:
            fi.s = contact_signal(new, b, tare, channel)
            fi.pdc_above = float(new.pdc) - b.pdc_mean


def enforce_lead(
    fingers: Sequence[Finger],
    t: dict[str, float],
    limits: Mapping[str, tuple[float, float]],
    pos: Mapping[str, float],
    lead: float,
) -> None:
    """No closing target leads its measured joint by more than ``lead``: each finger's contact
    joint target and its J0 target :func:`capped`, the J0's joint targets into ``t``
    (``WrapJoint.put_targets``: J2 then J1, eq. 1's split; the thumb's one joint clamped)."""
    for fi in fingers:
        j = fi.contact_joint
        lo, hi = limits[j]
        target, cap = t[j], pos[j] + lead
        v = cap if cap < target else target
        v = lo if lo > v else v
        t[j] = hi if hi < v else v
        w = fi.wrap
        lo, hi = w.j0_min_rad, w.j0_max_rad
        target, cap = fi.j0_target, fi.j0_measured + lead
        v = cap if cap < target else target
        v = lo if lo > v else v
        j0 = hi if hi < v else v
        fi.j0_target = j0
        if fi.split_inline and type(j0) is float and j0 == j0:
            # split_j0's float path: min(max(j0, 0), j2 + j1 max), J2 first, then J1 <= J2
            j2_max, j1_max = w.j2_max_rad, w.j1_max_rad
            top = j2_max + j1_max
            a = 0.0 if j0 < 0.0 else j0
            a = top if top < a else a
            j2 = a if a < j2_max else j2_max
            r = a - j2
            r = 0.0 if r < 0.0 else r
            r = j1_max if j1_max < r else r
            t[fi.j2_name] = j2
            t[fi.j1_name] = r if r < j2 else j2
        elif not fi.coupled:  # WrapJoint.clamp
            v = lo if lo > j0 else j0
            t[fi.j2_name] = hi if hi < v else v
        else:  # NaN, or maxima split_j0 refuses: its own path
            w.put_targets(j0, t)


def finger_states(
    fingers: Sequence[Finger], targets: Mapping[str, float], safety: SafetyParams
) -> dict[str, FingerState]:
    """The published state of each finger (``at_force_ceiling``: the controller's
    ``_at_ceiling``), built as :func:`graspctl.frames.frozen_new` builds it."""
    force_cap, pdc_cap = safety.force_ceiling_n, safety.pdc_ceiling_counts
    out: dict[str, FingerState] = {}
    for fi in fingers:
        det = fi.detector
        pa = fi.pdc_above
        fs = _new(FingerState)
        _put(
            fs,
            "__dict__",
            {
                "status": fi.status,
                "s": fi.s,
                "fsr_force_n": fi.fsr_force_n,
                "slope": det.last_slope if det is not None else None,
                "slip": fi.slip_now,
                "contact_time_ns": fi.contact_time_ns,
                "tip_contact_time_ns": fi.tip_time_ns,
                "contact_target_rad": targets.get(fi.contact_joint, 0.0),
                "j0_target_rad": fi.j0_target,
                "j0_measured_rad": fi.j0_measured,
                "pdc_above_baseline": pa,
                "at_force_ceiling": fi.fsr_force_n >= force_cap
                or (pa is not None and pa >= pdc_cap),
                "n_slips": fi.n_slips,
                "n_tightens": fi.n_tightens,
            },
        )
        out[fi.name] = fs
    return out
