"""The control core's own parameter types: what a rig profile's ``control`` and ``hand`` hold.

Frozen dataclasses with the one default of every constant (a profile that leaves a key out, and a
log analysed without a profile, both get these) and the range each number may take. They are
plain data: building them from a file is :func:`graspctl.config.from_data`'s job (called by
``graspctl.profiles``), so the core stays free of YAML and files. Angles are degrees (``*_deg``);
the controller converts to radians. The method behind each constant: docs/method.md.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

from graspctl.config import Problems, rng
from graspctl.frames import FINGERS, joint_name

SlipChannel = Literal["pdc", "electrodes", "pac_energy"]
SlipMethod = Literal["slope", "load_compensated", "pattern_shift", "vibration", "fusion"]
Normalisation = Literal["signed", "minmax"]


def digit_joints(finger: str) -> tuple[str, ...]:
    """Shadow joint names of one digit, base first (fingers J4..J1, thumb J5..J1)."""
    return tuple(
        joint_name(finger, i) for i in ((5, 4, 3, 2, 1) if finger == "th" else (4, 3, 2, 1))
    )


SHADOW_JOINTS: tuple[str, ...] = tuple(j for f in FINGERS for j in digit_joints(f))
"""Every joint of the Shadow Dexterous Hand (21). The simulator builds all of them and the
controller clamps every target to its limits, so a rig profile must give the limits of each."""


@dataclass(frozen=True)
class TareParams:
    samples: int = field(default=50, metadata=rng(5, 10000))
    window_counts: float = field(default=200.0, metadata=rng(1, 4000))
    normalisation: Normalisation = "signed"
    """'signed': S = clip(sign*(x-baseline)/window, 0, 1); 'minmax': the paper's literal
    min-max over [baseline-window, baseline+window] (idle reads 0.5)."""
    max_spread_counts: float = field(default=25.0, metadata=rng(0, 4000))
    """Refuse a tare whose PDC standard deviation exceeds this (finger moving or in contact)."""
    max_offset_counts: float = field(default=60.0, metadata=rng(0, 4000))
    """Refuse a tare whose PDC mean is this far from the rig's idle PDC (finger pressed)."""
    idle_pdc_counts: float = field(default=2540.0, metadata=rng(0, 4095))
    electrode_top_k: int = field(default=4, metadata=rng(1, 24))
    """Electrodes: the finger's value is the mean of the k largest per-electrode values."""
    timeout_s: float = field(default=5.0, metadata=rng(0.1, 600))
    """Fault if a finger has not delivered ``samples`` BioTac frames within this time."""


@dataclass(frozen=True)
class ContactParams:
    """FSR contact phase: flex each finger's base joint until its FSR reads contact."""

    fsr_contact_force_n: float = field(default=0.3, metadata=rng(0.01, 50))
    step_deg: float = field(default=0.5, metadata=rng(0.001, 10))
    timeout_s: float = field(default=8.0, metadata=rng(0.1, 600))
    stall_s: float = field(default=0.0, metadata=rng(0, 60))
    """A contact joint held at the full ``safety.max_lead_deg`` lead this long is blocked by
    the object with a part the FSR pad does not cover: it stops there (event ``contact_limit``,
    reason ``stalled``) instead of pushing until the phase times out. 0 disables it."""


@dataclass(frozen=True)
class WrapParams:
    """Coupled-joint wrap with Bezier easing (paper eqs. 1-3)."""

    bezier_k1: float = field(default=3.0, metadata=rng(-10, 10))
    bezier_k2: float = field(default=2.0, metadata=rng(-10, 10))
    theta_min_deg: float = field(default=0.05, metadata=rng(0, 10))
    theta_max_deg: float = field(default=1.0, metadata=rng(0, 10))
    tau_termination: float = field(default=0.1, metadata=rng(0, 1))
    channel: Literal["pdc", "electrodes"] = "pdc"
    timeout_s: float = field(default=10.0, metadata=rng(0.1, 600))
    squeeze_deg: float = field(default=0.0, metadata=rng(0, 45))
    """On tip contact, lead the measured J0 by this much (bounded by safety.max_lead_deg):
    with position servos the lead sets the grip force. 0 keeps the paper's stop-on-contact."""
    settle_s: float = field(default=0.0, metadata=rng(0, 10))
    """Once every finger has stopped, hold the grip this long before the checks at the wrap's
    end and the lift: the last fingers' squeeze builds its force (the servos' and the skin's
    lag, tens of ms) before the load comes on. 0: lift at once, the paper's."""

    def validate(self) -> Problems:
        if self.theta_min_deg > self.theta_max_deg:
            return "theta_min_deg", "must not exceed theta_max_deg"
        return None


