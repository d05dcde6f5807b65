"""Minimum bounding spheres (eq. 7) against an independent brute force, and reach geometry."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import linprog

from dessim.kinematics import reach_radius
from planners.geometry import (
    hull_vertices,
    minimum_bounding_sphere,
    nearest_reachable_point,
)


def brute_force_radius(points: np.ndarray) -> float:
    """Smallest ball through every support set of ≤ 4 points that encloses all (no Welzl)."""
    best = math.inf
    for size in range(1, 5):
        for subset in itertools.combinations(range(len(points)), size):
            support = points[list(subset)]
            base = support[0]
            if size == 1:
                centre = base
            else:
                rows = support[1:] - base
                gram = rows @ rows.T
                if abs(np.linalg.det(gram)) < 1e-9 * max(1.0, float(np.abs(gram).max())) ** 2:
                    continue
                coefficients = np.linalg.solve(gram, 0.5 * np.einsum("ij,ij->i", rows, rows))
                centre = base + coefficients @ rows
            radius = float(np.linalg.norm(support - centre, axis=1).max())
            if np.linalg.norm(points - centre, axis=1).max() <= radius * (1 + 1e-9) + 1e-9:
                best = min(best, radius)
    return best


small_sets = arrays(
    np.float64,
    st.tuples(st.integers(1, 7), st.just(3)),
    elements=st.floats(-50, 50, allow_nan=False).map(lambda v: round(v, 1)),
)


@settings(max_examples=150, deadline=None)
@given(small_sets)
def test_matches_brute_force(points: np.ndarray) -> None:
    sphere = minimum_bounding_sphere(points)
    expected = brute_force_radius(np.unique(points, axis=0))
    assert sphere.radius == pytest.approx(expected, rel=1e-7, abs=1e-7)
    distances = np.linalg.norm(points - np.array(sphere.center), axis=1)
    assert distances.max() <= sphere.radius * (1 + 1e-12) + 1e-12


def test_all_points_equal() -> None:
    sphere = minimum_bounding_sphere(np.full((6, 3), 4.5))
    assert sphere.center == (4.5, 4.5, 4.5) and sphere.radius == 0.0


def test_collinear_points_give_the_diametral_sphere() -> None:
    t = np.linspace(-3.0, 5.0, 9)
    points = np.column_stack([1 + 2 * t, 2 - t, 3 + 0.5 * t])
    sphere = minimum_bounding_sphere(points)
    ends = points[[0, -1]]
    assert sphere.radius == pytest.approx(np.linalg.norm(ends[1] - ends[0]) / 2, rel=1e-12)
    assert np.allclose(sphere.center, ends.mean(axis=0))
    assert len(hull_vertices(points)) == 2


def test_coplanar_points_use_the_plane_hull() -> None:
    rng = np.random.default_rng(3)
    flat = np.column_stack([rng.uniform(0, 10, (40, 2)), np.zeros(40)])
    sphere = minimum_bounding_sphere(flat)
    assert sphere.center[2] == pytest.approx(0.0, abs=1e-12)
    assert sphere.radius == pytest.approx(brute_force_radius(hull_vertices(flat)), rel=1e-9)
    assert len(hull_vertices(flat)) < 40
    tilted = flat @ np.array([[1.0, 0.0, 0.3], [0.0, 1.0, 0.7], [0.0, 0.0, 1.0]])
    assert minimum_bounding_sphere(tilted).radius == pytest.approx(
        brute_force_radius(hull_vertices(tilted)), rel=1e-9
    )


def test_large_set_is_optimal() -> None:
    """Optimality condition: the centre lies in the convex hull of the touching points."""
    rng = np.random.default_rng(7)
    points = rng.normal(size=(2000, 3)) * [30.0, 20.0, 5.0]
    sphere = minimum_bounding_sphere(points)
    centre = np.array(sphere.center)
    distances = np.linalg.norm(points - centre, axis=1)
    assert distances.max() <= sphere.radius * (1 + 1e-12)
    touching = points[distances >= sphere.radius * (1 - 1e-9)]
    assert 2 <= len(touching) <= 4
    # centre = Σ λ_i p_i with λ ≥ 0, Σ λ = 1: a feasible linear program
    equations = np.vstack([touching.T, np.ones(len(touching))])
    result = linprog(np.zeros(len(touching)), A_eq=equations, b_eq=[*centre, 1.0], bounds=(0, None))
    assert result.status == 0


def test_empty_set_is_refused() -> None:
    with pytest.raises(ValueError):
        minimum_bounding_sphere(np.zeros((0, 3)))


def test_reach_radius_and_nearest_point() -> None:
    assert reach_radius(3.0, 5.0) == pytest.approx(4.0)
    assert reach_radius(5.0, 5.0) == 0.0
    assert nearest_reachable_point((10.0, 0.0), (0.0, 0.0, 3.0), 5.0) == pytest.approx((4.0, 0.0))
    assert nearest_reachable_point((1.0, 1.0), (0.0, 0.0, 3.0), 5.0) == (1.0, 1.0)
