"""Sites: where the carrier drives and the UAVs fly, and the paths of legs and flights.

:class:`Site` is the free plane: a leg is a turn in place and one straight rest-to-rest
drive (:func:`dessim.kinematics.carrier_leg`), a flight the straight segment between a
ground point and a task. :class:`ObstacleSite` is a site with the scenario's
``obstacles`` (:mod:`dessim.obstacles`):

- a carrier **leg** is the collision-free polyline of least *time* through the convex
  corners of the grown carrier-blocking obstacles: each segment a rest-to-rest leg
  (turn at ω_C, accelerate, cruise, decelerate), so the leg time — eq. (1)'s
  f(w, w′) — is the sum over segments with the turns at the corners included
  (:func:`dessim.kinematics.polyline_leg`). The path is chosen once, at the nominal
  v_max; a leg's speed factor then scales every segment's v_max (the path does not
  change with the noise);
- a **flight** is straight if clear, else the shortest collision-free 3D path that
  :class:`dessim.obstacles.FlightField` finds; range, battery and flight time use its
  length, and a flight's speed factor applies to the whole path.

Paths are computed once per (start, end, heading) or (ground point, task) and kept.
:func:`site_of` gives a scenario's site, built once per scenario. Units: metres,
seconds, radians.
"""

from __future__ import annotations

import itertools
import math
import threading
from dataclasses import dataclass

import numpy as np
from shapely.geometry import Point

from dessim.kinematics import (
    RANGE_TOLERANCE,
    LegProfile,
    carrier_leg,
    drive_time,
    drive_times,
    flight_back_position,
    flight_distance,
    flight_position,
    polyline_leg,
)
from dessim.obstacles import (
    CarrierField,
    FlightField,
    carrier_field,
    free_component,
    path_length,
    reach_witness,
)
from dessim.scenario import Point2, Point3, Scenario

#: How far (a multiple of the UAV range) a flight path is searched for: a longer flight
#: cannot be flown on one battery (the endurance battery at a speed factor of at most
#: this multiple), and its length counts as infinite.
FLIGHT_SEARCH_RANGE = 2.0


@dataclass(frozen=True)
class DriveCost:
    """A carrier segment's cost: its rest-to-rest drive time (s) at ``max_speed`` (m/s)
    and ``acceleration`` (m/s²), eq. (3) (:class:`dessim.obstacles.SegmentCost`)."""

    max_speed: float
    acceleration: float

    def many(self, lengths: np.typing.NDArray[np.float64]) -> np.typing.NDArray[np.float64]:
        return drive_times(lengths, self.max_speed, self.acceleration)

    def one(self, length: float) -> float:
        return drive_time(length, self.max_speed, self.acceleration)


class UnreachableStop(ValueError):
    """The carrier cannot drive from one point to another: the free space between them
    is cut by obstacles."""


class Site:
    """Where the carrier drives and the UAVs fly: the paths of legs and flights.

    The free plane: a leg is a turn in place and one straight rest-to-rest drive
    (:func:`dessim.kinematics.carrier_leg`), a flight the straight segment between a
    ground point and a task. A site with obstacles overrides these methods.
    """

    def carrier_leg(
        self,
        start: Point2,
        end: Point2,
        heading: float,
        max_speed: float,
        acceleration: float,
        turn_rate: float,
    ) -> LegProfile:
        """The leg from ``start`` to ``end`` leaving with ``heading`` (rad)."""
        return carrier_leg(start, end, heading, max_speed, acceleration, turn_rate)

    def flight_length(self, ground: Point2, task: Point3) -> float:
        """Metres flown between the ground point (x, y, 0) and the task, either way."""
        return flight_distance(ground, task)

    def flight_path(self, ground: Point2, task: Point3) -> list[Point3]:
        """The flight's polyline from (x, y, 0) to the task."""
        return [(ground[0], ground[1], 0.0), task]

    def outbound_position(self, ground: Point2, task: Point3, travelled: float) -> Point3:
        """Where a UAV is ``travelled`` metres after leaving ``ground`` for ``task``."""
        return flight_position(ground, task, travelled)

    def inbound_position(self, task: Point3, ground: Point2, travelled: float) -> Point3:
        """Where a UAV is ``travelled`` metres after leaving ``task`` for ``ground``."""
        return flight_back_position(task, ground, travelled)

    def stop_problem(self, position: Point2) -> str | None:
        """Why the carrier cannot stop at ``position`` (None: it can)."""
        return None


#: The site of every scenario without obstacles: an empty plane.
FREE_PLANE = Site()


def point_along(path: list[Point3], travelled: float) -> Point3:
    """The point ``travelled`` metres along a 3D polyline (its end beyond it)."""
    for a, b in itertools.pairwise(path):
        length = math.dist(a, b)
        if travelled <= length and length > 0.0:
            s = travelled / length
            return (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]))
        travelled -= length
    return path[-1]


