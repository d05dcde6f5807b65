"""Collect missions in closed form and in the batch engine: the UAVs come back.

A collect mission (``mission: collect``, docs/formats.md) extends the paper's
deployment: each UAV flies from its launch stop to its task (distance / v_R s),
serves it airborne for its service time s_q·(service factor), flies straight back
to the ground point of its *recovery stop* j (``Stop.recover``; j at or after its
launch stop) and hovers there until the carrier is at j, has launched that
stop's UAVs and the landing pad is free; landing and stowing take
``carrier.recover_time`` r seconds. The pad is one resource, first come first
served: at stop j it serves the UAVs assigned there in the order they reached the
stop's ground point (ties by task index).

A UAV's battery is an endurance battery of T = range / v_R seconds (a collect
mission refuses ``battery: distance``); its flight time runs from its launch to
its landing's end. A UAV is lost at launch + T where it is then (on a flight
leg, at its task, or hovering at the stop's ground point) if it would not reach
the stop by then, or if its landing, started when its turn comes, would end after
it (a landing must begin before the battery runs out and end by then: with
``recover_time`` 0 a landing due at the very instant it runs out is a loss). It
never takes the pad then, and the carrier stops waiting for it: at stop j
the carrier leaves when every UAV assigned there is stowed or lost, at the latest
of its launches' end, the landings' ends and the moments it knew of a loss
(the loss itself, or the turn of a UAV whose landing cannot end in time).

For a fixed plan and fixed draws this queue is computable stop by stop: the UAVs
of stop j sorted by (arrival at the ground point, task) land in that order, each
starting at max(pad free, its arrival). :func:`evaluate_collect` is the closed
form (the ``schedule.evaluate`` of a collect mission) and
:func:`evaluate_collect_block` the same formulas over a block of replications in
numpy, with the same floating-point additions, so both agree with the SimPy model
(:mod:`dessim.collect_simulation`) to 1e-9 s. Times are seconds, positions metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import numpy.typing as npt

from dessim.batch import drive_home_block
from dessim.kinematics import (
    drive_phases_array,
    flight_back_position,
    flight_distance,
    flight_position,
)
from dessim.noise import FactorBlock, Factors
from dessim.plan import Plan
from dessim.scenario import Point2, Point3, Scenario
from dessim.schedule import (
    Schedule,
    StopTiming,
    UAVResult,
    drive_home,
    leg_profiles,
    stop_unload_factors,
)

if TYPE_CHECKING:
    from dessim.batch import BlockOutcome

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class CollectUAV:
    """One UAV of a collect mission (times in s from the mission start, None if not reached).

    ``served`` is its arrival at the task (service begins), ``returning`` the end of
    the service, ``reached`` its arrival at the recovery stop's ground point,
    ``landing`` the start and ``stowed`` the end of its landing. A lost UAV has
    ``lost_at`` = launch + endurance and ``lost_position``.
    """

    uav: int
    task: int
    stop: int
    recover_stop: int
    launch: float
    served: float | None
    returning: float | None
    reached: float | None
    landing: float | None
    stowed: float | None
    lost_at: float | None
    lost_position: Point3 | None
    endurance: float

    @property
    def lost(self) -> bool:
        return self.lost_at is not None

    @property
    def end(self) -> float:
        """When this UAV's mission ended: stowed, or lost."""
        return self.stowed if self.stowed is not None else float(self.lost_at or 0.0)

    @property
    def flight_time(self) -> float:
        """Seconds from launch to the end of the landing (the endurance if it was lost)."""
        return self.endurance if self.stowed is None else self.stowed - self.launch

    @property
    def airtime_fraction(self) -> float:
        """Flight time over endurance (1 for a lost UAV)."""
        return 1.0 if self.stowed is None else (self.stowed - self.launch) / self.endurance

    @property
    def energy_left(self) -> float:
        return 0.0 if self.stowed is None else max(0.0, 1.0 - self.airtime_fraction)

    def result(self) -> UAVResult:
        """The common per-UAV result: ``arrival`` is the end of the landing."""
        return UAVResult(
            self.uav,
            self.task,
            self.stop,
            self.launch,
            self.stowed,
            self.lost_at,
            self.lost_position,
            self.energy_left,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "uav": self.uav,
            "task": self.task,
            "stop": self.stop,
            "recover_stop": self.recover_stop,
            "launch": self.launch,
            "served": self.served,
            "returning": self.returning,
            "reached": self.reached,
            "landing": self.landing,
            "stowed": self.stowed,
            "lost": self.lost,
            "lost_at": self.lost_at,
            "lost_position": list(self.lost_position) if self.lost_position else None,
            "flight_time": self.flight_time,
            "energy_left": self.energy_left,
        }


