"""Continuous optimisation of stop positions for a fixed discrete structure.

A *structure* is the grouping of tasks into stops and the stops' visiting order.
For a fixed structure the makespan is a function of the stop positions (ground
points, metres): the carrier's arrival at stop α is the sum of its legs' turn
and drive times plus the unloads before it (eq. 1), and the makespan is the
latest UAV arrival (eq. 2). We solve the epigraph problem

    minimise t  subject to  arrival_q(w) ≤ t  and  ‖w_α(q) − v_q‖ ≤ d_max  for every task q,

by sequential quadratic programming with analytic Jacobians (:mod:`planners.sqp`,
the method of Kraft's SLSQP in arithmetic of fixed rounding, so that a plan is the
same on every CPU). The drive time is smooth except at a
zero-length leg, but the turn term |wrap(bearing_k − bearing_{k−1})|/ω_C has a
kink where a leg continues straight on; we lift it exactly with one variable
per leg, s_k ≥ ±wrap(bearing_k − bearing_{k−1}), so the SQP sees smooth
constraints around the kink (the only remaining non-smooth points are a U-turn,
wrap = ±π, which the optimum avoids, and a zero-length leg, which we treat as a
separate case: the first stop exactly at the carrier's start). The problem is
non-convex, so the result is a local optimum; callers start it from several
points. Every returned position is pulled back, if need be, onto the segment
towards a known feasible point so that every flight is within range exactly
(no tolerance), and every result is scored by the exact route times of
:func:`route_times` (which mirror :func:`dessim.schedule.evaluate`).
Positions in metres, times in seconds, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

from dessim.kinematics import (
    PLAN_SLACK,
    drive_time_slopes,
    drive_times,
    flight_distances,
    longest_flight_first,
    nominal_unload_offsets,
    squared_flight_distances,
    squared_reach_radii,
    turn_angles,
    unload_duration,
)
from dessim.scenario import Scenario
from planners.linalg import arctan2, dot2
from planners.sqp import minimise_linear

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
Group = tuple[int, ...]

#: A first stop this close (m) to the carrier's start is also tried exactly at the start.
PIN_DISTANCE = 5.0


@contextmanager
def single_threaded() -> Iterator[None]:
    """Keep any BLAS call of the planners on one thread.

    The position problems no longer call BLAS (:mod:`planners.sqp`), but the matrices
    of a planner are a few dozen rows at most, and a multi-threaded BLAS spends far more
    on waking threads than on such work (many times slower on a busy two-core machine).
    """
    with threadpool_limits(limits=1, user_api="blas"):
        yield


@dataclass(frozen=True)
class RouteTimes:
    """Exact timings of a structure with positions (seconds), one entry per stop."""

    arrive: FloatArray  # carrier arrival at each stop
    depart: FloatArray  # carrier departure (after the unloads)
    lateness: FloatArray  # latest UAV arrival of the stop minus the carrier's arrival
    heading: FloatArray  # carrier heading on arrival at each stop

    @property
    def finish(self) -> FloatArray:
        """Latest UAV arrival of each stop."""
        return np.asarray(self.arrive + self.lateness)

    @property
    def makespan(self) -> float:
        return float(np.max(self.arrive + self.lateness))


def flights(
    scenario: Scenario, group: Sequence[int], position: Sequence[float] | FloatArray
) -> FloatArray:
    """Flight distances (m) from a ground position to the tasks of a group."""
    return flight_distances(np.asarray(position, dtype=float), scenario.task_array[list(group)])


def launch_offsets(scenario: Scenario, group_size: int) -> FloatArray:
    """Launch times after arrival, in unloading order (nominal: τ or k·τ)."""
    carrier = scenario.carrier
    return nominal_unload_offsets(carrier.unload, carrier.unload_time, group_size)


def stop_lateness(
    scenario: Scenario, group: Sequence[int], position: Sequence[float] | FloatArray
) -> float:
    """Latest UAV arrival of a stop after the carrier's arrival there."""
    offsets = launch_offsets(scenario, len(group))
    return float(np.max(offsets + flights(scenario, group, position) / scenario.uav.speed))


