"""Planners on collect missions: the planner-side timeline agrees with the model's closed
form, every planner's plan passes the plan check and the margin, the lower bound holds,
refine never loses to launch and wait, and every refusal is one line naming the field."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.cli import main
from dessim.errors import InputError
from dessim.generate import random_scenario
from dessim.plan import Plan
from dessim.plan_check import check_plan
from dessim.scenario import Scenario
from dessim.schedule import evaluate
from planners import make_plan
from planners.collect import CollectModel, route_from_stops
from planners.collect_search import CollectSearch, baseline_route, wide_routes
from planners.registry import register
from tests.helpers import assert_refused, fig7_with
from tests.planners.test_registry import TinyPlanner, forget
from tests.strategies import collect_missions


def collect_scenario(
    m: int, seed: int, service: float | tuple[float, ...], *, unload: str = "per_stop"
) -> Scenario:
    """A random collect mission whose endurance leaves room for a service of ``service``."""
    longest = max(service) if isinstance(service, tuple) else service
    base = random_scenario(
        m,
        seed,
        height=10.0,
        range_=50.0 + longest,
        battery="endurance",
        unload=unload,  # type: ignore[arg-type]
    )
    return dataclasses.replace(
        base,
        mission="collect",
        uav=dataclasses.replace(base.uav, service_time=service),
        carrier=dataclasses.replace(base.carrier, recover_time=2.0),
    )


def planner_timeline(scenario: Scenario, plan: Plan) -> Any:
    route = route_from_stops(scenario, plan.stops)
    return CollectModel(scenario).timeline(route.positions, route.launches, route.recover_at)


@settings(max_examples=150, deadline=None)
@given(collect_missions(max_tasks=6))
def test_planner_timeline_agrees_with_the_closed_form(mission: tuple[Scenario, Plan]) -> None:
    scenario, plan = mission
    schedule = evaluate(scenario, plan)
    assert schedule.collect is not None
    if not schedule.success:
        return  # planners never keep a plan that loses a UAV; the timeline assumes none
    timeline = planner_timeline(scenario, plan)
    assert timeline.makespan == pytest.approx(schedule.makespan, abs=1e-9)
    for uav in schedule.collect.uavs:
        assert timeline.launch[uav.task] == pytest.approx(uav.launch, abs=1e-9)
        assert timeline.ready[uav.task] == pytest.approx(uav.reached, abs=1e-9)
        assert timeline.stowed[uav.task] == pytest.approx(uav.stowed, abs=1e-9)
    assert timeline.carrier_wait == pytest.approx(schedule.collect.carrier_wait_time, abs=1e-8)


PLANNERS = ("nearest", "tsp", "refine", "exact")


@pytest.mark.slow
@settings(max_examples=8, deadline=None)
@given(
    m=st.integers(2, 5),
    seed=st.integers(0, 10_000),
    service=st.sampled_from([0.0, 12.0, 30.0]),
    unload=st.sampled_from(["per_stop", "per_uav"]),
    margin=st.sampled_from([0.0, 0.1]),
    home=st.booleans(),
)
def test_every_planner_is_checked_within_margin_and_above_the_bound(
    m: int, seed: int, service: float, unload: str, margin: float, home: bool
) -> None:
    scenario = collect_scenario(m, seed, service, unload=unload)
    scenario = dataclasses.replace(
        scenario, carrier=dataclasses.replace(scenario.carrier, return_to_start=home)
    )
    effective = scenario.with_range(scenario.uav.range * (1.0 - margin))
    makespans = {}
    for name in PLANNERS:
        params: dict[str, Any] = {"margin": margin}
        if name == "refine":
            params["max_iterations"] = 150
        if name == "exact":
            params["incumbent_iterations"] = 4
        result = make_plan(scenario, name, params)
        check_plan(result.plan, scenario)
        schedule = evaluate(scenario, result.plan)
        assert schedule.success
        assert schedule.makespan == pytest.approx(result.prediction.makespan, abs=1e-9)
        assert result.prediction.lower_bound is not None
        assert result.prediction.lower_bound <= schedule.makespan + 1e-9
        flights = planner_timeline(scenario, result.plan).flight_times
        assert float(flights.max()) <= effective.uav.endurance * (1.0 + 1e-12)
        makespans[name] = schedule.makespan
    # refine starts from the best launch-and-wait plan; exact from refine.
    assert makespans["refine"] <= min(makespans["tsp"], makespans["nearest"]) + 1e-9


def test_launch_and_wait_recovers_every_uav_at_its_own_stop() -> None:
    scenario = collect_scenario(12, 3, 20.0)
    for name in ("nearest", "tsp"):
        plan = make_plan(scenario, name).plan
        for stop in plan.stops:
            assert sorted(stop.tasks) == sorted(stop.recover)


def test_refine_leapfrogs_and_beats_launch_and_wait_clearly() -> None:
    scenario = collect_scenario(7, 4, 25.0, unload="per_uav")
    _, start = baseline_route(scenario)
    model = CollectModel(scenario)
    baseline = model.score(start.positions, start.launches, start.recover_at)[0]
    plan = make_plan(scenario, "refine", {"max_iterations": 300}).plan
    assert any(set(stop.recover) - set(stop.tasks) for stop in plan.stops)  # some leapfrog
    assert evaluate(scenario, plan).makespan < 0.9 * baseline


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_regroup_and_exchange_keep_plans_whole_and_only_improve(seed: int) -> None:
    scenario = collect_scenario(6, seed, 15.0 * seed)
    _, start = baseline_route(scenario)
    search = CollectSearch(scenario, start, np.random.default_rng(seed))
    changed = 0
    for k in range(60):
        before, layout = search.score, [sorted(g) for g in search.current.launches]
        kept = (search.regroup if k % 2 else search.exchange)()
        route = search.current
        assert search.score <= before
        assert kept == (search.score < before)
        assert sorted(q for g in route.launches for q in g) == list(range(6))
        where = route.launch_stop(6)
        assert all(route.recover_at[q] >= where[q] for q in range(6))
        changed += [sorted(g) for g in route.launches] != layout
    assert changed > 0  # some launch groups changed


def test_wide_starts_recover_every_uav_directly_below_its_task() -> None:
    scenario = collect_scenario(8, 5, 10.0)
    routes = wide_routes(scenario)
    assert routes
    for route in routes:
        for q, j in enumerate(route.recover_at):
            assert route.positions[j] == pytest.approx(tuple(scenario.task_array[q][:2]))
            assert not route.launches[j]


def test_the_lower_bound_counts_service_return_and_the_landing_pad() -> None:
    scenario = collect_scenario(6, 1, 10.0)
    from planners.bounds import collect_lower_bound, task_lower_bounds

    bound = collect_lower_bound(scenario)
    heights = scenario.task_array[:, 2]
    per_task = task_lower_bounds(scenario) + 10.0 + heights / scenario.uav.speed + 2.0
    assert bound >= float(per_task.max())
    assert bound >= float((per_task - 2.0).min()) + 6 * 2.0


# -- refusals ---------------------------------------------------------------------------


def test_a_planner_without_collect_is_refused_naming_those_with_it() -> None:
    with pytest.raises(InputError) as caught:
        make_plan(collect_scenario(4, 0, 5.0), "lee2016")
    error = caught.value
    assert error.source == "planner"
    assert "lee2016 does not plan collect missions" in str(error)
    assert "nearest, tsp, refine, exact" in str(error)


def test_exact_refuses_collect_missions_of_more_than_six_tasks() -> None:
    with pytest.raises(InputError) as caught:
        make_plan(collect_scenario(7, 0, 5.0), "exact", {"max_tasks": 9})
    assert caught.value.source == "params" and caught.value.field == "max_tasks"


def test_a_service_time_no_round_trip_fits_is_refused() -> None:
    scenario = collect_scenario(3, 0, (5.0, 500.0, 5.0))
    scenario = scenario.with_range(60.0)
    with pytest.raises(InputError) as caught:
        make_plan(scenario, "tsp")
    assert caught.value.field == "uav.service_time"
    assert "task 1" in str(caught.value)
    with pytest.raises(InputError) as caught:
        make_plan(collect_scenario(3, 0, 45.0), "tsp", {"margin": 0.5})
    assert caught.value.source == "params" and caught.value.field == "margin"


def collect_file(tmp_path: Path, **changes: object) -> Path:
    data = fig7_with(
        mission="collect", uav__battery="endurance", uav__range=60.0, uav__service_time=5.0
    )
    for dotted, value in changes.items():
        *parents, last = dotted.split("__")
        node = data
        for part in parents:
            node = node[part]
        node[last] = value
    path = tmp_path / "collect.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("argv", "changes", "fragments"),
    [
        (["--planner", "lee2016"], {}, ("--planner", "lee2016 does not plan collect missions")),
        (
            ["--planner", "exact", "--param", "max_tasks=9"],
            {"tasks": [[1.0, 2.0, 3.0]] * 7, "carrier__uavs": 7},
            ("max_tasks",),
        ),
        (["--planner", "tsp"], {"uav__service_time": 500.0}, ("uav.service_time", "task 0")),
        (["--planner", "tsp", "--param", "margin=0.75"], {}, ("margin", "endurance")),
    ],
)
def test_the_command_line_refuses_with_exit_2_and_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    changes: dict[str, object],
    fragments: tuple[str, ...],
) -> None:
    path = collect_file(tmp_path, **changes)
    status = main(["plan", str(path), *argv, "-o", str(tmp_path / "plan.json")])
    assert_refused(status, capsys.readouterr().err, *fragments)
    assert not (tmp_path / "plan.json").exists()


def test_a_collect_plan_round_trips_through_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = collect_file(tmp_path)
    out = tmp_path / "plan.json"
    argv = ["plan", str(path), "--planner", "refine", "--param", "max_iterations=50"]
    assert main([*argv, "-o", str(out)]) == 0
    assert main(["simulate", str(path), "--plan", str(out)]) == 0
    assert "Traceback" not in capsys.readouterr().err


class WaitingTiny(TinyPlanner):
    """The registry test's planner, declared a launch-and-wait collect planner."""

    collect: ClassVar[str] = "launch_and_wait"