@dataclass(frozen=True)
class CollectSummary:
    """What a collect mission adds to an outcome: every UAV (in launch order) and the
    carrier's waiting, the time it spent at stops after its launches until it left (s)."""

    uavs: tuple[CollectUAV, ...]
    carrier_wait_time: float

    @property
    def landed_uavs(self) -> int:
        return sum(1 for u in self.uavs if not u.lost)

    @property
    def lost_uavs(self) -> int:
        return sum(1 for u in self.uavs if u.lost)

    @property
    def max_airtime_fraction(self) -> float:
        """The largest flight time over endurance (1 when a UAV was lost)."""
        return max(u.airtime_fraction for u in self.uavs)

    def to_dict(self) -> dict[str, Any]:
        """The outcome fields of a collect mission (``simulate --json``)."""
        return {
            "mission": "collect",
            "landed_uavs": self.landed_uavs,
            "lost_uavs": self.lost_uavs,
            "carrier_wait_time": self.carrier_wait_time,
            "max_airtime_fraction": self.max_airtime_fraction,
            "uavs": [u.to_dict() for u in self.uavs],
        }


def recovery_stops(plan: Plan) -> dict[int, int]:
    """Task → the stop its UAV lands at."""
    return {task: index for index, stop in enumerate(plan.stops) for task in stop.recover}


class Flight(NamedTuple):
    """A launched UAV's planned round trip (s): launch, at the task, service over, at the
    recovery point, out of battery (launch + endurance), and the three phase durations
    (out, service, back) whose sums give those times."""

    launch: float
    speed: float
    served: float
    returning: float
    reached: float
    dies: float
    out: float
    service: float
    back: float


def round_trip(
    scenario: Scenario,
    launch_stop: Point2,
    recover_stop: Point2,
    task: int,
    launch: float,
    speed_factor: float,
    service_factor: float,
) -> Flight:
    """Out (distance / speed), service, back: the additions every engine makes."""
    target = scenario.tasks[task]
    speed = scenario.uav.speed * speed_factor
    out = flight_distance(launch_stop, target) / speed
    service = scenario.service_times[task] * service_factor
    back = flight_distance(recover_stop, target) / speed
    served = launch + out
    returning = served + service
    reached = returning + back
    dies = launch + scenario.uav.endurance
    return Flight(launch, speed, served, returning, reached, dies, out, service, back)


def lost_position(
    scenario: Scenario, flight: Flight, launch_stop: Point2, recover_stop: Point2, task: int
) -> Point3:
    """Where a UAV is when its battery runs out at ``flight.dies``: on the way out, at its
    task, on the way back, or hovering at the recovery stop's ground point."""
    target = scenario.tasks[task]
    if flight.dies < flight.served:
        return flight_position(launch_stop, target, flight.speed * scenario.uav.endurance)
    if flight.dies < flight.returning:
        return target
    if flight.dies < flight.reached:
        travelled = flight.speed * (flight.dies - flight.returning)
        return flight_back_position(target, recover_stop, travelled)
    return (recover_stop[0], recover_stop[1], 0.0)


def launch_times(
    scenario: Scenario, arrive: float, count: int, tau_factors: list[float]
) -> list[float]:
    """Launch times (s) of a stop's UAVs in unloading order, summed as the SimPy carrier
    advances its clock: ``per_stop`` all at arrive + τ·f; ``per_uav`` the k-th at
    (…((arrive + τ·f_1) + τ·f_2) … + τ·f_k), so every engine gets the same floats."""
    carrier = scenario.carrier
    tau = carrier.unload_time
    if carrier.unload == "per_stop":
        return [arrive + tau * tau_factors[0]] * count
    times = []
    clock = arrive
    for factor in tau_factors[:count]:
        clock = clock + tau * factor
        times.append(clock)
    return times


