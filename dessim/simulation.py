"""The SimPy discrete-event mission model: one carrier process, flights as timeouts.

This is the one discrete-event model of a mission, open loop and closed loop alike.
It runs every kind of mission (:mod:`dessim.mission`):

- the **carrier** process drives its route stop by stop: it turns, accelerates, cruises
  and decelerates as separate timed phases, arrives, unloads (τ once per stop, or τ per
  UAV) and after each unload *releases* the UAVs it unloaded (one SimPy event), which
  take off at once. Then it lands the UAVs the stop recovers, one at a time on its
  landing pad (the one shared resource), in the order they reached the stop's ground
  point (ties by task index), waiting while none is hovering; it leaves when every UAV
  assigned to the stop is stowed or lost. With ``carrier.return_to_start`` it then
  drives back to its start. Its route is the plan's stops, kept as data that a policy
  may change (below); while nothing changed, each leg and flight is the one prepared
  once per scenario and plan.
- each UAV's **flight** is a chain of timeouts. A UAV that is not recovered (a deploy
  mission's) flies one timeout of its duration, after which it has arrived at its task,
  run its battery dry or failed (carried → flying → arrived | depleted | lost); the
  duration, the verdict and the charge left come from :mod:`dessim.kinematics` before it
  starts (:class:`Flights`), since nothing can change them in flight but an abort. A
  recovered UAV flies out, serves its task and flies back (one timeout each), then
  hovers until the carrier lands it; its battery is an event at launch + endurance that
  finds it lost if it is still flying or hovering then. Unobserved (no event recorded),
  the ends of its out and service phases are noted at take-off, since nothing in the
  air changes them, and only its arrival at the ground point is an event, at the very
  instant the chain would reach (:meth:`_Run.fly_unobserved`).

Same-instant ordering is made explicit so that the result does not depend on the order
SimPy happens to process simultaneous events: a UAV's arrival at a ground point fires at
a priority between :data:`SETTLE` and :data:`BATTERY` growing with its task index (after
every ordinary event of that instant, such as the carrier finishing a landing, and in
task order among arrivals of one instant), and a battery runs dry at :data:`BATTERY`,
after all that, so a landing that ends at that very instant ends first. The UAVs of a
release take off after the carrier's own events of that instant (it departs first).

**Decisions and faults.** At each decision event (arrival at a stop, a launch, a landing,
a UAV lost, a fault) the carrier asks its policy (:mod:`dessim.policy`) what to do
next; the default, :data:`dessim.policy.FOLLOW_PLAN`, follows the plan and is not even
asked, so the open-loop run pays nothing for the hook. A policy sees a
:class:`Snapshot`: the run so far, each field computed when it is read, never a draw
still to come. Its answer (:class:`dessim.policy.Action`) changes the route: a replan
or a moved stop takes effect from the carrier's next stop (a leg under way is
finished); a spare flies from the current stop at once, or from the next one; after its
last stop an idle carrier sets out again for a stop a policy adds. The faults of
:mod:`dessim.faults` play in the same model: a launch that fails (the UAV stays aboard,
unusable), a UAV lost in flight (its failure time cuts its flight short), a weak
battery (range or endurance scaled by its factor) and carrier breakdowns (a Poisson
process over its cumulative driving seconds, turning included: it stops where it is for
the repair time). Policies other than following the plan and faults are modelled on
deploy missions; a collect mission asks its policy but can only follow the plan.

An operated run (a policy asked, or faults drawn) reports, beside the open-loop outputs
(:class:`OperationsOutcome`): ``tasks_served``, ``mission_time`` (when the last task
was served or given up), fault counts by type and the number of policy actions other
than following the plan. ``makespan`` stays the time the last thing happened (the last
flight ended, or the carrier got home); a task given up does not stop the clock before
that, and ``success`` stays "every task served". Speed factors belong to the flight to
a task (a spare to the same task meets the same factor) and to the i-th leg driven
(legs past those drawn reuse them cyclically), unload factors to the j-th unload
(cyclically too).

Times are seconds, positions metres. All motion comes from :mod:`dessim.kinematics` through
the mission's site, and the random factors are given up front
(:class:`dessim.noise.Factors`), so with the same factors this model, the closed form of
:mod:`dessim.schedule` and the batch engine agree to 1e-9 s (in fact to the bit) on
every open-loop run.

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
import math
from collections.abc import Generator, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from types import MethodType
from typing import Any, NamedTuple, cast, overload

import numpy as np
import simpy

from dessim.errors import InputError
from dessim.events import CARRIER, MISSION, Event, Observer, uav_entity
from dessim.faults import FAULT_TYPES, FaultStream
from dessim.kinematics import (
    LegProfile,
    PolylineLeg,
    battery_drain_rate,
    battery_drain_rate_array,
    flight_endurance,
    flight_endurance_array,
    leg_segments,
    legs_phases_array,
    within_range,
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
from dessim.noise import NO_NOISE, Factors, NoiseSpec
from dessim.plan import Plan
from dessim.policy import DECISION_KINDS, FOLLOW_PLAN, Action, Decision, Policy
from dessim.results import CollectSummary, CollectUAV, UAVResult
from dessim.scenario import Point2, Point3, Scenario

__all__ = [
    "MODEL_CACHE_SIZE",
    "OperationsOutcome",
    "Outcome",
    "Snapshot",
    "UAVView",
    "mission_model",
    "operate",
    "paused_gc",
    "run",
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
#: A deploy UAV whose launch failed (it stays aboard, unusable), or that was aborted.
FAILED, ABORTED = "failed", "aborted"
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


@dataclass(frozen=True)
class OperationsOutcome(Outcome):
    """An operated mission (a policy asked, or faults drawn): the open-loop outcome plus
    what reacting and faults add."""

    tasks_served: int = 0
    task_count: int = 0
    mission_time: float = 0.0
    faults: dict[str, int] = field(default_factory=dict)
    policy_actions: int = 0

    @property
    def tasks_served_fraction(self) -> float:
        return self.tasks_served / self.task_count if self.task_count else 1.0

    def operations_line(self) -> str:
        """One line for the command line: tasks served, mission time, faults, actions."""
        faults = ", ".join(f"{n} {k}" for k, n in self.faults.items() if n) or "no faults"
        return (
            f"tasks served {self.tasks_served}/{self.task_count}, mission time "
            f"{self.mission_time:.3f} s, {faults}, {self.policy_actions} policy actions"
        )

    def to_dict(self) -> dict[str, Any]:
        data = super().to_dict()
        data.update(
            tasks_served=self.tasks_served,
            tasks_served_fraction=self.tasks_served_fraction,
            mission_time=self.mission_time,
            faults=dict(self.faults),
            policy_actions=self.policy_actions,
        )
        return data


class UAVView(NamedTuple):
    """One launched (or failed at launch) UAV as a policy sees it: status, where it is
    (m) and the fraction of its battery left."""

    uav: int
    task: int
    status: str
    position: Point3
    energy: float
    launch: float


def delay_until(now: float, instant: float) -> float | None:
    """A delay d with ``now + d == instant`` in floating point (SimPy schedules an event
    at ``now + delay``), or None if there is none; ``instant`` ≥ ``now``."""
    delay = instant - now
    while now + delay < instant:
        delay = math.nextafter(delay, math.inf)
    while now + delay > instant:
        delay = math.nextafter(delay, -math.inf)
    return delay if now + delay == instant and delay >= 0.0 else None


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
        rates: list[float] = battery_drain_rate_array(
            uav.battery, uav.range, uav.speed, self.speed
        ).tolist()
        return rates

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


@lru_cache(maxsize=MODEL_CACHE_SIZE)
def planned_origins(model: MissionModel) -> list[Point2]:
    """Per planned UAV of ``model``, the position of its launch stop (kept per model)."""
    stops = model.plan.stops
    return [stops[s].position for s in model.stops]


#: Every decision kind: what a policy without ``decision_kinds`` is asked at.
ALL_DECISIONS = frozenset(DECISION_KINDS)


class _Stop:
    """A stop on the carrier's route: where it is, the tasks to launch from it, and its
    index in the plan while it is the plan's own (its leg and flights are then the
    prepared ones; a stop a policy made or moved has none). Never changed once made (the
    plan's are shared by every run of a mission model): how many of the first stop's
    tasks the carrier unloaded is the run's ``cursor``."""

    __slots__ = ("planned", "position", "tasks")

    def __init__(
        self, position: Point2, tasks: tuple[int, ...], planned: int | None = None
    ) -> None:
        self.position, self.tasks, self.planned = position, tasks, planned


@lru_cache(maxsize=MODEL_CACHE_SIZE)
def planned_route(model: MissionModel) -> tuple[_Stop, ...]:
    """The plan's stops as a route (kept per mission model; every run copies the list)."""
    return tuple(
        _Stop(stop.position, tuple(stop.tasks), index)
        for index, stop in enumerate(model.plan.stops)
    )


class _UAV:
    """A deploy UAV that left the carrier (or failed at launch) in an operated run: its
    flight, known at take-off, and how it ends (``ends``: arrived, depleted or lost at
    launch + duration). ``status`` is ``flying`` until the flight is cut short (aborted)
    or never began (failed); what it is at a given time is :meth:`status_at`. The
    model's record, never a policy's: a policy sees a :class:`UAVView` of the past."""

    __slots__ = (
        "capacity",
        "drain",
        "duration",
        "ended_at",
        "ends",
        "launch",
        "length",
        "max_distance",
        "origin",
        "speed",
        "status",
        "stop",
        "task",
        "uav",
    )

    def __init__(
        self,
        uav: int,
        task: int,
        stop: int,
        origin: Point2,
        launch: float,
        flight: tuple[float, float, float, float, float, str, float] = (
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            ARRIVED,
            1.0,
        ),
    ) -> None:
        self.uav, self.task, self.stop, self.origin, self.launch = uav, task, stop, origin, launch
        self.status = FLYING
        #: speed (m/s), length (m), reach (m), battery drain (per s), duration (s), how it
        #: ends, battery capacity factor.
        (
            self.speed,
            self.length,
            self.max_distance,
            self.drain,
            self.duration,
            self.ends,
            self.capacity,
        ) = flight
        #: When an aborted flight ended (s).
        self.ended_at = 0.0

    def status_at(self, now: float) -> str:
        """``flying`` until its flight ends, then how it ended (or ``failed``, ``aborted``)."""
        if self.status != FLYING:
            return self.status
        return self.ends if self.launch + self.duration <= now else FLYING


class _Run:
    """One replication of a :class:`~dessim.mission.MissionModel`: the carrier process,
    its route, the flights, the landing queues, the faults and the event log.

    With ``recording`` False no event is built (the model tests it before it emits).
    ``operating`` (a deploy mission with a policy to ask or faults to play) keeps a
    record of every UAV that leaves the carrier (:class:`_UAV`) for the policy's
    :class:`Snapshot` and the :class:`OperationsOutcome`; otherwise a one-way flight is a
    bare timeout and the outcome the open-loop :class:`Outcome`.
    """

    def __init__(
        self,
        model: MissionModel,
        factors: Factors | None,
        observers: Iterable[Observer],
        recording: bool,
        policy: Policy,
        noise: NoiseSpec = NO_NOISE,
        operating: bool = False,
    ) -> None:
        scenario, plan = model.scenario, model.plan
        self.env = simpy.Environment()
        self.model, self.scenario, self.plan, self.factors = model, scenario, plan, factors
        self.noise = noise
        self.site = model.site
        self.observers = tuple(observers)
        self.policy = policy
        self._consult = None if policy is FOLLOW_PLAN else policy.decide
        kinds = None if self._consult is None else getattr(policy, "decision_kinds", None)
        self.asks = ALL_DECISIONS if kinds is None else frozenset(kinds)
        self.faults = None if factors is None else factors.faults
        if model.collect and self.faults is not None:
            raise InputError("faults", COLLECT_FAULTS_REFUSAL)
        self.operating = not model.collect and (
            operating or self._consult is not None or self.faults is not None
        )
        self.recording = recording or bool(self.observers)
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
        #: The rest of the route: the plan's stops until a policy changes them.
        self.route = list(planned_route(model))
        #: How many tasks of the first stop of the route the carrier has unloaded.
        self.cursor = 0
        self.position: Point2 = scenario.carrier.start
        self.heading = scenario.carrier.heading
        self.arrived = False  # whether the carrier is at route[0] (its leg is driven)
        self.departed = True
        self.moving = False
        self.running = True  # whether the carrier process runs (it ends after its route)
        self.homebound = False
        self.leg: LegProfile | None = None
        self.leg_index = 0
        self.leg_started = 0.0
        self.legs_driven = 0
        self.unloads = 0
        self.launched = 0
        self.waiting = 0.0
        self.carrier_distance = 0.0
        self.broken: Point2 | None = None  # where the carrier stands broken down
        #: Each release so far: its UAVs and when they took off (s).
        self.released: list[tuple[range, float]] = []
        #: The stop the carrier is at or last left.
        self.at_stop: int | None = None
        self.done = self.env.event()
        self._collect_setup()
        if self.operating:
            self._operations_setup()
        if self.recording:
            self.emit(
                "start",
                MISSION,
                scenario=scenario.name,
                planner=plan.planner,
                stops=len(plan.stops),
                uavs=scenario.task_count,
            )
        begin = getattr(policy, "begin", None)
        if self._consult is not None and begin is not None:
            begin()  # a policy that keeps state starts each replication afresh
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
        self.until_done = model.any_recovered
        self.pending = count + (self.home is not None) if self.until_done else 0
        #: Whether one-way flights report their end (to the log, a policy or the count).
        self.follow_flights = self.recording or self.until_done

    def _operations_setup(self) -> None:
        """What an operated run keeps: every UAV that left, the tasks given up, the
        aboard count, the faults still to come and the realised leg factors."""
        scenario, faults = self.scenario, self.faults
        #: Per UAV that left the carrier (launch order), its record.
        #: A planned UAV on its prepared flight is kept as its planned index (with its
        #: launch time and stop in ``launch_at`` and ``stop_at``) until its record is read
        #: (:meth:`record`).
        self.uavs: list[_UAV | int] = []
        #: When each task not (yet) served by a UAV was given up (s).
        self.given_up: dict[int, float] = {}
        #: Tasks a UAV was launched to (a second launch to one is a spare).
        self.launched_once: set[int] = set()
        self.aboard = scenario.carrier.uavs
        self.launching = 0  # aboard and being unloaded: no longer spares
        #: How many legs the carrier drove to their end (their factors are realised).
        self.legs_ended = 0
        self.fault_counts = dict.fromkeys(FAULT_TYPES, 0)
        self.actions = 0
        #: More actions than this in one run is a policy caught in a loop (a bug).
        self.action_limit = 20 * (scenario.task_count + scenario.carrier.uavs) + 100
        self._stream: FaultStream | None = None
        #: Whether the carrier can break down (its drive is then cut at each breakdown).
        self.breakdowns = faults is not None and faults.spec.carrier_breakdown > 0.0
        self.driven = 0.0
        self.next_breakdown, self.repair = (
            self.stream.next_breakdown() if self.breakdowns else (math.inf, 0.0)
        )
        self.prepare_flights()

    def prepare_flights(self) -> None:
        """Each planned UAV's flight from its planned stop, with its faults, for every
        UAV at once (the formulas of :mod:`dessim.kinematics` over arrays): used when the
        UAV leaves from there (:meth:`take_off`)."""
        model, flights, faults = self.model, self.flights, self.faults
        count = len(model.tasks)
        #: Per planned UAV, the position its prepared flight leaves from.
        self.planned_origin = planned_origins(model)
        #: Per planned UAV on its prepared flight: when and from which stop it left.
        self.launch_at = [0.0] * count
        self.stop_at = [0] * count
        arrives: list[bool] = flights.arrives.tolist()
        if faults is None:
            duration = flights.duration
            ends = [ARRIVED if a else DEPLETED for a in arrives]
            capacity = [1.0] * count
            #: Per planned UAV, whether its launch fails.
            self.planned_fails: list[bool] = [False] * count
        else:
            index = model.task_index
            after = np.asarray(faults.failure_after, dtype=float)[index]
            planned = np.asarray(flights.duration, dtype=float)
            lost = after < planned
            duration = np.where(lost, after, planned).tolist()
            ends = [
                LOST if gone else ARRIVED if a else DEPLETED
                for a, gone in zip(arrives, lost.tolist(), strict=True)
            ]
            capacity = np.asarray(faults.capacity, dtype=float)[index].tolist()
            launch_u = np.asarray(faults.launch_u, dtype=float)[index]
            self.planned_fails = (launch_u < faults.spec.launch_failure).tolist()
        #: Per planned UAV: speed, length, reach, drain, duration, end, capacity.
        self.planned: list[tuple[float, float, float, float, float, str, float]] = list(
            zip(
                flights.speed.tolist(),
                model.out_length.tolist(),
                flights.max_distance.tolist(),
                flights.drain_rate,
                duration,
                ends,
                capacity,
                strict=True,
            )
        )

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
        """A decision event: ask the policy (the default follows the plan unasked) and
        carry out its answer."""
        consult = self._consult
        if consult is None or kind not in self.asks:
            return
        now = self.env.now
        state = Snapshot(self) if self.operating else _State(self)
        action = consult(Decision(kind, now, self.at_stop, uavs), state)
        if action is Action.FOLLOW_PLAN or action == Action.FOLLOW_PLAN:
            return
        if not isinstance(action, Action):
            raise ValueError(
                f"policy {self.policy!r} answered {action!r} at {kind} (t = {now:g} s): "
                "not an Action (dessim.policy.Action)"
            )
        if not self.operating:
            raise ValueError(
                f"policy {self.policy!r} answered {action!r} at {kind} (t = {now:g} s); "
                "a collect mission can only follow the plan"
            )
        self.actions += 1
        if self.actions > self.action_limit:
            raise ValueError(
                f"policy {self.policy!r} acted {self.actions} times in one run (at {kind}, "
                f"t = {now:g} s): a policy caught in a loop"
            )
        if self.recording:
            self.emit("action", CARRIER, action=action.kind, decision=kind)
        self.carry_out(action)

    def carry_out(self, action: Action) -> None:
        """Carry out a policy's action (a refusal is the policy's bug: ValueError)."""
        at_stop = self.arrived and not self.moving
        kind = action.kind
        if kind == "replan":
            pending = set(self.pending_tasks())
            planned = [t for _, tasks in action.stops for t in tasks]
            again = set(self.given_up) - pending
            if len(set(planned)) != len(planned) or not pending <= set(planned) <= pending | again:
                raise ValueError(
                    f"a replan must cover each task not yet launched {sorted(pending)} once, "
                    f"and may add tasks given up {sorted(again)} (spares); got {planned}"
                )
            if self.aboard - self.launching < len(planned):
                raise ValueError(f"{len(planned)} launches planned, but no spare UAV aboard")
            # A stop of the plan that the new route keeps keeps its prepared leg.
            kept = {stop.position: stop.planned for stop in self.route}
            self.route = [_Stop(p, tuple(tasks), kept.get(p)) for p, tasks in action.stops]
            self.cursor = 0
            self.arrived = at_stop and bool(self.route) and self.route[0].position == self.position
        elif kind == "wait":
            if action.seconds < 0.0:
                raise ValueError(f"cannot wait {action.seconds} s")
            self.waiting += action.seconds
        elif kind == "move_stop":
            assert action.position is not None
            if not self.route:
                raise ValueError("no stop left to move")
            self.route[0] = _Stop(action.position, self.route[0].tasks[self.cursor :])
            self.cursor = 0
            if at_stop and action.position != self.position:
                self.arrived = False
        elif kind == "spare":
            task = cast(int, action.task)
            if task not in self.given_up or task in self.pending_tasks():
                raise ValueError(f"task {task} needs no spare (not given up, or one is planned)")
            if self.spares_aboard() < 1:
                raise ValueError("no spare UAV aboard")
            if (at_stop or not self.route) and (not self.route or not self.arrived):
                self.route.insert(0, _Stop(self.position, ()))
                self.arrived = True
            first = self.route[0]
            self.route[0] = _Stop(
                first.position, (*first.tasks[self.cursor :], task), first.planned
            )
            self.cursor = 0
        elif kind == "abort":
            uav = self.uav_record(cast(int, action.uav))
            if uav.status_at(self.env.now) != FLYING:
                raise ValueError(f"UAV {uav.uav} is not flying")
            uav.status, uav.ended_at = ABORTED, self.env.now
            self.given_up[uav.task] = self.env.now
            if self.recording:
                where = self.end_state(uav)[0]
                self.emit("aborted", uav_entity(uav.uav), task=uav.task, position=list(where))
        else:
            raise ValueError(f"unknown action {action.kind!r}")
        if not self.running and not self.homebound and self.route:
            # The carrier had finished its route: it sets out again for the new stops.
            self.running = True
            self.carrier_process = self.env.process(self.carrier())

    @property
    def stream(self) -> FaultStream:
        """The faults drawn as the run goes (breakdowns, spares' faults), seeded on first
        use (the same draws whenever that is: :meth:`dessim.faults.FaultDraws.stream`)."""
        if self._stream is None:
            assert self.faults is not None
            self._stream = self.faults.stream()
        return self._stream

    def pending_tasks(self) -> list[int]:
        route = self.route
        if not route:
            return []
        return [*route[0].tasks[self.cursor :], *(t for stop in route[1:] for t in stop.tasks)]

    def spares_aboard(self) -> int:
        """UAVs aboard that no task still to launch needs."""
        return self.aboard - self.launching - len(self.pending_tasks())

    # The carrier ---------------------------------------------------------------------

    def carrier(self) -> Generator[simpy.Event, Any, None]:
        """Drive to each stop of the route, arrive, unload and release, land the UAVs the
        stop recovers, depart; then home. A policy may change the route meanwhile. The
        carrier yields its own timeouts (no nested generator on the way of each event)."""
        env, recording, recoveries = self.env, self.recording, self.model.recoveries
        timeout, operating, launch = env.timeout, self.operating, self.launch
        per_stop = self.scenario.carrier.unload == "per_stop"
        breakdowns = operating and self.breakdowns
        unload_times = self.unload_times
        # The plan followed as prepared and unrecorded: a leg needs neither its profile
        # nor the carrier's pose (nothing can change such a run).
        bare, phases = not operating and not recording, self.phases
        leg: LegProfile | None
        durations: Sequence[float]
        while True:
            if self.waiting > 0.0:
                seconds, self.waiting = self.waiting, 0.0
                if recording:
                    self.emit("wait", CARRIER, duration=seconds)
                yield timeout(seconds)
                continue
            route = self.route
            if not route:
                break
            stop = route[0]
            if not self.arrived:
                if bare:
                    index, leg = self.legs_driven, None
                    self.legs_driven, durations = index + 1, phases[index]
                else:
                    index, leg, durations = self.set_out(stop)
                for phase, duration in zip(PHASES, durations, strict=True):
                    if duration > 0.0:
                        if recording:
                            self.emit(phase, CARRIER, leg=index, duration=duration)
                        if breakdowns:
                            yield from self.drive_phase(duration)
                        else:
                            yield timeout(duration)
                if bare:
                    self.at_stop, self.departed, self.arrived = index, False, True
                else:
                    self.reach(stop, index, leg)
                self.decide("arrive")
                if operating:
                    continue  # the policy may have changed the route, or wait
            tasks = stop.tasks
            unloaded = False
            while self.cursor < len(tasks):
                # Unload (τ × the unload's factor), then release the UAVs unloaded: one
                # event, so they take off after the carrier's own events of the instant.
                first = self.cursor
                last = len(tasks) if per_stop else first + 1
                self.cursor = last
                count = self.unloads
                self.unloads = count + 1
                duration = (
                    unload_times[count] if count < len(unload_times) else self.unload_time(count)
                )
                uavs = range(self.launched, self.launched + last - first)
                self.launched = uavs.stop
                if recording:
                    self.emit(
                        "unload", CARRIER, stop=self.at_stop, uavs=list(uavs), duration=duration
                    )
                if operating:
                    self.launching += len(uavs)
                yield timeout(duration)
                released = env.event()
                if operating:
                    flying = self.take_off(list(tasks[first:last]), stop, uavs)
                    if flying:
                        released.callbacks.append(self.fly)
                        released.succeed(flying)
                else:
                    released.callbacks.append(launch)
                    released.succeed(uavs)
                self.decide("launch", tuple(uavs))
                if operating:
                    unloaded = True
                    break  # one batch a pass: the policy may have changed the route
            if unloaded:
                continue
            if stop.planned is not None and recoveries[stop.planned]:
                yield from self.land_all(stop.planned)
            if recording:
                self.emit("depart", CARRIER, stop=self.at_stop)
            self.departed = True
            route.pop(0)
            self.cursor = 0
            self.arrived = False
        self.running = False
        if self.scenario.carrier.return_to_start:
            self.homebound = True
            yield from self.drive_home()

    def set_out(self, stop: _Stop) -> tuple[int, LegProfile | None, Sequence[float]]:
        """The leg to ``stop`` begins: its index, its profile (None for a prepared leg the
        run does not record: built only if a policy asks where the carrier is) and its
        phases. The plan's own leg while the carrier is where and as the plan has it,
        else from the carrier's pose through the site, at v_max × the leg's factor."""
        recording = self.recording
        if not self.departed:  # a policy moved the carrier on from its stop
            if recording:
                self.emit("depart", CARRIER, stop=self.at_stop)
            self.departed = True
        index = self.legs_driven
        self.legs_driven += 1
        leg: LegProfile | None
        durations: Sequence[float]
        if stop.planned == index and (not self.operating or self.on_planned_pose(index)):
            leg = self.legs[index] if recording else None
            durations = self.phases[index]
        else:
            carrier = self.scenario.carrier
            leg = self.site.carrier_leg(
                self.position,
                stop.position,
                self.heading,
                carrier.max_speed * self.leg_factor(index),
                carrier.acceleration,
                carrier.turn_rate,
            )
            durations = (leg.turn_time, leg.accelerate_time, leg.cruise_time, leg.decelerate_time)
        if recording:
            assert leg is not None
            self.emit_leg(index, leg)
        if self.operating:
            self.leg, self.leg_index, self.leg_started, self.moving = leg, index, self.env.now, True
        return index, leg, durations

    def reach(self, stop: _Stop, index: int, leg: LegProfile | None) -> None:
        """The leg ``index`` to ``stop`` ended: the carrier arrives."""
        target = stop.position
        self.position = target
        self.heading = self.model.legs[index].heading if leg is None else leg.heading
        self.at_stop = 0 if self.at_stop is None else self.at_stop + 1
        self.departed = False
        if self.operating:
            self.moving = False
            self.legs_ended += 1
            distance = self.model.leg_distance[index] if leg is None else leg.distance
            self.carrier_distance += float(distance)
            # A replan on the way may have changed the stop; the leg ends where it went.
            self.arrived = bool(self.route) and self.route[0].position == target
        else:
            self.arrived = True
        if self.recording:
            end = leg.end if leg is not None else target
            self.emit("arrive", CARRIER, stop=self.at_stop, position=list(end))

    def on_planned_pose(self, index: int) -> bool:
        """Whether the carrier stands where and as the plan has it before leg ``index``."""
        if index == 0:
            carrier = self.scenario.carrier
            return self.position == carrier.start and self.heading == carrier.heading
        return (
            self.position == self.plan.stops[index - 1].position
            and self.heading == self.model.legs[index - 1].heading
        )

    def drive_phase(self, duration: float) -> Generator[simpy.Event, Any, None]:
        """One timed phase of a carrier that can break down: cut at each breakdown (the
        Poisson process over its driving seconds), where it stands for the repair."""
        env, left = self.env, duration
        while self.driven + left > self.next_breakdown:
            part = self.next_breakdown - self.driven
            if part > 0.0:
                yield env.timeout(part)
            self.driven, left = self.next_breakdown, left - part
            yield from self.break_down()
        yield env.timeout(left)
        self.driven += left

    def drive_home(self) -> Generator[simpy.Event, Any, None]:
        """Back to the start from where the carrier is, with the heading it arrived with
        (no final turn), at v_max × the return leg's factor."""
        index = len(self.legs) if not self.operating else self.legs_driven
        home = self.home
        if self.operating:  # from wherever the route ended
            carrier, factors = self.scenario.carrier, self.factors
            home = self.site.carrier_leg(
                self.position,
                carrier.start,
                self.heading,
                carrier.max_speed * (1.0 if factors is None else factors.return_leg),
                carrier.acceleration,
                carrier.turn_rate,
            )
        assert home is not None
        recording, breakdowns = self.recording, self.operating and self.breakdowns
        if recording:
            self.emit_leg(index, home)
        if self.operating:
            self.leg, self.leg_index, self.leg_started, self.moving = (
                home,
                index,
                self.env.now,
                True,
            )
        durations = (home.turn_time, home.accelerate_time, home.cruise_time, home.decelerate_time)
        for phase, duration in zip(PHASES, durations, strict=True):
            if duration > 0.0:
                if recording:
                    self.emit(phase, CARRIER, leg=index, duration=duration)
                if breakdowns:
                    yield from self.drive_phase(duration)
                else:
                    yield self.env.timeout(duration)
        self.moving = False
        if self.operating:
            self.carrier_distance += home.distance
            self.position = self.scenario.carrier.start
        if recording:
            self.emit("home", CARRIER, leg=index, position=list(home.end))
        if self.until_done:
            self.finish()

    def break_down(self) -> Generator[simpy.Event, Any, None]:
        """A carrier breakdown: it stands where it is for the repair time."""
        repair = self.repair
        self.fault_counts["carrier_breakdown"] += 1
        where = self.carrier_now()
        self.broken = where
        if self.recording:
            self.emit(
                "fault",
                CARRIER,
                fault="carrier_breakdown",
                position=[where[0], where[1], 0.0],
                repair=repair,
            )
        self.moving = False
        self.decide("fault")
        paused = self.env.now
        if repair > 0.0:
            yield self.env.timeout(repair)
        self.leg_started += self.env.now - paused
        self.moving, self.broken = True, None
        gap, self.repair = self.stream.next_breakdown()
        self.next_breakdown = self.driven + gap
        if self.recording:
            self.emit("repaired", CARRIER, position=[where[0], where[1], 0.0])

    def carrier_now(self) -> Point2:
        """The carrier's ground position now (on a leg, broken down, or at a stop)."""
        if self.broken is not None:
            return self.broken
        if self.moving:
            leg = self.current_leg()
            return leg.position(self.env.now - self.leg_started - leg.turn_time)
        return self.position

    def current_leg(self) -> LegProfile:
        """The leg the carrier drives (a planned one is built on first use, as
        :func:`dessim.mission.leg_profiles` builds it)."""
        if self.leg is None:
            index, carrier = self.leg_index, self.scenario.carrier
            stops = self.plan.stops
            start = carrier.start if index == 0 else stops[index - 1].position
            heading = carrier.heading if index == 0 else self.model.legs[index - 1].heading
            self.leg = self.site.carrier_leg(
                start,
                stops[index].position,
                heading,
                carrier.max_speed * self.leg_factor(index),
                carrier.acceleration,
                carrier.turn_rate,
            )
        return self.leg

    def leg_factor(self, index: int) -> float:
        """The v_max factor of the ``index``-th leg driven (cyclic past those drawn)."""
        factors = self.factors
        if factors is None:
            return 1.0
        has_extra = factors.extra_leg is not None or factors.lazy_extra_leg is not None
        drawn = len(factors.leg) * (2 if has_extra else 1)
        return factors.leg_factor(index % drawn)

    def unload_time(self, index: int) -> float:
        """The τ (s) of the ``index``-th unload past the plan's: its factor cyclic past
        those drawn (the plan's are :func:`unload_times`)."""
        tau, factors = self.scenario.carrier.unload_time, self.factors
        if factors is None:
            return tau * 1.0
        return tau * float(factors.unload[index % len(factors.unload)])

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

    # Flights of an operated run ---------------------------------------------------------

    def take_off(self, batch: list[int], stop: _Stop, uavs: range) -> list[int]:
        """UAVs ``uavs`` leave for ``batch``'s tasks from ``stop``: each one's faults (a
        launch that fails is handled here, at once: the fault, the task given up, the
        policy asked), then its flight: the prepared one (:meth:`prepare_flights`) for a
        planned UAV from its planned stop's position with a full battery, else
        :func:`dessim.kinematics.flight_endurance` from here. The UAVs that fly."""
        now, origin, at_stop = self.env.now, stop.position, cast(int, self.at_stop)
        once, planned_of = self.launched_once, self.model.uav_of_task
        prepared, origins, fails_at = self.planned, self.planned_origin, self.planned_fails
        records, given_up = self.uavs, self.given_up
        # Off the pad: no longer aboard nor being unloaded (the difference, which is all
        # a policy sees, is the same UAV by UAV).
        self.aboard -= len(batch)
        self.launching -= len(batch)
        launch_at, stop_at = self.launch_at, self.stop_at
        flying = []
        for task, uav in zip(batch, uavs, strict=True):
            spare = task in once
            once.add(task)
            planned = planned_of.get(task)
            if (
                not spare
                and planned is not None
                and origin == origins[planned]
                and prepared[planned][6] == 1.0
                and not fails_at[planned]
            ):
                launch_at[planned], stop_at[planned] = now, at_stop
                records.append(planned)
            else:
                if planned is not None and not spare and origin == origins[planned]:
                    fails, flight = fails_at[planned], prepared[planned]
                    if flight[6] != 1.0:
                        fails, flight = self.unprepared_flight(task, origin, spare)
                else:
                    fails, flight = self.unprepared_flight(task, origin, spare)
                record = _UAV(uav, task, at_stop, origin, now, flight)
                records.append(record)
                if fails:
                    self.launch_failed(record)
                    continue
            if given_up:
                given_up.pop(task, None)
            flying.append(uav)
        return flying

    def uav_record(self, uav: int) -> _UAV:
        """The record of UAV ``uav`` (built now for a planned UAV on its prepared flight)."""
        entry = self.uavs[uav]
        if isinstance(entry, _UAV):
            return entry
        record = _UAV(
            uav,
            self.model.tasks[entry],
            self.stop_at[entry],
            self.planned_origin[entry],
            self.launch_at[entry],
            self.planned[entry],
        )
        self.uavs[uav] = record
        return record

    def uav_records(self) -> list[_UAV]:
        """Every UAV that left the carrier, in launch order, as records."""
        return [self.uav_record(uav) for uav in range(len(self.uavs))]

    def launch_failed(self, record: _UAV) -> None:
        """A launch failed: the UAV stays aboard, unusable; its task is given up."""
        record.status = FAILED
        self.fault_counts["launch_failure"] += 1
        self.given_up[record.task] = record.launch
        if self.recording:
            origin = record.origin
            self.emit(
                "fault",
                uav_entity(record.uav),
                fault="launch_failure",
                task=record.task,
                stop=record.stop,
                position=[origin[0], origin[1], 0.0],
            )
        self.decide("fault", (record.uav,))

    def unprepared_flight(
        self, task: int, origin: Point2, spare: bool
    ) -> tuple[bool, tuple[float, float, float, float, float, str, float]]:
        """Whether the launch fails, and the flight to ``task`` from ``origin``: its
        faults (a spare's from the run's stream), then its reach and duration."""
        spec, faults = self.scenario.uav, self.faults
        fails, failure_after, capacity = False, math.inf, 1.0
        if faults is not None:
            if spare:
                fails, failure_after, capacity = self.stream.spare()
            else:
                fails = faults.launch_fails(task)
                failure_after = float(faults.failure_after[task])
                capacity = float(faults.capacity[task])
        factor = 1.0 if self.factors is None else float(self.factors.flight[task])
        speed = spec.speed * factor
        range_ = spec.range if capacity == 1.0 else spec.range * capacity
        max_distance, max_time = flight_endurance(spec.battery, range_, spec.speed, speed)
        length = self.site.flight_length(origin, self.scenario.tasks[task])
        arrives = within_range(length, max_distance)
        duration = length / speed if arrives else max_time
        ends = ARRIVED if arrives else DEPLETED
        if failure_after < duration:
            duration, ends = failure_after, LOST
        drain = battery_drain_rate(spec.battery, range_, spec.speed, speed)
        return fails, (speed, length, max_distance, drain, duration, ends, capacity)

    def fly(self, released: simpy.Event) -> None:
        """The released UAVs of an operated run take off: a timeout each, followed when it
        ends otherwise than at its task (a decision) or when the run records."""
        timeout, recording, records = self.env.timeout, self.recording, self.uavs
        for uav in cast(list[int], released.value):
            entry = records[uav]
            flight = self.planned[entry] if isinstance(entry, int) else None
            if flight is not None and not recording and flight[5] == ARRIVED:
                timeout(flight[4])  # a prepared flight to its task: nothing to follow
                continue
            record = self.uav_record(uav)
            if recording:
                origin = record.origin
                self.emit(
                    "launch",
                    uav_entity(uav),
                    task=record.task,
                    stop=record.stop,
                    position=[origin[0], origin[1], 0.0],
                    target=list(self.scenario.tasks[record.task]),
                    speed=record.speed,
                    drain_rate=record.drain,
                )
            if recording or record.ends != ARRIVED:
                timeout(record.duration, record).callbacks.append(self.flight_ended)
            else:
                timeout(record.duration)

    def flight_ended(self, event: simpy.Event) -> None:
        """A followed flight of an operated run ended: at its task, run dry or failed."""
        uav = cast(_UAV, event.value)
        if uav.status != FLYING:
            return  # aborted meanwhile
        task, recording = uav.task, self.recording
        where, energy = self.end_state(uav)
        if uav.ends == ARRIVED:
            if recording:
                self.emit(
                    "arrival",
                    uav_entity(uav.uav),
                    task=task,
                    position=list(where),
                    energy_left=energy,
                )
            return
        self.given_up[task] = self.env.now
        entity = uav_entity(uav.uav)
        if uav.ends == DEPLETED:
            if uav.capacity < 1.0:  # a weak battery ran dry: the battery_capacity fault
                self.fault_counts["battery_capacity"] += 1
                if recording:
                    self.emit(
                        "fault",
                        entity,
                        fault="battery_capacity",
                        task=task,
                        capacity=uav.capacity,
                        position=list(where),
                    )
            if recording:
                self.emit("depleted", entity, task=task, position=list(where))
        else:
            self.fault_counts["uav_failure"] += 1
            if recording:
                self.emit("fault", entity, fault="uav_failure", task=task, position=list(where))
                self.emit("lost", entity, task=task, position=list(where))
        self.decide("lost", (uav.uav,))

    def end_state(self, uav: _UAV) -> tuple[Point3, float]:
        """Where a UAV's flight ended (or ends) and the fraction of its battery left then."""
        origin, target = uav.origin, self.scenario.tasks[uav.task]
        status = uav.status
        if status == FAILED:
            return (origin[0], origin[1], 0.0), 1.0
        if status == ABORTED:
            elapsed = uav.ended_at - uav.launch
            where = self.site.outbound_position(origin, target, uav.speed * elapsed)
            return where, max(0.0, 1.0 - uav.drain * elapsed)
        if uav.ends == ARRIVED:
            return target, max(0.0, 1.0 - uav.drain * (uav.length / uav.speed))
        if uav.ends == DEPLETED:
            return self.site.outbound_position(origin, target, uav.max_distance), 0.0
        travelled = uav.speed * uav.duration
        where = self.site.outbound_position(origin, target, travelled)
        return where, max(0.0, 1.0 - uav.drain * uav.duration)

    # Flights of an open-loop run ---------------------------------------------------------

    def launch(self, released: simpy.Event) -> None:
        """The released UAVs take off. A one-way flight is a timeout of its duration;
        observed, it reports its end (:meth:`arrive`), unobserved, it is a plain timeout.
        A recovered UAV starts its round trip (:meth:`start_round_trip`)."""
        timeout, duration = self.env.timeout, self.flights.duration
        uavs = cast(range, released.value)
        self.released.append((uavs, self.env.now))
        if not self.follow_flights:  # a deploy run that nobody observes: plain timeouts
            for uav in uavs:
                timeout(duration[uav])
            return
        recovered = self.model.recovered_mask
        for uav in uavs:
            if recovered[uav]:
                self.start_round_trip(uav)
                continue
            if self.recording:
                self.emit_launch(uav)
            timeout(duration[uav], uav).callbacks.append(self.arrive)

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
        elif not self.fly_unobserved(uav, flight):
            self.fly_phase(uav, 0)

    def fly_unobserved(self, uav: int, flight: Flight) -> bool:
        """An unobserved round trip: the ends of its phases are known at take-off (the
        additions of :meth:`~dessim.mission.MissionModel.round_trip`, which the chain of
        timeouts repeats), so they are noted at once and only the arrival at the ground
        point is an event, at exactly ``flight.reached`` (the phases the battery does not
        last to end are left out, as in :meth:`fly_phase`). False if no delay lands on
        that instant in floating point (then the chain is flown)."""
        delay = delay_until(self.env.now, flight.reached)
        if delay is None:
            return False
        times = self.times[uav]
        for kind, end in (("serving", flight.served), ("returning", flight.returning)):
            if end > flight.dies:
                return True
            times[kind] = end
        if flight.reached > flight.dies:
            return True
        task = self.model.tasks[uav]
        priority = SETTLE + (task + 1.0) / (self.scenario.task_count + 2.0)
        _Late(self.env, delay, priority, (uav, 2)).callbacks.append(self.phase_done)
        return True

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
        outcome = self.operated_outcome() if self.operating else self.outcome()
        unbind(self.env)
        return outcome

    def operated_outcome(self) -> OperationsOutcome:
        """An operated run's outcome: the tasks served and given up, the mission time,
        faults and actions; its result per UAV that left the carrier (launch order) is
        built on first use (:meth:`operated_results`)."""
        makespan = self.env.now
        task_count = self.scenario.task_count
        served: dict[int, float] = {}
        failed = []
        tasks, planned, launch_at = self.model.tasks, self.planned, self.launch_at
        for index, uav in enumerate(self.uavs):
            if isinstance(uav, int):  # a prepared flight
                flight = planned[uav]
                task, end, duration, launch = tasks[uav], flight[5], flight[4], launch_at[uav]
                status = FLYING
            else:
                task, end, duration, launch, status = (
                    uav.task,
                    uav.ends,
                    uav.duration,
                    uav.launch,
                    uav.status,
                )
            if status == FLYING and end == ARRIVED:
                if task in served:
                    raise AssertionError(f"task {task} served twice")
                served[task] = launch + duration
            else:
                failed.append(index)
        ends = list(served.values()) + list(self.given_up.values())
        ends += [makespan] * sum(  # never launched: given up at the end
            1 for task in range(task_count) if task not in served and task not in self.given_up
        )
        success = len(served) == task_count
        mission_time = max(ends, default=0.0)
        if not self.recording:
            return _LazyOperated(self, makespan, success, len(served), mission_time, len(failed))
        self.emit("end", MISSION, makespan=makespan, success=success, failed=failed)
        return OperationsOutcome(
            makespan=makespan,
            carrier_distance=self.carrier_distance,
            success=success,
            uavs=self.operated_results(),
            raw_events=tuple(self.log),
            tasks_served=len(served),
            task_count=task_count,
            mission_time=mission_time,
            faults=dict(self.fault_counts),
            policy_actions=self.actions,
        )

    def operated_results(self) -> tuple[UAVResult, ...]:
        """A :class:`~dessim.results.UAVResult` per UAV that left the carrier, in launch
        order (a failed launch fails at its launch, an aborted flight when aborted)."""
        results = []
        for uav in self.uav_records():
            where, energy = self.end_state(uav)
            if uav.status == FLYING and uav.ends == ARRIVED:
                arrival = uav.launch + uav.duration
                results.append(
                    UAVResult(uav.uav, uav.task, uav.stop, uav.launch, arrival, None, None, energy)
                )
                continue
            if uav.status == ABORTED:
                end = uav.ended_at
            else:
                end = uav.launch + (uav.duration if uav.status == FLYING else 0.0)
            results.append(
                UAVResult(uav.uav, uav.task, uav.stop, uav.launch, None, end, where, energy)
            )
        return tuple(results)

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
        model, arrives = self.model, self.flights.arrives
        if not model.any_recovered:
            return np.flatnonzero(~arrives).tolist() if self.flights.failed else []
        lost = {u.uav for u in self.collected if u.lost}
        recovered = model.recovered_mask
        return [
            uav
            for uav in range(len(model.tasks))
            if uav in lost or (not recovered[uav] and not arrives[uav])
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


class Snapshot:
    """What a policy sees at a decision of an operated deploy run
    (:class:`dessim.policy.OperationsState`): the run so far, never a draw still to come.

    Each field is computed when it is read (a policy that reads the clock and the route
    pays for nothing else), from the run as it stands: read it during the decision. ``route``
    is the rest of the plan, ``(position, tasks)`` per stop still to launch from (the
    current stop first when the carrier is at it); ``uavs`` every UAV that left the
    carrier, in launch order; ``realised_uav_factors`` maps each task whose flight ended
    (reached it, ran dry or failed) to its UAV's speed factor (speed / v_R, known from
    where and when the flight ended), in the order the flights ended;
    ``realised_leg_factors`` are the speed factors of the legs driven to the end so far.
    ``noise`` is the noise *model* (distributions, never draws). Nothing here reads the
    run's factors or fault draws: a flight's fate shows only once its end has come.
    """

    __slots__ = ("_route", "_run", "_views", "stop", "time")

    def __init__(self, run: _Run) -> None:
        self._run = run
        #: The simulation clock (s) and the stop the carrier is at or last left.
        self.time: float = run.env.now
        self.stop: int | None = run.at_stop
        self._route: _RouteView | None = None
        self._views: _Views | None = None

    @property
    def scenario(self) -> Scenario:
        return self._run.scenario

    @property
    def noise(self) -> NoiseSpec:
        return self._run.noise

    @property
    def carrier_position(self) -> Point2:
        return self._run.carrier_now()

    @property
    def carrier_heading(self) -> float:
        run = self._run
        return run.current_leg().heading if run.moving else run.heading

    @property
    def carrier_moving(self) -> bool:
        return self._run.moving

    @property
    def uavs(self) -> Sequence[UAVView]:
        """Every UAV that left the carrier, in launch order (each view built when read)."""
        if self._views is None:
            self._views = _Views(self._run, self.time)
        return self._views

    @property
    def aboard(self) -> int:
        return self._run.aboard - self._run.launching

    @property
    def spares_aboard(self) -> int:
        return self._run.spares_aboard()

    @property
    def route(self) -> Sequence[tuple[Point2, tuple[int, ...]]]:
        if self._route is None:
            self._route = _RouteView(self._run.route, self._run.cursor)
        return self._route

    @property
    def tasks_done(self) -> frozenset[int]:
        now = self.time
        return frozenset(u.task for u in self._run.uav_records() if u.status_at(now) == ARRIVED)

    @property
    def tasks_flying(self) -> frozenset[int]:
        now = self.time
        return frozenset(u.task for u in self._run.uav_records() if u.status_at(now) == FLYING)

    @property
    def tasks_given_up(self) -> frozenset[int]:
        run = self._run
        return frozenset(run.given_up).difference(run.pending_tasks())

    @property
    def tasks_pending(self) -> tuple[int, ...]:
        """The tasks still to launch, in route order."""
        return tuple(self._run.pending_tasks())

    @property
    def realised_uav_factors(self) -> dict[int, float]:
        run, now = self._run, self.time
        nominal = run.scenario.uav.speed
        ended = [
            u for u in run.uav_records() if u.status == FLYING and u.launch + u.duration <= now
        ]
        ended.sort(key=lambda u: u.launch + u.duration)  # stable: launch order in a tie
        return {u.task: u.speed / nominal for u in ended}

    @property
    def realised_leg_factors(self) -> tuple[float, ...]:
        run = self._run
        return tuple(run.leg_factor(index) for index in range(run.legs_ended))

    @property
    def uav_status(self) -> Sequence[str]:
        """Per UAV that left the carrier, then ``carried`` for each one still aboard."""
        return tuple(view.status for view in self.uavs) + (CARRIED,) * self.aboard


class _RouteView(Sequence[tuple[Point2, tuple[int, ...]]]):
    """The rest of the route as ``(position, tasks)`` per stop, each built when read: a
    policy that looks at the next stop pays for that one."""

    def __init__(self, route: list[_Stop], cursor: int) -> None:
        self._stops, self._cursor = route, cursor

    def __len__(self) -> int:
        return len(self._stops)

    def __iter__(self) -> Iterator[tuple[Point2, tuple[int, ...]]]:
        for index in range(len(self._stops)):
            yield self[index]

    @overload
    def __getitem__(self, index: int) -> tuple[Point2, tuple[int, ...]]: ...
    @overload
    def __getitem__(self, index: slice) -> Sequence[tuple[Point2, tuple[int, ...]]]: ...
    def __getitem__(
        self, index: int | slice
    ) -> tuple[Point2, tuple[int, ...]] | Sequence[tuple[Point2, tuple[int, ...]]]:
        if isinstance(index, slice):
            return tuple(self[i] for i in range(*index.indices(len(self._stops))))
        if index < 0:
            index += len(self._stops)
        if not 0 <= index < len(self._stops):
            raise IndexError(index)
        stop = self._stops[index]
        return stop.position, stop.tasks[self._cursor :] if index == 0 else stop.tasks


class _Views(Sequence[UAVView]):
    """The :class:`UAVView` of each UAV that left the carrier by time ``now``, each built
    on first read: a policy that looks at one failed UAV pays for that one."""

    def __init__(self, run: _Run, now: float) -> None:
        self._run, self._now = run, now
        self._count = len(run.uavs)
        self._views: dict[int, UAVView] = {}

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator[UAVView]:
        for index in range(self._count):
            yield self[index]

    @overload
    def __getitem__(self, index: int) -> UAVView: ...
    @overload
    def __getitem__(self, index: slice) -> Sequence[UAVView]: ...
    def __getitem__(self, index: int | slice) -> UAVView | Sequence[UAVView]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(self._count))]
        if index < 0:
            index += self._count
        if not 0 <= index < self._count:
            raise IndexError(index)
        view = self._views.get(index)
        if view is None:
            view = self._views[index] = self._view(index)
        return view

    def _view(self, index: int) -> UAVView:
        run, now = self._run, self._now
        uav = run.uav_record(index)
        status = uav.status_at(now)
        if status == FLYING:
            elapsed = now - uav.launch
            target = run.scenario.tasks[uav.task]
            position = run.site.outbound_position(uav.origin, target, uav.speed * elapsed)
            energy = max(0.0, 1.0 - uav.drain * elapsed)
        else:
            position, energy = run.end_state(uav)
        return UAVView(uav.uav, uav.task, status, position, energy, uav.launch)


