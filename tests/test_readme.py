"""The README as a newcomer reads it: its first screen, and every command it shows runs.

Every ``sh`` block of README.md is run line by line (a trailing ``\\`` joins lines,
``#`` starts a comment, ``&&`` chains) from a scratch folder laid out like the
repository: ``dessim init`` writes ``configs/`` and ``data/scenarios/`` there, and
``tests/data`` and ``../shared`` are links to the real ones (commands on public
instances are skipped when ``../shared/instances`` is absent). ``make`` targets are
run with ``make -n`` from the repository (running ``make test`` inside the tests
would recurse), ``dask scheduler`` and ``dask worker`` start in the background on a
free port in place of ``HEAD:8786``, and a command's output files land in the scratch
folder. The Python quick start runs as written from the repository's root.
"""

from __future__ import annotations

import re
import shlex
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.helpers import ROOT

HEADING = "## Python quick start"
README = ROOT / "README.md"
SHARED = ROOT.parent / "shared"


def quick_start() -> str:
    text = README.read_text(encoding="utf-8")
    section = text.split(HEADING, 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, f"no python code block after {HEADING!r}"
    return match.group(1)


def test_quick_start_is_short_and_runs() -> None:
    code = quick_start()
    assert len(code.strip().splitlines()) <= 6
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert float(result.stdout.split()[-1]) > 0.0


def test_the_first_screen_says_what_dessim_is_shows_a_picture_and_both_commands() -> None:
    first = "\n".join(README.read_text(encoding="utf-8").splitlines()[:25])
    assert first.splitlines()[2].startswith("dessim plans and simulates")
    picture = re.search(r"!\[[^\]]+\]\(([^)]+\.png)\)", first)
    assert picture and (ROOT / picture.group(1)).is_file()
    for command in ("make study", "make test"):
        line = next(line for line in first.splitlines() if line.startswith(command))
        assert re.search(r"about \d+ min", line), line


def blocks() -> list[list[str]]:
    """The commands of each ``sh`` block, continuation lines joined, comments cut."""
    found = []
    for block in re.findall(r"```sh\n(.*?)```", README.read_text(encoding="utf-8"), re.S):
        commands: list[str] = []
        for line in block.replace("\\\n", " ").splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip()
            commands += [part.strip() for part in line.split("&&") if part.strip()]
        found.append(commands)
    return found


def commands() -> list[str]:
    """Every command of every ``sh`` block, in order."""
    return [command for block in blocks() for command in block]


def test_the_readme_shows_commands() -> None:
    found = commands()
    assert any(c.startswith("make study") for c in found)
    assert any(c.startswith("dessim trace render") for c in found)
    assert "dessim init demo" in found


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


#: What a block's commands must leave behind (checked after the block ran).
OUTPUTS = {"dessim study demo/configs/dmax_sweep.yaml": "results/dmax_sweep/report.md"}


@pytest.mark.slow  # the README's studies among them: three whole studies (≈ 1 min each)
@pytest.mark.parametrize(
    "block", blocks(), ids=[f"block{i}-{b[0].split()[1]}" for i, b in enumerate(blocks())]
)
def test_every_readme_command_runs(tmp_path: Path, block: list[str]) -> None:
    """Each ``sh`` block runs in order in a scratch folder of its own (the blocks are
    independent, so they run on different test workers)."""
    work = tmp_path / "work"
    work.mkdir()
    subprocess.run(
        [sys.executable, "-m", "dessim", "init", str(work)], check=True, capture_output=True
    )
    (work / "tests").mkdir()
    (work / "tests" / "data").symlink_to(ROOT / "tests" / "data")
    if SHARED.is_dir():
        (tmp_path / "shared").symlink_to(SHARED)
    port = _free_port()
    bin_dir = Path(sys.executable).parent
    background: list[subprocess.Popen[bytes]] = []
    try:
        for command in block:
            argv = shlex.split(command.replace("HEAD:8786", f"127.0.0.1:{port}"))
            if argv[0] == "make":
                result = subprocess.run(
                    ["make", "-n", *argv[1:]], cwd=ROOT, capture_output=True, text=True
                )
                assert result.returncode == 0, (command, result.stderr)
                continue
            if "../shared/instances" in command and not SHARED.is_dir():
                continue
            if argv[:2] == ["dask", "scheduler"]:
                argv += ["--port", str(port), "--host", "127.0.0.1", "--no-dashboard"]
            if argv[0] == "dask":
                process = subprocess.Popen(
                    [str(bin_dir / "dask"), *argv[1:]],
                    cwd=work,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
                background.append(process)
                time.sleep(3.0)  # a scheduler (or worker) takes a moment to listen
                continue
            assert argv[0] == "dessim", command
            result = subprocess.run(
                [sys.executable, "-m", "dessim", *argv[1:]],
                cwd=work,
                capture_output=True,
                text=True,
                timeout=600,
            )
            assert result.returncode == 0, (command, result.stderr[-2000:])
            if command in OUTPUTS:
                assert (work / OUTPUTS[command]).is_file(), command
            for flag in ("-o", "--out", "--csv", "--trace"):
                if flag in argv and not argv[argv.index(flag) + 1].startswith("tcp:"):
                    assert (work / argv[argv.index(flag) + 1]).exists(), (command, flag)
    finally:
        for process in reversed(background):
            process.terminate()
            process.wait(timeout=30)
    shutil.rmtree(work / "results", ignore_errors=True)
