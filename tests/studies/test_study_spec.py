"""Study files: every bad study is refused with exit 2 and one line naming the file and field."""

from __future__ import annotations

from pathlib import Path

import pytest

from dessim.cli import main
from planners import planner_names
from studies.spec import load_study
from tests.helpers import FIG7

SCENARIO = FIG7

GOOD = f"""
name: good
scenario: {SCENARIO}
planners: [nearest]
sweep:
  uav.range: [7, 15]
noise:
  uav_speed: {{dist: truncnorm, cv: 0.1}}
replications: 10
seed: 1
"""


def write(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def replace(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new)


@pytest.mark.skipif(
    not {"lee2016", "tsp"} <= set(planner_names()), reason="lee2016/tsp not registered yet"
)
def test_the_dmax_sweep_config_is_the_study_of_the_issue() -> None:
    from studies.spec import cells

    spec = load_study(SCENARIO.parents[2] / "configs" / "dmax_sweep.yaml")
    assert spec.name == "dmax_sweep"
    assert [c.scenario.uav.range for c in cells(spec)] == [7.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0]
    assert spec.replications == 1000 and spec.seed == 2016 and spec.trace_replications == (0,)


def test_the_scenario_path_is_relative_to_the_study(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "s.yaml").write_text(SCENARIO.read_text(), encoding="utf-8")
    path = write(tmp_path, replace(f"scenario: {SCENARIO}", "scenario: sub/s.yaml"))
    assert load_study(path).scenario_source == str(tmp_path / "sub" / "s.yaml")


BAD = [
    ("unknown key", replace("seed: 1", "seed: 1\nreplicatons: 5"), "replicatons: unknown key"),
    ("bad sweep path", replace("uav.range:", "uav.rnage:"), "sweep.uav.rnage"),
    ("bad set path", replace("seed: 1", "seed: 1\nset: {carrier.speed: 3}"), "set.carrier.speed"),
    ("unknown planner", replace("[nearest]", "[neares]"), "did you mean 'nearest'"),
    (
        "bad planner param",
        replace("[nearest]", "[{name: nearest, params: {margin: 2}}]"),
        "planners[0].params",
    ),
    (
        "unknown planner param",
        replace("[nearest]", "[{name: nearest, params: {margn: 0.1}}]"),
        "planners[0].params.margn",
    ),
    ("duplicate planner", replace("[nearest]", "[nearest, nearest]"), "listed twice"),
    (
        "unknown distribution",
        replace("dist: truncnorm", "dist: normal"),
        "noise.uav_speed.dist: unknown distribution 'normal'",
    ),
    ("zero replications", replace("replications: 10", "replications: 0"), "replications"),
    ("negative replications", replace("replications: 10", "replications: -3"), "replications"),
    ("missing scenario", replace(f"scenario: {SCENARIO}", "scenario: nowhere.yaml"), "scenario"),
    ("range below a task", replace("[7, 15]", "[7, 2]"), "uav.range=2"),
    ("empty sweep axis", replace("[7, 15]", "[]"), "at least one value"),
    ("repeated sweep value", replace("[7, 15]", "[7, 7]"), "same value twice"),
    ("unknown swept param", replace("uav.range: [7, 15]", "params.nothing: [1]"), "nothing"),
    ("bad swept param", replace("uav.range: [7, 15]", "params.margin: [0, 1.5]"), "margin"),
    (
        "swept and fixed param",
        replace("[nearest]", "[{name: nearest, params: {margin: 0.1}}]").replace(
            "uav.range: [7, 15]", "params.margin: [0, 0.1]"
        ),
        "must not also set it",
    ),
    ("bad noise path", replace("uav.range: [7, 15]", "noise.wind.cv: [0.1]"), "noise.SOURCE"),
    ("truncnorm cv too big", replace("uav.range: [7, 15]", "noise.uav_speed.cv: [0.5]"), "cv"),
    ("trace out of range", replace("seed: 1", "seed: 1\ntraces: {replications: [10]}"), "traces"),
    ("bad executor", replace("seed: 1", "seed: 1\nexecutor: somewhere"), "executor"),
    ("bad engine", replace("seed: 1", "seed: 1\nengine: fast"), "engine"),
    ("negative seed", replace("seed: 1", "seed: -1"), "seed"),
    ("not a mapping", "- just\n- a list\n", "mapping"),
    ("invalid yaml", "name: [unclosed\n", "invalid YAML"),
]


@pytest.mark.parametrize(("text", "expected"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_a_bad_study_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, expected: str
) -> None:
    path = write(tmp_path, text)
    status = main(["study", str(path), "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert status == 2
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"error: {path}"), lines[0]
    assert expected in lines[0]
    assert "Traceback" not in captured.err
    assert not (tmp_path / "out").exists()


def test_validate_names_the_study(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, GOOD)
    assert main(["validate", str(path)]) == 0
    assert "valid study 'good'" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("options", "expected"),
    [
        (["--workers", "0"], "--workers"),
        (["--resume", "--force"], "not both"),
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
        (["--out", __file__], "is a file, not a folder"),
    ],
)
def test_bad_options_exit_2(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    options: list[str],
    expected: str,
) -> None:
    monkeypatch.setattr("studies.executors.DASK_CONNECT_TIMEOUT", "1s")  # nothing listens there
    path = write(tmp_path, GOOD)
    status = main(["study", str(path), "--out", str(tmp_path / "out"), *options])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and expected in err[0], err


def test_report_of_a_directory_without_results_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a study results folder" in err[0]
