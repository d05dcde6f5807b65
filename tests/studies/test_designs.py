"""Designs beyond the grid, instance sets and replications until a precision target."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as scistats

from dessim.errors import InputError
from studies.analysis import first_order_sobol, instance_aggregate, profile_ratios
from studies.design import Design, Range, sample_points
from studies.grid import BLOCK_SIZE
from studies.runner import run_study
from studies.sequential import Moments, Precision, blocks_wanted, check_points, stopping_point
from studies.spec import study_from_mapping
from tests.helpers import FIG7

# --- the stopping rule -------------------------------------------------------------------


def _blocks(sigma: float, mean: float, count: int, planners: int = 1) -> list[list[Moments]]:
    """Blocks of a stream whose values alternate mean ± sigma: each block has mean ``mean``
    and population variance sigma² exactly, so n values have s² = n·sigma² / (n − 1)."""
    values = mean + sigma * np.where(np.arange(BLOCK_SIZE) % 2 == 0, 1.0, -1.0)
    return [[Moments.of(values)] * planners for _ in range(count)]


def _halfwidth(sigma: float, n: int) -> float:
    """By hand: t(0.975, n − 1) · s / √n with s = sigma·√(n / (n − 1))."""
    return float(scistats.t.ppf(0.975, n - 1)) * sigma / math.sqrt(n - 1)


def test_the_rule_stops_at_the_first_block_boundary_where_the_halfwidth_meets_the_target() -> None:
    # target: 1 % of a mean of 100 = 1.0 s. sigma = 12: at n = 512 the half-width is
    # 1.9646·12/√511 = 1.043 > 1; at n = 768 it is 1.9631·12/√767 = 0.851 ≤ 1.
    precision = Precision("makespan", 0.01, True, 200, 100_000)
    assert _halfwidth(12.0, 512) > 1.0 >= _halfwidth(12.0, 768)
    assert stopping_point(_blocks(12.0, 100.0, 2), precision) is None  # not decided yet
    assert stopping_point(_blocks(12.0, 100.0, 3), precision) == 768
    assert stopping_point(_blocks(12.0, 100.0, 9), precision) == 768  # extra blocks unused
    total = sum((b[0] for b in _blocks(12.0, 100.0, 3)), Moments(0, 0.0, 0.0))
    assert total.halfwidth() == pytest.approx(_halfwidth(12.0, 768), rel=1e-12)
    # min rounds up to a whole block: min 600 → first look at 768
    assert check_points(Precision("makespan", 0.01, True, 600, 2000))[:2] == [768, 1024]
    # an absolute target of 0.5 s needs 1.9604·12/√(n−1) ≤ 0.5: n − 1 ≥ 2213.6, n = 2304
    absolute = Precision("makespan", 0.5, False, 2, 100_000)
    assert stopping_point(_blocks(12.0, 100.0, 10), absolute) == 2304
    assert _halfwidth(12.0, 2048) > 0.5 >= _halfwidth(12.0, 2304)


def test_every_planner_must_meet_the_target_and_max_caps_the_cell() -> None:
    precision = Precision("makespan", 0.01, True, 200, 1000)
    noisy = _blocks(30.0, 100.0, 4)
    calm = _blocks(1.0, 100.0, 4)
    both = [[c[0], n[0]] for c, n in zip(calm, noisy, strict=True)]
    assert stopping_point([[c[0]] for c in calm], precision) == 256
    assert stopping_point(both, precision) == 1000  # the noisy planner never gets there
    assert check_points(precision) == [256, 512, 768, 1000]


def test_blocks_wanted_asks_for_what_the_variance_says_at_most_doubling() -> None:
    precision = Precision("makespan", 0.01, True, 200, 100_000)
    assert blocks_wanted([], precision) == 1
    # sigma 12, one block: n ≈ (1.97·12 / 1)² ≈ 558 → 3 blocks, capped at twice 1 = 2
    assert blocks_wanted(_blocks(12.0, 100.0, 1), precision) == 2
    assert blocks_wanted(_blocks(12.0, 100.0, 2), precision) == 3


def _until_study(tmp_path: Path) -> Path:
    path = tmp_path / "until.yaml"
    path.write_text(
        f"""
name: until
scenario: {FIG7}
planners: [lee2016, nearest]
sweep: {{uav.range: [10, 20, 30]}}
noise:
  carrier_speed: {{dist: truncnorm, cv: 0.1}}
  uav_speed: {{dist: truncnorm, cv: 0.2}}
  unload_time: {{dist: lognormal, cv: 0.3}}
