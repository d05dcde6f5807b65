"""Open travelling-salesman paths on the ground plane from a fixed start (metres).

The carrier never returns, so planners need the shortest *open* path that starts
at the carrier and visits every point once. It is solved by ``fast-tsp``, which
takes a symmetric integer distance matrix (entries ≤ 65535) and returns a closed
tour: distances are scaled so the largest is :data:`SCALE_MAX` and rounded *up*
(rounding up keeps the triangle inequality of the real distances), and a dummy
node at cost 0 from the start (and from a fixed end, if any) and cost
:data:`DUMMY_COST` from every other point turns the closed tour into an open path —
cutting the tour at the dummy leaves the path. The dummy row breaks the
triangle inequality; fast-tsp's local search does not rely on it, and the
result is checked (the dummy must sit next to the start, else the tour is cut
at the start and the cheaper direction kept).

Problems of at most 20 nodes (18 points plus start and dummy) are solved
exactly by fast-tsp. Larger ones start from fast-tsp's greedy nearest-neighbour
tour improved by the deterministic 2-opt/Or-opt search of
:mod:`planners.tour_search`, so the same points always give the same path.
With ``seconds_per_point > 0`` fast-tsp's own local search runs instead, with a
wall-clock budget of :data:`BUDGET_BASE` + ``seconds_per_point`` · n seconds:
shorter paths (a few per cent), but they depend on the machine's load.

Beyond :data:`FULL_MATRIX_LIMIT` points the n×n matrix is too big and slow, so
the points are split recursively at the median of their wider axis into leaves
of at most :data:`LEAF_SIZE` points (a k-d tree), the leaves are ordered by an
open path over their centroids, and each leaf is solved as a fixed-start,
fixed-end path from where
the previous leaf ended to its point nearest the next leaf's centroid.
"""

from __future__ import annotations

import math

import fast_tsp
import numpy as np
import numpy.typing as npt
from scipy.spatial.distance import cdist

from dessim.scenario import Point2
from planners.tour_search import improve_tour

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

#: Largest scaled real distance; leaves room for :data:`DUMMY_COST` > 2 · SCALE_MAX.
SCALE_MAX = 30000
DUMMY_COST = 65535
#: fast-tsp solves this many nodes exactly (its own documented threshold).
EXACT_NODES = 20
BUDGET_BASE = 0.01
#: Default: 0, the deterministic search; > 0 selects fast-tsp's time-bounded search.
BUDGET_PER_POINT = 0.0
FULL_MATRIX_LIMIT = 1000
LEAF_SIZE = 250


def path_length(points: FloatArray, start: Point2, order: IntArray) -> float:
    """Length of the open path start → points[order[0]] → … (metres)."""
    if len(order) == 0:
        return 0.0
    route = np.vstack([np.asarray(start, dtype=float), points[order]])
    return float(np.hypot(*np.diff(route, axis=0).T).sum())


def _solve_matrix(coords: FloatArray, end: int | None, seconds_per_point: float) -> list[int]:
    """Open path over ``coords`` (row 0 is the start) ending at row ``end`` if given.

    Returns the visiting order of rows 1.. (the start is not included).
    """
    n = len(coords)
    if n <= 2:
        return list(range(1, n))
    distances = cdist(coords, coords)
    largest = float(distances.max())
    if largest == 0.0:
        rest = [i for i in range(1, n) if i != end]
        return rest + ([end] if end is not None else [])
    scaled = np.ceil(distances * (SCALE_MAX / largest)).astype(np.int64)
    matrix = np.full((n + 1, n + 1), DUMMY_COST, dtype=np.int64)
    matrix[:n, :n] = scaled
    dummy = n
    matrix[dummy, dummy] = 0
    matrix[dummy, 0] = matrix[0, dummy] = 0
    if end is not None:
        matrix[dummy, end] = matrix[end, dummy] = 0
    if n + 1 <= EXACT_NODES:
        tour = [int(i) for i in fast_tsp.solve_tsp_exact(matrix.tolist())]
    elif seconds_per_point > 0.0:
        budget = BUDGET_BASE + seconds_per_point * n
        tour = [int(i) for i in fast_tsp.find_tour(matrix.tolist(), duration_seconds=budget)]
    else:
        greedy = [int(i) for i in fast_tsp.greedy_nearest_neighbor(matrix.tolist())]
        tour = improve_tour(matrix, greedy)
    at = tour.index(0)
    tour = tour[at:] + tour[:at]
    if tour[1] == dummy:
        tour = [0, *reversed(tour[1:])]
    if tour[-1] == dummy and (end is None or tour[-2] == end):
        return tour[1:-1]
    # The solver did not keep the dummy next to the start: cut the tour at the start.
    cycle = [i for i in tour if i != dummy]
    forward, backward = cycle[1:], cycle[1:][::-1]
    if end is not None:
        forward = [i for i in forward if i != end] + [end]
        backward = [i for i in backward if i != end] + [end]

    def length(order: list[int]) -> float:
        return float(sum(distances[a, b] for a, b in zip([0, *order], order, strict=False)))

    return forward if length(forward) <= length(backward) else backward


def _leaves(points: FloatArray, indices: IntArray) -> list[IntArray]:
    """Split ``indices`` at the median of the wider axis until each leaf is small."""
    if len(indices) <= LEAF_SIZE:
        return [indices]
    chunk = points[indices]
    axis = int(np.argmax(np.ptp(chunk, axis=0)))
    order = indices[np.argsort(chunk[:, axis], kind="stable")]
    half = len(order) // 2
    return _leaves(points, order[:half]) + _leaves(points, order[half:])


def _path_by_leaves(points: FloatArray, start: Point2, seconds_per_point: float) -> IntArray:
    leaves = _leaves(points, np.arange(len(points)))
    centroids = np.array([points[leaf].mean(axis=0) for leaf in leaves])
    leaf_order = open_path(centroids, start, seconds_per_point)
    position = np.asarray(start, dtype=float)
    result: list[IntArray] = []
    for rank, leaf_index in enumerate(leaf_order):
        leaf = leaves[int(leaf_index)]
        coords = np.vstack([position, points[leaf]])
        end: int | None = None
        if rank + 1 < len(leaf_order):
            target = centroids[int(leaf_order[rank + 1])]
            end = 1 + int(np.argmin(np.hypot(*(points[leaf] - target).T)))
        local = _solve_matrix(coords, end, seconds_per_point)
        ordered = leaf[np.asarray(local, dtype=np.intp) - 1]
        result.append(ordered)
        position = points[ordered[-1]]
    return np.concatenate(result)


def open_path(
    points: FloatArray, start: Point2, seconds_per_point: float = BUDGET_PER_POINT
) -> IntArray:
    """Visiting order of the (n, 2) ``points`` for a short open path from ``start``.

    Exact up to 18 points; the deterministic local search (or, with
    ``seconds_per_point > 0``, fast-tsp's budgeted one) up to
    :data:`FULL_MATRIX_LIMIT`; k-d leaves solved the same way beyond.
    """
    array = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(array)
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    if n == 1:
        return np.zeros(1, dtype=np.intp)
    if n > FULL_MATRIX_LIMIT:
        return _path_by_leaves(array, start, seconds_per_point)
    coords = np.vstack([np.asarray(start, dtype=float), array])
    order = _solve_matrix(coords, None, seconds_per_point)
    return np.asarray(order, dtype=np.intp) - 1


def closed_path(points: FloatArray, start: Point2) -> IntArray:
    """Visiting order of ``points`` along a short *closed* tour through ``start``, cut at it.

    The tour over the start and the points (exact up to :data:`EXACT_NODES` nodes, else
    the deterministic local search; no k-d leaves, meant for cluster centres) is cut at
    the start and run in the direction whose open path is shorter — it leaves out the
    longer of the two edges at the start (ties: the solver's direction). The reading of
    ``lee2016 order=closed`` (docs/paper.md, Figure 7).
    """
    array = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(array)
    if n <= 1:
        return np.zeros(n, dtype=np.intp)
    coords = np.vstack([np.asarray(start, dtype=float), array])
    distances = cdist(coords, coords)
    largest = float(distances.max())
    if largest == 0.0:
        return np.arange(n, dtype=np.intp)
    matrix = np.ceil(distances * (SCALE_MAX / largest)).astype(np.int64)
    if n + 1 <= EXACT_NODES:
        tour = [int(i) for i in fast_tsp.solve_tsp_exact(matrix.tolist())]
    else:
        greedy = [int(i) for i in fast_tsp.greedy_nearest_neighbor(matrix.tolist())]
        tour = improve_tour(matrix, greedy)
    at = tour.index(0)
    forward = tour[at + 1 :] + tour[:at]
    backward = forward[::-1]
    chosen = backward if distances[0, forward[-1]] < distances[0, forward[0]] else forward
    return np.asarray(chosen, dtype=np.intp) - 1


def nearest_neighbour_path(points: FloatArray, start: Point2) -> IntArray:
    """Greedy nearest-neighbour open path (ties to the lower index): a reference heuristic."""
    array = np.asarray(points, dtype=float).reshape(-1, 2)
    left = np.ones(len(array), dtype=bool)
    position = np.asarray(start, dtype=float)
    order = []
    for _ in range(len(array)):
        gaps = np.where(left, np.hypot(*(array - position).T), math.inf)
        nxt = int(np.argmin(gaps))
        order.append(nxt)
        left[nxt] = False
        position = array[nxt]
    return np.asarray(order, dtype=np.intp)
