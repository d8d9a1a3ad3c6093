"""The quality benchmark's random objects (benchmarks/random_objects.py) are valid profiles,
cover every shape kind, and are the same for the same object seed."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from graspctl.profiles import load_object

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from random_objects import KINDS, LARGE_KINDS, kind_of, write_random_objects  # noqa: E402


@pytest.mark.parametrize("large", [False, True])
def test_random_objects_load_and_cover_every_kind(tmp_path: Path, large: bool) -> None:
    kinds = LARGE_KINDS if large else KINDS
    paths = write_random_objects(tmp_path, 4242, 2 * len(kinds), large=large)
    seen = set()
    for p in paths:
        obj = load_object(str(p))  # a bad draw is a ProfileError naming the field
        assert 0.03 <= obj.mass_kg <= 0.7 and 0.35 <= obj.friction <= 0.9
        seen.add(kind_of(p.stem).removeprefix("large_"))
    assert seen == set(kinds)


def test_the_same_object_seed_draws_the_same_objects(tmp_path: Path) -> None:
    a = write_random_objects(tmp_path / "a", 7, 12)
    b = write_random_objects(tmp_path / "b", 7, 12)
    c = write_random_objects(tmp_path / "c", 8, 12)
    assert [p.read_text() for p in a] == [p.read_text() for p in b]
    assert [p.read_text() for p in a] != [p.read_text() for p in c]
