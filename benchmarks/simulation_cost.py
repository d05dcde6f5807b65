"""Cost of one SimPy replication against m, events per second against SimPy's bare loop, profile.

A replication is one :func:`dessim.simulation.simulate` call on a fixed plan
with drawn noise factors (what a study does per replication). The number of
SimPy events a replication processes is the call count of
``simpy.Environment.step`` under cProfile; events per second divide it by the
unprofiled CPU time of a replication. The bare loop is SimPy alone: one process
yielding plain timeouts, as many as a replication has events, timed in the same
run. Both are timed in alternating rounds on a CPU-time clock, and the ratio is
the median of the rounds' ratios, so a busy machine slows both alike. The
garbage collector's share is the CPU time inside its ``gc.callbacks`` over the
replications' CPU time. The profile splits the time (cProfile's own time per
function) between SimPy's code, ours and the rest; a built-in function's time
goes to whoever called it.
"""

from __future__ import annotations

import cProfile
import gc
import math
import pstats
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
import simpy

from benchmarks.common import Config, Goal, Section, growth_exponent, table
from dessim.generate import random_scenario
from dessim.noise import FactorBlock, FactorDistribution, NoiseSpec, draw_block
from dessim.plan import Plan
from dessim.scenario import Scenario
from dessim.simulation import simulate
from planners import make_plan, registry

SIZES = (10, 100, 1_000, 10_000)
QUICK_SIZES = (10, 100, 1_000)
#: The sizes at which the model's events/s must reach RATE_TARGET of the bare loop's.
GOAL_SIZES = (100, 1_000)
RATE_TARGET = 0.5
#: The most of a replication's time the garbage collector may take.
GC_TARGET = 0.10
SEED = 11
PROFILE_M = 1_000
#: Target CPU seconds of model timing per size (the replication count adapts).
TIME_PER_SIZE = 2.0
QUICK_TIME_PER_SIZE = 0.4
#: Alternating rounds of model and bare-loop timing per size.
ROUNDS = 5
NOISE = NoiseSpec(
    carrier_speed=FactorDistribution("lognormal", 0.1),
    uav_speed=FactorDistribution("lognormal", 0.1),
    unload_time=FactorDistribution("lognormal", 0.1),
)
SIMPY = "SimPy"
OURS = "dessim (our model)"
OTHER = "other Python (numpy, stdlib)"


def reference_planner() -> str:
    """The planner whose plans the simulation benchmarks use: ``lee2016`` if registered."""
    return "lee2016" if "lee2016" in registry() else "nearest"


def mission(m: int, seed: int = SEED) -> tuple[Scenario, Plan]:
    scenario = random_scenario(m, seed, size=10.0 * math.sqrt(m))
    return scenario, make_plan(scenario, reference_planner()).plan


def bare_loop(events: int) -> None:
    """SimPy alone: one process yielding ``events`` - 2 plain timeouts (with its
    Initialize and its end, ``events`` SimPy events)."""

    def ticker(env: simpy.Environment) -> Any:
        for _ in range(events - 2):
            yield env.timeout(1.0)

    env = simpy.Environment()
    env.process(ticker(env))
    env.run()


