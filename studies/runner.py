"""Running a study end to end: plan every cell, simulate the missing chunks, store, report.

Each planner plans once per cell (in parallel on the executor); the chunks still
missing from the results directory are sent to the executor, and each finished
chunk is written as it arrives, so an interrupted study resumes where it
stopped. When every run is stored the parts are joined into runs.parquet (a
stream, one part at a time) and the statistics, plots and report are written
from it one cell at a time, so memory does not grow with the number of runs.

Chunk size follows the engine: a SimPy chunk is what the executor asks for (one
block of 256 replications locally, four on Dask); a batch (or ``auto``) chunk is
up to :data:`BATCH_CHUNK_VALUES` factor values (so up to 64 blocks when m is
small, fewer for big missions), but never so large that the workers run out of
chunks to share.
"""

from __future__ import annotations

import contextlib
import datetime
import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from dessim.errors import InputError, StoppedWork, short_repr
from dessim.plan import PlanningResult
from studies.engines import (
    CellJob,
    ChunkResult,
    ChunkTask,
    PlanTask,
    ShadowCheck,
    TraceResult,
    TraceTask,
    plan_cell,
    run_task,
    trace_path,
)
from studies.executors import Executor, TaskInputError, check_workers, make_executor
from studies.grid import BLOCK_SIZE, block_count, block_rows, iter_chunks
from studies.manifest import ResultsLock, describe_kept
from studies.progress import Progress
from studies.sequential import Moments, blocks_wanted, check_points, stopping_point
from studies.spec import Cell, StudySpec, cells, check_name, load_study
from studies.stats import RunsFile
from studies.store import (
    PARTS_DIR,
    TRACES_DIR,
    ResultsStore,
    check_target,
    missing_blocks,
    missing_count,
)

DEFAULT_RESULTS = Path("results")
REPORT_FILE = "report.md"
#: The most factor values (replications × tasks × 3 sources) of one batch-engine chunk.
BATCH_CHUNK_VALUES = 3 * 2**20
#: The most blocks of one batch-engine chunk (64 × 256 = 16,384 replications).
BATCH_MAX_BLOCKS = 64
#: Chunks per executor slot a batch study is cut into at least (load balance).
CHUNKS_PER_SLOT = 4


@dataclass(frozen=True)
class StudyRun:
    """What a run of a study did: where its results are and how many runs it computed."""

    out: Path
    runs: int
    computed: int
    seconds: float
    executor: str
    report: Path | None
    #: Files ``force`` left in the folder because dessim did not write them (relative).
    kept: tuple[str, ...] = ()
    #: Runs the shadow check ran on both engines, and their largest makespan gap (s).
    shadow: ShadowCheck = field(default_factory=ShadowCheck)
    #: Seconds until every run was stored with its statistics (before plots and report).
    runs_seconds: float = math.nan


def _stored_result(stored: ResultsStore, cell: Cell, label: str) -> PlanningResult:
    """A plan kept by an interrupted run, re-predicted for its cell's scenario."""
    from planners import predict

    kept = stored.load_plan(cell.label, label)
    return PlanningResult(kept.plan, predict(cell.scenario, kept.plan, bound=False), kept.stats)


def plan_cells(
    spec: StudySpec,
    study_cells: list[Cell],
    executor: Executor,
    stored: ResultsStore | None = None,
) -> list[list[PlanningResult]]:
    """Every planner's plan at every cell, planned in parallel on ``executor``; a cell a
    planner cannot plan is an InputError.

    With ``stored`` (a resume) the plans already in its plans/ are reused, so every run
    of a resumed study simulates the same plans even if a planner is time-limited.
    """
    plans: dict[tuple[int, int], PlanningResult] = {}
    jobs: list[PlanTask] = []
    for cell in study_cells:
        for index, (entry, params) in enumerate(zip(spec.planners, cell.params, strict=True)):
            if stored is not None and stored.plan_path(cell.label, entry.label).is_file():
                plans[cell.index, index] = _stored_result(stored, cell, entry.label)
            else:
                jobs.append(PlanTask(cell.index, index, entry.name, params, cell.scenario))
    try:
        for result in executor.run(plan_cell, jobs):
            plans[result.cell, result.entry] = result.result
    except TaskInputError as failure:
        job = jobs[failure.index]
        raise InputError(
            spec.source,
            f"planner {spec.labels[job.entry]} at {study_cells[job.cell].describe()}: "
            f"{failure.problem}",
            ["planners", job.entry],
        ) from failure.error
    return [
        [plans[cell.index, index] for index in range(len(spec.planners))] for cell in study_cells
    ]


