"""The SimPy discrete-event mission model: one carrier process, flights as timeouts.

One model runs every kind of mission (:mod:`dessim.mission`):

- the **carrier** process turns, accelerates, cruises and decelerates as separate timed
  phases, arrives, unloads (τ once per stop, or τ per UAV) and after each unload
  *releases* the UAVs it unloaded (one SimPy event), which take off at once. Then it
  lands the UAVs the stop recovers, one at a time on its landing pad (the one shared
  resource), in the order they reached the stop's ground point (ties by task index),
  waiting while none is hovering; it leaves when every UAV assigned to the stop is
  stowed or lost. With ``carrier.return_to_start`` it then drives back to its start.
- each UAV's **flight** is a chain of timeouts. A UAV that is not recovered (a deploy
  mission's) flies one timeout of its duration, after which it has arrived at its task
  or run its battery dry (carried → flying → arrived | depleted); the duration, the
  verdict and the charge left come from :mod:`dessim.kinematics` before it starts
  (:class:`Flights`), since nothing can change them in flight. A recovered UAV flies
  out, serves its task and flies back (one timeout each), then hovers until the carrier
  lands it; its battery is an event at launch + endurance that finds it lost if it is
  still flying or hovering then.

Same-instant ordering is made explicit so that the result does not depend on the order
SimPy happens to process simultaneous events: a UAV's arrival at a ground point fires at
a priority between :data:`SETTLE` and :data:`BATTERY` growing with its task index (after
every ordinary event of that instant, such as the carrier finishing a landing, and in
task order among arrivals of one instant), and a battery runs dry at :data:`BATTERY`,
after all that, so a landing that ends at that very instant ends first.

**Decision points.** At each decision event (arrival at a stop, a launch, a landing, a
UAV lost) the carrier asks its policy (:mod:`dessim.policy`) what to do next; the default,
:data:`dessim.policy.FOLLOW_PLAN`, follows the plan and is not even asked.

Times are seconds, positions metres. All motion comes from :mod:`dessim.kinematics` through
the mission's site, and the random factors are given up front
(:class:`dessim.noise.Factors`), so with the same factors this model, the closed form of
:mod:`dessim.schedule` and the batch engine agree to 1e-9 s (in fact to the bit).

The model pays only for what is read. Events (:mod:`dessim.events`) are built only when
observers are attached; an outcome's :attr:`Outcome.events` of a run without observers
replays the run, recording, on first use. A deploy run's per-UAV results are built on
first use as well, so a study that reads the makespan, distance and success of each
replication allocates no per-event object of ours. What no factor changes is prepared
once per scenario and plan (:func:`dessim.mission.mission_model`). :func:`paused_gc`
pauses Python's cyclic garbage collector around a batch of replications: a run leaves
no reference cycle (:func:`unbind`), so reference counting frees all of it.
"""

from __future__ import annotations

import gc
import heapq
from collections.abc import Generator, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from types import MethodType
from typing import Any, cast

import numpy as np
import simpy

from dessim.events import CARRIER, MISSION, Event, Observer, uav_entity
from dessim.kinematics import (
    LegProfile,
    PolylineLeg,
    battery_drain_rate,
    flight_endurance_array,
    leg_segments,
    legs_phases_array,
    within_range_array,
)
from dessim.mission import (
    MODEL_CACHE_SIZE,
    Flight,
    MissionModel,
    leg_factors,
    leg_profiles,
    mission_model,
    return_leg_profile,
)
from dessim.noise import Factors
from dessim.plan import Plan
from dessim.policy import FOLLOW_PLAN, Action, Decision, Policy
from dessim.results import CollectSummary, CollectUAV, UAVResult
from dessim.scenario import Point3, Scenario

__all__ = [
    "MODEL_CACHE_SIZE",
    "Outcome",
    "mission_model",
    "paused_gc",
    "simulate",
]

RawEvent = tuple[float, str, str, dict[str, Any]]

