"""Running one chunk of a study: whole blocks of replications of one cell, every planner.

A chunk carries everything a worker needs (scenario, noise, the cell's plans,
seed and block indices), so it runs the same in this process, in a local
process pool or on a Dask worker. Each block's factors are drawn once and fed
to every planner (common random numbers). The ``simpy`` engine, the reference,
runs :func:`dessim.simulation.simulate` per replication; the ``batch`` engine
evaluates a whole block at once with :func:`dessim.batch.evaluate_block`.
Results are rows of seconds (makespan), metres (carrier distance), success and
the number of UAVs that ran dry.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from dessim.errors import InputError
from dessim.noise import FactorBlock, Factors, NoiseSpec
from dessim.plan import Plan, PlanningResult
from dessim.scenario import Scenario
from dessim.simulation import Outcome, paused_gc, simulate
from studies.grid import BLOCK_SIZE, block_factors, block_rows

if TYPE_CHECKING:
    from studies.spec import Scalar

#: The largest makespan (s) or carrier distance (m) a study accepts: a cell past it
#: (a τ of 1e307 s) is bad input, since neither the statistics nor the plots (whose
#: axis arithmetic overflows near the float maximum) can use it.
MAX_RESULT = 1e300

#: The result columns every part and runs.parquet hold after the sweep columns.
RESULT_COLUMNS: tuple[str, ...] = (
    "planner",
    "replication",
    "seed",
    "makespan",
    "carrier_distance",
    "success",
    "failed_uavs",
    "planned_makespan",
)


@dataclass(frozen=True)
class ChunkTask:
    """Consecutive blocks of one cell to simulate for every planner."""

    cell: int
    cell_label: str
    values: tuple[tuple[str, Scalar], ...]
    blocks: tuple[int, ...]
    scenario: Scenario
    noise: NoiseSpec
    labels: tuple[str, ...]
    plans: tuple[PlanningResult, ...]
    seed: int
    replications: int
    engine: str = "simpy"
    trace_replications: tuple[int, ...] = ()
    trace_dir: str | None = None

    @property
    def size(self) -> int:
        """Replications in this chunk (per planner)."""
        return sum(block_rows(self.replications, block) for block in self.blocks)

    def traced(self) -> list[tuple[str, int]]:
        """(planner label, replication) of every trace this chunk writes, in writing order."""
        if self.trace_dir is None:
            return []
        mine = [
            replication
            for replication in self.trace_replications
            if any(
                block * BLOCK_SIZE <= replication < block * BLOCK_SIZE + BLOCK_SIZE
                for block in self.blocks
            )
        ]
        return [(label, replication) for label in self.labels for replication in mine]

    def trace_names(self) -> list[str]:
        """The file names (in ``trace_dir``) of the traces this chunk writes."""
        return [
            trace_path("", self.cell_label, label, replication).name
            for label, replication in self.traced()
        ]


@dataclass(frozen=True)
class ChunkResult:
    """The rows of one chunk (cell, sweep columns, then :data:`RESULT_COLUMNS`)."""

    cell: int
    blocks: tuple[int, ...]
    rows: pd.DataFrame
    traces: tuple[str, ...] = ()


@dataclass(frozen=True)
class BlockRuns:
    """One planner's results over the rows of one block."""

    makespan: np.ndarray[Any, np.dtype[np.float64]]
    carrier_distance: np.ndarray[Any, np.dtype[np.float64]]
    success: np.ndarray[Any, np.dtype[np.bool_]]
    failed_uavs: np.ndarray[Any, np.dtype[np.int64]]


@dataclass(frozen=True)
class PlanTask:
    """Plan one cell with one planner entry (planning runs on the executor too)."""

    cell: int
    entry: int
    planner: str
    params: Mapping[str, Any]
    scenario: Scenario


@dataclass(frozen=True)
class PlanResult:
    """The plan of one cell by one planner entry."""

    cell: int
    entry: int
    result: PlanningResult


def plan_cell(task: PlanTask) -> PlanResult:
    """Plan one cell; a planner that cannot (bad input) raises its InputError, which
    pickles, so the caller sees it as itself whichever executor ran the task."""
    from planners import make_plan

    try:
        result = make_plan(task.scenario, task.planner, task.params)
    except OverflowError as error:  # e.g. a range of 1e154 m, squared
        raise InputError("planner", out_of_range(error)) from None
    prediction = result.prediction
    for name, value in (
        ("makespan", prediction.makespan),
        ("distance", prediction.carrier_distance),
    ):
        if not abs(value) <= MAX_RESULT:
            raise InputError(
                "planner",
                f"its numbers are too large to compute with (the planned {name} is {value:g}, "
                f"more than {MAX_RESULT:g})",
            )
    return PlanResult(task.cell, task.entry, result)


