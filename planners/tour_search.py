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
    neigh = np.argsort(blocked, axis=1, kind="stable")[:, :k].tolist()
    dist = matrix.tolist()
    tour = list(tour)
    while True:
        changed = _two_opt(dist, neigh, tour)
        changed |= _or_opt(dist, neigh, tour)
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


def _or_opt(dist: list[list[int]], neigh: list[list[int]], tour: list[int]) -> bool:
    """Move segments of 1–3 nodes next to a neighbour of an end, either way round."""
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
                first = tour[start]
                last = tour[(start + length - 1) % n]
                prev = tour[start - 1]
                nxt = tour[(start + length) % n]
                if prev == last or nxt == first:
                    continue
                removal = dist[prev][first] + dist[last][nxt] - dist[prev][nxt]
                segment = {tour[(start + t) % n] for t in range(length)}
                best = 0
                move = None
                for end in (first, last):
                    for c in neigh[end]:
                        if c in segment:
                            continue
                        e = tour[(pos[c] + 1) % n]
                        if e in segment:
                            continue
                        base = dist[c][e]
                        # c first...last e  or  c last...first e
                        keep = dist[c][first] + dist[last][e] - base
                        flip = dist[c][last] + dist[first][e] - base
                        for cost, reverse in ((keep, False), (flip, True)):
                            gain = removal - cost
                            if gain > best:
                                best, move = gain, (c, reverse)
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
