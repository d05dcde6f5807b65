"""One paragraph of what a collect study shows, computed from its summary (for report.md).

For a study of collect missions (``mission: collect``) the report opens with a
paragraph built from ``summary.csv``: each planner's mean makespan against the
reference planner's over the cells (seconds), its mean success rate (the share of
replications in which every UAV was stowed), and — when ``params.margin`` is swept —
the success rate at the smallest and the largest margin, i.e. what the margin buys
in safety and costs in makespan. Deploy studies get no paragraph, so their reports
are unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

MARGIN = "params.margin"


def collect_findings(summary: pd.DataFrame, labels: Sequence[str], reference: str) -> str:
    """The paragraph (markdown), or "" when there is nothing to compare."""
    if summary.empty or reference not in set(summary["planner"]):
        return ""
    base = summary[summary["planner"] == reference]
    sentences = []
    for label in labels:
        rows = summary[summary["planner"] == label]
        success = float(rows["success_rate"].mean())
        text = f"`{label}` succeeds in {100 * success:.0f} % of the runs on average"
        if label != reference:
            ratio = float(rows["makespan_mean"].mean()) / float(base["makespan_mean"].mean())
            text += (
                f" with a mean makespan {100 * (1 - ratio):.0f} % shorter than `{reference}`'s"
                if ratio < 1
                else f" with a mean makespan {100 * (ratio - 1):.0f} % longer than `{reference}`'s"
            )
        if MARGIN in rows.columns and rows[MARGIN].nunique() > 1:
            low, high = rows[MARGIN].min(), rows[MARGIN].max()
            at_low = rows[rows[MARGIN] == low]
            at_high = rows[rows[MARGIN] == high]
            text += (
                f"; a margin of {high:g} instead of {low:g} takes its success from "
                f"{100 * float(at_low['success_rate'].mean()):.0f} % to "
                f"{100 * float(at_high['success_rate'].mean()):.0f} % at a makespan of "
                f"{float(at_high['makespan_mean'].mean()):.1f} s instead of "
                f"{float(at_low['makespan_mean'].mean()):.1f} s"
            )
        sentences.append(text + ".")
    return (
        "**What this study shows.** Collect missions: every UAV must come back and land "
        "within its endurance, hovering and queueing included. " + " ".join(sentences)
    )
