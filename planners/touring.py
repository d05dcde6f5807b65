"""The shortest carrier tour touching every task's reach disc (the Close-Enough TSP).

In the limit of the model where a stop costs nothing — τ = 0, a UAV so fast that
its flight time is negligible, instantaneous acceleration and turning — the
makespan (eq. 2) is the carrier's distance over v_max, and planning is the
Close-Enough TSP: the shortest path from the start, closed back to it when
``carrier.return_to_start`` is set, that enters the ground reach disc (radius
ρ = sqrt(d_max² − z²), :func:`dessim.kinematics.reach_radii`) of every task.

We follow what the CETSP literature found works (Mennell 2009; Coutinho et al. 2016;
the GTSP-free heuristics of Dong, Yuan et al.):

* an **order** of the discs, searched by 2-opt and Or-opt moves (segments of 1–3
  discs, both orientations) restricted to neighbour lists of the discs' centres,
  with don't-look bits (a queue of nodes whose edges changed);
* for a fixed order, the **touching points**: minimise Σ‖p_k − p_{k+1}‖ with p_k in
  disc k, a convex problem, solved by a primal barrier method with banded Newton steps
  (:func:`touching_points`), over the whole tour or over windows of it. Between kicks,
  a cheap screen moves one point at a time to its exact best place between its two
  neighbours (:func:`best_point`: on the segment ab when it crosses the disc — the
  disc is then visited "for free" — else the reflection point of the circle); it can
  stall where points coincide, so it only decides which kicks are solved exactly;
* Or-opt of a single disc re-chooses its point at the insertion place, so a disc
  that the tour already crosses moves there at no cost;
* **iterated local search**: a kick — ruin and recreate (a disc and up to 19 of its
  nearest, or the discs nearest the start, taken out and put back by cheapest
  insertion) or a random local double-bridge (three cuts within a window of
  positions) —, the local search from the touched nodes, the touching points
  re-optimised around them; the result is accepted by **record-to-record travel**:
  when shorter than the current tour, or longer than the best tour by less than
  :data:`ACCEPT` × its mean edge, a band that shrinks linearly to 0 over the budget;
  after :data:`STALE_KICKS` kicks without a new best the walk goes back to the best;
* **short searches first**: each of the three starting tours (:data:`CONSTRUCTIONS`)
  gets :data:`SEARCHES_PER_START` searches of its own (their own random kicks) for an
  equal part of :data:`EXPLORE` of the budget, and the best result goes on with the
  rest: single runs end in different basins, up to 2 % apart on concentricCircles4 and
  team4_400.

Everything is in metres. Deterministic for a given seed and number of kicks; a
time limit, in seconds of CPU of this process (``time.process_time``, so that a loaded
machine buys the same search, only later), only cuts the number of kicks (and the
acceptance band's schedule follows the CPU seconds used). fast_tsp's own time limit for
the two TSP constructions is wall-clock (its API).
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass

import fast_tsp
import numpy as np
import numpy.typing as npt
from scipy.spatial.distance import cdist

from planners.linalg import log_sum

FloatArray = npt.NDArray[np.float64]
#: A tour as the search keeps it: the order (node 0 the start) and every node's point.
TourState = tuple[list[int], list[float], list[float]]

#: Neighbour-list length of the order search (nearest discs by centre gap).
NEIGHBOURS = 10
#: Longest Or-opt segment.
OR_SEGMENT = 3
#: Fixed-point steps for one disc's touching point.
POINT_STEPS = 12
#: Positions spanned by one local double-bridge kick.
KICK_WINDOW = 30
#: Positions either side of a changed one whose touching points are re-optimised.
LOCAL_MARGIN = 6
#: Most discs one ruin-and-recreate kick takes out (a disc and its nearest by centre gap;
#: rings of discs, as in concentricCircles, need about 20 to be re-threaded at once).
RUIN = 20
#: Starting tours tried, the shortest kept: farthest insertion of the discs, and TSP tours
#: of the centres on plain distances and on gaps (distance − both radii, at least 0).
CONSTRUCTIONS = ("farthest", "centres", "gaps")
#: Share of the time limit, and most seconds, of each TSP construction (fast_tsp's local
#: search); with a fixed number of kicks, fast_tsp's greedy tour and our own 2-opt/Or-opt.
TSP_SHARE = 0.05
TSP_SECONDS = 2.0
#: Integer scale of fast_tsp's distance matrix.
TSP_SCALE = 65_000
#: A kick whose screened length (:meth:`_Search.relax_local`, an upper bound of its exact
#: one) is above what acceptance allows by more than this many mean edges (length / n) is
#: dropped without solving its touching points exactly.
SCREEN = 0.05
#: Share of ruin-and-recreate kicks (the others: local double bridges).
RUIN_SHARE = 0.8
#: Share of the budget spent on short searches, :data:`SEARCHES_PER_START` from each
#: starting tour with their own random kicks (split evenly); the best of those searches
#: goes on with the rest.
EXPLORE = 0.6
SEARCHES_PER_START = 2
#: A warm start (a window of a nearly optimal tour): points moved this far into their
#: discs, and the first barrier weight (× chain length / m).
WARM_INSET = 0.9
WARM_MU = 0.1
#: ... and the last barrier weight of a window (× its length / m): a gap of about 1e-7 of
#: the window's length, plenty to compare kicks; whole tours go on to 1e-10.
WARM_PRECISION = 1e-7
#: Newton steps at most per barrier weight.
NEWTON_STEPS = 50
#: Record-to-record acceptance: a kicked tour is kept when it is shorter than the current
#: one, or longer than the best by less than this many of the best tour's mean edges
#: (length / n), the band shrinking linearly to 0 over each search's budget (kicks or CPU
#: seconds); the search walks back to the best tour after STALE_KICKS kicks without a new
#: best. (0.1 left single runs in basins up to 2 % apart with the seed; the spread over
#: seeds before and after: benchmarks/cetsp_seeds.py, table in docs/planners.md.)
ACCEPT = 1.0
STALE_KICKS = 200
#: A move must gain at least this (m) to count.
EPS = 1e-10


@dataclass
class DiscTour:
    """A tour: ``order`` of disc indices, each disc's touching ``points`` (n, 2), ``length`` m."""

    order: list[int]
    points: FloatArray
    length: float


