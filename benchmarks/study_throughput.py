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
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks.common import ROOT, Config, Goal, Section, table
from benchmarks.simulation_cost import NOISE, mission, reference_planner
from dessim.scenario import scenario_to_mapping

GOAL_SPEEDUP = 1.8
GOAL_DASK = 1.8
GOAL_MAKE_STUDY_SECONDS = 3.0
GOAL_PIPELINE = 3.0
#: The study of the pipeline measure: one cell, one planner, m tasks, two sizes.
PIPELINE_TASKS = 25
PIPELINE_SIZES = (2_000, 40_000)
TASKS = 20
BLOCKS = 32
QUICK_BLOCKS = 4
SEED = 5
ROUNDS = 3


def chunk_tasks(blocks_per_chunk: int, blocks: int, engine: str) -> list[Any]:
    """The study's chunk tasks for one cell: ``blocks`` blocks of 256 replications (one
    shared :class:`studies.engines.CellJob`, as a study makes them)."""
    from planners import make_plan
    from studies.engines import CellJob, ChunkTask
    from studies.grid import BLOCK_SIZE

    scenario, plan = mission(TASKS, SEED)
    result = make_plan(scenario, plan.planner)
    replications = blocks * BLOCK_SIZE
    job = CellJob(
        cell=0,
        cell_label="c0",
        values=(),
        scenario=scenario,
        noise=NOISE,
        labels=(plan.planner,),
        plans=(result,),
        seed=SEED,
        replications=replications,
        engine=engine,
    )
    return [
        ChunkTask(job, tuple(range(first, min(first + blocks_per_chunk, blocks))))
        for first in range(0, blocks, blocks_per_chunk)
    ]


def _replications(tasks: Sequence[Any]) -> int:
    return sum(int(task.size) for task in tasks)


def measured_chunk(task: Any) -> tuple[Any, float]:
    """``run_chunk`` plus the CPU seconds the worker spent on it (module level: picklable)."""
    from studies.engines import run_chunk

    started = time.process_time()
    result = run_chunk(task)
    return result, time.process_time() - started


@dataclass(frozen=True)
class Timing:
    """Wall seconds of a run and the CPU seconds its workers got (cores = cpu / wall)."""

    wall: float
    cpu: float

    @property
    def cores(self) -> float:
        return self.cpu / self.wall


def timed_run(executor: Any, tasks: Sequence[Any]) -> Timing:
    started = time.perf_counter()
    cpu = sum(seconds for _, seconds in executor.run(measured_chunk, tasks))
    return Timing(time.perf_counter() - started, cpu)


def _best(current: Timing | None, new: Timing) -> Timing:
    return new if current is None or new.wall < current.wall else current


def throughput_note(one: Timing, two: Timing, load_before: float, load_after: float) -> str:
    """Why the 2-worker speed-up is what it is: the CPU the workers obtained, and their
    rate per core obtained against the single worker's (1 = no executor overhead)."""
    per_core = (one.wall / two.wall) * one.cores / two.cores
    verdict = (
        "so the pool adds no measurable overhead and any shortfall is the machine's load"
        if per_core >= 0.9
        else "so the executor itself loses time (pickling, chunk hand-off)"
    )
    return (
        f"the 2 workers obtained {two.cores:.2f} cores of CPU per wall second (of 2; the single "
        f"worker {one.cores:.2f}); per core obtained they ran at {per_core:.2f}× the single "
        f"worker's rate, {verdict}; load average {load_before:.2f} before, {load_after:.2f} after"
    )


def study_rows(
    blocks: int, runs: Sequence[tuple[str, str, int | None, str | None]]
) -> list[list[object]]:
    """Whole studies through ``studies.run_study``: plan, simulate, store (no report).

    ``runs``: (engine, description, workers, scheduler address) for each study run.
    """
    from studies import run_study, study_from_mapping
    from studies.grid import BLOCK_SIZE

    scenario, plan = mission(TASKS, SEED)
    rows: list[list[object]] = []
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


def _cpu_study(spec: Any, out: Path) -> float:
    """CPU seconds of this process for one in-process study (no report)."""
    from studies import run_study

    started = time.process_time()
    run_study(spec, out, workers=1, report=False, progress=False)
    return time.process_time() - started


