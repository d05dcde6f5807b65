"""The SimPy discrete-event mission model.

Processes: one carrier that turns, accelerates, cruises, decelerates and unloads
as separate timed phases, and one process per deployed UAV that waits on the
carrier (carried → unloading → flying) and then either arrives or runs its
battery dry (→ arrived | depleted). A :class:`Battery` per UAV drains while it
flies: per metre under ``battery: distance``, per second under ``endurance``.
Times are seconds, positions metres. All motion comes from
:mod:`dessim.kinematics`, and the random factors are given up front
(:class:`dessim.noise.Factors`), so with the same factors this model and the
closed form of :mod:`dessim.schedule` agree to 1e-9 s.
"""

from __future__ import annotations

from collections.abc import Generator, Iterable
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import simpy

from dessim.events import CARRIER, MISSION, Event, Observer, uav_entity
from dessim.kinematics import (
    LegProfile,
    battery_drain_rate,
    flight_distance,
    flight_endurance,
    flight_position,
    within_range,
)
from dessim.noise import Factors
from dessim.plan import Plan
from dessim.scenario import Point2, Scenario
from dessim.schedule import UAVResult, leg_profiles, return_leg_profile, stop_unload_factors

if TYPE_CHECKING:
    from dessim.collect import CollectSummary


@dataclass(frozen=True)
class Outcome:
    """A simulated mission: makespan, success, every UAV and the full event log."""

    makespan: float
    carrier_distance: float
    success: bool
    uavs: tuple[UAVResult, ...]
    raw_events: tuple[tuple[float, str, str, dict[str, Any]], ...] = field(repr=False)
    #: A collect mission's UAVs (landings, losses) and waiting; None for deploy.
    collect: CollectSummary | None = None

    @cached_property
    def events(self) -> tuple[Event, ...]:
        """The full event log (built on first use: studies that never read it pay nothing)."""
        return tuple(Event(*raw) for raw in self.raw_events)

    @property
    def failed_uavs(self) -> int:
        return sum(1 for u in self.uavs if u.arrival is None)

    def to_dict(self) -> dict[str, Any]:
        data = {
            "makespan": self.makespan,
            "carrier_distance": self.carrier_distance,
            "success": self.success,
            "failed_uavs": self.failed_uavs,
            "uavs": [u.to_dict() for u in self.uavs],
        }
        if self.collect is not None:  # only then: a deploy outcome stays as it was
            data.update(self.collect.to_dict())
        return data


class Battery:
    """A UAV battery as a fraction of full charge, drained at a constant rate in flight."""

    def __init__(self, scenario: Scenario, speed: float) -> None:
        uav = scenario.uav
        self.max_distance, self.max_time = flight_endurance(
            uav.battery, uav.range, uav.speed, speed
        )
        self.drain_rate = battery_drain_rate(uav.battery, uav.range, uav.speed, speed)
        self.level = 1.0

    def drain(self, seconds: float) -> None:
        self.level = max(0.0, self.level - self.drain_rate * seconds)


class _Mission:
    """Shared state of one run: the environment, the event log and the observers."""

    def __init__(
        self, scenario: Scenario, plan: Plan, factors: Factors | None, observers: Iterable[Observer]
    ) -> None:
        self.env = simpy.Environment()
        self.scenario = scenario
        self.plan = plan
        self.factors = factors
        self.observers = tuple(observers)
        self.log: list[tuple[float, str, str, dict[str, Any]]] = []
        self.outcomes: list[UAVResult] = []

    def emit(self, kind: str, entity: str, **data: Any) -> None:
        raw = (self.env.now, kind, entity, data)
        self.log.append(raw)
        if self.observers:
            event = Event(*raw)
            for observer in self.observers:
                observer(event)


class UAV:
    """One UAV process: carried until its launch event fires, then flying to its task."""

    def __init__(self, mission: _Mission, uav: int, task: int, stop: int, position: Point2) -> None:
        self.mission = mission
        self.uav, self.task, self.stop, self.position = uav, task, stop, position
        self.launched = mission.env.event()
        self.process = mission.env.process(self.run())

    def run(self) -> Generator[simpy.Event, Any, None]:
        mission, env = self.mission, self.mission.env
        scenario = mission.scenario
        factor = 1.0 if mission.factors is None else float(mission.factors.flight[self.task])
        speed = scenario.uav.speed * factor
        yield self.launched
        launch = env.now
        battery = Battery(scenario, speed)
        target = scenario.tasks[self.task]
        distance = flight_distance(self.position, target)
        entity = uav_entity(self.uav)
        mission.emit(
            "launch",
            entity,
            task=self.task,
            stop=self.stop,
            position=[self.position[0], self.position[1], 0.0],
            target=list(target),
            speed=speed,
            drain_rate=battery.drain_rate,
        )
        if within_range(distance, battery.max_distance):
            flight = distance / speed
            yield env.timeout(flight)
            battery.drain(flight)
            mission.emit(
                "arrival", entity, task=self.task, position=list(target), energy_left=battery.level
            )
            outcome = UAVResult(
                self.uav, self.task, self.stop, launch, env.now, None, None, battery.level
            )
        else:
            yield env.timeout(battery.max_time)
            battery.level = 0.0
            where = flight_position(self.position, target, battery.max_distance)
            mission.emit("depleted", entity, task=self.task, position=list(where))
            outcome = UAVResult(self.uav, self.task, self.stop, launch, None, env.now, where, 0.0)
        mission.outcomes.append(outcome)