def unloading_order(
    scenario: Scenario, group: Sequence[int], position: Sequence[float] | FloatArray
) -> Group:
    """The group in its best unloading order at this position, for the search's scores.

    per_stop: every UAV launches together, the order is immaterial (kept sorted).
    per_uav: :func:`dessim.kinematics.longest_flight_first`, the order
    :func:`planners.api.make_plan` gives every plan.
    """
    if scenario.carrier.unload == "per_stop":
        return tuple(sorted(group))
    return tuple(longest_flight_first(group, flights(scenario, group, position)))


def unload_durations(scenario: Scenario, groups: Sequence[Group]) -> FloatArray:
    """How long the carrier stays at each stop (s), vectorised :func:`unload_duration`."""
    carrier = scenario.carrier
    if carrier.unload == "per_stop":
        return np.full(len(groups), carrier.unload_time)
    sizes = np.fromiter(map(len, groups), dtype=float, count=len(groups))
    return np.asarray(carrier.unload_time * sizes)


def route_times(
    scenario: Scenario,
    groups: Sequence[Group],
    positions: FloatArray,
    lateness: FloatArray | None = None,
) -> RouteTimes:
    """Exact arrival/departure times of a route, the closed form of eq. (1)–(2) vectorised.

    ``lateness`` (per stop) may be passed when the caller already knows it.
    """
    carrier = scenario.carrier
    origin = np.asarray(carrier.start, dtype=float)
    return run_times(scenario, origin, carrier.heading, 0.0, groups, positions, lateness)


def run_times(
    scenario: Scenario,
    origin: FloatArray,
    heading: float,
    clock: float,
    groups: Sequence[Group],
    positions: FloatArray,
    lateness: FloatArray | None = None,
) -> RouteTimes:
    """:func:`route_times` of a run of stops that the carrier starts from ``origin``
    (heading ``heading``, radians) at ``clock`` seconds: the times of a window of a route
    given the state the stops before it leave."""
    carrier = scenario.carrier
    count = len(groups)
    points = np.asarray(positions, dtype=float).reshape(count, 2)
    previous = np.vstack([origin, points[:-1]])
    delta = points - previous
    distance = np.hypot(delta[:, 0], delta[:, 1])
    bearing = arctan2(delta[:, 1], delta[:, 0])
    moving = distance > 0.0
    # A zero-length leg keeps the heading: forward-fill the bearing of the last real leg.
    last_real = np.maximum.accumulate(np.where(moving, np.arange(count), -1))
    heading_at = np.where(last_real >= 0, bearing[np.maximum(last_real, 0)], heading)
    before = np.concatenate([[heading], heading_at[:-1]])
    turn = np.where(moving, np.abs(turn_angles(before, bearing)) / carrier.turn_rate, 0.0)
    drive = drive_times(distance, carrier.max_speed, carrier.acceleration)
    unload = unload_durations(scenario, groups)
    legs = turn + drive
    arrive = np.cumsum(legs) + np.concatenate([[0.0], np.cumsum(unload)[:-1]])
    if clock != 0.0:
        arrive = arrive + clock
    if lateness is None:
        lateness = np.array(
            [stop_lateness(scenario, g, p) for g, p in zip(groups, points, strict=True)]
        )
    return RouteTimes(arrive, arrive + unload, np.asarray(lateness, dtype=float), heading_at)


def retreat(
    scenario: Scenario, group: Sequence[int], point: FloatArray, anchor: FloatArray
) -> FloatArray:
    """The point of the segment anchor → point nearest to ``point`` that reaches every task.

    ``anchor`` must reach every task of the group. Closed form: for each task the
    largest λ with ‖anchor + λ(point − anchor) − v_q‖² + z_q² ≤ d_max², then the least.
    """
    tasks = scenario.task_array[list(group)]
    range_ = scenario.uav.range
    reach2 = squared_reach_radii(tasks[:, 2], range_, PLAN_SLACK, squared_range=range_**2)
    step = np.asarray(point, dtype=float) - anchor
    span2 = float(step[0] * step[0] + step[1] * step[1])
    offset = anchor[None, :] - tasks[:, :2]
    if span2 == 0.0:
        return np.array(anchor, dtype=float)
    inside = np.einsum("ij,ij->i", offset, offset) - reach2
    half_b = dot2(offset, step)
    if np.all(inside + 2.0 * half_b + span2 <= 0.0):
        return np.array(point, dtype=float)
    root = (-half_b + np.sqrt(np.maximum(half_b * half_b - span2 * inside, 0.0))) / span2
    scale = float(np.clip(np.min(root), 0.0, 1.0))
    return np.asarray(anchor + scale * step)


