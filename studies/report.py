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
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from dessim.boundary import parse_yaml_mapping
from dessim.display import (
    assignment,
    axis_label,
    format_interval,
    format_number,
    format_percent,
    quantity,
)
from dessim.errors import StoppedWork
from dessim.plan import Plan
from dessim.scenario import Scenario
from studies import analysis, plots
from studies.executors import LocalPoolExecutor, available_cores, check_workers
from studies.instances import INSTANCE_AXIS
from studies.manifest import MANIFEST_FILE, ResultsLock
from studies.site_cost import COLUMNS, site_cost_finding, site_cost_section, site_cost_table
from studies.spec import Cell, StudySpec, cells, load_study
from studies.stats import Runs, cell_frames, compare, summarise
from studies.store import (
    PARTS_DIR,
    PLANS_DIR,
    PLOTS_DIR,
    RUNS_CSV,
    RUNS_PARQUET,
    STUDY_FILE,
    TRACES_DIR,
    ResultsStore,
    check_folder,
)

REPORT_FILE = "report.md"
SUMMARY_FILE = "summary.csv"
COMPARISONS_FILE = "comparisons.csv"
INFLUENCE_FILE = "influence.csv"
INSTANCES_FILE = "instances.csv"
PRECISION_FILE = "precision.csv"
#: At most this many panels in one figure (facets, per-cell ECDFs): past it a grid's
#: lines are averaged over the other factors, and per-cell ECDFs are not drawn.
MAX_PANELS = 12
#: Plan plots are drawn for at most this many cells (every planner of each): all cells
#: when there are this many or fewer, else this many spread evenly over the cell order,
#: the first and the last included (:func:`plan_plot_cells`).
MAX_PLAN_CELLS = 8
#: Tables in report.md show at most this many rows (the CSV files hold every row).
MAX_TABLE_ROWS = 60
#: The per-instance ratio plot shows at most this many problems (named ones always).
MAX_RATIO_ROWS = 40
#: The names ``generate`` gives its instances (studies.instances); the others are named.
GENERATED_NAME = re.compile(r"random-m\d+-s\d+$")


def plan_plot_cells(count: int, limit: int = MAX_PLAN_CELLS) -> list[int]:
    """The cells whose plans are plotted: all, or ``limit`` evenly spaced ones."""
    if count <= limit:
        return list(range(count))
    return sorted({round(k * (count - 1) / (limit - 1)) for k in range(limit)})


def describe_values(values: Sequence[tuple[str, Any]]) -> str:
    """``d_max = 35 m, τ = 4 s``: a cell's swept values as a person reads them."""
    return ", ".join(assignment(path, value) for path, value in values) or "(no sweep)"


@dataclass(frozen=True)
class FigureChoice:
    """One figure of a report: ``kind`` (see :func:`choose_figures`), the ``metric``
    it shows (``makespan`` or ``success``, empty for both or neither) and the swept
    ``parameter`` it is drawn against (empty when none)."""

    kind: str
    metric: str = ""
    parameter: str = ""


def choose_figures(
    design: str,
    sweep: Mapping[str, int],
    instance_set: bool,
    cell_count: int,
    success_varies: bool,
) -> list[FigureChoice]:
    """The figures a study's design calls for (``sweep``: swept path → its number of
    distinct values, the instance axis left out).

    - instance sets: the performance profile and the per-instance ratio plot;
    - Sobol and LHS designs: the cell means against every parameter (scatter with a
      smoother, a panel per parameter) and the influence bars;
    - grids: per swept parameter, lines over it (``sweep``: a panel per combination of
      the other factors, or ``aggregate``, the mean over them, past :data:`MAX_PANELS`),
      and per-cell makespan ECDFs when there are at most :data:`MAX_PANELS` cells.

    Success plots and the risk trade-off only when the success rate varies."""
    metrics = ["makespan", "success"] if success_varies else ["makespan"]
    chosen: list[FigureChoice] = []
    varied = {path: count for path, count in sweep.items() if count > 1}
    if instance_set:
        chosen += [FigureChoice("profile", "makespan"), FigureChoice("instance_ratios", "makespan")]
    elif design in ("sobol", "lhs"):
        chosen += [FigureChoice("scatter", metric) for metric in metrics]
        chosen.append(FigureChoice("influence", "makespan"))
    else:
        for path in varied:
            combos = math.prod(count for other, count in varied.items() if other != path)
            kind = "sweep" if combos <= MAX_PANELS else "aggregate"
            chosen += [FigureChoice(kind, metric, path) for metric in metrics]
        if 1 < cell_count <= MAX_PANELS or (cell_count == 1 and not varied):
            chosen.append(FigureChoice("ecdf", "makespan"))
    if success_varies:
        chosen.append(FigureChoice("risk"))
    return chosen


