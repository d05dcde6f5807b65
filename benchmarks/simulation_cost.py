"""Cost of one SimPy replication against m, events per second against SimPy's bare loop, profile.

A replication is one :func:`dessim.simulation.simulate` call on a fixed plan
with drawn noise factors (what a study does per replication). The number of
SimPy events a replication processes is the call count of
``simpy.Environment.step`` under cProfile; events per second divide it by the
unprofiled time. The bare loop is SimPy alone: one process yielding plain
timeouts, timed in the same run. The profile splits the time (cProfile's own
time per function) between SimPy's code, ours and the rest.
"""

from __future__ import annotations

import cProfile
import gc
import math
import pstats
import time
from pathlib import Path
from typing import Any

import numpy as np
import simpy

from benchmarks.common import Config, Goal, Section, growth_exponent, table
from dessim.generate import random_scenario
from dessim.noise import FactorDistribution, NoiseSpec, draw_block
from dessim.plan import Plan
from dessim.scenario import Scenario
from dessim.simulation import simulate
from planners import make_plan, registry

SIZES = (10, 100, 1_000, 10_000)
QUICK_SIZES = (10, 100)
SEED = 11
PROFILE_M = 1_000
#: Target seconds of timing per size (the replication count adapts).
TIME_PER_SIZE = 2.0
NOISE = NoiseSpec(
    carrier_speed=FactorDistribution("lognormal", 0.1),
    uav_speed=FactorDistribution("lognormal", 0.1),
    unload_time=FactorDistribution("lognormal", 0.1),
)


def reference_planner() -> str:
    """The planner whose plans the simulation benchmarks use: ``lee2016`` if registered."""
    return "lee2016" if "lee2016" in registry() else "nearest"


def mission(m: int, seed: int = SEED) -> tuple[Scenario, Plan]:
    scenario = random_scenario(m, seed, size=10.0 * math.sqrt(m))
    return scenario, make_plan(scenario, reference_planner()).plan


def bare_loop_rate(events: int) -> float:
    """SimPy events per second of one process yielding ``events`` plain timeouts."""

    def ticker(env: simpy.Environment) -> Any:
        for _ in range(events):
            yield env.timeout(1.0)

    best = math.inf
    for _ in range(3):
        env = simpy.Environment()
        env.process(ticker(env))
        started = time.perf_counter()
        env.run()
        best = min(best, time.perf_counter() - started)
    return (events + 2) / best  # + the process's Initialize and its end


