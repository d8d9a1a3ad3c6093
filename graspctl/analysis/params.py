"""The parameters a log was recorded with (its rig profile in the metadata), with defaults.

Defaults and allowed ranges are never restated here: they are the control parameter dataclasses'
own (``SlipParams`` and friends), so an analysis of a log without a profile uses exactly what a
trial with the default profile would, and ``analyze``'s options accept what a profile accepts.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, get_args

from graspctl.config import from_data
from graspctl.control.params import ContactParams, SlipChannel, SlipParams, TareParams, WrapParams
from graspctl.errors import GraspctlError, ProfileError

SLIP_CHANNELS: tuple[str, ...] = tuple(get_args(SlipChannel))
"""The slip channels a profile may name (``control.slip.channel``)."""


@dataclass(frozen=True)
class LogParams:
    tare: TareParams = field(default_factory=TareParams)
    slip: SlipParams = field(default_factory=SlipParams)
    wrap: WrapParams = field(default_factory=WrapParams)
    contact: ContactParams = field(default_factory=ContactParams)
    warnings: tuple[str, ...] = ()
    from_profile: bool = False
    """True when ``slip`` came from the log's own profile (not the defaults)."""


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
    return LogParams(**out, warnings=tuple(warnings), from_profile="slip" in out)


def slip_range(name: str) -> tuple[float | None, float | None]:
    """The [lo, hi] range a profile allows for ``control.slip.<name>`` (None: unbounded)."""
    for f in dataclasses.fields(SlipParams):
        if f.name == name:
            lo, hi = f.metadata.get("range", (None, None))
            return lo, hi
    raise KeyError(name)


def _fmt(v: float | None, unbounded: str) -> str:
    return unbounded if v is None else f"{v:g}"


def check_option(
    option: str,
    value: float,
    lo: float | None,
    hi: float | None,
    *,
    lo_open: bool = False,
    unit: str = "",
    integer: bool = False,
    given: str | None = None,
) -> None:
    """Raise a one-line GraspctlError (exit 2) naming ``option`` and the allowed range unless
    ``value`` is a finite number within it (NaN and infinities are never allowed); ``given`` is
    the text the user typed, quoted back as it was."""
    ok = math.isfinite(value) and (not integer or float(value).is_integer())
    ok = ok and (lo is None or (value > lo if lo_open else value >= lo))
    ok = ok and (hi is None or value <= hi)
    if not ok:
        left = "(" if lo_open or lo is None else "["
        right = ")" if hi is None else "]"
        u = f" {unit}" if unit else ""
        kind = "a whole number" if integer else "a finite number"
        got = repr(given) if given is not None else f"{value:g}"
        raise GraspctlError(
            f"{option} must be {kind} in {left}{_fmt(lo, '-inf')}, "
            f"{_fmt(hi, 'inf')}{right}{u}, got {got}"
        )
