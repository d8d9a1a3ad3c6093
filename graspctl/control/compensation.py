"""Slip watching and compensation (paper Algorithm 2) for :class:`~graspctl.control.grasp.
GraspController`: its slip detectors fed each tick in LIFT and HOLD, the hold's load cue, and
the tightens (each the slipping finger's step, and the row's share of it).

A mixin: the controller's state it works on is declared below, and the controller owns it
(created in ``GraspController.__init__``). Pure like the rest of the core: no I/O, no clock.
"""

from __future__ import annotations

import math
from typing import Any

from graspctl.control.finger import Finger as _Finger
from graspctl.control.params import ControlParams
from graspctl.control.slip import SlipEvent
from graspctl.control.slip_drift import HandDrift, profile_hand_drift
from graspctl.control.state import ControlEvent, Observation, Phase
from graspctl.control.tare import HandBaseline
from graspctl.frames import THUMB, BioTacFrame


class SlipCompensation:
    """The slip half of the grasp controller (module docstring)."""

    control: ControlParams
    _fingers: dict[str, _Finger]
    _lead: float
    _phase: Phase
    _stamp: int
    _baseline: HandBaseline | None
    _lift_start_ns: int | None
    _last_tighten: tuple[int, str] | None
    _hand_drift: HandDrift | None
    _slip_windows: dict[str, set[int]]
    _pause_until: int | None

    def _ev(self, events: list[ControlEvent], kind: str, finger: str | None, **d: Any) -> None:
        raise NotImplementedError  # the controller's

    def _slip(self, obs: Observation, events: list[ControlEvent]) -> None:
        """Algorithm 2: feed each contacting finger's detector; tighten on slip."""
        assert self._baseline is not None and self._lift_start_ns is not None
        lift0 = self._lift_start_ns
        fingers = self._fingers
        steps: dict[str, float] = {}  # the tick's tightens: finger -> step (rad)
        # Each watched finger's frames of the tick, fingers in the order of their first frame:
        # its one frame (nearly every tick) on its own, which the detector takes without
        # lists, or a list of them.
        by_finger: dict[str, BioTacFrame | list[BioTacFrame]] = {}
        for fr in obs.biotac:
            f = fr.finger
            fi = fingers.get(f)
            if fi is None or fi.detector is None or fr.stamp_ns < lift0:
                continue
            got = by_finger.get(f)
            if got is None:
                by_finger[f] = fr
            elif isinstance(got, list):
                got.append(fr)
            else:
                by_finger[f] = [got, fr]
        for f, frames in by_finger.items():
            fi = fingers[f]
            assert fi.detector is not None
            for ev in fi.detector.push_frames(frames):
                self._slip_windows.setdefault(f, set()).add(ev.window_start_ns)
                self._on_slip(fi, ev, events, steps)
        hd = self._hand_drift
        if hd is not None:
            for f, frames in by_finger.items():
                for fr in (frames,) if isinstance(frames, BioTacFrame) else frames:
                    hd.push(f, int(fr.stamp_ns), fr.electrodes)
            for ev in hd.judge():
                # one alarm a finger a window: a window its own detector alarmed keeps that one
                if ev.window_start_ns not in self._slip_windows.get(ev.finger, ()):
                    self._on_slip(fingers[ev.finger], ev, events, steps)
        if steps and self.control.lift.compensation_spread > 0:
            self._spread_tighten(steps, events)

    def _start_hand_drift(self) -> None:
        """The hold's load cue over the watched fingers (graspctl.control.slip_drift), from
        this tick; none with ``slip.drift_threshold`` 0."""
        sp = self.control.slip
        if sp.drift_threshold <= 0 or self._baseline is None or self._lift_start_ns is None:
            return
        watched = {
            f: self._baseline[f].electrodes_mean
            for f, fi in self._fingers.items()
            if fi.detector is not None
        }
        if not watched:
            return
        self._hand_drift = profile_hand_drift(
            watched, sp, self._lift_start_ns, self.control.tare.window_counts
        )
        self._hand_drift.start(self._stamp)

    def _at_ceiling(self, fi: _Finger) -> bool:
        sp = self.control.safety
        pdc_high = fi.pdc_above is not None and fi.pdc_above >= sp.pdc_ceiling_counts
        return fi.fsr_force_n >= sp.force_ceiling_n or pdc_high

    def _on_slip(
        self,
        fi: _Finger,
        ev: SlipEvent,
        events: list[ControlEvent],
        steps: dict[str, float],
    ) -> None:
        """Log the slip and tighten the finger (Algorithm 2), its step added to ``steps`` (the
        largest, if it tightened twice in the tick)."""
        fi.slip_now = True
        fi.n_slips += 1
        self._ev(
            events,
            "slip",
            fi.name,
            channel=ev.channel,
            window_start_ns=ev.window_start_ns,
            window_end_ns=ev.stamp_ns,
            slope_prev=ev.slope_prev,
            slope=ev.slope,
            delta=ev.delta,
        )
        lp = self.control.lift
        if lp.pause_on_slip_s > 0 and self._phase is Phase.LIFT:
            self._pause_until = self._stamp + int(round(lp.pause_on_slip_s * 1e9))
        last = self._last_tighten
        refractory = lp.compensation_refractory_s
        if (
            refractory > 0
            and last is not None
            and last[1] != fi.name
            and self._stamp - last[0] < refractory * 1e9
        ):
            self._ev(events, "compensation_skipped", fi.name, reason="refractory", after=last[1])
            return
        if self._at_ceiling(fi):
            self._ev(
                events,
                "force_ceiling",
                fi.name,
                fsr_force_n=fi.fsr_force_n,
                pdc_above_baseline=fi.pdc_above if fi.pdc_above is not None else 0.0,
            )
            return
        thr = self.control.slip.threshold
        # strength: the deciding cue over its threshold (|delta| / threshold for the slope rule)
        ratio = ev.strength if thr > 0 else math.inf
        step = math.radians(min(lp.compensation_gain_deg * ratio, lp.compensation_max_step_deg))
        self._tighten(fi, step, events)
        fi.n_tightens += 1
        self._last_tighten = (self._stamp, fi.name)
        if self._hand_drift is not None:  # the squeeze moves every finger's pattern
            self._hand_drift.regrip(self._stamp)
        steps[fi.name] = max(step, steps.get(fi.name, 0.0))

    def _tighten(self, fi: _Finger, step: float, events: list[ControlEvent], **detail: str) -> None:
        """Step the finger's J0 target by ``step`` (rad), within its lead and its range, and
        record the ``tighten`` event (requested and applied step)."""
        before = fi.j0_target
        fi.j0_target = fi.wrap.clamp(min(fi.j0_target + step, fi.j0_measured + self._lead))
        self._ev(
            events,
            "tighten",
            fi.name,
            requested_deg=math.degrees(step),
            applied_deg=math.degrees(fi.j0_target - before),
            j0_target_deg=math.degrees(fi.j0_target),
            **detail,
        )

    def _spread_tighten(self, steps: dict[str, float], events: list[ControlEvent]) -> None:
        """The share of the tick's tightens (``steps``) for the other watched fingers:
        ``compensation_spread`` of the largest step, once a tick however many fingers
        tightened (shares never stack), each within its lead and short of its ceiling. Only
        among the four fingers, which press the object from one side against the thumb: one
        of them tightened alone pushes it off its neighbours. The thumb opposes them all, so
        its tighten is its own and it takes no share."""
        row = {f: st for f, st in steps.items() if f != THUMB}
        if not row:
            return
        step = self.control.lift.compensation_spread * max(row.values())
        sources = ",".join(sorted(row))
        for g in self._fingers.values():
            if g.name in row or g.name == THUMB or g.detector is None or self._at_ceiling(g):
                continue
            self._tighten(g, step, events, spread_from=sources)
