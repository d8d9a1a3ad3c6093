"""Reading a user's YAML file with bounded time and memory; every failure is one ProfileError line.

Profiles and calibration files come from users, so the reader trusts nothing:

- only a regular file is read (``/dev/zero``, a pipe or a folder is refused before any read), and
  at most :data:`MAX_FILE_BYTES` of it (checked on the size and again on the bytes read);
- the bytes must be UTF-8 text (binary garbage is one line, not a UnicodeDecodeError);
- the YAML loader is PyYAML's safe loader with limits: nesting depth (:data:`MAX_DEPTH`), alias
  uses (:data:`MAX_ALIASES`) and the number of values the document expands to with its aliases
  (:data:`MAX_NODES`; a "billion laughs" bomb stops at the first level that exceeds it), numbers
  of at most :data:`MAX_NUMBER_CHARS` characters (Python refuses to parse integers of over 4,300
  digits with a ValueError; a 20,000-digit one is a user's mistake, not a crash), no duplicate
  keys (PyYAML silently keeps the last one), and recursive aliases refused;
- numbers are read as YAML 1.2 writes them: PyYAML implements YAML 1.1, where ``4e-1`` (no dot)
  is a string, so a YAML 1.2 float resolver is added (``1.0e-05``, ``.5``, ``.nan`` work as before;
  NaN and infinities are then refused by :mod:`graspctl.config`).
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer, ComposerError
from yaml.constructor import ConstructorError, SafeConstructor
from yaml.error import Mark
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import Resolver
from yaml.scanner import Scanner

from graspctl.errors import ProfileError
from graspctl.regular_file import SPECIAL, NotARegularFile, open_regular

MAX_FILE_BYTES = 256 * 1024
"""Profiles are ~4 KB and calibration files ~10 KB; a quarter megabyte parses in well under a
second with the pure-Python loader, so a file that is too big is refused, not slowly parsed."""
MAX_DEPTH = 32
"""Nesting levels (profiles use 5)."""
MAX_ALIASES = 200
MAX_NODES = 20_000
"""Values in the document with every alias expanded (profiles hold ~300)."""
MAX_NUMBER_CHARS = 64

_YAML12_FLOAT = re.compile(
    r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)[eE][-+]?[0-9]+$"
    r"|^[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)$"
    r"|^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$"
)
"""YAML 1.2 core-schema floats; PyYAML's own (1.1) resolver runs first and this catches the
exponent forms it leaves as strings (``4e-1``, ``1E5``, ``2.5e3``)."""


class _Limits(Composer, SafeConstructor, Resolver):
    """PyYAML's safe composer, constructor and resolver with the limits of the module docstring;
    the parser (events) is mixed in below."""

    def _init_limits(self) -> None:
        Composer.__init__(self)
        SafeConstructor.__init__(self)
        Resolver.__init__(self)
        self._depth = 0
        self._aliases = 0
        self._expanded = 0
        self._sizes: dict[Node, int] = {}

    def _count(self, n: int, mark: Mark) -> None:
        # Running total, so a long list or an alias bomb stops as soon as it passes the cap.
        self._expanded += n
        if self._expanded > MAX_NODES:
            raise ComposerError(
                None,
                None,
                f"more than {MAX_NODES} values, counting each alias as what it repeats",
                mark,
            )

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        mark = self.peek_event().start_mark  # type: ignore[attr-defined]  # the parser mixed in
        if self.check_event(AliasEvent):  # type: ignore[attr-defined]
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise ComposerError(None, None, f"more than {MAX_ALIASES} aliases", mark)
            node = super().compose_node(parent, index)
            size = None if node is None else self._sizes.get(node)
            if size is None:
                raise ComposerError(None, None, "an alias refers to its own anchor", mark)
            self._count(size, mark)
            return node
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise ComposerError(None, None, f"nested deeper than {MAX_DEPTH} levels", mark)
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        if isinstance(node, SequenceNode):
            size = 1 + sum(self._sizes[c] for c in node.value)
        elif isinstance(node, MappingNode):
            size = 1 + sum(self._sizes[k] + self._sizes[v] for k, v in node.value)
        else:
            size = 1
        if node is not None:
            self._sizes[node] = size
        self._count(1, mark)
        return node

    def construct_number(self, node: ScalarNode) -> Any:
        text = self.construct_scalar(node)
        if len(text) > MAX_NUMBER_CHARS:
            raise ConstructorError(
                None,
                None,
                f"a number of {len(text)} characters; at most {MAX_NUMBER_CHARS}",
                node.start_mark,
            )
        if node.tag.endswith(":int"):
            return self.construct_yaml_int(node)
        return self.construct_yaml_float(node)

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if not isinstance(key_node, ScalarNode) or key_node.tag.endswith(":merge"):
                continue  # complex keys: the base class refuses them (unhashable)
            key = self.construct_object(key_node)
            if key in seen:
                raise ConstructorError(
                    "while reading a mapping",
                    node.start_mark,
                    f"duplicate key {key!r}",
                    key_node.start_mark,
                )
            seen.add(key)
        return super().construct_mapping(node, deep)


_Limits.add_implicit_resolver("tag:yaml.org,2002:float", _YAML12_FLOAT, list("-+0123456789."))
# (the stubs type constructors for PyYAML's own loader classes only)
_Limits.add_constructor("tag:yaml.org,2002:int", _Limits.construct_number)  # type: ignore[type-var]
_Limits.add_constructor("tag:yaml.org,2002:float", _Limits.construct_number)  # type: ignore[type-var]

try:  # libyaml's parser: the same events, scanned ~5x faster than PyYAML's pure-Python scanner
    from yaml._yaml import CParser

    class _LimitedLoader(_Limits, CParser):
        def __init__(self, stream: str) -> None:
            CParser.__init__(self, stream)
            self._init_limits()

except ImportError:  # pragma: no cover - PyYAML built without libyaml

    class _LimitedLoader(_Limits, Reader, Scanner, Parser):  # type: ignore[no-redef]
        def __init__(self, stream: str) -> None:
            Reader.__init__(self, stream)
            Scanner.__init__(self)
            Parser.__init__(self)
            self._init_limits()


def read_bytes(path: Path, max_bytes: int = MAX_FILE_BYTES) -> bytes:
    """``path.read_bytes()`` for user files: only a regular file (ProfileError for a device, pipe
    or folder, checked before opening) of at most ``max_bytes`` (ProfileError beyond). A missing
    or unreadable file raises FileNotFoundError / OSError as ``Path.read_bytes`` does, and a path
    holding a NUL byte ValueError, so callers keep their own wording for those."""
    src = str(path)
    try:
        f = open_regular(path)
    except NotARegularFile as e:
        why = "is a folder; give a YAML file" if e.kind == "folder" else SPECIAL
        raise ProfileError(src, None, why) from None
    with f:
        size = os.fstat(f.fileno()).st_size
        if size > max_bytes:
            raise ProfileError(src, None, f"{size} bytes; at most {max_bytes} are read")
        data = f.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise ProfileError(src, None, f"more than {max_bytes} bytes; at most that many are read")
    return data


def read_text(path: Path, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of the regular file ``path``, at most ``max_bytes`` long; every failure is
    one ProfileError."""
    src = str(path)
    try:
        data = read_bytes(path, max_bytes)
    except FileNotFoundError:
        raise ProfileError(src, None, "file not found") from None
    except ValueError:  # os.stat on a path holding a NUL byte
        raise ProfileError(src, None, "not a usable path (it holds a NUL byte)") from None
    except OSError as e:
        raise ProfileError(src, None, f"cannot read: {e.strerror or e}") from None
    return decode(data, src)


