"""The results folder of a study: resolved study, manifest, parts, runs, plans, traces.

Layout of ``DIR`` (default ``results/<name>``)::

    study.yaml      the resolved study (scenario inline) and the dessim version
    manifest.json   every file dessim wrote here: path, size (bytes), SHA-256
    parts/          one small parquet file per finished chunk, written atomically
    plans/          <cell>-<planner>.json, every plan the study simulated
    traces/         <cell>-<planner>-r<rep>.mcap for the replications asked for
    runs.parquet    every run, one row per cell × planner × replication (also runs.csv)

Every file is written to a temporary name, entered in the manifest and moved
into place with ``os.replace``, so a ``kill -9`` leaves whole files only and
loses at most the chunks in flight. A resume reuses the parts whose hash
matches the manifest and computes the rest (a damaged part is computed again);
a stored plan that no longer matches its hash is refused. An existing folder is
never written into unless the run is told to resume it or to start over
(``resume``, ``force``), and starting over deletes only the files the manifest
lists. See :mod:`studies.manifest` for the manifest and the lock.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from dessim.boundary import load_yaml_mapping
from dessim.errors import InputError, short_repr
from dessim.plan import PlanFile, PlanningResult, load_plan_file
from studies.engines import RESULT_COLUMNS, ChunkResult
from studies.grid import block_count
from studies.manifest import (
    CONTROL_FILES,
    MANIFEST_FILE,
    Manifest,
    clear,
    file_digest,
    study_digest,
    temporary_name,
)
from studies.spec import StudySpec

STUDY_FILE = "study.yaml"
RUNS_PARQUET = "runs.parquet"
RUNS_CSV = "runs.csv"
PARTS_DIR = "parts"
PLANS_DIR = "plans"
TRACES_DIR = "traces"
PLOTS_DIR = "plots"
#: The folders dessim makes in a results folder.
DIRECTORIES = (PARTS_DIR, PLANS_DIR, TRACES_DIR, PLOTS_DIR)

_PART_NAME = re.compile(r"^cell(\d+)-b(\d+)-(\d+)\.parquet$")
#: Keys of study.yaml that do not change the results (a resume may differ in them).
_NOT_RESULTS = ("executor", "provenance")


def part_name(cell: int, blocks: tuple[int, ...]) -> str:
    return f"cell{cell:03d}-b{blocks[0]:04d}-{blocks[-1]:04d}.parquet"


def _results_identity(mapping: Mapping[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in mapping.items() if key not in _NOT_RESULTS}


def _first_difference(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    for key in sorted(set(old) | set(new)):
        if old.get(key) != new.get(key):
            return key
    return "?"


def _contents(root: Path) -> list[Path]:
    """What a folder holds besides dessim's bookkeeping (a stale lock file counts as empty)."""
    if not root.is_dir():
        return []
    return [path for path in root.iterdir() if path.name not in CONTROL_FILES]


@dataclass(frozen=True)
class Target:
    """What a run may do with its results folder, decided before anything is written:
    ``fresh`` (new or empty), ``resume`` or ``force`` (the manifest of what to delete)."""

    root: Path
    mode: str
    manifest: Manifest | None = None


