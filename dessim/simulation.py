"""The SimPy discrete-event mission model.

A deploy mission is one SimPy process and one timeout per flight:

- the **carrier** process turns, accelerates, cruises and decelerates as separate timed
  phases (:func:`drive`), then unloads (τ once per stop, or τ per UAV) and after each
  unload *releases* the UAVs it unloaded (one SimPy event);
- the release starts each released UAV's **flight**: a timeout of the flight's duration,
  after which the UAV either arrives at its task or has run its battery dry
  (carried → flying → arrived | depleted). The battery drains while the UAV flies: per
  metre under ``battery: distance``, per second under ``endurance``; the duration, the
  verdict and the charge left come from :mod:`dessim.kinematics` before the flight
  starts (:class:`Flights`), since nothing can change them in flight.

Times are seconds, positions metres. All motion comes from :mod:`dessim.kinematics`,
and the random factors are given up front (:class:`dessim.noise.Factors`), so with the
same factors this model and the closed form of :mod:`dessim.schedule` agree to 1e-9 s.

The model pays only for what is read. Events (:mod:`dessim.events`) are built only when
observers are attached; an outcome's :attr:`Outcome.events` of a run without observers
replays the run, recording, on first use. The per-UAV results are built on first use as
well, so a study that reads the makespan, distance and success of each replication
allocates no per-event object of ours. What no factor changes is prepared once per
scenario and plan (:class:`DeployModel`, :func:`deploy_model`). :func:`paused_gc` pauses
Python's cyclic garbage collector around a batch of replications: a run leaves no
reference cycle (:func:`unbind`), so reference counting frees all of it.
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Generator, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from types import MethodType
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import simpy

from dessim.events import CARRIER, MISSION, Event, Observer, uav_entity
from dessim.kinematics import (
    LegProfile,
    battery_drain_rate,
    drive_phases_array,
    flight_distance,
    flight_endurance_array,
    flight_position,
    within_range_array,
)
from dessim.noise import Factors
from dessim.plan import Plan
from dessim.scenario import Point3, Scenario
from dessim.schedule import UAVResult, leg_profiles, return_leg_profile

if TYPE_CHECKING:
    from dessim.collect import CollectSummary

RawEvent = tuple[float, str, str, dict[str, Any]]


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


class _Mission:
    """Shared state of one run: the environment, the event log and the observers.

    With ``recording`` False no event is built (the model's processes test it before
    they emit); a run with observers always records.
    """

    def __init__(
        self,
        scenario: Scenario,
        plan: Plan,
        factors: Factors | None,
        observers: Iterable[Observer],
        recording: bool = True,
    ) -> None:
        self.env = simpy.Environment()
        self.scenario = scenario
        self.plan = plan
        self.factors = factors
        self.observers = tuple(observers)
        self.recording = recording or bool(self.observers)
        self.log: list[RawEvent] = []

    def emit(self, kind: str, entity: str, **data: Any) -> None:
        raw = (self.env.now, kind, entity, data)
        self.log.append(raw)
        if self.observers:
            event = Event(*raw)
            for observer in self.observers:
                observer(event)

    def emit_start(self) -> None:
        """The mission's first event: what is run (the same for both missions)."""
        self.emit(
            "start",
            MISSION,
            scenario=self.scenario.name,
            planner=self.plan.planner,
            stops=len(self.plan.stops),
            uavs=self.scenario.task_count,
        )


#: A leg's timed phases, in order.
PHASES = ("turn", "accelerate", "cruise", "decelerate")


def emit_leg(mission: _Mission, index: int, leg: LegProfile) -> None:
    """The ``leg`` event: the whole profile of leg ``index``."""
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


def drive(mission: _Mission, index: int, leg: LegProfile) -> Generator[simpy.Event, Any, None]:
    """Drive one leg: the ``leg`` event with its whole profile, then each timed phase."""
    env, recording = mission.env, mission.recording
    if recording:
        emit_leg(mission, index, leg)
    for phase, duration in zip(
        PHASES,
        (leg.turn_time, leg.accelerate_time, leg.cruise_time, leg.decelerate_time),
        strict=True,
    ):
        if duration > 0.0:
            if recording:
                mission.emit(phase, CARRIER, leg=index, duration=duration)
            yield env.timeout(duration)


def drive_home(mission: _Mission, index: int, leg: LegProfile) -> Generator[simpy.Event, Any, None]:
    """The return leg of ``carrier.return_to_start`` (leg number ``index``, one past the
    last stop's), ending with the ``home`` event at the start."""
    yield from drive(mission, index, leg)
    if mission.recording:
        mission.emit("home", CARRIER, leg=index, position=list(leg.end))


