"""``tsp``: a TSP-ordered baseline — visit the tasks in the order of a short open path.

The tasks' ground projections are ordered by an open travelling-salesman path
from the carrier's start (no return; :mod:`planners.tour`, solved by fast-tsp).
The carrier then follows that order. Each task is reachable from a disc of
ground points around its projection; consecutive tasks are merged into one stop
while their discs still share a point, and the stop is the shared point nearest
to the carrier's previous stop — for a single task, the point where the task
first comes within range on the way to it. Beyond :data:`MAX_GROUP` tasks a
stop is no longer moved, but still takes every next task it already reaches.
Metres, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from dessim.kinematics import PLAN_SLACK, flight_distance, longest_flight_first, reach_radii
from dessim.plan import Stop
from dessim.scenario import Point2, Scenario
from planners.base import PlannerParams
from planners.geometry import nearest_point_in_discs, nearest_reachable_point
from planners.tour import BUDGET_PER_POINT, open_path

#: Largest group whose stop is still moved (the shared-point search is cubic in its size).
MAX_GROUP = 32


@dataclass(frozen=True)
class TSPParams(PlannerParams):
    """``seconds_per_point``: 0 (default) orders the tasks by the deterministic local search;
    > 0 gives fast-tsp's own search that many seconds per task above 18 tasks — a few
    per cent shorter paths, but not reproducible under a different load."""

    seconds_per_point: float = BUDGET_PER_POINT

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.seconds_per_point >= 0.0:
            raise ValueError(f"seconds_per_point must be >= 0, got {self.seconds_per_point}")


class TSPPlanner:
    name: ClassVar[str] = "tsp"
    description: ClassVar[str] = (
        "baseline: tasks in open-TSP order (fast-tsp), consecutive tasks share a stop "
        "while one point reaches them all"
    )
    Params: ClassVar[type[PlannerParams]] = TSPParams
    collect: ClassVar[str] = "launch_and_wait"  # collect missions: planners.collect

    def stops(self, scenario: Scenario, params: PlannerParams) -> list[Stop]:
        assert isinstance(params, TSPParams)
        tasks = scenario.tasks
        array = np.asarray(scenario.task_array, dtype=float)
        range_ = scenario.uav.range
        radii = reach_radii(array[:, 2], range_)
        order = [
            int(t)
            for t in open_path(array[:, :2], scenario.carrier.start, params.seconds_per_point)
        ]
        previous: Point2 = scenario.carrier.start  # where the carrier was before this stop
        groups: list[tuple[Point2, list[int]]] = []
        for task in order:
            if groups:
                position, members = groups[-1]
                if flight_distance(position, tasks[task]) <= range_ * (1.0 + PLAN_SLACK):
                    members.append(task)
                    continue
                joint = [*members, task]
                shared = (
                    nearest_point_in_discs(previous, array[joint, :2], radii[joint])
                    if len(joint) <= MAX_GROUP
                    else None
                )
                if shared is not None and all(
                    flight_distance(shared, tasks[t]) <= range_ * (1.0 + PLAN_SLACK) for t in joint
                ):
                    groups[-1] = (shared, joint)
                    continue
                previous = position
            groups.append((nearest_reachable_point(previous, tasks[task], range_), [task]))
        stops = []
        for point, members in groups:
            # Longest flight first in every mode (make_plan enforces it under per_uav).
            flights = np.array([flight_distance(point, tasks[t]) for t in members])
            stops.append(Stop(point, tuple(longest_flight_first(members, flights))))
        return stops
