"""A study killed with SIGKILL part-way and resumed gives exactly the uninterrupted rows."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from studies.grid import BLOCK_SIZE
from studies.runner import run_study
from studies.spec import load_study
from tests.helpers import FIG7

SCENARIO = FIG7
BLOCKS = 4
CELLS = 3
STUDY = f"""
name: killed
scenario: {SCENARIO}
planners: [nearest, {{name: nearest, params: {{margin: 0.2}}, label: safe}}]
set: {{uav.battery: endurance}}
sweep:
  uav.range: [10, 15, 25]
noise:
  carrier_speed: {{dist: truncnorm, cv: 0.1}}
  uav_speed: {{dist: truncnorm, cv: 0.1}}
  unload_time: {{dist: lognormal, cv: 0.2}}
replications: {BLOCKS * BLOCK_SIZE}
seed: 11
engine: simpy  # one block per chunk, slow enough to be killed part-way
"""


def dessim(*args: str) -> list[str]:
    return [sys.executable, "-m", "dessim.cli", *args]


@pytest.mark.slow
def test_kill_9_then_resume_gives_the_rows_of_an_uninterrupted_run(tmp_path: Path) -> None:
    study_file = tmp_path / "killed.yaml"
    study_file.write_text(STUDY, encoding="utf-8")
    out = tmp_path / "out"
    parts = out / "parts"
    total = CELLS * BLOCKS
    process = subprocess.Popen(
        dessim("study", str(study_file), "--out", str(out), "--workers", "2"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: the pool workers die with it
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and process.poll() is None:
            if parts.is_dir() and len(list(parts.glob("cell*.parquet"))) >= 3:
                break
            time.sleep(0.02)
        assert process.poll() is None, "the study ended before it could be killed"
        os.killpg(process.pid, signal.SIGKILL)
    finally:
        process.wait(timeout=30)
    assert process.returncode == -signal.SIGKILL
    kept = sorted(p.name for p in parts.glob("cell*.parquet"))
    assert 3 <= len(kept) < total
    assert not (out / "runs.parquet").exists()
    for name in kept:  # whole files only: every part reads back with all its rows
        assert len(pd.read_parquet(parts / name)) == 2 * BLOCK_SIZE
    unfinished = subprocess.run(dessim("report", str(out)), capture_output=True, text=True)
    assert unfinished.returncode == 2
    assert unfinished.stderr.strip().endswith("the study did not finish (resume it)")

    again = subprocess.run(
        dessim("study", str(study_file), "--out", str(out), "--resume", "--workers", "1"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert again.returncode == 0, again.stderr
    last = again.stderr.strip().splitlines()[-1]
    assert f"from an earlier run); results in {out}" in last
    fresh = 2 * (total - len(kept)) * BLOCK_SIZE
    assert last.startswith(f"killed: {fresh} runs in ")
    for name in kept:  # the resume computed only what was missing
        assert (parts / name).stat().st_mtime_ns <= (out / "study.yaml").stat().st_mtime_ns

    resumed = pd.read_parquet(out / "runs.parquet")
    uninterrupted = tmp_path / "uninterrupted"
    run_study(load_study(study_file), uninterrupted, workers=2, report=False, progress=False)
    expected = pd.read_parquet(uninterrupted / "runs.parquet")
    assert len(resumed) == 2 * CELLS * BLOCKS * BLOCK_SIZE
    assert not resumed.duplicated(["cell", "planner", "replication"]).any()
    pd.testing.assert_frame_equal(resumed, expected, check_exact=True)


def _children(pid: int) -> list[int]:
    """The child processes of ``pid`` (Linux: /proc/PID/task/PID/children)."""
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(word) for word in path.read_text().split()] if path.exists() else []


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_a_killed_worker_stops_the_study_with_exit_3_and_resume_finishes_it(
    tmp_path: Path,
) -> None:
    """Issue 23, case 11: a pool worker killed (as by the OOM killer) is one line, exit 3,
    saying that the finished runs are kept and the study can be resumed; it then is."""
    study_file = tmp_path / "killed.yaml"
    study_file.write_text(STUDY, encoding="utf-8")
    out = tmp_path / "out"
    parts = out / "parts"
    process = subprocess.Popen(
        dessim("study", str(study_file), "--out", str(out), "--workers", "2"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and process.poll() is None:
            if parts.is_dir() and any(parts.glob("cell*.parquet")) and _children(process.pid):
                break
            time.sleep(0.02)
        assert process.poll() is None, "the study ended before a worker could be killed"
        os.kill(_children(process.pid)[0], signal.SIGKILL)
        _, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)
    assert process.returncode == 3, err
    assert "Traceback" not in err and "internal error" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("error: killed: a worker process died"), last
    assert last.endswith(f"the finished runs are kept in {out}: resume the study there to continue")
    again = subprocess.run(
        dessim("study", str(study_file), "--out", str(out), "--resume", "--workers", "1"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert again.returncode == 0, again.stderr
    assert len(pd.read_parquet(out / "runs.parquet")) == 2 * CELLS * BLOCKS * BLOCK_SIZE
