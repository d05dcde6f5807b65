"""What dessim wrote in a results folder, and which run is writing it now.

``manifest.json`` lists every file dessim wrote in the folder, by path relative
to the folder (POSIX separators), with its size in bytes and its SHA-256, plus
the SHA-256 of the study (its results-relevant resolved mapping), the dessim
version and the folders dessim made. It is rewritten atomically each time a
file lands, and a file is entered *before* it is moved into place, so any file
at a dessim path that the manifest does not list was not written by dessim.
Files that worker processes write themselves (traces, plan plots) are entered
as expected (size and hash null) before the work is sent and completed when it
returns. Starting over (``force``) deletes exactly the listed files; resuming
checks the stored plans and parts against their hashes.

``.dessim.lock`` is an advisory lock (``fcntl.flock``, POSIX) held for the
whole of a run or a report rebuild; it holds the PID and host of the holder, so
a second run on the same folder is refused naming the first. A lock file that
no process holds (its run was killed) is simply taken over. The lock is never
entered in the manifest (an entry naming it, or the manifest, is ignored), so
starting over never removes the lock of a running study.

Nothing inside a results folder is followed: the lock, the manifest, every file
dessim writes, removes or replaces and every folder on the way to it is looked at
with :func:`os.lstat` first (:func:`check_entry`), and a symbolic link, or an
entry of the wrong kind (a FIFO, a device, a file where a folder belongs), is an
InputError naming it. Temporary files are created with ``O_CREAT | O_EXCL |
O_NOFOLLOW``. So a link planted in the folder can neither redirect a write nor a
removal outside it (docs/studies.md, "What dessim does with files in a results
folder").
"""

from __future__ import annotations

import contextlib
import datetime
import fcntl
import hashlib
import json
import os
import socket
import stat
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from types import TracebackType
from typing import Any

from dessim.errors import InputError
from dessim.files import file_kind

MANIFEST_FILE = "manifest.json"
LOCK_FILE = ".dessim.lock"
#: The manifest layout this code reads and writes.
MANIFEST_FORMAT = 1
#: Files in a results folder that are dessim's bookkeeping, not results.
CONTROL_FILES = (MANIFEST_FILE, LOCK_FILE)


def temporary_name(name: str) -> str:
    """Where a file is written before it is moved into place (``.tmp-<pid>-<name>``)."""
    return f".tmp-{os.getpid()}-{name}"


def _link_problem(path: Path) -> str:
    try:
        target = os.readlink(path)
    except OSError:
        target = "?"
    return (
        f"is a symbolic link (to {target!r}); dessim follows no link inside a results "
        "folder: remove it, or choose another results folder"
    )


def check_entry(root: Path, name: str, *, folder: bool = False) -> Path:
    """``root / name``, after checking with :func:`os.lstat` that every folder on the way
    is a real folder (not a link) and that the entry itself is missing or a real folder
    (``folder``) or regular file; otherwise an InputError naming the offending entry."""
    path = root
    parts = PurePosixPath(name).parts
    for index, part in enumerate(parts):
        path = path / part
        last = index == len(parts) - 1
        try:
            mode = os.lstat(path).st_mode
        except FileNotFoundError:
            return root / name
        except (OSError, ValueError) as error:
            reason = error.strerror if isinstance(error, OSError) else "not a valid path"
            raise InputError(str(path), f"cannot be looked at ({reason})") from None
        if stat.S_ISLNK(mode):
            raise InputError(str(path), _link_problem(path))
        wanted_folder = folder or not last
        if wanted_folder and not stat.S_ISDIR(mode):
            raise InputError(
                str(path),
                f"is {file_kind(mode)} where dessim keeps a folder; remove it, or choose "
                "another results folder",
            )
        if not wanted_folder and not stat.S_ISREG(mode):
            raise InputError(
                str(path),
                f"is {file_kind(mode)}, not a regular file; remove it, or choose another "
                "results folder",
            )
    return path


def create_temporary(path: Path) -> Path:
    """Create ``path`` (a temporary name) empty and new: ``O_EXCL | O_NOFOLLOW``, after
    removing a leftover entry of that name (``unlink`` removes a link, not its target)."""
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
    os.close(fd)
    return path


def write_error(path: Path, error: OSError) -> InputError:
    """An OSError while writing in a results folder, as an InputError naming the file."""
    return InputError(str(path), f"cannot be written ({error.strerror or error})")


def file_digest(path: Path) -> tuple[str, int]:
    """(SHA-256 hex digest, size in bytes) of a file."""
    with path.open("rb") as stream:
        digest = hashlib.file_digest(stream, "sha256").hexdigest()
    return digest, path.stat().st_size