def _block_moments(
    spec: StudySpec, rows: pd.DataFrame, metric: str
) -> dict[tuple[int, int], list[Moments]]:
    """Per (cell, block) of ``rows``, each planner's moments of ``metric`` (study order)."""
    result: dict[tuple[int, int], list[Moments]] = {}
    blocks = rows["replication"].to_numpy() // BLOCK_SIZE
    for (cell, block), group in rows.groupby([rows["cell"], blocks], sort=True):
        by_planner = dict(tuple(group.groupby("planner", sort=False)))
        result[int(cell), int(block)] = [  # type: ignore[call-overload]
            Moments.of(by_planner[label].sort_values("replication")[metric].to_numpy(dtype=float))
            for label in spec.labels
        ]
    return result


def _chunk_rows(result: ChunkResult, metric: str) -> pd.DataFrame:
    """The columns of a finished chunk the stopping rule reads (planner as its label)."""
    labels = np.asarray(result.labels, dtype=object)
    return pd.DataFrame(
        {
            "cell": np.int64(result.cell),
            "planner": labels[result.columns["planner"].astype(np.int64)],
            "replication": result.columns["replication"],
            metric: result.columns[metric],
        }
    )


def _run_until(
    spec: StudySpec,
    jobs: list[CellJob],
    traces: list[TraceTask],
    store: ResultsStore,
    executor: Executor,
    meter: Progress,
    done: set[tuple[int, int]],
    blocks_per_chunk: int,
) -> tuple[int, dict[int, int], ShadowCheck]:
    """Run every cell in rounds of blocks until :func:`studies.sequential.stopping_point`
    decides it (docs/studies.md, "Replications until a precision target"); returns the
    runs computed, each cell's replication count and the shadow check. The decisions
    depend on the data of the cell's first blocks only, so workers, chunking and resumes
    do not change them. The traces (replications below ``min``) run in the first round."""
    precision = spec.precision
    assert precision is not None
    known: dict[tuple[int, int], list[Moments]] = {}
    for name in store.manifest.listed(f"{PARTS_DIR}/"):  # blocks kept by a resumed run
        if (store.root / name).is_file():
            stored = _block_moments(spec, pd.read_parquet(store.root / name), precision.metric)
            known.update({key: value for key, value in stored.items() if key in done})
    counts: dict[int, int] = {}
    computed = 0
    shadow = ShadowCheck()
    pending_traces: list[TraceTask] = list(traces)
    while True:
        wanted: list[tuple[int, int]] = []
        for job in jobs:
            if job.cell in counts:
                continue
            prefix: list[list[Moments]] = []
            while (job.cell, len(prefix)) in known:
                prefix.append(known[job.cell, len(prefix)])
            stop = stopping_point(prefix, precision)
            if stop is not None:
                counts[job.cell] = stop
                continue
            wanted += [
                (job.cell, block)
                for block in range(len(prefix), blocks_wanted(prefix, precision))
                if (job.cell, block) not in known
            ]
        if not wanted and not pending_traces:
            return computed, counts, shadow
        rows = sum(block_rows(spec.replications, block) for _, block in wanted)
        meter.expect(meter.count + rows * len(spec.planners))
        chunks = (
            ChunkTask(jobs[cell], blocks) for cell, blocks in iter_chunks(wanted, blocks_per_chunk)
        )
        work: Iterator[ChunkTask | TraceTask] = itertools.chain(pending_traces, chunks)
        pending_traces = []
        for result in executor.run(run_task, work):
            if isinstance(result, TraceResult):
                store.manifest.record_written([f"{TRACES_DIR}/{result.name}"])
                continue
            store.write_part(result)
            known.update(
                _block_moments(spec, _chunk_rows(result, precision.metric), precision.metric)
            )
            computed += len(result)
            shadow += result.shadow
            meter.update(len(result))


