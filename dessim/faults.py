"""Faults: launch failures, UAVs lost in flight, carrier breakdowns, weak batteries.

A noise file's ``faults:`` section (docs/formats.md) names up to four fault types:

- ``launch_failure: p`` (probability, 0 ≤ p ≤ 1): a launch fails; the UAV stays aboard
  and is unusable, its task is not served by it.
- ``uav_failure: {rate: λ}`` (per second of flight, λ ≥ 0): an exponential hazard; a UAV
  whose failure time comes before the end of its flight is lost where it is then.
- ``carrier_breakdown: {rate: λ, repair: {dist, mean, cv}}`` (λ per second of driving):
  the carrier stops where it is for the repair time (seconds, ``mean`` × a factor of
  mean 1 with the given distribution), then drives on.
- ``battery_capacity: {dist, cv}`` (a factor of mean 1 per UAV): the UAV's range (a
  ``distance`` battery) or endurance (an ``endurance`` battery) is scaled by it.

All fault draws of a replication come from the replication's own generator, but from a
stream *jumped ahead* of it (``bit_generator.jumped()``), so that no existing draw of a
seed changes and the factors drawn lazily after them (``extra_leg``) never overlap the
faults. The draws of a planned UAV are indexed by its task (common random numbers:
every planner and policy sees the same fault for the same task); the carrier's
breakdowns are a Poisson process over its cumulative driving time, and spare UAVs draw
their faults in the order they are launched, both from a per-replication generator
seeded by one drawn integer (:meth:`FaultDraws.stream`). Times are seconds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dessim.distributions import FactorDistribution, FloatArray, distribution_problem
from dessim.errors import InputError

#: The fault types of a ``faults:`` section, in the order of its columns.
FAULT_TYPES: tuple[str, ...] = (
    "launch_failure",
    "uav_failure",
    "carrier_breakdown",
    "battery_capacity",
)


@dataclass(frozen=True)
class RepairTime:
    """A carrier repair's duration: ``mean`` seconds times a factor of ``distribution``."""

    mean: float
    distribution: FactorDistribution = field(default_factory=FactorDistribution)

    def sample(self, rng: np.random.Generator) -> float:
        return self.mean * float(self.distribution.sample(rng, (1,))[0])


@dataclass(frozen=True)
class FaultSpec:
    """The fault model; the default has every fault off."""

    launch_failure: float = 0.0
    uav_failure: float = 0.0
    carrier_breakdown: float = 0.0
    repair: RepairTime | None = None
    battery_capacity: FactorDistribution = field(default_factory=FactorDistribution)

    def __post_init__(self) -> None:
        problem = _spec_problem(self)
        if problem is not None:
            raise InputError("FaultSpec", problem[1], problem[0])

    @property
    def active(self) -> bool:
        """Whether any fault can happen (an inactive spec draws nothing)."""
        return (
            self.launch_failure > 0.0
            or self.uav_failure > 0.0
            or self.carrier_breakdown > 0.0
            or self.battery_capacity != FactorDistribution()
        )

    def to_dict(self) -> dict[str, Any]:
        """The ``faults:`` section of a noise file (only the faults that are on)."""
        out: dict[str, Any] = {}
        if self.launch_failure > 0.0:
            out["launch_failure"] = self.launch_failure
        if self.uav_failure > 0.0:
            out["uav_failure"] = {"rate": self.uav_failure}
        if self.carrier_breakdown > 0.0 and self.repair is not None:
            repair: dict[str, Any] = {
                "mean": self.repair.mean,
                "dist": self.repair.distribution.dist,
            }
            if self.repair.distribution.dist != "fixed":
                repair["cv"] = self.repair.distribution.cv
            out["carrier_breakdown"] = {"rate": self.carrier_breakdown, "repair": repair}
        if self.battery_capacity != FactorDistribution():
            d = self.battery_capacity
            out["battery_capacity"] = (
                {"dist": d.dist, "value": d.value}
                if d.dist == "fixed"
                else {"dist": d.dist, "cv": d.cv}
            )
        return out


