"""Obstacles and real sites: import, visibility graph, leg queries, planning, batch vs SimPy.

Measured on this machine, one run each, on the Moscow map of ``../shared/maps/`` (the
issue's site of about 600 buildings):

- importing it (``dessim.maps``: pyosmium read and pyproj projection of every building
  area; goal < 10 s);
- building the carrier's visibility graph of the whole map from its obstacles (carrier
  clearance 1 m, as the importer sets it: the grown union, its convex corners and the
  corner-to-corner graph; goal < 5 s), and, without a goal, that of all of Queens;
- the mean time of a leg query once the graph is built (goal < 200 µs), over distinct
  random pairs of free points with random headings, none asked twice in a round (the
  fastest of three rounds counts, each with the site's caches of paths and moves
  emptied first): pairs at most
  160 m apart (twice the UAV range: the legs between neighbouring stops that planners
  ask for) and pairs anywhere on the map (kilometres apart, many corners);
- planning 100 random reachable rooftop tasks on the map (``dessim.maps.scenario_data``,
  seed 0, range 80 m, one UAV per task) with tsp and lee2016 (goal < 5 s) and refine
  (goal < 30 s). Each planner gets a fresh site whose graph is built first (timed as the
  graph row above); the planning time counts every path and flight the planner asks for;
- the batch engine against the SimPy model on that scenario's lee2016 plan with noise
  on both speeds (goal ≥ 20×).

Leg queries and planning are judged on the smaller of wall and CPU time (the suite's
load-robust measure); the rest is wall time.

The table goes into docs/benchmarks.md between the ``site-speed`` markers.

Usage: ``python -m benchmarks.site_speed [--print]``.
"""

from __future__ import annotations

import contextlib
import math
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.common import ROOT, Config, Goal, Section, marked, section_script, table

DOC = ROOT / "docs" / "benchmarks.md"
REGION = "site-speed"
MAPS = ROOT.parent / "shared" / "maps"
#: The planning scenario: tasks, their seed and the UAV range (m).
TASKS, SEED, RANGE = 100, 0, 80.0
#: The near leg queries' largest distance (m): twice the UAV range.
NEAR = 2.0 * RANGE
#: Rounds of the leg queries (the fastest counts).
ROUNDS = 3

Row = tuple[str, float, str, bool | None]


def moscow_scenario(site: Any) -> Any:
    """The 100-task scenario on the imported Moscow site (one UAV per task)."""
    import yaml

    from dessim.maps import scenario_data
    from dessim.scenario import parse_scenario_text

    data = scenario_data(site, "moscow", TASKS, SEED, RANGE)
    data["carrier"]["uavs"] = TASKS
    return parse_scenario_text(yaml.safe_dump(data, sort_keys=False), "moscow.yaml")


def free_pairs(
    site: Any, count: int, rng: np.random.Generator, within: float | None
) -> list[tuple[tuple[float, float], tuple[float, float], float]]:
    """``count`` distinct (start, end, heading) with both points where the carrier can
    stop; ``within``: at most that many metres apart, else anywhere on the map."""
    low, high = site.carrier_free.nodes.min(axis=0), site.carrier_free.nodes.max(axis=0)
    pairs: list[tuple[tuple[float, float], tuple[float, float], float]] = []
    seen: set[tuple[tuple[float, float], tuple[float, float], float]] = set()
    while len(pairs) < count:
        a = (float(rng.uniform(low[0], high[0])), float(rng.uniform(low[1], high[1])))
        if within is None:
            b = (float(rng.uniform(low[0], high[0])), float(rng.uniform(low[1], high[1])))
        else:
            r, angle = within * math.sqrt(rng.uniform()), rng.uniform(0.0, math.tau)
            b = (a[0] + float(r * math.cos(angle)), a[1] + float(r * math.sin(angle)))
        heading = float(rng.uniform(-math.pi, math.pi))
        if (a, b, heading) in seen or a == b:
            continue
        if site.stop_problem(a) is None and site.stop_problem(b) is None:
            seen.add((a, b, heading))
            pairs.append((a, b, heading))
    return pairs


def timed(work: Callable[[], Any]) -> tuple[float, Any]:
    """(seconds, result) of ``work``: the smaller of its wall time and its CPU time (the
    suite's load-robust measure: a descheduled process does not charge its wait)."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = work()
    return min(time.perf_counter() - wall, time.process_time() - cpu), result


def leg_query_micros(site: Any, pairs: list[Any]) -> float:
    """Mean µs of :meth:`dessim.site.ObstacleSite.carrier_path` over distinct pairs (an
    unreachable pair counts its time too): the fastest of :data:`ROUNDS` rounds, each
    with every cache of paths and moves emptied first, so every query is a first one."""

    def queries() -> None:
        for a, b, heading in pairs:
            with contextlib.suppress(ValueError):
                site.carrier_path(a, b, heading)

    best = math.inf
    for _ in range(ROUNDS):
        site._legs.clear()
        site.carrier_free._move_cache.clear()
        seconds, _ = timed(queries)
        best = min(best, seconds)
    return best / len(pairs) * 1e6


def fresh_site(scenario: Any) -> Any:
    """A new :class:`dessim.site.ObstacleSite` for ``scenario`` (no cached path), its
    graph built, installed as the scenario's site."""
    from dessim import site as sites
    from dessim.obstacles import forget_fields

    sites._SITES.clear()
    forget_fields()
    built = sites.site_of(scenario)
    _ = built.carrier_free.adjacency
    return built


