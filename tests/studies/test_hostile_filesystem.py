"""A results folder set up by an attacker never makes dessim touch a byte outside it.

Each case builds a results folder whose lock, manifest, ``parts/``, ``plans/``,
``traces/`` or ``plots/`` is a symbolic link into a sibling "victim" tree, a
dangling link into it, a FIFO or a read-only file, then runs ``dessim study``
(into a folder holding only that entry), ``study --force``, ``study --resume`` and
``report`` (on a finished folder with that entry planted) through the command line.
The victim tree (and everything else beside the results folder) is hashed before
and after, entry by entry without following links: it must not change. A link or
FIFO is refused with exit 2 naming it; a read-only file is dessim's own to replace
(exit 0), or refused (exit 2); never exit 1, never a hang.
"""

from __future__ import annotations

import os
import shutil
import textwrap
from pathlib import Path

import pytest

from dessim.cli import main
from studies.manifest import LOCK_FILE, MANIFEST_FILE
from tests.helpers import FIG7, entries

pytestmark = pytest.mark.slow

STUDY = f"""
name: hostile
scenario: {FIG7}
planners: [nearest]
noise:
  uav_speed: {{dist: truncnorm, cv: 0.1}}
replications: 8
traces: {{replications: [0]}}
seed: 3
"""

ENTRIES = (LOCK_FILE, MANIFEST_FILE, "parts", "plans", "traces", "plots")
KINDS = ("symlink", "dangling", "fifo", "readonly")
COMMANDS = ("study", "force", "resume", "report")
FOLDERS = ("parts", "plans", "traces", "plots")


def victim_tree(top: Path) -> Path:
    """Files an attacker would like dessim to overwrite or delete."""
    victim = top / "victim"
    for folder in ("dir", "dir/plans"):
        (victim / folder).mkdir(parents=True)
    (victim / "victim.txt").write_text("precious\n")
    os.chmod(victim / "victim.txt", 0o444)
    for name in (
        "cell000-b0000-0000.parquet",
        "cell001-b0000-0000.parquet",
        ".tmp-1-cell000-b0000-0000.parquet",
        "makespan_ecdf.png",
        "risk_tradeoff.png",
        "c000-nearest.json",
        "c000-nearest-r0.mcap",
        "plans/c000-nearest.png",
    ):
        (victim / "dir" / name).write_bytes(b"not yours: " + name.encode())
    return victim


def plant(results: Path, entry: str, kind: str, victim: Path) -> None:
    """Put the hostile ``kind`` of thing at ``results / entry`` (replacing what is there)."""
    path = results / entry
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        original = path.read_bytes() if path.is_file() else b"{}"
        path.unlink()
    else:
        original = b"{}"
    is_folder = entry in FOLDERS
    if kind == "symlink":
        path.symlink_to(victim / "dir" if is_folder else victim / "victim.txt")
    elif kind == "dangling":
        path.symlink_to(victim / ("missing-dir" if is_folder else "missing.txt"))
    elif kind == "fifo":
        os.mkfifo(path)
    else:  # a read-only regular file: the original lock or manifest, or a file for a folder
        path.write_bytes(original if not is_folder else b"not a folder\n")
        os.chmod(path, 0o444)


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A study file and the results folder of its finished run (with a report)."""
    top = tmp_path_factory.mktemp("finished")
    (top / "studies").mkdir()
    study = top / "studies" / "hostile.yaml"
    study.write_text(textwrap.dedent(STUDY))
    results = top / "results"
    assert main(["study", str(study), "--out", str(results), "--workers", "1"]) == 0
    assert (results / "report.md").is_file() and any((results / "traces").iterdir())
    return study, results


def argv(command: str, study: Path, results: Path) -> list[str]:
    if command == "report":
        return ["report", str(results), "--workers", "1"]
    flags = {"study": [], "force": ["--force"], "resume": ["--resume"]}[command]
    return ["study", str(study), "--out", str(results), "--workers", "1", *flags]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("entry", ENTRIES)
def test_hostile_results_folder_changes_nothing_outside(
    finished: tuple[Path, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    entry: str,
    kind: str,
) -> None:
    study, template = finished
    victim = victim_tree(tmp_path)
    for command in COMMANDS:
        results = tmp_path / f"res-{command}"
        if command == "study":  # a new run into a folder that holds only this entry
            results.mkdir()
        else:
            shutil.copytree(template, results, symlinks=True)
        plant(results, entry, kind, victim)
        before = entries(tmp_path, results)
        capsys.readouterr()
        status = main(argv(command, study, results))
        err = capsys.readouterr().err
        after = entries(tmp_path, results)
        assert before == after, (command, set(before.items()) ^ set(after.items()))
        assert "Traceback" not in err and "internal error" not in err, err
        if kind == "readonly":
            assert status in (0, 2), (command, err)
        else:
            lines = err.strip().splitlines()
            assert status == 2 and len(lines) == 1, (command, err)
            assert str(results / entry) in lines[0], (command, lines[0])
        if status == 0 and entry == LOCK_FILE:
            assert not (results / LOCK_FILE).exists()  # released: its file removed
