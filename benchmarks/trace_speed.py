"""How long writing an MCAP trace of a 1,000-task mission takes (the goal: a few seconds).

The mission is ``dessim.generate.random_scenario(1000, seed)`` planned with the
``tsp`` planner (when registered) and with ``nearest``; the trace is written at
the default 10 Hz. Each figure is the best of ``--repeats`` runs of
simulate-with-trace, next to the bare simulation, so the trace's own cost is
the difference. The table goes into docs/traces.md between the
``trace-speed`` markers.

Usage: ``python -m benchmarks.trace_speed [--repeats N] [--seed S] [--no-doc] [--profile]``.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from benchmarks.common import rewrite_region
from dessim.generate import random_scenario
from dessim.noise import NO_NOISE
from dessim.simulation import simulate
from dessim.trace import TraceWriter
from dessim.trace.reader import read_events, read_info
from planners import make_plan, registry

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "traces.md"
TASKS = 1000


def _best(repeats: int, run: Callable[[], object]) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def measure(planner: str, seed: int, repeats: int, directory: Path, profile: bool) -> list[str]:
    scenario = random_scenario(TASKS, seed)
    plan = make_plan(scenario, planner, {}).plan
    path = directory / f"{planner}.mcap"

    def traced() -> None:
        writer = TraceWriter(path, scenario, plan, seed=seed, noise=NO_NOISE)
        outcome = simulate(scenario, plan, None, [writer.observe])
        writer.close(outcome)

    bare = _best(repeats, lambda: simulate(scenario, plan))
    with_trace = _best(repeats, traced)
    outcome = simulate(scenario, plan)
    info = read_info(path)
    start = time.perf_counter()
    events = read_events(path)
    read_seconds = time.perf_counter() - start
    if profile:
        profiler = cProfile.Profile()
        profiler.runcall(traced)
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(12)
        print(text.getvalue())
    return [
        planner,
        f"{len(plan.stops)}",
        f"{outcome.makespan:.0f}",
        f"{bare:.2f}",
        f"{with_trace:.2f}",
        f"{with_trace - bare:.2f}",
        f"{info.message_count:,}",
        f"{path.stat().st_size / 2**20:.1f}",
        f"{len(events):,} in {read_seconds:.2f}",
    ]


def render_table(rows: list[list[str]], seed: int, repeats: int) -> str:
    head = [
        "planner",
        "stops",
        "makespan (s)",
        "simulate (s)",
        "simulate + trace (s)",
        "trace alone (s)",
        "messages",
        "file (MiB)",
        "events read back (s)",
    ]
    lines = [
        f"`random_scenario({TASKS}, seed={seed})`, 10 Hz, best of {repeats} runs, "
        f"load average {os.getloadavg()[0]:.2f} at the end "
        "(written by `python -m benchmarks.trace_speed`):",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "|".join("---" for _ in head) + "|",
    ]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-doc", action="store_true", help="print only, leave the doc")
    parser.add_argument("--profile", action="store_true", help="print a cProfile of one run")
    args = parser.parse_args()
    planners = [name for name in ("tsp", "nearest") if name in registry()]
    with tempfile.TemporaryDirectory() as directory:
        rows = [
            measure(name, args.seed, args.repeats, Path(directory), args.profile)
            for name in planners
        ]
    table = render_table(rows, args.seed, args.repeats)
    print(table)
    if not args.no_doc:
        rewrite_region(DOC, "trace-speed", table)
        print(f"updated {DOC}")


if __name__ == "__main__":
    main()
