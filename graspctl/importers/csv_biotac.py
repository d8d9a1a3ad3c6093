"""CSV files of BioTac channels: one row per frame, columns named in a header or by the user.

Columns (case-insensitive; ``<f>_`` is an optional finger prefix, ff mf rf lf th; columns
without one belong to ``finger``):

- ``<f>_pdc``, ``<f>_tdc``, ``<f>_tac``: counts;
- ``<f>_e1`` .. ``<f>_e24`` (also ``electrode1``, ``electrode_1``, ``e01``): all 24 or none;
- ``<f>_pac1`` .. ``<f>_pacK`` (also ``pac_1``): the frame's K PAC samples, at ``pac_rate_hz``
  (default K times the frame rate), the last one at the frame stamp;
- time, one of ``time_s`` / ``t`` / ``time`` (seconds) or ``stamp_ns`` (nanoseconds).

The frame rate is the user's (``rate_hz``), else a ``# rate_hz: N`` comment line in the file,
else the time column; without any of them the import refuses (no stamps are guessed). A rate,
given or in the file, is within :func:`~graspctl.importers.model.rate_range`; times are within
+-:data:`~graspctl.importers.model.MAX_STAMP_S` s and the stamps' span at most that. Values
must be integer counts (``2048`` or ``2048.0``); an empty or non-numeric cell is an error, never
a filled-in value. Lines starting with ``#`` are comments. The file is UTF-8, with or without a
byte-order mark (Excel writes one), and a regular file (not a pipe or device).
"""

from __future__ import annotations

import csv
import io
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from graspctl.frames import FINGERS, N_ELECTRODES, BioTacFrame
from graspctl.importers.model import (
    ABSENT_VALUE,
    BIOTAC_CHANNELS,
    MAX_STAMP_NS,
    MAX_STAMP_S,
    ImportedLog,
    ImportSourceError,
    Progress,
    check_fingers,
    check_source,
    rate_ok,
    rate_range,
)
from graspctl.regular_file import SPECIAL, NotARegularFile, open_regular

TIME_S_NAMES = ("time_s", "t", "time")
INT16_MIN, INT16_MAX = -32768, 32767  # the log's BioTac fields are int16 (as sr_robot_msgs)
TIME_NS_NAMES = ("stamp_ns",)
ALLOWED = (
    "[<finger>_]pdc, tdc, tac, e1..e24 (electrode1..24), pac1..pacK; time_s/t/time or stamp_ns"
    f" (finger: {', '.join(FINGERS)})"
)
_RATE_RE = re.compile(r"^#\s*rate_hz\s*[:=]\s*([0-9.eE+-]+)\s*$")
_EL_RE = re.compile(r"^(?:e|electrode_?)(\d+)$")
_PAC_RE = re.compile(r"^pac_?(\d+)$")


@dataclass(frozen=True)
class Column:
    index: int
    finger: str | None  # None: time
    kind: str  # "pdc" "tdc" "tac" "electrode" "pac" "time_s" "time_ns"
    number: int = 0  # electrode / pac sample number (1-based)


def parse_column(name: str, index: int, finger: str, src: str) -> Column:
    raw = name.strip()
    key = raw.lower()
    if key in TIME_S_NAMES:
        return Column(index, None, "time_s")
    if key in TIME_NS_NAMES:
        return Column(index, None, "time_ns")
    f = finger
    for cand in FINGERS:
        for sep in ("_", ".", "/"):
            if key.startswith(cand + sep):
                f, key = cand, key[len(cand) + 1 :]
                break
        else:
            continue
        break
    if key in ("pdc", "tdc", "tac"):
        return Column(index, f, key)
    m = _EL_RE.match(key)
    if m and 1 <= int(m.group(1)) <= N_ELECTRODES:
        return Column(index, f, "electrode", int(m.group(1)))
    m = _PAC_RE.match(key)
    if m and int(m.group(1)) >= 1:
        return Column(index, f, "pac", int(m.group(1)))
    raise ImportSourceError(
        f"{src}: column {index + 1} {raw!r}: unknown column; allowed: {ALLOWED}"
    )