def test_a_plug_in_declares_collect_support_with_one_attribute() -> None:
    scenario = collect_scenario(4, 2, 10.0)
    register("tiny-deploy", TinyPlanner)
    register("tiny-collect", WaitingTiny)
    try:
        with pytest.raises(InputError) as caught:
            make_plan(scenario, "tiny-deploy")
        assert "tiny-collect" in str(caught.value) and "tiny-deploy," not in str(caught.value)
        plan = make_plan(scenario, "tiny-collect").plan
        check_plan(plan, scenario)
        assert all(stop.recover == stop.tasks for stop in plan.stops)
    finally:
        forget("tiny-deploy")
        forget("tiny-collect")


def test_the_collect_sweep_compares_launch_and_wait_with_refine() -> None:
    from studies.spec import cells, load_study
    from tests.helpers import ROOT

    spec = load_study(ROOT / "configs" / "collect_sweep.yaml")
    grid = cells(spec)
    assert spec.labels == ("tsp", "refine")
    assert all(cell.scenario.mission == "collect" for cell in grid)
    assert all(cell.scenario.uav.battery == "endurance" for cell in grid)
    assert {cell.scenario.uav.service_time for cell in grid} == {0.0, 20.0}
    assert {cell.noise.uav_speed.cv for cell in grid} == {0.0, 0.1, 0.2}
    assert {params["margin"] for cell in grid for params in cell.params} == {0.0, 0.1, 0.2}


@pytest.mark.parametrize("name", ["tsp", "refine"])
def test_a_margin_keeps_every_noiseless_flight_time_inside_the_reduced_endurance(
    name: str,
) -> None:
    scenario = collect_scenario(8, 5, 20.0, unload="per_uav")
    margin = 0.15
    params: dict[str, Any] = {"margin": margin}
    if name == "refine":
        params["max_iterations"] = 200
    plan = make_plan(scenario, name, params).plan
    flights = planner_timeline(scenario, plan).flight_times
    assert float(flights.max()) <= scenario.uav.endurance * (1.0 - margin) * (1.0 + 1e-12)
    schedule = evaluate(scenario, plan)
    assert schedule.collect is not None
    assert schedule.collect.max_airtime_fraction <= (1.0 - margin) * (1.0 + 1e-12)
