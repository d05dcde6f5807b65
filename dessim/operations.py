"""Closed-loop operations: a deploy mission whose carrier reacts to what happens.

The open-loop model (:mod:`dessim.simulation`) replays a fixed plan. This model runs the
same deploy mission (the same kinematics, the same draws, the same event stream) but
keeps the *rest of the plan* as data that its policy (:mod:`dessim.policy`) may change
at every decision event, and it plays the faults of :mod:`dessim.faults`:

- the **carrier** drives each leg as timed phases (turn, accelerate, cruise, decelerate),
  arrives, unloads (τ per stop or per UAV) and releases the UAVs; a carrier breakdown
  (a Poisson process over its cumulative driving seconds, turning included) stops it
  where it is for the repair time, then it drives on. After its last stop it waits
  where it is while UAVs still fly, in case the policy sends a spare.
- each **UAV** flies one timeout to its task, or until its battery runs dry (range or
  endurance scaled by its ``battery_capacity`` factor), or until it fails
  (``uav_failure``), whichever comes first; a launch may fail (``launch_failure``): the
  UAV stays aboard, unusable.
- the **policy** is asked at ``arrive``, ``launch``, ``lost`` (ran dry, failed) and
  ``fault`` (a launch failure, a breakdown), with a :class:`Snapshot`: plain values of
  what has happened so far, built for the question. It holds no reference to the run,
  so a policy cannot read a draw that is still to come. Its answer
  (:class:`dessim.policy.Action`) is carried out by the carrier process: a replan or a
  moved stop takes effect from the carrier's next stop (a leg under way is finished);
  a spare flies from the current stop at once, or from the next one.

With every fault off and a policy that follows the plan, the run is the open-loop
run to the bit, events included (``tests/model/test_operations.py``). Speed factors
belong to the flight to a task (a spare to the same task meets the same factor) and to
the i-th leg driven (legs past those drawn reuse them cyclically), unload factors to the
j-th unload (cyclically too).

Outputs beside the open-loop ones (:class:`OperationsOutcome`): ``tasks_served``,
``mission_time`` (when the last task was served or given up), fault counts by type and
the number of policy actions other than following the plan. ``makespan`` stays the time
the last thing happened (the last flight ended, or the carrier got home); a task given
up does not stop the clock before that, and ``success`` stays "every task served".
Times are seconds, positions metres.
"""

from __future__ import annotations

import math
from collections.abc import Generator, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple, cast

import simpy

from dessim.errors import InputError
from dessim.events import CARRIER, MISSION, Observer, uav_entity
from dessim.faults import FAULT_TYPES, FaultStream
from dessim.kinematics import LegProfile, battery_drain_rate, flight_endurance, within_range
from dessim.noise import NO_NOISE, Factors, NoiseSpec
from dessim.plan import Plan
from dessim.policy import FOLLOW_PLAN, Action, Decision, Policy
from dessim.results import UAVResult
from dessim.scenario import Scenario
from dessim.simulation import PHASES, Outcome, RawEvent, leg_event, unbind
from dessim.site import site_of

__all__ = ["OperationsOutcome", "Snapshot", "UAVView", "operate", "run"]

Point2 = tuple[float, float]
Point3 = tuple[float, float, float]

# A UAV's status in a snapshot.
CARRIED, FLYING, ARRIVED, DEPLETED, FAILED, LOST, ABORTED = (
    "carried",
    "flying",
    "arrived",
    "depleted",
    "failed",
    "lost",
    "aborted",
)


class UAVView(NamedTuple):
    """One launched (or failed at launch) UAV as a policy sees it: status, where it is
    (m) and the fraction of its battery left."""

    uav: int
    task: int
    status: str
    position: Point3
    energy: float
    launch: float


