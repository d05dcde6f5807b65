"""Study throughput (replications per second) with 1 and 2 workers and on a Dask LocalCluster.

The work is the studies package's own: chunk tasks of whole blocks
(:class:`studies.engines.ChunkTask`, :func:`studies.engines.run_chunk`) run
by its executors (:mod:`studies.executors`): in process, a local process pool
of 2 workers, and a Dask ``LocalCluster`` of 2 single-threaded worker
processes on loopback. The same chunks run on each, side by side in one run;
speed-ups are against the in-process run.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from benchmarks.common import Config, Goal, Section, table
from benchmarks.simulation_cost import NOISE, mission, reference_planner
from dessim.scenario_file import scenario_to_mapping

GOAL_SPEEDUP = 1.8
TASKS = 20
BLOCKS = 32
QUICK_BLOCKS = 4
SEED = 5
ROUNDS = 3


def chunk_tasks(blocks_per_chunk: int, blocks: int, engine: str) -> list[Any]:
    """The study's chunk tasks for one cell: ``blocks`` blocks of 256 replications."""
    from studies.engines import ChunkTask
    from studies.grid import BLOCK_SIZE

    scenario, plan = mission(TASKS, SEED)
    replications = blocks * BLOCK_SIZE
    return [
        ChunkTask(
            cell=0,
            cell_label="c0",
            values=(),
            blocks=tuple(range(first, min(first + blocks_per_chunk, blocks))),
            scenario=scenario,
            noise=NOISE,
            labels=(plan.planner,),
            plans=(plan,),
            seed=SEED,
            replications=replications,
            engine=engine,
        )
        for first in range(0, blocks, blocks_per_chunk)
    ]


def _replications(tasks: Sequence[Any]) -> int:
    return sum(int(task.size) for task in tasks)


def timed_run(executor: Any, function: Callable[[Any], Any], tasks: Sequence[Any]) -> float:
    started = time.perf_counter()
    for _ in executor.run(function, tasks):
        pass
    return time.perf_counter() - started


def study_rows(blocks: int, scheduler: str | None) -> list[list[object]]:
    """Whole studies through ``studies.runner.run_study``: plan, simulate, store (no report)."""
    try:
        from studies.runner import run_study
        from studies.spec import study_from_mapping
    except ImportError as error:
        return [["–", f"studies.runner is not importable here ({error})", None, None, None]]
    from studies.grid import BLOCK_SIZE

    scenario, plan = mission(TASKS, SEED)
    rows: list[list[object]] = []
    runs: list[tuple[str, str, int | None, str | None]] = [
        ("simpy", "--workers 1", 1, None),
        ("simpy", "--workers 2", 2, None),
    ]
    if scheduler is not None:
        runs.append(("simpy", "--scheduler (LocalCluster, 2 workers)", None, scheduler))
    runs.append(("batch", "--workers 1", 1, None))
    with tempfile.TemporaryDirectory(prefix="dessim-bench-") as folder:
        for index, (engine, how, workers, address) in enumerate(runs):
            spec = study_from_mapping(
                {
                    "name": "throughput",
                    "scenario": scenario_to_mapping(scenario),
                    "planners": [plan.planner],
                    "noise": NOISE.to_dict(),
                    "replications": blocks * BLOCK_SIZE,
                    "seed": SEED,
                    "engine": engine,
                },
                "<benchmark study>",
            )
            started = time.perf_counter()
            result = run_study(
                spec,
                Path(folder) / f"run{index}",
                workers=workers,
                scheduler=address,
                report=False,
                progress=False,
            )
            seconds = time.perf_counter() - started
            rows.append([engine, how, result.runs, seconds, result.runs / seconds])
    return rows


