"""engine: auto: the batch engine checked against the SimPy model, columnar rows, streaming.

The shadow check runs the first replications of every cell on both engines; a test
injects a fault into the real batch output (one makespan off by 1e-6 s) and the
study must stop with a one-line error. The streaming pieces (CSV text, statistics
read a cell at a time) must equal what pandas computes from all runs at once.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from dessim.cli import main
from dessim.noise import FactorBlock
from dessim.plan import Plan
from dessim.scenario import Scenario
from studies import engines, stats
from studies.engines import EngineMismatch
from studies.runner import run_study
from studies.spec import DEFAULT_SHADOW, StudySpec, load_study, study_from_mapping
from studies.store import csv_text
from tests.helpers import FIG7

NOISE = {
    "carrier_speed": {"dist": "truncnorm", "cv": 0.1},
    "uav_speed": {"dist": "truncnorm", "cv": 0.15},
    "unload_time": {"dist": "lognormal", "cv": 0.2},
}


def study(**changes: Any) -> StudySpec:
    data: dict[str, Any] = {
        "name": "auto",
        "scenario": str(FIG7),
        "set": {"uav.battery": "endurance"},
        "planners": ["nearest", "tsp"],
        "sweep": {"uav.range": [10, 15]},
        "noise": NOISE,
        "replications": 300,  # two blocks, the second used in part
        "seed": 3,
    }
    data.update(changes)
    return study_from_mapping(data, "<test>", FIG7)


def test_auto_is_the_default_engine_with_a_shadow_of_8() -> None:
    spec = study()
    assert (spec.engine, spec.shadow) == ("auto", DEFAULT_SHADOW) == ("auto", 8)
    assert spec.to_mapping()["engine"] == "auto"
    assert study(shadow=3).shadow == 3


def test_a_shadow_larger_than_a_block_is_refused(tmp_path: Path, capsys: Any) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(
        f"scenario: {FIG7}\nplanners: [nearest]\nreplications: 10\nshadow: 300\n",
        encoding="utf-8",
    )
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "shadow" in err[0] and str(path) in err[0]


@pytest.mark.slow
def test_auto_gives_the_runs_of_the_simpy_engine(tmp_path: Path) -> None:
    traces = {"replications": [0, 290]}
    auto = run_study(study(traces=traces), tmp_path / "auto", workers=1, progress=False)
    simpy = run_study(
        study(engine="simpy", traces=traces), tmp_path / "simpy", workers=1, progress=False
    )
    assert auto.shadow.runs == 2 * 2 * (8 + 1)  # cells × planners × (shadow + r290)
    assert simpy.shadow.runs == 0
    for name in ("runs.csv", "summary.csv", "comparisons.csv"):
        assert (tmp_path / "auto" / name).read_bytes() == (tmp_path / "simpy" / name).read_bytes()
    for trace in sorted((tmp_path / "simpy" / "traces").glob("*.mcap")):
        assert (tmp_path / "auto" / "traces" / trace.name).read_bytes() == trace.read_bytes()


def _perturbed(row: int) -> Any:
    """The real batch engine, with one makespan of each evaluation moved by 1e-6 s."""
    real = engines.ENGINE_FUNCTIONS["auto"]

    def perturbed(scenario: Scenario, plan: Plan, block: FactorBlock) -> engines.BlockRuns:
        runs = real(scenario, plan, block)
        makespan = runs.makespan.copy()
        makespan[row] += 1e-6
        return engines.BlockRuns(makespan, runs.carrier_distance, runs.success, runs.failed_uavs)

    return perturbed


def test_the_shadow_check_catches_a_perturbed_batch_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(engines.ENGINE_FUNCTIONS, "auto", _perturbed(5))
    with pytest.raises(EngineMismatch, match=r"replication 5: .* differ by 1e-06 s") as caught:
        run_study(study(), tmp_path / "out", workers=1, report=False, progress=False)
    assert "\n" not in str(caught.value)
    assert "cell000 (uav.range=10" in str(caught.value)
    assert not (tmp_path / "out" / "runs.parquet").exists()


def test_the_shadow_check_fails_the_command_in_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Any
) -> None:
    monkeypatch.setitem(engines.ENGINE_FUNCTIONS, "auto", _perturbed(0))
    path = tmp_path / "study.yaml"
    path.write_text(
        f"scenario: {FIG7}\nplanners: [nearest]\nreplications: 20\nnoise: {NOISE}\n",
        encoding="utf-8",
    )
    status = main(["study", str(path), "--out", str(tmp_path / "out"), "--workers", "1"])
    assert status == 1
    err = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(err) == 1
    assert err[0].startswith("internal error: EngineMismatch: shadow check failed at cell000")
    assert "planner nearest, replication 0" in err[0]


def test_shadow_zero_turns_the_check_off(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """shadow: 0 turns the check off; the run then stores the engine's rows as they are."""
    monkeypatch.setitem(engines.ENGINE_FUNCTIONS, "auto", _perturbed(5))
    run = run_study(study(shadow=0), tmp_path / "out", workers=1, report=False, progress=False)
    assert run.shadow.runs == 0


