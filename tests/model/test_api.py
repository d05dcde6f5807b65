"""The front door: lazy exports, Scenario.create, validated noise, and simulate as the CLI does."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import pytest
import yaml

import dessim
import dessim.api
from dessim import FactorDistribution, InputError, NoiseSpec, Scenario
from dessim.cli import main
from dessim.scenario import load_scenario
from tests.helpers import FIG7

NOISE = {
    "carrier_speed": {"dist": "truncnorm", "cv": 0.1},
    "uav_speed": {"dist": "truncnorm", "cv": 0.1},
    "unload_time": {"dist": "lognormal", "cv": 0.2},
}


def test_exports_are_complete_and_resolve() -> None:
    assert sorted(dessim.__all__) == sorted(dessim._EXPORTS)
    for name in dessim.__all__:
        assert getattr(dessim, name) is not None
    assert dessim.simulate is dessim.api.simulate
    with pytest.raises(AttributeError):
        _ = dessim.no_such_name


def test_create_fills_in_the_file_defaults() -> None:
    data = yaml.safe_load(FIG7.read_text())
    created = Scenario.create(
        tasks=[tuple(task) for task in data["tasks"]],
        carrier={k: v for k, v in data["carrier"].items() if k not in {"unload", "uavs"}},
        uav={"speed": data["uav"]["speed"], "range": data["uav"]["range"]},
        name=data["name"],
    )
    assert created == load_scenario(FIG7)


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        ({"uav": {"speed": 1.0}}, "Scenario: uav.range: missing required key"),
        ({"tasks": [(0.0, 0.0, 9.0)]}, "Scenario: tasks[0]: task 0 is 9.0 m high"),
        (
            {"carrier": {"max_speed": -1}},
            "carrier.max_speed: input should be greater than or equal to 0.000001",
        ),
    ],
)
def test_create_validates_like_the_file(change: dict[str, object], fragment: str) -> None:
    carrier = {"max_speed": 15.0, "acceleration": 10.0, "turn_rate": 3.0, "unload_time": 4.0}
    arguments: dict[str, object] = {
        "tasks": [(1.0, 2.0, 3.0)],
        "carrier": carrier,
        "uav": {"speed": 1.0, "range": 7.0},
    }
    if "carrier" in change:
        carrier = {**carrier, **change.pop("carrier")}  # type: ignore[dict-item]
        arguments["carrier"] = carrier
    arguments.update(change)
    with pytest.raises(InputError) as error:
        Scenario.create(**arguments)  # type: ignore[arg-type]
    assert fragment in str(error.value)


@pytest.mark.parametrize(
    ("arguments", "fragment"),
    [
        (("truncnorm", 0.5), "truncnorm needs cv < 0.329"),
        (("uniform", 0.6), "uniform needs cv < 0.577"),
        (("lognormal", -0.1), "cv must be ≥ 0"),
        (("lognormal", math.nan), "cv must be a finite number"),
        (("normal", 0.1), "unknown distribution 'normal'"),
        (("fixed", 0.1), "dist: fixed takes 'value', not 'cv'"),
        (("gamma", 0.1, 2.0), "'value' is only for dist: fixed"),
    ],
)
def test_factor_distribution_validates_on_construction(
    arguments: tuple[object, ...], fragment: str
) -> None:
    with pytest.raises(InputError) as error:
        FactorDistribution(*arguments)  # type: ignore[arg-type]
    assert str(error.value).startswith("FactorDistribution: ")
    assert fragment in str(error.value)


def test_noise_spec_from_python_equals_the_file() -> None:
    built = NoiseSpec(
        carrier_speed=FactorDistribution("truncnorm", 0.1),
        uav_speed=FactorDistribution("truncnorm", 0.1),
        unload_time=FactorDistribution("lognormal", 0.2),
    )
    assert built == NoiseSpec.from_dict(NOISE)
    with pytest.raises(InputError, match="NoiseSpec: uav_speed: must be a FactorDistribution"):
        NoiseSpec(uav_speed="lognormal")  # type: ignore[arg-type]


def test_simulate_matches_the_command_line(tmp_path: Path) -> None:
    noise_file = tmp_path / "noise.yaml"
    noise_file.write_text(yaml.safe_dump(NOISE))
    out = io.StringIO()
    argv = ["simulate", str(FIG7), "--planner", "nearest", "--noise", str(noise_file)]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        assert main([*argv, "--seed", "5", "--json"]) == 0
    cli = json.loads(out.getvalue())
    scenario = dessim.load_scenario(FIG7)
    result = dessim.make_plan(scenario, "nearest")
    outcome = dessim.simulate(scenario, result, noise=dessim.load_noise(noise_file), seed=5)
    assert outcome.makespan == cli["makespan"]
    assert outcome.to_dict()["uavs"] == cli["uavs"]
    quiet = dessim.simulate(scenario, result.plan)
    assert quiet.makespan == pytest.approx(result.prediction.makespan, abs=1e-9)


def test_simulate_refuses_a_plan_for_another_scenario() -> None:
    scenario = dessim.load_scenario(FIG7)
    plan = dessim.make_plan(scenario, "nearest").plan
    fewer = Scenario.create(
        tasks=scenario.tasks[:2],
        carrier={"max_speed": 15, "acceleration": 10, "turn_rate": 3, "unload_time": 4},
        uav={"speed": 1, "range": 7},
    )
    with pytest.raises(InputError, match=r"^plan: "):
        dessim.simulate(fewer, plan)


def test_simulate_is_seeded() -> None:
    scenario = dessim.load_scenario(FIG7)
    plan = dessim.make_plan(scenario, "nearest").plan
    noise = NoiseSpec.from_dict(NOISE)
    runs = [dessim.simulate(scenario, plan, noise=noise, seed=seed).makespan for seed in (1, 1, 2)]
    assert runs[0] == runs[1] != runs[2]