class _State:
    """What a policy sees of a collect run (:class:`dessim.policy.MissionState`): the
    clock, the carrier's stop and each UAV's status so far; never the run's random factors."""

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


class _Deferred:
    """What a lazy outcome keeps instead of its per-UAV results: the run that builds them
    and the count of UAVs that failed."""

    _run: _Run
    _failed: int

    @property
    def failed_uavs(self) -> int:
        return self._failed


class _LazyOutcome(_Deferred, Outcome):
    """The outcome of a run without observers: the per-UAV results are built on first
    use, and the event log by replaying the run (same inputs, same events)."""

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


class _LazyOperated(_Deferred, OperationsOutcome):
    """The outcome of an operated run that recorded nothing (a study's): the per-UAV
    results are built on first use; there is no event log."""

    def __init__(
        self,
        run: _Run,
        makespan: float,
        success: bool,
        served: int,
        mission_time: float,
        failed_uavs: int,
    ) -> None:
        # OperationsOutcome is frozen; uavs is the cached property below.
        values = {
            "makespan": makespan,
            "carrier_distance": run.carrier_distance,
            "success": success,
            "raw_events": (),
            "collect": None,
            "tasks_served": served,
            "task_count": run.scenario.task_count,
            "mission_time": mission_time,
            "faults": dict(run.fault_counts),
            "policy_actions": run.actions,
            "_run": run,
            "_failed": failed_uavs,
        }
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @cached_property
    def uavs(self) -> tuple[UAVResult, ...]:
        return self._run.operated_results()