def reaches(
    scenario: Scenario, group: Sequence[int], position: Sequence[float] | FloatArray
) -> bool:
    """Whether every flight of the group from ``position`` is within the range (no slack)."""
    return bool(np.all(flights(scenario, group, position) <= scenario.uav.range))


def minimax_point(scenario: Scenario, group: Sequence[int]) -> tuple[FloatArray, float]:
    """The ground point minimising the longest flight to the group, and that flight (m).

    min over w of max_q f_q(w), f_q(w) = ‖w − v_q‖² + z_q² (v_q the task's projection,
    z_q its height): the smallest ball centred on the ground that holds every task, a
    problem of combinatorial dimension 3, solved exactly by Welzl's algorithm
    (:func:`_minimax_welzl`) in the group's order. The group fits one stop iff the
    flight is ≤ d_max.
    """
    tasks = scenario.task_array[list(group)]
    if len(group) == 1:
        return np.array(tasks[0, :2]), float(tasks[0, 2])
    points = [(float(x), float(y), float(z) * float(z)) for x, y, z in tasks]
    wx, wy = _minimax_welzl(points)
    best = np.array([wx, wy])
    return best, float(math.sqrt(np.max(squared_flight_distances(best, tasks))))


#: Relative slack of the covering test in :func:`_minimax_welzl`, so that rounding in a
#: basis point does not make a task on the boundary "outside" (a geometric tolerance,
#: like planners.geometry's for spheres, not a range slack).
_COVER_SLACK = 1e-12

_Power = tuple[float, float, float]  # (x, y, z²) of a task


def _power(w: tuple[float, float], p: _Power) -> float:
    return (w[0] - p[0]) ** 2 + (w[1] - p[1]) ** 2 + p[2]


def _basis_point(support: list[_Power]) -> tuple[float, float] | None:
    """The point where f is equal for 1–3 tasks, lowest on that set; None if degenerate.

    One task: its projection. Two, a and b: the point a + λ(b − a) of the line f_a = f_b
    (a line: the quadratic terms cancel) nearest to a, λ = ½ + (z_b² − z_a²)/(2|b − a|²).
    Three: the crossing of two such lines, 2u·(b − a) = |b − a|² + z_b² − z_a² (and c),
    by Cramer's rule; None when the projections are collinear.
    """
    a = support[0]
    if len(support) == 1:
        return a[0], a[1]
    bx, by = support[1][0] - a[0], support[1][1] - a[1]
    b2 = bx * bx + by * by
    if len(support) == 2:
        if b2 == 0.0:
            return None
        lam = 0.5 + (support[1][2] - a[2]) / (2.0 * b2)
        return a[0] + lam * bx, a[1] + lam * by
    cx, cy = support[2][0] - a[0], support[2][1] - a[1]
    c2 = cx * cx + cy * cy
    det = 2.0 * (bx * cy - by * cx)
    if abs(det) <= 1e-12 * (b2 + c2) or det == 0.0:
        return None
    rb, rc = b2 + support[1][2] - a[2], c2 + support[2][2] - a[2]
    return a[0] + (rb * cy - rc * by) / det, a[1] + (bx * rc - cx * rb) / det


def _lowest_covering(support: list[_Power]) -> tuple[float, float]:
    """The best basis point of any subset of ``support`` that covers all of it (the
    degenerate case of three tasks with collinear projections)."""
    best: tuple[float, float] | None = None
    best_value = math.inf
    n = len(support)
    subsets = [[i] for i in range(n)] + [[i, j] for i in range(n) for j in range(i + 1, n)]
    for subset in subsets:
        w = _basis_point([support[i] for i in subset])
        if w is None:
            continue
        value = max(_power(w, p) for p in support)
        if value < best_value:
            best, best_value = w, value
    assert best is not None  # a single task always gives a point
    return best


