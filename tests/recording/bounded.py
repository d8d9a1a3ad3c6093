"""Read a (possibly corrupt) log completely, and recover it, inside a memory and time limit.

Run as a child process by the corruption tests, so a case that would allocate gigabytes or
hang fails the test instead of the machine: ``RLIMIT_AS`` caps the address space at what the
interpreter already uses plus ``--mem-mb``; ``setitimer`` bounds each case's wall time.

    python tests/recording/bounded.py check FILE            # one file -> a JSON report
    python tests/recording/bounded.py fuzz MODE N SEED      # hypothesis cases, exit 1 on a bad one

Also imported by the tests for the mutation helpers.
"""

from __future__ import annotations

import hashlib
import json
import resource
import signal
import sys
import tempfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent))  # the repo, when run as a script

from graspctl.errors import RecordingError  # noqa: E402
from graspctl.recording import schemas as S  # noqa: E402
from graspctl.recording.cdr import read_shape, record_dtype  # noqa: E402
from graspctl.recording.container import (  # noqa: E402
    ChunkRef,
    ContainerReader,
    ContainerWriter,
    chunk_record,
    walk_messages,
)
from graspctl.recording.reader import open_log  # noqa: E402
from graspctl.recording.recover import recover  # noqa: E402

GOLDEN = HERE / "golden" / "trial.mcap"


# ---------------------------------------------------------------------------- limits ---


def limit(mem_mb: int) -> None:
    """Cap the address space at the current size + ``mem_mb`` MiB."""
    with open("/proc/self/status") as f:
        vm = next(int(line.split()[1]) for line in f if line.startswith("VmSize:")) * 1024
    cap = vm + mem_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))


class CaseTimeout(Exception):
    pass


def _alarm(_sig: int, _frame: object) -> None:
    raise CaseTimeout("case ran past its time limit")


def bounded(fn: Callable[[], Any], seconds: float) -> Any:
    signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        return fn()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)


# ---------------------------------------------------------------------------- reading ---


def _h(*arrays: np.ndarray) -> str:
    m = hashlib.sha1()
    for a in arrays:
        m.update(np.ascontiguousarray(a).tobytes())
        m.update(str(a.shape).encode())
    return m.hexdigest()[:16]


def read_everything(path: Path) -> dict[str, Any]:
    """Every typed read, digested; RecordingError passes through. Warnings and the bad-chunk
    count are read last (chunks are checked as they are read)."""
    with open_log(path) as log:
        fingers = log.biotac_fingers()
        log.preload(log.topics())
        out: dict[str, Any] = {"fingers": fingers}
        for f in fingers:
            b = log.biotac(f)
            out[f"biotac/{f}"] = _h(b.stamp_ns, b.pdc, b.tdc, b.tac, b.electrodes, b.pac)
        fs = log.fsr()
        out["fsr"] = [_h(fs.stamp_ns, fs.counts, fs.force_n), list(fs.fingers)]
        a = log.arm()
        out["arm"] = _h(a.stamp_ns, a.height_m, a.velocity_mps)
        j = log.joints()
        out["joints"] = [_h(j.stamp_ns, j.position, j.effort), list(j.names)]
        t = log.truth()
        out["truth"] = None if t is None else _h(t.stamp_ns, t.normal_force_n, t.object_pos_m)
        out["events"] = [[e.stamp_ns, e.kind, e.finger] for e in log.events()]
        out["states"] = hashlib.sha1(
            json.dumps(log.controller_states(), sort_keys=True, default=str).encode()
        ).hexdigest()[:16]
        out["baseline"] = json.dumps(log.baseline(), sort_keys=True, default=str)[:64]
        out["metadata"] = json.dumps(log.metadata, sort_keys=True, default=str)
        out["outcome"] = json.dumps(log.outcome, sort_keys=True, default=str)
        out["counts"] = log.message_counts()
        out["time_range"] = list(log.time_range_ns)
        return {
            "digest": out,
            "warnings": list(log.warnings),
            "bad_chunks": log.bad_chunks,
            "truncated": log.truncated,
        }


