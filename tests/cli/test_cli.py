"""The command line end to end on the paper's scenarios: exit codes and output contracts.

What the numbers mean is tested at the library level (tests/model, tests/planners);
here only that each command runs, exits 0 and prints what its contract promises.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dessim.cli import FLAGS, error_line, main
from dessim.errors import InputError
from tests.helpers import SCENARIOS


def test_plan_then_simulate(
    tmp_path: Path, fig7_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan_path = tmp_path / "p.json"
    assert main(["plan", str(fig7_path), "--planner", "nearest", "-o", str(plan_path)]) == 0
    assert plan_path.is_file()
    capsys.readouterr()
    assert main(["simulate", str(fig7_path), "--plan", str(plan_path), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert {"makespan", "carrier_distance", "success", "failed_uavs", "uavs"} <= result.keys()
    assert {"scenario", "planner", "seed", "predicted_makespan"} <= result.keys()
    assert main(["simulate", str(fig7_path), "--plan", str(plan_path)]) == 0
    assert "makespan" in capsys.readouterr().out


def test_plan_json_contract(fig7_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", str(fig7_path), "--planner", "nearest", "--set", "uav.range=15"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"scenario", "planner", "params", "stops", "predicted", "stats"}
    assert {"makespan", "carrier_distance", "lower_bound"} <= data["predicted"].keys()
    assert "planning_seconds" in data["stats"]
    assert all(set(stop) == {"position", "tasks"} for stop in data["stops"])


def test_simulate_with_noise_and_seed(
    tmp_path: Path, fig7_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    noise = tmp_path / "noise.yaml"
    noise.write_text("uav_speed: {dist: truncnorm, cv: 0.1}\n")
    argv = ["simulate", str(fig7_path), "--planner", "nearest", "--noise", str(noise)]
    assert main([*argv, "--seed", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["seed"] == 1


def test_planners_and_validate(fig7_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["planners", "-v"]) == 0
    assert "nearest" in capsys.readouterr().out
    assert main(["validate", str(fig7_path), str(SCENARIOS / "paper_fig3.yaml")]) == 0
    out = capsys.readouterr().out
    assert "valid scenario 'paper-fig7' (6 tasks)" in out and "paper-fig3" in out


def test_error_lines_name_flags_not_arguments() -> None:
    assert (
        error_line(InputError("workers", "must be at least 1")) == "--workers: must be at least 1"
    )
    assert (
        error_line(InputError("a.yaml", "unknown key", ["uav", "x"]))
        == "a.yaml: uav.x: unknown key"
    )
    assert all(flag.startswith("--") for flag in FLAGS.values())


def test_import_formats_match_the_library() -> None:
    from dessim.cli.importing import FORMATS
    from dessim.importers import FORMATS as LIBRARY

    assert FORMATS == LIBRARY
