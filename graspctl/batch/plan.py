"""What a batch runs: objects x seeds x parameter settings, each trial named once and for all.

A *setting* is an ordered tuple of ``(dotted profile field, value)`` pairs from ``--set``; the
grid is the product of every ``--set``'s values. A trial is identified by its rig, object, seed,
setting, trial-length cap and approach (:meth:`TrialSpec.key`): the simulator is deterministic
for those, so ``--resume`` can skip any trial whose key is already in the results file.

Overrides are validated by rebuilding the profile through :func:`graspctl.config.from_data`,
so a bad path or value is the same one-line error a bad YAML field gives, naming the field and
what it allows (``--set: control.slip.threshold: -1 is out of range; allowed [0, inf]``).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from graspctl.config import from_data
from graspctl.control.params import Approach, Grip
from graspctl.errors import ProfileError
from graspctl.profiles import RigProfile, profile_to_data
from graspctl.yamlfile import parse_yaml

Setting = tuple[tuple[str, Any], ...]
"""One point of a sweep: ``(("control.slip.threshold", 0.8), ...)`` in ``--set`` order."""

SET_SOURCE = "--set"


@dataclass(frozen=True)
class TrialSpec:
    """One trial of a batch."""

    rig_name: str
    object_name: str
    seed: int
    setting: Setting = ()
    max_duration_s: float | None = None
    approach: Approach | Literal["auto"] = "auto"
    """``--approach``: auto lets the rig pick by the object's size class (the result line's
    ``approach`` is the one it ran with)."""
    grip: Grip | Literal["auto"] = "auto"
    """``--grip``: auto lets the rig pick by the object's size class and the approach (the
    result line's ``grip`` is the one it ran with)."""

    def key(self) -> str:
        """Canonical identity, equal for equal trials across runs (what ``--resume`` matches)."""
        return trial_key(
            self.rig_name,
            self.object_name,
            self.seed,
            dict(self.setting),
            self.max_duration_s,
            self.approach,
            self.grip,
        )

    @property
    def object_label(self) -> str:
        """The object as tables show it: a profile name, or a profile file's stem."""
        return Path(self.object_name).stem

    def log_relpath(self) -> Path:
        """Where this trial's log goes inside the output folder."""
        forced = "" if self.approach == "auto" else f"_{self.approach}"
        forced += "" if self.grip == "auto" else f"_{self.grip}"
        name = f"{self.object_label}_s{self.seed}{forced}.mcap"
        return Path(setting_slug(self.setting)) / name if self.setting else Path(name)


def trial_key(
    rig: str,
    obj: str,
    seed: int,
    setting: Mapping[str, Any],
    max_duration_s: float | None,
    approach: str = "auto",
    grip: str = "auto",
) -> str:
    key: dict[str, Any] = {
        "rig": rig,
        "object": obj,
        "seed": seed,
        "set": dict(setting),
        "max_s": max_duration_s,
    }
    if approach != "auto":  # results files from before --approach keep their keys
        key["approach"] = approach
    if grip != "auto":  # and those from before --grip theirs
        key["grip"] = grip
    return json.dumps(key, sort_keys=True)


def row_key(row: Mapping[str, Any]) -> str | None:
    """The :meth:`TrialSpec.key` of a results line (None for a line that is not a trial's)."""
    try:
        return trial_key(
            str(row["rig"]),
            str(row["object"]),
            int(row["seed"]),
            dict(row.get("set") or {}),
            row.get("max_duration_s"),
            str(row.get("approach_option", "auto")),
            str(row.get("grip_option", "auto")),
        )
    except (KeyError, TypeError, ValueError):
        return None


def setting_label(setting: Setting) -> str:
    """``control.slip.threshold=0.8, control.hold.duration_s=5`` (``defaults`` when empty)."""
    if not setting:
        return "defaults"
    return ", ".join(f"{p}={_show(v)}" for p, v in setting)


def setting_slug(setting: Setting) -> str:
    """A folder name for a setting's logs: readable, safe, and short (hashed beyond 80 chars)."""
    text = "__".join(f"{p}={_show(v)}" for p, v in setting)
    slug = re.sub(r"[^A-Za-z0-9._=-]+", "-", text)
    if len(slug) > 80:
        digest = hashlib.sha1(text.encode()).hexdigest()[:10]
        slug = f"{slug[:69]}-{digest}"
    return slug


def _show(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, str) else v


# ----------------------------------------------------------------------------------- --set ---


def _split_values(text: str) -> list[str]:
    """Split ``0.8,1.0,[a,b]`` at top-level commas (a list value keeps its own commas)."""
    parts: list[str] = []
    depth = 0
    cur = ""
    for ch in text:
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return [p.strip() for p in parts]