def pipeline_figures(rounds: int) -> dict[str, float]:
    """Per-replication CPU µs of the batch engine inside a study (marginal: the
    difference of a 40,000- and a 2,000-replication study, one cell and planner, in
    process) and in isolation (``evaluate_block`` on a block of 256, and the block's
    draws plus ``evaluate_block``)."""
    from planners import make_plan
    from studies import study_from_mapping
    from studies.grid import BLOCK_SIZE, block_factors

    scenario, plan = mission(PIPELINE_TASKS, SEED)
    mapping = {
        "name": "pipeline",
        "scenario": scenario_to_mapping(scenario),
        "planners": [plan.planner],
        "noise": NOISE.to_dict(),
        "seed": SEED,
        "engine": "batch",
    }
    small, large = PIPELINE_SIZES
    costs: dict[int, float] = {}
    with tempfile.TemporaryDirectory(prefix="dessim-bench-") as folder:
        for size in PIPELINE_SIZES:
            spec = study_from_mapping({**mapping, "replications": size}, "<benchmark study>")
            if size == small:
                _cpu_study(spec, Path(folder) / "warm")
            costs[size] = min(
                _cpu_study(spec, Path(folder) / f"r{size}-{index}") for index in range(rounds + 2)
            )
    from dessim.batch import evaluate_block

    result = make_plan(scenario, plan.planner)
    block = block_factors(NOISE, SEED, 0, 0, PIPELINE_TASKS)
    calls = 200
    evaluate = draw = math.inf
    for _ in range(rounds + 2):
        started = time.process_time()
        for _ in range(calls):
            evaluate_block(scenario, result.plan, block)
        evaluate = min(evaluate, (time.process_time() - started) / (calls * BLOCK_SIZE))
        started = time.process_time()
        for index in range(calls):
            block_factors(NOISE, SEED, 0, index, PIPELINE_TASKS)
        draw = min(draw, (time.process_time() - started) / (calls * BLOCK_SIZE))
    marginal = (costs[large] - costs[small]) / (large - small)
    return {
        "marginal": marginal * 1e6,
        "evaluate": evaluate * 1e6,
        "draw": draw * 1e6,
        "small": costs[small],
        "large": costs[large],
    }


def make_study_figures(compare_simpy: bool) -> dict[str, Any]:
    """``make study`` (configs/dmax_sweep.yaml) on ``auto`` with 2 workers: seconds until
    its runs are stored, and its summary.csv against the SimPy engine's (if run)."""
    from studies import load_study, run_study

    spec = load_study(ROOT / "configs" / "dmax_sweep.yaml")
    figures: dict[str, Any] = {"runs": 0, "auto": math.nan, "simpy": math.nan}
    with tempfile.TemporaryDirectory(prefix="dessim-bench-") as folder:
        auto = run_study(spec, Path(folder) / "auto", workers=2, report=False, progress=False)
        figures.update(runs=auto.runs, auto=auto.runs_seconds, shadow=auto.shadow.runs)
        if compare_simpy:
            import dataclasses

            import numpy as np
            import pandas as pd

            simpy_spec = dataclasses.replace(spec, engine="simpy")
            simpy = run_study(
                simpy_spec, Path(folder) / "simpy", workers=2, report=False, progress=False
            )
            figures["simpy"] = simpy.runs_seconds
            mine = pd.read_csv(Path(folder) / "auto" / "summary.csv")
            reference = pd.read_csv(Path(folder) / "simpy" / "summary.csv")
            numbers = mine.select_dtypes("number").columns
            a, b = mine[numbers].to_numpy(float), reference[numbers].to_numpy(float)
            scale = np.maximum(np.abs(b), 1e-300)
            relative = np.where(np.isnan(a) & np.isnan(b), 0.0, np.abs(a - b) / scale)
            figures["identical"] = (Path(folder) / "auto" / "summary.csv").read_bytes() == (
                Path(folder) / "simpy" / "summary.csv"
            ).read_bytes()
            figures["relative"] = float(np.nanmax(relative))
    return figures