def results_root(spec: StudySpec, out: str | Path | None) -> Path:
    """The resolved (absolute, symlinks followed) results folder of a run: ``out``, or
    ``results/<name>`` in the current folder. The current folder, the home folder, a
    file-system root and the study file's own folder are refused: a results folder
    is a folder of its own."""
    if out is None:
        root = DEFAULT_RESULTS / check_name(spec.name, spec.source)
    else:
        root = Path(out).expanduser()
    root = root.resolve()
    forbidden = {
        Path.cwd().resolve(): "the current folder",
        Path.home().resolve(): "the home folder",
        Path(root.anchor): "a file-system root",
    }
    source = Path(spec.source)
    if source.is_file():
        forbidden.setdefault(source.resolve().parent, "the study file's own folder")
    if root in forbidden:
        raise InputError(
            "out",
            f"{root} is {forbidden[root]}; a results folder must be a folder of its own "
            "(for example results/NAME)",
        )
    return root


def check_remote(spec: StudySpec, scheduler: str | None, allow_remote: bool) -> None:
    """Refuse a Dask scheduler named by the study file (``executor:``) unless the caller
    confirmed it; any address counts, loopback included (a local scheduler may be
    anyone's). ``scheduler`` given by the caller overrides the file and is confirmed."""
    if scheduler is not None or allow_remote:
        return
    if spec.executor is None or spec.executor == "local":
        return
    raise InputError(
        spec.source,
        f"names the Dask scheduler {short_repr(spec.executor)}, whose results this process "
        "would unpickle (running code it sends); a study file may name a scheduler only "
        "when the caller confirms it (allow_remote, or give the address as scheduler), "
        "or use executor: local",
        ["executor"],
    )


def cell_jobs(
    spec: StudySpec,
    study_cells: list[Cell],
    plans: list[list[PlanningResult]],
    store: ResultsStore,
) -> list[CellJob]:
    """What every chunk of each cell shares (one object per cell, sent once to Dask)."""
    return [
        CellJob(
            cell=cell.index,
            cell_label=cell.label,
            values=cell.values,
            scenario=cell.scenario,
            noise=cell.noise,
            labels=spec.labels,
            plans=tuple(plans[cell.index]),
            seed=spec.seed,
            replications=spec.replications,
            engine=spec.engine,
            shadow=spec.shadow if spec.engine == "auto" else 0,
            trace_replications=spec.trace_replications,
            trace_dir=str(store.traces) if spec.trace_replications else None,
            policies=spec.policies,
            operated=spec.operated,
        )
        for cell in study_cells
    ]


