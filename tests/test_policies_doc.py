"""The examples of docs/policies.md run as a user would run them: the custom policy of
"Writing a policy" (defined, registered, flown: it waits), and the random and open-loop
Gymnasium agents (the open-loop one asserts it reproduces dessim simulate)."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from tests.helpers import ROOT

PAGE = ROOT / "docs" / "policies.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", PAGE.read_text(encoding="utf-8"), flags=re.S)


def _run(code: str) -> str:
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_the_page_has_its_four_examples() -> None:
    assert len(_blocks()) == 4


def test_writing_a_policy_example_runs_and_waits() -> None:
    policy, run = _blocks()[:2]
    out = _run(policy + "\n" + run)
    match = re.search(r"makespan ([\d.]+) s, (\d+) waits, (\d+) actions", out)
    assert match is not None, out
    assert int(match.group(2)) >= 1 and int(match.group(2)) == int(match.group(3))


def test_the_gymnasium_agents_run() -> None:
    pytest.importorskip("gymnasium")
    random_agent, open_loop_agent = _blocks()[2:]
    out = _run(random_agent + "\n" + open_loop_agent)
    assert "random agent: tasks served" in out and "open-loop agent: makespan" in out
