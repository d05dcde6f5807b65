"""How much ``refine``'s CETSP gap depends on its seed (the spread of one run).

``make bench`` plans each CETSP instance once, with seed 0. A randomised search
can land in different basins from run to run, so the worst-instance figure of one
run says little about the next one. This script plans the instances with the
largest gaps (by default concentricCircles4–5, team3_300 and team4_400) with
``refine`` at seeds 0–3, its default time limit and CPU budget, two plannings at a
time (the budget is CPU seconds of each planning process, so two at once buy the
same search), and reports every gap, the worst and the mean per instance against
the best known tours of ``benchmarks.cetsp``.

``--json PATH`` keeps the raw gaps; ``--baseline PATH`` (the JSON of an earlier run,
e.g. on an older commit) adds its worst and mean next to this run's. The table is
written into docs/planners.md between ``<!-- cetsp-seeds:begin -->`` and
``<!-- cetsp-seeds:end -->`` (``--print`` only prints it).

Run: ``.venv/bin/python -m benchmarks.cetsp_seeds [--seeds 4] [--instances a,b]``
(about 3 minutes of wall time on 2 idle cores with the defaults).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from benchmarks.cetsp import best_known, cetsp_scenario, closed_tour, instance_files
from benchmarks.common import ROOT, rewrite_region, table
from dessim.plan_check import check_plan
from planners import make_plan

DOC = ROOT / "docs" / "planners.md"
INSTANCES = ("concentricCircles4", "concentricCircles5", "team3_300", "team4_400")
SEEDS = 4


def gap(path: Path, seed: int) -> float:
    """refine's closed tour on ``path`` at ``seed`` against the best known, in %."""
    scenario = cetsp_scenario(path)
    result = make_plan(scenario, "refine", {"seed": seed})
    check_plan(result.plan, scenario, str(path))
    length = closed_tour(
        scenario, [(stop.position[0], stop.position[1]) for stop in result.plan.stops]
    )
    return 100.0 * (length / best_known()[path.stem] - 1.0)


def commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
        )
        return out.stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.cetsp_seeds")
    parser.add_argument("--seeds", type=int, default=SEEDS)
    parser.add_argument("--instances", default=",".join(INSTANCES))
    parser.add_argument("--json", type=Path)
    parser.add_argument("--baseline", type=Path)
    parser.add_argument("--print", action="store_true", dest="print_only")
    args = parser.parse_args(argv)
    files = {p.stem: p for p in instance_files()}
    names = [name for name in args.instances.split(",") if name]
    missing = [name for name in names if name not in files]
    if missing:
        print(f"no instance file for {', '.join(missing)}", file=sys.stderr)
        return 2
    jobs = [(name, seed) for name in names for seed in range(args.seeds)]
    with ProcessPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
        gaps = list(pool.map(gap, [files[name] for name, _ in jobs], [s for _, s in jobs]))
    results: dict[str, list[float]] = {name: [] for name in names}
    for (name, _), value in zip(jobs, gaps, strict=True):
        results[name].append(value)
    run = {"commit": commit(), "gaps": results}
    if args.json:
        args.json.write_text(json.dumps(run, indent=1), encoding="utf-8")
    before = json.loads(args.baseline.read_text(encoding="utf-8")) if args.baseline else None
    header = ["instance", *(f"seed {s} %" for s in range(args.seeds)), "worst %", "mean %"]
    if before:
        header += [f"worst % at {before['commit']}", f"mean % at {before['commit']}"]
    rows: list[list[object]] = []
    for name, values in results.items():
        row: list[object] = [name, *values, max(values), statistics.fmean(values)]
        if before:
            old = before["gaps"].get(name)
            row += [max(old), statistics.fmean(old)] if old else [None, None]
        rows.append(row)
    body = (
        f"`python -m benchmarks.cetsp_seeds` at {run['commit']}: refine with its defaults "
        f"(CPU budget), gap to the best known closed tour at seeds 0–{args.seeds - 1}"
        + (f"; the last two columns: the same script at {before['commit']}" if before else "")
        + ".\n\n"
        + table(header, rows)
    )
    if args.print_only:
        print(body)
    else:
        rewrite_region(DOC, "cetsp-seeds", body)
        print(body)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
