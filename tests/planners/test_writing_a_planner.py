"""The third-party planner of docs/planners.md ("Writing a planner"), run as a user would.

The planner's code is taken from the page itself, written as a module into a
temporary folder, and used in a fresh interpreter through both registration
paths: ``planners.register()`` with a lazy ``"module:Class"`` spec, and an
installed distribution's ``dessim.planners`` entry point, seen by the command line.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import FIG7, ROOT

PAGE = ROOT / "docs" / "planners.md"


def _section() -> str:
    text = PAGE.read_text(encoding="utf-8")
    start = text.index("## Writing a planner")
    end = text.find("\n## ", start + 1)
    return text[start : end if end != -1 else len(text)]


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", _section(), flags=re.S)


@pytest.fixture
def plugin(tmp_path: Path) -> Path:
    """A folder holding the page's planner module and a distribution that declares it."""
    module = _blocks("python")[0]
    (tmp_path / "sweep_planner.py").write_text(module, encoding="utf-8")
    toml = _blocks("toml")[0]
    name, spec = re.search(r'^(\w+) = "([\w.:]+)"$', toml, flags=re.M).groups()  # type: ignore[union-attr]
    dist = tmp_path / "sweep_planner-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: sweep-planner\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[dessim.planners]\n{name} = {spec}\n")
    return tmp_path


def _python(code: str, path: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(path), str(ROOT)])}
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=False
    )


def test_register_path_runs_the_page_example(tmp_path: Path) -> None:
    (tmp_path / "sweep_planner.py").write_text(_blocks("python")[0], encoding="utf-8")
    usage = _blocks("python")[1]
    code = (
        "import dessim\n"
        f"scenario = dessim.load_scenario({str(FIG7)!r}, ['uav.range=15'])\n"
        f"{usage}\n"
        "assert result.plan.planner == 'sweep'\n"
        "assert [s.tasks for s in result.plan.stops] == [(0,), (1,), (2,), (3,), (4,), (5,)]\n"
        "assert result.plan.params['margin'] == 0.1\n"
        "print(result.prediction.makespan)\n"
    )
    done = _python(code, tmp_path)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout) > 0.0


def test_register_refuses_a_taken_name(tmp_path: Path) -> None:
    done = _python(
        "import planners\nplanners.register('tsp', 'sweep_planner:SweepPlanner')\n", tmp_path
    )
    assert done.returncode == 1 and "already registered" in done.stderr


@pytest.mark.slow
def test_entry_point_path_reaches_the_command_line(plugin: Path) -> None:
    listed = _python("from dessim.cli import main; main(['planners'])", plugin)
    assert listed.returncode == 0, listed.stderr
    assert re.search(r"^sweep\s+one stop below each task", listed.stdout, flags=re.M)
    planned = _python(
        f"from dessim.cli import main; raise SystemExit(main(['plan', {str(FIG7)!r}, "
        "'--planner', 'sweep']))",
        plugin,
    )
    assert planned.returncode == 0, planned.stderr
    plan = json.loads(planned.stdout)
    xs = [stop["position"][0] for stop in plan["stops"]]
    assert plan["planner"] == "sweep" and xs == sorted(xs) and len(xs) == 6
    bad = _python(
        f"from dessim.cli import main; raise SystemExit(main(['plan', {str(FIG7)!r}, "
        "'--planner', 'sweep', '--param', 'order=diagonal']))",
        plugin,
    )
    assert bad.returncode == 2
    assert bad.stderr.startswith("error: --param: order:") and bad.stderr.count("\n") == 1
