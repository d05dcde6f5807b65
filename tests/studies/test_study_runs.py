"""Study runs: identical whatever runs them, the noiseless case, statistics from the runs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from scipy import stats as scipy_stats

from dessim.cli import main
from planners import planner_names
from studies.grid import BLOCK_SIZE, block_factors
from studies.runner import run_study
from studies.spec import StudySpec, cells, study_from_mapping
from tests.helpers import FIG7

SCENARIO = FIG7
NOISE = {
    "carrier_speed": {"dist": "truncnorm", "cv": 0.1},
    "uav_speed": {"dist": "truncnorm", "cv": 0.15},
    "unload_time": {"dist": "lognormal", "cv": 0.2},
}
#: Every built-in planner present (lee2016 and tsp join nearest when registered), plus
#: nearest with a margin so a paired comparison always exists.
PLANNERS: list[Any] = [name for name in ("lee2016", "tsp") if name in planner_names()]
if "refine" in planner_names():  # an iteration limit, not a time limit: reproducible plans
    PLANNERS.append({"name": "refine", "params": {"max_iterations": 20}})
PLANNERS += ["nearest", {"name": "nearest", "params": {"margin": 0.1}, "label": "nearest-m10"}]


def study(**changes: Any) -> StudySpec:
    data: dict[str, Any] = {
        "name": "t",
        "scenario": str(SCENARIO),
        "set": {"uav.battery": "endurance"},
        "planners": PLANNERS,
        "sweep": {"uav.range": [10, 15]},
        "noise": NOISE,
        "replications": BLOCK_SIZE + 40,  # the last block is used in part
        "seed": 7,
    }
    data.update(changes)
    return study_from_mapping(data, "<test>", SCENARIO)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, pd.DataFrame]:
    """One in-process run (no plots), shared by the tests that read its outputs."""
    out = tmp_path_factory.mktemp("reference")
    spec = study(traces={"replications": [0, 290]})
    result = run_study(spec, out, workers=1, report=False, progress=False)
    return out, pd.read_parquet(out / "runs.parquet").assign(_run=result.runs)


@pytest.mark.slow
def test_runs_hold_one_row_per_cell_planner_replication(
    reference: tuple[Path, pd.DataFrame],
) -> None:
    _, runs = reference
    spec = study()
    assert list(runs.columns[:-1]) == [
        "cell", "uav.range", "planner", "replication", "study_seed", "makespan",
        "carrier_distance", "success", "failed_uavs", "planned_makespan",
    ]  # fmt: skip
    assert len(runs) == 2 * len(PLANNERS) * spec.replications
    assert not runs.duplicated(["cell", "planner", "replication"]).any()
    assert set(runs["replication"]) == set(range(spec.replications))
    assert (runs["study_seed"] == 7).all()
    assert runs.groupby("cell")["uav.range"].first().tolist() == [10, 15]
    csv = pd.read_csv(reference[0] / "runs.csv")
    pd.testing.assert_frame_equal(csv, runs.drop(columns="_run"), check_dtype=False)


@pytest.mark.slow
def test_stored_plans_carry_no_lower_bound(reference: tuple[Path, pd.DataFrame]) -> None:
    """A study plans each cell without the stop-structure bound (docs/formats.md): its
    plan files have the prediction's makespan and distance, and no ``lower_bound``."""
    plans = sorted((reference[0] / "plans").glob("*.json"))
    assert plans
    for path in plans:
        predicted = json.loads(path.read_text(encoding="utf-8"))["predicted"]
        assert set(predicted) == {"makespan", "carrier_distance"}, path.name


@pytest.mark.slow
def test_one_and_two_workers_give_identical_runs(
    reference: tuple[Path, pd.DataFrame], tmp_path: Path
) -> None:
    run_study(study(), tmp_path, workers=2, report=False, progress=False)
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "runs.parquet"),
        reference[1].drop(columns="_run"),
        check_exact=True,
    )


@pytest.mark.slow
def test_a_dask_cluster_gives_identical_runs(
    reference: tuple[Path, pd.DataFrame], tmp_path: Path
) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=":0",
    ) as cluster:  # fmt: skip
        result = run_study(
            study(), tmp_path, scheduler=cluster.scheduler_address, report=False, progress=False
        )
    assert result.executor.startswith("Dask scheduler tcp://127.0.0.1")
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "runs.parquet"),
        reference[1].drop(columns="_run"),
        check_exact=True,
    )


