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

import itertools
import os
import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from dessim.boundary import load_yaml_mapping
from dessim.errors import InputError, short_repr
from dessim.plan import PlanFile, PlanningResult, load_plan_file
from studies import collect_columns, operations_columns
from studies.engines import RESULT_COLUMNS, ChunkResult
from studies.grid import block_count
from studies.manifest import (
    CONTROL_FILES,
    LOCK_FILE,
    MANIFEST_FILE,
    Manifest,
    check_entry,
    clear,
    create_temporary,
    file_digest,
    study_digest,
    temporary_name,
    write_error,
)
from studies.spec import StudySpec
from studies.stats import RunsFile

STUDY_FILE = "study.yaml"
RUNS_PARQUET = "runs.parquet"
RUNS_CSV = "runs.csv"
PARTS_DIR = "parts"
PLANS_DIR = "plans"
TRACES_DIR = "traces"
PLOTS_DIR = "plots"
#: The folders dessim makes in a results folder.
DIRECTORIES = (PARTS_DIR, PLANS_DIR, TRACES_DIR, PLOTS_DIR)
#: Where the report's plan plots go (inside plots/).
PLAN_PLOTS_DIR = f"{PLOTS_DIR}/plans"

#: How parts and runs.parquet are written: LZ4 without dictionary pages is 2.4 times as
#: fast to write as the defaults (Snappy, dictionaries) and smaller, for these columns.
PARQUET_OPTIONS: dict[str, Any] = {"compression": "lz4", "use_dictionary": False}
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


