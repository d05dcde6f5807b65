"""Precision-driven replications: when a cell has run enough replications.

``replications: {until: {metric: makespan, halfwidth: 0.01, relative: true}, min: 200,
max: 100000}`` runs each cell in its seeded blocks of :data:`~studies.grid.BLOCK_SIZE`
replications until the 95 % Student t interval of the mean ``metric`` (s for
makespan, m for carrier distance) of **every** planner of the cell has a
half-width of at most ``halfwidth`` (relative: a fraction of |mean|), or the
cell has run ``max`` replications.

The rule is looked at only at block boundaries, the *check points*
n = 256·j (j ≥ ⌈min / 256⌉, the last one capped at ``max``), and the cell stops
at the first check point where the target holds for every planner. Since a
check point's data are the first n replications of the cell's fixed random
stream, the stopping point is a function of the seed alone: any worker count,
any chunking, and a resume give the same count and the same rows. Extra blocks
computed ahead (the runner asks for several blocks at once, see
:func:`blocks_wanted`) are never used past the stopping point.

Every planner of a cell stops at the same n, so planners keep sharing their
replications (common random numbers) and paired comparisons use all of them.

Bias: stopping when the estimated half-width first falls below the target
favours stopping on a sample whose standard deviation happens to be low, so the
final interval covers the mean somewhat less often than 95 % and the mean is
slightly biased where it correlates with the variance (Chow & Robbins 1965:
the procedure is valid as the target tends to 0). Looking only every 256
replications, after at least ``min``, keeps the number of looks small (a
100,000-replication cap is at most 391 looks) and each look's sample large, so
the variance estimate at a look is already good and the effect is small; the
report gives each cell's n and half-width so it can be judged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.special import stdtrit

from studies.grid import BLOCK_SIZE, block_count

CONFIDENCE = 0.95
#: The metrics a precision target may name (columns of runs).
METRICS: tuple[str, ...] = ("makespan", "carrier_distance")


@dataclass(frozen=True)
class Precision:
    """A precision target: the 95 % half-width of the mean ``metric`` (absolute, in the
    metric's unit, or ``relative`` to |mean|), between ``minimum`` and ``maximum``
    replications per cell."""

    metric: str
    halfwidth: float
    relative: bool
    minimum: int
    maximum: int

    def target(self, mean: float) -> float:
        """The half-width to reach for a sample of this mean."""
        return self.halfwidth * abs(mean) if self.relative else self.halfwidth


@dataclass(frozen=True)
class Moments:
    """Count, mean and sum of squared deviations of a sample (combined exactly)."""

    count: int
    mean: float
    m2: float

    @classmethod
    def of(cls, values: npt.ArrayLike) -> Moments:
        data = np.asarray(values, dtype=float)
        if data.size == 0:
            return cls(0, 0.0, 0.0)
        mean = float(data.mean())
        return cls(int(data.size), mean, float(((data - mean) ** 2).sum()))

    def __add__(self, other: Moments) -> Moments:
        """The moments of both samples together (Chan, Golub & LeVeque's update)."""
        if other.count == 0:
            return self
        if self.count == 0:
            return other
        count = self.count + other.count
        delta = other.mean - self.mean
        mean = self.mean + delta * other.count / count
        m2 = self.m2 + other.m2 + delta * delta * self.count * other.count / count
        return Moments(count, mean, m2)

    @property
    def std(self) -> float:
        return math.sqrt(self.m2 / (self.count - 1)) if self.count > 1 else math.nan

    def halfwidth(self) -> float:
        """The half-width of the 95 % Student t interval of the mean."""
        if self.count < 2:
            return math.inf
        quantile = float(stdtrit(self.count - 1, 0.5 + CONFIDENCE / 2.0))
        return quantile * self.std / math.sqrt(self.count)


def check_points(precision: Precision) -> list[int]:
    """The replication counts at which the rule is looked at, in order."""
    first = max(1, -(-precision.minimum // BLOCK_SIZE))
    last = block_count(precision.maximum)
    return [min(precision.maximum, j * BLOCK_SIZE) for j in range(first, last + 1)]


def met(moments: Moments, precision: Precision) -> bool:
    """Whether one planner's sample meets the target."""
    return moments.halfwidth() <= precision.target(moments.mean)


def stopping_point(blocks: Sequence[Sequence[Moments]], precision: Precision) -> int | None:
    """Where a cell stops, given ``blocks[b][p]``: the moments of planner p over the rows
    of block b the study uses (blocks 0, 1, … consecutive, rows below ``maximum``).
    None when the blocks given do not reach a decision yet."""
    if not blocks:
        return None
    planners = len(blocks[0])
    totals = [Moments(0, 0.0, 0.0)] * planners
    used = 0
    for n in check_points(precision):
        needed = block_count(n)
        if needed > len(blocks):
            return None
        for block in range(used, needed):
            totals = [total + part for total, part in zip(totals, blocks[block], strict=True)]
        used = needed
        if n == precision.maximum or all(met(total, precision) for total in totals):
            return n
    return precision.maximum  # not reached: the last check point is the maximum


def blocks_wanted(blocks: Sequence[Sequence[Moments]], precision: Precision) -> int:
    """How many blocks a cell still undecided should have in all after the next round: the
    blocks of the first check point, then the blocks the current standard deviation says
    the target needs (n ≈ (t·s / target)²), at least one more and at most twice as many
    as it has, never past ``maximum``. A function of the data only, so every run asks for
    the same blocks."""
    have = len(blocks)
    cap = block_count(precision.maximum)
    first = block_count(check_points(precision)[0])
    if have < first:
        return first
    totals = [Moments(0, 0.0, 0.0)] * len(blocks[0])
    for block in blocks:
        totals = [total + part for total, part in zip(totals, block, strict=True)]
    needed = 0.0
    for total in totals:
        target = precision.target(total.mean)
        quantile = float(stdtrit(max(total.count - 1, 1), 0.5 + CONFIDENCE / 2.0))
        if target <= 0.0 or not math.isfinite(total.std):
            needed = math.inf
            break
        needed = max(needed, (quantile * total.std / target) ** 2)
    estimate = cap if not math.isfinite(needed) else math.ceil(needed / BLOCK_SIZE)
    return min(cap, max(have + 1, min(estimate, 2 * have)))
