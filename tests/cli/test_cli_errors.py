"""Every bad input we promise to refuse: exit 2, one line naming file and field, no traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from dessim.cli import main
from tests.helpers import assert_refused, fig7_with


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    status = main(argv)
    err = capsys.readouterr().err
    return status, err


#: Two of the scenario refusals of tests/model/test_scenario_file.py, through the CLI.
SCENARIO_CASES = {
    "misspelled key": (fig7_with(carrier__max_sped=3.0), "carrier.max_sped: unknown key"),
    "nan": (fig7_with(uav__speed=float("nan")), "uav.speed: must be a finite number"),
}


@pytest.mark.parametrize("case", SCENARIO_CASES)
def test_bad_scenario_values(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    data, fragment = SCENARIO_CASES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    status, err = run(["plan", str(path), "--planner", "nearest"], capsys)
    assert_refused(status, err, str(path), fragment)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("name: x\ncarrier: [1, 2\n", "invalid YAML at line"),
        ("", "the file is empty"),
        ("- 1\n- 2\n", "the top level must be a mapping of keys, not a list"),
        ("name: !!python/object/apply:os.system ['echo hi']\n", "invalid YAML"),
        ("\tname: x\n", "invalid YAML"),
    ],
)
def test_bad_scenario_files(
    text: str, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    status, err = run(["plan", str(path), "--planner", "nearest"], capsys)
    assert_refused(status, err, str(path), fragment)


def test_missing_file(capsys: pytest.CaptureFixture[str]) -> None:
    status, err = run(["plan", "nowhere.yaml"], capsys)
    assert_refused(status, err, "nowhere.yaml: no such file")


@pytest.mark.parametrize(
    ("override", "fragment"),
    [
        ("uav.rnge=15", "uav.rnge: unknown key"),
        ("uav.range=fifteen", "uav.range: input should be a valid number"),
        ("uav.range=2", "tasks[0]: task 0 is 4.0 m high"),
        ("carrier.unload=sometimes", "carrier.unload"),
        ("tasks.9=[1, 2, 3]", "tasks.9: no list element"),
        ("norequal", "--set: expected KEY=VALUE"),
    ],
)
def test_bad_overrides(
    override: str, fragment: str, fig7_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, err = run(["plan", str(fig7_path), "--planner", "nearest", "--set", override], capsys)
    assert_refused(status, err, fragment)


def test_unknown_planner_suggests(fig7_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, err = run(["plan", str(fig7_path), "--planner", "neerest"], capsys)
    assert_refused(status, err, "unknown planner 'neerest'", "did you mean 'nearest'?")


def test_bad_planner_parameter(fig7_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, err = run(["plan", str(fig7_path), "--planner", "nearest", "--param", "x=1"], capsys)
    assert_refused(status, err, "--param: x: unknown parameter of nearest")
    status, err = run(
        ["plan", str(fig7_path), "--planner", "nearest", "--param", "margin=lots"], capsys
    )
    assert_refused(status, err, "--param: margin: must be float")
    status, err = run(
        ["plan", str(fig7_path), "--planner", "nearest", "--param", "margin=1.5"], capsys
    )
    assert_refused(status, err, "margin must be in [0, 1)")


def test_bad_plans(tmp_path: Path, fig7_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plan_path = tmp_path / "plan.json"
    base = {"stops": [{"position": [0, 0], "tasks": [0, 1, 2, 3, 4, 5]}]}
    cases = [
        ({"stops": [{"position": [0, 0], "tasks": [0, 0, 1, 2, 3, 4, 5]}]}, "served twice"),
        ({"stops": [{"position": [0, 0], "tasks": [0, 1, 2]}]}, "tasks [3, 4, 5] are not served"),
        ({"stops": [{"position": [0, 0], "tasks": [7]}]}, "stops[0].tasks[0]: task 7 does not"),
        ({"stops": [{"position": [0], "tasks": [0]}]}, "stops[0].position"),
        ({**base, "extra": 1}, "extra: unknown key"),
    ]
    for data, fragment in cases:
        plan_path.write_text(json.dumps(data))
        status, err = run(["simulate", str(fig7_path), "--plan", str(plan_path)], capsys)
        assert_refused(status, err, str(plan_path), fragment)
    plan_path.write_text("{not json")
    status, err = run(["simulate", str(fig7_path), "--plan", str(plan_path)], capsys)
    assert_refused(status, err, "invalid JSON at line 1")


def test_bad_noise_file(tmp_path: Path, fig7_path: Path, capsys: pytest.CaptureFixture[str]):
    noise = tmp_path / "noise.yaml"
    noise.write_text("uav_speed: {dist: normal, cv: 0.1}\n")
    status, err = run(
        ["simulate", str(fig7_path), "--planner", "nearest", "--noise", str(noise)], capsys
    )
    assert_refused(status, err, str(noise), "uav_speed.dist: unknown distribution 'normal'")


def test_usage_error_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    status, err = run(["simulate"], capsys)
    assert_refused(status, err, "dessim simulate:")
    status, err = run(["frobnicate"], capsys)
    assert_refused(status, err, "invalid choice")


def test_real_process_exit_code_and_no_traceback(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("- just\n- a list\n")
    result = subprocess.run(
        [sys.executable, "-m", "dessim.cli", "validate", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0
    assert "Traceback" not in result.stderr


def test_unwritable_outputs_leave_nothing_behind(
    tmp_path: Path, fig7_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = tmp_path / "p.json"
    argv = ["plan", str(fig7_path), "--planner", "nearest", "-o", str(plan)]
    status, err = run([*argv, "--plot", str(tmp_path / "no" / "dir.png")], capsys)
    assert_refused(status, err)
    assert not plan.exists()
    status, err = run(["plan", str(fig7_path), "-o", str(tmp_path / "no" / "p.json")], capsys)
    assert_refused(status, err, "cannot write the plan")
