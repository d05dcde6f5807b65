"""The findings of a collect study: what the margin buys, computed from its summary.

For a study of collect missions (``mission: collect``) the report's findings get
one bullet per planner, built from ``summary.csv``: its mean success rate (the
share of replications in which every UAV landed and was stowed), its mean
makespan against the reference planner's over the cells (seconds), and — when
``params.margin`` is swept — what the largest margin changes against the
smallest: success (pooled over the other swept values) and makespan. A change of
success is reported only when it is significant at 95 % (a two-proportion z
test on the pooled counts); otherwise the bullet says that the margin leaves it
unchanged. Deploy studies get no such bullets.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from dessim.display import format_number, format_percent

MARGIN = "params.margin"
#: The two-sided 95 % quantile of the normal distribution.
Z95 = 1.959963984540054


def significant_change(successes: tuple[float, float], runs: tuple[float, float]) -> bool:
    """Whether two success proportions differ at 95 % (pooled two-proportion z test)."""
    (a, b), (n, m) = successes, runs
    if n <= 0 or m <= 0:
        return False
    pooled = (a + b) / (n + m)
    spread = math.sqrt(pooled * (1.0 - pooled) * (1.0 / n + 1.0 / m))
    if spread == 0.0:
        return a / n != b / m
    return abs(a / n - b / m) > Z95 * spread


def _pooled(rows: pd.DataFrame) -> tuple[float, float]:
    return float((rows["success_rate"] * rows["n"]).sum()), float(rows["n"].sum())


def collect_findings(summary: pd.DataFrame, labels: Sequence[str], reference: str) -> list[str]:
    """One bullet (markdown) per planner, or none when there is nothing to compare."""
    if summary.empty or reference not in set(summary["planner"]):
        return []
    base = summary[summary["planner"] == reference]
    bullets = []
    for label in labels:
        rows = summary[summary["planner"] == label]
        success = float(rows["success_rate"].mean())
        text = f"Collect, `{label}`: every UAV landed in {format_percent(success)} of the runs"
        if label != reference:
            ratio = float(rows["makespan_mean"].mean()) / float(base["makespan_mean"].mean())
            shorter = ratio < 1
            change = format_percent(abs(1 - ratio), 2)
            text += (
                f", mean makespan {change} {'shorter' if shorter else 'longer'} than "
                f"`{reference}`'s"
            )
        if MARGIN in rows.columns and rows[MARGIN].nunique() > 1:
            low, high = rows[MARGIN].min(), rows[MARGIN].max()
            at_low, at_high = rows[rows[MARGIN] == low], rows[rows[MARGIN] == high]
            (s_low, n_low), (s_high, n_high) = _pooled(at_low), _pooled(at_high)
            margins = f"a margin of {format_number(high)} instead of {format_number(low)}"
            if significant_change((s_low, s_high), (n_low, n_high)):
                text += (
                    f"; {margins} takes success from {format_percent(s_low / n_low)} to "
                    f"{format_percent(s_high / n_high)}"
                )
            else:
                text += f"; {margins} leaves success unchanged (no significant change)"
            text += (
                f" at a mean makespan of "
                f"{format_number(float(at_high['makespan_mean'].mean()), 's')} instead of "
                f"{format_number(float(at_low['makespan_mean'].mean()), 's')}"
            )
        bullets.append(text + ".")
    return bullets