def _chain_length(a: FloatArray, b: FloatArray | None, points: FloatArray) -> float:
    parts = [a[None, :], points] + ([b[None, :]] if b is not None else [])
    return float(np.sum(np.hypot(*np.diff(np.vstack(parts), axis=0).T)))


def block_tridiagonal_solve(
    d11: FloatArray,
    d12: FloatArray,
    d22: FloatArray,
    e11: FloatArray,
    e12: FloatArray,
    e22: FloatArray,
    bx: FloatArray,
    by: FloatArray,
) -> FloatArray | None:
    """Solve H·x = b for H symmetric positive definite and block tridiagonal in 2×2 blocks.

    Diagonal blocks D_k = [[d11, d12], [d12, d22]]_k (m of them), symmetric
    off-diagonal blocks E_k = [[e11, e12], [e12, e22]]_k between unknowns k−1 and k
    (m − 1), right-hand side (bx, by). Block elimination (the block Thomas algorithm:
    S_0 = D_0, S_k = D_k − E_k S_{k−1}⁻¹ E_k, then back substitution), no pivoting,
    which positive definiteness makes safe: every S_k is positive definite. In plain
    Python floats, each operation in a fixed order, so the result has the same bits on
    every CPU (LAPACK's banded solver does not: its BLAS kernel is chosen at run time).
    O(m). Returns the (m, 2) solution, or None if a pivot block is not positive definite
    (rounding in a nearly singular system).
    """
    m = len(d11)
    s11, s12, s22 = float(d11[0]), float(d12[0]), float(d22[0])
    px, py = float(bx[0]), float(by[0])
    det = s11 * s22 - s12 * s12
    if not (det > 0.0 and s11 > 0.0):
        return None
    p11, p12, p22 = s22 / det, -s12 / det, s11 / det
    # inverses of the Schur complements S_k and the reduced right-hand sides z_k
    inverses = [(p11, p12, p22)]
    reduced = [(px, py)]
    for a11, a12, a22, q11, q12, q22, rx, ry in zip(
        d11[1:].tolist(),
        d12[1:].tolist(),
        d22[1:].tolist(),
        e11.tolist(),
        e12.tolist(),
        e22.tolist(),
        bx[1:].tolist(),
        by[1:].tolist(),
        strict=True,
    ):
        # W = E_k S_{k−1}⁻¹ (general 2×2), S_k = D_k − W E_k, z_k = b_k − W z_{k−1}
        w11 = q11 * p11 + q12 * p12
        w12 = q11 * p12 + q12 * p22
        w21 = q12 * p11 + q22 * p12
        w22 = q12 * p12 + q22 * p22
        s11 = a11 - (w11 * q11 + w12 * q12)
        s12 = a12 - (w11 * q12 + w12 * q22)
        s22 = a22 - (w21 * q12 + w22 * q22)
        px, py = rx - (w11 * px + w12 * py), ry - (w21 * px + w22 * py)
        det = s11 * s22 - s12 * s12
        if not (det > 0.0 and s11 > 0.0):
            return None
        p11, p12, p22 = s22 / det, -s12 / det, s11 / det
        inverses.append((p11, p12, p22))
        reduced.append((px, py))
    # back substitution: x_k = S_k⁻¹ (z_k − E_{k+1} x_{k+1})
    ux = p11 * px + p12 * py
    uy = p12 * px + p22 * py
    solution = [(ux, uy)]
    for (p11, p12, p22), (rx, ry), q11, q12, q22 in zip(
        inverses[-2::-1],
        reduced[-2::-1],
        e11[::-1].tolist(),
        e12[::-1].tolist(),
        e22[::-1].tolist(),
        strict=True,
    ):
        rx -= q11 * ux + q12 * uy
        ry -= q12 * ux + q22 * uy
        ux = p11 * rx + p12 * ry
        uy = p12 * rx + p22 * ry
        solution.append((ux, uy))
    solution.reverse()
    return np.array(solution).reshape(m, 2)


