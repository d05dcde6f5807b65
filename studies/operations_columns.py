"""The run columns of a study with policies or faults (docs/policies.md).

Such a study runs every replication on the SimPy model, operated (:func:`dessim.simulation.operate`,
SimPy), each planner entry under its policy, all on the same draws of the replication
(factors and faults: paired comparisons). After the usual result columns it stores per
run: ``tasks_served`` (count) and ``tasks_served_fraction``, ``mission_time`` (s: when
the last task was served or given up; ``makespan`` stays when the last thing happened),
``policy_actions`` (actions other than following the plan) and the faults by type
(``faults_launch_failure``, ``faults_uav_failure``, ``faults_carrier_breakdown``,
``faults_battery_capacity``). Studies without policies or faults get none of these.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dessim.faults import FAULT_TYPES

if TYPE_CHECKING:
    from dessim.noise import FactorBlock, NoiseSpec
    from dessim.plan import Plan
    from dessim.scenario import Scenario

#: The run columns an operated study adds after the result columns.
COLUMNS: tuple[str, ...] = (
    "policy",
    "tasks_served",
    "tasks_served_fraction",
    "mission_time",
    "policy_actions",
    *(f"faults_{name}" for name in FAULT_TYPES),
)
_NUMERIC = COLUMNS[1:]


def empty(planners: int, size: int) -> dict[str, npt.NDArray[Any]]:
    """Arrays (planners × size) to fill with a chunk's operated results."""
    arrays: dict[str, npt.NDArray[Any]] = {"policy": np.empty((planners, size), dtype=object)}
    for name in _NUMERIC:
        floating = name in ("tasks_served_fraction", "mission_time")
        arrays[name] = np.zeros((planners, size), dtype=float if floating else np.int64)
    return arrays


def operated_block(
    scenario: Scenario,
    plan: Plan,
    block: FactorBlock,
    policy_name: str,
    params: Mapping[str, Any],
    noise: NoiseSpec,
) -> tuple[dict[str, npt.NDArray[Any]], dict[str, npt.NDArray[Any]]]:
    """Every replication of ``block`` under the policy, operated on the SimPy model: the
    result columns (makespan, carrier_distance, success, failed_uavs) and these."""
    from dessim.simulation import operate, paused_gc
    from policies import build_policy

    policy = build_policy(policy_name, params, noise)
    with paused_gc():
        outcomes = [
            operate(scenario, plan, block.row(i), policy, noise=noise, record=False)
            for i in range(block.replications)
        ]
    columns: dict[str, npt.NDArray[Any]] = {
        "policy": np.full(len(outcomes), policy_name, dtype=object),
        "tasks_served": np.array([o.tasks_served for o in outcomes], dtype=np.int64),
        "tasks_served_fraction": np.array([o.tasks_served_fraction for o in outcomes]),
        "mission_time": np.array([o.mission_time for o in outcomes]),
        "policy_actions": np.array([o.policy_actions for o in outcomes], dtype=np.int64),
    }
    for name in FAULT_TYPES:
        columns[f"faults_{name}"] = np.array([o.faults[name] for o in outcomes], dtype=np.int64)
    results = {
        "makespan": np.array([o.makespan for o in outcomes], dtype=float),
        "carrier_distance": np.array([o.carrier_distance for o in outcomes], dtype=float),
        "success": np.array([o.success for o in outcomes], dtype=bool),
        "failed_uavs": np.array([o.failed_uavs for o in outcomes], dtype=np.int64),
    }
    return results, columns


def flatten(arrays: Mapping[str, npt.NDArray[Any]]) -> dict[str, npt.NDArray[Any]]:
    """The chunk's columns, planner-major."""
    return {name: np.asarray(values).reshape(-1) for name, values in arrays.items()}
