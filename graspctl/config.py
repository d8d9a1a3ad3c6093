"""Typed configuration from plain data: frozen dataclasses, validated, with file:field errors.

``from_data(cls, data, source)`` builds ``cls`` from the mapping ``data`` (as a YAML or JSON
reader returns it) and reports **every** problem at once: unknown keys, missing keys, wrong types,
numbers that are not finite (NaN and infinities are refused everywhere: a NaN compares false with
every bound and would pass a range check, switching a safety ceiling off), values outside the
ranges a field declares with ``field(metadata=rng(lo, hi))`` or outside a ``Literal``, unsafe
names (``metadata=name_field()``: they become file names), and the cross-field checks of each
dataclass's ``validate()`` (run once its own fields are valid). One problem raises
:class:`ProfileError`; several raise :class:`ProfileErrors`, whose text is one line per problem,
``FILE: field.path: what is allowed``.

This module is pure (no YAML, no files): the control core's parameter types use :func:`rng`.
Reading files is :mod:`graspctl.yamlfile`'s job; :func:`read_yaml` forwards there lazily.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import reprlib
import types
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

from graspctl.errors import ProfileError

if TYPE_CHECKING:
    from pathlib import Path

T = TypeVar("T")

Problems = tuple[str, str] | Sequence[tuple[str, str]] | None
"""What a dataclass's ``validate()`` returns: nothing, one (field, message), or a list of them."""

MAX_REPORTED = 50
"""Errors listed per file; a count of the rest follows (a 1 MB file of junk must not print 1 MB)."""
MAX_STRING_CHARS = 2000
"""Default cap on any string value (labels, notes, ports)."""

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
"""Names that become file and folder names (logs, calibration, renders): no separators, no
``..``, no NUL, no leading dot or dash, at most 64 characters."""


def rng(lo: float | None, hi: float | None, **extra: Any) -> dict[str, Any]:
    """Field metadata: the value must lie in [lo, hi] (None = unbounded; never NaN or inf)."""
    return {"range": (lo, hi), **extra}


def name_field(**extra: Any) -> dict[str, Any]:
    """Field metadata for a string that becomes part of a file name."""
    return {"name": True, **extra}


def safe_name_problem(value: str) -> str | None:
    """Why ``value`` cannot be a file name component, or None if it can."""
    if NAME_PATTERN.fullmatch(value) is None or ".." in value:
        return (
            f"{show(value)} cannot be used as a name; use 1-64 letters, digits, '_', '-' or "
            "'.' (no '/', no '..', not starting with '.' or '-')"
        )
    return None


class _Shower(reprlib.Repr):
    """repr for error messages: short, and safe on 20,000-digit integers (repr raises there)."""

    def __init__(self) -> None:
        super().__init__()
        self.maxstring = 60
        self.maxother = 60
        self.maxlist = self.maxtuple = self.maxdict = 6
        self.maxlevel = 3

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > 200:
            return f"<an integer of about {int(x.bit_length() * math.log10(2)) + 1} digits>"
        return super().repr_int(x, level)


_SHOWER = _Shower()


def show(value: Any) -> str:
    """A short one-line rendering of a user's value for an error message."""
    return _SHOWER.repr(value)


class ProfileErrors(ProfileError):
    """Several problems in one file; ``errors`` holds each, ``str()`` is one line per problem."""

    def __init__(self, errors: Sequence[ProfileError]) -> None:
        first = errors[0]
        super().__init__(first.source, first.field, first.problem)
        self.errors: tuple[ProfileError, ...] = tuple(errors)

    def __str__(self) -> str:
        lines = [str(e) for e in self.errors[:MAX_REPORTED]]
        if len(self.errors) > MAX_REPORTED:
            more = len(self.errors) - MAX_REPORTED
            lines.append(f"{self.source}: ... and {more} more problems")
        return "\n".join(lines)


def raise_all(errors: Sequence[ProfileError]) -> None:
    """Raise nothing, the one error, or all of them as :class:`ProfileErrors`."""
    if len(errors) == 1:
        raise errors[0]
    if errors:
        raise ProfileErrors(errors)


