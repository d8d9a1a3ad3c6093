"""The tactile channels' batch encoders: BioTac per finger, /rh/tactile (BiotacAll) and FSR.

Split out of :mod:`graspctl.recording.encoders` (its channel table and ``_batch`` do the
records); the functions take the chunk's :class:`~graspctl.recording.encoders.BatchEncoder`.

Why a regular-tick path: the simulated rig (and the Shadow driver) gives every finger once per
tick in the same order with the same PAC length, ~80 % of a trial's messages. Then the frames
of finger k are ``frames[k::5]`` and /rh/tactile's message i is tick i, so the general path's
per-frame grouping, its message keys and its ``np.unique`` / ``np.maximum.at`` are not needed;
the bytes are the general path's (tests/recording/test_recorder.py checks both).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from itertools import chain, repeat
from operator import attrgetter, is_, is_not, itemgetter
from typing import TYPE_CHECKING, Any

import numpy as np

from graspctl.errors import RecordingError
from graspctl.frames import FINGERS, BioTacFrame, FsrForces, FsrFrame, frozen_new
from graspctl.recording import schemas as S
from graspctl.recording.container import ChannelRecords

if TYPE_CHECKING:
    from graspctl.recording.api import BioTacRows
    from graspctl.recording.encoders import BatchEncoder, FsrRun

_NS = 1_000_000_000
_I16 = (-32768, 32767)
_Out = dict[int, ChannelRecords]
_Cols = dict[str, np.ndarray]
_INTS = attrgetter("stamp_ns", "pdc", "tdc", "tac", "pac_start_ns")
_FINGER = attrgetter("finger")
_RATE = attrgetter("pac_rate_hz")
_ELECTRODES = attrgetter("electrodes")
_PAC = attrgetter("pac")
_COUNTS = attrgetter("counts")
_STAMP = attrgetter("stamp_ns")
_PADS_OF = itemgetter(2)
# BioTacRows' finger order (the simulator's FINGERS) when it is a permutation of /rh/tactile's
_ROW_FINGERS = FINGERS if sorted(FINGERS) == sorted(S.TACTILE_FINGERS) else None


def i16(name: str, a: np.ndarray) -> np.ndarray:
    if a.size and (a.min() < _I16[0] or a.max() > _I16[1]):
        raise RecordingError(f"BioTac {name} value outside the int16 range of the log format")
    return a


def _nones(xs: Sequence[Any]) -> int:
    """How many of ``xs`` are None, by identity: ``list.count(None)`` asks each element's
    ``__eq__`` (FsrForces': a dataclass's, in Python, ~1 us a reading)."""
    return sum(map(is_, xs, repeat(None)))


def table(rows: Sequence[Mapping[str, Any]], names: tuple[str, ...], dtype: Any) -> np.ndarray:
    """(len(rows), len(names)) array of ``row[name]``; KeyError if a row lacks a name."""
    m, n = len(rows), len(names)
    if n == 1:
        k = names[0]
        return np.fromiter((r[k] for r in rows), dtype, m).reshape(m, 1)
    get = itemgetter(*names)
    return np.fromiter(chain.from_iterable(map(get, rows)), dtype, m * n).reshape(m, n)


# ------------------------------------------------------------------------------ BioTac ---


def _columns(fs: Sequence[BioTacFrame], n_el: int, n_pac: int) -> _Cols:
    """One finger's frames as columns (the values checked against int16)."""
    n = len(fs)
    ints = np.fromiter(chain.from_iterable(map(_INTS, fs)), np.int64, 5 * n).reshape(n, 5)
    cols = {
        "stamp": ints[:, 0],
        "pdc": ints[:, 1],
        "tdc": ints[:, 2],
        "tac": ints[:, 3],
        "pac_start": ints[:, 4],
        "rate": np.fromiter(map(_RATE, fs), np.float64, n),
        "electrodes": np.concatenate(list(map(_ELECTRODES, fs))).reshape(n, n_el)
        if n_el
        else np.zeros((n, 0), np.int64),
        "pac": np.concatenate(list(map(_PAC, fs))).reshape(n, n_pac)
        if n_pac
        else np.zeros((n, 0), np.int64),
    }
    i16("pdc/tdc/tac", ints[:, 1:4])
    return cols


