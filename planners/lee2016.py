"""``lee2016``: the paper's planner — cluster the tasks, then one deployment point per cluster.

Lee et al. (2016), Sec. 3: (1) divide the tasks into clusters until every
cluster's minimum bounding sphere (eq. 7) admits a deployment point, eq. (13)
being solvable; (2) order the clusters (the paper is silent: nearest-neighbour
or an open TSP path over the centres' projections); (3) place each deployment
point on the perpendicular of eq. (12), Δe of eq. (13) from the cluster centre's
projection towards the line of eq. (11), so no task is farther than d_max; (4)
adjust the last two stops so their UAVs arrive together, eq. (3)–(6); a lone
last cluster stops where its latest arrival is earliest on the way to its centre. Metres,
seconds, radians; every interpretation is listed in docs/paper.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq, minimize_scalar

from dessim.kinematics import (
    PLAN_SLACK,
    carrier_leg,
    flight_distances,
    longest_flight_first,
    squared_reach_radii,
    unload_offsets,
)
from dessim.plan import Stop
from dessim.scenario import Point2, Scenario
from planners.base import PlannerParams
from planners.geometry import FloatArray, Sphere, minimum_bounding_sphere
from planners.linalg import dot2, principal_axes, project
from planners.tour import closed_path, open_path

IntArray = npt.NDArray[np.intp]

LLOYD_ITERATIONS = 20


@dataclass(frozen=True)
class Lee2016Params(PlannerParams):
    """``order``: how clusters are sequenced — ``tsp`` (default: an open TSP path over the
    cluster centres' projections from the start), ``nearest`` (nearest centre next) or
    ``closed`` (a closed TSP tour through the start, cut at the start and run in the
    shorter direction: the reading that reproduces the Figure 7 narrative, docs/paper.md).
    ``split``: how an infeasible cluster is divided — ``kmeans`` (default: 2-means
    seeded by the principal-axis cut) or ``axis`` (the principal-axis cut alone).
    ``last_two``: apply the equal-arrival adjustment of eq. (3)–(6) to the last
    two stops (default true)."""

    order: Literal["tsp", "nearest", "closed"] = "tsp"
    split: Literal["kmeans", "axis"] = "kmeans"
    last_two: bool = True


@dataclass(frozen=True)
class Cluster:
    """Tasks (indices into the scenario) and their minimum bounding sphere (eq. 7)."""

    tasks: IntArray
    sphere: Sphere

    @property
    def ground_center(self) -> FloatArray:
        """(x_α, y_α): the sphere centre's projection on the ground."""
        return np.array(self.sphere.center[:2], dtype=float)


def feasible(sphere: Sphere, range_: float) -> bool:
    """Whether eq. (13) is solvable: r_α ≤ d_max and h_α ≤ d_max − r_α (h_α = centre height)."""
    r, h = sphere.radius, sphere.center[2]
    return r <= range_ and h <= range_ - r


#: Relative margin of :func:`surely_infeasible`, far above the rounding of a sphere.
_BOUND_MARGIN = 1e-9


def surely_infeasible(spread: float, lowest: float, range_: float) -> bool:
    """Whether a cluster fails :func:`feasible` whatever its exact sphere: a test without it.

    ``spread`` is the cluster's largest coordinate extent and ``lowest`` its lowest
    task's height. The bounding sphere's radius is at least half the spread (two tasks
    are that far apart), and its centre lies in the tasks' convex hull, so h_α is at
    least the lowest height: r_α + h_α ≥ spread/2 + lowest. Beyond d_max (plus a
    margin for rounding) eq. (13) has no solution, and the exact sphere is not needed.
    """
    limit = range_ * (1.0 + _BOUND_MARGIN) + _BOUND_MARGIN
    return 0.5 * spread > limit or lowest + 0.5 * spread > limit


def split_cluster(points: FloatArray, method: str) -> npt.NDArray[np.bool_]:
    """A boolean mask dividing a cluster of ≥ 2 distinct points into two non-empty parts.

    The principal-axis cut splits at the mean of the projections on the first
    principal component (the direction of largest spread, which is what makes
    the bounding sphere large). ``kmeans`` then runs Lloyd's 2-means in 3D from
    that cut, which lowers the spread within both parts further; if it empties
    a part, the principal-axis cut is kept. The first point is always in the part
    left out of the mask.
    """
    centred = points - points.mean(axis=0)
    _, basis = principal_axes(centred)  # the SVD's first axis, in fixed rounding
    along = project(centred, basis[0])
    mask = along > 0.5 * (along.min() + along.max()) if np.ptp(along) > 0 else along > 0
    if mask.all() or not mask.any():
        # All projections equal up to rounding: split by rank, which always works.
        order = np.argsort(along, kind="stable")
        mask = np.zeros(len(points), dtype=bool)
        mask[order[len(points) // 2 :]] = True
    if method == "axis":
        return _first_point_outside(mask)
    best = mask
    for _ in range(LLOYD_ITERATIONS):
        a, b = points[~best].mean(axis=0), points[best].mean(axis=0)
        new = ((points - b) ** 2).sum(axis=1) < ((points - a) ** 2).sum(axis=1)
        if new.all() or not new.any():
            break
        if np.array_equal(new, best):
            break
        best = new
    return _first_point_outside(best)


def _first_point_outside(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """The mask or its complement, whichever leaves the first point out: the sign of a
    principal axis is arbitrary, and this way the split does not depend on it."""
    return np.asarray(~mask if mask[0] else mask, dtype=bool)


def cluster_tasks(tasks: FloatArray, range_: float, method: str = "kmeans") -> list[Cluster]:
    """Divide the tasks iteratively until every cluster is feasible (Sec. 3.2, eq. 7, 13).

    Starts from one cluster of all tasks and splits, depth first, every cluster
    whose bounding sphere fails :func:`feasible`. A single task (or a set of
    identical tasks) is always feasible because validation guarantees z ≤ d_max,
    so the division terminates. A cluster that :func:`surely_infeasible` rejects
    is split without computing its sphere (at 10,000 tasks most clusters are), so
    the clusters are the same as with the exact test everywhere, only found faster.
    """
    done: list[Cluster] = []
    pending: list[IntArray] = [np.arange(len(tasks), dtype=np.intp)]
    while pending:
        members = pending.pop()
        points = tasks[members]
        low, high = points.min(axis=0), points.max(axis=0)
        spread = float((high - low).max())
        if spread == 0.0:  # identical tasks: one stop below them, always in range
            done.append(Cluster(members, minimum_bounding_sphere(points)))
            continue
        if not surely_infeasible(spread, float(low[2]), range_):
            sphere = minimum_bounding_sphere(points)
            if feasible(sphere, range_):
                done.append(Cluster(members, sphere))
                continue
        mask = split_cluster(points, method)
        pending.append(members[mask])
        pending.append(members[~mask])
    return done


def order_clusters(clusters: list[Cluster], start: Point2, order: str) -> list[Cluster]:
    """Visiting order of the clusters (the paper does not say; see docs/paper.md)."""
    centres = np.array([c.ground_center for c in clusters])
    if order == "tsp":
        sequence = [int(i) for i in open_path(centres, start)]
    elif order == "closed":
        sequence = [int(i) for i in closed_path(centres, start)]
    else:
        sequence = []
        left = np.ones(len(clusters), dtype=bool)
        position = np.asarray(start, dtype=float)
        for _ in clusters:
            gaps = np.where(left, np.hypot(*(centres - position).T), math.inf)
            nxt = int(np.argmin(gaps))
            sequence.append(nxt)
            left[nxt] = False
            position = centres[nxt]
    return [clusters[i] for i in sequence]


def farthest_flight(position: FloatArray, points: FloatArray) -> float:
    """Longest flight from the ground point ``position`` to any of ``points`` (metres)."""
    return float(flight_distances(position, points).max())


def deployment_point(
    cluster: Cluster,
    points: FloatArray,
    carrier: FloatArray,
    next_center: FloatArray | None,
    range_: float,
) -> FloatArray:
    """w_α of Sec. 3.3 for a cluster that is not one of the last two.

    Eq. (11) is the line from the carrier (x_C, y_C) to the next cluster's
    projection; eq. (12) its perpendicular through (x_α, y_α). Both are handled as
    vectors, so a vertical line (x_{α+1} = x_C or y_{α+1} = y_C) needs no slope.
    The point is Δe of eq. (13) along the perpendicular towards the line — or at
    the foot of the perpendicular if the line is closer than Δe (going further
    would only lengthen the carrier's path). With no next cluster, or when it
    projects onto the carrier, the point moves towards the carrier instead.
    Every task is then within r_α + sqrt(Δe² + h_α²) = d_max (triangle inequality);
    this is verified, and Δe shrunk by bisection if rounding broke it.
    """
    r, h = cluster.sphere.radius, cluster.sphere.center[2]
    delta_e = math.sqrt(max((range_ - r) ** 2 - h * h, 0.0))  # eq. (13)
    centre = cluster.ground_center
    target: FloatArray
    if next_center is not None and float(np.hypot(*(next_center - carrier))) > 0.0:
        direction = (next_center - carrier) / float(np.hypot(*(next_center - carrier)))
        along = (centre[0] - carrier[0]) * direction[0] + (centre[1] - carrier[1]) * direction[1]
        target = carrier + float(along) * direction  # foot of the perpendicular on (11)
    else:
        target = carrier
    offset = target - centre
    gap = float(np.hypot(*offset))
    if gap == 0.0:
        return centre
    step = min(delta_e, gap)
    point = centre + step * offset / gap
    limit = range_ * (1.0 + PLAN_SLACK)
    if farthest_flight(point, points) <= limit:
        return point
    low, high = 0.0, step  # bisection on Δe: the centre itself is within range
    for _ in range(60):
        middle = 0.5 * (low + high)
        if farthest_flight(centre + middle * offset / gap, points) <= limit:
            low = middle
        else:
            high = middle
    return centre + low * offset / gap


def entry_distance(
    origin: FloatArray, direction: FloatArray, length: float, points: FloatArray, range_: float
) -> float:
    """Smallest s in [0, length] from which origin + s·direction reaches every point.

    Each task's reach disc (radius sqrt(d_max² − z²) around its projection) meets
    the ray in an interval; the cluster centre's projection (s = length) lies in
    every disc, so the feasible part of the segment is [max of the entries, length].
    """
    radii_sq = np.maximum(squared_reach_radii(points[:, 2], range_), 0.0)
    rel = origin - points[:, :2]
    b = dot2(rel, direction)
    c = (rel**2).sum(axis=1) - radii_sq
    disc = np.maximum(b * b - c, 0.0)
    entries = -b - np.sqrt(disc)
    return float(min(max(float(entries.max()), 0.0), length))


@dataclass(frozen=True)
class _Pose:
    position: FloatArray
    heading: float


class Lee2016Planner:
    name: ClassVar[str] = "lee2016"
    description: ClassVar[str] = (
        "the paper's planner: bounding-sphere clusters, d_max deployment points, "
        "equal-arrival last two stops"
    )
    Params: ClassVar[type[PlannerParams]] = Lee2016Params

    def stops(self, scenario: Scenario, params: PlannerParams) -> list[Stop]:
        assert isinstance(params, Lee2016Params)
        tasks = np.asarray(scenario.task_array, dtype=float)
        range_ = scenario.uav.range
        clusters = cluster_tasks(tasks, range_, params.split)
        clusters = order_clusters(clusters, scenario.carrier.start, params.order)
        pose = _Pose(np.asarray(scenario.carrier.start, dtype=float), scenario.carrier.heading)
        adjusted = 2 if params.last_two and len(clusters) >= 2 else 1
        positions: list[FloatArray] = []
        for index, cluster in enumerate(clusters[: len(clusters) - adjusted]):
            nxt = clusters[index + 1].ground_center
            point = deployment_point(cluster, tasks[cluster.tasks], pose.position, nxt, range_)
            positions.append(point)
            pose = self._advance(scenario, pose, point)
        if adjusted == 2:
            positions.extend(self._last_two(scenario, clusters[-2], clusters[-1], pose, tasks))
        else:
            positions.append(self._last_alone(scenario, clusters[-1], pose, tasks))
        stops: list[Stop] = []
        for cluster, point in zip(clusters, positions, strict=True):
            stops.extend(self._cluster_stops(cluster, point, tasks, range_))
        return stops

    @staticmethod
    def _advance(scenario: Scenario, pose: _Pose, point: FloatArray) -> _Pose:
        carrier = scenario.carrier
        leg = carrier_leg(
            (float(pose.position[0]), float(pose.position[1])),
            (float(point[0]), float(point[1])),
            pose.heading,
            carrier.max_speed,
            carrier.acceleration,
            carrier.turn_rate,
        )
        return _Pose(point, leg.heading)

    @staticmethod
    def _cluster_stops(
        cluster: Cluster, point: FloatArray, tasks: FloatArray, range_: float
    ) -> list[Stop]:
        """The stop of a cluster, plus a stop directly below any task rounding left out.

        Tasks are listed longest flight first in every unload mode (the paper's order,
        docs/paper.md; under per_uav :func:`planners.api.make_plan` enforces it anyway).
        """
        order = longest_flight_first(cluster.tasks, flight_distances(point, tasks[cluster.tasks]))
        members = np.asarray(order, dtype=np.intp)
        position = (float(point[0]), float(point[1]))
        flights = flight_distances(point, tasks[members])
        inside = flights <= range_ * (1.0 + PLAN_SLACK)
        stops = [Stop(position, tuple(int(t) for t in members[inside]))] if inside.any() else []
        for task in members[~inside]:  # not reached in practice; never a flight beyond range
            stops.append(Stop((float(tasks[task, 0]), float(tasks[task, 1])), (int(task),)))
        return stops

    def _last_two(
        self, scenario: Scenario, first: Cluster, last: Cluster, pose: _Pose, tasks: FloatArray
    ) -> list[FloatArray]:
        """Stops of the last two clusters by the equal-arrival rule, eq. (3)–(6).

        The second-to-last stop w_1new lies Δd along the segment from the carrier
        to the first cluster's centre projection (ξ = that segment's length); the
        last stop is under the last cluster's centre (generalising "directly
        below q_2", the |z_2| climb of eq. 6). Δd solves T_first(Δd) = T_last(Δd):
        the first cluster's latest arrival equals the last one's, with the exact
        turn at w_1new (eq. 5 interpolates that angle linearly; we use the
        motion model's own turn) and the scenario's unload mode. Δd is bracketed
        in [entry, ξ], entry being where the segment first reaches every task of
        the cluster (so no flight exceeds d_max); brentq finds the root, and the
        bounds are the fallback when the difference does not change sign. Of
        the root and the bounds, the one with the smaller makespan is kept.
        """
        carrier, uav = scenario.carrier, scenario.uav
        first_points, last_points = tasks[first.tasks], tasks[last.tasks]
        final = last.ground_center
        centre = first.ground_center
        xi = float(np.hypot(*(centre - pose.position)))
        if xi == 0.0:
            return [pose.position, final]
        direction = (centre - pose.position) / xi
        low = entry_distance(pose.position, direction, xi, first_points, uav.range)

        def arrivals(delta_d: float) -> tuple[float, float]:
            w1 = pose.position + delta_d * direction
            leg = carrier_leg(
                (float(pose.position[0]), float(pose.position[1])),
                (float(w1[0]), float(w1[1])),
                pose.heading,
                carrier.max_speed,
                carrier.acceleration,
                carrier.turn_rate,
            )
            t1, depart = self._stop_times(scenario, w1, first_points, leg.duration)
            leg2 = carrier_leg(
                (float(w1[0]), float(w1[1])),
                (float(final[0]), float(final[1])),
                leg.heading,
                carrier.max_speed,
                carrier.acceleration,
                carrier.turn_rate,
            )
            t2, _ = self._stop_times(scenario, final, last_points, depart + leg2.duration)
            return t1, t2

        def difference(delta_d: float) -> float:  # eq. (6): zero when both arrive together
            t1, t2 = arrivals(delta_d)
            return t1 - t2

        candidates = [low, xi]
        g_low, g_high = difference(low), difference(xi)
        if low < xi and g_low * g_high < 0.0:
            root = float(brentq(difference, low, xi, xtol=1e-10, rtol=1e-12))
            candidates.insert(0, root)
        best = min(candidates, key=lambda d: max(arrivals(d)))
        w1 = pose.position + best * direction
        if farthest_flight(w1, first_points) > uav.range * (1.0 + PLAN_SLACK):
            w1 = centre  # rounding at the entry point: the centre always reaches every task
        return [w1, final]

    def _last_alone(
        self, scenario: Scenario, cluster: Cluster, pose: _Pose, tasks: FloatArray
    ) -> FloatArray:
        """The last stop when it is not adjusted together with another (one cluster, or
        ``last_two`` off): on the segment from the carrier to the cluster centre's
        projection, at the Δd in [entry, ξ] that minimises the stop's latest arrival
        (bounded Brent search, compared with both ends). ξ gives the paper's "directly
        below" stop; stopping earlier trades a shorter drive for longer flights."""
        carrier = scenario.carrier
        points = tasks[cluster.tasks]
        centre = cluster.ground_center
        xi = float(np.hypot(*(centre - pose.position)))
        if xi == 0.0:
            return centre
        direction = (centre - pose.position) / xi
        low = entry_distance(pose.position, direction, xi, points, scenario.uav.range)

        def latest(delta_d: float) -> float:
            w = pose.position + delta_d * direction
            leg = carrier_leg(
                (float(pose.position[0]), float(pose.position[1])),
                (float(w[0]), float(w[1])),
                pose.heading,
                carrier.max_speed,
                carrier.acceleration,
                carrier.turn_rate,
            )
            return self._stop_times(scenario, w, points, leg.duration)[0]

        candidates = [xi, low]
        if low < xi:
            found = minimize_scalar(
                latest, bounds=(low, xi), method="bounded", options={"xatol": 1e-9}
            )
            candidates.append(float(found.x))
        best = min(candidates, key=latest)
        point = pose.position + best * direction
        if farthest_flight(point, points) > scenario.uav.range * (1.0 + PLAN_SLACK):
            return centre  # rounding at the entry point: the centre reaches every task
        return point

    @staticmethod
    def _stop_times(
        scenario: Scenario, position: FloatArray, points: FloatArray, arrive: float
    ) -> tuple[float, float]:
        """(latest UAV arrival, carrier departure) at a stop reached at ``arrive``."""
        carrier, uav = scenario.carrier, scenario.uav
        flights = np.sort(flight_distances(position, points))[::-1]
        offsets = unload_offsets(
            carrier.unload, len(flights), carrier.unload_time, [1.0] * len(flights)
        )
        latest = max(arrive + o + f / uav.speed for o, f in zip(offsets, flights, strict=True))
        return latest, arrive + offsets[-1]
