"""A study's ``policies:`` axis: every planner entry under each policy on the same draws,
the operated run columns, the paired report section, fault sweeps, and one-line refusals
(the batch engine, an unknown policy or parameter)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from dessim.cli import main
from studies import run_study
from studies.spec import study_from_mapping
from tests.helpers import FIG7, assert_refused


def study(**changes: Any) -> dict[str, Any]:
    data: dict[str, Any] = {
        "name": "ops",
        "scenario": str(FIG7),
        "set": {"uav.battery": "endurance", "carrier.uavs": 10},
        "planners": ["nearest"],
        "policies": ["open_loop", "guard", "spare"],
        "sweep": {"noise.faults.uav_failure.rate": [0.0, 0.02]},
        "noise": {"uav_speed": {"dist": "lognormal", "cv": 0.2}},
        "replications": 6,
        "seed": 3,
    }
    data.update(changes)
    return data


def test_the_axis_expands_each_planner_under_each_policy() -> None:
    spec = study_from_mapping(study(planners=["nearest", "tsp"]), "s.yaml")
    assert spec.labels == (
        "nearest.open_loop", "nearest.guard", "nearest.spare",
        "tsp.open_loop", "tsp.guard", "tsp.spare",
    )  # fmt: skip
    assert spec.operated and spec.policies[1] == ("guard", {})
    again = study_from_mapping(spec.to_mapping(), "again.yaml")  # the resolved study runs
    assert again.labels == spec.labels and again.policies == spec.policies


def test_a_study_without_policies_or_faults_is_not_operated() -> None:
    plain = study(policies=None, sweep={})
    del plain["policies"]
    assert not study_from_mapping(plain, "s.yaml").operated


def test_runs_are_paired_and_carry_the_operated_columns(tmp_path: Path) -> None:
    spec = study_from_mapping(study(), str(tmp_path / "s.yaml"))
    run_study(spec, tmp_path / "out", workers=1, progress=False)
    runs = pd.read_parquet(tmp_path / "out" / "runs.parquet")
    for column in ("policy", "tasks_served", "tasks_served_fraction", "mission_time",
                   "policy_actions", "faults_uav_failure", "faults_launch_failure"):  # fmt: skip
        assert column in runs.columns
    assert (runs["mission_time"] <= runs["makespan"] + 1e-9).all()
    assert (runs.loc[runs["policy"] == "open_loop", "policy_actions"] == 0).all()
    # the same faults for every policy of a replication (failure draws by task): the
    # open-loop and guard runs of a replication meet faults on the same tasks at most
    faulty = runs[runs["noise.faults.uav_failure.rate"] > 0]
    assert faulty["faults_uav_failure"].sum() > 0
    assert (runs[runs["noise.faults.uav_failure.rate"] == 0]["faults_uav_failure"] == 0).all()
    report = (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
    findings = report.split("## Findings\n\n", 1)[1]
    assert findings.startswith("- `nearest.guard` against open loop, paired over 12 runs")
    assert "## Policies" in report and "plots/policies_gain.png" in report
    assert (tmp_path / "out" / "plots" / "policies_gain.png").is_file()


def test_the_batch_engine_refuses_policies_in_one_line(tmp_path: Path, capsys: Any) -> None:
    import yaml

    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(study(engine="batch")), encoding="utf-8")
    status = main(["validate", str(path)])
    assert_refused(status, capsys.readouterr().err, str(path), "engine", "batch")


@pytest.mark.parametrize(
    ("change", "fragments"),
    [
        ({"policies": ["gaurd"]}, ("policies[0].name", "did you mean 'guard'")),
        ({"policies": [{"name": "guard", "params": {"q": 2}}]}, ("policies[0].params", "q")),
        ({"policies": [{"name": "spare", "params": {"x": 1}}]}, ("unknown parameter 'x'",)),
        ({"sweep": {"noise.faults.uav_falure.rate": [0.1]}}, ("noise.faults.FAULT",)),
    ],
)
def test_bad_policy_entries_are_refused(
    tmp_path: Path, capsys: Any, change: dict[str, Any], fragments: tuple[str, ...]
) -> None:
    import yaml

    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(study(**change)), encoding="utf-8")
    assert_refused(main(["validate", str(path)]), capsys.readouterr().err, *fragments)