def _regular(frames: Sequence[BioTacFrame], ticks: Sequence[int]) -> list[tuple[str, int, int]]:
    """(finger, electrodes, PAC samples) of slots 0..4 when every biotac() call gave the five
    /rh/tactile fingers in one order with one shape each; else []."""
    k = len(ticks)
    if not k or len(frames) != 5 * k or ticks.count(5) != k:
        return []
    first = frames[:5]
    fingers = [f.finger for f in first]
    if len(set(fingers)) != 5 or not set(fingers) <= set(S.TACTILE_FINGERS):
        return []
    out = []
    for j, f in enumerate(first):
        col = frames[j::5]
        n_el, n_pac = f.electrodes.shape[0], f.pac.shape[0]
        if (
            set(map(_FINGER, col)) != {f.finger}
            or set(map(len, map(_ELECTRODES, col))) != {n_el}
            or set(map(len, map(_PAC, col))) != {n_pac}
            or f.electrodes.ndim != 1
            or f.pac.ndim != 1
        ):
            return []
        out.append((f.finger, n_el, n_pac))
    return out


def _row_columns(
    rows: Sequence[BioTacRows], rate: float, n_frames: int, ticks: Sequence[int]
) -> list[tuple[str, _Cols]]:
    """Each finger's columns from the frames' rows (``Pending.biotac_rows``), what
    :func:`_regular` and :func:`_columns` give from the frames: a handful of array calls a
    chunk instead of walking ~20 attributes of every frame. [] when the rows do not hold the
    regular case (one stamp of the five fingers a call, one PAC length): the frames decide."""
    k = len(ticks)
    stamps = list(chain.from_iterable(r.stamps for r in rows))
    n = len(stamps)
    if not k or n != k or n_frames != 5 * n or ticks.count(5) != k or _ROW_FINGERS is None:
        return []
    pac_l = list(chain.from_iterable(r.pac for r in rows))
    try:  # (stamps, fingers, samples): one PAC length throughout, else ValueError (np.array
        # of equal-shape arrays is np.stack's result in C; stack expands each in Python)
        pac = np.array(pac_l)
    except ValueError:
        return []
    if pac.ndim != 3 or pac.shape[1] != 5:
        return []
    elec = np.concatenate([r.electrodes for r in rows])
    if elec.ndim != 3 or elec.shape[:2] != (n, 5):
        return []
    i16("electrodes", elec)  # once for the five fingers (biotac_batch: arrays_checked)
    i16("pac", pac)
    ints = np.concatenate([r.values for r in rows])
    if ints.shape != (n, 5, 3):
        return []
    i16("pdc/tdc/tac", ints)
    stamp = np.array(stamps, np.int64)
    pac_start = np.fromiter(chain.from_iterable(r.pac_start for r in rows), np.int64, n)
    rate_col = np.full(n, rate, np.float64)
    out: list[tuple[str, _Cols]] = []
    for j, finger in enumerate(_ROW_FINGERS):
        c: _Cols = {"stamp": stamp, "pdc": ints[:, j, 0], "tdc": ints[:, j, 1]}
        c.update(tac=ints[:, j, 2], pac_start=pac_start, rate=rate_col)
        c.update(electrodes=elec[:, j], pac=pac[:, j])
        out.append((finger, c))
    return out