def check(path: Path) -> dict[str, Any]:
    """Read ``path`` and recover it; the report says what each step gave."""
    rep: dict[str, Any] = {}
    try:
        rep["read"] = read_everything(path)
    except RecordingError as e:
        rep["read"] = {"error": str(e)}
    with tempfile.TemporaryDirectory() as d:
        dst = Path(d) / "recovered.mcap"
        try:
            info = recover(path, dst)
            rep["recover"] = {k: info[k] for k in ("chunks", "messages", "bad_chunks")}
            rep["recovered"] = read_everything(dst)
        except RecordingError as e:
            rep["recover"] = {"error": str(e)}
    return rep


# --------------------------------------------------------------------------- mutating ---


def rewrite_chunks(
    src: Path, dst: Path, mutate: Callable[[int, bytearray, dict[str, Any]], None], fix_crc: bool
) -> None:
    """Copy ``src`` to ``dst`` with each chunk's uncompressed records passed through
    ``mutate(k, records, info)`` (info: topic -> (times, offsets) in that chunk) and
    recompressed; with ``fix_crc`` the chunk CRC (and the data section CRC) are recomputed,
    i.e. a crafted file whose checksums hold."""
    import zstandard

    c = ContainerReader(src)
    with open(dst, "wb") as f:
        w = ContainerWriter(f, "", "test")
        for ch in sorted(c.channels.values(), key=lambda x: x.id):
            w.add_schema(ch.id, ch.schema_name, ch.schema_encoding, ch.schema_data)
            w.add_channel(ch.id, ch.id, ch.topic, ch.message_encoding)
        for name, m in c.metadata.items():
            w.add_metadata(name, m)
        for k, ref in enumerate(c.chunks):
            raw0 = c.chunk_data(ref)
            assert raw0 is not None
            walked = walk_messages(raw0)
            index = {ch: (t, o) for ch, (t, o, _n) in walked.items()}
            info = {c.channels[ch].topic: v for ch, v in index.items()}
            raw = bytearray(raw0)
            mutate(k, raw, info)
            data = zstandard.ZstdCompressor(level=1).compress(bytes(raw))
            rec = bytearray(chunk_record(ref.start_ns, ref.end_ns, bytes(raw), "zstd", data))
            if not fix_crc:  # keep the CRC of the records as they were
                rec[9 + 24 : 9 + 28] = zlib.crc32(raw0).to_bytes(4, "little")
            new = ChunkRef(0, len(rec), ref.start_ns, ref.end_ns, "zstd", len(raw), len(data), {})
            w.add_raw_chunk(bytes(rec), new, index)
        w.finish()
    c.close()


def field_offset(raw: bytes, at: int, topic: str, name: str) -> int:
    """Offset in ``raw`` of field ``name`` of the message record at ``at`` on ``topic``."""
    slots = S.slots(_schema_of(topic))
    shape = read_shape(slots, raw[at + 31 :])
    dt = record_dtype(slots, shape)
    fields = dt.fields
    assert fields is not None
    return at + int(fields[name][1])


def _schema_of(topic: str) -> str:
    if topic.startswith(S.TOPIC_BIOTAC_PREFIX):
        return S.BIOTAC
    return {S.TOPIC_FSR: S.FSR, S.TOPIC_JOINTS: S.JOINT_STATE, S.TOPIC_ARM_STATE: S.ARM_STATE}[
        topic
    ]


def summary_records(data: bytes) -> tuple[int, list[tuple[int, int, int]]]:
    """(summary start, [(opcode, record offset, length)]) of a complete file."""
    foot = len(data) - 8 - 29
    start, offs = int.from_bytes(data[foot + 9 : foot + 17], "little"), []
    pos = start
    while pos < foot:
        op, ln = data[pos], int.from_bytes(data[pos + 1 : pos + 9], "little")
        offs.append((op, pos, ln))
        pos += 9 + ln
    return start, offs


