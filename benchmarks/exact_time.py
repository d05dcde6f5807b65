"""``exact``'s planning time, proof and bound at m = 6 and 7 on random missions.

Issue 24: ``exact`` must finish *proven* (every stop structure refuted by a lower
bound or position-optimised, ``stats.proven`` = 1) in under 10 CPU s at m ≤ 7, never
be worse than another planner, and the lower bound of :mod:`planners.bounds` must come
within a median optimum / bound ≤ 1.15. Missions are seeded random ones in the Figure 3
setting (v_C^max 10 m/s, a_C 5 m/s², ω_C 2 rad/s, τ 1 s, v_R 2 m/s, per-stop unloading)
over a wide spread of geometries: tasks uniform in a square whose side is drawn from
:data:`SIDES`, heights up to 10 m, and a range between 1 m above the highest task and
:data:`MAX_RANGE`. The time is the CPU time of the whole ``make_plan`` (bound and
prediction included) in a forked child (one core); :data:`PARALLEL` missions run at
once, each in its own child.

Run alone: ``python -m benchmarks.exact_time`` rewrites its region of docs/benchmarks.md.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from benchmarks.common import (
    ROOT,
    Config,
    Goal,
    Guarded,
    Section,
    fmt,
    guarded,
    marked,
    section_script,
    table,
)
from dessim.generate import random_scenario
from dessim.scenario import Scenario
from planners import make_plan

SIZES = (6, 7)
MISSIONS = 20
QUICK_MISSIONS = 2
SEED = 13
SIDES = (15.0, 80.0)
MAX_RANGE = 20.0
#: Wall seconds after which a mission's child is stopped (the goal is judged in CPU s; a
#: loaded machine stretches the wall time many times over).
TIMEOUT = 1800.0
#: Missions planned at once, each in its own forked child (CPU times are per child).
PARALLEL = 2
GOAL_SECONDS = 10.0
GOAL_RATIO = 1.15
#: The other planners exact must never be worse than (their defaults).
OTHERS = ("lee2016", "nearest", "tsp", "refine")
DOC = ROOT / "docs" / "benchmarks.md"
REGION = "exact-time"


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


def _timed(scenario: Scenario) -> tuple[float, float, float, float, float, float]:
    """(CPU s of make_plan, makespan, proven, gap, lower bound, best other makespan)."""
    started = time.process_time()
    result = make_plan(scenario, "exact")
    seconds = time.process_time() - started
    others = min(make_plan(scenario, name).prediction.makespan for name in OTHERS)
    bound = result.prediction.lower_bound
    assert bound is not None
    stats = result.stats
    return seconds, result.prediction.makespan, stats["proven"], stats["gap"], bound, others


def _guarded_plan(scenario: Scenario) -> Guarded:
    return guarded(_timed, (scenario,), TIMEOUT)


def section_text(config: Config) -> tuple[str, list[Goal]]:
    """The region's markdown and its goals."""
    count = QUICK_MISSIONS if config.quick else MISSIONS
    rows: list[list[object]] = []
    ratio_rows: list[list[object]] = []
    failures: list[str] = []
    all_ratios: list[float] = []
    worst_time, unproven_total, worse_total = 0.0, 0, 0
    for m in SIZES:
        times: list[float] = []
        ratios: list[float] = []
        gaps: list[float] = []
        unproven = worse = 0
        with ThreadPoolExecutor(PARALLEL) as pool:
            scenarios = [mission(m, index) for index in range(count)]
            outcomes = list(pool.map(_guarded_plan, scenarios))
        for index, outcome in enumerate(outcomes):
            if outcome.value is None:
                failures.append(f"m = {m}, mission {index}: {outcome.error}")
                times.append(TIMEOUT if outcome.timed_out else float("nan"))
                continue
            seconds, makespan, proven, gap, bound, others = outcome.value
            times.append(seconds)
            unproven += proven < 1.0
            worse += makespan > others + 1e-9
            ratios.append(makespan / bound)
            gaps.append(gap)
        array = np.array(times)
        worst_time = max(worst_time, float(np.nanmax(array)))
        unproven_total += unproven
        worse_total += worse
        rows.append(
            [
                m,
                count,
                float(np.median(array)),
                float(np.mean(array)),
                float(np.nanmax(array)),
                unproven,
                worse,
                f"{100 * float(np.median(gaps)):.2f} %" if gaps else "–",
                f"{100 * float(np.max(gaps)):.2f} %" if gaps else "–",
            ]
        )
        if ratios:
            r = np.array(ratios)
            ratio_rows.append(
                [m, len(r), *(float(np.quantile(r, p)) for p in (0.0, 0.25, 0.5, 0.75, 0.9, 1.0))]
            )
            all_ratios += ratios
    if all_ratios:
        r = np.array(all_ratios)
        ratio_rows.append(
            ["all", len(r), *(float(np.quantile(r, p)) for p in (0.0, 0.25, 0.5, 0.75, 0.9, 1.0))]
        )
    median_ratio = float(np.median(all_ratios)) if all_ratios else float("nan")
    parts = [
        f'CPU seconds of `make_plan(…, "exact")` with its defaults on {count} random missions '
        f"per size (seed {SEED}; Fig. 3 rates, per-stop unloading, a square side drawn from "
        f"{SIDES[0]:g}–{SIDES[1]:g} m, heights up to 10 m, range from 1 m above the highest "
        f'task to {MAX_RANGE:g} m). "not proven": the search hit `time_limit` '
        '(`stats.proven` = 0). "worse": missions where another planner '
        f"({', '.join(OTHERS)}, defaults) found a shorter makespan. gap: exact's "
        "`stats.gap`, (makespan − certified bound) / makespan, where the certified bound is "
        "the least structure bound over the structures it did not refute (or the mission's "
        "lower bound when not proven).",
        "",
        table(
            [
                "m",
                "missions",
                "median (s)",
                "mean (s)",
                "worst (s)",
                "not proven",
                "worse",
                "median gap",
                "worst gap",
            ],
            rows,
        ),
        "",
        "exact's makespan over `planners.lower_bound` (the mission's bound in the plan's "
        "prediction), quantiles over the missions:",
        "",
        table(["m", "missions", "min", "25 %", "median", "75 %", "90 %", "max"], ratio_rows),
    ]
    if failures:
        parts += ["", *[f"- {line}" for line in failures]]
    goals: list[Goal] = []
    if not config.quick:
        met = worst_time < GOAL_SECONDS and not failures and unproven_total == 0
        goals.append(
            Goal(
                "`exact` proves m ≤ 7",
                f"every mission proven in < {GOAL_SECONDS:g} CPU s (m = 6, 7)",
                f"worst {fmt(worst_time)} CPU s; {unproven_total} of {2 * count} not proven",
                met,
            )
        )
        goals.append(
            Goal(
                "`exact` never worse than another planner",
                "0 missions",
                f"{worse_total} of {2 * count}",
                worse_total == 0 and not failures,
            )
        )
        goals.append(
            Goal(
                "the lower bound certifies",
                f"median optimum / bound ≤ {GOAL_RATIO:g} (m ≤ 7)",
                f"median {fmt(median_ratio)}",
                median_ratio <= GOAL_RATIO,
            )
        )
    if goals:
        parts += ["", "Goals (issue 24):", ""]
        parts += [
            f"- {goal.name}: {goal.target}; measured {goal.measured}: "
            f"{'met' if goal.met else '**missed**'}"
            for goal in goals
        ]
    return "\n".join(parts), goals


def run(config: Config) -> Section:
    body, goals = section_text(config)
    return Section("Exact planner time", marked(REGION, body), goals)


def main(argv: list[str] | None = None) -> int:
    return section_script(
        __doc__.splitlines()[0], DOC, REGION, lambda: section_text(Config())[0], argv
    )


if __name__ == "__main__":
    raise SystemExit(main())
