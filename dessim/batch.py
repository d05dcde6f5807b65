"""The batch engine: many noisy replications of one fixed plan, evaluated at once in numpy.

For a fixed plan the route, the turns and the flight distances do not depend on
the noise; a replication's outcome is a closed-form function of its factors
(eq. (1)–(2) with scaled v_max, v_R and τ, as in :mod:`dessim.schedule`). Given
a :class:`dessim.noise.FactorBlock` of B replications (arrays (B, m)), this
module computes every replication's makespan (s), success, failures and
per-task arrival and depletion times as arrays, with the same formulas — the
vectorised ones of :mod:`dessim.kinematics` — and the same order of floating
point additions as the closed form, so it equals ``schedule.evaluate`` and
``simulation.simulate`` row for row to 1e-9 s. Studies select it with
``engine: batch``; the SimPy model stays the reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from dessim.kinematics import (
    LegProfile,
    drive_phases_array,
    flight_distance,
    flight_endurance_array,
    unload_offsets_array,
    within_range_array,
)
from dessim.noise import FactorBlock
from dessim.plan import Plan
from dessim.scenario import Scenario
from dessim.schedule import leg_profiles, return_leg_profile

if TYPE_CHECKING:
    from dessim.collect import CollectBlock

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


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
    #: A collect mission's landings, losses and waiting (:mod:`dessim.collect`); the
    #: ``arrival`` above is then the end of each landing, ``failed_at`` each loss.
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

    The plan must serve each task once (``dessim.plan.check_plan``); factor
    columns follow :mod:`dessim.noise`: ``leg[:, i]`` scales v_max on leg i,
    ``flight[:, q]`` scales v_R on task q's flight, ``unload[:, j]`` scales τ on
    the j-th unload (one per stop under ``per_stop``, one per UAV in launch order
    under ``per_uav``).
    """
    _check_block(scenario, block)
    if scenario.mission == "collect":
        from dessim.collect import evaluate_collect_block

        return evaluate_collect_block(scenario, plan, block)
    carrier, uav = scenario.carrier, scenario.uav
    replications, m = block.replications, scenario.task_count
    per_stop = carrier.unload == "per_stop"
    tau = carrier.unload_time
    # The route is noise-free: turns (and hence headings) and leg lengths do not
    # depend on the speed factor, so the nominal legs give them.
    legs = leg_profiles(scenario, plan)

    launch = np.full((replications, m), np.nan)
    distance = np.zeros(m)
    clock = np.zeros(replications)
    unload_index = 0
    for index, (stop, leg) in enumerate(zip(plan.stops, legs, strict=True)):
        ramp, cruise = drive_phases_array(
            leg.distance, carrier.max_speed * block.leg[:, index], carrier.acceleration
        )
        # Same additions as schedule.evaluate: clock + turn + accelerate + cruise + decelerate.
        arrive = clock + leg.turn_time + ramp + cruise + ramp
        tasks = list(stop.tasks)
        count = 1 if per_stop else len(tasks)
        offsets = unload_offsets_array(
            carrier.unload, tau, block.unload[:, unload_index : unload_index + count]
        )
        launch[:, tasks] = arrive[:, None] + offsets
        clock = arrive + offsets[:, -1]
        unload_index += count
        for task in tasks:
            distance[task] = flight_distance(stop.position, scenario.tasks[task])

    speed = uav.speed * block.flight[:, :m]
    max_distance, max_time = flight_endurance_array(uav.battery, uav.range, uav.speed, speed)
    arrived = within_range_array(np.broadcast_to(distance, speed.shape), max_distance)
    arrival = np.where(arrived, launch + distance[None, :] / speed, np.nan)
    failed_at = np.where(arrived, np.nan, launch + max_time)
    makespan = np.where(arrived, arrival, failed_at).max(axis=1)
    makespan, carrier_distance = drive_home_block(scenario, legs, clock, block, makespan)
    return BlockOutcome(
        makespan=makespan,
        success=np.asarray(arrived.all(axis=1), dtype=bool),
        failed_uavs=(~arrived).sum(axis=1).astype(np.int64),
        launch=launch,
        arrival=arrival,
        failed_at=failed_at,
        carrier_distance=carrier_distance,
    )


def drive_home_block(
    scenario: Scenario,
    legs: list[LegProfile],
    clock: FloatArray | float,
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
    ramp, cruise = drive_phases_array(
        home.distance, carrier.max_speed * block.return_leg_array(), carrier.acceleration
    )
    makespan = np.maximum(makespan, clock + home.turn_time + ramp + cruise + ramp)
    return makespan, carrier_distance + home.distance
