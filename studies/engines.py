"""Running one chunk of a study: whole blocks of replications of one cell, every planner.

A chunk is a :class:`CellJob` (everything a worker needs about the cell: scenario,
noise, the cell's plans, seed, engine) and the indices of the blocks to run, so it
runs the same in this process, in a local process pool or on a Dask worker (which
receives the cell's job once and the blocks per task). Each block's factors are
drawn once and fed to every planner (common random numbers).

Engines (``engine:`` of the study file):

- ``simpy``, the reference: :func:`dessim.simulation.simulate` per replication;
- ``batch``: :func:`dessim.batch.evaluate_block` on all the chunk's blocks at once;
- ``auto`` (the default): the batch engine for every replication that needs no trace,
  SimPy for the traced ones, and a **shadow check**: the first ``shadow``
  replications of every cell (and every traced one) run on both engines, and a
  difference of more than :data:`SHADOW_TOLERANCE` s in makespan (or any difference
  in success or failed UAVs) stops the study with :class:`EngineMismatch`.

Results are columns, never Python objects per replication: seconds (makespan),
metres (carrier distance), success and the number of UAVs that ran dry, one
numpy array each, planner-major (all replications of the first planner, then the
next), ready to become one Arrow table per chunk.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from dessim.errors import InputError
from dessim.noise import FactorBlock, Factors, NoiseSpec
from dessim.plan import Plan, PlanningResult
from dessim.scenario import Scenario
from dessim.simulation import Outcome, paused_gc, simulate
from studies import collect_columns, operations_columns
from studies.grid import BLOCK_SIZE, block_factors, block_rows

if TYPE_CHECKING:
    from studies.spec import Scalar

#: The largest makespan (s) or carrier distance (m) a study accepts: a cell past it
#: (a τ of 1e307 s) is bad input, since neither the statistics nor the plots (whose
#: axis arithmetic overflows near the float maximum) can use it.
MAX_RESULT = 1e300
#: The largest makespan difference (s) the shadow check accepts between the engines;
#: past 1e3 s of makespan the bound is relative (1e-12 of it, a few thousand ulps),
#: since a float cannot hold 1e-9 s of a very long mission.
SHADOW_TOLERANCE = 1e-9
SHADOW_RELATIVE = 1e-12

#: The result columns every part and runs.parquet hold after the sweep columns.
RESULT_COLUMNS: tuple[str, ...] = (
    "planner",
    "replication",
    "study_seed",
    "makespan",
    "carrier_distance",
    "success",
    "failed_uavs",
    "planned_makespan",
)

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


class EngineMismatch(RuntimeError):
    """The shadow check found the batch engine and the SimPy model disagreeing: a bug in
    dessim (never bad input), so the study stops rather than store unchecked results."""


@dataclass(frozen=True)
class CellJob:
    """What every chunk of one cell shares: sent to a Dask cluster once per cell."""

    cell: int
    cell_label: str
    values: tuple[tuple[str, Scalar], ...]
    scenario: Scenario
    noise: NoiseSpec
    labels: tuple[str, ...]
    plans: tuple[PlanningResult, ...]
    seed: int
    replications: int
    engine: str = "auto"
    #: ``auto`` only: replications 0 … shadow − 1 of the cell also run on SimPy.
    shadow: int = 0
    trace_replications: tuple[int, ...] = ()
    trace_dir: str | None = None
    #: Each entry's policy and parameters (policies/); with ``operated`` every replication
    #: runs operated on the SimPy model (dessim.simulation.operate), whatever ``engine`` says.
    policies: tuple[tuple[str, Mapping[str, Any]], ...] = ()
    operated: bool = False

    def describe(self) -> str:
        where = ", ".join(f"{path}={value}" for path, value in self.values)
        return f"{self.cell_label} ({where})" if where else self.cell_label


@dataclass(frozen=True)
class ChunkTask:
    """Consecutive blocks of one cell to simulate for every planner."""

    job: CellJob
    blocks: tuple[int, ...]

    @property
    def cell(self) -> int:
        return self.job.cell

    @property
    def size(self) -> int:
        """Replications in this chunk (per planner)."""
        return sum(block_rows(self.job.replications, block) for block in self.blocks)

    def split(self) -> tuple[CellJob, tuple[int, ...]]:
        """The part shared by every chunk of the cell, and this chunk's own part."""
        return self.job, self.blocks

    @staticmethod
    def join(job: CellJob, blocks: tuple[int, ...]) -> ChunkTask:
        return ChunkTask(job, blocks)

    def traced(self) -> list[int]:
        r"""The replications of this chunk that are traced (their rows come from SimPy
        under ``auto``; the traces themselves are :class:`TraceTask`\ s)."""
        job = self.job
        if job.trace_dir is None:
            return []
        return [r for r in job.trace_replications if r // BLOCK_SIZE in self.blocks]


@dataclass(frozen=True)
class TraceTask:
    """Write the MCAP trace of one replication of one planner (a task of its own, so
    traces spread over the workers like chunks do)."""

    job: CellJob
    planner: int
    replication: int

    @property
    def name(self) -> str:
        """The trace's file name in ``trace_dir``."""
        label = self.job.labels[self.planner]
        return trace_path("", self.job.cell_label, label, self.replication).name

    def split(self) -> tuple[CellJob, tuple[int, int]]:
        return self.job, (self.planner, self.replication)

    @staticmethod
    def join(job: CellJob, own: tuple[int, int]) -> TraceTask:
        return TraceTask(job, *own)


@dataclass(frozen=True)
class TraceResult:
    """A trace written: its cell and file name (in ``trace_dir``)."""

    cell: int
    name: str


def chunk_task(
    cell: int,
    cell_label: str,
    values: tuple[tuple[str, Scalar], ...],
    blocks: tuple[int, ...],
    scenario: Scenario,
    noise: NoiseSpec,
    labels: tuple[str, ...],
    plans: tuple[PlanningResult, ...],
    seed: int,
    replications: int,
    engine: str = "auto",
    shadow: int = 0,
    trace_replications: tuple[int, ...] = (),
    trace_dir: str | None = None,
) -> ChunkTask:
    """A chunk of a one-off cell (benchmarks, tests): its job and its blocks."""
    job = CellJob(
        cell, cell_label, values, scenario, noise, labels, plans, seed, replications,
        engine, shadow, trace_replications, trace_dir,
    )  # fmt: skip
    return ChunkTask(job, blocks)


@dataclass(frozen=True)
class ShadowCheck:
    """What the shadow check of a chunk compared: runs on both engines, largest |Δ| (s)."""

    runs: int = 0
    largest: float = 0.0

    def __add__(self, other: ShadowCheck) -> ShadowCheck:
        return ShadowCheck(self.runs + other.runs, max(self.largest, other.largest))


@dataclass(frozen=True)
class ChunkResult:
    """The runs of one chunk as columns: ``cell``, the sweep columns, then
    :data:`RESULT_COLUMNS` (``planner`` as codes into ``labels``), planner-major."""

    cell: int
    blocks: tuple[int, ...]
    columns: Mapping[str, np.ndarray[Any, Any]]
    labels: tuple[str, ...]
    values: tuple[tuple[str, Scalar], ...]
    shadow: ShadowCheck = field(default_factory=ShadowCheck)

    def __len__(self) -> int:
        return int(self.columns["replication"].shape[0])

    def table(self) -> Any:
        """The runs as a ``pyarrow.Table`` (planner as strings, sweep values repeated)."""
        import pyarrow as pa

        count = len(self)
        arrays: dict[str, Any] = {"cell": pa.array(np.full(count, self.cell, dtype=np.int64))}
        for path, value in self.values:
            arrays[path] = sweep_column(value, count)
        collect = "landed_uavs" in self.columns  # a collect study (studies.collect_columns)
        names = collect_columns.result_columns(RESULT_COLUMNS, collect)
        if "tasks_served" in self.columns:  # a study with policies or faults
            names = (*names, *operations_columns.COLUMNS)
        for name in names:
            if name == "planner":
                codes = pa.array(self.columns["planner"].astype(np.int32))
                labels = pa.array(list(self.labels), type=pa.string())
                arrays[name] = pa.DictionaryArray.from_arrays(codes, labels).cast(pa.string())
            else:
                arrays[name] = pa.array(self.columns[name])
        return pa.table(arrays)


def sweep_column(value: Scalar, count: int) -> Any:
    """A sweep value repeated ``count`` times, typed as pandas would type it."""
    import pyarrow as pa

    if isinstance(value, bool):
        return pa.array(np.full(count, value, dtype=bool))
    if isinstance(value, int):
        return pa.array(np.full(count, value, dtype=np.int64))
    if isinstance(value, float):
        return pa.array(np.full(count, value, dtype=np.float64))
    return pa.DictionaryArray.from_arrays(
        pa.array(np.zeros(count, dtype=np.int32)), pa.array([value], type=pa.string())
    ).cast(pa.string())


@dataclass(frozen=True)
class BlockRuns:
    """One planner's results over the rows of one or more blocks."""

    makespan: FloatArray
    carrier_distance: FloatArray
    success: BoolArray
    failed_uavs: IntArray
    #: A collect mission's columns (:mod:`studies.collect_columns`); None for deploy.
    collect: Mapping[str, np.ndarray[Any, Any]] | None = None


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
        result = make_plan(task.scenario, task.planner, task.params, bound=False)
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


def _outcomes(outcomes: list[Outcome]) -> BlockRuns:
    return BlockRuns(
        makespan=np.array([o.makespan for o in outcomes], dtype=float),
        carrier_distance=np.array([o.carrier_distance for o in outcomes], dtype=float),
        success=np.array([o.success for o in outcomes], dtype=bool),
        failed_uavs=np.array([o.failed_uavs for o in outcomes], dtype=np.int64),
        collect=collect_columns.from_outcomes(outcomes),
    )


def _simpy_block(scenario: Scenario, plan: Plan, block: FactorBlock) -> BlockRuns:
    with paused_gc():  # a run leaves no reference cycles: see dessim.simulation.paused_gc
        return _outcomes(
            [simulate(scenario, plan, block.row(i)) for i in range(block.replications)]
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
        collect=collect_columns.from_block(outcome),
    )


#: Each engine's whole-block function (``auto`` evaluates blocks with the batch engine).
ENGINE_FUNCTIONS: dict[str, Callable[[Scenario, Plan, FactorBlock], BlockRuns]] = {
    "simpy": _simpy_block,
    "batch": _batch_block,
    "auto": _batch_block,
}


def trace_path(trace_dir: str | Path, cell_label: str, planner: str, replication: int) -> Path:
    """Where the MCAP trace of one replication goes: ``<cell>-<planner>-r<rep>.mcap``."""
    return Path(trace_dir) / f"{cell_label}-{planner}-r{replication}.mcap"


def write_trace(
    job: CellJob,
    trace_dir: str,
    label: str,
    result: PlanningResult,
    replication: int,
    factors: Factors,
) -> Outcome:
    """Simulate one replication with a trace observer; the trace is written atomically."""
    from dessim.trace import TraceWriter

    final = trace_path(trace_dir, job.cell_label, label, replication)
    temporary = final.with_name(f".tmp-{os.getpid()}-{final.name}")
    writer = TraceWriter(
        temporary,
        job.scenario,
        result.plan,
        seed=job.seed,
        noise=job.noise,
        rate=10.0,
        prediction=result.prediction,
    )
    outcome = simulate(job.scenario, result.plan, factors, [writer.observe])
    writer.close(outcome)
    os.replace(temporary, final)
    return outcome


def run_trace(task: TraceTask) -> TraceResult:
    """Write one trace: the replication's own row of its block's factors, simulated by
    the SimPy model with the trace observer."""
    job = task.job
    assert job.trace_dir is not None
    block = block_factors(
        job.noise, job.seed, job.cell, task.replication // BLOCK_SIZE, job.scenario.task_count
    )
    factors = block.row(task.replication % BLOCK_SIZE)
    label, result = job.labels[task.planner], job.plans[task.planner]
    write_trace(job, job.trace_dir, label, result, task.replication, factors)
    return TraceResult(job.cell, task.name)


def run_task(task: ChunkTask | TraceTask) -> ChunkResult | TraceResult:
    """Run a chunk or write a trace (the one function every executor is given)."""
    if isinstance(task, TraceTask):
        return run_trace(task)
    return run_chunk(task)


def run_chunk(task: ChunkTask) -> ChunkResult:
    """Simulate every replication of the chunk's blocks for every planner of the cell."""
    job = task.job
    try:
        result = _run_chunk(task)
    except OverflowError as error:
        raise InputError("sweep", f"at {job.cell_label}: {out_of_range(error)}") from None
    for column in ("makespan", "carrier_distance"):
        if not (np.abs(result.columns[column]) <= MAX_RESULT).all():
            raise InputError(
                "sweep",
                f"at {job.cell_label}: its numbers are too large to compute with "
                f"(a {column} is not finite or more than {MAX_RESULT:g})",
            )
    return result


def shadow_tolerance(makespan: float) -> float:
    """The largest makespan difference (s) the shadow check accepts at this makespan."""
    return max(SHADOW_TOLERANCE, SHADOW_RELATIVE * abs(makespan))


def check_shadow(
    job: CellJob, label: str, replication: int, batch: tuple[float, bool, int], simpy: Outcome
) -> float:
    """Compare one replication on both engines; returns |Δ makespan| (s), or raises
    :class:`EngineMismatch` naming the cell, planner and replication."""
    makespan, success, failed = batch
    difference = abs(makespan - simpy.makespan)
    if (
        difference <= shadow_tolerance(simpy.makespan)
        and success == simpy.success
        and failed == simpy.failed_uavs
    ):
        return difference
    raise EngineMismatch(
        f"shadow check failed at {job.describe()}, planner {label}, replication {replication}: "
        f"the batch engine gives makespan {makespan!r} s, success {success}, "
        f"{failed} failed UAVs; the SimPy model {simpy.makespan!r} s, {simpy.success}, "
        f"{simpy.failed_uavs} (makespans differ by {difference:.3g} s, more than "
        f"{SHADOW_TOLERANCE:g} s); the results are not stored: run the study with "
        "engine: simpy, and report this"
    )


#: Factor values per array (replications × m) of one batch evaluation: the batch
#: engine is fastest per replication when its (B, m) arrays stay in cache (measured:
#: 0.5 µs at B·m ≈ 25,000 against 1.4 µs at 400,000, m = 25), so a chunk of many
#: blocks is evaluated a few blocks at a time.
EVALUATION_VALUES = 2**14


def _factors(job: CellJob, blocks: tuple[int, ...]) -> FactorBlock:
    """The used rows of consecutive blocks' factors, as one block."""
    m = job.scenario.task_count
    parts = [
        block_factors(job.noise, job.seed, job.cell, b, m).rows(0, block_rows(job.replications, b))
        for b in blocks
    ]
    if len(parts) == 1:
        return parts[0]
    joined: dict[str, Any] = {}
    for item in dataclasses.fields(FactorBlock):
        values = [getattr(part, item.name) for part in parts]
        if all(isinstance(value, np.ndarray) for value in values):
            joined[item.name] = np.concatenate(values)
        elif all(value is None for value in values):
            joined[item.name] = None
        elif all(callable(value) for value in values):  # a deferred draw: join on first use
            joined[item.name] = functools.partial(_join_draws, tuple(values))
        else:
            raise ValueError(f"factor blocks disagree on {item.name!r}")
    return FactorBlock(**joined)


def _join_draws(draws: tuple[Callable[[], FloatArray], ...]) -> FloatArray:
    """Deferred draws of consecutive blocks (each drawn once), as one array."""
    return np.concatenate([draw() for draw in draws])


def _run_chunk(task: ChunkTask) -> ChunkResult:
    job = task.job
    planners, size = len(job.labels), task.size
    replications = np.concatenate(
        [
            np.arange(b * BLOCK_SIZE, b * BLOCK_SIZE + block_rows(job.replications, b))
            for b in task.blocks
        ]
    ).astype(np.int64)
    makespan = np.empty((planners, size))
    distance = np.empty((planners, size))
    success = np.empty((planners, size), dtype=bool)
    failed = np.empty((planners, size), dtype=np.int64)
    extra = collect_columns.empty(planners, size) if job.scenario.is_collect else None
    if job.operated:
        extra = operations_columns.empty(planners, size)
    engine = ENGINE_FUNCTIONS["simpy" if job.operated else job.engine]
    # Under auto, the first `shadow` replications of the cell and the traced ones run on
    # SimPy too (the traces themselves are TraceTasks, from the same factors).
    checked: set[int] = set()
    if job.engine == "auto" and replications[0] < job.shadow and not job.operated:
        checked.update(range(int(replications[0]), min(job.shadow, job.replications)))
    if job.engine == "auto" and not job.operated:
        checked.update(task.traced())
    step = (
        1
        if job.engine == "simpy"
        else max(1, EVALUATION_VALUES // (BLOCK_SIZE * max(job.scenario.task_count, 1)))
    )
    check = ShadowCheck()
    start = 0
    for group in range(0, len(task.blocks), step):
        blocks = task.blocks[group : group + step]
        factors = _factors(job, blocks)  # drawn once, shared by every planner
        stop = start + factors.replications
        here = replications[start:stop]
        for index, (label, result) in enumerate(zip(job.labels, job.plans, strict=True)):
            if job.operated:
                name, params = job.policies[index] if job.policies else ("open_loop", {})
                results, operated = operations_columns.operated_block(
                    job.scenario, result.plan, factors, name, params, job.noise
                )
                runs = BlockRuns(**results, collect=operated)
            else:
                runs = engine(job.scenario, result.plan, factors)
            makespan[index, start:stop] = runs.makespan
            distance[index, start:stop] = runs.carrier_distance
            success[index, start:stop] = runs.success
            failed[index, start:stop] = runs.failed_uavs
            if extra is not None and runs.collect is not None:
                for name, values in extra.items():
                    values[index, start:stop] = runs.collect[name]
            for replication in sorted(r for r in checked if here[0] <= r <= here[-1]):
                row = start + int(np.searchsorted(here, replication))
                outcome = simulate(job.scenario, result.plan, factors.row(row - start))
                batch = (float(makespan[index, row]), bool(success[index, row]),
                         int(failed[index, row]))  # fmt: skip
                check += ShadowCheck(1, check_shadow(job, label, replication, batch, outcome))
                # SimPy, the reference, gives the stored row of a checked replication.
                makespan[index, row] = outcome.makespan
                distance[index, row] = outcome.carrier_distance
                success[index, row] = outcome.success
                failed[index, row] = outcome.failed_uavs
                if extra is not None and outcome.collect is not None:
                    for name, values in extra.items():
                        values[index, row] = getattr(outcome.collect, name)
        start = stop
    columns: dict[str, np.ndarray[Any, Any]] = {
        "planner": np.repeat(np.arange(planners, dtype=np.int32), size),
        "replication": np.tile(replications, planners),
        "study_seed": np.full(planners * size, job.seed, dtype=np.int64),
        "makespan": makespan.reshape(-1),
        "carrier_distance": distance.reshape(-1),
        "success": success.reshape(-1),
        "failed_uavs": failed.reshape(-1),
        "planned_makespan": np.repeat(
            np.array([r.prediction.makespan for r in job.plans], dtype=float), size
        ),
    }
    if extra is not None:
        columns.update(
            operations_columns.flatten(extra) if job.operated else collect_columns.flatten(extra)
        )
    return ChunkResult(job.cell, task.blocks, columns, job.labels, job.values, check)
