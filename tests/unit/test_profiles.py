"""Profiles: every shipped file loads; each kind of mistake is one line naming file and field."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from graspctl.errors import ProfileError
from graspctl.profiles import (
    SCHEMA_VERSION,
    list_profiles,
    load_object,
    load_rig,
    profile_to_data,
)

PAPER_OBJECTS = {
    "bottle", "wine_glass", "tuna_can", "football", "softball",
    "jello_box", "electronics_box", "apple", "tomato", "soft_toy",
}  # fmt: skip


def test_ships_the_papers_ten_objects_and_both_rigs() -> None:
    assert set(list_profiles("objects")) == PAPER_OBJECTS
    assert {"sim", "shadow"} <= set(list_profiles("rigs"))


@pytest.mark.parametrize("name", sorted(PAPER_OBJECTS))
def test_object_profiles_load_and_round_trip(name: str, tmp_path: Path) -> None:
    obj = load_object(name)
    assert obj.randomise.mass_kg[0] <= obj.mass_kg <= obj.randomise.mass_kg[1]
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(profile_to_data(obj)))
    assert load_object(str(p)) == obj


@pytest.mark.parametrize("name", ["sim", "shadow"])
def test_rig_profiles_load_and_round_trip(name: str, tmp_path: Path) -> None:
    rig = load_rig(name)
    assert rig.schema_version == SCHEMA_VERSION
    assert rig.control.tare.samples == 50  # the paper's tare count
    assert rig.control.wrap.tau_termination == pytest.approx(0.1)
    p = tmp_path / "rig.yaml"
    p.write_text(yaml.safe_dump(profile_to_data(rig)))
    assert load_rig(str(p)) == rig


def _write_rig(tmp_path: Path, mutate) -> Path:  # type: ignore[no-untyped-def]
    data = profile_to_data(load_rig("sim"))
    mutate(data)
    p = tmp_path / "broken.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize(
    ("mutate", "field", "says"),
    [
        (lambda d: d["control"]["wrap"].update(bogus=1), "control.wrap.bogus", "unknown key"),
        (lambda d: d["control"]["slip"].update(window_s="fast"), "control.slip.window_s", "number"),
        (lambda d: d["control"]["wrap"].update(tau_termination=2.0), "tau_termination", "range"),
        (lambda d: d["control"]["slip"].update(channel="x"), "control.slip.channel", "pdc"),
        (lambda d: d.pop("hand"), "hand", "missing"),
        (lambda d: d.update(schema_version=7), "schema_version", "supported"),
        (
            lambda d: d["control"]["wrap"].update(theta_min_deg=5.0, theta_max_deg=1.0),
            "theta_min_deg",
            "exceed",
        ),
        (
            lambda d: d["hand"]["fingers"]["ff"].update(contact_joint="rh_FFJ9"),
            "hand.fingers.ff",
            "joint_limits",
        ),
    ],
)
def test_bad_rig_profile_is_one_line_naming_file_and_field(
    tmp_path: Path,
    mutate,
    field: str,
    says: str,  # type: ignore[no-untyped-def]
) -> None:
    p = _write_rig(tmp_path, mutate)
    with pytest.raises(ProfileError) as e:
        load_rig(str(p))
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith(str(p))
    assert field in msg
    assert says in msg


def test_missing_and_unparsable_files(tmp_path: Path) -> None:
    with pytest.raises(ProfileError, match="file not found"):
        load_rig(str(tmp_path / "nope.yaml"))
    with pytest.raises(ProfileError, match="known: .*bottle"):
        load_object("no_such_object")
    p = tmp_path / "bad.yaml"
    p.write_text("a: [1, 2\n")
    with pytest.raises(ProfileError, match=r"not valid YAML \(line"):
        load_object(str(p))


def test_object_validation_mentions_kind_requirements(tmp_path: Path) -> None:
    data = profile_to_data(load_object("bottle"))
    data["shape"] = {"kind": "box"}
    p = tmp_path / "o.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ProfileError, match="shape.size_m: required for kind box"):
        load_object(str(p))
    data = profile_to_data(load_object("bottle"))
    data["mass_kg"] = 5.0
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ProfileError, match="mass_kg.*outside randomise.mass_kg"):
        load_object(str(p))
