"""The baselines ``refine`` and ``exact`` start from: lee2016, tsp and nearest, by import.

``refine`` starts its local search from the best of these three (the lowest noiseless
makespan, the paper's eq. 2, by the closed form :func:`dessim.schedule.evaluate`), and
``exact`` takes that as its first incumbent. They are imported here directly rather
than looked up in :mod:`planners.registry`, so that the registry can import every
planner lazily without an import cycle (registry → exact → refine → registry), and so
that registering another planner under one of these names cannot change what
``refine`` starts from. Times in seconds.
"""

from __future__ import annotations

import math

from dessim.kinematics import within_range
from dessim.plan import Plan, Stop
from dessim.scenario import Scenario
from dessim.schedule import evaluate
from planners.base import Planner
from planners.lee2016 import Lee2016Planner
from planners.nearest import NearestPlanner
from planners.obstacles import feasible_stops, site_feasible
from planners.stop_positions import flights
from planners.tsp import TSPPlanner

#: The baselines, in the order they are tried (the first of equal makespans wins).
BASELINES: tuple[type[Planner], ...] = (Lee2016Planner, TSPPlanner, NearestPlanner)


def plan_makespan(scenario: Scenario, stops: list[Stop]) -> float:
    """The closed-form makespan (:func:`dessim.schedule.evaluate`), the one true score;
    on a site with obstacles inf for stops the site refuses
    (:func:`planners.obstacles.site_feasible`), else with the legs' and flights' paths."""
    if scenario.obstacles and not site_feasible(scenario, stops):
        return math.inf
    return evaluate(scenario, Plan(scenario.name, "refine", tuple(stops))).makespan


def stops_in_range(scenario: Scenario, stops: list[Stop]) -> bool:
    """Whether every flight of ``stops`` passes the plan check (``within_range``; with
    obstacles the site's flight paths, :func:`planners.obstacles.site_feasible`)."""
    if scenario.obstacles:
        return site_feasible(scenario, stops)
    return all(
        within_range(float(d), scenario.uav.range)
        for stop in stops
        for d in flights(scenario, stop.tasks, stop.position)
    )


def best_baseline(scenario: Scenario) -> tuple[str, list[Stop]]:
    """The baseline with the lowest makespan on ``scenario`` (margin already applied)."""
    best: tuple[float, str, list[Stop]] | None = None
    for planner in BASELINES:
        stops = feasible_stops(scenario, planner().stops(scenario, planner.Params()))
        if not stops_in_range(scenario, stops):
            continue
        value = plan_makespan(scenario, stops)
        if best is None or value < best[0]:
            best = (value, planner.name, stops)
    if best is None:
        raise RuntimeError("refine: no baseline planner produced a plan")
    return best[1], best[2]
