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

import itertools
import math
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


#: Planners whose stop order is re-optimised on the site's leg times after the repair.
REORDERED = frozenset({"tsp", "nearest"})
#: The most stops whose order is re-optimised (the leg-time matrix costs n² queries).
MAX_REORDERED_STOPS = 40


def leg_time_matrix(scenario: Scenario, points: Sequence[tuple[float, float]]) -> list[list[float]]:
    """T[i][j]: the least time (s) to drive from ``points[i]`` to ``points[j]`` around the
    obstacles, leaving already facing the first segment (no turn at the start: the
    heading on arrival depends on the order, so it is left out of the matrix)."""
    from dessim.kinematics import polyline_leg

    site = site_of(scenario)
    assert isinstance(site, ObstacleSite)
    carrier = scenario.carrier
    count = len(points)
    matrix = [[0.0] * count for _ in range(count)]
    for i in range(count):
        for j in range(count):
            if i == j or points[i] == points[j]:
                continue
            a, b = points[i], points[j]
            try:
                path = site.carrier_path(a, b, _bearing(a, b))
            except ValueError:
                matrix[i][j] = math.inf
                continue
            leg = polyline_leg(
                path,
                _bearing(path[0], path[1]),
                carrier.max_speed,
                carrier.acceleration,
                carrier.turn_rate,
            )
            matrix[i][j] = leg.duration
    return matrix


def _bearing(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.atan2(b[1] - a[1], b[0] - a[0])


def reorder_on_leg_times(scenario: Scenario, stops: Sequence[Stop]) -> list[Stop]:
    """The stops in the order of least total leg time from the carrier's start (an open
    path, closed with ``return_to_start``), by 2-opt and or-opt moves on
    :func:`leg_time_matrix`; kept only if the closed-form makespan improves. A deploy
    mission's stops only (collect stops recover in order), at most
    :data:`MAX_REORDERED_STOPS`."""
    from dessim.plan import Plan
    from dessim.schedule import evaluate

    if scenario.mission != "deploy" or not 2 < len(stops) <= MAX_REORDERED_STOPS:
        return list(stops)
    points = [scenario.carrier.start, *(stop.position for stop in stops)]
    matrix = leg_time_matrix(scenario, points)
    closed = scenario.carrier.return_to_start

    def length(order: list[int]) -> float:
        route = [0, *order, *([0] if closed else [])]
        return sum(matrix[a][b] for a, b in itertools.pairwise(route))

    order = list(range(1, len(points)))
    best = length(order)
    improved = True
    while improved:
        improved = False
        for i in range(len(order)):
            for j in range(i + 1, len(order)):
                for candidate in (
                    order[:i] + order[i : j + 1][::-1] + order[j + 1 :],  # 2-opt
                    order[:i] + order[i + 1 : j + 1] + [order[i]] + order[j + 1 :],  # or-opt
                    [*order[:i], order[j], *order[i:j], *order[j + 1 :]],
                ):
                    value = length(candidate)
                    if value < best - 1e-9:
                        order, best, improved = candidate, value, True
    reordered = [stops[k - 1] for k in order]
    before = evaluate(scenario, Plan(scenario.name, "reorder", tuple(stops))).makespan
    after = evaluate(scenario, Plan(scenario.name, "reorder", tuple(reordered))).makespan
    return reordered if after < before else list(stops)
