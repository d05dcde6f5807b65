"""Fixtures of the trace tests: the Figure 7 mission planned by ``nearest`` and its trace."""

from __future__ import annotations

from pathlib import Path

import pytest

from dessim.plan import Plan
from dessim.scenario import Scenario
from dessim.simulation import Outcome
from planners import make_plan
from tests.trace.traces import Read, read_all, write


@pytest.fixture(scope="session")
def fig7_nearest(fig7: Scenario) -> tuple[Scenario, Plan]:
    return fig7, make_plan(fig7, "nearest", {}).plan


@pytest.fixture(scope="session")
def fig7_trace(
    fig7_nearest: tuple[Scenario, Plan], tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, Outcome, Read]:
    """The trace of Fig. 7 with the nearest planner, seed 3, no noise: path, outcome, messages."""
    scenario, plan = fig7_nearest
    path = tmp_path_factory.mktemp("trace") / "fig7.mcap"
    outcome = write(path, scenario, plan, seed=3)
    return path, outcome, read_all(path)