def _spec_problem(spec: FaultSpec) -> tuple[list[str], str] | None:
    for name in ("launch_failure", "uav_failure", "carrier_breakdown"):
        value = getattr(spec, name)
        if not _is_number(value) or not math.isfinite(float(value)):
            return [name], f"must be a finite number, got {value!r}"
    if spec.launch_failure < 0.0 or spec.launch_failure > 1.0:
        return ["launch_failure"], f"p must lie in [0, 1], got {spec.launch_failure}"
    if spec.uav_failure < 0.0:
        return ["uav_failure", "rate"], f"rate must be ≥ 0 per second, got {spec.uav_failure}"
    if spec.carrier_breakdown < 0.0:
        return (
            ["carrier_breakdown", "rate"],
            f"rate must be ≥ 0 per second, got {spec.carrier_breakdown}",
        )
    if spec.carrier_breakdown > 0.0 and spec.repair is None:
        return ["carrier_breakdown", "repair"], "a breakdown needs a repair distribution"
    if spec.repair is not None and not (
        spec.repair.mean >= 0.0 and math.isfinite(spec.repair.mean)
    ):
        return ["carrier_breakdown", "repair", "mean"], (
            f"mean must be a finite number of seconds ≥ 0, got {spec.repair.mean}"
        )
    return None


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


NO_FAULTS = FaultSpec()


def _number(value: Any, source: str, path: Sequence[str | int]) -> float:
    if not _is_number(value):
        raise InputError(source, f"must be a number, got {value!r}", path)
    number = float(value)
    if not math.isfinite(number):
        raise InputError(source, f"must be a finite number, got {value!r}", path)
    return number


def _mapping(
    value: Any, source: str, path: Sequence[str | int], keys: Sequence[str]
) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise InputError(source, f"must be a mapping with {', '.join(keys)}, got {value!r}", path)
    for key in value:
        if key not in keys:
            raise InputError(
                source, f"unknown key {key!r} (one of {', '.join(keys)})", [*path, key]
            )
    return value


def _distribution(
    value: Any, source: str, path: Sequence[str | int], extra: Sequence[str] = ()
) -> FactorDistribution:
    data = _mapping(value, source, path, ("dist", "cv", "value", *extra))
    if "dist" not in data:
        raise InputError(source, "a distribution needs 'dist'", path)
    dist, cv, fixed = data["dist"], data.get("cv", 0.0), data.get("value", 1.0)
    problem = distribution_problem(dist, cv, fixed)
    if problem is not None:
        raise InputError(source, problem, path)
    return FactorDistribution(dist, float(cv), float(fixed))


def faults_from_mapping(data: Any, source: str, prefix: Sequence[str | int] = ()) -> FaultSpec:
    """Validate a ``faults:`` section; a bad field raises an InputError naming it."""
    if data is None:
        return NO_FAULTS
    base = [*prefix, "faults"]
    faults = _mapping(data, source, base, FAULT_TYPES)
    launch = 0.0
    if "launch_failure" in faults:
        value = faults["launch_failure"]
        path = [*base, "launch_failure"]
        if isinstance(value, Mapping):
            value = _mapping(value, source, path, ("p",)).get("p")
            path = [*path, "p"]
        launch = _number(value, source, path)
        if not 0.0 <= launch <= 1.0:
            raise InputError(source, f"p must lie in [0, 1], got {launch:g}", path)
    rates = {}
    for name in ("uav_failure", "carrier_breakdown"):
        rates[name] = 0.0
        if name not in faults:
            continue
        keys = ("rate",) if name == "uav_failure" else ("rate", "repair")
        entry = _mapping(faults[name], source, [*base, name], keys)
        if "rate" not in entry:
            raise InputError(source, "needs a rate (per second)", [*base, name, "rate"])
        rate = _number(entry["rate"], source, [*base, name, "rate"])
        if rate < 0.0:
            raise InputError(
                source, f"rate must be ≥ 0 per second, got {rate:g}", [*base, name, "rate"]
            )
        rates[name] = rate
    repair = None
    if "carrier_breakdown" in faults:
        entry = faults["carrier_breakdown"]
        path = [*base, "carrier_breakdown", "repair"]
        if "repair" not in entry or entry["repair"] is None:
            raise InputError(source, "a breakdown needs a repair distribution", path)
        repair_data = _mapping(entry["repair"], source, path, ("dist", "cv", "value", "mean"))
        if "mean" not in repair_data:
            raise InputError(source, "a repair needs its mean (seconds)", [*path, "mean"])
        mean = _number(repair_data["mean"], source, [*path, "mean"])
        if mean < 0.0:
            raise InputError(source, f"mean must be ≥ 0 s, got {mean:g}", [*path, "mean"])
        distribution = _distribution(
            {k: v for k, v in repair_data.items() if k != "mean"}, source, path
        )
        repair = RepairTime(mean, distribution)
    capacity = FactorDistribution()
    if "battery_capacity" in faults:
        capacity = _distribution(faults["battery_capacity"], source, [*base, "battery_capacity"])
    return FaultSpec(launch, rates["uav_failure"], rates["carrier_breakdown"], repair, capacity)


