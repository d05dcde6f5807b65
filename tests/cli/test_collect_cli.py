"""Collect missions on the command line: ``simulate`` end to end, and every refusal
(exit 2, one line naming the file and the field, no traceback)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from dessim.cli import main
from tests.cli.test_cli_errors import run
from tests.helpers import FIG7, ROOT, SCENARIOS, assert_refused, scenario_with

COLLECT = SCENARIOS / "paper_fig7_collect.yaml"
PLAN = ROOT / "tests" / "data" / "paper_fig7_collect_plan.json"


def collect_with(**changes: Any) -> dict[str, Any]:
    """The collect scenario as a mapping with changes at ``a__b`` paths (None deletes)."""
    return scenario_with(COLLECT, **changes)


def plan_with(stops: list[dict[str, Any]]) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(PLAN.read_text())
    data["stops"] = stops
    return data


def test_simulate_a_collect_plan_as_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", str(COLLECT), "--plan", str(PLAN), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mission"] == "collect" and out["success"] is True
    assert (out["landed_uavs"], out["lost_uavs"], out["failed_uavs"]) == (6, 0, 0)
    assert out["carrier_wait_time"] > 0 and 0 < out["max_airtime_fraction"] < 1
    assert out["makespan"] == pytest.approx(out["predicted_makespan"], abs=1e-9)
    leapfrog = next(u for u in out["uavs"] if u["task"] == 3)
    assert (leapfrog["stop"], leapfrog["recover_stop"]) == (2, 3)
    assert all(u["stowed"] == u["landing"] + 2.0 for u in out["uavs"])


def test_simulate_a_collect_plan_with_noise(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    noise = tmp_path / "noise.yaml"
    noise.write_text(
        "uav_speed: {dist: lognormal, cv: 0.2}\nservice_time: {dist: gamma, cv: 0.5}\n"
    )
    argv = ["simulate", str(COLLECT), "--plan", str(PLAN), "--noise", str(noise), "--seed", "3"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "UAVs stowed" in text and "lands" in text
    assert main([*argv, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mission"] == "collect"


def test_a_deploy_outcome_has_no_collect_fields(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", str(FIG7), "--planner", "nearest", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert not {"mission", "landed_uavs", "carrier_wait_time"} & out.keys()
    assert "recover_stop" not in out["uavs"][0]


def test_validate_names_the_collect_files(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(COLLECT), str(PLAN)]) == 0
    out = capsys.readouterr().out
    assert "valid scenario 'paper-fig7-collect'" in out and "valid plan (hand, 6 stops" in out


SCENARIO_CASES = {
    "distance battery": (collect_with(uav__battery="distance"), "uav.battery"),
    "default battery": (collect_with(uav__battery=None), "uav.battery: a collect mission"),
    "short service list": (collect_with(uav__service_time=[1.0, 2.0]), "uav.service_time: lists 2"),
    "negative service": (collect_with(uav__service_time=-1.0), "uav.service_time"),
    "bad service entry": (
        collect_with(uav__service_time=[1.0, 2.0, "x", 1.0, 1.0, 1.0]),
        "uav.service_time[2]",
    ),
    "huge service": (collect_with(uav__service_time=1e7), "uav.service_time"),
    "negative recover time": (collect_with(carrier__recover_time=-2.0), "carrier.recover_time"),
    "huge recover time": (collect_with(carrier__recover_time=1e7), "carrier.recover_time"),
    "unknown mission": (collect_with(mission="gather"), "mission: input should be 'deploy'"),
    "return_to_start not a bool": (
        collect_with(carrier__return_to_start="yes"),
        "carrier.return_to_start",
    ),
    "service on deploy": (
        collect_with(mission="deploy", carrier__recover_time=None),
        "uav.service_time: is only for a collect mission",
    ),
    "recover time on deploy": (
        collect_with(mission="deploy", uav__service_time=None),
        "carrier.recover_time: is only for a collect mission",
    ),
}


@pytest.mark.parametrize("case", SCENARIO_CASES)
def test_bad_collect_scenarios(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    data, fragment = SCENARIO_CASES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    status, err = run(["simulate", str(path), "--plan", str(PLAN)], capsys)
    assert_refused(status, err, str(path), fragment)


def _stop(position: list[float], tasks: list[int], recover: list[int] | None = None):
    stop: dict[str, Any] = {"position": position, "tasks": tasks}
    if recover is not None:
        stop["recover"] = recover
    return stop


GOOD = json.loads(PLAN.read_text())["stops"]
PLAN_CASES = {
    "recovered before launch": (
        [_stop([50.0, 70.0], [5], [5, 0]), *GOOD[2:5], _stop([57.0, 11.0], [0, 1], [1])],
        "stops[0].recover[1]: the UAV of task 0 is recovered at stop 0, before its launch",
    ),
    "recovered twice": (
        [*GOOD[:5], _stop([57.0, 11.0], [0], [0, 1])],
        "stops[5].recover[1]: the UAV of task 1 is recovered twice (also at stop 0)",
    ),
    "never recovered": (
        [*GOOD[:5], _stop([57.0, 11.0], [0])],
        "stops: the UAVs of tasks [0] are never recovered",
    ),
    "unknown task recovered": (
        [*GOOD[:5], _stop([57.0, 11.0], [0], [0, 9])],
        "stops[5].recover[1]: task 9 does not exist",
    ),
    "an empty stop": (
        [*GOOD, _stop([0.0, 0.0], [], [])],
        "stops[6]: a stop must launch or recover at least one UAV",
    ),
    "beyond endurance": (
        [*GOOD[:4], _stop([9.0, 26.0], [4]), _stop([57.0, 11.0], [0], [0, 4])],
        "stops[5].recover: without noise the UAV of task 4 cannot be stowed within its "
        "endurance of 60 s",
    ),
}


@pytest.mark.parametrize("case", PLAN_CASES)
def test_bad_collect_plans(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    stops, fragment = PLAN_CASES[case]
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan_with(stops)))
    status, err = run(["simulate", str(COLLECT), "--plan", str(path)], capsys)
    assert_refused(status, err, str(path), fragment)


def test_recover_on_a_deploy_mission_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "plan.json"
    stops = [_stop(s["position"], s["tasks"], s.get("recover")) for s in GOOD]
    path.write_text(json.dumps({"scenario": "paper-fig7", "stops": stops}))
    status, err = run(["simulate", str(FIG7), "--plan", str(path)], capsys)
    assert_refused(
        status, err, str(path), "stops[0].recover: recover is only for a collect mission"
    )


def test_a_deploy_stop_must_still_launch(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "plan.json"
    stops = [_stop([0.0, 0.0], [])] + [_stop(s["position"], s["tasks"]) for s in GOOD]
    path.write_text(json.dumps({"scenario": "paper-fig7", "stops": stops}))
    status, err = run(["simulate", str(FIG7), "--plan", str(path)], capsys)
    assert_refused(status, err, str(path), "stops[0]: a stop must unload at least one task")
