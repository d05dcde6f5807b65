"""What obstacles cost in a study: each cell on a site against its twin without obstacles.

A study whose instances hold a scenario with obstacles and the same scenario with them
removed — the same mission, start, rates and tasks; obstacles, clearances, frame and
name aside — (configs/site_sweep.yaml: data/scenarios/helsinki_centre.yaml and
helsinki_centre_open.yaml) pairs each cell on the site with the cell of the open twin
at the same other swept values. For every such pair and planner the report gives both
mean makespans (s) and carrier distances (m) and their ratio: what driving around the
buildings, and flying around or over them, costs. Nothing is simulated here: the
numbers are those of summary.csv.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import pandas as pd

from dessim.display import format_number
from dessim.scenario import Scenario
from studies.instances import INSTANCE_AXIS
from studies.spec import Cell

#: The columns of the table, in order.
COLUMNS = (
    "planner",
    "site",
    "open",
    "values",
    "makespan_site",
    "makespan_open",
    "makespan_ratio",
    "distance_site",
    "distance_open",
)


def open_twin(scenario: Scenario) -> Scenario:
    """``scenario`` with its obstacles, clearances, frame and name removed: what a twin
    without obstacles equals."""
    return dataclasses.replace(
        scenario,
        name="",
        obstacles=(),
        frame=None,
        carrier=dataclasses.replace(scenario.carrier, clearance=0.0),
        uav=dataclasses.replace(scenario.uav, clearance=0.0),
    )


def twin_cells(cells: Sequence[Cell]) -> list[tuple[Cell, Cell]]:
    """(cell on a site with obstacles, its twin without them), in cell order."""

    def others(cell: Cell) -> tuple[object, ...]:
        return tuple(item for item in cell.values if item[0] != INSTANCE_AXIS)

    plain = [cell for cell in cells if not cell.scenario.obstacles]
    pairs = []
    for cell in cells:
        if not cell.scenario.obstacles:
            continue
        twin = open_twin(cell.scenario)
        match = next(
            (
                other
                for other in plain
                if others(other) == others(cell) and open_twin(other.scenario) == twin
            ),
            None,
        )
        if match is not None:
            pairs.append((cell, match))
    return pairs


def site_cost_table(summary: pd.DataFrame, cells: Sequence[Cell]) -> pd.DataFrame | None:
    """Per pair of :func:`twin_cells` and planner, the columns of :data:`COLUMNS`; None
    when the study has no such pair."""
    pairs = twin_cells(cells)
    if not pairs:
        return None
    indexed = summary.set_index(["cell", "planner"])
    rows = []
    for site, plain in pairs:
        values = ", ".join(f"{p}={v}" for p, v in site.values if p != INSTANCE_AXIS)
        for planner in summary.loc[summary["cell"] == site.index, "planner"]:
            if (plain.index, planner) not in indexed.index:
                continue
            with_, without = indexed.loc[(site.index, planner)], indexed.loc[(plain.index, planner)]
            rows.append(
                (
                    planner,
                    site.scenario.name,
                    plain.scenario.name,
                    values or "-",
                    float(with_["makespan_mean"]),
                    float(without["makespan_mean"]),
                    float(with_["makespan_mean"]) / float(without["makespan_mean"]),
                    float(with_["carrier_distance_mean"]),
                    float(without["carrier_distance_mean"]),
                )
            )
    return pd.DataFrame(rows, columns=list(COLUMNS)) if rows else None


def site_cost_finding(table: pd.DataFrame) -> str:
    """One line for the report's findings: the range of the makespan ratios."""
    low, high = float(table["makespan_ratio"].min()), float(table["makespan_ratio"].max())
    return (
        f"Obstacles cost {format_number(low)}× to {format_number(high)}× the makespan of the "
        f"same tasks with the obstacles removed ({len(table)} cell × planner pairs; "
        'see "What obstacles cost").'
    )


def site_cost_section(table: pd.DataFrame, markdown: str) -> list[str]:
    """The report's section; ``markdown`` is the table as the report renders tables."""
    return [
        "## What obstacles cost",
        "",
        "Each cell on a site with obstacles against the cell of the same tasks, start and "
        "rates with the obstacles (and clearances) removed, at the same other swept values: "
        "mean makespans (s), their ratio (site over open plane) and mean carrier distances "
        "(m), per planner.",
        "",
        markdown,
        "",
    ]
