"""Collect missions: how much ``refine`` gains over launch and wait, how close it is to exact.

Random collect missions (:func:`collect_mission`: :func:`dessim.generate.random_scenario`
with the paper's Fig. 7 rates in a 100 m field, heights up to 10 m, an endurance
battery of (50 m + v_R·σ) / v_R seconds, service times σ of 0, 15 or 30 s, landing
2 s, both unload modes) are planned by ``tsp`` and ``nearest`` (launch and wait: each
stop recovers its own UAVs) and by ``refine``; the gain is the relative makespan
reduction of refine against the better of the two (noiseless closed form). A second
table compares refine with ``exact`` on missions of 4–6 tasks. refine runs a fixed
number of move attempts (``max_iterations``), so the tables do not depend on the
machine's load. Goals: a mean gain of at least 10 % over 6–50 tasks; a gap to exact
of at most 1 % on every mission with m ≤ 6.

The tables go into docs/benchmarks.md (``make bench``) and, between
``<!-- collect-quality:begin -->`` and ``<!-- collect-quality:end -->``, into
docs/planners.md. Run alone: ``.venv/bin/python -m benchmarks.collect_quality``
(``--print`` to print only), or ``python -m benchmarks --only collect_quality --quick``.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from benchmarks.common import Config, Goal, Section, rewrite_region, section_script, table
from dessim.generate import random_scenario
from dessim.scenario import Scenario, UnloadMode
from dessim.schedule import evaluate
from planners import make_plan

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "planners.md"
REGION = "collect-quality"
SIZES = (6, 10, 20, 35, 50)
SEEDS = (0, 1, 2)
EXACT_SIZES = (4, 5, 6)
SERVICE = (0.0, 15.0, 30.0)
REFINE_ITERATIONS = 4000
GAIN_GOAL = 0.10
EXACT_GOAL = 0.01


def collect_mission(m: int, seed: int) -> Scenario:
    """Mission ``seed`` of ``m`` tasks: σ = SERVICE[seed % 3], per_stop for even seeds."""
    service = SERVICE[seed % len(SERVICE)]
    unload: UnloadMode = "per_stop" if seed % 2 == 0 else "per_uav"
    base = random_scenario(
        m, seed, height=10.0, range_=50.0 + service, battery="endurance", unload=unload
    )
    return dataclasses.replace(
        base,
        name=f"collect-m{m}-s{seed}",
        mission="collect",
        uav=dataclasses.replace(base.uav, service_time=service),
        carrier=dataclasses.replace(base.carrier, recover_time=2.0),
    )


def makespan(scenario: Scenario, planner: str, params: dict[str, object]) -> tuple[float, float]:
    """(noiseless makespan, planning seconds)."""
    started = time.perf_counter()
    plan = make_plan(scenario, planner, params).plan
    seconds = time.perf_counter() - started
    return evaluate(scenario, plan).makespan, seconds


def gain_table(config: Config) -> tuple[str, float]:
    sizes = (6, 20) if config.quick else SIZES
    seeds = SEEDS[:2] if config.quick else SEEDS
    iterations = 300 if config.quick else REFINE_ITERATIONS
    rows: list[list[object]] = []
    gains: list[float] = []
    for m in sizes:
        for seed in seeds:
            scenario = collect_mission(m, seed)
            tsp, _ = makespan(scenario, "tsp", {})
            nearest, _ = makespan(scenario, "nearest", {})
            refine, seconds = makespan(scenario, "refine", {"max_iterations": iterations})
            best = min(tsp, nearest)
            gain = 1.0 - refine / best
            gains.append(gain)
            rows.append(
                [
                    m,
                    SERVICE[seed % len(SERVICE)],
                    scenario.carrier.unload,
                    tsp,
                    nearest,
                    refine,
                    f"{100 * gain:.1f} %",
                    seconds,
                ]
            )
    mean = float(np.mean(gains))
    text = table(
        ["m", "σ (s)", "unload", "tsp (s)", "nearest (s)", "refine (s)", "gain", "refine time (s)"],
        rows,
    )
    text += (
        f"\n\nMean gain of refine over the better launch-and-wait plan: **{100 * mean:.1f} %** "
        f"(min {100 * min(gains):.1f} %, {len(gains)} missions, refine "
        f"max_iterations={iterations})."
    )
    return text, mean


def exact_table(config: Config) -> tuple[str, float, float]:
    sizes = (4,) if config.quick else EXACT_SIZES
    seeds = SEEDS[:1] if config.quick else SEEDS
    iterations = 300 if config.quick else REFINE_ITERATIONS
    rows: list[list[object]] = []
    gaps: list[float] = []
    for m in sizes:
        for seed in seeds:
            scenario = collect_mission(m, seed)
            refine, _ = makespan(scenario, "refine", {"max_iterations": iterations})
            # exact's incumbent is refine with 100 moves per incumbent iteration: the same
            # refine as in this table (4,000 moves by default).
            exact, seconds = makespan(
                scenario, "exact", {"incumbent_iterations": iterations // 100}
            )
            gap = refine / exact - 1.0
            gaps.append(gap)
            rows.append(
                [m, SERVICE[seed % len(SERVICE)], refine, exact, f"{100 * gap:+.2f} %", seconds]
            )
    mean = float(np.mean(gaps))
    text = table(
        ["m", "σ (s)", "refine (s)", "exact (s)", "refine vs exact", "exact time (s)"], rows
    )
    text += (
        f"\n\nMean gap of refine to exact: **{100 * mean:+.2f} %** (max {100 * max(gaps):+.2f} %; "
        "exact starts from refine's plan, so the gap is never negative; exact's figure is "
        "the best known, not a certified optimum)."
    )
    return text, mean, max(gaps)


def section_text(config: Config) -> tuple[str, list[Goal]]:
    gains, mean_gain = gain_table(config)
    exact, mean_gap, max_gap = exact_table(config)
    body = (
        "Random collect missions (benchmarks/collect_quality.py): tasks in a 100 m field, "
        "heights ≤ 10 m, endurance (50 m + v_R·σ)/v_R, landing 2 s, the paper's Fig. 7 rates. "
        "Noiseless makespans (closed form).\n\n"
        "**refine against launch and wait**\n\n"
        f"{gains}\n\n**refine against exact** (m ≤ 6)\n\n{exact}"
    )
    goals = [
        Goal(
            "collect: refine gain over launch and wait",
            f"≥ {100 * GAIN_GOAL:.0f} % on average",
            f"{100 * mean_gain:.1f} %",
            mean_gain >= GAIN_GOAL,
        ),
        Goal(
            "collect: refine within 1 % of exact (m ≤ 6)",
            f"≤ {100 * EXACT_GOAL:.0f} % on every mission",
            f"max {100 * max_gap:+.2f} % (mean {100 * mean_gap:+.2f} %)",
            max_gap <= EXACT_GOAL,
        ),
    ]
    return body, goals


def run(config: Config) -> Section:
    started = time.perf_counter()
    body, goals = section_text(config)
    if not config.quick:
        rewrite_region(DOC, REGION, body)
    return Section("Collect missions: plan quality", body, goals, time.perf_counter() - started)


def main(argv: list[str] | None = None) -> int:
    return section_script(__doc__ or "", DOC, REGION, lambda: section_text(Config())[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
