"""A plan: the carrier's stops in visiting order and the tasks unloaded at each.

A stop is a ground point (x, y) in metres; its ``tasks`` are 0-based indices
into the scenario's task list, in unloading order. In a collect mission a stop
also lists in ``recover`` the tasks whose UAVs land there (a UAV lands at or
after the stop that launched it); such a stop may launch nothing (a rendezvous
point). A :class:`Plan` is only that: the scenario's name, the planner, its
parameters and the stops. What a planner run also produced lives beside it, as
in PyVRP's Solution/Result split: a :class:`PlanningResult` holds the plan, its
:class:`Prediction` (the closed-form makespan and carrier distance and the lower
bound, seconds and metres) and the planner's statistics such as
``planning_seconds``. Plan files are written as JSON in the contract of
docs/formats.md, with ``predicted`` and ``stats`` as output sections; reading
one gives the plan, and the file's prediction separately for comparison.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from dessim.boundary import load_json_mapping, validate_model
from dessim.files import write_text_atomic
from dessim.kinematics import within_range
from dessim.scenario import MAX_COORDINATE, MAX_TASKS, Point2, Scenario
from dessim.site import site_of


@dataclass(frozen=True)
class Stop:
    """One stop: the tasks whose UAVs launch there, in unloading order, and (collect
    missions) the tasks whose UAVs land there."""

    position: Point2
    tasks: tuple[int, ...]
    recover: tuple[int, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The stop's JSON object; ``recover`` only when it lists a UAV, so a deploy
        plan's JSON is what it always was."""
        data: dict[str, Any] = {
            "position": [self.position[0], self.position[1]],
            "tasks": list(self.tasks),
        }
        if self.recover:
            data["recover"] = list(self.recover)
        return data


@dataclass(frozen=True)
class Plan:
    """Ordered stops plus the name of the scenario they serve and the planner that made them."""

    scenario: str
    planner: str
    stops: tuple[Stop, ...]
    params: Mapping[str, Any] = field(default_factory=dict)

    @property
    def task_order(self) -> tuple[int, ...]:
        """Tasks in launch order over the whole mission."""
        return tuple(task for stop in self.stops for task in stop.tasks)

    def to_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "planner": self.planner,
            "params": dict(self.params),
            "stops": [stop.to_dict() for stop in self.stops],
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2) + "\n"


@dataclass(frozen=True)
class Prediction:
    """What the closed form predicts of a plan without noise: makespan (s), carrier
    distance (m), and the scenario's lower bound on any plan's makespan (s)."""

    makespan: float
    carrier_distance: float
    lower_bound: float | None = None
    #: On a site with obstacles, each leg's polyline (written as ``stops[k].path``).
    paths: tuple[tuple[Point2, ...], ...] = ()

    def to_dict(self) -> dict[str, float]:
        data = {"makespan": self.makespan, "carrier_distance": self.carrier_distance}
        if self.lower_bound is not None:
            data["lower_bound"] = self.lower_bound
        return data


@dataclass(frozen=True)
class PlanningResult:
    """A plan with its prediction and the planner's statistics (``planning_seconds``, ...)."""

    plan: Plan
    prediction: Prediction
    stats: Mapping[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return _file_dict(self.plan, self.prediction, self.stats)

    def to_json(self) -> str:
        return plan_json_text(self.plan, self.prediction, self.stats)


@dataclass(frozen=True)
class PlanFile:
    """What a plan file holds: the plan, and the prediction and statistics it was written
    with (either may be missing or stale: the file is input, so nothing trusts them)."""

    plan: Plan
    prediction: Prediction | None
    stats: Mapping[str, float] = field(default_factory=dict)


def plan_json_text(
    plan: Plan, prediction: Prediction | None, stats: Mapping[str, float] | None = None
) -> str:
    """The plan file's JSON text: the plan with its ``predicted`` and ``stats`` sections."""
    return json.dumps(_file_dict(plan, prediction, stats or {}), indent=2) + "\n"


def _file_dict(
    plan: Plan, prediction: Prediction | None, stats: Mapping[str, float]
) -> dict[str, Any]:
    data = plan.to_dict()
    if prediction is not None and prediction.paths:
        for stop, path in zip(data["stops"], prediction.paths, strict=True):
            stop["path"] = [list(point) for point in path]
    data["predicted"] = prediction.to_dict() if prediction is not None else {}
    data["stats"] = dict(stats)
    return data


#: Bounds of a plan file (docs/formats.md): stop coordinates as a scenario's
#: (|x|, |y| ≤ 1e7 m), task indices below a scenario's task limit, at most that many stops.
MAX_STOPS = MAX_TASKS
_Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE)]


class _StopModel(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
    position: list[_Coordinate] = Field(min_length=2, max_length=2)
    tasks: list[Annotated[int, Field(ge=0, lt=MAX_STOPS)]]
    recover: list[Annotated[int, Field(ge=0, lt=MAX_STOPS)]] = Field(default_factory=list)
    # Output only (the leg's polyline on a site with obstacles); recomputed, never trusted.
    path: list[list[_Coordinate]] | None = None


class _PlanModel(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
    scenario: str = Field(default="", max_length=200)
    planner: str = Field(default="unknown", max_length=200)
    params: dict[str, Any] = Field(default_factory=dict)
    stops: list[_StopModel] = Field(min_length=1, max_length=2 * MAX_STOPS)
    predicted: dict[str, float | None] = Field(default_factory=dict)
    stats: dict[str, float] = Field(default_factory=dict)


def plan_file_from_dict(data: Mapping[str, Any], source: str = "<plan>") -> PlanFile:
    """Validate a plan mapping (the JSON contract) with its optional output sections."""
    model = validate_model(_PlanModel, dict(data), source)
    stops = tuple(
        Stop(
            position=(float(s.position[0]), float(s.position[1])),
            tasks=tuple(s.tasks),
            recover=tuple(s.recover),
        )
        for s in model.stops
    )
    plan = Plan(model.scenario, model.planner, stops, model.params)
    predicted = {k: float(v) for k, v in model.predicted.items() if v is not None}
    prediction = None
    if "makespan" in predicted and "carrier_distance" in predicted:
        prediction = Prediction(
            predicted["makespan"], predicted["carrier_distance"], predicted.get("lower_bound")
        )
    return PlanFile(plan, prediction, model.stats)


def plan_from_dict(data: Mapping[str, Any], source: str = "<plan>") -> Plan:
    """Validate a plan mapping (the JSON contract); the output sections are not kept."""
    return plan_file_from_dict(data, source).plan


def load_plan_file(path: str | Path) -> PlanFile:
    """Read a plan JSON file with the prediction and statistics it carries."""
    path = Path(path)
    return plan_file_from_dict(load_json_mapping(path), str(path))


def load_plan(path: str | Path) -> Plan:
    """Read a plan JSON file."""
    return load_plan_file(path).plan


def save_plan(plan: Plan | PlanningResult, path: str | Path) -> None:
    """Write the plan JSON (with its prediction and statistics when given a result);
    an unwritable path is bad input."""
    write_text_atomic(path, plan.to_json(), what="the plan")


def flights_out_of_range(plan: Plan, scenario: Scenario) -> list[tuple[int, float]]:
    """(task, flight distance) for every flight longer than the UAV range (the length of
    the site's flight path: :mod:`dessim.site`; inf where no path exists)."""
    site = site_of(scenario)
    too_long = []
    for stop in plan.stops:
        for task in stop.tasks:
            distance = site.flight_length(stop.position, scenario.tasks[task])
            if not within_range(distance, scenario.uav.range):
                too_long.append((task, distance))
    return too_long
