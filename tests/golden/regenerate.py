"""Regenerate the golden outputs that pin every number dessim produces.

Run ``python -m tests.golden.regenerate`` only when a change is *meant* to
alter results, and say in the commit which numbers changed and why. The
golden files are produced through the command line alone (``dessim.cli.main``),
whose flags are the stable contract, so a restructuring of the library cannot
change how they are made. Wall-clock fields (``stats.planning_seconds``) are the
only values the comparison ignores; see ``tests/test_golden.py``.
"""

from __future__ import annotations

import contextlib
import io
import shutil
from pathlib import Path

from dessim.cli import main

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUT = HERE / "expected"

#: Scenario files: the paper's two, and generated ones committed beside this script.
SCENARIOS: dict[str, Path] = {
    "fig3": ROOT / "data" / "scenarios" / "paper_fig3.yaml",
    "fig7": ROOT / "data" / "scenarios" / "paper_fig7.yaml",
    "rand5": HERE / "scenarios" / "rand5.yaml",
    "rand12uav": HERE / "scenarios" / "rand12uav.yaml",
    "rand40": HERE / "scenarios" / "rand40.yaml",
}

#: Planner and its fixed parameters (refine by iterations: reproducible on any load).
PLANNERS: dict[str, list[str]] = {
    "lee2016": [],
    "nearest": [],
    "tsp": [],
    "refine": ["--param", "max_iterations=150"],
    "exact": [],
}
EXACT_MAX_TASKS = 6
NOISE = HERE / "noise.yaml"
STUDY = HERE / "study.yaml"


def run(argv: list[str]) -> str:
    """Run one dessim command in-process; its standard output, or an error if it fails."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    if status != 0:
        raise RuntimeError(f"dessim {' '.join(argv)} exited {status}: {err.getvalue()}")
    return out.getvalue()


def cases() -> list[tuple[str, str, Path, list[str]]]:
    """(scenario key, planner, scenario file, planner flags) of every golden plan."""
    found = []
    for key, path in SCENARIOS.items():
        tasks = sum(1 for line in path.read_text().splitlines() if line.lstrip().startswith("- ["))
        for planner, flags in PLANNERS.items():
            if planner == "exact" and tasks > EXACT_MAX_TASKS:
                continue
            found.append((key, planner, path, ["--planner", planner, *flags]))
    return found


def write_all(out: Path) -> None:
    """Write every golden output below ``out`` (created afresh)."""
    if out.exists():
        shutil.rmtree(out)
    (out / "plans").mkdir(parents=True)
    (out / "simulate").mkdir()
    for key, planner, path, flags in cases():
        plan = out / "plans" / f"{key}-{planner}.json"
        run(["plan", str(path), *flags, "-o", str(plan)])
        for seed in (0, 11):
            text = run(
                [
                    "simulate",
                    str(path),
                    "--plan",
                    str(plan),
                    "--noise",
                    str(NOISE),
                    "--seed",
                    str(seed),
                    "--json",
                ]
            )
            (out / "simulate" / f"{key}-{planner}-seed{seed}.json").write_text(text)
    fig7 = SCENARIOS["fig7"]
    run(
        [
            "simulate",
            str(fig7),
            "--planner",
            "tsp",
            "--noise",
            str(NOISE),
            "--seed",
            "3",
            "--trace",
            str(out / "fig7-tsp-seed3.mcap"),
        ]
    )
    study = out / "study"
    run(["study", str(STUDY), "--out", str(study), "--workers", "1"])
    keep = {"summary.csv", "comparisons.csv", "runs.csv"}
    for item in list(study.iterdir()):
        if item.name not in keep:
            shutil.rmtree(item) if item.is_dir() else item.unlink()


if __name__ == "__main__":
    write_all(OUT)
    print(f"golden outputs written to {OUT}")
