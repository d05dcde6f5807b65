"""The ``exact`` reference planner: never worse than any other planner, refine close to it,
a brute-force check of the continuous optimiser, and its refusal of large missions."""

from __future__ import annotations

import json
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from dessim.cli import main
from dessim.generate import random_scenario
from dessim.kinematics import carrier_leg, flight_distance, within_range
from dessim.plan import Plan
from dessim.scenario import Scenario
from planners import make_plan
from tests.helpers import FIG7, make_scenario

#: Fixed small random missions (task count, seed) for the comparisons.
SMALL = [(4, 0), (4, 1), (5, 0), (5, 1), (6, 0), (6, 1)]
#: refine as compared here: a fixed iteration budget, so the test is time-independent.
REFINE = {"max_iterations": 60, "seed": 0}


@cache
def exact_plan(m: int, seed: int, unload: str = "per_stop") -> Plan:
    return make_plan(random_scenario(m, seed, unload=unload), "exact")  # type: ignore[arg-type]


@cache
def refine_plan(m: int, seed: int, unload: str = "per_stop") -> Plan:
    scenario = random_scenario(m, seed, unload=unload)  # type: ignore[arg-type]
    return make_plan(scenario, "refine", REFINE)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("m", "seed", "unload"), [(m, s, "per_stop") for m, s in SMALL] + [(5, 3, "per_uav")]
)
def test_exact_is_never_worse_than_any_other_planner(m: int, seed: int, unload: str) -> None:
    scenario = random_scenario(m, seed, unload=unload)  # type: ignore[arg-type]
    exact = exact_plan(m, seed, unload).prediction.makespan
    others = {
        name: make_plan(scenario, name).prediction.makespan
        for name in ("lee2016", "tsp", "nearest")
    }
    others["refine"] = refine_plan(m, seed, unload).prediction.makespan
    for name, value in others.items():
        assert exact <= value + 1e-9, f"{name} {value} beats exact {exact}"
    assert exact >= exact_plan(m, seed, unload).prediction.lower_bound - 1e-9


@pytest.mark.slow
def test_refine_is_within_one_percent_of_exact_on_average() -> None:
    gaps = [
        refine_plan(m, seed, "per_stop").prediction.makespan
        / exact_plan(m, seed, "per_stop").prediction.makespan
        - 1
        for m, seed in SMALL
    ]
    assert min(gaps) >= -1e-9  # exact is the reference: refine never beats it here
    assert float(np.mean(gaps)) <= 0.01, gaps


def one_task_optimum(scenario: Scenario, samples: int = 20001) -> float:
    """Brute force for one task straight ahead: with the carrier already heading at the
    task, the best stop lies on the segment from the start to the task's projection
    (leaving it adds a turn and drive for no shorter flight); sample that segment."""
    task = scenario.tasks[0]
    carrier = scenario.carrier
    best = math.inf
    for s in np.linspace(0.0, 1.0, samples):
        stop = (task[0] * float(s), task[1] * float(s))
        flight = flight_distance(stop, task)
        if not within_range(flight, scenario.uav.range):
            continue
        move = carrier_leg(
            carrier.start,
            stop,
            carrier.heading,
            carrier.max_speed,
            carrier.acceleration,
            carrier.turn_rate,
        ).duration
        best = min(best, move + carrier.unload_time + flight / scenario.uav.speed)
    return best


@pytest.mark.parametrize("task", [(60.0, 0.0, 10.0), (20.0, 0.0, 25.0), (3.0, 0.0, 5.0)])
def test_exact_matches_brute_force_for_one_task(task: tuple[float, float, float]) -> None:
    scenario = make_scenario([task])
    brute = one_task_optimum(scenario)
    found = make_plan(scenario, "exact").prediction.makespan
    # The sampled optimum is an upper bound; a 20,000-step grid is within ~1e-4 s of the
    # true one on these legs, and exact must not be worse than it.
    assert found <= brute + 1e-9
    assert found >= brute - 1e-3


def test_exact_refuses_more_tasks_than_max_tasks(capsys: pytest.CaptureFixture[str]) -> None:
    path = str(FIG7)  # six tasks
    status = main(["plan", path, "--planner", "exact", "--param", "max_tasks=5"])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1
    assert "max_tasks" in err and "6 tasks" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "param", ["max_tasks=0", "max_tasks=2.5", "position_iterations=0", "nonsense=1"]
)
def test_exact_bad_parameters_exit_2(param: str, capsys: pytest.CaptureFixture[str]) -> None:
    path = str(FIG7)
    status = main(["plan", path, "--planner", "exact", "--param", param])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("error: --param")


@pytest.mark.slow
def test_exact_with_margin_keeps_every_flight_within_the_reduced_range() -> None:
    scenario = random_scenario(4, 2, range_=40.0)
    margin = 0.2
    plan = make_plan(scenario, "exact", {"margin": margin}).plan
    reduced = scenario.uav.range * (1.0 - margin)
    for stop in plan.stops:
        for task in stop.tasks:
            assert within_range(flight_distance(stop.position, scenario.tasks[task]), reduced)


def test_a_cut_search_says_not_proven(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    status = main(
        ["plan", str(FIG7), "--planner", "exact", "--param", "time_limit=0.001", "-o", str(out)]
    )
    err = capsys.readouterr().err
    stats = json.loads(out.read_text())["stats"]
    assert status == 0
    assert stats["proven"] == 0.0
    assert "NOT PROVEN" in err and f"gap {100 * stats['gap']:.2f} %" in err
    predicted = json.loads(out.read_text())["predicted"]
    assert stats["bound"] == predicted["lower_bound"]
    assert stats["gap"] == pytest.approx(1 - stats["bound"] / predicted["makespan"], rel=1e-12)


@pytest.mark.slow
def test_a_finished_search_certifies_its_gap() -> None:
    scenario = random_scenario(5, 0, size=60.0)
    result = make_plan(scenario, "exact")
    stats, predicted = result.stats, result.prediction
    assert stats["proven"] == 1.0
    assert predicted.lower_bound is not None
    assert predicted.lower_bound - 1e-9 <= stats["bound"] <= predicted.makespan + 1e-9
    assert stats["gap"] <= 0.15
