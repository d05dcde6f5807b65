"""Planning around obstacles: every built-in planner's stops made feasible on a site.

The paper's planners place stops in an empty plane (its future work: "adopting a
conventional obstacle avoidance algorithm"). On a site with obstacles
(:mod:`dessim.site`) :func:`feasible_stops` takes a planner's stops and repairs them in
route order, so that no planner ignores the obstacles silently:

- a stop inside an obstacle that blocks the carrier, or cut off from its start, keeps
  its tasks but moves to a *witness* of its first task: the nearest candidate ground
  point in the carrier's reach from which a UAV reaches the task on one battery
  (:meth:`dessim.site.ObstacleSite.witness`);
- a task its stop does not reach along the site's flight path (geodesic reach: around or
  over the obstacles, within the margin-reduced range) leaves the stop; the tasks that
  left one stop are served by new stops right after it, each at a witness, a task
  joining an earlier new stop of that group when that stop reaches it too. In a collect
  mission a task recovered at its launch stop is recovered at its new stop.

``exact`` is refused on a site with obstacles (:data:`OBSTACLE_BLIND`): its optimality
proof assumes straight legs and flights. The lower bound of :mod:`planners.bounds`
stays valid: straight (Euclidean) legs and flights are never longer than paths.
Units: metres.
"""

from __future__ import annotations

from collections.abc import Sequence

from dessim.errors import InputError
from dessim.plan import Stop
from dessim.scenario import Scenario
from dessim.site import ObstacleSite, site_of

#: Planners that cannot plan around obstacles and are refused on a site with them.
OBSTACLE_BLIND = frozenset({"exact"})


def check_planner(scenario: Scenario, planner: str) -> None:
    """Refuse an obstacle-blind planner on a site with obstacles."""
    if scenario.obstacles and planner in OBSTACLE_BLIND:
        raise InputError(
            "planner",
            f"{planner} does not plan around obstacles (the scenario has "
            f"{len(scenario.obstacles)}); use tsp, nearest, lee2016 or refine",
        )


def feasible_stops(scenario: Scenario, stops: Sequence[Stop]) -> list[Stop]:
    """The planner's ``stops`` repaired for the site's obstacles (module docstring);
    unchanged without obstacles. Raises ``ValueError`` if a task has no witness (the
    scenario's validation refuses such a task, so only a margin can cause it)."""
    site = site_of(scenario)
    if not isinstance(site, ObstacleSite):
        return list(stops)
    tasks = scenario.tasks
    result: list[Stop] = []
    for stop in stops:
        position = stop.position
        if site.stop_problem(position) is not None and stop.tasks:
            position = _witness(site, scenario, stop.tasks[0])
        kept = [q for q in stop.tasks if site.reaches(position, tasks[q])]
        moved = [q for q in stop.tasks if q not in kept]
        own = set(stop.recover)
        result.append(Stop(position, tuple(kept), tuple(q for q in stop.recover if q not in moved)))
        added: list[tuple[tuple[float, float], list[int]]] = []
        for task in moved:
            home = next((at for at, group in added if site.reaches(at, tasks[task])), None)
            if home is None:
                added.append((_witness(site, scenario, task), [task]))
            else:
                next(group for at, group in added if at == home).append(task)
        for at, group in added:
            recover = tuple(q for q in group if q in own)
            result.append(Stop(at, tuple(group), recover))
    return [stop for stop in result if stop.tasks or stop.recover]


def site_feasible(scenario: Scenario, stops: Sequence[Stop]) -> bool:
    """Whether every stop is where the carrier can stop and drive to from the previous
    one, and reaches each of its tasks along the site's flight paths."""
    site = site_of(scenario)
    if not isinstance(site, ObstacleSite):
        return True
    carrier = scenario.carrier
    position, heading = carrier.start, carrier.heading
    for stop in stops:
        if site.stop_problem(stop.position) is not None:
            return False
        if not all(site.reaches(stop.position, scenario.tasks[q]) for q in stop.tasks):
            return False
        try:
            path = site.carrier_path(position, stop.position, heading)
        except ValueError:
            return False
        position = stop.position
        heading = site.carrier_leg(
            path[-2], path[-1], heading, carrier.max_speed, carrier.acceleration, carrier.turn_rate
        ).heading
    return True


def _witness(site: ObstacleSite, scenario: Scenario, task: int) -> tuple[float, float]:
    found = site.witness(scenario.tasks[task])
    if found is None:
        raise ValueError(f"no stop the carrier can reach serves task {task} within the range")
    return found
