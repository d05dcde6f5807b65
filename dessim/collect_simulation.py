"""The SimPy model of a collect mission: launches, round trips, hovering and a landing queue.

The reference for :mod:`dessim.collect` (the same rules, docs/formats.md "Collect
missions"). Processes: the carrier and one per UAV; the landing pad is a
``simpy.PriorityResource`` of capacity one.

- The **carrier** drives its legs as in a deploy mission, unloads and launches the
  stop's UAVs (τ per the unload mode), then *opens* the stop to landings: only
  then may its UAVs request the pad. It leaves when every UAV assigned to the stop
  is stowed or lost.
- A **UAV** flies out, serves its task, flies back to its recovery stop's ground
  point and hovers there: a wait that its battery (an event at launch + endurance)
  interrupts, and that ends when the stop is open and the pad is granted. Its pad
  request is keyed by (arrival at the ground point, task), so the queue is first
  come first served with ties by task index. A UAV whose landing, begun when the
  pad is granted, would not end in time never takes the pad: it hands the pad on
  at once and the carrier stops waiting for it.

Same-instant ordering is made explicit so that the result does not depend on the
order SimPy happens to process simultaneous events: a UAV's arrival at the ground
point fires at a priority between :data:`SETTLE` and :data:`BATTERY` growing with
its task index (after every ordinary event of that instant, such as the carrier
opening the stop, and in task order among arrivals of one instant); UAVs that
arrived before the stop opened request the pad in the order they arrived (their
callbacks on the opening run in that order); and a battery runs dry at priority
:data:`BATTERY`, after all that, so a landing granted at that very instant is
decided first.
All times come from the same
additions as the closed form, so the engines agree to 1e-9 s (in fact to the bit).
Times are seconds, positions metres.
"""

from __future__ import annotations

from collections.abc import Generator, Iterable
from typing import Any

import simpy

from dessim.collect import (
    CollectSummary,
    CollectUAV,
    Flight,
    lost_position,
    recovery_stops,
    round_trip,
)
from dessim.events import CARRIER, MISSION, Observer, uav_entity
from dessim.kinematics import LegProfile
from dessim.noise import Factors
from dessim.plan import Plan
from dessim.scenario import Point2, Scenario
from dessim.schedule import leg_profiles, return_leg_profile, stop_unload_factors
from dessim.simulation import Outcome, _Mission, drive, drive_home

#: Event priorities after SimPy's URGENT (0) and NORMAL (1): arrivals at a ground point
#: in [SETTLE, BATTERY), then a battery running dry.
SETTLE = 2
BATTERY = 3


class _Late(simpy.Event):
    """An event that fires ``delay`` s from now at a priority after the ordinary ones."""

    def __init__(self, env: simpy.Environment, delay: float, priority: float) -> None:
        # Inlined Event.__init__, as simpy.Timeout does.
        self.env = env
        self.callbacks: list[Any] = []
        self._value = None
        self._ok = True
        env.schedule(self, priority, delay)  # type: ignore[arg-type]


class _Collect(_Mission):
    """A collect run's shared state: the pad, per stop whether it is open, how many of its
    UAVs are still to be stowed or lost, and the carrier's wake-up event."""

    def __init__(
        self, scenario: Scenario, plan: Plan, factors: Factors | None, observers: Iterable[Observer]
    ) -> None:
        super().__init__(scenario, plan, factors, observers)
        self.pad = simpy.PriorityResource(self.env, capacity=1)
        self.opened = [self.env.event() for _ in plan.stops]
        self.remaining = [len(stop.recover) for stop in plan.stops]
        self.wake: list[simpy.Event | None] = [None] * len(plan.stops)
        self.results: list[CollectUAV] = []
        self.carrier_wait = 0.0

    def notify(self, stop: int) -> None:
        """Wake the carrier waiting at ``stop`` (a UAV landed or was lost)."""
        event = self.wake[stop]
        if event is not None and not event.triggered:
            event.succeed()

    def finished(self, stop: int) -> None:
        self.remaining[stop] -= 1
        self.notify(stop)


