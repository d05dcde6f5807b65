"""How fast hostile or huge input is refused or read (the timings that left the unit suite).

The unit tests check *that* each of these inputs is refused (or read) with the right
message; how long that takes is measured here, on one machine and one run, against
the goals the tests used to assert: an alias bomb, an oversized count or sweep is
refused in well under the time it would take to build it (< 5 s, the alias bomb of a
scenario < 1 s), and a scenario of 100,000 tasks validates in < 15 s. Each command runs
in this process through ``dessim.cli.main``, as the tests ran it. The table goes into
docs/benchmarks.md between the ``refusal-speed`` markers.

Usage: ``python -m benchmarks.refusal_speed [--print]``.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import random
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import yaml

from benchmarks.common import ROOT, Config, Goal, Section, marked, section_script, table

DOC = ROOT / "docs" / "benchmarks.md"
REGION = "refusal-speed"
FIG7 = ROOT / "data" / "scenarios" / "paper_fig7.yaml"


def _bomb(levels: int = 9) -> str:
    """A YAML alias bomb: 9 levels of nine aliases, about 500 bytes, 9⁹ values expanded."""
    names = "abcdefghij"[: levels + 1]
    lines = [f'{names[0]}: &{names[0]} ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for previous, name in itertools.pairwise(names):
        lines.append(f"{name}: &{name} [" + ",".join([f"*{previous}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def _study(folder: Path, extra: str, replications: int = 2) -> Path:
    path = folder / "study.yaml"
    path.write_text(
        f"name: s\nscenario: {FIG7}\nplanners: [nearest]\nreplications: {replications}\n" + extra,
        encoding="utf-8",
    )
    return path


def cases(folder: Path) -> list[tuple[str, list[str], float, int]]:
    """(what, dessim arguments, goal in s, the exit status it must give)."""
    bomb = folder / "bomb.yaml"
    bomb.write_text(_bomb(), encoding="utf-8")
    cells = "sweep:\n" + "".join(
        f"  {path}: [{', '.join(str(v) for v in range(10))}]\n"
        for path in (
            "uav.range",
            "uav.speed",
            "carrier.max_speed",
            "carrier.unload_time",
            "params.margin",
        )
    )
    many = folder / "many"
    many.mkdir()
    cells_study = _study(many, cells)
    reps = folder / "reps"
    reps.mkdir()
    reps_study = _study(reps, "", replications=10**18)
    rng = random.Random(1)
    data = yaml.safe_load(FIG7.read_text(encoding="utf-8"))
    data["tasks"] = [[rng.uniform(0, 1e4), rng.uniform(0, 1e4), 3.0] for _ in range(100_000)]
    data["carrier"].pop("uavs", None)
    big = folder / "big.yaml"
    big.write_text(yaml.safe_dump(data), encoding="utf-8")
    return [
        ("alias bomb as a scenario (`validate`)", ["validate", str(bomb)], 1.0, 2),
        ("sweep of 100,000 cells × planners (`validate`)", ["validate", str(cells_study)], 5.0, 2),
        (
            "10¹⁸ replications (`study`)",
            ["study", str(reps_study), "--out", str(reps / "out"), "--workers", "1"],
            5.0,
            2,
        ),
        ("100,000 tasks (`validate`)", ["validate", str(big)], 15.0, 0),
    ]


def _timed(main: Callable[[list[str]], int], args: list[str]) -> tuple[float, int]:
    started = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        status = main(args)
    return time.perf_counter() - started, status


def measure() -> list[tuple[str, float, float, int, int]]:
    """(what, seconds, goal, exit status, expected status) per case."""
    from dessim.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for what, args, goal, expected in cases(Path(tmp)):
            seconds, status = _timed(main, args)
            rows.append((what, seconds, goal, status, expected))
    return rows


def _table(rows: list[tuple[str, float, float, int, int]]) -> str:
    body = [
        [
            what,
            status,
            seconds,
            f"< {goal:g} s: {'met' if seconds < goal and status == expected else '**missed**'}",
        ]
        for what, seconds, goal, status, expected in rows
    ]
    return table(["input", "exit status", "seconds", "goal"], body)


def section_text() -> str:
    return _table(measure())


def run(config: Config) -> Section:
    """The section of ``make bench``, with its markers so this script can rewrite it alone."""
    rows = measure()
    goals = [
        Goal(what, f"< {goal:g} s", f"{seconds:.2f} s", seconds < goal and status == expected)
        for what, seconds, goal, status, expected in rows
    ]
    body = _table(rows)
    return Section(
        "Refusing hostile input",
        marked(REGION, body),
        goals=goals,
    )


def main(argv: list[str] | None = None) -> int:
    return section_script(__doc__.splitlines()[0], DOC, REGION, section_text, argv)


if __name__ == "__main__":
    sys.exit(main())
