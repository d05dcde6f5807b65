"""Cost of reacting: a guard or spare replication against an open-loop one, and a replan.

At m = 50 (the constant-density random mission of ``benchmarks.simulation_cost``, an
endurance battery so that speed noise matters, 10 spare UAVs), one replication is timed
on the one SimPy model (:mod:`dessim.simulation`) under ``open_loop``
(:func:`dessim.simulation.simulate`: the policy is not asked, no fault drawn), ``guard``
and ``spare`` (:func:`dessim.simulation.operate`, no event log, as a study runs them), on
the same draws: UAV speed lognormal cv 0.15 and a UAV failure rate of 1e-3 per second of
flight (the open-loop run draws the same factors without the faults). Times are CPU
seconds per replication, medians of alternating rounds (a busy machine slows all alike);
the goal is at most 2× open loop. Without observers the open-loop run neither records
nor follows its one-way flights (each is a bare timeout), and an operated run follows
only the flights that end in a decision (a UAV lost or run dry); guard also drives the
extra stops it makes (its replications have more SimPy events than the open-loop ones,
counted below), so the ratio to an open-loop run that records is shown too. ``replan``
with ``tsp`` is timed per replan: the CPU time of its ``decide`` calls that planned, over
their number (goal: at most 20 ms). ``python -m benchmarks.operations_cost`` rewrites
this section of docs/benchmarks.md alone.
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from typing import Any

import numpy as np

from benchmarks.common import ROOT, Config, Goal, Section, marked, section_script, table
from benchmarks.simulation_cost import mission
from dessim.faults import FaultSpec
from dessim.mission import mission_model
from dessim.noise import FactorDistribution, NoiseSpec, draw_block
from dessim.simulation import operate, run_mission, simulate
from policies import build_policy

DOC = ROOT / "docs" / "benchmarks.md"
REGION = "operations-cost"
M = 50
SPARES = 10
SEED = 7
REPLICATIONS = 40
QUICK_REPLICATIONS = 8
ROUNDS = 5
RATIO_TARGET = 2.0
REPLAN_TARGET = 0.020
NOISE = NoiseSpec(
    uav_speed=FactorDistribution("lognormal", 0.15),
    faults=FaultSpec(uav_failure=1e-3),
)


def _cpu(run: Any, count: int) -> float:
    started = time.process_time()
    for index in range(count):
        run(index)
    return (time.process_time() - started) / count


def measure(replications: int) -> dict[str, Any]:
    scenario, plan = mission(M)
    scenario = dataclasses.replace(
        scenario,
        uav=dataclasses.replace(scenario.uav, battery="endurance"),
        carrier=dataclasses.replace(scenario.carrier, uavs=M + SPARES),
    )
    block = draw_block(NOISE, np.random.default_rng(SEED), replications, M)
    open_rows = [dataclasses.replace(block.row(i), faults=None) for i in range(replications)]
    rows = [block.row(i) for i in range(replications)]
    model = mission_model(scenario, plan)
    guard, spare = build_policy("guard", {}, NOISE), build_policy("spare", {}, NOISE)
    runs = {
        "open_loop": lambda i: simulate(scenario, plan, open_rows[i]),
        "open_loop, recorded": lambda i: run_mission(model, open_rows[i], record=True),
        "guard": lambda i: operate(scenario, plan, rows[i], guard, noise=NOISE, record=False),
        "spare": lambda i: operate(scenario, plan, rows[i], spare, noise=NOISE, record=False),
    }
    seconds: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(ROUNDS):
        for name, run in runs.items():
            seconds[name].append(_cpu(run, replications))
    per = {name: statistics.median(values) for name, values in seconds.items()}
    events = {name: _events(run, min(replications, 8)) for name, run in runs.items()}
    # replan: time its decide calls that planned
    replan = build_policy("replan", {"planner": "tsp"}, NOISE)
    planned_seconds = 0.0
    decide = replan.decide

    def timed(decision: Any, state: Any) -> Any:
        nonlocal planned_seconds
        before, started = replan.replans, time.process_time()  # type: ignore[attr-defined]
        answer = decide(decision, state)
        if replan.replans > before:  # type: ignore[attr-defined]
            planned_seconds += time.process_time() - started
        return answer

    replan.decide = timed  # type: ignore[method-assign]
    for row in rows[: max(4, replications // 4)]:
        operate(scenario, plan, row, replan, noise=NOISE)
    count = replan.replans  # type: ignore[attr-defined]
    return {
        "per": per,
        "events": events,
        "replans": count,
        "per_replan": planned_seconds / max(count, 1),
    }


def _events(run: Any, count: int) -> float:
    """SimPy events (``Environment.step`` calls) per replication, the mean of ``count``."""
    import simpy

    step = simpy.Environment.step
    calls = 0

    def counted(env: simpy.Environment) -> None:
        nonlocal calls
        calls += 1
        step(env)

    simpy.Environment.step = counted  # type: ignore[method-assign]
    try:
        for index in range(count):
            run(index)
    finally:
        simpy.Environment.step = step  # type: ignore[method-assign]
    return calls / count


def section_text(config: Config) -> tuple[str, list[Goal]]:
    """The section's markdown (between its markers) and its goals."""
    result = measure(QUICK_REPLICATIONS if config.quick else REPLICATIONS)
    per, events = result["per"], result["events"]
    base = per["open_loop"]
    rows = [
        [name, seconds * 1e3, seconds / base, seconds / per["open_loop, recorded"], events[name]]
        for name, seconds in per.items()
    ]
    goals = [
        Goal(
            f"{name} replication ≤ {RATIO_TARGET:g}× open loop (m = 50)",
            f"≤ {RATIO_TARGET:g}×",
            f"{per[name] / base:.2f}×",
            per[name] / base <= RATIO_TARGET,
        )
        for name in ("guard", "spare")
    ]
    goals.append(
        Goal(
            "replan with tsp, per replan (m = 50)",
            f"≤ {REPLAN_TARGET * 1e3:g} ms",
            f"{result['per_replan'] * 1e3:.2f} ms",
            result["per_replan"] <= REPLAN_TARGET,
        )
    )
    headers = ["policy (m = 50)", "ms per replication", "× open loop", "× recorded", "SimPy events"]
    body = (
        (__doc__ or "").split("\n\n", 1)[1].strip()
        + "\n\n"
        + table(headers, rows)
        + f"\n\nreplan with tsp: {result['replans']} replans, "
        f"{result['per_replan'] * 1e3:.2f} ms each.\n\n"
        + "\n".join(
            f"- {goal.name}: {goal.target}; measured {goal.measured}: "
            + ("met" if goal.met else "**missed**")
            for goal in goals
        )
    )
    return body, goals


def run(config: Config) -> Section:
    """The section of ``make bench``, with its markers so this script can rewrite it alone."""
    started = time.perf_counter()
    body, goals = section_text(config)
    return Section(
        "Cost of reacting (policies)", marked(REGION, body), goals, time.perf_counter() - started
    )


def main(argv: list[str] | None = None) -> int:
    return section_script(
        (__doc__ or "").splitlines()[0], DOC, REGION, lambda: section_text(Config())[0], argv
    )


if __name__ == "__main__":
    sys.exit(main())
