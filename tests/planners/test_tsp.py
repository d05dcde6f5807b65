"""Open TSP paths from a fixed start (planners.tour) and the ``tsp`` planner built on them."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dessim.errors import InputError
from dessim.generate import random_scenario
from dessim.kinematics import flight_distance
from planners import make_plan
from planners.geometry import nearest_point_in_discs
from planners.tour import (
    LEAF_SIZE,
    _path_by_leaves,
    _solve_matrix,
    nearest_neighbour_path,
    open_path,
    path_length,
)
from tests.helpers import make_scenario

small_sets = arrays(
    np.float64,
    st.tuples(st.integers(1, 7), st.just(2)),
    elements=st.floats(-100, 100, allow_nan=False).map(lambda v: round(v, 2)),
)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(small_sets, st.tuples(st.floats(-100, 100), st.floats(-100, 100)))
def test_small_paths_are_optimal(points: np.ndarray, start: tuple[float, float]) -> None:
    order = open_path(points, start)
    assert sorted(order.tolist()) == list(range(len(points)))
    best = min(
        path_length(points, start, np.array(p)) for p in itertools.permutations(range(len(points)))
    )
    # integer scaling to 30000 units of the diameter costs at most n rounding steps
    scale = max(float(np.ptp(np.vstack([points, start]), axis=0).max()), 1e-9)
    assert path_length(points, start, order) <= best + 2 * len(points) * scale / 30000 + 1e-9


def test_fixed_end_is_respected() -> None:
    rng = np.random.default_rng(0)
    coords = rng.uniform(0, 50, (12, 2))
    for end in (3, 7, 11):
        order = _solve_matrix(coords, end, 1e-4)
        assert order[-1] == end and sorted(order) == list(range(1, 12))


def test_identical_points() -> None:
    assert sorted(open_path(np.zeros((5, 2)), (0.0, 0.0)).tolist()) == [0, 1, 2, 3, 4]


def test_leaf_decomposition_visits_everything_and_beats_greedy() -> None:
    rng = np.random.default_rng(1)
    points = rng.uniform(0, 100, (2 * LEAF_SIZE + 17, 2))
    order = _path_by_leaves(points, (0.0, 0.0), 1e-4)
    assert sorted(order.tolist()) == list(range(len(points)))
    greedy = path_length(points, (0.0, 0.0), nearest_neighbour_path(points, (0.0, 0.0)))
    assert path_length(points, (0.0, 0.0), order) < greedy


def test_the_solver_beats_nearest_neighbour() -> None:
    points = np.random.default_rng(2).uniform(0, 100, (60, 2))
    solved = path_length(points, (0.0, 0.0), open_path(points, (0.0, 0.0)))
    greedy = path_length(points, (0.0, 0.0), nearest_neighbour_path(points, (0.0, 0.0)))
    assert solved < greedy


def test_tsp_planner_merges_tasks_one_stop_reaches() -> None:
    scenario = make_scenario([(30.0, 0.0, 1.0), (31.0, 0.5, 1.0), (60.0, 0.0, 1.0)], range_=5.0)
    plan = make_plan(scenario, "tsp").plan
    assert [sorted(stop.tasks) for stop in plan.stops] == [[0, 1], [2]]
    first = plan.stops[0]
    flights = [flight_distance(first.position, scenario.tasks[t]) for t in first.tasks]
    assert max(flights) <= 5.0 * (1 + 1e-12)
    assert flights == sorted(flights, reverse=True)  # farthest first
    # the shared point nearest the start: no grid point reaching both is closer
    xs, ys = np.meshgrid(np.linspace(20, 40, 401), np.linspace(-10, 10, 401))
    grid = np.column_stack([xs.ravel(), ys.ravel()])
    both = np.ones(len(grid), dtype=bool)
    for task in (0, 1):
        x, y, z = scenario.tasks[task]
        both &= np.hypot(grid[:, 0] - x, grid[:, 1] - y) ** 2 + z * z <= 25.0
    assert np.hypot(*first.position) <= np.hypot(*grid[both].T).min() + 1e-9


def test_nearest_point_in_discs() -> None:
    centres = np.array([[0.0, 0.0], [6.0, 0.0]])
    assert nearest_point_in_discs((-10.0, 0.0), centres, np.array([4.0, 4.0])) == pytest.approx(
        (2.0, 0.0)
    )
    crossing = nearest_point_in_discs((3.0, -10.0), centres, np.array([5.0, 5.0]))
    assert crossing == pytest.approx((3.0, -4.0))
    inside = nearest_point_in_discs((2.5, 0.5), centres, np.array([4.0, 4.0]))
    assert inside == (2.5, 0.5)  # already in both discs
    assert nearest_point_in_discs((0.0, 0.0), centres, np.array([2.0, 2.0])) is None


def test_tsp_planner_follows_the_path_order() -> None:
    scenario = random_scenario(15, 3, range_=31.0)
    plan = make_plan(scenario, "tsp").plan
    expected = open_path(scenario.task_array[:, :2], scenario.carrier.start).tolist()
    visited = [t for stop in plan.stops for t in sorted(stop.tasks, key=expected.index)]
    assert visited == expected


def test_tsp_planner_rejects_a_bad_budget() -> None:
    with pytest.raises(InputError, match="seconds_per_point"):
        make_plan(random_scenario(3, 0), "tsp", {"seconds_per_point": -1.0})
