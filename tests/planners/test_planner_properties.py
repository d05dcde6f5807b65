"""Properties every registered planner must have, on random and on degenerate scenarios.

Iterates over :func:`planners.registry`, so planners added later (built-in or by
entry point) are covered automatically: each task served exactly once, every
flight within range, makespan ≥ the lower bound, the same plan for the same
input, and predicted == closed form == noiseless SimPy run to 1e-9.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dessim.generate import random_scenario
from dessim.kinematics import flight_distance
from dessim.scenario import Scenario
from dessim.schedule import evaluate
from dessim.simulation import simulate
from planners import lower_bound, make_plan, registry
from tests.helpers import make_scenario
from tests.strategies import scenarios

PLANNERS = sorted(registry())
#: Planners whose runs here take over ~5 s: their cases are marked slow.
SLOW = {"refine", "exact"}


def marked(names: list[str], slow: set[str] = SLOW) -> list[Any]:
    """The planner names as parameters, those in ``slow`` marked slow."""
    return [pytest.param(n, marks=pytest.mark.slow) if n in slow else n for n in names]


#: The exact planner is exponential: the brief allows m ≤ 5; smaller here to fit the budget.
EXACT_MAX_TASKS = 4
EXACT_RANDOM_TASKS = 3


def planner_params(name: str) -> dict[str, Any]:
    """Keep iterative planners short in tests."""
    fields = {f.name for f in dataclasses.fields(registry()[name].Params)}
    return {"max_iterations": 20} if "max_iterations" in fields else {}


def max_tasks(name: str, wanted: int) -> int:
    return min(wanted, EXACT_MAX_TASKS) if name == "exact" else wanted


def check_properties(scenario: Scenario, name: str) -> None:
    params = planner_params(name)
    result = make_plan(scenario, name, params)
    plan = result.plan
    served = sorted(plan.task_order)
    assert served == list(range(scenario.task_count)), "every task exactly once"
    for stop in plan.stops:
        for task in stop.tasks:
            flight = flight_distance(stop.position, scenario.tasks[task])
            assert flight <= scenario.uav.range * (1.0 + 1e-9), (name, task, flight)
    bound = lower_bound(scenario)
    makespan = result.prediction.makespan
    assert makespan >= bound - 1e-9 * max(1.0, bound), (name, makespan, bound)
    again = make_plan(scenario, name, params).plan
    assert again.stops == plan.stops, "same input, same plan"
    schedule = evaluate(scenario, plan)
    outcome = simulate(scenario, plan)
    assert outcome.success and schedule.success
    assert math.isclose(schedule.makespan, makespan, rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(outcome.makespan, makespan, rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(
        outcome.carrier_distance, result.prediction.carrier_distance, rel_tol=1e-9, abs_tol=1e-9
    )


@pytest.mark.parametrize("name", marked([p for p in PLANNERS if p != "exact"]))
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_scenarios(name: str, data: st.DataObject) -> None:
    check_properties(data.draw(scenarios(max_tasks=7)), name)


@pytest.mark.parametrize("name", marked([p for p in PLANNERS if p == "exact"]))
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_scenarios_exact(name: str, data: st.DataObject) -> None:
    check_properties(data.draw(scenarios(max_tasks=EXACT_RANDOM_TASKS)), name)


@pytest.mark.parametrize("name", marked(PLANNERS))
@pytest.mark.parametrize(
    ("seed", "unload"), [(0, "per_stop"), (1, "per_uav"), (2, "per_stop"), (3, "per_uav")]
)
def test_seeded_scenarios(name: str, seed: int, unload: str) -> None:
    if name == "exact" and seed >= 2:
        pytest.skip("two seeded cases are enough for the slow exact planner")
    m = max_tasks(name, 12)
    check_properties(random_scenario(m, seed, unload=unload), name)  # type: ignore[arg-type]


DEGENERATE: dict[str, Scenario] = {
    "one task": make_scenario([(20.0, 15.0, 10.0)]),
    "duplicate tasks": make_scenario([(20.0, 15.0, 10.0)] * 3 + [(40.0, 0.0, 1.0)]),
    "collinear": make_scenario([(10.0 * i, 0.0, 2.0) for i in range(1, 6)], range_=6.0),
    "collinear diagonal": make_scenario(
        [(7.0 * i, 7.0 * i, 1.0 * i) for i in range(1, 5)], range_=8.0
    ),
    "all z = 0": make_scenario([(30.0, 5.0, 0.0), (60.0, 40.0, 0.0), (5.0, 70.0, 0.0)], range_=9),
    "task at the range height": make_scenario([(20.0, 20.0, 10.0), (25.0, 20.0, 3.0)], range_=10),
    "task directly above the start": make_scenario([(0.0, 0.0, 5.0), (40.0, 10.0, 2.0)], range_=8),
    "next cluster straight behind": make_scenario(
        [(30.0, 0.0, 1.0), (-40.0, 0.0, 1.0), (-80.0, 0.0, 2.0)], range_=5.0
    ),
    "cluster behind the start": make_scenario([(-30.0, 0.0, 2.0), (-60.0, 0.0, 2.0)], range_=5),
    "vertical line (same x)": make_scenario(
        [(0.0, 30.0, 2.0), (0.0, 60.0, 2.0), (30.0, 60.0, 2.0)], range_=5.0
    ),
    "horizontal line (same y)": make_scenario(
        [(30.0, 0.0, 2.0), (60.0, 0.0, 2.0), (60.0, 30.0, 2.0)], range_=5.0
    ),
    "per_uav duplicates": make_scenario([(10.0, 10.0, 4.0)] * 4, unload="per_uav", range_=6.0),
    "endurance battery": make_scenario(
        [(15.0, 5.0, 3.0), (35.0, 25.0, 6.0), (5.0, 40.0, 1.0)], range_=7.0, battery="endurance"
    ),
}


@pytest.mark.parametrize("name", marked(PLANNERS, {"exact"}))
@pytest.mark.parametrize("case", sorted(DEGENERATE))
def test_degenerate_geometry(name: str, case: str) -> None:
    scenario = DEGENERATE[case]
    if scenario.task_count > max_tasks(name, scenario.task_count):
        pytest.skip("too many tasks for the exact planner")
    check_properties(scenario, name)


@pytest.mark.parametrize("name", marked(PLANNERS, {"exact"}))
def test_margin_keeps_flights_inside_the_shorter_range(name: str) -> None:
    scenario = random_scenario(max_tasks(name, 8), 5, range_=32.0, height=20.0)
    result = make_plan(scenario, name, {**planner_params(name), "margin": 0.1})
    plan = result.plan
    for stop in plan.stops:
        for task in stop.tasks:
            flight = flight_distance(stop.position, scenario.tasks[task])
            assert flight <= 0.9 * scenario.uav.range * (1.0 + 1e-9)
