"""Session fixtures: the paper's scenarios, loaded once; the golden test counts as slow."""

from __future__ import annotations

from pathlib import Path

import pytest

from dessim.scenario import Scenario, load_scenario
from tests.helpers import FIG3, FIG7


@pytest.fixture(scope="session")
def fig7_path() -> Path:
    return FIG7


@pytest.fixture(scope="session")
def fig7() -> Scenario:
    """The paper's Figure 7 mission (six tasks, d_max = 7 m as in Fig. 7(a))."""
    return load_scenario(FIG7)


@pytest.fixture(scope="session")
def fig3() -> Scenario:
    """The paper's Figure 3 mission (two tasks)."""
    return load_scenario(FIG3)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """tests/test_golden.py is slow (it replays every golden output) and must stay unchanged,
    so its markers are added here rather than in the file: ``slow`` (``make test-fast``
    skips it) and one xdist group, so that under ``-n 2 --dist loadgroup`` one worker
    writes the golden outputs once instead of each worker writing them all."""
    for item in items:
        if item.path.name == "test_golden.py":
            item.add_marker(pytest.mark.slow)
            item.add_marker(pytest.mark.xdist_group("golden"))
