"""Synthetic logs written once per module with the real recorder."""

from __future__ import annotations

from pathlib import Path

import pytest

from graspctl.recording import synth

SLIP = synth.Scenario(
    duration_s=6.0,
    slips=(synth.SlipEpisode(4.0, 4.5, 0.01),),
    noise_counts=0.0,
)
DROP = synth.Scenario(
    duration_s=6.0,
    slips=(synth.SlipEpisode(4.0, 4.5, 0.01),),
    drop_s=4.6,
    seed=3,
)


@pytest.fixture(scope="session")
def slip_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("logs") / "slip.mcap"
    synth.write_log(p, SLIP)
    return p


@pytest.fixture(scope="session")
def drop_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("logs") / "drop.mcap"
    synth.write_log(p, DROP)
    return p