replications: {{until: {{metric: makespan, halfwidth: 0.004, relative: true}}, min: 200, max: 3000}}
seed: 5
engine: batch
""",
        encoding="utf-8",
    )
    return path


def test_until_gives_the_same_counts_and_rows_for_any_worker_count_and_on_resume(
    tmp_path: Path,
) -> None:
    study = _until_study(tmp_path)
    one = run_study(study, tmp_path / "one", workers=1, report=False, progress=False)
    two = run_study(study, tmp_path / "two", workers=2, report=False, progress=False)
    runs_one = pd.read_parquet(one.out / "runs.parquet")
    runs_two = pd.read_parquet(two.out / "runs.parquet")
    pd.testing.assert_frame_equal(runs_one, runs_two)
    counts = runs_one.groupby(["cell", "planner"])["replication"].count()
    assert counts.groupby(level=0).nunique().eq(1).all()  # planners of a cell stop together
    assert counts.nunique() > 1 and counts.min() >= 256  # cells needed different counts
    # the count is where the rule says, computed here from the stored rows
    precision = Precision("makespan", 0.004, True, 200, 3000)
    for cell, group in runs_one.groupby("cell"):
        n = int(runs_one[runs_one["cell"] == cell]["replication"].max()) + 1
        for _, rows in group.groupby("planner"):
            values = rows.sort_values("replication")["makespan"].to_numpy()
            assert Moments.of(values).halfwidth() <= 0.004 * values.mean() or n == 3000
        earlier = [
            Moments.of(r.sort_values("replication")["makespan"].to_numpy()[: n - BLOCK_SIZE])
            for _, r in group.groupby("planner")
        ]
        if n - BLOCK_SIZE >= 256:
            assert not all(m.halfwidth() <= 0.004 * abs(m.mean) for m in earlier)
    # interrupted: drop the last parts (and runs.parquet), then resume
    parts = sorted((two.out / "parts").glob("cell*.parquet"))
    for path in parts[-3:]:
        path.unlink()
    (two.out / "runs.parquet").unlink()
    resumed = run_study(study, two.out, workers=2, resume=True, report=False, progress=False)
    assert resumed.computed > 0
    pd.testing.assert_frame_equal(pd.read_parquet(two.out / "runs.parquet"), runs_one)
    assert set(counts) <= set(check_points(precision))


# --- designs -------------------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(
    kind=st.sampled_from(["sobol", "lhs"]),
    samples=st.integers(1, 70),
    seed=st.integers(0, 2**32),
    low=st.floats(0.01, 100.0),
    span=st.floats(0.01, 1000.0),
)
def test_designs_are_reproducible_and_within_their_bounds(
    kind: str, samples: int, seed: int, low: float, span: float
) -> None:
    design = Design(kind, samples, seed)  # type: ignore[arg-type]
    axes: list[tuple[str, Range | tuple[str, ...]]] = [
        ("a", Range(low, low + span)),
        ("b", Range(low, low + span, log=True)),
        ("c", ("x", "y", "z")),
    ]
    first = sample_points(design, axes)
    assert first == sample_points(design, axes)
    assert len(first) == samples
    for point in first:
        values = dict(point)
        assert low <= float(values["a"]) <= low + span
        assert low <= float(values["b"]) <= low + span
        assert values["c"] in ("x", "y", "z")


def test_lhs_uses_every_stratum_once_and_sobol_differs_by_seed() -> None:
    points = sample_points(Design("lhs", 10, 3), [("a", Range(0.0, 10.0))])
    strata = sorted(int(dict(p)["a"]) for p in points)
    assert strata == list(range(10))
    one = sample_points(Design("sobol", 16, 1), [("a", Range(0.0, 1.0))])
    two = sample_points(Design("sobol", 16, 2), [("a", Range(0.0, 1.0))])
    assert one != two
    grid = Range(1.0, 100.0, log=True, count=3).grid_values()
    assert grid == pytest.approx((1.0, 10.0, 100.0))


def _spec(**changes: object) -> dict[str, object]:
    data: dict[str, object] = {
        "scenario": str(FIG7),
        "planners": ["nearest"],
        "replications": 2,
        "name": "d",
    }
    data.update(changes)
    return data


def test_a_sampled_study_has_its_cells_and_round_trips() -> None:
    spec = study_from_mapping(
        _spec(
            design={"kind": "lhs", "samples": 12, "seed": 4},
            sweep={"uav.range": {"low": 10, "high": 30}, "noise.uav_speed.cv": [0.0, 0.1]},
            noise={"uav_speed": {"dist": "truncnorm", "cv": 0.1}},
        ),
        "s.yaml",
    )
    assert spec.cell_count == 12
    again = study_from_mapping(spec.to_mapping(), "s.yaml")
    assert again.points == spec.points


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"sweep": {"uav.range": {"low": 10, "high": 30}}}, "sweep.uav.range.count"),
        ({"sweep": {"uav.range": {"low": 30, "high": 10, "count": 3}}}, "sweep.uav.range"),
        ({"design": {"kind": "sobol"}, "sweep": {"uav.range": [10, 20]}}, "design"),
        ({"scenarios": [str(FIG7)]}, "scenarios"),
        (
            {"replications": {"until": {"halfwidth": 0.1}, "min": 500, "max": 300}},
            "replications.min",
        ),
    ],
)
def test_bad_designs_are_refused_naming_the_field(changes: dict[str, object], field: str) -> None:
    with pytest.raises(InputError) as caught:
        study_from_mapping(_spec(**changes), "s.yaml")
    assert caught.value.field == field


# --- instance sets -------------------------------------------------------------------------


def test_instance_sets_from_generate_and_files(tmp_path: Path) -> None:
    data = _spec(
        scenarios=[{"generate": {"tasks": [3, 4], "seeds": 2}}, str(FIG7)],
        sweep={"uav.range": [40, 50]},
    )
    del data["scenario"]
    spec = study_from_mapping(data, str(tmp_path / "s.yaml"), tmp_path / "s.yaml")
    names = [i.name for i in spec.instances]
    assert names == ["random-m3-s0", "random-m3-s1", "random-m4-s0", "random-m4-s1", "paper_fig7"]
    assert spec.sweep_paths == ("instance", "uav.range") and spec.cell_count == 10
    data["scenarios"] = [{"glob": "nothing/*.yaml", "optional": True}, str(FIG7)]
    assert len(study_from_mapping(data, "s.yaml", tmp_path / "s.yaml").instances) == 1
    data["scenarios"] = [{"glob": "nothing/*.yaml"}]
    with pytest.raises(InputError, match="no file matches"):
        study_from_mapping(data, "s.yaml", tmp_path / "s.yaml")


def test_instance_aggregate_on_a_hand_made_table() -> None:
    # three problems; mean makespans (s):  ref   a    b
    #   cell 0                               10   5   20
    #   cell 1                               10  20   10   (ref and b tie)
    #   cell 2                               10  10   40   (ref and a tie)
    means = {0: (10, 5, 20), 1: (10, 20, 10), 2: (10, 10, 40)}
    summary = pd.DataFrame(
        [
            {"cell": c, "planner": p, "makespan_mean": float(v)}
            for c, row in means.items()
            for p, v in zip(("ref", "a", "b"), row, strict=True)
        ]
    )
    table = instance_aggregate(summary, "ref").set_index("planner")
    assert table.loc["a", "ratio_mean"] == pytest.approx((0.5 + 2.0 + 1.0) / 3)
    assert table.loc["a", "ratio_geomean"] == pytest.approx(1.0)  # (0.5·2·1)^(1/3)
    assert table.loc["b", "ratio_geomean"] == pytest.approx((2.0 * 1.0 * 4.0) ** (1 / 3))
    assert list(table["wins"]) == [2, 2, 1]  # ref: cells 1, 2; a: cells 0, 2; b: cell 1
    low, high = scistats.binomtest(2, 3).proportion_ci(method="wilson")
    assert table.loc["ref", "win_ci95_low"] == pytest.approx(low)
    assert table.loc["ref", "win_ci95_high"] == pytest.approx(high)
    ratios = profile_ratios(summary)
    assert ratios.to_numpy()[0].tolist() == pytest.approx([2.0, 1.0, 4.0])
    assert ratios.to_numpy()[2].tolist() == pytest.approx([1.0, 1.0, 4.0])


def test_first_order_sobol_finds_the_parameter_that_matters() -> None:
    rng = np.random.default_rng(1)
    x1, x2 = rng.uniform(size=512), rng.uniform(size=512)
    y = 4.0 * x1 + 0.1 * rng.normal(size=512)  # analytic S1: x1 ≈ 0.994, x2 = 0
    assert first_order_sobol(x1, y) == pytest.approx(0.99, abs=0.02)
    assert first_order_sobol(x2, y) < 0.03


# --- bad input: exit 2, one line naming the file and the field --------------------------

GOOD = f"""
name: good
scenario: {FIG7}
planners: [nearest]
sweep:
  uav.range: [10, 15]
