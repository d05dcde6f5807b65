"""Scenario files: overrides, and a written file reads back as the same scenario."""

from __future__ import annotations

from pathlib import Path

from dessim.scenario_file import dump_scenario, load_scenario


def test_scenario_round_trip(tmp_path: Path, fig7_path: Path) -> None:
    scenario = load_scenario(fig7_path, ["carrier.unload=per_uav", "uav.range=15"])
    assert scenario.carrier.unload == "per_uav" and scenario.uav.range == 15.0
    path = tmp_path / "copy.yaml"
    dump_scenario(scenario, path, comment="copied")
    assert load_scenario(path) == scenario