def study_digest(identity: Mapping[str, Any]) -> str:
    """SHA-256 of a study's results-relevant mapping (canonical JSON)."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _relative(name: str) -> str | None:
    """``name`` if it is a plain relative path inside the folder (not the lock or the
    manifest, never results), else None."""
    if not isinstance(name, str) or not name or "\0" in name or name in CONTROL_FILES:
        return None
    path = PurePosixPath(name)
    if path.is_absolute() or any(part in ("", ".", "..") for part in path.parts):
        return None
    if str(path) in CONTROL_FILES:
        return None
    return str(path)


@dataclass
class Entry:
    """One file dessim wrote (or is about to): size in bytes and SHA-256, None while expected."""

    sha256: str | None
    size: int | None

    def to_dict(self) -> dict[str, Any]:
        return {"sha256": self.sha256, "size": self.size}


@dataclass
class Manifest:
    """The manifest of the results folder ``root``; :meth:`save` writes it atomically."""

    root: Path
    study: str
    dessim: str
    files: dict[str, Entry] = field(default_factory=dict)
    directories: list[str] = field(default_factory=list)

    @property
    def path(self) -> Path:
        return self.root / MANIFEST_FILE

    @classmethod
    def load(cls, root: Path) -> Manifest | None:
        """The folder's manifest, None if it has none; a damaged one is an InputError."""
        path = check_entry(root, MANIFEST_FILE)
        if not path.is_file():
            return None
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
            with os.fdopen(fd, "rb") as stream:
                data = json.loads(stream.read().decode("utf-8"))
            if data.get("format") != MANIFEST_FORMAT:
                raise ValueError(f"format {data.get('format')!r}, expected {MANIFEST_FORMAT}")
            files = {
                name: Entry(entry["sha256"], entry["size"])
                for name, entry in data["files"].items()
                if _relative(name) is not None
            }
            directories = [d for d in data["directories"] if _relative(d) is not None]
            return cls(root, str(data["study"]), str(data["dessim"]), files, directories)
        except OSError as error:
            raise InputError(str(path), f"cannot be read ({error.strerror or error})") from None
        except (ValueError, KeyError, TypeError, AttributeError) as error:
            problem = f"is damaged ({error}); dessim cannot tell which files it wrote"
            raise InputError(str(path), problem) from None

    def save(self) -> None:
        data = {
            "format": MANIFEST_FORMAT,
            "dessim": self.dessim,
            "study": self.study,
            "directories": sorted(self.directories),
            "files": {name: self.files[name].to_dict() for name in sorted(self.files)},
        }
        # One line, by the C encoder: the manifest is rewritten whenever a file lands, and
        # json's indenting encoder is pure Python (minutes over a 1,000-cell study).
        text = json.dumps(data) + "\n"
        temporary = self.root / temporary_name(MANIFEST_FILE)
        check_entry(self.root, MANIFEST_FILE)
        try:
            create_temporary(temporary).write_text(text, encoding="utf-8")
            os.replace(temporary, self.path)
        except OSError as error:
            raise write_error(self.path, error) from None
        finally:
            temporary.unlink(missing_ok=True)

    def record(self, name: str, sha256: str, size: int) -> None:
        """Enter a file (before it is moved into place) and save."""
        if _relative(name) != name:
            raise ValueError(f"the manifest cannot list {name!r}")
        self.files[name] = Entry(sha256, size)
        self.save()

    def expect(self, names: Iterable[str]) -> None:
        """Enter files another process is about to write (hash unknown yet) and save."""
        for name in names:
            check_entry(self.root, name)  # a worker writes it: no link may stand there
            self.files.setdefault(name, Entry(None, None))
        self.save()

    def record_written(self, names: Iterable[str]) -> None:
        """Complete the entries of files that have landed (written by a worker) and save."""
        names = list(names)
        if not names:  # nothing landed: the manifest is unchanged (no rewrite)
            return
        for name in names:
            path = self.root / name
            if _regular(path):
                self.files[name] = Entry(*file_digest(path))
        self.save()

    def add_directory(self, name: str) -> None:
        if name not in self.directories:
            self.directories.append(name)

    def forget(self, name: str) -> None:
        self.files.pop(name, None)

    def problem(self, name: str) -> str | None:
        """Why the file ``name`` is not the one dessim wrote there; None when it is."""
        entry = self.files.get(name)
        path = self.root / name
        if entry is None or entry.sha256 is None:
            return f"{MANIFEST_FILE} does not record it"
        if path.is_symlink():
            return "it is a symbolic link"
        if not path.is_file():
            return "it is missing"
        if path.stat().st_size != entry.size:
            return f"its size differs from {MANIFEST_FILE} (truncated or changed)"
        if file_digest(path)[0] != entry.sha256:
            return f"its SHA-256 differs from {MANIFEST_FILE} (damaged or changed)"
        return None

    def listed(self, prefix: str) -> list[str]:
        """The recorded files whose path starts with ``prefix`` (sorted)."""
        return sorted(name for name in self.files if name.startswith(prefix))


def _regular(path: Path) -> bool:
    """``path`` is a regular file itself (a link to one is not)."""
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except (OSError, ValueError):
        return False


def _inside(root: Path, path: Path) -> bool:
    """``path`` is a real (not symlinked) entry whose resolved location is inside ``root``."""
    try:
        return not path.is_symlink() and path.resolve().is_relative_to(root)
    except OSError:
        return False


