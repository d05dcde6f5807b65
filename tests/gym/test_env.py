"""dessim.gym: Gymnasium's own checker passes, reset(seed) is ``dessim simulate --seed``,
the open-loop agent reproduces ``dessim simulate`` exactly, and rewards add up to minus
the makespan (plus the penalty per task given up)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from dessim.cli import main  # noqa: E402
from dessim.faults import FaultSpec  # noqa: E402
from dessim.gym import ACTIONS, DeployEnv  # noqa: E402
from dessim.noise import FactorDistribution, NoiseSpec, load_noise  # noqa: E402
from dessim.plan import Plan, load_plan, save_plan  # noqa: E402
from dessim.scenario import Scenario, load_scenario  # noqa: E402
from tests.helpers import FIG7  # noqa: E402

Mission = tuple[Scenario, Plan]

NOISE = NoiseSpec(
    uav_speed=FactorDistribution("lognormal", 0.2),
    faults=FaultSpec(launch_failure=0.2, uav_failure=0.01),
)


@pytest.fixture(scope="module")
def mission() -> Mission:
    from planners import make_plan

    scenario = load_scenario(FIG7, ["carrier.uavs=9"])
    return scenario, make_plan(scenario, "tsp").plan


def test_check_env_passes(mission: tuple) -> None:  # type: ignore[type-arg]
    check_env(DeployEnv(*mission, NOISE), skip_render_check=True)


def test_the_open_loop_agent_reproduces_dessim_simulate(
    mission: Mission,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    scenario, plan = mission
    noise_file = tmp_path / "noise.yaml"
    noise_file.write_text(
        "uav_speed: {dist: lognormal, cv: 0.2}\n"
        "faults: {launch_failure: 0.2, uav_failure: {rate: 0.01}}\n"
    )
    assert load_noise(noise_file) == NOISE
    plan_file = tmp_path / "plan.json"
    save_plan(plan, plan_file)
    env = DeployEnv(scenario, load_plan(plan_file), NOISE)
    for seed in (0, 3, 11):
        observation, _ = env.reset(seed=seed)
        assert env.observation_space.contains(observation)
        total, done = 0.0, False
        while not done:
            observation, reward, done, truncated, info = env.step(0)
            total += reward
            assert not truncated
        outcome = info["outcome"]
        missed = outcome.task_count - outcome.tasks_served
        assert total == pytest.approx(-outcome.makespan - env.given_up_penalty * missed)
        args = ["simulate", str(FIG7), "--set", "carrier.uavs=9", "--plan", str(plan_file),
                "--noise", str(noise_file), "--seed", str(seed), "--json"]  # fmt: skip
        assert main(args) == 0
        printed = json.loads(capsys.readouterr().out)
        assert printed["makespan"] == outcome.makespan
        assert printed["tasks_served"] == outcome.tasks_served
        assert [u["arrival"] for u in printed["uavs"]] == [u.arrival for u in outcome.uavs]


def test_a_random_agent_runs_and_spares_serve_more(mission: tuple) -> None:  # type: ignore[type-arg]
    scenario, plan = mission
    env = DeployEnv(scenario, plan, NOISE)
    env.action_space.seed(5)
    served = {"random": 0, "spare": 0, "open_loop": 0}
    for seed in range(6):
        for agent in served:
            env.reset(seed=seed)
            done = False
            while not done:
                if agent == "random":
                    action = int(env.action_space.sample())
                else:
                    action = ACTIONS.index("spare") if agent == "spare" else 0
                _, _, done, _, info = env.step(action)
            served[agent] += info["outcome"].tasks_served
    assert served["spare"] >= served["open_loop"]
    assert served["spare"] > served["open_loop"] or NOISE.faults.launch_failure == 0.0


def test_reset_with_the_same_seed_gives_the_same_episode(mission: tuple) -> None:  # type: ignore[type-arg]
    env = DeployEnv(*mission, dataclasses.replace(NOISE))
    first, _ = env.reset(seed=4)
    again, _ = env.reset(seed=4)
    np.testing.assert_array_equal(first, again)
