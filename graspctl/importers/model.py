"""What an import produces and how it is written: frames, per-channel presence, metadata.

Absent channels (a source without PDC, a CSV of electrodes only) are marked per finger *and*
per channel, so the rest of the finger stays usable:

- metadata ``biotac_channels``: ``{finger: {"pdc": bool, "tdc": bool, "tac": bool,
  "electrodes": bool, "pac": bool}}``, the authority on what the source carried;
- in the frames, an absent scalar channel (pdc, tdc, tac) holds :data:`ABSENT_VALUE`, Shadow's
  own "sensor absent" PDC (docs/sensors.md), so a reader that ignores the metadata still sees
  "absent", never a plausible count; absent electrodes or PAC are empty arrays (0 values).

Stamps are nanoseconds from the first message of the source (the log's monotonic clock, as a
trial's), at most :data:`MAX_STAMP_NS`; the source's own start time is kept in the metadata
(``source.start_unix_ns``).

A source must be a regular file (or a rosbag2 bag folder): a FIFO would block the open and a
device such as ``/dev/zero`` never ends (:func:`check_source`). The log is written to a
temporary file beside the output and moved over it when complete, so a failed import leaves
no stub and keeps the file it would have replaced.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from graspctl.errors import GraspctlError
from graspctl.frames import SHADOW_ABSENT_PDC, BioTacFrame, JointState

ABSENT_VALUE = SHADOW_ABSENT_PDC
"""Written in an absent scalar channel (pdc, tdc, tac): Shadow's 'sensor absent' PDC."""

BIOTAC_CHANNELS: tuple[str, ...] = ("pdc", "tdc", "tac", "electrodes", "pac")
"""The per-finger channels whose presence an imported log states."""

MIN_RATE_HZ = 1e-3
"""The slowest frame or PAC rate an import takes (one sample per 1000 s): slower is a unit
mistake, and the stamps of a long file at it would overrun :data:`MAX_STAMP_NS`."""
MAX_RATE_HZ = 1e7
"""The fastest (stamps 100 ns apart; BioTac frames come at ~100 Hz, PAC at 2 kHz)."""
MAX_STAMP_S = 2**31 - 1
MAX_STAMP_NS = MAX_STAMP_S * 1_000_000_000
"""The latest stamp a log holds, from its start: the message headers keep seconds as int32
(builtin_interfaces/Time), ~68 years."""

Progress = Callable[[int, int], None]
"""``progress(done, total)``: units are the reader's (bytes or messages), total > 0."""


class ImportSourceError(GraspctlError):
    """A source file cannot be imported: unreadable, unknown column, bad value, no rate."""

    exit_code = 2


@dataclass
class ImportedLog:
    """One source's frames and joint states, stamps from the source's start, plus what it said."""

    source_format: str  # "rosbag1" | "rosbag2" | "csv"
    source_path: Path
    biotac: list[BioTacFrame] = field(default_factory=list)
    joints: list[JointState] = field(default_factory=list)
    channels: dict[str, dict[str, bool]] = field(default_factory=dict)
    source_info: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def frame_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for f in self.biotac:
            out[f.finger] = out.get(f.finger, 0) + 1
        return out

    def span_ns(self) -> tuple[int, int]:
        stamps = [f.stamp_ns for f in self.biotac] + [j.stamp_ns for j in self.joints]
        return (min(stamps), max(stamps)) if stamps else (0, 0)


def rate_range() -> str:
    """The allowed rates, as the errors and --help say them."""
    return f"{MIN_RATE_HZ:g} to {MAX_RATE_HZ:.0f} Hz"


def rate_ok(v: float) -> bool:
    """A frame or PAC rate in [MIN_RATE_HZ, MAX_RATE_HZ] (NaN is not)."""
    return MIN_RATE_HZ <= v <= MAX_RATE_HZ


def check_source(path: Path) -> None:
    """ImportSourceError unless ``path`` is a regular file or a folder (checked before any
    open: a FIFO blocks the open, ``/dev/zero`` never ends)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ImportSourceError(f"{path}: no such file") from None
    except (OSError, ValueError) as e:  # ValueError: a path holding a NUL byte
        why = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise ImportSourceError(f"{path}: cannot read: {why}") from None
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        raise ImportSourceError(f"{path}: not a regular file (a device, pipe or socket)")


def metadata(imp: ImportedLog, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The log's metadata: where it came from and which channels exist (module docstring)."""
    src = {"format": imp.source_format, "path": str(imp.source_path), **imp.source_info}
    meta: dict[str, Any] = {
        "source": src,
        "imported": True,
        "biotac_channels": imp.channels,
        "absent_value": ABSENT_VALUE,
        "object": None,
    }
    meta.update(extra or {})
    return meta


def write_log(
    imp: ImportedLog,
    out: Path,
    extra_metadata: Mapping[str, Any] | None = None,
    progress: Progress | None = None,
) -> dict[str, int]:
    """Write ``imp`` through the trial recorder into a temporary file moved over ``out`` when
    complete (module docstring); return its message counts per topic."""
    from graspctl.errors import RecordingError
    from graspctl.regular_file import replacing

    out = Path(out)
    with replacing(out) as tmp:
        try:
            return _write(imp, tmp, extra_metadata, progress)
        except RecordingError as e:  # name the file the user asked for, not the temporary one
            raise RecordingError(str(e).replace(str(tmp), str(out))) from None


def _write(
    imp: ImportedLog,
    out: Path,
    extra_metadata: Mapping[str, Any] | None,
    progress: Progress | None,
) -> dict[str, int]:
    from graspctl.recording.writer import TrialRecorder

    # Frames in stamp order, fingers of one instant together, as a trial feeds them.
    frames = sorted(imp.biotac, key=lambda f: f.stamp_ns)
    joints = sorted(imp.joints, key=lambda j: j.stamp_ns)
    rec = TrialRecorder(out, metadata(imp, extra_metadata), threaded=False, gc_threshold0=None)
    total = len(frames) + len(joints)
    rec.open()
    try:
        i = j = done = 0
        report_at = 5000
        while i < len(frames) or j < len(joints):
            if j >= len(joints) or (i < len(frames) and frames[i].stamp_ns <= joints[j].stamp_ns):
                k = i
                while k < len(frames) and frames[k].stamp_ns == frames[i].stamp_ns:
                    k += 1
                rec.biotac(frames[i:k])
                done += k - i
                i = k
            else:
                rec.joints(joints[j])
                j += 1
                done += 1
            if progress is not None and done >= report_at:
                progress(done, total)
                report_at = done + 5000
        summary = {"imported_from": str(imp.source_path), "frames": imp.frame_counts()}
        rec.close("imported", summary)
    except BaseException:
        rec.close("aborted", {})
        raise
    if progress is not None and total:
        progress(total, total)
    return rec.message_counts


def check_fingers(names: Sequence[str], source: str) -> None:
    from graspctl.frames import FINGERS

    for n in names:
        if n not in FINGERS:
            raise ImportSourceError(
                f"{source}: unknown finger {n!r}; use one of {', '.join(FINGERS)}"
            )
