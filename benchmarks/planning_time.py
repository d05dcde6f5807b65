"""Planning time (s) against the number of tasks m, per planner, with the fitted growth exponent.

Two parts. First, every planner on seeded random scenarios at constant density:
m tasks in a square of side 10·sqrt(m) m (100 m at m = 100, as the default
generator; 1 km at m = 10,000), heights up to 30 m, the Fig. 7 rates; the time is
the planner's own ``planning_seconds`` as :func:`planners.make_plan` measures it.
A planner is skipped at a size where its measured growth predicts more than
:data:`SKIP_SECONDS`; every run is also stopped at :data:`TIMEOUT`.

Second, issue 13 goal 1 ("planning at any density"): ``lee2016``, ``tsp`` and
``refine`` with a fixed ``max_iterations`` (:data:`REFINE_ITERATIONS`) at m = 1,000,
3,000 and 10,000 in each of the field shapes of :func:`field_scenario` — a dense
100 m field; 10·√m, 20·√m and 40·√m squares; Gaussian blobs; a road (a line of
tasks) — heights up to 10 m and a 15 m range. The time there is the CPU time of the
whole ``make_plan`` (one core's work; other load on the shared machine does not
inflate it), measured in a forked child stopped after :data:`FIELD_TIMEOUT`.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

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
#: The constant-density table's own check (kept from the architecture issue): lee2016 and
#: tsp at m = 10,000 in under 10 s, growing ≤ about m^1.3 (1k → 10k).
GOAL_PLANNERS = ("lee2016", "tsp")
GOAL_SECONDS = 10.0
GOAL_EXPONENT = 1.3
#: Issue 13 goal 1: these planners at m = 10,000 in every field, CPU s, growth from 1k.
FIELD_PLANNERS = ("lee2016", "tsp", "refine")
FIELD_SHAPES = ("dense", "square10", "square20", "square40", "blobs", "road")
FIELD_SIZES = (1_000, 3_000, 10_000)
QUICK_FIELD_SIZES = (300, 1_000)
FIELD_GOAL_SECONDS = 5.0
FIELD_GOAL_EXPONENT = 1.2
FIELD_TIMEOUT = 120.0
#: refine's move attempts in the field table (a fixed count: a time limit would be the time).
REFINE_ITERATIONS = 20
FIELD_HEIGHT = 10.0
FIELD_RANGE = 15.0
#: Blobs: one per this many tasks, standard deviation (m), in a 20·√m square.
BLOB_TASKS = 100
BLOB_SIGMA = 15.0
#: Road: tasks every this many metres on average along a 10 m wide strip.
ROAD_SPACING = 5.0
ROAD_WIDTH = 10.0


def scenario_of(m: int, dense: bool = False) -> Scenario:
    """The benchmark scenario of m tasks (``dense``: the default 100 m field instead)."""
    size = 100.0 if dense else 10.0 * math.sqrt(m)
    return random_scenario(m, SEED, size=size)


def field_scenario(shape: str, m: int, seed: int = SEED) -> Scenario:
    """m tasks in one of :data:`FIELD_SHAPES` (heights up to 10 m, range 15 m, Fig. 7 rates,
    start at the origin): ``dense`` a 100 m square; ``squareK`` a K·√m square; ``blobs``
    Gaussian blobs (σ = 15 m, one per 100 tasks) in a 20·√m square; ``road`` a 10 m wide
    strip of length 5·m m."""
    base = random_scenario(m, seed, size=100.0, height=FIELD_HEIGHT, range_=FIELD_RANGE)
    if shape == "dense":
        return dataclasses.replace(base, name=f"dense-m{m}")
    if shape.startswith("square"):
        side = float(shape.removeprefix("square")) * math.sqrt(m)
        scenario = random_scenario(m, seed, size=side, height=FIELD_HEIGHT, range_=FIELD_RANGE)
        return dataclasses.replace(scenario, name=f"{shape}-m{m}")
    rng = np.random.default_rng([seed, m])
    if shape == "blobs":
        side = 20.0 * math.sqrt(m)
        count = max(1, m // BLOB_TASKS)
        centres = rng.uniform(0.0, side, size=(count, 2))
        xy = centres[rng.integers(0, count, size=m)] + rng.normal(0.0, BLOB_SIGMA, size=(m, 2))
    elif shape == "road":
        along = np.sort(rng.uniform(0.0, ROAD_SPACING * m, size=m))
        xy = np.column_stack([along, rng.uniform(-ROAD_WIDTH / 2, ROAD_WIDTH / 2, size=m)])
    else:
        raise ValueError(f"unknown field shape {shape!r}")
    z = rng.uniform(0.0, FIELD_HEIGHT, size=m)
    tasks = tuple((float(x), float(y), float(h)) for (x, y), h in zip(xy, z, strict=True))
    return dataclasses.replace(base, name=f"{shape}-m{m}", tasks=tasks)


def _field_cpu(shape: str, m: int, name: str) -> tuple[float, int]:
    """CPU seconds of the whole ``make_plan`` (scenario built outside the clock), stops."""
    scenario = field_scenario(shape, m)
    params = {"max_iterations": REFINE_ITERATIONS} if name == "refine" else {}
    started = time.process_time()
    result = make_plan(scenario, name, params)
    return time.process_time() - started, len(result.plan.stops)


def field_part(config: Config) -> tuple[str, list[Goal]]:
    """The per-field table and the goal rows of issue 13 goal 1."""
    sizes = QUICK_FIELD_SIZES if config.quick else FIELD_SIZES
    timeout = 30.0 if config.quick else FIELD_TIMEOUT
    names = [n for n in FIELD_PLANNERS if n in registry()]
    measured: dict[tuple[str, str], dict[int, float]] = {}
    notes: list[str] = []
    rows: list[list[object]] = []
    for name in names:
        for shape in FIELD_SHAPES:
            done: dict[int, float] = {}
            row: list[object] = [name, shape]
            for m in sizes:
                if len(done) < len([s for s in sizes if s < m]):
                    row.append("–")  # failed at a smaller size
                    continue
                outcome = guarded(_field_cpu, (shape, m, name), timeout)
                if outcome.value is None:
                    notes.append(f"`{name}` on `{shape}` at m = {m:,}: {outcome.error}")
                    row.append("–")
                    continue
                seconds, stops = outcome.value
                done[m] = seconds
                row.append(f"{fmt(seconds)} ({stops:,} st.)")
            pair = [m for m in (sizes[0], sizes[-1]) if m in done]
            k = growth_exponent(pair, [done[m] for m in pair]) if len(pair) == 2 else math.nan
            row.append(k)
            rows.append(row)
            measured[name, shape] = done
    goals: list[Goal] = []
    if not config.quick:
        top, low = sizes[-1], sizes[0]
        for name in names:
            worst_time, worst_shape, worst_k, worst_k_shape = 0.0, "", -math.inf, ""
            missing = []
            for shape in FIELD_SHAPES:
                done = measured[name, shape]
                if top not in done:
                    missing.append(shape)
                    continue
                if done[top] > worst_time:
                    worst_time, worst_shape = done[top], shape
                if low in done:
                    k = growth_exponent([low, top], [done[low], done[top]])
                    if k > worst_k:
                        worst_k, worst_k_shape = k, shape
            shortfalls = []
            if missing:
                shortfalls.append(f"not measured at m = {top:,} in {', '.join(missing)}")
            if worst_time >= FIELD_GOAL_SECONDS:
                shortfalls.append(
                    f"{worst_time / FIELD_GOAL_SECONDS:.1f}× the {FIELD_GOAL_SECONDS:g} s "
                    f"({worst_shape})"
                )
            if worst_k > FIELD_GOAL_EXPONENT + 0.05:
                shortfalls.append(f"exponent {worst_k:.2f} ({worst_k_shape})")
            label = f"`{name}`" + (
                f" (max_iterations = {REFINE_ITERATIONS})" if name == "refine" else ""
            )
            goals.append(
                Goal(
                    f"{label} plans 10,000 tasks at any density",
                    f"< {FIELD_GOAL_SECONDS:g} s CPU at m = {top:,} in all "
                    f"{len(FIELD_SHAPES)} fields, ≤ ~m^{FIELD_GOAL_EXPONENT} from {low:,}",
                    (
                        f"worst {fmt(worst_time)} s ({worst_shape}), worst growth "
                        f"m^{worst_k:.2f} ({worst_k_shape})"
                        if worst_shape
                        else "not measured"
                    ),
                    not shortfalls,
                    "missed: " + "; ".join(shortfalls) if shortfalls else "",
                )
            )
    body = [
        f"CPU seconds of the whole `make_plan` (one core) and the number of stops, in six "
        f"field shapes (heights up to {FIELD_HEIGHT:g} m, range {FIELD_RANGE:g} m, Fig. 7 "
        "rates): `dense` a 100 m square; `squareK` a K·√m square; `blobs` Gaussian blobs "
        f"(σ = {BLOB_SIGMA:g} m, one per {BLOB_TASKS} tasks) in a 20·√m square; `road` a "
        f"{ROAD_WIDTH:g} m wide strip {ROAD_SPACING:g}·m m long. `refine` runs with "
        f"`max_iterations = {REFINE_ITERATIONS}`. k: the growth exponent from the smallest "
        "to the largest size.",
        "",
        table(["planner", "field", *[f"m = {m:,}" for m in sizes], "k"], rows),
    ]
    if notes:
        body += ["", *[f"- {line}" for line in notes]]
    return "\n".join(body), goals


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
    field_body, field_goals = field_part(config)
    parts += ["", "### Planning at any density (issue 13 goal 1)", "", field_body]
    return Section("Planning time", "\n".join(parts), goals + field_goals)
