"""Planning a batch: --set parsing and validation, the sweep grid, trial identity and log names."""

from __future__ import annotations

import pytest

from graspctl.batch.plan import (
    TrialSpec,
    override_profile,
    parse_set,
    plan_trials,
    row_key,
    setting_slug,
    sweep_settings,
)
from graspctl.errors import ProfileError
from graspctl.profiles import RigProfile, load_rig


@pytest.fixture(scope="module")
def rig() -> RigProfile:
    return load_rig("sim")


def test_parse_set_reads_values_as_yaml() -> None:
    assert parse_set("control.slip.threshold=0.8,1,1.2") == (
        "control.slip.threshold",
        [0.8, 1, 1.2],
    )
    assert parse_set("control.slip.clip_signal=true,false")[1] == [True, False]
    assert parse_set("control.slip.channel=pdc,electrodes")[1] == ["pdc", "electrodes"]
    # a list value keeps its own commas
    assert parse_set("a.b=[1, 2],[3,4]")[1] == [[1, 2], [3, 4]]


@pytest.mark.parametrize(
    "bad", ["control.slip.threshold", "=1", "control.slip.threshold=", "x=1,,2"]
)
def test_parse_set_malformed_is_one_line(bad: str) -> None:
    with pytest.raises(ProfileError) as e:
        parse_set(bad)
    assert "\n" not in str(e.value) and str(e.value).startswith("--set")


def test_override_replaces_only_the_field(rig: RigProfile) -> None:
    new = override_profile(rig, (("control.slip.threshold", 1.7), ("control.hold.duration_s", 2)))
    assert new.control.slip.threshold == 1.7
    assert new.control.hold.duration_s == 2.0 and isinstance(new.control.hold.duration_s, float)
    assert new.control.slip.window_s == rig.control.slip.window_s
    assert new.control.wrap == rig.control.wrap and new.hand == rig.hand
    assert rig.control.slip.threshold != 1.7  # the loaded profile is untouched (frozen copies)
    # a field of a dict-valued group (per-finger joints) is reachable too
    thumb = override_profile(rig, (("hand.fingers.th.tip_stop", False),))
    assert thumb.hand.fingers["th"].tip_stop is False


@pytest.mark.parametrize(
    ("option", "expect"),
    [
        ("control.slip.treshold=1", "--set: control.slip.treshold: unknown key; allowed keys: window_s, channel, threshold"),
        ("control.slop.threshold=1", "--set: control.slop: unknown key; allowed keys: tick_hz"),
        ("control.slip.threshold=-1", "--set: control.slip.threshold: -1"),  # "... out of range; allowed [0, ...]"
        ("control.slip.channel=vision", "--set: control.slip.channel: 'vision' is not allowed; use one of: pdc, electrodes, pac_energy"),
        ("control.tick_hz.x=1", "--set: control.tick_hz.x: control.tick_hz is a value, not a group"),
        ("control.wrap.theta_min_deg=5", "--set: control.wrap.theta_min_deg: must not exceed theta_max_deg"),
    ],
)  # fmt: skip
def test_bad_override_names_field_and_allowed(rig: RigProfile, option: str, expect: str) -> None:
    with pytest.raises(ProfileError) as e:
        sweep_settings(rig, [option])
    assert str(e.value).startswith(expect), str(e.value)
    assert "\n" not in str(e.value)
    if "=-1" in option:
        assert "out of range; allowed [0, " in str(e.value)


def test_sweep_is_the_product_in_option_order(rig: RigProfile) -> None:
    grid = sweep_settings(rig, ["control.slip.threshold=0.8,1,1.2", "control.hold.duration_s=5,10"])
    assert len(grid) == 6
    assert grid[0] == (("control.slip.threshold", 0.8), ("control.hold.duration_s", 5.0))
    assert grid[1] == (("control.slip.threshold", 0.8), ("control.hold.duration_s", 10.0))
    assert grid[-1] == (("control.slip.threshold", 1.2), ("control.hold.duration_s", 10.0))
    # 1 and 1.0 are one value of a float field (same key however it was typed); repeats collapse
    assert sweep_settings(rig, ["control.slip.threshold=1,1.0"]) == [
        (("control.slip.threshold", 1.0),)
    ]
    assert sweep_settings(rig, []) == [()]
    with pytest.raises(ProfileError, match="given twice"):
        sweep_settings(rig, ["control.slip.threshold=1", "control.slip.threshold=2"])


def test_cross_field_rule_is_checked_on_the_combination(rig: RigProfile) -> None:
    # each value alone is fine (theta_max default 1.0), their combination is not
    with pytest.raises(ProfileError, match="must not exceed theta_max_deg"):
        sweep_settings(rig, ["control.wrap.theta_min_deg=0.5", "control.wrap.theta_max_deg=0.2"])


def test_plan_order_keys_and_log_names(rig: RigProfile) -> None:
    settings = sweep_settings(rig, ["control.slip.threshold=0.8,1.2"])
    specs = plan_trials("sim", ["bottle", "apple"], [3, 4], settings, 2.0)
    assert [(s.setting[0][1], s.object_name, s.seed) for s in specs[:4]] == [
        (0.8, "bottle", 3), (0.8, "bottle", 4), (0.8, "apple", 3), (0.8, "apple", 4),
    ]  # fmt: skip
    assert len({s.key() for s in specs}) == 8
    assert len({s.log_relpath() for s in specs}) == 8
    assert specs[0].log_relpath().as_posix() == "control.slip.threshold=0.8/bottle_s3.mcap"
    assert TrialSpec("sim", "bottle", 3).log_relpath().as_posix() == "bottle_s3.mcap"
    # a results line's key is the spec's key (what --resume matches)
    s = specs[5]
    row = {"rig": "sim", "object": s.object_name, "seed": s.seed, "set": dict(s.setting),
           "max_duration_s": 2.0, "outcome": "success"}  # fmt: skip
    assert row_key(row) == s.key()
    assert row_key({**row, "max_duration_s": None}) != s.key()
    assert row_key({"outcome": "x"}) is None
    # a forced grip is part of the key and the log's name; auto keeps the keys of older files
    wrap = TrialSpec("sim", "bottle", 3, grip="wrap")
    assert wrap.log_relpath().as_posix() == "bottle_s3_wrap.mcap"
    assert wrap.key() != TrialSpec("sim", "bottle", 3).key()
    plain = {"rig": "sim", "object": "bottle", "seed": 3, "set": {}, "max_duration_s": None}
    assert row_key({**plain, "grip_option": "wrap"}) == wrap.key()
    assert row_key(plain) == TrialSpec("sim", "bottle", 3).key()


def test_setting_slug_is_safe_and_bounded() -> None:
    slug = setting_slug((("a.b", "x/y z"), ("c", [1, 2])))
    assert "/" not in slug and " " not in slug
    long = setting_slug(tuple((f"control.field_{i}", 1.0) for i in range(10)))
    assert len(long) <= 80
    other = setting_slug(tuple((f"control.field_{i}", 2.0) for i in range(10)))
    assert long != other
