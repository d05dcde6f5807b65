"""The results directory of a study: resolved study, parts, runs, plans, traces.

Layout of ``DIR`` (default ``results/<name>``)::

    study.yaml      the resolved study (scenario inline) and the dessim version
    parts/          one small parquet file per finished chunk, written atomically
    plans/          <cell>-<planner>.json, every plan the study simulated
    traces/         <cell>-<planner>-r<rep>.mcap for the replications asked for
    runs.parquet    every run, one row per cell × planner × replication (also runs.csv)

Every file is written to a temporary name and moved into place with
``os.replace``, so a ``kill -9`` leaves whole files only and loses at most the
chunks in flight; a resume reads which (cell, block) pairs the parts hold and
computes the rest. An existing directory is never overwritten unless the run
is told to resume it or to start over (``resume``, ``force``).
"""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from dessim.boundary import load_yaml_mapping
from dessim.errors import InputError
from dessim.plan import PlanFile, PlanningResult, load_plan_file
from studies.engines import RESULT_COLUMNS, ChunkResult
from studies.grid import block_count
from studies.spec import StudySpec

STUDY_FILE = "study.yaml"
RUNS_PARQUET = "runs.parquet"
RUNS_CSV = "runs.csv"
PARTS_DIR = "parts"
PLANS_DIR = "plans"
TRACES_DIR = "traces"
PLOTS_DIR = "plots"

