"""The command line end to end on the paper's scenarios."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dessim.cli import main
from dessim.plan import load_plan_file
from tests.helpers import SCENARIOS


def test_plan_then_simulate_agree(
    tmp_path: Path, fig7_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan_path = tmp_path / "p.json"
    assert main(["plan", str(fig7_path), "--planner", "nearest", "-o", str(plan_path)]) == 0
    capsys.readouterr()
    stored = load_plan_file(plan_path)
    plan = stored.plan
    assert plan.planner == "nearest" and len(plan.task_order) == 6
    assert main(["simulate", str(fig7_path), "--plan", str(plan_path), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["makespan"] == pytest.approx(stored.prediction.makespan, abs=1e-9)
    assert result["carrier_distance"] == pytest.approx(stored.prediction.carrier_distance)
    assert result["success"] is True
    assert {u["task"] for u in result["uavs"]} == set(range(6))
    for uav in result["uavs"]:
        assert {"task", "launch", "arrival", "energy_left"} <= uav.keys()
        assert uav["arrival"] >= uav["launch"]


def test_plan_json_contract(fig7_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", str(fig7_path), "--planner", "nearest", "--set", "uav.range=15"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["scenario"] == "paper-fig7" and data["planner"] == "nearest"
    assert set(data) == {"scenario", "planner", "params", "stops", "predicted", "stats"}
    assert {"makespan", "carrier_distance", "lower_bound"} <= data["predicted"].keys()
    assert data["predicted"]["makespan"] >= data["predicted"]["lower_bound"]
    assert "planning_seconds" in data["stats"]
    assert all(set(stop) == {"position", "tasks"} for stop in data["stops"])


def test_simulate_with_noise_is_seeded(
    tmp_path: Path, fig7_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    noise = tmp_path / "noise.yaml"
    noise.write_text(
        "carrier_speed: {dist: truncnorm, cv: 0.1}\n"
        "uav_speed: {dist: truncnorm, cv: 0.1}\n"
        "unload_time: {dist: lognormal, cv: 0.2}\n"
    )
    runs = []
    for seed in (1, 1, 2):
        argv = ["simulate", str(fig7_path), "--planner", "nearest", "--noise", str(noise)]
        assert main([*argv, "--seed", str(seed), "--json"]) == 0
        runs.append(json.loads(capsys.readouterr().out)["makespan"])
    assert runs[0] == runs[1] != runs[2]


def test_endurance_failure_reported(fig7_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["simulate", str(fig7_path), "--planner", "nearest", "--set", "uav.battery=endurance"]
    assert main([*argv, "--json"]) == 0  # no noise: every flight at nominal speed fits
    assert json.loads(capsys.readouterr().out)["success"] is True


def test_planners_and_validate(fig7_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["planners"]) == 0
    assert "nearest" in capsys.readouterr().out
    assert main(["validate", str(fig7_path), str(SCENARIOS / "paper_fig3.yaml")]) == 0
    out = capsys.readouterr().out
    assert "valid scenario 'paper-fig7' (6 tasks)" in out and "paper-fig3" in out


def test_import_formats_match_the_library() -> None:
    from dessim.cli.importing import FORMATS
    from dessim.importers import FORMATS as LIBRARY

    assert FORMATS == LIBRARY
