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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import yaml
from matplotlib.figure import Figure

from dessim.plan import Plan
from dessim.scenario import Scenario
from studies import analysis, plots
from studies.executors import LocalPoolExecutor, available_cores
from studies.instances import INSTANCE_AXIS
from studies.manifest import ResultsLock
from studies.spec import Cell, StudySpec, cells, load_study
from studies.stats import Runs, cell_frames, compare, summarise
from studies.store import STUDY_FILE, ResultsStore

REPORT_FILE = "report.md"
SUMMARY_FILE = "summary.csv"
COMPARISONS_FILE = "comparisons.csv"
INFLUENCE_FILE = "influence.csv"
INSTANCES_FILE = "instances.csv"
PRECISION_FILE = "precision.csv"
#: At most this many small panels in one figure (facets, per-cell ECDFs).
MAX_PANELS = 16
#: Plan plots are drawn for at most this many cells (every planner of each): all cells
#: when there are this many or fewer, else this many spread evenly over the cell order,
#: the first and the last included (:func:`plan_plot_cells`).
MAX_PLAN_CELLS = 8
#: Tables in report.md show at most this many rows (the CSV files hold every row).
MAX_TABLE_ROWS = 60


def plan_plot_cells(count: int, limit: int = MAX_PLAN_CELLS) -> list[int]:
    """The cells whose plans are plotted: all, or ``limit`` evenly spaced ones."""
    if count <= limit:
        return list(range(count))
    return sorted({round(k * (count - 1) / (limit - 1)) for k in range(limit)})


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
    if len(facets) > MAX_PANELS:  # too many panels: the mean over the others, with its range
        figure = Figure(figsize=(8, 5))
        column = "makespan_mean" if kind == "makespan" else "success_rate"
        plots.plot_aggregate_sweep(summary, parameter, column, ax=figure.add_subplot())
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


def _one_axes_figure(draw: Any, path: Path, size: tuple[float, float] = (6.4, 4.4)) -> None:
    figure = Figure(figsize=size)
    draw(figure.add_subplot())
    plots.save_figure(figure, path)


#: A report figure: (title, path relative to the results folder, what to read from it).
FigureEntry = tuple[str, str, str]


