"""Files a user names: read only if regular, written whole, never over the input.

A FIFO blocks ``open`` until a writer comes, and a device such as ``/dev/zero`` never ends, so
every reader of user files (profiles, logs, CSV imports, a log's header sniff) checks first. The
check and the open are two steps: the file is opened with ``O_NONBLOCK`` (a path swapped for a
pipe in between does not wait) and checked again through its descriptor. Callers turn
:class:`NotARegularFile` into their own one-line error.

An output (a recovered log, an imported one, a trial's log) is checked before any work
(:func:`output_problem`: not the input under another name, not a folder or device, an existing
file only with ``--force``), and a written one goes to a temporary file beside it that is moved
over it when complete (:func:`replacing`), so a failure leaves what was there.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO, Literal

from graspctl.errors import RecordingError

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


def same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file: the same path, or a symbolic or hard link to it
    (the same device and inode; comparing resolved paths misses a hard link)."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):  # one does not exist (yet), or a path holds a NUL byte
        pass
    try:
        return Path(a).resolve() == Path(b).resolve()
    except (OSError, ValueError, RuntimeError):  # RuntimeError: a symlink loop
        return False


@contextlib.contextmanager
def replacing(dst: Path) -> Iterator[Path]:
    """A new temporary file beside ``dst`` to write instead of it; moved over ``dst`` when the
    block ends without an error (``os.replace``: ``dst`` is then the old file or the whole new
    one, never half of either), deleted when it raises. A RecordingError names ``dst``."""
    dst = Path(dst)
    try:
        dst.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{dst.name}.", suffix=".part", dir=dst.parent)
        os.close(fd)
    except OSError as e:
        raise RecordingError(f"{dst}: cannot write: {e.strerror or e}") from None
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, _mode(dst))  # mkstemp's 0600 would make a private log
        os.replace(tmp, dst)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise RecordingError(f"{dst}: cannot write: {e.strerror or e}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _mode(dst: Path) -> int:
    """The permissions the output gets: those of the file it replaces, else the umask's."""
    try:
        return stat.S_IMODE(os.stat(dst).st_mode)
    except OSError:
        umask = os.umask(0o022)  # os.umask is the only way to read it; set back at once
        os.umask(umask)
        return 0o666 & ~umask


def output_problem(dst: Path, force: bool, source: Path | None = None) -> str | None:
    """Why ``dst`` may not be written (one line, after the path), or None: it is ``source``
    under any name, it is a folder or a device, pipe or socket, or it exists without ``force``."""
    if source is not None and same_file(dst, source):
        return "is the input; give another output"
    if dst.exists() or dst.is_symlink():
        if dst.is_dir():
            return "is a folder; give a file"
        if dst.exists() and not dst.is_file():
            return SPECIAL + "; give another output"
        if not force:
            return "already exists; pass --force to overwrite it, or give another output"
    return None
