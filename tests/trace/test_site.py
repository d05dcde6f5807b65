"""A mission on the shipped real site: its trace draws the buildings as prisms, the
carrier's legs around them and the flights, and the replay follows the polylines."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Polygon

from dessim.scenario import load_scenario
from dessim.trace import load_trace, render_trace
from dessim.trace.layout import mission_extent
from dessim.trace.schema import TOPIC_STATIC
from planners import make_plan
from tests.trace.traces import read_all, write

SITE = Path(__file__).resolve().parents[2] / "data" / "scenarios" / "helsinki_centre.yaml"


def test_trace_of_the_shipped_site(tmp_path: Path) -> None:
    scenario = load_scenario(SITE)
    plan = make_plan(scenario, "lee2016").plan
    path = tmp_path / "site.mcap"
    outcome = write(path, scenario, plan)
    assert outcome.success
    read = read_all(path)
    (_, _, static), *_ = read.messages[TOPIC_STATIC]
    entities = {entity.id: entity for entity in static.entities}
    prisms = entities["obstacles"].triangles
    assert len(prisms) == len(scenario.obstacles)
    assert all(len(prism.points) % 3 == 0 and len(prism.points) > 0 for prism in prisms)
    tops = [max(p.z for p in prism.points) for prism in prisms]
    assert tops == [o.height for o in scenario.obstacles]
    assert len(entities["paths"].lines) == len(plan.stops) + scenario.task_count
    # The replayed carrier never enters a building (its samples, eroded footprints).
    trace = load_trace(path)
    union = shapely.union_all([Polygon(o.polygon, o.holes) for o in scenario.obstacles])
    inside = shapely.contains_xy(
        union.buffer(-1e-3), trace.carrier_xy[:, 0], trace.carrier_xy[:, 1]
    )
    assert not np.any(inside)
    x0, y0, x1, y1 = mission_extent(scenario, plan)  # the layout frames the whole site
    corners = np.array([p for o in scenario.obstacles for p in o.polygon])
    assert x0 <= corners[:, 0].min() and y0 <= corners[:, 1].min()
    assert x1 >= corners[:, 0].max() and y1 >= corners[:, 1].max()
    picture = tmp_path / "site.png"
    render_trace(path, picture)
    assert picture.stat().st_size > 0