class GarbageClock:
    """CPU seconds spent in Python's cyclic garbage collector while it is installed."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._started = 0.0

    def __call__(self, phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            self._started = time.process_time()
        else:
            self.seconds += time.process_time() - self._started

    def __enter__(self) -> GarbageClock:
        gc.callbacks.append(self)
        return self

    def __exit__(self, *exc: object) -> None:
        gc.callbacks.remove(self)


def replications(scenario: Scenario, plan: Plan, block: FactorBlock) -> float:
    """CPU seconds to simulate every row of ``block`` (the collector as it is)."""
    started = time.process_time()
    for row in range(block.replications):
        simulate(scenario, plan, block.row(row))
    return time.process_time() - started


def profile_replications(scenario: Scenario, plan: Plan, count: int) -> pstats.Stats:
    """cProfile of ``count`` replications, with the garbage collector paused: its pauses
    would be charged to whichever function allocates (its share is measured apart)."""
    block = draw_block(NOISE, np.random.default_rng(SEED + 2), count, scenario.task_count)
    simulate(scenario, plan, block.row(0))  # the model is prepared once per plan, not timed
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
        return SIMPY
    if "/dessim/" in path:
        return OURS
    if filename.startswith("~"):
        return "built-in"
    return OTHER


def shares(stats: pstats.Stats) -> dict[str, float]:
    """Own seconds per category; a built-in's time (heapq, generator ``send``, numpy's
    C functions) is split between its callers' categories as cProfile saw the calls."""
    raw: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    totals: dict[str, float] = {SIMPY: 0.0, OURS: 0.0, OTHER: 0.0}
    for (filename, _, _), (_, _, tottime, _, callers) in raw.items():
        category = _category(filename)
        if category != "built-in":
            totals[category] += tottime
            continue
        by_caller = {caller: edge[2] for caller, edge in callers.items()}
        spread = sum(by_caller.values())
        for caller, seconds in by_caller.items():
            owner = _category(caller[0])
            owner = OTHER if owner == "built-in" else owner
            totals[owner] += tottime * (seconds / spread if spread > 0 else 1 / len(by_caller))
        if not by_caller:
            totals[OTHER] += tottime
    return totals


def step_calls(stats: pstats.Stats) -> int:
    """How many times ``simpy.Environment.step`` ran: the number of SimPy events processed."""
    raw: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    return sum(
        value[1]
        for (filename, _, function), value in raw.items()
        if function == "step" and "/simpy/" in Path(filename).as_posix()
    )


def measure(m: int, budget: float) -> dict[str, Any]:
    """Model against bare loop at one size, in alternating rounds on a CPU clock."""
    scenario, plan = mission(m)
    probe = 3
    events = step_calls(profile_replications(scenario, plan, probe)) / probe
    first = draw_block(NOISE, np.random.default_rng(SEED), 1, m)
    single = replications(scenario, plan, first)
    per_round = int(min(max(budget / ROUNDS / max(single, 1e-6), 1), 400))
    bare_events = max(round(events), 3)
    model_times, bare_times, ratios = [], [], []
    garbage = 0.0
    for index in range(ROUNDS):
        block = draw_block(NOISE, np.random.default_rng(SEED + 10 + index), per_round, m)
        with GarbageClock() as clock:
            model = replications(scenario, plan, block) / per_round
        garbage += clock.seconds
        started = time.process_time()
        for _ in range(per_round):
            bare_loop(bare_events)
        bare = (time.process_time() - started) / per_round
        model_times.append(model)
        bare_times.append(bare)
        ratios.append((events / model) / (bare_events / bare))
    model_seconds = statistics.median(model_times)
    return {
        "m": m,
        "stops": len(plan.stops),
        "count": per_round * ROUNDS,
        "seconds": model_seconds,
        "events": events,
        "model_rate": events / model_seconds,
        "bare_rate": bare_events / statistics.median(bare_times),
        "ratio": statistics.median(ratios),
        "garbage": garbage / sum(model_times) / per_round,
    }