def _minimax_welzl(points: list[_Power]) -> tuple[float, float]:
    """min over w of max_q f_q(w) by the iterative, move-to-front-free form of Welzl's
    algorithm (three nested loops: at most three tasks fix the optimum), in the given
    order, so the result is reproducible; expected linear time for tasks in no special
    order, O(n³) at worst, and n is one stop's group."""

    def solve(support: list[_Power]) -> tuple[tuple[float, float], float]:
        w = _basis_point(support)
        if w is None:
            w = _lowest_covering(support)
        return w, max(_power(w, p) for p in support)

    def covers(ball: tuple[tuple[float, float], float], p: _Power) -> bool:
        return _power(ball[0], p) <= ball[1] * (1.0 + _COVER_SLACK)

    ball = solve([points[0]])
    for i in range(1, len(points)):
        if covers(ball, points[i]):
            continue
        ball = solve([points[i]])
        for j in range(i):
            if covers(ball, points[j]):
                continue
            ball = solve([points[i], points[j]])
            for k in range(j):
                if not covers(ball, points[k]):
                    ball = solve([points[i], points[j], points[k]])
    return ball[0]


@dataclass(frozen=True)
class Chain:
    """A run of consecutive stops to optimise: some free, some fixed.

    The carrier leaves ``origin`` (heading ``heading``) at ``clock``; ``tail`` is the
    latest finish after the arrival at the chain's last stop of everything beyond the
    chain (``-inf`` when the chain ends the route).
    """

    origin: FloatArray
    heading: float
    clock: float
    groups: tuple[Group, ...]
    positions: FloatArray  # (n, 2): start values of free stops, values of fixed ones
    free: npt.NDArray[np.bool_]
    tail: float