def trace_tasks(
    spec: StudySpec, jobs: list[CellJob], done: set[tuple[int, int]], store: ResultsStore
) -> list[TraceTask]:
    """The traces still to write: those of blocks still to compute, and any other whose
    file the manifest does not record as written (a run killed before it landed)."""
    tasks = []
    for job in jobs:
        for planner, label in enumerate(spec.labels):
            for replication in spec.trace_replications:
                name = f"{TRACES_DIR}/{trace_path('', job.cell_label, label, replication).name}"
                block_done = (job.cell, replication // BLOCK_SIZE) in done
                if not block_done or store.manifest.problem(name) is not None:
                    tasks.append(TraceTask(job, planner, replication))
    return tasks


def chunk_blocks(spec: StudySpec, study_cells: list[Cell], executor: Executor, missing: int) -> int:
    """Blocks per chunk: the executor's choice for SimPy; for the batch engine (and
    ``auto``) as many as fit :data:`BATCH_CHUNK_VALUES` (at most
    :data:`BATCH_MAX_BLOCKS`), cut so every executor slot gets several chunks."""
    if spec.engine == "simpy":
        return executor.blocks_per_chunk
    tasks = max((cell.scenario.task_count for cell in study_cells), default=1)
    fit = max(1, BATCH_CHUNK_VALUES // (3 * BLOCK_SIZE * max(tasks, 1)))
    per_cell = block_count(spec.replications)
    share = -(-missing // max(1, executor.slots * CHUNKS_PER_SLOT))
    return max(1, min(fit, BATCH_MAX_BLOCKS, per_cell, max(share, executor.blocks_per_chunk)))


def statistics_and_report(
    store: ResultsStore,
    spec: StudySpec,
    study_cells: list[Cell],
    runs: RunsFile,
    workers: int | None,
    *,
    report: bool,
) -> Path | None:
    """summary.csv and comparisons.csv (read from runs.parquet a cell at a time), and
    with ``report`` the plots and report.md; returns report.md's path, if written."""
    from studies.report import write_report, write_statistics

    if report:
        return write_report(store, spec, study_cells, runs, workers)
    write_statistics(store, spec, runs)
    return None


def run_study(
    study: str | Path | StudySpec,
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    force: bool = False,
    *,
    report: bool = True,
    progress: bool = True,
    allow_remote: bool = False,
) -> StudyRun:
    """Run (or resume) a study into ``out`` (default ``results/<name>``).

    ``study`` is a :class:`StudySpec` or the path of a study file. ``resume`` continues
    an interrupted run in ``out``; ``force`` starts over, deleting the files dessim wrote
    there (those its manifest.json lists) and nothing else. The folder is locked for the
    whole run: a second run on it is an InputError naming the first.

    The runs and summary.csv/comparisons.csv are always written; ``report=False`` skips
    the plots and report.md (``rebuild_report(out)`` draws them later).

    ``scheduler`` (or the study's ``executor:``) is a Dask scheduler address; without
    one the chunks run on a local pool of ``workers`` processes (default all cores).
    Results come back from a scheduler unpickled, which runs code the scheduler's
    workers send, so a study file's ``executor:`` address is used only with
    ``allow_remote=True`` (an address given as ``scheduler`` is the caller's own
    choice and needs no confirmation); otherwise it is an InputError naming
    ``executor``, raised before anything is written.
    """
    spec = study if isinstance(study, StudySpec) else load_study(study)
    check_remote(spec, scheduler, allow_remote)
    check_workers(workers)
    if resume and force:
        raise InputError("resume", "resume or force (start over), not both")
    root = results_root(spec, out)
    if root.exists() and not root.is_dir():
        raise InputError("out", f"{root} is a file, not a folder")
    created = [folder for folder in (root, *root.parents) if not folder.exists()]
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InputError("out", f"cannot create {root}: {error.strerror or error}") from None
    try:
        with ResultsLock(root, "out"):
            return _run_locked(spec, root, workers, scheduler, resume, force, report, progress)
    finally:
        for folder in created:  # nothing was written (bad input found while planning)
            if not folder.is_dir() or any(folder.iterdir()):
                break
            folder.rmdir()


def _run_locked(
    spec: StudySpec,
    root: Path,
    workers: int | None,
    scheduler: str | None,
    resume: bool,
    force: bool,
    report: bool,
    progress: bool,
) -> StudyRun:
    from dessim import __version__

    address = scheduler if scheduler is not None else spec.executor
    study_cells = cells(spec)
    provenance = {
        "dessim": __version__,
        "source": spec.source,
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }
    target = check_target(root, spec, resume=resume, force=force)
    previous = ResultsStore.resumed(target) if target.mode == "resume" else None
    done: set[tuple[int, int]] = set()
    damaged: list[tuple[str, str]] = []
    if previous is not None:
        done, damaged = previous.verified_blocks()
    missing = missing_count(spec, len(study_cells), done)
    plan_jobs = len(study_cells) * len(spec.planners)
    total = len(study_cells) * len(spec.planners) * spec.replications
    if spec.precision is not None:  # unknown until the cells stop: count the first look
        total = len(study_cells) * len(spec.planners) * check_points(spec.precision)[0]
    already = sum(block_rows(spec.replications, b) for c, b in done if c < len(study_cells))
    try:
        executor = make_executor(workers, address, max(missing, plan_jobs))
    except InputError as error:  # blame where the address came from: the file's executor
        if scheduler is None and error.source == "scheduler":
            raise InputError(spec.source, error.problem, ["executor"]) from None
        raise
    meter = Progress(spec.name, total, already * len(spec.planners), enabled=progress)
    for name, problem in damaged:
        meter.note(f"{spec.name}: {root / name}: {problem}; computing its runs again")
    with contextlib.closing(executor):
        try:
            plans = plan_cells(spec, study_cells, executor, previous)  # before writing anything
        except StoppedWork as stop:
            raise StoppedWork(
                f"{spec.name}: {stop} while planning; nothing was written: run the study again"
            ) from None
        store, kept = ResultsStore.prepare(
            target, spec, provenance, __version__, tuple(name for name, _ in damaged)
        )
        if kept:
            meter.note(f"{spec.name}: {root}: {describe_kept(kept)}")
        for cell, row in zip(study_cells, plans, strict=True):
            for label, plan in zip(spec.labels, row, strict=True):
                store.save_plan(cell.label, label, plan)
        jobs = cell_jobs(spec, study_cells, plans, store)
        traces = trace_tasks(spec, jobs, done, store)
        store.manifest.expect(f"{TRACES_DIR}/{task.name}" for task in traces)
        blocks_per_chunk = chunk_blocks(spec, study_cells, executor, missing)
        chunks = (
            ChunkTask(jobs[cell], blocks)
            for cell, blocks in iter_chunks(
                missing_blocks(spec, len(study_cells), done), blocks_per_chunk
            )
        )
        computed = 0
        shadow = ShadowCheck()
        counts: dict[int, int] | None = None
        try:
            if spec.precision is not None:  # rounds of blocks until each cell stops
                computed, counts, shadow = _run_until(
                    spec, jobs, traces, store, executor, meter, done, blocks_per_chunk
                )
                traces, chunks = [], (task for task in list[ChunkTask]())
            # Traces first: the longest tasks, so the chunks fill the gaps they leave.
            work: Iterator[ChunkTask | TraceTask] = itertools.chain(traces, chunks)
            for result in executor.run(run_task, work):
                if isinstance(result, TraceResult):
                    store.manifest.record_written([f"{TRACES_DIR}/{result.name}"])
                    continue
                store.write_part(result)
                computed += len(result)
                shadow += result.shadow
                meter.update(len(result))
        except TaskInputError as failure:  # a cell whose numbers no simulation can take
            raise InputError(spec.source, failure.problem, [failure.source]) from failure.error
        except StoppedWork as stop:
            meter.close()
            raise StoppedWork(
                f"{spec.name}: {stop}; the finished runs are kept in {root}: resume the study "
                "there to continue"
            ) from None
        except KeyboardInterrupt:
            meter.close(
                f"{spec.name}: interrupted; the finished runs are kept in {root}; "
                "resume the study there to continue"
            )
            raise
    meter.finish_bar()
    runs = store.collect_runs(spec, len(study_cells), counts)
    runs_seconds = meter.elapsed  # the runs are computed and stored; statistics follow
    where = str(root / REPORT_FILE) if report else str(root)
    summary = meter.summary(where)
    if shadow.runs:
        meter.note(
            f"{spec.name}: shadow check: {shadow.runs} runs agree on the batch engine and "
            f"the SimPy model (largest makespan difference {shadow.largest:.3g} s)"
        )
    try:
        report_path = statistics_and_report(store, spec, study_cells, runs, workers, report=report)
    except StoppedWork as stop:
        raise StoppedWork(
            f"{spec.name}: {stop} while drawing the report; every run is stored in {root}: "
            "rebuild the report from it"
        ) from None
    meter.close(summary)
    return StudyRun(
        root,
        spec.replications * len(study_cells) * len(spec.planners),
        computed,
        meter.elapsed,
        executor.description,
        report_path,
        tuple(kept),
        shadow,
        runs_seconds,
    )
