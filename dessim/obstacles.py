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
are convex vertices of the grown union of the carrier-blocking footprints: a reduced
visibility graph (only segments tangent at both corners), built once per site with
vectorised tests (:meth:`CarrierField._visibility`). A leg is the polyline of least
*time* under a cost given by the caller — in dessim the rest-to-rest segment time plus
the turn at each corner (:mod:`dessim.site`) — found by A* over (vertex, arriving
segment) states, so the turn at a corner is known when it is paid
(:meth:`CarrierField.least_cost_path`). A path may touch obstacles (run along an edge,
pass through a vertex) but never enters one: a segment is free when it does not meet
the footprint eroded by :data:`TOUCH_TOLERANCE`.

**UAV flights** (:class:`FlightField`). A flight from a ground point (x, y, 0) to a task
(x, y, z) is straight if that segment enters no UAV-blocking prism (grown). Otherwise it
is the shorter of two collision-free constructions:

- *around*: the 2D shortest path around every blocking footprint (as if all were
  unbounded; one graph per site), climbing at a constant slope along it: length √(L² + z²), the
  exact shortest path among those whose ground track avoids every footprint (unfold
  the vertical walls);
- *over*: a shortest path in the 3D visibility graph whose nodes are the ground point,
  the task, every roof corner (at roof + clearance) and, on every roof edge, the point
  nearest to the ground point and task by unfolding; the bends of the result that lie on
  roof edges are then slid along their edges to the unfolding optimum until nothing
  moves (each move kept only if the path stays free).

