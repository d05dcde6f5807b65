"""Results folders never lose a user's files: the manifest, force, the lock, resume checks.

Each case runs through the library (``studies.run_study``, an ``InputError``) and through
the command line (``dessim.cli.main``: exit 2, one ``error:`` line, no traceback).
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import studies
from dessim.cli import main
from dessim.errors import InputError
from studies.manifest import LOCK_FILE, MANIFEST_FILE, Manifest, file_digest
from tests.helpers import FIG7, ROOT

STUDY = f"""
name: tiny
scenario: {FIG7}
planners: [nearest]
noise:
  uav_speed: {{dist: truncnorm, cv: 0.1}}
replications: 300
seed: 5
"""


@pytest.fixture
def study_file(tmp_path: Path) -> Path:
    folder = tmp_path / "studies"
    folder.mkdir()
    path = folder / "tiny.yaml"
    path.write_text(STUDY, encoding="utf-8")
    return path


def run(study_file: Path, out: Path | str, **options: bool) -> studies.StudyRun:
    return studies.run_study(
        study_file, out=out, workers=1, report=False, progress=False, **options
    )


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, list[str]]:
    capsys.readouterr()
    status = main(list(args))
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return status, err.strip().splitlines()


def one_error(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    """Run the CLI, expect exit 2 with one ``error:`` line, and return that line."""
    status, err = cli(capsys, *args)
    assert status == 2 and len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


def tree(folder: Path) -> dict[str, bytes]:
    return {
        path.relative_to(folder).as_posix(): path.read_bytes()
        for path in sorted(folder.rglob("*"))
        if path.is_file()
    }


def user_files(folder: Path) -> dict[str, bytes]:
    (folder / "sub").mkdir(parents=True, exist_ok=True)
    (folder / "study.yaml").write_text("my own study notes\n")
    (folder / "thesis.txt").write_text("chapter 1\n")
    (folder / "sub" / "keep.csv").write_text("a,b\n1,2\n")
    return tree(folder)


# --- force deletes exactly what dessim wrote ------------------------------------------


def test_force_refuses_a_folder_without_a_manifest(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "mine"
    before = user_files(folder)
    with pytest.raises(InputError) as caught:
        run(study_file, folder, force=True)
    assert caught.value.source == "out" and "no manifest.json" in caught.value.problem
    line = one_error(capsys, "study", str(study_file), "--out", str(folder), "--force")
    assert line.startswith(f"error: --out: {folder} is not a dessim results folder")
    assert "refusing to delete anything in it" in line
    line = one_error(capsys, "study", str(study_file), "--out", str(folder))
    assert "refusing to write into it" in line
    assert tree(folder) == before


def test_force_keeps_the_files_dessim_did_not_write(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    run(study_file, out)
    (out / "analysis.ipynb").write_text("{}")
    (out / "plans" / "notes.md").write_text("why nearest")
    result = run(study_file, out, force=True)
    assert result.kept == ("analysis.ipynb", "plans/notes.md")
    assert (out / "analysis.ipynb").read_text() == "{}"
    assert (out / "plans" / "notes.md").read_text() == "why nearest"
    assert (out / "runs.parquet").is_file()

    status, err = cli(capsys, "study", str(study_file), "--out", str(out), "--force")
    assert status == 0
    assert any(
        line.endswith("kept 2 files dessim did not write: analysis.ipynb, plans/notes.md")
        for line in err
    ), err
    assert (out / "analysis.ipynb").read_text() == "{}"


def test_force_on_a_folder_dessim_filled_leaves_nothing_of_the_old_run(
    study_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    run(study_file, out)
    stale = out / "parts" / "cell000-b0009-0009.parquet"  # as if from a larger study
    stale.write_bytes(b"old")
    manifest = Manifest.load(out)
    assert manifest is not None
    manifest.record("parts/cell000-b0009-0009.parquet", *file_digest(stale))
    (out / "parts" / f".tmp-{os.getpid() + 1}-cell000-b0000-0000.parquet").write_bytes(b"x")
    result = run(study_file, out, force=True)
    assert result.kept == ()
    assert sorted(p.name for p in (out / "parts").iterdir()) == [
        "cell000-b0000-0000.parquet",
        "cell000-b0001-0001.parquet",
    ]


def test_a_symlinked_results_folder_is_followed(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    real = tmp_path / "real"
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    assert run(study_file, link).out == real
    (real / "mine.txt").write_text("mine")
    status, _ = cli(capsys, "study", str(study_file), "--out", str(link), "--force")
    assert status == 0
    assert link.is_symlink() and (real / "runs.parquet").is_file()
    assert (real / "mine.txt").read_text() == "mine"


def test_a_tampered_manifest_cannot_delete_outside_the_folder(
    study_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    run(study_file, out)
    outside = tmp_path / "outside.txt"
    outside.write_text("precious")
    data = json.loads((out / MANIFEST_FILE).read_text())
    data["files"]["../outside.txt"] = {"sha256": "0" * 64, "size": 8}
    data["files"][str(outside)] = {"sha256": "0" * 64, "size": 8}
    (out / MANIFEST_FILE).write_text(json.dumps(data))
    run(study_file, out, force=True)
    assert outside.read_text() == "precious"


def test_a_damaged_manifest_is_refused(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    run(study_file, out)
    (out / MANIFEST_FILE).write_text("{not json")
    line = one_error(capsys, "study", str(study_file), "--out", str(out), "--force")
    assert line.startswith(f"error: {out / MANIFEST_FILE}: is damaged")
    assert (out / "runs.parquet").is_file()


# --- folders that are never results folders -------------------------------------------


def test_the_current_folder_is_never_a_results_folder(
    study_file: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    project = tmp_path / "project"
    before = user_files(project)
    monkeypatch.chdir(project)
    for options in ([], ["--force"], ["--resume"]):
        line = one_error(capsys, "study", str(study_file), "--out", ".", *options)
        assert line == (
            f"error: --out: {project} is the current folder; a results folder must be a "
            "folder of its own (for example results/NAME)"
        )
    with pytest.raises(InputError, match="is the current folder"):
        run(study_file, ".", force=True)
    assert tree(project) == before


@pytest.mark.parametrize("where", ["home", "root", "study folder"])
def test_home_root_and_the_study_folder_are_refused(
    study_file: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    where: str,
) -> None:
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    out = {"home": "~", "root": "/", "study folder": str(study_file.parent)}[where]
    expected = {"home": "the home folder", "root": "a file-system root"}.get(
        where, "the study file's own folder"
    )
    line = one_error(capsys, "study", str(study_file), "--out", out, "--force")
    assert expected in line
    with pytest.raises(InputError, match=expected):
        run(study_file, out, force=True)
    assert tree(study_file.parent) == {"tiny.yaml": STUDY.encode()}
    assert list(home.iterdir()) == []


def test_a_file_name_that_is_no_study_name_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A study without ``name:`` is named after its file; ``...yaml`` would give results/.."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "...yaml").write_text(STUDY.replace("name: tiny\n", ""), encoding="utf-8")
    line = one_error(capsys, "study", "...yaml")
    assert line.startswith("error: ...yaml: name: the study has no name and its file name")
    with pytest.raises(InputError, match=re.escape("its file name gives '..'")):
        studies.load_study(tmp_path / "...yaml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["...yaml"]


def test_a_spec_with_a_bad_name_writes_nothing(
    study_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    spec = dataclasses.replace(studies.load_study(study_file), name="..")
    with pytest.raises(InputError, match=re.escape("'..' is not a study name")):
        studies.run_study(spec, workers=1, progress=False)
    assert not (tmp_path / "results").exists()


def test_output_paths_are_resolved_before_anything_is_written(
    study_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    result = studies.run_study(study_file, workers=1, report=False, progress=False)
    assert result.out == tmp_path / "results" / "tiny"
    assert result.out.is_absolute()
    monkeypatch.chdir(study_file.parent)
    relative = run(study_file, "../elsewhere/x")
    assert relative.out == tmp_path / "elsewhere" / "x"


# --- the manifest ---------------------------------------------------------------------


def test_the_manifest_lists_every_file_dessim_wrote(study_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    spec = dataclasses.replace(studies.load_study(study_file), trace_replications=(1,))
    studies.run_study(spec, out=out, workers=1, progress=False)  # with the report and plots
    data = json.loads((out / MANIFEST_FILE).read_text())
    files = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert set(data["files"]) == files - {MANIFEST_FILE}
    assert {"study.yaml", "runs.parquet", "report.md", "plans/cell000-nearest.json"} <= files
    assert "traces/cell000-nearest-r1.mcap" in files
    assert "plots/plans/cell000-nearest.png" in files
    for name, entry in data["files"].items():
        assert (entry["sha256"], entry["size"]) == file_digest(out / name), name
    assert data["dessim"] and len(data["study"]) == 64
    assert set(data["directories"]) == {"parts", "plans", "plots", "plots/plans", "traces"}
    assert not (out / LOCK_FILE).exists()  # released at the end


def test_a_report_rebuild_keeps_the_manifest_complete(study_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    run(study_file, out)
    studies.rebuild_report(out, workers=1)
    data = json.loads((out / MANIFEST_FILE).read_text())
    files = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert set(data["files"]) == files - {MANIFEST_FILE}
    assert "report.md" in files and "plots/makespan_ecdf.png" in files


# --- the lock -------------------------------------------------------------------------

HOLD = """
import sys, time
from pathlib import Path
from studies.manifest import ResultsLock
with ResultsLock(Path(sys.argv[1]), "out"):
    print("locked", flush=True)
    sys.stdin.read()
