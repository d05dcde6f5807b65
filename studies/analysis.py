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

from dessim.display import assignment, format_number, format_percent, quantity
from planners.linalg import least_squares, log_sum, project
from studies.sequential import Precision
from studies.stats import wilson_interval


def display_name(path: str) -> str:
    """``UAV speed v_R``: a parameter's name as the findings say it."""
    q = quantity(path)
    return f"{q.name} {q.symbol}" if q.symbol else q.name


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


#: No finding is longer than this many characters (lists are cut to fit).
MAX_FINDING = 300


def bounded(head: str, items: Sequence[str], tail: str = ".", limit: int = MAX_FINDING) -> str:
    """``head`` and as many ``items`` (joined by "; ") as fit within ``limit`` characters,
    then "(and N more)" if any were left out, then ``tail``."""
    kept: list[str] = []
    for k, item in enumerate(items):
        rest = len(items) - k - 1
        more = f" (and {rest} more)" if rest else ""
        if len(head + "; ".join([*kept, item]) + more + tail) > limit and kept:
            break
        kept.append(item)
    left = len(items) - len(kept)
    more = f" (and {left} more)" if left else ""
    return head + "; ".join(kept) + more + tail


def _ratio_text(ratio: float) -> str:
    """``26 % shorter`` / ``4.1 % longer`` for a ratio of makespans."""
    if ratio < 1:
        return f"{format_percent(1 - ratio, 2)} shorter"
    return f"{format_percent(ratio - 1, 2)} longer"


def _best_planner(summary: pd.DataFrame, comparisons: pd.DataFrame, reference: str) -> str:
    """The answer to "which planner is best, and by how much"."""
    means = _means(summary)
    cells = len(means)
    wins = _winners(means).sum()
    average = means.mean()
    best = str(max(means.columns, key=lambda p: (int(wins[p]), -float(average[p]))))
    ratio = means.div(means[reference], axis=0)
    geomean = {p: float(np.exp(np.log(ratio[p]).mean())) for p in means.columns}
    others = ", ".join(f"`{p}` {int(w)}" for p, w in wins.items() if p != best and w > 0)
    text = (
        f"`{best}` is the fastest planner: lowest mean makespan in {int(wins[best])} "
        f"of {cells} cells"
    )
    if best != reference:
        text += (
            f"; its mean makespan is {format_number(geomean[best])} × `{reference}`'s "
            f"(geometric mean over the cells, {_ratio_text(geomean[best])})"
        )
        rows = comparisons[comparisons["planner"] == best]
        faster = int((rows["makespan_diff_ci95_high"] < 0).sum())
        text += f", significantly faster in {faster} of {len(rows)} cells (paired 95 % CI)"
    else:
        rivals = [p for p in means.columns if p != reference]
        if rivals:
            runner = min(rivals, key=lambda p: geomean[p])
            text += (
                f"; the next best, `{runner}`, takes {format_number(geomean[runner])} × as long "
                "(geometric mean over the cells)"
            )
    return text + (f"; wins of the others: {others}." if others else ".")


def _most_influential(influence: pd.DataFrame) -> str | None:
    """The answer to "which parameter matters most" for a sampled design."""
    if influence.empty:
        return None
    order = influence.groupby("parameter", sort=False)["src_abs"].mean().sort_values()
    top = str(order.index[-1])
    rows = influence[influence["parameter"] == top]
    text = (
        f"{display_name(top)} matters most for every planner"
        if (
            influence.loc[influence.groupby("planner")["src_abs"].idxmax(), "parameter"] == top
        ).all()
        else f"{display_name(top)} matters most on average over the planners"
    )
    text += f": |SRC| {_span(rows['src_abs'])}"
    if rows["sobol_first"].notna().any():
        text += f", Sobol S1 {_span(rows['sobol_first'])}"
    if len(order) > 1:
        second = str(order.index[-2])
        spread = _span(influence[influence["parameter"] == second]["src_abs"])
        text += f"; next: {display_name(second)} (|SRC| {spread})"
    return text + "."


