"""refine's spliced scoring of long routes (issue 13 goal 1): re-timing only the stops an
insertion changes must give the score of re-timing the whole route."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.generate import random_scenario
from planners.baselines import best_baseline
from planners.refine import INSERT_ALL_STOPS, RouteSearch, Splice, route_from_stops
from planners.stop_positions import stop_lateness, unloading_order


@settings(max_examples=25, deadline=None)
@given(
    m=st.integers(min_value=2, max_value=40),
    seed=st.integers(min_value=0, max_value=10_000),
    unload=st.sampled_from(["per_stop", "per_uav"]),
    repeat=st.booleans(),
    data=st.data(),
)
def test_spliced_score_matches_the_whole_route(
    m: int, seed: int, unload: str, repeat: bool, data: st.DataObject
) -> None:
    scenario = random_scenario(m, seed, size=30.0 * m**0.5, unload=unload)  # type: ignore[arg-type]
    route = route_from_stops(scenario, best_baseline(scenario)[1])
    if repeat and len(route.groups) > 2:  # a zero-length leg: two stops at one point
        k = data.draw(st.integers(1, len(route.groups) - 1))
        joined = route.groups[k - 1] + route.groups[k]
        route.groups[k - 1 : k + 1] = [joined[:1], joined[1:]] if len(joined) > 1 else [joined]
        if len(route.groups) == len(route.positions):
            route.positions[k] = route.positions[k - 1]
            for j in (k - 1, k):
                route.lateness[j] = stop_lateness(scenario, route.groups[j], route.positions[j])
    search = RouteSearch(scenario, route, np.random.default_rng(seed))
    count = len(route.groups)
    task = data.draw(st.integers(0, m - 1))
    first = data.draw(st.integers(0, count))
    join = first < count and data.draw(st.booleans())
    end = first + 1 if join else first
    if join:
        group: tuple[int, ...] = (*route.groups[first], task)
        position = route.positions[first]
    else:
        group = (task,)
        position = scenario.task_array[task, :2].copy()
    group = unloading_order(scenario, group, position)
    lateness = stop_lateness(scenario, group, position)
    spliced = Splice.of(scenario, route).score(
        scenario, route, first, end, group, position, lateness
    )
    whole = route.copy()
    whole.groups[first:end] = [group]
    if join:
        whole.positions[first] = position
        whole.lateness[first] = lateness
    else:
        whole.positions = np.insert(whole.positions, first, position, axis=0)
        whole.lateness = np.insert(whole.lateness, first, lateness)
    expected = search.measure(whole)
    assert spliced[0] == pytest.approx(expected[0], rel=1e-12, abs=1e-9)
    assert spliced[1] == pytest.approx(expected[1], rel=1e-12, abs=1e-9)


def test_long_route_insertion_returns_a_whole_route_with_the_task() -> None:
    scenario = random_scenario(400, 3, size=800.0)
    route = route_from_stops(scenario, best_baseline(scenario)[1])
    assert len(route.groups) > INSERT_ALL_STOPS
    search = RouteSearch(scenario, route, np.random.default_rng(0))
    task = 17
    k = search.stop_of(task)
    partial = route.copy()
    emptied = partial.remove_task(task, k)
    search.settle(partial, [] if emptied else [k])
    result = search.insert_task_near(partial, task)
    assert sorted(q for g in result.groups for q in g) == list(range(400))
    assert len(result.positions) == len(result.groups) == len(result.lateness)
    for g, p, late in zip(result.groups, result.positions, result.lateness, strict=True):
        assert late == pytest.approx(stop_lateness(scenario, g, p), abs=1e-12)