def fix_footer_crc(data: bytearray) -> None:
    foot = len(data) - 8 - 29
    start = int.from_bytes(data[foot + 9 : foot + 17], "little")
    crc = zlib.crc32(bytes(data[foot : foot + 25]), zlib.crc32(bytes(data[start:foot])))
    data[foot + 25 : foot + 29] = crc.to_bytes(4, "little")


# ------------------------------------------------------------------------------- fuzz ---


def fuzz(mode: str, n: int, seed: int) -> None:
    """Hypothesis cases against the golden trial: 'random' byte damage and truncation of the
    file (never a silent wrong result), 'crafted' huge lengths and counts inside chunks with
    checksums that hold (no crash, no blow-up)."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import seed as hseed
    from hypothesis import strategies as st

    original = GOLDEN.read_bytes()
    clean = read_everything(GOLDEN)["digest"]
    tmp = Path(tempfile.mkdtemp())
    big = st.sampled_from([0, 1, 7, 2**16, 2**31 - 1, 2**31, 2**32 - 1, 2**40, 2**63, 2**64 - 1])

    def one(path: Path) -> None:
        rep = bounded(lambda: check(path), 20.0)
        r = rep["read"]
        if "digest" in r and not r["warnings"] and r["bad_chunks"] == 0:
            assert r["digest"] == clean, "a damaged log read differently without a warning"
        rec = rep.get("recovered")
        if rec is not None:
            assert rec["bad_chunks"] == 0 and rec["warnings"] == [], rec["warnings"]
            assert sum(rec["digest"]["counts"].values()) <= sum(clean["counts"].values())

    cfg = settings(
        max_examples=n, deadline=None, database=None, derandomize=False,
        suppress_health_check=list(HealthCheck),
    )  # fmt: skip

    @hseed(seed)
    @cfg
    @given(
        flips=st.lists(
            st.tuples(st.integers(0, len(original) - 1), st.integers(1, 255)), max_size=4
        ),
        cut=st.one_of(st.none(), st.integers(0, len(original))),
        field=st.one_of(st.none(), st.tuples(st.integers(0, len(original) - 9), big)),
    )
    def random_damage(
        flips: list[tuple[int, int]], cut: int | None, field: tuple[int, int] | None
    ) -> None:
        d = bytearray(original)
        for at, x in flips:
            d[at] ^= x
        if field is not None:  # an 8-byte length-like field anywhere
            d[field[0] : field[0] + 8] = field[1].to_bytes(8, "little")
        if cut is not None:
            del d[cut:]
        p = tmp / "r.mcap"
        p.write_bytes(bytes(d))
        one(p)

    @hseed(seed)
    @cfg
    @given(
        chunk=st.integers(0, 4),
        topic=st.sampled_from([S.TOPIC_FSR, "/rh/tactile/ff", S.TOPIC_JOINTS, S.TOPIC_ARM_STATE]),
        msg=st.integers(0, 3),
        where=st.integers(0, 400),
        width=st.sampled_from([4, 8]),
        value=big,
    )
    def crafted(chunk: int, topic: str, msg: int, where: int, width: int, value: int) -> None:
        def mutate(k: int, raw: bytearray, info: dict[str, Any]) -> None:
            if k != chunk or topic not in info:
                return
            offs = info[topic][1]
            at = int(offs[min(msg, len(offs) - 1)])
            end = at + 9 + int.from_bytes(raw[at + 1 : at + 9], "little")
            pos = min(at + 1 + where - where % 4, end - width)  # aligned, inside the record
            raw[pos : pos + width] = (value % 2 ** (8 * width)).to_bytes(width, "little")

        p = tmp / "c.mcap"
        rewrite_chunks(GOLDEN, p, mutate, fix_crc=True)
        bounded(lambda: check(p), 20.0)

    {"random": random_damage, "crafted": crafted}[mode]()


def main() -> None:
    mem_mb = 300
    if sys.argv[1] == "check":
        limit(mem_mb)
        rep = bounded(lambda: check(Path(sys.argv[2])), 30.0)
        print(json.dumps(rep))
    else:
        limit(mem_mb)
        fuzz(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
        print("ok")


if __name__ == "__main__":
    main()
