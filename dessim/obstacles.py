"""Obstacles of a site and the geometry of paths around and over them.

An obstacle is a vertical prism: a simple polygon footprint (x, y in metres, either
orientation, optional holes) extruded from the ground to ``height`` metres (``inf``:
unbounded). Its ``kind`` says whom it blocks:

- ``building`` blocks the carrier, and the UAVs below its height;
- ``no_fly`` blocks the UAVs up to its height, and not the carrier;
- ``no_drive`` blocks the carrier (water, a lawn), and not the UAVs.

Obstacles may overlap; their union is what counts. A clearance c (metres) grows every
footprint a vehicle must avoid by a **mitred** polygonal offset (shapely's
``buffer(c, join_style="mitre")``, mitre limit :data:`MITRE_LIMIT`): the grown
footprint contains every point within c of the original one, and its boundary is still
a polygon, so shortest paths stay polylines. A UAV's clearance also raises each roof by
c.

**Carrier paths** (:class:`CarrierField`). The carrier drives polylines whose corners
are convex vertices of the grown union of the carrier-blocking footprints (a visibility
graph, built once per site). A leg is the polyline of least *time* under a cost given
by the caller — in dessim the rest-to-rest segment time plus the turn at each corner
(:mod:`dessim.site`) — found by Dijkstra over (vertex, arriving segment) states, so the
turn at a corner is known when it is paid. A path may touch obstacles (run along an
edge, pass through a vertex) but never enters one: a segment is free when it does not
meet the footprint eroded by :data:`TOUCH_TOLERANCE`.

**UAV flights** (:class:`FlightField`). A flight from a ground point (x, y, 0) to a task
(x, y, z) is straight if that segment enters no UAV-blocking prism (grown). Otherwise it
is the shorter of two collision-free constructions:

- *around*: the 2D shortest path around every blocking footprint near the flight (as if
  all were unbounded), climbing at a constant slope along it: length √(L² + z²), the
  exact shortest path among those whose ground track avoids every footprint (unfold
  the vertical walls);
- *over*: a shortest path in the 3D visibility graph whose nodes are the ground point,
  the task, every roof corner (at roof + clearance) and, on every roof edge, the point
  nearest to the ground point and task by unfolding; the bends of the result that lie on
  roof edges are then slid along their edges to the unfolding optimum until nothing
  moves (each move kept only if the path stays free).

Obstacles farther from the flight than the range allows are left out
(:meth:`FlightField.near`). Units: metres.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import LineString, MultiPolygon, Point, Polygon
from shapely.geometry.polygon import orient

FloatArray = npt.NDArray[np.float64]
Point2 = tuple[float, float]
Point3 = tuple[float, float, float]

#: The kinds, and whom each blocks.
CARRIER_BLOCKING = frozenset({"building", "no_drive"})
UAV_BLOCKING = frozenset({"building", "no_fly"})

#: Mitre limit of the clearance offset (in multiples of the clearance): sharper corners
#: are bevelled at that distance, which still contains the round offset.
MITRE_LIMIT = 10.0

#: How far (m) a path may graze into an obstacle and still count as touching it: the
#: footprints are eroded by this much before a path is tested against them.
TOUCH_TOLERANCE = 1e-7


class Obstacle(Protocol):
    """One prism of a site (:class:`dessim.scenario.Obstacle`): footprint vertices (m),
    holes, height (m, may be inf) and kind."""

    @property
    def polygon(self) -> tuple[Point2, ...]: ...
    @property
    def holes(self) -> tuple[tuple[Point2, ...], ...]: ...
    @property
    def height(self) -> float: ...
    @property
    def kind(self) -> str: ...


def footprint(obstacle: Obstacle) -> Polygon:
    """The obstacle's footprint as a shapely polygon."""
    return Polygon(obstacle.polygon, obstacle.holes)


