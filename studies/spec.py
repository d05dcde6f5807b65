"""The study file: which scenario, which planners, which sweep, how much noise, how many runs.

A study compares deployment planners on one scenario across a cartesian sweep of
parameters, each cell replicated under random speed and unload-time factors
(dimensionless, mean 1; see :mod:`dessim.noise`). The YAML is validated once,
here, with pydantic at the boundary; every problem (unknown keys, a bad dotted
sweep path, an unknown planner or distribution, a bad planner parameter, a
scenario file that is missing) becomes one :class:`~dessim.errors.InputError`
naming the file and the field. Inside, the study is a frozen
:class:`StudySpec`; every cell of the sweep is also resolved once at load time
so that a value that breaks the scenario is reported before anything runs.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from dessim.boundary import known_dotted_path, load_yaml_mapping, validate_model
from dessim.errors import InputError, short_repr
from dessim.noise import SOURCES, NoiseSpec, noise_from_mapping
from dessim.scenario import Scenario, ScenarioModel, scenario_from_mapping
from studies import grid
from studies.design import GRID, Design, Range
from studies.instances import INSTANCE_AXIS, Instance, load_instances
from studies.sequential import METRICS, Precision

#: A value a sweep axis can take (one column of the results).
Scalar = bool | int | float | str

#: ``auto`` (the default): the batch engine for untraced replications, SimPy for traced
#: ones, with a shadow check of both on a few replications per cell (docs/studies.md).
Engine = Literal["auto", "simpy", "batch"]
ENGINES: tuple[str, ...] = ("auto", "simpy", "batch")
#: Replications per cell that an ``auto`` study also runs on SimPy (the shadow check).
DEFAULT_SHADOW = 8

PARAMS_PREFIX = "params."
NOISE_PREFIX = "noise."
NOISE_FIELDS: tuple[str, ...] = ("dist", "cv", "value")

_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
#: Study and planner-label names: they name files and folders of the results.
NAME_PATTERN = re.compile(_NAME_PATTERN)
#: The largest study seed: the ``seed`` column of runs.parquet/runs.csv is a 64-bit integer.
MAX_SEED = 2**63 - 1
#: The most replications per cell and planner, and the most runs (cells × planners ×
#: replications) of a study. Chunks are made and sent as the workers take them, so
#: nothing up front grows with the count, but every finished chunk is a part entered
#: in manifest.json (rewritten each time) and runs.parquet is joined in memory at the
#: end (about 100 bytes a run): these bound both to what a workstation holds.
MAX_REPLICATIONS = 10**7
MAX_RUNS = 10**8
#: The most cells × planners of a study: each is resolved when the file is read, planned
#: and plotted, so the sweep's cartesian product is bounded before it is built.
MAX_PLANS = 10_000
#: The most values (mapping entries, list items, scalars) a study file may hold once its
#: YAML aliases are expanded: an alias bomb is refused before anything reads it whole.
MAX_FILE_VALUES = 100_000
#: The largest magnitude of a sweep value (the plots' axis arithmetic overflows near
#: the float maximum; no quantity of a mission comes near it).
MAX_SWEEP_VALUE = 1e300
#: The longest problem text passed on from another layer's message (characters).
MAX_PROBLEM = 400
_STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class _PlannerEntryModel(BaseModel):
    model_config = _STRICT
    name: str = Field(min_length=1)
    params: dict[str, Any] = Field(default_factory=dict)
    label: str | None = Field(default=None, pattern=_NAME_PATTERN)
    #: The policy the plan runs under (policies/; a study's ``policies:`` axis sets it).
    policy: str = "open_loop"
    policy_params: dict[str, Any] = Field(default_factory=dict)


class _PolicyEntryModel(BaseModel):
    model_config = _STRICT
    name: str = Field(min_length=1)
    params: dict[str, Any] = Field(default_factory=dict)
    label: str | None = Field(default=None, pattern=_NAME_PATTERN)


class _TracesModel(BaseModel):
    model_config = _STRICT
    replications: list[int] = Field(default_factory=list)


class _UntilModel(BaseModel):
    model_config = _STRICT
    metric: Literal["makespan", "carrier_distance"] = "makespan"
    halfwidth: float = Field(gt=0)
    relative: bool = False


class _ReplicationsModel(BaseModel):
    """``{until: {...}, min: N, max: N}``: replications until a precision target."""

    model_config = _STRICT
    until: _UntilModel
    min: int = Field(default=grid.BLOCK_SIZE, ge=2)
    max: int = Field(gt=0)


class _DesignModel(BaseModel):
    model_config = _STRICT
    kind: Literal["grid", "sobol", "lhs"] = "grid"
    samples: int | None = Field(default=None, gt=0)
    seed: int = Field(default=0, ge=0, le=2**63 - 1)


class StudyModel(BaseModel):
    """The study file layout (docs/studies.md)."""

    model_config = _STRICT
    name: str | None = Field(default=None, pattern=_NAME_PATTERN)
    scenario: str | dict[str, Any] | None = None
    scenarios: Any = None
    set: dict[str, Any] = Field(default_factory=dict)
    planners: list[str | _PlannerEntryModel] = Field(min_length=1)
    #: An axis like ``planners``: every planner entry runs under each policy, on the same
    #: draws (docs/policies.md).
    policies: list[str | _PolicyEntryModel] | None = Field(default=None, min_length=1)
    sweep: dict[str, Any] = Field(default_factory=dict)
    design: _DesignModel | None = None
    noise: dict[str, Any] | None = None
    replications: Annotated[int, Field(gt=0)] | _ReplicationsModel = Field(
        union_mode="left_to_right"
    )
    seed: int = Field(default=0, ge=0)
    traces: _TracesModel | None = None
    engine: Engine = "auto"
    shadow: int = Field(default=DEFAULT_SHADOW, ge=0, le=grid.BLOCK_SIZE)
    executor: str | None = None
    provenance: dict[str, str] | None = None


@dataclass(frozen=True)
class PlannerEntry:
    """One compared planner: its column label, registry name and fixed parameters."""

    label: str
    name: str
    params: Mapping[str, Any]
    #: The policy its replications run under (``open_loop``: the plan as it is).
    policy: str = "open_loop"
    policy_params: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SweepAxis:
    """One swept parameter: a dotted path (scenario, ``params.NAME`` or ``noise.SRC.FIELD``)."""

    path: str
    values: tuple[Scalar, ...]
    #: A continuous axis (sampled designs; a grid takes ``range.count`` values from it).
    range: Range | None = None

    @property
    def kind(self) -> Literal["scenario", "params", "noise", "instance"]:
        if self.path == INSTANCE_AXIS:
            return "instance"
        if self.path.startswith(PARAMS_PREFIX):
            return "params"
        if self.path.startswith(NOISE_PREFIX):
            return "noise"
        return "scenario"


@dataclass(frozen=True)
class StudySpec:
    """A validated study. ``scenario_data`` is the raw scenario mapping; ``overrides`` the
    fixed ``set:`` assignments applied before each cell's sweep values."""

    name: str
    source: str
    scenario_source: str
    scenario_data: Mapping[str, Any]
    overrides: tuple[tuple[str, Any], ...]
    planners: tuple[PlannerEntry, ...]
    sweep: tuple[SweepAxis, ...]
    noise_data: Mapping[str, Any] | None
    replications: int
    seed: int
    trace_replications: tuple[int, ...] = ()
    engine: Engine = "auto"
    #: Replications per cell run on both engines by an ``auto`` study (0: no check).
    shadow: int = DEFAULT_SHADOW
    executor: str | None = None
    #: How the axes combine into cells (grid: cartesian product).
    design: Design = GRID
    #: The cells' sweep values of a sampled design (None: the grid of the axes).
    points: tuple[tuple[tuple[str, Scalar], ...], ...] | None = None
    #: Replications until a precision target (``replications`` is then its maximum).
    precision: Precision | None = None
    #: The instances of an instance set (``scenarios:``); the first axis is then ``instance``.
    instances: tuple[Instance, ...] = ()

    @property
    def cell_count(self) -> int:
        if self.points is not None:
            return len(self.points)
        return math.prod(len(axis.values) for axis in self.sweep)

    def instance_data(self, name: str) -> tuple[Mapping[str, Any], str]:
        """The scenario mapping and source of the instance ``name``."""
        for instance in self.instances:
            if instance.name == name:
                return instance.data, instance.source
        raise KeyError(name)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(entry.label for entry in self.planners)

    @property
    def policies(self) -> tuple[tuple[str, Mapping[str, Any]], ...]:
        """Each entry's policy and its parameters."""
        return tuple((entry.policy, entry.policy_params) for entry in self.planners)

    @property
    def operated(self) -> bool:
        """Whether the study runs operated replications (a policy or a fault somewhere)."""
        if any(entry.policy != "open_loop" for entry in self.planners):
            return True
        faults = (self.noise_data or {}).get("faults")
        return bool(faults) or any(path.startswith("noise.faults.") for path in self.sweep_paths)

    @property
    def sweep_paths(self) -> tuple[str, ...]:
        return tuple(axis.path for axis in self.sweep)

    @property
    def reference(self) -> str:
        """The planner others are compared with: the first listed."""
        return self.planners[0].label

    def to_mapping(self, provenance: Mapping[str, str] | None = None) -> dict[str, Any]:
        """The resolved study as a study-file mapping, with the scenario inline, so the
        results directory is self-contained and its ``study.yaml`` can be run again."""
        data: dict[str, Any] = {"name": self.name}
        if self.instances:
            data["scenarios"] = [
                {"name": i.name, "scenario": _plain(i.data)} for i in self.instances
            ]
        else:
            data["scenario"] = _plain(self.scenario_data)
        if self.overrides:
            data["set"] = {path: _plain(value) for path, value in self.overrides}
        data["planners"] = [
            {"name": p.name, "params": _plain(p.params), "label": p.label}
            | (
                {"policy": p.policy, "policy_params": _plain(p.policy_params)}
                if p.policy != "open_loop" or p.policy_params
                else {}
            )
            for p in self.planners
        ]
        data["sweep"] = {
            axis.path: _axis_mapping(axis) for axis in self.sweep if axis.kind != "instance"
        }
        if self.design != GRID:
            data["design"] = {
                "kind": self.design.kind,
                "samples": self.design.samples,
                "seed": self.design.seed,
            }
        data["noise"] = _plain(self.noise_data) if self.noise_data is not None else None
        if self.precision is not None:
            p = self.precision
            data["replications"] = {
                "until": {"metric": p.metric, "halfwidth": p.halfwidth, "relative": p.relative},
                "min": p.minimum,
                "max": p.maximum,
            }
        else:
            data["replications"] = self.replications
        data["seed"] = self.seed
        data["traces"] = {"replications": list(self.trace_replications)}
        data["engine"] = self.engine
        data["shadow"] = self.shadow
        data["executor"] = self.executor
        if provenance:
            data["provenance"] = dict(provenance)
        return data


