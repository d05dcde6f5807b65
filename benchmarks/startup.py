"""How long ``dessim --help`` takes to start (goal: under 0.3 s on an idle machine).

Each run is a fresh process, so the figure includes the interpreter's start,
importing dessim's command line and printing the help; the table gives the
median of ``--runs`` runs (10 by default) and how many modules the help loads.
The row goes into docs/benchmarks.md between the ``startup`` markers; ``make
bench`` runs it too, as a section of the whole document.

Usage: ``python -m benchmarks.startup [--print]``.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.common import ROOT, Config, Goal, Section, marked, section_script, table

DOC = ROOT / "docs" / "benchmarks.md"
REGION = "startup"
RUNS = 10
GOAL_SECONDS = 0.3
_COUNT = (
    "import sys\nfrom dessim.cli import main\ntry:\n    main(['--help'])\n"
    "except SystemExit:\n    pass\nprint(len(sys.modules), file=sys.stderr)"
)


def command() -> list[str]:
    """``dessim --help`` through the installed script, or ``python -m dessim`` without it."""
    script = Path(sys.executable).with_name("dessim")
    return (
        [str(script), "--help"] if script.exists() else [sys.executable, "-m", "dessim", "--help"]
    )


def measure(runs: int = RUNS) -> list[float]:
    """Wall-clock seconds of ``runs`` fresh ``dessim --help`` processes."""
    seconds = []
    for _ in range(runs):
        started = time.perf_counter()
        subprocess.run(command(), check=True, capture_output=True)
        seconds.append(time.perf_counter() - started)
    return seconds


def modules_loaded() -> int:
    result = subprocess.run(
        [sys.executable, "-c", _COUNT], check=True, capture_output=True, text=True
    )
    return int(result.stderr.strip().splitlines()[-1])


def _table(seconds: list[float]) -> tuple[str, float]:
    median = statistics.median(seconds)
    row = [
        "`dessim --help`",
        len(seconds),
        median,
        min(seconds),
        max(seconds),
        modules_loaded(),
        f"< {GOAL_SECONDS:g} s: {'met' if median < GOAL_SECONDS else '**missed**'}",
    ]
    headers = ["command", "runs", "median (s)", "min (s)", "max (s)", "modules loaded", "goal"]
    return table(headers, [row]), median


def section_text(runs: int = RUNS) -> str:
    """The doc region's body: one row."""
    return _table(measure(runs))[0]


def run(config: Config) -> Section:
    """The section of ``make bench``, with its markers so this script can rewrite it alone."""
    body, median = _table(measure(3 if config.quick else RUNS))
    goal = Goal(
        "`dessim --help` starts fast",
        f"< {GOAL_SECONDS:g} s",
        f"{median:.3f} s (median)",
        median < GOAL_SECONDS,
    )
    return Section("Start-up", marked(REGION, body), goals=[goal])


def main(argv: list[str] | None = None) -> int:
    return section_script(__doc__.splitlines()[0], DOC, REGION, section_text, argv)


if __name__ == "__main__":
    sys.exit(main())