def run(config: Config) -> Section:
    from studies.executors import InProcessExecutor, LocalPoolExecutor

    blocks = QUICK_BLOCKS if config.quick else BLOCKS
    rounds = 1 if config.quick else ROUNDS
    notes: list[str] = []
    load_before = os.getloadavg()

    local_tasks = chunk_tasks(1, blocks, "simpy")
    count = _replications(local_tasks)
    inprocess = InProcessExecutor()
    started = time.perf_counter()
    pool = LocalPoolExecutor(2)
    timed_run(pool, local_tasks[:2])  # fork both workers
    pool_start = time.perf_counter() - started

    # Interleaved rounds, best of each: the 2 cores are shared, and load that comes and
    # goes should not favour whichever executor happened to run in a quiet moment.
    one: Timing | None = None
    two: Timing | None = None
    for _ in range(rounds):
        one = _best(one, timed_run(inprocess, local_tasks))
        two = _best(two, timed_run(pool, local_tasks))
    pool.close()
    batch_tasks = chunk_tasks(1, blocks, "batch")
    batch: Timing | None = None
    for _ in range(rounds):
        batch = _best(batch, timed_run(inprocess, batch_tasks))
    end_to_end = study_rows(
        blocks, [("simpy", "--workers 1", 1, None), ("simpy", "--workers 2", 2, None)]
    )
    end_to_end += study_rows(blocks, [("batch", "--workers 1", 1, None)])

    # Dask last: a LocalCluster keeps its scheduler in this process, whose thread would
    # slow down every in-process run measured while it is up.
    dask_start = math.nan
    dask_tasks: list[Any] = []
    on_dask: Timing | None = None
    try:
        from dask import config as dask_config
        from distributed import LocalCluster

        from studies.executors import DASK_WORKER_CONFIG, DaskExecutor

        started = time.perf_counter()
        with dask_config.set(DASK_WORKER_CONFIG):  # the workers docs/studies.md advises
            cluster = LocalCluster(  # type: ignore[no-untyped-call]
                n_workers=2,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
            )
        dask = DaskExecutor(cluster.scheduler_address)
        dask_tasks = chunk_tasks(dask.blocks_per_chunk, blocks, "simpy")
        timed_run(dask, dask_tasks[:2])  # warm both workers
        dask_start = time.perf_counter() - started
        for _ in range(rounds):
            on_dask = _best(on_dask, timed_run(dask, dask_tasks))
        dask.close()
        end_to_end.insert(
            2,
            study_rows(
                blocks,
                [
                    (
                        "simpy",
                        "--scheduler (LocalCluster, 2 workers)",
                        None,
                        cluster.scheduler_address,
                    )
                ],
            )[0],
        )
        cluster.close()
    except ImportError as error:
        notes.append(f"Dask is not installed ({error}); no Dask row.")
    assert one is not None and two is not None

    def row(
        engine: str, how: str, chunk: int, start: float, timing: Timing, n: int
    ) -> list[object]:
        speedup = (n / timing.wall) / (count / one.wall)
        return [engine, how, chunk, start, timing.wall, n / timing.wall, speedup, timing.cores]

    rows = [
        row("simpy", "1 worker, in process", 256, 0.0, one, count),
        row("simpy", "2 local worker processes", 256, pool_start, two, count),
    ]
    two_speedup = one.wall / two.wall
    dask_speedup = math.nan
    if on_dask is not None:
        dask_count = _replications(dask_tasks)
        dask_speedup = (dask_count / on_dask.wall) / (count / one.wall)
        rows.append(
            row("simpy", "Dask LocalCluster, 2 workers", 1024, dask_start, on_dask, dask_count)
        )
    assert batch is not None
    rows.append(row("batch", "1 worker, in process", 256, 0.0, batch, count))
    load_after = os.getloadavg()
    pipeline = pipeline_figures(rounds)
    make_study = make_study_figures(compare_simpy=not config.quick)

    goals = [
        Goal(
            "study throughput scales on 2 workers",
            f"≥ {GOAL_SPEEDUP}× with chunks of ≥ 100 replications",
            f"{two_speedup:.2f}× (local pool, 256 per chunk)",
            two_speedup >= GOAL_SPEEDUP,
            throughput_note(one, two, load_before[0], load_after[0]),
        )
    ]
    if on_dask is not None:
        dask_cores = on_dask.cores / one.cores
        goals.append(
            Goal(
                "Dask LocalCluster scales on 2 workers",
                f"≥ {GOAL_DASK}× with chunks of ≥ 1,000 replications",
                f"{dask_speedup:.2f}× (1024 per chunk); per core obtained "
                f"{dask_speedup / dask_cores:.2f}×",
                dask_speedup >= GOAL_DASK,
                f"the Dask workers obtained {on_dask.cores:.2f} cores (the single worker "
                f"{one.cores:.2f}); each cell's job (scenario, noise, plans) is scattered once, "
                "a task carries only its block indices; workers run with "
                "`studies.executors.DASK_WORKER_CONFIG` (no profiler, slow ticks), which cuts "
                "their own threads' CPU from 10–16 % of a chunk's to about 3 %",
            )
        )
    in_isolation = pipeline["draw"] + pipeline["evaluate"]
    ratio = pipeline["marginal"] / in_isolation
    goals.append(
        Goal(
            "the study pipeline keeps up with the batch engine",
            f"marginal cost per replication in a study ≤ {GOAL_PIPELINE:g}× the engine's own",
            f"{ratio:.2f}× the engine's own work on a block (its factors drawn and evaluated: "
            f"{in_isolation:.2f} µs); {pipeline['marginal'] / pipeline['evaluate']:.1f}× "
            "`evaluate_block` alone",
            ratio <= GOAL_PIPELINE,
            f"m = {PIPELINE_TASKS}, CPU time; the factors alone ({pipeline['draw']:.2f} µs) "
            f"cost {pipeline['draw'] / pipeline['evaluate']:.1f}× the evaluation, and every "
            "study draws them (the seeding of docs/studies.md), so they are counted as the "
            "engine's work",
        )
    )
    identical = make_study.get("identical")
    goals.append(
        Goal(
            "`make study` on engine auto",
            f"runs in < {GOAL_MAKE_STUDY_SECONDS:g} s on 2 cores, summary.csv as SimPy's "
            "(< 1e-9 relative)",
            f"{make_study['auto']:.2f} s for {make_study['runs']:,} runs; summary.csv "
            + (
                "not compared (quick run)"
                if identical is None
                else ("identical" if identical else f"{make_study['relative']:.1e} relative")
            ),
            make_study["auto"] < GOAL_MAKE_STUDY_SECONDS
            and (identical is True or make_study.get("relative", 1.0) < 1e-9),
            f"{make_study.get('shadow', 0)} runs shadow-checked on SimPy; the 21 traces are "
            "the largest part of the time; load average "
            f"{os.getloadavg()[0]:.2f}",
        )
    )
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
                "cores obtained",
            ],
            rows,
        ),
        "",
        f"Best of {rounds} rounds (in process and 2 workers interleaved; Dask after them, "
        "because a LocalCluster runs its scheduler in this process and would slow the "
        "in-process runs). *Cores obtained* = CPU seconds the workers "
        "spent in `run_chunk` per wall second of the run: 1 (or 2) when the machine is ours "
        "alone, less when other work on the shared cores takes its share, which caps the "
        f"speed-up. Load average (1 min) {load_before[0]:.2f} before and "
        f"{load_after[0]:.2f} after these runs, on {os.cpu_count()} cores.",
    ]
    parts += [
        "",
        "End to end through `studies.runner.run_study` (one cell, the same replications; "
        "planning, executor start-up and the results store included, the report with its "
        "plots left out), one run each:",
        "",
        table(["engine", "how", "runs", "seconds", "runs / s"], end_to_end),
    ]
    parts += [
        "",
        "The batch engine inside a study and in isolation, CPU µs per replication "
        f"(m = {PIPELINE_TASKS}, one cell, one planner, in process). *In a study*: the "
        f"difference of a {PIPELINE_SIZES[1]:,}- and a {PIPELINE_SIZES[0]:,}-replication "
        "study (`engine: batch`, plan, chunks, parts, runs.parquet, runs.csv and the "
        "statistics included) over the extra replications; *in isolation*: "
        "`evaluate_block` on one block of 256, and the block's factor draws.",
        "",
        table(
            [
                "in a study",
                "draws",
                "evaluate_block",
                "draws + evaluate",
                "ratio",
                "ratio to evaluate",
            ],
            [
                [
                    pipeline["marginal"],
                    pipeline["draw"],
                    pipeline["evaluate"],
                    in_isolation,
                    ratio,
                    pipeline["marginal"] / pipeline["evaluate"],
                ]
            ],
        ),
        "",
        "`make study` (configs/dmax_sweep.yaml, 2 workers, no plots): seconds until every "
        "run is stored, on `auto` and on `simpy`.",
        "",
        table(
            ["runs", "auto s", "simpy s", "shadow-checked runs", "summary.csv"],
            [
                [
                    make_study["runs"],
                    make_study["auto"],
                    make_study["simpy"],
                    make_study.get("shadow", 0),
                    "not compared"
                    if identical is None
                    else ("identical" if identical else f"{make_study['relative']:.1e} rel."),
                ]
            ],
        ),
    ]
    if notes:
        parts += ["", *notes]
    return Section("Study throughput", "\n".join(parts), goals)