class Flights:
    """Every UAV's flight in one replication, in launch order.

    v_R is scaled by the task's flight factor; the battery's reach and endurance are
    :func:`dessim.kinematics.flight_endurance`, the verdict
    :func:`dessim.kinematics.within_range` (their array forms give the same floats).
    ``duration`` is each flight's time (s): to the task when it arrives, else until the
    battery runs dry. Nothing in flight changes them, so they are known at take-off.
    """

    def __init__(self, model: DeployModel, factors: Factors | None) -> None:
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
            self.arrives = within_range_array(model.distance, self.max_distance)
            self.flight = model.distance / self.speed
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


class DeployModel:
    """The deploy mission of one scenario and plan, ready to run replications.

    Holds what no factor changes: each UAV's task, stop and flight distance in launch
    order (the plan's stops in turn, each stop's tasks in unloading order), the UAVs
    each unload releases, and the legs' geometry. :meth:`run` is one replication. The
    plan must serve each task once (:func:`dessim.plan.check_plan`).
    """

    def __init__(self, scenario: Scenario, plan: Plan) -> None:
        self.scenario, self.plan = scenario, plan
        per_stop = scenario.carrier.unload == "per_stop"
        #: Per UAV (launch order): its task and its stop.
        self.tasks: list[int] = []
        self.stops: list[int] = []
        #: Per stop, the UAVs each of its unloads releases (one unload, or one per UAV).
        self.releases: list[list[range]] = []
        for index, stop in enumerate(plan.stops):
            uavs = range(len(self.tasks), len(self.tasks) + len(stop.tasks))
            self.releases.append([uavs] if per_stop else [range(uav, uav + 1) for uav in uavs])
            self.tasks.extend(stop.tasks)
            self.stops.extend([index] * len(stop.tasks))
        self.unload_count = sum(len(releases) for releases in self.releases)
        self.task_index = np.array(self.tasks, dtype=np.int64)
        #: Per UAV, the length of its flight (m).
        self.distance = np.array(
            [
                flight_distance(plan.stops[stop].position, scenario.tasks[task])
                for task, stop in zip(self.tasks, self.stops, strict=True)
            ],
            dtype=float,
        )
        #: The legs without noise: a speed factor changes a leg's drive phases only,
        #: never its length, bearing or turn (as in :func:`dessim.batch.evaluate_block`).
        self.legs = leg_profiles(scenario, plan)
        self.leg_distance = np.array([leg.distance for leg in self.legs], dtype=float)
        self.turn_time = [leg.turn_time for leg in self.legs]
        self.carrier_distance = sum(leg.distance for leg in self.legs)

    def phases(self, factors: Factors | None) -> list[tuple[float, float, float, float]]:
        """Per leg, its (turn, accelerate, cruise, decelerate) seconds under ``factors``
        (v_C^max scaled by the leg's factor): :func:`dessim.kinematics.carrier_leg`'s
        phases, by :func:`dessim.kinematics.drive_phases_array`."""
        carrier = self.scenario.carrier
        stops = len(self.legs)
        if factors is None:
            speed = np.full(stops, carrier.max_speed * 1.0)
        else:
            speed = carrier.max_speed * np.asarray(factors.leg, dtype=float)[:stops]
        with np.errstate(all="ignore"):
            ramp, cruise = drive_phases_array(self.leg_distance, speed, carrier.acceleration)
        ramps = ramp.tolist()
        return list(zip(self.turn_time, ramps, cruise.tolist(), ramps, strict=True))

    def unload_times(self, factors: Factors | None) -> list[float]:
        """Every unload's τ (s), in order (one per stop, or one per UAV in launch order)."""
        tau = self.scenario.carrier.unload_time
        if factors is None:
            return [tau * 1.0] * self.unload_count
        times: list[float] = (
            tau * np.asarray(factors.unload, dtype=float)[: self.unload_count]
        ).tolist()
        return times

    def run(
        self,
        factors: Factors | None = None,
        observers: Iterable[Observer] = (),
        *,
        record: bool = False,
    ) -> Outcome:
        """One replication (``factors=None``: no noise). ``observers`` see every event as
        it happens; ``record`` builds the event log without any."""
        deployment = _Deployment(self, factors, observers, record)
        deployment.env.run()
        outcome = deployment.outcome()
        unbind(deployment.env)
        return outcome


