"""Plan quality against published values: the 2D Close-Enough TSP (Mennell's instances).

Every instance of ``../shared/instances/cetsp_2d/`` and ``cetsp_rnd/`` is imported with
``dessim import cetsp FILE --overlap 1 --flat --preset cetsp`` (instantaneous carrier
at 1 m/s, τ = 0, UAV at 1e5 m/s, ``return_to_start``), planned by every registered
planner (``exact`` only where m ≤ 7: none here) with its default parameters, each in a
forked child with a time cap. Each plan is checked (every task served once, every flight
within range: the plan checker), and its closed tour length — start → every stop →
start — is recomputed here from the stop positions with ``math.hypot``, independently of
the planner and of the model. The gap is that length over the best known closed tour,
minus one, in %: the **lowest** value of the three published files in ``cetsp_2d/``
(:data:`PUBLISHED`): BnB_CETSP's Upper_Bounds/2D10.txt (its starting upper bound, out of
date), Lei & Hao's MA-CETSP (2024) and Birgin, Ertel & Matos's MA-CETSP-BCD; the table
names the file that gave each value.

Run as ``python -m benchmarks.cetsp`` (prints the section) or through ``make bench``.
A tour shorter than the published value is written to ``docs/cetsp/`` with its plan.
"""

from __future__ import annotations

import itertools
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from benchmarks.common import INSTANCES, ROOT, Config, Goal, Section, fmt, guarded, table
from dessim.importers import import_scenario
from dessim.plan import flights_out_of_range, save_plan
from dessim.plan_check import check_plan
from dessim.scenario import Scenario
from planners import make_plan, registry

SETS = ("cetsp_2d", "cetsp_rnd")
#: The published best known closed tours, by the short name the tables give them.
PUBLISHED = {
    "2D10": INSTANCES / "cetsp_2d" / "best_known_2D10.txt",
    "lh2024": INSTANCES / "cetsp_2d" / "best_known_lh2024.txt",
    "bem26": INSTANCES / "cetsp_2d" / "best_known_bem26.txt",
}
PLANS = ROOT / "docs" / "cetsp"
#: Wall-clock cap of one planning (s). refine's budget is at most 50 CPU s (m ≥ 331),
#: which a loaded machine can stretch several times over in wall time.
TIMEOUT = 900.0
QUICK_TIMEOUT = 30.0
#: ``--quick``: only instances up to this many targets.
QUICK_TASKS = 40
EXACT_TASKS = 7
GOAL_MEAN = 0.5
GOAL_WORST = 2.0


def published() -> dict[str, tuple[float, str]]:
    """Each instance's lowest published closed tour and the short name of the file that
    gave it (:data:`PUBLISHED`; a file that is missing is left out)."""
    lowest: dict[str, tuple[float, str]] = {}
    for source, path in PUBLISHED.items():
        if not path.is_file():
            continue
        for line in path.read_text(encoding="utf-8").splitlines():
            parts = line.split()
            if len(parts) == 2:
                value = float(parts[1])
                if parts[0] not in lowest or value < lowest[parts[0]][0]:
                    lowest[parts[0]] = (value, source)
    return lowest


def best_known() -> dict[str, float]:
    """Each instance's lowest published closed tour (m)."""
    return {name: value for name, (value, _) in published().items()}


def instance_files() -> list[Path]:
    files: list[Path] = []
    for name in SETS:
        folder = INSTANCES / name
        if folder.is_dir():
            files += sorted(p for p in folder.glob("*.txt") if not p.name.startswith("best_"))
    return files


def cetsp_scenario(path: Path) -> Scenario:
    scenario, _ = import_scenario("cetsp", path, overlap=1.0, flat=True, preset="cetsp")
    return scenario


def closed_tour(scenario: Scenario, positions: list[tuple[float, float]]) -> float:
    """start → every stop → start, summed edge by edge (m)."""
    start = scenario.carrier.start
    points = [start, *positions, start]
    return math.fsum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(points))