@dataclass(frozen=True)
class SlipParams:
    """Slip detection in lift and hold (graspctl.control.slip, graspctl.control.slip_cues;
    docs/slip.md has the methods, their figures on simulated and real recordings, and how the
    shipped profiles' values were chosen)."""

    window_s: float = field(default=0.1, metadata=rng(0.005, 10))
    channel: SlipChannel = "pdc"
    threshold: float = field(default=1.0, metadata=rng(0, 1e9))
    """Change of slope between consecutive windows that counts as slip, in normalised-signal
    units per second (S/s) for pdc/electrodes, and in counts^2/s for pac_energy; for
    ``load_compensated`` a change of the relative rate, 1/s. 1.0 S/s: stable
    10 s holds of the simulated bottle (seeds 0-2, 5 fingers, 445 window pairs, unclipped PDC)
    gave |slope change| p99 0.21-0.30 and max 0.45; 1.0 clears that noise floor twice over.
    Re-measure on a real rig with ``graspctl analyze``."""
    min_samples: int = field(default=3, metadata=rng(2, 100000))
    clip_signal: bool = False
    """Clip the pdc/electrode slip signal to [0, 1] like the contact signal S (the paper's
    literal normalisation). Off by default: a grip pressing PDC more than ``window_counts`` above
    its baseline then reads a flat 1, and a flat signal hides every slip."""
    direction: Literal["both", "falling", "rising"] = "both"
    """Which slope changes are slip (graspctl.control.slip.SlipDirection): ``both`` is the
    paper's rule; ``falling`` only a signal being released (separates slip from loading)."""
    confirm_windows: int = field(default=0, metadata=rng(0, 100))
    """A slope change is slip only if this many following windows keep the signal moving the
    same way, faster than ``confirm_slope`` (0: the paper's one-comparison rule); for the
    pattern, vibration and fusion methods, only if they fire again. Each adds one window of
    latency."""
    confirm_slope: float = field(default=0.0, metadata=rng(0, 1e9))
    """Slope (same units as the signal per second) a confirming window must exceed."""
    strong_factor: float = field(default=0.0, metadata=rng(0, 1e9))
    """``slope`` method with ``confirm_windows`` > 0: a change of at least ``strong_factor`` x
    ``threshold`` is slip at once, without confirmation (0: every change waits). A grip settling
    at the lift onset kinks by a few thresholds and levels off, which the confirmation rejects;
    an object that slides several mm within one window releases the finger by ten or more, then
    rests, and the confirmation missed it (docs/slip.md)."""
    from_rest: bool = False
    """``slope`` method: the watch's first window is compared with a grip at rest (slope 0)
    instead of being skipped for want of a window before it. The watch starts at the lift, on
    a grip the wrap has just set; a slide that begins with the lift releases a finger in the
    first window, and without this only the second window's change could show it (which a
    slide over by then does not give: docs/slip.md, "Slides at the lift start")."""
    method: SlipMethod = "slope"
    """``slope``: the paper's change of slope on ``channel`` (with ``direction`` and the
    confirmation below); ``load_compensated``: the same rule on slope / max(level,
    ``load_floor``); ``pattern_shift``: the electrode pattern moves faster than
    ``pattern_threshold``; ``vibration``: PAC energy above ``vibration_threshold``; ``fusion``:
    at least ``fusion_votes`` of {slope change on ``channel``, pattern shift, vibration}."""
    pattern_threshold: float = field(default=2.0, metadata=rng(0, 1e9))
    """Electrode pattern shift that is slip: the norm of the change of the mean normalised
    deformation (24 electrodes, (E_tare - E) / window_counts each) from one window to the next,
    per second (S/s). 2.0: on public BioTac SP recordings (BioTacSP-DoS, Zapata-Impata et al.,
    Sensors 19(3):523, 2019: six slip directions and stable touches, ~100 Hz) it found 88 % of
    slips with 5 % false alarms on stable touches (docs/slip.md)."""
    vibration_threshold: float = field(default=3.0e5, metadata=rng(0, 1e12))
    """Mean PAC energy of a window that is slip, counts^2 about the tare PAC mean."""
    load_floor: float = field(default=0.5, metadata=rng(1e-6, 1e9))
    """``load_compensated``: the level (S) below which the slope is not divided further."""
    fusion_votes: int = field(default=2, metadata=rng(1, 3))
    """``fusion``: how many cues must fire in the same window (fewer when fewer cues have data:
    a recording without PAC fuses the other two)."""
    ringing_dose: float = field(default=0.0, metadata=rng(0, 1e12))
    """PAC ringing beside any method (graspctl.control.slip_ringing): a run of frames whose PAC
    rings (mean squared first difference above ``ringing_floor``) is slip once the sum of each
    frame's energy times its PAC span reaches this, counts^2 s; 0: off. A fingertip sliding
    millimetres rings for tens of ms at up to 1e6 counts^2, a grip's micro-slip of a few tenths
    of a mm (the arm stopping) for about as long at 1e3-1e4 (docs/slip.md)."""
    ringing_immediate: bool = False
    """The ringing cue alarms at the frame whose ringing reached the dose, instead of when that
    frame's window closes (up to ``window_s`` later): the alarm comes as soon as it is known.
    The window keeps one event (the first), so the method's event of that window is dropped."""
    onset_dose: float = field(default=0.0, metadata=rng(0, 1e12))
    """The lift-onset cue beside any method (graspctl.control.slip_onset), 0: off. The watch's
    first window is compared with a grip at rest: a finger whose channel falls faster than
    ``onset_threshold`` there and faster than ``onset_confirm_slope`` in the second window, and
    whose PAC rang (above ``ringing_floor``) for a run of at least this dose (counts^2 s) within
    those two windows, is slipping. Catches the short slides as the load comes on, which leave
    the paper's rule nothing to compare (docs/slip.md, "Slides at the lift start")."""
    onset_threshold: float = field(default=1.0, metadata=rng(0, 1e9))
    """The lift-onset cue's fall in the first window, S/s (the channel's units per second)."""
    onset_confirm_slope: float = field(default=2.0, metadata=rng(0, 1e9))
    """The lift-onset cue's fall in the second window, S/s."""
    sustain_floor: float = field(default=0.0, metadata=rng(0, 1e12))
    """The sustained-ringing cue beside any method (graspctl.control.slip_sustain), 0: off. A
    frame rings loud when the mean squared first difference of its PAC samples is above this,
    counts^2; the cue fires when at least ``sustain_fraction`` of a finger's frames over the
    last ``sustain_s`` rang loud, from ``sustain_after_s`` into the watch. Catches a slide
    that goes on for seconds at a steady rate (a lying rod drawn through the grip by the
    lift), which changes no slope and rings too unevenly to reach ``ringing_dose`` in one run
    (docs/slip.md, "Sustained ringing")."""
    sustain_s: float = field(default=0.3, metadata=rng(0.01, 60))
    """The sustained-ringing cue's window, s; also the least time between its events."""
    sustain_fraction: float = field(default=0.9, metadata=rng(0, 1))
    """The share of the window's frames that must ring loud."""
    sustain_after_s: float = field(default=0.7, metadata=rng(0, 600))
    """How long into the watch (from the lift start) the sustained-ringing cue waits: the grip
    settling as the load comes on rings for up to ~0.3 s."""
    drift_threshold: float = field(default=0.0, metadata=rng(0, 1e9))
    """The hold's load cue beside any method (graspctl.control.slip_drift), 0: off. From the
    hold's start, and again after every tighten, once ``drift_settle_s`` has passed, each held
    finger's mean electrode pattern of a window (normalised as ``pattern_shift`` has it) is
    compared with its own ``drift_lag_s`` before; the fingers' moves pooled (root of the sum of
    squares of the norms) farther than this mean the load on the grip is changing: the finger
    that moved most is tightened before a slide, as the load grows (docs/slip.md, "Pull
    test")."""
    drift_settle_s: float = field(default=0.2, metadata=rng(0, 10))
    """How long after the hold's start or a tighten the load cue waits before its first
    window (the tightened finger and the object settle meanwhile)."""
    drift_lag_s: float = field(default=1.0, metadata=rng(0.01, 600))
    """How far back the load cue's reference window lies (until that long has passed since
    it started: its first window). A lag longer than the hold is a fixed reference."""
    drift_rise: float = field(default=0.0, metadata=rng(0, 1e9))
    """The load cue's rise rule, 0: off (it needs ``drift_threshold`` on). The cue also
    reports once its pooled distance has been at least this many times its value
    ``drift_rise_lag_s`` before, and at least ``drift_rise_floor``, in
    ``drift_rise_windows`` windows in a row: a load on the grip growing faster and faster,
    which can drop a small object before the pooled distance reaches the threshold
    (graspctl.control.slip_drift; docs/slip.md, "Pull test"). Must be above 1 when on."""
    drift_rise_floor: float = field(default=0.15, metadata=rng(0, 1e9))
    """The least pooled distance the rise rule acts on (the stillest holds' window-to-window
    noise is about 0.1)."""
    drift_rise_lag_s: float = field(default=0.5, metadata=rng(0.01, 600))
    """How far back the rise rule's earlier distance lies."""
    drift_rise_windows: int = field(default=2, metadata=rng(1, 100))
    """Consecutive windows the rise rule must hold in (one window's glitch is not a rise)."""
    ringing_floor: float = field(default=100.0, metadata=rng(0, 1e12))
    """A frame rings when the mean squared first difference of its PAC samples is above this,
    counts^2 (the simulated sensor's noise alone gives about 8, p99 12 in still windows)."""

    def validate(self) -> Problems:
        if self.method == "load_compensated" and self.channel == "pac_energy":
            return "channel", "load_compensated needs a contact level: use pdc or electrodes"
        if 0 < self.drift_rise <= 1:
            return "drift_rise", "must be 0 (off) or above 1 (a rise: a ratio of distances)"
        if self.drift_rise > 0 and self.drift_rise_floor <= 0:
            return "drift_rise_floor", "must be above 0 while drift_rise is on"
        if self.sustain_floor > 0 and self.sustain_fraction <= 0:
            return "sustain_fraction", "must be above 0 while sustain_floor is on"
        return None