#: Event priorities after SimPy's URGENT (0) and NORMAL (1): arrivals at a ground point
#: in [SETTLE, BATTERY), then a battery running dry.
SETTLE = 2
BATTERY = 3

#: A leg's timed phases, in order.
PHASES = ("turn", "accelerate", "cruise", "decelerate")

# A UAV's status, as a policy sees it (dessim.policy.MissionState.uav_status).
CARRIED, FLYING, ARRIVED, DEPLETED = "carried", "flying", "arrived", "depleted"
HOVERING, LANDING, STOWED, LOST = "hovering", "landing", "stowed", "lost"
#: A hovering UAV whose turn came too late to land before its battery runs out.
DOOMED = "doomed"
#: The three timed phases of a recovered UAV's round trip, by the event each ends with.
ROUND_TRIP = ("serving", "returning", "waiting")


@dataclass(frozen=True)
class Outcome:
    """A simulated mission: makespan, success, every UAV and the full event log."""

    makespan: float
    carrier_distance: float
    success: bool
    uavs: tuple[UAVResult, ...]
    raw_events: tuple[RawEvent, ...] = field(repr=False)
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


class _Late(simpy.Event):
    """An event that fires ``delay`` s from now at a priority after the ordinary ones."""

    def __init__(self, env: simpy.Environment, delay: float, priority: float, value: Any) -> None:
        # Inlined Event.__init__, as simpy.Timeout does.
        self.env = env
        self.callbacks: list[Any] = []
        self._value = value
        self._ok = True
        env.schedule(self, priority, delay)  # type: ignore[arg-type]


class Flights:
    """Every UAV's one-way flight in one replication, in launch order.

    v_R is scaled by the task's flight factor; the battery's reach and endurance are
    :func:`dessim.kinematics.flight_endurance`, the verdict
    :func:`dessim.kinematics.within_range` (their array forms give the same floats).
    ``duration`` is each flight's time (s): to the task when it arrives, else until the
    battery runs dry. Nothing in flight changes them, so they are known at take-off.
    Recovered UAVs (a collect mission's) fly round trips instead (:class:`_Run`).
    """

    def __init__(self, model: MissionModel, factors: Factors | None) -> None:
        uav = model.scenario.uav
        self.model = model
        if factors is None:
            self.speed = np.full(len(model.tasks), uav.speed * 1.0)
        else:
            self.speed = uav.speed * np.asarray(factors.flight, dtype=float)[model.task_index]
        with np.errstate(all="ignore"):  # inf and nan as Python floats give them, silently
            self.max_distance, max_time = flight_endurance_array(
                uav.battery, uav.range, uav.speed, self.speed
            )
            self.arrives = within_range_array(model.out_length, self.max_distance)
            self.flight = model.out_length / self.speed
            self.duration: list[float] = np.where(self.arrives, self.flight, max_time).tolist()
        #: How many UAVs run dry before their task.
        self.failed = len(self.duration) - int(np.count_nonzero(self.arrives))

    @cached_property
    def drain_rate(self) -> list[float]:
        """Fraction of a full battery used per second of each flight."""
        uav = self.model.scenario.uav
        return [
            battery_drain_rate(uav.battery, uav.range, uav.speed, speed)
            for speed in self.speed.tolist()
        ]

    @cached_property
    def energy_left(self) -> list[float]:
        """Fraction of a full battery left at the end of each flight (0 if it ran dry):
        a full battery drained at its rate for the flight."""
        return [
            max(0.0, 1.0 - rate * seconds) if arrives else 0.0
            for rate, seconds, arrives in zip(
                self.drain_rate, self.flight.tolist(), self.arrives.tolist(), strict=True
            )
        ]