def check_folder(root: Path) -> None:
    """Refuse a results folder whose lock, manifest, study.yaml, runs or folders are
    symbolic links or of the wrong kind (FIFOs, devices, a file for a folder), naming
    the first; nothing is changed on disk. Called before a run or report touches it."""
    for name in (LOCK_FILE, MANIFEST_FILE, STUDY_FILE, RUNS_PARQUET, RUNS_CSV):
        check_entry(root, name)
    for name in (*DIRECTORIES, PLAN_PLOTS_DIR):
        check_entry(root, name, folder=True)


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
    check_folder(root)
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
            check_entry(root, name, folder=True).mkdir(exist_ok=True)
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
        check_folder(root)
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
        for name in (STUDY_FILE, RUNS_PARQUET):  # what the report is built from
            problem = manifest.problem(name)
            if problem is not None:
                raise InputError(
                    str(root / name),
                    f"is not the file this study stored: {problem}; put it back, or run "
                    "the study again (force a start over)",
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
        path = check_entry(self.root, name)
        temporary = path.with_name(temporary_name(path.name))
        try:
            write(create_temporary(temporary))
            self.manifest.record(name, *file_digest(temporary))
            check_entry(self.root, name)
            os.replace(temporary, path)
        except OSError as error:
            raise write_error(path, error) from None
        finally:
            temporary.unlink(missing_ok=True)
        return path

    def write_text(self, name: str, text: str) -> Path:
        return self.write(name, lambda target: target.write_text(text, encoding="utf-8"))

    def add_directory(self, path: Path) -> Path:
        check_entry(self.root, self.relative(path), folder=True)
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise write_error(path, error) from None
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
        """Store one finished chunk (an Arrow table, no Python object per run)."""
        import pyarrow.parquet as pq

        name = f"{PARTS_DIR}/{part_name(result.cell, result.blocks)}"
        table = result.table()
        self.write(name, lambda target: pq.write_table(table, target, **PARQUET_OPTIONS))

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

    def collect_runs(
        self, spec: StudySpec, cell_count: int, counts: Mapping[int, int] | None = None
    ) -> RunsFile:
        """Join the parts into runs.parquet and runs.csv (ordered by cell, planner as
        listed, replication) after checking that every run is there exactly once.
        ``counts`` (replications until a precision target): each cell's replication
        count; rows past it (blocks computed ahead) are left out.

        The join streams: one cell × planner slice of one part at a time, so memory does
        not grow with the study (a 10-million-run study is joined in a few hundred MB)."""
        parts = self._parts_by_cell(cell_count)
        collect = collect_columns.is_collect_study(spec)
        columns = [
            "cell",
            *spec.sweep_paths,
            *collect_columns.result_columns(RESULT_COLUMNS, collect),
            *(operations_columns.COLUMNS if spec.operated else ()),
        ]

        def slices() -> Iterator[Any]:
            import pyarrow.compute as pc

            for cell in range(cell_count):
                for label in spec.labels:
                    for piece in _planner_slices(parts.get(cell, []), label, columns):
                        if counts is not None:
                            piece = piece.filter(pc.less(piece.column("replication"), counts[cell]))
                        yield piece

        def write(parquet: Path, csv: Path) -> None:
            expected = cell_count * len(spec.planners) * spec.replications
            if counts is not None:
                expected = len(spec.planners) * sum(counts[c] for c in range(cell_count))
            count = _write_runs(slices(), columns, spec, parquet, csv, counts)
            if count != expected:
                raise RuntimeError(f"{self.parts}: {count} rows, expected {expected}")

        self._write_pair(RUNS_PARQUET, RUNS_CSV, write)
        return RunsFile(self.root / RUNS_PARQUET, spec.labels, spec.sweep_paths)

    def _parts_by_cell(self, cell_count: int) -> dict[int, list[Path]]:
        """The stored parts of each cell, in block order; blocks must not overlap."""
        found: dict[int, list[tuple[int, int, Path]]] = {}
        for name in self.manifest.listed(f"{PARTS_DIR}/"):
            match = _PART_NAME.match(name.removeprefix(f"{PARTS_DIR}/"))
            if match is None:
                continue
            cell, first, last = (int(group) for group in match.groups())
            if cell < cell_count:
                found.setdefault(cell, []).append((first, last, self.root / name))
        ordered: dict[int, list[Path]] = {}
        for cell, entries in found.items():
            entries.sort()
            for (_, last, _), (first, _, path) in itertools.pairwise(entries):
                if first <= last:
                    raise RuntimeError(f"{path}: its blocks overlap another part's")
            ordered[cell] = [path for _, _, path in entries]
        return ordered

    def _write_pair(self, parquet: str, csv: str, write: Callable[[Path, Path], None]) -> None:
        """Write two files with one function (each through a temporary name)."""
        paths = [check_entry(self.root, parquet), check_entry(self.root, csv)]
        temporaries = [path.with_name(temporary_name(path.name)) for path in paths]
        try:
            write(create_temporary(temporaries[0]), create_temporary(temporaries[1]))
            for name, temporary in zip((parquet, csv), temporaries, strict=True):
                self.manifest.record(name, *file_digest(temporary))
            for name, temporary, path in zip((parquet, csv), temporaries, paths, strict=True):
                check_entry(self.root, name)
                os.replace(temporary, path)
        except OSError as error:
            raise write_error(paths[0], error) from None
        finally:
            for temporary in temporaries:
                temporary.unlink(missing_ok=True)

    def read_runs(self) -> pd.DataFrame:
        return pd.read_parquet(self.root / RUNS_PARQUET)

    def runs_file(self, spec: StudySpec) -> RunsFile:
        """The stored runs.parquet, read a cell × planner at a time by the statistics."""
        return RunsFile(self.root / RUNS_PARQUET, spec.labels, spec.sweep_paths)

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


def _planner_slices(parts: list[Path], label: str, columns: list[str]) -> Iterator[Any]:
    """One planner's rows of each part, in block order, with the study's columns."""
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    for path in parts:
        table = pq.read_table(path, columns=columns)
        yield table.filter(pc.equal(table.column("planner"), label))


def _write_runs(
    slices: Iterable[Any],
    columns: list[str],
    spec: StudySpec,
    parquet: Path,
    csv: Path,
    counts: Mapping[int, int] | None = None,
) -> int:
    """Stream ``slices`` (Arrow tables, in order) into runs.parquet and runs.csv, checking
    that each cell × planner holds replications 0 … R − 1 once each, in order."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    writer: Any = None
    schema: Any = None
    count = 0
    expected_next: dict[tuple[int, str], int] = {}
    with csv.open("wb") as text:
        text.write(pd.DataFrame(columns=columns).to_csv(index=False).encode())
        try:
            for piece in slices:
                if piece.num_rows == 0:
                    continue
                if schema is None:
                    schema = pa.schema(
                        [field.with_type(_plain_type(field.type)) for field in piece.schema]
                    )
                    writer = pq.ParquetWriter(parquet, schema, **PARQUET_OPTIONS)
                piece = piece.cast(schema)
                cell = int(piece.column("cell")[0].as_py())
                label = str(piece.column("planner")[0].as_py())
                start = expected_next.get((cell, label), 0)
                replication = piece.column("replication").to_numpy()
                if not np.array_equal(replication, np.arange(start, start + len(replication))):
                    raise RuntimeError(
                        f"runs of cell {cell}, planner {label} are missing or repeated "
                        f"after replication {start}"
                    )
                expected_next[cell, label] = start + len(replication)
                writer.write_table(piece)
                text.write(csv_text(piece))
                count += piece.num_rows
        finally:
            if writer is not None:
                writer.close()
    if writer is None:  # no runs at all: an empty file with the columns
        pd.DataFrame(columns=columns).to_parquet(parquet, index=False)
    for (cell, label), last in expected_next.items():
        wanted = counts[cell] if counts is not None else spec.replications
        if last != wanted:
            raise RuntimeError(f"cell {cell}, planner {label}: {last} runs, expected {wanted}")
    return count


def _plain_type(kind: Any) -> Any:
    """Strings as plain ``string`` (parts written by pandas may hold large_string)."""
    import pyarrow as pa

    if pa.types.is_large_string(kind) or pa.types.is_dictionary(kind):
        return pa.string()
    return kind


def csv_text(table: Any) -> bytes:
    """The rows of ``table`` as pandas' ``to_csv`` writes them (no header), byte for byte,
    formatted by Arrow (ten times faster): floats as Python's ``repr`` (Arrow's shortest
    digits, with Python's notation restored where the two differ), booleans as
    ``True``/``False``. A string that would need quoting falls back to pandas."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv

    text_columns = []
    for column in table.columns:
        kind = column.type
        if pa.types.is_floating(kind):
            text_columns.append(float_text(column.to_numpy()))
        elif pa.types.is_boolean(kind):
            import pyarrow.compute as pc

            text_columns.append(pc.if_else(column, "True", "False"))
        else:
            text_columns.append(column)
    rows = pa.table(text_columns, names=table.column_names)
    sink = pa.BufferOutputStream()
    try:
        pa_csv.write_csv(
            rows, sink, pa_csv.WriteOptions(include_header=False, quoting_style="none")
        )
    except pa.ArrowInvalid:  # a value with a comma, quote or line break: pandas quotes it
        text: str = table.to_pandas().to_csv(index=False, header=False)
        return text.encode()
    return bytes(sink.getvalue().to_pybytes())


def float_text(values: Any) -> Any:
    """Floats as the text Python's ``repr`` gives (and pandas writes; NaN as empty)."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.compute as pc

    values = np.asarray(values, dtype=np.float64)
    bits = values.view(np.int64)  # bit for bit: 0.0 and -0.0 print differently
    if len(values) > 1 and bits[0] == bits[-1] and (bits == bits[0]).all():
        return pa.repeat(float_text(values[:1])[0], len(values))  # one value (a plan's)
    text = pc.cast(pa.array(values), pa.string())
    magnitude = np.abs(values)
    with np.errstate(invalid="ignore"):
        whole = (values == np.floor(values)) & (magnitude < 1e10)
        plain = (magnitude >= 1e-4) & (magnitude < 1e10)
    if whole.any():  # Arrow writes 10.0 as "10", Python "10.0"
        text = pc.if_else(pa.array(whole), pc.binary_join_element_wise(text, ".0", ""), text)
    odd = ~whole & ~plain  # tiny, huge, NaN, inf: notations differ, rare in a study
    if odd.any():
        fixed = text.to_pylist()
        for index in np.flatnonzero(odd):
            number = float(values[index])
            fixed[index] = "" if number != number else repr(number)
        text = pa.array(fixed, type=pa.string())
    return text
