"""Statistics of a study: per cell × planner summaries and paired planner comparisons.

Makespans are in seconds and include failed runs (a run where a UAV ran dry
ends when the last UAV's flight ends, by arrival or depletion). The mean's 95 %
interval is Student's t interval, mean ± t(0.975, n − 1)·s/√n; the success
rate's is the Wilson score interval; percentiles interpolate linearly between
order statistics (numpy's default). A comparison pairs replication r of a
planner with replication r of the reference planner (the first listed), which
saw the same random draws, and gives the mean paired difference with its t
interval.

The statistics read the runs one cell at a time (:class:`RunsFile` streams
runs.parquet in order), so a study of millions of runs is summarised in the
memory of its largest cell; the numbers are the same as those computed from all
runs at once (each group goes through the same pandas and numpy reductions).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.special import ndtri, stdtrit

from studies import collect_columns

CONFIDENCE = 0.95
_Z = float(ndtri(0.5 + CONFIDENCE / 2.0))

SUMMARY_COLUMNS: tuple[str, ...] = (
    "n",
    "makespan_mean",
    "makespan_std",
    "makespan_ci95_low",
    "makespan_ci95_high",
    "makespan_p50",
    "makespan_p95",
    "success_rate",
    "success_ci95_low",
    "success_ci95_high",
    "failed_uavs_mean",
    "carrier_distance_mean",
    "planned_makespan",
)

COMPARISON_COLUMNS: tuple[str, ...] = (
    "reference",
    "n",
    "makespan_diff_mean",
    "makespan_diff_std",
    "makespan_diff_ci95_low",
    "makespan_diff_ci95_high",
    "success_rate_diff",
)


@dataclass(frozen=True)
class Interval:
    """A point estimate and its two-sided interval."""

    estimate: float
    low: float
    high: float


def mean_interval(values: npt.ArrayLike, confidence: float = CONFIDENCE) -> Interval:
    """Student's t interval for the mean (NaN bounds for fewer than two values)."""
    data = np.asarray(values, dtype=float)
    n = data.size
    mean = float(data.mean()) if n else math.nan
    if n < 2:
        return Interval(mean, math.nan, math.nan)
    half = float(stdtrit(n - 1, 0.5 + confidence / 2.0)) * float(data.std(ddof=1))
    half /= math.sqrt(n)
    return Interval(mean, mean - half, mean + half)


def wilson_interval(successes: int, n: int, confidence: float = CONFIDENCE) -> Interval:
    """The Wilson score interval for a proportion (stays inside [0, 1], fine at 0 and n)."""
    if n == 0:
        return Interval(math.nan, math.nan, math.nan)
    z = _Z if confidence == CONFIDENCE else float(ndtri(0.5 + confidence / 2.0))
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denominator
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == n else min(1.0, centre + half)  # exact at the ends
    return Interval(p, low, high)


def _collect_summary(group: pd.DataFrame) -> dict[str, float]:
    """Means and 95 % intervals of the numeric collect columns of one cell × planner."""
    result: dict[str, float] = {}
    for name in collect_columns.NUMERIC:
        interval = mean_interval(group[name].to_numpy(dtype=float))
        result[f"{name}_mean"] = interval.estimate
        result[f"{name}_ci95_low"] = interval.low
        result[f"{name}_ci95_high"] = interval.high
    return result


def _summarise(group: pd.DataFrame) -> dict[str, float]:
    makespan = group["makespan"].to_numpy(dtype=float)
    success = group["success"].to_numpy(dtype=bool)
    n = makespan.size
    mean = mean_interval(makespan)
    rate = wilson_interval(int(success.sum()), n)
    return {
        "n": n,
        "makespan_mean": mean.estimate,
        "makespan_std": float(makespan.std(ddof=1)) if n > 1 else math.nan,
        "makespan_ci95_low": mean.low,
        "makespan_ci95_high": mean.high,
        "makespan_p50": float(np.percentile(makespan, 50)),
        "makespan_p95": float(np.percentile(makespan, 95)),
        "success_rate": rate.estimate,
        "success_ci95_low": rate.low,
        "success_ci95_high": rate.high,
        "failed_uavs_mean": float(group["failed_uavs"].mean()),
        "carrier_distance_mean": float(group["carrier_distance"].mean()),
        "planned_makespan": float(group["planned_makespan"].iloc[0]),
    }


#: Rows read from runs.parquet at a time by :class:`RunsFile`.
READ_BATCH = 1 << 18


@dataclass(frozen=True)
class RunsFile:
    """runs.parquet (sorted by cell, planner as listed, replication), read in order one
    cell at a time so the statistics never hold more than one cell's runs."""

    path: Path
    planners: tuple[str, ...]
    sweep: tuple[str, ...]

    def cells(self, columns: Sequence[str] | None = None) -> Iterator[pd.DataFrame]:
        """Every cell's runs (all planners), in order, as one DataFrame each."""
        import pyarrow.parquet as pq

        wanted = list(columns) if columns is not None else None
        if wanted is not None:
            wanted = list(dict.fromkeys(["cell", *self.sweep, "planner", *wanted]))
        reader = pq.ParquetFile(self.path)
        pending: list[Any] = []
        current: int | None = None
        for batch in reader.iter_batches(batch_size=READ_BATCH, columns=wanted):
            cell = batch.column("cell").to_numpy()
            starts = [0, *(np.flatnonzero(np.diff(cell)) + 1).tolist(), len(cell)]
            for begin, end in itertools.pairwise(starts):
                if begin == end:
                    continue
                value = int(cell[begin])
                if current is not None and value != current:
                    yield _frame(pending)
                    pending = []
                current = value
                pending.append(batch.slice(begin, end - begin))
        if pending:
            yield _frame(pending)


