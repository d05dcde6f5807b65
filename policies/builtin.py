"""The built-in policies that need no planner: ``open_loop``, ``guard`` and ``spare``.

- ``open_loop`` follows the plan whatever happens (the model does not even ask it).
- ``guard`` (``params.q``, default 0.05) checks each flight of a stop on arrival against a
  pessimistic reach: the range scaled by the ``q`` quantile of the battery-capacity
  factor and, for an ``endurance`` battery (a slower UAV covers less ground), by the
  ``q`` quantile of the UAV-speed factor. A flight that could run dry is not launched
  from there: the carrier first drives closer, straight toward the task's ground point
  (the least-time path on an open site), to the first point from which the flight fits
  that reach (or under the task if even that is too short), launches it there, and goes
  on. The other flights of the stop leave from the stop as planned. The check reads only
  the stop, the task and the noise model, and nothing but guard changes the route, so
  at the carrier's first stop guard checks every stop still to come and moves all such
  flights in one replan (one action; the route that stop-by-stop checks would give).
- ``spare`` (needs ``carrier.uavs`` > tasks): when a UAV fails (at launch, in flight, or
  runs dry) and a spare is aboard, a spare flies to its task from where that ends
  soonest, by a nominal estimate: from the carrier's stop at once (when it is at one),
  from one of the stops still to come, or by a detour to the task's ground point after
  the carrier's current (or next) stop. Nominal speeds (no factor) are assumed.

Times are seconds, positions metres.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, cast

from dessim.kinematics import (
    approach_point,
    carrier_leg,
    flight_distance,
    flight_endurance,
    unload_duration,
    within_range,
)
from dessim.noise import NoiseSpec
from dessim.policy import Action, Decision, MissionState, OperationsState
from dessim.scenario import Scenario
from policies.registry import OpenLoopMarker, check_params

Point2 = tuple[float, float]
Route = list[tuple[Point2, list[int]]]


class OpenLoop(OpenLoopMarker):
    """Follow the plan, whatever happens (the default)."""

    name = "open_loop"
    description = "follow the plan whatever happens (today's open-loop model)"

    def __init__(self, params: Mapping[str, Any], noise: NoiseSpec) -> None:
        check_params(params, {})

    def decide(self, decision: Decision, state: MissionState) -> Action:
        return Action.FOLLOW_PLAN


def pessimistic_reach(scenario: Scenario, noise: NoiseSpec, q: float) -> float:
    """The reach (m) that a fraction 1 − q of flights exceed, by the noise model: the
    battery's reach (:func:`dessim.kinematics.flight_endurance`) with the range scaled by
    the ``q`` quantile of the battery-capacity factor, at v_R times the ``q`` quantile of
    the UAV-speed factor (which shortens the reach of an ``endurance`` battery only)."""
    uav = scenario.uav
    capacity = noise.faults.battery_capacity.quantile(q)
    speed = uav.speed * noise.uav_speed.quantile(q)
    return flight_endurance(uav.battery, uav.range * capacity, uav.speed, speed)[0]


class Guard:
    """Drive closer before a flight that could run dry at a pessimistic speed."""

    name = "guard"
    description = "drive closer before a flight that could run dry (params.q: quantile)"
    decision_kinds = frozenset({"arrive"})

    def __init__(self, params: Mapping[str, Any], noise: NoiseSpec) -> None:
        checked = check_params(params, {"q": (int, float)})
        self.q = float(checked.get("q", 0.05))
        if not 0.0 < self.q < 1.0:
            from dessim.errors import InputError

            raise InputError("policy_params", f"q must lie in (0, 1), got {self.q:g}", ["q"])
        self.noise = noise
        self._reach: tuple[Scenario, float] | None = None
        self.moved: set[int] = set()
        self.guarded = False

    def begin(self) -> None:
        """A new replication: no task moved yet, the route not guarded yet."""
        self.moved = set()
        self.guarded = False

    def decide(self, decision: Decision, state: MissionState) -> Action:
        if self.guarded:
            return Action.FOLLOW_PLAN
        ops = cast(OperationsState, state)
        route = ops.route
        if not route or route[0][0] != ops.carrier_position:
            return Action.FOLLOW_PLAN
        scenario = ops.scenario
        if self._reach is None or self._reach[0] is not scenario:
            self._reach = (scenario, pessimistic_reach(scenario, self.noise, self.q))
        reach = self._reach[1]
        # The check reads only a stop, its tasks and the noise model, and nothing but
        # guard changes the route: what each stop will need when the carrier gets there
        # is known at the first, so the whole route is guarded now, in one replan.
        self.guarded = True
        stops: list[tuple[Point2, tuple[int, ...]]] = []
        moved = False
        for here, tasks in route:
            unsafe = self._unsafe(scenario, (here, tasks), reach)
            stops.append((here, tuple(t for t in tasks if t not in unsafe)))
            position = here
            for task in unsafe:
                position = approach_point(position, scenario.tasks[task], reach)
                stops.append((position, (task,)))
                self.moved.add(task)  # moved once: launched from there, however short
                moved = True
        if not moved:
            return Action.FOLLOW_PLAN
        return Action("replan", stops=tuple(stops))  # positions and tasks as they came

    def _unsafe(
        self, scenario: Scenario, stop: tuple[Point2, Sequence[int]], reach: float
    ) -> list[int]:
        """The tasks of ``stop`` not moved yet whose flight from it exceeds ``reach``."""
        here, tasks = stop
        return [
            t
            for t in tasks
            if t not in self.moved
            and not within_range(flight_distance(here, scenario.tasks[t]), reach)
        ]


def route_eta(
    scenario: Scenario, start: Point2, heading: float, route: Sequence[tuple[Point2, Sequence[int]]]
) -> list[float]:
    """Nominal seconds from now until the carrier has unloaded everything at each stop of
    ``route``, leaving ``start`` with ``heading``: legs at v_max, τ per stop or per UAV."""
    return [done for _, done, _ in _route_times(scenario, start, heading, route, NominalLegs())]


class NominalLegs:
    """The carrier's legs at v_max (:func:`dessim.kinematics.carrier_leg`), each computed
    once: a policy that times the same plan's legs in every replication looks them up."""

    LIMIT = 4096

    def __init__(self) -> None:
        self._scenario: Scenario | None = None
        self._legs: dict[tuple[Point2, Point2, float], tuple[float, float]] = {}

    def leg(
        self, scenario: Scenario, start: Point2, end: Point2, heading: float
    ) -> tuple[float, float]:
        """(duration s, heading on arrival rad) of the nominal leg from ``start`` to ``end``."""
        if scenario is not self._scenario:  # another mission: other legs
            self._scenario, self._legs = scenario, {}
        key = (start, end, heading)
        known = self._legs.get(key)
        if known is None:
            if len(self._legs) >= self.LIMIT:
                self._legs.clear()
            carrier = scenario.carrier
            leg = carrier_leg(
                start, end, heading, carrier.max_speed, carrier.acceleration, carrier.turn_rate
            )
            known = self._legs[key] = (leg.duration, leg.heading)
        return known


