"""Continuous optimisation of stop positions for a fixed discrete structure.

A *structure* is the grouping of tasks into stops and the stops' visiting order.
For a fixed structure the makespan is a function of the stop positions (ground
points, metres): the carrier's arrival at stop α is the sum of its legs' turn
and drive times plus the unloads before it (eq. 1), and the makespan is the
latest UAV arrival (eq. 2). We solve the epigraph problem

    minimise t  subject to  arrival_q(w) ≤ t  and  ‖w_α(q) − v_q‖ ≤ d_max  for every task q,

with SLSQP and analytic Jacobians. The drive time is smooth except at a
zero-length leg, but the turn term |wrap(bearing_k − bearing_{k−1})|/ω_C has a
kink where a leg continues straight on; we lift it exactly with one variable
per leg, s_k ≥ ±wrap(bearing_k − bearing_{k−1}), so SLSQP sees smooth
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
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

from dessim.kinematics import drive_time_slopes, drive_times, turn_angles
from dessim.scenario import Scenario

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
Group = tuple[int, ...]

#: Stops are pulled into range with this relative slack on the squared reach, so that
#: floating-point rounding never puts a flight beyond d_max.
RANGE_SLACK = 1e-12
#: A first stop this close (m) to the carrier's start is also tried exactly at the start.
PIN_DISTANCE = 5.0


@contextmanager
def single_threaded() -> Iterator[None]:
    """Run SLSQP's tiny linear algebra on one BLAS thread.

    The matrices here are a few dozen rows; a multi-threaded BLAS spends far more on
    waking threads than on the work (measured: 20× slower on a busy two-core machine).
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
    tasks = scenario.task_array[list(group)]
    return np.asarray(
        np.sqrt(
            (tasks[:, 0] - position[0]) ** 2 + (tasks[:, 1] - position[1]) ** 2 + tasks[:, 2] ** 2
        )
    )


def unload_duration(scenario: Scenario, group_size: int) -> float:
    """How long the carrier stays at a stop: one τ (per_stop, eq. 1) or τ per UAV."""
    tau = scenario.carrier.unload_time
    return tau if scenario.carrier.unload == "per_stop" else tau * group_size


def launch_offsets(scenario: Scenario, group_size: int) -> FloatArray:
    """Launch times after arrival, in unloading order (:func:`dessim.kinematics.unload_offsets`)."""
    tau = scenario.carrier.unload_time
    if scenario.carrier.unload == "per_stop":
        return np.full(group_size, tau)
    return np.asarray(tau * np.arange(1, group_size + 1, dtype=float))


def stop_lateness(
    scenario: Scenario, group: Sequence[int], position: Sequence[float] | FloatArray
) -> float:
    """Latest UAV arrival of a stop after the carrier's arrival there."""
    offsets = launch_offsets(scenario, len(group))
    return float(np.max(offsets + flights(scenario, group, position) / scenario.uav.speed))


def unloading_order(
    scenario: Scenario, group: Sequence[int], position: Sequence[float] | FloatArray
) -> Group:
    """The group in its best unloading order at this position.

    per_stop: every UAV launches together, the order is immaterial (kept sorted).
    per_uav: longest flight first, which minimises max_k (k·τ + flight_k / v_R)
    (an exchange argument: swapping an adjacent pair out of that order never helps).
    """
    if scenario.carrier.unload == "per_stop":
        return tuple(sorted(group))
    distances = flights(scenario, group, position)
    order = sorted(range(len(group)), key=lambda k: (-distances[k], group[k]))
    return tuple(group[k] for k in order)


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
    count = len(groups)
    points = np.asarray(positions, dtype=float).reshape(count, 2)
    previous = np.vstack([np.asarray(carrier.start, dtype=float), points[:-1]])
    delta = points - previous
    distance = np.hypot(delta[:, 0], delta[:, 1])
    bearing = np.arctan2(delta[:, 1], delta[:, 0])
    moving = distance > 0.0
    # A zero-length leg keeps the heading: forward-fill the bearing of the last real leg.
    last_real = np.maximum.accumulate(np.where(moving, np.arange(count), -1))
    heading = np.where(last_real >= 0, bearing[np.maximum(last_real, 0)], carrier.heading)
    before = np.concatenate([[carrier.heading], heading[:-1]])
    turn = np.where(moving, np.abs(turn_angles(before, bearing)) / carrier.turn_rate, 0.0)
    drive = drive_times(distance, carrier.max_speed, carrier.acceleration)
    unload = np.array([unload_duration(scenario, len(g)) for g in groups])
    legs = turn + drive
    arrive = np.cumsum(legs) + np.concatenate([[0.0], np.cumsum(unload)[:-1]])
    if lateness is None:
        lateness = np.array(
            [stop_lateness(scenario, g, p) for g, p in zip(groups, points, strict=True)]
        )
    return RouteTimes(arrive, arrive + unload, np.asarray(lateness, dtype=float), heading)


