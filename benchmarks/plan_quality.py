"""Plan quality: the makespan (s) of every registered planner on a fixed set of scenarios.

The set: the paper's Figure 7 scenario at d_max 7/15/25/35 m, seeded random
scenarios of 6 to 1,000 tasks, and the public instances imported with
:mod:`dessim.importers`. Each makespan is compared with
:func:`planners.lower_bound` (no plan can beat it) and, where the ``exact``
planner runs (small missions), with the best known plan it returns.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from benchmarks.common import INSTANCES, ROOT, Config, Guarded, Section, fmt, guarded, table
from dessim.generate import random_scenario
from dessim.importers import import_scenario, minimum_feasible_range, read_instance
from dessim.scenario import Scenario, load_scenario
from planners import lower_bound, make_plan, registry

FIG7 = ROOT / "data" / "scenarios" / "paper_fig7.yaml"
FIG7_RANGES = (7.0, 15.0, 25.0, 35.0)
RANDOM_SIZES = (6, 20, 100, 1000)
RANDOM_SEED = 1
#: A planner that takes longer than this on one scenario is stopped and reported.
PLAN_TIMEOUT = 60.0
#: The whole section stops planning after this many seconds (the suite must end in 15 min).
SECTION_BUDGET = 360.0
#: Beyond this many tasks the ``exact`` planner is not asked (it refuses larger missions).
EXACT_LIMIT = 7
#: Range chosen for rat195: its own radius (5.78 m) is below 56 targets' height.
RAT195_RANGE_FACTOR = 1.1


@dataclass(frozen=True)
class PublicInstance:
    """One imported instance of the benchmark set and the range it is run with."""

    label: str
    format: str
    file: str
    range: float | None  # None: the file's own radius / #MAXFLY
    why: str


PUBLIC = (
    PublicInstance("kroD100", "cetsp", "cetsp_3d/kroD100.txt", None, "the file's radius"),
    PublicInstance(
        "rat195",
        "cetsp",
        "cetsp_3d/rat195.txt",
        -1.0,  # replaced by 1.1 × the minimum feasible range below
        f"{RAT195_RANGE_FACTOR} × the minimum feasible range (the highest target); the file's "
        "radius 5.78 m cannot reach 56 of its 194 targets",
    ),
    PublicInstance("bubbles1", "cetsp", "cetsp_2d/bubbles1.txt", None, "the file's radius"),
    PublicInstance(
        "concentricCircles1", "cetsp", "cetsp_2d/concentricCircles1.txt", None, "the file's radius"
    ),
    PublicInstance(
        "tp-10-0",
        "behdani",
        "cetsp_behdani/tp-10-0",
        1.0,
        "chosen: the file has no radius; 1 m is about 5 % of the instance's 18 m extent, "
        "so stops must be near their targets but can still share some",
    ),
    PublicInstance(
        "uniform-51-n10",
        "tspd",
        "tspd/uniform-51-n10.txt",
        10.0,
        "chosen: the file has no #MAXFLY; 10 m, half the maxradius-40 variant's 20.6 m",
    ),
    PublicInstance(
        "uniform-51-n10-maxradius-40",
        "tspd",
        "tspd/uniform-51-n10-maxradius-40.txt",
        None,
        "the file's #MAXFLY",
    ),
)


def public_scenarios() -> tuple[list[tuple[str, Scenario]], list[list[object]], str]:
    """The imported instances (label, scenario), a table of how each was imported, a note."""
    if not INSTANCES.is_dir():
        return [], [], f"The public instances were not found at `{INSTANCES}`; none were run."
    found: list[tuple[str, Scenario]] = []
    rows: list[list[object]] = []
    for entry in PUBLIC:
        path = INSTANCES / entry.file
        if not path.exists():
            rows.append([entry.label, entry.format, "missing", None, None, None, None, ""])
            continue
        instance = read_instance(entry.format, path)
        needed = minimum_feasible_range(instance)
        reach = entry.range
        if reach is not None and reach < 0:
            reach = round(RAT195_RANGE_FACTOR * needed, 3)
        scenario, _ = import_scenario(entry.format, path, reach)
        found.append((entry.label, scenario))
        rows.append(
            [
                entry.label,
                entry.format,
                len(instance.targets),
                f"({fmt(instance.depot[0])}, {fmt(instance.depot[1])})",
                instance.range,
                needed,
                scenario.uav.range,
                entry.why,
            ]
        )
    return found, rows, ""


def scenario_set(config: Config) -> list[tuple[str, str, Scenario]]:
    """(group, label, scenario) for every scenario of the benchmark."""
    chosen: list[tuple[str, str, Scenario]] = []
    for d_max in FIG7_RANGES:
        scenario = load_scenario(FIG7, [f"uav.range={d_max:g}"])
        chosen.append(("Fig. 7", f"fig7 d_max={d_max:g}", scenario))
    sizes = RANDOM_SIZES[:3] if config.quick else RANDOM_SIZES
    for m in sizes:
        chosen.append(("random", f"random m={m}", random_scenario(m, RANDOM_SEED)))
    return chosen


def _ratio(value: float) -> str:
    return f"{value:.4f}" if math.isfinite(value) else "–"


def _plan_once(scenario: Scenario, name: str) -> tuple[float, float, int, float]:
    started = time.perf_counter()
    result = make_plan(scenario, name)
    wall = time.perf_counter() - started
    predicted = result.prediction
    return (
        float(predicted.makespan),
        float(predicted.carrier_distance),
        len(result.plan.stops),
        wall,
    )


def run(config: Config) -> Section:
    names = list(registry())
    scenarios = scenario_set(config)
    public, import_rows, public_note = public_scenarios()
    scenarios += [("public", label, scenario) for label, scenario in public]
    results: dict[tuple[str, str], Guarded] = {}
    started = time.perf_counter()
    for _, label, scenario in scenarios:
        for name in names:
            if name == "exact" and scenario.task_count > EXACT_LIMIT:
                results[label, name] = Guarded(error=f"not run (m > {EXACT_LIMIT})")
                continue
            left = SECTION_BUDGET - (time.perf_counter() - started)
            if left < 5.0:
                results[label, name] = Guarded(
                    error=f"not run: the section's {SECTION_BUDGET:g} s budget was spent"
                )
                continue
            timeout = 10.0 if config.quick else min(PLAN_TIMEOUT, left)
            results[label, name] = guarded(_plan_once, (scenario, name), timeout)

    bounds = {label: lower_bound(scenario) for _, label, scenario in scenarios}
    quality_rows: list[list[object]] = []
    exact_rows: list[list[object]] = []
    time_rows: list[list[object]] = []
    notes: list[str] = []
    ratios: dict[str, list[float]] = {name: [] for name in names}
    exact_ratios: dict[str, list[float]] = {name: [] for name in names}
    for _, label, scenario in scenarios:
        bound = bounds[label]
        made = {n: results[label, n].value for n in names if results[label, n].value is not None}
        best = min((v[0] for v in made.values()), default=math.nan)
        row: list[object] = [label, scenario.task_count, scenario.uav.range, bound]
        times: list[object] = [label, scenario.task_count]
        for name in names:
            outcome = results[label, name]
            if outcome.value is None:
                row.append("–")
                times.append("–")
                if outcome.error and not outcome.error.startswith("not run (m >"):
                    notes.append(f"`{name}` on {label}: {outcome.error}")
                continue
            makespan, _distance, stops, wall = outcome.value
            ratio = makespan / bound
            ratios[name].append(ratio)
            mark = "**" if makespan <= best * (1 + 1e-9) else ""
            row.append(f"{mark}{fmt(makespan)}{mark} ({ratio:.3f}, {stops} st.)")
            times.append(wall)
        quality_rows.append(row)
        time_rows.append(times)
        exact = results.get((label, "exact"))
        if exact is not None and exact.value is not None:
            reference = exact.value[0]
            exact_row: list[object] = [label, reference]
            for name in names:
                value = results[label, name].value
                if value is None:
                    exact_row.append("–")
                    continue
                exact_ratios[name].append(value[0] / reference)
                exact_row.append(f"{value[0] / reference:.4f}")
            exact_rows.append(exact_row)

    summary_rows = []
    for name in names:
        values = ratios[name]
        mean = math.exp(sum(map(math.log, values)) / len(values)) if values else math.nan
        worst = max(values, default=math.nan)
        versus_exact = exact_ratios[name]
        exact_mean = sum(versus_exact) / len(versus_exact) if versus_exact else math.nan
        summary_rows.append([name, len(values), f"{mean:.3f}", f"{worst:.3f}", _ratio(exact_mean)])

    parts = [
        "Makespan in seconds of every registered planner "
        f"({', '.join(f'`{n}`' for n in names)}), each planned once with its default "
        "parameters through `planners.make_plan`; in brackets the ratio to the lower bound "
        "`planners.lower_bound` (≥ 1; 1 would be provably optimal) and the number of stops. "
        "The best makespan of each row is in bold. Planning that fails, is refused or runs "
        f"past {PLAN_TIMEOUT:g} s is a dash, with the reason below the tables. Random "
        f"scenarios: `dessim.generate.random_scenario(m, seed={RANDOM_SEED})` (100 m field, "
        "heights up to 30 m, Fig. 7 rates).",
        "",
        table(["scenario", "m", "d_max m", "lower bound s", *names], quality_rows),
        "",
        "Per planner over the scenarios above: geometric mean and worst ratio to the lower "
        f"bound, and the mean ratio to `exact` where it ran (m ≤ {EXACT_LIMIT}).",
        "",
        table(
            ["planner", "scenarios", "mean ratio LB", "worst ratio LB", "mean ratio exact"],
            summary_rows,
        ),
    ]
    if exact_rows:
        parts += [
            "",
            "Ratio to the makespan of `exact` (the best known plan) where it ran:",
            "",
            table(["scenario", "exact makespan s", *names], exact_rows),
        ]
    elif "exact" not in names:
        parts += ["", "`exact` is not registered in this checkout, so there is no ratio to it."]
    parts += [
        "",
        "Wall-clock seconds of `make_plan` (planning plus the checks and the closed-form "
        "prediction), one run each:",
        "",
        table(["scenario", "m", *names], time_rows),
    ]
    if notes:
        parts += ["", "Not planned:", "", *[f"- {note}" for note in notes]]
    parts += [
        "",
        "### The public instances",
        "",
        "Imported with `dessim import FORMAT FILE --range R` (library: "
        "`dessim.importers.import_scenario`) from the files in `../shared/instances/`, read in "
        "place. The depot is the carrier start, every target a task; the range is the file's "
        "CETSP radius or TSP-D `#MAXFLY` unless chosen as stated. Minimum feasible range = the "
        "highest target's z (a stop right below it).",
        "",
    ]
    if public_note:
        parts.append(public_note)
    else:
        parts.append(
            table(
                [
                    "instance",
                    "format",
                    "targets",
                    "depot",
                    "file range m",
                    "min. feasible m",
                    "range used m",
                    "why",
                ],
                import_rows,
            )
        )
    return Section("Plan quality", "\n".join(parts))