def leg_event(index: int, leg: LegProfile) -> dict[str, Any]:
    """The data of the ``leg`` event of leg ``index``: its whole profile (every model
    that drives legs emits it so); a polyline leg around obstacles also with its
    ``segments`` (:func:`dessim.kinematics.leg_segments`)."""
    extra = {"segments": leg_segments(leg)} if isinstance(leg, PolylineLeg) else {}
    return {
        **extra,
        "leg": index,
        "start": list(leg.start),
        "end": list(leg.end),
        "distance": leg.distance,
        "start_heading": leg.start_heading,
        "heading": leg.heading,
        "turn_time": leg.turn_time,
        "accelerate_time": leg.accelerate_time,
        "cruise_time": leg.cruise_time,
        "decelerate_time": leg.decelerate_time,
        "peak_speed": leg.peak_speed,
        "acceleration": leg.acceleration,
    }


def phases(model: MissionModel, factors: Factors | None) -> list[tuple[float, float, float, float]]:
    """Per leg, its (turn, accelerate, cruise, decelerate) seconds under ``factors``
    (v_C^max scaled by the leg's factor): :func:`dessim.kinematics.carrier_leg`'s
    phases, by :func:`dessim.kinematics.drive_phases_array`."""
    carrier = model.scenario.carrier
    speed = carrier.max_speed * leg_factors(factors, len(model.legs))
    with np.errstate(all="ignore"):
        ramp, cruise = legs_phases_array(
            model.legs, speed, carrier.acceleration, model.leg_distance
        )
    ramps = ramp.tolist()
    return list(zip(model.turn_time, ramps, cruise.tolist(), ramps, strict=True))


def unload_times(model: MissionModel, factors: Factors | None) -> list[float]:
    """Every unload's τ (s), in order (one per launching stop, or one per UAV)."""
    tau = model.scenario.carrier.unload_time
    if factors is None:
        return [tau * 1.0] * model.unload_count
    times: list[float] = (
        tau * np.asarray(factors.unload, dtype=float)[: model.unload_count]
    ).tolist()
    return times


def unbind(env: simpy.Environment) -> None:
    """Break the reference cycles of a finished run: SimPy binds its event factories
    (``env.timeout``, ``env.event``, …) to each environment as attributes of the
    environment itself (``BoundClass.bind_early``), and a run stopped at its end may
    leave events scheduled (a stowed UAV's battery) whose callbacks lead back to it.
    Without them reference counting frees the environment."""
    attributes = vars(env)
    for name, value in list(attributes.items()):
        if isinstance(value, MethodType) and value.__self__ is env:
            del attributes[name]
    env._queue.clear()


