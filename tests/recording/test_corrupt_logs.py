"""Corrupt and crafted logs (issue 12): each read in a child process under a memory and time
limit (tests/recording/bounded.py); lengths and counts are checked before anything is
allocated, bad chunks are skipped with a warning naming them and counted, never used, and
``recover`` keeps every good chunk. Plus a hypothesis fuzz of the reader and recover."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.recording import bounded as B

HERE = Path(__file__).resolve().parent
CLEAN = B.read_everything(B.GOLDEN)


def _run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(HERE.parent.parent)}
    return subprocess.run(
        [sys.executable, str(HERE / "bounded.py"), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def _check(path: Path) -> dict[str, Any]:
    p = _run("check", str(path))
    assert p.returncode == 0, p.stderr[-3000:]  # a traceback, MemoryError or timeout
    rep: dict[str, Any] = json.loads(p.stdout)
    return rep


def _chunk_topics() -> list[dict[str, Any]]:
    c = B.ContainerReader(B.GOLDEN)
    out = []
    for ref in c.chunks:
        data = c.chunk_data(ref)
        assert data is not None
        out.append({c.channels[ch].topic: v for ch, v in B.walk_messages(data).items()})
    c.close()
    return out


CHUNKS = _chunk_topics()


def _without_chunk(k: int) -> dict[str, int]:
    """The golden log's message counts with chunk ``k`` left out."""
    counts = dict(CLEAN["digest"]["counts"])
    for topic, (times, _o, _n) in CHUNKS[k].items():
        counts[topic] -= len(times)
    return {t: n for t, n in counts.items() if n}


def _assert_skipped_one_chunk(rep: dict[str, Any], k: int) -> None:
    """Read and recover both skipped exactly chunk ``k``, said so, and kept the rest."""
    r = rep["read"]
    assert "digest" in r, r
    assert r["bad_chunks"] == 1
    assert any("chunk at byte" in w and "skipped" in w for w in r["warnings"]), r["warnings"]
    assert rep["recover"]["bad_chunks"] == 1
    assert rep["recover"]["chunks"] == len(CHUNKS) - 1
    rec = rep["recovered"]
    assert rec["bad_chunks"] == 0 and rec["warnings"] == []
    assert rec["digest"]["counts"] == _without_chunk(k)
    assert rec["digest"]["metadata"] == CLEAN["digest"]["metadata"]


def _first(topic: str, k: int) -> int:
    return int(CHUNKS[k][topic][1][0])


@pytest.mark.parametrize("fix_crc", [True, False], ids=["crc-recomputed", "crc-stale"])
def test_message_length_of_128_mb(tmp_path: Path, fix_crc: bool) -> None:
    def mutate(k: int, raw: bytearray, info: dict[str, Any]) -> None:
        if k == 2:
            at = _first("/rh/tactile/ff", 2)
            raw[at + 1 : at + 9] = (128 << 20).to_bytes(8, "little")

    p = tmp_path / "len.mcap"
    B.rewrite_chunks(B.GOLDEN, p, mutate, fix_crc)
    _assert_skipped_one_chunk(_check(p), 2)


@pytest.mark.parametrize("field", ["finger#n", "counts#n", "force_n#n"])
@pytest.mark.parametrize("fix_crc", [True, False], ids=["crc-recomputed", "crc-stale"])
def test_cdr_count_of_4g_in_an_fsr_message(tmp_path: Path, field: str, fix_crc: bool) -> None:
    def mutate(k: int, raw: bytearray, info: dict[str, Any]) -> None:
        if k == 1:
            at = B.field_offset(bytes(raw), _first("/fsr", 1), "/fsr", field)
            raw[at : at + 4] = (2**32 - 1).to_bytes(4, "little")

    p = tmp_path / "count.mcap"
    B.rewrite_chunks(B.GOLDEN, p, mutate, fix_crc)
    rep = _check(p)
    if not fix_crc:
        _assert_skipped_one_chunk(rep, 1)
    else:  # checksums hold: the records are what they say, and do not decode
        r = rep["read"]
        assert r["bad_chunks"] == 1 and any("does not decode" in w for w in r["warnings"])
        assert r["digest"]["counts"] == CLEAN["digest"]["counts"]  # the statistics


