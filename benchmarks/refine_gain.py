"""How much ``refine`` gains over the paper's planner and the other baselines.

A fixed set of seeded random scenarios (:func:`dessim.generate.random_scenario`,
the paper's Fig. 7 rates, 100 × 100 × 30 m, m from 6 to 100 tasks) is planned
by ``lee2016``, ``tsp``, ``nearest`` and ``refine`` with its default 1 s time
limit; gains are relative makespan reductions (noiseless closed form, eq. 2).
A second table shows refine and lee2016 under planning margins (nominal, and
success and makespan under speed noise), a third refine against ``exact`` on
missions of 4–7 tasks, a fourth the paper's Figure 7 mission. The tables are
written into docs/planners.md between ``<!-- refine-gain:begin -->`` and
``<!-- refine-gain:end -->``. Run: ``.venv/bin/python -m benchmarks.refine_gain``.
Because refine stops on wall-clock time, its figures depend a little on the
machine and its load; the run records both.
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np

from benchmarks.common import section_script, table
from dessim.generate import random_scenario
from dessim.noise import FactorDistribution, NoiseSpec, draw_factors
from dessim.scenario import load_scenario
from dessim.schedule import evaluate
from planners import make_plan

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "planners.md"
FIG7 = ROOT / "data" / "scenarios" / "paper_fig7.yaml"
FIG7_RANGES = (7.0, 15.0, 25.0, 35.0)
EXACT_SIZES = (4, 5, 6, 7)
SIZES = (6, 10, 20, 50, 100)
SEEDS = (0, 1, 2, 3)
BASELINES = ("lee2016", "tsp", "nearest")
MARGINS = (0.0, 0.05, 0.1, 0.2)
MARGIN_SIZE = 20
#: Heights up to 15 m and d_max 25 m, so that every task stays reachable with a 20 % margin.
MARGIN_HEIGHT = 15.0
MARGIN_RANGE = 25.0
#: Speed noise for the margin table: lognormal factors, cv 0.1, on carrier and UAV speeds.
NOISE = NoiseSpec(
    carrier_speed=FactorDistribution("lognormal", 0.1),
    uav_speed=FactorDistribution("lognormal", 0.1),
)
NOISE_SEED = 2024
NOISE_REPLICATIONS = 200


def gain_rows() -> tuple[list[list[object]], dict[str, float]]:
    rows: list[list[object]] = []
    all_gains: list[float] = []
    best_gains: list[float] = []
    worse = 0
    for m in SIZES:
        makespans: dict[str, list[float]] = {name: [] for name in (*BASELINES, "refine")}
        seconds: list[float] = []
        for seed in SEEDS:
            scenario = random_scenario(m, seed)
            for name in BASELINES:
                makespans[name].append(make_plan(scenario, name).prediction.makespan)
            result = make_plan(scenario, "refine")
            makespans["refine"].append(result.prediction.makespan)
            seconds.append(result.stats["planning_seconds"])
        lee = np.array(makespans["lee2016"])
        ours = np.array(makespans["refine"])
        best = np.min([makespans[name] for name in BASELINES], axis=0)
        gains = 1.0 - ours / lee
        over_best = 1.0 - ours / best
        worse += int(np.sum(ours > lee + 1e-9))
        all_gains += list(gains)
        best_gains += list(over_best)
        rows.append(
            [
                m,
                len(SEEDS),
                *(float(np.mean(makespans[name])) for name in BASELINES),
                float(np.mean(ours)),
                f"{100 * float(np.mean(gains)):.1f} %",
                f"{100 * float(np.min(gains)):.1f} %",
                f"{100 * float(np.mean(over_best)):.1f} %",
                float(np.max(seconds)),
            ]
        )
    summary = {
        "mean_gain": float(np.mean(all_gains)),
        "min_gain": float(np.min(all_gains)),
        "mean_over_best": float(np.mean(best_gains)),
        "worse": float(worse),
        "cases": float(len(all_gains)),
    }
    return rows, summary


def margin_rows() -> list[list[object]]:
    """Per margin: noiseless makespans, then success rate and mean makespan under noise
    (closed form with factors; the same factors for both planners)."""
    rows: list[list[object]] = []
    scenarios = [
        random_scenario(
            MARGIN_SIZE, s, height=MARGIN_HEIGHT, range_=MARGIN_RANGE, battery="endurance"
        )
        for s in SEEDS
    ]
    for margin in MARGINS:
        row: list[object] = [f"{margin:g}"]
        noisy: list[object] = []
        nominal = {}
        for name in ("lee2016", "refine"):
            results = [make_plan(s, name, {"margin": margin}) for s in scenarios]
            nominal[name] = float(np.mean([r.prediction.makespan for r in results]))
            plans = [r.plan for r in results]
            successes: list[bool] = []
            makespans: list[float] = []
            for index, (scenario, plan) in enumerate(zip(scenarios, plans, strict=True)):
                rng = np.random.default_rng([NOISE_SEED, index])
                for _ in range(NOISE_REPLICATIONS):
                    factors = draw_factors(NOISE, rng, scenario.task_count)
                    schedule = evaluate(scenario, plan, factors)
                    successes.append(schedule.success)
                    makespans.append(schedule.makespan)
            row.append(nominal[name])
            noisy += [f"{100 * float(np.mean(successes)):.1f} %", float(np.mean(makespans))]
        row.append(f"{100 * (1 - nominal['refine'] / nominal['lee2016']):.1f} %")
        rows.append(row + noisy)
    return rows


def exact_rows() -> tuple[list[list[object]], float]:
    """refine with its defaults against exact on small missions; returns rows, mean gap."""
    rows: list[list[object]] = []
    gaps_all: list[float] = []
    for m in EXACT_SIZES:
        gaps, seconds = [], []
        for seed in SEEDS:
            scenario = random_scenario(m, seed)
            exact_result = make_plan(scenario, "exact")
            ours = make_plan(scenario, "refine").prediction.makespan
            gaps.append(ours / exact_result.prediction.makespan - 1.0)
            seconds.append(exact_result.stats["planning_seconds"])
        gaps_all += gaps
        rows.append(
            [
                m,
                len(SEEDS),
                f"{100 * float(np.mean(gaps)):.2f} %",
                f"{100 * float(np.max(gaps)):.2f} %",
                sum(1 for g in gaps if g <= 1e-6),
                float(np.max(seconds)),
            ]
        )
    return rows, float(np.mean(gaps_all))


def fig7_rows() -> list[list[object]]:
    """The paper's Figure 7 mission at its four ranges: lee2016, refine and exact."""
    rows: list[list[object]] = []
    for range_ in FIG7_RANGES:
        scenario = load_scenario(FIG7, [f"uav.range={range_}"])
        row: list[object] = [f"{range_:g}"]
        for name in ("lee2016", "refine", "exact"):
            result = make_plan(scenario, name)
            plan = result.plan
            row.append(f"{result.prediction.makespan:.2f} ({len(plan.stops)})")
        rows.append(row)
    return rows