def run(config: Config) -> Section:
    sizes = QUICK_SIZES if config.quick else SIZES
    budget = QUICK_TIME_PER_SIZE if config.quick else TIME_PER_SIZE
    measured = [measure(m, budget) for m in sizes]
    rows = [
        [
            r["m"],
            r["stops"],
            r["count"],
            r["seconds"] * 1e3,
            r["events"],
            r["model_rate"],
            r["bare_rate"],
            100.0 * r["ratio"],
            100.0 * r["garbage"],
        ]
        for r in measured
    ]
    exponent = growth_exponent(list(sizes), [r["seconds"] for r in measured])
    at = {r["m"]: r for r in measured}

    profiled = 3 if not config.quick else 2
    scenario, plan = mission(PROFILE_M)
    stats = profile_replications(scenario, plan, profiled)
    share = shares(stats)
    total = sum(share.values())
    share_rows = [
        [name, seconds, 100.0 * seconds / total]
        for name, seconds in sorted(share.items(), key=lambda item: -item[1])
    ]
    raw: dict[Any, Any] = stats.stats  # type: ignore[attr-defined]
    functions: list[tuple[float, int, str]] = []
    for (filename, line, function), (_, calls, tottime, _, _) in raw.items():
        short = Path(filename).name if not filename.startswith("~") else ""
        functions.append((tottime, calls, f"{short}:{line} {function}" if short else function))
    top = sorted(functions, reverse=True)[:12]
    top_rows = [[name, calls, seconds, 100.0 * seconds / total] for seconds, calls, name in top]
    simpy_share, ours_share = share[SIMPY] / total, share[OURS] / total

    rate_text = ", ".join(f"{at[m]['ratio']:.0%} at m = {m:,}" for m in GOAL_SIZES)
    slowest = min(GOAL_SIZES, key=lambda m: at[m]["ratio"])
    gc_text = ", ".join(f"{at[m]['garbage']:.1%} at m = {m:,}" for m in GOAL_SIZES)
    worst_gc = max(at[m]["garbage"] for m in GOAL_SIZES)
    goals = [
        Goal(
            "the SimPy model runs near SimPy's own event rate",
            f"model events/s ≥ {RATE_TARGET:.0%} of SimPy's bare loop at m = 100 and 1,000 "
            "(same run)",
            rate_text,
            all(at[m]["ratio"] >= RATE_TARGET for m in GOAL_SIZES),
            (
                ""
                if at[slowest]["ratio"] >= RATE_TARGET
                else f"missed by {RATE_TARGET - at[slowest]['ratio']:.0%} at m = {slowest:,}: "
                "per-replication set-up (factors, leg phases) over few events"
            ),
        ),
        Goal(
            "garbage collection is a small part of a replication",
            f"< {GC_TARGET:.0%} of a replication's time in the cyclic collector (m = 100, "
            "1,000; the collector as it is, not paused)",
            gc_text,
            worst_gc < GC_TARGET,
            "" if worst_gc < GC_TARGET else f"missed by {worst_gc - GC_TARGET:.1%}",
        ),
        Goal(
            "the SimPy model spends most of its time in SimPy",
            "SimPy's share of the profile > ours (no per-event overhead of ours above SimPy's)",
            f"SimPy {simpy_share:.0%}, ours {ours_share:.0%} at m = {PROFILE_M:,}",
            simpy_share > ours_share,
            (
                ""
                if simpy_share > ours_share
                else f"missed by {ours_share - simpy_share:.0%} of the time"
            ),
        ),
    ]
    parts = [
        f"One replication = `simulate(scenario, plan, factors)` on a `{reference_planner()}` "
        "plan of a seeded random scenario (m tasks at constant density, 10·√m m square), "
        "lognormal noise cv 0.1 on all three sources, no observer (what a study runs). "
        "SimPy events = calls of `simpy.Environment.step` per replication (counted under "
        "cProfile); events/s = those events over a replication's CPU time, the median of "
        f"{ROUNDS} rounds. The bare loop is one SimPy process yielding plain "
        "`env.timeout(1.0)`, as many events as a replication has, timed in rounds "
        "alternating with the model's; *model / bare* is the median of the rounds' ratios "
        "of events/s. *% in GC*: share of the replication CPU time spent in Python's cyclic "
        "garbage collector (`gc.callbacks`), the collector as it is (study workers "
        "additionally pause it per block, `dessim.simulation.paused_gc`).",
        "",
        table(
            [
                "m",
                "stops",
                "replications timed",
                "ms / replication (CPU)",
                "SimPy events",
                "model events/s",
                "bare loop events/s",
                "model / bare (%)",
                "% in GC",
            ],
            rows,
        ),
        "",
        f"Cost per replication grows as m^{exponent:.2f} (least squares over these sizes).",
        "",
        "Profile (cProfile with a CPU-time clock, own time per function) of "
        f"{profiled} replications at m = {PROFILE_M:,}, the garbage collector paused (its "
        "share is the *% in GC* column above). A built-in's time (heapq, generator `send`, "
        "numpy's C functions) is counted with whoever called it:",
        "",
        table(["where", "seconds", "% of time"], share_rows),
        "",
        table(["function", "calls", "own seconds", "% of time"], top_rows),
    ]
    return Section("Simulation cost (SimPy engine)", "\n".join(parts), goals)
