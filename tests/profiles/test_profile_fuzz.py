"""Property fuzz of the profile loader (issue 12): random bytes, byte-level damage to real
profiles and structured mutations of their data. Every input either loads into a profile whose
every number is finite and in its declared range, or raises ProfileError with one
``FILE: ...`` line per problem; nothing else, in bounded time and memory."""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from profile_limits import bounded

from graspctl.config import MAX_REPORTED, NAME_PATTERN
from graspctl.control.params import SHADOW_JOINTS
from graspctl.errors import ProfileError
from graspctl.profiles import PROFILES_DIR, RigProfile, load_profile_file

SOURCES = [PROFILES_DIR / "rigs" / "sim.yaml", PROFILES_DIR / "objects" / "wine_glass.yaml",
           PROFILES_DIR / "objects" / "jello_box.yaml"]  # fmt: skip
TEXTS = [p.read_bytes() for p in SOURCES]
DATA = [yaml.safe_load(t) for t in TEXTS]

FUZZ = settings(
    max_examples=120,
    deadline=None,  # time is bounded per example by `bounded`, not by a flaky deadline
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def _check_in_range(obj: Any, path: str = "") -> None:
    """Every number of a loaded profile is finite and inside its field's declared range."""
    for f in dataclasses.fields(obj):
        value, fpath = getattr(obj, f.name), f"{path}{f.name}"
        if dataclasses.is_dataclass(value):
            _check_in_range(value, fpath + ".")
            continue
        values = list(value.values()) if isinstance(value, dict) else (
            list(value) if isinstance(value, tuple) else [value])  # fmt: skip
        lo, hi = f.metadata.get("range", (None, None))
        for v in values:
            if dataclasses.is_dataclass(v):
                _check_in_range(v, fpath + ".*.")
            elif isinstance(v, int | float) and not isinstance(v, bool):
                assert math.isfinite(v), fpath
                assert lo is None or v >= lo, fpath
                assert hi is None or v <= hi, fpath
        if f.metadata.get("name"):
            assert NAME_PATTERN.fullmatch(value) and ".." not in value, fpath


def _load(tmp: Path, content: bytes) -> None:
    p = tmp / "fuzz.yaml"
    p.write_bytes(content)
    with bounded(seconds=60, megabytes=64):
        try:
            profile = load_profile_file(p)
        except ProfileError as e:
            lines = str(e).splitlines()
            assert 1 <= len(lines) <= MAX_REPORTED + 1
            assert all(ln.startswith(f"{p}: ") for ln in lines), lines
            return
    _check_in_range(profile)
    if isinstance(profile, RigProfile):
        assert set(SHADOW_JOINTS) <= set(profile.hand.joint_limits)


@FUZZ
@given(content=st.binary(max_size=2048))
def test_random_bytes(tmp_path: Path, content: bytes) -> None:
    _load(tmp_path, content)


@FUZZ
@given(
    which=st.integers(0, len(TEXTS) - 1),
    cuts=st.lists(
        st.tuples(st.floats(0, 1), st.integers(0, 40), st.binary(max_size=12)), max_size=4
    ),
)
def test_damaged_real_profiles(
    tmp_path: Path, which: int, cuts: list[tuple[float, int, bytes]]
) -> None:
    """Splices into the real files: deleted, replaced and inserted bytes."""
    text = TEXTS[which]
    for where, length, insert in cuts:
        i = int(where * len(text))
        text = text[:i] + insert + text[i + length :]
    _load(tmp_path, text)


NASTY: st.SearchStrategy[Any] = st.one_of(
    st.sampled_from(
        [
            math.nan,
            math.inf,
            -math.inf,
            10**40,
            -(10**40),
            1e308,
            -1e-320,
            0,
            -1,
            True,
            None,
            "",
            "../x",
            "a/b",
            "x\x00",
            [],
            {},
            [[[]]],
            "4e-1",
            2**63,
        ]
    ),  # fmt: skip
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(),
    st.text(max_size=20),
    st.lists(st.floats(-1e3, 1e3), max_size=4),
)


def _paths(data: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [path]
    if isinstance(data, dict):
        for k, v in data.items():
            out += _paths(v, (*path, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _paths(v, (*path, i))
    return out


@settings(FUZZ, max_examples=60)  # each example dumps and loads a whole rig: ~0.1 s traced
@given(
    which=st.integers(0, len(DATA) - 1),
    edits=st.lists(
        st.tuples(st.integers(0, 10**6), st.sampled_from(["set", "delete", "add"]), NASTY),
        min_size=1,
        max_size=5,
    ),
)
def test_structured_mutations(
    tmp_path: Path, which: int, edits: list[tuple[int, str, Any]]
) -> None:
    """Values replaced by NaN, infinities, huge or wrong-typed values; keys deleted or added."""
    data = copy.deepcopy(DATA[which])
    for pick, op, value in edits:
        paths = [p for p in _paths(data) if p]
        if not paths:
            break
        path = paths[pick % len(paths)]
        parent: Any = data
        for k in path[:-1]:
            parent = parent[k]
        if op == "set":
            parent[path[-1]] = value
        elif op == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[f"extra{pick % 7}"] = value
    dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's: ~10x faster
    _load(tmp_path, yaml.dump(data, Dumper=dumper, allow_unicode=True).encode())