def _axis_mapping(axis: SweepAxis) -> Any:
    if axis.range is None:
        return list(axis.values)
    entry: dict[str, Any] = {"low": axis.range.low, "high": axis.range.high}
    if axis.range.log:
        entry["log"] = True
    if axis.range.count is not None:
        entry["count"] = axis.range.count
    return entry


def _plain(value: Any) -> Any:
    """A deep copy made of plain dicts and lists (for YAML output)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _relocated(error: InputError, source: str, prefix: list[str | int]) -> InputError:
    """The same problem reported against the study file at ``prefix`` (+ the error's field)."""
    location: list[str | int] = [*prefix, error.field] if error.field else prefix
    problem = error.problem
    if len(problem) > MAX_PROBLEM:  # a planner's message may quote a long value whole
        problem = problem[: MAX_PROBLEM - 3] + "..."
    return InputError(source, problem, location)


def _load_scenario_data(
    model: StudyModel, study_path: Path, source: str
) -> tuple[dict[str, Any], str]:
    if isinstance(model.scenario, dict):
        return dict(model.scenario), f"{source}: scenario"
    path = Path(str(model.scenario))
    if not path.is_absolute():
        path = study_path.parent / path
    if not path.is_file():
        raise InputError(source, f"no such scenario file {short_repr(str(path))}", ["scenario"])
    data = load_yaml_mapping(path)
    _count_values(data, str(path))
    return data, str(path)


def _check_scenario_path(dotted: str, source: str, where: list[str | int]) -> None:
    if not known_dotted_path(dotted, ScenarioModel):
        raise InputError(
            source,
            f"{short_repr(dotted)} is not a scenario path (e.g. uav.range, carrier.unload_time), "
            "a planner parameter (params.NAME) or a noise field (noise.SOURCE.cv)",
            where,
        )


def _planner_entries(model: StudyModel, source: str) -> tuple[PlannerEntry, ...]:
    from planners.base import build_params
    from planners.registry import get_planner

    entries: list[PlannerEntry] = []
    for index, raw in enumerate(model.planners):
        entry = _PlannerEntryModel(name=raw) if isinstance(raw, str) else raw
        where: list[str | int] = ["planners", index]
        try:
            implementation = get_planner(entry.name, source)
        except InputError as error:
            raise _relocated(error, source, [*where, "name"]) from None
        for key, value in entry.params.items():
            if value is not None and not isinstance(value, bool | int | float | str):
                raise InputError(
                    source,
                    f"a planner parameter is a number, a string, true/false or null "
                    f"(got {short_repr(value)})",
                    [*where, "params", key],
                )
        try:
            build_params(implementation, entry.params, source)
        except InputError as error:
            raise _relocated(error, source, [*where, "params"]) from None
        label = entry.label or entry.name
        if label in {e.label for e in entries}:
            raise InputError(
                source,
                f"planner {short_repr(label)} is listed twice; give each entry a distinct 'label'",
                where,
            )
        _check_policy(entry.policy, entry.policy_params, source, where)
        entries.append(
            PlannerEntry(
                label, entry.name, dict(entry.params), entry.policy, dict(entry.policy_params)
            )
        )
    if model.policies is None:
        return tuple(entries)
    expanded: list[PlannerEntry] = []
    for planned in entries:
        for index, item in enumerate(model.policies):
            policy = _PolicyEntryModel(name=item) if isinstance(item, str) else item
            _check_policy(policy.name, policy.params, source, ["policies", index])
            expanded.append(
                PlannerEntry(
                    f"{planned.label}.{policy.label or policy.name}",
                    planned.name,
                    planned.params,
                    policy.name,
                    dict(policy.params),
                )
            )
    labels = [e.label for e in expanded]
    if len(set(labels)) != len(labels):
        raise InputError(
            source, "a policy is listed twice; give each a distinct 'label'", ["policies"]
        )
    return tuple(expanded)


def _check_policy(
    name: str, params: Mapping[str, Any], source: str, where: list[str | int]
) -> None:
    """The policy exists and takes these parameters (built once against no noise)."""
    from policies import build_policy

    try:
        build_policy(name, params)
    except InputError as error:
        field = "name" if error.source == "policy" else "params"
        raise _relocated(error, source, [*where, field]) from None


def _number(value: Any, source: str, where: list[str | int]) -> float:
    if not isinstance(value, int | float) or isinstance(value, bool):
        raise InputError(source, f"must be a number (got {short_repr(value)})", where)
    if not math.isfinite(value) or abs(value) > MAX_SWEEP_VALUE:
        raise InputError(
            source, f"must be a finite number of at most {MAX_SWEEP_VALUE:g} in size", where
        )
    return float(value)


def _range(raw: Mapping[str, Any], design: Design, source: str, where: list[str | int]) -> Range:
    unknown = set(raw) - {"low", "high", "log", "count"}
    if unknown or "low" not in raw or "high" not in raw:
        raise InputError(
            source,
            "a range is {low: A, high: B} with optional log: true (and count: N in a grid "
            f"design); got keys {short_repr(sorted(raw))}",
            where,
        )
    low = _number(raw["low"], source, [*where, "low"])
    high = _number(raw["high"], source, [*where, "high"])
    if not low < high:
        raise InputError(source, f"low must be below high (got {low:g} and {high:g})", where)
    log = raw.get("log", False)
    if not isinstance(log, bool):
        raise InputError(source, "must be true or false", [*where, "log"])
    if log and low <= 0.0:
        raise InputError(source, "a log range needs low > 0", [*where, "low"])
    count = raw.get("count")
    if design.sampled and count is not None:
        raise InputError(
            source, f"count is for grid designs; a {design.kind} design samples", [*where, "count"]
        )
    whole = isinstance(count, int) and not isinstance(count, bool)
    if not design.sampled and not (whole and 1 <= int(count or 0) <= MAX_PLANS):
        raise InputError(
            source,
            f"a range in a grid design needs count: N (1 … {MAX_PLANS}), the number of "
            "evenly spaced values; or use design: {kind: sobol, samples: N}",
            [*where, "count"],
        )
    return Range(low, high, log, count)


def _axis_entry(
    path: str, raw: Any, source: str, design: Design
) -> tuple[tuple[Scalar, ...], Range | None]:
    where: list[str | int] = ["sweep", path]
    if isinstance(raw, Mapping) and "choices" in raw:
        if set(raw) != {"choices"} or not isinstance(raw["choices"], list):
            raise InputError(source, "choices are {choices: [A, B, …]}", where)
        return _axis_values(path, raw["choices"], source, [*where, "choices"]), None
    if isinstance(raw, Mapping):
        axis_range = _range(raw, design, source, where)
        values = () if design.sampled else axis_range.grid_values()
        return values, axis_range
    return _axis_values(path, raw, source, where), None


def _axis_values(
    path: str, raw: Any, source: str, where: list[str | int] | None = None
) -> tuple[Scalar, ...]:
    where = where if where is not None else ["sweep", path]
    values = list(raw) if isinstance(raw, list) else [raw]
    if not values:
        raise InputError(source, "a sweep axis must list at least one value", where)
    for index, value in enumerate(values):
        if not isinstance(value, bool | int | float | str):
            raise InputError(
                source,
                f"sweep values must be numbers or strings (got {short_repr(value)})",
                [*where, index],
            )
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(source, f"must be a finite number (got {value})", [*where, index])
        if isinstance(value, float) and abs(value) > MAX_SWEEP_VALUE:
            raise InputError(
                source,
                f"must be at most {MAX_SWEEP_VALUE:g} in size, which the statistics and plots "
                f"can use (got {value!r})",
                [*where, index],
            )
        if isinstance(value, int) and not -(2**63) <= value <= MAX_SEED:
            raise InputError(
                source,
                "an integer of a sweep must fit in 64 bits (its column in runs is int64); write "
                f"it as a float such as 1.8e+19 if it is that large (got {short_repr(value)})",
                [*where, index],
            )
    if len(set(values)) != len(values):
        raise InputError(source, "a sweep axis lists the same value twice", where)
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    if numeric and any(isinstance(v, float) for v in values):
        values = [float(v) for v in values]  # one column type per axis
    return tuple(values)


def _design(model: StudyModel, source: str) -> Design:
    if model.design is None:
        return Design()
    raw = model.design
    if raw.kind == "grid":
        if raw.samples is not None:
            raise InputError(source, "a grid design takes no samples", ["design", "samples"])
        return Design("grid", None, raw.seed)
    if raw.samples is None:
        raise InputError(
            source, f"a {raw.kind} design needs samples: N (the number of cells)", ["design"]
        )
    return Design(raw.kind, raw.samples, raw.seed)


def _sweep_axes(
    model: StudyModel,
    planners: tuple[PlannerEntry, ...],
    source: str,
    design: Design = GRID,
    instances: tuple[Instance, ...] = (),
) -> tuple[SweepAxis, ...]:
    from planners.registry import get_planner

    axes: list[SweepAxis] = []
    if instances:
        axes.append(SweepAxis(INSTANCE_AXIS, tuple(i.name for i in instances)))
    if design.sampled and not model.sweep:
        raise InputError(source, f"a {design.kind} design needs swept parameters", ["sweep"])
    for path, raw in model.sweep.items():
        where: list[str | int] = ["sweep", path]
        if path == INSTANCE_AXIS:
            raise InputError(source, "the instance axis comes from scenarios:, not sweep", where)
        if path.startswith(PARAMS_PREFIX):
            name = path.removeprefix(PARAMS_PREFIX)
            having = [
                p.label
                for p in planners
                if name in {f.name for f in dataclasses.fields(get_planner(p.name).Params)}
            ]
            if not having:
                raise InputError(
                    source, f"no listed planner has a parameter {short_repr(name)}", where
                )
            fixed = [p.label for p in planners if name in p.params]
            if fixed:
                raise InputError(
                    source,
                    f"{short_repr(name)} is swept, so planner {short_repr(fixed[0])} "
                    "must not also set it",
                    where,
                )
        elif path.startswith(NOISE_PREFIX + "faults."):
            from dessim.faults import FAULT_TYPES

            parts = path.split(".")
            if len(parts) not in (3, 4) or parts[2] not in FAULT_TYPES:
                raise InputError(
                    source,
                    f"a fault sweep path is noise.faults.FAULT[.FIELD] with FAULT one of "
                    f"{', '.join(FAULT_TYPES)}",
                    where,
                )
        elif path.startswith(NOISE_PREFIX):
            parts = path.split(".")
            if len(parts) != 3 or parts[1] not in SOURCES or parts[2] not in NOISE_FIELDS:
                raise InputError(
                    source,
                    f"a noise sweep path is noise.SOURCE.FIELD with SOURCE one of "
                    f"{', '.join(SOURCES)} and FIELD one of {', '.join(NOISE_FIELDS)}",
                    where,
                )
        else:
            _check_scenario_path(path, source, where)
        values, axis_range = _axis_entry(path, raw, source, design)
        axes.append(SweepAxis(path, values, axis_range))
    if design.sampled:
        instance_count = len(instances) if instances else 1
        plans = (design.samples or 0) * instance_count * len(planners)
    else:
        plans = math.prod(len(axis.values) for axis in axes) * len(planners)
    if plans > MAX_PLANS:
        raise InputError(
            source,
            f"{plans} cells × planners is more than a study may have ({MAX_PLANS}); "
            "split the sweep into several studies",
            ["sweep"],
        )
    return tuple(axes)


def check_name(name: str, source: str, field: tuple[str | int, ...] = ("name",)) -> str:
    """``name`` if it is a valid study name (the results folder ``results/<name>``): letters,
    digits, ``_ . -``, starting with a letter or digit, so never a path nor ``.``/``..``."""
    if not NAME_PATTERN.fullmatch(name):
        raise InputError(
            source,
            f"{short_repr(name)} is not a study name: letters, digits, '_', '.' and '-', "
            "starting with a letter or digit",
            field,
        )
    return name


def _name_from_file(path: Path, source: str) -> str:
    """The default name: the study file's stem, which must itself be a valid name."""
    if not NAME_PATTERN.fullmatch(path.stem):
        raise InputError(
            source,
            f"the study has no name and its file name gives {short_repr(path.stem)}, which is "
            "not a valid name (letters, digits, '_', '.' and '-', starting with a letter or "
            "digit); give the study a name",
            ["name"],
        )
    return path.stem


def _executor(value: str | None, source: str) -> str | None:
    if value is None or value == "local":
        return value
    if re.match(r"^[a-z]+://\S+$", value):
        return value
    raise InputError(
        source,
        "must be 'local' or a Dask scheduler address such as tcp://HOST:8786 "
        f"(got {short_repr(value)})",
        ["executor"],
    )


def _count_values(data: Mapping[str, Any], source: str) -> None:
    """Refuse a mapping that holds more than :data:`MAX_FILE_VALUES` values once shared
    (aliased) parts are counted every time they occur; counted without expanding them."""
    sizes: dict[int, int] = {}

    def size(node: Any) -> int:
        if not isinstance(node, dict | list):
            return 1
        known = sizes.get(id(node))
        if known is not None:
            return known
        sizes[id(node)] = MAX_FILE_VALUES + 1  # a structure that contains itself is too big
        children = node.values() if isinstance(node, dict) else node
        total = 1
        for child in children:
            total += size(child)
            if total > MAX_FILE_VALUES:
                break
        sizes[id(node)] = total
        return total

    total = 0
    for key, value in data.items():
        total += size(value)
        if total > MAX_FILE_VALUES:
            raise InputError(
                source,
                f"the file holds more than {MAX_FILE_VALUES} values once its YAML aliases "
                "are expanded; a study file is small (write repeated parts out, or split it)",
                [str(key)],
            )


def _bounded(model: StudyModel, source: str) -> None:
    if model.seed > MAX_SEED:
        raise InputError(
            source,
            f"must be at most 2**63 - 1 = {MAX_SEED} (runs store it as a 64-bit integer; "
            f"got {short_repr(model.seed)})",
            ["seed"],
        )
    replications = model.replications
    if isinstance(replications, _ReplicationsModel):
        if replications.max > MAX_REPLICATIONS:
            raise InputError(
                source,
                f"at most {MAX_REPLICATIONS} per cell and planner "
                f"(got {short_repr(replications.max)})",
                ["replications", "max"],
            )
        if replications.min > replications.max:
            raise InputError(
                source,
                f"min ({replications.min}) is more than max ({replications.max})",
                ["replications", "min"],
            )
    elif replications > MAX_REPLICATIONS:
        raise InputError(
            source,
            f"at most {MAX_REPLICATIONS} per cell and planner (got {short_repr(replications)})",
            ["replications"],
        )


def _check_runs(spec: StudySpec) -> None:
    if spec.engine == "batch" and spec.operated:
        raise InputError(
            spec.source,
            "the batch engine runs plans open loop without faults; policies other than "
            "open_loop and faults need engine: simpy (or auto, which picks it)",
            ["engine"],
        )
    cell_count = spec.cell_count
    runs = cell_count * len(spec.planners) * spec.replications
    if runs > MAX_RUNS:
        raise InputError(
            spec.source,
            f"{spec.replications} × {cell_count} cells × {len(spec.planners)} planners is "
            f"{runs} runs, more than a study may have ({MAX_RUNS}); use fewer replications "
            "or split the study",
            ["replications"],
        )


def study_from_mapping(data: Mapping[str, Any], source: str, path: Path | None = None) -> StudySpec:
    """Validate a study mapping; ``path`` locates a relative scenario file."""
    _count_values(data, source)
    model = validate_model(StudyModel, dict(data), source)
    _bounded(model, source)
    study_path = path if path is not None else Path(source)
    if (model.scenario is None) == (model.scenarios is None):
        raise InputError(
            source,
            "give either scenario (one scenario) or scenarios (an instance set), not both",
            ["scenarios" if model.scenarios is not None else "scenario"],
        )
    instances: tuple[Instance, ...] = ()
    if model.scenarios is not None:
        instances = load_instances(model.scenarios, study_path.parent, source)
        for instance in instances:
            _count_values(instance.data, instance.source)
        scenario_data, scenario_source = dict(instances[0].data), instances[0].source
    else:
        scenario_data, scenario_source = _load_scenario_data(model, study_path, source)
    overrides: list[tuple[str, Any]] = []
    for dotted, value in model.set.items():
        _check_scenario_path(dotted, source, ["set", dotted])
        overrides.append((dotted, value))
    for data_, origin in [(i.data, i.source) for i in instances] or [
        (scenario_data, scenario_source)
    ]:
        try:
            scenario_from_mapping(dict(data_), origin, overrides)
        except InputError as error:
            if error.field in model.set:  # the value came from this study's set:
                raise InputError(source, error.problem, ["set", error.field]) from None
            if origin.startswith(source):
                where = "scenarios" if instances else "scenario"
                raise _relocated(error, source, [where]) from None
            raise
    noise_from_mapping(model.noise, source, prefix=["noise"])
    planners = _planner_entries(model, source)
    design = _design(model, source)
    sweep = _sweep_axes(model, planners, source, design, instances)
    precision: Precision | None = None
    if isinstance(model.replications, _ReplicationsModel):
        until = model.replications.until
        assert until.metric in METRICS
        precision = Precision(
            until.metric,
            until.halfwidth,
            until.relative,
            model.replications.min,
            model.replications.max,
        )
        replications = model.replications.max
        first = model.replications.min  # every cell runs at least this many
    else:
        replications = first = model.replications
    traces = tuple(model.traces.replications) if model.traces else ()
    for index, replication in enumerate(traces):
        if not 0 <= replication < first:
            raise InputError(
                source,
                f"replication {replication} does not exist in every cell (0 to {first - 1})",
                ["traces", "replications", index],
            )
    points = None
    if design.sampled:
        from studies.design import sample_points

        sampled = [(a.path, a.range or a.values) for a in sweep if a.kind != "instance"]
        base_points = sample_points(design, sampled)
        names = [(INSTANCE_AXIS, i.name) for i in instances]
        points = (
            tuple((name, *point) for name in names for point in base_points)
            if names
            else tuple(base_points)
        )
    spec = StudySpec(
        name=model.name if model.name is not None else _name_from_file(study_path, source),
        source=source,
        scenario_source=scenario_source,
        scenario_data=scenario_data,
        overrides=tuple(overrides),
        planners=planners,
        sweep=sweep,
        noise_data=dict(model.noise) if model.noise is not None else None,
        replications=replications,
        seed=model.seed,
        trace_replications=tuple(sorted(set(traces))),
        engine=model.engine,
        shadow=model.shadow,
        executor=_executor(model.executor, source),
        design=design,
        points=points,
        precision=precision,
        instances=instances,
    )
    _check_runs(spec)
    cells(spec)  # every cell must give a valid scenario, noise and planner parameters
    return spec


def load_study(path: str | Path) -> StudySpec:
    """Read and validate a study file."""
    path = Path(path)
    try:
        data = load_yaml_mapping(path)
    except ValueError as error:  # PyYAML lets int()'s refusal of a 4300+ digit number through
        raise InputError(str(path), f"invalid YAML: {short_repr(str(error))}") from None
    return study_from_mapping(data, str(path), path)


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
        if path.startswith("noise.faults."):
            data = data if data is not None else {}
            faults = dict(data.get("faults") or {})
            parts = path.split(".")[2:]
            if len(parts) == 1:
                faults[parts[0]] = value
            else:
                fault = dict(faults.get(parts[0]) or {})
                fault[parts[1]] = value
                faults[parts[0]] = fault
            data["faults"] = faults
        elif path.startswith("noise."):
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
