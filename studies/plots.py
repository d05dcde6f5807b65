"""Plots of a study, one function each: ``plot_x(data, ..., ax=None) -> Axes``.

Makespans are in seconds, success rates are fractions. Each function draws on
the axes it is given (or on a new figure) and never shows anything. Figures are
made with :class:`matplotlib.figure.Figure`, never through ``pyplot``, so the
caller's backend (a notebook's, say) is left as it was; the report saves them
as PNG. ``summary`` is the frame of :func:`studies.stats.summarise`, ``runs``
that of runs.parquet.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib as mpl
import matplotlib.ticker
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

#: Units of the paths a study commonly sweeps (axis labels say them).
UNITS: dict[str, str] = {
    "uav.range": "m",
    "uav.speed": "m/s",
    "carrier.max_speed": "m/s",
    "carrier.acceleration": "m/s²",
    "carrier.turn_rate": "rad/s",
    "carrier.unload_time": "s",
    "carrier.uavs": "count",
    "params.margin": "fraction of d_max",
}


def axis_label(path: str) -> str:
    """An axis label for a swept path, with its unit (cvs and factors are dimensionless)."""
    if path in UNITS:
        return f"{path} ({UNITS[path]})"
    if path.startswith("noise.") and path.endswith((".cv", ".value")):
        return f"{path} (dimensionless)"
    return path


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    result: Axes = Figure(figsize=(6.4, 4.2)).add_subplot()
    return result


def _series(
    summary: pd.DataFrame, parameter: str, others: Sequence[str]
) -> list[tuple[str, pd.DataFrame]]:
    """(label, rows sorted by ``parameter``) for each planner × combination of ``others``."""
    keys = ["planner", *others]
    result = []
    for key, group in summary.groupby(keys, sort=False):
        values = key if isinstance(key, tuple) else (key,)
        label = str(values[0])
        if others:
            label += " (" + ", ".join(f"{o}={v}" for o, v in zip(others, values[1:], strict=True))
            label += ")"
        result.append((label, group.sort_values(parameter)))
    return result


def plot_makespan_sweep(
    summary: pd.DataFrame,
    parameter: str,
    others: Sequence[str] = (),
    ax: Axes | None = None,
) -> Axes:
    """Mean makespan against ``parameter`` per planner, with its 95 % band and the
    deterministic (planned) makespan dashed. ``others``: further swept columns, one line
    per combination."""
    ax = _axes(ax)
    for label, rows in _series(summary, parameter, others):
        x = rows[parameter].to_numpy()
        (line,) = ax.plot(x, rows["makespan_mean"], marker="o", label=label)
        ax.fill_between(
            x,
            rows["makespan_ci95_low"].to_numpy(dtype=float),
            rows["makespan_ci95_high"].to_numpy(dtype=float),
            color=line.get_color(),
            alpha=0.2,
            linewidth=0,
        )
        ax.plot(x, rows["planned_makespan"], linestyle="--", color=line.get_color(), alpha=0.7)
    ax.plot([], [], linestyle="--", color="grey", label="planned (no noise)")
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel("makespan (s), mean and 95 % CI")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return ax


def plot_success_sweep(
    summary: pd.DataFrame,
    parameter: str,
    others: Sequence[str] = (),
    ax: Axes | None = None,
) -> Axes:
    """Success rate (every UAV reached its task) against ``parameter`` per planner, with the
    Wilson 95 % band."""
    ax = _axes(ax)
    for label, rows in _series(summary, parameter, others):
        x = rows[parameter].to_numpy()
        (line,) = ax.plot(x, rows["success_rate"], marker="o", label=label)
        ax.fill_between(
            x,
            rows["success_ci95_low"].to_numpy(dtype=float),
            rows["success_ci95_high"].to_numpy(dtype=float),
            color=line.get_color(),
            alpha=0.2,
            linewidth=0,
        )
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel("success rate (fraction, 95 % Wilson CI)")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return ax


def plot_makespan_ecdf(runs: pd.DataFrame, ax: Axes | None = None, title: str = "") -> Axes:
    """The empirical distribution (ECDF) of makespan per planner, for the runs given
    (normally those of one cell)."""
    ax = _axes(ax)
    for planner, group in runs.groupby("planner", sort=False):
        values = np.sort(group["makespan"].to_numpy(dtype=float))
        levels = np.arange(1, values.size + 1) / values.size
        ax.step(values, levels, where="post", label=str(planner))
    ax.set_xlabel("makespan (s)")
    ax.set_ylabel("fraction of runs ≤ x")
    ax.set_ylim(0.0, 1.02)
    if title:
        ax.set_title(title, fontsize="small")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="x-small")
    return ax


def plot_risk_tradeoff(
    summary: pd.DataFrame,
    along: str | None = None,
    others: Sequence[str] = (),
    ax: Axes | None = None,
) -> Axes:
    """Success rate against mean makespan, one point per cell and planner (up and to the
    left is better: fast and safe). Points are joined in the order of the swept column
    ``along``, one line per planner and combination of the ``others``, all lines of a
    planner in its colour."""
    ax = _axes(ax)
    colours = mpl.rcParams["axes.prop_cycle"].by_key()["color"]
    for index, (planner, rows) in enumerate(summary.groupby("planner", sort=False)):
        colour = colours[index % len(colours)]
        groups = rows.groupby(list(others), sort=False) if others else [((), rows)]
        for number, (_, line) in enumerate(groups):
            line = line.sort_values(along) if along is not None else line
            ax.plot(
                line["makespan_mean"],
                line["success_rate"],
                marker="o",
                markersize=4 if along is None else 6,
                linestyle="-" if along is not None else "none",
                color=colour,
                alpha=0.8 if along is not None else 0.5,
                label=str(planner) if number == 0 else None,
            )
    ax.set_xlabel("mean makespan (s)")
    ax.set_ylabel("success rate (fraction)")
    if along is not None:
        ax.set_title(f"points joined along {along}", fontsize="small")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return ax


def plot_aggregate_sweep(
    summary: pd.DataFrame, parameter: str, column: str = "makespan_mean", ax: Axes | None = None
) -> Axes:
    """Per planner, the mean over the other swept parameters of ``column`` at each value of
    ``parameter``, with a band from the smallest to the largest (used when there are too
    many combinations of the others to draw one line each)."""
    ax = _axes(ax)
    for planner, rows in summary.groupby("planner", sort=False):
        stats = rows.groupby(parameter)[column].agg(["mean", "min", "max"]).sort_index()
        x = stats.index.to_numpy()
        (line,) = ax.plot(x, stats["mean"], marker="o", label=str(planner))
        ax.fill_between(x, stats["min"], stats["max"], color=line.get_color(), alpha=0.15)
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel("mean makespan (s)" if column == "makespan_mean" else "success rate (fraction)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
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
    summary: pd.DataFrame, parameter: str, column: str = "makespan_mean", ax: Axes | None = None
) -> Axes:
    """Each cell's ``column`` against ``parameter`` (one dot per cell and planner) with a
    smoothed trend per planner (:func:`smoothed_trend`): for sampled designs, where
    every cell has its own value of every parameter. A choice axis of strings draws one
    column of dots per choice, and each choice's mean as the trend."""
    ax = _axes(ax)
    values = summary[parameter]
    numeric = pd.api.types.is_numeric_dtype(values) and not pd.api.types.is_bool_dtype(values)
    categories = [] if numeric else list(dict.fromkeys(values.astype(str)))
    planners = list(dict.fromkeys(summary["planner"]))
    for number, (planner, rows) in enumerate(summary.groupby("planner", sort=False)):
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
        dots = ax.scatter(x, y, s=8, alpha=0.35, label=str(planner))
        colour = np.asarray(dots.get_facecolor(), dtype=float)[0, :3]
        ax.plot(tx, ty, color=tuple(colour), linewidth=2, marker="" if numeric else "D")
    if not numeric:
        ax.set_xticks(range(len(categories)), categories)
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel(
        "mean makespan per cell (s)" if column == "makespan_mean" else "success rate (fraction)"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return ax


def plot_influence(ranking: pd.DataFrame, ax: Axes | None = None) -> Axes:
    """Parameter influence on the mean makespan: |standardised regression coefficient| and,
    where estimated, the first-order Sobol index, one bar group per parameter."""
    ax = _axes(ax)
    parameters = ranking["parameter"].drop_duplicates().tolist()
    planners = ranking["planner"].drop_duplicates().tolist()
    measures = [c for c in ("src_abs", "sobol_first") if ranking[c].notna().any()]
    width = 0.8 / max(1, len(planners) * len(measures))
    positions = np.arange(len(parameters))
    k = 0
    for planner in planners:
        rows = ranking[ranking["planner"] == planner].set_index("parameter").loc[parameters]
        for measure in measures:
            name = "|SRC|" if measure == "src_abs" else "Sobol S1"
            ax.bar(
                positions + k * width,
                rows[measure].to_numpy(dtype=float),
                width,
                label=f"{planner} {name}",
            )
            k += 1
    ax.set_xticks(
        positions + width * (k - 1) / 2,
        [axis_label(p) for p in parameters],
        rotation=20,
        ha="right",
        fontsize="small",
    )
    ax.set_ylabel("influence on mean makespan\n(|SRC|, S1: dimensionless)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize="x-small")
    return ax


def plot_performance_profile(ratios: pd.DataFrame, ax: Axes | None = None) -> Axes:
    """Dolan & Moré performance profile: for each planner, the fraction of problems (cells)
    whose mean makespan is within a factor τ of the best planner's, against τ ≥ 1.
    ``ratios``: one column per planner, one row per problem, values ≥ 1."""
    ax = _axes(ax)
    finite = ratios.to_numpy(dtype=float)
    top = float(np.nanmax(finite)) if finite.size else 1.0
    top = max(top * 1.05, 1.05)
    for planner in ratios.columns:
        values = np.sort(ratios[planner].to_numpy(dtype=float))
        levels = np.arange(1, values.size + 1) / values.size
        ax.step(np.r_[1.0, values, top], np.r_[0.0, levels, 1.0], where="post", label=str(planner))
    ax.set_xscale("log")
    ticks = [t for t in (1, 1.1, 1.25, 1.5, 2, 3, 5, 10, 20, 50, 100, 1000) if t <= top]
    ax.xaxis.set_major_locator(mpl.ticker.FixedLocator(ticks))
    ax.xaxis.set_major_formatter(mpl.ticker.FuncFormatter(lambda value, _: f"{value:g}"))
    ax.xaxis.set_minor_formatter(mpl.ticker.NullFormatter())
    ax.set_xlabel("τ: makespan ratio to the best planner (dimensionless, log scale)")
    ax.set_ylabel("fraction of problems within τ of the best")
    ax.set_ylim(0.0, 1.02)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="small")
    return ax


def save_figure(figure: Figure, path: str | Path) -> None:
    """Lay out and save a figure (format from the suffix, PNG in the report; 120 dpi)."""
    figure.tight_layout()
    figure.savefig(path, dpi=120)