class CollectUAVProcess:
    """One UAV: carried until launched, then out, service, back, hover, land (or lost)."""

    def __init__(
        self,
        mission: _Collect,
        uav: int,
        task: int,
        stop: int,
        recover_stop: int,
    ) -> None:
        self.mission = mission
        self.uav, self.task, self.stop, self.recover_stop = uav, task, stop, recover_stop
        self.launched = mission.env.event()
        self.hovering = False
        self.request: simpy.resources.resource.PriorityRequest | None = None
        self.process = mission.env.process(self.run())

    def _dry(self, _: simpy.Event) -> None:
        """The battery ran out: if the UAV is still hovering, it leaves the queue, lost."""
        if self.hovering:
            self.hovering = False
            if self.request is not None:
                self.request.cancel()
            self.process.interrupt("battery")

    def run(self) -> Generator[simpy.Event, Any, None]:
        mission, env = self.mission, self.mission.env
        scenario, plan, factors = mission.scenario, mission.plan, mission.factors
        origin: Point2 = plan.stops[self.stop].position
        home: Point2 = plan.stops[self.recover_stop].position
        target = scenario.tasks[self.task]
        entity = uav_entity(self.uav)
        yield self.launched
        battery = _Late(env, scenario.uav.endurance, BATTERY)
        flight = round_trip(
            scenario,
            origin,
            home,
            self.task,
            env.now,
            1.0 if factors is None else float(factors.flight[self.task]),
            1.0 if factors is None else factors.service_factor(self.task),
        )
        mission.emit(
            "launch",
            entity,
            task=self.task,
            stop=self.stop,
            recover_stop=self.recover_stop,
            position=[origin[0], origin[1], 0.0],
            target=list(target),
            speed=flight.speed,
            drain_rate=1.0 / scenario.uav.endurance,
        )
        # Out, service, back: each phase only if the battery lasts until its end.
        phases = (
            (flight.out, flight.served, "serving"),
            (flight.service, flight.returning, "returning"),
            (flight.back, flight.reached, "waiting"),
        )
        outcome: dict[str, Any] = {}
        # The arrival at the ground point fires in a band after the ordinary events of its
        # instant, in task order: arrivals of one instant then queue in task order.
        arrival_priority = SETTLE + (self.task + 1.0) / (scenario.task_count + 2.0)
        for duration, end, kind in phases:
            if end > flight.dies:
                yield battery
                self._lost(flight, outcome)
                return
            if kind == "waiting":
                yield _Late(env, duration, arrival_priority)  # now + duration, as below
            elif duration > 0.0:
                yield env.timeout(duration)  # now + duration: the closed form's addition
            outcome[kind] = env.now
            self._emit_phase(kind, flight, target, home)
        # Hovering at the recovery stop until it is open and the pad is granted: a wait
        # that the battery interrupts (_dry) if it runs out first.
        self.hovering = True
        battery.callbacks.append(self._dry)
        try:
            # Before the stop opens, the hovering UAVs wait in the order they arrived
            # (callbacks run in order), so the first to request is the first to come.
            if not mission.opened[self.recover_stop].triggered:
                yield mission.opened[self.recover_stop]
            self.request = mission.pad.request(priority=(flight.reached, self.task))  # type: ignore[arg-type]
            yield self.request
        except simpy.Interrupt:
            self._lost(flight, outcome)
            return
        self.hovering = False
        request = self.request
        start = env.now
        recover_time = scenario.carrier.recover_time
        if start >= flight.dies or start + recover_time > flight.dies:
            # it cannot land in time: it never takes the pad
            mission.pad.release(request)
            mission.finished(self.recover_stop)
            yield battery
            self._lost(flight, outcome, counted=True)
            return
        mission.emit("landing", entity, task=self.task, stop=self.recover_stop)
        if recover_time > 0.0:
            yield env.timeout(recover_time)
        stowed = env.now
        mission.pad.release(request)
        energy = max(0.0, 1.0 - (stowed - flight.launch) / scenario.uav.endurance)
        mission.emit("stowed", entity, task=self.task, stop=self.recover_stop, energy_left=energy)
        mission.results.append(
            CollectUAV(
                uav=self.uav,
                task=self.task,
                stop=self.stop,
                recover_stop=self.recover_stop,
                launch=flight.launch,
                served=outcome["serving"],
                returning=outcome["returning"],
                reached=outcome["waiting"],
                landing=start,
                stowed=stowed,
                lost_at=None,
                lost_position=None,
                endurance=scenario.uav.endurance,
            )
        )
        mission.finished(self.recover_stop)

    def _emit_phase(self, kind: str, flight: Flight, target: Any, home: Point2) -> None:
        entity = uav_entity(self.uav)
        mission = self.mission
        if kind == "serving":
            mission.emit("serving", entity, task=self.task, position=list(target))
        elif kind == "returning":
            mission.emit(
                "returning",
                entity,
                task=self.task,
                position=list(target),
                target=[home[0], home[1], 0.0],
                speed=flight.speed,
            )
        else:
            mission.emit(
                "waiting",
                entity,
                task=self.task,
                stop=self.recover_stop,
                position=[home[0], home[1], 0.0],
            )

    def _lost(
        self,
        flight: Flight,
        outcome: dict[str, Any],
        counted: bool = False,
    ) -> None:
        """The battery ran dry now (launch + endurance): record the loss where the UAV is."""
        mission = self.mission
        plan = mission.plan
        where = lost_position(
            mission.scenario,
            flight,
            plan.stops[self.stop].position,
            plan.stops[self.recover_stop].position,
            self.task,
        )
        mission.emit("lost", uav_entity(self.uav), task=self.task, position=list(where))
        mission.results.append(
            CollectUAV(
                uav=self.uav,
                task=self.task,
                stop=self.stop,
                recover_stop=self.recover_stop,
                launch=flight.launch,
                served=outcome.get("serving"),
                returning=outcome.get("returning"),
                reached=outcome.get("waiting"),
                landing=None,
                stowed=None,
                lost_at=mission.env.now,
                lost_position=where,
                endurance=mission.scenario.uav.endurance,
            )
        )
        if not counted:
            mission.finished(self.recover_stop)