def read_csv(
    path: Path,
    *,
    rate_hz: float | None = None,
    columns: Sequence[str] | None = None,
    finger: str = "ff",
    pac_rate_hz: float | None = None,
    progress: Progress | None = None,
) -> ImportedLog:
    src = str(path)
    check_fingers([finger], src)
    for name, v in (("--rate", rate_hz), ("--pac-rate", pac_rate_hz)):
        if v is not None and not rate_ok(v):
            raise ImportSourceError(
                f"{src}: {name} {v:g}: allowed: a positive rate, {rate_range()}"
            )
    fh = _open_text(path)
    total = max(1, os.fstat(fh.fileno()).st_size)
    with fh:
        file_rate: float | None = None
        lines: list[str] = []
        header: list[str] | None = list(columns) if columns else None
        header_line = 0
        done = 0
        data_lines: list[int] = []
        try:
            for lineno, line in enumerate(fh, start=1):
                done += len(line)
                if progress is not None and lineno % 20000 == 0:
                    progress(done, total)
                s = line.strip()
                if not s:
                    continue
                if s.startswith("#"):
                    m = _RATE_RE.match(s)
                    if m:
                        try:
                            file_rate = float(m.group(1))
                        except ValueError:
                            file_rate = None
                        if file_rate is None or not rate_ok(file_rate):
                            raise ImportSourceError(
                                f"{src}:{lineno}: rate_hz {m.group(1)!r}: allowed: a positive "
                                f"rate, {rate_range()}"
                            )
                    continue
                if header is None:
                    header = _parse_rows([s], [lineno], src)[0]
                    header_line = lineno
                    continue
                lines.append(line)
                data_lines.append(lineno)
        except UnicodeDecodeError:
            raise ImportSourceError(f"{src}: not a text (UTF-8) CSV file") from None
    if header is None:
        raise ImportSourceError(f"{src}: empty file (no header row, no --columns)")
    cols = [parse_column(h, i, finger, src) for i, h in enumerate(header)]
    _check_duplicates(cols, header, src)
    rows = _parse_rows(lines, data_lines, src)
    values = _numbers(rows, data_lines, cols, header, src)
    if values.shape[0] == 0:
        raise ImportSourceError(f"{src}: no data rows after the header (line {header_line})")
    stamps, rate_source, rate = _stamps(values, cols, rate_hz, file_rate, src)
    imp = ImportedLog("csv", path)
    by_finger: dict[str, list[Column]] = {}
    for c in cols:
        if c.finger is not None:
            by_finger.setdefault(c.finger, []).append(c)
    if not by_finger:
        raise ImportSourceError(f"{src}: no BioTac column; allowed: {ALLOWED}")
    for f in sorted(by_finger, key=FINGERS.index):
        frames, present = _finger_frames(f, by_finger[f], values, stamps, rate, pac_rate_hz, src)
        imp.biotac.extend(frames)
        imp.channels[f] = present
    imp.source_info = {
        "columns": [h.strip() for h in header],
        "rate_hz": rate,
        "rate_source": rate_source,
        "rows": int(values.shape[0]),
    }
    if progress is not None:
        progress(total, total)
    return imp


def _open_text(path: Path) -> io.TextIOWrapper:
    """The file as text, opened only if it is a regular file (a FIFO would block the open,
    /dev/zero never ends; O_NONBLOCK for a path swapped after the check, as
    graspctl.yamlfile does); utf-8-sig drops a leading byte-order mark."""
    src = str(path)
    check_source(path)
    try:
        raw = open_regular(path)
    except NotARegularFile as e:
        why = "a folder; give a CSV file" if e.kind == "folder" else SPECIAL
        raise ImportSourceError(f"{src}: {why}") from None
    except OSError as e:
        raise ImportSourceError(f"{src}: cannot read: {e.strerror or e}") from None
    return io.TextIOWrapper(raw, encoding="utf-8-sig", newline="")


