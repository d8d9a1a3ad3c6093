"""Hostile profile files (issue 12, item 4): each is one ProfileError line, in bounded time and
memory, through the loader, `profiles validate` and `grasp --object/--rig`.

Named regressions of what a hostile test of the old loader found: binary garbage (a
UnicodeDecodeError traceback), a 20,000-digit integer and 5,000-deep nesting (tracebacks), a YAML
alias bomb (hung past 1 GB), ``--object /dev/zero`` (read until MemoryError at 2.4 GB).
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
from profile_limits import bounded
from typer.testing import CliRunner

from graspctl.cli import app
from graspctl.errors import ProfileError
from graspctl.profiles import PROFILES_DIR, load_object, load_profile_file, load_rig

SIM_YAML = (PROFILES_DIR / "rigs" / "sim.yaml").read_text()


def _bomb(levels: int = 9, fan: int = 10) -> str:
    lines = ["l0: &l0 [" + ", ".join(["lol"] * fan) + "]"]
    for i in range(1, levels):
        lines.append(f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * fan) + "]")
    return "\n".join(lines) + "\n"


HOSTILE: dict[str, tuple[bytes, str]] = {
    "binary": (bytes(range(256)) * 16, "not UTF-8 text (byte 128 is 0x80)"),
    "nul_char": (b"schema_version: 1\nname: a\x00b\n", "not valid YAML: character"),
    "bigint": (b"schema_version: " + b"9" * 20_000 + b"\n", "a number of 20000 characters"),
    "bigint_in_rig": (
        SIM_YAML.replace("samples: 50", "samples: " + "7" * 20_000).encode(),
        "a number of 20000 characters",
    ),
    "deep_flow": (b"a: " + b"[" * 5000 + b"]" * 5000 + b"\n", "nest"),
    "deep_block": (b"- " * 5000 + b"x\n", "nested deeper than 32 levels"),
    "alias_bomb": (_bomb().encode(), "more than 20000 values"),
    "recursive_alias": (b"a: &a [1, *a]\n", "an alias refers to its own anchor"),
    "too_many_aliases": (
        b"a: &a 1\nb: [" + b", ".join([b"*a"] * 300) + b"]\n",
        "more than 200 aliases",
    ),
    "long_list": (b"a: [" + b"1, " * 25_000 + b"1]\n", "more than 20000 values"),
    "duplicate_key": (
        SIM_YAML.replace("settle_s: 0.5", "settle_s: 0.5\n  tick_hz: 1").encode(),
        "duplicate key 'tick_hz'",
    ),  # fmt: skip
    "python_tag": (
        b"name: !!python/object/apply:os.system [echo hi]\n",
        "could not determine a constructor",
    ),  # fmt: skip
    "two_documents": (b"a: 1\n---\nb: 2\n", "but found another document"),
    "empty": (b"", "expected a mapping, got nothing"),
    "a_list": (b"- 1\n- 2\n", "expected a mapping, got list"),
    "oversize": (b"# " + b"x" * 300_000 + b"\n", "bytes; at most 262144 are read"),
    "unhashable_key": (b"? [a, b]\n: 1\n", "found unhashable key"),
}


def _one_line(err: ProfileError, path: Path) -> str:
    lines = str(err).splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(str(path))
    return lines[0]


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_file_is_one_line(tmp_path: Path, case: str) -> None:
    """(load_rig and load_object read files the same way: see the CLI tests below.)"""
    content, says = HOSTILE[case]
    p = tmp_path / f"{case}.yaml"
    p.write_bytes(content)
    with bounded(seconds=60, megabytes=64), pytest.raises(ProfileError) as e:
        load_profile_file(p)
    assert says in _one_line(e.value, p)


def test_a_float_too_big_for_a_double_is_infinite_and_refused(tmp_path: Path) -> None:
    p = tmp_path / "huge.yaml"
    p.write_text(SIM_YAML.replace("settle_s: 0.5", "settle_s: 1e999"))
    with pytest.raises(ProfileError) as e:
        load_rig(str(p))
    assert _one_line(e.value, p).endswith(
        "control.settle_s: inf is not allowed; give a finite number; allowed [0, 60]"
    )


def test_dev_zero_is_refused_before_reading() -> None:
    with bounded(seconds=30, megabytes=8), pytest.raises(ProfileError) as e:
        load_object("/dev/zero")
    assert _one_line(e.value, Path("/dev/zero")).endswith(
        "not a regular file (a device, pipe or socket)"
    )


def test_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    with bounded(seconds=30), pytest.raises(ProfileError, match="not a regular file"):
        load_rig(str(fifo))


def test_a_folder_and_odd_paths(tmp_path: Path) -> None:
    (tmp_path / "d.yaml").mkdir()
    with pytest.raises(ProfileError, match="is a folder"):
        load_object(str(tmp_path / "d.yaml"))
    with pytest.raises(ProfileError, match="holds a NUL byte"):
        load_object(str(tmp_path / "a\x00b.yaml"))
    with pytest.raises(ProfileError, match="cannot be used as a name"):
        load_object("a\x00b")
    with pytest.raises(ProfileError, match="cannot read"):
        load_object(str(tmp_path / ("x" * 300 + ".yaml")))
    unreadable = tmp_path / "secret.yaml"
    unreadable.write_text("a: 1\n")
    unreadable.chmod(0)
    if os.geteuid() != 0:  # root reads anything
        with pytest.raises(ProfileError, match="cannot read: Permission denied"):
            load_object(str(unreadable))


def test_a_file_growing_past_the_cap_after_the_size_check_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import graspctl.yamlfile as yf

    p = tmp_path / "grows.yaml"
    p.write_bytes(b"a: 1\n" * 100)
    real_fstat = os.fstat

    def small_fstat(fd: int) -> os.stat_result:  # the size of the file as opened: 10 bytes
        st = real_fstat(fd)
        return os.stat_result((st.st_mode, *st[1:6], 10, *st[7:]))

    monkeypatch.setattr(os, "fstat", small_fstat)
    with pytest.raises(ProfileError, match="more than 100 bytes"):
        yf.read_text(p, max_bytes=100)


runner = CliRunner()


@pytest.mark.parametrize("case", ["binary", "bigint", "deep_flow", "alias_bomb", "oversize"])
def test_validate_and_grasp_print_one_line(tmp_path: Path, case: str) -> None:
    p = tmp_path / f"{case}.yaml"
    p.write_bytes(HOSTILE[case][0])
    for args in (
        ["profiles", "validate", str(p)],
        ["grasp", "--object", str(p), "--no-log", "-q"],
        ["grasp", "--rig", str(p), "--no-log", "-q"],
    ):
        with bounded(seconds=120, megabytes=None):  # memory: the subprocess test below
            r = runner.invoke(app, args)
        assert r.exit_code == 2, (args, r.output)
        lines = r.output.strip().splitlines()
        assert lines == [f"error: {lines[0][7:]}"] and lines[0].startswith(f"error: {p}: "), lines
        assert HOSTILE[case][1] in lines[0]


def test_grasp_object_dev_zero_is_one_line() -> None:
    with bounded(seconds=120, megabytes=None):
        r = runner.invoke(app, ["grasp", "--object", "/dev/zero", "--no-log", "-q"])
    assert r.exit_code == 2
    assert r.output.strip() == "error: /dev/zero: not a regular file (a device, pipe or socket)"


def _limit_memory() -> None:
    cap = 1 << 30  # 1 GiB of address space: the old loader took 2.4 GB on /dev/zero
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))


def test_every_hostile_file_in_one_validate_run_under_a_memory_limit(tmp_path: Path) -> None:
    """The real command in a child process with its address space capped (this covers libyaml's
    C allocations, which tracemalloc does not see) and a timeout."""
    paths = []
    for case, (content, _) in sorted(HOSTILE.items()):
        p = tmp_path / f"{case}.yaml"
        p.write_bytes(content)
        paths.append(str(p))
    paths.append("/dev/zero")
    res = subprocess.run(
        [sys.executable, "-m", "graspctl", "profiles", "validate", *paths],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=_limit_memory,
        cwd=tmp_path,
    )
    assert res.returncode == 2, res.stderr[-2000:]
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == len(paths), lines
    for path, line in zip(paths, lines, strict=True):
        assert line.startswith(f"error: {path}: ")
