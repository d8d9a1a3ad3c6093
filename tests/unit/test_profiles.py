"""Profiles: every shipped file loads; every mistake in a file is one line naming file and field.

Hostile files (binary, devices, bombs) are in tests/profiles/; this module covers the schema:
types, ranges, NaN, names, cross-field checks, several problems at once, one default each.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import typing
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from graspctl.analysis.params import log_params
from graspctl.config import ProfileErrors, from_data, to_data
from graspctl.control.params import SHADOW_JOINTS, SlipParams
from graspctl.errors import ProfileError
from graspctl.profiles import (
    PROFILES_DIR,
    SCHEMA_VERSION,
    ObjectProfile,
    RigProfile,
    list_profiles,
    load_object,
    load_rig,
    profile_to_data,
)

PAPER_OBJECTS = {
    "bottle", "wine_glass", "tuna_can", "football", "softball",
    "jello_box", "electronics_box", "apple", "tomato", "soft_toy",
}  # fmt: skip

Mutation = Callable[[dict[str, Any]], object]
SIM_YAML = PROFILES_DIR / "rigs" / "sim.yaml"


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
    assert set(rig.hand.joint_limits) == set(SHADOW_JOINTS)
    p = tmp_path / "rig.yaml"
    p.write_text(yaml.safe_dump(profile_to_data(rig)))
    assert load_rig(str(p)) == rig


def _write(tmp_path: Path, data: dict[str, Any], name: str = "broken.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def _rig_data() -> dict[str, Any]:
    return profile_to_data(load_rig("sim"))


def _write_rig(tmp_path: Path, mutate: Mutation) -> Path:
    data = _rig_data()
    mutate(data)
    return _write(tmp_path, data)


def _problems(e: ProfileError) -> list[str]:
    lines = str(e).splitlines()
    assert len(lines) == (len(e.errors) if isinstance(e, ProfileErrors) else 1)
    return lines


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
            "hand.fingers.ff.contact_joint",
            "joint_limits",
        ),
        # issue 12: a joint no finger drives still needs its limits (the trial hit a KeyError)
        (lambda d: d["hand"]["joint_limits"].pop("rh_FFJ4"), "hand.joint_limits", "rh_FFJ4"),
        (
            lambda d: d["hand"]["joint_limits"].update(rh_XXJ1={"lower_deg": 0, "upper_deg": 1}),
            "hand.joint_limits.rh_XXJ1",
            "not a Shadow hand joint",
        ),
        (
            lambda d: d["hand"]["fingers"]["th"]["pregrasp_deg"].update(rh_THJ4=80.0),
            "hand.fingers.th.pregrasp_deg.rh_THJ4",
            "outside the joint's limits [0, 70]",
        ),
        (
            lambda d: (
                d["control"]["hold"].update(min_fingers_in_contact=5)
                or d["hand"]["fingers"].pop("lf")
            ),
            "control.hold.min_fingers_in_contact",
            "exceeds the 4 finger(s)",
        ),
        (
            lambda d: d["hand"]["fingers"].update(pinky=d["hand"]["fingers"]["lf"]),
            "pinky",
            "unknown finger",
        ),
        (lambda d: d["hand"]["fingers"].clear(), "hand.fingers", "at least one finger"),
        (
            lambda d: d["control"]["slip"].update(drift_rise=0.8),
            "control.slip.drift_rise",
            "above 1",
        ),
        (
            lambda d: d["control"]["slip"].update(drift_rise=2.5, drift_rise_floor=0.0),
            "control.slip.drift_rise_floor",
            "above 0",
        ),
        (lambda d: d["control"]["wrap"].update(settle_s=-1.0), "control.wrap.settle_s", "range"),
        (
            lambda d: d["control"]["slip"].update(sustain_floor=1e3, sustain_fraction=0.0),
            "control.slip.sustain_fraction",
            "above 0",
        ),
        (lambda d: d["hand"]["fingers"]["ff"].update(wrap_joints=[]), "wrap_joints", "one joint"),
        (lambda d: d["control"]["tare"].update(samples=10**30), "control.tare.samples", "range"),
        (lambda d: d["control"].update(tick_hz=True), "control.tick_hz", "expected a number"),
        (lambda d: d.update(description="a\x1b[31mred"), "description", "control characters"),
        (lambda d: d.update(description="x" * 5000), "description", "at most 2000"),
    ],
)
def test_bad_rig_profile_is_one_line_naming_file_and_field(
    tmp_path: Path, mutate: Mutation, field: str, says: str
) -> None:
    p = _write_rig(tmp_path, mutate)
    with pytest.raises(ProfileError) as e:
        load_rig(str(p))
    lines = _problems(e.value)
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{p}: ")
    assert field in lines[0]
    assert says in lines[0]


def _numbers(data: Any, path: str = "") -> Iterator[tuple[str, float]]:
    """Every number in plain profile data, with its dotted path."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _numbers(v, f"{path}.{k}" if path else str(k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _numbers(v, f"{path}[{i}]")
    elif isinstance(data, int | float) and not isinstance(data, bool):
        yield path, data