def run_mission(
    model: MissionModel,
    factors: Factors | None = None,
    observers: Iterable[Observer] = (),
    *,
    record: bool = False,
    policy: Policy = FOLLOW_PLAN,
) -> Outcome:
    """One replication of a prepared mission (``factors=None``: no noise). ``observers``
    see every event as it happens; ``record`` builds the event log without any. A run
    that asks a policy records as it goes (a replay would ask it again)."""
    recording = record or policy is not FOLLOW_PLAN
    return _Run(model, factors, observers, recording, policy).execute()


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


#: Why a collect mission is refused a policy that acts, or faults.
COLLECT_REFUSAL = (
    "policies other than open_loop and faults are modelled for deploy missions only "
    "(this is a collect mission)"
)
COLLECT_FAULTS_REFUSAL = (
    "modelled for deploy missions only (this is a collect mission): "
    "drop the noise file's faults: section"
)


def operate(
    scenario: Scenario,
    plan: Plan,
    factors: Factors | None = None,
    policy: Policy = FOLLOW_PLAN,
    observers: Iterable[Observer] = (),
    noise: NoiseSpec = NO_NOISE,
    *,
    record: bool = True,
) -> OperationsOutcome:
    """Run a deploy mission under ``policy`` with the faults of ``factors`` (if any), and
    report what reacting and faults add (:class:`OperationsOutcome`).

    ``noise`` is the noise model the factors were drawn from; policies may read it (a
    pessimistic quantile), never the factors. ``record=False`` builds no event log (a
    study reads none; observers still see every event). Raises
    :class:`~dessim.errors.InputError` for a collect mission (``faults`` when it has
    faults and follows the plan, else ``policy``) and :class:`ValueError` for an action
    the run cannot carry out (a policy's bug).
    """
    if scenario.mission != "deploy":
        if policy is FOLLOW_PLAN and factors is not None and factors.faults is not None:
            raise InputError("faults", COLLECT_FAULTS_REFUSAL)
        raise InputError("policy", COLLECT_REFUSAL)
    model = mission_model(scenario, plan)
    run = _Run(model, factors, observers, record, policy, noise, operating=True)
    return cast(OperationsOutcome, run.execute())


def run(
    scenario: Scenario,
    plan: Plan,
    factors: Factors | None = None,
    policy: Policy = FOLLOW_PLAN,
    observers: Iterable[Observer] = (),
    noise: NoiseSpec = NO_NOISE,
) -> Outcome:
    """One replication under ``policy``, as the command line runs it: the open-loop
    :class:`Outcome` (:func:`simulate`) when the policy follows the plan and no fault is
    drawn, else :func:`operate` (a collect mission refuses a policy or faults)."""
    if policy is FOLLOW_PLAN and (factors is None or factors.faults is None):
        return simulate(scenario, plan, factors, observers)
    return operate(scenario, plan, factors, policy, observers, noise)