def _frame(batches: list[Any]) -> pd.DataFrame:
    import pyarrow as pa

    frame: pd.DataFrame = pa.Table.from_batches(batches).to_pandas()
    return frame


Runs = pd.DataFrame | RunsFile


def _cells(runs: Runs, columns: Sequence[str]) -> Iterator[pd.DataFrame]:
    if isinstance(runs, RunsFile):
        yield from runs.cells(columns)
    else:
        for _, group in runs.groupby("cell", sort=True):
            yield group


#: The most replications per planner an ECDF plot of one cell reads (the first ones:
#: replications are independent, so they are a random sample of the cell's runs).
PLOT_SAMPLE = 100_000


def cell_frames(runs: Runs, wanted: set[int], limit: int = PLOT_SAMPLE) -> dict[int, pd.DataFrame]:
    """The runs (planner, replication, makespan) of the cells in ``wanted``, at most
    ``limit`` replications per planner each, for plots."""
    frames: dict[int, pd.DataFrame] = {}
    for cell_runs in _cells(runs, ("replication", "makespan")):
        cell = int(cell_runs["cell"].iloc[0])
        if cell in wanted:
            frames[cell] = cell_runs[cell_runs["replication"] < limit]
        if len(frames) == len(wanted):
            break
    return frames


def _summary_rows(cell_runs: pd.DataFrame, sweep: Sequence[str]) -> list[dict[str, Any]]:
    rows = []
    for _, group in cell_runs.groupby("planner", sort=False):
        first = group.iloc[0]
        cell, planner = first["cell"], first["planner"]
        rows.append(
            {
                "cell": int(cell),
                **{path: first[path] for path in sweep},
                "planner": planner,
                **_summarise(group),
                **(_collect_summary(group) if "landed_uavs" in group else {}),
            }
        )
    return rows


def _has_collect_columns(runs: Runs) -> bool:
    """Whether the runs are a collect study's (:mod:`studies.collect_columns`)."""
    if isinstance(runs, RunsFile):
        import pyarrow.parquet as pq

        return "landed_uavs" in pq.ParquetFile(runs.path).schema_arrow.names
    return "landed_uavs" in runs.columns


def summarise(runs: Runs, sweep: Sequence[str], planners: Sequence[str]) -> pd.DataFrame:
    """summary.csv: one row per cell × planner (cells in order, planners as listed)."""
    rows = []
    columns: tuple[str, ...] = (
        "makespan",
        "success",
        "failed_uavs",
        "carrier_distance",
        "planned_makespan",
    )
    collect = _has_collect_columns(runs)
    if collect:
        columns += collect_columns.NUMERIC
    for cell_runs in _cells(runs, columns):
        rows += _summary_rows(cell_runs, sweep)
    extra = collect_columns.COLLECT_SUMMARY if collect else ()
    summary = pd.DataFrame(rows, columns=["cell", *sweep, "planner", *SUMMARY_COLUMNS, *extra])
    return _ordered(summary, planners)


def _comparison_rows(
    group: pd.DataFrame, sweep: Sequence[str], planners: Sequence[str]
) -> list[dict[str, Any]]:
    reference = planners[0]
    by_planner = {
        name: frame.set_index("replication").sort_index()
        for name, frame in group.groupby("planner", sort=False)
    }
    base = by_planner[reference]
    first = group.iloc[0]
    cell = first["cell"]
    rows = []
    for planner in planners[1:]:
        other = by_planner[planner]
        difference = (other["makespan"] - base["makespan"]).to_numpy(dtype=float)
        interval = mean_interval(difference)
        success_diff = other["success"].astype(float) - base["success"].astype(float)
        rows.append(
            {
                "cell": int(cell),
                **{path: first[path] for path in sweep},
                "planner": planner,
                "reference": reference,
                "n": difference.size,
                "makespan_diff_mean": interval.estimate,
                "makespan_diff_std": (
                    float(difference.std(ddof=1)) if difference.size > 1 else math.nan
                ),
                "makespan_diff_ci95_low": interval.low,
                "makespan_diff_ci95_high": interval.high,
                "success_rate_diff": float(success_diff.mean()),
            }
        )
    return rows


def compare(runs: Runs, sweep: Sequence[str], planners: Sequence[str]) -> pd.DataFrame:
    """comparisons.csv: per cell, every planner minus the reference (the first listed),
    paired by replication."""
    rows = []
    for cell_runs in _cells(runs, ("replication", "makespan", "success")):
        rows += _comparison_rows(cell_runs, sweep, planners)
    comparisons = pd.DataFrame(rows, columns=["cell", *sweep, "planner", *COMPARISON_COLUMNS])
    return _ordered(comparisons, planners)


def _ordered(frame: pd.DataFrame, planners: Sequence[str]) -> pd.DataFrame:
    order = {name: index for index, name in enumerate(planners)}
    return frame.sort_values(
        ["cell", "planner"],
        key=lambda column: column.map(order) if column.name == "planner" else column,
        kind="stable",
    ).reset_index(drop=True)
