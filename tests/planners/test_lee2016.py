"""The paper's planner, step by step: clusters (eq. 7, 13), deployment points (eq. 11–13),
the last two stops (eq. 3–6), unloading order, and the Figure 7 statements."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.errors import InputError
from dessim.generate import random_scenario
from dessim.kinematics import flight_distance
from dessim.scenario import load_scenario
from dessim.schedule import evaluate
from planners import make_plan
from planners.geometry import Sphere, minimum_bounding_sphere
from planners.lee2016 import (
    Cluster,
    cluster_tasks,
    deployment_point,
    entry_distance,
    farthest_flight,
    feasible,
    split_cluster,
    surely_infeasible,
)
from planners.tour import closed_path, path_length
from tests.helpers import FIG7, SCENARIOS, make_scenario


def fig7(range_: float) -> list[tuple[int, ...]]:
    scenario = load_scenario(FIG7, [f"uav.range={range_}"])
    return [stop.tasks for stop in make_plan(scenario, "lee2016").plan.stops]


def test_feasibility_is_eq_13() -> None:
    assert feasible(Sphere((0.0, 0.0, 3.0), 4.0), 7.0)  # h = d_max − r exactly
    assert not feasible(Sphere((0.0, 0.0, 3.1), 4.0), 7.0)
    assert not feasible(Sphere((0.0, 0.0, 0.0), 7.5), 7.0)


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 40), st.integers(0, 10_000), st.floats(8.0, 40.0))
def test_clusters_partition_the_tasks_and_are_feasible(m: int, seed: int, range_: float) -> None:
    tasks = np.asarray(random_scenario(m, seed, range_=range_, height=7.0).task_array)
    clusters = cluster_tasks(tasks, range_)
    members = np.sort(np.concatenate([c.tasks for c in clusters]))
    assert members.tolist() == list(range(m))
    for cluster in clusters:
        assert feasible(cluster.sphere, range_)


def test_split_handles_collinear_and_identical_projections() -> None:
    line = np.column_stack([np.arange(6.0), np.zeros(6), np.zeros(6)])
    for method in ("kmeans", "axis"):
        mask = split_cluster(line, method)
        assert mask.any() and not mask.all()
    stacked = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 9.0]])  # same projection, far apart
    mask = split_cluster(stacked, "kmeans")
    assert mask.sum() == 1


def one_cluster(points: np.ndarray) -> Cluster:
    return Cluster(np.arange(len(points)), minimum_bounding_sphere(points))


@pytest.mark.parametrize(
    ("carrier", "nxt"),
    [
        ((0.0, 0.0), (40.0, 0.0)),  # y_{α+1} = y_C: eq. (12) has a zero denominator
        ((0.0, 0.0), (0.0, 40.0)),  # x_{α+1} = x_C: eq. (11) has a zero denominator
        ((0.0, 0.0), (-40.0, -3.0)),  # the next cluster behind the carrier
        ((3.0, 4.0), (3.0, 4.0)),  # the next cluster projects onto the carrier
        ((17.0, -9.0), (60.0, 33.0)),
    ],
)
def test_deployment_point_reaches_every_task(
    carrier: tuple[float, float], nxt: tuple[float, float]
) -> None:
    points = np.array([[20.0, 18.0, 2.0], [23.0, 21.0, 4.0], [19.0, 22.0, 1.0]])
    cluster = one_cluster(points)
    point = deployment_point(cluster, points, np.array(carrier), np.array(nxt), 9.0)
    assert np.isfinite(point).all()
    assert farthest_flight(point, points) <= 9.0 * (1 + 1e-12)


def test_deployment_point_is_delta_e_towards_the_line() -> None:
    points = np.array([[30.0, 10.0, 3.0]])  # one task: r = 0, h = 3
    cluster = one_cluster(points)
    # carrier at the origin, next cluster along +x: the line y = 0, 10 m below the centre
    point = deployment_point(cluster, points, np.zeros(2), np.array([80.0, 0.0]), 5.0)
    delta_e = math.sqrt(5.0**2 - 3.0**2)  # eq. (13)
    assert point == pytest.approx([30.0, 10.0 - delta_e])
    assert farthest_flight(point, points) == pytest.approx(5.0)  # exactly d_max away
    # the line closer than Δe: stop on the line, at the foot of the perpendicular
    near = deployment_point(cluster, points, np.array([0.0, 9.0]), np.array([80.0, 9.0]), 5.0)
    assert near == pytest.approx([30.0, 9.0])


def test_entry_distance_is_where_the_segment_first_reaches_all() -> None:
    points = np.array([[50.0, 0.0, 3.0], [52.0, 1.0, 0.0]])
    origin, direction = np.zeros(2), np.array([1.0, 0.0])
    s = entry_distance(origin, direction, 51.0, points, 5.0)
    assert farthest_flight(origin + s * direction, points) == pytest.approx(5.0)
    assert farthest_flight(origin + (s - 1e-3) * direction, points) > 5.0


@pytest.mark.parametrize("last", [(70.0, 10.0, 5.0), (60.0, 20.0, 5.0), (40.0, 30.0, 5.0)])
def test_two_tasks_arrive_together(last: tuple[float, float, float]) -> None:
    """Eq. (6): the second-to-last stop is moved so both UAVs arrive at the same time."""
    scenario = make_scenario([(40.0, 0.0, 5.0), last], range_=14.0, speed=1.0)
    result = make_plan(scenario, "lee2016")
    plan = result.plan
    arrivals = [u.arrival for u in evaluate(scenario, plan).uavs]
    assert len(plan.stops) == 2
    assert arrivals[0] == pytest.approx(arrivals[1], abs=1e-8)
    assert plan.stops[1].position == pytest.approx(last[:2])  # the last UAV climbs straight up
    # w_1new lies on the segment from the start to the first task's projection (Fig. 4)
    assert plan.stops[0].position[1] == pytest.approx(0.0, abs=1e-12)


def test_no_root_falls_back_to_a_bound() -> None:
    """Fig. 3's first UAV arrives first even from the start: stop there (Δd at its bound)."""
    scenario = load_scenario(SCENARIOS / "paper_fig3.yaml")
    result = make_plan(scenario, "lee2016")
    plan = result.plan
    first, last = (u.arrival for u in evaluate(scenario, plan).uavs)
    assert plan.stops[0].position == scenario.carrier.start and first < last


