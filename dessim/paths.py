"""The paths of a mission on a site with obstacles, as plain data for output files.

A plan on a site with obstacles is only checkable by someone without dessim if its
paths come with it: each carrier leg's polyline (start, corners, stop; metres) and each
UAV's flight polyline from its launch stop's ground point (x, y, 0) to its task
(x, y, z), and in a collect mission back to its recovery stop. :func:`leg_paths` gives
the legs (plan JSON ``stops[k].path``), :func:`mission_paths` everything
(``simulate --json``'s ``paths``). Without obstacles both are empty: output files stay
what they were.
"""

from __future__ import annotations

from typing import Any

from dessim.kinematics import LegProfile, PolylineLeg
from dessim.mission import leg_profiles, return_leg_profile
from dessim.plan import Plan
from dessim.scenario import Point2, Scenario
from dessim.site import site_of


def leg_path(leg: LegProfile) -> list[Point2]:
    """A leg's polyline: its corners for a :class:`PolylineLeg`, else start and end."""
    return leg.path if isinstance(leg, PolylineLeg) else [leg.start, leg.end]


def leg_paths(scenario: Scenario, plan: Plan) -> tuple[tuple[Point2, ...], ...]:
    """Per stop, the polyline of the leg that reaches it (none without obstacles)."""
    if not scenario.obstacles:
        return ()
    return tuple(tuple(leg_path(leg)) for leg in leg_profiles(scenario, plan))


def mission_paths(scenario: Scenario, plan: Plan) -> dict[str, Any] | None:
    """Every path of the mission as JSON-ready lists, or None without obstacles:
    ``legs`` (one polyline per stop), ``return_leg`` (or None) and ``flights`` (per
    UAV: task, stop, ``out`` and, when recovered, ``back``)."""
    if not scenario.obstacles:
        return None
    site = site_of(scenario)
    legs = leg_profiles(scenario, plan)
    home = return_leg_profile(scenario, legs[-1] if legs else None)
    recovered_at = {task: k for k, stop in enumerate(plan.stops) for task in stop.recover}
    flights = []
    for index, stop in enumerate(plan.stops):
        for task in stop.tasks:
            target = scenario.tasks[task]
            flight: dict[str, Any] = {
                "task": task,
                "stop": index,
                "out": [list(p) for p in site.flight_path(stop.position, target)],
            }
            if task in recovered_at:
                back = site.flight_path(plan.stops[recovered_at[task]].position, target)
                flight["back"] = [list(p) for p in reversed(back)]
            flights.append(flight)
    return {
        "legs": [[list(p) for p in leg_path(leg)] for leg in legs],
        "return_leg": None if home is None else [list(p) for p in leg_path(home)],
        "flights": flights,
    }
