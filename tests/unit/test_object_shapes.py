"""Object shapes (graspctl.object_shape): each kind's fields are checked, every mistake is one line
naming the field and what is allowed, and the shipped profiles using them round-trip."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from graspctl.config import ProfileErrors, from_data
from graspctl.errors import ProfileError
from graspctl.profiles import ObjectProfile, ObjectShape, load_object, profile_to_data

ROOT = Path(__file__).resolve().parents[2]
UNSEEN = sorted((ROOT / "profiles" / "unseen").glob("*.yaml"))

GOOD: dict[str, dict[str, Any]] = {
    "capsule": {"kind": "capsule", "radius_m": 0.015, "length_m": 0.16},
    "rounded_box": {"kind": "rounded_box", "size_m": [0.09, 0.06, 0.03], "corner_radius_m": 0.01},
    "mug": {
        "kind": "mug", "radius_m": 0.04, "height_m": 0.095, "handle_width_m": 0.03,
        "handle_height_m": 0.07, "handle_radius_m": 0.006,
    },
}  # fmt: skip


def _lines(shape: dict[str, Any]) -> list[str]:
    data = profile_to_data(load_object("bottle"))
    data["shape"] = shape
    with pytest.raises(ProfileError) as e:
        from_data(ObjectProfile, data, "o.yaml")
    err = e.value
    return str(err).splitlines() if isinstance(err, ProfileErrors) else [str(err)]


def _shape(shape: dict[str, Any]) -> ObjectShape:
    return from_data(ObjectShape, shape, "o.yaml")


@pytest.mark.parametrize("kind", sorted(GOOD))
def test_good_shapes_load(kind: str) -> None:
    s = _shape(GOOD[kind])
    assert s.kind == kind and s.orientation == "standing" and s.com_offset_m is None


@pytest.mark.parametrize("kind", sorted(GOOD))
def test_each_missing_size_field_is_one_line(kind: str) -> None:
    for name in [k for k in GOOD[kind] if k != "kind"]:
        shape = {k: v for k, v in GOOD[kind].items() if k != name}
        assert _lines(shape) == [f"o.yaml: shape.{name}: required for kind {kind}"], name


def test_a_field_the_kind_does_not_use_is_refused() -> None:
    """A capsule given ``height_m`` (meaning its length) would otherwise be built without it."""
    shape = {**GOOD["capsule"], "height_m": 0.16}
    assert _lines(shape) == [
        "o.yaml: shape.height_m: not used by kind capsule; it takes radius_m, length_m"
    ]


def test_orientation_values_and_kinds() -> None:
    assert _shape({**GOOD["capsule"], "orientation": "lying"}).orientation == "lying"
    cyl = {"kind": "cylinder", "radius_m": 0.03, "height_m": 0.1, "orientation": "lying"}
    assert _shape(cyl).height_extent_m() == pytest.approx(0.06)
    assert _lines({**GOOD["capsule"], "orientation": "sideways"}) == [
        "o.yaml: shape.orientation: 'sideways' is not allowed; use one of: standing, lying"
    ]
    assert _lines({**GOOD["mug"], "orientation": "lying"}) == [
        "o.yaml: shape.orientation: lying is for kinds cylinder, capsule; use standing"
    ]


@pytest.mark.parametrize(
    ("kind", "change", "line"),
    [
        ("capsule", {"length_m": 0.03}, "shape.length_m: 0.03 must exceed 2 * radius_m (its caps)"),
        ("rounded_box", {"corner_radius_m": 0.03},
         "shape.corner_radius_m: 0.03 must be under 0.03, half the shorter side of size_m"),
        ("mug", {"handle_height_m": 0.12}, "shape.handle_height_m: 0.12 exceeds height_m 0.095"),
        ("mug", {"handle_width_m": 0.01},
         "shape.handle_width_m: 0.01 must exceed 2 * handle_radius_m"),
    ],
)  # fmt: skip
def test_proportions_nothing_could_be_built_with(
    kind: str, change: dict[str, Any], line: str
) -> None:
    assert _lines({**GOOD[kind], **change}) == [f"o.yaml: {line}"]


def test_com_offset_must_lie_inside_the_object() -> None:
    ok = _shape({**GOOD["capsule"], "com_offset_m": [0.0, 0.0, 0.05]})
    assert ok.com_offset_m == (0.0, 0.0, 0.05)
    assert _lines({**GOOD["capsule"], "com_offset_m": [0.0, 0.02, 0.0]}) == [
        "o.yaml: shape.com_offset_m: must lie inside the object: each axis within "
        "+-[0.015, 0.015, 0.08]"
    ]
    # The mug's bounding box includes its handle side.
    assert _shape({**GOOD["mug"], "com_offset_m": [0.05, 0.0, 0.0]}).com_offset_m is not None
    (line,) = _lines({**GOOD["mug"], "com_offset_m": [0.0, 0.0]})
    assert line.startswith("o.yaml: shape.com_offset_m: expected a list of 3 values"), line


@pytest.mark.parametrize(
    "name", ["length_m", "corner_radius_m", "handle_width_m", "handle_height_m", "handle_radius_m"]
)
def test_new_size_fields_refuse_nan(name: str) -> None:
    kind = next(k for k, v in GOOD.items() if name in v)
    lines = _lines({**GOOD[kind], name: math.nan})
    assert lines[0].startswith(f"o.yaml: shape.{name}: nan is not allowed"), lines


@pytest.mark.parametrize("path", UNSEEN, ids=lambda p: p.stem)
def test_unseen_profiles_load_and_round_trip(path: Path, tmp_path: Path) -> None:
    obj = load_object(str(path))
    assert obj.name == path.stem and obj.notes
    p = tmp_path / path.name
    p.write_text(yaml.safe_dump(profile_to_data(obj)))
    assert load_object(str(p)) == obj