def constant_value(values: pd.Series) -> float | None:
    """The value of ``values`` when it does not vary (within 1e-12 relative), else None."""
    numbers = values.to_numpy(dtype=float)
    numbers = numbers[np.isfinite(numbers)]
    if numbers.size == 0:
        return None
    low, high = float(numbers.min()), float(numbers.max())
    return low if high - low <= 1e-12 * max(1.0, abs(high)) else None


def constant_sentence(summary: pd.DataFrame, collect: bool) -> str | None:
    """The one sentence that replaces the success plots when the rate does not vary."""
    value = constant_value(summary["success_rate"])
    if value is None:
        return None
    what = "every UAV landed" if collect else "every UAV reached its task"
    runs = int(summary["n"].sum())
    return (
        f"The success rate (runs in which {what}) is {format_number(value)} for every planner "
        f"in every cell ({format_number(runs)} runs), so no success plot or risk trade-off "
        "is drawn."
    )


@dataclass(frozen=True)
class ReportFigure:
    """A figure of the report: its title, file (relative, PNG; an SVG beside it), caption
    and a function that builds it."""

    title: str
    name: str
    caption: str
    build: Callable[[], Figure]

    @property
    def vector_name(self) -> str:
        return str(Path(self.name).with_suffix(".svg"))


def _facets(summary: pd.DataFrame, others: Sequence[str]) -> list[tuple[str, pd.DataFrame]]:
    if not others:
        return [("", summary)]
    result = []
    for key, group in summary.groupby(list(others), sort=True):
        values = key if isinstance(key, tuple) else (key,)
        result.append((describe_values(list(zip(others, values, strict=True))), group))
    return result


def _facet_shape(summary: pd.DataFrame, others: Sequence[str]) -> tuple[int, int] | None:
    """Rows × columns when there are two other factors: one row per value of the first."""
    if len(others) != 2:
        return None
    return (int(summary[others[0]].nunique()), int(summary[others[1]].nunique()))


def _panel_figure(
    count: int, shape: tuple[int, int] | None, size: tuple[float, float], sharex: bool = True
) -> tuple[Figure, Any]:
    rows, columns = plots.panel_grid(count, shape)
    extra = 0.0 if rows * columns > count else 1.6  # room for a legend beside the panels
    figure = Figure(figsize=(size[0] * columns + extra, size[1] * rows + 0.6), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False, sharex=sharex, sharey=True)
    for ax in list(axes.flat)[count:]:
        ax.set_visible(False)
    return figure, axes


def _slot(axes: Any, count: int) -> Axes | None:
    """The first empty panel slot, which holds the legend."""
    flat = list(axes.flat)
    return flat[count] if len(flat) > count else None


def _sweep_figure(
    summary: pd.DataFrame, parameter: str, others: Sequence[str], metric: str, styles: Any
) -> Figure:
    facets = _facets(summary, others)
    figure, axes = _panel_figure(len(facets), _facet_shape(summary, others), (3.6, 2.9))
    low = float(summary["success_ci95_low"].min())
    for ax, (title, group) in zip(axes.flat, facets, strict=False):
        if metric == "makespan":
            plots.plot_makespan_sweep(group, parameter, ax=ax, styles=styles, legend=False)
        else:
            plots.plot_success_sweep(group, parameter, ax=ax, styles=styles, legend=False, low=low)
        if title:
            ax.set_title(title, fontsize="small")
    _outer_labels(figure, axes, len(facets))
    plots.figure_legend(
        figure,
        plots.sweep_handles(styles, planned=metric == "makespan"),
        slot=_slot(axes, len(facets)),
    )
    return figure


def _outer_labels(figure: Figure, axes: Any, count: int) -> None:
    """Axis labels once per figure (supxlabel, supylabel) when there are several panels."""
    if count <= 1:
        return
    flat = list(axes.flat)[:count]
    figure.supxlabel(flat[0].get_xlabel(), fontsize="medium")
    figure.supylabel(flat[0].get_ylabel(), fontsize="medium")
    for ax in flat:
        ax.set_xlabel("")
        ax.set_ylabel("")
        ax.tick_params(labelbottom=True)


