"""The live trial dashboard: slip indicator held lit, event detail, hold countdown, PDC above
the tare, units, and a layout that stays whole at 80 columns."""

from __future__ import annotations

import io
from collections.abc import Mapping
from typing import Any

import pytest
from rich.console import Console

from graspctl.cli.dashboard import TrialDashboard
from graspctl.control.grasp import (
    ControlEvent,
    ControllerState,
    ControlOutput,
    FingerState,
    FingerStatus,
    Phase,
)
from graspctl.control.params import ControlParams, HoldParams
from graspctl.frames import FINGERS
from graspctl.profiles import load_rig

NS = 1_000_000_000
# The longest statuses a finger can show, all at once
STATUSES = (
    FingerStatus.CONTACT_LIMIT,
    FingerStatus.FSR_CONTACT,
    FingerStatus.TIP_CONTACT,
    FingerStatus.WRAP_LIMIT,
    FingerStatus.WRAPPING,
)


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _finger(status: FingerStatus, **kw: Any) -> FingerState:
    base: dict[str, Any] = dict(
        status=status, s=0.87, fsr_force_n=12.34, slope=-12.34, slip=False, contact_time_ns=None,
        tip_contact_time_ns=None, contact_target_rad=1.0, j0_target_rad=2.0, j0_measured_rad=2.0,
        pdc_above_baseline=1234.4, at_force_ceiling=False, n_slips=0, n_tightens=0,
    )  # fmt: skip
    base.update(kw)
    return FingerState(**base)


def _out(
    t_s: float,
    phase: Phase = Phase.HOLD,
    phase_started_s: float = 0.0,
    events: tuple[ControlEvent, ...] = (),
    fingers: Mapping[str, FingerState] | None = None,
) -> tuple[ControlOutput, dict[str, Any]]:
    stamp = int(t_s * NS)
    fs = fingers or {f: _finger(s) for f, s in zip(FINGERS, STATUSES, strict=True)}
    st = ControllerState(
        stamp_ns=stamp, phase=phase, outcome=None, fingers=fs, arm_target_m=0.12,
        phase_started_ns=int(phase_started_s * NS), baseline=None, targets_rad={},
    )  # fmt: skip
    return ControlOutput(None, None, st, events), {"t_s": t_s, "pdc": {f: 3774 for f in FINGERS}}


def _dash(clock: Clock | None = None, **kw: Any) -> TrialDashboard:
    rig = load_rig("sim")
    control = kw.pop("control", rig.control)
    return TrialDashboard(
        rig.hand, "sim | wine_glass | seed 12345", console=Console(width=80), control=control,
        wall_clock=clock or Clock(), **kw,
    )  # fmt: skip


def _text(d: TrialDashboard, width: int = 80) -> str:
    c = Console(file=io.StringIO(), width=width, record=True, force_terminal=False)
    c.print(d)
    return c.export_text()


def _slip(t_s: float, f: str) -> ControlEvent:
    detail = {"channel": "pdc", "window_start_ns": int((t_s - 0.1) * NS),
              "window_end_ns": int(t_s * NS), "slope_prev": 0.2, "slope": -1.4, "delta": -1.6}  # fmt: skip
    return ControlEvent(int(t_s * NS), "slip", f, detail)


def test_whole_at_80_columns_every_status_and_unit_readable() -> None:
    d = _dash()
    events = (
        ControlEvent(int(4 * NS), "phase", None, {"previous": "lift", "phase": "hold"}),
        _slip(4.0, "ff"),
        ControlEvent(
            int(4 * NS),
            "outcome",
            None,
            {"outcome": "dropped", "reason": "object no longer held by the hand"},
        ),  # fmt: skip
    )
    d.update(*_out(4.0, events=events, phase_started_s=4.0))
    d.verdict = "verdict: DROPPED  (object no longer held by the hand)"
    text = _text(d)
    lines = text.splitlines()
    assert max(len(x) for x in lines) <= 80
    assert "…" not in text and "..." not in text
    for s in STATUSES:  # every status whole, never 'tip_conta…'
        assert s.value in text, s.value
    for unit in ("S/s", "deg", "+tare", "0-1", "N"):
        assert unit in text
    assert "object no longer held by the hand" in text.replace("\n", " ")


def test_pdc_is_shown_above_the_tare_not_in_raw_counts() -> None:
    d = _dash()
    d.update(*_out(1.0))
    text = _text(d)
    assert "+1234" in text and "3774" not in text


