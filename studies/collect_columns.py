"""The run and summary columns of a collect study (``mission: collect``).

A study whose scenario (after its ``set:`` changes) is a collect mission stores, after
the usual result columns, per run: ``mission`` (``collect``), ``landed_uavs`` and
``lost_uavs`` (counts), ``carrier_wait_time`` (s the carrier spent at stops after its
launches, landing UAVs or waiting for them) and ``max_airtime_fraction`` (the largest
flight time over endurance; 1 when a UAV was lost). summary.csv then has, per cell ×
planner, each numeric column's mean with its 95 % Student t interval
(``landed_uavs_mean``, ``landed_uavs_ci95_low``, ``landed_uavs_ci95_high``, …).
Deploy studies get none of these columns, so their files are what they always were.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from studies.spec import StudySpec

#: The run columns a collect study adds after the result columns.
COLLECT_COLUMNS: tuple[str, ...] = (
    "mission",
    "landed_uavs",
    "lost_uavs",
    "carrier_wait_time",
    "max_airtime_fraction",
)
#: The numeric ones, summarised with a mean and an interval.
NUMERIC: tuple[str, ...] = COLLECT_COLUMNS[1:]
#: The summary columns a collect study adds.
COLLECT_SUMMARY: tuple[str, ...] = tuple(
    f"{name}_{part}" for name in NUMERIC for part in ("mean", "ci95_low", "ci95_high")
)


def is_collect_study(spec: StudySpec) -> bool:
    """Whether the study's scenario, after its ``set:`` changes, is a collect mission."""
    mission = spec.scenario_data.get("mission", "deploy")
    for path, value in spec.overrides:
        if path == "mission":
            mission = value
    return bool(mission == "collect")


def result_columns(base: tuple[str, ...], collect: bool) -> tuple[str, ...]:
    return (*base, *COLLECT_COLUMNS) if collect else base


def empty(planners: int, size: int) -> dict[str, npt.NDArray[Any]]:
    """Arrays (planners × size) to fill with a chunk's collect results."""
    return {
        "landed_uavs": np.zeros((planners, size), dtype=np.int64),
        "lost_uavs": np.zeros((planners, size), dtype=np.int64),
        "carrier_wait_time": np.zeros((planners, size)),
        "max_airtime_fraction": np.zeros((planners, size)),
    }


def from_outcomes(outcomes: list[Any]) -> dict[str, npt.NDArray[Any]] | None:
    """The collect columns of SimPy outcomes (None for a deploy mission)."""
    if not outcomes or outcomes[0].collect is None:
        return None
    return {
        "landed_uavs": np.array([o.collect.landed_uavs for o in outcomes], dtype=np.int64),
        "lost_uavs": np.array([o.collect.lost_uavs for o in outcomes], dtype=np.int64),
        "carrier_wait_time": np.array([o.collect.carrier_wait_time for o in outcomes]),
        "max_airtime_fraction": np.array([o.collect.max_airtime_fraction for o in outcomes]),
    }


def from_block(outcome: Any) -> dict[str, npt.NDArray[Any]] | None:
    """The collect columns of a batch-engine outcome (None for a deploy mission)."""
    block = getattr(outcome, "collect", None)
    if block is None:
        return None
    return {name: np.asarray(getattr(block, name)) for name in NUMERIC}


def flatten(arrays: Mapping[str, npt.NDArray[Any]]) -> dict[str, npt.NDArray[Any]]:
    """The chunk's columns, planner-major, with ``mission``."""
    columns = {name: np.asarray(values).reshape(-1) for name, values in arrays.items()}
    count = len(next(iter(columns.values())))
    return {"mission": np.full(count, "collect", dtype=object), **columns}
