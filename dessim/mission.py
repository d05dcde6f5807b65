"""The mission as data: one model of a scenario and a plan for every engine.

Every kind of mission is the same sequence of things: the carrier drives a leg to each
stop of the plan, unloads and launches that stop's UAVs, lands the UAVs the stop
recovers, and leaves; with ``carrier.return_to_start`` it then drives back to its start.
Each UAV flies out from its launch stop's ground point (x, y, 0) to its task (x, y, z).
A **deploy** mission (the paper's) is the case where no stop recovers anything: the UAV
stays at its task, and its flight is one way. In a **collect** mission each UAV has a
*recovery stop* (``Stop.recover``): it serves its task for its service time, flies back
to that stop's ground point and lands on the carrier, whose landing pad serves one UAV
at a time, first come first served (docs/formats.md "Collect missions").

:class:`MissionModel` holds what no random factor changes, prepared once per scenario
and plan: each UAV's task, launch stop and recovery stop (:data:`NO_RECOVERY` in a deploy
mission) in launch order, its flight lengths out and back, the UAVs each unload
releases, the UAVs each stop recovers, and the legs' geometry. The three engines — the
closed form (:mod:`dessim.schedule`), the batch engine (:mod:`dessim.batch`) and the SimPy
model (:mod:`dessim.simulation`) — read the mission from it, and make the same floating
point additions (:func:`launch_times`, :func:`round_trip`), so they agree to 1e-9 s.

Where the carrier and the UAVs can go is the :class:`Site`'s to say: it gives each
carrier leg's profile and each flight's length and points (:mod:`dessim.site`): the
:data:`FREE_PLANE` (straight legs and flights, the formulas of :mod:`dessim.kinematics`)
without obstacles, an :class:`~dessim.site.ObstacleSite` (polyline legs, flights around
and over obstacles) with them. Units: metres, seconds, radians.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from dessim.kinematics import LegProfile
from dessim.noise import Factors
from dessim.plan import Plan
from dessim.scenario import Point2, Point3, Scenario
from dessim.site import FREE_PLANE as FREE_PLANE
from dessim.site import Site as Site
from dessim.site import site_of

FloatArray = npt.NDArray[np.float64]

#: The recovery stop of a UAV that is not recovered (a deploy mission's).
NO_RECOVERY = -1


def leg_profiles(
    scenario: Scenario, plan: Plan, factors: Factors | None = None
) -> list[LegProfile]:
    """The carrier's legs, one per stop, with each leg's speed factor applied (a collect
    plan may have more stops than tasks: :meth:`Factors.leg_factor` covers those legs)."""
    carrier, site = scenario.carrier, site_of(scenario)
    position, heading = carrier.start, carrier.heading
    legs = []
    for index, stop in enumerate(plan.stops):
        factor = 1.0 if factors is None else factors.leg_factor(index)
        leg = site.carrier_leg(
            position,
            stop.position,
            heading,
            carrier.max_speed * factor,
            carrier.acceleration,
            carrier.turn_rate,
        )
        legs.append(leg)
        position, heading = stop.position, leg.heading
    return legs


def return_leg_profile(
    scenario: Scenario, last: LegProfile | None, factor: float = 1.0
) -> LegProfile | None:
    """The leg from the last stop back to the start, or None without
    ``carrier.return_to_start``. It turns from the last leg's heading (the start
    heading if there is no leg) and drives at v_max·``factor``; the heading on
    arrival does not matter, so there is no final turn."""
    carrier = scenario.carrier
    if not carrier.return_to_start:
        return None
    position = carrier.start if last is None else last.end
    heading = carrier.heading if last is None else last.heading
    return site_of(scenario).carrier_leg(
        position,
        carrier.start,
        heading,
        carrier.max_speed * factor,
        carrier.acceleration,
        carrier.turn_rate,
    )


def leg_factors(factors: Factors | None, count: int) -> FloatArray:
    """The v_max factors of the first ``count`` legs (ones without noise)."""
    if factors is None:
        return np.ones(count)
    if count <= len(factors.leg):
        return np.asarray(factors.leg[:count], dtype=float)
    return np.array([factors.leg_factor(index) for index in range(count)], dtype=float)


def launch_times(
    scenario: Scenario, arrive: float, count: int, tau_factors: Sequence[float]
) -> list[float]:
    """Launch times (s) of a stop's UAVs in unloading order, summed as the SimPy carrier
    advances its clock: ``per_stop`` all at arrive + τ·f (eq. 1); ``per_uav`` the k-th at
    (…((arrive + τ·f_1) + τ·f_2) … + τ·f_k), so every engine gets the same floats."""
    carrier = scenario.carrier
    tau = carrier.unload_time
    if count == 0:
        return []
    if carrier.unload == "per_stop":
        return [arrive + tau * tau_factors[0]] * count
    times = []
    clock = arrive
    for factor in tau_factors[:count]:
        clock = clock + tau * factor
        times.append(clock)
    return times


class Flight(NamedTuple):
    """A collect UAV's planned round trip (s): launch, at the task, service over, at the
    recovery point, out of battery (launch + endurance), and the three phase durations
    (out, service, back) whose sums give those times."""

    launch: float
    speed: float
    served: float
    returning: float
    reached: float
    dies: float
    out: float
    service: float
    back: float


class MissionModel:
    """One scenario and plan, ready for every engine: what no factor changes.

    UAVs are numbered in launch order: the plan's stops in turn, each stop's tasks in
    unloading order. The plan must pass :func:`dessim.plan_check.check_plan`.
    """

    def __init__(self, scenario: Scenario, plan: Plan) -> None:
        self.scenario, self.plan = scenario, plan
        self.site = site = site_of(scenario)
        per_stop = scenario.carrier.unload == "per_stop"
        recovered_at = {
            task: index for index, stop in enumerate(plan.stops) for task in stop.recover
        }
        #: Per UAV (launch order): its task, its launch stop and its recovery stop.
        self.tasks: list[int] = []
        self.stops: list[int] = []
        self.recover_stops: list[int] = []
        #: Per stop: the UAVs it launches, and the UAVs each of its unloads releases (one
        #: unload of all, ``per_stop``, or one per UAV, ``per_uav``).
        self.launches: list[range] = []
        self.releases: list[list[range]] = []
        for index, stop in enumerate(plan.stops):
            uavs = range(len(self.tasks), len(self.tasks) + len(stop.tasks))
            self.launches.append(uavs)
            if per_stop:
                self.releases.append([uavs] if len(uavs) else [])
            else:
                self.releases.append([range(uav, uav + 1) for uav in uavs])
            self.tasks.extend(stop.tasks)
            self.stops.extend([index] * len(stop.tasks))
            self.recover_stops.extend(recovered_at.get(task, NO_RECOVERY) for task in stop.tasks)
        self.uav_of_task = {task: uav for uav, task in enumerate(self.tasks)}
        #: Per UAV, whether it is recovered; and whether any is (a collect mission's).
        self.recovered_mask = tuple(stop != NO_RECOVERY for stop in self.recover_stops)
        self.any_recovered = any(self.recovered_mask)
        #: Per stop, the UAVs it recovers.
        self.recoveries: list[list[int]] = [
            sorted(self.uav_of_task[task] for task in stop.recover) for stop in plan.stops
        ]
        self.unload_count = sum(len(releases) for releases in self.releases)
        self.task_index = np.array(self.tasks, dtype=np.int64)
        positions = [stop.position for stop in plan.stops]
        targets = scenario.tasks
        #: Per UAV, the length of its flight out to the task, and back to its recovery
        #: stop (0 when it is not recovered), in metres.
        self.out_length = np.array(
            [
                site.flight_length(positions[s], targets[t])
                for t, s in zip(self.tasks, self.stops, strict=True)
            ],
            dtype=float,
        )
        self.back_length = np.array(
            [
                site.flight_length(positions[r], targets[t]) if r != NO_RECOVERY else 0.0
                for t, r in zip(self.tasks, self.recover_stops, strict=True)
            ],
            dtype=float,
        )
        #: The legs without noise: a speed factor changes a leg's drive phases only,
        #: never its length, bearing or turn.
        self.legs = leg_profiles(scenario, plan)
        self.leg_distance = np.array([leg.distance for leg in self.legs], dtype=float)
        self.turn_time = [leg.turn_time for leg in self.legs]
        self.carrier_distance = sum(leg.distance for leg in self.legs)

    @property
    def collect(self) -> bool:
        """Whether the mission recovers its UAVs (reports the collect fields)."""
        return self.scenario.mission == "collect"

    def recovered(self, uav: int) -> bool:
        return self.recovered_mask[uav]

    def unload_factors(self, factors: Factors | None) -> list[list[float]]:
        """Per stop, the τ factors of its unloads (one per stop, or one per UAV; none at a
        stop that launches nothing)."""
        result: list[list[float]] = []
        index = 0
        for releases in self.releases:
            count = len(releases)
            if factors is None:
                result.append([1.0] * count)
            else:
                result.append([float(f) for f in factors.unload[index : index + count]])
            index += count
        return result

    def round_trip(
        self, uav: int, launch: float, speed_factor: float, service_factor: float
    ) -> Flight:
        """Out (length / speed), service, back: the additions every engine makes."""
        scenario = self.scenario
        task = self.tasks[uav]
        speed = scenario.uav.speed * speed_factor
        out = float(self.out_length[uav]) / speed
        service = scenario.service_times[task] * service_factor
        back = float(self.back_length[uav]) / speed
        served = launch + out
        returning = served + service
        reached = returning + back
        dies = launch + scenario.uav.endurance
        return Flight(launch, speed, served, returning, reached, dies, out, service, back)

    def stop_point(self, stop: int) -> Point2:
        return self.plan.stops[stop].position

    def lost_position(self, uav: int, flight: Flight) -> Point3:
        """Where a collect UAV is when its battery runs out at ``flight.dies``: on the way
        out, at its task, on the way back, or hovering at the recovery stop's ground point."""
        target = self.scenario.tasks[self.tasks[uav]]
        origin, home = self.stop_point(self.stops[uav]), self.stop_point(self.recover_stops[uav])
        if flight.dies < flight.served:
            return self.site.outbound_position(
                origin, target, flight.speed * self.scenario.uav.endurance
            )
        if flight.dies < flight.returning:
            return target
        if flight.dies < flight.reached:
            travelled = flight.speed * (flight.dies - flight.returning)
            return self.site.inbound_position(target, home, travelled)
        return (home[0], home[1], 0.0)

    def depletion_position(self, uav: int, travelled: float) -> Point3:
        """Where a deploy UAV's battery runs dry, ``travelled`` metres out."""
        return self.site.outbound_position(
            self.stop_point(self.stops[uav]), self.scenario.tasks[self.tasks[uav]], travelled
        )


_MODELS: dict[tuple[int, int], MissionModel] = {}
_MODELS_LOCK = threading.Lock()
#: How many (scenario, plan) pairs :func:`mission_model` keeps prepared.
MODEL_CACHE_SIZE = 8


def mission_model(scenario: Scenario, plan: Plan) -> MissionModel:
    """The :class:`MissionModel` of these very objects, prepared once for many replications.

    Keyed by identity (scenarios and plans are frozen, and the cache holds them, so an
    id cannot be reused while its entry lives); the oldest of :data:`MODEL_CACHE_SIZE`
    entries goes first.
    """
    key = (id(scenario), id(plan))
    model = _MODELS.get(key)
    if model is None or model.scenario is not scenario or model.plan is not plan:
        model = MissionModel(scenario, plan)
        with _MODELS_LOCK:  # Dask workers may run tasks in threads
            while len(_MODELS) >= MODEL_CACHE_SIZE:
                del _MODELS[next(iter(_MODELS))]
            _MODELS[key] = model
    return model