def test_the_study_rows_are_the_engines_columns(tmp_path: Path) -> None:
    run_study(study(engine="batch"), tmp_path / "b", workers=1, report=False, progress=False)
    runs = pd.read_parquet(tmp_path / "b" / "runs.parquet")
    assert list(runs["planner"].unique()) == ["nearest", "tsp"]
    assert runs.dtypes["replication"] == np.int64 and runs.dtypes["success"] == np.bool_
    cell = runs[(runs["cell"] == 1) & (runs["planner"] == "tsp")]
    assert cell["replication"].tolist() == list(range(300))
    assert (cell["uav.range"] == 15).all()


FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e6, max_value=1e6),
    st.integers(-(10**12), 10**12).map(float),
    st.sampled_from([0.0, -0.0, 1e-4, 9.99e-5, 1e10, 9999999999.0, 1e16, 5e-324]),
)


@settings(max_examples=100, deadline=None)
@example(values=[0.0, -0.0], text="tsp", flag=False)  # equal, yet printed differently
@given(
    values=st.lists(FLOATS, min_size=1, max_size=30),
    text=st.sampled_from(["tsp", "a,b", 'q"uote', "x y"]),
    flag=st.booleans(),
)
def test_csv_text_is_what_pandas_writes(values: list[float], text: str, flag: bool) -> None:
    count = len(values)
    table = pa.table(
        {
            "x": pa.array(values, type=pa.float64()),
            "same": pa.array([values[0]] * count, type=pa.float64()),
            "n": pa.array(np.arange(count, dtype=np.int64)),
            "s": pa.array([text] * count),
            "ok": pa.array([flag] * count),
        }
    )
    expected = table.to_pandas().to_csv(index=False, header=False).encode()
    assert csv_text(table) == expected


def test_statistics_read_a_cell_at_a_time_equal_those_of_all_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = study(planners=["nearest", "tsp", {"name": "nearest", "params": {"margin": 0.1},
                                               "label": "safe"}])  # fmt: skip
    run_study(spec, tmp_path / "out", workers=1, report=False, progress=False)
    runs = pd.read_parquet(tmp_path / "out" / "runs.parquet")
    monkeypatch.setattr(stats, "READ_BATCH", 37)  # cells split across many read batches
    stream = stats.RunsFile(tmp_path / "out" / "runs.parquet", spec.labels, spec.sweep_paths)
    sweep, labels = spec.sweep_paths, spec.labels
    pd.testing.assert_frame_equal(
        stats.summarise(stream, sweep, labels), stats.summarise(runs, sweep, labels)
    )
    pd.testing.assert_frame_equal(
        stats.compare(stream, sweep, labels), stats.compare(runs, sweep, labels)
    )
    frames = stats.cell_frames(stream, {1}, limit=50)
    assert set(frames) == {1} and len(frames[1]) == 3 * 50


BIG = """
name: big
scenario: {scenario}
planners: [nearest]
noise: {{uav_speed: {{dist: lognormal, cv: 0.1}}}}
replications: 600000
seed: 5
engine: batch
"""


@pytest.mark.slow
def test_kill_9_of_a_batch_study_then_resume(tmp_path: Path) -> None:
    """A real ``dessim study`` killed with SIGKILL while its chunks land; the resume
    computes the rest and gives the summary of an uninterrupted run."""
    study_file = tmp_path / "big.yaml"
    study_file.write_text(BIG.format(scenario=FIG7), encoding="utf-8")
    out, parts = tmp_path / "out", tmp_path / "out" / "parts"
    process = subprocess.Popen(
        [sys.executable, "-m", "dessim.cli", "study", str(study_file), "--out", str(out),
         "--workers", "1"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and process.poll() is None:
            if parts.is_dir() and len(list(parts.glob("cell*.parquet"))) >= 2:
                break
            time.sleep(0.005)
        assert process.poll() is None, "the study ended before it could be killed"
        os.killpg(process.pid, signal.SIGKILL)
    finally:
        process.wait(timeout=30)
    kept = list(parts.glob("cell*.parquet"))
    assert kept and not (out / "runs.parquet").exists()
    resumed = run_study(load_study(study_file), out, workers=1, resume=True, progress=False)
    assert 0 < resumed.computed < 600_000
    whole = run_study(load_study(study_file), tmp_path / "whole", workers=1, progress=False)
    assert whole.computed == 600_000
    for name in ("summary.csv", "runs.csv"):
        assert (out / name).read_bytes() == (tmp_path / "whole" / name).read_bytes()
    pd.testing.assert_frame_equal(
        pd.read_parquet(out / "runs.parquet"), pd.read_parquet(tmp_path / "whole" / "runs.parquet")
    )
    summary = pd.read_csv(out / "summary.csv")
    assert int(summary["n"].iloc[0]) == 600_000 and math.isfinite(summary["makespan_mean"][0])
