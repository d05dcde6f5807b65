"""Collect missions on the planner side: the noiseless round-trip timeline and launch-and-wait.

In a collect mission (``mission: collect``, docs/formats.md) every UAV flies from
the ground point of its launch stop to its task, serves it for σ_q seconds
(``uav.service_time``), flies straight back to the ground point of its *recovery
stop* j ≥ i and hovers there until the carrier has arrived, launched that stop's
UAVs and the landing pad is free; landing and stowing take ρ
(``carrier.recover_time``). The pad serves the UAVs of a stop first come first
served (ties by task index) and the carrier leaves a stop once every UAV assigned
to it is stowed. The makespan is the last stow, or the carrier's return to its
start (``carrier.return_to_start``) if that is later.

:func:`collect_timeline` is that timeline without noise, written for speed (pure
floats, one pass over the stops); the model's closed form is the reference and a
property test checks the two agree (tests/planners/test_collect.py). The carrier
legs are the turn-plus-drive of :mod:`dessim.kinematics`; the launch offsets are
``nominal_unload_offsets`` (τ once per launching stop, or k·τ; a stop that launches
nothing unloads nothing). A UAV's flight time runs from its launch to the end of
its landing, so hovering and queueing count; a noiseless plan must keep it within
the endurance d_max/v_R of the (margin-reduced) scenario, which
:func:`CollectModel.feasible` checks with :data:`ENDURANCE_SLACK`.

:func:`launch_and_wait` turns any deployment planner into a collect planner: each
stop recovers its own UAVs, and the deploy planner plans with a one-way range short
enough for the round trip (shrunk until every flight time fits; the last resort is
one stop directly below every task). Times in seconds, positions in metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from dessim.errors import InputError
from dessim.kinematics import drive_time, nominal_unload_offsets, turn_time
from dessim.plan import Stop
from dessim.scenario import Scenario

FloatArray = npt.NDArray[np.float64]

#: Planners keep every noiseless flight time within endurance·(1 − ENDURANCE_SLACK), a
#: hair inside the plan checker's limit so that the last bit of a float never fails it.
ENDURANCE_SLACK = 1e-9
#: Fractions of the round-trip range that :func:`launch_and_wait` tries, in turn.
SHRINK = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2)


# -- the scenario's collect fields (read in one place) ---------------------------------


def is_collect(scenario: Scenario) -> bool:
    return scenario.mission == "collect"


def service_times(scenario: Scenario) -> FloatArray:
    """σ_q per task (s): ``uav.service_time``, one number or a per-task list."""
    return np.asarray(scenario.service_times, dtype=float).reshape(scenario.task_count)


def recovery_of(stop: Stop) -> tuple[int, ...]:
    """The tasks whose UAVs land at ``stop`` (empty for a deploy stop)."""
    return stop.recover


def make_stop(position: Sequence[float], tasks: Sequence[int], recover: Sequence[int]) -> Stop:
    """A collect stop: launches ``tasks`` (unloading order), lands ``recover``."""
    point = (float(position[0]), float(position[1]))
    return Stop(point, tuple(int(t) for t in tasks), tuple(int(t) for t in recover))


# -- the noiseless timeline --------------------------------------------------------------


@dataclass(frozen=True)
class Timeline:
    """The noiseless collect timeline of a route (seconds; arrays indexed by task or stop)."""

    makespan: float
    carrier_wait: float  # at stops after their launches, landing UAVs or waiting for them
    arrive: FloatArray  # per stop
    depart: FloatArray  # per stop
    launch: FloatArray  # per task
    ready: FloatArray  # per task: back at its recovery stop's ground point
    stowed: FloatArray  # per task: landing complete
    return_time: float  # the carrier back at its start (nan without return_to_start)

    @property
    def flight_times(self) -> FloatArray:
        return np.asarray(self.stowed - self.launch)


class CollectModel:
    """A scenario's collect parameters, read once for many evaluations.

    ``endurance`` is the scenario's d_max/v_R (the margin already applied to d_max).
    """

    def __init__(self, scenario: Scenario) -> None:
        carrier, uav = scenario.carrier, scenario.uav
        self.scenario = scenario
        self.tasks = np.asarray(scenario.task_array, dtype=float)
        self.task_list = [tuple(map(float, t)) for t in self.tasks]
        self.m = scenario.task_count
        self.speed = uav.speed
        self.endurance = uav.range / uav.speed
        self.limit = self.endurance * (1.0 - ENDURANCE_SLACK)
        self.service = [float(s) for s in service_times(scenario)]
        self.recover = carrier.recover_time
        self.returns = carrier.return_to_start
        self.start = (float(carrier.start[0]), float(carrier.start[1]))
        self.heading = float(carrier.heading)
        self.v_max, self.accel, self.turn_rate = (
            carrier.max_speed,
            carrier.acceleration,
            carrier.turn_rate,
        )
        self.unload, self.tau = carrier.unload, carrier.unload_time
        self._offsets: dict[int, list[float]] = {}

    def offsets(self, count: int) -> list[float]:
        if count not in self._offsets:
            self._offsets[count] = [
                float(x) for x in nominal_unload_offsets(self.unload, self.tau, count)
            ]
        return self._offsets[count]

    def flight(self, position: Sequence[float], task: int) -> float:
        """Flight length (m) between a ground point and a task (either way)."""
        t = self.task_list[task]
        return math.sqrt((t[0] - position[0]) ** 2 + (t[1] - position[1]) ** 2 + t[2] ** 2)

    def round_trip(
        self, launch_at: Sequence[float], task: int, recover_at: Sequence[float]
    ) -> float:
        """Out, service and back (s), the time from launch to the recovery point."""
        out = self.flight(launch_at, task)
        back = self.flight(recover_at, task)
        return out / self.speed + self.service[task] + back / self.speed

    def leg(
        self, start: Sequence[float], end: Sequence[float], heading: float
    ) -> tuple[float, float]:
        """(duration, heading on arrival) of one carrier leg: turn, then drive."""
        dx, dy = end[0] - start[0], end[1] - start[1]
        distance = math.hypot(dx, dy)
        if distance == 0.0:
            return 0.0, heading
        bearing = math.atan2(dy, dx)
        turn = turn_time(heading, bearing, self.turn_rate)
        return turn + drive_time(distance, self.v_max, self.accel), bearing

    def launch_order(
        self, group: Sequence[int], position: Sequence[float], back_to: Sequence[Sequence[float]]
    ) -> tuple[int, ...]:
        """Unloading order of a stop: longest round trip first, ties by task index.

        Under per_uav the k-th UAV leaves k·τ after the arrival, so launching the
        longest round trip first minimises the latest return to the recovery points
        (exchange argument, as for deployment); under per_stop every UAV leaves
        together and the order is kept sorted. ``back_to[k]`` is the recovery point
        of ``group[k]``.
        """
        if self.unload == "per_stop" or len(group) < 2:
            return tuple(sorted(group))
        trips = [self.round_trip(position, q, r) for q, r in zip(group, back_to, strict=True)]
        ranked = sorted(zip(group, trips, strict=True), key=lambda item: (-item[1], item[0]))
        return tuple(q for q, _ in ranked)

    def _run(
        self,
        positions: Sequence[Sequence[float]],
        launches: Sequence[Sequence[int]],
        recover_at: Sequence[int],
    ) -> tuple[list[float], list[float], list[float], list[float], list[float], float, float]:
        """The timeline as plain lists: arrive, depart (per stop), launch, ready, stowed
        (per task), the carrier's last departure and its return (nan without one). The
        carrier's wait at stop i is depart − (arrive + its launches), kept in
        ``self.waited`` by :meth:`timeline`."""
        n = len(positions)
        m = self.m
        landing: list[list[int]] = [[] for _ in range(n)]
        for q in range(m):
            landing[recover_at[q]].append(q)
        arrive = [0.0] * n
        depart = [0.0] * n
        launched = self._launched = [0.0] * n
        launch = [0.0] * m
        ready = [0.0] * m
        stowed = [0.0] * m
        clock, heading = 0.0, self.heading
        where: Sequence[float] = self.start
        speed, rho, service, flight = self.speed, self.recover, self.service, self.flight
        for i in range(n):
            here = positions[i]
            duration, heading = self.leg(where, here, heading)
            now = clock + duration
            arrive[i] = now
            launched[i] = now
            group = launches[i]
            pad = now
            if group:
                offsets = self.offsets(len(group))
                for offset, q in zip(offsets, group, strict=True):
                    t = now + offset
                    launch[q] = t
                    ready[q] = (
                        t
                        + flight(here, q) / speed
                        + service[q]
                        + flight(positions[recover_at[q]], q) / speed
                    )
                pad = now + offsets[-1]
            launched[i] = pad
            landers = landing[i]
            if len(landers) > 1:
                landers.sort(key=lambda u: (ready[u], u))
            for q in landers:
                pad = max(pad, ready[q]) + rho
                stowed[q] = pad
            depart[i] = pad
            clock, where = pad, here
        back_home = math.nan
        if self.returns:
            duration, _ = self.leg(where, self.start, heading)
            back_home = clock + duration
        return arrive, depart, launch, ready, stowed, clock, back_home

    def timeline(
        self,
        positions: Sequence[Sequence[float]],
        launches: Sequence[Sequence[int]],
        recover_at: Sequence[int],
    ) -> Timeline:
        """The noiseless timeline: ``launches[i]`` in unloading order, ``recover_at[q]`` the
        stop where task q's UAV lands (≥ its launch stop)."""
        arrive, depart, launch, ready, stowed, clock, back_home = self._run(
            positions, launches, recover_at
        )
        makespan = max(stowed) if stowed else clock
        if self.returns:
            makespan = max(makespan, back_home)
        return Timeline(
            makespan,
            float(np.sum(np.array(depart) - np.array(self._launched))),
            np.array(arrive),
            np.array(depart),
            np.array(launch),
            np.array(ready),
            np.array(stowed),
            back_home,
        )

    def score(
        self,
        positions: Sequence[Sequence[float]],
        launches: Sequence[Sequence[int]],
        recover_at: Sequence[int],
    ) -> tuple[float, float]:
        """(makespan, sum of departures), lexicographic, or (inf, inf) when some flight time
        exceeds the endurance (the noiseless plan would lose a UAV)."""
        _, depart, launch, _, stowed, clock, back_home = self._run(positions, launches, recover_at)
        limit = self.limit
        for q in range(self.m):
            if stowed[q] - launch[q] > limit:
                return math.inf, math.inf
        makespan = max(stowed) if stowed else clock
        if self.returns:
            makespan = max(makespan, back_home)
        return makespan, math.fsum(depart)

    def fits(self, timeline: Timeline) -> bool:
        """Whether every flight time is within the endurance (less :data:`ENDURANCE_SLACK`)."""
        return bool(np.all(timeline.flight_times <= self.limit))

    def minimal_flight(self, task: int) -> float:
        """The shortest flight time any plan can give this task's UAV (s): straight up
        and down from below it, service and landing, no wait."""
        return 2.0 * self.task_list[task][2] / self.speed + self.service[task] + self.recover


