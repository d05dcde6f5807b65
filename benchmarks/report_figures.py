"""The report figures shown in docs/studies.md and the README's picture, from real studies.

Run as ``.venv/bin/python -m benchmarks.report_figures`` after the shipped studies have
run (``dessim study configs/NAME.yaml`` for dmax_sweep, sensitivity, instances and
collect_sweep; results in ``results/``). For each kind of figure the report chooses
(studies.report.choose_figures) it draws the figure of one shipped study with the
report's own code and writes ``docs/figures/study_<kind>.png``; it also writes
``docs/figures/readme_plan.png``, refine's plan of the Figure 7 mission at d_max =
15 m (the README's picture). Nothing is edited by hand.
"""

from __future__ import annotations

import sys
from pathlib import Path

from dessim import load_scenario, make_plan
from dessim.plots import plan_figure
from studies import plots
from studies.report import analyse, build_figures
from studies.spec import cells, load_study
from studies.stats import compare, summarise
from studies.store import ResultsStore

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
#: (results folder, figure file in its report, the name written under docs/figures).
CHOSEN = (
    ("dmax_sweep", "plots/makespan_vs_uav.range.png", "study_sweep.png"),
    ("dmax_sweep", "plots/makespan_ecdf.png", "study_ecdf.png"),
    ("collect-sweep", "plots/success_vs_params.margin.png", "study_success.png"),
    ("collect-sweep", "plots/risk_tradeoff.png", "study_risk.png"),
    ("sensitivity", "plots/makespan_vs_parameters.png", "study_scatter.png"),
    ("sensitivity", "plots/influence.png", "study_influence.png"),
    ("instances", "plots/performance_profile.png", "study_profile.png"),
    ("instances", "plots/instance_ratios.png", "study_instance_ratios.png"),
)


def study_figures(results: Path) -> None:
    for folder, name, target in CHOSEN:
        root = results / folder
        if not (root / "runs.parquet").is_file():
            sys.exit(f"{root}: no results; run its study first (dessim study configs/...)")
        store = ResultsStore.existing(root)
        spec = load_study(store.study_file)
        study_cells = cells(spec)
        runs = store.runs_file(spec)
        summary = summarise(runs, spec.sweep_paths, spec.labels)
        comparisons = compare(runs, spec.sweep_paths, spec.labels)
        influence = analyse(spec, summary, comparisons, study_cells).influence
        figures, _ = build_figures(spec, study_cells, summary, runs, influence)
        (entry,) = [f for f in figures if f.name == name]
        plots.save_figure(entry.build(), FIGURES / target, format="png")
        print(FIGURES / target)


def readme_plan() -> None:
    scenario = load_scenario(ROOT / "data" / "scenarios" / "paper_fig7.yaml").with_range(15.0)
    plan = make_plan(scenario, "refine", {"max_iterations": 100}).plan
    plan_figure(scenario, plan).savefig(FIGURES / "readme_plan.png", dpi=80)
    print(FIGURES / "readme_plan.png")


def main() -> None:
    readme_plan()
    study_figures(ROOT / "results")


if __name__ == "__main__":
    main()
