"""The planner plug-in interface: a scenario in, ordered stops out.

A planner is a small class with a ``name``, a one-line ``description``, a
frozen dataclass of typed parameters (``Params``, a subclass of
:class:`PlannerParams`) and a ``stops(scenario, params)`` method. Planners work
on the closed-form kinematics only; they never import SimPy. The common work —
validating parameters, the planning margin, timing, closed-form prediction,
lower bound and the checks that every task is served once within range — is
done once for all of them in :func:`planners.api.make_plan`.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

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
        """Stops in visiting order; tasks in unloading order. ``scenario`` already has
        the margin applied to its range."""
        ...


def _coerce(value: Any, annotation: Any) -> Any:
    """Check one parameter value against its annotation (ints widen to floats)."""
    kinds = typing.get_args(annotation) or (annotation,)
    if type(None) in kinds and value is None:
        return None
    if typing.get_origin(annotation) is typing.Literal:
        if value in kinds:
            return value
        raise TypeError(f"must be one of {', '.join(map(repr, kinds))}")
    if bool in kinds:
        if isinstance(value, bool):
            return value
        raise TypeError("must be true or false")
    if int in kinds and isinstance(value, int) and not isinstance(value, bool):
        return value
    if float in kinds and isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if str in kinds and isinstance(value, str):
        return value
    names = " or ".join(getattr(k, "__name__", str(k)) for k in kinds if k is not type(None))
    raise TypeError(f"must be {names}")


def build_params(
    planner: type[Planner] | Planner, values: Mapping[str, Any], source: str = "--param"
) -> PlannerParams:
    """Validate raw parameter values (from the CLI or a study file) into ``Params``."""
    params_type = planner.Params
    hints = typing.get_type_hints(params_type)
    fields = {f.name for f in dataclasses.fields(params_type)}
    checked: dict[str, Any] = {}
    for key, value in values.items():
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise InputError(source, f"unknown parameter of {planner.name} (known: {known})", [key])
        try:
            checked[key] = _coerce(value, hints[key])
        except TypeError as error:
            raise InputError(source, f"{error} (got {value!r})", [key]) from None
    try:
        return params_type(**checked)
    except ValueError as error:
        raise InputError(source, str(error)) from None


def params_to_dict(params: PlannerParams) -> dict[str, Any]:
    return dataclasses.asdict(params)
