"""Output paths never destroy anything: inputs as outputs, devices, FIFOs, links, modes.

Cases 4 and 5 of issue 23 (docs/formats.md, "Output files"): an output that is an
input of the same command is refused before anything is read; a character device
or FIFO is written in place (never replaced by a file, no layout beside it); a
symbolic link is refused (its target untouched); a replaced file keeps its mode.
"""

from __future__ import annotations

import os
import stat
import threading
from pathlib import Path

import pytest

from dessim.cli import main
from tests.helpers import FIG7, assert_refused


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    capsys.readouterr()
    status = main(argv)
    return status, capsys.readouterr().err


@pytest.fixture
def files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> dict[str, Path]:
    """A scenario, a trace of it, and a CETSP instance, in ``tmp_path``."""
    scenario = tmp_path / "s.yaml"
    scenario.write_bytes(FIG7.read_bytes())
    trace = tmp_path / "t.mcap"
    assert (
        run(["simulate", str(scenario), "--planner", "nearest", "--trace", str(trace)], capsys)[0]
        == 0
    )
    instance = tmp_path / "f.txt"
    instance.write_text("//Depot: 0, 0, 0\n10 0 0 5 1\n0 10 0 5 1\n")
    return {"scenario": scenario, "trace": trace, "instance": instance}


SAME = {
    "extract": ["trace", "extract", "{trace}", "--scenario", "{trace}"],
    "layout": ["trace", "layout", "{trace}", "-o", "{trace}"],
    "events": ["trace", "events", "{trace}", "--csv", "{trace}"],
    "plan": ["plan", "{scenario}", "-o", "{scenario}"],
    "simulate": ["simulate", "{scenario}", "--trace", "{scenario}"],
    "import": ["import", "cetsp", "{instance}", "-o", "{instance}"],
}


@pytest.mark.parametrize("command", sorted(SAME))
@pytest.mark.parametrize("through", ["same", "link", "dotdot"])
def test_an_output_that_is_an_input_is_refused(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], command: str, through: str
) -> None:
    before = {name: path.read_bytes() for name, path in files.items()}
    argv = [word.format(**{k: str(v) for k, v in files.items()}) for word in SAME[command]]
    output = argv[-1]
    if through == "link":  # the output names the input through a link
        link = Path(output).with_name("link-" + Path(output).name)
        link.symlink_to(Path(output).name)
        argv[-1] = str(link)
    elif through == "dotdot":
        argv[-1] = str(Path(output).parent / ".." / Path(output).parent.name / Path(output).name)
    status, err = run(argv, capsys)
    assert_refused(status, err, argv[-1], "is also an input")
    assert {name: path.read_bytes() for name, path in files.items()} == before


def test_two_outputs_at_one_path_are_refused(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = str(tmp_path / "x")
    argv = ["trace", "extract", str(files["trace"]), "--scenario", out, "--plan", out]
    status, err = run(argv, capsys)
    assert_refused(status, err, "two outputs")


def _device(tmp_path: Path, name: str, minor: int) -> Path:
    """A character device node like /dev/null (minor 3) or /dev/full (7), in ``tmp_path``
    (so that a regression replaces this node, not the machine's)."""
    path = tmp_path / name
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, minor))
    except PermissionError:
        pytest.skip("creating a device node needs root")
    return path


def test_a_full_device_is_written_in_place_and_reported(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    full = _device(tmp_path, "full", 7)
    status, err = run(["plan", str(files["scenario"]), "-o", str(full)], capsys)
    assert_refused(status, err, str(full), "No space left")
    status, err = run(["simulate", str(files["scenario"]), "--trace", str(full)], capsys)
    assert_refused(status, err, str(full), "No space left")
    assert stat.S_ISCHR(os.lstat(full).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "f.txt",
        "full",
        "s.yaml",
        "t.layout.json",
        "t.mcap",
    ]


def test_a_null_device_takes_a_trace_without_a_layout(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    null = _device(tmp_path, "null", 3)
    status, err = run(["simulate", str(files["scenario"]), "--trace", str(null)], capsys)
    assert status == 0, err
    assert stat.S_ISCHR(os.lstat(null).st_mode)
    assert not (tmp_path / "null.layout.json").exists()


def test_a_fifo_gets_the_data_and_stays_a_fifo(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    fifo = tmp_path / "plan.json"
    os.mkfifo(fifo)
    received: list[bytes] = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()), daemon=True)
    reader.start()
    status, err = run(
        ["plan", str(files["scenario"]), "--planner", "nearest", "-o", str(fifo)], capsys
    )
    reader.join(timeout=30)
    assert status == 0, err
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert received and b'"planner": "nearest"' in received[0]


@pytest.mark.parametrize("dangling", [False, True])
def test_an_output_link_is_refused_and_its_target_kept(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], tmp_path: Path, dangling: bool
) -> None:
    target = tmp_path / "elsewhere.json"
    if not dangling:
        target.write_text("mine\n")
    link = tmp_path / "out.json"
    link.symlink_to(target)
    status, err = run(["plan", str(files["scenario"]), "-o", str(link)], capsys)
    assert_refused(status, err, str(link), "symbolic link")
    assert link.is_symlink()
    assert target.read_text() == "mine\n" if not dangling else not target.exists()


def test_a_replaced_file_keeps_its_mode(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "plan.json"
    out.write_text("old\n")
    os.chmod(out, 0o600)
    status, err = run(["plan", str(files["scenario"]), "-o", str(out)], capsys)
    assert status == 0, err
    assert stat.S_IMODE(os.lstat(out).st_mode) == 0o600 and out.read_text() != "old\n"


@pytest.mark.parametrize("kind", ["folder", "socket"])
def test_other_kinds_of_output_are_refused(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], tmp_path: Path, kind: str
) -> None:
    import socket

    out = tmp_path / "o"
    if kind == "folder":
        out.mkdir()
    else:
        server = socket.socket(socket.AF_UNIX)
        server.bind(str(out))
    status, err = run(["plan", str(files["scenario"]), "-o", str(out)], capsys)
    assert_refused(status, err, str(out))
    assert (stat.S_ISDIR if kind == "folder" else stat.S_ISSOCK)(os.lstat(out).st_mode)
