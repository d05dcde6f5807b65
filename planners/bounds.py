"""Lower bounds on the makespan: figures no plan can beat.

Per-task bound: the UAV of task q launches from some ground point at distance g
from q's projection (0 ≤ g ≤ ρ_q) after the carrier has driven there — at least
the rest-to-rest time of the straight run, because the drive time is concave
and so subadditive over legs — and after at least one unload τ; it then flies
sqrt(g² + z²) at v_R. Minimised over g on a grid with each cell bounded from
below (the drive time falls and the flight rises with g), so the result is a
valid bound, not an estimate. The makespan is at least the largest of these.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from dessim.kinematics import drive_time
from dessim.scenario import Scenario

GRID_CELLS = 256


def task_lower_bound(scenario: Scenario, task: int) -> float:
    """Earliest possible arrival of the UAV of ``task``, over every plan."""
    carrier, uav = scenario.carrier, scenario.uav
    x, y, z = scenario.tasks[task]
    gap = math.hypot(x - carrier.start[0], y - carrier.start[1])
    radius = math.sqrt(max(uav.range**2 - z**2, 0.0))
    reach = min(gap, radius)
    edges = np.linspace(0.0, reach, GRID_CELLS + 1)
    best = math.inf
    for low, high in itertools.pairwise(edges):
        drive = drive_time(gap - float(high), carrier.max_speed, carrier.acceleration)
        flight = math.hypot(float(low), z) / uav.speed
        best = min(best, drive + flight)
    return best + carrier.unload_time


def lower_bound(scenario: Scenario) -> float:
    """A makespan no plan of this scenario can beat (noiseless), in seconds."""
    return max(task_lower_bound(scenario, task) for task in range(scenario.task_count))
