"""The rules of the report's figures and findings, each a function with a test.

- figures are chosen from the design (:func:`studies.report.choose_figures`);
- a success rate that does not vary is said in one sentence, not plotted;
- panel layouts leave no empty slot where one without exists;
- findings lead with the answer and no bullet is longer than 300 characters;
- on the shipped studies (their configs, with fewer replications), no two texts of a
  figure overlap and no legend sits on the data.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

from dessim.plots import legends_over_data, plan_figure, text_overlaps
from studies import analysis, plots
from studies.findings import collect_findings, significant_change
from studies.report import (
    GENERATED_NAME,
    FigureChoice,
    analyse,
    build_figures,
    choose_figures,
    constant_sentence,
    constant_value,
    instance_ratio_table,
)
from studies.runner import run_study
from studies.spec import cells, load_study
from studies.stats import compare, summarise
from studies.store import ResultsStore
from tests.helpers import ROOT


def test_grids_get_lines_over_each_swept_parameter_and_ecdfs_only_when_few_cells() -> None:
    one = choose_figures("grid", {"uav.range": 7}, False, 7, success_varies=False)
    assert one == [FigureChoice("sweep", "makespan", "uav.range"), FigureChoice("ecdf", "makespan")]
    three = choose_figures("grid", {"a": 2, "b": 3, "c": 3}, False, 18, success_varies=True)
    kinds = [(c.kind, c.metric, c.parameter) for c in three]
    assert ("sweep", "success", "a") in kinds and ("sweep", "makespan", "c") in kinds
    assert ("ecdf", "makespan", "") not in kinds  # 18 cells: no per-cell panel grid
    assert kinds[-1] == ("risk", "", "")
    wide = choose_figures("grid", {"a": 4, "b": 4, "c": 4}, False, 64, success_varies=False)
    assert {c.kind for c in wide} == {"aggregate"}  # 16 combinations of the others


def test_sampled_designs_get_scatter_and_influence_and_instance_sets_profiles() -> None:
    sobol = choose_figures("sobol", {"a": 256, "b": 256}, False, 256, success_varies=False)
    assert [c.kind for c in sobol] == ["scatter", "influence"]
    lhs = choose_figures("lhs", {"a": 64}, False, 64, success_varies=True)
    assert [c.kind for c in lhs] == ["scatter", "scatter", "influence", "risk"]
    sets = choose_figures("grid", {}, True, 22, success_varies=False)
    assert [c.kind for c in sets] == ["profile", "instance_ratios"]


def _summary(success: list[float]) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "cell": range(len(success)),
            "planner": ["a"] * len(success),
            "n": [100] * len(success),
            "success_rate": success,
        }
    )


def test_a_success_rate_that_does_not_vary_is_one_sentence_not_a_plot() -> None:
    assert constant_value(pd.Series([1.0, 1.0, float("nan")])) == 1.0
    assert constant_value(pd.Series([1.0, 0.99])) is None
    sentence = constant_sentence(_summary([1.0, 1.0, 1.0]), collect=False)
    assert sentence is not None and sentence.count(". ") == 0 and sentence.endswith(".")
    assert "is 1 for every planner in every cell (300 runs)" in sentence
    assert "every UAV landed" in str(constant_sentence(_summary([1.0]), collect=True))
    assert constant_sentence(_summary([1.0, 0.5]), collect=False) is None


def test_panel_layouts_leave_at_most_the_legends_slot_empty() -> None:
    assert plots.panel_grid(1) == (1, 1)
    assert plots.panel_grid(6) == (2, 3)
    assert plots.panel_grid(7) == (2, 4)  # one slot, for the legend
    assert plots.panel_grid(9) == (3, 3)
    assert plots.panel_grid(12) == (3, 4)
    assert plots.panel_grid(6, (3, 2)) == (3, 2)  # two factors: rows × columns


def test_success_axes_end_at_one() -> None:
    assert plots.success_limits(1.0)[1] == 1.0
    assert plots.success_limits(0.97)[0] < 0.9 < 0.97
    assert plots.success_limits(0.2)[0] < 0.0


def test_coinciding_lines_are_found() -> None:
    rows = pd.DataFrame(
        {
            "x": [1, 2, 1, 2, 1, 2],
            "planner": ["a", "a", "b", "b", "c", "c"],
            "success_rate": [1.0, 1.0, 1.0, 1.0, 0.5, 0.7],
        }
    )
    assert plots.coinciding_planners(rows, "x", "success_rate") == ["a", "b"]


def test_a_change_that_is_not_significant_is_not_reported_as_a_change() -> None:
    assert not significant_change((970.0, 972.0), (1000.0, 1000.0))
    assert significant_change((358.0, 887.0), (1000.0, 1000.0))
    summary = pd.DataFrame(
        {
            "planner": ["tsp"] * 2,
            "params.margin": [0.0, 0.2],
            "n": [1000, 1000],
            "success_rate": [0.973, 0.974],
            "makespan_mean": [85.0, 84.5],
        }
    )
    (bullet,) = collect_findings(summary, ["tsp"], "tsp")
    assert "from 97" not in bullet and "leaves success unchanged" in bullet


def test_bullets_are_cut_to_300_characters() -> None:
    items = [f"`tsp` 6.5 % at cell {k} (a long description of the cell {k})" for k in range(30)]
    text = analysis.bounded("Success falls below 99 % in 30 cells: ", items)
    assert len(text) <= analysis.MAX_FINDING and text.endswith("more).")


SHIPPED = ["dmax_sweep", "dmax_precision", "sensitivity", "instances", "collect_sweep"]


def _small(name: str, tmp_path: Path) -> Path:
    """A shipped study with few replications (and a smaller design or instance set),
    its relative paths resolved, so that all its figures are drawn in seconds."""
    source = ROOT / "configs" / f"{name}.yaml"
    data = yaml.safe_load(source.read_text(encoding="utf-8"))
    if isinstance(data.get("replications"), dict):
        data["replications"]["until"]["halfwidth"] = 0.02
        data["replications"]["min"] = 2
    else:
        data["replications"] = 24
    data.pop("traces", None)
    if "design" in data:
        data["design"]["samples"] = 64
    if "scenario" in data:
        data["scenario"] = str((source.parent / data["scenario"]).resolve())
    for entry in data.get("scenarios", []):
        if "generate" in entry:
            entry["generate"]["seeds"] = 3
            entry["generate"]["tasks"] = 12
        if "import" in entry:
            entry["import"]["path"] = str((source.parent / entry["import"]["path"]).resolve())
    for planner in data["planners"]:
        if isinstance(planner, dict) and "max_iterations" in planner.get("params", {}):
            planner["params"]["max_iterations"] = 20
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


@pytest.mark.slow  # plans and runs five small studies and draws every figure (≈ 1 min)
@pytest.mark.parametrize("name", SHIPPED)
def test_the_figures_of_the_shipped_studies_have_no_overlapping_texts(
    name: str, tmp_path: Path
) -> None:
    spec = load_study(_small(name, tmp_path))
    out = tmp_path / "out"
    run_study(spec, out, workers=1, report=False, progress=False)
    store = ResultsStore.existing(out)
    runs = store.runs_file(spec)
    summary = summarise(runs, spec.sweep_paths, spec.labels)
    comparisons = compare(runs, spec.sweep_paths, spec.labels)
    study_cells = cells(spec)
    result = analyse(spec, summary, comparisons, study_cells)
    assert all(len(line) <= analysis.MAX_FINDING for line in result.findings)
    assert result.findings[0].startswith("`") and "fastest planner" in result.findings[0]
    figures, _ = build_figures(spec, study_cells, summary, runs, result.influence)
    assert figures
    for entry in figures:
        figure = entry.build()
        assert len([ax for ax in figure.axes if ax.get_visible() and ax.axison]) <= 12
        assert text_overlaps(figure) == [], entry.name
        assert legends_over_data(figure) == [], entry.name
    if spec.instances:  # the named public instances are always in the ratio plot
        table = instance_ratio_table(summary, spec.reference)
        named = {i for i in summary["instance"].unique() if not GENERATED_NAME.match(str(i))}
        assert named and named <= set(table.index)
    cell = study_cells[-1]
    plan = store.load_plan(cell.label, spec.labels[-1]).plan
    figure = plan_figure(cell.scenario, plan)
    assert text_overlaps(figure) == [] and legends_over_data(figure) == []