"""


def test_a_second_run_on_a_locked_folder_is_refused(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    run(study_file, out)
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(HOLD), str(out)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline() == "locked\n"
        who = f"in use by another dessim run (PID {holder.pid} on {socket.gethostname()}"
        line = one_error(capsys, "study", str(study_file), "--out", str(out), "--resume")
        assert line.startswith(f"error: --out: {out} is {who}"), line
        assert one_error(capsys, "report", str(out)).startswith(f"error: {out}: is {who}")
        with pytest.raises(InputError, match=f"PID {holder.pid}"):
            run(study_file, out, force=True)
        assert (out / "runs.parquet").is_file()
    finally:
        holder.communicate("", timeout=30)
    assert run(study_file, out, resume=True).computed == 0  # free again


def test_a_stale_lock_file_is_taken_over(study_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_FILE).write_text('{"pid": 999999999, "host": "gone", "since": "then"}\n')
    assert run(study_file, out).runs == 300
    run(study_file, out, resume=True)
    assert not (out / LOCK_FILE).exists()


# --- resume checks the stored parts and plans -----------------------------------------


def test_a_damaged_part_is_computed_again_on_resume(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    run(study_file, out)
    runs = (out / "runs.csv").read_bytes()
    part = out / "parts" / "cell000-b0001-0001.parquet"
    part.write_bytes(part.read_bytes()[:100])  # truncated
    assert run(study_file, out, resume=True).computed == 300 - 256
    assert (out / "runs.csv").read_bytes() == runs
    part.write_bytes(part.read_bytes()[:100])
    status, err = cli(capsys, "study", str(study_file), "--out", str(out), "--resume")
    assert status == 0
    damaged = [line for line in err if "parts/" in line]
    assert damaged == [
        f"tiny: {part}: its size differs from manifest.json (truncated or changed); "
        "computing its runs again"
    ]
    assert (out / "runs.csv").read_bytes() == runs


def test_a_changed_plan_is_refused_on_resume_and_report(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    run(study_file, out)
    plan = out / "plans" / "cell000-nearest.json"
    plan.write_text(plan.read_text().replace('"stops"', ' "stops"', 1))
    with pytest.raises(InputError) as caught:
        run(study_file, out, resume=True)
    assert caught.value.source == str(plan)
    line = one_error(capsys, "study", str(study_file), "--out", str(out), "--resume")
    assert line.startswith(f"error: {plan}: is not the plan this study stored (its size differs")
    assert one_error(capsys, "report", str(out)).startswith(f"error: {plan}: is not the plan")


# --- issue 23: the lock is never the manifest's, odd names in the manifest ------------------


def test_a_manifest_listing_the_lock_cannot_remove_a_live_lock(
    study_file: Path, tmp_path: Path
) -> None:
    from studies.manifest import ResultsLock, clear

    out = tmp_path / "out"
    run(study_file, out)
    data = json.loads((out / MANIFEST_FILE).read_text())
    data["files"][LOCK_FILE] = {"sha256": "0" * 64, "size": 10}
    data["files"][f"./{LOCK_FILE}"] = {"sha256": "0" * 64, "size": 10}
    (out / MANIFEST_FILE).write_text(json.dumps(data))
    manifest = Manifest.load(out)
    assert manifest is not None and not manifest.listed(".")
    with ResultsLock(out, "out"):  # a running study holds it; a start over clears
        clear(manifest)
        assert (out / LOCK_FILE).is_file()
        with pytest.raises(InputError, match="is in use by another dessim run"):
            ResultsLock(out, "out").acquire()
    with pytest.raises(ValueError, match="cannot list"):
        manifest.record(LOCK_FILE, "0" * 64, 1)


def test_a_manifest_name_with_a_nul_is_ignored(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    run(study_file, out)
    commands = [["study", str(study_file), "--out", str(out), option] for option in OPTIONS]
    for argv in [*commands, ["report", str(out), "--workers", "1"]]:
        data = json.loads((out / MANIFEST_FILE).read_text())
        data["files"]["parts/x\u0000.parquet"] = {"sha256": "0" * 64, "size": 1}
        data["directories"].append("pa\u0000rts")
        (out / MANIFEST_FILE).write_text(json.dumps(data))
        status, err = cli(capsys, *argv)
        assert status == 0, (argv, err)


OPTIONS = ("--force", "--resume")


# --- issue 23: report checks what it reads; a running study is named ------------------------


def _finished(study_file: Path, tmp_path: Path) -> Path:
    out = tmp_path / "out"
    run(study_file, out)
    return out


def test_report_refuses_an_edited_study_file(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Case 13: replications 300 → 500 in study.yaml used to be reported as 500."""
    out = _finished(study_file, tmp_path)
    text = (out / "study.yaml").read_text()
    (out / "study.yaml").write_text(text.replace("replications: 300", "replications: 500"))
    line = one_error(capsys, "report", str(out), "--workers", "1")
    assert line.startswith(f"error: {out / 'study.yaml'}: is not the file this study stored")
    assert "SHA-256 differs" in line


