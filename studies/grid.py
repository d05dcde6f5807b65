"""The study grid: cells of the sweep, blocks of replications and their random streams.

Cells are the cartesian product of the sweep axes (the last axis varies
fastest), or the points of a sampled design (:mod:`studies.design`), numbered
from 0; an instance set (:mod:`studies.instances`) is the first axis,
``instance``, whose value picks the cell's scenario. Each cell's replications are cut into blocks of
:data:`BLOCK_SIZE`, a constant independent of how the work is chunked; block b of
cell c draws its factors (dimensionless multipliers on speeds and τ) from a
generator seeded with ``SeedSequence([seed, c, b])`` as arrays of shape
(BLOCK_SIZE, m), and replication r uses row r % BLOCK_SIZE of block
r // BLOCK_SIZE. Every planner of a cell simulates the same rows (common random
numbers), so planner differences are paired, and the results do not depend on
workers, chunking, executor or interruptions.
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dessim.errors import InputError
from dessim.noise import FactorBlock, NoiseSpec, draw_block, noise_from_mapping
from dessim.scenario import Scenario
from dessim.scenario_file import scenario_from_mapping

if TYPE_CHECKING:
    from studies.spec import Scalar, StudySpec

#: Replications per random block (and the unit of work and of the results store).
BLOCK_SIZE = 256


@dataclass(frozen=True)
class Cell:
    """One point of the sweep, resolved: its scenario, noise and each planner's parameters."""

    index: int
    values: tuple[tuple[str, Scalar], ...]
    scenario: Scenario
    noise: NoiseSpec
    params: tuple[Mapping[str, Any], ...]  # one per planner entry, in study order

    @property
    def label(self) -> str:
        """The cell's name in file names: ``cell000``, ``cell001``, …"""
        return f"cell{self.index:03d}"

    def describe(self) -> str:
        return ", ".join(f"{path}={value}" for path, value in self.values) or "(no sweep)"


def assignments(spec: StudySpec) -> list[tuple[tuple[str, Scalar], ...]]:
    """Every cell's sweep values, in cell order (the last axis varies fastest; a sampled
    design's points in sample order)."""
    if spec.points is not None:
        return list(spec.points)
    axes = [[(axis.path, value) for value in axis.values] for axis in spec.sweep]
    return [tuple(combination) for combination in itertools.product(*axes)]


def _cell_noise(spec: StudySpec, values: tuple[tuple[str, Scalar], ...]) -> NoiseSpec:
    data: dict[str, Any] | None = copy.deepcopy(dict(spec.noise_data)) if spec.noise_data else None
    for path, value in values:
        if path.startswith("noise."):
            _, source_name, field = path.split(".")
            data = data if data is not None else {}
            entry = dict(data.get(source_name) or {})
            entry[field] = value
            data[source_name] = entry
    return noise_from_mapping(data, spec.source, prefix=["noise"])


def _cell_params(
    spec: StudySpec, values: tuple[tuple[str, Scalar], ...]
) -> tuple[Mapping[str, Any], ...]:
    from planners.base import build_params
    from planners.registry import get_planner

    result: list[Mapping[str, Any]] = []
    for entry in spec.planners:
        implementation = get_planner(entry.name)
        known = set(implementation.Params.__dataclass_fields__)
        params = dict(entry.params)
        for path, value in values:
            name = path.removeprefix("params.")
            if path.startswith("params.") and name in known:
                params[name] = value
        build_params(implementation, params, spec.source)  # raises on a bad swept value
        result.append(params)
    return tuple(result)


def resolve_cell(spec: StudySpec, index: int, values: tuple[tuple[str, Scalar], ...]) -> Cell:
    """Build one cell; a value that breaks the scenario, noise or a planner is an InputError."""
    scenario_values = [
        (path, value)
        for path, value in values
        if not path.startswith("params.") and not path.startswith("noise.") and path != "instance"
    ]
    data, origin = spec.scenario_data, spec.scenario_source
    for path, value in values:
        if path == "instance":
            data, origin = spec.instance_data(str(value))
    try:
        scenario = scenario_from_mapping(dict(data), origin, [*spec.overrides, *scenario_values])
        noise = _cell_noise(spec, values)
        params = _cell_params(spec, values)
    except InputError as error:
        where = ", ".join(f"{p}={v}" for p, v in values)
        field = f"{error.field}: " if error.field else ""
        raise InputError(spec.source, f"with {where}: {field}{error.problem}", ["sweep"]) from None
    return Cell(index, values, scenario, noise, params)


def cells(spec: StudySpec) -> list[Cell]:
    """Every cell of the study, resolved and validated."""
    return [resolve_cell(spec, index, values) for index, values in enumerate(assignments(spec))]


def block_count(replications: int) -> int:
    """Blocks needed for ``replications`` (the last one may be used in part)."""
    return -(-replications // BLOCK_SIZE)


def block_rows(replications: int, block: int) -> int:
    """How many rows of block ``block`` are replications of the study."""
    return min(BLOCK_SIZE, replications - block * BLOCK_SIZE)


def block_generator(seed: int, cell: int, block: int) -> np.random.Generator:
    """The random stream of one block: ``SeedSequence([seed, cell, block])``."""
    return np.random.default_rng(np.random.SeedSequence([seed, cell, block]))


def block_factors(
    noise: NoiseSpec, seed: int, cell: int, block: int, task_count: int
) -> FactorBlock:
    """The factors of all BLOCK_SIZE rows of one block (drawn in full even when the study
    uses only part of the last block, so a replication's draws never depend on the count)."""
    return draw_block(noise, block_generator(seed, cell, block), BLOCK_SIZE, task_count)


def chunk_blocks(
    missing: Iterable[tuple[int, int]], blocks_per_chunk: int
) -> list[tuple[int, tuple[int, ...]]]:
    """Group missing (cell, block) pairs into chunks of consecutive blocks of one cell."""
    return list(iter_chunks(sorted(missing), blocks_per_chunk))


def iter_chunks(
    missing: Iterable[tuple[int, int]], blocks_per_chunk: int
) -> Iterator[tuple[int, tuple[int, ...]]]:
    """:func:`chunk_blocks` of (cell, block) pairs that come sorted, one chunk at a time
    (so a study of many blocks never holds them all)."""
    current: list[int] = []
    current_cell = -1
    for cell, block in missing:
        contiguous = cell == current_cell and current and block == current[-1] + 1
        if contiguous and len(current) < blocks_per_chunk:
            current.append(block)
            continue
        if current:
            yield current_cell, tuple(current)
        current_cell, current = cell, [block]
    if current:
        yield current_cell, tuple(current)
