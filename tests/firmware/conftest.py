"""Build the firmware and the simavr harness once per session (skip without the toolchain,
except in CI, where a missing toolchain is a failure: .ci/install-firmware-toolchain)."""

from __future__ import annotations

import subprocess

import pytest
from simchip import build, ci, missing_tools


@pytest.fixture(scope="session")
def firmware_size_line() -> str:
    gone = missing_tools()
    if gone:
        msg = f"firmware toolchain missing ({', '.join(gone)}): run .ci/install-firmware-toolchain"
        if ci():
            pytest.fail(msg)
        pytest.skip(msg)
    try:
        return build()
    except subprocess.CalledProcessError as e:
        pytest.fail(f"firmware build failed:\n{e.stdout}\n{e.stderr}")
