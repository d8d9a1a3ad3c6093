"""Failures recognised from touch alone, and re-grasps (``control.recovery``), for
:class:`~graspctl.control.grasp.GraspController`.

Each failure is logged as a ``grasp_failure`` event with its own ``check``:

- ``limit_without_pad`` (an event per finger): a contact joint reached its limit (or timed out)
  without its base pad reading contact; that finger's later fingertip contact then needs backing;
- ``empty_fist``: after the wrap enough fingertips read contact, but fewer than
  ``hold.min_fingers_in_contact`` are confirmed by a base pad, a blocked contact joint, or a tip
  that touched before the finger had curled ``curl_fraction`` of its J0 range (the rest are tips
  on the palm or on each other);
- ``no_contact``: too few fingers in contact after the wrap (with none at all, no re-grasp
  unless ``retry_empty``: it would close on the same empty space);
- ``not_lifted``: once the arm has risen ``lift_check_m``, fewer fingers are in contact or the
  summed PDC load has fallen below ``load_kept_fraction`` of its lift-start value (the object
  stayed on the table); from there to the end of the lift, fewer fingers in contact (it was
  lost on the way up).

With attempts left (``retries``) the controller goes to RELEASE (hand opened to the pre-grasp
pose, arm back down to its start height, ``release_s``) and starts again at CONTACT, keeping the
tare baseline; ``ControllerState.attempt`` counts the attempts. With none left it carries on as
the paper does (``retries: 0`` never acts on a failure, it only logs it)::

    CONTACT -> WRAP -(empty fist / no contact)-> RELEASE -> CONTACT ...
                      LIFT -(not lifted)-------> RELEASE -> CONTACT ...

A mixin, as :mod:`graspctl.control.compensation` is: the controller's state it works on is
declared below, and the controller owns it (created in ``GraspController.__init__``). Pure like
the rest of the core: no I/O, no clock.
"""

from __future__ import annotations

from typing import Any

from graspctl.control.finger import Finger as _Finger
from graspctl.control.params import ControlParams
from graspctl.control.state import ControlEvent, Observation, Outcome, Phase

_RELEASE_PROGRESS_M = 0.0002
"""The arm's descent in RELEASE counts as progress in steps of this (0.2 mm; it moves ~30 mm/s)."""


class TouchRecovery:
    """The failure checks and re-grasps of the grasp controller (module docstring)."""

    control: ControlParams
    _fingers: dict[str, _Finger]
    _attempt: int
    _arm_target: float
    _lift_start_ns: int | None
    _last_tighten: tuple[int, str] | None
    _pause_until: int | None
    # (arm height, PDC load) at the lift start; the load is None once checked at lift_check_m
    _lift_check: tuple[float, float | None] | None
    _stamp: int
    # RELEASE: the lowest arm height so far and when it was reached (the arm blocked, below)
    _release_low: tuple[float, int] | None
    # The last failure logged with no re-grasp left (its reason): the hold's verdict names
    # it, so a trial that lifted an empty hand to the end does not read as a plain drop.
    _unrecovered: str | None

    # --- the controller's ---

    def _ev(self, events: list[ControlEvent], kind: str, finger: str | None, **d: Any) -> None:
        raise NotImplementedError

    def _enter(self, phase: Phase, events: list[ControlEvent], announce: bool = True) -> None:
        raise NotImplementedError

    def _finish(self, outcome: Outcome, reason: str, events: list[ControlEvent]) -> None:
        raise NotImplementedError

    def _elapsed_s(self) -> float:
        raise NotImplementedError

    # --- what the hand feels ---

    def _in_contact(self, fi: _Finger) -> bool:
        return (
            fi.s >= self.control.wrap.tau_termination
            or fi.fsr_force_n >= self.control.contact.fsr_contact_force_n
        )

    def _n_in_contact(self) -> int:
        return sum(1 for fi in self._fingers.values() if self._in_contact(fi))

    def _pdc_load(self) -> float:
        """Summed PDC above baseline of the fingers in contact: the grip the hand feels."""
        return sum(
            max(0.0, fi.pdc_above or 0.0) for fi in self._fingers.values() if self._in_contact(fi)
        )

    # --- the checks ---

    def _limit_without_pad(self, fi: _Finger, events: list[ControlEvent]) -> None:
        """A contact joint at its limit (or timed out) with no base-pad contact: logged; it
        leaves any later fingertip contact of that finger to be confirmed (:meth:`_confirmed`)."""
        if fi.pad_seen:
            return
        fi.limit_no_pad = True
        self._ev(events, "limit_without_pad", fi.name, attempt=self._attempt)

    def _confirmed(self, fi: _Finger) -> bool:
        """A contact the finger's other senses back: its base pad read contact, or its contact
        joint stopped short of its limit (blocked: joint effort at the full lead, or its tip met
        something first), or its tip touched before J0 had curled ``curl_fraction`` of its
        range. What is left is a fingertip touching the palm or another finger."""
        if not self._in_contact(fi):
            return False
        if fi.pad_seen or not fi.limit_no_pad:
            return True
        frac = fi.tip_j0_fraction
        return frac is not None and frac < self.control.recovery.curl_fraction

    def _wrap_closed(self, events: list[ControlEvent]) -> bool:
        """At the end of the wrap: True to lift; False when the trial re-grasps or ends
        (``empty_fist``, ``no_contact``)."""
        n = self._n_in_contact()
        need = self.control.hold.min_fingers_in_contact
        confirmed = [fi.name for fi in self._fingers.values() if self._confirmed(fi)]
        if n >= need and len(confirmed) < need:
            # Enough tips read contact, but the pads and the joints do not back them: the
            # fingers curled onto the palm or each other (an empty fist).
            unconfirmed = [
                fi.name
                for fi in self._fingers.values()
                if self._in_contact(fi) and fi.name not in confirmed
            ]
            why = (
                f"empty fist: {len(confirmed)} confirmed contact(s), {need} needed "
                f"(unconfirmed tips: {', '.join(unconfirmed)})"
            )
            return not self._failure("empty_fist", why, events)
        if n < need:
            # an empty hand would re-grasp from the same pose onto the same empty space
            empty = n == 0 and not self.control.recovery.retry_empty
            short = f"{n} finger(s) in contact after the wrap, {need} needed"
            if self._failure("no_contact", short, events, retry_allowed=not empty):
                return False
            if empty and self._attempt <= self.control.recovery.retries:
                short += "; no re-grasp: nothing within the hand's reach"
            self._finish(Outcome.FAILED_TO_CLOSE, short, events)
            return False
        return True

    def _lift_kept(self, obs: Observation, events: list[ControlEvent]) -> bool:
        """The lift's ``not_lifted`` check, each tick of the lift: False when it started a
        re-grasp."""
        if self._lift_check is None:
            return True
        h0, load0 = self._lift_check
        if obs.arm.height_m - h0 < self.control.recovery.lift_check_m:
            return True
        n = self._n_in_contact()
        need = self.control.hold.min_fingers_in_contact
        load = self._pdc_load()
        kept = self.control.recovery.load_kept_fraction
        # At lift_check_m the contacts and the load; from there to the end of the lift, every
        # tick, the contacts only: a tall object left on the table keeps the fingers on it
        # (sliding up its side) for centimetres and is lost higher up, while a held object's
        # load dips for a moment as the grip settles (a tomato held to the end read under half
        # its lift-start load at 2.5 cm).
        lost = n < need or (load0 is not None and load < kept * load0)
        self._lift_check = (h0, None)
        if not lost:
            return True
        self._lift_check = None  # one failure per lift
        up = f"after {100 * (obs.arm.height_m - h0):.1f} cm"
        if load0 is None:
            why = f"not lifted: lost on the way up, {n} finger(s) in contact {up}"
        else:
            why = (
                f"not lifted: {n} finger(s) in contact, PDC load {load:.0f} of "
                f"{load0:.0f} counts at the lift start {up}"
            )
        return not self._failure("not_lifted", why, events)

    # --- re-grasps ---

    def _failure(
        self, check: str, why: str, events: list[ControlEvent], retry_allowed: bool = True
    ) -> bool:
        """Log a recognised failure; start a re-grasp if one is left and ``retry_allowed``
        (True), else carry on as the paper does (False)."""
        retries = self.control.recovery.retries
        retry = retry_allowed and self._attempt <= retries
        self._ev(
            events,
            "grasp_failure",
            None,
            check=check,
            reason=why,
            attempt=self._attempt,
            action="retry" if retry else "none",
        )
        if retry:
            self._enter(Phase.RELEASE, events)
        else:
            self._unrecovered = why
        return retry

    def _release(self, obs: Observation, events: list[ControlEvent]) -> None:
        """Hand open in the pre-grasp pose, arm back at its start height; then the next attempt
        (the tare baseline is kept: the hand has been in contact since it was taken)."""
        rp = self.control.recovery
        h = obs.arm.height_m
        back = abs(h - self._arm_target) <= self.control.lift.height_tolerance_m
        low = self._release_low
        if low is None or h < low[0] - _RELEASE_PROGRESS_M:
            self._release_low = low = (h, self._stamp)
        # An arm that has come no lower for release_s is blocked: the object that fell from
        # the hand lies under it (a sim trial waited 40 s there for its timeout). The next
        # attempt starts where the arm stopped, as a real arm that must not press on.
        blocked = not back and (self._stamp - low[1]) * 1e-9 >= rp.release_s
        if (back or blocked) and self._elapsed_s() >= rp.release_s:
            if blocked:
                self._ev(
                    events,
                    "release_blocked",
                    None,
                    arm_height_m=h,
                    arm_target_m=self._arm_target,
                    attempt=self._attempt,
                )
            self._attempt += 1
            for fi in self._fingers.values():
                fi.reset_attempt()
            self._lift_start_ns = None
            self._last_tighten = None
            self._lift_check = None
            self._pause_until = None
            self._ev(events, "retry", None, attempt=self._attempt)
            self._enter(Phase.CONTACT, events)
