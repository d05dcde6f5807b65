"""Plots of a study, one function each: ``plot_x(data, ..., ax=None) -> Axes``.

Makespans are in seconds, success rates are fractions. Each function draws on
the axes it is given (or on a new figure) and never shows anything. Figures are
made with :class:`matplotlib.figure.Figure`, never through ``pyplot``, so the
caller's backend (a notebook's, say) is left as it was; the report saves them
as PNG and SVG. ``summary`` is the frame of :func:`studies.stats.summarise`,
``runs`` that of runs.parquet.

The rules every figure follows (docs/studies.md, "Report and progress"):

- names and numbers go through :mod:`dessim.display` (display names with units,
  4 significant digits); the CSVs keep the raw names;
- a planner has one colour and one marker in every figure of a study
  (:func:`planner_styles`); where the lines of several planners coincide
  (:func:`coinciding_planners`) their points are offset sideways
  (:data:`DODGE` of the axis span) so that each shows, and the caption says so;
- success axes end at 1 (a rate above 1 does not exist);
- a multi-panel figure has one legend, outside the panels
  (:func:`figure_legend`), and no empty panel slots where a layout without them
  exists (:func:`panel_grid`);
- an axis over a few swept values has a tick at each value and no others.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import matplotlib as mpl
import matplotlib.ticker
import numpy as np
import pandas as pd
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from dessim.display import axis_label, format_number, quantity

__all__ = [
    "DODGE",
    "axis_label",
    "coinciding_planners",
    "figure_legend",
    "panel_grid",
    "planner_styles",
    "plot_aggregate_sweep",
    "plot_design_scatter",
    "plot_influence",
    "plot_instance_ratios",
    "plot_makespan_ecdf",
    "plot_makespan_sweep",
    "plot_performance_profile",
    "plot_risk_tradeoff",
    "plot_success_sweep",
    "save_figure",
    "smoothed_trend",
]

#: Markers of the planners, in listed order (with the default colour cycle).
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
#: Sideways offset of coinciding planners' points, as a fraction of the x span.
DODGE = 0.012
#: Two series coincide when they differ by at most this fraction of the y span.
COINCIDE = 0.004
#: Swept values up to this many get one tick each.
MAX_VALUE_TICKS = 10

Style = tuple[str, str]  # (colour, marker)


def planner_styles(planners: Sequence[str]) -> dict[str, Style]:
    """Colour and marker of each planner, by its position in the study's list."""
    colours = mpl.rcParams["axes.prop_cycle"].by_key()["color"]
    return {
        str(p): (colours[k % len(colours)], MARKERS[k % len(MARKERS)])
        for k, p in enumerate(planners)
    }


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    result: Axes = Figure(figsize=(6.4, 4.2), layout="constrained").add_subplot()
    return result


def _styles(summary: pd.DataFrame, styles: Mapping[str, Style] | None) -> Mapping[str, Style]:
    if styles is not None:
        return styles
    return planner_styles(list(dict.fromkeys(summary["planner"].astype(str))))


def coinciding_planners(summary: pd.DataFrame, parameter: str, column: str) -> list[str]:
    """The planners whose ``column`` against ``parameter`` coincides with another
    planner's line (every point within :data:`COINCIDE` of the y span), in listed order.
    ``summary`` holds one panel's rows (one row per value and planner)."""
    table = summary.pivot_table(index=parameter, columns="planner", values=column, sort=True)
    values = table.to_numpy(dtype=float)
    if values.size == 0:
        return []
    span = float(np.nanmax(values) - np.nanmin(values))
    scale = max(span, 1e-9 * float(np.nanmax(np.abs(values))), 1e-12)
    planners = [str(p) for p in table.columns]
    found: set[str] = set()
    for a in range(len(planners)):
        for b in range(a + 1, len(planners)):
            gap = np.nanmax(np.abs(values[:, a] - values[:, b]))
            if gap <= COINCIDE * scale:
                found |= {planners[a], planners[b]}
    order = list(dict.fromkeys(summary["planner"].astype(str)))
    return [p for p in order if p in found]