class _Run:
    """One replication of a :class:`~dessim.mission.MissionModel`: the carrier process,
    the flights, the landing queues and the event log.

    With ``recording`` False no event is built (the model tests it before it emits); a
    run with observers or a policy to ask always records. A policy sees it through
    :class:`_State`.
    """

    def __init__(
        self,
        model: MissionModel,
        factors: Factors | None,
        observers: Iterable[Observer],
        recording: bool,
        policy: Policy,
    ) -> None:
        scenario, plan = model.scenario, model.plan
        self.env = simpy.Environment()
        self.model, self.scenario, self.plan, self.factors = model, scenario, plan, factors
        self.observers = tuple(observers)
        self.policy = policy
        self._consult = None if policy is FOLLOW_PLAN else policy.decide
        # A run that asks a policy records as it goes: replaying it would ask again.
        self.recording = recording or bool(self.observers) or self._consult is not None
        self.log: list[RawEvent] = []
        self.flights = Flights(model, factors)
        self.phases = phases(model, factors)
        self.unload_times = unload_times(model, factors)
        #: The legs in full, for the ``leg`` events (the same phases, from the closed form).
        self.legs = leg_profiles(scenario, plan, factors) if self.recording else model.legs
        self.home = return_leg_profile(
            scenario,
            model.legs[-1] if model.legs else None,
            1.0 if factors is None else factors.return_leg,
        )
        #: Each release so far: its UAVs and when they took off (s).
        self.released: list[tuple[range, float]] = []
        #: The stop the carrier is at or last left.
        self.at_stop: int | None = None
        self.done = self.env.event()
        self._collect_setup()
        if self.recording:
            self.emit(
                "start",
                MISSION,
                scenario=scenario.name,
                planner=plan.planner,
                stops=len(plan.stops),
                uavs=scenario.task_count,
            )
        self.carrier_process = self.env.process(self.carrier())

    def _collect_setup(self) -> None:
        model = self.model
        count = len(model.tasks)
        #: Per UAV, its status (kept for recovered UAVs; one-way ones are derived).
        self.status: list[str] = [CARRIED] * count
        self.round_trips: dict[int, Flight] = {}
        #: Per recovered UAV, the times its round trip reached (served, returning, waiting).
        self.times: dict[int, dict[str, float]] = {}
        self.queues: list[list[tuple[float, int, int]]] = [[] for _ in model.plan.stops]
        self.remaining = [len(uavs) for uavs in model.recoveries]
        self.collected: list[CollectUAV] = []
        self.carrier_wait = 0.0
        self.wake: simpy.Event | None = None
        #: A run with recovered UAVs stops when everything has ended (each UAV, the drive
        #: home), since the batteries of stowed UAVs stay scheduled; a run without any
        #: simply runs out of events.
        self.until_done = any(model.recovered(u) for u in range(count))
        self.pending = count + (self.home is not None) if self.until_done else 0
        #: Whether one-way flights report their end (to the log, a policy or the count).
        self.follow_flights = self.recording or self.until_done

    # The event log ----------------------------------------------------------------

    def emit(self, kind: str, entity: str, **data: Any) -> None:
        raw = (self.env.now, kind, entity, data)
        self.log.append(raw)
        if self.observers:
            event = Event(*raw)
            for observer in self.observers:
                observer(event)

    def emit_leg(self, index: int, leg: LegProfile) -> None:
        """The ``leg`` event: the whole profile of leg ``index``."""
        self.emit("leg", CARRIER, **leg_event(index, leg))

    # Decisions -----------------------------------------------------------------------

    def decide(self, kind: str, uavs: tuple[int, ...] = ()) -> None:
        """A decision event: ask the policy (the default follows the plan unasked)."""
        if self._consult is None:
            return
        action = self._consult(Decision(kind, self.env.now, self.at_stop, uavs), _State(self))
        if action is not Action.FOLLOW_PLAN:
            raise ValueError(
                f"policy {self.policy!r} answered {action!r} at {kind} (t = {self.env.now:g} s); "
                "this model can only follow the plan"
            )

    # The carrier ---------------------------------------------------------------------

    def carrier(self) -> Generator[simpy.Event, Any, None]:
        """For each stop: drive the leg, arrive, unload and release, land the UAVs it
        recovers, depart; then home."""
        env, recording, model = self.env, self.recording, self.model
        timeout, launch = env.timeout, self.launch
        unload_times = iter(self.unload_times)
        for index, (leg, durations) in enumerate(zip(self.legs, self.phases, strict=True)):
            if recording:
                self.emit_leg(index, leg)
            for phase, duration in zip(PHASES, durations, strict=True):
                if duration > 0.0:
                    if recording:
                        self.emit(phase, CARRIER, leg=index, duration=duration)
                    yield timeout(duration)
            self.at_stop = index
            if recording:
                self.emit("arrive", CARRIER, stop=index, position=list(leg.end))
            self.decide("arrive")
            for uavs in model.releases[index]:
                duration = next(unload_times)
                if recording:
                    self.emit("unload", CARRIER, stop=index, uavs=list(uavs), duration=duration)
                yield timeout(duration)
                released = env.event()
                released.callbacks.append(launch)
                released.succeed(uavs)
                self.decide("launch", tuple(uavs))
            if model.recoveries[index]:
                yield from self.land_all(index)
            if recording:
                self.emit("depart", CARRIER, stop=index)
        if self.home is not None:
            index, leg = len(self.legs), self.home
            if recording:
                self.emit_leg(index, leg)
            for phase, duration in zip(
                PHASES,
                (leg.turn_time, leg.accelerate_time, leg.cruise_time, leg.decelerate_time),
                strict=True,
            ):
                if duration > 0.0:
                    if recording:
                        self.emit(phase, CARRIER, leg=index, duration=duration)
                    yield timeout(duration)
            if recording:
                self.emit("home", CARRIER, leg=index, position=list(leg.end))
            if self.until_done:
                self.finish()

    def land_all(self, stop: int) -> Generator[simpy.Event, Any, None]:
        """Land the UAVs ``stop`` recovers, first come first served, until each is stowed or
        lost; a UAV whose turn comes too late to land before its battery runs out never
        takes the pad (it is lost when the battery runs out)."""
        env, recording = self.env, self.recording
        recover_time = self.scenario.carrier.recover_time
        launched = env.now
        queue = self.queues[stop]
        while self.remaining[stop] > 0:
            if not queue:
                self.wake = env.event()
                yield self.wake
                self.wake = None
                continue
            _, task, uav = heapq.heappop(queue)
            if self.status[uav] != HOVERING:
                continue  # lost while it hovered
            flight = self.round_trips[uav]
            start = env.now
            self.remaining[stop] -= 1
            if start >= flight.dies or start + recover_time > flight.dies:
                self.status[uav] = DOOMED
                continue
            self.status[uav] = LANDING
            if recording:
                self.emit("landing", uav_entity(uav), task=task, stop=stop)
            if recover_time > 0.0:
                yield env.timeout(recover_time)
            self.stow(uav, flight, start)
        self.carrier_wait += env.now - launched

    # Flights ------------------------------------------------------------------------

    def launch(self, released: simpy.Event) -> None:
        """The released UAVs take off. A one-way flight is a timeout of its duration;
        observed, it reports its end (:meth:`arrive`), unobserved, it is a plain timeout.
        A recovered UAV starts its round trip (:meth:`start_round_trip`)."""
        timeout, duration = self.env.timeout, self.flights.duration
        uavs = cast(range, released.value)
        self.released.append((uavs, self.env.now))
        model = self.model
        for uav in uavs:
            if model.recovered(uav):
                self.start_round_trip(uav)
            elif self.follow_flights:
                if self.recording:
                    self.emit_launch(uav)
                timeout(duration[uav], uav).callbacks.append(self.arrive)
            else:
                timeout(duration[uav])

    def arrive(self, flight: simpy.Event) -> None:
        """A followed one-way flight ended: the UAV reached its task, or ran dry."""
        uav = cast(int, flight.value)
        task = self.model.tasks[uav]
        if self.until_done:
            self.finish()
        if not self.recording:
            if not self.flights.arrives[uav]:
                self.decide("lost", (uav,))
            return
        if self.flights.arrives[uav]:
            self.emit(
                "arrival",
                uav_entity(uav),
                task=task,
                position=list(self.scenario.tasks[task]),
                energy_left=self.flights.energy_left[uav],
            )
        else:
            where = self.model.depletion_position(uav, float(self.flights.max_distance[uav]))
            self.emit("depleted", uav_entity(uav), task=task, position=list(where))
            self.decide("lost", (uav,))

    def emit_launch(self, uav: int) -> None:
        model, flights = self.model, self.flights
        stop = model.stop_point(model.stops[uav])
        self.emit(
            "launch",
            uav_entity(uav),
            task=model.tasks[uav],
            stop=model.stops[uav],
            position=[stop[0], stop[1], 0.0],
            target=list(self.scenario.tasks[model.tasks[uav]]),
            speed=float(flights.speed[uav]),
            drain_rate=flights.drain_rate[uav],
        )

    def start_round_trip(self, uav: int) -> None:
        """A recovered UAV takes off: its battery starts (an event at launch + endurance)
        and it flies out."""
        env, model, factors = self.env, self.model, self.factors
        task = model.tasks[uav]
        flight = model.round_trip(
            uav,
            env.now,
            1.0 if factors is None else float(factors.flight[task]),
            1.0 if factors is None else factors.service_factor(task),
        )
        self.round_trips[uav] = flight
        self.times[uav] = {}
        self.status[uav] = FLYING
        _Late(env, self.scenario.uav.endurance, BATTERY, uav).callbacks.append(self.run_dry)
        if self.recording:
            origin = model.stop_point(model.stops[uav])
            self.emit(
                "launch",
                uav_entity(uav),
                task=task,
                stop=model.stops[uav],
                recover_stop=model.recover_stops[uav],
                position=[origin[0], origin[1], 0.0],
                target=list(self.scenario.tasks[task]),
                speed=flight.speed,
                drain_rate=1.0 / self.scenario.uav.endurance,
            )
        self.fly_phase(uav, 0)

    def fly_phase(self, uav: int, phase: int) -> None:
        """Start phase ``phase`` of the round trip (out, service, back), each only if the
        battery lasts until its end (else the battery event finds the UAV flying)."""
        flight = self.round_trips[uav]
        while phase < len(ROUND_TRIP):
            duration, end = (
                (flight.out, flight.served),
                (flight.service, flight.returning),
                (flight.back, flight.reached),
            )[phase]
            if end > flight.dies:
                return
            if phase == 2:
                # The arrival at the ground point fires in a band after the ordinary events
                # of its instant, in task order: arrivals of one instant queue in task order.
                task = self.model.tasks[uav]
                priority = SETTLE + (task + 1.0) / (self.scenario.task_count + 2.0)
                _Late(self.env, duration, priority, (uav, phase)).callbacks.append(self.phase_done)
                return
            if duration > 0.0:
                self.env.timeout(duration, (uav, phase)).callbacks.append(self.phase_done)
                return
            self.reach_phase_end(uav, phase)
            phase += 1

    def phase_done(self, event: simpy.Event) -> None:
        uav, phase = cast(tuple[int, int], event.value)
        self.reach_phase_end(uav, phase)
        if phase + 1 < len(ROUND_TRIP):
            self.fly_phase(uav, phase + 1)

    def reach_phase_end(self, uav: int, phase: int) -> None:
        """The UAV reached its task (``serving``), finished serving (``returning``) or
        reached its recovery stop's ground point (``waiting``), where it hovers."""
        kind = ROUND_TRIP[phase]
        self.times[uav][kind] = self.env.now
        model = self.model
        task = model.tasks[uav]
        home = model.stop_point(model.recover_stops[uav])
        if self.recording:
            entity = uav_entity(uav)
            if kind == "serving":
                self.emit("serving", entity, task=task, position=list(self.scenario.tasks[task]))
            elif kind == "returning":
                self.emit(
                    "returning",
                    entity,
                    task=task,
                    position=list(self.scenario.tasks[task]),
                    target=[home[0], home[1], 0.0],
                    speed=self.round_trips[uav].speed,
                )
            else:
                self.emit(
                    "waiting",
                    entity,
                    task=task,
                    stop=model.recover_stops[uav],
                    position=[home[0], home[1], 0.0],
                )
        if kind == "waiting":
            self.status[uav] = HOVERING
            stop = model.recover_stops[uav]
            heapq.heappush(self.queues[stop], (self.round_trips[uav].reached, task, uav))
            self.notify(stop)

    def notify(self, stop: int) -> None:
        """Wake the carrier if it waits for landings at ``stop``."""
        if self.wake is not None and self.at_stop == stop and not self.wake.triggered:
            self.wake.succeed()

    def stow(self, uav: int, flight: Flight, landing: float) -> None:
        """The UAV's landing ended: it is aboard again."""
        model = self.model
        stowed = self.env.now
        self.status[uav] = STOWED
        task, stop = model.tasks[uav], model.recover_stops[uav]
        if self.recording:
            energy = max(0.0, 1.0 - (stowed - flight.launch) / self.scenario.uav.endurance)
            self.emit("stowed", uav_entity(uav), task=task, stop=stop, energy_left=energy)
        self.record(uav, flight, landing=landing, stowed=stowed)
        self.decide("landing", (uav,))
        self.finish()

    def run_dry(self, battery: simpy.Event) -> None:
        """A recovered UAV's battery ran out: unless it is aboard or landing, it is lost
        where it is (on a flight leg, at its task, or hovering)."""
        uav = cast(int, battery.value)
        status = self.status[uav]
        if status in (STOWED, LANDING):
            return
        model = self.model
        stop = model.recover_stops[uav]
        if status != DOOMED:  # a doomed UAV was already given up by the carrier
            self.remaining[stop] -= 1
            self.notify(stop)
        self.status[uav] = LOST
        flight = self.round_trips[uav]
        where = model.lost_position(uav, flight)
        task = model.tasks[uav]
        if self.recording:
            self.emit("lost", uav_entity(uav), task=task, position=list(where))
        self.record(uav, flight, lost_at=self.env.now, lost_position=where)
        self.decide("lost", (uav,))
        self.finish()

    def record(
        self,
        uav: int,
        flight: Flight,
        *,
        landing: float | None = None,
        stowed: float | None = None,
        lost_at: float | None = None,
        lost_position: Point3 | None = None,
    ) -> None:
        """The result of a recovered UAV that was stowed or lost: the times its round trip
        reached (None for the phases it did not finish) and how it ended."""
        model, times = self.model, self.times[uav]
        self.collected.append(
            CollectUAV(
                uav=uav,
                task=model.tasks[uav],
                stop=model.stops[uav],
                recover_stop=model.recover_stops[uav],
                launch=flight.launch,
                served=times.get("serving"),
                returning=times.get("returning"),
                reached=times.get("waiting"),
                landing=landing,
                stowed=stowed,
                lost_at=lost_at,
                lost_position=lost_position,
                endurance=self.scenario.uav.endurance,
            )
        )

    def finish(self) -> None:
        """One more of what the run waits for has ended (a recovered UAV, the drive home)."""
        self.pending -= 1
        if self.pending == 0 and not self.done.triggered:
            self.done.succeed()

    # Results ---------------------------------------------------------------------------

    def execute(self) -> Outcome:
        if self.until_done:
            self.env.run(until=self.done)
        else:
            self.env.run()
        outcome = self.outcome()
        unbind(self.env)
        return outcome

    def results(self) -> tuple[UAVResult, ...]:
        """Every UAV's :class:`~dessim.results.UAVResult`, in launch order: a one-way flight
        ends when its timeout fires, at take-off + duration (SimPy's own addition)."""
        model, flights = self.model, self.flights
        collected = {u.uav: u.result() for u in self.collected}
        launches = [0.0] * len(model.tasks)
        for uavs, time in self.released:
            launches[uavs.start : uavs.stop] = [time] * len(uavs)
        results = []
        for uav, (task, stop, launch, duration, arrives, energy) in enumerate(
            zip(
                model.tasks,
                model.stops,
                launches,
                flights.duration,
                flights.arrives.tolist(),
                flights.energy_left,
                strict=True,
            )
        ):
            if uav in collected:
                results.append(collected[uav])
            elif arrives:
                results.append(
                    UAVResult(uav, task, stop, launch, launch + duration, None, None, energy)
                )
            else:
                where = model.depletion_position(uav, float(flights.max_distance[uav]))
                results.append(
                    UAVResult(uav, task, stop, launch, None, launch + duration, where, 0.0)
                )
        return tuple(results)

    def failed(self) -> list[int]:
        """The UAVs that ran dry or were lost, in launch order."""
        model = self.model
        lost = {u.uav for u in self.collected if u.lost}
        return [
            uav
            for uav in range(len(model.tasks))
            if uav in lost or (not model.recovered(uav) and not self.flights.arrives[uav])
        ]

    def outcome(self) -> Outcome:
        """The run's outcome: the makespan is when the last thing happened (the last
        flight ended, the last UAV was stowed or lost, or the carrier got back)."""
        makespan = self.env.now
        distance = self.model.carrier_distance
        if self.home is not None:
            distance += self.home.distance
        failed = self.failed()
        success = not failed
        summary = None
        if self.model.collect:
            summary = CollectSummary(
                tuple(sorted(self.collected, key=lambda u: u.uav)), self.carrier_wait
            )
        if not self.recording:
            return _LazyOutcome(self, makespan, distance, success, len(failed), summary)
        self.emit("end", MISSION, makespan=makespan, success=success, failed=failed)
        return Outcome(makespan, distance, success, self.results(), tuple(self.log), summary)