def _single(draw: Callable[[Axes], object], handles: Any, size: tuple[float, float]) -> Figure:
    figure = Figure(figsize=size, layout="constrained")
    draw(figure.add_subplot())
    if handles:
        plots.figure_legend(figure, handles)
    return figure


def _ecdf_figure(runs: Runs, study_cells: Sequence[Cell], styles: Any) -> Figure:
    figure, axes = _panel_figure(len(study_cells), None, (3.4, 2.6))
    by_cell = cell_frames(runs, {cell.index for cell in study_cells})
    for ax, cell in zip(axes.flat, study_cells, strict=False):
        plots.plot_makespan_ecdf(
            by_cell[cell.index],
            ax=ax,
            title=describe_values(cell.values),
            styles=styles,
            legend=False,
        )
    _outer_labels(figure, axes, len(study_cells))
    plots.figure_legend(
        figure, plots.sweep_handles(styles, markers=False), slot=_slot(axes, len(study_cells))
    )
    return figure


def _scatter_figure(
    summary: pd.DataFrame,
    parameters: Sequence[str],
    column: str,
    styles: Any,
    logs: frozenset[str] = frozenset(),
) -> Figure:
    shown = list(parameters)[:MAX_PANELS]
    figure, axes = _panel_figure(len(shown), None, (3.8, 3.0), sharex=False)
    for ax, parameter in zip(axes.flat, shown, strict=False):
        plots.plot_design_scatter(
            summary, parameter, column, ax=ax, styles=styles, legend=False, log=parameter in logs
        )
        ax.set_ylabel("")
    figure.supylabel(
        "mean makespan per cell (s)" if column == "makespan_mean" else "success rate",
        fontsize="medium",
    )
    plots.figure_legend(
        figure, plots.scatter_handles(styles), columns=2, slot=_slot(axes, len(shown))
    )
    return figure


def _influence_figure(influence: pd.DataFrame, styles: Any) -> Figure:
    measures = [m for m in ("src_abs", "sobol_first") if influence[m].notna().any()]
    figure = Figure(figsize=(4.2 * len(measures) + 1.6, 3.4), layout="constrained")
    axes = figure.subplots(1, len(measures), squeeze=False, sharey=True)
    for ax, measure in zip(axes.flat, measures, strict=True):
        plots.plot_influence(influence, measure, ax=ax, styles=styles, legend=False)
    plots.figure_legend(figure, plots.bar_handles(styles))
    return figure


def _risk_figure(
    summary: pd.DataFrame, along: str | None, joined: Sequence[str], styles: Any
) -> Figure:
    return _single(
        lambda ax: plots.plot_risk_tradeoff(
            summary, along, joined, ax=ax, styles=styles, legend=False
        ),
        plots.sweep_handles(styles),
        (7.6, 4.6),
    )


def instance_ratio_table(summary: pd.DataFrame, reference: str) -> pd.DataFrame:
    """Per problem (row, named by its instance and other swept values) and planner
    (column): mean makespan over the reference's. Every named instance (one not made by
    ``generate``) is kept; past :data:`MAX_RATIO_ROWS` the generated ones are thinned
    evenly."""
    means = analysis.profile_ratios(
        summary
    )  # only for the planners' order  # cell × planner, / best
    table = summary.pivot(index="cell", columns="planner", values="makespan_mean")
    table = table[list(means.columns)]
    ratios = table.div(table[reference], axis=0)
    first = summary.drop_duplicates("cell").set_index("cell")
    sweep = [c for c in summary.columns if c == INSTANCE_AXIS]
    names = [str(first.loc[cell, INSTANCE_AXIS]) if sweep else str(cell) for cell in ratios.index]
    ratios.index = pd.Index(names, name="problem")
    named = [k for k, name in enumerate(names) if not GENERATED_NAME.match(name)]
    generated = [k for k in range(len(names)) if k not in set(named)]
    room = max(0, MAX_RATIO_ROWS - len(named))
    if len(generated) > room:
        generated = [generated[k] for k in plan_plot_cells(len(generated), room)] if room else []
    keep = sorted(named + generated)
    return ratios.iloc[keep]


