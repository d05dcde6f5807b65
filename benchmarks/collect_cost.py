"""Cost of a collect mission: one SimPy replication against a deploy one, and the batch engine.

The same m = 50 tasks and stops are simulated twice: as the paper's deploy mission
(a ``nearest`` plan) and as a collect mission in which every stop recovers its own
UAVs (launch and wait, 5 s of service, 1 s to land each, an endurance battery long
enough for every UAV). A replication is one :func:`dessim.simulation.simulate` call
with drawn noise factors (lognormal, cv 0.1 on every source); the batch engine
evaluates a block of replications at once (:func:`dessim.batch.evaluate_block`).
Times are CPU seconds of this process (``time.process_time``), robust to a shared
machine.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import time

import numpy as np

from benchmarks.common import Config, Goal, Section, table
from dessim.batch import evaluate_block
from dessim.generate import random_scenario
from dessim.noise import FactorDistribution, NoiseSpec, draw_block
from dessim.plan import Plan, Stop
from dessim.scenario import Scenario
from dessim.simulation import simulate
from planners import make_plan

M = 50
SEED = 13
BLOCK = 1_000
#: SimPy deploy and collect replications are timed in this many alternating rounds.
ROUNDS = 5
NOISE = NoiseSpec(
    carrier_speed=FactorDistribution("lognormal", 0.1),
    uav_speed=FactorDistribution("lognormal", 0.1),
    unload_time=FactorDistribution("lognormal", 0.1),
    service_time=FactorDistribution("lognormal", 0.1),
)
#: Goals of issue 11: a collect replication at most this many times a deploy one in
#: SimPy, and the batch engine at least this many times faster than SimPy on collect.
MAX_COLLECT_OVER_DEPLOY = 3.0
MIN_BATCH_SPEEDUP = 50.0


def missions(m: int = M) -> tuple[Scenario, Plan, Scenario, Plan]:
    """A deploy mission with its ``nearest`` plan, and the same stops as launch and wait."""
    deploy = random_scenario(m, SEED, size=10.0 * math.sqrt(m))
    plan = make_plan(deploy, "nearest").plan
    collect = dataclasses.replace(
        deploy,
        name=f"{deploy.name}-collect",
        mission="collect",
        carrier=dataclasses.replace(deploy.carrier, recover_time=1.0),
        uav=dataclasses.replace(deploy.uav, battery="endurance", range=1_000.0, service_time=5.0),
    )
    stops = tuple(Stop(s.position, s.tasks, s.tasks) for s in plan.stops)
    return deploy, plan, collect, dataclasses.replace(plan, stops=stops)


def simpy_seconds(scenario: Scenario, plan: Plan, count: int) -> float:
    """CPU seconds per SimPy replication (mean of ``count``)."""
    block = draw_block(NOISE, np.random.default_rng(SEED), count, scenario.task_count)
    simulate(scenario, plan, block.row(0))  # warm-up: imports, caches
    started = time.process_time()
    for row in range(count):
        simulate(scenario, plan, block.row(row))
    return (time.process_time() - started) / count


def simpy_ratio(
    first: tuple[Scenario, Plan], second: tuple[Scenario, Plan], count: int, rounds: int = ROUNDS
) -> tuple[float, float, float]:
    """(first's, second's CPU seconds per replication, median ratio second / first), timed
    in alternating rounds of ``count // rounds`` replications each, so that a change of
    the machine's load between them slows both alike."""
    each = max(1, count // rounds)
    times: list[tuple[float, float]] = [
        (simpy_seconds(*first, each), simpy_seconds(*second, each)) for _ in range(rounds)
    ]
    ratio = statistics.median(b / a for a, b in times)
    return (
        statistics.fmean(a for a, _ in times),
        statistics.fmean(b for _, b in times),
        ratio,
    )


def batch_seconds(scenario: Scenario, plan: Plan, count: int) -> float:
    """CPU seconds per replication of the batch engine on a block of ``count``."""
    block = draw_block(NOISE, np.random.default_rng(SEED + 1), count, scenario.task_count)
    evaluate_block(scenario, plan, block.rows(0, 2))  # warm-up
    best = math.inf
    for _ in range(3):
        started = time.process_time()
        evaluate_block(scenario, plan, block)
        best = min(best, time.process_time() - started)
    return best / count


def run(config: Config) -> Section:
    count = 20 if config.quick else 200
    block = 200 if config.quick else BLOCK
    deploy, deploy_plan, collect, collect_plan = missions()
    deploy_rep, collect_rep, over = simpy_ratio(
        (deploy, deploy_plan), (collect, collect_plan), count
    )
    deploy_batch = batch_seconds(deploy, deploy_plan, block)
    collect_batch = batch_seconds(collect, collect_plan, block)
    speedup = collect_rep / collect_batch
    rows = [
        ["deploy", len(deploy_plan.stops), deploy_rep * 1e3, deploy_batch * 1e6,
         deploy_rep / deploy_batch],
        ["collect (launch and wait)", len(collect_plan.stops), collect_rep * 1e3,
         collect_batch * 1e6, speedup],
    ]  # fmt: skip
    goals = [
        Goal(
            "a SimPy collect replication costs at most 3× a deploy one",
            f"collect / deploy ≤ {MAX_COLLECT_OVER_DEPLOY:g} at m = {M}",
            f"{over:.2f}×",
            over <= MAX_COLLECT_OVER_DEPLOY,
        ),
        Goal(
            "the batch engine is at least 50× faster than SimPy on collect missions",
            f"SimPy / batch ≥ {MIN_BATCH_SPEEDUP:g} per replication at m = {M}",
            f"{speedup:.0f}×",
            speedup >= MIN_BATCH_SPEEDUP,
        ),
    ]
    body = "\n".join(
        [
            f"The same {M} tasks (a seeded random scenario, 10·√m m square) and the same "
            "`nearest` stops, simulated as the paper's deploy mission and as a collect "
            "mission in which every stop recovers its own UAVs (5 s of service, 1 s to land, "
            "an endurance battery of 1000 s). Lognormal noise cv 0.1 on every source. "
            f"SimPy: {ROUNDS} alternating rounds of {count // ROUNDS} deploy and "
            f"{count // ROUNDS} collect replications (mean per replication; the ratio is the "
            f"median of the rounds' ratios); batch: best of 3 blocks of {block}. CPU "
            "time of this process.",
            "",
            table(
                [
                    "mission",
                    "stops",
                    "SimPy ms / replication",
                    "batch µs / replication",
                    "SimPy / batch",
                ],
                rows,
            ),
            "",
            f"A collect replication costs {over:.2f}× a deploy one in SimPy (each UAV has "
            "three more phases and a landing, the carrier a queue to serve).",
        ]
    )
    return Section("Collect missions: simulation cost", body, goals)