def _parse_rows(lines: list[str], linenos: list[int], src: str) -> list[list[str]]:
    """The CSV cells of ``lines`` (file lines ``linenos``); a cell the csv module refuses (one
    over its field size limit: a value of 131072 characters is no count) is one error naming
    the line."""
    reader = csv.reader(
        io.StringIO("".join(ln if ln.endswith("\n") else ln + "\n" for ln in lines))
    )
    rows: list[list[str]] = []
    try:
        for row in reader:
            rows.append(row)
    except csv.Error as e:
        k = min(max(reader.line_num, 1), len(linenos)) - 1
        raise ImportSourceError(
            f"{src}:{linenos[k]}: not a readable CSV row ({e}); cells are numbers"
        ) from None
    return rows


def _check_duplicates(cols: list[Column], header: Sequence[str], src: str) -> None:
    seen: dict[tuple[str | None, str, int], int] = {}
    for c in cols:
        k = (c.finger, "time" if c.kind.startswith("time") else c.kind, c.number)
        if k in seen:
            raise ImportSourceError(
                f"{src}: column {c.index + 1} {header[c.index].strip()!r}: the same channel as "
                f"column {seen[k] + 1} {header[seen[k]].strip()!r}"
            )
        seen[k] = c.index


def _numbers(
    rows: list[list[str]], lines: list[int], cols: list[Column], header: Sequence[str], src: str
) -> np.ndarray:
    out = np.empty((len(rows), len(cols)), np.float64)
    for r, row in enumerate(rows):
        if len(row) != len(cols):
            raise ImportSourceError(
                f"{src}:{lines[r]}: {len(row)} values; the header names {len(cols)} columns"
            )
        for c in cols:
            cell = row[c.index].strip()
            try:
                v = float(cell)
            except ValueError:
                v = float("nan")
            if not np.isfinite(v) or (c.kind not in ("time_s",) and v != int(v)):
                what = "an integer count" if c.kind != "time_s" else "a number of seconds"
                raise ImportSourceError(
                    f"{src}:{lines[r]}: column {header[c.index].strip()!r}: {cell!r} is not {what}"
                )
            if c.kind in ("time_s", "time_ns"):
                _check_time(
                    v, c.kind, cell, f"{src}:{lines[r]}: column {header[c.index].strip()!r}"
                )
            elif not INT16_MIN <= v <= INT16_MAX:
                raise ImportSourceError(
                    f"{src}:{lines[r]}: column {header[c.index].strip()!r}: {cell!r} is outside "
                    f"{INT16_MIN}..{INT16_MAX}, the int16 a BioTac count is logged as"
                )
            out[r, c.index] = v
    return out


def _check_time(v: float, kind: str, cell: str, where: str) -> None:
    """A time cell a log's stamps can hold (checked before any conversion to ns, which would
    overflow int64 with a numpy warning and then read as unordered stamps)."""
    lim = MAX_STAMP_S if kind == "time_s" else MAX_STAMP_NS
    if not -lim <= v <= lim:
        unit = "s" if kind == "time_s" else "ns"
        raise ImportSourceError(
            f"{where}: {cell!r} is out of range; allowed: -{lim}..{lim} {unit} (a log's "
            f"stamps hold {MAX_STAMP_S} s, the int32 seconds of a ROS time)"
        )