class _State:
    """What a policy sees of a run (:class:`dessim.policy.MissionState`): the clock, the
    carrier's stop and each UAV's status so far; never the run's random factors."""

    __slots__ = ("_run",)

    def __init__(self, run: _Run) -> None:
        self._run = run

    @property
    def time(self) -> float:
        return self._run.env.now

    @property
    def stop(self) -> int | None:
        return self._run.at_stop

    @property
    def uav_status(self) -> Sequence[str]:
        run = self._run
        status = list(run.status)
        now, model = run.env.now, run.model
        for uavs, launched in run.released:
            for uav in uavs:
                if not model.recovered(uav):
                    ended = now >= launched + run.flights.duration[uav]
                    arrived = bool(run.flights.arrives[uav])
                    status[uav] = (ARRIVED if arrived else DEPLETED) if ended else FLYING
        return tuple(status)


class _LazyOutcome(Outcome):
    """The outcome of a run without observers: the per-UAV results are built on first
    use, and the event log by replaying the run (same inputs, same events)."""

    _run: _Run
    _failed: int

    def __init__(
        self,
        run: _Run,
        makespan: float,
        carrier_distance: float,
        success: bool,
        failed_uavs: int,
        collect: CollectSummary | None,
    ) -> None:
        # Outcome is frozen; uavs and raw_events are the cached properties below.
        object.__setattr__(self, "makespan", makespan)
        object.__setattr__(self, "carrier_distance", carrier_distance)
        object.__setattr__(self, "success", success)
        object.__setattr__(self, "collect", collect)
        object.__setattr__(self, "_run", run)
        object.__setattr__(self, "_failed", failed_uavs)

    @cached_property
    def uavs(self) -> tuple[UAVResult, ...]:
        return self._run.results()

    @cached_property
    def raw_events(self) -> tuple[RawEvent, ...]:
        run = self._run
        return run_mission(run.model, run.factors, record=True, policy=run.policy).raw_events

    @property
    def failed_uavs(self) -> int:
        return self._failed