def build_figures(
    spec: StudySpec,
    study_cells: Sequence[Cell],
    summary: pd.DataFrame,
    runs: Runs,
    influence: pd.DataFrame | None = None,
) -> tuple[list[ReportFigure], list[str]]:
    """The report's figures (chosen by :func:`choose_figures`) and the sentences that
    stand for the plots left out."""
    collect = bool(study_cells) and study_cells[0].scenario.mission == "collect"
    styles = plots.planner_styles(spec.labels)
    sweep = [p for p in spec.sweep_paths if p != INSTANCE_AXIS]
    counts = {p: int(summary[p].nunique()) for p in sweep}
    omitted = [s for s in [constant_sentence(summary, collect)] if s]
    success_varies = not omitted
    choices = choose_figures(
        spec.design.kind, counts, bool(spec.instances), len(study_cells), success_varies
    )
    landed = "every UAV landed" if collect else "every UAV reached its task"
    figures: list[ReportFigure] = []
    for choice in choices:
        figures += _figure(choice, spec, study_cells, summary, runs, influence, styles, landed)
    return figures, omitted


def _coincide_note(
    summary: pd.DataFrame, parameter: str, column: str, others: Sequence[str]
) -> str:
    found: set[str] = set()
    for _, group in _facets(summary, others):
        found |= set(plots.coinciding_planners(group, parameter, column))
    if not found:
        return ""
    names = ", ".join(f"`{p}`" for p in dict.fromkeys(summary["planner"]) if p in found)
    return (
        f" The lines of {names} coincide where marked: their points are offset sideways by "
        f"{format_number(100 * plots.DODGE)} % of the axis so that each shows."
    )


