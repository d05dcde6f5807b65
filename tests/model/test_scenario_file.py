"""Scenario files: every refusal we promise, overrides, and a written file reads back."""

from __future__ import annotations

from pathlib import Path

import pytest

from dessim.errors import InputError
from dessim.scenario import dump_scenario, load_scenario, scenario_from_mapping
from tests.helpers import fig7_with

SCENARIO_CASES = {
    "unknown key": (fig7_with(colour="red"), "colour: unknown key"),
    "misspelled key": (fig7_with(carrier__max_sped=3.0), "carrier.max_sped: unknown key"),
    "missing key": (fig7_with(carrier__max_speed=None), "carrier.max_speed: missing required"),
    "wrong type": (fig7_with(uav__speed="fast"), "uav.speed: input should be a valid number"),
    "bool as int": (fig7_with(carrier__uavs=True), "carrier.uavs"),
    "nan": (fig7_with(uav__speed=float("nan")), "uav.speed: must be a finite number"),
    "inf": (fig7_with(carrier__heading=float("inf")), "carrier.heading: must be a finite"),
    "zero speed": (
        fig7_with(uav__speed=0),
        "uav.speed: input should be greater than or equal to 0.000001",
    ),
    "negative rate": (fig7_with(carrier__turn_rate=-3.0), "carrier.turn_rate: input should be"),
    "negative tau": (fig7_with(carrier__unload_time=-1), "carrier.unload_time"),
    "bad unload": (fig7_with(carrier__unload="each"), "carrier.unload: input should be"),
    "bad battery": (fig7_with(uav__battery="solar"), "uav.battery: input should be"),
    "two coordinates": (
        fig7_with(tasks=[[1, 2], [3, 4, 5]]),
        "tasks[0]: must be [x, y, z], got 2 numbers",
    ),
    "negative z": (fig7_with(tasks=[[1, 2, -1]]), "tasks[0]: z = -1.0 < 0"),
    "too few uavs": (fig7_with(carrier__uavs=3), "carrier.uavs: 3 UAVs are fewer than the 6"),
    "above range": (fig7_with(tasks=[[0, 0, 1], [5, 5, 9]]), "tasks[1]: task 1 is 9.0 m high"),
    "no tasks": (fig7_with(tasks=[]), "tasks: must list at least one task"),
    "start of three": (fig7_with(carrier__start=[0, 0, 0]), "carrier.start"),
}


@pytest.mark.parametrize("case", SCENARIO_CASES)
def test_bad_scenario_values(case: str) -> None:
    data, fragment = SCENARIO_CASES[case]
    with pytest.raises(InputError) as error:
        scenario_from_mapping(data, "bad.yaml")
    assert str(error.value).startswith("bad.yaml: ")
    assert fragment in str(error.value)


def test_scenario_round_trip(tmp_path: Path, fig7_path: Path) -> None:
    scenario = load_scenario(fig7_path, ["carrier.unload=per_uav", "uav.range=15"])
    assert scenario.carrier.unload == "per_uav" and scenario.uav.range == 15.0
    path = tmp_path / "copy.yaml"
    dump_scenario(scenario, path, comment="copied")
    assert load_scenario(path) == scenario
