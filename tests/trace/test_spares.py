"""A trace of an operated run in which spare UAVs fly: the writer gives every spare its
own status topic, from the sample the replay first sees it (a spare used to crash the
writer with an IndexError when its status was written: found on this seed)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from dessim.cli import main
from dessim.generate import random_scenario
from dessim.scenario import dump_scenario
from dessim.trace.reader import read_info
from dessim.trace.schema import is_uav_status_topic, uav_status_topic


def test_spare_uavs_are_traced(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    base = random_scenario(30, 0)
    scenario = dataclasses.replace(
        base,
        carrier=dataclasses.replace(base.carrier, uavs=40),
        uav=dataclasses.replace(base.uav, battery="endurance"),
    )
    dump_scenario(scenario, tmp_path / "r30.yaml")
    (tmp_path / "noise.yaml").write_text(
        "uav_speed: {dist: lognormal, cv: 0.3}\nfaults:\n  uav_failure: {rate: 0.0}\n",
        encoding="utf-8",
    )
    trace = tmp_path / "run.mcap"
    status = main(
        [
            "simulate", str(tmp_path / "r30.yaml"), "--planner", "tsp",
            "--noise", str(tmp_path / "noise.yaml"), "--seed", "7", "--policy", "spare",
            "--trace", str(trace),
        ]
    )  # fmt: skip
    captured = capsys.readouterr()
    assert status == 0, captured.err
    topics = {channel.topic for channel in read_info(trace).channels}
    planned = {uav_status_topic(uav) for uav in range(30)}
    assert planned <= topics
    spares = {t for t in topics if is_uav_status_topic(t)} - planned
    assert spares, "no spare flew on this seed: the test no longer covers spares"