def test_figure_7_cluster_counts() -> None:
    """Sec. 4.2: six clusters at d_max = 7, five at 15 (two tasks merged), four at 25."""
    seven, fifteen, twenty_five = fig7(7.0), fig7(15.0), fig7(25.0)
    assert len(seven) == 6 and len(fifteen) == 5 and len(twenty_five) == 4
    merged = [set(t) for t in fifteen if len(t) == 2]
    assert merged == [{2, 4}]  # (17, 37, 6) and (9, 26, 5), the closest pair


def test_figure_7_distance_and_makespan_fall_as_the_range_grows() -> None:
    figures = []
    for range_ in (7.0, 15.0, 25.0):
        scenario = load_scenario(FIG7, [f"uav.range={range_}"])
        predicted = make_plan(scenario, "lee2016").prediction
        figures.append((predicted.carrier_distance, predicted.makespan))
    assert figures[0][0] > figures[1][0] > figures[2][0]
    assert figures[0][1] > figures[1][1] > figures[2][1]


def test_order_closed_tells_the_figure_7_narrative() -> None:
    """Issue 12: on paper_fig7.yaml the closed-tour reading gives 6/5/4 clusters at d_max
    7/15/25, the tasks of w3 and w4 (at 7) merge at 15, and both figures fall."""
    results = [
        make_plan(load_scenario(FIG7, [f"uav.range={r}"]), "lee2016", {"order": "closed"})
        for r in (7.0, 15.0, 25.0)
    ]
    stops = [[set(stop.tasks) for stop in r.plan.stops] for r in results]
    assert [len(s) for s in stops] == [6, 5, 4]
    w3w4 = stops[0][2] | stops[0][3]
    assert w3w4 in stops[1]
    figures = [(r.prediction.carrier_distance, r.prediction.makespan) for r in results]
    assert figures[0][0] > figures[1][0] > figures[2][0]
    assert figures[0][1] > figures[1][1] > figures[2][1]
    assert figures[0] == pytest.approx((202.16, 53.24), abs=0.01)


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 30), st.integers(0, 10_000))
def test_closed_order_runs_a_closed_tour_in_its_shorter_direction(n: int, seed: int) -> None:
    points = np.random.default_rng(seed).uniform(0.0, 100.0, size=(n, 2))
    order = closed_path(points, (0.0, 0.0))
    assert sorted(order.tolist()) == list(range(n))
    assert (
        path_length(points, (0.0, 0.0), order)
        <= path_length(points, (0.0, 0.0), order[::-1]) + 1e-9
    )


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 12), st.integers(0, 10_000), st.floats(3.0, 30.0))
def test_the_cheap_infeasibility_test_never_rejects_a_feasible_cluster(
    m: int, seed: int, range_: float
) -> None:
    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, rng.uniform(0.1, 3.0) * range_, size=(m, 3))
    points[:, 2] = rng.uniform(0.0, range_, size=m)
    spread = float(np.ptp(points, axis=0).max())
    if surely_infeasible(spread, float(points[:, 2].min()), range_):
        assert not feasible(minimum_bounding_sphere(points), range_)


@pytest.mark.parametrize("order", ["tsp", "nearest", "closed"])
@pytest.mark.parametrize("split", ["kmeans", "axis"])
def test_every_variant_plans_validly(order: str, split: str) -> None:
    scenario = random_scenario(60, 9, unload="per_uav")
    result = make_plan(scenario, "lee2016", {"order": order, "split": split})
    plan = result.plan
    assert sorted(plan.task_order) == list(range(60))
    assert result.prediction.makespan >= result.prediction.lower_bound


def test_bad_parameters_are_input_errors() -> None:
    scenario = random_scenario(3, 0)
    with pytest.raises(InputError, match="order"):
        make_plan(scenario, "lee2016", {"order": "spiral"})
    with pytest.raises(InputError, match="last_two"):
        make_plan(scenario, "lee2016", {"last_two": "yes"})


def test_a_lone_cluster_stops_where_its_latest_arrival_is_earliest() -> None:
    tasks = [(30.0, 30.0, 2.0), (32.0, 30.0, 2.0)]
    slow_uav = make_scenario(tasks, range_=10.0)  # v_R 2 m/s ≪ v_C 10 m/s: drive to the centre
    result = make_plan(slow_uav, "lee2016")
    plan = result.plan
    assert len(plan.stops) == 1
    assert plan.stops[0].position == pytest.approx((31.0, 30.0))
    fast_uav = make_scenario(tasks, range_=10.0, speed=50.0, max_speed=1.0)
    result = make_plan(fast_uav, "lee2016")
    plan = result.plan
    flights = [flight_distance(plan.stops[0].position, t) for t in tasks]
    assert max(flights) == pytest.approx(10.0)  # stops as soon as both are in range
