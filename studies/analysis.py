"""Study-level analysis of the summary: findings, precision, influence ranking, instance sets.

Everything here is a pure function of the frames of :mod:`studies.stats`
(``summary``: one row per cell × planner; ``comparisons``: paired differences
from the reference), so ``dessim report`` recomputes it from runs.parquet.
Makespans are in seconds.

- **Instance sets** (:func:`instance_aggregate`): every cell is one *problem*
  (an instance, crossed with any other swept values). Per planner: the mean of
  its cell means; the arithmetic and geometric means of the ratio of its mean
  makespan to the reference's; the *win rate*, the fraction of problems where
  its mean makespan is the lowest (ties, within a relative 1e-9, are a win for
  every tied planner), with a Wilson 95 % interval; and the Dolan–Moré
  performance-profile ratios (:func:`profile_ratios`): mean makespan over the
  best planner's on the same problem.
- **Influence** (:func:`influence_ranking`): standardised regression
  coefficients (SRC) of the cell means on the numeric swept parameters, by
  least squares on z-scores (SRC_j = β_j·σ_j/σ_y; with the model's R², which
  says how much of the variation a linear model explains), and for Sobol
  designs of at least :data:`MIN_SOBOL_SAMPLES` cells the first-order Sobol
  index of each parameter, estimated from the given sample (no extra runs, no
  library: SALib is not a dependency) as a correlation ratio: the cells are
  sorted by the parameter and cut into B = ⌊√n⌋ bins of equal count, and
  S1 = (SS_between − (B − 1)·MS_within) / SS_total (the between-bin share of the
  variance of the cell means, less its expected value under no effect;
  Plischke, Borgonovo & Smith 2013 for the binning estimator), clipped to [0, 1].
- **Findings** (:func:`findings`): the sentences that open the report.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from planners.linalg import least_squares, log_sum, project
from studies.sequential import Precision
from studies.stats import wilson_interval

#: The fewest cells of a Sobol design for which first-order indices are estimated.
MIN_SOBOL_SAMPLES = 64
#: Relative tolerance within which two mean makespans tie.
TIE_TOLERANCE = 1e-9
#: Success below this rate is reported among the findings.
SUCCESS_FLOOR = 0.99


def _means(summary: pd.DataFrame) -> pd.DataFrame:
    """Mean makespan, one row per cell, one column per planner (in listed order)."""
    planners = list(dict.fromkeys(summary["planner"]))
    table = summary.pivot(index="cell", columns="planner", values="makespan_mean")
    return table[planners]


def _winners(means: pd.DataFrame) -> pd.DataFrame:
    best = means.min(axis=1)
    return means.le(best * (1 + TIE_TOLERANCE), axis=0)


def profile_ratios(summary: pd.DataFrame) -> pd.DataFrame:
    """Per cell (row) and planner (column): mean makespan / the best planner's mean."""
    means = _means(summary)
    return means.div(means.min(axis=1), axis=0)


def instance_aggregate(summary: pd.DataFrame, reference: str) -> pd.DataFrame:
    """One row per planner, aggregated over the cells (problems); see the module doc."""
    means = _means(summary)
    wins = _winners(means)
    ratio = means.div(means[reference], axis=0)
    rows = []
    for planner in means.columns:
        count = int(means[planner].notna().sum())
        won = int(wins[planner].sum())
        interval = wilson_interval(won, count)
        rows.append(
            {
                "planner": planner,
                "problems": count,
                "makespan_mean": float(means[planner].mean()),
                "ratio_mean": float(ratio[planner].mean()),
                "ratio_geomean": geometric_mean(ratio[planner].to_numpy(dtype=float)),
                "wins": won,
                "win_rate": interval.estimate,
                "win_ci95_low": interval.low,
                "win_ci95_high": interval.high,
            }
        )
    return pd.DataFrame(rows)


def _numeric(summary: pd.DataFrame, parameters: Sequence[str]) -> list[str]:
    result = []
    for path in parameters:
        column = summary[path]
        numeric = pd.api.types.is_numeric_dtype(column)
        if numeric and not pd.api.types.is_bool_dtype(column) and column.nunique() > 1:
            result.append(path)
    return result


def geometric_mean(values: np.ndarray) -> float:
    """exp(mean(log v)) by :mod:`math` (NumPy's log and exp loops are CPU-dispatched)."""
    return math.exp(log_sum(values) / values.size) if values.size else math.nan


def first_order_sobol(x: np.ndarray, y: np.ndarray) -> float:
    """The first-order index of y on x from a given sample (binned correlation ratio, see
    the module doc), clipped to [0, 1]; NaN for fewer than 8 points or constant y."""
    n = x.size
    total = float(((y - y.mean()) ** 2).sum())
    if n < 8 or total == 0.0:
        return math.nan
    bins = max(2, math.isqrt(n))
    order = np.argsort(x, kind="stable")
    groups = np.array_split(y[order], bins)
    between = sum(g.size * (g.mean() - y.mean()) ** 2 for g in groups)
    within = sum(float(((g - g.mean()) ** 2).sum()) for g in groups)
    corrected = between - (bins - 1) * within / (n - bins)
    return float(min(1.0, max(0.0, corrected / total)))