def evaluate_collect(scenario: Scenario, plan: Plan, factors: Factors | None = None) -> Schedule:
    """The closed-form schedule of a collect plan (``factors=None``: no noise).

    The plan must be structurally valid (``dessim.plan.check_plan``'s index checks);
    ``Schedule.uavs[k].arrival`` is the end of UAV k's landing, ``failed_at`` its loss.
    """
    carrier = scenario.carrier
    recover_time = carrier.recover_time
    legs = leg_profiles(scenario, plan, factors)
    unloads = stop_unload_factors(scenario, plan, factors)
    where = recovery_stops(plan)
    flights: dict[int, Flight] = {}
    launched_from: dict[int, tuple[int, int]] = {}  # task -> (uav number, launch stop)
    done: dict[int, CollectUAV] = {}
    stops: list[StopTiming] = []
    clock = 0.0
    wait = 0.0
    for index, (stop, leg) in enumerate(zip(plan.stops, legs, strict=True)):
        arrive = clock + leg.turn_time + leg.accelerate_time + leg.cruise_time + leg.decelerate_time
        launched = arrive
        if stop.tasks:
            for launch, task in zip(
                launch_times(scenario, arrive, len(stop.tasks), unloads[index]),
                stop.tasks,
                strict=True,
            ):
                back_to = plan.stops[where[task]].position
                flights[task] = round_trip(
                    scenario,
                    stop.position,
                    back_to,
                    task,
                    launch,
                    1.0 if factors is None else float(factors.flight[task]),
                    1.0 if factors is None else factors.service_factor(task),
                )
                launched_from[task] = (len(launched_from), index)
                launched = launch
        pad = launched
        depart = launched
        for task in sorted(stop.recover, key=lambda q: (flights[q].reached, q)):
            flight = flights[task]
            uav, origin = launched_from[task]
            start = max(pad, flight.reached)
            end = start + recover_time
            if start < flight.dies and end <= flight.dies:
                pad = end
                depart = max(depart, end)
                lost_at, position, landing, stowed = None, None, start, end
            else:
                depart = max(depart, min(start, flight.dies))
                lost_at, landing, stowed = flight.dies, None, None
                position = lost_position(
                    scenario, flight, plan.stops[origin].position, stop.position, task
                )
            done[task] = CollectUAV(
                uav=uav,
                task=task,
                stop=origin,
                recover_stop=index,
                launch=flight.launch,
                served=flight.served if flight.served <= flight.dies else None,
                returning=flight.returning if flight.returning <= flight.dies else None,
                reached=flight.reached if flight.reached <= flight.dies else None,
                landing=landing,
                stowed=stowed,
                lost_at=lost_at,
                lost_position=position,
                endurance=scenario.uav.endurance,
            )
        wait += depart - launched
        stops.append(StopTiming(stop.position, arrive, depart))
        clock = depart
    uavs = tuple(sorted(done.values(), key=lambda u: u.uav))
    makespan = max(u.end for u in uavs)
    home, returned, distance = drive_home(scenario, legs, clock, factors)
    if returned is not None:
        makespan = max(makespan, returned)
    return Schedule(
        legs=tuple(legs),
        stops=tuple(stops),
        uavs=tuple(u.result() for u in uavs),
        makespan=makespan,
        carrier_distance=distance,
        success=all(not u.lost for u in uavs),
        return_leg=home,
        returned=returned,
        collect=CollectSummary(uavs, wait),
    )


@dataclass(frozen=True)
class CollectBlock:
    """The collect fields of B replications; (B, m) arrays by task (NaN where none)."""

    landing: FloatArray  # (B, m) landing start
    stowed: FloatArray  # (B, m) landing end (NaN where lost)
    lost_at: FloatArray  # (B, m) (NaN where stowed)
    carrier_wait_time: FloatArray  # (B,)
    max_airtime_fraction: FloatArray  # (B,)
    landed_uavs: IntArray  # (B,)
    lost_uavs: IntArray  # (B,)


