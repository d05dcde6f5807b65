"""Bad input found inside a task (a planner that cannot plan a cell, a plan file gone) is the
same InputError, with the same message and exit status 2, whatever runs the task: this
process, a local process pool or a Dask cluster."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from dessim.cli import main
from dessim.errors import InputError
from studies.runner import run_study
from studies.spec import load_study
from tests.helpers import FIG7

#: At d_max = 7 m a 0.3 margin leaves task 1 (5 m high) out of reach; at 15 m it does not.
STUDY = f"""
name: unplannable
scenario: {FIG7}
planners: [nearest, {{name: nearest, params: {{margin: 0.3}}, label: safe}}]
sweep:
  uav.range: [15, 7]
replications: 4
"""
PROBLEM = "planners[1]: planner safe at uav.range=7: "


@pytest.fixture(scope="module")
def dask_address() -> Iterator[str]:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=":0",
    ) as cluster:  # fmt: skip
        yield cluster.scheduler_address


@pytest.fixture
def study_file(tmp_path: Path) -> Path:
    path = tmp_path / "unplannable.yaml"
    path.write_text(STUDY, encoding="utf-8")
    return path


def expected_line(study_file: Path) -> str:
    return f"error: {study_file}: {PROBLEM}"


@pytest.mark.parametrize("workers", [1, 2])
def test_a_cell_a_planner_cannot_plan_is_reported_by_the_pool_and_in_process(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], workers: int
) -> None:
    out = tmp_path / "new" / "out"
    status = main(["study", str(study_file), "--out", str(out), "--workers", str(workers)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and err[0].startswith(expected_line(study_file)), err
    assert "out of reach with margin 0.3" in err[0]
    assert not (tmp_path / "new").exists()  # planning comes before anything is written


@pytest.mark.slow
def test_a_cell_a_planner_cannot_plan_is_reported_from_dask(
    study_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], dask_address: str
) -> None:
    status = main(
        ["study", str(study_file), "--out", str(tmp_path / "out"), "--scheduler", dask_address]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and err[0].startswith(expected_line(study_file)), err
    with pytest.raises(InputError) as caught:
        run_study(load_study(study_file), tmp_path / "lib", scheduler=dask_address, progress=False)
    assert caught.value.source == str(study_file)
    assert caught.value.path == ("planners", 1)


@pytest.mark.parametrize("workers", ["1", "2"])
def test_report_with_a_plan_file_gone_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], workers: str
) -> None:
    study_file = tmp_path / "two.yaml"
    study_file.write_text(
        STUDY.replace("uav.range: [15, 7]", "uav.range: [15, 20]"), encoding="utf-8"
    )
    out = tmp_path / "out"
    run_study(load_study(study_file), out, workers=1, report=False, progress=False)
    gone = out / "plans" / "cell001-safe.json"
    gone.unlink()
    status = main(["report", str(out), "--workers", workers])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2
    assert len(err) == 1 and err[0].startswith(f"error: {gone}"), err
    assert "Traceback" not in "\n".join(err)