def footprint_problem(
    polygon: Sequence[Sequence[float]], holes: Sequence[Sequence[Sequence[float]]]
) -> str | None:
    """Why a footprint is not a simple polygon with holes inside it (None when it is)."""
    shell = Polygon(polygon)
    if not LineString([*list(polygon), polygon[0]]).is_simple:
        return "is not simple: its edges cross"
    if shell.area <= 0.0:
        return "has no area"
    for index, hole in enumerate(holes):
        if len(hole) < 3:
            return f"hole {index} has fewer than 3 vertices"
        ring = Polygon(hole)
        if not LineString([*list(hole), hole[0]]).is_simple or ring.area <= 0.0:
            return f"hole {index} is not a simple polygon"
        if not shell.contains(ring):
            return f"hole {index} is not inside the polygon"
    whole = Polygon(polygon, holes)
    if not whole.is_valid:
        return f"is not a valid polygon with holes ({shapely.is_valid_reason(whole)})"
    return None


def grown(footprint: Polygon, clearance: float) -> Polygon | MultiPolygon:
    """The footprint grown by the clearance with a mitred offset (itself at 0)."""
    if clearance <= 0.0:
        return footprint
    return footprint.buffer(clearance, join_style="mitre", mitre_limit=MITRE_LIMIT)


def _parts(geometry: shapely.Geometry) -> list[Polygon]:
    if geometry.is_empty:
        return []
    if isinstance(geometry, Polygon):
        return [geometry]
    return [part for part in getattr(geometry, "geoms", []) if isinstance(part, Polygon)]


