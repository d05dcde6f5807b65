"""Interval coverage: the 95 % intervals cover a known mean at about the nominal rate.

Tolerances: with K independent intervals the number that cover is Binomial(K, 0.95),
standard deviation sqrt(0.95·0.05/K); each test allows a little over 3 of those.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binom

from studies.runner import run_study
from studies.spec import study_from_mapping
from studies.stats import mean_interval, wilson_interval
from tests.helpers import FIG7

SCENARIO = FIG7


def binomial_tolerance(trials: int, sigmas: float = 3.2) -> float:
    return sigmas * math.sqrt(0.95 * 0.05 / trials)


def test_the_t_interval_covers_a_normal_mean_at_95_percent() -> None:
    rng = np.random.default_rng(2016)
    trials = 4000
    samples = rng.normal(10.0, 2.0, size=(trials, 12))
    covered = 0
    for sample in samples:
        interval = mean_interval(sample)
        covered += interval.low <= 10.0 <= interval.high
    assert abs(covered / trials - 0.95) < binomial_tolerance(trials)  # ±0.011


def test_the_wilson_interval_covers_a_proportion_at_about_95_percent() -> None:
    """Exact coverage from the binomial pmf: Wilson's oscillates with p around the nominal
    level; at n = 80 and p = 0.05 … 0.95 it lies in 0.937 … 0.965 (tolerance 0.02)."""
    n = 80
    for p in np.linspace(0.05, 0.95, 37):
        coverage = sum(
            binom.pmf(k, n, p)
            for k in range(n + 1)
            if (w := wilson_interval(k, n)).low <= p <= w.high
        )
        assert abs(coverage - 0.95) < 0.02, (p, coverage)


@pytest.mark.slow
def test_study_intervals_cover_the_known_mean_of_a_synthetic_case(tmp_path: Path) -> None:
    """One task, one stop and noise on τ only: the makespan is linear in the unload factor
    (mean 1), so the true mean makespan is the planned one. 200 cells of 30 replications
    (each cell has its own random stream) give 200 independent 95 % intervals."""
    cells = 200
    spec = study_from_mapping(
        {
            "name": "coverage",
            "scenario": {
                "carrier": {
                    "max_speed": 10.0, "acceleration": 5.0, "turn_rate": 2.0,
                    "unload_time": 4.0,
                },
                "uav": {"speed": 2.0, "range": 30.0},
                "tasks": [[40.0, 30.0, 10.0]],
            },
            "planners": ["nearest"],
            # a sweep that changes nothing but the cell index: 200 independent streams
            "sweep": {"carrier.heading": [i * 1e-9 for i in range(cells)]},
            "noise": {"unload_time": {"dist": "lognormal", "cv": 0.5}},
            "replications": 30,
            "seed": 5,
        },
        "<coverage>",
    )  # fmt: skip
    run_study(spec, tmp_path, workers=1, report=False, progress=False)
    from studies.stats import summarise

    runs = pd.read_parquet(tmp_path / "runs.parquet")
    summary = summarise(runs, spec.sweep_paths, spec.labels)
    truth = summary["planned_makespan"]
    covered = (summary["makespan_ci95_low"] <= truth) & (truth <= summary["makespan_ci95_high"])
    # lognormal factors are skewed, which costs a t interval at n = 30 about 1 % of
    # coverage; the tolerance 0.05 is 3.2 binomial standard deviations at 200 intervals
    assert abs(covered.mean() - 0.95) < 0.05, covered.mean()
    assert summary["makespan_std"].min() > 0.5  # the noise is really there
