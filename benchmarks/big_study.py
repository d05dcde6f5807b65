"""A study of ten million runs on the batch engine: wall time, runs per second, peak memory.

The study runs in a child process (``dessim``'s own ``run_study``, 2 local
workers, no plots), so its peak resident memory is its own: the study process's
``ru_maxrss`` and its largest worker's. Runs stream to parquet parts, runs.parquet
and runs.csv are joined a part at a time and the statistics read runs.parquet a
cell at a time, so memory stays flat however many runs there are.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

from benchmarks.common import ROOT, Config, Goal, Section, table

RUNS = 10_000_000
QUICK_RUNS = 200_000
CELLS = 20
PLANNERS = ("lee2016", "nearest")
GOAL_RSS_MIB = 1024.0

CHILD = textwrap.dedent(
    """
    import json, resource, sys, time
    from studies import run_study, study_from_mapping
    data, out = json.loads(sys.argv[1]), sys.argv[2]
    spec = study_from_mapping(data, "<big study>", None)
    started = time.perf_counter()
    run = run_study(spec, out, workers=2, report=False, progress=False)
    wall = time.perf_counter() - started
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    workers = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    print(json.dumps({"runs": run.runs, "computed": run.computed, "wall": wall,
                      "runs_seconds": run.runs_seconds, "rss": own, "worker_rss": workers}))
    """
)


def big_study(runs: int) -> dict[str, object]:
    """The study file (as a mapping): the paper's Figure 7 scenario, ``CELLS`` ranges."""
    replications = runs // (CELLS * len(PLANNERS))
    return {
        "name": "big",
        "scenario": str(ROOT / "data" / "scenarios" / "paper_fig7.yaml"),
        "planners": list(PLANNERS),
        "sweep": {"uav.range": [10.0 + index for index in range(CELLS)]},
        "noise": {
            "carrier_speed": {"dist": "truncnorm", "cv": 0.1},
            "uav_speed": {"dist": "truncnorm", "cv": 0.1},
            "unload_time": {"dist": "lognormal", "cv": 0.2},
        },
        "replications": replications,
        "seed": 10,
        "engine": "batch",
    }


def measure(runs: int) -> dict[str, float]:
    """Run the study in a child process; its figures (s, MiB) and the results' size."""
    with tempfile.TemporaryDirectory(prefix="dessim-big-") as folder:
        out = Path(folder) / "big"
        result = subprocess.run(
            [sys.executable, "-c", CHILD, json.dumps(big_study(runs)), str(out)],
            capture_output=True,
            text=True,
            check=True,
            cwd=ROOT,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        figures: dict[str, float] = json.loads(result.stdout.strip().splitlines()[-1])
        sizes = {name: (out / name).stat().st_size / 2**20 for name in ("runs.parquet", "runs.csv")}
        figures["parts_mib"] = sum(p.stat().st_size for p in (out / "parts").iterdir()) / 2**20
        figures["parquet_mib"], figures["csv_mib"] = sizes["runs.parquet"], sizes["runs.csv"]
    return figures


def run(config: Config) -> Section:
    runs = QUICK_RUNS if config.quick else RUNS
    figures = measure(runs)
    peak = max(figures["rss"], figures["worker_rss"])
    rate = figures["runs"] / figures["wall"]
    goal = Goal(
        "a 10-million-run study (batch engine) in bounded memory",
        f"peak RSS < {GOAL_RSS_MIB:g} MiB, streamed to parquet, resumable after kill -9",
        f"{figures['runs']:,.0f} runs in {figures['wall']:.1f} s ({rate:,.0f} runs/s), peak RSS "
        f"{figures['rss']:.0f} MiB (study process), {figures['worker_rss']:.0f} MiB (largest "
        "worker)",
        peak < GOAL_RSS_MIB and figures["runs"] >= RUNS,
        "quick run: fewer runs" if figures["runs"] < RUNS else "",
    )
    rows = [
        [
            int(figures["runs"]),
            CELLS,
            len(PLANNERS),
            figures["wall"],
            figures["runs_seconds"],
            rate,
            figures["rss"],
            figures["worker_rss"],
            figures["parts_mib"],
            figures["parquet_mib"],
            figures["csv_mib"],
        ]
    ]
    body = "\n".join(
        [
            f"The paper's Figure 7 scenario, {CELLS} values of `uav.range` × "
            f"{len(PLANNERS)} planners ({', '.join(PLANNERS)}), `engine: batch`, 2 local "
            "workers, through `studies.run_study` in a child process (no plots). *Runs s* is "
            "until every run is stored in runs.parquet/runs.csv; *wall s* adds summary.csv and "
            "comparisons.csv. Peak RSS is `ru_maxrss`: the study process's own, and the "
            "largest of its workers'. Resuming after `kill -9` is tested "
            "(`tests/studies/test_engine_auto.py`).",
            "",
            table(
                [
                    "runs",
                    "cells",
                    "planners",
                    "wall s",
                    "runs s",
                    "runs / s",
                    "peak RSS MiB (study)",
                    "peak RSS MiB (worker)",
                    "parts MiB",
                    "runs.parquet MiB",
                    "runs.csv MiB",
                ],
                rows,
            ),
        ]
    )
    return Section("A study of ten million runs", body, [goal])