def evaluate_collect_block(scenario: Scenario, plan: Plan, block: FactorBlock) -> BlockOutcome:
    """Every replication of ``block`` for a collect plan, equal to
    ``evaluate_collect(scenario, plan, block.row(b))`` row for row: the FCFS queue of
    each stop is computed by sorting its UAVs' arrivals per row (stable, so ties go to
    the lower task index) and landing them in that order, vectorised over rows."""
    from dessim.batch import BlockOutcome

    carrier, uav = scenario.carrier, scenario.uav
    replications, m = block.replications, scenario.task_count
    rows = np.arange(replications)
    per_stop = carrier.unload == "per_stop"
    tau, recover_time = carrier.unload_time, carrier.recover_time
    endurance = uav.endurance
    legs = leg_profiles(scenario, plan)  # turns and lengths do not depend on the noise
    where = recovery_stops(plan)
    speed = uav.speed * block.flight[:, :m]
    service = block.service_array(m)
    launch = np.full((replications, m), np.nan)
    reached = np.full((replications, m), np.nan)
    dies = np.full((replications, m), np.nan)
    landing = np.full((replications, m), np.nan)
    stowed = np.full((replications, m), np.nan)
    lost_at = np.full((replications, m), np.nan)
    clock = np.zeros(replications)
    wait = np.zeros(replications)
    unload_index = 0
    for index, (stop, leg) in enumerate(zip(plan.stops, legs, strict=True)):
        ramp, cruise = drive_phases_array(
            leg.distance, carrier.max_speed * block.leg_column(index), carrier.acceleration
        )
        arrive = clock + leg.turn_time + ramp + cruise + ramp
        launched = arrive
        tasks = list(stop.tasks)
        if tasks:
            if per_stop:
                launched = arrive + tau * block.unload[:, unload_index]
                launch[:, tasks] = launched[:, None]
                unload_index += 1
            else:  # the same sequence of additions as launch_times
                for task in tasks:
                    launched = launched + tau * block.unload[:, unload_index]
                    launch[:, task] = launched
                    unload_index += 1
            for task in tasks:
                target = scenario.tasks[task]
                out = flight_distance(stop.position, target)
                back = flight_distance(plan.stops[where[task]].position, target)
                v = speed[:, task]
                served = launch[:, task] + out / v
                returning = served + scenario.service_times[task] * service[:, task]
                reached[:, task] = returning + back / v
                dies[:, task] = launch[:, task] + endurance
        pad = launched
        depart = launched
        members = np.array(sorted(stop.recover), dtype=np.int64)
        if len(members):
            order = members[np.argsort(reached[:, members], axis=1, kind="stable")]
            for slot in range(len(members)):
                task_of = order[:, slot]
                reach = reached[rows, task_of]
                death = dies[rows, task_of]
                start = np.maximum(pad, reach)
                end = start + recover_time
                landed = (start < death) & (end <= death)
                pad = np.where(landed, end, pad)
                depart = np.maximum(depart, np.where(landed, end, np.minimum(start, death)))
                landing[rows, task_of] = np.where(landed, start, np.nan)
                stowed[rows, task_of] = np.where(landed, end, np.nan)
                lost_at[rows, task_of] = np.where(landed, np.nan, death)
        wait = wait + (depart - launched)
        clock = depart
    lost = np.isnan(stowed)
    ends = np.where(lost, lost_at, stowed)
    makespan = ends.max(axis=1)
    makespan, carrier_distance = drive_home_block(scenario, legs, clock, block, makespan)
    airtime = np.where(lost, 1.0, (stowed - launch) / endurance)
    lost_count = lost.sum(axis=1).astype(np.int64)
    return BlockOutcome(
        makespan=makespan,
        success=np.asarray(~lost.any(axis=1), dtype=bool),
        failed_uavs=lost_count,
        launch=launch,
        arrival=stowed,
        failed_at=lost_at,
        carrier_distance=carrier_distance,
        collect=CollectBlock(
            landing=landing,
            stowed=stowed,
            lost_at=lost_at,
            carrier_wait_time=wait,
            max_airtime_fraction=airtime.max(axis=1),
            landed_uavs=(m - lost_count).astype(np.int64),
            lost_uavs=lost_count,
        ),
    )