def unbind(env: simpy.Environment) -> None:
    """Break the one reference cycle of a finished run: SimPy binds its event factories
    (``env.timeout``, ``env.event``, …) to each environment as attributes of the
    environment itself (``BoundClass.bind_early``). Without them the class's descriptors
    still work, and reference counting frees the environment."""
    attributes = vars(env)
    for name, value in list(attributes.items()):
        if isinstance(value, MethodType) and value.__self__ is env:
            del attributes[name]


class _Deployment(_Mission):
    """One run of a :class:`DeployModel`: the carrier process and the flights."""

    def __init__(
        self,
        model: DeployModel,
        factors: Factors | None,
        observers: Iterable[Observer],
        recording: bool,
    ) -> None:
        scenario, plan = model.scenario, model.plan
        super().__init__(scenario, plan, factors, observers, recording)
        self.model = model
        self.flights = Flights(model, factors)
        self.phases = model.phases(factors)
        self.unload_times = model.unload_times(factors)
        #: The legs in full, for the ``leg`` events (the same phases, from the closed form).
        self.legs = leg_profiles(scenario, plan, factors) if self.recording else model.legs
        self.home = return_leg_profile(
            scenario,
            model.legs[-1] if model.legs else None,
            1.0 if factors is None else factors.return_leg,
        )
        #: Each release so far: its UAVs and when they took off (s).
        self.released: list[tuple[range, float]] = []
        if self.recording:
            self.emit_start()
        self.env.process(self.carrier())

    def carrier(self) -> Generator[simpy.Event, Any, None]:
        """For each stop: drive the leg, arrive, unload and release, depart; then home."""
        env, recording = self.env, self.recording
        timeout, launch = env.timeout, self.launch
        unload_times = iter(self.unload_times)
        for index, (leg, phases) in enumerate(zip(self.legs, self.phases, strict=True)):
            if recording:
                emit_leg(self, index, leg)
            for phase, duration in zip(PHASES, phases, strict=True):
                if duration > 0.0:
                    if recording:
                        self.emit(phase, CARRIER, leg=index, duration=duration)
                    yield timeout(duration)
            if recording:
                self.emit("arrive", CARRIER, stop=index, position=list(leg.end))
            for uavs in self.model.releases[index]:
                duration = next(unload_times)
                if recording:
                    self.emit("unload", CARRIER, stop=index, uavs=list(uavs), duration=duration)
                yield timeout(duration)
                released = env.event()
                released.callbacks.append(launch)
                released.succeed(uavs)
            if recording:
                self.emit("depart", CARRIER, stop=index)
        if self.home is not None:
            yield from drive_home(self, len(self.legs), self.home)

    def launch(self, released: simpy.Event) -> None:
        """The released UAVs take off: each flight is a timeout of its duration. Observed,
        a flight reports its end (:meth:`land`); unobserved, it is a plain timeout."""
        timeout, duration = self.env.timeout, self.flights.duration
        uavs = cast(range, released.value)
        self.released.append((uavs, self.env.now))
        if self.recording:
            for uav in uavs:
                self.emit_launch(uav)
                timeout(duration[uav], uav).callbacks.append(self.land)
        else:
            for seconds in duration[uavs.start : uavs.stop]:
                timeout(seconds)

    def land(self, flight: simpy.Event) -> None:
        """An observed flight ended: the UAV reached its task, or its battery ran dry."""
        uav = cast(int, flight.value)
        task = self.model.tasks[uav]
        if self.flights.arrives[uav]:
            self.emit(
                "arrival",
                uav_entity(uav),
                task=task,
                position=list(self.scenario.tasks[task]),
                energy_left=self.flights.energy_left[uav],
            )
        else:
            where = self.failure_position(uav)
            self.emit("depleted", uav_entity(uav), task=task, position=list(where))

    def failure_position(self, uav: int) -> Point3:
        model = self.model
        stop, task = (
            model.plan.stops[model.stops[uav]].position,
            self.scenario.tasks[model.tasks[uav]],
        )
        return flight_position(stop, task, float(self.flights.max_distance[uav]))

    def emit_launch(self, uav: int) -> None:
        model, flights = self.model, self.flights
        stop = model.plan.stops[model.stops[uav]].position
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

    def results(self) -> tuple[UAVResult, ...]:
        """Every UAV's :class:`~dessim.schedule.UAVResult`, in launch order: its flight
        ends when its timeout fires, at take-off + duration (SimPy's own addition)."""
        model, flights = self.model, self.flights
        launches = [0.0] * len(model.tasks)
        for uavs, time in self.released:
            launches[uavs.start : uavs.stop] = [time] * len(uavs)
        return tuple(
            UAVResult(uav, task, stop, launch, launch + duration, None, None, energy)
            if arrives
            else UAVResult(
                uav, task, stop, launch, None, launch + duration, self.failure_position(uav), 0.0
            )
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
            )
        )

    def outcome(self) -> Outcome:
        """The run's outcome: the makespan is when the last thing happened (the last
        flight ended or the carrier got back), the clock at the end of the run."""
        makespan = self.env.now
        distance = self.model.carrier_distance
        if self.home is not None:
            distance += self.home.distance
        success = self.flights.failed == 0
        if not self.recording:
            return _DeployOutcome(self, makespan, distance, success, self.flights.failed)
        self.emit(
            "end",
            MISSION,
            makespan=makespan,
            success=success,
            failed=np.flatnonzero(~self.flights.arrives).tolist(),
        )
        return Outcome(makespan, distance, success, self.results(), tuple(self.log))


