"""Opening a file a user names, only if it is a regular file.

A FIFO blocks ``open`` until a writer comes, and a device such as ``/dev/zero`` never ends, so
every reader of user files (profiles, logs, CSV imports, a log's header sniff) checks first. The
check and the open are two steps: the file is opened with ``O_NONBLOCK`` (a path swapped for a
pipe in between does not wait) and checked again through its descriptor. Callers turn
:class:`NotARegularFile` into their own one-line error.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import BinaryIO, Literal

SPECIAL = "not a regular file (a device, pipe or socket)"
"""How the errors say a device, pipe or socket was given."""


class NotARegularFile(OSError):
    """``path`` is a folder (``kind`` "folder") or a device, pipe or socket ("special")."""

    def __init__(self, path: Path | str, kind: Literal["folder", "special"]) -> None:
        super().__init__(f"{path}: {'is a folder' if kind == 'folder' else SPECIAL}")
        self.path = str(path)
        self.kind = kind


def open_regular(path: Path | str) -> BinaryIO:
    """``open(path, "rb")`` for a regular file only (:class:`NotARegularFile` otherwise). A
    missing or unreadable file raises FileNotFoundError / OSError as ``open`` does, and a path
    holding a NUL byte ValueError, so callers keep their own wording for those."""
    st = os.stat(path)
    if stat.S_ISDIR(st.st_mode):
        raise NotARegularFile(path, "folder")
    if not stat.S_ISREG(st.st_mode):
        raise NotARegularFile(path, "special")
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    f = os.fdopen(fd, "rb")
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        f.close()
        raise NotARegularFile(path, "special")
    return f