# -- plans as routes ------------------------------------------------------------------------


@dataclass
class CollectRoute:
    """A collect plan while a planner works on it: stop positions, launches, recoveries."""

    positions: list[tuple[float, float]]
    launches: list[tuple[int, ...]]
    recover_at: list[int]

    def copy(self) -> CollectRoute:
        return CollectRoute(list(self.positions), list(self.launches), list(self.recover_at))

    def with_own(self) -> CollectRoute:
        """The route with every UAV recovered where it launched (launch and wait)."""
        for i, group in enumerate(self.launches):
            for q in group:
                self.recover_at[q] = i
        return self

    def launch_stop(self, m: int) -> list[int]:
        where = [0] * m
        for i, group in enumerate(self.launches):
            for q in group:
                where[q] = i
        return where

    def reordered(self, order: Sequence[int], m: int) -> CollectRoute:
        """The stops visited in ``order`` (old indices); a recovery that would now come
        before its UAV's launch moves to the launch stop."""
        new_index = {old: new for new, old in enumerate(order)}
        route = CollectRoute(
            [self.positions[k] for k in order],
            [self.launches[k] for k in order],
            [new_index[k] for k in self.recover_at],
        )
        where = route.launch_stop(m)
        route.recover_at = [max(k, where[q]) for q, k in enumerate(route.recover_at)]
        return route

    def ordered(self, model: CollectModel) -> CollectRoute:
        """The route with every stop's UAVs in :meth:`CollectModel.launch_order`."""
        launches = [
            model.launch_order(g, p, [self.positions[self.recover_at[q]] for q in g])
            for g, p in zip(self.launches, self.positions, strict=True)
        ]
        return CollectRoute(list(self.positions), launches, list(self.recover_at))

    def stops(self) -> list[Stop]:
        landing: list[list[int]] = [[] for _ in self.positions]
        for q, j in enumerate(self.recover_at):
            landing[j].append(q)
        return [
            make_stop(p, g, sorted(r))
            for p, g, r in zip(self.positions, self.launches, landing, strict=True)
        ]


