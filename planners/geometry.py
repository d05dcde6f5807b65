"""Ground-plane geometry for planners: where a UAV can be launched to reach a task.

A task (x, y, z) is reachable from every ground point within the reach radius
ρ = sqrt(d_max² − z²) of its projection (x, y). Metres throughout.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from dessim.scenario import Point2, Point3

FloatArray = npt.NDArray[np.float64]


def reach_radius(task: Point3, range_: float) -> float:
    """Ground radius around the task's projection from which it is within ``range_``."""
    return math.sqrt(max(range_ * range_ - task[2] * task[2], 0.0))


def reach_radii(tasks: FloatArray, range_: float) -> FloatArray:
    """Reach radii of an (m, 3) task array."""
    return np.asarray(np.sqrt(np.maximum(range_ * range_ - tasks[:, 2] ** 2, 0.0)), dtype=float)


def nearest_reachable_point(origin: Point2, task: Point3, range_: float) -> Point2:
    """The ground point nearest to ``origin`` from which ``task`` is within range.

    That is ``origin`` itself inside the reach disc, else the disc's boundary
    point on the segment towards the task's projection.
    """
    radius = reach_radius(task, range_)
    dx, dy = origin[0] - task[0], origin[1] - task[1]
    gap = math.hypot(dx, dy)
    if gap <= radius:
        return origin
    return (task[0] + dx * radius / gap, task[1] + dy * radius / gap)
