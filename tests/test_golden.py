"""Golden outputs: every number dessim produces today, pinned through the command line.

``tests/golden/regenerate.py`` writes the plans of every planner on the paper's
scenarios and three generated ones, noisy simulations of each plan, the bytes of
one MCAP trace and the CSVs of a small study. This test writes them again into a
temporary folder and compares: JSON exactly except the wall-clock
``stats.planning_seconds``, CSV text and trace bytes exactly. A refactoring must
leave it passing unchanged.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.golden.regenerate import OUT, write_all

WALL_CLOCK = ("planning_seconds",)


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("golden") / "expected"
    write_all(out)
    return out


def _without_wall_clock(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: _without_wall_clock(v) for k, v in data.items() if k not in WALL_CLOCK}
    if isinstance(data, list):
        return [_without_wall_clock(v) for v in data]
    return data


def _files() -> list[str]:
    return sorted(str(p.relative_to(OUT)) for p in OUT.rglob("*") if p.is_file())


def test_the_same_files_are_produced(fresh: Path) -> None:
    produced = sorted(str(p.relative_to(fresh)) for p in fresh.rglob("*") if p.is_file())
    assert produced == _files()


@pytest.mark.parametrize("name", _files())
def test_golden_output_unchanged(fresh: Path, name: str) -> None:
    expected, got = OUT / name, fresh / name
    if name.endswith(".json"):
        want = _without_wall_clock(json.loads(expected.read_text()))
        assert _without_wall_clock(json.loads(got.read_text())) == want
    elif name.endswith(".csv"):
        assert got.read_text() == expected.read_text()
    else:
        assert got.read_bytes() == expected.read_bytes()