def _figure(
    choice: FigureChoice,
    spec: StudySpec,
    study_cells: Sequence[Cell],
    summary: pd.DataFrame,
    runs: Runs,
    influence: pd.DataFrame | None,
    styles: Any,
    landed: str,
) -> list[ReportFigure]:
    sweep = [p for p in spec.sweep_paths if p != INSTANCE_AXIS]
    column = "makespan_mean" if choice.metric == "makespan" else "success_rate"
    parameter = choice.parameter
    if choice.kind in ("sweep", "aggregate"):
        label = axis_label(parameter)
        others = [p for p in sweep if p != parameter and summary[p].nunique() > 1]
        name = f"plots/{choice.metric}_vs_{parameter}.png"
        if choice.metric == "makespan":
            title = f"Makespan against {label}"
            caption = (
                "Mean makespan per planner with its 95 % band; dashed: the planned (noise-free) "
                "makespan. The gap between a line and its dashed twin is what noise costs; "
                "lines that cross mark where the better planner changes."
            )
        else:
            title = f"Success rate against {label}"
            caption = (
                f"Fraction of runs in which {landed}, with Wilson 95 % bands; the axis "
                "ends at 1. Read where a planner's rate leaves 1."
            )
        if choice.kind == "aggregate":
            combos = len(_facets(summary, others))
            caption = (
                f"{combos} combinations of the other parameters are too many panels: each "
                "line is the mean over them of the cell means, the band their range "
                "(smallest to largest). Per-cell values are in summary.csv."
            )
            build: Callable[[], Figure] = functools.partial(
                _single,
                lambda ax: plots.plot_aggregate_sweep(
                    summary, parameter, column, ax=ax, styles=styles, legend=False
                ),
                plots.sweep_handles(styles),
                (7.6, 4.4),
            )
        else:
            if others:
                caption += (
                    " One panel per combination of "
                    + ", ".join(quantity(o).name for o in others)
                    + "."
                )
            caption += _coincide_note(summary, parameter, column, others)
            build = functools.partial(
                _sweep_figure, summary, parameter, others, choice.metric, styles
            )
        return [ReportFigure(title, name, caption, build)]
    if choice.kind == "scatter":
        numeric = [p for p in sweep if summary[p].nunique() > 1]
        what = "Mean makespan" if choice.metric == "makespan" else "Success rate"
        return [
            ReportFigure(
                f"{what} of each cell against each parameter",
                f"plots/{choice.metric}_vs_parameters.png",
                f"One dot per cell and planner ({spec.design.kind} design: every cell has its "
                "own value of every parameter); the line is a running mean over the nearest "
                "tenth of the cells (for choices: each choice's mean). A steep trend marks a "
                "parameter that drives the result; the scatter around it is the effect of "
                "the others.",
                functools.partial(
                    _scatter_figure,
                    summary,
                    numeric,
                    column,
                    styles,
                    frozenset(a.path for a in spec.sweep if a.range is not None and a.range.log),
                ),
            )
        ]
    if choice.kind == "influence":
        if influence is None or influence.empty:
            return []
        sobol = influence["sobol_first"].notna().any()
        return [
            ReportFigure(
                "Parameter influence on the mean makespan",
                "plots/influence.png",
                "|SRC|: the absolute standardised regression coefficient (the change of the "
                "cell mean, in standard deviations, per standard deviation of the parameter)"
                + (
                    "; S1: the first-order Sobol index (the share of the variance of the cell "
                    "means that the parameter alone explains)"
                    if sobol
                    else ""
                )
                + ". Most influential on top; see influence.csv and the section above.",
                functools.partial(_influence_figure, influence, styles),
            )
        ]
    if choice.kind == "profile":
        ratios = analysis.profile_ratios(summary)
        return [
            ReportFigure(
                "Performance profile (Dolan & Moré)",
                "plots/performance_profile.png",
                f"For each planner, the fraction of the {len(ratios)} problems (cells: "
                "instance × other swept values) on which its mean makespan is within a factor "
                "τ of the best planner's. The value at τ = 1 is its win rate; the curve that "
                "rises first and highest is the most robust planner.",
                functools.partial(
                    _single,
                    lambda ax: plots.plot_performance_profile(
                        ratios, ax=ax, styles=styles, legend=False
                    ),
                    plots.sweep_handles(styles, markers=False),
                    (7.6, 4.4),
                ),
            )
        ]
    if choice.kind == "instance_ratios":
        table = instance_ratio_table(summary, spec.reference)
        thinned = len(table) < summary["cell"].nunique()
        return [
            ReportFigure(
                f"Mean makespan per problem relative to {spec.reference}",
                "plots/instance_ratios.png",
                f"One row per problem, one marker per planner: its mean makespan over "
                f"`{spec.reference}`'s (the vertical line; left of it is faster). Named "
                "public instances are always shown"
                + (f"; {len(table)} of the problems are drawn" if thinned else "")
                + ".",
                functools.partial(
                    _single,
                    lambda ax: plots.plot_instance_ratios(
                        table, spec.reference, ax=ax, styles=styles, legend=False
                    ),
                    [
                        Line2D(
                            [], [], color=styles[spec.reference][0], label=f"{spec.reference} (1)"
                        ),
                        *plots.sweep_handles(
                            {k: v for k, v in styles.items() if k != spec.reference}
                        ),
                    ],
                    (6.8, 1.6 + 0.24 * len(table)),
                ),
            )
        ]
    if choice.kind == "ecdf":
        return [
            ReportFigure(
                "Makespan distribution per cell",
                "plots/makespan_ecdf.png",
                "Empirical distribution (ECDF) of the makespan per planner, one panel per cell: "
                "a curve to the left is faster; a long flat top is a tail of slow runs.",
                functools.partial(_ecdf_figure, runs, study_cells, styles),
            )
        ]
    if choice.kind == "risk":
        along = sweep[-1] if sweep and not spec.design.sampled else None
        joined = [p for p in sweep if p != along] if along is not None else []
        if along is not None and len(_facets(summary, joined)) > MAX_PANELS:
            along, joined = None, []  # hundreds of lines: dots only
        return [
            ReportFigure(
                "Risk trade-off: success rate against mean makespan",
                "plots/risk_tradeoff.png",
                "One point per cell and planner"
                + (f", joined along {axis_label(along)}" if along is not None else "")
                + f"; success: runs in which {landed}. Up and to the left is better (fast "
                "and safe); a planner whose points lie up-left of another's dominates it.",
                functools.partial(_risk_figure, summary, along, joined, styles),
            )
        ]
    raise ValueError(f"unknown figure kind {choice.kind!r}")


def draw_figures(
    store: ResultsStore,
    spec: StudySpec,
    study_cells: Sequence[Cell],
    summary: pd.DataFrame,
    runs: Runs,
    influence: pd.DataFrame | None = None,
) -> tuple[list[ReportFigure], list[str]]:
    """Write every summary figure as PNG and SVG; returns the figures and the sentences
    that stand for the plots left out."""
    store.add_directory(store.plots)
    figures, omitted = build_figures(spec, study_cells, summary, runs, influence)
    for entry in figures:
        figure = entry.build()
        store.write(entry.name, functools.partial(plots.save_figure, figure, format="png"))
        store.write(entry.vector_name, functools.partial(plots.save_figure, figure, format="svg"))
    return figures, omitted


