"""``dessim import osm|geojson``: the three real maps of ../shared/maps/, read in place,
and one-line refusals of bad maps. Map data © OpenStreetMap contributors (ODbL 1.0)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dessim.cli import main
from dessim.scenario import load_scenario
from tests.helpers import assert_refused

MAPS = Path(__file__).resolve().parents[2].parent / "shared" / "maps"
needs_maps = pytest.mark.skipif(not MAPS.is_dir(), reason="../shared/maps/ is not here")


@needs_maps
@pytest.mark.parametrize(
    ("name", "buildings"),
    [("moscow.osm", 4), ("Helsinki.osm.pbf", 27), ("buildings.osm", 184)],
)
def test_imports_each_map_in_place(
    name: str, buildings: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "site.yaml"
    argv = ["import", "osm", str(MAPS / name), "-o", str(out), "--within", "150", "--tasks", "3"]
    assert main(argv) == 0
    assert f"{buildings} buildings" in capsys.readouterr().err
    text = out.read_text(encoding="utf-8")
    assert "© OpenStreetMap contributors" in text
    scenario = load_scenario(out)
    assert len(scenario.obstacles) >= buildings and scenario.task_count == 3
    assert scenario.frame is not None and "+proj=aeqd" in scenario.frame.crs
    assert all(o.height > 0 for o in scenario.obstacles)


@needs_maps
def test_height_override_and_bad_maps(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "site.yaml"
    moscow = str(MAPS / "moscow.osm")
    base = ["import", "osm", moscow, "-o", str(out), "--tasks", "2"]
    assert main([*base, "--within", "150", "--height", "7"]) == 0
    assert {o.height for o in load_scenario(out).obstacles} == {7.0}
    capsys.readouterr()
    assert_refused(main([*base, "--origin", "10,10"]), capsys.readouterr().err, "origin", "outside")
    assert_refused(
        main([*base, "--bbox", "0,0,1,1"]), capsys.readouterr().err, "no building inside"
    )
    truncated = tmp_path / "cut.osm"
    truncated.write_bytes((MAPS / "moscow.osm").read_bytes()[:5000])
    status = main(["import", "osm", str(truncated), "-o", str(out)])
    assert_refused(status, capsys.readouterr().err, "cut.osm")
    assert_refused(main([*base, "--origin", "55.81"]), capsys.readouterr().err, "--origin")


def test_geojson_footprints(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ring = [[24.9400, 60.1700], [24.9402, 60.1700], [24.9402, 60.1701], [24.9400, 60.1701]]
    other = [[24.9410, 60.1705], [24.9412, 60.1705], [24.9412, 60.1706], [24.9410, 60.1706]]
    features = [
        {
            "type": "Feature",
            "properties": {"height": 12},
            "geometry": {"type": "Polygon", "coordinates": [[*ring, ring[0]]]},
        },
        {
            "type": "Feature",
            "properties": {},
            "geometry": {"type": "Polygon", "coordinates": [[*other, other[0]]]},
        },
    ]
    source = tmp_path / "blocks.geojson"
    source.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    out = tmp_path / "site.yaml"
    assert (
        main(["import", "geojson", str(source), "-o", str(out), "--tasks", "2", "--range", "200"])
        == 0
    )
    heights = sorted(o.height for o in load_scenario(out).obstacles)
    assert heights == [10.0, 12.0]  # the default height, and the property
    capsys.readouterr()
    source.write_text("{not json")
    assert_refused(
        main(["import", "geojson", str(source), "-o", str(out)]),
        capsys.readouterr().err,
        "blocks.geojson",
        "GeoJSON",
    )


def test_a_footprint_that_cannot_be_repaired_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Three points on one parallel, 22 m long: no area left at millimetre precision.
    ring = [[24.9400, 60.1700], [24.9402, 60.1700], [24.9402, 60.1701], [24.9400, 60.1701]]
    flat = [[24.9410, 60.1705], [24.9412, 60.1705], [24.9414, 60.1705]]
    features = [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [r]}}
        for r in ([*ring, ring[0]], [*flat, flat[0]])
    ]
    source = tmp_path / "blocks.geojson"
    source.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    status = main(["import", "geojson", str(source), "-o", str(tmp_path / "site.yaml")])
    assert_refused(
        status, capsys.readouterr().err, "blocks.geojson", "features[1]", "cannot be repaired"
    )