@dataclass(frozen=True)
class Snapshot:
    """What a policy sees at a decision: plain values of the run so far, no draw to come.

    ``route`` is the rest of the plan, ``(position, tasks)`` per stop still to launch
    from (the current stop first when the carrier is at it); ``realised_uav_factors``
    maps each task whose flight ended (reached it, ran dry or failed) to its UAV's speed
    factor (speed / v_R, known from where and when the flight ended);
    ``realised_leg_factors`` are the speed factors of the legs driven to the end so far.
    ``noise`` is the noise *model* (distributions, never draws).
    """

    time: float
    stop: int | None
    carrier_position: Point2
    carrier_heading: float
    carrier_moving: bool
    uavs: tuple[UAVView, ...]
    aboard: int
    spares_aboard: int
    route: tuple[tuple[Point2, tuple[int, ...]], ...]
    tasks_done: frozenset[int]
    tasks_flying: frozenset[int]
    tasks_given_up: frozenset[int]
    realised_uav_factors: dict[int, float]
    realised_leg_factors: tuple[float, ...]
    scenario: Scenario
    noise: NoiseSpec

    @property
    def uav_status(self) -> Sequence[str]:
        """Per UAV launched so far, then ``carried`` for each one still aboard."""
        return tuple(u.status for u in self.uavs) + (CARRIED,) * self.aboard

    @property
    def tasks_pending(self) -> tuple[int, ...]:
        """The tasks still to launch, in route order."""
        return tuple(task for _, tasks in self.route for task in tasks)


@dataclass(frozen=True)
class OperationsOutcome(Outcome):
    """An operated mission: the open-loop outcome plus what reacting and faults add."""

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


class _UAV:
    """A launched UAV's flight, known at take-off (the model's, never a policy's)."""

    __slots__ = (
        "capacity",
        "drain",
        "duration",
        "end_position",
        "ends",
        "energy_end",
        "launch",
        "length",
        "max_distance",
        "origin",
        "speed",
        "status",
        "stop",
        "task",
        "uav",
    )  # fmt: skip

    def __init__(self, uav: int, task: int, stop: int, origin: Point2, launch: float) -> None:
        self.uav, self.task, self.stop, self.origin, self.launch = uav, task, stop, origin, launch
        self.speed = 0.0
        self.duration = 0.0
        self.ends = ARRIVED
        self.length = 0.0
        self.max_distance = 0.0
        self.drain = 0.0
        self.status = FLYING
        self.end_position: Point3 | None = None
        self.energy_end = 0.0
        self.capacity = 1.0