def independent_length(plan_file: Path, instance_file: Path) -> tuple[float, float]:
    """(closed tour length, largest flight over its target's radius) of a plan file,
    from the raw JSON and the raw instance text only: no dessim code is involved."""
    depot: tuple[float, float] | None = None
    targets: list[tuple[float, float, float]] = []
    for line in instance_file.read_text(encoding="utf-8").splitlines():
        text = line.strip()
        if text.lower().startswith("//depot"):
            numbers = text.split(":", 1)[1] if ":" in text else text.split("is", 1)[1]
            x, y = (float(v) for v in numbers.replace(",", " ").split()[:2])
            depot = (x, y)
        elif text and not text.startswith("//"):
            x, y, _z, radius, _demand = (float(v) for v in text.split())
            targets.append((x, y, radius))
    assert depot is not None
    stops = json.loads(plan_file.read_text(encoding="utf-8"))["stops"]
    worst = 0.0
    served: list[int] = []
    for stop in stops:
        px, py = stop["position"]
        for task in stop["tasks"]:
            x, y, radius = targets[task]
            worst = max(worst, math.hypot(px - x, py - y) / radius)
            served.append(task)
    assert sorted(served) == list(range(len(targets))), "every target exactly once"
    points = [depot, *(tuple(stop["position"]) for stop in stops), depot]
    return math.fsum(math.dist(a, b) for a, b in itertools.pairwise(points)), worst


def _plan(path: Path, planner: str) -> dict[str, Any]:
    scenario = cetsp_scenario(path)
    cpu = time.process_time()
    result = make_plan(scenario, planner)
    cpu = time.process_time() - cpu
    plan = result.plan
    check_plan(plan, scenario, str(path))
    bad = flights_out_of_range(plan, scenario)
    return {
        "positions": [tuple(stop.position) for stop in plan.stops],
        "stops": len(plan.stops),
        "seconds": float(result.stats["planning_seconds"]),
        "cpu": cpu,
        "out_of_range": len(bad),
        "makespan": float(result.prediction.makespan),
        "plan": result,
    }


