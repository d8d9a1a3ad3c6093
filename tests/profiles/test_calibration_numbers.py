"""Calibration files go through the same reader and validation as profiles (issue 12: every
number from a user is finite and in range; files are size-capped; one line per problem)."""

from __future__ import annotations

from pathlib import Path

import pytest

from graspctl.calibration.store import load_fsr_file
from graspctl.errors import ProfileError

GOOD = """\
schema_version: 1
kind: fsr_calibration
created_utc: '2026-12-16T10:28:58Z'
rig: sim (sim seed 0)
reference: sim press
pads:
  ff:
    pad_id: sim/ff
    model: power_law
    coefficients: [0.00038, 1.48]
    valid_force_n: [0.2, 20.0]
    valid_counts: [242, 962]
    n_samples: 3851
    quality: {}
"""


def test_a_good_file_loads(tmp_path: Path) -> None:
    p = tmp_path / "fsr.yaml"
    p.write_text(GOOD)
    assert load_fsr_file(p).pads["ff"].coefficients == (0.00038, 1.48)


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("[0.00038, 1.48]", "[.nan, 1.48]", "pads.ff.coefficients[0]"),
        ("[0.2, 20.0]", "[0.2, .inf]", "pads.ff.valid_force_n[1]"),
        ("n_samples: 3851", "n_samples: -.nan", "pads.ff.n_samples"),
        ("n_samples: 3851", "n_samples: " + "9" * 20_000, ""),
    ],
)
def test_non_finite_or_huge_numbers_are_one_line(
    tmp_path: Path, old: str, new: str, field: str
) -> None:
    p = tmp_path / "fsr.yaml"
    p.write_text(GOOD.replace(old, new))
    with pytest.raises(ProfileError) as e:
        load_fsr_file(p)
    lines = str(e.value).splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{p}: {field}")


def test_exponent_floats_are_numbers(tmp_path: Path) -> None:
    p = tmp_path / "fsr.yaml"
    p.write_text(GOOD.replace("[0.00038, 1.48]", "[3.8e-4, 148e-2]"))
    assert load_fsr_file(p).pads["ff"].coefficients == (0.00038, 1.48)


def test_dev_zero_as_a_calibration_file() -> None:
    with pytest.raises(ProfileError, match="/dev/zero: not a regular file"):
        load_fsr_file(Path("/dev/zero"))
