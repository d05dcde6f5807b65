"""Running a study end to end: plan every cell, simulate the missing chunks, store, report.

Each planner plans once per cell (plans are deterministic); the chunks still
missing from the results directory are sent to the executor, and each finished
chunk is written as it arrives, so an interrupted study resumes where it
stopped. When every run is stored the parts are joined into runs.parquet and
the statistics, plots and report are written.
"""

from __future__ import annotations

import contextlib
import datetime
from dataclasses import dataclass
from pathlib import Path

from dessim.errors import InputError
from dessim.plan import Plan
from studies.engines import ChunkTask, run_chunk
from studies.executors import make_executor
from studies.grid import Cell, block_rows, cells, chunk_blocks
from studies.progress import Progress
from studies.report import write_report
from studies.spec import StudySpec
from studies.store import ResultsStore, missing_blocks

DEFAULT_RESULTS = Path("results")


@dataclass(frozen=True)
class StudyRun:
    """What a run of a study did: where its results are and how many runs it computed."""

    out: Path
    runs: int
    computed: int
    seconds: float
    executor: str
    report: Path | None


def plan_cells(
    spec: StudySpec, study_cells: list[Cell], stored: ResultsStore | None = None
) -> list[list[Plan]]:
    """Every planner's plan at every cell; a cell a planner cannot plan is an InputError.

    With ``stored`` (a resume) the plans already in its plans/ are reused, so the runs
    of a resumed study all simulate the same plans even if a planner is time-limited.
    """
    from planners import make_plan

    plans: list[list[Plan]] = []
    for cell in study_cells:
        row = []
        for entry, params in zip(spec.planners, cell.params, strict=True):
            if stored is not None and stored.plan_path(cell.label, entry.label).is_file():
                row.append(stored.load_plan(cell.label, entry.label))
                continue
            try:
                plan = make_plan(cell.scenario, entry.name, params, spec.source)
            except InputError as error:
                raise InputError(
                    spec.source,
                    f"planner {entry.label} at {cell.describe()}: {error.problem}",
                    ["planners"],
                ) from None
            row.append(plan)
        plans.append(row)
    return plans


def run_study(
    spec: StudySpec,
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    force: bool = False,
    *,
    report: bool = True,
    progress: bool = True,
) -> StudyRun:
    """Run (or resume) a study into ``out`` (default ``results/<name>``).

    ``scheduler`` (or the study's ``executor:``) is a Dask scheduler address; without
    one the chunks run on a local pool of ``workers`` processes (default all cores).
    """
    from dessim import __version__

    root = Path(out) if out is not None else DEFAULT_RESULTS / spec.name
    address = scheduler if scheduler is not None else spec.executor
    if workers is not None and workers < 1:
        raise InputError("--workers", f"must be at least 1 (got {workers})")
    study_cells = cells(spec)
    provenance = {
        "dessim": __version__,
        "source": spec.source,
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }
    ResultsStore.check_target(root, spec, resume=resume, force=force)
    previous = ResultsStore(root) if resume else None
    plans = plan_cells(spec, study_cells, previous)  # before touching the output directory
    store = ResultsStore.prepare(root, spec, provenance, resume=resume, force=force)
    for cell, row in zip(study_cells, plans, strict=True):
        for label, plan in zip(spec.labels, row, strict=True):
            store.save_plan(cell.label, label, plan)
    done = store.done_blocks()
    missing = missing_blocks(spec, len(study_cells), done)
    total = len(study_cells) * len(spec.planners) * spec.replications
    already = sum(block_rows(spec.replications, b) for c, b in done if c < len(study_cells))
    meter = Progress(spec.name, total, already * len(spec.planners), enabled=progress)
    executor = make_executor(workers, address, len(missing))
    tasks = [
        ChunkTask(
            cell=cell,
            cell_label=study_cells[cell].label,
            values=study_cells[cell].values,
            blocks=blocks,
            scenario=study_cells[cell].scenario,
            noise=study_cells[cell].noise,
            labels=spec.labels,
            plans=tuple(plans[cell]),
            seed=spec.seed,
            replications=spec.replications,
            engine=spec.engine,
            trace_replications=spec.trace_replications,
            trace_dir=str(store.traces) if spec.trace_replications else None,
        )
        for cell, blocks in chunk_blocks(missing, executor.blocks_per_chunk)
    ]
    computed = 0
    try:
        with contextlib.closing(executor):
            for result in executor.run(run_chunk, tasks):
                store.write_part(result)
                computed += len(result.rows)
                meter.update(len(result.rows))
    except KeyboardInterrupt:
        meter.close(f"{spec.name}: interrupted; continue with --resume --out {root}")
        raise
    meter.finish_bar()
    runs = store.collect_runs(spec, len(study_cells))
    report_path = write_report(store, spec, study_cells, runs) if report else None
    where = str(report_path) if report_path is not None else str(root)
    meter.close(meter.summary(where))
    return StudyRun(root, len(runs), computed, meter.elapsed, executor.description, report_path)
