"""``nearest``: the k-d tree search picks the task the plain scan over all tasks picks."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.generate import random_scenario
from dessim.kinematics import reach_radii
from dessim.plan import Stop
from dessim.scenario import Scenario
from planners.geometry import nearest_reachable_point
from planners.nearest import NearestParams, NearestPlanner


def plain_scan(scenario: Scenario) -> list[Stop]:
    """The reference: every remaining task's gap, the smallest (ties: lower index)."""
    tasks = scenario.task_array
    radii = reach_radii(tasks[:, 2], scenario.uav.range)
    left = np.ones(len(tasks), dtype=bool)
    position = scenario.carrier.start
    stops = []
    for _ in range(len(tasks)):
        gaps = np.hypot(tasks[:, 0] - position[0], tasks[:, 1] - position[1]) - radii
        task = int(np.argmin(np.where(left, np.maximum(gaps, 0.0), np.inf)))
        left[task] = False
        position = nearest_reachable_point(position, scenario.tasks[task], scenario.uav.range)
        stops.append(Stop(position, (task,)))
    return stops


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 60), st.integers(0, 10_000), st.floats(2.0, 400.0), st.booleans())
def test_the_tree_search_is_the_plain_scan(m: int, seed: int, size: float, twins: bool) -> None:
    scenario = random_scenario(m, seed, size=size, height=10.0, range_=15.0)
    if twins:  # exact duplicates and shared projections: ties broken by index
        tasks = list(scenario.tasks)
        tasks = [*tasks, tasks[0], (tasks[-1][0], tasks[-1][1], 0.0)]
        scenario = dataclasses.replace(scenario, tasks=tuple(tasks))
    assert NearestPlanner().stops(scenario, NearestParams()) == plain_scan(scenario)