def draw_figures(
    store: ResultsStore,
    spec: StudySpec,
    study_cells: Sequence[Cell],
    summary: pd.DataFrame,
    runs: Runs,
    influence: pd.DataFrame | None = None,
) -> list[FigureEntry]:
    """Every summary figure as (title, path relative to the results directory, caption)."""
    store.add_directory(store.plots)
    figures: list[FigureEntry] = []
    sweep = [p for p in spec.sweep_paths if p != INSTANCE_AXIS]
    every = spec.sweep_paths
    for parameter in sweep:
        label = plots.axis_label(parameter)
        if spec.design.sampled:
            for kind, column in (("makespan", "makespan_mean"), ("success", "success_rate")):
                name = f"plots/{kind}_vs_{parameter}.png"
                store.write(
                    name,
                    functools.partial(
                        _one_axes_figure,
                        functools.partial(
                            lambda ax, c, p: plots.plot_design_scatter(summary, p, c, ax=ax),
                            c=column,
                            p=parameter,
                        ),
                    ),
                )
                what = "mean makespan (s)" if kind == "makespan" else "success rate"
                figures.append(
                    (
                        f"{what.capitalize()} against {label}",
                        name,
                        f"One dot per cell and planner ({spec.design.kind} design, every cell "
                        f"has its own value of every parameter); the line is a running mean "
                        f"over the nearest tenth of the cells (for choices: each choice's mean). "
                        f"A steep trend means {parameter} "
                        f"drives the {what}; scatter around it is the effect of the other "
                        "parameters.",
                    )
                )
            continue
        others = [p for p in every if p != parameter]
        combos = len(_facets(summary, others))
        aggregated = combos > MAX_PANELS
        for kind, title, caption in (
            (
                "makespan",
                f"Makespan (s) against {label}",
                "Mean makespan per planner with its 95 % band; dashed: the planned "
                "(noise-free) makespan. The gap between a solid and its dashed line is what "
                "noise costs; lines that cross mark where the better planner changes.",
            ),
            (
                "success",
                f"Success rate against {label}",
                "Fraction of runs in which every UAV reached its task, with Wilson 95 % "
                "bands. Read where a planner's rate leaves 1.",
            ),
        ):
            if aggregated:
                caption = (
                    f"{combos} combinations of the other parameters are too many panels: each "
                    "line is the mean over them of the cell means, the band their range "
                    "(smallest to largest). Per-cell values are in summary.csv."
                )
            elif len(others) and combos > 1:
                caption += f" One panel per combination of {', '.join(others)}."
            name = f"plots/{kind}_vs_{parameter}.png"
            store.write(name, functools.partial(_sweep_figure, summary, parameter, others, kind))
            figures.append((title, name, caption))
    if spec.instances:
        figures += _instance_figures(store, summary)
    if influence is not None and not influence.empty:
        name = "plots/influence.png"
        store.write(
            name,
            functools.partial(
                _one_axes_figure, lambda ax: plots.plot_influence(influence, ax=ax), size=(8, 4.6)
            ),
        )
        figures.append(
            (
                "Parameter influence on mean makespan",
                name,
                "Bars: |standardised regression coefficient| of each parameter (the change of "
                "the cell mean, in standard deviations, per standard deviation of the "
                "parameter)"
                + (
                    " and the first-order Sobol index (the share of the variance of the cell "
                    "means that the parameter alone explains)"
                    if influence["sobol_first"].notna().any()
                    else ""
                )
                + ". Taller bars matter more; see influence.csv and the section below.",
            )
        )
    count = len(study_cells)
    caption = (
        "Empirical distribution of makespan per planner, one panel per cell: a curve to the "
        "left is faster; a long flat top is a tail of slow runs."
    )
    if count > MAX_PANELS:
        caption += f" Only the first {MAX_PANELS} of {count} cells are drawn."
    store.write("plots/makespan_ecdf.png", lambda path: _ecdf_figure(runs, study_cells, path))
    figures.append(("Makespan ECDF (s)", "plots/makespan_ecdf.png", caption))
    along = sweep[-1] if sweep and not spec.design.sampled else None
    joined = [p for p in every if p != along] if along is not None else []
    if along is not None and len(_facets(summary, joined)) > MAX_PANELS:
        along, joined = None, []  # hundreds of lines: dots only
    store.write(
        "plots/risk_tradeoff.png",
        functools.partial(
            _one_axes_figure,
            lambda ax: plots.plot_risk_tradeoff(summary, along, joined, ax=ax),
        ),
    )
    figures.append(
        (
            "Risk trade-off: success rate against mean makespan (s)",
            "plots/risk_tradeoff.png",
            "One point per cell and planner"
            + (f", joined along {along}" if along is not None else "")
            + ". Up and to the left is better (fast and safe); a planner whose points lie "
            "up-left of another's dominates it.",
        )
    )
    return figures


def _instance_figures(store: ResultsStore, summary: pd.DataFrame) -> list[FigureEntry]:
    ratios = analysis.profile_ratios(summary)
    name = "plots/performance_profile.png"
    store.write(
        name,
        functools.partial(
            _one_axes_figure, lambda ax: plots.plot_performance_profile(ratios, ax=ax)
        ),
    )
    return [
        (
            "Performance profile (Dolan & Moré)",
            name,
            f"For each planner, the fraction of the {len(ratios)} problems (cells: instance × "
            "other swept values) on which its mean makespan is within a factor τ of the best "
            "planner's. The value at τ = 1 is its win rate; the curve that rises first and "
            "highest is the most robust planner.",
        )
    ]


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
    chosen = plan_plot_cells(len(study_cells))
    for cell in (study_cells[k] for k in chosen):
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


