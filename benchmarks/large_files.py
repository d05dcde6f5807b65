"""How long ``dessim validate`` takes on a scenario at the task limit, and just past it.

docs/formats.md allows 1,000,000 tasks (``MAX_TASKS``). The files are written as
dessim writes scenarios (block YAML, one ``- [x, y, z]`` line per task, ~27 MB),
with 1,000,000 tasks (valid) and 1,000,001 (refused), and validated by a fresh
``dessim validate`` process each; the table gives wall-clock seconds and the child's
CPU seconds (the figure to trust on a shared machine). Goals (issue 23): refused in
under 5 s, validated in under 30 s; PyYAML alone took 64–92 s, the task block is now
read by :func:`dessim.boundary.parse_yaml_mapping`'s fast path.

Usage: ``python -m benchmarks.large_files [--print]``.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import ROOT, Config, Goal, Section, marked, section_script, table

DOC = ROOT / "docs" / "benchmarks.md"
REGION = "large_files"
LIMIT = 1_000_000
GOALS = {"refused": 5.0, "valid": 30.0}
HEAD = """name: large
carrier:
  start: [0.0, 0.0]
  heading: 0.0
  max_speed: 15.0
  acceleration: 10.0
  turn_rate: 3.0
  unload_time: 4.0
  unload: per_stop
uav:
  speed: 1.0
  range: 30.0
tasks:
"""


def write_scenario(path: Path, tasks: int) -> int:
    """A scenario of ``tasks`` random tasks in a 10 km square; returns its size in bytes."""
    rng = random.Random(1)
    lines = (
        f"- [{rng.uniform(0, 1e4):.3f}, {rng.uniform(0, 1e4):.3f}, {rng.uniform(0, 20):.3f}]\n"
        for _ in range(tasks)
    )
    path.write_text(HEAD + "".join(lines), encoding="utf-8")
    return path.stat().st_size


def validate(path: Path) -> tuple[int, float, float]:
    """(exit status, wall seconds, child CPU seconds) of ``dessim validate path``."""
    before = os.times()
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "dessim", "validate", str(path)], capture_output=True, check=False
    )
    wall = time.perf_counter() - started
    after = os.times()
    cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    return done.returncode, wall, cpu


def measure(limit: int = LIMIT) -> list[list[object]]:
    rows: list[list[object]] = []
    with tempfile.TemporaryDirectory() as folder:
        for kind, tasks, expected in (("valid", limit, 0), ("refused", limit + 1, 2)):
            path = Path(folder) / f"{kind}.yaml"
            size = write_scenario(path, tasks)
            status, wall, cpu = validate(path)
            if status != expected:
                raise RuntimeError(f"dessim validate {kind}: exit {status}, expected {expected}")
            goal = GOALS[kind]
            verdict = "met" if cpu < goal else "**missed**"
            rows.append([f"{tasks:,} tasks ({kind})", f"{size / 1e6:.1f} MB", wall, cpu,
                         f"< {goal:g} s: {verdict}"])  # fmt: skip
    return rows


HEADERS = ["scenario", "file", "wall (s)", "CPU (s)", "goal (CPU)"]


def section_text(limit: int = LIMIT) -> str:
    return table(HEADERS, measure(limit))


def run(config: Config) -> Section:
    """The section of ``make bench``, with its markers so this script can rewrite it alone."""
    rows = measure(10_000 if config.quick else LIMIT)
    goals = [
        Goal(
            f"`dessim validate`, {row[0]}",
            str(row[4]).split(":")[0],
            f"{float(row[3]):.1f} s CPU",  # type: ignore[arg-type]
            str(row[4]).endswith("met"),
        )
        for row in rows
    ]
    body = table(HEADERS, rows)
    return Section(
        "Large scenario files",
        marked(REGION, body),
        goals=goals,
    )


def main(argv: list[str] | None = None) -> int:
    return section_script(__doc__.splitlines()[0], DOC, REGION, section_text, argv)


if __name__ == "__main__":
    sys.exit(main())