def encode_biotac(
    enc: BatchEncoder,
    out: _Out,
    frames: list[BioTacFrame],
    ticks: Sequence[int] = (),
    rows: Sequence[BioTacRows] | None = None,
    rate: float | None = None,
) -> None:
    """Per-finger topics, then /rh/tactile: one BiotacAll per biotac() call (``ticks``:
    frames per call), a finger seen twice in one call going to a second message; by
    equal stamps when the calls are not known. ``rows`` (with their PAC ``rate``): the same
    frames as :class:`~graspctl.recording.api.BioTacRows`, whence the columns when regular."""
    by_rows = _row_columns(rows, rate, len(frames), ticks) if rows and rate is not None else []
    if by_rows:
        parts = []
        for finger, cols in by_rows:
            biotac_batch(enc, out, finger, cols, checked=True, arrays_checked=True)
            parts.append((S.TACTILE_FINGERS.index(finger), cols))
        _tactile_ticks(enc, out, parts)
        return
    slots = _regular(frames, ticks)
    if slots:
        parts = []
        for j, (finger, n_el, n_pac) in enumerate(slots):
            cols = _columns(frames[j::5], n_el, n_pac)
            biotac_batch(enc, out, finger, cols, checked=True)
            parts.append((S.TACTILE_FINGERS.index(finger), cols))
        _tactile_ticks(enc, out, parts)
        return
    keys = _tick_keys(frames, ticks)
    groups: dict[tuple[str, int, int], list[int]] = {}
    for i, f in enumerate(frames):
        groups.setdefault((f.finger, f.electrodes.shape[0], f.pac.shape[0]), []).append(i)
    tactile: list[tuple[int, np.ndarray, _Cols]] = []
    for (finger, n_el, n_pac), idx in groups.items():
        cols = _columns([frames[i] for i in idx], n_el, n_pac)
        biotac_batch(enc, out, finger, cols, checked=True)
        if finger in S.TACTILE_FINGERS:
            k = cols["stamp"] if keys is None else keys[idx]
            tactile.append((S.TACTILE_FINGERS.index(finger), k, cols))
    if tactile:
        tactile_all(enc, out, tactile)


def _tactile_shape(n_pac: Sequence[int], n_el: Sequence[int]) -> tuple[int, ...]:
    return (0, 0, 0, *chain.from_iterable(
        (0, 0, n_pac[k], 0, 0, 0, n_el[k]) for k in range(5)))  # fmt: skip


def _fill_slot(a: np.ndarray, s: int, c: _Cols, r: Any = slice(None), sel: Any = None) -> None:
    """Slot ``s`` of BiotacAll rows ``r`` from finger columns ``c`` (rows ``sel`` of them)."""
    p = f"tactiles[{s}]."
    for name in ("pdc", "tac", "tdc"):
        a[p + name][r] = c[name] if sel is None else c[name][sel]
    pac = c["pac"] if sel is None else c["pac"][sel]
    if pac.shape[1]:
        a[p + "pac"][r] = pac
        a[p + "pac0"][r] = pac[:, 0]
        if pac.shape[1] > 1:
            a[p + "pac1"][r] = pac[:, 1]
    if c["electrodes"].shape[1]:
        a[p + "electrodes"][r] = c["electrodes"] if sel is None else c["electrodes"][sel]


def _tactile_ticks(enc: BatchEncoder, out: _Out, parts: list[tuple[int, _Cols]]) -> None:
    """/rh/tactile when every tick has all five fingers (:func:`_regular`): message i is tick
    i, stamped with the latest of its frames."""
    n_pac, n_el = [0] * 5, [0] * 5
    for s, c in parts:
        n_pac[s], n_el[s] = c["pac"].shape[1], c["electrodes"].shape[1]
    stamp = np.max(np.stack([c["stamp"] for _s, c in parts]), axis=0)

    def fill(a: np.ndarray) -> None:
        for s, c in parts:
            _fill_slot(a, s, c)

    enc._batch(out, S.TOPIC_TACTILE, S.BIOTAC_ALL, _tactile_shape(n_pac, n_el), stamp, fill)


def tactile_all(enc: BatchEncoder, out: _Out, parts: list[tuple[int, np.ndarray, _Cols]]) -> None:
    """sr_robot_msgs/BiotacAll on /rh/tactile from per-finger columns: ``parts`` are
    (slot in tactiles[5], message key per frame, that finger's columns); frames with one
    key form one message, stamped with the latest of them. Slots without a frame stay
    zero with empty pac and electrodes (never an invented reading)."""
    uniq, inv = np.unique(np.concatenate([k for _s, k, _c in parts]), return_inverse=True)
    m = uniq.shape[0]
    n_pac = np.zeros((m, 5), np.int64)
    n_el = np.zeros((m, 5), np.int64)
    stamp = np.full(m, -1, np.int64)
    where = []
    pos = 0
    for s, k, c in parts:
        idx = inv[pos : pos + k.shape[0]]
        pos += k.shape[0]
        n_pac[idx, s] = c["pac"].shape[1]
        n_el[idx, s] = c["electrodes"].shape[1]
        np.maximum.at(stamp, idx, c["stamp"])
        where.append(idx)
    shapes, ginv = np.unique(np.concatenate([n_pac, n_el], axis=1), axis=0, return_inverse=True)
    ginv = ginv.reshape(-1)
    for g, row in enumerate(shapes.tolist()):
        msgs = np.flatnonzero(ginv == g)
        rank = np.full(m, -1, np.int64)
        rank[msgs] = np.arange(msgs.shape[0])

        def fill(a: np.ndarray, rank: np.ndarray = rank) -> None:
            for (s, _k, c), idx in zip(parts, where, strict=True):
                r = rank[idx]
                sel = r >= 0
                if sel.any():
                    _fill_slot(a, s, c, r[sel], sel)

        shape = _tactile_shape(row[:5], row[5:])
        enc._batch(out, S.TOPIC_TACTILE, S.BIOTAC_ALL, shape, stamp[msgs], fill)


