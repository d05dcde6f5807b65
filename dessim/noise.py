"""Stochastic speeds and unload times: multiplicative factors with mean 1.

A noise specification names, for each of four sources, a distribution of a
dimensionless factor with mean 1 and a coefficient of variation (cv):
``carrier_speed`` multiplies v_C^max on each carrier leg (and on the return leg
of ``carrier.return_to_start``), ``uav_speed`` multiplies v_R on each flight,
``unload_time`` multiplies τ on each unload and ``service_time`` multiplies a
collect mission's service time of each task. A run's factors are drawn up front
from a ``numpy.random.Generator`` alone, as arrays indexed by leg, by task (its
flight, its service) and by unload, in the order legs, flights, unloads, services,
return leg, legs m … 2m − 1 (a collect plan may have up to 2m stops; the sources
added later are drawn last, so the earlier draws of a seed never change), so every
planner sees
the same numbers for the same seed (common random numbers) and the SimPy model
and the batch engine can consume exactly the same draws.

A :class:`FactorDistribution` is checked when it is built, in Python or from a
file, by one function (:func:`distribution_problem`): an unknown distribution, a
negative, non-finite or out-of-range cv (non-zero cvs lie in [1e-6, 10]), or a
cv that would let a factor reach zero raise
:class:`~dessim.errors.InputError`. SciPy (the normal quantile of ``truncnorm``)
is imported on the first truncated-normal draw, not with this module.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from dessim.boundary import load_yaml_mapping, validate_model
from dessim.distributions import (
    _PHI_TRUNCATION,
    _TRUNC_STD,
    DISTRIBUTIONS,
    MAX_CV,
    MAX_VALUE,
    MIN_CV,
    MIN_VALUE,
    TRUNCATION,
    TRUNCNORM_MAX_CV,
    UNIFORM_MAX_CV,
    Distribution,
    FactorDistribution,
    FloatArray,
    distribution_problem,
)
from dessim.errors import InputError
from dessim.faults import (
    NO_FAULTS,
    FaultBlock,
    FaultDraws,
    FaultSpec,
    draw_faults,
    faults_from_mapping,
)

__all__ = [
    "DISTRIBUTIONS",
    "MAX_CV",
    "MAX_VALUE",
    "MIN_CV",
    "MIN_VALUE",
    "NO_NOISE",
    "SOURCES",
    "TRUNCATION",
    "TRUNCNORM_MAX_CV",
    "UNIFORM_MAX_CV",
    "_PHI_TRUNCATION",
    "_TRUNC_STD",
    "Distribution",
    "FactorBlock",
    "FactorDistribution",
    "Factors",
    "FaultSpec",
    "FloatArray",
    "NoiseSpec",
    "distribution_problem",
    "draw_block",
    "draw_factors",
    "load_noise",
    "noise_from_mapping",
]

SOURCES: tuple[str, ...] = ("carrier_speed", "uav_speed", "unload_time", "service_time")
#: Sources a noise specification always writes out; the later ones only when not fixed at 1.
_FIRST_SOURCES = ("carrier_speed", "uav_speed", "unload_time")


@dataclass(frozen=True)
class NoiseSpec:
    """Factor distributions for the four noise sources; the default is no noise.

    ``NoiseSpec(uav_speed=FactorDistribution("lognormal", 0.1))`` in Python, or
    :meth:`from_dict` with a noise file's mapping.
    """

    carrier_speed: FactorDistribution = field(default_factory=FactorDistribution)
    uav_speed: FactorDistribution = field(default_factory=FactorDistribution)
    unload_time: FactorDistribution = field(default_factory=FactorDistribution)
    service_time: FactorDistribution = field(default_factory=FactorDistribution)
    #: The ``faults:`` section (:mod:`dessim.faults`); all off by default.
    faults: FaultSpec = NO_FAULTS

    def __post_init__(self) -> None:
        if not isinstance(self.faults, FaultSpec):
            raise InputError(
                "NoiseSpec",
                f"must be a FaultSpec, got {type(self.faults).__name__}",
                ["faults"],
            )
        for name in SOURCES:
            if not isinstance(getattr(self, name), FactorDistribution):
                raise InputError(
                    "NoiseSpec",
                    f"must be a FactorDistribution, got {type(getattr(self, name)).__name__}",
                    [name],
                )

    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> NoiseSpec:
        """A noise specification from a noise file's mapping, validated like the file."""
        return noise_from_mapping(data, "NoiseSpec")

    @property
    def is_deterministic(self) -> bool:
        """No factor varies and no fault can happen."""
        return all(getattr(self, name).is_constant for name in SOURCES) and not self.faults.active

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name in SOURCES:
            d: FactorDistribution = getattr(self, name)
            if name not in _FIRST_SOURCES and d == FactorDistribution():
                continue
            entry: dict[str, Any] = {"dist": d.dist}
            if d.dist == "fixed":
                entry["value"] = d.value
            else:
                entry["cv"] = d.cv
            out[name] = entry
        if self.faults.active:
            out["faults"] = self.faults.to_dict()
        return out