def _dodge(x: np.ndarray, planner: str, coincide: Sequence[str], span: float) -> np.ndarray:
    if planner not in coincide or len(coincide) < 2:
        return x
    k = list(coincide).index(planner)
    return np.asarray(x + (k - (len(coincide) - 1) / 2) * DODGE * span, dtype=float)


def _value_ticks(ax: Axes, values: pd.Series) -> None:
    """One tick per swept value when there are few (and none between them)."""
    if not pd.api.types.is_numeric_dtype(values) or pd.api.types.is_bool_dtype(values):
        return
    unique = np.unique(values.to_numpy(dtype=float))
    if 1 < unique.size <= MAX_VALUE_TICKS:
        ax.set_xticks(unique, [format_number(float(v)) for v in unique])
        ax.xaxis.set_minor_locator(mpl.ticker.NullLocator())


def _x_span(values: pd.Series) -> float:
    numeric = values.to_numpy(dtype=float)
    return float(numeric.max() - numeric.min()) if numeric.size else 0.0


def _banded_lines(
    ax: Axes, summary: pd.DataFrame, parameter: str, metric: str, styles: Mapping[str, Style]
) -> Iterator[tuple[np.ndarray, pd.DataFrame, str]]:
    """Per planner, ``metric``'s mean (``makespan_mean`` or ``success_rate``) against
    ``parameter`` with its 95 % band, coinciding planners offset sideways; yields each
    planner's x, rows and colour for what the caller adds."""
    column = "makespan_mean" if metric == "makespan" else "success_rate"
    coincide = coinciding_planners(summary, parameter, column)
    span = _x_span(summary[parameter])
    for planner, rows in summary.groupby("planner", sort=False):
        colour, marker = styles[str(planner)]
        rows = rows.sort_values(parameter)
        x = _dodge(rows[parameter].to_numpy(dtype=float), str(planner), coincide, span)
        ax.plot(x, rows[column], marker=marker, color=colour, label=str(planner), clip_on=False)
        ax.fill_between(
            x,
            rows[f"{metric}_ci95_low"].to_numpy(dtype=float),
            rows[f"{metric}_ci95_high"].to_numpy(dtype=float),
            color=colour,
            alpha=0.2,
            linewidth=0,
        )
        yield x, rows, colour


def plot_makespan_sweep(
    summary: pd.DataFrame,
    parameter: str,
    ax: Axes | None = None,
    styles: Mapping[str, Style] | None = None,
    legend: bool = True,
) -> Axes:
    """Mean makespan against ``parameter`` per planner, with its 95 % band and the
    planned (noise-free) makespan dashed. ``summary``: one panel's rows."""
    ax = _axes(ax)
    styles = _styles(summary, styles)
    for x, rows, colour in _banded_lines(ax, summary, parameter, "makespan", styles):
        ax.plot(x, rows["planned_makespan"], linestyle="--", color=colour, alpha=0.7)
    _value_ticks(ax, summary[parameter])
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel("makespan (s)")
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(handles=sweep_handles(styles, planned=True), fontsize="small")
    return ax


def sweep_handles(
    styles: Mapping[str, Style], planned: bool = False, markers: bool = True
) -> list[Line2D]:
    """Legend entries: each planner's line (and marker), with ``planned`` the dashed
    planned line and the confidence band."""
    handles = [
        Line2D([], [], color=c, marker=m if markers else "", label=p)
        for p, (c, m) in styles.items()
    ]
    if planned:
        handles.append(Line2D([], [], color="grey", linestyle="--", label="planned (no noise)"))
        handles.append(Line2D([], [], color="grey", linewidth=6, alpha=0.25, label="95 % CI"))
    return handles


