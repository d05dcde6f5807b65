"""``exact``'s planning time at m = 4, 5 and 6 on random missions, with the worst case.

Issue 13 goal 6: ``exact`` plans six tasks in under 10 s on one core at any
geometry. Missions are seeded random ones in the Figure 3 setting (v_C^max
10 m/s, a_C 5 m/s², ω_C 2 rad/s, τ 1 s, v_R 2 m/s, per-stop unloading) over a
wide spread of geometries: tasks uniform in a square whose side is drawn from
:data:`SIDES`, heights up to 10 m, and a range between 1 m above the highest task
and :data:`MAX_RANGE` (the reported 148 s case had 6 tasks and a 14.7 m range).
The time is the CPU time of the whole ``make_plan`` in a forked child (one
core); ``stats.proven`` says whether the enumeration finished inside the planner's
``time_limit``.
"""

from __future__ import annotations

import time

import numpy as np

from benchmarks.common import Config, Goal, Section, fmt, guarded, table
from dessim.generate import random_scenario
from dessim.scenario import Scenario
from planners import make_plan

SIZES = (4, 5, 6)
MISSIONS = 20
QUICK_MISSIONS = 3
SEED = 13
SIDES = (15.0, 80.0)
MAX_RANGE = 20.0
TIMEOUT = 120.0
GOAL_SECONDS = 10.0


def mission(m: int, index: int) -> Scenario:
    """The ``index``-th random mission of ``m`` tasks (Fig. 3 rates, per-stop unloading)."""
    rng = np.random.default_rng([SEED, m, index])
    side = float(rng.uniform(*SIDES))
    base = random_scenario(
        m,
        int(rng.integers(0, 2**31)),
        size=side,
        height=10.0,
        range_=MAX_RANGE,
        max_speed=10.0,
        acceleration=5.0,
        turn_rate=2.0,
        unload_time=1.0,
        uav_speed=2.0,
    )
    top = float(base.task_array[:, 2].max())
    return base.with_range(float(rng.uniform(top + 1.0, MAX_RANGE)))


def _timed(scenario: Scenario) -> tuple[float, float, float]:
    """(CPU seconds of make_plan, makespan, proven)."""
    started = time.process_time()
    result = make_plan(scenario, "exact")
    seconds = time.process_time() - started
    return seconds, result.prediction.makespan, float(result.stats.get("proven", 1.0))


def run(config: Config) -> Section:
    count = QUICK_MISSIONS if config.quick else MISSIONS
    rows: list[list[object]] = []
    worst_rows: list[list[object]] = []
    worst_six = 0.0
    failures: list[str] = []
    for m in SIZES:
        times: list[float] = []
        unproven = 0
        worst: tuple[float, int, Scenario] | None = None
        for index in range(count):
            scenario = mission(m, index)
            outcome = guarded(_timed, (scenario,), TIMEOUT)
            if outcome.value is None:
                failures.append(f"m = {m}, mission {index}: {outcome.error}")
                times.append(TIMEOUT if outcome.timed_out else float("nan"))
                continue
            seconds, _, proven = outcome.value
            times.append(seconds)
            unproven += proven < 1.0
            if worst is None or seconds > worst[0]:
                worst = (seconds, index, scenario)
        array = np.array(times)
        rows.append(
            [m, count, float(np.median(array)), float(np.mean(array)), float(array.max()), unproven]
        )
        if worst is not None:
            seconds, index, scenario = worst
            worst_rows.append(
                [m, index, seconds, f"{scenario.uav.range:.2f}", scenario.carrier.unload]
            )
            if m == 6:
                worst_six = seconds
    parts = [
        f'CPU seconds of `make_plan(…, "exact")` with its defaults on {count} random missions '
        f"per size (seed {SEED}; Fig. 3 rates, per-stop unloading, a square side drawn from "
        f"{SIDES[0]:g}–{SIDES[1]:g} m, heights up to 10 m, range from 1 m above the highest "
        f'task to {MAX_RANGE:g} m). "not proven": missions where the enumeration hit '
        "`time_limit` and the best plan found was returned (`stats.proven` = 0).",
        "",
        table(["m", "missions", "median (s)", "mean (s)", "worst (s)", "not proven"], rows),
        "",
        "The worst mission of each size:",
        "",
        table(["m", "mission", "seconds", "range (m)", "unload"], worst_rows),
    ]
    if failures:
        parts += ["", *[f"- {line}" for line in failures]]
    goals: list[Goal] = []
    if not config.quick:
        met = worst_six < GOAL_SECONDS and not failures
        goals.append(
            Goal(
                "`exact` in bounded time",
                f"m = 6 in < {GOAL_SECONDS:g} s on one core, any geometry",
                f"worst of {count} missions at m = 6: {fmt(worst_six)} s CPU",
                met,
                "" if met else f"missed by {worst_six / GOAL_SECONDS:.1f}× or failures",
            )
        )
    return Section("Exact planner time", "\n".join(parts), goals)