def _is_leftover(manifest: Manifest, path: Path) -> bool:
    """A temporary file a killed dessim process left (``.tmp-<pid>-<name>``): anywhere in
    a folder dessim made, and at the top only for the names dessim writes there."""
    parts = path.name.split("-", 2)
    if len(parts) < 3 or parts[0] != ".tmp" or not parts[1].isdigit():
        return False
    folder = path.parent.relative_to(manifest.root).as_posix()
    if folder == ".":
        return parts[2] == MANIFEST_FILE or parts[2] in manifest.files
    return folder in manifest.directories


def clear(manifest: Manifest) -> list[str]:
    """Delete every file the manifest lists (and dessim's leftovers, then its folders once
    empty, then the manifest itself); returns the files left in place, which dessim did
    not write (relative paths, sorted)."""
    root = manifest.root
    for name in manifest.files:
        path = root / name
        if name not in CONTROL_FILES and _inside(root, path) and _regular(path):
            path.unlink()
    ours = {*manifest.directories, "."}
    for folder in sorted(ours, key=lambda name: -name.count("/")):
        directory = root / folder
        if not (directory.is_dir() and _inside(root, directory)):
            continue
        for path in directory.iterdir():
            if _regular(path) and _is_leftover(manifest, path):
                path.unlink()
    for folder in sorted(manifest.directories, key=lambda name: (-name.count("/"), name)):
        directory = root / folder
        if directory.is_dir() and _inside(root, directory):
            with contextlib.suppress(OSError):  # not empty: someone else's files are in it
                directory.rmdir()
    manifest.path.unlink(missing_ok=True)
    return sorted(
        path.relative_to(root).as_posix()
        for path in _walk(root)
        if path.relative_to(root).as_posix() not in CONTROL_FILES
    )


def _walk(root: Path) -> Iterator[Path]:
    """Every file (or link) below ``root``, not following links."""
    for directory, folders, names in os.walk(root, followlinks=False):
        for name in (*names, *(f for f in folders if (Path(directory) / f).is_symlink())):
            yield Path(directory) / name


def describe_kept(kept: list[str], shown: int = 5) -> str:
    """``kept 2 files dessim did not write: a.txt, sub/b.csv`` (the first few named)."""
    names = ", ".join(kept[:shown]) + (
        f", … ({len(kept) - shown} more)" if len(kept) > shown else ""
    )
    noun = "file" if len(kept) == 1 else "files"
    return f"kept {len(kept)} {noun} dessim did not write: {names}"


class ResultsLock:
    """An exclusive advisory lock on a results folder, held by one run at a time.

    ``source`` names what the error blames when the folder is busy (``out`` for a
    study run, the folder for a report). Re-entrant use is not supported."""

    def __init__(self, root: Path, source: str) -> None:
        self.root = root
        self.source = source
        self.path = root / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> None:
        while True:
            check_entry(self.root, LOCK_FILE)  # not a link, FIFO or device: refused
            try:  # no link followed, no wait on a FIFO put there since
                flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY
                fd = os.open(self.path, flags, 0o644)
            except OSError as error:
                problem = f"cannot lock {self.path}: {error.strerror or error}"
                raise InputError(self.source, problem) from None
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                os.close(fd)
                check_entry(self.root, LOCK_FILE)
                raise InputError(str(self.path), "is not a regular file")
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 4096, 0).decode("utf-8", "replace")
                os.close(fd)
                raise InputError(self.source, self._busy(holder)) from None
            try:  # a holder that finished removed the file we opened: lock the new one
                current = os.stat(self.path)
            except FileNotFoundError:
                current = None
            if current is not None and os.path.samestat(os.fstat(fd), current):
                break
            os.close(fd)
        me = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "since": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        }
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(me) + "\n").encode("utf-8"), 0)
        self._fd = fd

    def refuse_if_held(self) -> None:
        """An InputError naming the holder if another run holds the lock now; nothing is
        written (a free or missing lock file is left as it is)."""
        check_entry(self.root, LOCK_FILE)
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY)
        except FileNotFoundError:
            return
        except OSError as error:
            raise InputError(self.source, f"cannot read {self.path}: {error.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 4096, 0).decode("utf-8", "replace")
            raise InputError(self.source, self._busy(holder)) from None
        finally:
            os.close(fd)

    def _busy(self, holder: str) -> str:
        try:
            data = json.loads(holder)
            who = f"PID {data['pid']} on {data['host']}, since {data['since']}"
        except (ValueError, KeyError, TypeError):
            who = "its PID is unknown"
        where = "" if self.source == str(self.root) else f"{self.root} "
        return (
            f"{where}is in use by another dessim run ({who}); "
            "wait for it to finish, or choose another results folder"
        )

    def release(self) -> None:
        if self._fd is None:
            return
        self.path.unlink(missing_ok=True)  # before unlocking, so no one locks a removed file
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> ResultsLock:
        self.acquire()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.release()
