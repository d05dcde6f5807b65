"""Closed-form evaluation of a plan: the paper's eq. (1)–(2), generalised.

For stop α the carrier arrives at Σ_{k≤α} (f(w_{k-1}, w_k) + unload_k), where f is
the turn-plus-drive time of :func:`dessim.kinematics.carrier_leg`; eq. (1) has one
τ per stop, and ``per_uav`` unloading spends τ per UAV in turn. Each UAV launches
when its unload ends and arrives after flight distance / speed; the makespan is
the latest arrival, eq. (2). With ``carrier.return_to_start`` the carrier then
drives back to its start (turn + accelerated leg, any final heading; its speed
factor is ``Factors.return_leg``), and the makespan is the later of the last
arrival and the carrier's return. With noise factors (legs, flights, unloads) the same
formulas apply with the scaled speeds and τ, and a UAV whose battery runs out
before its task is recorded as failed at the time and place it ran dry. This is
the one place that turns a plan into a schedule; the SimPy model must agree
with it to 1e-9 s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from dessim.kinematics import (
    LegProfile,
    carrier_leg,
    flight_distance,
    flight_endurance,
    flight_position,
    unload_offsets,
    within_range,
)
from dessim.noise import Factors
from dessim.plan import Plan
from dessim.scenario import Point2, Point3, Scenario

if TYPE_CHECKING:
    from dessim.collect import CollectSummary


@dataclass(frozen=True)
class StopTiming:
    """When the carrier reaches a stop and when it leaves (seconds)."""

    position: Point2
    arrive: float
    depart: float


@dataclass(frozen=True)
class UAVResult:
    """One UAV's flight: launch, arrival (None if it ran dry) and where it failed.

    The closed form and the SimPy model both report their UAVs in this type.
    """

    uav: int
    task: int
    stop: int
    launch: float
    arrival: float | None
    failed_at: float | None
    failure_position: Point3 | None
    energy_left: float  # fraction of a full battery

    @property
    def end(self) -> float:
        """When this UAV's flight ended, by arrival or by depletion."""
        return self.arrival if self.arrival is not None else float(self.failed_at or 0.0)

    def to_dict(self) -> dict[str, Any]:
        return {
            "uav": self.uav,
            "task": self.task,
            "stop": self.stop,
            "launch": self.launch,
            "arrival": self.arrival,
            "failed_at": self.failed_at,
            "failure_position": (
                list(self.failure_position) if self.failure_position is not None else None
            ),
            "energy_left": self.energy_left,
        }


@dataclass(frozen=True)
class Schedule:
    """The whole mission timeline from the closed form."""

    legs: tuple[LegProfile, ...]
    stops: tuple[StopTiming, ...]
    uavs: tuple[UAVResult, ...]
    makespan: float  # latest arrival, or the latest depletion if that is later
    carrier_distance: float
    success: bool
    #: The drive back to the start (``carrier.return_to_start``) and when it ends (s).
    return_leg: LegProfile | None = None
    returned: float | None = None
    #: A collect mission's UAVs and waiting (:mod:`dessim.collect`); None for deploy.
    collect: CollectSummary | None = None

    @property
    def failed_uavs(self) -> int:
        return sum(1 for u in self.uavs if u.arrival is None)


def leg_profiles(
    scenario: Scenario, plan: Plan, factors: Factors | None = None
) -> list[LegProfile]:
    """The carrier's legs, one per stop, with each leg's speed factor applied (a collect
    plan may have more stops than tasks: :meth:`Factors.leg_factor` covers those legs)."""
    carrier = scenario.carrier
    position, heading = carrier.start, carrier.heading
    legs = []
    for index, stop in enumerate(plan.stops):
        factor = 1.0 if factors is None else factors.leg_factor(index)
        leg = carrier_leg(
            position,
            stop.position,
            heading,
            carrier.max_speed * factor,
            carrier.acceleration,
            carrier.turn_rate,
        )
        legs.append(leg)
        position, heading = stop.position, leg.heading
    return legs


def return_leg_profile(
    scenario: Scenario, last: LegProfile | None, factor: float = 1.0
) -> LegProfile | None:
    """The leg from the last stop back to the start, or None without
    ``carrier.return_to_start``. It turns from the last leg's heading (the start
    heading if there is no leg) and drives at v_max·``factor``; the heading on
    arrival does not matter, so there is no final turn."""
    carrier = scenario.carrier
    if not carrier.return_to_start:
        return None
    position = carrier.start if last is None else last.end
    heading = carrier.heading if last is None else last.heading
    return carrier_leg(
        position,
        carrier.start,
        heading,
        carrier.max_speed * factor,
        carrier.acceleration,
        carrier.turn_rate,
    )


