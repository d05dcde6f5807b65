"""Factor distributions: a dimensionless multiplier with mean 1 and a coefficient of variation.

One distribution per noise source (:mod:`dessim.noise`) and per fault that draws a
factor (:mod:`dessim.faults`: a battery's capacity, a repair's duration). Checked when
built, in Python or from a file, by one function (:func:`distribution_problem`).
SciPy (the normal quantile of ``truncnorm``) is imported on the first truncated-normal
draw, not with this module.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from dessim.errors import InputError

Distribution = Literal["fixed", "truncnorm", "lognormal", "uniform", "gamma"]
DISTRIBUTIONS: tuple[str, ...] = ("fixed", "truncnorm", "lognormal", "uniform", "gamma")

#: truncnorm is cut symmetrically at ±TRUNCATION standard deviations around 1,
#: which keeps the mean at exactly 1; the underlying σ is widened so that the
#: truncated factor has exactly the requested cv.
TRUNCATION = 3.0
#: Φ(TRUNCATION), the standard normal CDF, from ``math.erfc`` (bit-identical to
#: ``scipy.special.ndtr(3.0)``, checked by tests/model/test_noise.py).
_PHI_TRUNCATION = 0.5 * math.erfc(-TRUNCATION / math.sqrt(2.0))
_TRUNC_STD = math.sqrt(
    1.0
    - 2.0
    * TRUNCATION
    * math.exp(-0.5 * TRUNCATION**2)
    / math.sqrt(2.0 * math.pi)
    / (2.0 * _PHI_TRUNCATION - 1.0)
)
#: Largest cv for which truncnorm stays positive: 1 - TRUNCATION·σ > 0.
TRUNCNORM_MAX_CV = _TRUNC_STD / TRUNCATION
#: Largest cv for which uniform stays positive: 1 - √3·cv > 0.
UNIFORM_MAX_CV = 1.0 / math.sqrt(3.0)
#: A non-zero cv lies in [MIN_CV, MAX_CV] (docs/formats.md): below, gamma's shape 1/cv²
#: overflows; above, lognormal's draws overflow and no mission time means anything.
MIN_CV = 1e-6
MAX_CV = 10.0
#: ``fixed``'s value lies in [MIN_VALUE, MAX_VALUE].
MIN_VALUE = 1e-6
MAX_VALUE = 1e6

FloatArray = npt.NDArray[np.float64]


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def distribution_problem(dist: object, cv: object, value: object) -> str | None:
    """What is wrong with a factor distribution, or None: the one rule set for files and Python.

    ``cv`` is the coefficient of variation (≥ 0, dimensionless); ``value`` is the
    constant factor of ``fixed`` (> 0) and must stay 1 for the other distributions.
    """
    if not isinstance(dist, str) or dist not in DISTRIBUTIONS:
        close = difflib.get_close_matches(str(dist), DISTRIBUTIONS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        return f"unknown distribution {dist!r} (one of {', '.join(DISTRIBUTIONS)}){hint}"
    for name, number in (("cv", cv), ("value", value)):
        if not _is_number(number):
            return f"{name} must be a number, got {number!r}"
        if isinstance(number, int) and abs(number) > 2**1023:
            return f"{name} must be a finite number, got an integer too large for a float"
        if not math.isfinite(float(number)):  # type: ignore[arg-type]
            return f"{name} must be a finite number, got {number!r}"
    cv_, value_ = float(cv), float(value)  # type: ignore[arg-type]
    if cv_ < 0.0:
        return f"cv must be ≥ 0, got {cv_}"
    if cv_ != 0.0 and not MIN_CV <= cv_ <= MAX_CV:
        return f"cv must be 0 or between {MIN_CV:g} and {MAX_CV:g}, got {cv_}"
    if value_ <= 0.0:
        return f"value must be > 0, got {value_}"
    if not MIN_VALUE <= value_ <= MAX_VALUE:
        return f"value must be between {MIN_VALUE:g} and {MAX_VALUE:g}, got {value_}"
    if dist == "truncnorm" and cv_ >= TRUNCNORM_MAX_CV:
        return f"truncnorm needs cv < {TRUNCNORM_MAX_CV:.3f} to stay positive; use lognormal"
    if dist == "uniform" and cv_ >= UNIFORM_MAX_CV:
        return f"uniform needs cv < {UNIFORM_MAX_CV:.3f} to stay positive"
    if dist == "fixed" and cv_ != 0.0:
        return "dist: fixed takes 'value', not 'cv'"
    if dist != "fixed" and value_ != 1.0:
        return "'value' is only for dist: fixed"
    return None


@dataclass(frozen=True)
class FactorDistribution:
    """One source's factor distribution (mean 1 except ``fixed`` with another value).

    Built in Python it is checked like a noise file's entry: a bad combination
    raises :class:`~dessim.errors.InputError` naming ``FactorDistribution``.
    """

    dist: Distribution = "fixed"
    cv: float = 0.0
    value: float = 1.0  # only for ``fixed``

    def __post_init__(self) -> None:
        problem = distribution_problem(self.dist, self.cv, self.value)
        if problem is not None:
            raise InputError("FactorDistribution", problem)

    @property
    def is_constant(self) -> bool:
        return self.dist == "fixed" or self.cv == 0.0

    def quantile(self, q: float) -> float:
        """The factor below which a fraction ``q`` (0 < q < 1) of the draws fall: what a
        policy may know of the noise model (SciPy is imported for the non-constant ones)."""
        if self.dist == "fixed":
            return self.value
        if self.cv == 0.0:
            return 1.0
        if self.dist == "uniform":
            half = math.sqrt(3.0) * self.cv
            return 1.0 - half + 2.0 * half * q
        from scipy import stats

        if self.dist == "truncnorm":
            from scipy.special import ndtr, ndtri

            sigma = self.cv / _TRUNC_STD
            low = float(ndtr(-TRUNCATION))
            return float(1.0 + sigma * ndtri(low + q * (1.0 - 2.0 * low)))
        if self.dist == "lognormal":
            s2 = math.log1p(self.cv**2)
            return float(stats.lognorm.ppf(q, math.sqrt(s2), scale=math.exp(-0.5 * s2)))
        shape_k = 1.0 / self.cv**2
        return float(stats.gamma.ppf(q, shape_k, scale=1.0 / shape_k))

    def sample(self, rng: np.random.Generator, shape: tuple[int, ...]) -> FloatArray:
        """Draw factors of the given shape (no draw is consumed for a constant)."""
        if self.dist == "fixed":
            return np.full(shape, self.value)
        if self.cv == 0.0:
            return np.ones(shape)
        if self.dist == "truncnorm":
            from scipy.special import ndtr, ndtri

            sigma = self.cv / _TRUNC_STD
            low = float(ndtr(-TRUNCATION))
            u = rng.random(shape)
            return np.asarray(1.0 + sigma * ndtri(low + u * (1.0 - 2.0 * low)), dtype=float)
        if self.dist == "lognormal":
            s2 = math.log1p(self.cv**2)
            return rng.lognormal(mean=-0.5 * s2, sigma=math.sqrt(s2), size=shape)
        if self.dist == "uniform":
            half = math.sqrt(3.0) * self.cv
            return rng.uniform(1.0 - half, 1.0 + half, size=shape)
        shape_k = 1.0 / self.cv**2
        return rng.gamma(shape_k, 1.0 / shape_k, size=shape)