def route_from_stops(scenario: Scenario, stops: Sequence[Stop]) -> CollectRoute:
    """A route from collect stops (``recover`` given) or deploy stops (launch and wait)."""
    recover_at = [-1] * scenario.task_count
    for i, stop in enumerate(stops):
        for q in stop.tasks:
            recover_at[q] = i
    for i, stop in enumerate(stops):
        for q in recovery_of(stop):
            recover_at[q] = i
    return CollectRoute(
        [(float(s.position[0]), float(s.position[1])) for s in stops],
        [tuple(s.tasks) for s in stops],
        recover_at,
    )


def stops_score(scenario: Scenario, stops: Sequence[Stop]) -> tuple[float, float]:
    route = route_from_stops(scenario, stops)
    return CollectModel(scenario).score(route.positions, route.launches, route.recover_at)


# -- launch and wait -------------------------------------------------------------------------


def check_feasible(scenario: Scenario, margin: float) -> None:
    """Refuse a collect mission no plan can fly: some task's shortest round trip (straight up
    from below it and back, service and landing) exceeds the endurance with this margin."""
    model = CollectModel(scenario)
    for q in range(model.m):
        need = model.minimal_flight(q)
        if need > model.limit:
            if margin > 0.0:
                raise InputError(
                    "params",
                    f"task {q} needs {need:.6g} s of flight (up, service, down, landing), more "
                    f"than the endurance {model.endurance:.6g} s with margin {margin}",
                    ["margin"],
                )
            raise InputError(
                "scenario",
                f"task {q} needs {need:.6g} s of flight (up, service, down, landing), more "
                f"than the endurance {model.endurance:.6g} s (range / speed)",
                ["uav", "service_time"],
            )