def _set(data: dict[str, Any], path: str, value: object) -> None:
    keys: list[str | int] = []
    for part in path.split("."):
        name, _, idx = part.partition("[")
        keys.append(name)
        if idx:
            keys.append(int(idx.rstrip("]")))
    node: Any = data
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value


RIG_NUMBERS = [(p, v) for p, v in _numbers(_rig_data()) if p != "schema_version"]
BOTTLE = profile_to_data(load_object("bottle"))
GLASS = profile_to_data(load_object("wine_glass"))
OBJECT_NUMBERS = sorted({p for d in (BOTTLE, GLASS) for p, _ in _numbers(d)} - {"schema_version"})


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_no_number_of_a_rig_profile_may_be_nan_or_infinite(bad: float) -> None:
    """Issue 12: NaN passed every range check (force_ceiling_n: .nan switched the ceiling off)."""
    assert len(RIG_NUMBERS) > 60
    base = _rig_data()
    for path, value in RIG_NUMBERS:
        data = copy.deepcopy(base)
        _set(data, path, bad)
        with pytest.raises(ProfileError) as e:
            from_data(RigProfile, data, "rig.yaml")  # the file layer is tested with .nan below
        lines = _problems(e.value)
        says = "finite" if isinstance(value, float) else "expected an integer"
        assert any(f": {path}: " in ln and says in ln for ln in lines), (path, lines)


def test_no_number_of_an_object_profile_may_be_nan() -> None:
    for path in OBJECT_NUMBERS:
        data = profile_to_data(load_object("wine_glass" if "stem" in path else "bottle"))
        if path.startswith("shape.size_m"):
            data = profile_to_data(load_object("jello_box"))
        _set(data, path, math.nan)
        with pytest.raises(ProfileError, match=rf": {re.escape(path)}: nan is not allowed"):
            from_data(ObjectProfile, data, "object.yaml")


def test_nan_written_as_yaml_is_refused(tmp_path: Path) -> None:
    """The exact form of the issue: ``.nan`` typed into the file."""
    text = SIM_YAML.read_text()
    text = text.replace("force_ceiling_n: 15.0", "force_ceiling_n: .nan")
    text = text.replace("max_lead_deg: 15.0", "max_lead_deg: -.inf")
    p = tmp_path / "nan.yaml"
    p.write_text(text)
    with pytest.raises(ProfileErrors) as e:
        load_rig(str(p))
    assert str(e.value).splitlines() == [
        f"{p}: control.safety.force_ceiling_n: nan is not allowed; give a finite number; "
        "allowed [0.1, 200]",
        f"{p}: control.safety.max_lead_deg: -inf is not allowed; give a finite number; "
        "allowed [0.1, 90]",
    ]


def test_every_number_in_a_profile_schema_has_a_finite_range() -> None:
    def walk(cls: type[Any], prefix: str) -> Iterator[tuple[str, object]]:
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            tp, path = hints[f.name], f"{prefix}{f.name}"
            args = typing.get_args(tp)
            if dataclasses.is_dataclass(tp):
                yield from walk(tp, path + ".")  # type: ignore[arg-type]
            elif typing.get_origin(tp) is dict and dataclasses.is_dataclass(args[1]):
                yield from walk(args[1], path + ".*.")  # type: ignore[arg-type]
            elif {int, float} & set(_leaf_types(tp)) and f.name != "schema_version":
                yield path, f.metadata.get("range")

    seen = [*walk(RigProfile, "rig."), *walk(ObjectProfile, "object.")]
    assert len(seen) > 70
    for path, r in seen:
        assert isinstance(r, tuple) and None not in r, f"{path} declares no [lo, hi]: {r}"
        assert all(math.isfinite(b) for b in r), path


def _leaf_types(tp: Any) -> Iterator[Any]:
    args = typing.get_args(tp)
    if not args:
        yield tp
    for a in args:
        if a is not Ellipsis:
            yield from _leaf_types(a)


def test_yaml_12_exponent_floats_are_numbers(tmp_path: Path) -> None:
    """PyYAML reads YAML 1.1, where ``4e-1`` is a string; the loader reads it as 0.4."""
    text = SIM_YAML.read_text()
    text = text.replace("threshold: 1.0", "threshold: 4e-1").replace(
        "window_s: 0.1", "window_s: 1E-1"
    )
    text = text.replace("height_m: 0.12", "height_m: 12e-2")
    p = tmp_path / "exp.yaml"
    p.write_text(text)
    rig = load_rig(str(p))
    assert rig.control.slip.threshold == 0.4
    assert rig.control.slip.window_s == pytest.approx(0.1)
    assert rig.control.lift.height_m == pytest.approx(0.12)
    quoted = tmp_path / "quoted.yaml"
    quoted.write_text(text.replace("threshold: 4e-1", "threshold: '4e-1'"))
    with pytest.raises(ProfileError, match="control.slip.threshold: expected a number, got '4e-1'"):
        load_rig(str(quoted))


