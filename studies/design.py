"""Designs of a study: which points of the parameter space become cells.

A study's ``sweep`` names parameters (dotted paths, as in docs/studies.md); its
``design`` says how their values are combined into cells:

- ``grid`` (the default): the cartesian product of the listed values (the last
  axis varies fastest). A range ``{low, high}`` needs ``count`` and gives
  ``count`` evenly spaced values (geometrically spaced with ``log: true``).
- ``sobol``: ``samples`` points of a scrambled Sobol' sequence
  (``scipy.stats.qmc.Sobol``, LMS + digital shift scrambling), one dimension per
  axis; ``samples`` a power of two keeps the sequence's balance properties
  (other counts take the first ``samples`` points of the sequence).
- ``lhs``: ``samples`` points of a Latin hypercube (``scipy.stats.qmc.LatinHypercube``):
  every axis is cut into ``samples`` equal strata and each stratum is used once.

Each unit coordinate u ∈ [0, 1) becomes a value of its axis: a range maps to
``low + u·(high − low)`` (on a log scale ``exp(log low + u·(log high − log low))``);
a list of choices ``{choices: [...]}`` (or a plain list) maps to choice
``floor(u·k)`` of its k choices. Values keep the units of the path they set
(metres for ``uav.range``, m/s for speeds, dimensionless cvs). The design's
own ``seed`` (independent of the replications' seed) drives the scrambling,
so the same file always gives the same cells.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

#: A value a design axis can take (numbers or strings).
Value = bool | int | float | str

DesignKind = Literal["grid", "sobol", "lhs"]
DESIGN_KINDS: tuple[str, ...] = ("grid", "sobol", "lhs")


@dataclass(frozen=True)
class Range:
    """A continuous axis between ``low`` and ``high`` (on a log scale with ``log``); a grid
    design takes ``count`` evenly spaced values from it (both ends included)."""

    low: float
    high: float
    log: bool = False
    count: int | None = None

    def at(self, unit: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The values at unit coordinates in [0, 1] (clipped into [low, high])."""
        if self.log:
            exponent = math.log(self.low) + unit * (math.log(self.high) - math.log(self.low))
            # math.exp, not numpy.exp: NumPy's loop is chosen for the CPU (AVX-512 or not)
            # and its last digits differ between them
            flat = [math.exp(v) for v in np.asarray(exponent, dtype=float).ravel().tolist()]
            values = np.array(flat).reshape(np.shape(exponent))
        else:
            values = self.low + unit * (self.high - self.low)
        return np.asarray(np.clip(values, self.low, self.high), dtype=float)

    def grid_values(self) -> tuple[float, ...]:
        """``count`` values from low to high (evenly spaced, or geometrically with ``log``)."""
        count = self.count or 2
        if count == 1:
            return (float(self.low),)
        unit = np.linspace(0.0, 1.0, count)
        values = self.at(unit)
        values[0], values[-1] = self.low, self.high
        return tuple(float(v) for v in values)


@dataclass(frozen=True)
class Design:
    """How the axes combine into cells: ``kind``, and for sampled designs ``samples`` and
    the design's ``seed``."""

    kind: DesignKind = "grid"
    samples: int | None = None
    seed: int = 0

    @property
    def sampled(self) -> bool:
        return self.kind != "grid"


#: The default design: the cartesian product of the sweep's values.
GRID = Design()


def unit_sample(design: Design, dimensions: int) -> npt.NDArray[np.float64]:
    """``design.samples`` points in [0, 1)^dimensions, reproducible from ``design.seed``."""
    from scipy.stats import qmc

    if design.samples is None or not design.sampled:
        raise ValueError("a grid design has no unit sample")
    if dimensions == 0:
        return np.zeros((design.samples, 0))
    rng = np.random.default_rng(design.seed)
    engine: qmc.QMCEngine
    if design.kind == "sobol":
        engine = qmc.Sobol(dimensions, scramble=True, rng=rng)
        exponent = round(math.log2(design.samples))
        if 2**exponent == design.samples:
            return np.asarray(engine.random_base2(exponent), dtype=float)
        with warnings.catch_warnings():  # "balance properties": documented above
            warnings.simplefilter("ignore", UserWarning)
            return np.asarray(engine.random(design.samples), dtype=float)
    engine = qmc.LatinHypercube(dimensions, rng=rng)
    return np.asarray(engine.random(design.samples), dtype=float)


def axis_values(axis: Range | Sequence[Value], unit: npt.NDArray[np.float64]) -> list[Value]:
    """The values of one axis at the unit coordinates ``unit`` (one per point)."""
    if isinstance(axis, Range):
        return [float(v) for v in axis.at(unit)]
    choices = list(axis)
    index = np.minimum((unit * len(choices)).astype(np.int64), len(choices) - 1)
    return [choices[int(i)] for i in index]


def sample_points(
    design: Design, axes: Sequence[tuple[str, Range | Sequence[Value]]]
) -> list[tuple[tuple[str, Value], ...]]:
    """Every point of a sampled design as ((path, value), …) in axis order, point by point."""
    unit = unit_sample(design, len(axes))
    columns = [axis_values(axis, unit[:, k]) for k, (_, axis) in enumerate(axes)]
    paths = [path for path, _ in axes]
    return [
        tuple(zip(paths, (column[i] for column in columns), strict=True))
        for i in range(unit.shape[0])
    ]
