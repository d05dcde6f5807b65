"""Every planner plans every accepted scenario, across the whole documented bounds.

Issue 23, cases 6 and 9: coordinates up to ±1e7 m with ranges down to 1e-6 m (a
few float steps at that size), speeds up to 1e5 m/s, accelerations and turn rates up
to 1e12 or instantaneous. A planner must return a plan that passes the plan check
(never a PlannerError, an exit 1), and refine must end within its CPU budget: the
disc tour used to loop for ever in ``local_search`` → ``or_opt``, where rounding at
1e7 m made a move and its reverse both "gain". A CPU-time watchdog (ITIMER_PROF, far
above the budget) turns such a loop into a failure instead of a hung test run.
"""

from __future__ import annotations

import math
import os
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from dessim.errors import InputError
from dessim.scenario import Scenario, scenario_from_mapping
from planners import make_plan

pytestmark = pytest.mark.slow

#: CPU seconds a single planning call may take before the watchdog calls it a hang
#: (refine's budget here is under 1 s; its deadline at most 2 × budget + 1 s).
WATCHDOG_SECONDS = 30.0


def log_uniform(low: float, high: float) -> st.SearchStrategy[float]:
    return st.floats(math.log10(low), math.log10(high)).map(lambda e: 10.0**e)


@st.composite
def bounded_scenarios(draw: st.DrawFn) -> Scenario:
    """Scenarios at the edges of docs/formats.md "Bounds" (refused ones are skipped)."""
    m = draw(st.integers(1, 8))
    range_ = draw(st.one_of(log_uniform(1e-6, 1e7), st.sampled_from([1e-6, 1e-5, 1e7])))
    centre = draw(st.sampled_from([0.0, 1e7, -1e7, 9_999_999.5, 12345.678]))
    spread = draw(st.sampled_from([1e-6, 1e-3, 1.0, 1e3, 1e7]))
    coordinate = st.floats(-spread, spread).map(lambda v: max(-1e7, min(1e7, centre + v)))
    height = st.floats(0.0, min(range_, 1e5))
    rate = st.one_of(log_uniform(1e-6, 1e12), st.sampled_from([1e12, math.inf]))
    data: dict[str, Any] = {
        "name": "bounds",
        "carrier": {
            "start": [draw(coordinate), draw(coordinate)],
            "heading": draw(st.floats(-1e4, 1e4)),
            "max_speed": draw(st.one_of(log_uniform(1e-6, 1e5), st.just(1e5))),
            "acceleration": draw(rate),
            "turn_rate": draw(rate),
            "unload_time": draw(st.sampled_from([0.0, 0.0, 1.0, 1e6])),
            "unload": draw(st.sampled_from(["per_stop", "per_uav"])),
            "uavs": m,
            "return_to_start": draw(st.booleans()),
        },
        "uav": {
            "speed": draw(st.one_of(log_uniform(1e-6, 1e5), st.just(1e5))),
            "range": range_,
            "battery": draw(st.sampled_from(["distance", "endurance"])),
        },
        "tasks": [[draw(coordinate), draw(coordinate), draw(height)] for _ in range(m)],
    }
    try:
        return scenario_from_mapping(data, "bounds")
    except InputError:
        assume(False)
        raise


class Hang(Exception):
    pass


@contextmanager
def cpu_watchdog(seconds: float) -> Iterator[None]:
    def fire(signum: int, frame: Any) -> None:
        raise Hang(f"still planning after {seconds} s of CPU")

    previous = signal.signal(signal.SIGPROF, fire)
    signal.setitimer(signal.ITIMER_PROF, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0.0)
        signal.signal(signal.SIGPROF, previous)


PLANNERS: list[tuple[str, dict[str, Any]]] = [
    ("nearest", {}),
    ("tsp", {}),
    ("lee2016", {}),
    ("refine", {"time_limit": 0.05}),
    ("refine", {"max_iterations": 10}),
]


@settings(
    max_examples=int(os.environ.get("DESSIM_FUZZ_EXAMPLES", "15")),
    deadline=None,
    derandomize=True,
    suppress_health_check=list(HealthCheck),
)
@given(scenario=bounded_scenarios())
def test_every_planner_plans_any_scenario_within_the_bounds(scenario: Scenario) -> None:
    for name, params in PLANNERS:
        with cpu_watchdog(WATCHDOG_SECONDS):
            result = make_plan(scenario, name, params)
        assert len(result.plan.task_order) == scenario.task_count, name


def test_refine_ends_on_the_issue_scenario() -> None:
    """The reported case: 40 tasks over ±1e7 m, speeds 1e5, acceleration 1e12, τ = 0."""
    import numpy as np

    rng = np.random.default_rng(1)
    tasks = [[float(x), float(y), 0.0] for x, y in rng.uniform(-1e7, 1e7, size=(40, 2))]
    rates = {"max_speed": 1e5, "acceleration": 1e12, "turn_rate": 1e12}
    data = {
        "name": "issue23-case6",
        "carrier": {"start": [-1e7, 1e7], "heading": 0.0, **rates, "unload_time": 0.0},
        "uav": {"speed": 1e5, "range": 1e5},
        "tasks": tasks,
    }
    data["carrier"]["uavs"] = 40
    scenario = scenario_from_mapping(data, "issue")
    for params in ({"time_limit": 0.2}, {"max_iterations": 30}):
        with cpu_watchdog(WATCHDOG_SECONDS):
            result = make_plan(scenario, "refine", params)
        assert len(result.plan.task_order) == 40


def test_a_tiny_range_at_large_coordinates_is_planned() -> None:
    """Case 9: a stop on the boundary of a 1e-6 m reach disc near 1e7 m rounds out of range."""
    data = {
        "name": "tiny",
        "carrier": {
            "start": [9999999.0, 9999999.0],
            "heading": 0.0,
            "max_speed": 10.0,
            "acceleration": 5.0,
            "turn_rate": 2.0,
            "unload_time": 1.0,
            "uavs": 3,
        },
        "uav": {"speed": 1.0, "range": 1e-6},
        "tasks": [
            [9999999.5, 9999999.5, 0.0],
            [9999999.6, 9999999.5, 0.0],
            [9999999.7, 9999999.6, 5e-7],
        ],
    }
    scenario = scenario_from_mapping(data, "tiny")
    for name, params in (*PLANNERS, ("exact", {})):
        assert len(make_plan(scenario, name, params).plan.task_order) == 3, name