def convex_vertices(polygons: Sequence[Polygon]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The vertices (n, 2) at which a polygon's boundary turns towards its outside — the
    only corners a shortest path around the polygons can bend at — with each one's
    previous and next vertex on its ring (n, 2 each)."""
    corners: dict[tuple[float, float], tuple[tuple[float, float], tuple[float, float]]] = {}
    for polygon in polygons:
        oriented = orient(polygon, 1.0)  # exterior counter-clockwise, holes clockwise
        for ring in [oriented.exterior, *oriented.interiors]:
            points = np.asarray(ring.coords)[:-1]
            if len(points) < 3:
                continue
            previous, following = np.roll(points, 1, axis=0), np.roll(points, -1, axis=0)
            before, after = points - previous, following - points
            cross = before[:, 0] * after[:, 1] - before[:, 1] * after[:, 0]
            for k in np.flatnonzero(cross > 0.0).tolist():
                key = (float(points[k, 0]), float(points[k, 1]))
                corners.setdefault(key, (tuple(previous[k]), tuple(following[k])))
    nodes = np.asarray(list(corners), dtype=float).reshape(-1, 2)
    previous = np.asarray([a for a, _ in corners.values()], dtype=float).reshape(-1, 2)
    following = np.asarray([b for _, b in corners.values()], dtype=float).reshape(-1, 2)
    return nodes, previous, following


def tangent_at(
    nodes: FloatArray, previous: FloatArray, following: FloatArray, towards: FloatArray
) -> npt.NDArray[np.bool_]:
    """Whether the line from each corner towards a point leaves both of the corner's ring
    neighbours on one side (or on it): only such segments can be on a shortest path
    through the corner (a bitangent visibility graph)."""
    direction = towards - nodes
    a, b = previous - nodes, following - nodes
    first = direction[:, 0] * a[:, 1] - direction[:, 1] * a[:, 0]
    second = direction[:, 0] * b[:, 1] - direction[:, 1] * b[:, 0]
    return np.asarray(first * second >= 0.0)


class CarrierField:
    """A free space in the plane: the plane minus the union of ``footprints`` (already
    grown), with its visibility graph over their convex corners (built once)."""

    def __init__(self, footprints: Sequence[shapely.Geometry]) -> None:
        self.blocked = shapely.union_all(footprints) if footprints else Polygon()
        self.parts = _parts(self.blocked)
        eroded = [p.buffer(-TOUCH_TOLERANCE, join_style="mitre") for p in self.parts]
        self.eroded = [e for e in eroded if not e.is_empty]
        self.tree = shapely.STRtree(self.eroded)
        self.nodes, self.previous, self.following = convex_vertices(self.parts)

    @cached_property
    def adjacency(
        self,
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], FloatArray, FloatArray]:
        """The visibility graph in compressed rows: (indptr, targets, lengths, bearings)."""
        rows, columns = np.nonzero(self.visible)
        delta = self.nodes[columns] - self.nodes[rows]
        indptr = np.searchsorted(rows, np.arange(len(self.nodes) + 1)).astype(np.int64)
        return (
            indptr,
            columns.astype(np.int64),
            np.hypot(delta[:, 0], delta[:, 1]),
            np.arctan2(delta[:, 1], delta[:, 0]),
        )

    @cached_property
    def visible(self) -> npt.NDArray[np.bool_]:
        """Which corners see each other (n, n): the visibility graph, built on first use."""
        return self._visibility(self.nodes)

    def segments_free(self, starts: FloatArray, ends: FloatArray) -> npt.NDArray[np.bool_]:
        """Whether each segment starts[i]→ends[i] stays out of every obstacle's interior."""
        count = len(starts)
        free = np.ones(count, dtype=bool)
        if count == 0 or not self.eroded:
            return free
        lines = shapely.linestrings(np.stack([starts, ends], axis=1))
        hits = self.tree.query(lines, predicate="intersects")
        free[np.unique(hits[0])] = False
        return free

    def _visibility(self, nodes: FloatArray) -> npt.NDArray[np.bool_]:
        n = len(nodes)
        visible = np.zeros((n, n), dtype=bool)
        if n < 2:
            return visible
        i, j = np.triu_indices(n, 1)
        p, f = self.previous, self.following
        tangent = tangent_at(nodes[i], p[i], f[i], nodes[j]) & tangent_at(
            nodes[j], p[j], f[j], nodes[i]
        )
        i, j = i[tangent], j[tangent]
        free = self.segments_free(nodes[i], nodes[j])
        visible[i[free], j[free]] = True
        visible[j[free], i[free]] = True
        return visible

    def contains(self, point: Point2) -> bool:
        """Whether ``point`` is inside an obstacle (its boundary counts as free)."""
        if not self.eroded:
            return False
        hits = self.tree.query(Point(point), predicate="intersects")
        return len(hits) > 0

    def inside_mask(self, points: FloatArray) -> npt.NDArray[np.bool_]:
        """Per point (n, 2), whether it lies inside an obstacle."""
        inside = np.zeros(len(points), dtype=bool)
        if not self.eroded or len(points) == 0:
            return inside
        hits = self.tree.query(shapely.points(points), predicate="intersects")
        inside[np.unique(hits[0])] = True
        return inside

    def least_cost_path(
        self,
        start: Point2,
        end: Point2,
        heading: float,
        segment_cost: Callable[[FloatArray], FloatArray],
        turn_cost: Callable[[FloatArray], FloatArray],
    ) -> list[Point2] | None:
        """The polyline start → corners → end of least total cost, or None if ``end``
        cannot be reached. ``segment_cost`` maps segment lengths (m) to their costs,
        ``turn_cost`` absolute turn angles (rad) to theirs; the first segment pays the
        turn from ``heading``."""
        if start == end:
            return [start, end]
        nodes = self.nodes
        n = len(nodes)
        start_index, end_index = n, n + 1
        points = np.vstack([nodes, np.asarray([start, end], dtype=float)])
        # Visibility of start and end to every node and to each other.
        ends = np.vstack([nodes, np.asarray([end], dtype=float)])
        from_start = self.segments_free(np.broadcast_to(points[start_index], ends.shape), ends)
        to_end = self.segments_free(np.broadcast_to(points[end_index], nodes.shape), nodes)
        # Only segments tangent at their corner (the bitangent graph of _visibility).
        p, f = self.previous, self.following
        from_start[:n] &= tangent_at(nodes, p, f, np.broadcast_to(points[start_index], nodes.shape))
        to_end &= tangent_at(nodes, p, f, np.broadcast_to(points[end_index], nodes.shape))

        indptr, indices, lengths_all, bearings_all = self.adjacency
        costs_all = segment_cost(lengths_all)
        # Edges out of the start (to corners and the end) and into the end.
        start_targets = np.flatnonzero(from_start)
        start_delta = ends[start_targets] - points[start_index]
        start_lengths = np.hypot(start_delta[:, 0], start_delta[:, 1])
        start_bearings = np.arctan2(start_delta[:, 1], start_delta[:, 0])
        start_targets = np.where(start_targets == n, end_index, start_targets)
        moving = start_lengths > 0.0
        start_targets, start_lengths = start_targets[moving], start_lengths[moving]
        start_bearings = start_bearings[moving]
        end_delta = points[end_index] - nodes
        end_lengths = np.hypot(end_delta[:, 0], end_delta[:, 1])
        end_bearings = np.arctan2(end_delta[:, 1], end_delta[:, 0])
        end_costs = segment_cost(end_lengths)

        def edges(node: int) -> tuple[npt.NDArray[np.int64], FloatArray, FloatArray]:
            """(targets, segment costs, bearings) out of ``node``."""
            if node == start_index:
                return start_targets, segment_cost(start_lengths), start_bearings
            span = slice(indptr[node], indptr[node + 1])
            targets, costs, bearings = indices[span], costs_all[span], bearings_all[span]
            if to_end[node] and end_lengths[node] > 0.0:
                targets = np.append(targets, end_index)
                costs = np.append(costs, end_costs[node])
                bearings = np.append(bearings, end_bearings[node])
            return targets, costs, bearings

        best: dict[tuple[int, int], float] = {}
        previous: dict[tuple[int, int], tuple[int, int] | None] = {}
        queue: list[tuple[float, int, int, float]] = [(0.0, start_index, -1, heading)]
        best[(start_index, -1)] = 0.0
        previous[(start_index, -1)] = None
        done: set[tuple[int, int]] = set()
        while queue:
            cost, node, came_from, bearing = heapq.heappop(queue)
            state = (node, came_from)
            if state in done:
                continue
            done.add(state)
            if node == end_index:
                path: list[Point2] = []
                walk: tuple[int, int] | None = state
                while walk is not None:
                    path.append((float(points[walk[0], 0]), float(points[walk[0], 1])))
                    walk = previous[walk]
                return path[::-1]
            targets, segment_costs, bearings = edges(node)
            if len(targets) == 0:
                continue
            angles = np.abs(np.remainder(bearings - bearing + math.pi, math.tau) - math.pi)
            costs = cost + turn_cost(angles) + segment_costs
            for target, total, out in zip(
                targets.tolist(), costs.tolist(), bearings.tolist(), strict=True
            ):
                key = (target, node)
                if total < best.get(key, math.inf):
                    best[key] = total
                    previous[key] = state
                    heapq.heappush(queue, (total, target, node, out))
        return None


def carrier_field(obstacles: Sequence[Obstacle], clearance: float) -> CarrierField:
    """The carrier's free space: the plane minus its grown blocking obstacles."""
    return CarrierField(
        [grown(footprint(o), clearance) for o in obstacles if o.kind in CARRIER_BLOCKING]
    )


def path_length(points: Sequence[Sequence[float]]) -> float:
    """Length (m) of a 2D or 3D polyline."""
    array = np.asarray(points, dtype=float)
    if len(array) < 2:
        return 0.0
    return float(np.sqrt(((array[1:] - array[:-1]) ** 2).sum(axis=1)).sum())


@dataclass(frozen=True)
class _Prism:
    footprint: Polygon  # grown
    eroded: Polygon | MultiPolygon
    top: float  # roof + clearance (m), may be inf
    obstacle: int  # index in the scenario's obstacles


class FlightField:
    """The UAVs' free space: the grown UAV-blocking prisms, indexed spatially."""

    def __init__(self, obstacles: Sequence[Obstacle], clearance: float) -> None:
        prisms = []
        for number, obstacle in enumerate(obstacles):
            if obstacle.kind not in UAV_BLOCKING:
                continue
            for part in _parts(grown(footprint(obstacle), clearance)):
                eroded = part.buffer(-TOUCH_TOLERANCE, join_style="mitre")
                if not eroded.is_empty:
                    prisms.append(_Prism(part, eroded, obstacle.height + clearance, number))
        self.prisms = prisms
        self.tree = shapely.STRtree([p.eroded for p in prisms])
        self.footprints = shapely.STRtree([p.footprint for p in prisms])

    def inside(self, point: Point3) -> int | None:
        """The index of a prism containing ``point`` (below its top), or None."""
        if not self.prisms:
            return None
        for index in self.tree.query(Point(point[0], point[1]), predicate="intersects").tolist():
            if point[2] < self.prisms[index].top:
                return int(index)
        return None

    def near(self, ground: Point2, task: Point3, limit: float) -> list[int]:
        """Prisms whose footprint a flight of at most ``limit`` metres could reach: within
        the ellipse of foci ``ground`` and the task's ground point."""
        if not self.prisms:
            return []
        focus = (task[0], task[1])
        reach = LineString([ground, focus]).buffer(max(limit, 0.0) / 2.0 + 1e-9)
        candidates = self.footprints.query(reach, predicate="intersects")
        if len(candidates) == 0:
            return []
        geometries = [self.prisms[i].footprint for i in candidates.tolist()]
        d1 = shapely.distance(geometries, Point(ground))
        d2 = shapely.distance(geometries, Point(focus))
        return [
            int(i) for i, a, b in zip(candidates.tolist(), d1, d2, strict=True) if a + b <= limit
        ]

    def segment_free(self, p: Point3, q: Point3, among: Sequence[int] | None = None) -> bool:
        """Whether the 3D segment p → q enters no prism (``among``: only those)."""
        return self.blocking(p, q, among) is None

    def blocking(self, p: Point3, q: Point3, among: Sequence[int] | None = None) -> int | None:
        """The first prism the 3D segment p → q enters (``among``: of those), or None."""
        line = (
            LineString([(p[0], p[1]), (q[0], q[1])])
            if (p[0], p[1]) != (q[0], q[1])
            else Point(p[0], p[1])
        )
        candidates = self.tree.query(line, predicate="intersects").tolist()
        if among is not None:
            allowed = set(among)
            candidates = [c for c in candidates if c in allowed]
        low = min(p[2], q[2])
        for index in candidates:
            prism = self.prisms[index]
            if low >= prism.top:
                continue
            if isinstance(line, Point):
                return int(index)
            pieces = line.intersection(prism.eroded)
            for piece in _line_pieces(pieces):
                for s in (line.project(Point(c)) / line.length for c in piece.coords):
                    if p[2] + s * (q[2] - p[2]) < prism.top:
                        return int(index)
        return None

    def path(self, ground: Point2, task: Point3, limit: float) -> list[Point3] | None:
        """The shortest collision-free flight found from ``ground`` (z = 0) to ``task``
        (module docstring), or None when no path of at most ``limit`` metres exists."""
        start: Point3 = (ground[0], ground[1], 0.0)
        if self.inside(start) is not None or self.inside(task) is not None:
            return None
        if self.segment_free(start, task):
            return [start, task]
        near = self.near(ground, task, limit)
        candidates = [
            c for c in (self._around(start, task, near), self._over(start, task, near)) if c
        ]
        if not candidates:
            return None
        best = min(candidates, key=path_length)
        return best if path_length(best) <= limit * (1.0 + 1e-9) else None

    def _around(self, start: Point3, task: Point3, near: Sequence[int]) -> list[Point3] | None:
        field = CarrierField([self.prisms[i].footprint for i in near])
        if field.contains((start[0], start[1])) or field.contains((task[0], task[1])):
            return None
        track = field.least_cost_path(
            (start[0], start[1]), (task[0], task[1]), 0.0, lambda d: d, lambda a: np.zeros_like(a)
        )
        if track is None:
            return None
        total = path_length(track)
        travelled = np.concatenate(
            [[0.0], np.cumsum(np.hypot(*np.diff(np.asarray(track), axis=0).T))]
        )
        heights = task[2] * travelled / total if total > 0.0 else np.zeros(len(track))
        path = [(x, y, float(z)) for (x, y), z in zip(track, heights.tolist(), strict=True)]
        path[-1] = task
        return path

    def _over(self, start: Point3, task: Point3, near: Sequence[int]) -> list[Point3] | None:
        nodes: list[Point3] = [start, task]
        edges: list[tuple[Point3, Point3] | None] = [None, None]
        for index in near:
            prism = self.prisms[index]
            if not math.isfinite(prism.top):
                continue
            for ring in [prism.footprint.exterior, *prism.footprint.interiors]:
                coords = list(ring.coords)[:-1]
                for a, b in zip(coords, coords[1:] + coords[:1], strict=True):
                    corner = (a[0], a[1], prism.top)
                    nodes.append(corner)
                    edges.append(None)
                    edge = ((a[0], a[1], prism.top), (b[0], b[1], prism.top))
                    nodes.append(_bend(edge, start, task))
                    edges.append(edge)
        count = len(nodes)
        array = np.asarray(nodes)
        best = [math.inf] * count
        previous = [-1] * count
        best[0] = 0.0
        done = [False] * count
        queue = [(0.0, 0)]
        while queue:
            cost, node = heapq.heappop(queue)
            if done[node]:
                continue
            done[node] = True
            if node == 1:
                break
            lengths = np.sqrt(((array - array[node]) ** 2).sum(axis=1))
            for target in np.argsort(lengths).tolist():
                if done[target] or target == node:
                    continue
                total = cost + float(lengths[target])
                if total < best[target] and self.segment_free(nodes[node], nodes[target], near):
                    best[target] = total
                    previous[target] = node
                    heapq.heappush(queue, (total, target))
        if not done[1]:
            return None
        order = [1]
        while order[-1] != 0:
            order.append(previous[order[-1]])
        order.reverse()
        path = [nodes[i] for i in order]
        on_edge = [edges[i] for i in order]
        for _ in range(100):  # slide the bends along their roof edges (unfolding)
            moved = 0.0
            for k in range(1, len(path) - 1):
                roof_edge = on_edge[k]
                if roof_edge is None:
                    continue
                point = _bend(roof_edge, path[k - 1], path[k + 1])
                if (
                    point != path[k]
                    and self.segment_free(path[k - 1], point, near)
                    and self.segment_free(point, path[k + 1], near)
                ):
                    moved = max(moved, math.dist(point, path[k]))
                    path[k] = point
            if moved < 1e-12:
                break
        return path


def _bend(edge: tuple[Point3, Point3], p: Point3, q: Point3) -> Point3:
    """The point x of the segment ``edge`` minimising |p − x| + |x − q| (unfolding the
    plane of p and the edge's line onto that of q: the bend divides the edge's
    projections of p and q in the ratio of their distances to the line)."""
    a, b = np.asarray(edge[0]), np.asarray(edge[1])
    span = float(np.linalg.norm(b - a))
    if span == 0.0:
        return edge[0]
    unit = (b - a) / span
    tp, tq = float((np.asarray(p) - a) @ unit), float((np.asarray(q) - a) @ unit)
    rp = float(np.linalg.norm(np.asarray(p) - a - tp * unit))
    rq = float(np.linalg.norm(np.asarray(q) - a - tq * unit))
    s = tp if rp + rq == 0.0 else tp + (tq - tp) * rp / (rp + rq)
    s = min(max(s, 0.0), span)
    point = a + s * unit
    return (float(point[0]), float(point[1]), float(point[2]))


def _line_pieces(geometry: shapely.Geometry) -> list[LineString]:
    if geometry.is_empty:
        return []
    if isinstance(geometry, LineString):
        return [geometry]
    if isinstance(geometry, Point):  # touches at one point only
        return []
    pieces: list[LineString] = []
    for part in getattr(geometry, "geoms", []):
        pieces.extend(_line_pieces(part))
    return pieces


def _ring(count: int) -> FloatArray:
    angles = np.linspace(0.0, math.tau, count, endpoint=False)
    return np.stack([np.cos(angles), np.sin(angles)], axis=1)


def free_component(carrier: CarrierField, start: Point2, span: float) -> Polygon:
    """The part of the carrier's free space, within the square of half-side ``span`` (m)
    around the origin, that its start lies in (prepared for fast point tests)."""
    box = shapely.box(-span - 1.0, -span - 1.0, span + 1.0, span + 1.0)
    free = box.difference(carrier.blocked) if carrier.parts else box
    component = next(
        (part for part in _parts(free) if part.intersects(Point(start).buffer(1e-6))), box
    )
    shapely.prepare(component)
    return component


def reach_witness(
    carrier: CarrierField,
    flights: FlightField,
    component: Polygon,
    task: Point3,
    range_: float,
) -> tuple[Point2 | None, int | None]:
    """A ground point in ``component`` from which a UAV flies to ``task`` within
    ``range_`` (m), nearest first among the candidates of :func:`task_problems`, or None;
    and the first prism that blocked a straight flight (None if none did)."""
    reach = math.sqrt(max(range_ * range_ - task[2] * task[2], 0.0))
    centre = np.asarray(task[:2], dtype=float)
    points = [centre[None, :]]
    points += [centre + fraction * reach * _ring(48) for fraction in (0.3, 0.6, 0.9, 0.999)]
    if len(carrier.nodes):
        near = np.hypot(*(carrier.nodes - centre).T) <= reach
        points.append(carrier.nodes[near])
    candidates = np.vstack(points)
    keep = shapely.intersects_xy(component, candidates[:, 0], candidates[:, 1])
    if carrier.eroded:
        keep &= ~carrier.inside_mask(candidates)
    candidates = candidates[keep]
    lengths = np.sqrt(((candidates - centre) ** 2).sum(axis=1) + task[2] ** 2)
    order = np.argsort(lengths, kind="stable")
    candidates, lengths = candidates[order], lengths[order]
    blocker: int | None = None
    for (x, y), length in zip(candidates.tolist(), lengths.tolist(), strict=True):
        if length > range_:
            break
        hit = flights.blocking((x, y, 0.0), task)
        if hit is None:
            return (x, y), None
        blocker = hit if blocker is None else blocker
    for x, y in candidates[:8].tolist():
        if flights.path((x, y), task, range_) is not None:
            return (x, y), blocker
    return None, blocker


def task_problems(
    obstacles: Sequence[Obstacle],
    carrier_clearance: float,
    uav_clearance: float,
    start: Point2,
    tasks: Sequence[Point3],
    range_: float,
) -> tuple[list[str | int], str] | None:
    """The first problem of a site, as (field path, message), or None: the carrier's start
    inside an obstacle that blocks it, a task inside a UAV-blocking obstacle, or a task
    that no UAV reaches within ``range_`` from any point the carrier can drive to.

    Whether a task is reachable is decided on witnesses: its ground point, rings of
    points at 0.3, 0.6, 0.9 and 0.999 of its reach radius (48 bearings each) and the
    carrier's corners within reach, kept when they lie in the carrier's free space
    connected to its start; a straight clear flight of at most ``range_`` from one of
    them, or a path (:meth:`FlightField.path`) from one of the 8 nearest, is a witness.
    """
    carrier = carrier_field(obstacles, carrier_clearance)
    if carrier.contains(start):
        return ["carrier", "start"], (
            f"the carrier starts at {list(start)}, inside an obstacle it cannot drive through"
        )
    flights = FlightField(obstacles, uav_clearance)
    task_array = np.asarray(tasks, dtype=float).reshape(-1, 3)
    for index, task in enumerate(tasks):
        inside = flights.inside(task)
        if inside is not None:
            number = flights.prisms[inside].obstacle
            return ["tasks", index], (
                f"task {index} {list(task)} is inside obstacle {number} "
                f"({obstacles[number].kind}, {obstacles[number].height} m high)"
            )
    span = float(np.abs(task_array[:, :2]).max()) + abs(start[0]) + abs(start[1]) + range_
    component = free_component(carrier, start, span)
    for index, task in enumerate(tasks):
        witness, blocker = reach_witness(carrier, flights, component, task, range_)
        if witness is None:
            if blocker is None:
                return ["tasks", index], (
                    f"task {index} {list(task)} is reachable from no point the carrier can "
                    f"drive to within the range {range_} m"
                )
            number = flights.prisms[blocker].obstacle
            return ["tasks", index], (
                f"task {index} {list(task)} is reachable from no point the carrier can drive "
                f"to within the range {range_} m: obstacle {number} "
                f"({obstacles[number].kind}, {obstacles[number].height} m high) is in the way"
            )
    return None