def bar_handles(styles: Mapping[str, Style]) -> list[Patch]:
    """Legend entries of a bar chart: each planner's colour."""
    return [Patch(color=c, label=p) for p, (c, _) in styles.items()]


def success_limits(low: float) -> tuple[float, float]:
    """The y range of a success axis: up to exactly 1, down to the lowest value shown
    rounded down to a tenth (0 when it is below one half)."""
    bottom = 0.0 if not math.isfinite(low) or low < 0.5 else math.floor(low * 10) / 10
    return (bottom - 0.02 * (1.0 - bottom), 1.0)


def plot_success_sweep(
    summary: pd.DataFrame,
    parameter: str,
    ax: Axes | None = None,
    styles: Mapping[str, Style] | None = None,
    legend: bool = True,
    low: float | None = None,
) -> Axes:
    """Success rate (every UAV of the run landed, or reached its task) against
    ``parameter`` per planner, with the Wilson 95 % band; the axis ends at 1 (``low``:
    the lowest value the shared axis must show)."""
    ax = _axes(ax)
    styles = _styles(summary, styles)
    list(_banded_lines(ax, summary, parameter, "success", styles))
    _value_ticks(ax, summary[parameter])
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel("success rate (fraction of runs)")
    floor = float(summary["success_ci95_low"].min()) if low is None else low
    ax.set_ylim(*success_limits(floor))
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(handles=sweep_handles(styles), fontsize="small")
    return ax


def plot_makespan_ecdf(
    runs: pd.DataFrame,
    ax: Axes | None = None,
    title: str = "",
    styles: Mapping[str, Style] | None = None,
    legend: bool = True,
) -> Axes:
    """The empirical distribution (ECDF) of makespan per planner, for the runs given
    (normally those of one cell)."""
    ax = _axes(ax)
    styles = _styles(runs, styles)
    for planner, group in runs.groupby("planner", sort=False):
        values = np.sort(group["makespan"].to_numpy(dtype=float))
        levels = np.arange(1, values.size + 1) / values.size
        ax.step(values, levels, where="post", label=str(planner), color=styles[str(planner)][0])
    ax.set_xlabel("makespan (s)")
    ax.set_ylabel("fraction of runs ≤ x")
    ax.set_ylim(0.0, 1.0)
    if title:
        ax.set_title(title, fontsize="small")
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize="x-small")
    return ax


def plot_risk_tradeoff(
    summary: pd.DataFrame,
    along: str | None = None,
    others: Sequence[str] = (),
    ax: Axes | None = None,
    styles: Mapping[str, Style] | None = None,
    legend: bool = True,
) -> Axes:
    """Success rate against mean makespan, one point per cell and planner (up and to the
    left is better: fast and safe). Points are joined in the order of the swept column
    ``along``, one line per planner and combination of the ``others``, all lines of a
    planner in its colour."""
    ax = _axes(ax)
    styles = _styles(summary, styles)
    for planner, rows in summary.groupby("planner", sort=False):
        colour, marker = styles[str(planner)]
        groups = rows.groupby(list(others), sort=False) if others else [((), rows)]
        for number, (_, line) in enumerate(groups):
            line = line.sort_values(along) if along is not None else line
            ax.plot(
                line["makespan_mean"],
                line["success_rate"],
                marker=marker,
                markersize=4 if along is None else 5,
                linestyle="-" if along is not None else "none",
                color=colour,
                alpha=0.8 if along is not None else 0.5,
                label=str(planner) if number == 0 else None,
                clip_on=False,
            )
    ax.set_xlabel("mean makespan (s)")
    ax.set_ylabel("success rate (fraction of runs)")
    ax.set_ylim(*success_limits(float(summary["success_rate"].min())))
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(handles=sweep_handles(styles), fontsize="small")
    return ax