def _route_times(
    scenario: Scenario,
    start: Point2,
    heading: float,
    route: Sequence[tuple[Point2, Sequence[int]]],
    legs: NominalLegs,
) -> list[tuple[float, float, float]]:
    """Per stop of ``route``: when the carrier arrives, when it is done unloading, and
    its heading there (nominal, from ``start`` now, as :func:`route_eta` adds them)."""
    carrier = scenario.carrier
    clock, position, times = 0.0, start, []
    for stop, tasks in route:
        duration, bearing = legs.leg(scenario, position, stop, heading)
        arrive = clock + duration
        clock = arrive
        if tasks:
            clock += unload_duration(carrier.unload, carrier.unload_time, len(tasks))
        position, heading = stop, bearing
        times.append((arrive, clock, heading))
    return times


class Spare:
    """Send a spare UAV to a failed UAV's task, from where its flight ends soonest."""

    name = "spare"
    description = "launch a spare UAV to a failed task, from the next stop or by a detour"
    decision_kinds = frozenset({"fault", "lost"})

    def __init__(self, params: Mapping[str, Any], noise: NoiseSpec) -> None:
        check_params(params, {})
        self.legs = NominalLegs()

    def decide(self, decision: Decision, state: MissionState) -> Action:
        if not decision.uavs:
            return Action.FOLLOW_PLAN  # a carrier breakdown: nothing to replace
        ops = cast(OperationsState, state)
        if ops.spares_aboard < 1:
            return Action.FOLLOW_PLAN
        uavs = ops.uavs
        given_up = ops.tasks_given_up
        tasks = [uavs[u].task for u in decision.uavs if uavs[u].task in given_up]
        if not tasks:
            return Action.FOLLOW_PLAN
        return spare_route(ops, tasks[0], self.legs)


def spare_route(ops: OperationsState, task: int, legs: NominalLegs | None = None) -> Action:
    """The action that sends a spare to ``task`` where its flight ends soonest (nominal):
    from a stop of the route (the current one when the carrier is at it), or by a detour
    to the task's ground point after the current (or next) stop. The route is timed once
    (:func:`_route_times`); a spare added to a stop ends its unload later by one τ per
    UAV (``per_uav``), or not at all (``per_stop``)."""
    scenario = ops.scenario
    uav, carrier = scenario.uav, scenario.carrier
    target = scenario.tasks[task]
    here = ops.carrier_position
    route: Route = [(p, list(ts)) for p, ts in ops.route]
    at_stop = not ops.carrier_moving and (not route or route[0][0] == here)
    if at_stop and not route:  # idle after its last stop: launch from where it is
        route.insert(0, (here, []))
    legs = NominalLegs() if legs is None else legs
    times = _route_times(scenario, here, ops.carrier_heading, route, legs)
    best, best_eta = -1, math.inf
    for index, ((position, tasks), (arrive, _, _)) in enumerate(zip(route, times, strict=True)):
        length = flight_distance(position, target)
        if not within_range(length, uav.range):
            continue
        done = arrive + unload_duration(carrier.unload, carrier.unload_time, len(tasks) + 1)
        eta = done + length / uav.speed
        if eta < best_eta:
            best, best_eta = index, eta
    # The detour: to the task's ground point after the current (or next) stop.
    detour_at = min(1, len(route))
    ground = (target[0], target[1])
    if detour_at == 0:
        clock, position, heading = 0.0, here, ops.carrier_heading
    else:
        clock, position, heading = times[0][1], route[0][0], times[0][2]
    detour = clock + legs.leg(scenario, position, ground, heading)[0]
    detour += unload_duration(carrier.unload, carrier.unload_time, 1)
    if detour + target[2] / uav.speed < best_eta:
        route.insert(detour_at, (ground, [task]))
    elif best == 0 and ops.route:
        # From the stop the carrier is at (or drives to): what Action.spare does.
        return Action.spare(task)
    else:
        route[best][1].append(task)
    return Action.replan([(p, tuple(ts)) for p, ts in route])