def biotac_batch(
    enc: BatchEncoder,
    out: _Out,
    finger: str,
    c: _Cols,
    checked: bool = False,
    arrays_checked: bool = False,
) -> None:
    """One finger's topic from its columns; ``checked``: pdc/tac/tdc already checked against
    int16, ``arrays_checked``: the electrodes and PAC too."""
    n_el = c["electrodes"].shape[1]
    n_pac = c["pac"].shape[1]
    fid = S.finger_frame(finger).encode()

    def fill(a: np.ndarray) -> None:
        a["pdc"] = c["pdc"] if checked else i16("pdc", c["pdc"])
        a["tac"] = c["tac"] if checked else i16("tac", c["tac"])
        a["tdc"] = c["tdc"] if checked else i16("tdc", c["tdc"])
        if n_el:
            e = c["electrodes"]
            a["electrodes"] = e if arrays_checked else i16("electrodes", e)
        ps = c["pac_start"]
        a["pac_start.sec"] = ps // _NS
        a["pac_start.nanosec"] = ps % _NS
        a["pac_rate_hz"] = c["rate"]
        if n_pac:
            pac = c["pac"] if arrays_checked else i16("pac", c["pac"])
            a["pac"] = pac
            a["pac0"] = pac[:, 0]
            if n_pac > 1:
                a["pac1"] = pac[:, 1]

    shape = (0, 0, len(fid), 0, 0, 0, 0, 0, n_el, 0, 0, 0, n_pac)
    enc._batch(out, S.biotac_topic(finger), S.BIOTAC, shape, c["stamp"], fill,
               (("header.frame_id", fid),))  # fmt: skip


def _tick_keys(frames: Sequence[BioTacFrame], ticks: Sequence[int]) -> np.ndarray | None:
    """Message key per frame for /rh/tactile: the biotac() call it came in (times 64, plus
    how often its finger was already seen in that call); None when ``ticks`` does not
    account for the frames (callers then key by stamp)."""
    if sum(ticks) != len(frames) or not ticks:
        return None
    keys: list[int] = []
    i = 0
    for t, n in enumerate(ticks):
        base = t * 64
        if n <= 5 and len({f.finger for f in frames[i : i + n]}) == n:
            keys.extend([base] * n)
        else:
            seen: dict[str, int] = {}
            for f in frames[i : i + n]:
                d = seen.get(f.finger, 0)
                seen[f.finger] = d + 1
                keys.append(base + min(d, 63))
        i += n
    return np.array(keys, dtype=np.int64)


# --------------------------------------------------------------------------------- FSR ---