def plot_aggregate_sweep(
    summary: pd.DataFrame,
    parameter: str,
    column: str = "makespan_mean",
    ax: Axes | None = None,
    styles: Mapping[str, Style] | None = None,
    legend: bool = True,
) -> Axes:
    """Per planner, the mean over the other swept parameters of ``column`` at each value of
    ``parameter``, with a band from the smallest to the largest (used when there are too
    many combinations of the others to draw one panel each)."""
    ax = _axes(ax)
    styles = _styles(summary, styles)
    for planner, rows in summary.groupby("planner", sort=False):
        colour, marker = styles[str(planner)]
        stats = rows.groupby(parameter)[column].agg(["mean", "min", "max"]).sort_index()
        x = stats.index.to_numpy()
        ax.plot(x, stats["mean"], marker=marker, color=colour, label=str(planner))
        ax.fill_between(x, stats["min"], stats["max"], color=colour, alpha=0.15)
    _value_ticks(ax, summary[parameter])
    ax.set_xlabel(axis_label(parameter))
    if column == "success_rate":
        ax.set_ylabel("success rate (fraction of runs)")
        ax.set_ylim(*success_limits(float(summary[column].min())))
    else:
        ax.set_ylabel("mean makespan (s)")
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(handles=sweep_handles(styles), fontsize="small")
    return ax


