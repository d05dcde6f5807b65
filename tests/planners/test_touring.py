"""The disc tour (planners.touring) and refine in the CETSP limit."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.importers import import_scenario
from dessim.plan import flights_out_of_range
from planners import make_plan, touring
from planners.touring import disc_tour, touching_points


def _length(start: np.ndarray, points: np.ndarray, closed: bool) -> float:
    chain = np.vstack([start, points, start] if closed else [start, points])
    return float(np.sum(np.hypot(*np.diff(chain, axis=0).T)))


def test_touching_points_of_a_row_of_discs_is_the_straight_line() -> None:
    # discs of radius 1 centred 1.5 off the x axis: the optimal chain runs at y = 0.5
    centres = np.array([[k, 1.5] for k in range(1, 6)], dtype=float)
    a, b = np.array([0.0, 0.5]), np.array([6.0, 0.5])
    points = touching_points(a, b, centres, np.ones(5), centres)
    assert _length(a, points, False) + math.hypot(*(b - points[-1])) == pytest.approx(6.0, abs=1e-6)
    assert np.all(np.hypot(*(points - centres).T) <= 1.0)


@settings(max_examples=10, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    n=st.integers(1, 12),
    closed=st.booleans(),
)
def test_tour_visits_every_disc_and_is_no_longer_than_the_centre_tour(
    seed: int, n: int, closed: bool
) -> None:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.0, 50.0, (n, 2))
    radii = rng.uniform(0.5, 6.0, n)
    start = np.array([25.0, 25.0])
    tour = disc_tour(centres, radii, start, closed, seed=1, kicks=8)
    assert sorted(tour.order) == list(range(n))
    gaps = np.hypot(*(tour.points - centres[tour.order]).T)
    assert np.all(gaps <= radii[tour.order] * (1 + 1e-12))
    assert tour.length == pytest.approx(_length(start, tour.points, closed), rel=1e-12)
    assert tour.length <= _length(start, centres[tour.order], closed) + 1e-9


def test_fixed_kicks_are_deterministic() -> None:
    rng = np.random.default_rng(3)
    centres = rng.uniform(0.0, 100.0, (20, 2))
    radii = np.full(20, 7.0)
    one = disc_tour(centres, radii, np.zeros(2), True, seed=5, kicks=10)
    two = disc_tour(centres, radii, np.zeros(2), True, seed=5, kicks=10)
    assert one.order == two.order and np.array_equal(one.points, two.points)


INSTANCES = Path(__file__).resolve().parents[2].parent / "shared" / "instances"


@pytest.mark.slow
@pytest.mark.skipif(not INSTANCES.is_dir(), reason="public instances not found")
def test_refine_reaches_the_published_tour_of_a_small_cetsp_instance() -> None:
    scenario, _ = import_scenario(
        "cetsp",
        INSTANCES / "cetsp_2d" / "concentricCircles1.txt",
        overlap=1.0,
        flat=True,
        preset="cetsp",
    )
    result = make_plan(scenario, "refine", {"max_iterations": 30})
    plan = result.plan
    assert not flights_out_of_range(plan, scenario)
    start = scenario.carrier.start
    points = [start, *(stop.position for stop in plan.stops), start]
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(points))
    assert length <= 53.15798819194240 * 1.005  # the published best known, +0.5 %
    # makespan × v_max is the closed tour: the UAV flights (1e5 m/s) add < 1e-4 s
    assert result.prediction.makespan * scenario.carrier.max_speed == pytest.approx(
        length, abs=1e-4
    )


@settings(max_examples=5, deadline=None)
@given(seed=st.integers(0, 2**16), closed=st.booleans())
def test_accepting_longer_tours_still_returns_the_best_one_seen(seed: int, closed: bool) -> None:
    # a wide record-to-record band: the walk keeps many longer tours, the result must not
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.0, 60.0, (14, 2))
    radii = rng.uniform(1.0, 5.0, 14)
    start = np.array([30.0, 30.0])
    base = disc_tour(centres, radii, start, closed, seed=2, kicks=0)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(touring, "ACCEPT", 0.2)
        patch.setattr(touring, "STALE_KICKS", 7)
        walked = disc_tour(centres, radii, start, closed, seed=2, kicks=40)
    assert sorted(walked.order) == list(range(14))
    assert walked.length <= base.length + 1e-9
    assert walked.length == pytest.approx(_length(start, walked.points, closed), rel=1e-12)
