"""The planner plug-in interface: a scenario in, ordered stops out.

A planner is a small class with a ``name``, a one-line ``description``, a
frozen dataclass of typed parameters (``Params``, a subclass of
:class:`PlannerParams`) and a ``stops(scenario, params)`` method that returns the
carrier's stops (ground points, metres) in visiting order. Parameter values are
validated by pydantic, strictly, like every input file (:func:`build_params`); the
dataclass's ``__post_init__`` checks ranges by raising ``ValueError``. Planners work
on the closed-form kinematics only; they never import SimPy. The common work —
validating parameters, the planning margin, timing, closed-form prediction,
lower bound and the checks that every task is served once within range — is
done once for all of them in :func:`planners.api.make_plan`.

**Collect missions** (``mission: collect``). A planner says whether it plans them in an
optional class attribute ``collect`` (:data:`CollectSupport`, read by
:func:`collect_support`): absent or ``None``, it refuses them (``make_plan`` raises an
``InputError`` naming the planners that do); ``"launch_and_wait"``, its deployment
stops are used with every stop recovering its own UAVs
(:func:`planners.collect.launch_and_wait` plans them with a one-way range that leaves
battery for the way back); ``"native"``, its ``stops`` returns collect stops itself,
each with its ``recover`` tuple.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, Protocol, cast

from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from dessim.errors import InputError
from dessim.plan import Stop
from dessim.scenario import Scenario


@dataclass(frozen=True)
class PlannerParams:
    """Parameters every planner takes.

    ``margin``: plan with an effective range of d_max·(1 − margin), leaving
    battery to spare when speeds vary (0 ≤ margin < 1).
    """

    margin: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.margin < 1.0:
            raise ValueError(f"margin must be in [0, 1), got {self.margin}")


class Planner(Protocol):
    """What the registry holds: a named planner with typed parameters."""

    name: ClassVar[str]
    description: ClassVar[str]
    Params: ClassVar[type[PlannerParams]]

    def stops(self, scenario: Scenario, params: Any) -> list[Stop]:
        """Stops in visiting order, each with its tasks. ``scenario`` already has the
        margin applied to its range. Under per_uav unloading ``make_plan`` puts each
        stop's tasks longest flight first; under per_stop it keeps the planner's order."""
        ...


#: How a planner handles a collect mission (see the module docstring); None refuses it.
CollectSupport = Literal["launch_and_wait", "native"] | None


def collect_support(planner: type[Planner] | Planner) -> CollectSupport:
    """The planner's ``collect`` attribute (None when it has none: it plans deployments only)."""
    value = getattr(planner, "collect", None)
    if value not in (None, "launch_and_wait", "native"):
        raise TypeError(
            f"planner {planner.name}: collect must be 'launch_and_wait', 'native' or None"
        )
    return cast(CollectSupport, value)


def _expected(annotation: Any) -> str:
    """What a parameter of this annotation must be, in words (for the error message)."""
    kinds = typing.get_args(annotation) or (annotation,)
    if typing.get_origin(annotation) is typing.Literal:
        return f"one of {', '.join(map(repr, kinds))}"
    if bool in kinds:
        return "true or false"
    return " or ".join(getattr(k, "__name__", str(k)) for k in kinds if k is not type(None))


_VALIDATORS: dict[type[PlannerParams], type[BaseModel]] = {}


def _validator(params_type: type[PlannerParams]) -> type[BaseModel]:
    """A strict pydantic model of a ``Params`` dataclass: its fields, types and defaults.

    Strict as the file layer is (:mod:`dessim.boundary`): no string is read as a number
    and no bool as an int; an int widens to a float, and unknown keys are refused.
    """
    if params_type in _VALIDATORS:
        return _VALIDATORS[params_type]
    hints = typing.get_type_hints(params_type)
    definitions: dict[str, Any] = {}
    for f in dataclasses.fields(params_type):
        if f.default is not dataclasses.MISSING:
            definitions[f.name] = (hints[f.name], f.default)
        elif f.default_factory is not dataclasses.MISSING:
            definitions[f.name] = (hints[f.name], Field(default_factory=f.default_factory))
        else:
            definitions[f.name] = (hints[f.name], ...)
    model: type[BaseModel] = create_model(
        f"{params_type.__name__}Model",
        __config__=ConfigDict(strict=True, extra="forbid"),
        **definitions,
    )
    _VALIDATORS[params_type] = model
    return model


def build_params(
    planner: type[Planner] | Planner,
    values: Mapping[str, Any] | PlannerParams,
    source: str = "params",
) -> PlannerParams:
    """Validate parameter values (a mapping, or a ``Params`` instance) into ``Params``.

    Types are checked by pydantic (:func:`_validator`); ranges by the dataclass's own
    ``__post_init__``. Bad values are an :class:`InputError` of ``source`` (the argument
    name ``params`` by default, a file path for a study) naming the field.
    """
    params_type = planner.Params
    if isinstance(values, PlannerParams):
        if not isinstance(values, params_type):
            raise InputError(
                source,
                f"{type(values).__name__} is not the parameters of {planner.name} "
                f"(expected {params_type.__name__})",
            )
        values = dataclasses.asdict(values)
    try:
        model = _validator(params_type).model_validate(dict(values))
    except ValidationError as error:
        first = error.errors()[0]
        key = str(first["loc"][0]) if first["loc"] else ""
        if first["type"] == "missing":
            raise InputError(source, "missing required parameter", [key]) from None
        if first["type"] == "extra_forbidden":
            known = ", ".join(sorted(f.name for f in dataclasses.fields(params_type)))
            raise InputError(
                source, f"unknown parameter of {planner.name} (known: {known})", [key]
            ) from None
        expected = _expected(typing.get_type_hints(params_type)[key])
        raise InputError(source, f"must be {expected} (got {values[key]!r})", [key]) from None
    try:
        return params_type(**{key: getattr(model, key) for key in values})
    except ValueError as error:
        raise InputError(source, str(error)) from None


def params_to_dict(params: PlannerParams) -> dict[str, Any]:
    return dataclasses.asdict(params)