@dataclass(frozen=True)
class LiftParams:
    height_m: float = field(default=0.12, metadata=rng(0.0, 1.0))
    speed_mps: float = field(default=0.03, metadata=rng(0.001, 0.5))
    compensation_gain_deg: float = field(default=2.0, metadata=rng(0, 45))
    """Tightening step (deg of J0) per unit of |slope change| / threshold."""
    compensation_max_step_deg: float = field(default=4.0, metadata=rng(0, 45))
    compensation_refractory_s: float = field(default=0.0, metadata=rng(0, 10))
    """After a finger tightens, a slip event on another finger within this long is logged but
    not compensated (event ``compensation_skipped``); 0: every event tightens (the paper). A
    tighten pushes the object against the other fingertips, which slide a little (under 2 mm)
    and report it, and tightening those in turn set off a cascade (docs/slip.md, "Tightening
    cascades")."""
    compensation_spread: float = field(default=0.0, metadata=rng(0, 1))
    """When one of the four fingers tightens, the other watched fingers of the row step their J0
    by this fraction of the tick's largest step (once a tick; the thumb neither gives nor takes a
    share); 0: only the slipping finger tightens (the paper). One finger tightened alone pushes
    the object off its neighbours, whose pressure falls as a slip's does, and tightening them
    in turn repeats it (a cascade, docs/slip.md); shared, the row presses it into the thumb."""
    pause_on_slip_s: float = field(default=0.0, metadata=rng(0, 10))
    height_tolerance_m: float = field(default=0.001, metadata=rng(0, 0.1))
    """The lift is done when the arm is within this of its target height."""
    timeout_s: float = field(default=30.0, metadata=rng(0.1, 600))
    """Fault if the arm has not reached the lift height within this time."""