def test_slip_indicator_stays_lit_for_a_second_of_trial_and_wall_time() -> None:
    clock = Clock()
    d = _dash(clock)
    d.update(*_out(5.0, events=(_slip(5.0, "ff"),)))
    assert d.slip_lit("ff") and not d.slip_lit("mf")
    clock.t += 0.5
    d.update(*_out(5.5))  # no event on this tick: still lit
    assert d.slip_lit("ff") and "SLIP" in _text(d)
    # a simulator faster than real time: 2 s of trial in 0.3 s of wall: still lit (wall)
    clock.t += 0.3
    d.update(*_out(7.5))
    assert d.slip_lit("ff")
    clock.t += 0.3
    d.update(*_out(7.6))
    assert not d.slip_lit("ff") and "SLIP" not in _text(d)
    # real time: 1.1 s later in both clocks, out
    d.update(*_out(8.0, events=(_slip(8.0, "mf"),)))
    clock.t += 1.1
    d.update(*_out(9.1))
    assert not d.slip_lit("mf")


def test_events_say_which_phase_finger_and_outcome() -> None:
    d = _dash()
    d.update(*_out(2.5, Phase.LIFT, events=(
        ControlEvent(int(2.5 * NS), "phase", None, {"previous": "wrap", "phase": "lift"}),)))  # fmt: skip
    d.update(*_out(3.1, Phase.LIFT, events=(_slip(3.1, "rf"),)))
    d.update(*_out(3.1, Phase.LIFT, events=(ControlEvent(int(3.1 * NS), "tighten", "rf",
              {"requested_deg": 2.0, "applied_deg": 2.0, "j0_target_deg": 61.5}),)))  # fmt: skip
    d.update(*_out(3.2, Phase.LIFT, events=(ControlEvent(int(3.2 * NS), "compensation_skipped",
              "mf", {"reason": "refractory", "after": "rf"}),)))  # fmt: skip
    d.update(*_out(9.0, Phase.DONE, events=(ControlEvent(int(9 * NS), "outcome", None,
              {"outcome": "success", "reason": "contact kept on 4 fingers"}),)))  # fmt: skip
    text = _text(d)
    assert "phase wrap -> lift" in text
    slip_line = next(x for x in text.splitlines() if "slip rf" in x)
    assert "lift" in slip_line and "-1.60" in slip_line and "S/s" in slip_line
    assert "tighten rf: J0 +2.0 deg (to 61.5)" in text
    assert "compensation_skipped mf: just after rf's tighten" in text
    assert "outcome SUCCESS: contact kept on 4 fingers" in text


def test_the_load_cue_and_ringing_events_read_as_what_they_are() -> None:
    from graspctl.cli.dashboard import describe

    drift = ControlEvent(int(12 * NS), "slip", "th", {"channel": "drift", "slope_prev": 0.0,
                         "slope": 0.91, "delta": 0.91})  # fmt: skip
    assert describe(drift) == (
        "load th: electrode pattern moved 0.91 on a still grip (tightening before a slide)"
    )
    rise = ControlEvent(int(12 * NS), "slip", "ff", {"channel": "drift", "slope_prev": 0.09,
                        "slope": 0.26, "delta": 0.17})  # fmt: skip
    assert describe(rise) == (
        "load ff: electrode pattern's move rose 0.09 -> 0.26 on a still grip (tightening "
        "before a slide)"
    )
    rung = ControlEvent(int(3 * NS), "slip", "lf", {"channel": "pac_ringing", "delta": 20097.5})
    assert describe(rung) == "slip lf: PAC ringing, dose 2.01e+04 counts^2 s"
    long = ControlEvent(int(3 * NS), "slip", "rf", {"channel": "pac_sustain", "delta": 0.933})
    assert describe(long) == "slip rf: PAC rang loud in 93 % of the last frames (a slide going on)"
    share = ControlEvent(int(3 * NS), "tighten", "mf", {"requested_deg": 1.0, "applied_deg": 1.0,
                         "j0_target_deg": 40.0, "spread_from": "ff,rf"})  # fmt: skip
    assert describe(share) == "tighten mf: J0 +1.0 deg (to 40.0), shared from ff,rf"


@pytest.mark.parametrize(("in_hold", "left"), [(0.0, "10.0 s left"), (6.3, " 3.7 s left")])
def test_hold_countdown(in_hold: float, left: str) -> None:
    control = ControlParams(hold=HoldParams(duration_s=10.0))
    d = _dash(control=control)
    d.update(*_out(20.0 + in_hold, Phase.HOLD, phase_started_s=20.0))
    assert left in _text(d)
    d.update(*_out(20.0, Phase.LIFT, phase_started_s=15.0))
    assert "left" not in _text(d).split("\n")[1]


def test_live_context_off_a_terminal_prints_the_last_frame() -> None:
    c = Console(file=io.StringIO(), width=80, record=True, force_terminal=False)
    rig = load_rig("sim")
    with TrialDashboard(rig.hand, "t", console=c) as d:  # the lead's call, unchanged
        d.update(*_out(1.0))
        d.verdict = "verdict: SUCCESS"
    out = c.export_text()
    assert "verdict: SUCCESS" in out and "contact_limit" in out