def markdown_table(
    frame: pd.DataFrame, columns: Sequence[str], limit: int | None = None, file: str = ""
) -> str:
    """A markdown table; with ``limit``, at most that many rows and a note naming ``file``."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    shown = frame if limit is None else frame.head(limit)
    for _, row in shown.iterrows():
        lines.append("| " + " | ".join(_format(row[c]) for c in columns) + " |")
    if limit is not None and len(frame) > limit:
        lines += ["", f"(the first {limit} of {len(frame)} rows; every row is in `{file}`)"]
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
    return markdown_table(table, columns, MAX_TABLE_ROWS, SUMMARY_FILE)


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
    return markdown_table(table, columns, MAX_TABLE_ROWS, COMPARISONS_FILE)


def _design_text(spec: StudySpec) -> str:
    if spec.design.sampled:
        return (
            f"{spec.design.kind} design of {spec.design.samples} points (design seed "
            f"{spec.design.seed})"
        )
    return "grid design"


@dataclass(frozen=True)
class Analysis:
    """What the report adds to summary and comparisons (each part None when not asked for)."""

    findings: list[str]
    precision: pd.DataFrame | None = None
    influence: pd.DataFrame | None = None
    fits: dict[str, float] | None = None
    instances: pd.DataFrame | None = None


def analyse(
    spec: StudySpec,
    summary: pd.DataFrame,
    comparisons: pd.DataFrame,
    study_cells: Sequence[Cell],
) -> Analysis:
    """The findings, precision table, influence ranking and instance aggregate."""
    described = {
        cell.index: ", ".join(f"{path}={_format(value)}" for path, value in cell.values)
        or "(no sweep)"
        for cell in study_cells
    }
    precision = (
        analysis.precision_table(summary, spec.precision)
        if spec.precision is not None and spec.precision.metric == "makespan"
        else None
    )
    influence = fits = None
    if spec.design.sampled:
        sobol = spec.design.kind == "sobol" and len(study_cells) >= analysis.MIN_SOBOL_SAMPLES
        parameters = [p for p in spec.sweep_paths if p != INSTANCE_AXIS]
        influence, fits = analysis.influence_ranking(summary, parameters, sobol)
    instances = analysis.instance_aggregate(summary, spec.reference) if spec.instances else None
    lines = analysis.findings(summary, comparisons, described, spec.precision)
    return Analysis(lines, precision, influence, fits, instances)


def _precision_section(spec: StudySpec, table: pd.DataFrame) -> list[str]:
    assert spec.precision is not None
    p = spec.precision
    target = f"±{p.halfwidth:.3g}" + (" × |mean|" if p.relative else " s")
    shown = table.copy()
    shown["met"] = shown["met"].map({True: "yes", False: "no"})
    return [
        "## Replications until the precision target",
        "",
        f"Each cell ran whole blocks of 256 replications until the 95 % interval of the mean "
        f"{p.metric} of every planner had a half-width of at most {target}, or {p.maximum} "
        f"replications (at least {p.minimum}; rule and its bias: docs/studies.md). "
        "All planners of a cell stop together, so comparisons pair every replication.",
        "",
        markdown_table(
            shown,
            ["cell", "planner", "n", "makespan_mean", "halfwidth", "halfwidth_relative", "met"],
            MAX_TABLE_ROWS,
            PRECISION_FILE,
        ),
        "",
    ]


def _influence_section(spec: StudySpec, result: Analysis) -> list[str]:
    assert result.influence is not None
    table = result.influence
    sobol = table["sobol_first"].notna().any()
    fits = ", ".join(f"`{k}` {v:.2f}" for k, v in (result.fits or {}).items())
    how = (
        "Standardised regression coefficients (SRC): least squares of the z-scored cell "
        "means on the z-scored parameters; |SRC| ranks the parameters where the linear "
        f"model explains the variation (R² per planner: {fits or '–'})."
    )
    if sobol:
        how += (
            " First-order Sobol indices S1: estimated from the same Sobol sample, without "
            "extra runs or a library, as a binned correlation ratio with a bias correction "
            "(studies.analysis; docs/studies.md)."
        )
    elif spec.design.kind == "sobol":
        how += (
            f" Sobol indices need at least {analysis.MIN_SOBOL_SAMPLES} cells; this design "
            "has fewer."
        )
    return [
        "## Parameter influence",
        "",
        how,
        "",
        markdown_table(table, ["planner", "parameter", "src", "src_abs", "sobol_first"]),
        "",
    ]


def _instances_section(spec: StudySpec, table: pd.DataFrame) -> list[str]:
    shown = table.copy()
    shown["win rate [95 % CI]"] = [
        f"{r:.3f} [{lo:.3f}, {hi:.3f}]"
        for r, lo, hi in zip(
            shown["win_rate"], shown["win_ci95_low"], shown["win_ci95_high"], strict=True
        )
    ]
    return [
        "## Over the instances",
        "",
        f"{len(spec.instances)} instances; each cell (instance × other swept values) is one "
        f"problem. Ratios are each planner's mean makespan over `{spec.reference}`'s on the "
        "same problem (below 1: faster); a win is the lowest mean makespan of the problem "
        "(ties win for each), with a Wilson 95 % interval.",
        "",
        markdown_table(
            shown,
            [
                "planner",
                "problems",
                "makespan_mean",
                "ratio_mean",
                "ratio_geomean",
                "wins",
                "win rate [95 % CI]",
            ],
        ),
        "",
    ]


def render_report(
    spec: StudySpec,
    study_text: str,
    provenance: dict[str, Any],
    summary: pd.DataFrame,
    comparisons: pd.DataFrame,
    figures: Sequence[FigureEntry],
    plan_figures: Sequence[tuple[str, str, str]],
    study_cells: Sequence[Cell],
    result: Analysis | None = None,
) -> str:
    sweep = spec.sweep_paths
    result = result if result is not None else analyse(spec, summary, comparisons, study_cells)
    runs = int(summary["n"].sum())
    noise = "no noise" if spec.noise_data is None else "noise as in the study below"
    if spec.precision is not None:
        replication_text = (
            f"replications until the precision target ({spec.precision.minimum} to "
            f"{spec.precision.maximum} per cell)"
        )
    else:
        replication_text = f"{spec.replications} replications"
    lines = [
        f"# Study `{spec.name}`",
        "",
        "## Findings",
        "",
        *[f"- {line}" for line in result.findings],
        "",
        f"Written by dessim {provenance.get('dessim', '?')} from "
        f"`{provenance.get('source', spec.source)}` (created {provenance.get('created', '?')}).",
        f"{runs} runs: {len(study_cells)} cells ({_design_text(spec)}) × "
        f"{len(spec.planners)} planners ({', '.join(spec.labels)}) × {replication_text}, "
        f"{noise}, seed {spec.seed}, engine {spec.engine}. Makespans in seconds, distances "
        "in metres; intervals are 95 %.",
        "",
        "Files: `runs.parquet`/`runs.csv` (every run), `summary.csv` (per cell × planner), "
        "`comparisons.csv` (paired differences from the reference), `plans/` (plan JSON), "
        "`traces/` (MCAP for Foxglove), `plots/`. See docs/studies.md for the columns.",
        "",
    ]
    if study_cells and study_cells[0].scenario.mission == "collect":
        from studies.findings import collect_findings

        lines += [collect_findings(summary, spec.labels, spec.reference), ""]
    if result.precision is not None:
        lines += _precision_section(spec, result.precision)
    if result.instances is not None:
        lines += _instances_section(spec, result.instances)
    if result.influence is not None and not result.influence.empty:
        lines += _influence_section(spec, result)
    lines += ["## Summary", "", _summary_table(summary, sweep), ""]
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
    for number, (title, path, caption) in enumerate(figures, start=1):
        lines += [
            f"### Figure {number}. {title}",
            "",
            f"![{title}]({path})",
            "",
            f"*Figure {number}.* {caption}",
            "",
        ]
    described = {cell.label: cell.describe() for cell in study_cells}
    plotted = len({cell for cell, _, _ in plan_figures})
    note = (
        f"Plans of every planner at {plotted} of {len(study_cells)} cells (at most "
        f"{MAX_PLAN_CELLS}, spread evenly over the cell order; every plan is in `plans/`). "
        "Each plot shows the carrier's path (m) with its stops and each UAV's flight to its "
        "task, in 3D and from above."
    )
    lines += [
        "## Plans",
        "",
        note,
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
    """Write summary.csv and comparisons.csv (and precision.csv under a precision target);
    returns (summary, comparisons)."""
    summary = summarise(runs, spec.sweep_paths, spec.labels)
    comparisons = compare(runs, spec.sweep_paths, spec.labels)
    store.write_csv(SUMMARY_FILE, summary)
    store.write_csv(COMPARISONS_FILE, comparisons)
    if spec.precision is not None and spec.precision.metric == "makespan":
        store.write_csv(PRECISION_FILE, analysis.precision_table(summary, spec.precision))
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
    result = analyse(spec, summary, comparisons, study_cells)
    if result.influence is not None:
        store.write_csv(INFLUENCE_FILE, result.influence)
    if result.instances is not None:
        store.write_csv(INSTANCES_FILE, result.instances)
    figures = draw_figures(store, spec, study_cells, summary, runs, result.influence)
    plan_figures = draw_plan_figures(store, spec, study_cells, workers)
    study_text = (store.root / STUDY_FILE).read_text(encoding="utf-8")
    provenance = dict(yaml.safe_load(study_text).get("provenance") or {})
    text = render_report(
        spec,
        study_text,
        provenance,
        summary,
        comparisons,
        figures,
        plan_figures,
        study_cells,
        result,
    )
    if spec.operated:  # policies or faults: their findings first, and a Policies section
        from studies import operations_report

        text = operations_report.insert(
            text, operations_report.operated_runs(store), store.plots, spec.sweep_paths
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