class GarbageClock:
    """Wall seconds spent in Python's cyclic garbage collector while it is installed."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._started = 0.0

    def __call__(self, phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            self._started = time.perf_counter()
        else:
            self.seconds += time.perf_counter() - self._started

    def __enter__(self) -> GarbageClock:
        gc.callbacks.append(self)
        return self

    def __exit__(self, *exc: object) -> None:
        gc.callbacks.remove(self)


def time_replications(scenario: Scenario, plan: Plan, budget: float) -> tuple[float, int, float]:
    """Seconds per replication (mean over an adaptive count), the count used, and the
    fraction of that time spent in garbage collection."""
    block = draw_block(NOISE, np.random.default_rng(SEED), 1, scenario.task_count)
    started = time.perf_counter()
    simulate(scenario, plan, block.row(0))
    first = time.perf_counter() - started
    count = int(min(max(budget / max(first, 1e-6), 1), 500))
    block = draw_block(NOISE, np.random.default_rng(SEED + 1), count, scenario.task_count)
    with GarbageClock() as collector:
        started = time.perf_counter()
        for row in range(count):
            simulate(scenario, plan, block.row(row))
        elapsed = time.perf_counter() - started
    return elapsed / count, count, collector.seconds / elapsed


def profile_replications(scenario: Scenario, plan: Plan, count: int) -> pstats.Stats:
    """cProfile of ``count`` replications, with the garbage collector paused: its pauses
    would be charged to whichever function allocates (its share is measured apart)."""
    block = draw_block(NOISE, np.random.default_rng(SEED + 2), count, scenario.task_count)
    # CPU time, not wall time: on a shared machine a process that is descheduled would
    # otherwise charge the wait to whatever function happened to be running.
    profiler = cProfile.Profile(time.process_time)
    gc.collect()
    gc.disable()
    try:
        profiler.enable()
        for row in range(count):
            simulate(scenario, plan, block.row(row))
        profiler.disable()
    finally:
        gc.enable()
    return pstats.Stats(profiler)


def _category(filename: str) -> str:
    path = Path(filename).as_posix()
    if "/simpy/" in path:
        return "SimPy"
    if "/dessim/" in path:
        return "dessim (our model)"
    if filename.startswith("~") or filename == "~":
        return "Python built-ins (heapq, list, …)"
    return "other Python (numpy, stdlib)"


def step_calls(stats: pstats.Stats) -> int:
    """How many times ``simpy.Environment.step`` ran: the number of SimPy events processed."""
    raw: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    return sum(
        value[1]
        for (filename, _, function), value in raw.items()
        if function == "step" and "/simpy/" in Path(filename).as_posix()
    )


def run(config: Config) -> Section:
    sizes = QUICK_SIZES if config.quick else SIZES
    budget = 0.3 if config.quick else TIME_PER_SIZE
    rows: list[list[object]] = []
    per_rep: list[float] = []
    ratios: dict[int, float] = {}
    for m in sizes:
        scenario, plan = mission(m)
        seconds, count, garbage = time_replications(scenario, plan, budget)
        events = step_calls(profile_replications(scenario, plan, 1))
        model_rate = events / seconds
        bare = bare_loop_rate(max(events, 1_000))
        ratios[m] = bare / model_rate
        per_rep.append(seconds)
        rows.append(
            [
                m,
                len(plan.stops),
                count,
                seconds * 1e3,
                100.0 * garbage,
                events,
                model_rate,
                bare,
                bare / model_rate,
            ]
        )
    exponent = growth_exponent(list(sizes), per_rep)

    profile_m = PROFILE_M if not config.quick else 100
    scenario, plan = mission(profile_m)
    stats = profile_replications(scenario, plan, 3 if not config.quick else 2)
    raw: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    shares: dict[str, float] = {}
    functions: list[tuple[float, int, str]] = []
    ours: list[tuple[float, str]] = []
    for (filename, line, function), (_, calls, tottime, _, _) in raw.items():
        shares[_category(filename)] = shares.get(_category(filename), 0.0) + tottime
        short = Path(filename).name if not filename.startswith("~") else ""
        label = f"{short}:{line} {function}" if short else function
        functions.append((tottime, calls, label))
        if _category(filename).startswith("dessim"):
            ours.append((tottime, label))
    total = sum(shares.values())
    share_rows = [
        [name, seconds, 100.0 * seconds / total]
        for name, seconds in sorted(shares.items(), key=lambda item: -item[1])
    ]
    top = sorted(functions, reverse=True)[:12]
    top_rows = [[name, calls, seconds, 100.0 * seconds / total] for seconds, calls, name in top]
    ours_top = [f"`{name}` {100.0 * seconds / total:.0f} %" for seconds, name in sorted(ours)[::-1]]
    simpy_share = shares.get("SimPy", 0.0) / total
    ours_share = shares.get("dessim (our model)", 0.0) / total

    why_missed = (
        f"missed by {ours_share - simpy_share:.0%} of the time; ours mostly in "
        f"{', '.join(ours_top[:3])} (bookkeeping per phase and per event); built-ins called "
        "by SimPy (heapq, generator send) are counted apart"
    )
    goals = [
        Goal(
            "the SimPy model spends most of its time in SimPy",
            "SimPy's share of the profile > ours (no per-event overhead of ours above SimPy's)",
            f"SimPy {simpy_share:.0%}, ours {ours_share:.0%} at m = {profile_m:,}",
            simpy_share > ours_share,
            ("" if simpy_share > ours_share else why_missed),
        )
    ]
    parts = [
        f"One replication = `simulate(scenario, plan, factors)` on a `{reference_planner()}` "
        "plan of a seeded random scenario (m tasks at constant density, 10·√m m square), "
        "lognormal noise cv 0.1 on all three sources. SimPy events = calls of "
        "`simpy.Environment.step` (counted under cProfile, one replication); events/s = those "
        "events over the unprofiled time. The bare loop is one SimPy process yielding the same "
        "number of plain `env.timeout(1.0)`, timed in this run (best of 3). *% in GC*: share "
        "of the replication time spent in Python's cyclic garbage collector (`gc.callbacks`); "
        "under cProfile that time is charged to whichever function was allocating.",
        "",
        table(
            [
                "m",
                "stops",
                "replications timed",
                "ms / replication",
                "% in GC",
                "SimPy events",
                "model events/s",
                "bare loop events/s",
                "bare / model",
            ],
            rows,
        ),
        "",
        f"Cost per replication grows as m^{exponent:.2f} (least squares over these sizes).",
        "",
        "Profile (cProfile with a CPU-time clock, own time per function) of "
        f"{3 if not config.quick else 2} replications at m = {profile_m:,}, the garbage "
        "collector paused (its share is the *% in GC* column above):",
        "",
        table(["where", "seconds", "% of time"], share_rows),
        "",
        table(["function", "calls", "own seconds", "% of time"], top_rows),
    ]
    return Section("Simulation cost (SimPy engine)", "\n".join(parts), goals)