def encode_fsr(
    enc: BatchEncoder,
    out: _Out,
    items: list[tuple[FsrFrame, FsrForces | None]],
    convert: Callable[[FsrFrame], FsrForces] | None = None,
) -> None:
    """/fsr from (frame, forces) pairs; ``convert`` (the recorder's deferred converter) gives
    the forces of the frames that came without them."""
    # Fast path: every frame has the first frame's pads (in any order) and forces for all
    # of them or none (or a converter for the rest); itemgetter pulls the values in C.
    # Otherwise group by pad set.
    names = tuple(items[0][0].counts)
    n, m = len(names), len(items)
    frs, fos = zip(*items, strict=True)
    n_f = m - _nones(fos)
    try:
        rows = list(map(_COUNTS, frs))
        if not n or set(map(len, rows)) != {n}:
            raise KeyError
        if convert is not None and n_f < m:
            f64 = table(rows, names, np.float64)
            # the log's int64 counts from the floats when exact (fromiter truncates alike)
            ok = bool(np.isfinite(f64).all() and (np.abs(f64) < 2.0**53).all())
            counts = f64.astype(np.int64) if ok else table(rows, names, np.int64)
            forces: np.ndarray | None = _deferred(convert, frs, fos, names, f64, enc.fsr_memo)
        else:
            counts = table(rows, names, np.int64)
            if n_f not in (0, m):
                raise KeyError
            forces = table([fo.force_n for fo in fos], names, np.float64) if n_f else None
    except KeyError:
        if convert is not None:
            items = [(fr, convert(fr) if fo is None else fo) for fr, fo in items]
        groups: dict[tuple[Any, ...], list[tuple[FsrFrame, FsrForces | None]]] = {}
        for fr, fo in items:
            key = (tuple(fr.counts), None if fo is None else tuple(sorted(fo.force_n)))
            groups.setdefault(key, []).append((fr, fo))
        if len(groups) > 1 or len(items) == 1:
            for its in groups.values():
                _fsr_group(enc, out, its)
            return
        _fsr_group(enc, out, items)
        return
    stamps = np.fromiter(map(_STAMP, frs), np.int64, m)
    fsr_batch_arrays(enc, out, names, stamps, counts, forces)


class _BlockFrames(Sequence[FsrFrame]):
    """The frames of readings given as rows, each made when asked for (``_deferred`` asks
    for one per distinct reading)."""

    def __init__(self, stamps: list[int], rows: list[list[int]], pads: tuple[str, ...]) -> None:
        self._stamps, self._rows, self._pads = stamps, rows, pads

    def __len__(self) -> int:
        return len(self._stamps)

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        # frozen_new: the frame without its __init__ (one per distinct reading of a trial)
        counts = dict(zip(self._pads, self._rows[i], strict=True))
        return frozen_new(FsrFrame, {"stamp_ns": self._stamps[i], "counts": counts})


def encode_fsr_blocks(
    enc: BatchEncoder,
    out: _Out,
    runs: list[FsrRun],
    convert: Callable[[FsrFrame], FsrForces] | None = None,
) -> None:
    """/fsr from readings given as runs of rows (``Pending.fsr_blocks``: stamps, counts, pads
    and the forces of the run's last reading): :func:`encode_fsr`'s records for the same
    readings as frames, through its fast path without a frame or a dict per reading."""
    pads = runs[0][2]
    if convert is None or not pads or len(set(map(_PADS_OF, runs))) != 1:
        items: list[tuple[FsrFrame, FsrForces | None]] = []
        for st, rows, pd, fo in runs:
            fs = _BlockFrames(st, rows, pd)
            items.extend((fs[k], fo if k == len(st) - 1 else None) for k in range(len(st)))
        encode_fsr(enc, out, items, convert)
        return
    stamps: list[int] = []
    counts_l: list[list[int]] = []
    given: list[FsrForces | None] = []
    for st, rows, _pd, fo in runs:
        stamps += st
        counts_l += rows
        given += [None] * (len(st) - 1)
        given.append(fo)
    m, n = len(counts_l), len(pads)
    # the rows' ints pulled in C (np.array of a nested list takes ~4x as long)
    counts = np.fromiter(chain.from_iterable(counts_l), np.int64, m * n).reshape(m, n)
    if not _nones(given):  # every reading came with its forces: encode_fsr's other branch
        forces = table([fo.force_n for fo in given], pads, np.float64)  # type: ignore[union-attr]
    else:
        frames = _BlockFrames(stamps, counts_l, pads)
        forces = _deferred(convert, frames, given, pads, counts, enc.fsr_memo)
    fsr_batch_arrays(enc, out, pads, np.array(stamps, np.int64), counts, forces)


