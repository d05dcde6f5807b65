"""Planning time (s) against the number of tasks m, per planner, with the fitted growth exponent.

Scenarios are seeded random ones at constant density: m tasks in a square of
side 10·sqrt(m) m (100 m at m = 100, as the default generator; 1 km at m =
10,000), heights up to 30 m, the Fig. 7 rates. The time is the planner's own
``planning_seconds`` as :func:`planners.make_plan` measures it (one core).
A planner is skipped at a size where its measured growth predicts more than
:data:`SKIP_SECONDS`; every run is also stopped at :data:`TIMEOUT`.
"""

from __future__ import annotations

import dataclasses
import math
import time

from benchmarks.common import Config, Goal, Guarded, Section, fmt, growth_exponent, guarded, table
from dessim.generate import random_scenario
from dessim.scenario import Scenario
from planners import make_plan, registry

SIZES = (10, 100, 1_000, 10_000)
QUICK_SIZES = (10, 100, 300)
SEED = 7
SKIP_SECONDS = 60.0
#: Growth assumed for the first prediction, from one measured size only.
ONE_POINT_EXPONENT = 1.5
TIMEOUT = 120.0
#: The goal: lee2016 and tsp plan 10,000 tasks in under 10 s, growing ≤ about m^1.3 (1k → 10k).
GOAL_PLANNERS = ("lee2016", "tsp")
GOAL_SECONDS = 10.0
GOAL_EXPONENT = 1.3


def scenario_of(m: int, dense: bool = False) -> Scenario:
    """The benchmark scenario of m tasks (``dense``: the default 100 m field instead)."""
    size = 100.0 if dense else 10.0 * math.sqrt(m)
    return random_scenario(m, SEED, size=size)


def time_limited(names: list[str]) -> list[tuple[str, float]]:
    """Planners with a ``time_limit`` parameter and its default (seconds)."""
    planners = registry()
    found = []
    for name in names:
        for param in dataclasses.fields(planners[name].Params):
            if param.name == "time_limit" and isinstance(param.default, int | float):
                found.append((name, float(param.default)))
    return found


def _plan_seconds(scenario: Scenario, name: str, repeat: int) -> tuple[float, float, int]:
    """Best planner wall seconds, best CPU seconds of the whole ``make_plan``, stops."""
    best_planning, best_cpu, stops = math.inf, math.inf, 0
    for _ in range(repeat):
        started = time.process_time()
        result = make_plan(scenario, name)
        plan = result.plan
        best_cpu = min(best_cpu, time.process_time() - started)
        best_planning = min(best_planning, float(result.stats["planning_seconds"]))
        stops = len(plan.stops)
    return best_planning, best_cpu, stops