def out_of_range(error: OverflowError) -> str:
    """The problem of a cell whose numbers overflow a float on the way (bad input: the
    scenario accepts them, but no computation with them is meaningful)."""
    return f"its numbers are too large to compute with ({error.__class__.__name__}: {error})"


def _simpy_block(scenario: Scenario, plan: Plan, block: FactorBlock) -> BlockRuns:
    with paused_gc():  # a run leaves no reference cycles: see dessim.simulation.paused_gc
        outcomes = [simulate(scenario, plan, block.row(i)) for i in range(block.replications)]
    return BlockRuns(
        makespan=np.array([o.makespan for o in outcomes], dtype=float),
        carrier_distance=np.array([o.carrier_distance for o in outcomes], dtype=float),
        success=np.array([o.success for o in outcomes], dtype=bool),
        failed_uavs=np.array([o.failed_uavs for o in outcomes], dtype=np.int64),
    )


def _batch_block(scenario: Scenario, plan: Plan, block: FactorBlock) -> BlockRuns:
    from dessim.batch import evaluate_block

    outcome = evaluate_block(scenario, plan, block)
    count = block.replications
    return BlockRuns(
        makespan=np.asarray(outcome.makespan, dtype=float),
        carrier_distance=np.full(count, float(outcome.carrier_distance)),
        success=np.asarray(outcome.success, dtype=bool),
        failed_uavs=np.asarray(outcome.failed_uavs, dtype=np.int64),
    )


ENGINE_FUNCTIONS: dict[str, Callable[[Scenario, Plan, FactorBlock], BlockRuns]] = {
    "simpy": _simpy_block,
    "batch": _batch_block,
}


def trace_path(trace_dir: str | Path, cell_label: str, planner: str, replication: int) -> Path:
    """Where the MCAP trace of one replication goes: ``<cell>-<planner>-r<rep>.mcap``."""
    return Path(trace_dir) / f"{cell_label}-{planner}-r{replication}.mcap"


def write_trace(
    task: ChunkTask,
    trace_dir: str,
    label: str,
    result: PlanningResult,
    replication: int,
    factors: Factors,
) -> Outcome:
    """Simulate one replication again with a trace observer; written atomically."""
    from dessim.trace import TraceWriter

    final = trace_path(trace_dir, task.cell_label, label, replication)
    temporary = final.with_name(f".tmp-{os.getpid()}-{final.name}")
    writer = TraceWriter(
        temporary,
        task.scenario,
        result.plan,
        seed=task.seed,
        noise=task.noise,
        rate=10.0,
        prediction=result.prediction,
    )
    outcome = simulate(task.scenario, result.plan, factors, [writer.observe])
    writer.close(outcome)
    os.replace(temporary, final)
    return outcome


def run_chunk(task: ChunkTask) -> ChunkResult:
    """Simulate every replication of the chunk's blocks for every planner of the cell."""
    try:
        result = _run_chunk(task)
    except OverflowError as error:
        raise InputError("sweep", f"at {task.cell_label}: {out_of_range(error)}") from None
    for column in ("makespan", "carrier_distance"):
        if not (np.abs(result.rows[column].to_numpy()) <= MAX_RESULT).all():
            raise InputError(
                "sweep",
                f"at {task.cell_label}: its numbers are too large to compute with "
                f"(a {column} is not finite or more than {MAX_RESULT:g})",
            )
    return result


def _run_chunk(task: ChunkTask) -> ChunkResult:
    engine = ENGINE_FUNCTIONS[task.engine]
    m = task.scenario.task_count
    frames: list[pd.DataFrame] = []
    for block_index in task.blocks:
        rows = block_rows(task.replications, block_index)
        block = block_factors(task.noise, task.seed, task.cell, block_index, m).rows(0, rows)
        first = block_index * BLOCK_SIZE
        replications = np.arange(first, first + rows, dtype=np.int64)
        for label, result in zip(task.labels, task.plans, strict=True):
            runs = engine(task.scenario, result.plan, block)
            frame = pd.DataFrame(
                {
                    "planner": label,
                    "replication": replications,
                    "seed": np.int64(task.seed),
                    "makespan": runs.makespan,
                    "carrier_distance": runs.carrier_distance,
                    "success": runs.success,
                    "failed_uavs": runs.failed_uavs,
                    "planned_makespan": result.prediction.makespan,
                }
            )
            frames.append(frame)
            if task.trace_dir is not None:
                for replication in task.trace_replications:
                    if first <= replication < first + rows:
                        factors = block.row(replication - first)
                        write_trace(task, task.trace_dir, label, result, replication, factors)
    rows_frame = pd.concat(frames, ignore_index=True)
    for position, (path, value) in enumerate(task.values):
        rows_frame.insert(position, path, value)
    rows_frame.insert(0, "cell", np.int64(task.cell))
    return ChunkResult(task.cell, task.blocks, rows_frame, tuple(task.trace_names()))