def parse_set(option: str) -> tuple[str, list[Any]]:
    """``'control.slip.threshold=0.8,1.0'`` -> ``('control.slip.threshold', [0.8, 1.0])``.

    Each value is read as YAML (``0.8``, ``true``, ``pdc``, ``[a, b]``), as it would be written in
    a profile, by the profile files' own reader (:func:`graspctl.yamlfile.parse_yaml`): the same
    YAML 1.2 numbers (``1e2`` is 100.0, ``.nan`` a float the field then refuses), and the same
    limits on nesting and number length, each a one-line error.
    """
    path, eq, values = option.partition("=")
    path = path.strip()
    if not eq or not path or not values.strip():
        raise ProfileError(
            SET_SOURCE,
            None,
            f"{option!r}: use FIELD=VALUE[,VALUE...], e.g. control.slip.threshold=0.8,1.0",
        )
    out: list[Any] = []
    for text in _split_values(values):
        if not text:
            raise ProfileError(SET_SOURCE, path, f"empty value in {values!r}")
        try:
            out.append(parse_yaml(text, SET_SOURCE))
        except ProfileError as e:
            # e.problem: "not valid YAML (line 1, column 33): nested deeper than 32 levels"
            raise ProfileError(
                SET_SOURCE, path, f"{_clip(text)} is not a value: {e.problem}"
            ) from None
    return path, out


def _clip(text: str, limit: int = 40) -> str:
    """``text`` quoted, cut to ``limit`` characters: a 6000-character value stays one line."""
    return repr(text) if len(text) <= limit else f"{text[:limit]!r}... ({len(text)} characters)"


def override_profile(profile: RigProfile, setting: Setting) -> RigProfile:
    """``profile`` with each ``(dotted field, value)`` of ``setting`` replaced, validated.

    The profile is rebuilt from its plain data with the values put in, through the same
    ``from_data`` that reads profile files: unknown fields, wrong types, out-of-range values and
    cross-field rules (``validate``) all fail as one line naming the field.
    """
    if not setting:
        return profile
    data: dict[str, Any] = profile_to_data(profile)
    for path, value in setting:
        node: Any = data
        parts = path.split(".")
        for i, part in enumerate(parts[:-1]):
            nxt = node.get(part) if isinstance(node, dict) else None
            if nxt is None:
                node[part] = {}  # from_data names it as an unknown key, with the allowed ones
                nxt = node[part]
            elif not isinstance(nxt, dict):
                where = ".".join(parts[: i + 1])
                raise ProfileError(SET_SOURCE, path, f"{where} is a value, not a group of fields")
            node = nxt
        node[parts[-1]] = value
    return from_data(RigProfile, data, SET_SOURCE)


def single_setting(profile: RigProfile, options: Sequence[str]) -> RigProfile:
    """``profile`` with each ``FIELD=VALUE`` option put in, one value each: one trial's
    settings (``graspctl grasp --set``, the benchmarks' ``--override``), not a sweep."""
    setting: list[tuple[str, Any]] = []
    for option in options:
        path, values = parse_set(option)
        if any(p == path for p, _ in setting):  # as sweep_settings: which value was meant?
            raise ProfileError(SET_SOURCE, path, "given twice; give each field one --set")
        if len(values) != 1:
            raise ProfileError(
                SET_SOURCE, path, "one value per --set for a trial (graspctl batch sweeps several)"
            )
        setting.append((path, values[0]))
    return override_profile(profile, tuple(setting))


def sweep_settings(profile: RigProfile, options: Sequence[str]) -> list[Setting]:
    """The product of every ``--set`` option's values, each point checked against ``profile``.

    No option: one empty setting (the profile as it is). A field given twice is an error (its
    grid would be ambiguous).
    """
    axes: list[tuple[str, list[Any]]] = []
    for opt in options:
        path, values = parse_set(opt)
        if any(p == path for p, _ in axes):
            raise ProfileError(SET_SOURCE, path, "given twice; list all its values in one --set")
        # Fail early, on the value at fault; keep each value as the profile holds it (1 -> 1.0
        # for a float field), so equal settings have equal keys however they were typed.
        values = [_read_back(override_profile(profile, ((path, v),)), path) for v in values]
        unique = {json.dumps(v, sort_keys=True): v for v in values}  # 0.8,0.8: one point
        axes.append((path, list(unique.values())))
    grid: list[Setting] = []
    for combo in itertools.product(*(values for _, values in axes)):
        setting = tuple((p, v) for (p, _), v in zip(axes, combo, strict=True))
        override_profile(profile, setting)  # cross-field rules (e.g. theta_min <= theta_max)
        grid.append(setting)
    return grid


def _read_back(profile: RigProfile, path: str) -> Any:
    node: Any = profile_to_data(profile)
    for part in path.split("."):
        node = node[part]
    return node


def plan_trials(
    rig_name: str,
    objects: Sequence[str],
    seeds: Sequence[int],
    settings: Sequence[Setting],
    max_duration_s: float | None = None,
    approach: Approach | Literal["auto"] = "auto",
    grip: Grip | Literal["auto"] = "auto",
) -> list[TrialSpec]:
    """Every trial, setting-major then object then seed (the order tables are printed in)."""
    return [
        TrialSpec(rig_name, obj, seed, setting, max_duration_s, approach, grip)
        for setting in settings
        for obj in objects
        for seed in seeds
    ]


__all__ = [
    "Setting",
    "TrialSpec",
    "override_profile",
    "parse_set",
    "plan_trials",
    "row_key",
    "setting_label",
    "setting_slug",
    "sweep_settings",
]
