"""Fault specs at the command line: a bad one is refused in one line naming the field
(exit 2); ``dessim policies`` lists the built-ins; ``simulate --policy`` reports what
reacting adds, and refuses an unknown policy or a bad parameter in one line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from dessim.cli import main
from tests.helpers import FIG7, assert_refused


@pytest.mark.parametrize(
    ("faults", "fragments"),
    [
        ("uav_failure: {rate: -1}", ("faults.uav_failure.rate", "≥ 0")),
        (
            "carrier_breakdown: {rate: -0.5, repair: {mean: 5, dist: fixed}}",
            ("faults.carrier_breakdown.rate", "≥ 0"),
        ),
        ("launch_failure: 1.5", ("faults.launch_failure", "[0, 1]")),
        ("launch_failure: {p: -0.1}", ("faults.launch_failure.p", "[0, 1]")),
        ("carrier_breakdown: {rate: 0.001}", ("faults.carrier_breakdown.repair", "repair")),
        (
            "carrier_breakdown: {rate: 0.001, repair: {dist: lognormal, cv: 0.2}}",
            ("faults.carrier_breakdown.repair.mean",),
        ),
        ("battery_capacity: {dist: lognormal, cv: -1}", ("faults.battery_capacity", "cv")),
        ("engine_fire: 0.1", ("faults.engine_fire", "unknown key")),
    ],
)
def test_a_bad_fault_spec_is_refused_naming_the_field(
    tmp_path: Path, capsys: Any, faults: str, fragments: tuple[str, ...]
) -> None:
    noise = tmp_path / "noise.yaml"
    noise.write_text(f"faults:\n  {faults}\n", encoding="utf-8")
    assert_refused(main(["validate", str(noise)]), capsys.readouterr().err, str(noise), *fragments)
    status = main(["simulate", str(FIG7), "--planner", "tsp", "--noise", str(noise)])
    assert_refused(status, capsys.readouterr().err, str(noise), *fragments)


def test_dessim_policies_lists_the_built_ins(capsys: Any) -> None:
    assert main(["policies"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert names == ["open_loop", "replan", "guard", "spare"]


def test_simulate_with_a_policy_and_faults(tmp_path: Path, capsys: Any) -> None:
    noise = tmp_path / "noise.yaml"
    noise.write_text("faults:\n  launch_failure: 0.5\n", encoding="utf-8")
    base = ["simulate", str(FIG7), "--planner", "tsp", "--set", "carrier.uavs=20",
            "--noise", str(noise), "--seed", "1", "--json"]  # fmt: skip
    assert main(base) == 0
    open_loop = json.loads(capsys.readouterr().out)
    assert main([*base, "--policy", "spare"]) == 0
    spare = json.loads(capsys.readouterr().out)
    assert open_loop["faults"]["launch_failure"] > 0 and open_loop["policy_actions"] == 0
    assert spare["tasks_served"] == 6 and spare["policy_actions"] > 0
    assert open_loop["tasks_served"] < spare["tasks_served"]


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["--policy", "gaurd"], ("--policy", "did you mean 'guard'")),
        (["--policy", "guard", "--policy-param", "q=2"], ("--policy-param", "q")),
    ],
)
def test_simulate_refuses_a_bad_policy(
    capsys: Any, args: list[str], fragments: tuple[str, ...]
) -> None:
    status = main(["simulate", str(FIG7), "--planner", "tsp", *args])
    assert_refused(status, capsys.readouterr().err, *fragments)


def test_a_collect_mission_refuses_a_policy_that_acts_and_faults(
    tmp_path: Path, capsys: Any
) -> None:
    """Collect missions only follow the plan: a reacting policy, or faults, exit 2 in one
    line naming what to change."""
    collect = str(FIG7.with_name("paper_fig7_collect.yaml"))
    status = main(["simulate", collect, "--planner", "tsp", "--policy", "guard"])
    assert_refused(status, capsys.readouterr().err, "--policy", "deploy missions only")
    noise = tmp_path / "noise.yaml"
    noise.write_text("faults:\n  launch_failure: 0.5\n", encoding="utf-8")
    status = main(["simulate", collect, "--planner", "tsp", "--noise", str(noise)])
    assert_refused(status, capsys.readouterr().err, "faults", "deploy missions only")
