"""Plan plots: real PNGs from the library and from ``dessim plan --plot``."""

from __future__ import annotations

from pathlib import Path

import pytest
from matplotlib.figure import Figure

from dessim.cli import main
from dessim.display import format_number
from dessim.errors import InputError
from dessim.plan import load_plan
from dessim.plots import (
    legends_over_data,
    plan_figure,
    plan_title,
    plot_plan,
    save_plan_figure,
    text_overlaps,
)
from dessim.scenario import load_scenario
from planners import make_plan
from tests.helpers import ROOT, make_scenario

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_save_plan_figure_writes_a_png(tmp_path: Path, fig7_path: Path) -> None:
    scenario = load_scenario(fig7_path)
    result = make_plan(scenario, "lee2016")
    plan = result.plan
    target = tmp_path / "plan.png"
    save_plan_figure(scenario, plan, target)
    assert target.read_bytes()[:8] == PNG_MAGIC and target.stat().st_size > 20_000


def test_plot_plan_draws_every_element_on_a_top_view(fig7_path: Path) -> None:
    scenario = load_scenario(fig7_path)
    result = make_plan(scenario, "tsp")
    plan = result.plan
    ax = Figure().add_subplot()
    assert plot_plan(scenario, plan, ax) is ax
    assert len(ax.patches) == len(plan.stops)  # one d_max circle per stop
    flights = [line for line in ax.lines if line.get_linestyle() == "--"]
    assert len(flights) == scenario.task_count
    assert len(ax.texts) == len(plan.stops)  # w1, w2, ...
    assert format_number(result.prediction.makespan, "s") in ax.get_title()
    assert format_number(result.prediction.carrier_distance, "m") in ax.get_title()


def test_a_plan_on_a_site_draws_its_footprints_and_the_paths_around_them() -> None:
    """On a site with obstacles the top view shows every footprint, the carrier's legs
    along their polylines (not straight through the buildings) and each flight's path."""
    from matplotlib.patches import PathPatch

    from dessim.paths import mission_paths

    scenario = load_scenario(ROOT / "data" / "scenarios" / "helsinki_centre.yaml")
    plan = make_plan(scenario, "nearest").plan
    ax = Figure().add_subplot()
    plot_plan(scenario, plan, ax)
    footprints = [patch for patch in ax.patches if isinstance(patch, PathPatch)]
    assert len(footprints) == len(scenario.obstacles)
    paths = mission_paths(scenario, plan)
    assert paths is not None
    drawn = [line.get_xydata().tolist() for line in ax.lines]
    for leg in paths["legs"]:
        assert [list(point) for point in leg] in drawn
    flights = [line for line in ax.lines if line.get_linestyle() == "--"]
    assert len(flights) == scenario.task_count  # one per flight, along its path
    assert any(len(leg) > 2 for leg in paths["legs"])  # some leg bends round a building


def test_plot_plan_makes_a_3d_view_when_given_no_axes(fig7_path: Path) -> None:
    scenario = load_scenario(fig7_path)
    result = make_plan(scenario, "nearest")
    plan = result.plan
    ax = plot_plan(scenario, plan)
    assert ax.name == "3d"
    assert ax.get_zlim()[1] >= scenario.uav.range  # type: ignore[attr-defined]


def test_title_falls_back_to_the_closed_form() -> None:
    scenario = make_scenario([(10.0, 0.0, 2.0)])
    result = make_plan(scenario, "lee2016")
    plan = result.plan
    bare = type(plan)(plan.scenario, plan.planner, plan.stops)
    assert plan_title(scenario, bare) == plan_title(scenario, plan)


def test_cli_plot(tmp_path: Path, fig7_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    image, plan_file = tmp_path / "p.png", tmp_path / "p.json"
    argv = ["plan", str(fig7_path), "-o", str(plan_file), "--plot", str(image)]
    assert main([*argv, "--set", "uav.range=25"]) == 0
    assert "lee2016: 4 stops" in capsys.readouterr().err
    assert image.read_bytes()[:8] == PNG_MAGIC
    assert load_plan(plan_file).planner == "lee2016"


@pytest.mark.parametrize(
    ("name", "message"), [("p.xyz", "unknown image format"), ("missing/p.png", "does not exist")]
)
def test_bad_plot_paths_are_input_errors(
    tmp_path: Path, fig7_path: Path, capsys: pytest.CaptureFixture[str], name: str, message: str
) -> None:
    scenario = load_scenario(fig7_path)
    result = make_plan(scenario, "nearest")
    plan = result.plan
    with pytest.raises(InputError, match=message):
        save_plan_figure(scenario, plan, tmp_path / name)
    argv = ["plan", str(fig7_path), "-o", str(tmp_path / "p.json"), "--plot", str(tmp_path / name)]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("d_max", [7.0, 15.0, 35.0])
@pytest.mark.parametrize("planner", ["lee2016", "nearest", "tsp"])
def test_a_plan_figure_has_no_overlapping_texts_and_one_legend_off_the_data(
    fig7_path: Path, planner: str, d_max: float
) -> None:
    """Figure 7 at three ranges: stop labels, axis labels and ticks of both views clear
    of each other (the 3D view's z label once sat on the top view's y label); the legend
    names every mark (start, reach) and sits below the views."""
    scenario = load_scenario(fig7_path).with_range(d_max)
    plan = make_plan(scenario, planner).plan
    figure = plan_figure(scenario, plan)
    assert text_overlaps(figure) == []
    assert legends_over_data(figure) == []
    labels = [t.get_text() for t in figure.legends[0].get_texts()]
    assert any("start" in label for label in labels)
    assert f"reach of a stop: d_max = {format_number(d_max, 'm')}" in " ".join(labels)


def test_the_overlap_check_finds_overlapping_texts() -> None:
    figure = Figure()
    ax = figure.add_subplot()
    ax.annotate("w4", (0.5, 0.5))
    ax.annotate("w5", (0.5, 0.5))
    ax.annotate("far away", (0.05, 0.9))
    assert text_overlaps(figure) == [("w4", "w5")]