def _save_plan_figure(job: tuple[Scenario, Plan, Path]) -> None:
    from dessim.plots import save_plan_figure  # the plan plot lives with the mission model

    scenario, plan, png_path = job
    save_plan_figure(scenario, plan, png_path, png_path.with_suffix(".svg"))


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
    written = [name for _, _, name in drawn]
    written += [str(Path(name).with_suffix(".svg")) for name in written]
    store.manifest.expect(written)  # the workers write them
    count = min(workers or available_cores(), len(jobs))
    if count <= 1:
        for job in jobs:
            _save_plan_figure(job)
    else:
        with contextlib.closing(LocalPoolExecutor(count)) as pool:
            for _ in pool.run(_save_plan_figure, jobs):
                pass
    store.manifest.record_written(written)
    return drawn


def markdown_table(
    frame: pd.DataFrame, columns: Sequence[str], limit: int | None = None, file: str = ""
) -> str:
    """A markdown table; headers are display names with units (:mod:`dessim.display`),
    numbers have 4 significant digits. With ``limit``, at most that many rows and a
    note naming ``file``."""
    header = [axis_label(c) for c in columns]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(columns)]
    shown = frame if limit is None else frame.head(limit)
    for _, row in shown.iterrows():
        lines.append("| " + " | ".join(format_number(row[c]) for c in columns) + " |")
    if limit is not None and len(frame) > limit:
        lines += ["", f"(the first {limit} of {len(frame)} rows; every row is in `{file}`)"]
    return "\n".join(lines)


def _intervals(table: pd.DataFrame, column: str, prefix: str, sign: bool = False) -> list[str]:
    return [
        format_interval(m, lo, hi, sign=sign)
        for m, lo, hi in zip(
            table[column], table[f"{prefix}_ci95_low"], table[f"{prefix}_ci95_high"], strict=True
        )
    ]


def _summary_table(summary: pd.DataFrame, sweep: Sequence[str]) -> str:
    table = summary.copy()
    table["mean makespan (s) [95 % CI]"] = _intervals(table, "makespan_mean", "makespan")
    table["success rate [95 % CI]"] = _intervals(table, "success_rate", "success")
    columns = [
        "cell",
        *sweep,
        "planner",
        "n",
        "mean makespan (s) [95 % CI]",
        "makespan_p50",
        "makespan_p95",
        "success rate [95 % CI]",
        "planned_makespan",
        "carrier_distance_mean",
    ]
    return markdown_table(table, columns, MAX_TABLE_ROWS, SUMMARY_FILE)


def _comparison_table(comparisons: pd.DataFrame, sweep: Sequence[str]) -> str:
    table = comparisons.copy()
    table["makespan difference (s) [95 % CI]"] = _intervals(
        table, "makespan_diff_mean", "makespan_diff", sign=True
    )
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
        kind = "Sobol" if spec.design.kind == "sobol" else spec.design.kind.upper()
        return f"{kind} design of {spec.design.samples} points, design seed {spec.design.seed}"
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
    described = {cell.index: describe_values(cell.values) for cell in study_cells}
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
    parameters = [p for p in spec.sweep_paths if p != INSTANCE_AXIS]
    lines = analysis.findings(
        summary, comparisons, described, spec.precision, influence, parameters
    )
    if study_cells and study_cells[0].scenario.mission == "collect":
        from studies.findings import collect_findings

        lines += collect_findings(summary, spec.labels, spec.reference)
    return Analysis(lines, precision, influence, fits, instances)


def _precision_section(spec: StudySpec, table: pd.DataFrame) -> list[str]:
    assert spec.precision is not None
    p = spec.precision
    target = (
        f"{format_percent(p.halfwidth)} of the mean"
        if p.relative
        else format_number(p.halfwidth, "s")
    )
    return [
        "## Replications until the precision target",
        "",
        f"Each cell ran whole blocks of 256 replications until the 95 % interval of the mean "
        f"{p.metric} of every planner had a half-width of at most {target}, or "
        f"{format_number(p.maximum)} replications (at least {format_number(p.minimum)}; rule "
        "and its bias: docs/studies.md). All planners of a cell stop together, so "
        "comparisons pair every replication.",
        "",
        markdown_table(
            table,
            ["cell", "planner", "n", "makespan_mean", "halfwidth", "halfwidth_relative", "met"],
            MAX_TABLE_ROWS,
            PRECISION_FILE,
        ),
        "",
    ]


