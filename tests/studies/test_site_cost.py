"""studies.site_cost: a cell on a site paired with its twin without obstacles, from
summary.csv's numbers (configs/site_sweep.yaml's "What obstacles cost")."""

from __future__ import annotations

import dataclasses

import pandas as pd
import pytest

from dessim.noise import NoiseSpec
from dessim.scenario import load_scenario
from studies.site_cost import site_cost_finding, site_cost_table, twin_cells
from studies.spec import Cell
from tests.helpers import ROOT

SITE = ROOT / "data" / "scenarios" / "helsinki_centre.yaml"
OPEN = ROOT / "data" / "scenarios" / "helsinki_centre_open.yaml"


def cell(index: int, scenario: object, instance: str, range_: float) -> Cell:
    values = (("instance", instance), ("uav.range", range_))
    return Cell(index, values, scenario, NoiseSpec(), ({},))  # type: ignore[arg-type]


def test_pairs_each_site_cell_with_its_open_twin() -> None:
    site, plain = load_scenario(SITE), load_scenario(OPEN)
    wide = dataclasses.replace(site, uav=dataclasses.replace(site.uav, range=120.0))
    cells = [
        cell(0, site, "helsinki_centre", 80.0),
        cell(1, wide, "helsinki_centre", 120.0),
        cell(2, plain, "helsinki_centre_open", 80.0),
    ]
    # The 120 m cell has no open twin: only the 80 m one is paired.
    assert [(a.index, b.index) for a, b in twin_cells(cells)] == [(0, 2)]
    summary = pd.DataFrame(
        {
            "cell": [0, 0, 1, 2, 2],
            "planner": ["tsp", "refine", "tsp", "tsp", "refine"],
            "makespan_mean": [600.0, 300.0, 500.0, 200.0, 150.0],
            "carrier_distance_mean": [900.0, 450.0, 700.0, 300.0, 250.0],
        }
    )
    table = site_cost_table(summary, cells)
    assert table is not None
    assert table["planner"].tolist() == ["tsp", "refine"]
    assert table["makespan_ratio"].tolist() == pytest.approx([3.0, 2.0])
    assert table["distance_open"].tolist() == [300.0, 250.0]
    assert "2× to 3× the makespan" in site_cost_finding(table)
    assert site_cost_table(summary, cells[1:2]) is None
