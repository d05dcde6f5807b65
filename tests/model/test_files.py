"""dessim.files.atomic_write: the old file or the whole new one, never a damaged file."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from dessim.errors import InputError
from dessim.files import atomic_write, write_text_atomic


@pytest.mark.parametrize("failure", [RuntimeError, KeyboardInterrupt])
def test_an_interrupted_write_leaves_the_old_file(
    tmp_path: Path, failure: type[BaseException]
) -> None:
    target = tmp_path / "plan.json"
    target.write_bytes(b"old")
    with pytest.raises(failure), atomic_write(target) as stream:
        stream.write(b"new, half")
        raise failure
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]


def test_a_write_replaces_the_file(tmp_path: Path) -> None:
    target = tmp_path / "t.txt"
    target.write_text("old")
    write_text_atomic(target, "new ✓\n")
    assert target.read_text(encoding="utf-8") == "new ✓\n"
    assert [p.name for p in tmp_path.iterdir()] == ["t.txt"]
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask


def test_unwritable_targets_are_input_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        write_text_atomic(tmp_path / "missing" / "x.txt", "x")
    with pytest.raises(InputError, match="is a directory"):
        write_text_atomic(tmp_path, "x")
    assert list(tmp_path.iterdir()) == []