class ObstacleSite(Site):
    """A site with obstacles: legs and flights go around (and flights over) them."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        carrier, uav = scenario.carrier, scenario.uav
        self.carrier_free: CarrierField = carrier_field(scenario.obstacles, carrier.clearance)
        self.flight_free = FlightField(scenario.obstacles, uav.clearance)
        self._legs: dict[tuple[Point2, Point2, float], list[Point2]] = {}
        self._flights: dict[tuple[Point2, Point3], list[Point3] | None] = {}
        self._lock = threading.Lock()
        speed, acceleration, rate = carrier.max_speed, carrier.acceleration, carrier.turn_rate

        # Kept, so that the visibility graph's edge costs are computed once.
        self._drive_cost, self._turn_rate = DriveCost(speed, acceleration), rate
        tasks = np.asarray(scenario.tasks, dtype=float).reshape(-1, 3)
        span = float(np.abs(tasks[:, :2]).max(initial=0.0)) + abs(carrier.start[0])
        span += abs(carrier.start[1]) + 2.0 * uav.range
        #: The carrier's free space that its start lies in: where it can stop.
        self.reachable_space = free_component(self.carrier_free, carrier.start, span)

    # The carrier -------------------------------------------------------------------

    def carrier_path(self, start: Point2, end: Point2, heading: float) -> list[Point2]:
        """The polyline of least time from ``start`` to ``end`` leaving with ``heading``,
        at the scenario's nominal v_max, a_C and ω_C. Raises :class:`UnreachableStop`."""
        key = (start, end, heading)
        path = self._legs.get(key)
        if path is not None:
            return path
        if start == end:
            path = [start, end]
        else:
            found = self.carrier_free.least_cost_path(
                start, end, heading, self._drive_cost, self._turn_rate
            )
            if found is None:
                raise UnreachableStop(
                    f"the carrier cannot drive from {list(start)} to {list(end)}: "
                    "obstacles cut the way"
                )
            path = [start, *found[1:-1], end]
        with self._lock:
            self._legs[key] = path
        return path

    def carrier_leg(
        self,
        start: Point2,
        end: Point2,
        heading: float,
        max_speed: float,
        acceleration: float,
        turn_rate: float,
    ) -> LegProfile:
        """The least-time polyline leg (chosen at the nominal v_max; ``max_speed`` is the
        leg's noisy v_max, applied to every segment)."""
        path = self.carrier_path(start, end, heading)
        return polyline_leg(path, heading, max_speed, acceleration, turn_rate)

    def stop_problem(self, position: Point2) -> str | None:
        if self.carrier_free.contains(position):
            return f"{list(position)} is inside an obstacle that blocks the carrier"
        if not self.reachable_space.intersects(Point(position)):
            return f"{list(position)} cannot be reached: obstacles cut it off from the start"
        return None

    def witness(self, task: Point3) -> Point2 | None:
        """A stop in the carrier's reach from which a UAV reaches ``task`` on one battery
        (:func:`dessim.obstacles.reach_witness`), or None."""
        found, _ = reach_witness(
            self.carrier_free, self.flight_free, self.reachable_space, task, self.scenario.uav.range
        )
        return found

    # The UAVs -----------------------------------------------------------------------

    def maybe_flight_path(self, ground: Point2, task: Point3) -> list[Point3] | None:
        """The flight's 3D polyline, or None when no collision-free flight within
        :data:`FLIGHT_SEARCH_RANGE` ranges exists."""
        key = (ground, task)
        if key in self._flights:
            return self._flights[key]
        limit = self.scenario.uav.range * FLIGHT_SEARCH_RANGE
        path = self.flight_free.path(ground, task, limit)
        with self._lock:
            self._flights[key] = path
        return path

    def flight_path(self, ground: Point2, task: Point3) -> list[Point3]:
        path = self.maybe_flight_path(ground, task)
        return path if path is not None else super().flight_path(ground, task)

    def flight_length(self, ground: Point2, task: Point3) -> float:
        """The flight path's length (m); inf when there is none (:meth:`maybe_flight_path`).
        A straight flight's length is :func:`dessim.kinematics.flight_distance`, bit for
        bit."""
        path = self.maybe_flight_path(ground, task)
        if path is None:
            return math.inf
        if len(path) == 2:
            return flight_distance(ground, task)
        return path_length(path)

    def outbound_position(self, ground: Point2, task: Point3, travelled: float) -> Point3:
        path = self.maybe_flight_path(ground, task)
        if path is None or len(path) == 2:
            return flight_position(ground, task, travelled)
        return point_along(path, travelled)

    def inbound_position(self, task: Point3, ground: Point2, travelled: float) -> Point3:
        path = self.maybe_flight_path(ground, task)
        if path is None or len(path) == 2:
            return flight_back_position(task, ground, travelled)
        return point_along(path[::-1], travelled)

    def reaches(self, ground: Point2, task: Point3) -> bool:
        """Whether a UAV on one battery flies from ``ground`` to ``task``."""
        length = self.flight_length(ground, task)
        return length <= self.scenario.uav.range * (1.0 + RANGE_TOLERANCE)


_SITES: dict[tuple[object, ...], tuple[Scenario, ObstacleSite]] = {}
_SITES_LOCK = threading.Lock()
#: How many scenarios' obstacle sites :func:`site_of` keeps built.
SITE_CACHE_SIZE = 8


def site_of(scenario: Scenario) -> Site:
    """The site a scenario's mission takes place on: :data:`FREE_PLANE` without
    obstacles, else its :class:`ObstacleSite`, built once per obstacle list, carrier and
    UAV range and clearance (a planner's margin-reduced copy of a scenario with another
    range gets its own; the cache holds the scenario, so the id of its obstacle list
    cannot be reused while the entry lives)."""
    if not scenario.obstacles:
        return FREE_PLANE
    uav = scenario.uav
    key = (id(scenario.obstacles), scenario.carrier, uav.range, uav.clearance)
    entry = _SITES.get(key)
    if entry is not None and entry[0].obstacles is scenario.obstacles:
        return entry[1]
    site = ObstacleSite(scenario)
    with _SITES_LOCK:
        while len(_SITES) >= SITE_CACHE_SIZE:
            del _SITES[next(iter(_SITES))]
        _SITES[key] = (scenario, site)
    return site
