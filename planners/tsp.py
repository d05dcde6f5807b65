"""``tsp``: a TSP-ordered baseline — visit the tasks in the order of a short open path.

The tasks' ground projections are ordered by an open travelling-salesman path
from the carrier's start (no return; :mod:`planners.tour`, solved by fast-tsp).
The carrier then follows that order: for each task it drives towards the task's
projection and stops where the task first comes within range (the reachable
ground point nearest its position), unless the current stop already reaches the
task, in which case that task's UAV is unloaded there too. Metres, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from dessim.kinematics import flight_distance
from dessim.plan import Stop
from dessim.scenario import Point2, Scenario
from planners.base import PlannerParams
from planners.geometry import nearest_reachable_point
from planners.tour import BUDGET_PER_POINT, open_path

#: Slack of the "current stop reaches the next task" test, far inside RANGE_TOLERANCE.
MERGE_SLACK = 1e-12


@dataclass(frozen=True)
class TSPParams(PlannerParams):
    """``seconds_per_point``: fast-tsp's time budget per task above 18 tasks (below, exact)."""

    seconds_per_point: float = BUDGET_PER_POINT

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.seconds_per_point > 0.0:
            raise ValueError(f"seconds_per_point must be > 0, got {self.seconds_per_point}")


class TSPPlanner:
    name: ClassVar[str] = "tsp"
    description: ClassVar[str] = (
        "baseline: tasks in open-TSP order (fast-tsp), stop where each comes into range, "
        "merge when one stop reaches the next"
    )
    Params: ClassVar[type[PlannerParams]] = TSPParams

    def stops(self, scenario: Scenario, params: PlannerParams) -> list[Stop]:
        assert isinstance(params, TSPParams)
        tasks = scenario.tasks
        range_ = scenario.uav.range
        order = open_path(
            scenario.task_array[:, :2], scenario.carrier.start, params.seconds_per_point
        )
        position: Point2 = scenario.carrier.start
        groups: list[tuple[Point2, list[int]]] = []
        for task in (int(t) for t in order):
            if groups and flight_distance(position, tasks[task]) <= range_ * (1.0 + MERGE_SLACK):
                groups[-1][1].append(task)
                continue
            position = nearest_reachable_point(position, tasks[task], range_)
            groups.append((position, [task]))
        stops = []
        for point, members in groups:
            # Farthest first: under per_uav unloading the longest flight should launch first.
            flights = [flight_distance(point, tasks[t]) for t in members]
            ranked = [members[i] for i in np.lexsort((np.array(members), -np.array(flights)))]
            stops.append(Stop(point, tuple(ranked)))
        return stops
