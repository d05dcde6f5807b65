"""Study designs: a 1,000-cell × 20-replication Sobol study end to end on the batch engine.

The whole of ``dessim study`` from Python (:func:`studies.run_study`): the study
file is read and its 1,000 Sobol cells resolved, every cell planned by one
planner (``nearest``) on 2 workers, 20 replications per cell simulated with the
batch engine, the parts joined, and the report written (summary, scatter plots
with trends, influence ranking with Sobol indices, the ECDF of the first 16
cells, plan plots of 8 cells). Goal: under 60 s on 2 cores. ``--quick`` runs
100 cells.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from benchmarks.common import ROOT, Config, Goal, Section, table

GOAL_SECONDS = 60.0
CELLS = 1000
QUICK_CELLS = 100
REPLICATIONS = 20

STUDY = """
name: sobol_bench
scenario: {scenario}
planners: [nearest]
design: {{kind: sobol, samples: {cells}, seed: 7}}
sweep:
  uav.range: {{low: 10, high: 35}}
  uav.speed: {{low: 0.5, high: 2.0, log: true}}
  carrier.max_speed: {{low: 5, high: 20}}
  noise.uav_speed.cv: {{low: 0.0, high: 0.3}}
noise:
  carrier_speed: {{dist: truncnorm, cv: 0.1}}
  uav_speed: {{dist: truncnorm, cv: 0.1}}
  unload_time: {{dist: lognormal, cv: 0.2}}
replications: {replications}
seed: 1
engine: batch
"""


def measure(cells: int) -> tuple[float, float, float, int]:
    """(wall seconds, CPU seconds of this process, CPU seconds of its worker processes,
    runs) of one whole study. On a shared machine the wall time includes waiting for
    the cores; (main + workers) / 2 is what 2 idle cores would need at best."""
    import os

    from studies import run_study

    scenario = ROOT / "data" / "scenarios" / "paper_fig7.yaml"
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sobol_bench.yaml"
        path.write_text(
            STUDY.format(scenario=scenario, cells=cells, replications=REPLICATIONS),
            encoding="utf-8",
        )
        before = os.times()
        started, cpu = time.perf_counter(), time.process_time()
        run = run_study(path, Path(folder) / "out", workers=2, progress=False)
        wall, main = time.perf_counter() - started, time.process_time() - cpu
        after = os.times()
        workers = (after.children_user + after.children_system) - (
            before.children_user + before.children_system
        )
        return wall, main, workers, run.runs


def run(config: Config) -> Section:
    cells = QUICK_CELLS if config.quick else CELLS
    wall, cpu, workers, runs = measure(cells)
    body = (
        f"A Sobol design of {cells} cells over 4 parameters × {REPLICATIONS} replications, "
        "planner `nearest`, batch engine, 2 workers, report included (plan plots of 8 cells).\n\n"
        + table(
            ["cells", "runs", "wall (s)", "CPU, main process (s)", "CPU, 2 workers (s)"],
            [[cells, runs, wall, cpu, workers]],
        )
        + "\n\nThe CPU columns say where the time goes on a shared machine: the main "
        "process plans nothing and simulates nothing; it resolves the cells, writes every "
        "part, plan and the manifest, and draws the report."
    )
    goal = Goal(
        f"{CELLS}-cell × {REPLICATIONS}-replication Sobol study (batch, 2 workers)",
        f"< {GOAL_SECONDS:g} s",
        f"{wall:.1f} s" + (" (quick: 100 cells)" if config.quick else ""),
        wall < GOAL_SECONDS,
    )
    return Section("Study designs", body, goals=[goal])
