"""Atomic file writes: a file dessim writes is either the old one or the whole new one.

Every file dessim writes outside a study (plans, imported scenarios, MCAP traces,
CSV tables, pictures) goes through :func:`atomic_write`. The new content goes to
a temporary file in the same folder, created with an unpredictable name by
:func:`tempfile.mkstemp` (``O_EXCL``, mode 0600 widened to the umask's default),
flushed and fsynced, then moved over the target with :func:`os.replace` and the
folder fsynced. Any exception while writing (including ``KeyboardInterrupt``)
removes the temporary and leaves an existing target untouched.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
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


@contextlib.contextmanager
def atomic_write(
    path: str | Path, mode: str = "wb", *, what: str = "the file", encoding: str = "utf-8"
) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` for writing; on success it replaces ``path``.

    ``mode`` is ``"wb"`` or ``"w"`` (text, ``encoding``). An ``OSError`` while
    creating, writing or replacing becomes an :class:`InputError` naming ``path``
    (``cannot write <what>: <reason>``); other exceptions propagate unchanged.
    Either way the temporary file is removed and an existing ``path`` is unchanged.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_write: mode must be 'wb' or 'w', not {mode!r}")
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise InputError(str(path), f"cannot write {what}: it is a directory")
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
            os.fchmod(fd, _umask_mode())
        if mode == "wb":
            stream: IO[Any] = os.fdopen(fd, "wb")
        else:
            stream = os.fdopen(fd, "w", encoding=encoding, newline="")
        with stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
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
