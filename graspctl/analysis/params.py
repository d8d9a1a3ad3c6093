"""The parameters a log was recorded with (its rig profile in the metadata), with defaults."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from graspctl.config import from_data
from graspctl.errors import ProfileError
from graspctl.profiles import ContactParams, SlipParams, TareParams, WrapParams


@dataclass(frozen=True)
class LogParams:
    tare: TareParams = field(default_factory=TareParams)
    slip: SlipParams = field(default_factory=SlipParams)
    wrap: WrapParams = field(default_factory=WrapParams)
    contact: ContactParams = field(default_factory=ContactParams)
    warnings: tuple[str, ...] = ()


def log_params(metadata: Mapping[str, Any], source: str) -> LogParams:
    """Slip/tare/contact parameters from ``metadata['profile']['control']``.

    A log without a profile, or one whose profile this version cannot read, falls back to the
    defaults and says so (the analysis still runs: a log is never unreadable for that).
    """
    warnings: list[str] = []
    profile = metadata.get("profile")
    control = profile.get("control") if isinstance(profile, Mapping) else None
    if not isinstance(control, Mapping):
        warnings.append(f"{source}: no rig profile in the log's metadata; using default parameters")
        return LogParams(warnings=tuple(warnings))
    out: dict[str, Any] = {}
    for key, cls in (
        ("tare", TareParams),
        ("slip", SlipParams),
        ("wrap", WrapParams),
        ("contact", ContactParams),
    ):
        data = control.get(key)
        if data is None:
            continue
        try:
            out[key] = from_data(cls, dict(data), source, f"profile.control.{key}")
        except ProfileError as e:
            warnings.append(f"{e}; using defaults for control.{key}")
    return LogParams(**out, warnings=tuple(warnings))
