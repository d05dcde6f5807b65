"""The "Policies" part of a study report: does reacting pay, and where?

A study with a ``policies:`` axis or faults (``studies.operations_columns``) runs every
planner entry under each policy on the same draws. This module reads its runs and adds
to report.md: findings first (for each reacting policy against ``open_loop`` with the
same planner: the paired gain in tasks served and in success, and the paired change
in mission time, each with its 95 % interval, and the cells where the gain is
significant), a table per cell × policy, and a figure of where reacting pays (the paired
gain in tasks served over the first two swept axes, e.g. noise × fault rate). Paired
differences are over the replications of a cell (same seed, same factors and faults);
means carry Student t intervals, rates Wilson intervals. A task given up leaves the
makespan as the time the last thing happened; mission_time is when the last task was
served or given up.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd

from studies.instances import INSTANCE_AXIS
from studies.stats import Interval, mean_interval, wilson_interval

OPEN_LOOP = "open_loop"
FIGURE = "policies_gain.png"


def _base(label: str) -> str:
    return label.rsplit(".", 1)[0] if "." in label else label


def paired(runs: pd.DataFrame) -> pd.DataFrame:
    """Per cell × reacting entry × replication: its values minus open_loop's (same base
    planner, same replication, same draws)."""
    keys = ["cell", "replication"]
    runs = runs.assign(base=runs["planner"].map(_base))
    reference = runs[runs["policy"] == OPEN_LOOP]
    others = runs[runs["policy"] != OPEN_LOOP]
    joined = others.merge(
        reference[[*keys, "base", "tasks_served_fraction", "success", "mission_time", "makespan"]],
        on=[*keys, "base"],
        suffixes=("", "_ref"),
    )
    for name in ("tasks_served_fraction", "mission_time", "makespan"):
        joined[f"d_{name}"] = joined[name] - joined[f"{name}_ref"]
    joined["d_success"] = joined["success"].astype(float) - joined["success_ref"].astype(float)
    return joined


def _ci(interval: Interval, digits: int = 3, signed: bool = False) -> str:
    sign = "+" if signed else ""
    if np.isnan(interval.low):
        return f"{interval.estimate:{sign}.{digits}f}"
    return (
        f"{interval.estimate:{sign}.{digits}f} "
        f"[{interval.low:{sign}.{digits}f}, {interval.high:{sign}.{digits}f}]"
    )


def _points(interval: Interval) -> str:
    """A difference of fractions in percentage points, with its interval."""
    scaled = Interval(interval.estimate * 100, interval.low * 100, interval.high * 100)
    return _ci(scaled, 1, True)


def _describe(row: pd.Series, sweep: Sequence[str]) -> str:
    return ", ".join(f"{path}={row[path]}" for path in sweep)


def findings(runs: pd.DataFrame, sweep: Sequence[str]) -> list[str]:
    """Findings lines, one per reacting entry, then where reacting pays most."""
    diffs = paired(runs)
    lines = []
    for label, group in diffs.groupby("planner", sort=False):
        served = mean_interval(group["d_tasks_served_fraction"])
        success = mean_interval(group["d_success"])
        mission = mean_interval(group["d_mission_time"])
        significant = []
        for _, cell_runs in group.groupby("cell"):
            gain = mean_interval(cell_runs["d_tasks_served_fraction"])
            if not np.isnan(gain.low) and gain.low > 0.0:
                significant.append(_describe(cell_runs.iloc[0], sweep))
        where = (
            f"; the gain is significant in {len(significant)} of {group['cell'].nunique()} cells"
            + (f" (e.g. {significant[0]})" if significant else "")
        )
        lines.append(
            f"`{label}` against open loop, paired over {len(group)} runs: tasks served "
            f"{_points(served)} points, success {_points(success)} points, mission time "
            f"{_ci(mission, 2, True)} s{where}."
        )
    if not diffs.empty:
        by_cell = diffs.groupby(["cell", "planner"], sort=False)["d_tasks_served_fraction"].mean()
        cell, label = cast(tuple[int, str], by_cell.idxmax())
        best = float(by_cell.max())
        row = diffs[diffs["cell"] == cell].iloc[0]
        if best > 0.0:
            lines.append(
                f"Reacting pays most at {_describe(row, sweep)}: `{label}` serves "
                f"{best * 100:.1f} points more of the tasks than open loop."
            )
        else:
            lines.append("No reacting policy serves more tasks than open loop in any cell.")
    return lines


def table(runs: pd.DataFrame, sweep: Sequence[str]) -> str:
    """Markdown: per cell × entry, tasks served, success, mission time, actions, faults."""
    header = [
        "cell", *sweep, "planner", "n", "tasks served [95 % CI]", "success [95 % CI]",
        "mission time (s) [95 % CI]", "actions/run", "faults/run",
    ]  # fmt: skip
    rows = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    fault_columns = [c for c in runs.columns if c.startswith("faults_")]
    for (cell, label), group in runs.groupby(["cell", "planner"], sort=False):
        n = len(group)
        faults = float(group[fault_columns].sum(axis=1).mean()) if fault_columns else 0.0
        values = [
            str(cell), *(str(group.iloc[0][p]) for p in sweep), f"`{label}`", str(n),
            _ci(mean_interval(group["tasks_served_fraction"])),
            _ci(wilson_interval(int(group["success"].sum()), n)),
            _ci(mean_interval(group["mission_time"]), 2),
            f"{group['policy_actions'].mean():.2f}", f"{faults:.2f}",
        ]  # fmt: skip
        rows.append("| " + " | ".join(values) + " |")
    return "\n".join(rows)


def draw_gain(runs: pd.DataFrame, sweep: Sequence[str], path: Path) -> bool:
    """Where reacting pays: the paired gain in tasks served per reacting entry, over the
    first two swept axes (one heatmap each; instances as rows). False if nothing to draw."""
    from matplotlib.figure import Figure

    diffs = paired(runs)
    axes_paths = [p for p in sweep if p != INSTANCE_AXIS]
    if diffs.empty or not axes_paths:
        return False
    labels = list(dict.fromkeys(diffs["planner"]))
    instances = list(dict.fromkeys(diffs[INSTANCE_AXIS])) if INSTANCE_AXIS in diffs else [None]
    figure = Figure(figsize=(3.6 * len(labels), 3.0 * len(instances) + 0.6))
    grid = figure.subplots(len(instances), len(labels), squeeze=False)
    x = axes_paths[0]
    y = axes_paths[1] if len(axes_paths) > 1 else None
    for row, instance in enumerate(instances):
        here = diffs if instance is None else diffs[diffs[INSTANCE_AXIS] == instance]
        for col, label in enumerate(labels):
            ax = grid[row][col]
            data = here[here["planner"] == label]
            if y is None:
                means = data.groupby(x)["d_tasks_served_fraction"].mean() * 100
                ax.plot(means.index, means.to_numpy(), marker="o")
                ax.axhline(0.0, color="grey", linewidth=0.8)
                ax.set_xlabel(x)
                ax.set_ylabel("tasks served gain (points)")
            else:
                table = (
                    data.pivot_table(
                        index=y, columns=x, values="d_tasks_served_fraction", aggfunc="mean"
                    )
                    * 100
                )
                image = ax.imshow(table.to_numpy(), origin="lower", cmap="RdBu", vmin=-50, vmax=50)
                ax.set_xticks(range(len(table.columns)), [f"{v:g}" for v in table.columns])
                ax.set_yticks(range(len(table.index)), [f"{v:g}" for v in table.index])
                ax.set_xlabel(x)
                ax.set_ylabel(y)
                for (i, j), value in np.ndenumerate(table.to_numpy()):
                    ax.text(j, i, f"{value:+.0f}", ha="center", va="center", fontsize=8)
                figure.colorbar(image, ax=ax, shrink=0.8)
            title = label if instance is None else f"{label}\n{instance}"
            ax.set_title(title, fontsize=9)
    figure.suptitle("Paired gain in tasks served over open loop (percentage points)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    return True


def insert(text: str, runs_path: Path, plots: Path, sweep: Sequence[str]) -> str:
    """report.md with the policies' findings first and a "Policies" section before the
    summary (the rest of the report is as the generic study report writes it)."""
    runs = pd.read_parquet(runs_path)
    if "policy" not in runs.columns:
        return text
    lines = findings(runs, sweep)
    drawn = draw_gain(runs, sweep, plots / FIGURE)
    section = [
        "## Policies",
        "",
        "Every planner entry under each policy, on the same draws (speed factors and faults) "
        "for every policy of a replication. Tasks served is a fraction of the tasks; mission "
        "time is when the last task was served or given up (the makespan, in the summary "
        "below, is when the last thing happened). Intervals are 95 %.",
        "",
        table(runs, sweep),
        "",
    ]
    if drawn:
        section += [
            f"![Where reacting pays](plots/{FIGURE})",
            "",
            "*Where reacting pays.* Mean paired gain in tasks served of each reacting policy "
            "over open loop (percentage points; blue: reacting serves more).",
            "",
        ]
    bullets = "".join(f"- {line}\n" for line in lines)
    text = text.replace("## Findings\n\n", "## Findings\n\n" + bullets, 1)
    marker = "## Summary\n"
    if marker in text:
        text = text.replace(marker, "\n".join(section) + "\n" + marker, 1)
    else:
        text += "\n" + "\n".join(section)
    return text


def operated_runs(store: Any) -> Path:
    return Path(store.root) / "runs.parquet"
