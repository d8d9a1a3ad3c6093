"""Live trial dashboard (rich), fed by the trial loop's Display protocol (graspctl.trial).

The control loop only swaps in the latest controller output (a reference assignment) and notes
its events; rich's own refresh thread builds and draws the view at <= 10 Hz. So a frame (about
8 ms to build, docs/architecture.md) never sits on the control tick.

What a researcher reads at a glance:

- the phase, trial time, arm height, attempt, and in the hold a countdown to its end;
- per finger: status, contact signal S (0-1), PDC in counts above its tare, FSR force (N), base
  and J0 angles (deg), the slope of the last slip window in the slip channel's unit, and a slip
  indicator that stays lit for ``slip_hold_s`` (1 s) after each slip event, in trial time *and*
  wall time (a simulator running faster than real time would otherwise flash it too briefly to
  see), with the finger's slip count;
- the last events with their detail: which phase, which finger, which outcome and why.

The layout fits 80 columns without cutting a word: two-line headers carry the units, columns
never shrink below their longest value, and long event lines wrap.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from rich import box
from rich.console import Console, Group
from rich.live import Live
from rich.table import Table
from rich.text import Text

from graspctl.control.grasp import ControlEvent, ControlOutput, FingerState
from graspctl.frames import FINGERS, JointState

if TYPE_CHECKING:
    from graspctl.control.params import ControlParams, HandParams

_STATUS_STYLE = {
    "fsr_contact": "green",
    "tip_contact": "bold green",
    "contact_limit": "yellow",
    "wrap_limit": "yellow",
    "absent": "bold red",
}
SLIP_HOLD_S = 1.0
"""How long a finger's slip indicator stays lit after its last slip event."""


def _f(v: Any, fmt: str) -> str:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return str(v)
    return format(x, fmt) if math.isfinite(x) else "-"


def describe(ev: ControlEvent, slope_unit: str = "S/s") -> str:
    """One event in words, with the detail that says which finger, what and why."""
    d = ev.detail
    f = ev.finger or ""
    k = ev.kind
    if k == "phase":
        return f"phase {d.get('previous', '?')} -> {d.get('phase', '?')}"
    if k == "outcome":
        return f"outcome {str(d.get('outcome', '?')).upper()}: {d.get('reason', '')}".rstrip(": ")
    if k == "slip" and d.get("channel") == "drift":
        before = d.get("slope_prev")
        if isinstance(before, (int, float)) and before > 0:  # the rise rule (slip.drift_rise)
            return (
                f"load {f}: electrode pattern's move rose {_f(before, '.2f')} -> "
                f"{_f(d.get('slope'), '.2f')} on a still grip (tightening before a slide)"
            )
        return (
            f"load {f}: electrode pattern moved {_f(d.get('slope', d.get('delta')), '.2f')} on "
            "a still grip (tightening before a slide)"
        )
    if k == "slip" and d.get("channel") == "pac_ringing":
        return f"slip {f}: PAC ringing, dose {_f(d.get('delta'), '.3g')} counts^2 s"
    if k == "slip" and d.get("channel") == "pac_sustain":
        share = d.get("delta")
        pct = f"{100 * share:.0f} %" if isinstance(share, (int, float)) else "?"
        return f"slip {f}: PAC rang loud in {pct} of the last frames (a slide going on)"
    if k == "slip":
        return (
            f"slip {f}: slope {_f(d.get('slope_prev'), '+.2f')} -> {_f(d.get('slope'), '+.2f')} "
            f"{slope_unit} (change {_f(d.get('delta'), '+.2f')})"
        )
    if k == "tighten":
        shared = f", shared from {d['spread_from']}" if d.get("spread_from") else ""
        return (
            f"tighten {f}: J0 +{_f(d.get('applied_deg'), '.1f')} deg "
            f"(to {_f(d.get('j0_target_deg'), '.1f')}){shared}"
        )
    if k == "fsr_contact":
        return (
            f"fsr_contact {f}: {_f(d.get('force_n'), '.2f')} N at "
            f"{_f(d.get('joint_deg'), '.1f')} deg"
        )
    if k == "tip_contact":
        return f"tip_contact {f}: S {_f(d.get('s'), '.2f')}, J0 {_f(d.get('j0_deg'), '.1f')} deg"
    if k in ("contact_limit", "wrap_limit"):
        at = d.get("joint_deg", d.get("j0_deg"))
        return f"{k} {f} ({d.get('reason', '?')}) at {_f(at, '.1f')} deg"
    if k == "compensation_skipped":
        return f"compensation_skipped {f}: just after {d.get('after', '?')}'s tighten"
    if k == "force_ceiling":
        return (
            f"force_ceiling {f}: {_f(d.get('fsr_force_n'), '.1f')} N, "
            f"PDC +{_f(d.get('pdc_above_baseline'), '.0f')} counts"
        )
    if k == "fault":
        return f"fault{' ' + f if f else ''}: {d.get('reason', '')}"
    if k == "grasp_failure":
        return (
            f"grasp_failure ({d.get('check', '?')}): {d.get('reason', '')}; attempt "
            f"{d.get('attempt', '?')}, {d.get('action', '?')}"
        )
    if k == "slip_watch":
        return f"slip watch on {d.get('fingers', '') or 'no finger'} ({d.get('channel', '?')})"
    rest = " ".join(f"{key}={val}" for key, val in d.items())
    return f"{k}{' ' + f if f else ''} {rest}".rstrip()