@dataclass(frozen=True)
class HoldParams:
    duration_s: float = field(default=10.0, metadata=rng(0, 3600))
    min_fingers_in_contact: int = field(default=2, metadata=rng(1, 5))


@dataclass(frozen=True)
class RecoveryParams:
    """Failures recognised from touch alone, and re-grasps (see graspctl.control.grasp)."""

    retries: int = field(default=0, metadata=rng(0, 10))
    """Re-grasps from the pre-grasp pose after a recognised failure; 0 is the paper's behaviour
    (failures are logged as events, never acted on)."""
    curl_fraction: float = field(default=0.6, metadata=rng(0, 1))
    """A fingertip contact is unconfirmed (fingertips on each other or the palm: an empty fist)
    when its contact joint went to its limit without base-pad contact and its J0 had passed
    this fraction of its range when the tip touched."""
    lift_check_m: float = field(default=0.02, metadata=rng(0, 1))
    """Once the arm has risen this far the grasp must still be felt (else "not lifted")."""
    load_kept_fraction: float = field(default=0.5, metadata=rng(0, 1))
    """... as at least min_fingers_in_contact fingers in contact and the summed PDC load at
    least this fraction of its value at the lift start."""
    release_s: float = field(default=1.0, metadata=rng(0, 60))
    """Time in the opened pose (arm back at its start height) before the next attempt."""
    retry_empty: bool = False
    """Re-grasp after an attempt that ended its wrap with no finger in contact at all. Off: such
    an attempt ends the trial (failed to close), since the re-grasp starts from the same pose
    and closes on the same empty space: the object is not where the hand reaches (pushed off in
    the attempt, or placed out of reach). On the simulated rig none of 46 such re-grasps held
    (the paper's ten and the dev set, fifteenth session, docs/method.md)."""


