"""The study report: summary.csv, comparisons.csv, the plots and report.md, from stored runs.

Everything here is computed from runs.parquet, the resolved study.yaml and the
plans/ of a results directory, so ``dessim report DIR`` rebuilds the same
report without simulating anything. Times are seconds, distances metres.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd
import yaml
from matplotlib.figure import Figure

from dessim.plan import Plan
from dessim.scenario import Scenario
from studies import plots
from studies.executors import LocalPoolExecutor, available_cores
from studies.grid import Cell, cells
from studies.manifest import ResultsLock
from studies.spec import StudySpec, load_study
from studies.stats import Runs, cell_frames, compare, summarise
from studies.store import STUDY_FILE, ResultsStore

REPORT_FILE = "report.md"
SUMMARY_FILE = "summary.csv"
COMPARISONS_FILE = "comparisons.csv"
#: At most this many small panels in one figure (facets, per-cell ECDFs).
MAX_PANELS = 16


def _grid(count: int) -> tuple[int, int]:
    columns = min(count, 4)
    return math.ceil(count / columns), columns


def _facets(summary: pd.DataFrame, others: Sequence[str]) -> list[tuple[str, pd.DataFrame]]:
    if not others:
        return [("", summary)]
    result = []
    for key, group in summary.groupby(list(others), sort=False):
        values = key if isinstance(key, tuple) else (key,)
        title = ", ".join(f"{o}={v}" for o, v in zip(others, values, strict=True))
        result.append((title, group))
    return result


def _sweep_figure(
    summary: pd.DataFrame, parameter: str, others: Sequence[str], kind: str, path: Path
) -> None:
    draw = plots.plot_makespan_sweep if kind == "makespan" else plots.plot_success_sweep
    facets = _facets(summary, others)
    if len(facets) > MAX_PANELS:  # too many panels: one axes, a line per combination
        figure = Figure(figsize=(8, 5))
        draw(summary, parameter, others, ax=figure.add_subplot())
    else:
        rows, columns = _grid(len(facets))
        figure = Figure(figsize=(5.2 * columns, 3.8 * rows))
        axes = figure.subplots(rows, columns, squeeze=False, sharey=True)
        for ax, (title, group) in zip(axes.flat, facets, strict=False):
            draw(group, parameter, ax=ax)
            if title:
                ax.set_title(title, fontsize="small")
        for ax in list(axes.flat)[len(facets) :]:
            ax.set_visible(False)
    plots.save_figure(figure, path)


def _ecdf_figure(runs: Runs, study_cells: Sequence[Cell], path: Path) -> None:
    shown = list(study_cells)[:MAX_PANELS]
    rows, columns = _grid(len(shown))
    figure = Figure(figsize=(4.2 * columns, 3.2 * rows))
    axes = figure.subplots(rows, columns, squeeze=False, sharex=True)
    by_cell = cell_frames(runs, {cell.index for cell in shown})
    for ax, cell in zip(axes.flat, shown, strict=False):
        plots.plot_makespan_ecdf(by_cell[cell.index], ax=ax, title=cell.describe())
    for ax in list(axes.flat)[len(shown) :]:
        ax.set_visible(False)
    plots.save_figure(figure, path)


def draw_figures(
    store: ResultsStore,
    spec: StudySpec,
    study_cells: Sequence[Cell],
    summary: pd.DataFrame,
    runs: Runs,
) -> list[tuple[str, str]]:
    """Every summary figure as (caption, path relative to the results directory)."""
    store.add_directory(store.plots)
    figures: list[tuple[str, str]] = []
    sweep = spec.sweep_paths
    for parameter in sweep:
        others = [p for p in sweep if p != parameter]
        for kind, caption in (
            ("makespan", f"Makespan against {parameter} (mean, 95 % band; dashed: planned)"),
            ("success", f"Success rate against {parameter} (Wilson 95 % band)"),
        ):
            name = f"plots/{kind}_vs_{parameter}.png"
            store.write(name, functools.partial(_sweep_figure, summary, parameter, others, kind))
            figures.append((caption, name))
    count = len(study_cells)
    caption = "Distribution of makespan per planner (ECDF), one panel per cell"
    if count > MAX_PANELS:
        caption += f" (the first {MAX_PANELS} of {count} cells)"
    store.write("plots/makespan_ecdf.png", lambda path: _ecdf_figure(runs, study_cells, path))
    figures.append((caption, "plots/makespan_ecdf.png"))
    figure = Figure(figsize=(6.4, 4.4))
    along = sweep[-1] if sweep else None
    plots.plot_risk_tradeoff(summary, along, list(sweep[:-1]), ax=figure.add_subplot())
    store.write("plots/risk_tradeoff.png", lambda path: plots.save_figure(figure, path))
    figures.append(
        (
            "Risk trade-off: success rate against mean makespan, one point per cell",
            "plots/risk_tradeoff.png",
        )
    )
    return figures


def _save_plan_figure(job: tuple[Scenario, Plan, Path]) -> None:
    from dessim.plots import save_plan_figure  # the plan plot lives with the mission model

    scenario, plan, png_path = job
    save_plan_figure(scenario, plan, png_path)


def draw_plan_figures(
    store: ResultsStore, spec: StudySpec, study_cells: Sequence[Cell], workers: int | None = None
) -> list[tuple[str, str, str]]:
    """The plan plot of every planner at every cell: (cell, planner, relative path).

    The plans are read here, so a missing or damaged plan file is an InputError naming
    it before any drawing starts. A plan figure (3D and top view) takes a good part of
    a second to render, so they are drawn on ``workers`` processes (default all cores)."""
    directory = store.add_directory(store.plots / "plans")
    jobs: list[tuple[Scenario, Plan, Path]] = []
    drawn = []
    for cell in study_cells:
        for label in spec.labels:
            png = directory / f"{cell.label}-{label}.png"
            plan = store.load_plan(cell.label, label).plan
            jobs.append((cell.scenario, plan, png))
            drawn.append((cell.label, label, store.relative(png)))
    store.manifest.expect(name for _, _, name in drawn)  # the workers write them
    count = min(workers or available_cores(), len(jobs))
    if count <= 1:
        for job in jobs:
            _save_plan_figure(job)
    else:
        with contextlib.closing(LocalPoolExecutor(count)) as pool:
            for _ in pool.run(_save_plan_figure, jobs):
                pass
    store.manifest.record_written(name for _, _, name in drawn)
    return drawn


def _format(value: Any) -> str:
    if isinstance(value, float):
        return "–" if math.isnan(value) else f"{value:.4g}"
    return str(value)


def markdown_table(frame: pd.DataFrame, columns: Sequence[str]) -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for _, row in frame.iterrows():
        lines.append("| " + " | ".join(_format(row[c]) for c in columns) + " |")
    return "\n".join(lines)


def _summary_table(summary: pd.DataFrame, sweep: Sequence[str]) -> str:
    table = summary.copy()
    table["makespan (s) [95 % CI]"] = [
        f"{m:.2f} [{lo:.2f}, {hi:.2f}]"
        for m, lo, hi in zip(
            table["makespan_mean"],
            table["makespan_ci95_low"],
            table["makespan_ci95_high"],
            strict=True,
        )
    ]
    table["success [95 % CI]"] = [
        f"{p:.3f} [{lo:.3f}, {hi:.3f}]"
        for p, lo, hi in zip(
            table["success_rate"],
            table["success_ci95_low"],
            table["success_ci95_high"],
            strict=True,
        )
    ]
    columns = [
        "cell",
        *sweep,
        "planner",
        "n",
        "makespan (s) [95 % CI]",
        "makespan_p50",
        "makespan_p95",
        "success [95 % CI]",
        "planned_makespan",
        "carrier_distance_mean",
    ]
    return markdown_table(table, columns)


def _comparison_table(comparisons: pd.DataFrame, sweep: Sequence[str]) -> str:
    table = comparisons.copy()
    table["makespan difference (s) [95 % CI]"] = [
        f"{m:+.3f} [{lo:+.3f}, {hi:+.3f}]"
        for m, lo, hi in zip(
            table["makespan_diff_mean"],
            table["makespan_diff_ci95_low"],
            table["makespan_diff_ci95_high"],
            strict=True,
        )
    ]
    columns = [
        "cell",
        *sweep,
        "planner",
        "reference",
        "n",
        "makespan difference (s) [95 % CI]",
        "success_rate_diff",
    ]
    return markdown_table(table, columns)


def render_report(
    spec: StudySpec,
    study_text: str,
    provenance: dict[str, Any],
    summary: pd.DataFrame,
    comparisons: pd.DataFrame,
    figures: Sequence[tuple[str, str]],
    plan_figures: Sequence[tuple[str, str, str]],
    study_cells: Sequence[Cell],
) -> str:
    sweep = spec.sweep_paths
    runs = len(study_cells) * len(spec.planners) * spec.replications
    noise = "no noise" if spec.noise_data is None else "noise as in the study below"
    lines = [
        f"# Study `{spec.name}`",
        "",
        f"Written by dessim {provenance.get('dessim', '?')} from "
        f"`{provenance.get('source', spec.source)}` (created {provenance.get('created', '?')}).",
        f"{runs} runs: {len(study_cells)} cells × {len(spec.planners)} planners "
        f"({', '.join(spec.labels)}) × {spec.replications} replications, {noise}, "
        f"seed {spec.seed}, engine {spec.engine}. Makespans in seconds, distances in metres; "
        f"intervals are 95 %.",
        "",
        "Files: `runs.parquet`/`runs.csv` (every run), `summary.csv` (per cell × planner), "
        "`comparisons.csv` (paired differences from the reference), `plans/` (plan JSON), "
        "`traces/` (MCAP for Foxglove), `plots/`. See docs/studies.md for the columns.",
        "",
        "## Summary",
        "",
        _summary_table(summary, sweep),
        "",
    ]
    if study_cells and study_cells[0].scenario.mission == "collect":
        from studies.findings import collect_findings

        lines += [collect_findings(summary, spec.labels, spec.reference), ""]
    if len(spec.planners) > 1:
        lines += [
            f"## Paired comparisons with `{spec.reference}`",
            "",
            "Each planner's makespan minus the reference's on the same random draws "
            "(negative: faster than the reference).",
            "",
            _comparison_table(comparisons, sweep),
            "",
        ]
    lines += ["## Plots", ""]
    for caption, path in figures:
        lines += [f"### {caption}", "", f"![{caption}]({path})", ""]
    described = {cell.label: cell.describe() for cell in study_cells}
    lines += [
        "## Plans",
        "",
        "| cell | " + " | ".join(spec.labels) + " |",
        "|" + "---|" * (1 + len(spec.labels)),
    ]
    for cell_label, group in itertools.groupby(plan_figures, key=lambda item: item[0]):
        images = " | ".join(f"![{label}]({path})" for _, label, path in group)
        lines.append(f"| {cell_label}: {described[cell_label]} | {images} |")
    lines.append("")
    lines += ["## Resolved study", "", "```yaml", study_text.rstrip(), "```", ""]
    return "\n".join(lines)


def write_statistics(
    store: ResultsStore, spec: StudySpec, runs: Runs
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Write summary.csv and comparisons.csv; returns (summary, comparisons)."""
    summary = summarise(runs, spec.sweep_paths, spec.labels)
    comparisons = compare(runs, spec.sweep_paths, spec.labels)
    store.write_csv(SUMMARY_FILE, summary)
    store.write_csv(COMPARISONS_FILE, comparisons)
    return summary, comparisons


