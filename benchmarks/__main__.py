"""``make bench``: run the benchmark suite and write docs/benchmarks.md from scratch.

Runs, in this order and side by side on this machine: plan quality, planning
time against m (and in six field shapes), exact's time, proof and bound at m = 6 and 7, SimPy
simulation cost and profile, the batch engine against SimPy, study throughput, a
study of ten million runs, traces at scale, and the start-up time of ``dessim
--help``. Every table of the document is generated from this run's measurements.
Other scripts in ``benchmarks/`` (paper_fig7.py, …) belong to other issues and are
not run here (``trace_speed.py`` also writes its own 1,000-task table into
docs/traces.md when run alone).

Usage: ``python -m benchmarks [--quick] [--only NAME ...] [--out PATH]``.

``--only`` re-runs some sections and **splices** them into the existing document: every
other section, and its rows of the goal table, stay as the last run wrote them. Each
section's footer names the commit and date of the run that wrote it, and the machine
table lists the sections re-run alone since the full run, so a reader can tell which
numbers were measured together.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import os
import platform
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from benchmarks.common import ROOT, Config, Section, table

#: This suite's benchmark modules, in the order they run and appear.
BENCHMARKS: tuple[str, ...] = (
    "benchmarks.plan_quality",
    "benchmarks.collect_quality",
    "benchmarks.cetsp",
    "benchmarks.planning_time",
    "benchmarks.exact_time",
    "benchmarks.simulation_cost",
    "benchmarks.operations_cost",
    "benchmarks.batch_speed",
    "benchmarks.collect_cost",
    "benchmarks.study_throughput",
    "benchmarks.big_study",
    "benchmarks.trace_speed",
    "benchmarks.study_designs",
    "benchmarks.startup",
    "benchmarks.refusal_speed",
    "benchmarks.site_speed",
    "benchmarks.large_files",
)
DEFAULT_OUT = ROOT / "docs" / "benchmarks.md"
QUICK_OUT = Path("/tmp/dessim-benchmarks-quick.md")
PACKAGES = ("dessim", "numpy", "scipy", "simpy", "fast-tsp", "pandas", "dask", "distributed")

CHOICES = """\
- **Machine sharing.** The suite measures wall-clock time on whatever else the machine is
  doing; the load average is printed with the throughput figures. Ratios measured side by
  side in one run (bare loop vs model, batch vs SimPy, 1 vs 2 workers) are more robust than
  the absolute numbers.
- **Random scenarios.** Plan quality uses `dessim.generate.random_scenario(m, seed=1)` as
  it is (100 m field). Planning time and simulation cost use constant density (a 10·√m m
  square) so that the structure of a mission, and so the growth exponent, does not change
  with m; the planning section also times m = 10,000 in the dense 100 m field.
- **Importer defaults.** Imported scenarios get the paper's Fig. 7 rates (v_C^max 15 m/s,
  a_C 10 m/s², ω_C 3 rad/s, τ 4 s per stop, v_R 1 m/s, distance battery, heading +x, one
  UAV per task). Coordinates are read as metres. CETSP: the depot comment
  (`//Depot: x, y, 0` or `//Depot is x, y, 0`) is the carrier start, the radius the range
  (the smallest if they differ), the demand column is ignored. Behdani `tp-*`: first line
  the depot, no radius, so `--range` is required. TSP-D: `/* */` comments ignored,
  `#MAXFLY` is the range (else `--range` is required), the drone's cost per distance against
  the truck's sets the UAV speed (0.5 vs 1.0: the UAV flies at 2 × v_C^max = 30 m/s); the
  first node is the depot. A range below the highest target's z is refused (exit 2), naming
  the targets and the minimum feasible range; kroD100 and rat195 hold 99 and 194 targets
  plus their depot (the TSPLIB node counts 100 and 195 include it).
- **Planners** run with their default parameters (`refine`: its default time limit);
  `exact` only where m ≤ 7. Each planning runs in a forked child and is stopped after
  its time limit, so one slow planner cannot sink the suite.
- **CETSP best-known gaps.** The 27 instances of `cetsp_2d/` and `cetsp_rnd/` are imported
  with `--overlap 1 --flat --preset cetsp`: carrier at 1 m/s with infinite acceleration and
  turn rate, τ = 0, `return_to_start`, UAVs at 1e5 m/s (the largest allowed speed: a flight
  adds at most radius × 1e-5 s, and the disc tour refine searches does not depend on it).
  The compared number is the closed tour through the plan's stop positions, recomputed in
  the benchmark with `math.fsum`, not the planner's or the model's figure; the published
  value is the lowest of `best_known_2D10.txt` (BnB_CETSP's `Upper_Bounds/2D10.txt`, out
  of date), `best_known_lh2024.txt` (Lei & Hao 2024) and `best_known_bem26.txt` (Birgin,
  Ertel & Matos), and the table names which. Each planning runs in a forked child
  capped at 900 s of wall time (the goal is judged in CPU s). A tour shorter than the
  lowest published one is saved under `docs/cetsp/`.
