"""Typed configuration from plain YAML data: frozen dataclasses, validated, with file:field errors.

``from_data(cls, data, source)`` builds ``cls`` from the mapping ``data`` (as ``yaml.safe_load``
returns it). Every problem raises :class:`ProfileError` naming ``source``, the dotted field path
and what is allowed: unknown keys, missing keys, wrong types, and values outside the ranges a field
declares with ``field(metadata={"range": (lo, hi)})`` or ``{"choices": (...)}``.
"""

from __future__ import annotations

import dataclasses
import types
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

import yaml

from graspctl.errors import ProfileError

T = TypeVar("T")


def rng(lo: float | None, hi: float | None, **extra: Any) -> dict[str, Any]:
    """Field metadata: the value must lie in [lo, hi] (None = unbounded)."""
    return {"range": (lo, hi), **extra}


def read_yaml(path: Path) -> Any:
    """Read a YAML file, turning every OS and syntax error into one ProfileError line."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProfileError(str(path), None, "file not found") from None
    except OSError as e:
        raise ProfileError(str(path), None, f"cannot read: {e.strerror or e}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ProfileError(str(path), None, f"not valid YAML{where}: {problem}") from None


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


def _convert(tp: Any, value: Any, source: str, path: str, meta: Mapping[str, Any]) -> Any:
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors: list[ProfileError] = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(arg, value, source, path, meta)
            except ProfileError as e:
                errors.append(e)
        if len(errors) == 1:
            raise errors[0]
        raise ProfileError(source, path, f"expected {_type_name(tp)}, got {value!r}")
    if origin is Literal:
        allowed = get_args(tp)
        if value not in allowed:
            raise ProfileError(
                source,
                path,
                f"{value!r} is not allowed; use one of: {', '.join(map(str, allowed))}",
            )
        return value
    if dataclasses.is_dataclass(tp):
        return from_data(tp, value, source, path)  # type: ignore[arg-type]
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list | tuple):
            raise ProfileError(source, path, f"expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(
                _convert(args[0], v, source, f"{path}[{i}]", meta) for i, v in enumerate(value)
            )
        if len(value) != len(args):
            raise ProfileError(
                source, path, f"expected a list of {len(args)} values, got {value!r}"
            )
        out = tuple(
            _convert(a, v, source, f"{path}[{i}]", meta)
            for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
        return out
    if origin in (dict, Mapping):
        ktp, vtp = get_args(tp)
        if not isinstance(value, dict):
            raise ProfileError(source, path, f"expected a mapping, got {value!r}")
        return {
            _convert(ktp, k, source, f"{path}.{k}", {}): _convert(
                vtp, v, source, f"{path}.{k}", meta
            )
            for k, v in value.items()
        }
    if tp is bool:
        if not isinstance(value, bool):
            raise ProfileError(source, path, f"expected true or false, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ProfileError(source, path, f"expected a number, got {value!r}")
        value = float(value)
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ProfileError(source, path, f"expected an integer, got {value!r}")
    elif tp is str:
        if not isinstance(value, str):
            raise ProfileError(source, path, f"expected a string, got {value!r}")
    elif tp is Any:
        return value
    else:  # pragma: no cover - a field type this loader does not know is a programming error
        raise TypeError(f"unsupported config type {tp!r} at {path}")
    lo, hi = meta.get("range", (None, None))
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise ProfileError(source, path, f"{value!r} is out of range; allowed [{lo_s}, {hi_s}]")
    return value


def from_data(cls: type[T], data: Any, source: str, path: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``, validating as described above."""
    if not isinstance(data, dict):
        raise ProfileError(source, path or None, f"expected a mapping, got {type(data).__name__}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = [k for k in data if k not in fields]
    if unknown:
        key = unknown[0]
        raise ProfileError(
            source,
            f"{path}.{key}" if path else str(key),
            f"unknown key; allowed keys: {', '.join(fields)}",
        )
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        fpath = f"{path}.{name}" if path else name
        if name not in data:
            no_default = (
                f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
            )
            if no_default:
                raise ProfileError(source, fpath, "missing (required)")
            continue
        kwargs[name] = _convert(hints[name], data[name], source, fpath, f.metadata)
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if callable(check):
        problem = check()
        if problem:
            field_name, message = problem
            raise ProfileError(source, f"{path}.{field_name}" if path else field_name, message)
    return obj


def to_data(obj: Any) -> Any:
    """The inverse of :func:`from_data`: plain YAML-able data (tuples become lists)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_data(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [to_data(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_data(v) for k, v in obj.items()}
    return obj


__all__ = ["from_data", "read_yaml", "rng", "to_data"]