def retreat(
    scenario: Scenario, group: Sequence[int], point: FloatArray, anchor: FloatArray
) -> FloatArray:
    """The point of the segment anchor → point nearest to ``point`` that reaches every task.

    ``anchor`` must reach every task of the group. Closed form: for each task the
    largest λ with ‖anchor + λ(point − anchor) − v_q‖² + z_q² ≤ d_max², then the least.
    """
    tasks = scenario.task_array[list(group)]
    reach2 = scenario.uav.range**2 * (1.0 - RANGE_SLACK) - tasks[:, 2] ** 2
    step = np.asarray(point, dtype=float) - anchor
    span2 = float(step @ step)
    offset = anchor[None, :] - tasks[:, :2]
    if span2 == 0.0:
        return np.array(anchor, dtype=float)
    inside = np.einsum("ij,ij->i", offset, offset) - reach2
    if np.all(inside + 2.0 * offset @ step + span2 <= 0.0):
        return np.array(point, dtype=float)
    half_b = offset @ step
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

    A convex problem (min over w of max_q ‖w − v_q‖² on the ground plane), solved
    by SLSQP in epigraph form; the group fits one stop iff the flight is ≤ d_max.
    """
    tasks = scenario.task_array[list(group)]
    if len(group) == 1:
        return np.array(tasks[0, :2]), float(tasks[0, 2])
    xy, z2 = tasks[:, :2], tasks[:, 2] ** 2

    def squared(w: FloatArray) -> FloatArray:
        return np.asarray(np.sum((xy - w[None, :2]) ** 2, axis=1) + z2)

    start = xy.mean(axis=0)
    u0 = float(np.max(squared(start)))
    result = minimize(
        lambda v: v[2],
        np.array([start[0], start[1], u0]),
        jac=lambda v: np.array([0.0, 0.0, 1.0]),
        constraints=[
            {
                "type": "ineq",
                "fun": lambda v: v[2] - squared(v),
                "jac": lambda v: np.column_stack(
                    [2.0 * (xy[:, 0] - v[0]), 2.0 * (xy[:, 1] - v[1]), np.ones(len(xy))]
                ),
            }
        ],
        method="SLSQP",
        options={"ftol": 1e-12, "maxiter": 200},
    )
    best = np.asarray(result.x[:2], dtype=float)
    if float(np.max(squared(best))) > u0:
        best = start
    return best, float(math.sqrt(np.max(squared(best))))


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
    """Constraints and Jacobian of one chain's epigraph problem (cached per x)."""

    def __init__(self, scenario: Scenario, chain: Chain) -> None:
        carrier = scenario.carrier
        self.scenario = scenario
        self.chain = chain
        n = len(chain.groups)
        self.n = n
        self.free_index = np.flatnonzero(chain.free)
        self.task_stop = np.array([k for k, g in enumerate(chain.groups) for _ in g], dtype=int)
        tasks = scenario.task_array[[q for g in chain.groups for q in g]]
        self.task_xy = tasks[:, :2]
        self.task_z2 = tasks[:, 2] ** 2
        self.offsets = np.concatenate([launch_offsets(scenario, len(g)) for g in chain.groups])
        unload = np.array([unload_duration(scenario, len(g)) for g in chain.groups])
        self.unload_before = chain.clock + np.concatenate([[0.0], np.cumsum(unload)[:-1]])
        self.on_free = chain.free[self.task_stop]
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
        self.v_max, self.accel, self.omega = (
            carrier.max_speed,
            carrier.acceleration,
            carrier.turn_rate,
        )
        self.speed = scenario.uav.speed
        self.range2 = scenario.uav.range**2
        self.size = 2 * len(self.free_index) + n + 1
        self.lower = np.tril(np.ones((n, n))) / carrier.turn_rate
        self.eye = np.eye(n)
        self.columns = (2 * self.free_index[:, None] + np.array([0, 1])[None, :]).ravel()
        self._x: FloatArray | None = None
        self._values: FloatArray = np.empty(0)
        self._jacobian: FloatArray = np.empty((0, 0))

    def positions(self, x: FloatArray) -> FloatArray:
        points = np.array(self.chain.positions, dtype=float)
        points[self.free_index] = x[: 2 * len(self.free_index)].reshape(-1, 2)
        return points

    def pack(self, points: FloatArray) -> FloatArray:
        """A start vector: free positions, lifted turn angles and the epigraph t."""
        angle, _, arrive = self._legs(points)
        flight = np.sqrt(
            np.sum((points[self.task_stop] - self.task_xy) ** 2, axis=1) + self.task_z2
        )
        finish = arrive[self.task_stop] + self.offsets + flight / self.speed
        t = max(float(np.max(finish)), float(arrive[-1] + self.chain.tail))
        return np.concatenate([points[self.free_index].ravel(), np.abs(angle), [t]])

    def _legs(self, points: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        previous = np.vstack([self.chain.origin, points[:-1]])
        delta = points - previous
        distance = np.hypot(delta[:, 0], delta[:, 1])
        bearing = np.arctan2(delta[:, 1], delta[:, 0])
        before = np.where(
            self.reference >= 0, bearing[np.maximum(self.reference, 0)], self.chain.heading
        )
        angle = np.where(self.still, 0.0, turn_angles(before, bearing))
        drive = drive_times(distance, self.v_max, self.accel)
        arrive = self.unload_before + np.cumsum(drive + np.abs(angle) / self.omega)
        return angle, drive, arrive

    def _evaluate(self, x: FloatArray) -> None:
        if self._x is not None and np.array_equal(x, self._x):
            return
        n, free = self.n, self.free_index
        nf = len(free)
        points = self.positions(x)
        lifted = x[2 * nf : 2 * nf + n]
        t = x[-1]
        previous = np.vstack([self.chain.origin, points[:-1]])
        delta = points - previous
        distance = np.maximum(np.hypot(delta[:, 0], delta[:, 1]), 1e-9)
        bearing = np.arctan2(delta[:, 1], delta[:, 0])
        before = np.where(
            self.reference >= 0, bearing[np.maximum(self.reference, 0)], self.chain.heading
        )
        angle = np.where(self.still, 0.0, turn_angles(before, bearing))
        drive = np.where(self.still, 0.0, drive_times(distance, self.v_max, self.accel))
        arrive = self.unload_before + np.cumsum(drive + lifted / self.omega)
        slope = np.where(self.still, 0.0, drive_time_slopes(distance, self.v_max, self.accel))
        # Gradients over all 2n position coordinates; free columns are taken at the end.
        unit = delta / distance[:, None]
        d_drive = np.zeros((n, 2 * n))
        d_bearing = np.zeros((n, 2 * n))
        rows = np.arange(n)
        normal = np.column_stack([-delta[:, 1], delta[:, 0]]) / (distance**2)[:, None]
        normal[self.still] = 0.0
        for axis in (0, 1):
            d_drive[rows, 2 * rows + axis] = slope * unit[:, axis]
            d_bearing[rows, 2 * rows + axis] = normal[:, axis]
            if n > 1:
                d_drive[rows[1:], 2 * rows[:-1] + axis] = -slope[1:] * unit[1:, axis]
                d_bearing[rows[1:], 2 * rows[:-1] + axis] = -normal[1:, axis]
        d_arrive = np.cumsum(d_drive, axis=0)
        d_angle = d_bearing.copy()
        has_ref = self.reference >= 0
        d_angle[has_ref] -= d_bearing[self.reference[has_ref]]
        d_angle[self.still] = 0.0
        stop = self.task_stop
        gap = points[stop] - self.task_xy
        flight = np.sqrt(np.sum(gap**2, axis=1) + self.task_z2)
        finish = arrive[stop] + self.offsets + flight / self.speed
        lower, eye, cols = self.lower, self.eye, self.columns
        m = len(stop)

        # Arrival rows: t - finish_q >= 0.
        d_flight = np.zeros((m, 2 * n))
        d_flight[np.arange(m), 2 * stop] = gap[:, 0] / flight
        d_flight[np.arange(m), 2 * stop + 1] = gap[:, 1] / flight
        blocks_pos = [-(d_arrive[stop] + d_flight / self.speed)]
        blocks_lift = [-lower[stop]]
        blocks_t = [np.ones(m)]
        values = [t - finish]
        if math.isfinite(self.chain.tail):
            blocks_pos.append(-d_arrive[-1:])
            blocks_lift.append(-lower[-1:])
            blocks_t.append(np.ones(1))
            values.append(np.array([t - arrive[-1] - self.chain.tail]))
        # Lifted turns: s_k - angle_k >= 0 and s_k + angle_k >= 0.
        blocks_pos += [-d_angle, d_angle]
        blocks_lift += [eye, eye]
        blocks_t += [np.zeros(n), np.zeros(n)]
        values += [lifted - angle, lifted + angle]
        # Range rows for tasks at free stops: d_max^2 - flight^2 >= 0.
        at_free = self.on_free
        if np.any(at_free):
            blocks_pos.append(-2.0 * d_flight[at_free] * flight[at_free, None])
            blocks_lift.append(np.zeros((int(at_free.sum()), n)))
            blocks_t.append(np.zeros(int(at_free.sum())))
            values.append(self.range2 - flight[at_free] ** 2)
        jac_pos = np.vstack(blocks_pos)[:, cols]
        self._jacobian = np.hstack(
            [jac_pos, np.vstack(blocks_lift), np.concatenate(blocks_t)[:, None]]
        )
        self._values = np.concatenate(values)
        self._x = np.array(x)

    def constraints(self, x: FloatArray) -> FloatArray:
        self._evaluate(x)
        return self._values

    def jacobian(self, x: FloatArray) -> FloatArray:
        self._evaluate(x)
        return self._jacobian


def optimise_chain(
    scenario: Scenario, chain: Chain, max_iterations: int = 100, tolerance: float = 1e-10
) -> FloatArray:
    """Locally optimal positions (n, 2) of the chain's free stops, fixed ones unchanged.

    The start positions of free stops must reach their tasks: a result that SLSQP
    leaves slightly out of range is pulled back towards them (:func:`retreat`).
    """
    problem = _ChainProblem(scenario, chain)
    if len(problem.free_index) == 0:
        return np.array(chain.positions, dtype=float)
    x0 = problem.pack(np.asarray(chain.positions, dtype=float))
    objective = np.zeros(problem.size)
    objective[-1] = 1.0
    result = minimize(
        lambda x: x[-1],
        x0,
        jac=lambda x: objective,
        constraints=[{"type": "ineq", "fun": problem.constraints, "jac": problem.jacobian}],
        method="SLSQP",
        options={"ftol": tolerance, "maxiter": max_iterations},
    )
    points = problem.positions(np.asarray(result.x, dtype=float))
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
    zero-length first leg, which SLSQP cannot reach by itself: the drive time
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
