"""``refine`` and the stop-position optimiser: never worse than the start, reproducible with
an iteration limit, flights within the margin-reduced range, parameters checked at the CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.cli import main
from dessim.generate import random_scenario
from dessim.kinematics import flight_distance, within_range
from dessim.plan import Plan, Stop
from dessim.scenario import Scenario
from dessim.schedule import evaluate
from planners import make_plan
from planners.baselines import best_baseline, plan_makespan
from planners.refine import RefineParams, RefinePlanner
from planners.stop_positions import (
    minimax_point,
    optimise_route,
    retreat,
    route_times,
    single_threaded,
)
from tests.helpers import FIG7, make_scenario


def start_makespan(scenario: Scenario) -> float:
    return plan_makespan(scenario, best_baseline(scenario)[1])


def all_flights_within(plan: Plan, scenario: Scenario, range_: float) -> bool:
    return all(
        within_range(flight_distance(stop.position, scenario.tasks[task]), range_)
        for stop in plan.stops
        for task in stop.tasks
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "scenario",
    [
        random_scenario(3, 7),
        random_scenario(8, 3, unload="per_uav"),
        random_scenario(12, 4, battery="endurance"),
        random_scenario(25, 5, height=15.0, range_=20.0),
    ],
    ids=lambda s: s.name,
)
def test_refine_is_never_worse_than_its_start(scenario: Scenario) -> None:
    result = make_plan(scenario, "refine", {"max_iterations": 40})
    plan = result.plan
    assert result.prediction.makespan <= start_makespan(scenario) + 1e-12
    assert result.prediction.makespan == pytest.approx(evaluate(scenario, plan).makespan, abs=0)


@pytest.mark.slow
def test_refine_is_reproducible_with_an_iteration_limit() -> None:
    scenario = random_scenario(15, 11)
    first = make_plan(scenario, "refine", {"max_iterations": 60, "seed": 3}).plan
    second = make_plan(scenario, "refine", {"max_iterations": 60, "seed": 3}).plan
    assert first.stops == second.stops
    other_result = make_plan(scenario, "refine", {"max_iterations": 60, "seed": 4})
    assert other_result.prediction.makespan <= start_makespan(scenario) + 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("margin", [0.05, 0.2])
def test_refine_with_margin_keeps_every_flight_within_the_reduced_range(margin: float) -> None:
    scenario = random_scenario(10, 2, range_=40.0)
    result = make_plan(scenario, "refine", {"margin": margin, "max_iterations": 40})
    plan = result.plan
    assert all_flights_within(plan, scenario, scenario.uav.range * (1.0 - margin))
    assert plan.params["margin"] == margin


@pytest.mark.slow
def test_refine_handles_a_large_mission_within_its_iteration_budget() -> None:
    scenario = random_scenario(300, 1)
    result = make_plan(scenario, "refine", {"max_iterations": 20})
    plan = result.plan
    assert sorted(plan.task_order) == list(range(300))
    assert result.prediction.makespan <= start_makespan(scenario) + 1e-12


def test_refine_reports_no_worse_than_start_through_the_planner_directly() -> None:
    scenario = random_scenario(6, 9)
    stops = RefinePlanner().stops(scenario, RefineParams(max_iterations=0))
    assert plan_makespan(scenario, stops) <= start_makespan(scenario) + 1e-12


@pytest.mark.parametrize(
    ("param", "fragment"),
    [
        ("bogus=1", "unknown parameter of refine"),
        ("time_limit=abc", "time_limit: must be float"),
        ("max_iterations=1.5", "max_iterations: must be int"),
        ("time_limit=-1", "time_limit must be"),
        ("seed=true", "seed: must be int"),
        ("margin=1.0", "margin must be in [0, 1)"),
    ],
)
def test_refine_bad_parameters_exit_2_with_one_line(
    param: str, fragment: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = str(FIG7)
    status = main(["plan", path, "--planner", "refine", "--param", param])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert fragment in err


def test_refine_parameters_from_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = str(FIG7)
    out = str(tmp_path / "plan.json")
    argv = ["plan", path, "--set", "uav.range=15", "--planner", "refine"]
    argv += ["--param", "max_iterations=30", "--param", "margin=0.05", "-o", out]
    assert main(argv) == 0
    text = Path(out).read_text(encoding="utf-8")
    assert '"max_iterations": 30' in text and '"margin": 0.05' in text
    capsys.readouterr()


# -- the stop-position optimiser -----------------------------------------------------


@settings(max_examples=15, deadline=None)
@given(
    m=st.integers(min_value=1, max_value=6),
    seed=st.integers(min_value=0, max_value=10_000),
    unload=st.sampled_from(["per_stop", "per_uav"]),
)
def test_route_times_agree_with_the_closed_form(m: int, seed: int, unload: str) -> None:
    scenario = random_scenario(m, seed, unload=unload)  # type: ignore[arg-type]
    stops = best_baseline(scenario)[1]
    groups = [stop.tasks for stop in stops]
    positions = np.array([stop.position for stop in stops])
    times = route_times(scenario, groups, positions)
    schedule = evaluate(scenario, Plan(scenario.name, "x", tuple(stops)))
    assert times.makespan == pytest.approx(schedule.makespan, abs=1e-9)
    assert times.arrive == pytest.approx([s.arrive for s in schedule.stops], abs=1e-9)


@settings(max_examples=10, deadline=None)
@given(m=st.integers(min_value=1, max_value=5), seed=st.integers(min_value=0, max_value=10_000))
def test_optimised_positions_are_no_worse_and_within_range(m: int, seed: int) -> None:
    scenario = random_scenario(m, seed)
    stops = best_baseline(scenario)[1]
    groups = [stop.tasks for stop in stops]
    start = np.array([stop.position for stop in stops])
    with single_threaded():
        positions, value = optimise_route(scenario, groups, [start], max_iterations=30)
    found = [Stop((float(p[0]), float(p[1])), g) for p, g in zip(positions, groups, strict=True)]
    assert plan_makespan(scenario, found) == pytest.approx(value, abs=1e-9)
    assert value <= plan_makespan(scenario, stops) + 1e-9
    # Within range as the plan checker counts it (RANGE_TOLERANCE): a start layout from a
    # baseline may sit a few ulps beyond d_max; optimised positions are pulled inside it.
    assert all_flights_within(Plan(scenario.name, "x", tuple(found)), scenario, scenario.uav.range)


def test_retreat_stops_exactly_at_the_range() -> None:
    scenario = random_scenario(2, 0, range_=60.0)
    group = (0, 1)
    anchor, farthest = minimax_point(scenario, group)
    assert farthest <= scenario.uav.range
    far = anchor + np.array([500.0, 0.0])
    pulled = retreat(scenario, group, far, anchor)
    longest = max(flight_distance((pulled[0], pulled[1]), scenario.tasks[q]) for q in group)
    assert longest <= scenario.uav.range
    assert longest == pytest.approx(scenario.uav.range, rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("unload", ["per_stop", "per_uav"])
def test_refine_splits_stops_of_tasks_at_one_ground_point(unload: str) -> None:
    # Splitting by the two farthest tasks must not leave an empty stop when all coincide.
    scenario = make_scenario([(10.0, 10.0, 4.0)] * 4 + [(30.0, 0.0, 1.0)], unload=unload)
    result = make_plan(scenario, "refine", {"max_iterations": 80, "seed": 2})
    plan = result.plan
    assert sorted(plan.task_order) == list(range(5))
    assert all(stop.tasks for stop in plan.stops)
