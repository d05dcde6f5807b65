"""The benchmark suite's own tools: growth fits, tables, guarded runs, and a tiny real section.

The suite itself runs with ``make bench``, not in the tests; these check the
pieces its numbers depend on, and that one section renders from a real run.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest

from benchmarks.__main__ import Document, goal_rows, parse, render, section_text, splice
from benchmarks.common import Config, Goal, Section, fmt, growth_exponent, guarded, table
from dessim.errors import InputError


def test_growth_exponent_recovers_a_power_law() -> None:
    sizes = [10.0, 100.0, 1_000.0, 10_000.0]
    assert growth_exponent(sizes, [2e-6 * m**1.3 for m in sizes]) == pytest.approx(1.3)
    assert math.isnan(growth_exponent([10.0], [1.0]))


def test_table_and_number_format() -> None:
    text = table(["a", "b"], [[1234, 0.5], [None, float("nan")], [True, 1.23456e-5]])
    assert text.splitlines() == [
        "| a | b |",
        "|---|---|",
        "| 1,234 | 0.5 |",
        "| – | – |",
        "| yes | 1.23e-05 |",
    ]
    assert fmt(52.9512) == "52.95"


def _sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def _refuse() -> None:
    raise InputError("--planner", "refuses m > 7")


def _crash() -> None:
    raise RuntimeError("boom")


def test_guarded_returns_values_and_stops_slow_calls() -> None:
    assert guarded(_sleep, (0.0,), 10.0).value == 0.0
    slow = guarded(_sleep, (30.0,), 0.5)
    assert slow.timed_out and slow.value is None and slow.wall < 10.0
    refused = guarded(_refuse, (), 10.0)
    assert refused.error is not None and refused.error.startswith("refused: InputError")
    crashed = guarded(_crash, (), 10.0)
    assert crashed.error == "error: RuntimeError: boom"


def test_batch_section_runs_and_engines_agree() -> None:
    from benchmarks import batch_speed

    section = batch_speed.run(Config(quick=True))
    assert "| m | stops |" in section.body
    [goal] = section.goals
    difference = float(goal.measured.split("largest makespan difference ")[1].split()[0])
    assert difference <= 1e-9


def test_only_splices_sections_into_the_document() -> None:
    """``--only`` replaces the re-run sections and their goal rows, and keeps the rest."""

    def section(title: str, body: str, met: bool) -> Section:
        return Section(title, body, [Goal(f"{title} goal", "< 1 s", body, met, "a | b")], 2.0)

    old = [section("First", "one", True), section("Second", "two", False)]
    document = Document(
        "| date | then |",
        [row for s in old for row in goal_rows(s)],
        {s.title: section_text(s, "commit a") for s in old},
    )
    text = render(document)
    again = parse(text, Path("doc.md"))
    assert render(again) == text  # the round trip is exact (escaped pipe included)
    fresh = section("Second", "TWO", True)
    spliced = render(splice(again, [fresh], "commit b"))
    assert "one" in spliced and "TWO" in spliced and "\n\ntwo\n" not in spliced
    assert "| First goal | < 1 s | one | met | a \\| b | First |" in spliced
    assert "| Second goal | < 1 s | TWO | met | a \\| b | Second |" in spliced
    assert "Re-run alone since: Second (commit b)" in spliced
    assert spliced.index("## First") < spliced.index("## Second")
    with pytest.raises(SystemExit, match=r"doc\.md"):
        parse("# nothing\n", Path("doc.md"))