def test_every_problem_of_a_file_is_reported_at_once(tmp_path: Path) -> None:
    def mutate(d: dict[str, Any]) -> None:
        d["control"]["slip"]["threshold"] = -1
        d["control"]["wrap"]["bogus"] = 1
        d["control"]["safety"]["force_ceiling_n"] = math.nan
        d["hand"]["joint_limits"].pop("rh_LFJ4")
        d["sim"]["timestep_s"] = "fast"
        del d["description"]

    p = _write_rig(tmp_path, mutate)
    with pytest.raises(ProfileErrors) as e:
        load_rig(str(p))
    lines = _problems(e.value)
    fields = [ln.split(": ")[1] for ln in lines]
    assert sorted(fields) == sorted(
        [
            "description",
            "control.wrap.bogus",
            "control.slip.threshold",
            "control.safety.force_ceiling_n",
            "hand.joint_limits",
            "sim.timestep_s",
        ]
    )
    assert all(ln.startswith(f"{p}: ") for ln in lines)
    assert e.value.field == fields[0]  # still a ProfileError: the first problem's fields


def test_a_file_of_thousands_of_mistakes_lists_fifty_and_a_count(tmp_path: Path) -> None:
    data = _rig_data()
    data["hand"]["joint_limits"].update(
        {f"rh_FFJ{i}": {"lower_deg": "x", "upper_deg": "y"} for i in range(1, 5)}
    )
    data.update({f"junk{i}": i for i in range(300)})
    p = _write(tmp_path, data)
    with pytest.raises(ProfileErrors) as e:
        load_rig(str(p))
    lines = str(e.value).splitlines()
    assert len(e.value.errors) == 308
    assert len(lines) == 51
    assert lines[-1] == f"{p}: ... and 258 more problems"


@pytest.mark.parametrize(
    "name", ["../evil", "a/b", "..", ".hidden", "-rf", "", "x" * 65, "bad\x00name", "sp ace"]
)
def test_names_that_become_file_names_are_checked(tmp_path: Path, name: str) -> None:
    """Issue 12: ``render`` wrote outside ``--out`` for a profile named ``../``."""
    data = profile_to_data(load_object("bottle"))
    data["name"] = name
    p = _write(tmp_path, data, "obj.yaml")
    with pytest.raises(
        ProfileError, match=r"obj.yaml: name: .*(cannot be used as a name|control characters)"
    ):
        load_object(str(p))
    rig = _rig_data()
    rig["name"] = name
    with pytest.raises(ProfileError, match="name: "):
        load_rig(str(_write(tmp_path, rig)))


def test_good_names_pass(tmp_path: Path) -> None:
    data = profile_to_data(load_object("bottle"))
    data["name"] = "my-bottle_2.v1"
    assert load_object(str(_write(tmp_path, data, "o.yaml"))).name == "my-bottle_2.v1"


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
    data["shape"] = {"kind": "stemmed_glass", "radius_m": 0.04}
    p = _write(tmp_path, data, "o.yaml")
    with pytest.raises(ProfileErrors) as e:
        load_object(str(p))
    assert str(e.value).splitlines() == [
        f"{p}: shape.{name}: required for kind stemmed_glass"
        for name in ("height_m", "stem_radius_m", "stem_height_m", "base_radius_m")
    ]
    # Cross-field checks of the whole profile run once its parts are valid.
    data = profile_to_data(load_object("bottle"))
    data["mass_kg"], data["friction"] = 5.0, 0.01
    with pytest.raises(ProfileErrors) as e:
        load_object(str(_write(tmp_path, data, "o.yaml")))
    assert "mass_kg: 5.0 lies outside randomise.mass_kg" in str(e.value)
    assert "friction: 0.01 lies outside randomise.friction" in str(e.value)


def test_slip_threshold_has_one_default_the_measured_one() -> None:
    """Issue 9: 0.5 in code, 1.0 in the profiles; a log without a profile was analysed at 0.5."""
    default = SlipParams().threshold
    assert default == 1.0
    for rig in ("sim", "shadow"):
        assert load_rig(rig).control.slip.threshold == default
    assert log_params({}, "x.mcap").slip.threshold == default
    # A rig profile that leaves the key out gets the same value.
    data = _rig_data()
    del data["control"]["slip"]["threshold"]
    assert from_plain(data).control.slip.threshold == default


def from_plain(data: dict[str, Any]) -> RigProfile:
    return from_data(RigProfile, data, "<test>")


def test_to_data_round_trips_defaults() -> None:
    rig = load_rig("sim")
    assert from_plain(to_data(rig)) == rig