@dataclass(frozen=True)
class SafetyParams:
    force_ceiling_n: float = field(default=15.0, metadata=rng(0.1, 200))
    """Per-finger ceiling on the FSR force; a finger at the ceiling stops tightening."""
    pdc_ceiling_counts: float = field(default=1200.0, metadata=rng(1, 4095))
    """Per-finger ceiling on PDC above its baseline."""
    max_lead_deg: float = field(default=15.0, metadata=rng(0.1, 90))
    """A closing target never leads the measured joint (J3, or J0 of the wrap) by more than this,
    so a blocked finger cannot wind up an unbounded servo force."""


@dataclass(frozen=True)
class ControlParams:
    tick_hz: float = field(default=100.0, metadata=rng(1, 2000))
    pregrasp_thumb_base_deg: float = field(default=70.0, metadata=rng(-90, 90))
    settle_s: float = field(default=0.5, metadata=rng(0, 60))
    tare: TareParams = field(default_factory=TareParams)
    contact: ContactParams = field(default_factory=ContactParams)
    wrap: WrapParams = field(default_factory=WrapParams)
    slip: SlipParams = field(default_factory=SlipParams)
    lift: LiftParams = field(default_factory=LiftParams)
    hold: HoldParams = field(default_factory=HoldParams)
    safety: SafetyParams = field(default_factory=SafetyParams)
    recovery: RecoveryParams = field(default_factory=RecoveryParams)