def measure(quick: bool = False) -> list[Row]:
    """(what, measured value, goal, met) rows; None: no goal."""
    from dessim.batch import evaluate_block
    from dessim.maps import build_site, read_osm
    from dessim.noise import FactorDistribution, NoiseSpec, draw_block
    from dessim.obstacles import carrier_field, forget_fields
    from dessim.simulation import simulate
    from planners import make_plan

    rows: list[Row] = []
    if not (MAPS / "moscow.osm").exists():
        return [("../shared/maps/moscow.osm is not here: nothing measured", math.nan, "", None)]
    started = time.perf_counter()
    moscow = build_site(read_osm(MAPS / "moscow.osm"), "moscow.osm")
    seconds = time.perf_counter() - started
    areas = moscow.counts["buildings"]
    rows.append((f"import moscow.osm ({areas} areas), s", seconds, "< 10 s", seconds < 10))
    forget_fields()
    started = time.perf_counter()
    field = carrier_field(moscow.obstacles, 1.0)
    _ = field.adjacency
    seconds = time.perf_counter() - started
    what = f"carrier visibility graph of the Moscow map ({len(field.nodes)} corners), s"
    rows.append((what, seconds, "< 5 s", seconds < 5))
    if not quick and (MAPS / "buildings.osm").exists():
        queens = build_site(read_osm(MAPS / "buildings.osm"), "buildings.osm")
        started = time.perf_counter()
        big = carrier_field(queens.obstacles, 1.0)
        _ = big.adjacency
        seconds = time.perf_counter() - started
        what = f"carrier visibility graph of all of Queens ({len(big.nodes)} corners), s"
        rows.append((what, seconds, "", None))

    started = time.perf_counter()
    scenario = moscow_scenario(moscow)
    seconds = time.perf_counter() - started
    rows.append((f"draw and validate {TASKS} reachable rooftop tasks on it, s", seconds, "", None))
    site = fresh_site(scenario)
    rng = np.random.default_rng(1)
    for within, count, label in (
        (NEAR, 200 if quick else 2000, f"≤ {NEAR:g} m apart"),
        (None, 20 if quick else 200, "anywhere on the map"),
    ):
        micros = leg_query_micros(site, free_pairs(site, count, rng, within))
        what = f"leg query on the Moscow map, {count} distinct free pairs {label}, µs (mean)"
        rows.append((what, micros, "< 200 µs", micros < 200))

    plans = {}
    for planner, limit in (("tsp", 5.0), ("lee2016", 5.0), ("refine", 30.0)):
        if quick and planner == "refine":
            continue
        fresh_site(scenario)
        seconds, result = timed(lambda name=planner: make_plan(scenario, name))
        plans[planner] = result.plan
        what = f"plan {TASKS} tasks on the Moscow map with {planner}, s"
        rows.append((what, seconds, f"< {limit:g} s", seconds < limit))

    plan = plans["lee2016"]
    dist = FactorDistribution("truncnorm", 0.1)
    noise = NoiseSpec(carrier_speed=dist, uav_speed=dist)
    count = 100 if quick else 1000
    block = draw_block(noise, np.random.default_rng(2), count, scenario.task_count)
    evaluate_block(scenario, plan, block)  # warm the mission model
    started = time.perf_counter()
    evaluate_block(scenario, plan, block)
    batch = time.perf_counter() - started
    sample = count // 10
    started = time.perf_counter()
    for row in range(sample):
        simulate(scenario, plan, block.row(row))
    simpy = (time.perf_counter() - started) * count / sample
    ratio = simpy / batch
    what = f"batch engine vs SimPy, {TASKS}-task Moscow lee2016 plan with noise, ×"
    rows.append((what, ratio, "≥ 20×", ratio >= 20))
    return rows


def _table(rows: list[Row]) -> str:
    body = [
        [what, value, goal or "-", "-" if met is None else ("met" if met else "**missed**")]
        for what, value, goal, met in rows
    ]
    return table(["measurement", "value", "goal", ""], body)


def section_text() -> str:
    return _table(measure())


def run(config: Config) -> Section:
    rows = measure(config.quick)
    goals = [
        Goal(what, goal, f"{value:.4g}", bool(met))
        for what, value, goal, met in rows
        if met is not None
    ]
    return Section(
        "Obstacles and real sites",
        marked(REGION, _table(rows)),
        goals=goals,
    )


def main(argv: list[str] | None = None) -> int:
    return section_script(__doc__.splitlines()[0], DOC, REGION, section_text, argv)


if __name__ == "__main__":
    sys.exit(main())