class Carrier:
    """The carrier process: for each stop, turn, drive (three phases), arrive, unload."""

    def __init__(
        self,
        mission: _Mission,
        legs: list[LegProfile],
        uavs: list[list[UAV]],
        unload_factors: list[list[float]],
        home: LegProfile | None = None,
    ) -> None:
        self.mission = mission
        self.legs, self.uavs, self.unload_factors = legs, uavs, unload_factors
        self.home = home
        self.process = mission.env.process(self.run())

    def run(self) -> Generator[simpy.Event, Any, None]:
        mission, env = self.mission, self.mission.env
        carrier = mission.scenario.carrier
        for index, leg in enumerate(self.legs):
            yield from drive(mission, index, leg)
            mission.emit("arrive", CARRIER, stop=index, position=list(leg.end))
            stop_uavs = self.uavs[index]
            factors = self.unload_factors[index]
            if carrier.unload == "per_stop":
                duration = carrier.unload_time * factors[0]
                mission.emit(
                    "unload",
                    CARRIER,
                    stop=index,
                    uavs=[u.uav for u in stop_uavs],
                    duration=duration,
                )
                yield env.timeout(duration)
                for uav in stop_uavs:
                    uav.launched.succeed()
            else:
                for uav, factor in zip(stop_uavs, factors, strict=True):
                    duration = carrier.unload_time * factor
                    mission.emit("unload", CARRIER, stop=index, uavs=[uav.uav], duration=duration)
                    yield env.timeout(duration)
                    uav.launched.succeed()
            mission.emit("depart", CARRIER, stop=index)
        if self.home is not None:
            yield from drive_home(mission, len(self.legs), self.home)


def drive(mission: _Mission, index: int, leg: LegProfile) -> Generator[simpy.Event, Any, None]:
    """Drive one leg: the ``leg`` event with its whole profile, then each timed phase."""
    env = mission.env
    mission.emit(
        "leg",
        CARRIER,
        leg=index,
        start=list(leg.start),
        end=list(leg.end),
        distance=leg.distance,
        start_heading=leg.start_heading,
        heading=leg.heading,
        turn_time=leg.turn_time,
        accelerate_time=leg.accelerate_time,
        cruise_time=leg.cruise_time,
        decelerate_time=leg.decelerate_time,
        peak_speed=leg.peak_speed,
        acceleration=leg.acceleration,
    )
    for phase, duration in (
        ("turn", leg.turn_time),
        ("accelerate", leg.accelerate_time),
        ("cruise", leg.cruise_time),
        ("decelerate", leg.decelerate_time),
    ):
        if duration > 0.0:
            mission.emit(phase, CARRIER, leg=index, duration=duration)
            yield env.timeout(duration)


def drive_home(mission: _Mission, index: int, leg: LegProfile) -> Generator[simpy.Event, Any, None]:
    """The return leg of ``carrier.return_to_start`` (leg number ``index``, one past the
    last stop's), ending with the ``home`` event at the start."""
    yield from drive(mission, index, leg)
    mission.emit("home", CARRIER, leg=index, position=list(leg.end))


def simulate(
    scenario: Scenario,
    plan: Plan,
    factors: Factors | None = None,
    observers: Iterable[Observer] = (),
) -> Outcome:
    """Run the mission in SimPy; ``factors=None`` means no noise.

    ``observers`` are called with every :class:`~dessim.events.Event` as it
    happens; the outcome always carries the full event log too. A collect mission
    runs the model of :mod:`dessim.collect_simulation`.
    """
    if scenario.mission == "collect":
        from dessim.collect_simulation import simulate_collect

        return simulate_collect(scenario, plan, factors, observers)
    mission = _Mission(scenario, plan, factors, observers)
    env = mission.env
    mission.emit(
        "start",
        MISSION,
        scenario=scenario.name,
        planner=plan.planner,
        stops=len(plan.stops),
        uavs=scenario.task_count,
    )
    uavs: list[list[UAV]] = []
    count = 0
    for index, stop in enumerate(plan.stops):
        uavs.append(
            [
                UAV(mission, count + k, task, index, stop.position)
                for k, task in enumerate(stop.tasks)
            ]
        )
        count += len(stop.tasks)
    legs = leg_profiles(scenario, plan, factors)
    home = return_leg_profile(
        scenario, legs[-1] if legs else None, 1.0 if factors is None else factors.return_leg
    )
    carrier = Carrier(mission, legs, uavs, stop_unload_factors(scenario, plan, factors), home)
    processes = [u.process for stop_uavs in uavs for u in stop_uavs]
    if home is not None:
        processes.append(carrier.process)
    env.run(until=env.all_of(processes))
    outcomes = tuple(sorted(mission.outcomes, key=lambda o: o.uav))
    success = all(o.arrival is not None for o in outcomes)
    mission.emit(
        "end",
        MISSION,
        makespan=env.now,
        success=success,
        failed=[o.uav for o in outcomes if o.arrival is None],
    )
    return Outcome(
        makespan=env.now,
        carrier_distance=sum(leg.distance for leg in legs)
        + (0.0 if home is None else home.distance),
        success=success,
        uavs=outcomes,
        raw_events=tuple(mission.log),
    )
