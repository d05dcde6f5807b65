"""``dessim import cetsp --overlap F --flat --preset cetsp`` on the shipped instances."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from dessim.cli import main
from dessim.importers import import_scenario, read_cetsp
from dessim.scenario import load_scenario
from tests.helpers import ROOT

INSTANCES = ROOT.parent / "shared" / "instances"
needs_instances = pytest.mark.skipif(
    not INSTANCES.is_dir(), reason=f"public instances not found at {INSTANCES}"
)


@needs_instances
def test_overlap_scales_the_radius_and_flat_drops_heights() -> None:
    path = INSTANCES / "cetsp_rnd" / "team1_100.txt"
    plain = read_cetsp(path)  # heights above the radius: importable only flattened
    scaled, comment = import_scenario("cetsp", path, overlap=1.5, flat=True)
    assert plain.range is not None
    assert scaled.uav.range == pytest.approx(plain.range * 1.5)
    assert any(z > 0 for _, _, z in plain.targets)
    assert all(z == 0.0 for _, _, z in scaled.tasks)
    assert [t[:2] for t in scaled.tasks] == [t[:2] for t in plain.targets]
    assert "overlap factor 1.5" in comment and "flat" in comment


@needs_instances
def test_preset_cetsp_via_cli(tmp_path: Path) -> None:
    out = tmp_path / "s.yaml"
    path = INSTANCES / "cetsp_2d" / "concentricCircles1.txt"
    args = ["import", "cetsp", str(path), "-o", str(out), "--overlap", "1", "--flat"]
    assert main([*args, "--preset", "cetsp"]) == 0
    text = out.read_text()
    assert "--preset cetsp" in text.splitlines()[0]
    scenario = load_scenario(out)
    carrier = scenario.carrier
    assert carrier.acceleration == math.inf and carrier.turn_rate == math.inf
    assert carrier.unload_time == 0.0 and carrier.return_to_start
    assert scenario.uav.battery == "distance" and scenario.uav.speed == 1e5


@needs_instances
@pytest.mark.parametrize("bad", ["0", "-1", "nan"])
def test_bad_overlap_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], bad: str
) -> None:
    path = INSTANCES / "cetsp_2d" / "bubbles1.txt"
    args = ["import", "cetsp", str(path), "-o", str(tmp_path / "s.yaml"), "--overlap", bad]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "overlap" in err[0]