class TrialDashboard:
    """A rich renderable over the latest controller output; use as a context manager.

    ``control`` (the rig profile's control parameters) adds the hold countdown, the slip
    channel's unit and its threshold; without it the hold shows its elapsed time and slopes
    are labelled S/s.
    """

    def __init__(
        self,
        hand: HandParams,
        title: str,
        console: Console | None = None,
        refresh_hz: float = 8.0,
        *,
        control: ControlParams | None = None,
        slip_hold_s: float = SLIP_HOLD_S,
        max_events: int = 6,
        wall_clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._hand = hand
        self._title = title
        self._console = console or Console(stderr=True)
        self._refresh_hz = min(refresh_hz, 10.0)
        self._control = control
        self._slip_hold_s = slip_hold_s
        self._wall = wall_clock
        self._out: ControlOutput | None = None
        self._extra: Mapping[str, Any] = {}
        self._events: deque[str] = deque(maxlen=max_events)
        self._last_slip: dict[str, tuple[float, float]] = {}  # finger -> (trial s, wall s)
        self._live: Live | None = None
        self.verdict: str | None = None
        ch = control.slip.channel if control is not None else "pdc"
        self._slope_unit = "cnt^2/s" if ch == "pac_energy" else "S/s"

    def __enter__(self) -> TrialDashboard:
        self._live = Live(
            self,
            console=self._console,
            refresh_per_second=self._refresh_hz,
            transient=False,
        )
        self._live.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._live is not None:
            self._live.refresh()
            self._live.__exit__(None, None, None)
            if not self._console.is_terminal:
                # Off a terminal rich prints only the last frame, without a final newline.
                self._console.print()

    def update(self, output: ControlOutput, extra: Mapping[str, Any]) -> None:
        # Cheap on purpose: called every control tick (formatting only for the rare events).
        self._out = output
        self._extra = extra
        if not output.events:
            return
        t_s = float(extra.get("t_s", 0.0))
        st = output.state
        phase = st.phase.value
        for ev in output.events:
            t_ev = t_s - (st.stamp_ns - ev.stamp_ns) / 1e9
            if ev.kind == "slip" and ev.finger:
                self._last_slip[ev.finger] = (t_ev, self._wall())
            self._events.append(f"{t_ev:6.2f} s  {phase:<8} {describe(ev, self._slope_unit)}")

    def slip_lit(self, finger: str) -> bool:
        """The finger had a slip event within the last ``slip_hold_s`` (trial or wall time)."""
        last = self._last_slip.get(finger)
        if last is None:
            return False
        t_s = float(self._extra.get("t_s", 0.0))
        return t_s - last[0] < self._slip_hold_s or self._wall() - last[1] < self._slip_hold_s

    def _head(self, t_s: float) -> Text:
        assert self._out is not None
        st = self._out.state
        arm = self._extra.get("arm")
        height = f"{arm.height_m * 100:.1f} cm" if arm is not None else "-"
        in_phase = (st.stamp_ns - st.phase_started_ns) / 1e9
        phase = Text.assemble(("phase ", "dim"), (st.phase.value, "bold cyan"))
        if st.phase.value == "hold":
            if self._control is not None:
                left = max(0.0, self._control.hold.duration_s - in_phase)
                phase.append(f"  {left:4.1f} s left", style="bold magenta")
            else:
                phase.append(f"  {in_phase:4.1f} s in", style="magenta")
        line = Text.assemble(
            phase,
            ("   t ", "dim"),
            f"{t_s:.2f} s",
            ("   arm ", "dim"),
            height,
        )
        if st.attempt > 1:
            line.append_text(Text.assemble(("   attempt ", "dim"), (str(st.attempt), "bold")))
        return Text.assemble((self._title, "bold"), "\n", line)

    def _table(self) -> Table:
        assert self._out is not None
        st = self._out.state
        table = Table(box=box.SIMPLE_HEAD, pad_edge=False, padding=(0, 1), expand=False)
        heads = (
            ("finger", "left"),
            ("status", "left"),
            ("S\n0-1", "right"),
            ("PDC\n+tare", "right"),
            ("FSR\nN", "right"),
            ("base\ndeg", "right"),
            ("J0\ndeg", "right"),
            (f"slope\n{self._slope_unit}", "right"),
            ("slip\nlast 1s", "left"),
        )
        for name, justify in heads:
            # no_wrap + no shrinking: at 80 columns a status reads whole or the table widens,
            # never 'tip_conta...'.
            table.add_column(name, justify=justify, no_wrap=True, overflow="ignore")  # type: ignore[arg-type]
        joints: JointState | None = self._extra.get("joints")
        for f in FINGERS:
            fs = st.fingers.get(f)
            if fs is not None:
                table.add_row(*self._row(f, fs, joints))
        return table

    def _row(self, f: str, fs: FingerState, joints: JointState | None) -> list[str | Text]:
        fj = self._hand.fingers.get(f)
        base = wrap = "-"
        if joints is not None and fj is not None:
            pos = joints.position_rad
            base = f"{math.degrees(pos.get(fj.contact_joint, 0.0)):.1f}"
            wrap = f"{math.degrees(sum(pos.get(j, 0.0) for j in fj.wrap_joints)):.1f}"
        slope = "-" if fs.slope is None or math.isnan(fs.slope) else f"{fs.slope:+.2f}"
        pdc = "-" if fs.pdc_above_baseline is None else f"{fs.pdc_above_baseline:+.0f}"
        status = str(getattr(fs.status, "value", fs.status))
        if self.slip_lit(f):
            slip = Text(f"SLIP {fs.n_slips}", style="bold white on red")
        else:
            slip = Text(str(fs.n_slips) if fs.n_slips else "-", style="dim")
        return [
            f,
            Text(status, style=_STATUS_STYLE.get(status, "")),
            f"{fs.s:.2f}",
            pdc,
            f"{fs.fsr_force_n:.2f}",
            base,
            wrap,
            slope,
            slip,
        ]

    def _legend(self) -> Text:
        c = self._control
        rule = ""
        if c is not None:
            sp = c.slip
            rule = (
                f"; slip: {sp.channel} slope changes by > {sp.threshold:g} {self._slope_unit} "
                f"between {sp.window_s * 1e3:g} ms windows"
            )
        return Text(
            "S: contact signal, 0 at the tare, 1 fully pressed; PDC +tare: counts above the "
            f"tare{rule}. The slip column counts them, lit {self._slip_hold_s:g} s after each.",
            style="dim",
        )

    def __rich__(self) -> Group:
        out = self._out
        if out is None:
            return Group(Text(f"{self._title}: starting..."))
        t_s = float(self._extra.get("t_s", 0.0))
        parts: list[Any] = [self._head(t_s), self._table(), self._legend()]
        events = tuple(self._events)  # one atomic copy: the loop may append meanwhile
        if events:
            parts.append(Text("last events", style="bold"))
            parts.append(Text("\n".join(events)))
        if self.verdict:
            parts.append(Text(self.verdict, style="bold"))
        return Group(*parts)