def below_every_task(scenario: Scenario, order: Sequence[int]) -> CollectRoute:
    """One stop directly below each task, in ``order``: the shortest flight each UAV can get."""
    tasks = scenario.task_array
    positions = [(float(tasks[q, 0]), float(tasks[q, 1])) for q in order]
    return CollectRoute(positions, [(q,) for q in order], [0] * scenario.task_count).with_own()


def launch_and_wait(scenario: Scenario, planner: Any, params: Any) -> CollectRoute:
    """The collect plan of a deployment planner: its stops, each recovering its own UAVs.

    The planner plans with a one-way range r = v_R·(E − σ_max − ρ)/2 (E the endurance)
    so that a UAV can fly out, serve, come back and land; if a stop's queue still makes
    a flight time exceed E, r is shrunk (:data:`SHRINK`) and the planner asked again.
    The last resort, one stop directly below each task in the planner's last order, is
    feasible whenever the mission is (:func:`check_feasible`).
    """
    model = CollectModel(scenario)
    heights = model.tasks[:, 2]
    budget = model.limit - max(model.service, default=0.0) - model.recover
    full = 0.5 * model.speed * budget
    order: list[int] = list(range(model.m))
    top = float(heights.max(initial=0.0))
    for fraction in SHRINK:
        one_way = top + fraction * (full - top)
        if one_way <= top or one_way <= 0.0:
            break
        stops = planner.stops(scenario.with_range(one_way), params)
        route = route_from_stops(scenario, stops).with_own().ordered(model)
        order = [q for g in route.launches for q in g]
        if math.isfinite(model.score(route.positions, route.launches, route.recover_at)[0]):
            return route
    return below_every_task(scenario, order).ordered(model)