Obstacles farther from the flight than the range allows are left out of *over*
(:meth:`FlightField.near`); *around* needs no such cut, since a track short enough to
fly stays inside that ellipse. A segment enters a prism when its part below the top
meets the eroded footprint (:meth:`FlightField.hits`, vectorised). Units: metres.
"""

from __future__ import annotations

import heapq
import itertools
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np
import numpy.typing as npt
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import LineString, MultiPolygon, Point, Polygon
from shapely.geometry.polygon import orient

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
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


#: Rows of the corner-to-corner tangency matrix computed at once (memory: 8·n bytes each).
TANGENT_BLOCK = 256
#: Segments tested against the obstacles in one vectorised call.
SEGMENT_BLOCK = 200_000

#: About how many cells the raster of :func:`_raster` has (it costs a byte each).
RASTER_CELLS = 1_000_000
#: Sample counts of the raster's rounds in :meth:`CarrierField._visibility`.
RASTER_SAMPLES = (8, 32, 128)

#: The first ellipse of a leg query's start segments exceeds the straight distance by
#: this share of it or by ELLIPSE_MARGIN metres, whichever is more (then the excess
#: doubles).
ELLIPSE_EXCESS = 0.05
ELLIPSE_MARGIN = 100.0
#: The start's segments are tested this many at a time (in the order of their keys).
START_CHUNK = 8

#: Marks the query's start and end among a leg query's states.
_START, _END = -1, -2


def _interior(parts: Sequence[Polygon]) -> shapely.Geometry:
    """One prepared geometry of the (disjoint) eroded parts: a segment meets it exactly
    when it meets one of them, tested in one vectorised call."""
    pieces = [piece for part in parts for piece in _parts(part)]
    interior = shapely.multipolygons(pieces) if pieces else Polygon()
    shapely.prepare(interior)
    return interior


@dataclass(frozen=True)
class _Raster:
    """Square cells (``size`` m, from corner ``x0``, ``y0``) lying wholly inside the
    obstacles: a segment with a point in one of them surely enters an obstacle."""

    x0: float
    y0: float
    size: float
    inside: npt.NDArray[np.bool_]  # (rows, columns)

    def blocked(self, starts: FloatArray, ends: FloatArray, samples: int) -> npt.NDArray[np.bool_]:
        """Whether one of ``samples`` evenly spread points of each segment lies in an
        inside cell (False says nothing)."""
        rows, columns = self.inside.shape
        s = (np.arange(samples) + 0.5) / samples
        x = starts[:, 0, None] + s[None, :] * (ends[:, 0] - starts[:, 0])[:, None]
        y = starts[:, 1, None] + s[None, :] * (ends[:, 1] - starts[:, 1])[:, None]
        i = np.floor((y - self.y0) / self.size).astype(np.int64)
        j = np.floor((x - self.x0) / self.size).astype(np.int64)
        valid = (i >= 0) & (i < rows) & (j >= 0) & (j < columns)
        hit = np.zeros(i.shape, dtype=bool)
        hit[valid] = self.inside[i[valid], j[valid]]
        return np.asarray(hit.any(axis=1))


def _raster(parts: Sequence[Polygon], cells: int = RASTER_CELLS) -> _Raster | None:
    """The cells wholly inside ``parts`` on a grid of about ``cells`` cells over their
    bounds: a cell's centre inside by the even-odd count of ring crossings along its row,
    and every cell that a ring may touch left out (each ring sampled every half cell and
    the cells around each sample dropped)."""
    rings = [np.asarray(r.coords)[:, :2] for p in parts for r in [p.exterior, *p.interiors]]
    if not rings:
        return None
    points = np.vstack(rings)
    x0, y0 = points.min(axis=0)
    x1, y1 = points.max(axis=0)
    size = max(math.sqrt(max((x1 - x0) * (y1 - y0), 1e-12) / cells), 1e-9)
    rows, columns = int((y1 - y0) / size) + 2, int((x1 - x0) / size) + 2
    a = np.vstack([ring[:-1] for ring in rings])
    b = np.vstack([ring[1:] for ring in rings])
    # Crossings of each edge with the rows' centre lines y0 + (r + 0.5)·size.
    low, high = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    first = np.ceil((low - y0) / size - 0.5).astype(np.int64)
    last = np.ceil((high - y0) / size - 0.5).astype(np.int64) - 1  # half-open in y
    count = np.maximum(last - first + 1, 0)
    edge = np.repeat(np.arange(len(a)), count)
    row = first[edge] + np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    yc = y0 + (row + 0.5) * size
    ea, eb = a[edge], b[edge]
    xc = ea[:, 0] + (yc - ea[:, 1]) * (eb[:, 0] - ea[:, 0]) / (eb[:, 1] - ea[:, 1])
    column = np.clip(np.ceil((xc - x0) / size - 0.5).astype(np.int64), 0, columns)
    toggles = np.zeros((rows, columns + 1), dtype=np.int64)
    np.add.at(toggles, (row, column), 1)
    inside = (np.cumsum(toggles, axis=1)[:, :columns] % 2).astype(bool)
    # Drop every cell a ring may touch.
    length = np.hypot(*(b - a).T)
    steps = np.maximum(np.ceil(length / (0.5 * size)).astype(np.int64), 1)
    edge = np.repeat(np.arange(len(a)), steps + 1)
    k = np.arange(int((steps + 1).sum())) - np.repeat(np.cumsum(steps + 1) - (steps + 1), steps + 1)
    t = k / steps[edge]
    sample = a[edge] + t[:, None] * (b[edge] - a[edge])
    i = np.floor((sample[:, 1] - y0) / size).astype(np.int64)
    j = np.floor((sample[:, 0] - x0) / size).astype(np.int64)
    touched = np.zeros((rows + 2, columns + 2), dtype=bool)
    for di in (0, 1, 2):
        for dj in (0, 1, 2):
            touched[np.clip(i + di, 0, rows + 1), np.clip(j + dj, 0, columns + 1)] = True
    inside &= ~touched[1:-1, 1:-1]
    return _Raster(float(x0), float(y0), float(size), inside)


class CarrierField:
    """A free space in the plane: the plane minus the union of ``footprints`` (already
    grown), with its visibility graph over their convex corners (built once, on first
    use, by :meth:`_visibility`)."""

    def __init__(self, footprints: Sequence[shapely.Geometry]) -> None:
        self.blocked = shapely.union_all(footprints) if footprints else Polygon()
        self.parts = _parts(self.blocked)
        eroded = [p.buffer(-TOUCH_TOLERANCE, join_style="mitre") for p in self.parts]
        self.eroded = [e for e in eroded if not e.is_empty]
        self.interior = _interior(self.eroded)
        self.nodes, self.previous, self.following = convex_vertices(self.parts)
        self._edge_costs: dict[SegmentCost, FloatArray] = {}
        self._lists: dict[SegmentCost, list[tuple[list[int], list[float], list[float]]]] = {}
        self._move_cache: dict[
            tuple[SegmentCost, float],
            dict[tuple[int, int], list[tuple[int, float, float, float]]],
        ] = {}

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
        for first in range(0, count, SEGMENT_BLOCK):
            span = slice(first, first + SEGMENT_BLOCK)
            lines = shapely.linestrings(np.stack([starts[span], ends[span]], axis=1))
            free[span] = ~shapely.intersects(self.interior, lines)
        return free

    def segment_free(self, start: Point2, end: Point2) -> bool:
        """Whether the segment start → end stays out of every obstacle's interior."""
        if not self.eroded:
            return True
        return not bool(shapely.intersects(self.interior, shapely.linestrings([start, end])))

    def _tangency(self) -> npt.NDArray[np.bool_]:
        """T[i, j]: whether the line from corner i towards corner j is tangent at i
        (:func:`tangent_at`, the same arithmetic), in blocks of rows."""
        nodes, n = self.nodes, len(self.nodes)
        x, y = nodes[:, 0], nodes[:, 1]
        a, b = self.previous - nodes, self.following - nodes
        tangent = np.empty((n, n), dtype=bool)
        for first in range(0, n, TANGENT_BLOCK):
            rows = slice(first, first + TANGENT_BLOCK)
            dx = x[None, :] - x[rows, None]
            dy = y[None, :] - y[rows, None]
            one = dx * a[rows, 1, None] - dy * a[rows, 0, None]
            two = dx * b[rows, 1, None] - dy * b[rows, 0, None]
            tangent[rows] = one * two >= 0.0
        return tangent

    def _visibility(self, nodes: FloatArray) -> npt.NDArray[np.bool_]:
        """The reduced visibility graph: pairs of corners whose segment is tangent at both
        ends (the only ones a shortest or least-time path bends on) and enters no obstacle,
        tested in vectorised blocks against the prepared union of the eroded parts."""
        n = len(nodes)
        visible = np.zeros((n, n), dtype=bool)
        if n < 2:
            return visible
        tangent = self._tangency()
        tangent &= tangent.T
        i, j = np.nonzero(np.triu(tangent, 1))
        i, j = self._unsure(i, j, nodes[i], nodes[j])
        free = self.segments_free(nodes[i], nodes[j])
        visible[i[free], j[free]] = True
        visible[j[free], i[free]] = True
        return visible

    def _unsure(
        self, i: IntArray, j: IntArray, starts: FloatArray, ends: FloatArray
    ) -> tuple[IntArray, IntArray]:
        """The (i, j) of the segments starts → ends that the raster of cells wholly
        inside the obstacles (:func:`_raster`) does not prove blocked, in rounds of
        :data:`RASTER_SAMPLES` samples per segment (vectorised blocks)."""
        raster = _raster(self.eroded)
        if raster is None:
            return i, j
        for samples in RASTER_SAMPLES:
            maybe = np.ones(len(i), dtype=bool)
            for first in range(0, len(i), SEGMENT_BLOCK // samples):
                span = slice(first, first + SEGMENT_BLOCK // samples)
                maybe[span] = ~raster.blocked(starts[span], ends[span], samples)
            i, j, starts, ends = i[maybe], j[maybe], starts[maybe], ends[maybe]
        return i, j

    def contains(self, point: Point2) -> bool:
        """Whether ``point`` is inside an obstacle (its boundary counts as free)."""
        if not self.eroded:
            return False
        return bool(shapely.intersects_xy(self.interior, point[0], point[1]))

    def inside_mask(self, points: FloatArray) -> npt.NDArray[np.bool_]:
        """Per point (n, 2), whether it lies inside an obstacle."""
        if not self.eroded or len(points) == 0:
            return np.zeros(len(points), dtype=bool)
        return np.asarray(shapely.intersects_xy(self.interior, points[:, 0], points[:, 1]))

    def edge_costs(self, cost: SegmentCost) -> FloatArray:
        """The cost of every edge of the visibility graph, computed once per cost object
        (keep the object to reuse them)."""
        costs = self._edge_costs.get(cost)
        if costs is None:
            costs = cost.many(self.adjacency[2])
            self._edge_costs[cost] = costs
        return costs

    @cached_property
    def _index(self) -> cKDTree:
        """The corners in a k-d tree (the start's candidate corners, ellipse by ellipse)."""
        return cKDTree(self.nodes)

    @cached_property
    def _bounds(self) -> tuple[FloatArray, FloatArray]:
        """The corners' lower-left and upper-right bounds."""
        return self.nodes.min(axis=0), self.nodes.max(axis=0)

    @cached_property
    def _corner_lists(self) -> tuple[list[float], ...]:
        """x, y of each corner and of its previous and next ring vertex, as lists."""
        return (
            self.nodes[:, 0].tolist(),
            self.nodes[:, 1].tolist(),
            self.previous[:, 0].tolist(),
            self.previous[:, 1].tolist(),
            self.following[:, 0].tolist(),
            self.following[:, 1].tolist(),
        )

    def least_cost_path(
        self,
        start: Point2,
        end: Point2,
        heading: float,
        cost: SegmentCost,
        turn_rate: float,
    ) -> list[Point2] | None:
        """The polyline start → corners → end of least total cost, or None if ``end``
        cannot be reached. ``cost`` prices a segment by its length (m); it must be
        increasing, zero at zero and subadditive (a rest-to-rest drive time is). A turn
        through an angle θ costs θ / ``turn_rate`` (rad/s; inf: nothing); the first
        segment pays the turn from ``heading``.

        Then the straight segment, when it is free, costs least of all (a polyline is no
        shorter and turns no less), and from a corner v entered with bearing b the rest
        costs at least ``cost(|v − end|)`` plus the turn from b to the bearing of
        v → end (a polyline whose headings stay within a smaller arc cannot move in a
        direction outside it). The search is A* over (corner, arriving segment) states
        with that consistent bound, so it returns a path of the same least cost as
        Dijkstra would. Its first segments are to the corners tangent to the start,
        taken ellipse by ellipse (a corner v with |start − v| + |v − end| > D costs at
        least cost(D)); they and the segments into the end are tested only when the
        search takes them (each one's exact cost is known before its test). A state
        is dropped when its corner was already left at a cost g with a bearing b such
        that g plus the turn from b to the state's bearing is no more than its cost
        (whatever it goes on to, that one reaches for no more: turns obey the triangle
        inequality). A state's moves along the graph are computed once per field and
        cost."""
        if start == end:
            return [start, end]
        if self.segment_free(start, end):
            return [start, end]
        nodes = self.nodes
        if len(nodes) == 0:
            return None
        rate = float(turn_rate)
        turning = not math.isinf(rate)
        xs, ys, pxs, pys, fxs, fys = self._corner_lists
        (sx, sy), (ex, ey) = start, end
        one = cost.one
        ends: dict[int, tuple[float, float, bool]] = {}

        def toward_end(v: int) -> tuple[float, float, bool]:
            """(cost of the segment v → end, its bearing, whether it is tangent at v)."""
            found = ends.get(v)
            if found is None:
                x, y = xs[v], ys[v]
                dx, dy = ex - x, ey - y
                ax, ay, bx, by = pxs[v] - x, pys[v] - y, fxs[v] - x, fys[v] - y
                length = math.hypot(dx, dy)
                tangent = (dx * ay - dy * ax) * (dx * by - dy * bx) >= 0.0
                found = (one(length), math.atan2(dy, dx), tangent and length > 0.0)
                ends[v] = found
            return found

        # The start's segments, generated ellipse by ellipse: each batch sorted by its
        # A* keys, the batches merged through a heap of their heads.
        origin, goal = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
        middle = (origin + goal) / 2.0
        direct = math.hypot(ex - sx, ey - sy)
        low, high = self._bounds
        farthest = float(np.hypot(*np.maximum(np.abs(high - middle), np.abs(low - middle))))
        excess = max(ELLIPSE_EXCESS * direct, ELLIPSE_MARGIN)
        reached = -math.inf  # the ellipse already generated
        frontier = -math.inf  # cost below which no ungenerated start segment lies
        exhausted = False
        batches: list[tuple[list[float], list[float], list[int], list[float]]] = []
        cursors: list[int] = []
        heads: list[tuple[float, int]] = []
        leaves: dict[int, bool] = {}  # whether the start's segment to a corner is free

        def generate(size: float) -> None:
            found = np.asarray(self._index.query_ball_point(middle, size / 2.0 + 1e-9), dtype=int)
            if len(found) == 0:
                return
            corners = nodes[found]
            delta = corners - origin
            lengths = np.hypot(delta[:, 0], delta[:, 1])
            ahead = goal - corners
            away = np.hypot(ahead[:, 0], ahead[:, 1])
            total = lengths + away
            keep = (total <= size) & (total > reached) & (lengths > 0.0)
            keep &= tangent_at(
                corners,
                self.previous[found],
                self.following[found],
                np.broadcast_to(origin, corners.shape),
            )
            found, delta, lengths = found[keep], delta[keep], lengths[keep]
            ahead, away = ahead[keep], away[keep]
            bearings = np.arctan2(delta[:, 1], delta[:, 0])
            turns = np.abs(np.remainder(bearings - heading + math.pi, math.tau) - math.pi)
            costs = 0.0 + (turns / rate if turning else np.zeros_like(turns))
            costs = costs + cost.many(lengths)
            keys = costs + cost.many(away)
            if turning:  # and the turn towards the end (the bound of _estimate)
                aim = np.arctan2(ahead[:, 1], ahead[:, 0]) - bearings
                keys = keys + np.abs(np.remainder(aim + math.pi, math.tau) - math.pi) / rate
            order = np.argsort(keys, kind="stable")
            if len(order) == 0:
                return
            batches.append(
                (
                    keys[order].tolist(),
                    costs[order].tolist(),
                    found[order].tolist(),
                    bearings[order].tolist(),
                )
            )
            cursors.append(0)
            heapq.heappush(heads, (float(keys[order[0]]), len(batches) - 1))

        def leaves_freely(batch: int, k: int) -> bool:
            """Whether the start's segment to the batch's k-th corner is free (tested
            with the next untested ones of the batch, :data:`START_CHUNK` at a time)."""
            corners = batches[batch][2]
            node = corners[k]
            if node not in leaves:
                chunk = [v for v in corners[k : k + START_CHUNK] if v not in leaves]
                free = self.segments_free(np.broadcast_to(origin, (len(chunk), 2)), nodes[chunk])
                leaves.update(zip(chunk, free.tolist(), strict=True))
            return leaves[node]

        moves = self._moves_of(cost, rate)
        end_free: dict[int, bool] = {}
        best: dict[tuple[int, int], float] = {}
        parent: dict[tuple[int, int], tuple[int, int]] = {}
        done: set[tuple[int, int]] = set()
        expanded: dict[int, list[tuple[float, float]]] = {}  # per corner: (cost, bearing)
        queue: list[tuple[float, float, int, int, float]] = []
        while True:
            first = queue[0][0] if queue else math.inf
            second = heads[0][0] if heads else math.inf
            if not exhausted and min(first, second) >= frontier:
                size = direct + excess
                generate(size)
                reached, excess = size, 2.0 * excess
                exhausted = size / 2.0 >= farthest
                frontier = math.inf if exhausted else one(size) * (1.0 - 1e-12)
                continue
            if second <= first and heads:
                _, batch = heapq.heappop(heads)
                keys, costs, corners, bearings = batches[batch]
                k = cursors[batch]
                cursors[batch] = k + 1
                if k + 1 < len(keys):
                    heapq.heappush(heads, (keys[k + 1], batch))
                node, cost_so_far, bearing = corners[k], costs[k], bearings[k]
                came_from = _START
                if not leaves_freely(batch, k):
                    continue
            elif queue:
                _, cost_so_far, node, came_from, bearing = heapq.heappop(queue)
                if (node, came_from) in done:
                    continue
                if node == _END:
                    if came_from not in end_free:
                        end_free[came_from] = self.segment_free((xs[came_from], ys[came_from]), end)
                    if not end_free[came_from]:
                        continue
                    path = [end]
                    walk = (node, came_from)
                    while walk[1] != _START:
                        walk = parent[walk]
                        path.append((xs[walk[0]], ys[walk[0]]))
                    path.append(start)
                    return path[::-1]
            else:
                return None
            state = (node, came_from)
            done.add(state)
            # A corner already left at cost g with bearing b makes this state useless
            # when g plus the turn from b to this bearing costs no more: whatever this
            # state goes on to, that one reaches for no more.
            left = expanded.setdefault(node, [])
            if left and _dominated(left, cost_so_far, bearing, rate, turning):
                continue
            left.append((cost_so_far, bearing))
            cached = moves.get(state) if came_from != _START else None
            if cached is None:
                options = self._moves(node, bearing, cost, rate)
                if came_from != _START:
                    moves[state] = options
            else:
                options = cached
            for target, turn, segment, out in options:
                total = cost_so_far + turn + segment
                key = (target, node)
                if total >= best.get(key, math.inf):
                    continue
                there = expanded.get(target)
                if there and _dominated(there, total, out, rate, turning):
                    continue
                best[key] = total
                parent[key] = state
                toward = ends.get(target) or toward_end(target)
                estimate = total + toward[0]
                if turning:
                    estimate += abs((toward[1] - out + math.pi) % math.tau - math.pi) / rate
                heapq.heappush(queue, (estimate, total, target, node, out))
            end_cost, out, tangent = toward_end(node)
            if tangent and end_free.get(node, True):
                angle = abs((out - bearing + math.pi) % math.tau - math.pi)
                total = cost_so_far + (angle / rate if turning else 0.0) + end_cost
                key = (_END, node)
                if total < best.get(key, math.inf):
                    best[key] = total
                    parent[key] = state
                    heapq.heappush(queue, (total, total, _END, node, out))

    def _moves_of(
        self, cost: SegmentCost, rate: float
    ) -> dict[tuple[int, int], list[tuple[int, float, float, float]]]:
        """The cache of :meth:`_moves` for one cost (per arriving state)."""
        return self._move_cache.setdefault((cost, rate), {})

    def _moves(
        self,
        node: int,
        bearing: float,
        cost: SegmentCost,
        rate: float,
    ) -> list[tuple[int, float, float, float]]:
        """(target, turn cost, segment cost, bearing) of every graph edge out of ``node``
        for a carrier arriving with ``bearing``."""
        targets, costs, bearings = self._edge_lists(cost)[node]
        if math.isinf(rate):
            turns = [0.0] * len(bearings)
        else:
            turns = [abs((b - bearing + math.pi) % math.tau - math.pi) / rate for b in bearings]
        return list(zip(targets, turns, costs, bearings, strict=True))

    def _edge_lists(self, cost: SegmentCost) -> list[tuple[list[int], list[float], list[float]]]:
        """Per corner, its graph edges' targets, costs and bearings as lists (once per
        cost)."""
        lists = self._lists.get(cost)
        if lists is None:
            indptr, indices, _, bearings_all = self.adjacency
            costs_all = self.edge_costs(cost)
            bounds = indptr.tolist()
            targets, costs, bearings = indices.tolist(), costs_all.tolist(), bearings_all.tolist()
            lists = [
                (targets[a:b], costs[a:b], bearings[a:b]) for a, b in itertools.pairwise(bounds)
            ]
            self._lists[cost] = lists
        return lists


def _dominated(
    left: list[tuple[float, float]], cost: float, bearing: float, rate: float, turning: bool
) -> bool:
    """Whether a corner already left at some (cost g, bearing b) makes arriving there at
    ``cost`` with ``bearing`` useless: g plus the turn from b to ``bearing`` is no more."""
    for g, b in left:
        extra = abs((bearing - b + math.pi) % math.tau - math.pi) / rate if turning else 0.0
        if g + extra <= cost:
            return True
    return False


def _estimate(
    toward: tuple[float, float, bool], bearing: float, rate: float, turning: bool
) -> float:
    """The A* bound from a corner entered with ``bearing``: the straight segment's cost
    to the end and the turn towards it."""
    if not turning:
        return toward[0]
    return toward[0] + abs((toward[1] - bearing + math.pi) % math.tau - math.pi) / rate


class SegmentCost(Protocol):
    """The cost of a straight segment by its length (m): increasing, zero at zero and
    subadditive; ``many`` over an array and ``one`` for a float, to the same bits."""

    def many(self, lengths: FloatArray) -> FloatArray: ...
    def one(self, length: float) -> float: ...


class LengthCost:
    """A segment costs its length (a UAV's ground track)."""

    def many(self, lengths: FloatArray) -> FloatArray:
        return lengths

    def one(self, length: float) -> float:
        return length


#: The one :class:`LengthCost` (its edge costs are cached by identity).
LENGTH = LengthCost()


_FIELDS: dict[tuple[int, float], tuple[Sequence[Obstacle], CarrierField]] = {}
_FIELDS_LOCK = threading.Lock()
#: How many carrier fields :func:`carrier_field` keeps built.
FIELD_CACHE_SIZE = 8


def carrier_field(obstacles: Sequence[Obstacle], clearance: float) -> CarrierField:
    """The carrier's free space: the plane minus its grown blocking obstacles. Built once
    per obstacle list and clearance (the validation, and a planner's margin-reduced copy
    of a scenario, share its visibility graph; the entry holds the list, so its id
    cannot be reused while the entry lives)."""
    key = (id(obstacles), float(clearance))
    entry = _FIELDS.get(key)
    if entry is not None and entry[0] is obstacles:
        return entry[1]
    field = CarrierField(
        [grown(footprint(o), clearance) for o in obstacles if o.kind in CARRIER_BLOCKING]
    )
    with _FIELDS_LOCK:
        while len(_FIELDS) >= FIELD_CACHE_SIZE:
            del _FIELDS[next(iter(_FIELDS))]
        _FIELDS[key] = (obstacles, field)
    return field


def forget_fields() -> None:
    """Empty :func:`carrier_field`'s cache (benchmarks time a fresh build)."""
    with _FIELDS_LOCK:
        _FIELDS.clear()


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
        self.tops = np.asarray([p.top for p in prisms], dtype=float)
        self._eroded = np.asarray([p.eroded for p in prisms], dtype=object)
        shapely.prepare(self._eroded)

    @cached_property
    def ground(self) -> CarrierField:
        """Every prism's footprint as if unbounded: the plane of the *around* flights."""
        return CarrierField([p.footprint for p in self.prisms])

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

    def hits(
        self, starts: FloatArray, ends: FloatArray, among: Sequence[int] | None = None
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """Every (segment, prism) pair, segment i from starts[i] to ends[i] (k, 3 each),
        where the segment enters the prism (``among``: of those): where its part below
        the prism's top meets the eroded footprint. In the order of the segments, and for
        one segment in the spatial index's order."""
        empty = np.zeros(0, dtype=np.int64)
        if not self.prisms or len(starts) == 0:
            return empty, empty
        flat = np.all(starts[:, :2] == ends[:, :2], axis=1)
        shapes = shapely.linestrings(np.stack([starts[:, :2], ends[:, :2]], axis=1))
        if flat.any():
            shapes[flat] = shapely.points(starts[flat, :2])
        segment, prism = self.tree.query(shapes)
        if among is not None:
            allowed = np.zeros(len(self.prisms), dtype=bool)
            allowed[np.asarray(among, dtype=np.int64)] = True
            keep = allowed[prism]
            segment, prism = segment[keep], prism[keep]
        z0, z1 = starts[segment, 2], ends[segment, 2]
        top = self.tops[prism]
        keep = np.minimum(z0, z1) < top
        segment, prism, z0, z1, top = segment[keep], prism[keep], z0[keep], z1[keep], top[keep]
        # The part below the top: all of it, or up to (from) where it crosses the top.
        a, b = starts[segment, :2].copy(), ends[segment, :2].copy()
        rising, falling = z1 >= top, z0 >= top
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            s = (top - z0) / (z1 - z0)
            a_end = a + s[:, None] * (b - a)
        cut_b = rising & ~flat[segment]
        cut_a = falling & ~flat[segment]
        b_new = np.where(cut_b[:, None], a_end, b)
        a_new = np.where(cut_a[:, None], a_end, a)
        pieces = shapely.linestrings(np.stack([a_new, b_new], axis=1))
        point_like = flat[segment] | np.all(a_new == b_new, axis=1)
        if point_like.any():
            pieces[point_like] = shapely.points(a_new[point_like])
        entered = shapely.intersects(self._eroded[prism], pieces)
        return segment[entered], prism[entered]

    def segments_free(
        self, starts: FloatArray, ends: FloatArray, among: Sequence[int] | None = None
    ) -> npt.NDArray[np.bool_]:
        """Per 3D segment (k, 3 each), whether it enters no prism (``among``: of those)."""
        free = np.ones(len(starts), dtype=bool)
        free[self.hits(starts, ends, among)[0]] = False
        return free

    def segment_free(self, p: Point3, q: Point3, among: Sequence[int] | None = None) -> bool:
        """Whether the 3D segment p → q enters no prism (``among``: only those)."""
        return self.blocking(p, q, among) is None

    def blocking(self, p: Point3, q: Point3, among: Sequence[int] | None = None) -> int | None:
        """The first prism the 3D segment p → q enters (``among``: of those), or None."""
        entered = self.hits(np.asarray([p], dtype=float), np.asarray([q], dtype=float), among)[1]
        return int(entered[0]) if len(entered) else None

    def path(self, ground: Point2, task: Point3, limit: float) -> list[Point3] | None:
        """The shortest collision-free flight found from ``ground`` (z = 0) to ``task``
        (module docstring), or None when no path of at most ``limit`` metres exists."""
        start: Point3 = (ground[0], ground[1], 0.0)
        if self.inside(start) is not None or self.inside(task) is not None:
            return None
        if self.segment_free(start, task):
            return [start, task]
        near = self.near(ground, task, limit)
        candidates = [c for c in (self._around(start, task), self._over(start, task, near)) if c]
        if not candidates:
            return None
        best = min(candidates, key=path_length)
        return best if path_length(best) <= limit * (1.0 + 1e-9) else None

    def _around(self, start: Point3, task: Point3) -> list[Point3] | None:
        """The shortest path whose ground track avoids every footprint (the plane of
        :attr:`ground`; a track longer than the range stays inside the ellipse of
        :meth:`near`, so the footprints beyond it change nothing), climbing evenly."""
        field = self.ground
        if field.contains((start[0], start[1])) or field.contains((task[0], task[1])):
            return None
        track = field.least_cost_path(
            (start[0], start[1]), (task[0], task[1]), 0.0, LENGTH, math.inf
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
        """The *over* construction (module docstring): A* over the 3D visibility graph
        with the straight distance to the task as its bound; each node's edges are
        sorted by their key and tested only when the search takes them."""
        corners: list[FloatArray] = []
        follows: list[FloatArray] = []
        tops: list[FloatArray] = []
        for index in near:
            prism = self.prisms[index]
            if not math.isfinite(prism.top):
                continue
            for ring in [prism.footprint.exterior, *prism.footprint.interiors]:
                coords = np.asarray(ring.coords)[:-1, :2]
                corners.append(coords)
                follows.append(np.roll(coords, -1, axis=0))
                tops.append(np.full(len(coords), prism.top))
        if corners:
            top = np.concatenate(tops)
            a = np.column_stack([np.concatenate(corners), top])
            b = np.column_stack([np.concatenate(follows), top])
            bends = _bends(a, b, np.asarray(start), np.asarray(task))
            roof = np.empty((2 * len(a), 3))
            roof[0::2], roof[1::2] = a, bends
        else:
            a = b = roof = np.zeros((0, 3))
        array = np.vstack([np.asarray([start, task], dtype=float), roof])
        count = len(array)

        def edge(k: int) -> tuple[Point3, Point3] | None:
            if k < 2 or k % 2 == 0:
                return None
            e = (k - 2) // 2
            return (_point(a[e]), _point(b[e]))

        bound = np.sqrt(((array - array[1]) ** 2).sum(axis=1))
        best = np.full(count, math.inf)
        previous = np.full(count, -1, dtype=np.int64)
        done = np.zeros(count, dtype=bool)
        streams: list[tuple[list[int], list[float]]] = []
        positions: list[int] = []
        queue: list[tuple[float, int]] = []

        def expand(node: int, cost: float) -> None:
            open_ = np.flatnonzero(~done)
            lengths = np.sqrt(((array[open_] - array[node]) ** 2).sum(axis=1))
            totals = cost + lengths
            keys = totals + bound[open_]
            order = np.argsort(keys, kind="stable")
            streams.append((open_[order].tolist(), totals[order].tolist()))
            positions.append(0)
            if len(order):
                heapq.heappush(queue, (float(keys[order[0]]), len(streams) - 1))

        origins: list[int] = []
        best[0] = 0.0
        done[0] = True
        expand(0, 0.0)
        origins.append(0)
        while queue:
            _, number = heapq.heappop(queue)
            targets, totals = streams[number]
            k = positions[number]
            positions[number] = k + 1
            if k + 1 < len(targets):
                nxt = targets[k + 1]
                key = totals[k + 1] + float(bound[nxt])
                heapq.heappush(queue, (key, number))
            target, total = targets[k], totals[k]
            if done[target]:
                continue
            source = origins[number]
            if not self.segment_free(_point(array[source]), _point(array[target]), near):
                continue
            best[target], previous[target], done[target] = total, source, True
            if target == 1:
                break
            expand(target, total)
            origins.append(target)
        if not done[1]:
            return None
        order = [1]
        while order[-1] != 0:
            order.append(int(previous[order[-1]]))
        order.reverse()
        path = [_point(array[i]) for i in order]
        on_edge = [edge(i) for i in order]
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


def _point(row: FloatArray) -> Point3:
    return (float(row[0]), float(row[1]), float(row[2]))


def _bends(a: FloatArray, b: FloatArray, p: FloatArray, q: FloatArray) -> FloatArray:
    """:func:`_bend` of every edge a[i] → b[i] (k, 3 each) for the same p and q."""
    span = np.sqrt(((b - a) ** 2).sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = (b - a) / span[:, None]
        tp = ((p - a) * unit).sum(axis=1)
        tq = ((q - a) * unit).sum(axis=1)
        rp = np.sqrt(((p - a - tp[:, None] * unit) ** 2).sum(axis=1))
        rq = np.sqrt(((q - a - tq[:, None] * unit) ** 2).sum(axis=1))
        s = np.where(rp + rq == 0.0, tp, tp + (tq - tp) * rp / (rp + rq))
    s = np.minimum(np.maximum(s, 0.0), span)
    point = a + s[:, None] * unit
    return np.where((span == 0.0)[:, None], a, point)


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
    within = candidates[lengths <= range_]
    blocker: int | None = None
    if len(within):
        starts = np.column_stack([within, np.zeros(len(within))])
        segment, prism = flights.hits(starts, np.broadcast_to(np.asarray(task), starts.shape))
        free = np.ones(len(within), dtype=bool)
        free[segment] = False
        if free.any():
            x, y = within[int(np.argmax(free))].tolist()
            return (x, y), None
        blocker = int(prism[np.argsort(segment, kind="stable")[0]])
    for x, y in candidates[:8].tolist():
        if flights.path((x, y), task, range_) is not None:
            return (x, y), blocker
    return None, blocker


class SiteCheck:
    """A site's fields built once, to check its carrier's start and any number of tasks
    (:func:`task_problems`): the carrier's free space within ``span`` m of the origin
    and the UAVs' prisms."""

    def __init__(
        self,
        obstacles: Sequence[Obstacle],
        carrier_clearance: float,
        uav_clearance: float,
        start: Point2,
        span: float,
    ) -> None:
        self.obstacles = obstacles
        self.start = start
        self.span = span
        self.carrier = carrier_field(obstacles, carrier_clearance)
        self.flights = FlightField(obstacles, uav_clearance)

    @cached_property
    def component(self) -> Polygon:
        """The carrier's free space that its start lies in (:func:`free_component`)."""
        return free_component(self.carrier, self.start, self.span)

    def start_problem(self) -> str | None:
        """Why the carrier cannot start where it does (None: it can)."""
        if self.carrier.contains(self.start):
            return (
                f"the carrier starts at {list(self.start)}, inside an obstacle it cannot "
                "drive through"
            )
        return None

    def inside_problem(self, index: int, task: Point3) -> str | None:
        """Why task ``index`` is inside a UAV-blocking obstacle (None: it is not)."""
        inside = self.flights.inside(task)
        if inside is None:
            return None
        number = self.flights.prisms[inside].obstacle
        obstacle = self.obstacles[number]
        return (
            f"task {index} {list(task)} is inside obstacle {number} "
            f"({obstacle.kind}, {obstacle.height} m high)"
        )

    def reach_problem(self, index: int, task: Point3, range_: float) -> str | None:
        """Why no UAV reaches task ``index`` within ``range_`` m from any point the carrier
        can drive to (None: one does, :func:`reach_witness`)."""
        witness, blocker = reach_witness(self.carrier, self.flights, self.component, task, range_)
        if witness is not None:
            return None
        message = (
            f"task {index} {list(task)} is reachable from no point the carrier can drive "
            f"to within the range {range_} m"
        )
        if blocker is None:
            return message
        number = self.flights.prisms[blocker].obstacle
        obstacle = self.obstacles[number]
        what = f"({obstacle.kind}, {obstacle.height} m high)"
        return f"{message}: obstacle {number} {what} is in the way"


def check_span(start: Point2, tasks: Sequence[Point3], range_: float) -> float:
    """Half-side (m) of the square around the origin within which the carrier's free
    space is searched: every task's reach and the start fit inside."""
    task_array = np.asarray(tasks, dtype=float).reshape(-1, 3)
    return (
        float(np.abs(task_array[:, :2]).max(initial=0.0)) + abs(start[0]) + abs(start[1]) + range_
    )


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
    check = SiteCheck(
        obstacles, carrier_clearance, uav_clearance, start, check_span(start, tasks, range_)
    )
    problem = check.start_problem()
    if problem is not None:
        return ["carrier", "start"], problem
    for index, task in enumerate(tasks):
        problem = check.inside_problem(index, task)
        if problem is not None:
            return ["tasks", index], problem
    for index, task in enumerate(tasks):
        problem = check.reach_problem(index, task, range_)
        if problem is not None:
            return ["tasks", index], problem
    return None