replications: 10
seed: 1
"""

BAD = [
    ("range without count", ("[10, 15]", "{low: 10, high: 30}"), "sweep.uav.range.count"),
    ("low above high", ("[10, 15]", "{low: 30, high: 10, count: 2}"), "low must be below"),
    ("log from 0", ("[10, 15]", "{low: 0, high: 30, log: true, count: 2}"), "log range"),
    ("sobol without samples", ("seed: 1", "seed: 1\ndesign: {kind: sobol}"), "design"),
    ("unknown design", ("seed: 1", "seed: 1\ndesign: {kind: halton}"), "design.kind"),
    (
        "count in a sobol design",
        ("[10, 15]", "{low: 10, high: 30, count: 2}\ndesign: {kind: sobol, samples: 4}"),
        "count is for grid",
    ),
    ("both scenario and scenarios", ("seed: 1", f"seed: 1\nscenarios: [{FIG7}]"), "not both"),
    ("no matching instance", (f"scenario: {FIG7}", "scenarios: {glob: none/*.yaml}"), "no file"),
    ("twice the same instance", (f"scenario: {FIG7}", f"scenarios: [{FIG7}, {FIG7}]"), "unique"),
    (
        "unknown generate key",
        (f"scenario: {FIG7}", "scenarios: {generate: {tasks: 3, sizes: 4}}"),
        "scenarios.generate: unknown key",
    ),
    (
        "min above max",
        ("replications: 10", "replications: {until: {halfwidth: 0.1}, min: 900, max: 300}"),
        "replications.min",
    ),
    (
        "zero halfwidth",
        ("replications: 10", "replications: {until: {halfwidth: 0}, min: 2, max: 300}"),
        "halfwidth",
    ),
    (
        "trace beyond min",
        (
            "replications: 10",
            "replications: {until: {halfwidth: 0.1}, min: 20, max: 300}\n"
            "traces: {replications: [25]}",
        ),
        "traces",
    ),
]


@pytest.mark.parametrize(("change", "expected"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_a_bad_design_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: tuple[str, str], expected: str
) -> None:
    from dessim.cli import main

    path = tmp_path / "study.yaml"
    path.write_text(GOOD.replace(*change), encoding="utf-8")
    status = main(["study", str(path), "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert status == 2, captured.err
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"error: {path}"), lines[0]
    assert expected in lines[0], lines[0]
    assert "Traceback" not in captured.err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # plans 64 cells × 2 planners and draws the whole report (≈ 20 s)
def test_the_report_of_a_sampled_design_opens_with_findings_and_ranks_the_parameters(
    tmp_path: Path,
) -> None:
    study = tmp_path / "sampled.yaml"
    study.write_text(
        f"""
