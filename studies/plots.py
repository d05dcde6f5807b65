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
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure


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
    ax.set_xlabel(parameter)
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
    ax.set_xlabel(parameter)
    ax.set_ylabel("success rate (95 % Wilson CI)")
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
                color=colour,
                alpha=0.8,
                label=str(planner) if number == 0 else None,
            )
    ax.set_xlabel("mean makespan (s)")
    ax.set_ylabel("success rate")
    if along is not None:
        ax.set_title(f"points joined along {along}", fontsize="small")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return ax


def save_figure(figure: Figure, path: str | Path) -> None:
    """Lay out and save a figure (format from the suffix, PNG in the report; 120 dpi)."""
    figure.tight_layout()
    figure.savefig(path, dpi=120)
