"""The makespan lower bound: valid for every plan the checker accepts, tight where it should be."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dessim.generate import random_scenario
from dessim.kinematics import drive_time
from dessim.plan import Plan, Stop, flights_out_of_range
from dessim.scenario import Scenario
from dessim.schedule import evaluate
from planners import make_plan
from planners.bounds import (
    GRID_CELLS,
    StructureBounds,
    lower_bound,
    separated_tasks,
    separated_tasks_bound,
    structure_lower_bound,
    task_lower_bound,
    task_lower_bounds,
)
from tests.helpers import make_scenario
from tests.strategies import plans, scenarios


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_no_feasible_plan_beats_the_bound(data: st.DataObject) -> None:
    scenario = data.draw(scenarios(max_tasks=6))
    plan = data.draw(plans(scenario))
    if flights_out_of_range(plan, scenario):
        return  # a plan whose UAVs run dry is not a plan the bound speaks about
    bound = lower_bound(scenario)
    assert evaluate(scenario, plan).makespan >= bound - 1e-9 * max(1.0, bound)


def scalar_task_bound(scenario: Scenario, task: int) -> float:
    """The per-task bound written out cell by cell, as in the module docstring."""
    carrier, uav = scenario.carrier, scenario.uav
    x, y, z = scenario.tasks[task]
    gap = math.hypot(x - carrier.start[0], y - carrier.start[1])
    radius = math.sqrt(max((uav.range * (1 + 1e-9)) ** 2 - z * z, 0.0))
    theta = 0.0
    if gap > 0:
        theta = abs(
            math.remainder(
                math.atan2(y - carrier.start[1], x - carrier.start[0]) - carrier.heading, math.tau
            )
        )
    reach = min(gap, radius)
    best = math.inf
    for cell in range(GRID_CELLS):
        low, high = reach * cell / GRID_CELLS, reach * (cell + 1) / GRID_CELLS
        slack = math.asin(high / gap) if high < gap else math.pi
        turn = max(theta - slack, 0.0) / carrier.turn_rate
        drive = drive_time(gap - high, carrier.max_speed, carrier.acceleration)
        best = min(best, drive + turn + math.hypot(low, z) / uav.speed)
    return best + carrier.unload_time


def test_vectorised_bound_equals_the_cell_by_cell_one() -> None:
    scenario = random_scenario(40, 11)
    scenario = make_scenario(list(scenario.tasks), start=(30.0, 60.0), heading=2.0, range_=33.0)
    vector = task_lower_bounds(scenario)
    for task in range(scenario.task_count):
        assert vector[task] == pytest.approx(scalar_task_bound(scenario, task), rel=1e-12)
    assert task_lower_bound(scenario, 3) == vector[3]


def test_a_task_directly_above_the_start_is_tight() -> None:
    scenario = make_scenario([(0.0, 0.0, 6.0)], unload_time=1.5, speed=2.0, range_=10.0)
    plan = Plan(scenario.name, "by hand", (Stop((0.0, 0.0), (0,)),))
    assert lower_bound(scenario) == pytest.approx(evaluate(scenario, plan).makespan, rel=1e-12)


def test_per_uav_unloads_add_up() -> None:
    scenario = make_scenario([(0.0, 0.0, 4.0)] * 5, unload="per_uav", unload_time=2.0, speed=1.0)
    plan = Plan(scenario.name, "by hand", (Stop((0.0, 0.0), (0, 1, 2, 3, 4)),))
    assert evaluate(scenario, plan).makespan == pytest.approx(5 * 2.0 + 4.0)
    assert lower_bound(scenario) == pytest.approx(5 * 2.0 + 4.0, rel=1e-9)


def test_turning_round_counts() -> None:
    ahead = make_scenario([(50.0, 0.0, 3.0)], heading=0.0, range_=3.0)
    behind = make_scenario([(-50.0, 0.0, 3.0)], heading=0.0, range_=3.0)
    turn = math.pi / behind.carrier.turn_rate
    assert lower_bound(behind) == pytest.approx(lower_bound(ahead) + turn, rel=1e-6)


def test_separated_tasks_need_their_own_stops() -> None:
    tasks = [(20.0 * i, 0.0, 1.0) for i in range(1, 6)]
    scenario = make_scenario(tasks, range_=2.0, unload_time=3.0)
    chosen = separated_tasks(scenario, 0.0)
    assert sorted(chosen) == [0, 1, 2, 3, 4]
    radius = math.sqrt((2.0 * (1 + 1e-9)) ** 2 - 1.0)
    expected = max(
        5 * 3.0
        + drive_time(20.0 - radius, 10.0, 5.0)
        + 4 * drive_time(separation, 10.0, 5.0)
        + 1.0 / 2.0
        for separation in [0.0, *(f * 2.0 for f in (0.25, 0.5, 1.0, 2.0, 4.0))]
        if separation <= 20.0 - 2 * radius
    )
    assert separated_tasks_bound(scenario) >= expected - 1e-9
    assert lower_bound(scenario) >= separated_tasks_bound(scenario)


def test_bound_runs_on_ten_thousand_tasks() -> None:
    scenario = random_scenario(10_000, 4)
    bounds = task_lower_bounds(scenario)
    assert bounds.shape == (10_000,) and np.isfinite(bounds).all()
    assert lower_bound(scenario) >= bounds.max()


def test_the_structure_bound_is_below_a_plan_of_its_structure() -> None:
    scenario = random_scenario(5, 3, size=40.0, range_=32.0)
    result = make_plan(scenario, "refine", {"max_iterations": 30})
    bounds = StructureBounds(scenario)
    structure = [sum(1 << q for q in stop.tasks) for stop in result.plan.stops]
    makespan = result.prediction.makespan
    value = bounds.structure_bound(structure, 0.0, makespan)
    assert value <= makespan
    assert not bounds.structure_refuted(structure, makespan + 1e-6)
    assert not bounds.structure_refuted(structure, makespan + 1e-6, refined=True)
    assert value <= bounds.structure_bound(structure, 0.0, makespan, refined=True) <= makespan
    # Refuted just above the bound, not refuted at the makespan: bisection brackets it.
    assert bounds.structure_refuted(structure, value)


def test_the_structure_bound_raises_the_mission_bound() -> None:
    scenario = random_scenario(6, 0)
    old = max(float(task_lower_bounds(scenario).max()), separated_tasks_bound(scenario))
    assert lower_bound(scenario) == structure_lower_bound(scenario, old)
    assert lower_bound(scenario) > 1.05 * old


def test_a_single_task_structure_bound_is_tight() -> None:
    # One task ahead: the bound is within 1 % of the sampled optimum (test_exact's brute force).
    scenario = make_scenario([(60.0, 0.0, 10.0)])
    optimum = make_plan(scenario, "exact").prediction.makespan
    assert optimum * 0.99 <= lower_bound(scenario) <= optimum + 1e-9


def test_no_structure_with_too_far_a_group_survives() -> None:
    # Two tasks 50 m apart, range 10 m: no stop reaches both, so no group holds both.
    scenario = make_scenario([(0.0, 0.0, 1.0), (50.0, 0.0, 1.0)], range_=10.0)
    assert StructureBounds(scenario).groups() == [1, 2]


@pytest.mark.slow
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_planner_and_the_exact_optimum_respect_the_bound(data: st.DataObject) -> None:
    """The validity property of issue 24: every planner's plan on a random mission, and
    exact's optimum with its certified bound, are at or above the mission's bound."""
    scenario = data.draw(scenarios(max_tasks=5))
    bound = lower_bound(scenario)
    slack = 1e-9 * max(1.0, bound)
    for name in ("lee2016", "nearest", "tsp", "refine"):
        params = {"max_iterations": 20} if name == "refine" else {}
        assert make_plan(scenario, name, params).prediction.makespan >= bound - slack, name
    exact = make_plan(scenario, "exact")
    assert exact.prediction.makespan >= bound - slack
    assert bound - slack <= exact.stats["bound"] <= exact.prediction.makespan + slack