- **Load-robust measures.** The planning goal is judged on the smaller of the planner's
  wall time and the CPU time of `make_plan`; the profile uses a CPU-time clock with the
  garbage collector paused (GC is measured apart), so a descheduled process does not charge
  its wait to a random function; the throughput table shows the CPU each run obtained.
- **The SimPy goals.** Events/s: a replication's SimPy events (calls of
  `Environment.step`) over its CPU time, against SimPy's bare loop (one process yielding
  as many plain timeouts) timed in alternating rounds in the same run; the ratio is the
  median of the rounds' ratios, so machine load slows both alike. A lean model has
  fewer events (one timeout per flight, no process per UAV), so the ratio measures our
  overhead per event that SimPy still processes, not the event count. "Most time in
  SimPy itself" is read as: SimPy's share of the profile exceeds our model's, with each
  built-in's time (heapq, generator `send`, numpy's C functions) counted with its
  caller. The garbage-collection goal is measured with the collector running as usual
  (`gc.callbacks`); study workers also pause it around each SimPy block
  (`dessim.simulation.paused_gc`), which is safe because a run leaves no reference
  cycle (`tests/model/test_lean.py`), so memory is freed by reference counting.
- **Batch engine.** `dessim.batch.evaluate_block` evaluates the closed form of
  `dessim.schedule` on whole (B, m) factor blocks with the vectorised formulas of
  `dessim.kinematics` (`drive_phases_array`, `flight_endurance_array`,
  `within_range_array`), adding floats in the same order as the closed form, so it equals
  both the closed form and the SimPy model (tests/test_batch.py); studies use it by
  default (`engine: auto`: batch for untraced replications, SimPy for traced ones, and a
  shadow check of both on the first 8 replications of every cell).