def _influence_section(spec: StudySpec, result: Analysis) -> list[str]:
    assert result.influence is not None
    table = result.influence.copy()
    table["parameter"] = table["parameter"].map(axis_label)
    sobol = table["sobol_first"].notna().any()
    fits = ", ".join(f"`{k}` {format_number(v)}" for k, v in (result.fits or {}).items())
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
    shown["win rate [95 % CI]"] = _intervals(shown, "win_rate", "win")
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


#: What each file or folder of a results directory holds, in the order report.md lists
#: them (only those present are listed).
RESULT_FILES: tuple[tuple[str, str], ...] = (
    (RUNS_PARQUET, "every run"),
    (RUNS_CSV, "the same as CSV"),
    (SUMMARY_FILE, "per cell × planner"),
    (COMPARISONS_FILE, "paired differences from the reference"),
    (PRECISION_FILE, "replications and half-widths per cell"),
    (INFLUENCE_FILE, "parameter influence"),
    (INSTANCES_FILE, "per planner over the instances"),
    (f"{PLOTS_DIR}/", "the figures, PNG and SVG"),
    (f"{PLANS_DIR}/", "plan JSON of every cell × planner"),
    (f"{TRACES_DIR}/", "MCAP traces for Foxglove"),
    (f"{PARTS_DIR}/", "the stored blocks of runs, for resume"),
    (STUDY_FILE, "the resolved study"),
    (MANIFEST_FILE, "every file's digest"),
)


def present_files(root: Path) -> list[str]:
    """The entries of :data:`RESULT_FILES` present in ``root`` (a folder counts when it
    holds a file; report.md and the plots are written with the report, so they count)."""
    found = []
    for name, _ in RESULT_FILES:
        path = root / name.rstrip("/")
        filled = path.is_dir() and any(child.is_file() for child in path.rglob("*"))
        if name == f"{PLOTS_DIR}/" or path.is_file() or filled:
            found.append(name)
    return found


def _files_text(files: Sequence[str]) -> str:
    what = dict(RESULT_FILES)
    listed = ", ".join(f"`{name}` ({what[name]})" for name in files if name in what)
    return f"Files: {listed}. See docs/studies.md for the columns."


