"""Planning as a service to the rest of dessim: name + parameters → a checked Plan.

:func:`make_plan` is the single place that validates parameters, applies the
planning margin (an effective range of d_max·(1 − margin)), times the planner,
puts each stop's UAVs in unloading order (longest flight first under per_uav, for
every planner, third-party ones included), checks that every task is served once
and every flight is within range (``dessim.kinematics.RANGE_TOLERANCE``), and
returns the plan in a :class:`dessim.plan.PlanningResult` with its prediction
(the closed-form makespan of eq. 1–2 in seconds, the carrier distance in metres and
the lower bound of :mod:`planners.bounds`) and statistics. Bad input is an
:class:`~dessim.errors.InputError` naming the argument (``planner``, ``params``).

A collect mission (``mission: collect``) goes to the planners that declare it
(:func:`planners.base.collect_support`; any other is refused, naming those that do):
``launch_and_wait`` planners' stops each recover their own UAVs
(:func:`planners.collect.launch_and_wait`), ``native`` ones return collect stops. The
mission must be flyable at all (every task's shortest round trip within the
endurance, :func:`planners.collect.check_feasible`); each stop's UAVs are put in the
collect unloading order (longest round trip first under per_uav,
:meth:`planners.collect.CollectModel.launch_order`), and the noiseless flight time of
every UAV, hovering and queueing included, must be within the endurance of the
margin-reduced scenario, endurance·(1 − margin).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from dessim.errors import InputError
from dessim.kinematics import flight_distances, longest_flight_first
from dessim.paths import leg_paths
from dessim.plan import (
    Plan,
    PlanningResult,
    Prediction,
    Stop,
    flights_out_of_range,
)
from dessim.plan_check import check_plan
from dessim.scenario import Scenario
from dessim.schedule import evaluate
from dessim.site import site_of
from planners.base import PlannerParams, build_params, collect_support, params_to_dict
from planners.bounds import lower_bound
from planners.collect import (
    CollectModel,
    check_feasible,
    is_collect,
    launch_and_wait,
    route_from_stops,
)
from planners.obstacles import REORDERED, check_planner, feasible_stops, reorder_on_leg_times
from planners.registry import collect_planners, get_planner


class PlannerError(RuntimeError):
    """A planner broke its contract (a task missed, a flight out of range): a bug."""


def predict(scenario: Scenario, plan: Plan, bound: bool = True) -> Prediction:
    """The closed-form makespan and carrier distance of ``plan``, and the lower bound
    (``bound=False``: none; the stop-structure bound of a mission of at most
    :data:`~planners.bounds.STRUCTURE_MAX_TASKS` tasks costs a good part of a second)."""
    schedule = evaluate(scenario, plan)
    return Prediction(
        schedule.makespan,
        schedule.carrier_distance,
        lower_bound(scenario) if bound else None,
        leg_paths(scenario, plan),
    )


def finish_plan(
    scenario: Scenario,
    planner: str,
    params: PlannerParams,
    stops: list[Stop],
    seconds: float,
    extra: Mapping[str, float] | None = None,
    bound: bool = True,
) -> PlanningResult:
    """Check stops from a planner, put them in unloading order (:func:`unloading_order`)
    and wrap them in a result with the plan's prediction (with the lower bound unless
    ``bound`` is false); ``extra`` statistics (a planner's ``last_stats``, e.g.
    ``exact``'s ``proven``) join ``planning_seconds``."""
    draft = Plan(scenario.name, planner, tuple(stops), params_to_dict(params))
    try:
        check_plan(draft, scenario, f"planner {planner}")
    except InputError as error:
        raise PlannerError(str(error)) from None
    if is_collect(scenario):
        draft = dataclasses.replace(draft, stops=tuple(collect_order(scenario, draft.stops)))
    else:
        draft = dataclasses.replace(draft, stops=unloading_order(scenario, draft.stops))
    too_long = flights_out_of_range(draft, scenario)
    if too_long:
        task, distance = too_long[0]
        raise PlannerError(
            f"planner {planner}: flight to task {task} is {distance} m, beyond {scenario.uav.range}"
        )
    if is_collect(scenario):
        check_flight_times(scenario, params, draft, planner)
    stats = {"planning_seconds": seconds, "stops": float(len(stops))}
    stats.update(extra or {})
    return PlanningResult(draft, predict(scenario, draft, bound), stats)


def unloading_order(scenario: Scenario, stops: tuple[Stop, ...]) -> tuple[Stop, ...]:
    """The stops with their tasks in unloading order: under per_uav longest flight first
    (:func:`dessim.kinematics.longest_flight_first`), under per_stop as the planner gave
    them (every UAV of a stop launches together, so the order changes no time)."""
    if scenario.carrier.unload == "per_stop":
        return stops
    ordered = []
    site = site_of(scenario)
    for stop in stops:
        at = np.asarray(stop.position, dtype=float)
        flights = flight_distances(at, scenario.task_array[list(stop.tasks)])
        if scenario.obstacles:  # the lengths of the flight paths around obstacles
            flights = np.array(
                [site.flight_length(stop.position, scenario.tasks[t]) for t in stop.tasks]
            )
        ordered.append(Stop(stop.position, tuple(longest_flight_first(stop.tasks, flights))))
    return tuple(ordered)


def collect_order(scenario: Scenario, stops: tuple[Stop, ...]) -> list[Stop]:
    """Collect stops with each stop's UAVs in the collect unloading order."""
    return route_from_stops(scenario, stops).ordered(CollectModel(scenario)).stops()


def check_flight_times(scenario: Scenario, params: PlannerParams, plan: Plan, planner: str) -> None:
    """A planner bug if a noiseless flight time exceeds endurance·(1 − margin)."""
    effective = scenario.with_range(scenario.uav.range * (1.0 - params.margin))
    model = CollectModel(effective)
    route = route_from_stops(scenario, plan.stops)
    timeline = model.timeline(route.positions, route.launches, route.recover_at)
    flights = timeline.flight_times
    worst = int(np.argmax(flights))
    if flights[worst] > model.endurance:
        raise PlannerError(
            f"planner {planner}: task {worst}'s UAV flies {flights[worst]} s, beyond the "
            f"endurance {model.endurance} s (margin {params.margin})"
        )


def make_plan(
    scenario: Scenario,
    planner: str,
    params: Mapping[str, Any] | PlannerParams | None = None,
    bound: bool = True,
) -> PlanningResult:
    """Plan ``scenario`` with the named planner and its parameters (a mapping of raw
    values, or an instance of the planner's ``Params``). ``bound=False`` leaves the
    prediction's lower bound out (studies: it costs more than planning with most
    planners, and no study output uses it).

    Bad input is an :class:`~dessim.errors.InputError` naming the argument: ``planner``
    for an unknown name, ``params`` (with the field) for a bad parameter or a margin
    that puts a task out of reach.
    """
    implementation = get_planner(planner)
    collect = is_collect(scenario)
    support = collect_support(implementation) if collect else None
    if collect and support is None:
        raise InputError(
            "planner",
            f"{planner} does not plan collect missions (mission: collect); "
            f"planners that do: {', '.join(collect_planners())}",
        )
    typed = build_params(implementation, params if params is not None else {}, "params")
    effective = scenario.with_range(scenario.uav.range * (1.0 - typed.margin))
    for index, task in enumerate(effective.tasks):
        if task[2] > effective.uav.range:
            raise InputError(
                "params",
                f"task {index} ({task[2]} m high) is out of reach with margin {typed.margin}",
                ["margin"],
            )
    if collect:
        check_feasible(effective, typed.margin)
    check_planner(scenario, planner)
    started = time.perf_counter()
    if support == "launch_and_wait":
        stops = launch_and_wait(effective, implementation, typed).stops()
    else:
        stops = implementation.stops(effective, typed)
    if scenario.obstacles:  # planners place stops in the free plane: repair them
        try:
            stops = feasible_stops(effective, stops)
            if planner in REORDERED:  # order on the site's leg times
                stops = reorder_on_leg_times(effective, stops)
        except ValueError as error:
            raise InputError("params", str(error), ["margin"]) from None
    seconds = time.perf_counter() - started
    extra = getattr(implementation, "last_stats", None)
    return finish_plan(scenario, planner, typed, stops, seconds, extra, bound)
