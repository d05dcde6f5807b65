"""Plan plots: real PNGs from the library and from ``dessim plan --plot``."""

from __future__ import annotations

from pathlib import Path

import pytest
from matplotlib.figure import Figure

from dessim.cli import main
from dessim.errors import InputError
from dessim.plan import load_plan
from dessim.plots import plan_title, plot_plan, save_plan_figure
from dessim.scenario import load_scenario
from planners import make_plan
from tests.helpers import make_scenario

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
    assert f"{result.prediction.makespan:.2f} s" in ax.get_title()
    assert f"{result.prediction.carrier_distance:.2f} m" in ax.get_title()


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