def render_report(
    spec: StudySpec,
    study_text: str,
    provenance: dict[str, Any],
    summary: pd.DataFrame,
    comparisons: pd.DataFrame,
    figures: Sequence[ReportFigure],
    plan_figures: Sequence[tuple[str, str, str]],
    study_cells: Sequence[Cell],
    result: Analysis | None = None,
    omitted: Sequence[str] = (),
    files: Sequence[str] = (),
    unproven: Sequence[str] = (),
) -> str:
    sweep = spec.sweep_paths
    result = result if result is not None else analyse(spec, summary, comparisons, study_cells)
    runs = int(summary["n"].sum())
    noise = "no noise" if spec.noise_data is None else "noise as in the study below"
    if spec.precision is not None:
        replication_text = (
            f"replications until the precision target ({format_number(spec.precision.minimum)} "
            f"to {format_number(spec.precision.maximum)} per cell)"
        )
    else:
        replication_text = f"{format_number(spec.replications)} replications"
    obstacle_cost = site_cost_table(summary, study_cells)
    findings = list(result.findings)
    if obstacle_cost is not None:
        findings.append(site_cost_finding(obstacle_cost))
    lines = [
        f"# Study `{spec.name}`",
        "",
        "## Findings",
        "",
        *[f"- {line}" for line in findings],
        "",
        f"Written by dessim {provenance.get('dessim', '?')} from "
        f"`{provenance.get('source', spec.source)}` (created {provenance.get('created', '?')}).",
        f"{format_number(runs)} runs: {len(study_cells)} cells ({_design_text(spec)}) × "
        f"{len(spec.planners)} planners ({', '.join(spec.labels)}) × {replication_text}, "
        f"{noise}, seed {spec.seed}, engine {spec.engine}. Makespans in seconds, distances "
        "in metres; intervals are 95 %.",
        "",
        _files_text(files),
        "",
    ]
    if result.precision is not None:
        lines += _precision_section(spec, result.precision)
    if result.instances is not None:
        lines += _instances_section(spec, result.instances)
    if obstacle_cost is not None:
        shown = markdown_table(obstacle_cost, COLUMNS, MAX_TABLE_ROWS, "summary.csv")
        lines += site_cost_section(obstacle_cost, shown)
    if result.influence is not None and not result.influence.empty:
        lines += _influence_section(spec, result)
    lines += ["## Summary", "", _summary_table(summary, sweep), ""]
    if unproven:
        lines += [
            "Plans whose planner's search was cut by its time limit (`stats.proven` = 0 in "
            "`plans/`):",
            "",
            *[f"- {line}" for line in unproven],
            "",
        ]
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
    lines += [*omitted, ""] if omitted else []
    for number, entry in enumerate(figures, start=1):
        lines += [
            f"### Figure {number}. {entry.title}",
            "",
            f"![{entry.title}]({entry.name})",
            "",
            f"*Figure {number}.* {entry.caption} Vector version: `{entry.vector_name}`.",
            "",
        ]
    described = {cell.label: describe_values(cell.values) for cell in study_cells}
    plotted = len({cell for cell, _, _ in plan_figures})
    collect = bool(study_cells) and study_cells[0].scenario.mission == "collect"
    note = (
        f"Plans of every planner at {plotted} of {len(study_cells)} cells (at most "
        f"{MAX_PLAN_CELLS}, spread evenly over the cell order; every plan is in `plans/`, "
        "each plot also as SVG). Each plot shows, in 3D and from above, the carrier's path "
        "(m) from its start (square) through its stops (w1, w2, … in visiting order), each "
        "UAV's flight from its stop to its task (dashed) and each stop's reach (circles)"
        + (", and the flights back to the recovery stops (dotted)" if collect else "")
        + "."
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
    figures, omitted = draw_figures(store, spec, study_cells, summary, runs, result.influence)
    plan_figures = draw_plan_figures(store, spec, study_cells, workers)
    unproven = proof_notes(store, spec, study_cells)
    study_text = (store.root / STUDY_FILE).read_text(encoding="utf-8")
    provenance = dict(parse_yaml_mapping(study_text, str(store.study_file)).get("provenance") or {})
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
        omitted,
        present_files(store.root),
        unproven,
    )
    if spec.operated:  # policies or faults: their findings first, and a Policies section
        from studies import operations_report

        text = operations_report.insert(
            text, operations_report.operated_runs(store), store.plots, spec.sweep_paths
        )
    return store.write_text(REPORT_FILE, text)


def proof_notes(store: ResultsStore, spec: StudySpec, study_cells: Sequence[Cell]) -> list[str]:
    """One line per stored plan whose planner reports a proof (``stats.proven``, e.g.
    exact) and did not prove it: the cell, and the gap to the best bound it found."""
    from planners import get_planner

    claims = [
        entry.label
        for entry in spec.planners
        if hasattr(get_planner(entry.name), "last_stats")  # planners that report stats
    ]
    notes = []
    for cell in study_cells:
        for label in claims:
            stats = store.load_plan(cell.label, label).stats
            if "proven" in stats and stats["proven"] < 1.0:
                notes.append(
                    f"`{label}` at {cell.describe()}: NOT PROVEN, gap "
                    f"{100.0 * stats.get('gap', math.nan):.2f} % to the bound "
                    f"{stats.get('bound', math.nan):.2f} s"
                )
    return notes


def rebuild_report(directory: str | Path, workers: int | None = None) -> Path:
    """Recompute the statistics, plots and report of a finished results directory from its
    stored runs, study.yaml and plans (nothing is simulated); returns report.md."""
    check_workers(workers)
    root = Path(directory).expanduser().resolve()
    check_folder(root)
    ResultsLock(root, str(root)).refuse_if_held()  # a running study: say so, by PID
    ResultsStore.existing(root)  # refuse before taking the lock (which writes a file)
    with ResultsLock(root, str(root)):
        store = ResultsStore.existing(root)
        spec = load_study(store.study_file)
        try:
            return write_report(store, spec, cells(spec), store.runs_file(spec), workers)
        except StoppedWork as stop:
            raise StoppedWork(
                f"{root}: {stop}; nothing is lost: rebuild the report again"
            ) from None
