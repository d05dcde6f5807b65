"""``nearest``: the naive baseline, one stop per task in nearest-neighbour order.

From the carrier's position, go to the task whose reach disc is closest (ground
distance to its nearest reachable point, ties to the lower index), stop at that
nearest reachable point (directly below the task when that is nearest), unload
one UAV, repeat. The reach disc of a task at height z has radius sqrt(d_max² − z²)
(:func:`dessim.kinematics.reach_radii`). Metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from dessim.kinematics import reach_radii
from dessim.plan import Stop
from dessim.scenario import Point2, Scenario
from planners.base import PlannerParams
from planners.geometry import nearest_reachable_point


@dataclass(frozen=True)
class NearestParams(PlannerParams):
    pass


class NearestPlanner:
    name: ClassVar[str] = "nearest"
    description: ClassVar[str] = (
        "naive baseline: one stop per task, nearest reach disc first, stop at its nearest point"
    )
    Params: ClassVar[type[PlannerParams]] = NearestParams
    collect: ClassVar[str] = "launch_and_wait"  # collect missions: planners.collect

    def stops(self, scenario: Scenario, params: PlannerParams) -> list[Stop]:
        tasks = scenario.task_array
        radii = reach_radii(tasks[:, 2], scenario.uav.range)
        left = np.ones(len(tasks), dtype=bool)
        position: Point2 = scenario.carrier.start
        stops = []
        for _ in range(len(tasks)):
            gaps = np.hypot(tasks[:, 0] - position[0], tasks[:, 1] - position[1]) - radii
            gaps = np.where(left, np.maximum(gaps, 0.0), np.inf)
            task = int(np.argmin(gaps))
            left[task] = False
            position = nearest_reachable_point(position, scenario.tasks[task], scenario.uav.range)
            stops.append(Stop(position, (task,)))
        return stops