@pytest.mark.parametrize("damage", ["truncated", "foreign"])
def test_report_refuses_a_damaged_runs_file(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], damage: str
) -> None:
    """Case 10: a truncated runs.parquet (ArrowInvalid) or another parquet (KeyError)."""
    import pandas as pd

    out = _finished(study_file, tmp_path)
    runs = out / "runs.parquet"
    if damage == "truncated":
        runs.write_bytes(runs.read_bytes()[:500])
    else:
        pd.DataFrame({"x": [1.0, 2.0]}).to_parquet(runs)
    line = one_error(capsys, "report", str(out), "--workers", "1")
    assert line.startswith(f"error: {runs}: is not the file this study stored")


def test_report_on_a_running_study_names_its_holder(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Case 19: not "the study did not finish" while it is running."""
    from studies.manifest import ResultsLock

    out = _finished(study_file, tmp_path)
    (out / "runs.parquet").unlink()  # as in the middle of a run
    with ResultsLock(out, "out"):
        line = one_error(capsys, "report", str(out), "--workers", "1")
    assert f"is in use by another dessim run (PID {os.getpid()} on {socket.gethostname()}" in line
    line = one_error(capsys, "report", str(out), "--workers", "1")
    assert line.endswith("the study did not finish (resume it)")


@pytest.mark.parametrize("workers", ["0", "-3"])
def test_report_refuses_a_worker_count_below_one_as_study_does(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], workers: str
) -> None:
    """Case 16: the same check for study and report."""
    out = _finished(study_file, tmp_path)
    expected = f"error: --workers: must be at least 1 (got {workers})"
    assert one_error(capsys, "report", str(out), "--workers", workers) == expected
    other = tmp_path / "other"
    assert (
        one_error(capsys, "study", str(study_file), "--out", str(other), "--workers", workers)
        == expected
    )