def smoothed_trend(x: np.ndarray, y: np.ndarray, points: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """A running-mean trend of y against x: the mean of the nearest ⌈n/10⌉ points (by
    rank of x, at least 5) at ``points`` evenly spaced ranks (a k-nearest-neighbour
    smoother; robust, no parameters to tune)."""
    order = np.argsort(x, kind="stable")
    xs, ys = np.asarray(x, dtype=float)[order], np.asarray(y, dtype=float)[order]
    n = xs.size
    if n == 0:
        return xs, ys
    window = max(5, -(-n // 10))
    kernel = np.ones(min(window, n)) / min(window, n)
    smooth = np.convolve(ys, kernel, mode="valid")
    centres = np.convolve(xs, kernel, mode="valid")
    pick = np.unique(np.linspace(0, smooth.size - 1, min(points, smooth.size)).astype(int))
    return centres[pick], smooth[pick]


def plot_design_scatter(
    summary: pd.DataFrame,
    parameter: str,
    column: str = "makespan_mean",
    ax: Axes | None = None,
    styles: Mapping[str, Style] | None = None,
    legend: bool = True,
    log: bool = False,
) -> Axes:
    """Each cell's ``column`` against ``parameter`` (one dot per cell and planner) with a
    smoothed trend per planner (:func:`smoothed_trend`): for sampled designs, where
    every cell has its own value of every parameter. A choice axis of strings draws one
    column of dots per choice, and each choice's mean as the trend. ``log``: a log x
    axis (a parameter sampled on a log scale)."""
    ax = _axes(ax)
    styles = _styles(summary, styles)
    values = summary[parameter]
    numeric = pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values)
    categories = [] if numeric else list(dict.fromkeys(values.astype(str)))
    planners = list(dict.fromkeys(summary["planner"]))
    for number, (planner, rows) in enumerate(summary.groupby("planner", sort=False)):
        colour, _ = styles[str(planner)]
        y = rows[column].to_numpy(dtype=float)
        if numeric:
            x = rows[parameter].to_numpy(dtype=float)
            tx, ty = smoothed_trend(x, y)
        else:  # choices: one column of dots per choice, the trend is each choice's mean
            index = rows[parameter].astype(str).map(categories.index).to_numpy(dtype=float)
            offset = (number - (len(planners) - 1) / 2) * 0.8 / max(len(planners), 1)
            x = index + offset
            tx = np.arange(len(categories)) + offset
            ty = np.array(
                [
                    y[index == k].mean() if (index == k).any() else np.nan
                    for k in range(len(categories))
                ]
            )
        ax.scatter(x, y, s=7, alpha=0.3, color=colour, linewidths=0)
        ax.plot(tx, ty, color=colour, linewidth=2, marker="" if numeric else "D")
    if not numeric:
        ax.set_xticks(range(len(categories)), categories)
    ax.set_xlabel(axis_label(parameter) + (", log scale" if log and numeric else ""))
    if log and numeric:
        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(mpl.ticker.FuncFormatter(lambda v, _: format_number(v)))
        ax.xaxis.set_minor_formatter(mpl.ticker.NullFormatter())
    if column == "success_rate":
        ax.set_ylabel("success rate (fraction of runs)")
        ax.set_ylim(*success_limits(float(summary[column].min())))
    else:
        ax.set_ylabel("mean makespan per cell (s)")
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(handles=scatter_handles(styles), fontsize="small")
    return ax


def scatter_handles(styles: Mapping[str, Style]) -> list[Line2D]:
    """Legend entries of a design scatter: a planner's dots and its smoothed trend."""
    handles = [
        Line2D([], [], color=c, marker="o", linestyle="", alpha=0.5, label=f"{p}: one cell")
        for p, (c, _) in styles.items()
    ]
    handles += [
        Line2D([], [], color=c, linewidth=2, label=f"{p}: running mean")
        for p, (c, _) in styles.items()
    ]
    return handles


def plot_influence(
    ranking: pd.DataFrame,
    measure: str = "src_abs",
    ax: Axes | None = None,
    styles: Mapping[str, Style] | None = None,
    legend: bool = True,
) -> Axes:
    """Parameter influence on the mean makespan as horizontal bars, one group per
    parameter (most influential on top), one bar per planner: ``measure`` is
    ``src_abs`` (|standardised regression coefficient|) or ``sobol_first``."""
    ax = _axes(ax)
    styles = _styles(ranking, styles)
    order = ranking.groupby("parameter", sort=False)["src_abs"].mean().sort_values()
    parameters = order.index.tolist()  # ascending: barh draws the first at the bottom
    planners = list(dict.fromkeys(ranking["planner"].astype(str)))
    height = 0.8 / max(1, len(planners))
    positions = np.arange(len(parameters))
    for k, planner in enumerate(planners):
        rows = ranking[ranking["planner"] == planner].set_index("parameter")
        values = rows.reindex(parameters)[measure].to_numpy(dtype=float)
        ax.barh(
            positions - (k - (len(planners) - 1) / 2) * height,  # the first planner on top
            values,
            height,
            color=styles[planner][0],
            label=planner,
        )
    ax.set_yticks(positions, [quantity(p).name for p in parameters])
    ax.set_xlim(0.0, 1.0)
    ax.set_xlabel("|SRC| (dimensionless)" if measure == "src_abs" else "first-order Sobol index S1")
    ax.grid(alpha=0.3, axis="x")
    if legend:
        ax.legend(fontsize="small")
    return ax


def plot_performance_profile(
    ratios: pd.DataFrame,
    ax: Axes | None = None,
    styles: Mapping[str, Style] | None = None,
    legend: bool = True,
) -> Axes:
    """Dolan & Moré performance profile: for each planner, the fraction of problems (cells)
    whose mean makespan is within a factor τ of the best planner's, against τ ≥ 1.
    ``ratios``: one column per planner, one row per problem, values ≥ 1."""
    ax = _axes(ax)
    styles = styles or planner_styles([str(c) for c in ratios.columns])
    finite = ratios.to_numpy(dtype=float)
    top = float(np.nanmax(finite)) if finite.size else 1.0
    top = max(top * 1.05, 1.05)
    for planner in ratios.columns:
        colour = styles[str(planner)][0]
        values = np.sort(ratios[planner].to_numpy(dtype=float))
        levels = np.arange(1, values.size + 1) / values.size
        ax.step(
            np.r_[1.0, values, top],
            np.r_[0.0, levels, 1.0],
            where="post",
            label=str(planner),
            color=colour,
            clip_on=False,
        )
    ax.set_xscale("log")
    ticks = [t for t in (1, 1.1, 1.25, 1.5, 2, 3, 5, 10, 20, 50, 100, 1000) if t <= top]
    ax.xaxis.set_major_locator(mpl.ticker.FixedLocator(ticks))
    ax.xaxis.set_major_formatter(mpl.ticker.FuncFormatter(lambda value, _: f"{value:g}"))
    ax.xaxis.set_minor_formatter(mpl.ticker.NullFormatter())
    ax.set_xlim(1 / 1.01, top)  # a little room, so a curve at τ = 1 or at 1 shows
    ax.set_xlabel("τ: makespan ratio to the best planner (log scale)")
    ax.set_ylabel("fraction of problems within τ of the best")
    ax.set_ylim(-0.01, 1.03)
    ax.grid(alpha=0.3, which="both")
    if legend:
        ax.legend(fontsize="small")
    return ax


def plot_instance_ratios(
    ratios: pd.DataFrame,
    reference: str,
    ax: Axes | None = None,
    styles: Mapping[str, Style] | None = None,
    legend: bool = True,
) -> Axes:
    """Each planner's mean makespan over the reference's, one row per problem
    (``ratios``: index = the problem's name, one column per planner); the reference's
    line at 1, below 1 is faster. Rows in the order given, the first on top."""
    ax = _axes(ax)
    styles = styles or planner_styles([str(c) for c in ratios.columns])
    positions = np.arange(len(ratios))[::-1]
    ax.axvline(1.0, color=styles.get(reference, ("black", ""))[0], linewidth=1.2)
    for planner in ratios.columns:
        if planner == reference:
            continue
        colour, marker = styles[str(planner)]
        ax.plot(
            ratios[planner].to_numpy(dtype=float),
            positions,
            marker=marker,
            linestyle="none",
            color=colour,
            label=str(planner),
        )
    ax.set_yticks(positions, [str(name) for name in ratios.index], fontsize="small")
    ax.set_ylim(-0.7, len(ratios) - 0.3)
    ax.set_xlabel(f"mean makespan / {reference}'s (below 1: faster)")
    ax.grid(alpha=0.3, axis="x")
    if legend:
        ax.legend(fontsize="small")
    return ax


def panel_grid(count: int, shape: tuple[int, int] | None = None) -> tuple[int, int]:
    """(rows, columns) for ``count`` panels: ``shape`` when it holds exactly ``count``,
    else ⌈√count⌉ to 4 columns, the fewest empty slots first, then more columns (7
    panels: 2 × 4, the empty slot holds the legend)."""
    if shape is not None and shape[0] * shape[1] == count:
        return shape
    if count <= 1:
        return 1, 1
    low = min(4, math.ceil(math.sqrt(count)))
    best = min(range(low, min(count, 4) + 1), key=lambda c: (-(-count // c) * c - count, -c))
    return -(-count // best), best


def figure_legend(
    figure: Figure,
    handles: Sequence[Artist],
    columns: int | None = None,
    slot: Axes | None = None,
) -> None:
    """One legend for the whole figure, never over the data: in the empty panel slot
    ``slot`` when there is one, else to the right of the panels (a constrained layout
    makes room for it; ``columns``: how many columns in the slot)."""
    if slot is not None:
        slot.set_visible(True)
        slot.axis("off")
        slot.legend(
            handles=list(handles),
            loc="center",
            fontsize="small",
            frameon=False,
            ncols=columns or 1,
        )
        return
    figure.legend(handles=list(handles), loc="outside right upper", fontsize="small", frameon=False)


def save_figure(figure: Figure, path: str | Path, format: str | None = None) -> None:
    """Save a figure (format from ``format`` or the suffix; PNG at 120 dpi). A figure
    without a layout engine is laid out tightly first."""
    if figure.get_layout_engine() is None:
        figure.tight_layout()
    figure.savefig(path, dpi=120, format=format)
