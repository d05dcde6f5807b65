"""How long writing an MCAP trace takes, and how its size grows with the mission.

Two measurements:

- **Traces at scale** (issue 13, goal 7; a section of ``make bench``, :func:`run`):
  ``random_scenario(m, 0, size=10·√m)`` (constant density) planned by ``tsp``,
  traced at the default 10 Hz for m = 1,000, 3,000 and 10,000 (100, 200, 400
  with ``--quick``). Per m: the CPU time of simulate-with-trace (process time,
  robust to the machine's other load) and its wall time, messages, file size, and
  the exponents k of size ∝ m^k and time ∝ m^k fitted over the sizes. Goals: the
  10,000-task trace writes in under 30 s of CPU, and k(size) ≤ 1.3.
- **The 1,000-task table of docs/traces.md** (``python -m benchmarks.trace_speed``):
  ``random_scenario(1000, seed)`` planned with ``tsp`` and ``nearest``, the best of
  ``--repeats`` runs (CPU time) of simulate-with-trace next to the bare simulation, so the
  trace's own cost is the difference; written between the ``trace-speed`` markers.

Usage: ``python -m benchmarks.trace_speed [--repeats N] [--seed S] [--no-doc] [--profile]``,
``python -m benchmarks --only trace_speed [--quick]``.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import math
import os
import pstats
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from benchmarks.common import Config, Goal, Section, growth_exponent, rewrite_region, table
from dessim.generate import random_scenario
from dessim.noise import NO_NOISE
from dessim.simulation import simulate
from dessim.trace import TraceWriter
from dessim.trace.reader import read_events, read_info
from dessim.trace.schema import TOPIC_FLEET, is_uav_status_topic
from planners import make_plan, registry

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "traces.md"
TASKS = 1000


def _best(repeats: int, run: Callable[[], object]) -> float:
    """The least CPU time (s) of ``repeats`` runs: robust to the shared machine's load."""
    best = float("inf")
    for _ in range(repeats):
        start = time.process_time()
        run()
        best = min(best, time.process_time() - start)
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
    start = time.process_time()
    events = read_events(path)
    read_seconds = time.process_time() - start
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
        "simulate CPU (s)",
        "simulate + trace CPU (s)",
        "trace alone (s)",
        "messages",
        "file (MiB)",
        "events read back (CPU s)",
    ]
    lines = [
        f"`random_scenario({TASKS}, seed={seed})`, 10 Hz, least CPU time of {repeats} runs, "
        f"load average {os.getloadavg()[0]:.2f} at the end "
        "(written by `python -m benchmarks.trace_speed`):",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "|".join("---" for _ in head) + "|",
    ]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


#: Mission sizes of the scale section, and the goal (issue 13, goal 7).
SCALE_SIZES = (1000, 3000, 10_000)
QUICK_SCALE_SIZES = (100, 200, 400)
GOAL_TASKS = 10_000
GOAL_SECONDS = 30.0
GOAL_SIZE_EXPONENT = 1.3


def traced_mission(m: int, directory: Path) -> dict[str, float]:
    """Simulate-with-trace of the m-task constant-density mission: times, messages, bytes."""
    scenario = random_scenario(m, 0, size=10.0 * math.sqrt(m))
    result = make_plan(scenario, "tsp" if "tsp" in registry() else "nearest", {})
    plan = result.plan
    path = directory / f"scale-{m}.mcap"
    started, cpu = time.perf_counter(), time.process_time()
    writer = TraceWriter(path, scenario, plan, seed=0, noise=NO_NOISE, prediction=result.prediction)
    outcome = simulate(scenario, plan, None, [writer.observe])
    writer.close(outcome)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - started
    started = time.process_time()
    simulate(scenario, plan)
    bare = time.process_time() - started
    info = read_info(path)
    size = path.stat().st_size
    status = sum(c.messages for c in info.channels if is_uav_status_topic(c.topic))
    fleet = sum(c.messages for c in info.channels if c.topic == TOPIC_FLEET)
    path.unlink()
    return {
        "m": m,
        "stops": len(plan.stops),
        "makespan": outcome.makespan,
        "cpu": cpu,
        "wall": wall,
        "bare": bare,
        "messages": info.message_count,
        "status": status,
        "fleet": fleet,
        "bytes": size,
    }


def run(config: Config) -> Section:
    """The "Traces at scale" section of ``make bench`` (issue 13, goal 7)."""
    sizes = QUICK_SCALE_SIZES if config.quick else SCALE_SIZES
    with tempfile.TemporaryDirectory() as directory:
        rows = [traced_mission(m, Path(directory)) for m in sizes]
    ms = [r["m"] for r in rows]
    size_k = growth_exponent(ms, [r["bytes"] for r in rows])
    time_k = growth_exponent(ms, [r["cpu"] for r in rows])
    body = table(
        [
            "m",
            "stops",
            "makespan (s)",
            "trace CPU (s)",
            "wall (s)",
            "bare simulate CPU (s)",
            "messages",
            "of them per-UAV status",
            "fleet status",
            "file (MiB)",
        ],
        [
            [
                int(r["m"]),
                int(r["stops"]),
                r["makespan"],
                r["cpu"],
                r["wall"],
                r["bare"],
                int(r["messages"]),
                int(r["status"]),
                int(r["fleet"]),
                r["bytes"] / 2**20,
            ]
            for r in rows
        ],
    )
    body = (
        "`random_scenario(m, 0, size=10·√m)` planned by `tsp`, traced at 10 Hz "
        "(`benchmarks/trace_speed.py`); CPU is the process time of simulate-with-trace. "
        "The flying UAVs' status at every sample is one `/uav/fleet` message per sample; "
        "`/uav/N/status` is written at state changes (docs/traces.md). "
        f"Fitted growth: size ∝ m^{size_k:.2f}, CPU time ∝ m^{time_k:.2f}.\n\n" + body
    )
    last = rows[-1]
    goals = [
        Goal(
            f"a {GOAL_TASKS:,}-task trace writes fast",
            f"< {GOAL_SECONDS:g} s",
            f"{last['cpu']:.1f} s CPU at m = {int(last['m']):,}",
            int(last["m"]) == GOAL_TASKS and last["cpu"] < GOAL_SECONDS,
            "quick run: not measured at the goal's m"
            if int(last["m"]) != GOAL_TASKS
            else f"{last['cpu'] / GOAL_SECONDS:.2f} × the target; {int(last['messages']):,} "
            "messages, one fleet status per sample instead of one per flying UAV",
        ),
        Goal(
            "trace size grows slowly",
            f"≤ m^{GOAL_SIZE_EXPONENT:g}",
            f"m^{size_k:.2f}",
            size_k <= GOAL_SIZE_EXPONENT,
        ),
    ]
    return Section("Traces at scale", body, goals=goals)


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