def run(config: Config) -> Section:
    files = instance_files()
    lowest = published()
    if not files or not lowest:
        return Section("CETSP best-known gaps", f"skipped: no instances under {INSTANCES}")
    known = best_known()
    planners = [name for name in registry() if name != "exact"]
    timeout = QUICK_TIMEOUT if config.quick else TIMEOUT
    rows: list[list[object]] = []
    gaps: dict[str, list[float]] = {name: [] for name in planners}
    worst_time: dict[str, tuple[float, float]] = {}  # refine: (≤100 targets, all)
    shorter: list[list[object]] = []
    notes: list[str] = []
    for path in files:
        name = path.stem
        if name not in known:
            continue
        scenario = cetsp_scenario(path)
        m = scenario.task_count
        if config.quick and m > QUICK_TASKS:
            continue
        row: list[object] = [name, m, known[name], lowest[name][1]]
        for planner in planners:
            outcome = guarded(_plan, (path, planner), timeout)
            if outcome.value is None:
                row += [None, None]
                notes.append(f"- `{planner}` on {name}: {outcome.error}")
                continue
            value = outcome.value
            if value["out_of_range"]:
                notes.append(
                    f"- `{planner}` on {name}: {value['out_of_range']} flights out of range"
                )
            length = closed_tour(scenario, value["positions"])
            gap = 100.0 * (length / known[name] - 1.0)
            gaps[planner].append(gap)
            row += [gap, value["cpu"]]
            if planner == "refine":
                small, every = worst_time.get(planner, (0.0, 0.0))
                worst_time[planner] = (
                    max(small, value["cpu"]) if m <= 100 else small,
                    max(every, value["cpu"]),
                )
                if length < known[name] - 1e-9 * known[name] and not config.quick:
                    PLANS.mkdir(parents=True, exist_ok=True)
                    target = PLANS / f"{name}.refine.json"
                    save_plan(value["plan"], target)
                    again, worst = independent_length(target, path)
                    shorter.append(
                        [
                            name,
                            known[name],
                            length,
                            again,
                            worst,
                            value["makespan"],
                            f"`{target.relative_to(ROOT)}`",
                        ]
                    )
        rows.append(row)
    if not config.quick:  # a plan file left from an earlier run is no longer in the table
        written = {f"{row[0]}.refine.json" for row in shorter}
        for stale in PLANS.glob("*.refine.json"):
            if stale.name not in written:
                stale.unlink()
    headers = ["instance", "m", "best known (m)", "from"]
    for planner in planners:
        headers += [f"{planner} gap %", f"{planner} CPU s"]
    summary = [
        [
            planner,
            statistics.fmean(values) if values else None,
            max(values) if values else None,
            len(values),
        ]
        for planner, values in gaps.items()
    ]
    parts = [
        "Closed carrier tour of each planner's plan (recomputed from the stop positions) "
        "against the best known CETSP tour: the lowest of three published sets (radius × "
        "1.0, z dropped), `2D10` (BnB_CETSP's Upper_Bounds/2D10, its starting upper bound), "
        "`lh2024` (Lei & Hao, MA-CETSP, 2024) and `bem26` (Birgin, Ertel & Matos, "
        "MA-CETSP-BCD); the column `from` names the set that gave it. Instances imported "
        "with `--overlap 1 --flat --preset cetsp`. "
        "Gap in %, planning time in CPU seconds of the planning process (`time.process_time` "
        "around `make_plan`: one core's work, whatever the machine's load; refine's budget "
        "is counted in the same CPU seconds). "
        f"`exact` is skipped (it plans m ≤ {EXACT_TASKS} only).",
        "",
        table(headers, rows),
        "",
        table(["planner", "mean gap %", "worst gap %", "instances"], summary),
    ]
    if shorter:
        parts += [
            "",
            "Tours shorter than the lowest published value: the plan file, the closed tour "
            "recomputed edge by edge with `math.fsum` from the scenario, again from the raw "
            "JSON and the "
            "raw instance file with no dessim code (`benchmarks.cetsp.independent_length`, "
            "which also checks that every target is served once and gives the longest flight "
            "over its radius), and the model's makespan × v_max:",
            "",
            table(
                [
                    "instance",
                    "lowest published",
                    "ours (recomputed)",
                    "ours (raw files only)",
                    "max flight / radius",
                    "makespan × v_max",
                    "plan",
                ],
                shorter,
            ),
        ]
    if notes:
        parts += ["", *notes]
    goals: list[Goal] = []
    refine = gaps.get("refine", [])
    if refine and not config.quick:
        mean, worst = statistics.fmean(refine), max(refine)
        small, every = worst_time.get("refine", (math.nan, math.nan))
        goals.append(
            Goal(
                "`refine` close to the published CETSP tours",
                f"mean gap ≤ {GOAL_MEAN} %, none above {GOAL_WORST} %",
                f"mean {fmt(mean)} %, worst {fmt(worst)} % over {len(refine)} instances",
                mean <= GOAL_MEAN and worst <= GOAL_WORST,
            )
        )
        goals.append(
            Goal(
                "`refine` CETSP planning time",
                "≤ 10 CPU s up to 100 targets, ≤ 60 CPU s each",
                f"worst {fmt(small)} CPU s (≤ 100 targets), {fmt(every)} CPU s (all)",
                small <= 10.0 and every <= 60.0,
            )
        )
    return Section("CETSP best-known gaps", "\n".join(parts), goals)


def main(argv: list[str] | None = None) -> int:
    quick = "--quick" in (sys.argv[1:] if argv is None else argv)
    section = run(Config(quick=quick))
    print(f"## {section.title}\n\n{section.body}")
    for goal in section.goals:
        print(f"- {goal.name}: {goal.measured} ({'met' if goal.met else 'missed'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
