"""Closed-form evaluation of a plan: the paper's eq. (1)–(2), generalised.

For stop α the carrier arrives at Σ_{k≤α} (f(w_{k-1}, w_k) + unload_k + wait_k), where f
is the turn-plus-drive time of the site's carrier leg (:mod:`dessim.mission`); eq. (1)
has one τ per stop, and ``per_uav`` unloading spends τ per UAV in turn
(:func:`dessim.mission.launch_times`). Each UAV launches when its unload ends.

- A UAV that is not recovered (a deploy mission, the paper's) arrives after flight
  length / speed; a UAV whose battery runs out before its task is recorded as failed at
  the time and place it ran dry.
- A UAV that is recovered (a collect mission) flies out, serves its task, flies back to
  its recovery stop's ground point and lands when the carrier is there, has launched
  that stop's UAVs and the pad is free: at each stop the UAVs it recovers land first
  come first served, in the order of their arrival at the ground point (ties by task
  index), each at max(pad free, its arrival), taking ``carrier.recover_time``; one that
  cannot land by the end of its endurance is lost then. The carrier waits (``wait_k``)
  until every UAV of the stop is stowed or lost.

The makespan is the latest end (arrival, landing, depletion or loss), eq. (2), or the
carrier's return to its start (``carrier.return_to_start``; its speed factor is
``Factors.return_leg``) if that is later. With noise factors (legs, flights, unloads,
service) the same formulas apply with the scaled speeds, τ and service times. This is
the one place that turns a plan into a schedule; the SimPy model and the batch engine
make the same floating point additions and agree with it to 1e-9 s.
"""

from __future__ import annotations

from dataclasses import dataclass

from dessim.kinematics import (
    LegProfile,
    flight_endurance,
    within_range,
)
from dessim.mission import (
    MissionModel,
    launch_times,
    leg_profiles,
    mission_model,
    return_leg_profile,
)
from dessim.noise import Factors
from dessim.plan import Plan
from dessim.results import CollectSummary, CollectUAV, StopTiming, UAVResult
from dessim.scenario import Scenario

__all__ = ["Schedule", "StopTiming", "UAVResult", "evaluate", "leg_profiles"]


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
    #: A collect mission's UAVs and waiting; None for deploy.
    collect: CollectSummary | None = None

    @property
    def failed_uavs(self) -> int:
        return sum(1 for u in self.uavs if u.arrival is None)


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


def deploy_flight(model: MissionModel, uav: int, launch: float, speed_factor: float) -> UAVResult:
    """A UAV that stays at its task: it arrives after length / speed, or runs dry on the
    way (the battery's reach and endurance: :func:`dessim.kinematics.flight_endurance`)."""
    spec = model.scenario.uav
    speed = spec.speed * speed_factor
    distance = float(model.out_length[uav])
    task, stop = model.tasks[uav], model.stops[uav]
    max_distance, max_time = flight_endurance(spec.battery, spec.range, spec.speed, speed)
    if within_range(distance, max_distance):
        used = (
            distance / spec.range
            if spec.battery == "distance"
            else (distance / speed) / spec.endurance
        )
        return UAVResult(
            uav, task, stop, launch, launch + distance / speed, None, None, max(0.0, 1.0 - used)
        )
    where = model.depletion_position(uav, max_distance)
    return UAVResult(uav, task, stop, launch, None, launch + max_time, where, 0.0)


def evaluate(scenario: Scenario, plan: Plan, factors: Factors | None = None) -> Schedule:
    """The closed-form schedule of a plan, eq. (1)–(2); ``factors=None`` means no noise.

    The plan must pass :func:`dessim.plan_check.check_plan`'s structural checks. In a
    collect mission ``Schedule.uavs[k].arrival`` is the end of UAV k's landing and
    ``failed_at`` its loss.
    """
    model = mission_model(scenario, plan)
    recover_time = scenario.carrier.recover_time
    legs = leg_profiles(scenario, plan, factors)
    unloads = model.unload_factors(factors)
    results: dict[int, UAVResult] = {}
    collected: dict[int, CollectUAV] = {}
    flights = {}
    stops: list[StopTiming] = []
    clock = 0.0
    wait = 0.0
    for index, (stop, leg) in enumerate(zip(plan.stops, legs, strict=True)):
        # Phases in the SimPy model's order, so both sum the same floats.
        arrive = clock + leg.turn_time + leg.accelerate_time + leg.cruise_time + leg.decelerate_time
        launched = arrive
        uavs = model.launches[index]
        for launch, uav in zip(
            launch_times(scenario, arrive, len(uavs), unloads[index]), uavs, strict=True
        ):
            task = model.tasks[uav]
            speed_factor = 1.0 if factors is None else float(factors.flight[task])
            if model.recovered(uav):
                service_factor = 1.0 if factors is None else factors.service_factor(task)
                flights[uav] = model.round_trip(uav, launch, speed_factor, service_factor)
            else:
                results[uav] = deploy_flight(model, uav, launch, speed_factor)
            launched = launch
        pad = depart = launched
        # The landing queue: first come first served at the ground point, ties by task.
        for uav in sorted(
            model.recoveries[index], key=lambda u: (flights[u].reached, model.tasks[u])
        ):
            flight = flights[uav]
            start = max(pad, flight.reached)
            end = start + recover_time
            if start < flight.dies and end <= flight.dies:
                pad = end
                depart = max(depart, end)
                lost_at, position, landing, stowed = None, None, start, end
            else:
                depart = max(depart, min(start, flight.dies))
                lost_at, landing, stowed = flight.dies, None, None
                position = model.lost_position(uav, flight)
            collected[uav] = CollectUAV(
                uav=uav,
                task=model.tasks[uav],
                stop=model.stops[uav],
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
            results[uav] = collected[uav].result()
        wait += depart - launched
        stops.append(StopTiming(stop.position, arrive, depart))
        clock = depart
    uav_results = tuple(results[uav] for uav in range(len(model.tasks)))
    home, returned, distance = drive_home(scenario, legs, clock, factors)
    makespan = max(u.end for u in uav_results)
    if returned is not None:
        makespan = max(makespan, returned)
    summary = None
    if model.collect:
        summary = CollectSummary(tuple(collected[uav] for uav in range(len(model.tasks))), wait)
    return Schedule(
        legs=tuple(legs),
        stops=tuple(stops),
        uavs=uav_results,
        makespan=makespan,
        carrier_distance=distance,
        success=all(u.arrival is not None for u in uav_results),
        return_leg=home,
        returned=returned,
        collect=summary,
    )
