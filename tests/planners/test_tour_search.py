"""The deterministic TSP local search: valid, repeatable, locally optimal, near fast-tsp."""

from __future__ import annotations

import fast_tsp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import cdist

from dessim.generate import random_scenario
from planners import make_plan
from planners.tour import SCALE_MAX, open_path, path_length
from planners.tour_search import _or_opt, improve_tour


def scaled_matrix(n: int, seed: int) -> np.ndarray:
    points = np.random.default_rng(seed).uniform(0.0, 100.0, size=(n, 2))
    distances = cdist(points, points)
    return np.ceil(distances * (SCALE_MAX / distances.max())).astype(np.int64)


def tour_cost(matrix: np.ndarray, tour: list[int]) -> int:
    return int(sum(matrix[a, b] for a, b in zip(tour, tour[1:] + tour[:1], strict=True)))


def test_a_permutation_never_worse_than_its_start_and_repeatable() -> None:
    matrix = scaled_matrix(120, 1)
    greedy = [int(i) for i in fast_tsp.greedy_nearest_neighbor(matrix.tolist())]
    tour = improve_tour(matrix, greedy)
    assert sorted(tour) == list(range(120))
    assert tour_cost(matrix, tour) < tour_cost(matrix, greedy)
    assert improve_tour(matrix, greedy) == tour


def test_no_improving_two_opt_move_is_left() -> None:
    matrix = scaled_matrix(40, 2)
    tour = improve_tour(matrix, list(range(40)), neighbours=39)
    n = len(tour)
    for i in range(n):
        for j in range(i + 2, n):
            a, b, c, d = tour[i], tour[(i + 1) % n], tour[j], tour[(j + 1) % n]
            if d == a:
                continue
            assert matrix[a, c] + matrix[b, d] >= matrix[a, b] + matrix[c, d]


def test_within_six_percent_of_fast_tsp_search() -> None:
    matrix = scaled_matrix(200, 3)
    ours = improve_tour(matrix, [int(i) for i in fast_tsp.greedy_nearest_neighbor(matrix.tolist())])
    theirs = [int(i) for i in fast_tsp.find_tour(matrix.tolist(), duration_seconds=0.5)]
    assert tour_cost(matrix, ours) <= 1.06 * tour_cost(matrix, theirs)


def test_open_path_and_tsp_plans_are_repeatable_above_the_exact_size() -> None:
    points = np.random.default_rng(4).uniform(0.0, 500.0, size=(1500, 2))
    first = open_path(points, (0.0, 0.0))
    assert np.array_equal(first, open_path(points, (0.0, 0.0)))
    assert sorted(first.tolist()) == list(range(1500))
    assert path_length(points, (0.0, 0.0), first) > 0.0
    scenario = random_scenario(300, 5, size=400.0)
    assert make_plan(scenario, "tsp").plan.stops == make_plan(scenario, "tsp").plan.stops
    assert make_plan(scenario, "lee2016").plan.stops == make_plan(scenario, "lee2016").plan.stops


def reference_or_opt(dist: list[list[int]], neigh: list[list[int]], tour: list[int]) -> bool:
    """The sequential Or-opt scan that ``planners.tour_search._or_opt`` evaluates with numpy."""
    n = len(tour)
    changed = False
    improved = True
    while improved:
        improved = False
        pos = [0] * n
        for index, node in enumerate(tour):
            pos[node] = index
        for length in (1, 2, 3):
            for start in range(n):
                first, last = tour[start], tour[(start + length - 1) % n]
                prev, nxt = tour[start - 1], tour[(start + length) % n]
                if prev == last or nxt == first:
                    continue
                removal = dist[prev][first] + dist[last][nxt] - dist[prev][nxt]
                segment = {tour[(start + t) % n] for t in range(length)}
                best, move = 0, None
                for end in (first, last):
                    for c in neigh[end]:
                        e = tour[(pos[c] + 1) % n]
                        if c in segment or e in segment:
                            continue
                        keep = dist[c][first] + dist[last][e] - dist[c][e]
                        flip = dist[c][last] + dist[first][e] - dist[c][e]
                        for cost, reverse in ((keep, False), (flip, True)):
                            if removal - cost > best:
                                best, move = removal - cost, (c, reverse)
                if move is not None:
                    c, reverse = move
                    seg = [tour[(start + t) % n] for t in range(length)]
                    rest = [node for node in tour if node not in segment]
                    at = rest.index(c) + 1
                    tour[:] = rest[:at] + (seg[::-1] if reverse else seg) + rest[at:]
                    improved = changed = True
                    break
            if improved:
                break
    return changed


@settings(max_examples=25, deadline=None)
@given(st.integers(5, 60), st.integers(0, 10_000), st.integers(1, 12))
def test_vectorised_or_opt_makes_the_reference_moves(n: int, seed: int, k: int) -> None:
    matrix = scaled_matrix(n, seed)
    k = min(k, n - 1)
    blocked = matrix + np.diag(np.full(n, np.iinfo(np.int64).max // 4))
    neigh = np.argsort(blocked, axis=1, kind="stable")[:, :k]
    start = np.random.default_rng(seed).permutation(n).tolist()
    ours, theirs = list(start), list(start)
    assert _or_opt(matrix, neigh, ours) == reference_or_opt(matrix.tolist(), neigh.tolist(), theirs)
    assert ours == theirs