def _span(values: pd.Series) -> str:
    low, high = float(values.min()), float(values.max())
    if format_number(low, digits=2) == format_number(high, digits=2):
        return format_number(low, digits=2)
    return f"{format_number(low, digits=2)}–{format_number(high, digits=2)}"


def _grid_effects(summary: pd.DataFrame, parameters: Sequence[str], best: str) -> str | None:
    """For a grid: the swept parameter that moves the best planner's mean makespan most
    (range of its means over the parameter's values, averaged over the others)."""
    rows = summary[summary["planner"] == best]
    effects = []
    for path in parameters:
        if path not in rows.columns or rows[path].nunique() < 2:
            continue
        marginal = rows.groupby(path)["makespan_mean"].mean().sort_index()
        effects.append((float(marginal.max() - marginal.min()), path, marginal))
    if not effects:
        return None
    _, path, marginal = max(effects, key=lambda e: e[0])
    first, last = marginal.index[0], marginal.index[-1]
    text = (
        f"{display_name(path)} moves `{best}`'s mean makespan most: "
        f"{format_number(float(marginal.iloc[0]), 's')} at {assignment(path, first)}, "
        f"{format_number(float(marginal.iloc[-1]), 's')} at {assignment(path, last)}"
    )
    if len(effects) > 1:
        text += " (means over the other swept values)"
    return text + "."


def findings(
    summary: pd.DataFrame,
    comparisons: pd.DataFrame,
    described: Mapping[int, str],
    precision: Precision | None = None,
    influence: pd.DataFrame | None = None,
    parameters: Sequence[str] = (),
) -> list[str]:
    """The report's opening bullets, computed from the numbers, each at most
    :data:`MAX_FINDING` characters: first the answer to the study's question (the best
    planner and by how much; which parameter matters most), then the largest
    significant difference, success and precision."""
    planners = list(dict.fromkeys(summary["planner"].astype(str)))
    reference = planners[0]
    lines: list[str] = [_best_planner(summary, comparisons, reference)]
    means = _means(summary)
    best = lines[0].split("`")[1]
    if influence is not None:
        top = _most_influential(influence)
        if top:
            lines.append(top)
    elif len(means) > 1:
        effect = _grid_effects(summary, parameters, best)
        if effect:
            lines.append(effect)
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
            diff = float(row["makespan_diff_mean"])
            word = "slower" if diff > 0 else "faster"
            base = float(means.loc[int(row["cell"]), row["reference"]])
            lines.append(
                f"Largest significant paired difference: `{row['planner']}` is "
                f"{format_number(abs(diff), 's')} {word} than `{row['reference']}` "
                f"({format_percent(abs(diff) / base)} of its mean) at "
                f"{_describe(int(row['cell']), described)}; {len(significant)} of "
                f"{len(comparisons)} comparisons are significant at 95 %."
            )
    low = summary[summary["success_rate"] < SUCCESS_FLOOR].sort_values("success_rate")
    if (summary["success_rate"] == 1.0).all():
        lines.append("Every run of every planner succeeded, in every cell.")
    elif low.empty:
        lines.append(
            f"Success is at least {format_percent(SUCCESS_FLOOR)} for every planner in every cell."
        )
    else:
        items = [
            f"`{r['planner']}` {format_percent(r['success_rate'])} at "
            f"{_describe(int(r['cell']), described)}"
            for _, r in low.iterrows()
        ]
        lines.append(
            bounded(
                f"Success falls below {format_percent(SUCCESS_FLOOR)} in {len(low)} of "
                f"{len(summary)} cell × planner pairs, lowest first: ",
                items,
            )
        )
    if precision is not None and precision.metric == "makespan":
        table = precision_table(summary, precision)
        per_cell = table.groupby("cell").agg(n=("n", "first"), met=("met", "all"))
        lines.append(
            f"Precision target met in {int(per_cell['met'].sum())} of {len(per_cell)} cells, "
            f"with {int(per_cell['n'].min())} to {int(per_cell['n'].max())} replications "
            f"per cell (at most {precision.maximum})."
        )
    return [line[:1].upper() + line[1:] for line in lines]  # "service time moves …"


def _describe(cell: int, described: Mapping[int, str]) -> str:
    return f"cell {cell} ({described.get(cell, '?')})"