def _deferred(
    convert: Callable[[FsrFrame], FsrForces],
    frames: Sequence[FsrFrame],
    given: Sequence[FsrForces | None],
    names: tuple[str, ...],
    counts: np.ndarray,
    memo: dict[tuple[Any, ...], dict[Any, tuple[float, ...]]],
) -> np.ndarray:
    """(m, pads) newtons: the given forces where given, else ``convert``'s, called once per
    distinct reading of the log (``counts``, int64 or float64, compared exactly: see
    :func:`reading_keys`; ``memo`` keeps the log's conversions, per pad names and key form). A
    trial repeats its readings (a bottle trial: 624 distinct in 8115 frames) and a calibration
    is a pure function of the counts (defer_fsr_forces' contract): ~4 us a frame saved. The
    chunk's distinct readings are looked up in one map() (~3,000 a bottle trial), only the
    new ones one by one. KeyError (the general path) if a conversion lacks a pad."""
    keys, form = reading_keys(counts)
    uniq, first, inv = np.unique(keys, return_index=True, return_inverse=True)
    known = memo.get((names, form))
    if known is None or len(known) > 100_000:  # bounded: a noisy real rig seldom repeats
        known = memo[(names, form)] = {}
    ukeys = uniq.tolist()
    done = list(map(known.get, ukeys))
    if None in done:
        pick = itemgetter(*names) if len(names) > 1 else lambda f: (f[names[0]],)
        for j, i in enumerate(first.tolist()):
            if done[j] is None:
                done[j] = known[ukeys[j]] = pick(convert(frames[i]).force_n)
    forces: np.ndarray = np.array(done, np.float64).reshape(-1, len(names))[inv.reshape(-1)]
    have = np.flatnonzero(np.fromiter(map(is_not, given, repeat(None)), bool, len(given)))
    if have.shape[0]:
        kept = [given[i].force_n for i in have.tolist()]  # type: ignore[union-attr]
        forces[have] = table(kept, names, np.float64)
    return forces


def reading_keys(counts: np.ndarray) -> tuple[np.ndarray, Any]:
    """One key per row of ``counts`` (m, pads), equal exactly where the rows are, and the
    keys' form (part of a memo key: keys of different forms never meet). Integer counts
    that fit (non-negative, ``pads`` x their bit length <= 62 bits: 12-bit ADC counts of 5
    pads take 60) are packed into one int64, whose np.unique is ~5x that of the rows' bytes
    as 40-byte voids; anything else is compared by its float64 bytes."""
    m, n = counts.shape
    if m and n and counts.dtype.kind in "iu":
        lo, hi = int(counts.min()), int(counts.max())
        bits = max(hi.bit_length(), 1)
        if lo >= 0 and bits * n <= 62:
            shifts = np.arange(n, dtype=np.int64) * bits
            packed: np.ndarray = (counts.astype(np.int64, copy=False) << shifts).sum(axis=1)
            return packed, bits
    f64 = np.ascontiguousarray(counts, dtype=np.float64)
    return f64.view(np.dtype((np.void, 8 * n))).reshape(-1), "f8"


def _fsr_group(
    enc: BatchEncoder, out: _Out, items: list[tuple[FsrFrame, FsrForces | None]]
) -> None:
    names = tuple(items[0][0].counts)
    m = len(items)
    counts = np.array(
        [tuple(fr.counts[k] for k in names) for fr, _ in items], dtype=np.int64
    ).reshape(m, len(names))
    forces = None
    if items[0][1] is not None:
        forces = np.array(
            [tuple(fo.force_n.get(k, math.nan) for k in names) for _, fo in items],  # type: ignore[union-attr]
            dtype=np.float64,
        ).reshape(m, len(names))
    stamps = np.fromiter((fr.stamp_ns for fr, _ in items), np.int64, m)
    fsr_batch_arrays(enc, out, names, stamps, counts, forces)


def fsr_batch_arrays(
    enc: BatchEncoder,
    out: _Out,
    names: tuple[str, ...],
    stamps: np.ndarray,
    counts: np.ndarray,
    force: np.ndarray | None,
) -> None:
    e_names = [k.encode() for k in names]
    nf = len(names) if force is not None else 0

    def fill(a: np.ndarray) -> None:
        if names:
            a["counts"] = counts
        if nf:
            a["force_n"] = force

    shape = (0, 0, 0, tuple(len(e) for e in e_names), len(names), nf)
    consts = tuple((f"finger#{k}", e) for k, e in enumerate(e_names))
    enc._batch(out, S.TOPIC_FSR, S.FSR, shape, stamps, fill, consts)
