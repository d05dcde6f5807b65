"""Geometry for planners: where a UAV can be launched, and the sphere bounding a cluster.

A task (x, y, z) is reachable from every ground point within the reach radius
ρ = sqrt(d_max² − z²) of its projection (x, y) (:func:`dessim.kinematics.reach_radius`).
A cluster of tasks is summarised by its minimum bounding sphere (the paper's
eq. 7), computed exactly by Welzl's algorithm on the vertices of the convex hull
(eq. 8–10 are the 2D case). Metres throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull, QhullError

from dessim.kinematics import PLAN_SLACK, reach_radius
from dessim.scenario import Point2, Point3
from planners.linalg import det3, principal_axes, project, solve3

FloatArray = npt.NDArray[np.float64]


def nearest_reachable_point(origin: Point2, task: Point3, range_: float) -> Point2:
    """The ground point nearest to ``origin`` from which ``task`` is within range.

    That is ``origin`` itself inside the reach disc, else the disc's boundary
    point on the segment towards the task's projection.
    """
    radius = reach_radius(task[2], range_)
    dx, dy = origin[0] - task[0], origin[1] - task[1]
    gap = math.hypot(dx, dy)
    if gap <= radius:
        return origin
    return (task[0] + dx * radius / gap, task[1] + dy * radius / gap)


@dataclass(frozen=True)
class Sphere:
    """A ball in 3D: centre (x, y, z) and radius, metres."""

    center: Point3
    radius: float


#: Relative and absolute slack of the containment test inside Welzl's algorithm,
#: so rounding in a circumsphere does not make a boundary point "outside". A geometric
#: tolerance of the sphere construction, not a range slack (those live in
#: :mod:`dessim.kinematics`).
_INSIDE_RELATIVE = 1e-12
_INSIDE_ABSOLUTE = 1e-12

Vector = tuple[float, float, float]


def _sub(a: Vector, b: Vector) -> Vector:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _dot(a: Vector, b: Vector) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Vector, b: Vector) -> Vector:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _distance(a: Vector, b: Vector) -> float:
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)


def _contains(ball: Sphere, point: Vector) -> bool:
    limit = ball.radius * (1.0 + _INSIDE_RELATIVE) + _INSIDE_ABSOLUTE
    return _distance(ball.center, point) <= limit


def _diametral(a: Vector, b: Vector) -> Sphere:
    center = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2)
    return Sphere(center, _distance(a, b) / 2)


def _circumsphere3(a: Vector, b: Vector, c: Vector) -> Sphere | None:
    """The smallest sphere with a, b, c on its surface (their circumcircle's), None if collinear."""
    ab, ac = _sub(b, a), _sub(c, a)
    normal = _cross(ab, ac)
    denominator = 2.0 * _dot(normal, normal)
    if denominator <= 1e-300 or denominator <= 1e-24 * _dot(ab, ab) * _dot(ac, ac):
        return None
    # Centre = a + ((|ac|² (n × ab)) + (|ab|² (ac × n))) / (2 |n|²)
    u = _cross(normal, ab)
    v = _cross(ac, normal)
    sab, sac = _dot(ab, ab), _dot(ac, ac)
    offset = (
        (sac * u[0] + sab * v[0]) / denominator,
        (sac * u[1] + sab * v[1]) / denominator,
        (sac * u[2] + sab * v[2]) / denominator,
    )
    center = (a[0] + offset[0], a[1] + offset[1], a[2] + offset[2])
    return Sphere(center, max(_distance(center, a), _distance(center, b), _distance(center, c)))


def _circumsphere4(a: Vector, b: Vector, c: Vector, d: Vector) -> Sphere | None:
    """The sphere through four points, None if they are (nearly) coplanar.

    Its centre a + o solves 2(p − a)·o = |p − a|² for p = b, c, d: a 3 × 3 system, by
    Cramer's rule (:func:`planners.linalg.solve3`, the same bits on every CPU).
    """
    rows = (_sub(b, a), _sub(c, a), _sub(d, a))
    rhs = (0.5 * _dot(rows[0], rows[0]), 0.5 * _dot(rows[1], rows[1]), 0.5 * _dot(rows[2], rows[2]))
    scale = max(abs(x) for row in rows for x in row) or 1.0
    if abs(det3([[x / scale for x in row] for row in rows])) <= 1e-12:
        return None
    offset = solve3(rows, rhs)
    center = (a[0] + offset[0], a[1] + offset[1], a[2] + offset[2])
    radius = max(_distance(center, p) for p in (a, b, c, d))
    return Sphere(center, radius)


def _smallest_of_few(points: list[Vector]) -> Sphere:
    """Minimum ball of at most four points by trying every support set (degenerate cases)."""
    candidates: list[Sphere] = [Sphere(points[0], 0.0)]
    n = len(points)
    for i in range(n):
        for j in range(i + 1, n):
            candidates.append(_diametral(points[i], points[j]))
            for k in range(j + 1, n):
                ball = _circumsphere3(points[i], points[j], points[k])
                if ball is not None:
                    candidates.append(ball)
    if n == 4:
        ball4 = _circumsphere4(*points)
        if ball4 is not None:
            candidates.append(ball4)
    enclosing = [b for b in candidates if all(_contains(b, p) for p in points)]
    return min(enclosing, key=lambda b: b.radius)


def _ball_on_boundary(boundary: list[Vector]) -> Sphere:
    """The smallest ball with every ``boundary`` point on its surface (1 to 4 points).

    When the points are degenerate (three collinear, four coplanar) no such ball
    exists or it is not unique; the smallest ball containing them is used instead,
    which keeps Welzl's invariant that the boundary points are enclosed.
    """
    if len(boundary) == 1:
        return Sphere(boundary[0], 0.0)
    if len(boundary) == 2:
        return _diametral(boundary[0], boundary[1])
    ball = _circumsphere3(*boundary) if len(boundary) == 3 else _circumsphere4(*boundary)
    return ball if ball is not None else _smallest_of_few(boundary)


def welzl_sphere(points: list[Vector]) -> Sphere:
    """Exact minimum bounding sphere of ``points`` (eq. 7) by Welzl's algorithm.

    The move-to-front-free iterative form: four nested loops over a fixed
    pseudo-random order (seeded, so the result is reproducible), expected linear
    time in the number of points.
    """
    if not points:
        raise ValueError("the minimum bounding sphere of no points is undefined")
    order = np.random.default_rng(0).permutation(len(points))
    pts = [points[int(i)] for i in order]
    ball = Sphere(pts[0], 0.0)
    for i in range(1, len(pts)):
        if _contains(ball, pts[i]):
            continue
        ball = Sphere(pts[i], 0.0)
        for j in range(i):
            if _contains(ball, pts[j]):
                continue
            ball = _diametral(pts[i], pts[j])
            for k in range(j):
                if _contains(ball, pts[k]):
                    continue
                ball = _ball_on_boundary([pts[i], pts[j], pts[k]])
                for ell in range(k):
                    if not _contains(ball, pts[ell]):
                        ball = _ball_on_boundary([pts[i], pts[j], pts[k], pts[ell]])
    return ball


def unique_rows(points: FloatArray) -> FloatArray:
    """The distinct rows of an (n, d) array in lexicographic order: ``numpy.unique(axis=0)``
    for finite floats, by one ``lexsort`` (several times faster on small arrays)."""
    array = np.asarray(points, dtype=float)
    if len(array) <= 1:
        return array.copy()
    ordered = array[np.lexsort(array.T[::-1])]
    keep = np.ones(len(ordered), dtype=bool)
    keep[1:] = (ordered[1:] != ordered[:-1]).any(axis=1)
    return ordered[keep]


def hull_vertices(points: FloatArray) -> FloatArray:
    """The points that can touch a bounding sphere: the convex hull's vertices (Sec. 3.2).

    Handles degenerate sets by their affine dimension: all equal → one point,
    collinear → the two extremes, coplanar → the 2D hull in that plane. If Qhull
    still refuses (near-degenerate input) every point is kept, which is always
    correct, only slower.
    """
    unique = unique_rows(points)
    if len(unique) <= 4:
        return unique
    centred = unique - unique.mean(axis=0)
    singular, basis = principal_axes(centred)  # the SVD's, in fixed rounding
    scale = singular[0]
    if scale == 0.0:
        return unique[:1]
    rank = sum(1 for value in singular if value > 1e-10 * scale)
    try:
        if rank == 1:
            along = project(centred, basis[0])
            return unique[[int(np.argmin(along)), int(np.argmax(along))]]
        if rank == 2:
            flat = np.column_stack([project(centred, basis[0]), project(centred, basis[1])])
            return np.asarray(unique[ConvexHull(flat).vertices], dtype=float)
        return np.asarray(unique[ConvexHull(unique).vertices], dtype=float)
    except (QhullError, ValueError):
        return unique


def minimum_bounding_sphere(points: FloatArray) -> Sphere:
    """Minimum bounding sphere of an (n, 3) array (eq. 7): Welzl on the hull vertices."""
    array = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(array) == 0:
        raise ValueError("the minimum bounding sphere of no points is undefined")
    vertices = hull_vertices(array)
    ball = welzl_sphere([(float(x), float(y), float(z)) for x, y, z in vertices])
    # Rounding in a circumsphere can leave an interior point a hair outside: grow to cover.
    farthest = float(np.sqrt(((array - np.array(ball.center)) ** 2).sum(axis=1)).max())
    return Sphere(ball.center, max(ball.radius, farthest))


def nearest_point_in_discs(
    origin: Point2, centres: FloatArray, radii: FloatArray, slack: float = PLAN_SLACK
) -> Point2 | None:
    """The point of the intersection of discs nearest to ``origin``, or None if it is empty.

    The intersection is convex, so its nearest point is ``origin`` itself, or the
    projection of ``origin`` on one boundary circle, or a crossing of two circles;
    every such candidate inside all discs (relative ``slack``) is tried and the
    nearest kept. O(k³) for k discs: meant for the small groups of one stop.
    """
    c = np.asarray(centres, dtype=float).reshape(-1, 2)
    r = np.asarray(radii, dtype=float).reshape(-1)
    o = np.asarray(origin, dtype=float)
    candidates = [o[None, :]]
    gaps = np.hypot(*(o - c).T)
    safe = np.where(gaps > 0.0, gaps, 1.0)
    candidates.append(c + (o - c) * (r / safe)[:, None])
    i, j = np.triu_indices(len(c), k=1)
    if len(i):
        delta = c[j] - c[i]
        d = np.hypot(*delta.T)
        ok = (d > 0.0) & (d <= r[i] + r[j]) & (d >= np.abs(r[i] - r[j]))
        d_ok = np.where(ok, d, 1.0)
        a = (r[i] ** 2 - r[j] ** 2 + d_ok**2) / (2.0 * d_ok)
        h = np.sqrt(np.maximum(r[i] ** 2 - a**2, 0.0))
        base = c[i] + delta * (a / d_ok)[:, None]
        normal = np.column_stack([-delta[:, 1], delta[:, 0]]) / d_ok[:, None]
        candidates.append((base + normal * h[:, None])[ok])
        candidates.append((base - normal * h[:, None])[ok])
    points = np.vstack(candidates)
    distance = np.sqrt(((points[:, None, :] - c[None, :, :]) ** 2).sum(axis=2))
    inside = (distance <= r[None, :] * (1.0 + slack) + slack).all(axis=1)
    if not inside.any():
        return None
    valid = points[inside]
    best = valid[int(np.argmin(np.hypot(*(valid - o).T)))]
    return (float(best[0]), float(best[1]))
