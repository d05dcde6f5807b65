"""``dessim trace info | events | render | layout | extract`` and ``simulate --trace``.

All through ``dessim.cli.main``, on real trace files.

Bad input exits 2 with one line naming the file or the flag, never a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from PIL import Image

from dessim.cli import main
from dessim.simulation import Outcome
from tests.golden.regenerate import NOISE
from tests.helpers import FIG7
from tests.trace.traces import Read


@pytest.mark.slow
def test_simulate_trace_then_inspect(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    trace = tmp_path / "run.mcap"
    args = ["simulate", str(FIG7), "--planner", "nearest", "--trace", str(trace), "--json"]
    assert main(args) == 0
    makespan = json.loads(capsys.readouterr().out)["makespan"]

    assert main(["trace", "info", str(trace)]) == 0
    out = capsys.readouterr().out
    assert "foxglove.SceneUpdate" in out and "foxglove.FrameTransforms" in out
    assert f"{makespan:.3f} s" in out
    assert "metadata run:" in out and "seed: 0" in out

    assert main(["trace", "events", str(trace), "--kind", "arrival"]) == 0
    out = capsys.readouterr().out
    assert out.count("arrival") == 6

    csv = tmp_path / "events.csv"
    assert main(["trace", "events", str(trace), "--csv", str(csv)]) == 0
    table = pd.read_csv(csv)
    assert list(table.columns) == ["time", "kind", "entity", "uav", "task", "stop", "data"]
    assert table["kind"].iloc[0] == "start" and table["kind"].iloc[-1] == "end"
    assert table["time"].iloc[-1] == pytest.approx(makespan)

    png = tmp_path / "mission.png"
    assert main(["trace", "render", str(trace), "-o", str(png)]) == 0
    with Image.open(png) as image:
        assert image.format == "PNG" and min(image.size) > 300
    gif = tmp_path / "mission.gif"
    assert main(["trace", "render", str(trace), "-o", str(gif), "--frames", "3"]) == 0
    with Image.open(gif) as image:
        assert image.format == "GIF" and image.n_frames == 3  # type: ignore[attr-defined]


def test_same_command_same_bytes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Planning again (a new wall-clock planning time) still gives the same file."""
    for name in ("a.mcap", "b.mcap"):
        args = ["simulate", str(FIG7), "--planner", "nearest", "--seed", "4"]
        assert main([*args, "--trace", str(tmp_path / name)]) == 0
    capsys.readouterr()
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("command", ["info", "events", "render", "layout", "extract"])
def test_bad_trace_files_exit_2(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    extra = {
        "render": ["-o", str(tmp_path / "x.png")],
        "layout": ["-o", str(tmp_path / "x.json")],
        "extract": ["--plan", str(tmp_path / "p.json")],
    }.get(command, [])
    missing = tmp_path / "missing.mcap"
    assert main(["trace", command, str(missing), *extra]) == 2
    assert "no such file" in _one_line_error(capsys)

    text = tmp_path / "notes.mcap"
    text.write_text("not an mcap file\n")
    assert main(["trace", command, str(text), *extra]) == 2
    assert "not an MCAP file" in _one_line_error(capsys)

    assert main(["trace", command, str(tmp_path), *extra]) == 2
    assert "directory" in _one_line_error(capsys)


def test_bad_render_and_trace_options_exit_2(
    fig7_trace: tuple[Path, Outcome, Read], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = fig7_trace[0]
    assert main(["trace", "render", str(path), "-o", str(tmp_path / "x.jpg")]) == 2
    assert ".png or .gif" in _one_line_error(capsys)
    assert main(["trace", "render", str(path), "-o", str(tmp_path / "x.gif"), "--frames", "1"]) == 2
    assert "2 to 1000 frames" in _one_line_error(capsys)
    assert main(["trace", "render", str(path), "-o", str(tmp_path / "no" / "x.png")]) == 2
    assert "cannot write" in _one_line_error(capsys)
    assert main(["trace", "events", str(path), "--csv", str(tmp_path / "no" / "e.csv")]) == 2
    assert "cannot write" in _one_line_error(capsys)
    bad = ["simulate", str(FIG7), "--planner", "nearest", "--trace", str(tmp_path / "no/r.mcap")]
    assert main(bad) == 2
    assert "cannot write the trace" in _one_line_error(capsys)
    assert main([*bad[:-1], str(tmp_path / "r.mcap"), "--trace-rate", "-1"]) == 2
    assert _one_line_error(capsys).startswith("error: --trace-rate: ")


def test_truncated_trace_exit_2(
    fig7_trace: tuple[Path, Outcome, Read], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cut = tmp_path / "cut.mcap"
    data = fig7_trace[0].read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    assert main(["trace", "info", str(cut)]) == 2
    assert "damaged" in _one_line_error(capsys)
    assert main(["trace", "events", str(cut)]) == 2
    assert "damaged" in _one_line_error(capsys)


def test_bad_dpi_names_the_flag(
    fig7_trace: tuple[Path, Outcome, Read], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = fig7_trace[0]
    assert main(["trace", "render", str(path), "-o", str(tmp_path / "x.png"), "--dpi", "0"]) == 2
    line = _one_line_error(capsys)
    assert line.startswith("error: --dpi: ") and "10–1000" in line
    assert main(["trace", "render", str(path), "-o", str(tmp_path / "x.gif"), "--frames", "1"]) == 2
    assert _one_line_error(capsys).startswith("error: --frames: ")


def test_damaged_chunk_exit_2(
    fig7_trace: tuple[Path, Outcome, Read], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A corrupt zstd chunk in the middle of the file: exit 2, the file named, a reason given."""
    data = bytearray(fig7_trace[0].read_bytes())
    for middle in (len(data) // 4, len(data) // 3, len(data) // 2):  # chunks of /events
        data[middle : middle + 64] = bytes(64)
    bad = tmp_path / "bad-chunk.mcap"
    bad.write_bytes(bytes(data))
    for command in ("events", "render"):
        extra = ["-o", str(tmp_path / "x.png")] if command == "render" else []
        assert main(["trace", command, str(bad), *extra]) == 2
        line = _one_line_error(capsys)
        assert line.startswith(f"error: {bad}: damaged MCAP file"), line
        assert "()" not in line


def test_attachments_replay_the_trace(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Extract the scenario, plan and noise, simulate again with the seed: the same bytes."""
    trace = tmp_path / "run.mcap"
    run = ["--noise", str(NOISE), "--seed", "7"]
    assert main(["simulate", str(FIG7), "--planner", "tsp", *run, "--trace", str(trace)]) == 0
    layout = tmp_path / "run.layout.json"
    assert json.loads(layout.read_text())["configById"]["3D!mission"]
    assert main(["trace", "info", str(trace)]) == 0
    out = capsys.readouterr().out
    assert "attachment scenario.yaml (application/yaml" in out
    assert "attachment plan.json (application/json" in out
    assert "attachment noise.yaml (application/yaml" in out
    assert "2000-01-01 00:00:00 UTC" in out
    files = {name: tmp_path / name for name in ("s.yaml", "p.json", "n.yaml")}
    extract = ["--scenario", str(files["s.yaml"]), "--plan", str(files["p.json"])]
    assert main(["trace", "extract", str(trace), *extract, "--noise", str(files["n.yaml"])]) == 0
    again = tmp_path / "again.mcap"
    resimulate = ["simulate", str(files["s.yaml"]), "--plan", str(files["p.json"])]
    assert (
        main([*resimulate, "--noise", str(files["n.yaml"]), "--seed", "7", "--trace", str(again)])
        == 0
    )
    assert again.read_bytes() == trace.read_bytes()
    assert (tmp_path / "again.layout.json").read_text() == layout.read_text()
    capsys.readouterr()
    assert main(["trace", "extract", str(trace)]) == 2
    assert "--scenario" in _one_line_error(capsys)
    assert main(["trace", "layout", str(trace), "-o", str(tmp_path / "no" / "l.json")]) == 2
    assert "cannot write the layout" in _one_line_error(capsys)