@pytest.mark.parametrize(
    "target", ["chunk_length", "message_index_length", "metadata_length", "summary_start"]
)
@pytest.mark.parametrize("fix_crc", [True, False], ids=["crc-recomputed", "crc-stale"])
def test_index_lengths_of_1_tib(tmp_path: Path, target: str, fix_crc: bool) -> None:
    d = bytearray(B.GOLDEN.read_bytes())
    start, recs = B.summary_records(bytes(d))
    tib = (1 << 40).to_bytes(8, "little")
    if target == "summary_start":
        foot = len(d) - 8 - 29
        d[foot + 9 : foot + 17] = tib
    else:
        op_want = 0x0D if target == "metadata_length" else 0x08
        op, pos, _ln = next(r for r in recs if r[0] == op_want)
        body = pos + 9
        if target == "chunk_length":
            at = body + 24
        elif target == "metadata_length":
            at = body + 8
        else:
            maplen = int.from_bytes(d[body + 32 : body + 36], "little")
            at = body + 36 + maplen
        d[at : at + 8] = tib
    if fix_crc:
        B.fix_footer_crc(d)
    p = tmp_path / "tib.mcap"
    p.write_bytes(bytes(d))
    rep = _check(p)
    r = rep["read"]
    # the summary cannot be trusted: the data section is scanned, every chunk kept
    assert r["bad_chunks"] == 0 and r["warnings"], r
    assert r["digest"] | {"time_range": None} == CLEAN["digest"] | {"time_range": None}
    assert rep["recovered"]["digest"]["counts"] == CLEAN["digest"]["counts"]


def test_one_flipped_byte_inside_a_chunk_warns_counts_and_never_changes_results(
    tmp_path: Path,
) -> None:
    """Every 23rd byte of chunk 3's record (header fields and compressed data): the chunk is
    skipped with a warning and counted, or (zstd bits that do not matter) read identically."""
    c = B.ContainerReader(B.GOLDEN)
    ref = c.chunks[3]
    c.close()
    data = B.GOLDEN.read_bytes()
    p = tmp_path / "flip.mcap"
    skipped = 0
    for i in [
        *range(ref.offset, ref.offset + 60),
        *range(ref.offset + 60, ref.offset + ref.length, 23),
    ]:
        d = bytearray(data)
        d[i] ^= 0x10
        p.write_bytes(bytes(d))
        r = B.read_everything(p)  # in-process: quick; the bounded runs are above
        if r["bad_chunks"]:
            assert r["bad_chunks"] == 1
            assert any(f"chunk at byte {ref.offset}" in w for w in r["warnings"]), r["warnings"]
            got = r["digest"]["fsr"][0]
            assert got != CLEAN["digest"]["fsr"][0]  # that chunk's FSR frames are gone
            skipped += 1
        else:
            assert r["digest"] == CLEAN["digest"], f"byte {i}: a silent different result"
    assert skipped > 0.9 * (60 + (ref.length - 60) // 23)


def test_a_flipped_byte_in_the_metadata_is_a_warning(tmp_path: Path) -> None:
    d = bytearray(B.GOLDEN.read_bytes())
    d[d.find(b"golden-bottle")] ^= 0x01
    p = tmp_path / "m.mcap"
    p.write_bytes(bytes(d))
    r = B.read_everything(p)
    assert any("data section fails its CRC" in w for w in r["warnings"])


def test_truncated_everywhere_in_the_last_chunk_keeps_the_chunks_before(tmp_path: Path) -> None:
    c = B.ContainerReader(B.GOLDEN)
    last = c.chunks[-1]
    c.close()
    data = B.GOLDEN.read_bytes()
    p = tmp_path / "cut.mcap"
    for cut in range(last.offset, last.offset + last.length, 97):
        p.write_bytes(data[:cut])
        r = B.read_everything(p)
        assert r["truncated"] and r["bad_chunks"] == 0
        assert r["digest"]["counts"] == _without_chunk(len(CHUNKS) - 1)


@pytest.mark.parametrize("mode", ["random", "crafted"])
def test_fuzz_reader_and_recover_bounded(mode: str) -> None:
    """Hypothesis, in a child under RLIMIT_AS (+300 MB) and a per-case timer: random damage
    (bit flips, 8-byte length-like fields anywhere, truncation) never crashes, hangs or
    blows up, and never reads differently without a warning; crafted lengths and counts
    inside chunks whose checksums hold never crash either; recover's output always reads
    clean."""
    n = "60" if os.environ.get("CI") else "25"
    p = _run("fuzz", mode, n, "12", timeout=600)
    assert p.returncode == 0 and "ok" in p.stdout, (p.stdout + p.stderr)[-4000:]


def test_analyze_names_the_chunk_it_skipped(tmp_path: Path) -> None:
    """`analyze` reports the reader's warning for a chunk with a bad CRC (found during the
    reads, after the log was opened) and counts it in --json."""
    from typer.testing import CliRunner

    from graspctl.cli import app

    c = B.ContainerReader(B.GOLDEN)
    ref = c.chunks[3]
    c.close()
    d = bytearray(B.GOLDEN.read_bytes())
    d[ref.offset + ref.length - 5] ^= 0x10  # inside the compressed data
    p = tmp_path / "flip.mcap"
    p.write_bytes(bytes(d))
    r = CliRunner().invoke(app, ["analyze", str(p), "--json"])
    doc = json.loads(r.stdout[r.stdout.index("{") :])
    entry = doc["logs"][0]
    assert entry["bad_chunks_skipped"] == 1
    assert any(f"chunk at byte {ref.offset}" in w for w in entry["warnings"]), entry["warnings"]