def check_target(root: Path, spec: StudySpec, *, resume: bool, force: bool) -> Target:
    """Refuse a results folder the run may not use; nothing is changed on disk.

    ``root`` is resolved. A folder with files but no manifest.json is not a dessim
    results folder: it is never written into, nor cleared with ``force``."""
    if resume and force:
        raise InputError("resume", "resume or force (start over), not both")
    if root.exists() and not root.is_dir():
        raise InputError("out", f"{root} is a file, not a folder")
    if not _contents(root):
        return Target(root, "fresh")
    manifest = Manifest.load(root)
    if manifest is None:
        action = "to delete anything in it" if force else "to write into it"
        raise InputError(
            "out",
            f"{root} is not a dessim results folder (it has files but no {MANIFEST_FILE}); "
            f"refusing {action}: choose a new or empty folder",
        )
    if force:
        return Target(root, "force", manifest)
    if not resume:
        raise InputError(
            "out", f"{root} already holds results of a study; resume them, or force a start over"
        )
    stored_path = root / STUDY_FILE
    if not stored_path.is_file():
        raise InputError("out", f"{root} has no {STUDY_FILE}: nothing to resume")
    stored = _results_identity(load_yaml_mapping(stored_path))
    current = _results_identity(spec.to_mapping())
    if stored != current:
        key = _first_difference(stored, current)
        raise InputError(
            str(stored_path),
            f"holds a different study ({short_repr(key)} differs); force a start over "
            "or choose another results folder",
        )
    return Target(root, "resume", manifest)