def touching_points(
    a: FloatArray,
    b: FloatArray | None,
    centres: FloatArray,
    radii: FloatArray,
    start: FloatArray,
    warm: bool = False,
) -> FloatArray:
    """The shortest chain a → p_1 → … → p_m (→ b) with p_k in disc (centres_k, radii_k).

    A convex problem. Solved by a primal barrier method: minimise
    Σ sqrt(‖p_{k+1} − p_k‖² + ε²) − μ Σ log(r_k² − ‖p_k − c_k‖²) by damped Newton steps,
    ε = μ decreasing from 0.1·L/m to 1e-10·L/m (L the chain's length), so the result is
    within about 1e-9·L of the optimum and strictly inside every disc. The Hessian is
    block tridiagonal (each point touches two edges), so each Newton step is one banded
    solve, O(m). ``start`` (m, 2) is any layout; points outside their disc are moved in.
    """
    m = len(centres)
    if m == 0:
        return np.zeros((0, 2))
    c = np.asarray(centres, dtype=float)
    r = np.asarray(radii, dtype=float)
    off = np.asarray(start, dtype=float) - c
    dist = np.hypot(off[:, 0], off[:, 1])
    inner = WARM_INSET if warm else 0.9
    shrink = np.where(dist > inner * r, inner * r / np.maximum(dist, 1e-300), 1.0)
    p = c + off * shrink[:, None]
    closed_end = b is not None
    full = np.empty((m + 2 if closed_end else m + 1, 2))
    full[0] = a
    if b is not None:
        full[-1] = b

    def chain(q: FloatArray) -> FloatArray:
        full[1 : m + 1] = q
        return full

    scale = max(_chain_length(a, b, p), 1e-9)
    mu = (WARM_MU if warm else 0.1) * scale / m
    mu_end = (WARM_PRECISION if warm else 1e-10) * scale / m
    stop = 1e-9 * scale / m
    r2 = r * r
    while True:
        eps2 = mu * mu

        def barrier(q: FloatArray, mu: float = mu, eps2: float = eps2) -> float:
            o = q - c
            s = r2 - (o[:, 0] ** 2 + o[:, 1] ** 2)
            if np.any(s <= 0.0):
                return math.inf
            dq = np.diff(chain(q), axis=0)
            return float(np.sum(np.sqrt(dq[:, 0] ** 2 + dq[:, 1] ** 2 + eps2)) - mu * log_sum(s))

        value = barrier(p)
        for _ in range(NEWTON_STEPS):
            d = np.diff(chain(p), axis=0)
            phi2 = d[:, 0] ** 2 + d[:, 1] ** 2 + eps2
            phi = np.sqrt(phi2)
            u = d / phi[:, None]
            phi3 = phi2 * phi
            h11 = (phi2 - d[:, 0] ** 2) / phi3
            h22 = (phi2 - d[:, 1] ** 2) / phi3
            h12 = -d[:, 0] * d[:, 1] / phi3
            o = p - c
            s = r2 - (o[:, 0] ** 2 + o[:, 1] ** 2)
            g = u[:m].copy()
            d11, d22, d12 = h11[:m].copy(), h22[:m].copy(), h12[:m].copy()
            if closed_end:
                g -= u[1:]
                d11 += h11[1:]
                d22 += h22[1:]
                d12 += h12[1:]
            else:
                g[:-1] -= u[1:]
                d11[:-1] += h11[1:]
                d22[:-1] += h22[1:]
                d12[:-1] += h12[1:]
            g += (2.0 * mu / s)[:, None] * o
            inv = mu / s
            inv2 = 4.0 * mu / (s * s)
            d11 += 2.0 * inv + inv2 * o[:, 0] ** 2
            d22 += 2.0 * inv + inv2 * o[:, 1] ** 2
            d12 += inv2 * o[:, 0] * o[:, 1]
            # the Hessian is block tridiagonal: 2×2 blocks D_k on the diagonal, −(edge
            # Hessian) E_k between points k−1 and k; symmetric positive definite
            solution = block_tridiagonal_solve(
                d11, d12, d22, -h11[1:m], -h12[1:m], -h22[1:m], -g[:, 0], -g[:, 1]
            )
            if solution is None:
                break
            step = solution.reshape(m, 2)
            decrement = -float(np.sum(step * g))
            if not decrement > 2.0 * (stop if mu <= mu_end else max(stop, 0.1 * mu)):
                break
            # the longest step that keeps every point strictly inside its disc:
            # |o + t·step|² < r² ⇔ A t² + 2 B t − s < 0, positive root t = (−B + √(B² + A s))/A
            sq = step[:, 0] ** 2 + step[:, 1] ** 2
            half = o[:, 0] * step[:, 0] + o[:, 1] * step[:, 1]
            moving = sq > 0.0
            roots = (-half[moving] + np.sqrt(half[moving] ** 2 + sq[moving] * s[moving])) / sq[
                moving
            ]
            t = min(1.0, 0.99 * float(np.min(roots))) if roots.size else 1.0
            while t > 1e-12:
                trial = p + t * step
                trial_value = barrier(trial)
                if trial_value <= value - 0.25 * t * decrement:
                    break
                t *= 0.5
            else:
                break
            p, value = trial, trial_value
        if mu <= mu_end:
            break
        mu = max(mu / 16.0, mu_end)
    return np.asarray(p)