def write_report(
    store: ResultsStore,
    spec: StudySpec,
    study_cells: Sequence[Cell],
    runs: Runs,
    workers: int | None = None,
) -> Path:
    """Write summary.csv, comparisons.csv, the plots and report.md; returns report.md."""
    summary, comparisons = write_statistics(store, spec, runs)
    figures = draw_figures(store, spec, study_cells, summary, runs)
    plan_figures = draw_plan_figures(store, spec, study_cells, workers)
    study_text = (store.root / STUDY_FILE).read_text(encoding="utf-8")
    provenance = dict(yaml.safe_load(study_text).get("provenance") or {})
    text = render_report(
        spec, study_text, provenance, summary, comparisons, figures, plan_figures, study_cells
    )
    return store.write_text(REPORT_FILE, text)


def rebuild_report(directory: str | Path, workers: int | None = None) -> Path:
    """Recompute the statistics, plots and report of a finished results directory from its
    stored runs, study.yaml and plans (nothing is simulated); returns report.md."""
    root = Path(directory).expanduser().resolve()
    ResultsStore.existing(root)  # refuse before taking the lock (which writes a file)
    with ResultsLock(root, str(root)):
        store = ResultsStore.existing(root)
        spec = load_study(store.study_file)
        return write_report(store, spec, cells(spec), store.runs_file(spec), workers)