class _DeployOutcome(Outcome):
    """The outcome of a run without observers: the per-UAV results are built on first
    use, and the event log by replaying the run (same inputs, same events)."""

    _run: _Deployment
    _failed: int

    def __init__(
        self,
        run: _Deployment,
        makespan: float,
        carrier_distance: float,
        success: bool,
        failed_uavs: int,
    ) -> None:
        # Outcome is frozen; uavs and raw_events are the cached properties below.
        object.__setattr__(self, "makespan", makespan)
        object.__setattr__(self, "carrier_distance", carrier_distance)
        object.__setattr__(self, "success", success)
        object.__setattr__(self, "_run", run)
        object.__setattr__(self, "_failed", failed_uavs)

    @cached_property
    def uavs(self) -> tuple[UAVResult, ...]:
        return self._run.results()

    @cached_property
    def raw_events(self) -> tuple[RawEvent, ...]:
        return self._run.model.run(self._run.factors, record=True).raw_events

    @property
    def failed_uavs(self) -> int:
        return self._failed


_MODELS: dict[tuple[int, int], DeployModel] = {}
_MODELS_LOCK = threading.Lock()
#: How many (scenario, plan) pairs :func:`deploy_model` keeps prepared.
MODEL_CACHE_SIZE = 8


def deploy_model(scenario: Scenario, plan: Plan) -> DeployModel:
    """The :class:`DeployModel` of these very objects, prepared once for many replications.

    Keyed by identity (scenarios and plans are frozen, and the cache holds them, so an
    id cannot be reused while its entry lives); the oldest of :data:`MODEL_CACHE_SIZE`
    entries goes first.
    """
    key = (id(scenario), id(plan))
    model = _MODELS.get(key)
    if model is None or model.scenario is not scenario or model.plan is not plan:
        model = DeployModel(scenario, plan)
        with _MODELS_LOCK:  # Dask workers may run tasks in threads
            while len(_MODELS) >= MODEL_CACHE_SIZE:
                del _MODELS[next(iter(_MODELS))]
            _MODELS[key] = model
    return model


@contextmanager
def paused_gc() -> Iterator[None]:
    """Pause Python's cyclic garbage collector for a batch of replications, then restore it.

    Safe because a deploy run leaves no reference cycle (the callbacks and the carrier's
    generator are released as the run ends, and :func:`unbind` breaks SimPy's own;
    ``tests/model/test_lean.py`` checks that a collection after a run finds nothing of
    it), so reference counting frees each replication as soon as it is done and memory
    does not grow. Cycles that other code makes meanwhile (at most a few per
    replication, e.g. a collect mission's processes) wait, bounded by the batch, for the
    first collection after the collector is restored, which runs as usual. A collector
    that was disabled before stays disabled.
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
) -> Outcome:
    """Run the mission in SimPy; ``factors=None`` means no noise.

    ``observers`` are called with every :class:`~dessim.events.Event` as it
    happens; the outcome carries the full event log too (without observers it is
    replayed on first use, from the same ``factors``: change none of their arrays in
    between). A collect mission runs the model of
    :mod:`dessim.collect_simulation`.
    """
    if scenario.mission == "collect":
        from dessim.collect_simulation import simulate_collect

        return simulate_collect(scenario, plan, factors, observers)
    return deploy_model(scenario, plan).run(factors, observers)
