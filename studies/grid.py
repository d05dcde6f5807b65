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

from collections.abc import Iterable, Iterator

import numpy as np

from dessim.noise import FactorBlock, NoiseSpec, draw_block

#: Replications per random block (and the unit of work and of the results store).
BLOCK_SIZE = 256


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