NO_NOISE = NoiseSpec()


@dataclass(frozen=True)
class Factors:
    """One replication's factors: ``leg[i]`` for carrier leg i, ``flight[q]`` for task q's
    flight, ``unload[j]`` for the j-th unload (per stop or per UAV), ``service[q]`` for
    task q's service (collect missions). Length m each. ``return_leg`` scales v_C^max on
    the drive back to the start (``carrier.return_to_start``). ``service`` None means
    all ones (a caller that builds factors for a deploy mission need not give it).
    ``extra_leg[k]`` scales leg m + k of a collect plan with more stops than tasks."""

    leg: FloatArray
    flight: FloatArray
    unload: FloatArray
    service: FloatArray | None = None
    return_leg: float = 1.0
    extra_leg: FloatArray | None = None
    #: Draws ``extra_leg`` on first use when it was not given (a row of a drawn block).
    lazy_extra_leg: Callable[[], FloatArray] | None = field(default=None, repr=False, compare=False)
    #: The replication's faults (:mod:`dessim.faults`); None when every fault is off.
    faults: FaultDraws | None = None

    @staticmethod
    def ones(task_count: int) -> Factors:
        one = np.ones(task_count)
        return Factors(one, one, one, one, 1.0, one)

    def leg_factor(self, index: int) -> float:
        """The v_max factor of leg ``index``, past ``len(leg)`` from ``extra_leg``."""
        count = len(self.leg)
        if index < count:
            return float(self.leg[index])
        extra = self.extra_leg
        if extra is None and self.lazy_extra_leg is not None:
            extra = self.lazy_extra_leg()
        if extra is None or index - count >= len(extra):
            raise ValueError(f"no speed factor was drawn for carrier leg {index}")
        return float(extra[index - count])

    def service_factor(self, task: int) -> float:
        """The service-time factor of ``task`` (1 when none was drawn)."""
        return 1.0 if self.service is None else float(self.service[task])


@dataclass(frozen=True)
class FactorBlock:
    """A block of replications' factors: arrays of shape (replications, m), and
    ``return_leg`` of shape (replications,). ``service`` None means all ones."""

    leg: FloatArray
    flight: FloatArray
    unload: FloatArray
    service: FloatArray | None = None
    return_leg: FloatArray | None = None
    extra_leg: FloatArray | None = None
    #: Draws ``extra_leg`` on first use (:func:`draw_block` defers it: only a collect
    #: plan with more stops than tasks needs those factors).
    lazy_extra_leg: Callable[[], FloatArray] | None = field(default=None, repr=False, compare=False)
    #: The block's faults; None when every fault is off.
    faults: FaultBlock | None = None

    @property
    def replications(self) -> int:
        return int(self.leg.shape[0])

    def service_array(self, task_count: int) -> FloatArray:
        """The (B, m) service factors (ones when none were drawn)."""
        if self.service is None:
            return np.ones((self.replications, task_count))
        return np.asarray(self.service[:, :task_count])

    def return_leg_array(self) -> FloatArray:
        """The (B,) return-leg speed factors (ones when none were drawn)."""
        if self.return_leg is None:
            return np.ones(self.replications)
        return np.asarray(self.return_leg)

    def extra_leg_array(self) -> FloatArray | None:
        """The (B, m) factors of legs m … 2m − 1, drawn now if they were deferred."""
        if self.extra_leg is None and self.lazy_extra_leg is not None:
            return self.lazy_extra_leg()
        return self.extra_leg

    def leg_column(self, index: int) -> FloatArray:
        """The (B,) v_max factors of leg ``index``, past m from ``extra_leg``."""
        count = self.leg.shape[1]
        if index < count:
            return np.asarray(self.leg[:, index])
        extra = self.extra_leg_array()
        if extra is None or index - count >= extra.shape[1]:
            raise ValueError(f"no speed factor was drawn for carrier leg {index}")
        return np.asarray(extra[:, index - count])

    def row(self, index: int) -> Factors:
        return Factors(
            self.leg[index],
            self.flight[index],
            self.unload[index],
            None if self.service is None else self.service[index],
            1.0 if self.return_leg is None else float(self.return_leg[index]),
            None if self.extra_leg is None else self.extra_leg[index],
            _row_of(self.lazy_extra_leg, index) if self.extra_leg is None else None,
            None if self.faults is None else self.faults.row(index),
        )

    def rows(self, start: int, stop: int) -> FactorBlock:
        return FactorBlock(
            self.leg[start:stop],
            self.flight[start:stop],
            self.unload[start:stop],
            None if self.service is None else self.service[start:stop],
            None if self.return_leg is None else self.return_leg[start:stop],
            None if self.extra_leg is None else self.extra_leg[start:stop],
            _rows_of(self.lazy_extra_leg, start, stop) if self.extra_leg is None else None,
            None if self.faults is None else self.faults.rows(start, stop),
        )


def _row_of(draw: Callable[[], FloatArray] | None, index: int) -> Callable[[], FloatArray] | None:
    return None if draw is None else (lambda: draw()[index])


