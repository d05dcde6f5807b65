"""The motion model: the one module that owns every motion formula.

A carrier leg from p to p' (ground points, metres) turns in place through the
smallest angle to the bearing of p' - p at the turn rate ω_C (rad/s), then
drives the straight line from rest to rest: accelerate at a_C (m/s²) to v_max
(m/s), cruise, decelerate — or, when the leg is shorter than v_max²/a_C, a
triangular profile that peaks below v_max. A zero-length leg takes no time and
keeps the heading. UAVs fly straight at constant speed from a ground stop
(x, y, 0) to their task (x, y, z); a task is reachable from the ground disc of
radius ρ = sqrt(d_max² − z²) around its projection. At a stop the carrier
unloads for τ once (``per_stop``, the paper's eq. 1) or τ per UAV (``per_uav``,
longest flight first). ``acceleration`` and ``turn_rate`` may be ``inf``: the limit of
instantaneous motion, legs at constant v_max (no ramps: d/v + v/a = d/v) and turns in no
time; every formula here then gives finite numbers (no inf·0). These are the terms of
the paper's closed form, eq. (1)–(2): the closed form (:mod:`dessim.schedule`), the batch
engine (:mod:`dessim.batch`),
the SimPy model (:mod:`dessim.simulation`), the planners and the traces all call
these functions, so they cannot disagree, and the named tolerances below are the
only ones used to decide whether a flight fits the battery.

Where a formula exists in scalar and vectorised form, the two give the same floats
unless a docstring says otherwise (the flight distance: Python's ``**`` is ``pow``,
numpy's a multiplication; the nominal unload offsets: k·τ rather than τ + … + τ).
Units: metres, seconds, radians.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from dessim.scenario import Point2, Point3

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Relative tolerance that *accepts* a plan: a flight fits a range d_max when it is at
#: most d_max·(1 + RANGE_TOLERANCE) (:func:`within_range`). A planner that puts a stop
#: exactly at d_max must not fail on the last bit of a float. Used by the plan check
#: (:func:`dessim.plan.flights_out_of_range`), the closed form, the SimPy model, the
#: batch engine and the lower bound (which must hold for every accepted plan).
RANGE_TOLERANCE = 1e-9

#: Relative slack of the planners' own in-range decisions, a thousand times tighter
#: than :data:`RANGE_TOLERANCE`, so that whatever a planner deems reachable the plan
#: check accepts. Planners use it both ways: outwards when they *test* a planned flight
#: (flight ≤ d_max·(1 + PLAN_SLACK): lee2016, tsp, the disc intersection of
#: :func:`planners.geometry.nearest_point_in_discs`), inwards when they *place* a stop on
#: the boundary of a reach disc (range d_max·(1 − PLAN_SLACK), or squared reach
#: d_max²·(1 − PLAN_SLACK) − z²: refine, exact, :func:`planners.stop_positions.retreat`).
PLAN_SLACK = 1e-12

#: Relative inset, inside a task's reach disc, of the point refine aims at when it pulls
#: a stop towards a task joining it (``planners.refine.RouteSearch.joined_position``).
#: Deliberately coarser than :data:`PLAN_SLACK`: the aimed-at point is then moved again
#: (:func:`planners.stop_positions.retreat`) and must still pass the slack-free disc test,
#: so it keeps a margin of about a nanometre per metre of radius. A different value from
#: PLAN_SLACK for a reason, not by accident; it steers the search, so it stays as it was.
REACH_INSET = 1e-9


def wrap_angle(angle: float) -> float:
    """The angle in (-π, π]."""
    wrapped = math.remainder(angle, math.tau)
    return math.pi if wrapped == -math.pi else wrapped


def drive_time(distance: float, max_speed: float, acceleration: float) -> float:
    """Rest-to-rest time over a straight distance (the paper's mv(), eq. 3).

    ``t = d/v + v/a`` if ``d ≥ v²/a`` (trapezoidal), else ``t = 2·sqrt(d/a)`` (triangular).
    """
    if distance <= 0.0:
        return 0.0
    if distance >= max_speed * max_speed / acceleration:
        return distance / max_speed + max_speed / acceleration
    return 2.0 * math.sqrt(distance / acceleration)


def drive_phases_array(
    distance: float | FloatArray, max_speed: FloatArray, acceleration: float
) -> tuple[FloatArray, FloatArray]:
    """Vectorised drive phases over an array of v_max values: of one leg (``distance`` a
    float; the batch engine) or of many (``distance`` an array of leg lengths, broadcast
    against ``max_speed``; the SimPy model's legs of one replication).

    Returns (ramp, cruise) in seconds, element for element the ``accelerate_time``
    (= ``decelerate_time``) and ``cruise_time`` that :func:`carrier_leg` computes:
    trapezoidal ``ramp = v/a, cruise = d/v - v/a`` if ``d ≥ v²/a``, else triangular
    ``ramp = sqrt(d/a), cruise = 0``; a zero-length leg has no phases (triangular with
    d = 0 gives exactly that).
    """
    speed = np.asarray(max_speed, dtype=float)
    if np.ndim(distance) == 0 and distance <= 0.0:
        return np.zeros_like(speed), np.zeros_like(speed)
    trapezoid = distance >= speed * speed / acceleration
    ramp = np.where(trapezoid, speed / acceleration, np.sqrt(np.divide(distance, acceleration)))
    cruise = np.where(trapezoid, distance / speed - speed / acceleration, 0.0)
    return ramp, cruise


def turn_time(heading: float, bearing: float, turn_rate: float) -> float:
    """Time to turn in place from ``heading`` to ``bearing`` through the smallest angle."""
    return abs(wrap_angle(bearing - heading)) / turn_rate


def drive_times(distances: FloatArray, max_speed: float, acceleration: float) -> FloatArray:
    """Vectorised :func:`drive_time` over an array of leg lengths (planners' route search)."""
    d = np.maximum(np.asarray(distances, dtype=float), 0.0)
    trapezoid = d >= max_speed * max_speed / acceleration
    triangle = 2.0 * np.sqrt(d / acceleration)
    return np.asarray(np.where(trapezoid, d / max_speed + max_speed / acceleration, triangle))


def drive_time_slopes(distances: FloatArray, max_speed: float, acceleration: float) -> FloatArray:
    """d(drive_time)/d(distance): 1/v when trapezoidal, 1/sqrt(a·d) when triangular.

    Continuous at d = v²/a; unbounded as d → 0 (callers keep d away from 0).
    """
    d = np.maximum(np.asarray(distances, dtype=float), 1e-12)
    trapezoid = d >= max_speed * max_speed / acceleration
    return np.asarray(np.where(trapezoid, 1.0 / max_speed, 1.0 / np.sqrt(acceleration * d)))


def turn_angles(headings: FloatArray, bearings: FloatArray) -> FloatArray:
    """Vectorised signed smallest angle from each heading to its bearing, in [-π, π)."""
    return np.asarray(np.remainder(bearings - headings + math.pi, math.tau) - math.pi)


@dataclass(frozen=True)
class LegProfile:
    """One carrier leg split into its timed phases (seconds) and speeds (m/s)."""

    start: Point2
    end: Point2
    distance: float
    start_heading: float
    heading: float  # heading while driving and on arrival
    turn_time: float
    accelerate_time: float
    cruise_time: float
    decelerate_time: float
    peak_speed: float
    acceleration: float

    @property
    def drive_time(self) -> float:
        return self.accelerate_time + self.cruise_time + self.decelerate_time

    @property
    def duration(self) -> float:
        return self.turn_time + self.accelerate_time + self.cruise_time + self.decelerate_time

    def distance_driven(self, t: float) -> float:
        """Distance covered ``t`` seconds after the drive (not the turn) began."""
        a, v = self.acceleration, self.peak_speed
        t = min(max(t, 0.0), self.drive_time)
        if self.accelerate_time == 0.0:  # instantaneous (a = inf): cruise only, no inf·0
            return min(v * t, self.distance)
        if t <= self.accelerate_time:
            return 0.5 * a * t * t
        ramp = 0.5 * a * self.accelerate_time**2
        if t <= self.accelerate_time + self.cruise_time:
            return ramp + v * (t - self.accelerate_time)
        left = self.drive_time - t
        return self.distance - 0.5 * a * left * left

    def speed(self, t: float) -> float:
        """Speed ``t`` seconds after the drive began."""
        if t <= 0.0 or t >= self.drive_time:
            return 0.0
        if t <= self.accelerate_time:
            return self.acceleration * t
        if t <= self.accelerate_time + self.cruise_time:
            return self.peak_speed
        return self.acceleration * (self.drive_time - t)

    def position(self, t: float) -> Point2:
        """Ground position ``t`` seconds after the drive began."""
        if self.distance == 0.0:
            return self.start
        s = self.distance_driven(t) / self.distance
        return (
            self.start[0] + s * (self.end[0] - self.start[0]),
            self.start[1] + s * (self.end[1] - self.start[1]),
        )

    def heading_at(self, t: float) -> float:
        """Heading ``t`` seconds after the leg began (turning at a constant rate)."""
        if self.turn_time <= 0.0 or t >= self.turn_time:
            return self.heading
        swing = wrap_angle(self.heading - self.start_heading)
        return wrap_angle(self.start_heading + swing * max(t, 0.0) / self.turn_time)


def carrier_leg(
    start: Point2,
    end: Point2,
    heading: float,
    max_speed: float,
    acceleration: float,
    turn_rate: float,
) -> LegProfile:
    """Plan one leg: turn to the bearing, then a trapezoidal or triangular drive."""
    dx, dy = end[0] - start[0], end[1] - start[1]
    distance = math.hypot(dx, dy)
    if distance == 0.0:
        return LegProfile(start, end, 0.0, heading, heading, 0.0, 0.0, 0.0, 0.0, 0.0, acceleration)
    bearing = math.atan2(dy, dx)
    turning = turn_time(heading, bearing, turn_rate)
    if distance >= max_speed * max_speed / acceleration:
        ramp = max_speed / acceleration
        cruise = distance / max_speed - max_speed / acceleration
        peak = max_speed
    else:
        ramp = math.sqrt(distance / acceleration)
        cruise = 0.0
        peak = acceleration * ramp
    return LegProfile(
        start, end, distance, heading, bearing, turning, ramp, cruise, ramp, peak, acceleration
    )


@dataclass(frozen=True)
class PolylineLeg(LegProfile):
    """A leg of several straight segments (a path around obstacles, :mod:`dessim.site`).

    Each segment is a rest-to-rest leg of its own (:func:`carrier_leg`): turn in place
    at its corner to the segment's bearing, accelerate, cruise, decelerate. The inherited
    fields are the totals over the segments, summed in order: ``distance`` the polyline's
    length, ``turn_time`` every turn (the first from ``start_heading``), each drive phase
    the sum of the segments' phases, ``heading`` the last segment's bearing, and
    ``peak_speed`` the highest. So ``duration`` is the leg's time, and an engine that adds
    the four totals gets the same float as one that adds :attr:`duration`'s terms. The
    time-dependent methods walk the segments in leg time.
    """

    segments: tuple[LegProfile, ...] = ()

    @property
    def path(self) -> list[Point2]:
        """The polyline's vertices, start to end."""
        return [self.segments[0].start, *(segment.end for segment in self.segments)]

    def _at(self, local: float) -> tuple[LegProfile, float]:
        """The segment running ``local`` seconds into the leg, and the time into it."""
        for segment in self.segments:
            if local < segment.duration:
                return segment, local
            local -= segment.duration
        last = self.segments[-1]
        return last, last.duration

    def distance_driven(self, t: float) -> float:
        """Distance covered ``t`` s after :attr:`turn_time` into the leg (as for one
        segment: callers pass the time since the turn would have ended)."""
        local = t + self.turn_time
        covered = 0.0
        for segment in self.segments:
            if local < segment.duration:
                return covered + segment.distance_driven(local - segment.turn_time)
            local -= segment.duration
            covered += segment.distance
        return self.distance

    def speed(self, t: float) -> float:
        segment, local = self._at(t + self.turn_time)
        return segment.speed(local - segment.turn_time)

    def position(self, t: float) -> Point2:
        segment, local = self._at(t + self.turn_time)
        return segment.position(local - segment.turn_time)

    def heading_at(self, t: float) -> float:
        """Heading ``t`` seconds after the leg began: turning at each corner in turn."""
        segment, local = self._at(max(t, 0.0))
        return segment.heading_at(local)


def leg_segments(leg: PolylineLeg) -> list[dict[str, Any]]:
    """A polyline leg's segments as plain mappings (a ``leg`` event's ``segments``):
    each the fields of its :class:`LegProfile`, points as lists."""
    return [
        {
            f.name: list(value) if isinstance(value, tuple) else value
            for f in fields(LegProfile)
            for value in [getattr(segment, f.name)]
        }
        for segment in leg.segments
    ]


def polyline_leg(
    points: Sequence[Point2],
    heading: float,
    max_speed: float,
    acceleration: float,
    turn_rate: float,
) -> LegProfile:
    """The leg along ``points`` (start, corners, end): one :func:`carrier_leg` per
    segment, each leaving with the previous one's heading. Two points give exactly
    :func:`carrier_leg`'s profile; more give a :class:`PolylineLeg`."""
    if len(points) <= 2:
        return carrier_leg(points[0], points[-1], heading, max_speed, acceleration, turn_rate)
    segments = []
    for start, end in itertools.pairwise(points):
        segment = carrier_leg(start, end, heading, max_speed, acceleration, turn_rate)
        segments.append(segment)
        heading = segment.heading
    turn = ramp = cruise = 0.0
    distance = 0.0
    for segment in segments:
        distance += segment.distance
        turn += segment.turn_time
        ramp += segment.accelerate_time
        cruise += segment.cruise_time
    return PolylineLeg(
        points[0],
        points[-1],
        distance,
        segments[0].start_heading,
        segments[-1].heading,
        turn,
        ramp,
        cruise,
        ramp,
        max(segment.peak_speed for segment in segments),
        acceleration,
        tuple(segments),
    )


def leg_phases_array(
    leg: LegProfile, max_speed: FloatArray, acceleration: float
) -> tuple[FloatArray, FloatArray]:
    """Vectorised drive phases (ramp, cruise) of one leg over an array of v_max values:
    :func:`drive_phases_array` of its distance, or for a :class:`PolylineLeg` the sums
    over its segments in order (a leg's speed factor scales every segment's v_max), the
    same floats as :func:`polyline_leg`'s totals."""
    if not isinstance(leg, PolylineLeg):
        return drive_phases_array(leg.distance, max_speed, acceleration)
    speed = np.asarray(max_speed, dtype=float)
    ramp, cruise = np.zeros_like(speed), np.zeros_like(speed)
    for segment in leg.segments:
        segment_ramp, segment_cruise = drive_phases_array(segment.distance, speed, acceleration)
        ramp, cruise = ramp + segment_ramp, cruise + segment_cruise
    return ramp, cruise


def legs_phases_array(
    legs: Sequence[LegProfile],
    max_speed: FloatArray,
    acceleration: float,
    distances: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Drive phases (ramp, cruise) of many legs, the i-th at v_max ``max_speed[i]``:
    :func:`drive_phases_array` over all legs' ``distances`` at once when every leg is
    one segment, else leg by leg (:func:`leg_phases_array`)."""
    speed = np.asarray(max_speed, dtype=float)
    if not any(isinstance(leg, PolylineLeg) for leg in legs):
        if distances is None:
            distances = np.array([leg.distance for leg in legs], dtype=float)
        return drive_phases_array(distances, speed, acceleration)
    ramp, cruise = np.zeros_like(speed), np.zeros_like(speed)
    for index, leg in enumerate(legs):
        leg_ramp, leg_cruise = leg_phases_array(leg, speed[index : index + 1], acceleration)
        ramp[index], cruise[index] = leg_ramp[0], leg_cruise[0]
    return ramp, cruise


def flight_distance(stop: Point2, task: Point3) -> float:
    """Length of the straight flight from a ground stop (x, y, 0) to a 3D task."""
    return math.sqrt((task[0] - stop[0]) ** 2 + (task[1] - stop[1]) ** 2 + task[2] ** 2)


def flight_distances(stops: FloatArray, tasks: FloatArray) -> FloatArray:
    """Vectorised flight lengths (m): ground stop(s) (…, 2) to 3D task(s) (…, 3), broadcast.

    The same formula as :func:`flight_distance`; numpy squares by multiplication where
    Python's ``**`` calls ``pow``, so the two can differ in the last bit (about one input
    in a thousand). Each caller keeps the form it always used: the closed form and the
    plan check the scalar one, planners and make_plan this one.
    """
    return np.asarray(np.sqrt(squared_flight_distances(stops, tasks)))


def squared_flight_distances(stops: FloatArray, tasks: FloatArray) -> FloatArray:
    """Squared flight lengths (m²), the radicand of :func:`flight_distances`."""
    s = np.asarray(stops, dtype=float)
    t = np.asarray(tasks, dtype=float)
    return np.asarray((t[..., 0] - s[..., 0]) ** 2 + (t[..., 1] - s[..., 1]) ** 2 + t[..., 2] ** 2)


def longest_flight_first(tasks: Sequence[int] | IntArray, flights: FloatArray) -> list[int]:
    """Tasks in unloading order: longest flight first, ties by task index.

    Under ``per_uav`` unloading the k-th UAV launches k unloads after the arrival, so
    launching the longest flight first minimises the stop's latest arrival
    max_k (k·τ + flight_k / v_R) (exchange argument: moving a longer flight earlier
    never delays the latest arrival). ``planners.api.make_plan`` applies it to every
    planner's stops under per_uav; under per_stop all UAVs launch together and the
    order is the planner's.
    """
    members = np.asarray(tasks, dtype=np.int64)
    return [int(t) for t in members[np.lexsort((members, -np.asarray(flights, dtype=float)))]]


def reach_radius(height: float, range_: float) -> float:
    """Ground radius ρ = sqrt(d_max² − z²) around a task's projection from which a UAV
    with range ``range_`` (m) reaches the task at height ``height`` (0 if out of reach)."""
    return math.sqrt(max(range_ * range_ - height * height, 0.0))


def approach_point(start: Point2, task: Point3, range_: float) -> Point2:
    """The first point on the straight way from ``start`` to the task's ground point from
    which a flight of ``range_`` metres reaches the task (``start`` if it already does,
    the ground point if none does): ``start`` moved to a hair inside the task's reach
    radius (:func:`reach_radius`), so the flight fits despite the rounding of the root."""
    radius = reach_radius(task[2], range_)
    dx, dy = task[0] - start[0], task[1] - start[1]
    distance = math.hypot(dx, dy)
    if distance <= radius or distance == 0.0:
        return start
    travel = distance - radius * (1.0 - 1e-9)
    return (start[0] + dx * travel / distance, start[1] + dy * travel / distance)


def squared_reach_radii(
    heights: FloatArray, range_: float, slack: float = 0.0, *, squared_range: float | None = None
) -> FloatArray:
    """Vectorised ρ² = d_max²·(1 − slack) − z² (m²; negative when z is out of reach).

    ``slack`` shrinks the squared range, e.g. :data:`PLAN_SLACK` to place a stop safely
    inside every reach disc; with slack 0 it is exactly the radicand of
    :func:`reach_radius`. d_max² is ``range_ * range_`` unless ``squared_range`` is
    given: refine, exact, the lower bound and ``retreat`` pass ``range_ ** 2`` as they
    always have. Python's ``**`` (C ``pow``) and the product differ in the last bit for
    about one range in a thousand, and refine's and exact's stop positions depend on
    those bits, so both squarings stay (found while folding the four copies together).
    """
    square = range_ * range_ if squared_range is None else squared_range
    return np.asarray(square * (1.0 - slack) - np.asarray(heights, dtype=float) ** 2)


def reach_radii(
    heights: FloatArray, range_: float, slack: float = 0.0, *, squared_range: float | None = None
) -> FloatArray:
    """Vectorised :func:`reach_radius` (the same floats with slack 0), clipped at 0;
    ``slack`` and ``squared_range`` as in :func:`squared_reach_radii`."""
    squared = squared_reach_radii(heights, range_, slack, squared_range=squared_range)
    return np.asarray(np.sqrt(np.maximum(squared, 0.0)))


def flight_position(stop: Point2, task: Point3, travelled: float) -> Point3:
    """Point ``travelled`` metres along the flight from ``stop`` towards ``task``."""
    length = flight_distance(stop, task)
    s = 1.0 if length == 0.0 else min(travelled / length, 1.0)
    return (stop[0] + s * (task[0] - stop[0]), stop[1] + s * (task[1] - stop[1]), s * task[2])


def within_range(distance: float, range_: float) -> bool:
    """Whether a flight of ``distance`` fits a range, with :data:`RANGE_TOLERANCE` slack."""
    return distance <= range_ * (1.0 + RANGE_TOLERANCE)


def flight_endurance(
    battery: str, range_: float, nominal_speed: float, actual_speed: float
) -> tuple[float, float]:
    """How far (m) and how long (s) a UAV can fly on a full battery.

    ``distance`` battery: energy per metre, the range is a distance whatever the
    speed. ``endurance`` battery: energy per second, ``range / nominal_speed``
    seconds of flight, so a slower UAV covers less ground before it runs dry.
    Whether a flight fits is decided by :func:`within_range` on the distance.
    """
    if battery == "distance":
        return range_, range_ / actual_speed
    seconds = range_ / nominal_speed
    return seconds * actual_speed, seconds


def flight_endurance_array(
    battery: str, range_: float, nominal_speed: float, actual_speed: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Vectorised :func:`flight_endurance` over an array of actual speeds (same floats)."""
    speed = np.asarray(actual_speed, dtype=float)
    if battery == "distance":
        return np.full_like(speed, range_), range_ / speed
    seconds = range_ / nominal_speed
    return seconds * speed, np.full_like(speed, seconds)


def within_range_array(distance: FloatArray, range_: FloatArray) -> npt.NDArray[np.bool_]:
    """Vectorised :func:`within_range` (the same :data:`RANGE_TOLERANCE` slack)."""
    return np.asarray(distance <= range_ * (1.0 + RANGE_TOLERANCE))


def battery_drain_rate(battery: str, range_: float, nominal_speed: float, speed: float) -> float:
    """Fraction of a full battery used per second of flight at ``speed``.

    ``distance``: energy per metre, so speed / range; ``endurance``: energy per
    second, so nominal_speed / range (one full battery lasts range / nominal_speed s).
    """
    return speed / range_ if battery == "distance" else nominal_speed / range_


def battery_drain_rate_array(
    battery: str, range_: float, nominal_speed: float, speed: FloatArray
) -> FloatArray:
    """Vectorised :func:`battery_drain_rate` over an array of speeds (same floats)."""
    speeds: FloatArray = np.asarray(speed, dtype=float)
    if battery == "distance":
        rates: FloatArray = speeds / range_
        return rates
    return np.full_like(speeds, nominal_speed / range_)


def unload_offsets(
    unload_mode: str, uav_count: int, tau: float, tau_factors: Sequence[float]
) -> list[float]:
    """Launch times after arrival for the UAVs of one stop, in unloading order.

    ``per_stop`` (paper eq. 1): one unload of τ·f for the whole stop, so every
    UAV launches at τ·f (``tau_factors`` holds that one factor). ``per_uav``: the
    k-th UAV launches after k unloads of τ·f_1, ..., τ·f_k (one factor each).
    The carrier leaves with the last launch.
    """
    if unload_mode == "per_stop":
        return [tau * tau_factors[0]] * uav_count
    offsets: list[float] = []
    elapsed = 0.0
    for factor in tau_factors[:uav_count]:
        elapsed += tau * factor
        offsets.append(elapsed)
    return offsets


def unload_offsets_array(unload_mode: str, tau: float, tau_factors: FloatArray) -> FloatArray:
    """Vectorised :func:`unload_offsets` over replications (the batch engine), same floats.

    ``tau_factors`` is (B, k): per_uav, one factor per UAV of the stop, accumulated left
    to right like the scalar loop; per_stop, column 0 is the stop's one factor and every
    UAV launches at τ·f. Returns (B, k) launch offsets (s) under per_uav, (B, 1) under
    per_stop (it broadcasts over the stop's UAVs).
    """
    factors = np.asarray(tau_factors, dtype=float)
    if unload_mode == "per_stop":
        return np.asarray((tau * factors[:, 0])[:, None])
    return np.asarray(np.cumsum(tau * factors, axis=1))


def nominal_unload_offsets(unload_mode: str, tau: float, uav_count: int) -> FloatArray:
    """Noise-free launch offsets as the planners compute them: τ (per_stop) or k·τ (per_uav).

    :func:`unload_offsets` with unit factors sums τ + … + τ; k·τ is the same number
    whenever τ·k is exact (τ = 1 s or 4 s, say) and otherwise within k ulp. The planners'
    route kernel (:func:`planners.stop_positions.route_times`) has always used k·τ and
    its search decisions depend on those bits, so both forms stay, here, side by side.
    """
    if unload_mode == "per_stop":
        return np.full(uav_count, tau)
    return np.asarray(tau * np.arange(1, uav_count + 1, dtype=float))


def unload_duration(unload_mode: str, tau: float, uav_count: int) -> float:
    """How long the carrier stays at a stop (s): one τ (per_stop, eq. 1) or k·τ (per_uav),
    the last of :func:`nominal_unload_offsets`."""
    return tau if unload_mode == "per_stop" else tau * uav_count


def flight_back_position(task: Point3, stop: Point2, travelled: float) -> Point3:
    """Point ``travelled`` metres along the straight flight from a 3D ``task`` back down to
    the ground point ``stop`` (x, y, 0): a collect mission's return flight."""
    length = flight_distance(stop, task)
    s = 1.0 if length == 0.0 else min(travelled / length, 1.0)
    return (
        task[0] + s * (stop[0] - task[0]),
        task[1] + s * (stop[1] - task[1]),
        task[2] - s * task[2],
    )