def section() -> str:
    started = time.perf_counter()
    rows, summary = gain_rows()
    margins = margin_rows()
    exact_table, exact_gap = exact_rows()
    fig7 = fig7_rows()
    elapsed = time.perf_counter() - started
    headers = [
        "m",
        "scenarios",
        "lee2016 (s)",
        "tsp (s)",
        "nearest (s)",
        "refine (s)",
        "mean gain vs lee2016",
        "least gain vs lee2016",
        "mean gain vs best baseline",
        "refine planning, max (s)",
    ]
    verdict = "never worse" if summary["worse"] == 0 else f"worse in {summary['worse']:g} cases"
    lines = [
        f"Generated by `benchmarks/refine_gain.py` ({time.strftime('%Y-%m-%d')}, "
        f"{platform.machine()}, {os.cpu_count()} CPUs, {elapsed:.0f} s). Scenarios "
        f"`random_scenario(m, seed)` for m in {', '.join(map(str, SIZES))} and seeds "
        f"{', '.join(map(str, SEEDS))}: tasks uniform in 100 × 100 × [0, 30] m, Fig. 7 rates, "
        "d_max = max(15 m, 1.2 × highest task), per_stop unloading, distance battery. "
        "Mean makespans (noiseless closed form); gain = 1 − refine / other, per scenario, "
        "then averaged. refine ran with its defaults (time_limit 1 s, so a budget of "
        "clip(m / 12, 1, 50) s: 1 s up to m = 12, 4.2 s at 50, 8.3 s at 100; seed 0).",
        "",
        table(headers, rows),
        "",
        f"Over all {summary['cases']:g} scenarios refine is {verdict} than lee2016, with a mean "
        f"gain of {100 * summary['mean_gain']:.1f} % (least {100 * summary['min_gain']:.1f} %) "
        f"and {100 * summary['mean_over_best']:.1f} % over the best of the three baselines.",
        "",
        f"With a planning margin (m = {MARGIN_SIZE}, the same seeds, heights up to "
        f"{MARGIN_HEIGHT:g} m and d_max = {MARGIN_RANGE:g} m so every task stays reachable, "
        "endurance battery; both planners plan with range d_max·(1 − margin)). Nominal = "
        f"noiseless makespan; noisy = {NOISE_REPLICATIONS} replications per scenario with "
        "lognormal speed factors (cv 0.1) on the carrier's legs and the UAVs' flights, the "
        "same factors for both planners (closed form with factors); success = every UAV "
        "reached its task; the noisy makespan includes failed runs (their last depletion).",
        "",
        table(
            [
                "margin",
                "lee2016 nominal (s)",
                "refine nominal (s)",
                "refine gain",
                "lee2016 success",
                "lee2016 noisy (s)",
                "refine success",
                "refine noisy (s)",
            ],
            margins,
        ),
        "",
        f"refine with its defaults (1 s, seed 0) against `exact` on `random_scenario(m, seed)`, "
        f"m = {', '.join(map(str, EXACT_SIZES))}, the same seeds; gap = refine / exact − 1. "
        f"Mean gap over these {len(EXACT_SIZES) * len(SEEDS)} missions: {100 * exact_gap:.2f} %.",
        "",
        table(
            [
                "m",
                "scenarios",
                "mean gap",
                "worst gap",
                "refine = exact",
                "exact planning, max (s)",
            ],
            exact_table,
        ),
        "",
        "The paper's Figure 7 mission (data/scenarios/paper_fig7.yaml) at the paper's four "
        "ranges, makespan in s (stops); the paper reports 52.95 s for lee2016 at d_max = 7 m:",
        "",
        table(["d_max (m)", "lee2016", "refine", "exact"], fig7),
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    return section_script(__doc__.splitlines()[0], DOC, "refine-gain", section, argv)


if __name__ == "__main__":
    raise SystemExit(main())