def drive_home(
    scenario: Scenario, legs: list[LegProfile], clock: float, factors: Factors | None
) -> tuple[LegProfile | None, float | None, float]:
    """The return leg to the start (``carrier.return_to_start``), leaving the last stop at
    ``clock``: its profile and arrival time (None without a return), and the carrier's
    whole distance (m), the legs' plus the return's."""
    home = return_leg_profile(
        scenario, legs[-1] if legs else None, 1.0 if factors is None else factors.return_leg
    )
    distance = sum(leg.distance for leg in legs)
    if home is None:
        return None, None, distance
    returned = (
        clock + home.turn_time + home.accelerate_time + home.cruise_time + home.decelerate_time
    )
    return home, returned, distance + home.distance


def stop_unload_factors(
    scenario: Scenario, plan: Plan, factors: Factors | None
) -> list[list[float]]:
    """Per stop, the τ factors it uses: one per stop (per_stop) or one per UAV (per_uav);
    none at a stop that launches nothing."""
    per_stop = scenario.carrier.unload == "per_stop"
    result: list[list[float]] = []
    unload_index = 0
    for stop in plan.stops:
        # A collect stop that launches nothing unloads nothing (deploy stops always launch).
        count = (1 if stop.tasks else 0) if per_stop else len(stop.tasks)
        if factors is None:
            result.append([1.0] * count)
        else:
            result.append([float(f) for f in factors.unload[unload_index : unload_index + count]])
        unload_index += count
    return result


def fly(
    scenario: Scenario, stop: Point2, task_index: int, launch: float, speed_factor: float
) -> tuple[float | None, float | None, Point3 | None, float]:
    """One flight from ``stop`` to its task.

    Returns (arrival, failed_at, failure_position, energy_left as a fraction).
    """
    uav = scenario.uav
    task = scenario.tasks[task_index]
    speed = uav.speed * speed_factor
    distance = flight_distance(stop, task)
    max_distance, max_time = flight_endurance(uav.battery, uav.range, uav.speed, speed)
    if within_range(distance, max_distance):
        used = (
            distance / uav.range
            if uav.battery == "distance"
            else (distance / speed) / uav.endurance
        )
        return launch + distance / speed, None, None, max(0.0, 1.0 - used)
    return None, launch + max_time, flight_position(stop, task, max_distance), 0.0


def evaluate(scenario: Scenario, plan: Plan, factors: Factors | None = None) -> Schedule:
    """The closed-form schedule of a plan, eq. (1)–(2); ``factors=None`` means no noise.

    A collect mission's schedule comes from :func:`dessim.collect.evaluate_collect`.
    """
    if scenario.mission == "collect":
        from dessim.collect import evaluate_collect

        return evaluate_collect(scenario, plan, factors)
    carrier = scenario.carrier
    legs = leg_profiles(scenario, plan, factors)
    unloads = stop_unload_factors(scenario, plan, factors)
    clock = 0.0
    stops: list[StopTiming] = []
    uavs: list[UAVResult] = []
    for index, (stop, leg) in enumerate(zip(plan.stops, legs, strict=True)):
        # Phases in the SimPy model's order, so both sum the same floats.
        arrive = clock + leg.turn_time + leg.accelerate_time + leg.cruise_time + leg.decelerate_time
        offsets = unload_offsets(
            carrier.unload, len(stop.tasks), carrier.unload_time, unloads[index]
        )
        for offset, task in zip(offsets, stop.tasks, strict=True):
            launch = arrive + offset
            factor = 1.0 if factors is None else float(factors.flight[task])
            arrival, failed_at, where, energy = fly(scenario, stop.position, task, launch, factor)
            uavs.append(
                UAVResult(len(uavs), task, index, launch, arrival, failed_at, where, energy)
            )
        clock = arrive + offsets[-1]
        stops.append(StopTiming(stop.position, arrive, clock))
    home, returned, distance = drive_home(scenario, legs, clock, factors)
    makespan = max(u.end for u in uavs)
    if returned is not None:
        makespan = max(makespan, returned)
    return Schedule(
        legs=tuple(legs),
        stops=tuple(stops),
        uavs=tuple(uavs),
        makespan=makespan,
        carrier_distance=distance,
        success=all(u.arrival is not None for u in uavs),
        return_leg=home,
        returned=returned,
    )