def run(config: Config) -> Section:
    names = list(registry())
    sizes = QUICK_SIZES if config.quick else SIZES
    timeout = 20.0 if config.quick else TIMEOUT
    measured: dict[str, dict[int, tuple[float, float, int]]] = {name: {} for name in names}
    reasons: dict[tuple[str, int], str] = {}
    for name in names:
        for m in sizes:
            done = measured[name]
            if done:
                last = max(done)
                if len(done) >= 2:
                    previous = sorted(done)[-2]
                    k = growth_exponent([previous, last], [done[previous][0], done[last][0]])
                    k = max(k, 1.0)
                else:
                    k = ONE_POINT_EXPONENT
                predicted = done[last][0] * (m / last) ** k
                # The goal planners are always measured (the timeout still guards them).
                if predicted > SKIP_SECONDS and name not in GOAL_PLANNERS:
                    reasons[name, m] = (
                        f"skipped: m^{k:.2f} growth from m = {last:,} predicts {predicted:.0f} s "
                        f"> {SKIP_SECONDS:g} s"
                    )
                    break
            elif m != sizes[0]:
                break  # failed at every smaller size
            repeat = 3 if m <= 100 else 1
            result: Guarded = guarded(_plan_seconds, (scenario_of(m), name, repeat), timeout)
            if result.value is None:
                reasons[name, m] = result.error or "failed"
                break
            done[m] = result.value

    rows: list[list[object]] = []
    goals: list[Goal] = []
    for name in names:
        done = measured[name]
        row: list[object] = [name]
        for m in sizes:
            row.append(f"{fmt(done[m][0])} ({done[m][2]} st.)" if m in done else "–")
        fitted = sorted(done)
        overall = growth_exponent(fitted, [done[m][0] for m in fitted])
        top = [m for m in (1_000, 10_000) if m in done]
        local = growth_exponent(top, [done[m][0] for m in top]) if len(top) == 2 else math.nan
        row += [overall, local]
        rows.append(row)
        if name in GOAL_PLANNERS and not config.quick:
            at_top = done.get(10_000)
            measured_text = (
                f"{at_top[0]:.2f} s at m = 10,000 (CPU {at_top[1]:.2f} s for all of make_plan), "
                f"m^{local:.2f} from 1k to 10k"
                if at_top
                else reasons.get((name, 10_000), "not measured at m = 10,000")
            )
            met = (
                at_top is not None
                and min(at_top[0], at_top[1]) < GOAL_SECONDS
                and math.isfinite(local)
                and local <= GOAL_EXPONENT + 0.05
            )
            shortfalls = []
            if at_top is not None and min(at_top[0], at_top[1]) >= GOAL_SECONDS:
                shortfalls.append(f"{at_top[0] / GOAL_SECONDS:.1f}× the {GOAL_SECONDS:g} s")
            if math.isfinite(local) and local > GOAL_EXPONENT + 0.05:
                shortfalls.append(f"exponent {local:.2f} above {GOAL_EXPONENT}")
            goals.append(
                Goal(
                    f"`{name}` plans 10,000 tasks fast",
                    f"< {GOAL_SECONDS:g} s at m = 10,000, ≤ ~m^{GOAL_EXPONENT} from 1k to 10k",
                    measured_text,
                    met,
                    "missed by " + " and ".join(shortfalls) if shortfalls else "",
                )
            )
    for name in GOAL_PLANNERS:
        if name not in names and not config.quick:
            goals.append(
                Goal(
                    f"`{name}` plans 10,000 tasks fast",
                    f"< {GOAL_SECONDS:g} s at m = 10,000",
                    "not registered in this checkout",
                    False,
                )
            )

    dense_rows: list[list[object]] = []
    if not config.quick:
        for name in names:
            if 10_000 not in measured[name]:
                continue
            result = guarded(_plan_seconds, (scenario_of(10_000, dense=True), name, 1), timeout)
            if result.value is not None:
                dense_rows.append([name, result.value[0], result.value[2]])
            else:
                dense_rows.append([name, result.error, None])

    parts = [
        "Planner seconds (best of 3 up to m = 100, one run above; the planner's own "
        "`planning_seconds`) and the number of stops, on seeded random scenarios at constant "
        "density (m tasks in a square of side 10·√m m: 100 m at m = 100, 1 km at m = 10,000). "
        "Growth exponent k of time ∝ m^k: least squares over all measured sizes, and from "
        "m = 1,000 to 10,000. The 10 s goal is judged on the smaller of the planner's wall "
        "time and the CPU time of the whole `make_plan` (one core's work, which other load on "
        "the shared machine does not inflate).",
        "",
        table(
            ["planner", *[f"m = {m:,}" for m in sizes], "k (all)", "k (1k→10k)"],
            rows,
        ),
    ]
    if reasons:
        parts += ["", *[f"- `{name}` at m = {m:,}: {why}" for (name, m), why in reasons.items()]]
    limited = time_limited(names)
    if limited:
        parts += [
            "",
            "Time-limited planners (their time is mostly the limit, not a growth measure): "
            + ", ".join(f"`{name}` (`time_limit` = {limit:g} s)" for name, limit in limited)
            + ".",
        ]
    if dense_rows:
        parts += [
            "",
            "The same 10,000 tasks packed into the default 100 m field (about 1 task per m²; "
            "one stop then reaches hundreds of tasks):",
            "",
            table(["planner", "seconds", "stops"], dense_rows),
        ]
    return Section("Planning time", "\n".join(parts), goals)
