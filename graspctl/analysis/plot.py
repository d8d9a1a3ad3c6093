"""The plot of one analysed log (matplotlib, the optional 'plot' extra, imported lazily).

Read top to bottom, on one time axis (seconds from the log start), phases shaded and named on
every panel:

1. the slip signal of every finger, with its definition (what "normalised" means) in the label;
2. one panel per finger: the slope of each window and its change from the previous window, in
   the channel's slope unit, against the threshold in force (+/-); that finger's slip events
   (offline, the core's detector) shaded, the events the trial recorded live marked on top, and
   where the log has the simulator's truth, that fingertip's slip speed (mm/s, right axis);
3. FSR force per pad (N);
4. arm height and, with truth, the object's height (cm).

The file type follows the extension: .png or .svg.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from graspctl.analysis.analyze import LogAnalysis
from graspctl.analysis.signal_check import units
from graspctl.errors import GraspctlError
from graspctl.frames import FINGERS

NS = 1_000_000_000
FORMATS = (".png", ".svg")


def check_path(path: Path) -> None:
    """A plot path must end in .png or .svg (one line, exit 2, otherwise)."""
    if path.suffix.lower() not in FORMATS:
        raise GraspctlError(
            f"--plot {path}: the file type comes from the extension; use one of "
            f"{', '.join(FORMATS)}"
        )


def _import_pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise GraspctlError("--plot needs matplotlib: pip install 'graspctl[plot]'") from None
    return plt


def _phases(ax: Any, a: LogAnalysis, t0: int, label: bool) -> None:
    """Shade alternate phases and name each at the top of the panel (every panel)."""
    tr = ax.get_xaxis_transform()
    end = a.start_ns + int(a.duration_s * NS)
    for i, p in enumerate(a.phases.phases):
        x0 = (p.start_ns - t0) / NS
        x1 = ((p.end_ns if p.end_ns is not None else end) - t0) / NS
        if i % 2:
            ax.axvspan(x0, x1, color="0.92", lw=0, zorder=0)
        ax.axvline(x0, color="0.6", lw=0.5, ls=":", zorder=1)
        if label:
            ax.text(x0, 0.98, f" {p.phase}", transform=tr, fontsize=6.5, va="top", ha="left",
                    color="0.35", clip_on=True)  # fmt: skip


def _fingers(a: LogAnalysis) -> list[str]:
    ch = a.channels[0]
    names = {f for f, c in a.signals if c == ch}
    return sorted(names, key=lambda f: (FINGERS.index(f) if f in FINGERS else 99, f))


def plot(a: LogAnalysis, path: Path) -> None:
    """Write the plot of ``a`` (analysed with ``keep_signals``) to ``path`` (.png or .svg)."""
    check_path(path)
    plt = _import_pyplot()
    fig = figure(a)
    try:
        fig.savefig(path, dpi=110, format=path.suffix.lower().lstrip("."))
    except OSError as e:
        raise GraspctlError(f"{path}: cannot write the plot: {e.strerror or e}") from None
    finally:
        plt.close(fig)


def figure(a: LogAnalysis) -> Any:
    """The matplotlib Figure of ``a`` (the caller closes it)."""
    plt = _import_pyplot()
    ch = a.channels[0]
    sig_unit, slope_unit = units(ch)
    fingers = _fingers(a)
    t0 = a.start_ns
    n = 1 + len(fingers) + 2
    fig, axes = plt.subplots(n, 1, figsize=(11, 1.2 + 1.75 * n), sharex=True, squeeze=False)
    axes = axes[:, 0]
    colours = {f: f"C{i}" for i, f in enumerate(FINGERS)}

    ax = axes[0]
    for f in fingers:
        t, x = a.signals[(f, ch)]
        ax.plot((t - t0) / NS, x, lw=0.8, color=colours.get(f), label=f)
    ax.set_ylabel(f"{ch} ({sig_unit})")
    ax.set_title(a.definitions.get(ch, ""), fontsize=8, loc="left")
    if fingers:
        ax.legend(fontsize=7, ncol=len(fingers), loc="upper right", title="finger",
                  title_fontsize=7)  # fmt: skip
    else:
        ax.text(0.5, 0.5, "no slip signal in this log", transform=ax.transAxes, ha="center")

    recorded = a.replay.recorded if a.replay is not None else ()
    truth = a.truth
    for i, f in enumerate(fingers):
        ax = axes[1 + i]
        fs = a.slopes[(f, ch)]
        w = fs.windows
        ts = (w.start_ns - t0) / NS
        tw = w.window_ns / NS
        ax.step(ts, w.slope, where="post", lw=0.7, color="0.45", label=f"slope ({slope_unit})")
        # Slip is only watched from the lift on (the controller's rule): changes before it are
        # drawn grey, not as near misses.
        watched = (w.start_ns >= a.span_ns[0]) & (w.start_ns < a.span_ns[1])
        ax.plot(ts[~watched] + tw, fs.delta[~watched], ".", ms=2.5, color="0.7",
                label=f"slope change, not watched ({slope_unit})")  # fmt: skip
        ax.plot(ts[watched] + tw, fs.delta[watched], ".", ms=2.5, color=colours.get(f),
                label=f"slope change ({slope_unit})")  # fmt: skip
        # The threshold on the side(s) the detector watches (control.slip.direction).
        sides = {"both": (1, -1), "falling": (-1,), "rising": (1,)}.get(a.direction, (1, -1))
        sign = {"both": "+/-", "falling": "-", "rising": "+"}.get(a.direction, "+/-")
        for k, side in enumerate(sides):
            ax.axhline(side * a.threshold, color="red", lw=0.8, ls="--",
                       label=f"{sign}threshold {a.threshold:g} {slope_unit}" if k == 0 else None)  # fmt: skip
        evs = [e for e in fs.events if a.span_ns[0] <= e.window_start_ns < a.span_ns[1]]
        for k, e in enumerate(evs):
            ax.axvspan((e.window_start_ns - t0) / NS, (e.stamp_ns - t0) / NS, color="red",
                       alpha=0.25, lw=0, label="slip event (window)" if k == 0 else None)  # fmt: skip
        live = [e.stamp_ns for e in recorded if e.finger == f]
        if live:
            ax.plot((np.asarray(live) - t0) / NS, np.full(len(live), 0.92), "v", ms=4,
                    color="darkred", transform=ax.get_xaxis_transform(),
                    label="slip recorded live")  # fmt: skip
        check = a.check(f, ch)
        status = "" if check is None or check.ok else f"  [{check.status.upper()} signal]"
        ax.set_ylabel(f"{f}\n{slope_unit}")
        ax.set_title(f"{f}: {len(evs)} slip event(s){status}", fontsize=8, loc="left",
                     color="red" if status else "black")  # fmt: skip
        handles, labels = ax.get_legend_handles_labels()
        if truth is not None and f in truth.fingers:
            j = truth.fingers.index(f)
            tx = ax.twinx()
            tx.plot((truth.stamp_ns - t0) / NS, truth.slip_speed_mps[:, j] * 1e3, lw=0.7,
                    color="purple", alpha=0.7, label="truth: tip slip speed (mm/s)")  # fmt: skip
            tx.set_ylabel("slip mm/s", fontsize=7, color="purple")
            h2, l2 = tx.get_legend_handles_labels()
            handles, labels = handles + h2, labels + l2
        ax.legend(handles, labels, fontsize=6, ncol=3, loc="lower left")

    ax = axes[-2]
    if a.fsr is not None and a.fsr.force_n.size:
        for j, f in enumerate(a.fsr.fingers):
            ax.plot((a.fsr.stamp_ns - t0) / NS, a.fsr.force_n[:, j], lw=0.8,
                    color=colours.get(f), label=f)  # fmt: skip
        ax.legend(fontsize=7, ncol=len(a.fsr.fingers), loc="upper right", title="FSR pad",
                  title_fontsize=7)  # fmt: skip
    ax.set_ylabel("FSR force (N)")

    ax = axes[-1]
    if a.arm is not None and a.arm.stamp_ns.size:
        ax.plot((a.arm.stamp_ns - t0) / NS, a.arm.height_m * 100, color="k", lw=1,
                label="arm height")  # fmt: skip
    if truth is not None and truth.object_stamp_ns.size:
        ax.plot((truth.object_stamp_ns - t0) / NS, truth.object_height_m * 100, color="C1",
                lw=1, label="truth: object height")  # fmt: skip
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper left")
    ax.set_ylabel("height (cm)")
    ax.set_xlabel("time from the log start (s)")

    for ax in axes:
        _phases(ax, a, t0, label=True)
    src = {"profile": "log's profile", "option": "option", "default": "defaults"}
    fig.suptitle(
        f"{a.path.name}: {a.object_label or '?'}, {a.verdict or '?'}; slip channel {ch} "
        f"({src.get(a.channel_source, a.channel_source)}), window {a.window_s * 1e3:g} ms, "
        f"threshold {a.threshold:g} {slope_unit} ({src.get(a.threshold_source, '')})",
        fontsize=9,
    )
    fig.tight_layout()
    return fig
