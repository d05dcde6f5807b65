"""Obstacles and real sites: import, visibility graph, leg queries, planning, batch vs SimPy.

Measured on this machine, one run each: importing the Moscow map (``dessim.maps``:
pyosmium read and pyproj projection of all ~670 building areas; goal < 10 s); building
the carrier's visibility graph of the shipped Helsinki site (27 buildings) and of the
whole Queens map (299 buildings; the issue's goal for Moscow is < 5 s); the mean time of
a leg query once the graph is built (goal < 200 µs), over random pairs of free points of
the shipped site; planning the shipped site's 12 tasks with tsp and lee2016; and the
batch engine against the SimPy model on the same lee2016 plan with noise (goal ≥ 20×).
The table goes into docs/benchmarks.md between the ``site-speed`` markers.

Usage: ``python -m benchmarks.site_speed [--print]``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from benchmarks.common import ROOT, Config, Goal, Section, section_script, table

DOC = ROOT / "docs" / "benchmarks.md"
REGION = "site-speed"
MAPS = ROOT.parent / "shared" / "maps"
SITE = ROOT / "data" / "scenarios" / "helsinki_centre.yaml"


def measure(quick: bool = False) -> list[tuple[str, float, str, bool | None]]:
    """(what, measured value, goal, met) rows; None: no goal."""
    from dessim.batch import evaluate_block
    from dessim.maps import build_site, read_osm
    from dessim.noise import FactorDistribution, NoiseSpec, draw_block
    from dessim.obstacles import carrier_field
    from dessim.scenario import load_scenario
    from dessim.simulation import simulate
    from dessim.site import ObstacleSite
    from planners import make_plan

    rows: list[tuple[str, float, str, bool | None]] = []
    if (MAPS / "moscow.osm").exists():
        started = time.perf_counter()
        moscow = build_site(read_osm(MAPS / "moscow.osm"), "moscow.osm")
        seconds = time.perf_counter() - started
        rows.append(
            (
                f"import moscow.osm ({moscow.counts['buildings']} areas), s",
                seconds,
                "< 10 s",
                seconds < 10,
            )
        )
    scenario = load_scenario(SITE)
    started = time.perf_counter()
    field = carrier_field(scenario.obstacles, scenario.carrier.clearance)
    _ = field.visible
    seconds = time.perf_counter() - started
    rows.append(
        (f"visibility graph, shipped site ({len(field.nodes)} corners), s", seconds, "", None)
    )
    if not quick and (MAPS / "buildings.osm").exists():
        queens = build_site(read_osm(MAPS / "buildings.osm"), "buildings.osm")
        started = time.perf_counter()
        big = carrier_field(queens.obstacles, 1.0)
        _ = big.visible
        seconds = time.perf_counter() - started
        rows.append(
            (
                f"visibility graph, all of Queens ({len(big.nodes)} corners), s",
                seconds,
                "< 5 s",
                seconds < 5,
            )
        )
    site = ObstacleSite(scenario)
    _ = site.carrier_free.visible
    rng = np.random.default_rng(1)
    points = []
    while len(points) < (40 if quick else 400):
        x, y = rng.uniform(-150, 150, 2)
        if site.stop_problem((float(x), float(y))) is None:
            points.append((float(x), float(y)))
    started = time.perf_counter()
    pairs = list(zip(points[::2], points[1::2], strict=True))
    for a, b in pairs:
        site.carrier_path(a, b, 0.0)
    micro = (time.perf_counter() - started) / len(pairs) * 1e6
    rows.append(("leg query on the shipped site, µs (mean)", micro, "< 200 µs", micro < 200))
    for planner in ("tsp", "lee2016"):
        started = time.perf_counter()
        result = make_plan(scenario, planner)
        seconds = time.perf_counter() - started
        rows.append(
            (f"plan the shipped site's 12 tasks with {planner}, s", seconds, "< 5 s", seconds < 5)
        )
    plan = result.plan
    dist = FactorDistribution("truncnorm", 0.1)
    noise = NoiseSpec(carrier_speed=dist, uav_speed=dist)
    count = 200 if quick else 2000
    block = draw_block(noise, np.random.default_rng(2), count, scenario.task_count)
    evaluate_block(scenario, plan, block)  # warm the mission model
    started = time.perf_counter()
    evaluate_block(scenario, plan, block)
    batch = time.perf_counter() - started
    started = time.perf_counter()
    for row in range(count // 10):
        simulate(scenario, plan, block.row(row))
    simpy = (time.perf_counter() - started) * 10
    ratio = simpy / batch
    rows.append(
        ("batch engine vs SimPy on the shipped site (lee2016 plan), ×", ratio, "≥ 20×", ratio >= 20)
    )
    return rows


def _table(rows: list[tuple[str, float, str, bool | None]]) -> str:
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
        f"<!-- {REGION}:begin -->\n{_table(rows)}\n<!-- {REGION}:end -->",
        goals=goals,
    )


def main(argv: list[str] | None = None) -> int:
    return section_script(__doc__.splitlines()[0], DOC, REGION, section_text, argv)


if __name__ == "__main__":
    sys.exit(main())