- **The pipeline goal** ("marginal cost per batch replication in a study ≤ 3× the engine's
  own") counts the block's factor draws as the engine's own work: every use of the engine
  needs them, and in this study layout they cost more than the evaluation itself. The
  ratio to `evaluate_block` alone is reported next to it.
"""


def _git(*args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=False
    ).stdout.strip()


def commit() -> str:
    """The short hash of HEAD, marked when the working tree has uncommitted changes."""
    try:
        head = _git("rev-parse", "--short", "HEAD")
        dirty = _git("status", "--porcelain", "--untracked-files=no")
    except OSError:
        return "unknown"
    if head and dirty:
        head += " (with uncommitted changes in the working tree)"
    return head or "unknown"


def now() -> str:
    return datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")


def machine(started: float, load: tuple[float, float, float]) -> str:
    """The machine and software this run measured, as markdown."""
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    versions = []
    for name in PACKAGES:
        try:
            versions.append(f"{name} {version(name)}")
        except PackageNotFoundError:
            versions.append(f"{name} (not installed)")
    rows = [
        ["date", now()],
        ["git commit", commit()],
        ["platform", platform.platform()],
        ["CPU", f"{cpu}, {os.cpu_count()} logical cores ({cores} usable)"],
        ["Python", f"{platform.python_implementation()} {platform.python_version()}"],
        ["packages", ", ".join(versions)],
        ["load average at start (1/5/15 min)", " / ".join(f"{x:.2f}" for x in load)],
        ["suite wall time", f"{time.perf_counter() - started:.0f} s"],
    ]
    return table(["", ""], rows)


GOAL_HEADERS = ["goal", "target", "measured", "", "note", "section"]
CHOICES_TITLE = "Choices made for these benchmarks"
RERUN_NOTE = "- Re-run alone since:"


def goal_rows(section: Section) -> list[list[str]]:
    """A section's rows of the goal table (cells with ``|`` escaped)."""
    return [
        [
            cell.replace("|", "\\|")
            for cell in (
                goal.name,
                goal.target,
                goal.measured,
                "met" if goal.met else "**missed**",
                goal.note,
                section.title,
            )
        ]
        for goal in section.goals
    ]


def section_text(section: Section, stamp: str) -> str:
    """A section of the document: its heading, body and footer (time, commit, date)."""
    return f"## {section.title}\n\n{section.body}\n\n*({section.seconds:.0f} s; {stamp})*\n"


@dataclass
class Document:
    """docs/benchmarks.md as parts: the machine table (and the re-run notes under it),
    the goal rows, and each section's text, in order."""

    machine: str
    goals: list[list[str]]
    sections: dict[str, str]
    quick: bool = False


def render(document: Document) -> str:
    parts = [
        "# Benchmarks",
        "",
        "Generated by `make bench` (`python -m benchmarks`, see `benchmarks/__main__.py`); "
        "every number below comes from one run of that command on the machine described "
        "here (or, where a section's footer says so, from a later run of that section "
        "alone). Do not edit by hand: rerun it.",
        "",
    ]
    if document.quick:
        parts += ["**QUICK RUN (`--quick`): reduced sizes, not the reference figures.**", ""]
    parts += ["## Machine", "", document.machine.strip(), "", "## Goals", ""]
    parts += [table(GOAL_HEADERS, document.goals), ""]
    parts += [text.rstrip("\n") + "\n" for text in document.sections.values()]
    parts += [f"## {CHOICES_TITLE}", "", CHOICES]
    return "\n".join(parts)


def parse(text: str, source: Path) -> Document:
    """The parts of a document :func:`render` wrote (for ``--only`` to splice into)."""
    chunks = re.split(r"^## ", text, flags=re.MULTILINE)
    titled = {chunk.split("\n", 1)[0].strip(): chunk.split("\n", 1)[1] for chunk in chunks[1:]}
    if "Machine" not in titled or "Goals" not in titled:
        raise SystemExit(f"{source}: not a document of `make bench`; run it in full first")
    lines = [line for line in titled["Goals"].strip().splitlines() if line.startswith("|")]
    header = [cell.strip() for cell in re.split(r"(?<!\\)\|", lines[0])[1:-1]]
    if header != GOAL_HEADERS:
        raise SystemExit(f"{source}: its goal table has no section column; run it in full")
    goals = [[cell.strip() for cell in re.split(r"(?<!\\)\|", line)[1:-1]] for line in lines[2:]]
    sections = {
        title: f"## {title}\n{body}"
        for title, body in titled.items()
        if title not in ("Machine", "Goals", CHOICES_TITLE)
    }
    return Document(titled["Machine"], goals, sections, quick="QUICK RUN" in chunks[0])


def splice(document: Document, sections: list[Section], stamp: str) -> Document:
    """``document`` with ``sections`` (re-run alone) in place of their old text and goal
    rows; a section the document did not have goes last."""
    texts = dict(document.sections)
    titles = {section.title for section in sections}
    for section in sections:
        texts[section.title] = section_text(section, stamp)
    goals: list[list[str]] = []
    for title in texts:
        fresh = [s for s in sections if s.title == title]
        goals += goal_rows(fresh[0]) if fresh else [g for g in document.goals if g[-1] == title]
    note = f"{RERUN_NOTE} {', '.join(sorted(titles))} ({stamp})."
    return Document(document.machine.rstrip() + "\n\n" + note, goals, texts, document.quick)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="small sizes (a smoke test)")
    parser.add_argument(
        "--only", nargs="+", metavar="NAME", help="run only these (e.g. batch_speed)"
    )
    parser.add_argument("--out", type=Path, default=None, help="where to write the markdown")
    args = parser.parse_args(argv)
    out: Path = args.out or (QUICK_OUT if args.quick else DEFAULT_OUT)
    config = Config(quick=args.quick)
    started = time.perf_counter()
    load = os.getloadavg()
    stamp = f"commit {commit()}, {now()}, load {load[0]:.2f} at start"  # the code that ran
    sections: list[Section] = []
    for name in BENCHMARKS:
        short = name.rsplit(".", 1)[1]
        if args.only and short not in args.only:
            continue
        print(f"[bench] {short} …", file=sys.stderr, flush=True)
        section_started = time.perf_counter()
        section: Section = importlib.import_module(name).run(config)
        section.seconds = time.perf_counter() - section_started
        print(f"[bench] {short}: {section.seconds:.1f} s", file=sys.stderr, flush=True)
        sections.append(section)
    if args.only and out.is_file():
        document = splice(parse(out.read_text(encoding="utf-8"), out), sections, stamp)
    else:
        goal_lines = [row for section in sections for row in goal_rows(section)]
        texts = {section.title: section_text(section, stamp) for section in sections}
        document = Document(machine(started, load), goal_lines, texts, args.quick)
    text = render(document)
    out.parent.mkdir(parents=True, exist_ok=True)
    temporary = out.with_name(f".{out.name}.tmp")
    temporary.write_text(text, encoding="utf-8")
    temporary.replace(out)
    print(f"[bench] wrote {out} in {time.perf_counter() - started:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