def _stamps(
    values: np.ndarray,
    cols: list[Column],
    rate_hz: float | None,
    file_rate: float | None,
    src: str,
) -> tuple[np.ndarray, str, float]:
    n = values.shape[0]
    tcol = next((c for c in cols if c.kind.startswith("time")), None)
    rate = rate_hz or file_rate
    if rate is not None:
        step = 1e9 / rate
        if (n - 1) * step > MAX_STAMP_NS:
            raise ImportSourceError(
                f"{src}: {n} rows at {rate:g} Hz span {(n - 1) / rate:.0f} s; a log's stamps "
                f"hold at most {MAX_STAMP_S} s (give a faster rate or split the file)"
            )
        return (
            np.round(np.arange(n) * step).astype(np.int64),
            ("option" if rate_hz else "file"),
            float(rate),
        )
    if tcol is None:
        raise ImportSourceError(
            f"{src}: no frame rate: give --rate HZ, a '# rate_hz: N' line or a "
            "time_s/t/time (seconds) or stamp_ns column"
        )
    t = values[:, tcol.index]
    ns = np.round(t * 1e9).astype(np.int64) if tcol.kind == "time_s" else t.astype(np.int64)
    if n > 1 and np.any(np.diff(ns) <= 0):
        bad = int(np.argmax(np.diff(ns) <= 0)) + 1
        raise ImportSourceError(
            f"{src}: time column: stamps must increase (row {bad + 1} is not after row {bad})"
        )
    ns = ns - ns[0]
    if int(ns[-1]) > MAX_STAMP_NS:
        raise ImportSourceError(
            f"{src}: time column spans {ns[-1] / 1e9:.0f} s; a log's stamps hold at most "
            f"{MAX_STAMP_S} s (the int32 seconds of a ROS time)"
        )
    med = float(np.median(np.diff(ns))) if n > 1 else 0.0
    return ns, "time column", (1e9 / med if med > 0 else 0.0)


def _finger_frames(
    finger: str,
    cols: list[Column],
    values: np.ndarray,
    stamps: np.ndarray,
    rate: float,
    pac_rate_hz: float | None,
    src: str,
) -> tuple[list[BioTacFrame], dict[str, bool]]:
    scal = {c.kind: c.index for c in cols if c.kind in ("pdc", "tdc", "tac")}
    el = {c.number: c.index for c in cols if c.kind == "electrode"}
    pac = sorted((c.number, c.index) for c in cols if c.kind == "pac")
    if el and len(el) != N_ELECTRODES:
        missing = [str(k) for k in range(1, N_ELECTRODES + 1) if k not in el]
        raise ImportSourceError(
            f"{src}: BioTac {finger}: electrode columns {', '.join('e' + m for m in missing)} "
            f"missing; allowed: all {N_ELECTRODES} electrodes or none"
        )
    if pac and [k for k, _ in pac] != list(range(1, len(pac) + 1)):
        raise ImportSourceError(
            f"{src}: BioTac {finger}: PAC columns must be pac1..pacK without gaps"
        )
    prate = pac_rate_hz or (rate * len(pac) if pac else 0.0)
    if pac and not prate > 0:
        raise ImportSourceError(f"{src}: BioTac {finger}: PAC columns need a rate: give --pac-rate")
    if pac and (len(pac) - 1) * 1e9 / prate > MAX_STAMP_NS:
        raise ImportSourceError(
            f"{src}: BioTac {finger}: {len(pac)} PAC samples at {prate:g} Hz span over "
            f"{MAX_STAMP_S} s, more than a log's stamps hold; give a faster --pac-rate"
        )
    present = {
        "pdc": "pdc" in scal,
        "tdc": "tdc" in scal,
        "tac": "tac" in scal,
        "electrodes": bool(el),
        "pac": bool(pac),
    }
    ints = values.astype(np.int64)
    e_idx = [el[k] for k in range(1, N_ELECTRODES + 1)] if el else []
    electrodes = ints[:, e_idx].astype(np.int32) if el else np.zeros((len(ints), 0), np.int32)
    pacs = (
        ints[:, [i for _, i in pac]].astype(np.int32) if pac else np.zeros((len(ints), 0), np.int32)
    )
    absent = np.full(len(ints), ABSENT_VALUE, np.int64)
    pdc, tdc, tac = (ints[:, scal[k]] if k in scal else absent for k in ("pdc", "tdc", "tac"))
    back = round((len(pac) - 1) * 1e9 / prate) if pac else 0
    frames = [
        BioTacFrame(
            finger=finger,
            stamp_ns=int(stamps[r]),
            pdc=int(pdc[r]),
            tdc=int(tdc[r]),
            tac=int(tac[r]),
            electrodes=electrodes[r],
            pac=pacs[r],
            pac_start_ns=int(stamps[r]) - back,
            pac_rate_hz=float(prate) if pac else 1.0,
        )
        for r in range(len(ints))
    ]
    return frames, {c: present[c] for c in BIOTAC_CHANNELS}