class _ChainProblem:
    """Constraints and Jacobian of one chain's epigraph problem (cached per x).

    Variables: the free stops' (x, y), one lifted turn angle per leg, and t. Rows:
    arrivals (t − finish_q ≥ 0), the tail, the lifted turns (s_k ∓ angle_k ≥ 0) and
    the ranges of the tasks at free stops (d_max² − flight_q² ≥ 0). Every matrix
    that does not depend on the positions is built once here.
    """

    def __init__(self, scenario: Scenario, chain: Chain) -> None:
        carrier = scenario.carrier
        self.chain = chain
        n = len(chain.groups)
        self.n = n
        free = np.flatnonzero(chain.free)
        self.free_index = free
        nf = len(free)
        self.task_stop = np.array([k for k, g in enumerate(chain.groups) for _ in g], dtype=int)
        tasks = scenario.task_array[[q for g in chain.groups for q in g]]
        self.tasks = tasks
        self.task_xy = tasks[:, :2]
        self.offsets = np.concatenate([launch_offsets(scenario, len(g)) for g in chain.groups])
        unload = np.array(
            [unload_duration(carrier.unload, carrier.unload_time, len(g)) for g in chain.groups]
        )
        self.unload_before = chain.clock + np.concatenate([[0.0], np.cumsum(unload)[:-1]])
        # Legs whose two ends are fixed and equal take no time and keep the heading.
        fixed_points = np.vstack([chain.origin, chain.positions])
        fixed_ends = np.concatenate([[True], ~chain.free])
        self.still = (
            fixed_ends[:-1] & fixed_ends[1:] & np.all(fixed_points[1:] == fixed_points[:-1], axis=1)
        )
        reference = np.full(n, -1)
        last = -1
        for k in range(n):
            reference[k] = last
            if not self.still[k]:
                last = k
        self.reference = reference
        self.has_reference = reference >= 0
        self.reference_safe = np.maximum(reference, 0)
        self.v_max, self.accel = carrier.max_speed, carrier.acceleration
        self.omega = carrier.turn_rate
        self.speed = scenario.uav.speed
        self.range2 = scenario.uav.range**2
        self.size = 2 * nf + n + 1
        legs = np.arange(n)[:, None]
        # d(arrival_j)/d(w_f) = [j ≥ f]·g_f − [j ≥ f+1]·g_{f+1}, g_k the drive gradient of leg k.
        self.reaches_leg = (legs >= free[None, :]).astype(float)
        self.reaches_next = (legs >= free[None, :] + 1).astype(float)
        self.next_index = np.minimum(free + 1, n - 1)
        self.next_exists = (free + 1 < n).astype(float)
        # d(bearing_k)/d(w_f) = ±normal_k when f is leg k's end (+) or start (−).
        self.leg_ends = (legs == free[None, :]).astype(float) - (legs - 1 == free[None, :])
        ref = reference[:, None]
        self.reference_ends = np.where(
            ref >= 0, (ref == free[None, :]).astype(float) - (ref - 1 == free[None, :]), 0.0
        )
        self.task_on = (self.task_stop[:, None] == free[None, :]).astype(float)
        self.on_free = chain.free[self.task_stop]
        m = len(self.task_stop)
        tail = math.isfinite(chain.tail)
        ranged = int(self.on_free.sum())
        self.rows = (m, int(tail), n, n, ranged)
        jacobian = np.zeros((sum(self.rows), self.size))
        lower = np.tril(np.ones((n, n))) / self.omega
        lift = slice(2 * nf, 2 * nf + n)
        jacobian[:m, lift] = -lower[self.task_stop]
        jacobian[:m, -1] = 1.0
        if tail:
            jacobian[m, lift] = -lower[-1]
            jacobian[m, -1] = 1.0
        turns = m + int(tail)
        jacobian[turns : turns + n, lift] = np.eye(n)
        jacobian[turns + n : turns + 2 * n, lift] = np.eye(n)
        self.turns = turns
        self._jacobian = jacobian
        self._x: FloatArray | None = None
        self._values = np.empty(sum(self.rows))

    def positions(self, x: FloatArray) -> FloatArray:
        points = np.array(self.chain.positions, dtype=float)
        points[self.free_index] = x[: 2 * len(self.free_index)].reshape(-1, 2)
        return points

    def pack(self, points: FloatArray) -> FloatArray:
        """A start vector: free positions, lifted turn angles and the epigraph t."""
        angle, arrive, flight, _, _, _ = self._geometry(points, None)
        finish = arrive[self.task_stop] + self.offsets + flight / self.speed
        t = max(float(np.max(finish)), float(arrive[-1] + self.chain.tail))
        return np.concatenate([points[self.free_index].ravel(), np.abs(angle), [t]])

    def _geometry(
        self, points: FloatArray, lifted: FloatArray | None
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """(turn angles, arrivals, flights, leg vectors, clipped lengths, task offsets)."""
        previous = np.empty_like(points)
        previous[0] = self.chain.origin
        previous[1:] = points[:-1]
        delta = points - previous
        length = np.maximum(np.sqrt(delta[:, 0] ** 2 + delta[:, 1] ** 2), 1e-9)
        bearing = arctan2(delta[:, 1], delta[:, 0])
        before = np.where(self.has_reference, bearing[self.reference_safe], self.chain.heading)
        angle = turn_angles(before, bearing)
        angle[self.still] = 0.0
        drive = drive_times(length, self.v_max, self.accel)
        drive[self.still] = 0.0
        turn = np.abs(angle) if lifted is None else lifted
        arrive = self.unload_before + np.cumsum(drive + turn / self.omega)
        at = points[self.task_stop]
        gap = at - self.task_xy
        flight = flight_distances(at, self.tasks)
        return angle, arrive, flight, delta, length, gap

    def _evaluate(self, x: FloatArray) -> None:
        if self._x is not None and np.array_equal(x, self._x):
            return
        n, free = self.n, self.free_index
        nf = len(free)
        points = self.positions(x)
        lifted = x[2 * nf : 2 * nf + n]
        t = x[-1]
        angle, arrive, flight, delta, length, gap = self._geometry(points, lifted)
        slope = drive_time_slopes(length, self.v_max, self.accel)
        slope[self.still] = 0.0
        drive_grad = delta * (slope / length)[:, None]
        normal = np.column_stack([-delta[:, 1], delta[:, 0]]) / (length**2)[:, None]
        normal[self.still] = 0.0
        stop = self.task_stop
        m, tail, _, _, ranged = self.rows
        jac = self._jacobian
        values = self._values
        finish = arrive[stop] + self.offsets + flight / self.speed
        values[:m] = t - finish
        if tail:
            values[m] = t - arrive[-1] - self.chain.tail
        turns = self.turns
        values[turns : turns + n] = lifted - angle
        values[turns + n : turns + 2 * n] = lifted + angle
        at_free = self.on_free
        if ranged:
            values[turns + 2 * n :] = self.range2 - flight[at_free] ** 2
        for axis in (0, 1):
            cols = slice(axis, 2 * nf, 2)
            d_arrive = self.reaches_leg * drive_grad[free, axis] - self.reaches_next * (
                drive_grad[self.next_index, axis] * self.next_exists
            )
            # d|gap|/dx = gap/|gap|; at |gap| = 0 (a ground task right at its stop) take 0,
            # a valid subgradient, instead of 0/0
            unit = np.divide(gap[:, axis], flight, out=np.zeros_like(flight), where=flight > 0)
            d_flight = self.task_on * unit[:, None]
            jac[:m, cols] = -(d_arrive[stop] + d_flight / self.speed)
            if tail:
                jac[m, cols] = -d_arrive[-1]
            d_angle = (
                self.leg_ends * normal[:, axis, None]
                - self.reference_ends * normal[self.reference_safe, axis, None]
            )
            jac[turns : turns + n, cols] = -d_angle
            jac[turns + n : turns + 2 * n, cols] = d_angle
            if ranged:
                jac[turns + 2 * n :, cols] = -2.0 * (d_flight * flight[:, None])[at_free]
        self._x = np.array(x)

    def constraints(self, x: FloatArray) -> FloatArray:
        self._evaluate(x)
        return self._values.copy()

    def jacobian(self, x: FloatArray) -> FloatArray:
        self._evaluate(x)
        return self._jacobian.copy()


def optimise_chain(
    scenario: Scenario, chain: Chain, max_iterations: int = 100, tolerance: float = 1e-10
) -> FloatArray:
    """Locally optimal positions (n, 2) of the chain's free stops, fixed ones unchanged.

    The start positions of free stops must reach their tasks: a result that the SQP
    leaves slightly out of range is pulled back towards them (:func:`retreat`).
    """
    problem = _ChainProblem(scenario, chain)
    if len(problem.free_index) == 0:
        return np.array(chain.positions, dtype=float)
    x0 = problem.pack(np.asarray(chain.positions, dtype=float))
    objective = np.zeros(problem.size)
    objective[-1] = 1.0
    x = minimise_linear(
        objective, problem.constraints, problem.jacobian, x0, max_iterations, tolerance
    )
    points = problem.positions(x)
    if not np.all(np.isfinite(points)):
        return np.array(chain.positions, dtype=float)
    for k in problem.free_index:
        points[k] = retreat(scenario, chain.groups[k], points[k], np.asarray(chain.positions[k]))
    return points


def optimise_route(
    scenario: Scenario,
    groups: Sequence[Group],
    starts: Sequence[FloatArray],
    max_iterations: int = 100,
) -> tuple[FloatArray, float]:
    """Best positions for the whole route from several feasible start layouts.

    Each start is optimised with every stop free, and — when the first group can
    be served from the carrier's start and the first stop ends up within
    :data:`PIN_DISTANCE` of it — once more with the first stop pinned there (a
    zero-length first leg, which the SQP cannot reach by itself: the drive time
    has an infinite slope at 0 and the bearing is undefined). The
    starts themselves are candidates too, so the result is never worse than the
    best start. Returns (positions, exact makespan).
    """
    carrier = scenario.carrier
    origin = np.asarray(carrier.start, dtype=float)
    count = len(groups)
    best_points = np.asarray(starts[0], dtype=float)
    best = route_times(scenario, groups, best_points).makespan
    pin_first = reaches(scenario, groups[0], carrier.start)
    for start in starts:
        free = np.ones(count, dtype=bool)
        layout = np.asarray(start, dtype=float)
        chain = Chain(origin, carrier.heading, 0.0, tuple(groups), layout, free, -math.inf)
        candidates = [layout, optimise_chain(scenario, chain, max_iterations)]
        first_leg = min(float(np.hypot(*(c[0] - origin))) for c in candidates)
        if pin_first and first_leg < PIN_DISTANCE:
            pinned = np.array(candidates[1])
            pinned[0] = origin
            free[0] = False
            chain = Chain(origin, carrier.heading, 0.0, tuple(groups), pinned, free, -math.inf)
            candidates += [pinned, optimise_chain(scenario, chain, max_iterations)]
        for candidate in candidates:
            value = route_times(scenario, groups, candidate).makespan
            if value < best:
                best, best_points = value, np.array(candidate)
    return best_points, best