name: sampled
scenario: {FIG7}
planners: [nearest, tsp]
design: {{kind: sobol, samples: 64, seed: 3}}
sweep:
  uav.range: {{low: 10, high: 35}}
  uav.speed: {{low: 0.5, high: 2.0, log: true}}
  carrier.unload: {{choices: [per_stop, per_uav]}}
replications: 2
engine: batch
""",
        encoding="utf-8",
    )
    run = run_study(study, tmp_path / "out", workers=1, progress=False)
    assert run.report is not None
    text = run.report.read_text(encoding="utf-8")
    assert text.index("## Findings") < text.index("## Summary")
    assert "is the fastest planner: lowest mean makespan in" in text and "of 64 cells" in text
    assert "(the first 60 of 128 rows; every row is in `summary.csv`)" in text
    figures = text.count("![")
    assert text.count("*Figure ") == figures - len(
        list((run.out / "plots" / "plans").glob("*.png"))
    )
    assert len(list((run.out / "plots" / "plans").glob("*.png"))) == 8 * 2  # 8 cells
    influence = pd.read_csv(run.out / "influence.csv")
    assert set(influence["parameter"]) == {"uav.range", "uav.speed"}  # strings left out
    assert influence["sobol_first"].between(0, 1).all()
    speed = influence[(influence["planner"] == "nearest") & (influence["parameter"] == "uav.speed")]
    assert float(speed["src"].iloc[0]) < 0  # faster UAVs, shorter missions
