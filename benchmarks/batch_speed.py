"""The batch engine against the SimPy engine, per replication, on the same draws.

For a fixed plan, :func:`dessim.batch.evaluate_block` computes a whole block
of replications in numpy; the SimPy engine runs :func:`dessim.simulation.simulate`
once per replication. Both get the same factors (one
:class:`dessim.noise.FactorBlock`); the table gives seconds per replication,
the speed-up and the largest difference in makespan between the two engines.
"""

from __future__ import annotations

import time
from functools import partial

import numpy as np

from benchmarks.common import Config, Goal, Section, best_time, table
from benchmarks.simulation_cost import NOISE, mission, reference_planner
from dessim.batch import evaluate_block
from dessim.noise import draw_block
from dessim.simulation import simulate

GOAL_M = 50
GOAL_SPEEDUP = 50.0
SIZES = (10, 50, 200, 1_000)
QUICK_SIZES = (10, 50)
BLOCK = 256  # the studies' block size
SEED = 23


def run(config: Config) -> Section:
    sizes = QUICK_SIZES if config.quick else SIZES
    rows: list[list[object]] = []
    goals: list[Goal] = []
    for m in sizes:
        scenario, plan = mission(m, SEED)
        blocks = 4 if not config.quick else 1
        block = draw_block(NOISE, np.random.default_rng(SEED), BLOCK * blocks, m)
        batch_seconds, outcome = best_time(partial(evaluate_block, scenario, plan, block), 5)
        simpy_count = max(min(400, int(40_000 / m)), 20) if not config.quick else 20
        started = time.perf_counter()
        makespans = [simulate(scenario, plan, block.row(i)).makespan for i in range(simpy_count)]
        simpy_per_rep = (time.perf_counter() - started) / simpy_count
        batch_per_rep = batch_seconds / block.replications
        difference = float(np.max(np.abs(outcome.makespan[:simpy_count] - np.array(makespans))))
        speedup = simpy_per_rep / batch_per_rep
        rows.append(
            [
                m,
                len(plan.stops),
                block.replications,
                batch_per_rep * 1e6,
                simpy_count,
                simpy_per_rep * 1e6,
                speedup,
                difference,
            ]
        )
        if m == GOAL_M:
            goals.append(
                Goal(
                    "batch engine per replication at m = 50",
                    f"≥ {GOAL_SPEEDUP:g}× faster than SimPy, same makespans to 1e-9 s",
                    f"{speedup:.0f}×, largest makespan difference {difference:.1e} s",
                    speedup >= GOAL_SPEEDUP and difference <= 1e-9,
                )
            )
    parts = [
        f"`{reference_planner()}` plans of seeded random scenarios, lognormal noise cv 0.1 on "
        f"all sources. Batch: `evaluate_block` on blocks of {BLOCK} × k replications (best of "
        "5 calls); SimPy: `simulate` once per replication on the first rows of the same block. "
        "µs per replication; the last column is the largest absolute makespan difference "
        "between the engines on the rows both ran.",
        "",
        table(
            [
                "m",
                "stops",
                "batch replications",
                "batch µs / rep.",
                "SimPy replications",
                "SimPy µs / rep.",
                "speed-up",
                "max abs Δ makespan s",
            ],
            rows,
        ),
    ]
    return Section("Batch engine vs SimPy", "\n".join(parts), goals)