class ResultsStore:
    """A study's results folder and its manifest; every file goes through :meth:`write`."""

    def __init__(self, root: Path, manifest: Manifest) -> None:
        self.root = root
        self.manifest = manifest
        self.parts = root / PARTS_DIR
        self.plans = root / PLANS_DIR
        self.traces = root / TRACES_DIR
        self.plots = root / PLOTS_DIR

    @classmethod
    def prepare(
        cls,
        target: Target,
        spec: StudySpec,
        provenance: Mapping[str, str],
        version: str,
        damaged: tuple[str, ...] = (),
    ) -> tuple[ResultsStore, list[str]]:
        """Clear (``force``) or reopen (``resume``) the folder, write the manifest and
        study.yaml; returns the store and, after ``force``, the files left in place
        because dessim did not write them."""
        root = target.root
        kept: list[str] = []
        digest = study_digest(_results_identity(spec.to_mapping()))
        if target.mode == "resume" and target.manifest is not None:
            manifest = target.manifest
            manifest.study, manifest.dessim = digest, version
            for name in damaged:
                (root / name).unlink(missing_ok=True)
                manifest.forget(name)
            for name in manifest.listed(f"{PARTS_DIR}/"):
                if not (root / name).is_file():  # entered, but the run died before the move
                    manifest.forget(name)
        else:
            if target.mode == "force" and target.manifest is not None:
                kept = clear(target.manifest)
            root.mkdir(parents=True, exist_ok=True)
            manifest = Manifest(root, digest, version)
        manifest.save()  # first, so everything that follows is accounted for
        store = cls(root, manifest)
        for name in DIRECTORIES:
            (root / name).mkdir(exist_ok=True)
            manifest.add_directory(name)
        for directory in (store.parts, store.traces):
            for stale in directory.glob(".tmp-*"):
                stale.unlink(missing_ok=True)
        study = spec.to_mapping(provenance)
        store.write_text(
            STUDY_FILE, yaml.safe_dump(study, sort_keys=False, default_flow_style=None)
        )
        return store, kept

    @classmethod
    def existing(cls, root: Path) -> ResultsStore:
        """Open a finished results folder (to rebuild its report); nothing is written."""
        if not (root / STUDY_FILE).is_file():
            raise InputError(str(root), f"not a study results folder (no {STUDY_FILE})")
        manifest = Manifest.load(root)
        if manifest is None:
            raise InputError(
                str(root), f"not a results folder written by this dessim (no {MANIFEST_FILE})"
            )
        if not (root / RUNS_PARQUET).is_file():
            raise InputError(
                str(root), f"has no {RUNS_PARQUET}: the study did not finish (resume it)"
            )
        return cls(root, manifest)

    @classmethod
    def resumed(cls, target: Target) -> ResultsStore:
        """The folder of an interrupted run, as it is (read only until :meth:`prepare`)."""
        assert target.manifest is not None
        return cls(target.root, target.manifest)

    @property
    def study_file(self) -> Path:
        return self.root / STUDY_FILE

    def relative(self, path: Path) -> str:
        return path.relative_to(self.root).as_posix()

    def write(self, name: str, write: Callable[[Path], object]) -> Path:
        """Write the file ``name`` (relative) through ``write(temporary)``, enter it in the
        manifest and move it into place."""
        path = self.root / name
        temporary = path.with_name(temporary_name(path.name))
        try:
            write(temporary)
            self.manifest.record(name, *file_digest(temporary))
            os.replace(temporary, path)
        finally:
            temporary.unlink(missing_ok=True)
        return path

    def write_text(self, name: str, text: str) -> Path:
        return self.write(name, lambda target: target.write_text(text, encoding="utf-8"))

    def add_directory(self, path: Path) -> Path:
        path.mkdir(parents=True, exist_ok=True)
        self.manifest.add_directory(self.relative(path))
        self.manifest.save()
        return path

    def verified_blocks(self) -> tuple[set[tuple[int, int]], list[tuple[str, str]]]:
        """The (cell, block) pairs whose stored part matches the manifest, and the parts
        that do not, with the reason: (relative path, problem)."""
        done: set[tuple[int, int]] = set()
        damaged: list[tuple[str, str]] = []
        for path in sorted(self.parts.glob("cell*.parquet")):
            match = _PART_NAME.match(path.name)
            if not match:
                continue
            name = self.relative(path)
            problem = self.manifest.problem(name)
            if problem is not None:
                damaged.append((name, problem))
                continue
            cell, first, last = (int(group) for group in match.groups())
            done.update((cell, block) for block in range(first, last + 1))
        return done, damaged

    def write_part(self, result: ChunkResult) -> None:
        name = f"{PARTS_DIR}/{part_name(result.cell, result.blocks)}"
        self.write(name, lambda target: result.rows.to_parquet(target, index=False))

    def plan_path(self, cell_label: str, planner: str) -> Path:
        return self.plans / f"{cell_label}-{planner}.json"

    def save_plan(self, cell_label: str, planner: str, result: PlanningResult) -> None:
        self.write_text(self.relative(self.plan_path(cell_label, planner)), result.to_json())

    def load_plan(self, cell_label: str, planner: str) -> PlanFile:
        """A stored plan, refused (InputError naming the file) unless it is the one this
        study wrote (its hash matches the manifest)."""
        path = self.plan_path(cell_label, planner)
        problem = self.manifest.problem(self.relative(path))
        if problem is not None:
            raise InputError(
                str(path),
                f"is not the plan this study stored ({problem}); put the stored plan back, "
                "or force a start over",
            )
        return load_plan_file(path)

    def collect_runs(self, spec: StudySpec, cell_count: int) -> pd.DataFrame:
        """Join the parts into runs.parquet and runs.csv (ordered by cell, planner as
        listed, replication) after checking that every run is there exactly once."""
        paths = [self.root / name for name in self.manifest.listed(f"{PARTS_DIR}/")]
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
        self.write(RUNS_PARQUET, lambda target: runs.to_parquet(target, index=False))
        self.write(RUNS_CSV, lambda target: runs.to_csv(target, index=False))
        return runs

    def read_runs(self) -> pd.DataFrame:
        return pd.read_parquet(self.root / RUNS_PARQUET)

    def write_csv(self, name: str, frame: pd.DataFrame) -> Path:
        return self.write(name, lambda target: frame.to_csv(target, index=False))


def missing_blocks(
    spec: StudySpec, cell_count: int, done: set[tuple[int, int]]
) -> Iterator[tuple[int, int]]:
    """The (cell, block) pairs still to compute, in order, one at a time."""
    for cell in range(cell_count):
        for block in range(block_count(spec.replications)):
            if (cell, block) not in done:
                yield cell, block


def missing_count(spec: StudySpec, cell_count: int, done: set[tuple[int, int]]) -> int:
    """How many (cell, block) pairs are still to compute."""
    blocks = block_count(spec.replications)
    return cell_count * blocks - sum(1 for c, b in done if c < cell_count and b < blocks)