def decode(data: bytes, source: str) -> str:
    """UTF-8 text (a leading BOM dropped); binary garbage is one ProfileError line."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ProfileError(
            source,
            None,
            f"not UTF-8 text (byte {e.start} is {data[e.start]:#04x}); give a YAML file",
        ) from None


def parse_yaml(text: str, source: str) -> Any:
    """Parse one YAML document with the limits above; errors name ``source`` and the line."""
    loader: _LimitedLoader | None = None
    try:
        loader = _LimitedLoader(text)  # the reader checks for unprintable characters here
        return loader.get_single_data()
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = e.problem or e.context or "syntax error"
        raise ProfileError(source, None, f"not valid YAML{where}: {_one_line(problem)}") from None
    except yaml.reader.ReaderError as e:
        raise ProfileError(
            source,
            None,
            f"not valid YAML: character {e.character!r} at position {e.position} is not allowed",
        ) from None
    except yaml.YAMLError as e:
        raise ProfileError(source, None, f"not valid YAML: {_one_line(str(e))}") from None
    except (ValueError, OverflowError, RecursionError) as e:
        # Should the limits above miss a case, the user still gets one line, not a traceback.
        raise ProfileError(source, None, f"not readable YAML: {_one_line(str(e))}") from None
    finally:
        if loader is not None:
            loader.dispose()


def read_yaml(path: Path, max_bytes: int = MAX_FILE_BYTES) -> Any:
    """Read and parse a YAML file; every OS, size, encoding and syntax error is one ProfileError."""
    return parse_yaml(read_text(path, max_bytes), str(path))


def _one_line(text: str) -> str:
    line = " ".join(text.split())
    return line if len(line) <= 200 else line[:197] + "..."


__all__ = ["MAX_FILE_BYTES", "decode", "parse_yaml", "read_bytes", "read_text", "read_yaml"]