def run_mission(
    model: MissionModel,
    factors: Factors | None = None,
    observers: Iterable[Observer] = (),
    *,
    record: bool = False,
    policy: Policy = FOLLOW_PLAN,
) -> Outcome:
    """One replication of a prepared mission (``factors=None``: no noise). ``observers``
    see every event as it happens; ``record`` builds the event log without any."""
    return _Run(model, factors, observers, record, policy).execute()


@contextmanager
def paused_gc() -> Iterator[None]:
    """Pause Python's cyclic garbage collector for a batch of replications, then restore it.

    Safe because a run leaves no reference cycle (the callbacks and the carrier's
    generator are released as the run ends, and :func:`unbind` breaks SimPy's own;
    ``tests/model/test_lean.py`` checks that a collection after a run finds nothing of
    it), so reference counting frees each replication as soon as it is done and memory
    does not grow. Cycles that other code makes meanwhile wait, bounded by the batch,
    for the first collection after the collector is restored, which runs as usual. A
    collector that was disabled before stays disabled.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def simulate(
    scenario: Scenario,
    plan: Plan,
    factors: Factors | None = None,
    observers: Iterable[Observer] = (),
    policy: Policy = FOLLOW_PLAN,
) -> Outcome:
    """Run the mission in SimPy; ``factors=None`` means no noise.

    ``observers`` are called with every :class:`~dessim.events.Event` as it happens; the
    outcome carries the full event log too (without observers it is replayed on first
    use, from the same ``factors``: change none of their arrays in between). ``policy``
    is asked at every decision event (:mod:`dessim.policy`); the default follows the plan.
    """
    return run_mission(mission_model(scenario, plan), factors, observers, policy=policy)