def influence_ranking(
    summary: pd.DataFrame, parameters: Sequence[str], sobol: bool
) -> tuple[pd.DataFrame, dict[str, float]]:
    """Per planner and numeric parameter: ``src`` (signed), ``src_abs`` and, when ``sobol``
    (a Sobol design of at least MIN_SOBOL_SAMPLES cells), ``sobol_first``; ranked by
    |SRC| within each planner. Also each planner's R² of the linear model."""
    numeric = _numeric(summary, parameters)
    rows: list[dict[str, object]] = []
    fits: dict[str, float] = {}
    for planner, group in summary.groupby("planner", sort=False):
        y = group["makespan_mean"].to_numpy(dtype=float)
        if not numeric or y.size <= len(numeric) + 1 or y.std() == 0.0:
            continue
        x = group[numeric].to_numpy(dtype=float)
        zx = (x - x.mean(axis=0)) / x.std(axis=0)
        zy = (y - y.mean()) / y.std()
        coefficients = least_squares(zx, zy)  # fixed rounding: no BLAS/LAPACK kernel
        fitted = project(zx, coefficients)
        fits[str(planner)] = float(1.0 - ((zy - fitted) ** 2).sum() / (zy**2).sum())
        entries = []
        for k, path in enumerate(numeric):
            entries.append(
                {
                    "planner": planner,
                    "parameter": path,
                    "src": float(coefficients[k]),
                    "src_abs": abs(float(coefficients[k])),
                    "sobol_first": first_order_sobol(x[:, k], y) if sobol else math.nan,
                }
            )
        rows += sorted(entries, key=lambda e: -float(e["src_abs"]))  # type: ignore[arg-type]
    columns = ["planner", "parameter", "src", "src_abs", "sobol_first"]
    return pd.DataFrame(rows, columns=columns), fits


def precision_table(summary: pd.DataFrame, precision: Precision) -> pd.DataFrame:
    """Per cell × planner: replications used, the 95 % half-width reached (in the metric's
    unit and relative to the mean), the target, and whether it was met."""
    if precision.metric != "makespan":  # summary.csv has the interval of makespan only
        raise ValueError(f"no interval of {precision.metric} in the summary")
    half = (summary["makespan_ci95_high"] - summary["makespan_ci95_low"]) / 2.0
    target = (
        precision.halfwidth * summary["makespan_mean"].abs()
        if precision.relative
        else pd.Series(precision.halfwidth, index=summary.index)
    )
    table = summary[["cell", "planner", "n", "makespan_mean"]].copy()
    table["halfwidth"] = half
    table["halfwidth_relative"] = half / summary["makespan_mean"].abs()
    table["target"] = target
    table["met"] = (half.fillna(0.0) <= target) | (summary["makespan_std"].fillna(0.0) == 0.0)
    return table


def _describe(cell: int, described: Mapping[int, str]) -> str:
    return f"cell{cell:03d} ({described.get(cell, '?')})"


def findings(
    summary: pd.DataFrame,
    comparisons: pd.DataFrame,
    described: Mapping[int, str],
    precision: Precision | None = None,
    shown: int = 8,
) -> list[str]:
    """The report's opening sentences, computed from the numbers."""
    lines: list[str] = []
    means = _means(summary)
    cells = len(means)
    wins = _winners(means).sum()
    ranked = sorted(wins.items(), key=lambda item: -item[1])
    parts = [f"`{p}` in {int(w)}" for p, w in ranked if w > 0]
    lines.append(
        f"Lowest mean makespan, by planner (of {cells} cells; ties count for each): "
        + ", ".join(parts)
        + "."
    )
    if not comparisons.empty:
        significant = comparisons[
            (comparisons["makespan_diff_ci95_low"] > 0)
            | (comparisons["makespan_diff_ci95_high"] < 0)
        ]
        if significant.empty:
            lines.append("No paired difference from the reference is significant at 95 %.")
        else:
            largest = int(np.argmax(significant["makespan_diff_mean"].abs().to_numpy()))
            row = significant.iloc[largest]
            word = "slower" if row["makespan_diff_mean"] > 0 else "faster"
            base = means.loc[int(row["cell"]), row["reference"]]
            lines.append(
                f"Largest significant paired difference: `{row['planner']}` is "
                f"{abs(row['makespan_diff_mean']):.3g} s {word} than `{row['reference']}` "
                f"({abs(row['makespan_diff_mean']) / base:.1%} of its mean; 95 % CI "
                f"[{row['makespan_diff_ci95_low']:+.3g}, {row['makespan_diff_ci95_high']:+.3g}] s) "
                f"at {_describe(int(row['cell']), described)}; {len(significant)} of "
                f"{len(comparisons)} comparisons are significant at 95 %."
            )
    low = summary[summary["success_rate"] < SUCCESS_FLOOR].sort_values("success_rate")
    if low.empty:
        lines.append(f"Success is at least {SUCCESS_FLOOR:.0%} for every planner in every cell.")
    else:
        items = [
            f"`{r['planner']}` {r['success_rate']:.1%} at {_describe(int(r['cell']), described)}"
            for _, r in low.head(shown).iterrows()
        ]
        more = f" (and {len(low) - shown} more, see summary.csv)" if len(low) > shown else ""
        lines.append(
            f"Success falls below {SUCCESS_FLOOR:.0%} in {len(low)} of {len(summary)} "
            f"cell × planner pairs, lowest first: " + "; ".join(items) + more + "."
        )
    if precision is not None and precision.metric == "makespan":
        table = precision_table(summary, precision)
        per_cell = table.groupby("cell").agg(n=("n", "first"), met=("met", "all"))
        lines.append(
            f"Precision target met in {int(per_cell['met'].sum())} of {len(per_cell)} cells, "
            f"with {int(per_cell['n'].min())} to {int(per_cell['n'].max())} replications "
            f"per cell (max {precision.maximum})."
        )
    return lines
