"""Live trial dashboard (rich).

The control loop only swaps in the latest controller output (a reference assignment); rich's own
refresh thread builds and draws the table at <= 10 Hz. So a ~8 ms frame (docs/architecture.md)
never sits on the control tick.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from rich.console import Console, Group
from rich.live import Live
from rich.table import Table
from rich.text import Text

from graspctl.control.grasp import ControlOutput
from graspctl.frames import FINGERS, JointState
from graspctl.profiles import HandParams

_STATUS_STYLE = {
    "fsr_contact": "green",
    "tip_contact": "bold green",
    "contact_limit": "yellow",
    "wrap_limit": "yellow",
    "absent": "bold red",
}


class TrialDashboard:
    """A rich renderable over the latest controller output; use as a context manager."""

    def __init__(
        self,
        hand: HandParams,
        title: str,
        console: Console | None = None,
        refresh_hz: float = 8.0,
    ) -> None:
        self._hand = hand
        self._title = title
        self._console = console or Console(stderr=True)
        self._refresh_hz = min(refresh_hz, 10.0)
        self._out: ControlOutput | None = None
        self._extra: Mapping[str, Any] = {}
        self._events: list[str] = []
        self._live: Live | None = None
        self.verdict: str | None = None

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
        # Cheap on purpose: called every control tick.
        self._out = output
        self._extra = extra
        for ev in output.events:
            t = extra.get("t_s", 0.0)
            who = f" {ev.finger}" if ev.finger else ""
            self._events.append(f"{t:6.2f}s {ev.kind}{who}")
        del self._events[:-6]

    def __rich__(self) -> Group:
        out = self._out
        if out is None:
            return Group(Text(f"{self._title}: starting..."))
        st = out.state
        t_s = float(self._extra.get("t_s", 0.0))
        arm = self._extra.get("arm")
        height = f"{arm.height_m * 100:5.1f} cm" if arm is not None else "-"
        head = Text.assemble(
            (f"{self._title}  ", "bold"),
            ("phase ", "dim"),
            (f"{st.phase.value:<8}", "bold cyan"),
            ("  t ", "dim"),
            f"{t_s:6.2f} s",
            ("  arm ", "dim"),
            height,
        )
        table = Table(expand=False, pad_edge=False)
        for col in (
            "finger",
            "status",
            "S",
            "PDC",
            "FSR N",
            "J3/base deg",
            "J0 deg",
            "slope",
            "slip",
        ):
            table.add_column(col, justify="right" if col not in ("finger", "status") else "left")
        joints: JointState | None = self._extra.get("joints")
        pdc: Mapping[str, int] = self._extra.get("pdc", {})
        for f in FINGERS:
            fs = st.fingers.get(f)
            if fs is None:
                continue
            fj = self._hand.fingers.get(f)
            base = wrap = "-"
            if joints is not None and fj is not None:
                pos = joints.position_rad
                base = f"{math.degrees(pos.get(fj.contact_joint, 0.0)):5.1f}"
                wrap = f"{math.degrees(sum(pos.get(j, 0.0) for j in fj.wrap_joints)):5.1f}"
            slope = "-" if fs.slope is None or math.isnan(fs.slope) else f"{fs.slope:+.2f}"
            status = str(getattr(fs.status, "value", fs.status))
            table.add_row(
                f,
                Text(status, style=_STATUS_STYLE.get(status, "")),
                f"{fs.s:.2f}",
                str(pdc.get(f, "-")),
                f"{fs.fsr_force_n:5.2f}",
                base,
                wrap,
                slope,
                Text("SLIP", style="bold red") if fs.slip else "",
            )
        parts: list[Any] = [head, table]
        if self._events:
            parts.append(Text("\n".join(self._events), style="dim"))
        if self.verdict:
            parts.append(Text(self.verdict, style="bold"))
        return Group(*parts)
