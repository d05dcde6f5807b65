"""The built-in policies that need no planner: ``open_loop``, ``guard`` and ``spare``.

- ``open_loop`` follows the plan whatever happens (the model does not even ask it).
- ``guard`` (``params.q``, default 0.05) checks each flight of a stop on arrival against a
  pessimistic reach: the range scaled by the ``q`` quantile of the battery-capacity
  factor and, for an ``endurance`` battery (a slower UAV covers less ground), by the
  ``q`` quantile of the UAV-speed factor. A flight that could run dry is not launched
  from there: the carrier first drives closer, straight toward the task's ground point
  (the least-time path on an open site), to the first point from which the flight fits
  that reach (or under the task if even that is too short), launches it there, and goes
  on. The other flights of the stop leave from the stop as planned.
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

from dessim.kinematics import carrier_leg, flight_distance, within_range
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
    """The reach (m) that a fraction 1 − q of flights exceed, by the noise model."""
    reach = scenario.uav.range * noise.faults.battery_capacity.quantile(q)
    if scenario.uav.battery == "endurance":
        reach *= noise.uav_speed.quantile(q)
    return reach


def closer_point(start: Point2, task: tuple[float, float, float], reach: float) -> Point2:
    """The first point on the way from ``start`` to the task's ground point from which a
    flight of length ``reach`` reaches the task (the ground point if none)."""
    ground = (task[0], task[1])
    radius = math.sqrt(max(reach * reach - task[2] * task[2], 0.0))
    dx, dy = ground[0] - start[0], ground[1] - start[1]
    distance = math.hypot(dx, dy)
    if distance <= radius or distance == 0.0:
        return start
    # A hair inside the circle, so the flight fits despite the rounding of the square root.
    travel = distance - radius * (1.0 - 1e-9)
    return (start[0] + dx * travel / distance, start[1] + dy * travel / distance)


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
        self._reach: dict[int, float] = {}
        self.moved: set[int] = set()

    def begin(self) -> None:
        """A new replication: no task moved yet."""
        self.moved = set()

    def decide(self, decision: Decision, state: MissionState) -> Action:
        ops = cast(OperationsState, state)
        if not ops.route or ops.route[0][0] != ops.carrier_position:
            return Action.FOLLOW_PLAN
        scenario = ops.scenario
        key = id(scenario)
        if key not in self._reach:
            self._reach = {key: pessimistic_reach(scenario, self.noise, self.q)}
        reach = self._reach[key]
        here, tasks = ops.route[0]
        unsafe = [
            t
            for t in tasks
            if t not in self.moved
            and not within_range(flight_distance(here, scenario.tasks[t]), reach)
        ]
        if not unsafe:
            return Action.FOLLOW_PLAN
        stops: list[tuple[Point2, tuple[int, ...]]] = [
            (here, tuple(t for t in tasks if t not in unsafe))
        ]
        position = here
        for task in unsafe:
            position = closer_point(position, scenario.tasks[task], reach)
            stops.append((position, (task,)))
            self.moved.add(task)  # moved once: launched from there, however short
        stops.extend(ops.route[1:])
        return Action.replan(stops)


def route_eta(
    scenario: Scenario, start: Point2, heading: float, route: Sequence[tuple[Point2, Sequence[int]]]
) -> list[float]:
    """Nominal seconds from now until the carrier has unloaded everything at each stop of
    ``route``, leaving ``start`` with ``heading``: legs at v_max, τ per stop or per UAV."""
    carrier = scenario.carrier
    clock, position, ends = 0.0, start, []
    for stop, tasks in route:
        leg = carrier_leg(
            position, stop, heading, carrier.max_speed, carrier.acceleration, carrier.turn_rate
        )
        clock += leg.duration
        position, heading = stop, leg.heading
        if tasks:
            clock += carrier.unload_time * (1 if carrier.unload == "per_stop" else len(tasks))
        ends.append(clock)
    return ends


class Spare:
    """Send a spare UAV to a failed UAV's task, from where its flight ends soonest."""

    name = "spare"
    description = "launch a spare UAV to a failed task, from the next stop or by a detour"
    decision_kinds = frozenset({"fault", "lost"})

    def __init__(self, params: Mapping[str, Any], noise: NoiseSpec) -> None:
        check_params(params, {})

    def decide(self, decision: Decision, state: MissionState) -> Action:
        ops = cast(OperationsState, state)
        given_up = [u.task for u in ops.uavs if u.uav in decision.uavs]
        tasks = [t for t in given_up if t in ops.tasks_given_up]
        if not tasks or ops.spares_aboard < 1:
            return Action.FOLLOW_PLAN
        return spare_route(ops, tasks[0])


def spare_route(ops: OperationsState, task: int) -> Action:
    """The action that sends a spare to ``task`` where its flight ends soonest (nominal)."""
    scenario = ops.scenario
    uav = scenario.uav
    target = scenario.tasks[task]
    here = ops.carrier_position
    route: Route = [(p, list(ts)) for p, ts in ops.route]
    at_stop = not ops.carrier_moving and (not route or route[0][0] == here)
    if at_stop and not route:  # idle after its last stop: launch from where it is
        route.insert(0, (here, []))
    candidates: list[tuple[float, Route]] = []
    for index in range(len(route)):
        trial = [(p, list(ts)) for p, ts in route]
        trial[index][1].append(task)
        length = flight_distance(trial[index][0], target)
        if not within_range(length, uav.range):
            continue
        eta = route_eta(scenario, here, ops.carrier_heading, trial)[index]
        candidates.append((eta + length / uav.speed, trial))
    # The detour: to the task's ground point after the current (or next) stop.
    detour_at = min(1, len(route))
    trial = [(p, list(ts)) for p, ts in route]
    trial.insert(detour_at, ((target[0], target[1]), [task]))
    eta = route_eta(scenario, here, ops.carrier_heading, trial)[detour_at]
    candidates.append((eta + target[2] / uav.speed, trial))
    _, best = min(candidates, key=lambda c: c[0])
    return Action.replan([(p, tuple(ts)) for p, ts in best])