class CollectCarrier:
    """The carrier of a collect mission: drive, launch, then land this stop's UAVs."""

    def __init__(
        self,
        mission: _Collect,
        legs: list[LegProfile],
        uavs: list[list[CollectUAVProcess]],
        home: LegProfile | None,
    ) -> None:
        self.mission = mission
        self.legs, self.uavs, self.home = legs, uavs, home
        self.process = mission.env.process(self.run())

    def run(self) -> Generator[simpy.Event, Any, None]:
        mission, env = self.mission, self.mission.env
        carrier = mission.scenario.carrier
        unloads = stop_unload_factors(mission.scenario, mission.plan, mission.factors)
        for index, leg in enumerate(self.legs):
            yield from drive(mission, index, leg)
            mission.emit("arrive", CARRIER, stop=index, position=list(leg.end))
            stop_uavs = self.uavs[index]
            if stop_uavs:  # the clock advances as launch_times adds
                if carrier.unload == "per_stop":
                    duration = carrier.unload_time * unloads[index][0]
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
                    for uav, factor in zip(stop_uavs, unloads[index], strict=True):
                        duration = carrier.unload_time * factor
                        mission.emit(
                            "unload", CARRIER, stop=index, uavs=[uav.uav], duration=duration
                        )
                        yield env.timeout(duration)
                        uav.launched.succeed()
            launched = env.now
            # The hovering UAVs request the pad now, in the order they arrived; the pad
            # is free (every UAV of the last stop is stowed or lost).
            mission.opened[index].succeed()
            while mission.remaining[index] > 0:
                wake = env.event()
                mission.wake[index] = wake
                yield wake
            mission.wake[index] = None
            mission.carrier_wait += env.now - launched
            mission.emit("depart", CARRIER, stop=index)
        if self.home is not None:
            yield from drive_home(mission, len(self.legs), self.home)


def simulate_collect(
    scenario: Scenario,
    plan: Plan,
    factors: Factors | None = None,
    observers: Iterable[Observer] = (),
) -> Outcome:
    """Run a collect mission in SimPy (``factors=None``: no noise); called by
    :func:`dessim.simulation.simulate` for ``mission: collect``."""
    mission = _Collect(scenario, plan, factors, observers)
    env = mission.env
    mission.emit_start()
    where = recovery_stops(plan)
    uavs: list[list[CollectUAVProcess]] = []
    count = 0
    for index, stop in enumerate(plan.stops):
        uavs.append(
            [
                CollectUAVProcess(mission, count + k, task, index, where[task])
                for k, task in enumerate(stop.tasks)
            ]
        )
        count += len(stop.tasks)
    legs = leg_profiles(scenario, plan, factors)
    home = return_leg_profile(
        scenario, legs[-1] if legs else None, 1.0 if factors is None else factors.return_leg
    )
    carrier = CollectCarrier(mission, legs, uavs, home)
    processes = [u.process for stop_uavs in uavs for u in stop_uavs]
    if home is not None:
        processes.append(carrier.process)
    env.run(until=env.all_of(processes))
    results = tuple(sorted(mission.results, key=lambda u: u.uav))
    success = all(not u.lost for u in results)
    mission.emit(
        "end",
        MISSION,
        makespan=env.now,
        success=success,
        failed=[u.uav for u in results if u.lost],
    )
    distance = sum(leg.distance for leg in legs)
    if home is not None:
        distance += home.distance
    return Outcome(
        makespan=env.now,
        carrier_distance=distance,
        success=success,
        uavs=tuple(u.result() for u in results),
        raw_events=tuple(mission.log),
        collect=CollectSummary(results, mission.carrier_wait),
    )
