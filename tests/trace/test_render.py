"""The top view drawn from a trace file: the replayed positions, pictures, errors, backends."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from dessim.errors import InputError
from dessim.plan import Plan
from dessim.plots import legends_over_data
from dessim.scenario import Scenario
from dessim.simulation import Outcome
from dessim.trace import TOPIC_CARRIER_STATUS, load_trace, plot_mission, render_trace
from dessim.trace.render import mission_handles
from tests.trace.traces import Read, endurance_failure, write


def test_carrier_path_is_the_traced_one(
    fig7_nearest: tuple[Scenario, Plan], fig7_trace: tuple[Path, Outcome, Read]
) -> None:
    """The renderer's replay puts the carrier exactly where /carrier/status says it was."""
    scenario, plan = fig7_nearest
    path, outcome, read = fig7_trace
    trace = load_trace(path)
    status = read.messages[TOPIC_CARRIER_STATUS]
    assert list(trace.carrier_t) == [log / 1e9 for log, _, _ in status]
    assert trace.carrier_xy.tolist() == [[m.x, m.y] for _, _, m in status]
    assert trace.end_time == max(log for log, _, _ in status) / 1e9
    assert trace.scenario == scenario and trace.plan.stops == plan.stops
    assert trace.success and trace.run["seed"] == "3"
    for flight, uav in zip(trace.flights, outcome.uavs, strict=True):
        assert (flight.uav, flight.task, flight.arrived) == (uav.uav, uav.task, True)
        assert flight.end_time == uav.arrival


def test_failed_mission_picture(tmp_path: Path) -> None:
    scenario, plan, noise = endurance_failure()
    path = tmp_path / "dry.mcap"
    outcome = write(path, scenario, plan, noise=noise, seed=1)
    trace = load_trace(path)
    assert not trace.success
    ends = [f.end for f in trace.flights]
    assert ends == [u.failure_position for u in outcome.uavs]
    figure = Figure()
    FigureCanvasAgg(figure)
    for time in (None, 0.0, trace.end_time / 2):
        ax = figure.add_subplot()
        assert plot_mission(trace, ax, time=time) is ax
        figure.clear()
    labels = [h.get_label() for h in mission_handles(trace)]
    assert "flight, ran dry" in labels and "carrier start" in labels


def test_the_legend_names_only_what_the_picture_shows(
    fig7_trace: tuple[Path, Outcome, Read],
) -> None:
    """A successful mission's legend has no "ran dry" entry, marks the start, explains
    the tasks' heights; and the legend is off the map."""
    trace = load_trace(fig7_trace[0])
    labels = [h.get_label() for h in mission_handles(trace)]
    assert "flight, ran dry" not in labels
    assert {"carrier start", "task Tq (height z)", "planned carrier path"} <= set(labels)
    figure = Figure(figsize=(8.6, 6.0), layout="constrained")
    plot_mission(trace, figure.add_subplot(), legend=False)
    figure.legend(handles=mission_handles(trace), loc="outside right upper", fontsize=7)
    assert legends_over_data(figure) == []


@pytest.mark.slow
def test_pictures(fig7_trace: tuple[Path, Outcome, Read], tmp_path: Path) -> None:
    path = fig7_trace[0]
    png = render_trace(path, tmp_path / "m.png", dpi=50)
    with Image.open(png) as image:
        assert image.format == "PNG" and 400 < image.size[0] < 460 and 270 < image.size[1] < 320
    gif = render_trace(path, tmp_path / "m.gif", frames=3, dpi=40)
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.n_frames == 3  # type: ignore[attr-defined]
    again = render_trace(path, tmp_path / "again.png", dpi=50)
    assert again.read_bytes() == png.read_bytes()


def test_errors_name_the_arguments(fig7_trace: tuple[Path, Outcome, Read], tmp_path: Path) -> None:
    path = fig7_trace[0]
    with pytest.raises(InputError, match="2 to 1000 frames") as caught:
        render_trace(path, tmp_path / "x.gif", frames=1)
    assert caught.value.source == "frames"
    with pytest.raises(InputError, match="10–1000") as caught:
        render_trace(path, tmp_path / "x.png", dpi=0)
    assert caught.value.source == "dpi"
    with pytest.raises(InputError, match=r"\.png or \.gif") as caught:
        render_trace(path, tmp_path / "x.jpg")
    assert caught.value.source == str(tmp_path / "x.jpg")
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_render_leaves_the_backend_and_the_writer_alone(
    fig7_trace: tuple[Path, Outcome, Read], tmp_path: Path
) -> None:
    """A notebook's backend stays; pyplot, the writer and the scene are never imported."""
    code = (
        "import sys, matplotlib\n"
        "matplotlib.use('svg')\n"
        "from dessim.trace import render_trace\n"
        f"render_trace({str(fig7_trace[0])!r}, {str(tmp_path / 'm.gif')!r}, frames=2, dpi=30)\n"
        "loaded = [m for m in ('matplotlib.pyplot', 'dessim.trace.writer', 'dessim.trace.scene')"
        " if m in sys.modules]\n"
        "print(matplotlib.get_backend(), loaded)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "svg []"
    assert (tmp_path / "m.gif").exists()
