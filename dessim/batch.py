"""The batch engine: many noisy replications of one fixed plan, evaluated at once in numpy.

For a fixed plan the route, the turns and the flight lengths do not depend on the noise
(:class:`dessim.mission.MissionModel`); a replication's outcome is a closed-form function
of its factors (eq. (1)–(2) with scaled v_max, v_R, τ and service times, as in
:mod:`dessim.schedule`). Given a :class:`dessim.noise.FactorBlock` of B replications
(arrays (B, m)), this module computes every replication's makespan (s), success,
failures and per-task launch, arrival and depletion times as arrays, with the same
formulas — the vectorised ones of :mod:`dessim.kinematics` — and the same order of
floating point additions as the closed form, so it equals ``schedule.evaluate`` and
``simulation.simulate`` row for row to 1e-9 s. A collect mission's landing queue is
computed stop by stop: each row's UAVs of the stop sorted by arrival at the ground
point (stable, so ties go to the lower task index) and landed in that order, vectorised
over rows. Studies select it with ``engine: batch``; the SimPy model stays the reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from dessim.kinematics import (
    LegProfile,
    flight_endurance_array,
    leg_phases_array,
    within_range_array,
)
from dessim.mission import mission_model, return_leg_profile
from dessim.noise import FactorBlock
from dessim.plan import Plan
from dessim.scenario import Scenario

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class CollectBlock:
    """The collect fields of B replications; (B, m) arrays by task (NaN where none)."""

    landing: FloatArray  # (B, m) landing start
    stowed: FloatArray  # (B, m) landing end (NaN where lost)
    lost_at: FloatArray  # (B, m) (NaN where stowed)
    carrier_wait_time: FloatArray  # (B,)
    max_airtime_fraction: FloatArray  # (B,)
    landed_uavs: IntArray  # (B,)
    lost_uavs: IntArray  # (B,)


@dataclass(frozen=True)
class BlockOutcome:
    """Outcomes of B replications of one plan; columns of the (B, m) arrays are task indices.

    ``makespan`` is the latest arrival or depletion (s), or the carrier's return to its
    start if that is later (``carrier.return_to_start``), as in the SimPy model;
    ``arrival`` is NaN where the task's UAV ran dry, ``failed_at`` NaN where it
    arrived; ``launch`` is each task's UAV launch time (s).
    """

    makespan: FloatArray  # (B,)
    success: BoolArray  # (B,)
    failed_uavs: IntArray  # (B,)
    launch: FloatArray  # (B, m)
    arrival: FloatArray  # (B, m)
    failed_at: FloatArray  # (B, m)
    carrier_distance: float  # m, the same for every replication
    #: A collect mission's landings, losses and waiting; the ``arrival`` above is then
    #: the end of each landing, ``failed_at`` each loss.
    collect: CollectBlock | None = None

    @property
    def replications(self) -> int:
        return int(self.makespan.shape[0])


def _check_block(scenario: Scenario, block: FactorBlock) -> None:
    m = scenario.task_count
    for name in ("leg", "flight", "unload"):
        array = getattr(block, name)
        if array.ndim != 2 or array.shape[1] < m or array.shape[0] != block.replications:
            raise ValueError(
                f"factor block {name!r} has shape {array.shape}; expected "
                f"({block.replications}, ≥ {m})"
            )


def evaluate_block(scenario: Scenario, plan: Plan, block: FactorBlock) -> BlockOutcome:
    """Every replication of ``block`` for ``plan``, equal to ``evaluate(scenario, plan, row)``.

    The plan must serve each task once (``dessim.plan_check.check_plan``); factor
    columns follow :mod:`dessim.noise`: ``leg[:, i]`` scales v_max on leg i,
    ``flight[:, q]`` scales v_R on task q's flight, ``unload[:, j]`` scales τ on
    the j-th unload (one per stop under ``per_stop``, one per UAV in launch order
    under ``per_uav``), ``service[:, q]`` task q's service time.
    """
    _check_block(scenario, block)
    model = mission_model(scenario, plan)
    carrier, uav = scenario.carrier, scenario.uav
    replications, m = block.replications, scenario.task_count
    rows = np.arange(replications)
    tau, recover_time = carrier.unload_time, carrier.recover_time
    tasks = model.task_index  # per UAV
    speed = uav.speed * block.flight[:, :m]
    # Per task (columns), filled as the UAVs launch.
    launch = np.full((replications, m), np.nan)
    arrival = np.full((replications, m), np.nan)
    failed_at = np.full((replications, m), np.nan)
    reached = np.full((replications, m), np.nan)
    dies = np.full((replications, m), np.nan)
    landing = np.full((replications, m), np.nan)
    clock = np.zeros(replications)
    wait = np.zeros(replications)
    unload_index = 0
    for index, leg in enumerate(model.legs):
        ramp, cruise = leg_phases_array(
            leg, carrier.max_speed * block.leg_column(index), carrier.acceleration
        )
        # Same additions as schedule.evaluate: clock + turn + accelerate + cruise + decelerate.
        arrive = clock + leg.turn_time + ramp + cruise + ramp
        launched = arrive
        for release in model.releases[index]:  # the same additions as launch_times
            if carrier.unload == "per_stop":
                launched = arrive + tau * block.unload[:, unload_index]
            else:
                launched = launched + tau * block.unload[:, unload_index]
            launch[:, tasks[release.start : release.stop]] = launched[:, None]
            unload_index += 1
        recovered = [u for u in model.launches[index] if model.recovered(u)]
        if recovered:
            service = block.service_array(m)
            endurance = uav.endurance
            for u in recovered:
                task = model.tasks[u]
                v = speed[:, task]
                served = launch[:, task] + model.out_length[u] / v
                returning = served + scenario.service_times[task] * service[:, task]
                reached[:, task] = returning + model.back_length[u] / v
                dies[:, task] = launch[:, task] + endurance
        pad = depart = launched
        members = np.array(sorted(model.tasks[u] for u in model.recoveries[index]), dtype=np.int64)
        if len(members):
            order = members[np.argsort(reached[:, members], axis=1, kind="stable")]
            for slot in range(len(members)):
                task_of = order[:, slot]
                reach = reached[rows, task_of]
                death = dies[rows, task_of]
                start = np.maximum(pad, reach)
                end = start + recover_time
                landed = (start < death) & (end <= death)
                pad = np.where(landed, end, pad)
                depart = np.maximum(depart, np.where(landed, end, np.minimum(start, death)))
                landing[rows, task_of] = np.where(landed, start, np.nan)
                arrival[rows, task_of] = np.where(landed, end, np.nan)
                failed_at[rows, task_of] = np.where(landed, np.nan, death)
        wait = wait + (depart - launched)
        clock = depart

    one_way = [u for u in range(len(model.tasks)) if not model.recovered(u)]
    if one_way:  # flights that end at their task (a deploy mission's)
        columns = tasks[one_way]
        v = speed[:, columns]
        distance = model.out_length[one_way]
        max_distance, max_time = flight_endurance_array(uav.battery, uav.range, uav.speed, v)
        arrived = within_range_array(np.broadcast_to(distance, v.shape), max_distance)
        arrival[:, columns] = np.where(arrived, launch[:, columns] + distance[None, :] / v, np.nan)
        failed_at[:, columns] = np.where(arrived, np.nan, launch[:, columns] + max_time)
    failed = np.isnan(arrival)
    makespan = np.where(failed, failed_at, arrival).max(axis=1)
    makespan, carrier_distance = drive_home_block(scenario, model.legs, clock, block, makespan)
    failed_count = failed.sum(axis=1).astype(np.int64)
    collect = None
    if model.collect:
        airtime = np.where(failed, 1.0, (arrival - launch) / uav.endurance)
        collect = CollectBlock(
            landing=landing,
            stowed=arrival,
            lost_at=failed_at,
            carrier_wait_time=wait,
            max_airtime_fraction=airtime.max(axis=1),
            landed_uavs=(m - failed_count).astype(np.int64),
            lost_uavs=failed_count,
        )
    return BlockOutcome(
        makespan=makespan,
        success=np.asarray(~failed.any(axis=1), dtype=bool),
        failed_uavs=failed_count,
        launch=launch,
        arrival=arrival,
        failed_at=failed_at,
        carrier_distance=carrier_distance,
        collect=collect,
    )


def drive_home_block(
    scenario: Scenario,
    legs: list[LegProfile],
    clock: FloatArray,
    block: FactorBlock,
    makespan: FloatArray,
) -> tuple[FloatArray, float]:
    """``makespan`` extended by the return leg to the start (``carrier.return_to_start``)
    of each replication, leaving the last stop at ``clock``, and the carrier's distance
    (m): :func:`dessim.schedule.drive_home` over a block."""
    carrier = scenario.carrier
    carrier_distance = sum(leg.distance for leg in legs)
    home = return_leg_profile(scenario, legs[-1] if legs else None)
    if home is None:
        return makespan, carrier_distance
    ramp, cruise = leg_phases_array(
        home, carrier.max_speed * block.return_leg_array(), carrier.acceleration
    )
    makespan = np.maximum(makespan, clock + home.turn_time + ramp + cruise + ramp)
    return makespan, carrier_distance + home.distance
