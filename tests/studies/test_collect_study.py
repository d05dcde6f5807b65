"""A collect study: the run columns and summary intervals of a collect mission, equal on
both engines; a deploy study's files do not change (the golden study pins them)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

from studies.collect_columns import COLLECT_COLUMNS, COLLECT_SUMMARY
from studies.runner import run_study
from tests.helpers import ROOT


def study(tmp_path: Path, engine: str) -> Path:
    data = yaml.safe_load((ROOT / "configs" / "collect_sweep.yaml").read_text())
    data["scenario"] = str(ROOT / "data" / "scenarios" / "paper_fig7_collect.yaml")
    data["sweep"] = {"params.margin": [0.0, 0.2]}
    data["planners"] = ["tsp", {"name": "refine", "params": {"max_iterations": 30}}]
    data["replications"] = 12
    data["engine"] = engine
    path = tmp_path / f"{engine}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def check_columns(out: Path) -> pd.DataFrame:
    runs = pd.read_csv(out / "runs.csv")
    assert list(runs.columns[-len(COLLECT_COLUMNS) :]) == list(COLLECT_COLUMNS)
    assert (runs["mission"] == "collect").all()
    assert (runs["landed_uavs"] + runs["lost_uavs"] == 6).all()
    assert ((runs["lost_uavs"] == 0) == runs["success"]).all()
    assert (runs["carrier_wait_time"] >= 0).all()
    assert ((runs["max_airtime_fraction"] > 0) & (runs["max_airtime_fraction"] <= 1)).all()
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.columns[-len(COLLECT_SUMMARY) :]) == list(COLLECT_SUMMARY)
    low, mean, high = (summary[f"carrier_wait_time_{p}"] for p in ("ci95_low", "mean", "ci95_high"))
    assert ((low <= mean + 1e-9) & (mean <= high + 1e-9)).all()
    return runs


def test_a_collect_study_has_the_collect_columns_equal_on_both_engines(tmp_path: Path) -> None:
    frames = {}
    for engine in ("simpy", "batch"):
        out = tmp_path / engine
        run_study(study(tmp_path, engine), out, workers=1, report=False, progress=False)
        frames[engine] = check_columns(out)
    for name in ("landed_uavs", "lost_uavs"):
        assert (frames["simpy"][name] == frames["batch"][name]).all()
    for name in ("carrier_wait_time", "max_airtime_fraction", "makespan"):
        assert frames["simpy"][name].to_numpy() == pytest.approx(
            frames["batch"][name].to_numpy(), abs=1e-9
        )