def best_point(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float, r: float
) -> tuple[float, float, float]:
    """Scalar best point of disc (c, r) between a and b: (x, y, |a−x| + |x−b|)."""
    dx, dy = bx - ax, by - ay
    seg2 = dx * dx + dy * dy
    t = ((cx - ax) * dx + (cy - ay) * dy) / seg2 if seg2 > 0.0 else 0.0
    t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
    qx, qy = ax + t * dx, ay + t * dy
    if (qx - cx) ** 2 + (qy - cy) ** 2 <= r * r:
        return qx, qy, math.sqrt(seg2)
    uax, uay = ax - cx, ay - cy
    n = math.hypot(uax, uay) or 1.0
    uax, uay = uax / n, uay / n
    ubx, uby = bx - cx, by - cy
    n = math.hypot(ubx, uby) or 1.0
    ux, uy = uax + ubx / n, uay + uby / n
    n = math.hypot(ux, uy)
    if n < 1e-12:
        ux, uy = uax, uay
    else:
        ux, uy = ux / n, uy / n
    for _ in range(POINT_STEPS // 2):
        x, y = cx + r * ux, cy + r * uy
        gax, gay = ax - x, ay - y
        n = math.hypot(gax, gay) or 1.0
        gbx, gby = bx - x, by - y
        m = math.hypot(gbx, gby) or 1.0
        wx, wy = gax / n + gbx / m, gay / n + gby / m
        n = math.hypot(wx, wy)
        if n < 1e-15:
            break
        ux, uy = ux + wx / n, uy + wy / n
        n = math.hypot(ux, uy)
        if n < 1e-15:
            break
        ux, uy = ux / n, uy / n
    x, y = cx + r * ux, cy + r * uy
    return x, y, math.hypot(x - ax, y - ay) + math.hypot(bx - x, by - y)


class _Search:
    """Order and touching points of one tour; node 0 is the start, nodes 1..n the discs."""

    def __init__(
        self,
        centres: FloatArray,
        radii: FloatArray,
        start: FloatArray,
        closed: bool,
        rng: np.random.Generator,
    ) -> None:
        n = len(centres)
        self.n = n
        self.closed = closed
        self.rng = rng
        self.cx = [float(start[0]), *map(float, centres[:, 0])]
        self.cy = [float(start[1]), *map(float, centres[:, 1])]
        self.r = [0.0, *map(float, radii)]
        self.c = np.vstack([start, centres]).astype(float)
        self.rad = np.concatenate([[0.0], radii]).astype(float)
        self.px = list(self.cx)
        self.py = list(self.cy)
        count = min(NEIGHBOURS, n - 1)
        gaps = np.hypot(*(self.c[1:, None, :] - self.c[None, 1:, :]).transpose(2, 0, 1))
        gaps -= self.rad[1:, None] + self.rad[None, 1:]
        np.fill_diagonal(gaps, np.inf)
        ranked = np.argsort(gaps, axis=1, kind="stable")
        near = ranked[:, :count] + 1
        self.neighbours: list[list[int]] = [[]] + [[int(v) for v in row] for row in near]
        wide = ranked[:, : min(RUIN, n - 1)] + 1
        # the start's own nearest discs: a ruin around it re-threads the tour through it
        home = np.hypot(*(self.c[1:] - self.c[0]).T) - self.rad[1:]
        first = np.argsort(home, kind="stable")[: min(RUIN, n)] + 1
        self.ruin_near: list[list[int]] = [[int(v) for v in first]] + [
            [int(v) for v in row] for row in wide
        ]
        self.seq: list[int] = [0]
        self.pos: list[int] = [0] * (n + 1)

    # -- tour bookkeeping ------------------------------------------------------

    def set_order(self, order: list[int]) -> None:
        self.seq = [0, *order]
        for i, node in enumerate(self.seq):
            self.pos[node] = i

    def d(self, u: int, v: int) -> float:
        return math.hypot(self.px[u] - self.px[v], self.py[u] - self.py[v])

    def succ(self, i: int) -> int:
        """Position after ``i``: 0 (the start) after the last in a closed tour, −1 if open."""
        if i + 1 < len(self.seq):
            return i + 1
        return 0 if self.closed else -1

    def edge(self, i: int) -> float:
        """Length of the edge leaving position ``i`` (0 at an open end)."""
        j = self.succ(i)
        return 0.0 if j < 0 else self.d(self.seq[i], self.seq[j])

    def length(self) -> float:
        seq = self.seq
        x = np.array([self.px[v] for v in seq])
        y = np.array([self.py[v] for v in seq])
        if self.closed:
            x = np.append(x, x[0])
            y = np.append(y, y[0])
        return float(np.sum(np.hypot(np.diff(x), np.diff(y))))

    def reverse(self, lo: int, hi: int) -> None:
        seq = self.seq
        seq[lo : hi + 1] = seq[lo : hi + 1][::-1]
        for i in range(lo, hi + 1):
            self.pos[seq[i]] = i

    # -- moves -----------------------------------------------------------------

    def two_opt(self, a: int) -> list[int] | None:
        """Best-improving 2-opt from node ``a``'s outgoing edge over its neighbours."""
        i = self.pos[a]
        ib = self.succ(i)
        d_ab = self.edge(i)
        for c in self.neighbours[a]:
            j = self.pos[c]
            if j in (i, ib):
                continue
            jd = self.succ(j)
            d_cd = self.edge(j)
            d_ac = self.d(a, c)
            if ib < 0:
                continue
            b = self.seq[ib]
            d_bd = 0.0 if jd < 0 else self.d(b, self.seq[jd])
            if d_ac + d_bd < d_ab + d_cd - EPS:
                if i < j:
                    self.reverse(i + 1, j)
                else:
                    self.reverse(j + 1, i)
                changed = [a, b, c]
                if jd >= 0:
                    changed.append(self.seq[jd] if jd < len(self.seq) else 0)
                return changed
        # a's incoming edge: reverse a run so that a follows a neighbour c
        if i == 0:
            return None
        ip = i - 1
        p = self.seq[ip]
        d_pa = self.d(p, a)
        for c in self.neighbours[a]:
            j = self.pos[c]
            if j in (i, ip, 0):
                continue
            jp = j - 1
            q = self.seq[jp]
            # remove (p,a),(q,c); add (q,a)...: 2-opt between edges (p,a) and (q,c)
            if j > i:
                # p a ... q c -> p q ... a c
                gain = d_pa + self.d(q, c) - self.d(p, q) - self.d(a, c)
                if gain > EPS:
                    self.reverse(i, jp)
                    return [p, a, q, c]
            else:
                # q c ... p a -> q p ... c a
                gain = d_pa + self.d(q, c) - self.d(q, p) - self.d(c, a)
                if gain > EPS:
                    self.reverse(j, ip)
                    return [p, a, q, c]
        # open tail: reverse the tail after a neighbour so that the tour ends differently
        if not self.closed:
            last = len(self.seq) - 1
            for c in self.neighbours[a]:
                j = self.pos[c]
                if j <= i:
                    continue
                # p a ... c  -> p c ... a (reverse a..c) only when c is the last
                if j == last:
                    gain = d_pa - self.d(p, c)
                    if gain > EPS:
                        self.reverse(i, last)
                        return [p, a, c]
        return None

    def or_opt(self, a: int) -> list[int] | None:
        """Move a run of 1..OR_SEGMENT nodes starting or ending at ``a`` next to a neighbour."""
        seq = self.seq
        i = self.pos[a]
        if i == 0:
            return None
        size = len(seq)
        for length in range(1, OR_SEGMENT + 1):
            for first in (i, i - length + 1):
                last = first + length - 1
                if first < 1 or last >= size:
                    continue
                if length == 1 and first != i:
                    continue
                u = seq[first - 1]
                nxt = self.succ(last)
                v = seq[nxt] if nxt >= 0 else -1
                s, e = seq[first], seq[last]
                removed = self.d(u, s) + (self.d(e, v) if v >= 0 else 0.0)
                removed -= self.d(u, v) if v >= 0 else 0.0
                if removed <= EPS:
                    continue
                for c in self.neighbours[a]:
                    j = self.pos[c]
                    if first <= j <= last:
                        continue
                    for k in (j - 1, j):  # insert between positions k and k+1
                        if k < 0 or first - 1 <= k <= last:
                            continue
                        x = seq[k]
                        yk = self.succ(k)
                        y = seq[yk] if yk >= 0 else -1
                        if y == s:
                            continue
                        base = self.d(x, y) if y >= 0 else 0.0
                        if length == 1:
                            if y >= 0:
                                px, py, cost = best_point(
                                    self.px[x],
                                    self.py[x],
                                    self.px[y],
                                    self.py[y],
                                    self.cx[s],
                                    self.cy[s],
                                    self.r[s],
                                )
                            else:
                                px, py, cost = self._end_point(x, s)
                            if cost - base < removed - EPS:
                                self.px[s], self.py[s] = px, py
                                self._move(first, last, k, False)
                                return [u, s, x] + ([v] if v >= 0 else []) + ([y] if y >= 0 else [])
                            continue
                        for flip in (False, True):
                            head, tail = (e, s) if flip else (s, e)
                            added = self.d(x, head) + (self.d(tail, y) if y >= 0 else 0.0) - base
                            if added < removed - EPS:
                                self._move(first, last, k, flip)
                                return (
                                    [u, s, e, x] + ([v] if v >= 0 else []) + ([y] if y >= 0 else [])
                                )
        return None

    def _end_point(self, x: int, s: int) -> tuple[float, float, float]:
        ax, ay = self.px[x], self.py[x]
        cx, cy, r = self.cx[s], self.cy[s], self.r[s]
        dist = math.hypot(ax - cx, ay - cy)
        if dist <= r:
            return ax, ay, 0.0
        f = r / dist
        px, py = cx + (ax - cx) * f, cy + (ay - cy) * f
        return px, py, dist - r

    def _move(self, first: int, last: int, k: int, flip: bool) -> None:
        """Move positions first..last to after position k (k outside the run)."""
        seq = self.seq
        run = seq[first : last + 1]
        if flip:
            run = run[::-1]
        if k < first:
            lo, hi = k + 1, last
            seq[lo : hi + 1] = run + seq[k + 1 : first]
        else:
            lo, hi = first, k
            seq[lo : hi + 1] = seq[last + 1 : k + 1] + run
        for idx in range(lo, hi + 1):
            self.pos[seq[idx]] = idx

    def local_search(self, active: list[int] | None = None) -> set[int]:
        """2-opt and Or-opt from a queue of active nodes until none improves; the
        nodes whose neighbours changed are returned (their points need re-optimising)."""
        queue = deque(range(1, self.n + 1) if active is None else [a for a in active if a > 0])
        queued = set(queue)
        touched: set[int] = set()
        while queue:
            a = queue.popleft()
            queued.discard(a)
            changed = self.two_opt(a) or self.or_opt(a)
            if changed:
                for node in changed:
                    if node > 0:
                        touched.add(node)
                        if node not in queued:
                            queue.append(node)
                            queued.add(node)
        return touched

    # -- touching points -------------------------------------------------------

    def _point_array(self, lo: int, hi: int) -> FloatArray:
        nodes = self.seq[lo : hi + 1]
        return np.array([[self.px[v], self.py[v]] for v in nodes], dtype=float).reshape(-1, 2)

    def optimise_window(self, lo: int, hi: int, warm: bool = False) -> None:
        """Touching points of positions lo..hi exactly optimal, the others fixed."""
        size = len(self.seq)
        lo, hi = max(lo, 1), min(hi, size - 1)
        if hi < lo:
            return
        nodes = self.seq[lo : hi + 1]
        before = self.seq[lo - 1]
        a = np.array([self.px[before], self.py[before]])
        b: FloatArray | None
        if hi + 1 < size:
            after = self.seq[hi + 1]
            b = np.array([self.px[after], self.py[after]])
        else:
            b = np.array([self.px[0], self.py[0]]) if self.closed else None
        old = self._point_array(lo, hi)
        new = touching_points(a, b, self.c[nodes], self.rad[nodes], old, warm)
        if _chain_length(a, b, new) <= _chain_length(a, b, old):
            for k, node in enumerate(nodes):
                self.px[node], self.py[node] = float(new[k, 0]), float(new[k, 1])

    def optimise_points(self) -> None:
        """Every touching point exactly optimal for the current order."""
        self.optimise_window(1, len(self.seq) - 1)

    def optimise_local(self, nodes: set[int], margin: int = LOCAL_MARGIN) -> None:
        """Touching points re-optimised in windows of positions around ``nodes``."""
        spots = sorted(self.pos[v] for v in nodes if v > 0)
        if not spots:
            return
        lo = hi = spots[0]
        for p in spots[1:]:
            if p - hi > 2 * margin:
                self.optimise_window(lo - margin, hi + margin, True)
                lo = p
            hi = p
        self.optimise_window(lo - margin, hi + margin, True)

    def relax_local(self, nodes: set[int], rounds: int = 20) -> None:
        """Gauss-Seidel on the touching points of ``nodes`` and, while they move, their tour
        neighbours: each the exact best point between its two neighbours (:func:`best_point`),
        kept only when shorter. Cheap, but it can stall where points coincide, so it only
        screens kicks; :meth:`optimise_local` then solves the windows exactly."""
        queue = deque(sorted(v for v in nodes if v > 0))
        queued = set(queue)
        budget = rounds * max(len(queue), 1)
        while queue and budget > 0:
            budget -= 1
            node = queue.popleft()
            queued.discard(node)
            i = self.pos[node]
            u = self.seq[i - 1]
            j = self.succ(i)
            ox, oy = self.px[node], self.py[node]
            ax, ay = self.px[u], self.py[u]
            if j < 0:
                x, y, cost = self._end_point(u, node)
                before = math.hypot(ox - ax, oy - ay)
            else:
                v = self.seq[j]
                bx, by = self.px[v], self.py[v]
                x, y, cost = best_point(ax, ay, bx, by, self.cx[node], self.cy[node], self.r[node])
                before = math.hypot(ox - ax, oy - ay) + math.hypot(bx - ox, by - oy)
            if cost < before - 1e-12:
                self.px[node], self.py[node] = x, y
                for k in (i - 1, j):
                    if k > 0:
                        w = self.seq[k]
                        if w not in queued:
                            queue.append(w)
                            queued.add(w)

    # -- insertion -------------------------------------------------------------

    def _edge_arrays(self) -> tuple[FloatArray, FloatArray, bool]:
        """Start and end points of every edge of the current tour (closed: back to 0)."""
        seq = self.seq
        x = np.array([self.px[v] for v in seq])
        y = np.array([self.py[v] for v in seq])
        a = np.column_stack([x, y])
        if self.closed:
            b = np.vstack([a[1:], a[:1]])
            return a, b, True
        return a[:-1], a[1:], False

    def insertion_costs(self, node: int) -> tuple[FloatArray, float]:
        """Extra length (upper bounds) of putting ``node`` into each edge, and of ending
        the open tour with it (inf when closed): 0 where an edge crosses its disc."""
        a, b, _ = self._edge_arrays()
        c = self.c[node]
        r = self.rad[node]
        seg = b - a
        seg2 = np.einsum("ij,ij->i", seg, seg)
        t = np.einsum("ij,ij->i", c - a, seg) / np.where(seg2 > 0, seg2, 1.0)
        t = np.clip(np.where(seg2 > 0, t, 0.0), 0.0, 1.0)
        q = a + seg * t[:, None]
        off = q - c
        h = np.hypot(off[:, 0], off[:, 1])
        x = c + off * (r / np.maximum(h, 1e-300))[:, None]
        detour = np.hypot(*(x - a).T) + np.hypot(*(b - x).T) - np.sqrt(seg2)
        cost = np.where(h <= r, 0.0, detour)
        end = math.inf
        if not self.closed:
            last = self.seq[-1]
            end = max(math.hypot(self.px[last] - c[0], self.py[last] - c[1]) - r, 0.0)
        return cost, end

    def insert(self, node: int) -> int:
        """Cheapest insertion of ``node``; returns its position."""
        cost, end = self.insertion_costs(node)
        k = int(np.argmin(cost)) if len(cost) else -1
        if k < 0 or end < cost[k]:
            x, y, _ = self._end_point(self.seq[-1], node)
            self.seq.append(node)
            self.px[node], self.py[node] = x, y
            self.pos[node] = len(self.seq) - 1
            return len(self.seq) - 1
        u = self.seq[k]
        j = self.succ(k)
        v = self.seq[j]
        x, y, _ = best_point(
            self.px[u],
            self.py[u],
            self.px[v],
            self.py[v],
            self.cx[node],
            self.cy[node],
            self.r[node],
        )
        self.px[node], self.py[node] = x, y
        self.seq.insert(k + 1, node)
        for i in range(k + 1, len(self.seq)):
            self.pos[self.seq[i]] = i
        return k + 1

    def remove(self, nodes: list[int]) -> None:
        gone = set(nodes)
        self.seq = [v for v in self.seq if v not in gone]
        for i, v in enumerate(self.seq):
            self.pos[v] = i

    def farthest_insertion(self) -> None:
        """Build the order by inserting the disc farthest from the tour, cheapest place."""
        self.seq = [0]
        self.pos[0] = 0
        left = np.ones(self.n + 1, dtype=bool)
        left[0] = False
        gap = np.hypot(*(self.c - self.c[0]).T) - self.rad
        while left.any():
            candidates = np.flatnonzero(left)
            node = int(candidates[np.argmax(gap[candidates])])
            self.insert(node)
            left[node] = False
            here = np.array([self.px[node], self.py[node]])
            gap = np.minimum(gap, np.hypot(*(self.c - here).T) - self.rad)

    def ruin(self) -> list[int]:
        """Take out a disc and its nearest neighbours (or, one time in n + 1, the discs
        nearest the start), put them back by cheapest insertion in random order; returns
        the re-inserted nodes."""
        seed = int(self.rng.integers(self.n + 1))
        size = 1 + int(self.rng.integers(min(RUIN, len(self.ruin_near[seed]) + 1)))
        # around the start (seed 0), the start stays and its nearest discs go
        nodes = self.ruin_near[0][:size] if seed == 0 else [seed, *self.ruin_near[seed][: size - 1]]
        self.remove(nodes)
        self.rng.shuffle(nodes)
        for node in nodes:
            self.insert(node)
        return nodes

    # -- iterated local search -------------------------------------------------

    def kick(self) -> list[int]:
        """A local double-bridge: three cuts within KICK_WINDOW positions; returns the
        nodes at the cuts."""
        size = len(self.seq)
        if size < 5:
            return []
        window = min(KICK_WINDOW, size - 1)
        start = 1 + int(self.rng.integers(size - window)) if size - 1 > window else 1
        cuts = sorted(int(v) for v in self.rng.choice(window, size=3, replace=False) + start)
        p1, p2, p3 = cuts
        if p3 >= size:
            return []
        seq = self.seq
        # seq[p1:p2] and seq[p2:p3+1] swap places
        a, b = seq[p1:p2], seq[p2 : p3 + 1]
        if not a or not b:
            return []
        seq[p1 : p3 + 1] = b + a
        for idx in range(p1, p3 + 1):
            self.pos[seq[idx]] = idx
        ends = {p1 - 1, p1, p1 + len(b) - 1, p1 + len(b), p3, p3 + 1}
        return [seq[k] for k in ends if 0 < k < size]

    def state(self) -> TourState:
        return list(self.seq), list(self.px), list(self.py)

    def restore(self, saved: TourState) -> None:
        self.seq, self.px, self.py = list(saved[0]), list(saved[1]), list(saved[2])
        for i, node in enumerate(self.seq):
            self.pos[node] = i

    def descend(self, active: list[int] | None = None) -> None:
        """Order search and touching points, alternated until neither improves."""
        value = self.length()
        for _ in range(50):
            touched = self.local_search(active)
            if active is None:
                self.optimise_points()
            else:
                self.optimise_local(touched | set(active))
            new = self.length()
            if new >= value - 1e-9 * max(value, 1.0):
                break
            value = new
            active = sorted(touched) if active is not None else None


def nearest_neighbour_order(centres: FloatArray, start: FloatArray) -> list[int]:
    """Disc indices (1-based) in nearest-neighbour order of their centres from ``start``."""
    n = len(centres)
    left = np.ones(n, dtype=bool)
    here = np.asarray(start, dtype=float)
    order: list[int] = []
    for _ in range(n):
        gaps = np.hypot(*(centres - here).T)
        gaps[~left] = np.inf
        k = int(np.argmin(gaps))
        order.append(k + 1)
        left[k] = False
        here = centres[k]
    return order


def centre_tour(
    centres: FloatArray,
    radii: FloatArray,
    start: FloatArray,
    gaps: bool,
    seconds: float | None,
) -> list[int]:
    """A closed TSP tour from ``start`` through the centres (1-based disc indices), by
    fast_tsp; ``gaps``: on max(distance − r_i − r_j, 0) instead of the distance (the
    discs' own TSP lower-bounding metric). ``seconds`` None: the greedy tour only, so the
    result does not depend on the machine."""
    points = np.vstack([start, centres])
    distances = cdist(points, points)
    if gaps:
        rad = np.concatenate([[0.0], radii])
        distances = np.maximum(distances - rad[:, None] - rad[None, :], 0.0)
    largest = float(distances.max())
    if len(points) <= 3 or largest == 0.0:
        return list(range(1, len(points)))
    matrix = np.ceil(distances * (TSP_SCALE / largest)).astype(np.int64).tolist()
    if seconds is None:
        tour = [int(i) for i in fast_tsp.greedy_nearest_neighbor(matrix)]
    else:
        tour = [int(i) for i in fast_tsp.find_tour(matrix, duration_seconds=max(seconds, 0.01))]
    at = tour.index(0)
    return tour[at + 1 :] + tour[:at]


def iterated_search(
    search: _Search,
    start: TourState,
    kicks: int | None,
    seconds: float,
) -> tuple[TourState, float]:
    """Iterated local search from the tour ``start``: ``kicks`` kicks (deterministic), else
    as many as ``seconds`` of CPU allow; returns the best tour found and its length."""
    started = time.process_time()
    search.restore(start)
    best, best_length = search.state(), search.length()
    n = search.n
    done = stale = 0
    while n >= 4:
        if kicks is not None:
            if done >= kicks:
                break
            progress = done / max(kicks, 1)
        else:
            progress = (time.process_time() - started) / max(seconds, 1e-9)
            if progress >= 1.0:
                break
        done += 1
        saved = search.state()
        current = search.length()
        moved = search.ruin() if search.rng.random() < RUIN_SHARE else search.kick()
        touched = search.local_search(moved) | set(moved)
        if search.seq == saved[0]:  # the kick undid itself: nothing to solve
            search.restore(saved)
            stale += 1
            continue
        search.relax_local(touched)
        value = search.length()
        band = ACCEPT * max(1.0 - progress, 0.0) * best_length / n
        if value < max(current, best_length + band) + SCREEN * best_length / n:
            search.descend(sorted(touched))  # promising: its points solved exactly
            value = search.length()
        if done % 50 == 0:
            search.optimise_points()
            value = search.length()
        if value < best_length - 1e-12:
            best, best_length = search.state(), value
            stale = 0
        else:
            stale += 1
        if not (value < current - 1e-12 or (value != current and value < best_length + band)):
            search.restore(saved)
        if stale >= STALE_KICKS:  # back to the best tour after a long walk
            search.restore(best)
            stale = 0
    return best, best_length


def disc_tour(
    centres: FloatArray,
    radii: FloatArray,
    start: FloatArray,
    closed: bool,
    *,
    seed: int = 0,
    kicks: int | None = None,
    time_limit: float = 1.0,
    initial: list[int] | None = None,
) -> DiscTour:
    """A short tour from ``start`` entering every disc (centres (n, 2), radii (n,), m).

    ``closed``: back to the start. ``kicks`` ILS kicks in all (then deterministic), else
    as many as ``time_limit`` s of CPU (``time.process_time``) allow; half of them (or
    :data:`EXPLORE` of the time) go to short searches from each starting tour, the rest
    to the best of those. ``initial``: an order of disc indices to start from (0-based;
    default: the three of :data:`CONSTRUCTIONS`).
    """
    started = time.process_time()  # seconds of CPU, not wall time
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float)
    n = len(centres)
    if n == 0:
        return DiscTour([], np.zeros((0, 2)), 0.0)
    rng = np.random.default_rng(seed)
    search = _Search(centres, radii, np.asarray(start, dtype=float), closed, rng)
    starts: list[tuple[TourState, float]] = []
    for construction in ("given",) if initial is not None else CONSTRUCTIONS:
        search.px, search.py = list(search.cx), list(search.cy)
        if construction == "given":
            search.set_order([k + 1 for k in initial or []])
        elif construction == "farthest":
            search.farthest_insertion()
        else:  # a TSP tour of the centres, on plain or radius-reduced distances
            seconds = min(TSP_SHARE * time_limit, TSP_SECONDS) if kicks is None else None
            search.set_order(
                centre_tour(
                    centres, radii, np.asarray(start, dtype=float), construction == "gaps", seconds
                )
            )
            search.local_search()
        search.optimise_points()
        search.descend()
        starts.append((search.state(), search.length()))
    # short searches from every start tour, the best one goes on with the rest of the
    # budget: single runs end in basins up to 2 % apart (concentricCircles, team4_400)
    starts.sort(key=lambda pair: pair[1])
    explore = [] if n < 4 else starts * SEARCHES_PER_START
    finals: list[tuple[TourState, float]] = []
    share = (EXPLORE * time_limit - (time.process_time() - started)) / max(len(explore), 1)
    kicks_each = None if kicks is None else kicks // (2 * max(len(explore), 1))
    for state, _ in explore:
        finals.append(iterated_search(search, state, kicks_each, max(share, 0.0)))
    kicks_rest = None if kicks is None else kicks - (kicks_each or 0) * len(explore)
    if not finals:
        finals = [starts[0]]
    best, best_length = min(finals, key=lambda pair: pair[1])
    left = time_limit - (time.process_time() - started)
    if n >= 4:
        best, best_length = iterated_search(search, best, kicks_rest, max(left, 0.0))
    search.restore(best)
    search.optimise_points()
    final = search.length()
    if final > best_length:
        search.restore(best)
        final = search.length()
    order_out = [v - 1 for v in search.seq[1:]]
    points = np.array([[search.px[v], search.py[v]] for v in search.seq[1:]])
    return DiscTour(order_out, points, final)