def read_yaml(path: Path) -> Any:
    """Read a YAML file with every limit of :func:`graspctl.yamlfile.read_yaml`."""
    from graspctl.yamlfile import read_yaml as read  # lazy: the core imports this module

    return read(path)


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(_type_name(a) for a in get_args(tp))
    if tp is type(None):
        return "null"
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    if origin is tuple:
        return "a list"
    if origin in (dict, Mapping):
        return "a mapping"
    return getattr(tp, "__name__", str(tp))


class _Invalid:
    """Marks a value that failed; its errors are already recorded."""


_INVALID = _Invalid()


class _Builder:
    """One from_data run: the source name and every error found so far."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.errors: list[ProfileError] = []

    def fail(self, path: str, problem: str) -> _Invalid:
        self.errors.append(ProfileError(self.source, path or None, problem))
        return _INVALID

    def convert(self, tp: Any, value: Any, path: str, meta: Mapping[str, Any]) -> Any:
        origin = get_origin(tp)
        if origin in (Union, types.UnionType):
            return self._union(tp, value, path, meta)
        if origin is Literal:
            allowed = get_args(tp)
            if isinstance(value, bool | int | float | str) and value in allowed:
                return value
            return self.fail(
                path, f"{show(value)} is not allowed; use one of: {', '.join(map(str, allowed))}"
            )
        if dataclasses.is_dataclass(tp):
            return self.dataclass(tp, value, path)  # type: ignore[arg-type]
        if origin is tuple:
            return self._tuple(tp, value, path, meta)
        if origin in (dict, Mapping):
            return self._dict(tp, value, path, meta)
        return self._scalar(tp, value, path, meta)

    def _union(self, tp: Any, value: Any, path: str, meta: Mapping[str, Any]) -> Any:
        args = [a for a in get_args(tp) if a is not type(None)]
        if value is None and len(args) < len(get_args(tp)):
            return None
        if len(args) == 1:
            return self.convert(args[0], value, path, meta)
        for arg in args:
            trial = _Builder(self.source)
            out = trial.convert(arg, value, path, meta)
            if not trial.errors:
                return out
        return self.fail(path, f"expected {_type_name(tp)}, got {show(value)}")

    def _tuple(self, tp: Any, value: Any, path: str, meta: Mapping[str, Any]) -> Any:
        args = get_args(tp)
        if not isinstance(value, list | tuple):
            return self.fail(path, f"expected a list, got {show(value)}")
        if len(args) == 2 and args[1] is Ellipsis:
            types_ = [args[0]] * len(value)
        elif len(value) != len(args):
            return self.fail(path, f"expected a list of {len(args)} values, got {show(value)}")
        else:
            types_ = list(args)
        out = [
            self.convert(a, v, f"{path}[{i}]", meta)
            for i, (a, v) in enumerate(zip(types_, value, strict=True))
        ]
        return _INVALID if any(o is _INVALID for o in out) else tuple(out)

    def _dict(self, tp: Any, value: Any, path: str, meta: Mapping[str, Any]) -> Any:
        ktp, vtp = get_args(tp)
        if not isinstance(value, dict):
            return self.fail(path, f"expected a mapping, got {show(value)}")
        out: dict[Any, Any] = {}
        ok = True
        for k, v in value.items():
            kpath = f"{path}.{show(k) if not isinstance(k, str) else _key(k)}"
            key = self.convert(ktp, k, kpath, {})
            val = self.convert(vtp, v, kpath, meta)
            if key is _INVALID or val is _INVALID:
                ok = False
            else:
                out[key] = val
        return out if ok else _INVALID

    def _scalar(self, tp: Any, value: Any, path: str, meta: Mapping[str, Any]) -> Any:
        if tp is Any:
            return value
        if tp is bool:
            if not isinstance(value, bool):
                return self.fail(path, f"expected true or false, got {show(value)}")
            return value
        if tp is str:
            return self._string(value, path, meta)
        if tp is float:
            if isinstance(value, bool) or not isinstance(value, int | float):
                return self.fail(path, f"expected a number, got {show(value)}")
            try:
                value = float(value)
            except OverflowError:  # an int too large for a float
                return self.fail(path, f"{show(value)} is out of range{_allowed(meta)}")
            if not math.isfinite(value):
                return self.fail(
                    path, f"{value!r} is not allowed; give a finite number{_allowed(meta)}"
                )
        elif tp is int:
            if isinstance(value, bool) or not isinstance(value, int):
                return self.fail(path, f"expected an integer, got {show(value)}")
        else:  # pragma: no cover - a field type this loader does not know is a programming error
            raise TypeError(f"unsupported config type {tp!r} at {path}")
        lo, hi = meta.get("range", (None, None))
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            return self.fail(path, f"{show(value)} is out of range{_allowed(meta)}")
        return value

    def _string(self, value: Any, path: str, meta: Mapping[str, Any]) -> Any:
        if not isinstance(value, str):
            return self.fail(path, f"expected a string, got {show(value)}")
        cap = int(meta.get("max_chars", MAX_STRING_CHARS))
        if len(value) > cap:
            return self.fail(path, f"a string of {len(value)} characters; at most {cap}")
        if any((ord(c) < 32 and c not in "\n\t") or ord(c) == 127 for c in value):
            return self.fail(path, f"{show(value)} holds control characters; use plain text")
        if meta.get("name"):
            problem = safe_name_problem(value)
            if problem:
                return self.fail(path, problem)
        return value

    def dataclass(self, cls: type[Any], data: Any, path: str) -> Any:
        if not isinstance(data, dict):
            what = "nothing" if data is None else type(data).__name__
            return self.fail(path, f"expected a mapping, got {what}")
        hints = _hints(cls)  # type: ignore[arg-type]  # classes are hashable
        fields = {f.name: f for f in dataclasses.fields(cls)}
        before = len(self.errors)
        for key in data:
            if key not in fields:
                shown = _key(key) if isinstance(key, str) else show(key)
                self.fail(
                    f"{path}.{shown}" if path else shown,
                    f"unknown key; allowed keys: {', '.join(fields)}",
                )
        kwargs: dict[str, Any] = {}
        for name, f in fields.items():
            fpath = f"{path}.{name}" if path else name
            if name not in data:
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    self.fail(fpath, "missing (required)")
                continue
            kwargs[name] = self.convert(hints[name], data[name], fpath, f.metadata)
        if len(self.errors) > before:
            return _INVALID
        obj = cls(**kwargs)
        check = getattr(obj, "validate", None)
        if callable(check):
            for field_name, message in _problems(check()):
                self.fail(f"{path}.{field_name}" if path else field_name, message)
        return _INVALID if len(self.errors) > before else obj


@functools.cache
def _hints(cls: type[Any]) -> dict[str, Any]:
    # Resolving string annotations compiles each one: cached, a profile loads ~10x faster.
    return get_type_hints(cls)


def _key(k: str) -> str:
    """A mapping key in a field path: as written when short and plain, else shown."""
    return k if len(k) <= 64 and k.isprintable() and "." not in k else show(k)


def _allowed(meta: Mapping[str, Any]) -> str:
    lo, hi = meta.get("range", (None, None))
    if lo is None and hi is None:
        return ""
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"; allowed [{lo_s}, {hi_s}]"


def _problems(result: Problems) -> list[tuple[str, str]]:
    if result is None:
        return []
    if isinstance(result, tuple) and len(result) == 2 and isinstance(result[0], str):
        return [(result[0], str(result[1]))]
    return [(str(f), str(m)) for f, m in result]


def from_data(cls: type[T], data: Any, source: str, path: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``, validating as described above.

    Raises :class:`ProfileError` for one problem, :class:`ProfileErrors` for several."""
    builder = _Builder(source)
    obj = builder.dataclass(cls, data, path)
    raise_all(builder.errors)
    assert not isinstance(obj, _Invalid)
    return obj  # type: ignore[no-any-return]


def to_data(obj: Any) -> Any:
    """The inverse of :func:`from_data`: plain YAML-able data (tuples become lists)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_data(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_data(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_data(v) for k, v in obj.items()}
    return obj


__all__ = [
    "ProfileErrors",
    "Problems",
    "from_data",
    "name_field",
    "raise_all",
    "read_yaml",
    "rng",
    "safe_name_problem",
    "show",
    "to_data",
]
