"""Regression tests for the CLI-abuse cases of the hostile-input review (issue 12): each is one
clean line and exit 2, decided before any large allocation or any trial."""

from __future__ import annotations

import resource
import subprocess
import sys

import pytest

CASES = [
    (["batch", "--objects", "bottle", "--seeds", "0-30000000"], "at most 100000 seeds"),
    (["batch", "--objects", "bottle", "--seeds", "9-3"], "LOW <= HIGH"),
    (["batch", "--objects", "bottle", "--seeds", "-4"], "seeds >= 0"),
    (["analyze", "/dev/null", "--window", "nan"], "--window"),
    (["grasp", "--object", "/dev/zero", "-q", "--no-log"], "not a regular file"),
]


def _limit_memory() -> None:  # the child may use at most 1.5 GiB of address space
    resource.setrlimit(resource.RLIMIT_AS, (1536 << 20, 1536 << 20))


@pytest.mark.parametrize(("args", "message"), CASES, ids=[" ".join(a[:3]) for a, _ in CASES])
def test_abusive_arguments_are_one_line_and_exit_2(args: list[str], message: str) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "graspctl", *args],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=_limit_memory,
    )
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr
