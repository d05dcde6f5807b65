"""Deterministic local search for closed TSP tours: 2-opt and Or-opt on neighbour lists.

fast-tsp's own local search runs against a wall-clock budget, so above 20 nodes
its tours depend on the machine's load; a planner must give the same plan for
the same input. This search starts from fast-tsp's greedy nearest-neighbour tour
and applies improving 2-opt moves (with don't-look bits) and Or-opt moves of
1–3 nodes, each looked for among the ``NEIGHBOURS`` nearest nodes of an
endpoint, until neither improves. Distances are the scaled integers of
:mod:`planners.tour`, so every gain is exact and the result depends on the
input alone. Against fast-tsp's budgeted search on uniform points the tours
are a few per cent longer (tests/test_tour_search.py holds it to 6 % at 200
points).
"""

from __future__ import annotations

from collections import deque

import numpy as np
import numpy.typing as npt

NEIGHBOURS = 10


def improve_tour(
    matrix: npt.NDArray[np.int64], tour: list[int], neighbours: int = NEIGHBOURS
) -> list[int]:
    """A locally optimal tour (2-opt and Or-opt) reached from ``tour``; the matrix is symmetric."""
    n = len(tour)
    if n < 5:
        return list(tour)
    k = min(neighbours, n - 1)
    blocked = matrix + np.diag(np.full(n, np.iinfo(np.int64).max // 4))  # never oneself
    neigh_array = np.argsort(blocked, axis=1, kind="stable")[:, :k]
    neigh = neigh_array.tolist()
    dist = matrix.tolist()
    tour = list(tour)
    while True:
        changed = _two_opt(dist, neigh, tour)
        changed |= _or_opt(matrix, neigh_array, tour)
        if not changed:
            return tour


def _reverse(tour: list[int], pos: list[int], i: int, j: int) -> None:
    """Reverse the cyclic segment tour[i..j] (inclusive), or its complement if shorter."""
    n = len(tour)
    length = (j - i) % n + 1
    if 2 * length > n:  # reversing the complement gives the same cycle, mirrored
        i, j = (j + 1) % n, (i - 1) % n
        length = n - length
    for _ in range(length // 2):
        a, b = tour[i], tour[j]
        tour[i], tour[j] = b, a
        pos[b], pos[a] = i, j
        i = (i + 1) % n
        j = (j - 1) % n


def _two_opt(dist: list[list[int]], neigh: list[list[int]], tour: list[int]) -> bool:
    n = len(tour)
    pos = [0] * n
    for index, node in enumerate(tour):
        pos[node] = index
    active = [True] * n
    queue = deque(tour)
    changed = False
    while queue:
        a = queue.popleft()
        active[a] = False
        improved = True
        while improved:
            improved = False
            for forward in (True, False):
                i = pos[a]
                b = tour[(i + 1) % n] if forward else tour[i - 1]
                d_ab = dist[a][b]
                for c in neigh[a]:
                    d_ac = dist[a][c]
                    if d_ac >= d_ab:
                        break
                    j = pos[c]
                    d = tour[(j + 1) % n] if forward else tour[j - 1]
                    if c == b or d == a:
                        continue
                    if d_ac + dist[b][d] - d_ab - dist[c][d] < 0:
                        if forward:  # ... a b ... c d ...  →  ... a c ... b d ...
                            _reverse(tour, pos, (i + 1) % n, j)
                        else:  # ... b a ... d c ...  →  ... b d ... a c ...
                            _reverse(tour, pos, i, (j - 1) % n)
                        for node in (a, b, c, d):
                            if not active[node]:
                                active[node] = True
                                queue.append(node)
                        improved = changed = True
                        break
                if improved:
                    break
    return changed


def _or_opt(matrix: npt.NDArray[np.int64], neigh: npt.NDArray[np.intp], tour: list[int]) -> bool:
    """Move segments of 1–3 nodes next to a neighbour of an end, either way round.

    Scans the segment lengths 1, 2, 3 and, for each, the segments in tour order;
    the first segment with an improving move takes its best move (the first of
    equal gains, ends and neighbours in list order, kept before reversed) and the
    scan starts again. Each scan is evaluated for all segments of one length at
    once with numpy (exact integer gains), so the search is the sequential one
    of the reference implementation in tests/planners/test_tour_search.py, move
    for move.
    """
    n = len(tour)
    k = neigh.shape[1]
    starts = np.arange(n)
    changed = False
    while True:
        order = np.asarray(tour, dtype=np.intp)
        pos = np.empty(n, dtype=np.intp)
        pos[order] = starts
        succ = order[(pos + 1) % n]
        move: tuple[int, int, int, bool] | None = None
        for length in (1, 2, 3):
            first = order
            last = order[(starts + length - 1) % n]
            prev = order[starts - 1]
            nxt = order[(starts + length) % n]
            removal = matrix[prev, first] + matrix[last, nxt] - matrix[prev, nxt]
            cand = neigh[np.stack([first, last], axis=1)]  # (n, 2, k): c for each end
            after = succ[cand]
            base = matrix[cand, after]
            f3, l3 = first[:, None, None], last[:, None, None]
            keep = matrix[cand, f3] + matrix[l3, after] - base
            flip = matrix[cand, l3] + matrix[f3, after] - base
            gains = removal[:, None, None, None] - np.stack([keep, flip], axis=3)
            s3 = starts[:, None, None]
            outside = ((pos[cand] - s3) % n >= length) & ((pos[after] - s3) % n >= length)
            gains = np.where(outside[..., None], gains, 0).reshape(n, -1)
            best = gains.argmax(axis=1)
            top = gains[starts, best]
            ok = (top > 0) & (prev != last) & (nxt != first)
            if ok.any():
                start = int(np.argmax(ok))
                end, column, reverse = np.unravel_index(int(best[start]), (2, k, 2))
                move = (start, length, int(cand[start, end, column]), bool(reverse))
                break
        if move is None:
            return changed
        start, length, c, rev = move
        seg = [tour[(start + t) % n] for t in range(length)]
        segment = set(seg)
        rest = [node for node in tour if node not in segment]
        at = rest.index(c) + 1
        tour[:] = rest[:at] + (seg[::-1] if rev else seg) + rest[at:]
        changed = True
