"""Atomic file writes: a file dessim writes is either the old one or the whole new one.

Every file dessim writes outside a study (plans, imported scenarios, MCAP traces,
CSV tables, pictures) goes through :func:`atomic_write`. The new content goes to
a temporary file in the same folder, created with an unpredictable name by
:func:`tempfile.mkstemp` (``O_EXCL``, mode 0600 widened to the umask's default,
or to the mode of the file it replaces), flushed and fsynced, then moved over the
target with :func:`os.replace` and the folder fsynced. Any exception while writing
(including ``KeyboardInterrupt``) removes the temporary and leaves an existing
target untouched.

What the target may be (docs/formats.md, "Output files"), looked at with
:func:`os.lstat` before anything is written:

* missing, or a regular file: written atomically as above; a replaced file keeps
  its permission bits (and, for root, its owner);
* a character device or a FIFO (``/dev/stdout``, ``/dev/null``, a named pipe): written
  to in place, never replaced (there is nothing to keep atomic);
* a symbolic link: refused; dessim never writes through a link (it would replace the
  link by a file, or change a file elsewhere), give the target's own path;
* anything else (a folder, a socket, a block device): refused.

:func:`refuse_overwriting_inputs` refuses, before a command reads anything, an output
path that is one of the command's inputs (the same file by device and inode, so
through links and ``..`` too): writing it would destroy the input.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from dessim.errors import InputError


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _fsync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # some systems cannot open folders; the rename is still atomic
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _reason(error: OSError) -> str:
    return error.strerror or type(error).__name__


def file_kind(mode: int) -> str:
    """What a ``st_mode`` is, in words (``a symbolic link``, ``a FIFO``, …)."""
    for test, words in (
        (stat.S_ISREG, "a regular file"),
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return words
    return "not a regular file"


def output_status(path: str | Path, what: str = "the file") -> os.stat_result | None:
    """``lstat`` of an output path, None if it does not exist; an InputError naming it
    unless it is a regular file, a character device or a FIFO (see the module docstring)."""
    try:
        status = os.lstat(path)
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as error:  # ValueError: an embedded NUL
        reason = _reason(error) if isinstance(error, OSError) else "not a valid path"
        raise InputError(str(path), f"cannot write {what}: {reason}") from None
    mode = status.st_mode
    if stat.S_ISLNK(mode):
        raise InputError(
            str(path),
            f"cannot write {what}: it is a symbolic link (to {os.readlink(path)!r}); dessim "
            "does not write through links: give the target's own path",
        )
    if stat.S_ISDIR(mode):
        raise InputError(str(path), f"cannot write {what}: it is a directory")
    if not (stat.S_ISREG(mode) or stat.S_ISCHR(mode) or stat.S_ISFIFO(mode)):
        raise InputError(str(path), f"cannot write {what}: it is {file_kind(mode)}")
    return status


def is_stream(path: str | Path) -> bool:
    """``path`` is a character device or a FIFO: written in place, never read back."""
    try:
        mode = os.lstat(path).st_mode
    except (OSError, ValueError):
        return False
    return stat.S_ISCHR(mode) or stat.S_ISFIFO(mode)


@contextlib.contextmanager
def _write_in_place(path: Path, mode: str, what: str, encoding: str) -> Iterator[IO[Any]]:
    """Write to a character device or a FIFO as it is (opening a FIFO waits for a reader)."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NOFOLLOW | os.O_NOCTTY)
    except OSError as error:
        raise InputError(str(path), f"cannot write {what}: {_reason(error)}") from None
    try:
        kind = os.fstat(fd).st_mode
        if not (stat.S_ISCHR(kind) or stat.S_ISFIFO(kind)):  # changed since it was looked at
            raise InputError(str(path), f"cannot write {what}: it is {file_kind(kind)}")
        if mode == "wb":
            stream: IO[Any] = os.fdopen(fd, "wb")
        else:
            stream = os.fdopen(fd, "w", encoding=encoding, newline="")
        fd = -1
        with stream:
            yield stream
            stream.flush()
    except OSError as error:
        raise InputError(str(path), f"cannot write {what}: {_reason(error)}") from None
    finally:
        if fd >= 0:
            os.close(fd)


@contextlib.contextmanager
def atomic_write(
    path: str | Path, mode: str = "wb", *, what: str = "the file", encoding: str = "utf-8"
) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` for writing; on success it replaces ``path``.

    ``mode`` is ``"wb"`` or ``"w"`` (text, ``encoding``). An ``OSError`` while
    creating, writing or replacing becomes an :class:`InputError` naming ``path``
    (``cannot write <what>: <reason>``); other exceptions propagate unchanged.
    Either way the temporary file is removed and an existing ``path`` is unchanged.
    A character device or FIFO is written in place; a symbolic link or another kind
    of file is refused (the module docstring has the rules).
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_write: mode must be 'wb' or 'w', not {mode!r}")
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    status = output_status(target, what)
    if status is not None and not stat.S_ISREG(status.st_mode):
        with _write_in_place(target, mode, what, encoding) as device:
            yield device
        return
    try:
        fd, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except FileNotFoundError:
        raise InputError(
            str(path), f"cannot write {what}: the folder {str(folder)!r} does not exist"
        ) from None
    except OSError as error:
        raise InputError(str(path), f"cannot write {what}: {_reason(error)}") from None
    try:
        with contextlib.suppress(OSError):
            if status is None:
                os.fchmod(fd, _umask_mode())
            else:  # the replaced file's permissions (and owner, when we may set it)
                os.fchmod(fd, stat.S_IMODE(status.st_mode))
                if os.geteuid() == 0:
                    os.fchown(fd, status.st_uid, status.st_gid)
        if mode == "wb":
            stream: IO[Any] = os.fdopen(fd, "wb")
        else:
            stream = os.fdopen(fd, "w", encoding=encoding, newline="")
        with stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        output_status(target, what)  # still not a link or a folder (it could have changed)
        os.replace(temporary, target)
    except BaseException as error:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        if isinstance(error, OSError):
            raise InputError(str(path), f"cannot write {what}: {_reason(error)}") from None
        raise
    _fsync_folder(folder)


def write_text_atomic(path: str | Path, text: str, *, what: str = "the file") -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_write(path, "w", what=what) as stream:
        stream.write(text)


def _identity(path: str) -> tuple[int, int] | None:
    """(device, inode) of the file ``path`` names (links followed), None if there is none."""
    try:
        status = os.stat(path)
    except (OSError, ValueError):
        return None
    return status.st_dev, status.st_ino


def refuse_overwriting_inputs(inputs: Iterable[str], outputs: Iterable[str]) -> None:
    """An InputError naming the first output that is one of ``inputs`` (the same file,
    whatever path reaches it) or another output; call it before reading anything."""
    seen: dict[tuple[int, int], str] = {}
    for name in inputs:
        identity = _identity(name)
        if identity is not None:
            seen.setdefault(identity, name)
    written: dict[str, str] = {}
    for name in outputs:
        identity = _identity(name)
        if identity is not None and identity in seen and not is_stream(name):
            raise InputError(
                name,
                f"is also an input of this command ({seen[identity]}); writing it would "
                "destroy the input: choose another output file",
            )
        key = os.path.realpath(name)
        if key in written and not is_stream(name):
            raise InputError(name, f"is given as two outputs ({written[key]} and {name})")
        written[key] = name