@dataclass(frozen=True)
class FingerJoints:
    """Which Shadow joints play which role for one finger (fingers: J3 contact, J2/J1 wrap)."""

    contact_joint: str
    wrap_joints: tuple[str, ...]
    """One joint, or two coupled (J2, J1) driven through J0 = J1 + J2 with J1 <= J2."""
    pregrasp_deg: dict[str, float] = field(default_factory=dict, metadata=rng(-180, 180))
    tip_stop: bool = False
    """Contact phase: also stop this digit's contact joint when its fingertip BioTac reads
    contact (S >= ``wrap.tau_termination``) before its FSR pad does (event ``contact_limit``,
    reason ``tip``). For a digit whose contact joint lies distal to its FSR pad (the sim thumb's
    THJ2 moves the middle and distal phalanges, not the proximal one carrying the pad) the pad
    can never report the contact that joint makes: without this the tip pushes the object at
    full lead until the joint's limit (it toppled the wine glass)."""

    def validate(self) -> Problems:
        problems: list[tuple[str, str]] = []
        if not 1 <= len(self.wrap_joints) <= 2:
            problems.append(("wrap_joints", "give one joint, or two coupled (J2, J1)"))
        if len(set(self.wrap_joints)) != len(self.wrap_joints):
            problems.append(("wrap_joints", "the two coupled joints must differ"))
        if self.contact_joint in self.wrap_joints:
            problems.append(("contact_joint", "must not also be a wrap joint"))
        return problems


@dataclass(frozen=True)
class JointLimitDeg:
    lower_deg: float = field(metadata=rng(-180, 180))
    upper_deg: float = field(metadata=rng(-180, 180))

    def validate(self) -> Problems:
        if self.lower_deg >= self.upper_deg:
            return "upper_deg", "must be greater than lower_deg"
        return None


Approach = Literal["side", "top"]
"""How the arm presents the hand (docs/method.md, "Approach"): ``side`` with the palm upright
beside the object (the paper's), ``top`` palm down over the object."""

Grip = Literal["wrap", "tips"]
"""How the hand closes, picked per trial like the approach (docs/method.md, "Grip"): ``wrap``
(the paper's: each finger flexes on to its pad's contact or its limit) or ``tips`` (for an
object too big to wrap, the digits in ``hand.tips_tip_stop`` also stop at their fingertip's
first touch)."""