@dataclass(frozen=True)
class FaultDraws:
    """One replication's faults. Per task (the planned UAV flying to it): ``launch_u``,
    a uniform number compared with p; ``failure_after``, the flight seconds until the
    UAV fails (inf without the fault); ``capacity``, its battery factor. ``seed`` seeds
    the replication's stream of breakdowns and spare-UAV faults (:meth:`stream`)."""

    spec: FaultSpec
    launch_u: FloatArray
    failure_after: FloatArray
    capacity: FloatArray
    seed: int

    def launch_fails(self, task: int) -> bool:
        return bool(self.launch_u[task] < self.spec.launch_failure)

    def stream(self) -> FaultStream:
        return FaultStream(self.spec, np.random.default_rng(self.seed))


class FaultStream:
    """The faults a run draws as it goes: the carrier's breakdowns (driving seconds until
    the next, exponential with rate λ, and each repair's duration) and the faults of each
    spare UAV in launch order. One generator per replication, separate from the run's
    pre-drawn arrays, so every policy of a replication meets the same breakdowns at the
    same cumulative driving time."""

    def __init__(self, spec: FaultSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        # Two seeds, drawn at once in this order; each generator is built when first used.
        self._seeds = (int(rng.integers(2**63)), int(rng.integers(2**63)))
        self._generators: list[np.random.Generator | None] = [None, None]

    def _generator(self, which: int) -> np.random.Generator:
        generator = self._generators[which]
        if generator is None:
            generator = self._generators[which] = np.random.default_rng(self._seeds[which])
        return generator

    @property
    def _breakdowns(self) -> np.random.Generator:
        return self._generator(0)

    @property
    def _spares(self) -> np.random.Generator:
        return self._generator(1)

    def next_breakdown(self) -> tuple[float, float]:
        """(driving seconds from the previous breakdown to the next, repair seconds)."""
        rate = self.spec.carrier_breakdown
        if rate <= 0.0 or self.spec.repair is None:
            return math.inf, 0.0
        gap = float(self._breakdowns.exponential(1.0 / rate))
        return gap, self.spec.repair.sample(self._breakdowns)

    def spare(self) -> tuple[bool, float, float]:
        """A spare UAV's (launch fails, flight seconds until it fails, battery factor)."""
        spec = self.spec
        u = float(self._spares.random())
        after = (
            float(self._spares.exponential(1.0 / spec.uav_failure))
            if spec.uav_failure > 0.0
            else math.inf
        )
        capacity = float(spec.battery_capacity.sample(self._spares, (1,))[0])
        return u < spec.launch_failure, after, capacity


@dataclass(frozen=True)
class FaultBlock:
    """A block of replications' fault draws: arrays of shape (replications, m)."""

    spec: FaultSpec
    launch_u: FloatArray
    failure_after: FloatArray
    capacity: FloatArray
    seeds: np.ndarray[Any, np.dtype[np.int64]]

    def row(self, index: int) -> FaultDraws:
        return FaultDraws(
            self.spec,
            self.launch_u[index],
            self.failure_after[index],
            self.capacity[index],
            int(self.seeds[index]),
        )

    def rows(self, start: int, stop: int) -> FaultBlock:
        return FaultBlock(
            self.spec,
            self.launch_u[start:stop],
            self.failure_after[start:stop],
            self.capacity[start:stop],
            self.seeds[start:stop],
        )


def fault_generator(rng: np.random.Generator) -> np.random.Generator:
    """The faults' stream of a replication's generator: its bit generator jumped ahead
    (``rng`` itself does not move, so no other draw of the seed changes)."""
    bits = rng.bit_generator
    jumped = getattr(bits, "jumped", None)
    if jumped is None:  # a bit generator without jumps (SFC64): a child stream instead
        return np.random.default_rng(rng.bit_generator.seed_seq.spawn(1)[0])  # type: ignore[attr-defined]
    return np.random.Generator(jumped())


def draw_faults(
    spec: FaultSpec, rng: np.random.Generator, replications: int, task_count: int
) -> FaultBlock | None:
    """Draw a block of faults (None, and no draw, when every fault is off)."""
    if not spec.active:
        return None
    faults = fault_generator(rng)
    shape = (replications, task_count)
    launch_u = faults.random(shape)
    if spec.uav_failure > 0.0:
        failure_after = faults.exponential(1.0 / spec.uav_failure, shape)
    else:
        failure_after = np.full(shape, math.inf)
    capacity = spec.battery_capacity.sample(faults, shape)
    seeds = faults.integers(0, 2**63, size=replications, dtype=np.int64)
    return FaultBlock(spec, launch_u, failure_after, capacity, seeds)