class _Operation:
    """One replication of a deploy mission under a policy, with faults."""

    def __init__(
        self,
        scenario: Scenario,
        plan: Plan,
        factors: Factors | None,
        observers: Iterable[Observer],
        policy: Policy,
        noise: NoiseSpec,
        record: bool = True,
    ) -> None:
        if scenario.mission != "deploy":
            raise InputError(
                "policy",
                "policies other than open_loop and faults are modelled for deploy missions "
                "only (this is a collect mission)",
            )
        self.env = simpy.Environment()
        self.scenario, self.plan, self.factors, self.noise = scenario, plan, factors, noise
        self.site = site_of(scenario)
        self.observers = tuple(observers)
        self.policy = policy
        self._consult = None if policy is FOLLOW_PLAN else policy.decide
        kinds = getattr(policy, "decision_kinds", None)
        self.asks: frozenset[str] = (
            frozenset(kinds)
            if kinds is not None
            else frozenset(("arrive", "launch", "lost", "fault"))
        )
        self.log: list[RawEvent] = []
        #: Whether the run builds its event log (observers see every event regardless).
        self.recording = record or bool(self.observers)
        self.ended_views: list[UAVView | None] = []
        faults = None if factors is None else factors.faults
        self.faults = faults
        self.stream: FaultStream | None = None if faults is None else faults.stream()
        carrier = scenario.carrier
        self.position: Point2 = carrier.start
        self.heading = carrier.heading
        self.route: list[tuple[Point2, list[int]]] = [
            (stop.position, list(stop.tasks)) for stop in plan.stops
        ]
        self.arrived = False  # whether the carrier is at route[0] (its leg is driven)
        self.moving = False
        self.broken: Point2 | None = None  # where the carrier stands broken down
        self.leg: LegProfile | None = None
        self.leg_started = 0.0
        self.legs_driven = 0
        self.unloads = 0
        self.at_stop: int | None = None
        self.departed = True
        self.carrier_distance = 0.0
        self.aboard = carrier.uavs
        #: Tasks a UAV was launched to (a second launch to one is a spare).
        self.launched_once: set[int] = set()
        self.launching = 0
        self.uavs: list[_UAV] = []
        self.served: dict[int, float] = {}
        self.given_up: dict[int, float] = {}
        self.flying: set[int] = set()
        self.realised_uav: dict[int, float] = {}
        self.realised_legs: list[float] = []
        self.fault_counts = dict.fromkeys(FAULT_TYPES, 0)
        self.actions = 0
        self.waiting = 0.0
        self.idle: simpy.Event | None = None
        self.driven = 0.0
        self.next_breakdown, self.repair = (
            (math.inf, 0.0) if self.stream is None else self.stream.next_breakdown()
        )
        self.emit(
            "start",
            MISSION,
            scenario=scenario.name,
            planner=plan.planner,
            stops=len(plan.stops),
            uavs=scenario.carrier.uavs,
        )
        begin = getattr(policy, "begin", None)
        if self._consult is not None and begin is not None:
            begin()  # a policy that keeps state starts each replication afresh
        #: More actions than this in one run is a policy caught in a loop (a bug).
        self.action_limit = 20 * (scenario.task_count + carrier.uavs) + 100
        self.env.process(self.carrier())

    # The event log ----------------------------------------------------------------

    def emit(self, kind: str, entity: str, **data: Any) -> None:
        if not self.recording:
            return
        raw = (self.env.now, kind, entity, data)
        self.log.append(raw)
        if self.observers:
            from dessim.events import Event

            event = Event(*raw)
            for observer in self.observers:
                observer(event)

    def emit_leg(self, index: int, leg: LegProfile) -> None:
        if self.recording:
            self.emit("leg", CARRIER, **leg_event(index, leg))

    # Factors ----------------------------------------------------------------------

    def leg_factor(self, index: int) -> float:
        factors = self.factors
        if factors is None:
            return 1.0
        has_extra = factors.extra_leg is not None or factors.lazy_extra_leg is not None
        drawn = len(factors.leg) * (2 if has_extra else 1)
        return factors.leg_factor(index % drawn)

    def unload_time(self) -> float:
        tau = self.scenario.carrier.unload_time
        factors = self.factors
        index = self.unloads
        self.unloads += 1
        if factors is None:
            return tau * 1.0
        return tau * float(factors.unload[index % len(factors.unload)])

    # The carrier ------------------------------------------------------------------

    def carrier(self) -> Generator[simpy.Event, Any, None]:
        env, scenario = self.env, self.scenario
        carrier = scenario.carrier
        per_stop = carrier.unload == "per_stop"
        while True:
            if self.waiting > 0.0:
                seconds, self.waiting = self.waiting, 0.0
                self.emit("wait", CARRIER, duration=seconds)
                yield env.timeout(seconds)
                continue
            if not self.route:
                if (
                    self._consult is None
                    or not self.flying
                    or self.scenario.carrier.return_to_start
                ):
                    break
                self.idle = env.event()
                yield self.idle
                self.idle = None
                continue
            target, tasks = self.route[0]
            if not self.arrived:
                if not self.departed:  # a replan moved the carrier on from its stop
                    self.emit("depart", CARRIER, stop=self.at_stop)
                    self.departed = True
                index = self.legs_driven
                self.legs_driven += 1
                factor = self.leg_factor(index)
                leg = self.site.carrier_leg(
                    self.position,
                    target,
                    self.heading,
                    carrier.max_speed * factor,
                    carrier.acceleration,
                    carrier.turn_rate,
                )
                yield from self.drive(index, leg)
                self.realised_legs.append(factor)
                self.position, self.heading = target, leg.heading
                self.carrier_distance += leg.distance
                # A replan on the way may have changed the stop; the leg ends where it went.
                self.arrived = bool(self.route) and self.route[0][0] == target
                self.at_stop = 0 if self.at_stop is None else self.at_stop + 1
                self.departed = False
                self.emit("arrive", CARRIER, stop=self.at_stop, position=list(leg.end))
                self.decide("arrive")
                continue
            if not tasks:
                self.emit("depart", CARRIER, stop=self.at_stop)
                self.departed = True
                self.route.pop(0)
                self.arrived = False
                continue
            batch = list(tasks) if per_stop else [tasks[0]]
            del tasks[: len(batch)]
            self.launching += len(batch)  # aboard, being unloaded: no longer spares
            duration = self.unload_time()
            first = len(self.uavs)
            ids = tuple(range(first, first + len(batch)))
            self.emit("unload", CARRIER, stop=self.at_stop, uavs=list(ids), duration=duration)
            yield env.timeout(duration)
            released = env.event()
            released.callbacks.append(self.launch)
            released.succeed((batch, cast(int, self.at_stop), self.position))
            yield released  # resumes once they took off
            self.decide("launch", ids)
        if carrier.return_to_start:
            # From the last stop (or the start) with the heading it arrived with; the
            # heading on arrival home does not matter (no final turn).
            factor = 1.0 if self.factors is None else self.factors.return_leg
            home = self.site.carrier_leg(
                self.position,
                carrier.start,
                self.heading,
                carrier.max_speed * factor,
                carrier.acceleration,
                carrier.turn_rate,
            )
            index = self.legs_driven
            yield from self.drive(index, home)
            self.carrier_distance += home.distance
            self.position = carrier.start
            self.emit("home", CARRIER, leg=index, position=list(home.end))

    def drive(self, index: int, leg: LegProfile) -> Generator[simpy.Event, Any, None]:
        """The leg's timed phases; a breakdown stops the carrier for its repair."""
        env = self.env
        self.leg, self.leg_started, self.moving = leg, env.now, True
        self.emit_leg(index, leg)
        durations = (leg.turn_time, leg.accelerate_time, leg.cruise_time, leg.decelerate_time)
        for phase, duration in zip(PHASES, durations, strict=True):
            if duration > 0.0:
                self.emit(phase, CARRIER, leg=index, duration=duration)
                left = duration
                while self.driven + left > self.next_breakdown:
                    part = self.next_breakdown - self.driven
                    if part > 0.0:
                        yield env.timeout(part)
                    self.driven, left = self.next_breakdown, left - part
                    yield from self.break_down(leg)
                yield env.timeout(left)
                self.driven += left
        self.moving = False

    def break_down(self, leg: LegProfile) -> Generator[simpy.Event, Any, None]:
        repair = self.repair
        self.fault_counts["carrier_breakdown"] += 1
        where = self.carrier_now()
        self.broken = where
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
        assert self.stream is not None
        gap, self.repair = self.stream.next_breakdown()
        self.next_breakdown = self.driven + gap
        self.emit("repaired", CARRIER, position=[where[0], where[1], 0.0])

    def carrier_now(self) -> Point2:
        """The carrier's ground position now (on a leg, broken down, or at a stop)."""
        leg = self.leg
        if self.broken is not None:
            return self.broken
        if self.moving and leg is not None:
            return leg.position(self.env.now - self.leg_started - leg.turn_time)
        return self.position

    # UAVs ---------------------------------------------------------------------------

    def launch(self, released: simpy.Event) -> None:
        batch, stop, origin = cast(tuple[list[int], int, Point2], released.value)
        for task in batch:
            self.take_off(task, stop, origin)

    def take_off(self, task: int, stop: int, origin: Point2) -> None:
        env, scenario = self.env, self.scenario
        uav_spec = scenario.uav
        uav_id = len(self.uavs)
        spare = task in self.launched_once
        self.launched_once.add(task)
        self.aboard -= 1
        self.launching -= 1  # one of the batch unloaded, now off the pad
        faults = self.faults
        fails_at_launch, failure_after, capacity = False, math.inf, 1.0
        if faults is not None:
            if spare:
                assert self.stream is not None
                fails_at_launch, failure_after, capacity = self.stream.spare()
            else:
                fails_at_launch = faults.launch_fails(task)
                failure_after = float(faults.failure_after[task])
                capacity = float(faults.capacity[task])
        uav = _UAV(uav_id, task, stop, origin, env.now)
        self.uavs.append(uav)
        target = scenario.tasks[task]
        if fails_at_launch:
            uav.status = FAILED
            uav.end_position = (origin[0], origin[1], 0.0)
            uav.energy_end = 1.0
            self.fault_counts["launch_failure"] += 1
            self.given_up[task] = env.now
            self.emit(
                "fault", uav_entity(uav_id), fault="launch_failure", task=task, stop=stop,
                position=[origin[0], origin[1], 0.0],
            )  # fmt: skip
            self.decide("fault", (uav_id,))
            return
        factor = 1.0 if self.factors is None else float(self.factors.flight[task])
        speed = uav_spec.speed * factor
        range_ = uav_spec.range * capacity if capacity != 1.0 else uav_spec.range
        max_distance, max_time = flight_endurance(uav_spec.battery, range_, uav_spec.speed, speed)
        length = self.site.flight_length(origin, target)
        arrives = within_range(length, max_distance)
        duration = length / speed if arrives else max_time
        uav.speed, uav.length, uav.max_distance = speed, length, max_distance
        uav.capacity = capacity
        uav.drain = battery_drain_rate(uav_spec.battery, range_, uav_spec.speed, speed)
        uav.ends = ARRIVED if arrives else DEPLETED
        if failure_after < duration:
            duration, uav.ends = failure_after, LOST
        uav.duration = duration
        self.flying.add(task)
        self.given_up.pop(task, None)
        self.emit(
            "launch",
            uav_entity(uav_id),
            task=task,
            stop=stop,
            position=[origin[0], origin[1], 0.0],
            target=list(target),
            speed=speed,
            drain_rate=uav.drain,
        )
        env.timeout(duration, uav).callbacks.append(self.flight_ended)

    def flight_ended(self, event: simpy.Event) -> None:
        uav = cast(_UAV, event.value)
        if uav.status != FLYING:
            return  # aborted meanwhile
        now = self.env.now
        task = uav.task
        self.flying.discard(task)
        target = self.scenario.tasks[task]
        if uav.ends == ARRIVED:
            uav.status = ARRIVED
            uav.end_position = target
            uav.energy_end = max(0.0, 1.0 - uav.drain * (uav.length / uav.speed))
            if task in self.served:
                raise AssertionError(f"task {task} served twice")
            self.served[task] = now
            self.realised_uav[task] = uav.speed / self.scenario.uav.speed
            self.emit(
                "arrival",
                uav_entity(uav.uav),
                task=task,
                position=list(target),
                energy_left=uav.energy_end,
            )
            self.wake()
            return
        self.given_up[task] = now
        # Where it ran dry or failed, and when, tell its speed too.
        self.realised_uav[task] = uav.speed / self.scenario.uav.speed
        if uav.ends == DEPLETED:
            uav.status = DEPLETED
            uav.end_position = self.site.outbound_position(uav.origin, target, uav.max_distance)
            if uav.capacity < 1.0:  # a weak battery ran dry: the battery_capacity fault
                self.fault_counts["battery_capacity"] += 1
                self.emit(
                    "fault",
                    uav_entity(uav.uav),
                    fault="battery_capacity",
                    task=task,
                    capacity=uav.capacity,
                    position=list(uav.end_position),
                )
            self.emit("depleted", uav_entity(uav.uav), task=task, position=list(uav.end_position))
        else:
            uav.status = LOST
            travelled = uav.speed * uav.duration
            uav.end_position = self.site.outbound_position(uav.origin, target, travelled)
            uav.energy_end = max(0.0, 1.0 - uav.drain * uav.duration)
            self.fault_counts["uav_failure"] += 1
            self.emit(
                "fault",
                uav_entity(uav.uav),
                fault="uav_failure",
                task=task,
                position=list(uav.end_position),
            )
            self.emit("lost", uav_entity(uav.uav), task=task, position=list(uav.end_position))
        self.decide("lost", (uav.uav,))
        self.wake()

    def wake(self) -> None:
        if self.idle is not None and not self.idle.triggered:
            self.idle.succeed()

    # Decisions ----------------------------------------------------------------------

    def decide(self, kind: str, uavs: tuple[int, ...] = ()) -> None:
        if self._consult is None or kind not in self.asks:
            return
        now = self.env.now
        action = self._consult(Decision(kind, now, self.at_stop, uavs), self.snapshot())
        if action is Action.FOLLOW_PLAN or action == Action.FOLLOW_PLAN:
            return
        if not isinstance(action, Action):
            raise ValueError(f"policy {self.policy!r} answered {action!r} at {kind}: not an Action")
        self.actions += 1
        if self.actions > self.action_limit:
            raise ValueError(
                f"policy {self.policy!r} acted {self.actions} times in one run (at {kind}, "
                f"t = {now:g} s): a policy caught in a loop"
            )
        self.emit("action", CARRIER, action=action.kind, decision=kind)
        self.carry_out(action, kind)

    def carry_out(self, action: Action, kind: str) -> None:
        """Carry out a policy's action (a refusal is the policy's bug: ValueError)."""
        at_stop = self.arrived and not self.moving
        if action.kind == "replan":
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
            self.route = [(p, list(tasks)) for p, tasks in action.stops]
            self.arrived = at_stop and bool(self.route) and self.route[0][0] == self.position
            if not self.route and not at_stop:
                self.arrived = False
            self.wake()
        elif action.kind == "wait":
            if action.seconds < 0.0:
                raise ValueError(f"cannot wait {action.seconds} s")
            self.waiting += action.seconds
        elif action.kind == "move_stop":
            assert action.position is not None
            if not self.route:
                raise ValueError("no stop left to move")
            tasks = self.route[0][1]
            self.route[0] = (action.position, tasks)
            if at_stop and action.position != self.position:
                self.arrived = False
        elif action.kind == "spare":
            task = cast(int, action.task)
            if task not in self.given_up or task in self.pending_tasks():
                raise ValueError(f"task {task} needs no spare (not given up, or one is planned)")
            if self.spares_aboard() < 1:
                raise ValueError("no spare UAV aboard")
            if at_stop or not self.route:
                if not self.route or not self.arrived:
                    self.route.insert(0, (self.position, []))
                    self.arrived = True
                self.route[0][1].append(task)
            else:
                self.route[0][1].append(task)
            self.wake()
        elif action.kind == "abort":
            uav = self.uavs[cast(int, action.uav)]
            if uav.status != FLYING:
                raise ValueError(f"UAV {uav.uav} is not flying")
            elapsed = self.env.now - uav.launch
            uav.status = ABORTED
            uav.end_position = self.site.outbound_position(
                uav.origin, self.scenario.tasks[uav.task], uav.speed * elapsed
            )
            uav.energy_end = max(0.0, 1.0 - uav.drain * elapsed)
            self.flying.discard(uav.task)
            self.given_up[uav.task] = self.env.now
            self.emit(
                "aborted", uav_entity(uav.uav), task=uav.task, position=list(uav.end_position)
            )
            self.wake()
        else:
            raise ValueError(f"unknown action {action.kind!r}")

    def pending_tasks(self) -> list[int]:
        return [t for _, tasks in self.route for t in tasks]

    def spares_aboard(self) -> int:
        """UAVs aboard that no task still to launch needs."""
        return self.aboard - self.launching - len(self.pending_tasks())

    def snapshot(self) -> Snapshot:
        now = self.env.now
        views = self.ended_views  # a UAV whose flight ended keeps its view
        views.extend([None] * (len(self.uavs) - len(views)))
        shown: list[UAVView] = []
        for uav, view in zip(self.uavs, views, strict=True):
            if view is None:
                if uav.status == FLYING:
                    elapsed = now - uav.launch
                    position = self.site.outbound_position(
                        uav.origin, self.scenario.tasks[uav.task], uav.speed * elapsed
                    )
                    energy = max(0.0, 1.0 - uav.drain * elapsed)
                    view = UAVView(uav.uav, uav.task, FLYING, position, energy, uav.launch)
                else:
                    position, energy = cast(Point3, uav.end_position), uav.energy_end
                    view = UAVView(uav.uav, uav.task, uav.status, position, energy, uav.launch)
                    views[uav.uav] = view
            shown.append(view)
        carrier = self.carrier_now()
        return Snapshot(
            time=now,
            stop=self.at_stop,
            carrier_position=carrier,
            carrier_heading=self.heading
            if not self.moving or self.leg is None
            else self.leg.heading,
            carrier_moving=self.moving,
            uavs=tuple(shown),
            aboard=self.aboard - self.launching,
            spares_aboard=self.spares_aboard(),
            route=tuple((p, tuple(tasks)) for p, tasks in self.route),
            tasks_done=frozenset(self.served),
            tasks_flying=frozenset(self.flying),
            tasks_given_up=frozenset(self.given_up).difference(self.pending_tasks()),
            realised_uav_factors=dict(self.realised_uav),
            realised_leg_factors=tuple(self.realised_legs),
            scenario=self.scenario,
            noise=self.noise,
        )

    # Results ------------------------------------------------------------------------

    def execute(self) -> OperationsOutcome:
        self.env.run()
        outcome = self.outcome()
        unbind(self.env)
        return outcome

    def outcome(self) -> OperationsOutcome:
        makespan = self.env.now
        task_count = self.scenario.task_count
        success = len(self.served) == task_count
        results = []
        failed = []
        for uav in self.uavs:
            if uav.status == ARRIVED:
                arrival, failed_at, where = uav.launch + uav.duration, None, None
            else:
                failed.append(uav.uav)
                end = uav.launch + (uav.duration if uav.status in (DEPLETED, LOST) else 0.0)
                if uav.status == ABORTED:
                    end = self.given_up.get(uav.task, uav.launch)
                arrival, failed_at, where = None, end, uav.end_position
            results.append(
                UAVResult(
                    uav.uav,
                    uav.task,
                    uav.stop,
                    uav.launch,
                    arrival,
                    failed_at,
                    where,
                    uav.energy_end,
                )
            )
        ends = list(self.served.values()) + list(self.given_up.values())
        for task in range(task_count):
            if task not in self.served and task not in self.given_up:
                ends.append(makespan)  # never launched: given up at the end
        self.emit("end", MISSION, makespan=makespan, success=success, failed=failed)
        return OperationsOutcome(
            makespan=makespan,
            carrier_distance=self.carrier_distance,
            success=success,
            uavs=tuple(results),
            raw_events=tuple(self.log),
            tasks_served=len(self.served),
            task_count=task_count,
            mission_time=max(ends, default=0.0),
            faults=dict(self.fault_counts),
            policy_actions=self.actions,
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
    """Run a deploy mission under ``policy`` with the faults of ``factors`` (if any).

    ``noise`` is the noise model the factors were drawn from; policies may read it (a
    pessimistic quantile), never the factors. ``record=False`` builds no event log (a
    study reads none; observers still see every event). Raises
    :class:`~dessim.errors.InputError` (``policy``) for a collect mission and
    :class:`ValueError` for an action the run cannot carry out (a policy's bug).
    """
    return _Operation(scenario, plan, factors, observers, policy, noise, record).execute()


def run(
    scenario: Scenario,
    plan: Plan,
    factors: Factors | None = None,
    policy: Policy = FOLLOW_PLAN,
    observers: Iterable[Observer] = (),
    noise: NoiseSpec = NO_NOISE,
) -> Outcome:
    """One replication under ``policy``: the open-loop model (:func:`dessim.simulation.simulate`,
    bit for bit) when the policy follows the plan and no fault is drawn, else :func:`operate`."""
    if policy is FOLLOW_PLAN and (factors is None or factors.faults is None):
        from dessim.simulation import simulate

        return simulate(scenario, plan, factors, observers)
    return operate(scenario, plan, factors, policy, observers, noise)