def run(config: Config) -> Section:
    try:
        from studies.engines import run_chunk
        from studies.executors import InProcessExecutor, LocalPoolExecutor
    except ImportError as error:
        message = f"The studies package's executor layer is not importable here ({error})."
        return Section(
            "Study throughput",
            message,
            [Goal("2 workers", f"≥ {GOAL_SPEEDUP}×", "not measured", False, message)],
        )
    blocks = QUICK_BLOCKS if config.quick else BLOCKS
    rounds = 1 if config.quick else ROUNDS
    notes: list[str] = []
    load_before = os.getloadavg()

    local_tasks = chunk_tasks(1, blocks, "simpy")
    count = _replications(local_tasks)
    inprocess = InProcessExecutor()
    started = time.perf_counter()
    pool = LocalPoolExecutor(2)
    timed_run(pool, run_chunk, local_tasks[:2])  # fork both workers
    pool_start = time.perf_counter() - started

    dask: Any = None
    cluster: Any = None
    dask_start = math.nan
    dask_tasks: list[Any] = []
    try:
        from distributed import LocalCluster

        from studies.executors import DaskExecutor

        started = time.perf_counter()
        cluster = LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        )
        dask = DaskExecutor(cluster.scheduler_address)
        dask_tasks = chunk_tasks(dask.blocks_per_chunk, blocks, "simpy")
        timed_run(dask, run_chunk, dask_tasks[:2])  # warm both workers
        dask_start = time.perf_counter() - started
    except ImportError as error:
        notes.append(f"Dask is not installed ({error}); no Dask row.")

    # Interleaved rounds, best of each: the 2 cores are shared, and load that comes and
    # goes should not favour whichever executor happened to run in a quiet moment.
    one = two = dask_seconds = math.inf
    cpu_share = 0.0
    for _ in range(rounds):
        cpu_started = time.process_time()
        seconds = timed_run(inprocess, run_chunk, local_tasks)
        if seconds < one:
            one, cpu_share = seconds, (time.process_time() - cpu_started) / seconds
        two = min(two, timed_run(pool, run_chunk, local_tasks))
        if dask is not None:
            dask_seconds = min(dask_seconds, timed_run(dask, run_chunk, dask_tasks))
    pool.close()
    if dask is not None:
        dask.close()

    rows: list[list[object]] = [
        ["simpy", "1 worker, in process", "256", 0.0, one, count / one, 1.0],
        ["simpy", "2 local worker processes", "256", pool_start, two, count / two, one / two],
    ]
    two_speedup = one / two
    dask_speedup = math.nan
    if dask is not None:
        dask_count = _replications(dask_tasks)
        dask_speedup = one / dask_seconds * dask_count / count
        rows.append(
            [
                "simpy",
                "Dask LocalCluster, 2 workers",
                f"{256 * dask.blocks_per_chunk}",
                dask_start,
                dask_seconds,
                dask_count / dask_seconds,
                dask_speedup,
            ]
        )
    batch_tasks = chunk_tasks(1, blocks, "batch")
    batch_one = min(timed_run(inprocess, run_chunk, batch_tasks) for _ in range(rounds))
    rows.append(
        ["batch", "1 worker, in process", "256", 0.0, batch_one, count / batch_one, one / batch_one]
    )
    end_to_end = study_rows(blocks, None if cluster is None else cluster.scheduler_address)
    if cluster is not None:
        cluster.close()
    load_after = os.getloadavg()

    goals = [
        Goal(
            "study throughput scales on 2 workers",
            f"≥ {GOAL_SPEEDUP}× with chunks of ≥ 100 replications",
            f"{two_speedup:.2f}× (local pool, 256 per chunk); Dask {dask_speedup:.2f}×",
            two_speedup >= GOAL_SPEEDUP,
            f"load average {load_before[0]:.2f} before, {load_after[0]:.2f} after "
            "(the 2 cores are shared)",
        )
    ]
    parts = [
        f"{count:,} replications of one cell ({TASKS} tasks, a `{reference_planner()}` plan, "
        "lognormal noise cv 0.1), as the study runs them: whole blocks of 256 per chunk "
        "through `studies.engines.run_chunk` and the executors of `studies.executors`. "
        "Start-up (pool fork, or LocalCluster start and the first chunks) is measured apart "
        "and not in the throughput; speed-up is against the in-process run of the same chunks.",
        "",
        table(
            [
                "engine",
                "executor",
                "replications / chunk",
                "start-up s",
                "seconds",
                "replications / s",
                "speed-up",
            ],
            rows,
        ),
        "",
        f"Best of {rounds} interleaved rounds. Load average (1 min) {load_before[0]:.2f} "
        f"before and {load_after[0]:.2f} after these runs, on {os.cpu_count()} cores; the "
        f"in-process run got {cpu_share:.0%} of a core (CPU time / wall time), so other work "
        "on the machine took the rest.",
    ]
    parts += [
        "",
        "End to end through `studies.runner.run_study` (one cell, the same replications; "
        "planning, executor start-up and the results store included, the report with its "
        "plots left out), one run each:",
        "",
        table(["engine", "how", "runs", "seconds", "runs / s"], end_to_end),
    ]
    if notes:
        parts += ["", *notes]
    return Section("Study throughput", "\n".join(parts), goals)