@pytest.mark.slow
def test_replications_use_the_rows_of_their_block_for_every_planner(
    reference: tuple[Path, pd.DataFrame],
) -> None:
    """Common random numbers: replication r of a cell re-simulated from row r % 256 of
    block r // 256 gives the stored makespan for every planner."""
    from dessim.plan import load_plan
    from dessim.simulation import simulate

    out, runs = reference
    spec = study()
    cell = cells(spec)[1]
    for replication in (3, 290, BLOCK_SIZE + 39):
        block = block_factors(cell.noise, 7, 1, replication // BLOCK_SIZE, 6)
        for label in spec.labels:
            plan = load_plan(out / "plans" / f"cell001-{label}.json")
            outcome = simulate(cell.scenario, plan, block.row(replication % BLOCK_SIZE))
            row = runs[
                (runs.cell == 1) & (runs.planner == label) & (runs.replication == replication)
            ]
            assert row["makespan"].item() == outcome.makespan
            assert row["success"].item() == outcome.success


@pytest.mark.slow
def test_a_noiseless_study_reproduces_every_deterministic_makespan(tmp_path: Path) -> None:
    from planners import make_plan

    spec = study(noise=None, replications=3, sweep={"uav.range": [8, 15, 30]}, set={})
    run_study(spec, tmp_path, workers=1, report=False, progress=False)
    runs = pd.read_parquet(tmp_path / "runs.parquet")
    for cell in cells(spec):
        for entry, params in zip(spec.planners, cell.params, strict=True):
            result = make_plan(cell.scenario, entry.name, params)
            rows = runs[(runs.cell == cell.index) & (runs.planner == entry.label)]
            assert len(rows) == 3
            np.testing.assert_allclose(rows["makespan"], result.prediction.makespan, atol=1e-9)
            np.testing.assert_allclose(rows["planned_makespan"], result.prediction.makespan)
            np.testing.assert_allclose(
                rows["carrier_distance"], result.prediction.carrier_distance, atol=1e-9
            )
            assert rows["success"].all() and (rows["failed_uavs"] == 0).all()


@pytest.mark.slow
def test_the_summary_agrees_with_statistics_recomputed_from_runs(
    reference: tuple[Path, pd.DataFrame],
) -> None:
    out, runs = reference
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 2 * len(PLANNERS)
    for _, row in summary.iterrows():
        group = runs[(runs.cell == row["cell"]) & (runs.planner == row["planner"])]
        makespan = group["makespan"].to_numpy()
        n = makespan.size
        assert row["n"] == n
        assert row["makespan_mean"] == pytest.approx(makespan.mean(), rel=1e-12)
        assert row["makespan_std"] == pytest.approx(makespan.std(ddof=1), rel=1e-12)
        low, high = scipy_stats.t.interval(
            0.95, n - 1, loc=makespan.mean(), scale=scipy_stats.sem(makespan)
        )
        assert (row["makespan_ci95_low"], row["makespan_ci95_high"]) == pytest.approx(
            (low, high), rel=1e-12
        )
        assert row["makespan_p50"] == pytest.approx(np.median(makespan), rel=1e-12)
        assert row["makespan_p95"] == pytest.approx(np.quantile(makespan, 0.95), rel=1e-12)
        successes = int(group["success"].sum())
        assert row["success_rate"] == pytest.approx(successes / n)
        wilson = scipy_stats.binomtest(successes, n).proportion_ci(0.95, method="wilson")
        assert row["success_ci95_low"] == pytest.approx(wilson.low, abs=1e-12)
        assert row["success_ci95_high"] == pytest.approx(wilson.high, abs=1e-12)
        assert row["carrier_distance_mean"] == pytest.approx(group["carrier_distance"].mean())
    # the endurance battery and cv 0.15 make some UAVs run dry: the rates are not all 1
    assert summary["success_rate"].min() < 1.0


@pytest.mark.slow
def test_comparisons_are_paired_differences_from_the_first_planner(
    reference: tuple[Path, pd.DataFrame],
) -> None:
    out, runs = reference
    comparisons = pd.read_csv(out / "comparisons.csv")
    reference_label = study().reference
    assert len(comparisons) == 2 * (len(PLANNERS) - 1)
    assert (comparisons["reference"] == reference_label).all()
    for _, row in comparisons.iterrows():
        cell = runs[runs.cell == row["cell"]]
        mine = cell[cell.planner == row["planner"]].sort_values("replication")["makespan"]
        base = cell[cell.planner == reference_label].sort_values("replication")["makespan"]
        test = scipy_stats.ttest_rel(mine.to_numpy(), base.to_numpy())
        interval = test.confidence_interval(0.95)
        assert row["makespan_diff_mean"] == pytest.approx(
            (mine.to_numpy() - base.to_numpy()).mean()
        )
        assert (row["makespan_diff_ci95_low"], row["makespan_diff_ci95_high"]) == pytest.approx(
            (interval.low, interval.high), rel=1e-9
        )


@pytest.mark.slow
def test_the_report_is_built_from_stored_runs_and_links_existing_plots(
    reference: tuple[Path, pd.DataFrame], capsys: pytest.CaptureFixture[str]
) -> None:
    out, _ = reference
    assert not (out / "report.md").exists()  # the run skipped the report
    before = (out / "summary.csv").read_text()
    assert main(["report", str(out), "--workers", "2"]) == 0
    assert "report written to" in capsys.readouterr().out
    assert (out / "summary.csv").read_text() == before
    text = (out / "report.md").read_text()
    assert "## Summary" in text and "## Paired comparisons with" in text
    images = [part.split(")")[0] for line in text.splitlines() for part in line.split("](")[1:]]
    assert "plots/makespan_vs_uav.range.png" in images
    assert "plots/risk_tradeoff.png" in images
    assert "plots/plans/cell001-nearest.png" in images
    for image in images:
        assert (out / image).is_file(), image


@pytest.mark.slow
def test_traces_are_written_for_the_listed_replications(
    reference: tuple[Path, pd.DataFrame],
) -> None:
    from mcap.reader import make_reader

    out, _ = reference
    names = sorted(p.name for p in (out / "traces").iterdir())
    expected = sorted(
        f"cell{c:03d}-{label}-r{r}.mcap" for c in (0, 1) for label in study().labels
        for r in (0, 290)
    )  # fmt: skip
    assert names == expected
    with (out / "traces" / "cell001-nearest-r290.mcap").open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count > 0


@pytest.mark.slow
def test_an_existing_directory_is_not_overwritten(
    reference: tuple[Path, pd.DataFrame], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    study_file = tmp_path / "s.yaml"
    study_file.write_text(
        f"name: s\nscenario: {SCENARIO}\nplanners: [nearest]\nreplications: 2\n", encoding="utf-8"
    )
    out = tmp_path / "out"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    assert main(["study", str(study_file), "--out", str(out)]) == 2
    assert main(["study", str(study_file), "--out", str(out), "--force"]) == 2  # not ours
    assert (out / "precious.txt").read_text() == "keep me"
    assert "refusing to delete" in capsys.readouterr().err
    fresh = tmp_path / "fresh"
    assert main(["study", str(study_file), "--out", str(fresh)]) == 0
    assert main(["study", str(study_file), "--out", str(fresh)]) == 2
    assert main(["study", str(study_file), "--out", str(fresh), "--force"]) == 0
    changed = tmp_path / "changed.yaml"
    changed.write_text(study_file.read_text().replace("replications: 2", "replications: 3"))
    assert main(["study", str(changed), "--out", str(fresh), "--resume"]) == 2
    assert "'replications' differs" in capsys.readouterr().err


def test_swept_margin_and_noise_reach_plans_and_draws(tmp_path: Path) -> None:
    names = [p for p in PLANNERS if isinstance(p, str)]  # those that leave margin free
    spec = study(
        planners=names,
        set={"uav.range": 15},
        sweep={"params.margin": [0.0, 0.2], "noise.uav_speed.cv": [0.0, 0.2]},
        replications=50,
    )
    run_study(spec, tmp_path, workers=1, report=False, progress=False)
    from dessim.plan import load_plan

    for name in names:  # the margin applies to every planner (they all have it)
        assert load_plan(tmp_path / "plans" / f"cell002-{name}.json").params["margin"] == 0.2
        assert load_plan(tmp_path / "plans" / f"cell001-{name}.json").params["margin"] == 0.0
    runs = pd.read_parquet(tmp_path / "runs.parquet")
    assert list(runs.columns[1:3]) == ["params.margin", "noise.uav_speed.cv"]
    assert cells(spec)[1].noise.uav_speed.cv == 0.2
    assert cells(spec)[0].noise.uav_speed.cv == 0.0


@pytest.mark.slow
def test_the_batch_engine_agrees_with_simpy(
    reference: tuple[Path, pd.DataFrame], tmp_path: Path
) -> None:
    run_study(study(engine="batch"), tmp_path, workers=1, report=False, progress=False)
    batch = pd.read_parquet(tmp_path / "runs.parquet")
    simpy_runs = reference[1].drop(columns="_run")
    np.testing.assert_allclose(batch["makespan"], simpy_runs["makespan"], atol=1e-9)
    assert (batch["success"] == simpy_runs["success"]).all()
    assert (batch["failed_uavs"] == simpy_runs["failed_uavs"]).all()


@pytest.mark.slow
def test_the_report_names_plans_that_are_not_proven(tmp_path: Path) -> None:
    spec = study(
        planners=["nearest", {"name": "exact", "params": {"time_limit": 0.001}}],
        sweep={"uav.range": [15]},
        noise=None,
        replications=2,
    )
    run_study(spec, tmp_path, workers=1, report=True, progress=False)
    text = (tmp_path / "report.md").read_text()
    stats = json.loads(next((tmp_path / "plans").rglob("*exact*.json")).read_text())["stats"]
    assert stats["proven"] == 0.0
    assert "`exact` at " in text
    assert f"NOT PROVEN, gap {100 * stats['gap']:.2f} %" in text
