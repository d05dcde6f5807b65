"""``nearest``: the naive baseline, one stop per task in nearest-neighbour order.

From the carrier's position, go to the task whose reach disc is closest (ground
distance to its nearest reachable point, ties to the lower index), stop at that
nearest reachable point (directly below the task when that is nearest), unload
one UAV, repeat. The reach disc of a task at height z has radius sqrt(d_max² − z²)
(:func:`dessim.kinematics.reach_radii`). Metres.

The next task is looked for among the remaining tasks of a k-d tree ball around the
carrier: a task whose projection is farther than g + ρ_max (g the best gap found, ρ_max
the largest reach radius) has a larger gap, so the ball of that radius holds every
candidate, ties included; the choice is the same as over all tasks, in O(m log m)
for spread-out fields instead of O(m²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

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
        tree = cKDTree(tasks[:, :2])
        widest = float(radii.max(initial=0.0))
        extent = float(np.ptp(tasks[:, :2], axis=0).max(initial=0.0))
        position: Point2 = scenario.carrier.start
        stops = []
        for _ in range(len(tasks)):
            task = self._next(tasks, radii, left, tree, position, widest, extent)
            left[task] = False
            position = nearest_reachable_point(position, scenario.tasks[task], scenario.uav.range)
            stops.append(Stop(position, (task,)))
        return stops

    @staticmethod
    def _next(
        tasks: npt.NDArray[np.float64],
        radii: npt.NDArray[np.float64],
        left: npt.NDArray[np.bool_],
        tree: cKDTree,
        position: Point2,
        widest: float,
        extent: float,
    ) -> int:
        """The remaining task with the smallest gap from ``position`` (ties: lower index)."""

        def within(radius: float) -> npt.NDArray[np.intp]:
            found = np.asarray(tree.query_ball_point(position, radius), dtype=np.intp)
            return np.sort(found[left[found]])

        def gaps(indices: npt.NDArray[np.intp]) -> npt.NDArray[np.float64]:
            raw = (
                np.hypot(tasks[indices, 0] - position[0], tasks[indices, 1] - position[1])
                - radii[indices]
            )
            return np.asarray(np.maximum(raw, 0.0), dtype=np.float64)

        to_first = math.hypot(float(tasks[0, 0]) - position[0], float(tasks[0, 1]) - position[1])
        far = 2.0 * (to_first + extent) + 1.0  # a ball this wide holds every task
        radius = max(widest, 1e-9)
        candidates = within(radius)
        while len(candidates) == 0 and radius < far:
            radius *= 2.0
            candidates = within(radius)
        if len(candidates) == 0:
            candidates = np.flatnonzero(left)
        values = gaps(candidates)
        reach = float(values.min()) + widest
        reach += 1e-9 * (reach + 1.0)  # the tree's distances may round differently
        if reach > radius:
            candidates = within(reach)
            values = gaps(candidates)
        return int(candidates[int(np.argmin(values))])