@dataclass(frozen=True)
class HandParams:
    fingers: dict[str, FingerJoints]
    joint_limits: dict[str, JointLimitDeg]
    top_pregrasp_deg: dict[str, float] = field(default_factory=dict, metadata=rng(-180, 180))
    """The pre-grasp angles that replace the digits' own ``pregrasp_deg`` when the hand comes
    down palm first over the object (approach ``top``); empty: this hand has no top approach.
    A joint given here must belong to a digit in ``fingers``."""

    tips_tip_stop: dict[str, bool] = field(default_factory=dict)
    """The digits' ``tip_stop`` under the ``tips`` grip, in place of their own, by digit name
    (``ff`` .. ``th``); a digit not named keeps its own. Empty: this hand has no ``tips`` grip."""

    def for_grip(self, grip: Grip) -> HandParams:
        """This hand with the grip's tip stops: ``tips`` sets each digit's ``tip_stop`` from
        ``tips_tip_stop`` (ValueError if that is empty, or names a digit not in ``fingers``)."""
        if grip == "wrap":
            return self
        if not self.tips_tip_stop:
            raise ValueError("not set: this rig has no tips grip (use --grip wrap)")
        fingers = dict(self.fingers)
        for f, stop in self.tips_tip_stop.items():
            if f not in fingers:  # validate() reports it when the profile loads
                raise ValueError(f"{f}: no such digit in hand.fingers")
            fingers[f] = dataclasses.replace(fingers[f], tip_stop=stop)
        return dataclasses.replace(self, fingers=fingers)

    def for_approach(self, approach: Approach) -> HandParams:
        """This hand with the approach's pre-grasp pose: ``top`` sets each joint of
        ``top_pregrasp_deg`` in the digit that owns it (ValueError if there is none)."""
        if approach == "side":
            return self
        if not self.top_pregrasp_deg:
            raise ValueError("not set: this rig has no top approach (use --approach side)")
        fingers = dict(self.fingers)
        for j, v in self.top_pregrasp_deg.items():
            f = _digit_of(j)
            if f not in fingers:  # validate() reports it when the profile loads
                raise ValueError(f"{j}: no digit {f!r} in hand.fingers")
            fingers[f] = dataclasses.replace(
                fingers[f], pregrasp_deg={**fingers[f].pregrasp_deg, j: v}
            )
        return dataclasses.replace(self, fingers=fingers)

    def validate(self) -> Problems:
        problems: list[tuple[str, str]] = []
        for j, v in self.top_pregrasp_deg.items() if self.fingers else ():
            lim = self.joint_limits.get(j)
            if _digit_of(j) not in self.fingers:
                problems.append((f"top_pregrasp_deg.{j}", "not a joint of a digit in hand.fingers"))
            elif lim is None:
                problems.append((f"top_pregrasp_deg.{j}", "joint has no entry in joint_limits"))
            elif not lim.lower_deg <= v <= lim.upper_deg:
                problems.append(
                    (
                        f"top_pregrasp_deg.{j}",
                        f"{v:g} lies outside the joint's limits "
                        f"[{lim.lower_deg:g}, {lim.upper_deg:g}]",
                    )
                )
        for f in self.tips_tip_stop if self.fingers else ():  # no fingers: said once below
            if f not in self.fingers:
                problems.append(
                    (
                        f"tips_tip_stop.{f}",
                        f"no such digit in hand.fingers; use: {', '.join(self.fingers)}",
                    )
                )
        if not self.fingers:
            problems.append(("fingers", f"give at least one finger of: {', '.join(FINGERS)}"))
        for name in self.joint_limits:
            if name not in SHADOW_JOINTS:
                problems.append(
                    (f"joint_limits.{name}", "not a Shadow hand joint (rh_FFJ1..rh_THJ5)")
                )
        missing = [j for j in SHADOW_JOINTS if j not in self.joint_limits]
        if missing:
            problems.append(
                (
                    "joint_limits",
                    f"missing {', '.join(missing)}: every joint of the hand needs its limits "
                    "(the controller clamps every target to them)",
                )
            )
        for f, fj in self.fingers.items():
            if f not in FINGERS:
                problems.append((f"fingers.{f}", f"unknown finger; use: {', '.join(FINGERS)}"))
            for role, joints in (
                ("contact_joint", (fj.contact_joint,)),
                ("wrap_joints", fj.wrap_joints),
                ("pregrasp_deg", tuple(fj.pregrasp_deg)),
            ):
                for j in joints:
                    if j not in self.joint_limits:
                        problems.append(
                            (f"fingers.{f}.{role}", f"joint {j} has no entry in joint_limits")
                        )
            for j, v in fj.pregrasp_deg.items():
                lim = self.joint_limits.get(j)
                if lim is not None and not lim.lower_deg <= v <= lim.upper_deg:
                    problems.append(
                        (
                            f"fingers.{f}.pregrasp_deg.{j}",
                            f"{v:g} lies outside the joint's limits "
                            f"[{lim.lower_deg:g}, {lim.upper_deg:g}]",
                        )
                    )
        return problems


def _digit_of(joint: str) -> str:
    """``rh_THJ5`` -> ``th``: the digit a Shadow joint name belongs to."""
    return joint.removeprefix("rh_")[:2].lower()


__all__ = [
    "Approach",
    "Grip",
    "SHADOW_JOINTS",
    "ContactParams",
    "ControlParams",
    "FingerJoints",
    "HandParams",
    "HoldParams",
    "RecoveryParams",
    "JointLimitDeg",
    "LiftParams",
    "Normalisation",
    "SafetyParams",
    "SlipChannel",
    "SlipMethod",
    "SlipParams",
    "TareParams",
    "WrapParams",
    "digit_joints",
]