def _rows_of(
    draw: Callable[[], FloatArray] | None, start: int, stop: int
) -> Callable[[], FloatArray] | None:
    return None if draw is None else (lambda: draw()[start:stop])


class _DeferredDraw:
    """Factors drawn on first use from a generator's state as it was when deferred, so they
    are the numbers an eager draw at that point would have given (then cached)."""

    def __init__(
        self, distribution: FactorDistribution, rng: np.random.Generator, shape: tuple[int, ...]
    ) -> None:
        self.distribution, self.shape = distribution, shape
        self.bit_generator = type(rng.bit_generator)
        self.state = rng.bit_generator.state
        self.value: FloatArray | None = None

    def __call__(self) -> FloatArray:
        if self.value is None:
            bits = self.bit_generator()
            bits.state = self.state
            self.value = self.distribution.sample(np.random.Generator(bits), self.shape)
        return self.value


def draw_block(
    noise: NoiseSpec, rng: np.random.Generator, replications: int, task_count: int
) -> FactorBlock:
    """Draw a block of factors, always in the order legs, flights, unloads, services,
    return legs.

    m legs, m flights and m unloads per replication cover every plan of m tasks
    (a plan has at most m stops and at most m unloads), so planners with
    different stop counts still share the draws of each leg, task and unload. The
    service factors (m) and the return leg's speed factor (one) come last, so that
    the draws of the first three sources are those of a generator that stops there;
    the v_max factors of legs m … 2m − 1 (collect plans only) are drawn last of all.
    The faults come from a stream jumped ahead of ``rng`` (:func:`dessim.faults.draw_faults`),
    which leaves every draw above as it was.
    """
    shape = (replications, task_count)
    faults = draw_faults(noise.faults, rng, replications, task_count)
    return FactorBlock(
        leg=noise.carrier_speed.sample(rng, shape),
        flight=noise.uav_speed.sample(rng, shape),
        unload=noise.unload_time.sample(rng, shape),
        service=noise.service_time.sample(rng, shape),
        return_leg=noise.carrier_speed.sample(rng, (replications,)),
        lazy_extra_leg=(
            None
            if noise.carrier_speed.is_constant
            else _DeferredDraw(noise.carrier_speed, rng, shape)
        ),
        extra_leg=noise.carrier_speed.sample(rng, shape)
        if noise.carrier_speed.is_constant
        else None,
        faults=faults,
    )


def draw_factors(noise: NoiseSpec, rng: np.random.Generator, task_count: int) -> Factors:
    """One replication's factors (a block of one)."""
    return draw_block(noise, rng, 1, task_count).row(0)


class _DistributionModel(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)
    dist: str
    cv: float = Field(default=0.0, ge=0.0)
    value: float = Field(default=1.0, gt=0.0)

    @field_validator("dist")
    @classmethod
    def _known(cls, dist: str) -> str:
        problem = distribution_problem(dist, 0.0, 1.0)
        if problem is not None:
            raise ValueError(problem)
        return dist

    @model_validator(mode="after")
    def _check(self) -> _DistributionModel:
        # A file must not even name the key the distribution does not take.
        if self.dist != "fixed" and "value" in self.model_fields_set:
            raise ValueError("'value' is only for dist: fixed")
        if self.dist == "fixed" and "cv" in self.model_fields_set:
            raise ValueError("dist: fixed takes 'value', not 'cv'")
        problem = distribution_problem(self.dist, self.cv, self.value)
        if problem is not None:
            raise ValueError(problem)
        return self


class NoiseModel(BaseModel):
    """The noise file: any of the four sources, each ``{dist: NAME, cv: C}``."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)
    carrier_speed: _DistributionModel | None = None
    uav_speed: _DistributionModel | None = None
    unload_time: _DistributionModel | None = None
    service_time: _DistributionModel | None = None

    def to_spec(self) -> NoiseSpec:
        def convert(model: _DistributionModel | None) -> FactorDistribution:
            if model is None:
                return FactorDistribution()
            return FactorDistribution(model.dist, model.cv, model.value)  # type: ignore[arg-type]

        return NoiseSpec(
            convert(self.carrier_speed),
            convert(self.uav_speed),
            convert(self.unload_time),
            convert(self.service_time),
        )


def noise_from_mapping(
    data: Mapping[str, Any] | None, source: str, prefix: Sequence[str | int] = ()
) -> NoiseSpec:
    """Validate a noise mapping (a noise file's content, or a study's ``noise:`` key)."""
    if data is None:
        return NO_NOISE
    if not isinstance(data, Mapping):
        raise InputError(source, "must be a mapping of noise sources to distributions", prefix)
    sources = {key: value for key, value in data.items() if key != "faults"}
    spec = validate_model(NoiseModel, sources, source, prefix).to_spec()
    if "faults" not in data:
        return spec
    return dataclasses.replace(spec, faults=faults_from_mapping(data["faults"], source, prefix))


def load_noise(path: str | Path) -> NoiseSpec:
    """Read a noise YAML file."""
    path = Path(path)
    return noise_from_mapping(load_yaml_mapping(path), str(path))