_PART_NAME = re.compile(r"^cell(\d+)-b(\d+)-(\d+)\.parquet$")
#: Keys of study.yaml that do not change the results (a resume may differ in them).
_NOT_RESULTS = ("executor", "provenance")


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Write ``path`` through ``write(temporary)`` and move it into place in one step."""
    temporary = path.with_name(f".tmp-{os.getpid()}-{path.name}")
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda target: target.write_text(text, encoding="utf-8"))


def part_name(cell: int, blocks: tuple[int, ...]) -> str:
    return f"cell{cell:03d}-b{blocks[0]:04d}-{blocks[-1]:04d}.parquet"


def _results_identity(mapping: Mapping[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in mapping.items() if key not in _NOT_RESULTS}


def _first_difference(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    for key in sorted(set(old) | set(new)):
        if old.get(key) != new.get(key):
            return key
    return "?"


class ResultsStore:
    """A study's results directory."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.parts = root / PARTS_DIR
        self.plans = root / PLANS_DIR
        self.traces = root / TRACES_DIR
        self.plots = root / PLOTS_DIR

    @classmethod
    def prepare(
        cls,
        root: Path,
        spec: StudySpec,
        provenance: Mapping[str, str],
        *,
        resume: bool = False,
        force: bool = False,
    ) -> ResultsStore:
        """Create the directory (or reopen it with ``resume``) and write study.yaml."""
        store = cls(root)
        if cls.check_target(root, spec, resume=resume, force=force):
            shutil.rmtree(root)
        for directory in (root, store.parts, store.plans, store.traces, store.plots):
            directory.mkdir(parents=True, exist_ok=True)
        for stale in store.parts.glob(".tmp-*"):
            stale.unlink(missing_ok=True)
        for stale in store.traces.glob(".tmp-*"):
            stale.unlink(missing_ok=True)
        study = spec.to_mapping(provenance)
        atomic_write_text(
            root / STUDY_FILE, yaml.safe_dump(study, sort_keys=False, default_flow_style=None)
        )
        return store

    @staticmethod
    def check_target(root: Path, spec: StudySpec, *, resume: bool, force: bool) -> bool:
        """Refuse an output directory the run may not use; True when ``force`` must
        delete it first. Nothing is changed on disk."""
        if resume and force:
            raise InputError("resume", "resume or force (start over), not both")
        if root.exists() and not root.is_dir():
            raise InputError("out", f"{root} is a file, not a directory")
        if not (root.exists() and any(root.iterdir())):
            return False
        stored_path = root / STUDY_FILE
        if force:
            if not stored_path.is_file():
                raise InputError(
                    "out", f"{root} is not a dessim results directory; refusing to delete it"
                )
            return True
        if not resume:
            raise InputError(
                "out",
                f"{root} already holds results; resume them, or force a start over",
            )
        if not stored_path.is_file():
            raise InputError("out", f"{root} has no {STUDY_FILE}: nothing to resume")
        stored = _results_identity(load_yaml_mapping(stored_path))
        current = _results_identity(spec.to_mapping())
        if stored != current:
            key = _first_difference(stored, current)
            raise InputError(
                str(stored_path),
                f"holds a different study ({key!r} differs); force a start over "
                "or choose another results directory",
            )
        return False

    @classmethod
    def existing(cls, root: Path) -> ResultsStore:
        """Open a finished results directory (to rebuild its report)."""
        store = cls(root)
        if not (root / STUDY_FILE).is_file():
            raise InputError(str(root), f"not a study results directory (no {STUDY_FILE})")
        if not (root / RUNS_PARQUET).is_file():
            raise InputError(
                str(root), f"has no {RUNS_PARQUET}: the study did not finish (resume it)"
            )
        store.plots.mkdir(exist_ok=True)
        return store

    @property
    def study_file(self) -> Path:
        return self.root / STUDY_FILE

    def done_blocks(self) -> set[tuple[int, int]]:
        """The (cell, block) pairs whose rows are already stored."""
        done: set[tuple[int, int]] = set()
        for path in self.parts.glob("cell*.parquet"):
            match = _PART_NAME.match(path.name)
            if match:
                cell, first, last = (int(group) for group in match.groups())
                done.update((cell, block) for block in range(first, last + 1))
        return done

    def write_part(self, result: ChunkResult) -> None:
        path = self.parts / part_name(result.cell, result.blocks)
        atomic_write(path, lambda target: result.rows.to_parquet(target, index=False))

    def plan_path(self, cell_label: str, planner: str) -> Path:
        return self.plans / f"{cell_label}-{planner}.json"

    def save_plan(self, cell_label: str, planner: str, result: PlanningResult) -> None:
        atomic_write_text(self.plan_path(cell_label, planner), result.to_json())

    def load_plan(self, cell_label: str, planner: str) -> PlanFile:
        return load_plan_file(self.plan_path(cell_label, planner))

    def collect_runs(self, spec: StudySpec, cell_count: int) -> pd.DataFrame:
        """Join the parts into runs.parquet and runs.csv (ordered by cell, planner as
        listed, replication) after checking that every run is there exactly once."""
        paths = sorted(self.parts.glob("cell*.parquet"))
        runs = pd.concat([pd.read_parquet(path) for path in paths], ignore_index=True)
        order = {label: index for index, label in enumerate(spec.labels)}
        runs = runs.sort_values(
            ["cell", "planner", "replication"],
            key=lambda column: column.map(order) if column.name == "planner" else column,
            kind="stable",
        ).reset_index(drop=True)
        runs = runs[["cell", *spec.sweep_paths, *RESULT_COLUMNS]]
        expected = cell_count * len(spec.planners) * spec.replications
        duplicated = int(runs.duplicated(["cell", "planner", "replication"]).sum())
        if duplicated or len(runs) != expected:
            raise RuntimeError(
                f"{self.parts}: {len(runs)} rows ({duplicated} repeated), expected {expected}"
            )
        atomic_write(self.root / RUNS_PARQUET, lambda target: runs.to_parquet(target, index=False))
        atomic_write(self.root / RUNS_CSV, lambda target: runs.to_csv(target, index=False))
        return runs

    def read_runs(self) -> pd.DataFrame:
        return pd.read_parquet(self.root / RUNS_PARQUET)

    def write_csv(self, name: str, frame: pd.DataFrame) -> Path:
        path = self.root / name
        atomic_write(path, lambda target: frame.to_csv(target, index=False))
        return path


def missing_blocks(
    spec: StudySpec, cell_count: int, done: set[tuple[int, int]]
) -> list[tuple[int, int]]:
    """The (cell, block) pairs still to compute."""
    return [
        (cell, block)
        for cell in range(cell_count)
        for block in range(block_count(spec.replications))
        if (cell, block) not in done
    ]
