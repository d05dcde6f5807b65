"""Scenario files (YAML) in the public contract of docs/formats.md, read and written.

The pydantic models here are the only place that knows the file layout and its
defaults; they refuse unknown keys, wrong types, non-finite numbers,
non-positive speeds, fewer UAVs than tasks and tasks that no ground point can
reach. Dotted overrides (``uav.range=15``) are applied to the raw mapping before
validation, so they are checked exactly like the file; so is a scenario built in
Python with :meth:`dessim.scenario.Scenario.create`. Units: metres, seconds,
radians.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator

from dessim.boundary import (
    apply_assignments,
    load_yaml_mapping,
    parse_assignment,
    parse_yaml_mapping,
    validate_model,
)
from dessim.errors import InputError
from dessim.files import write_text_atomic
from dessim.scenario import CarrierSpec, Scenario, UAVSpec

STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class CarrierModel(BaseModel):
    model_config = STRICT

    start: list[float] = Field(default=[0.0, 0.0], min_length=2, max_length=2)
    heading: float = 0.0
    max_speed: float = Field(gt=0)
    acceleration: float = Field(gt=0)
    turn_rate: float = Field(gt=0)
    unload_time: float = Field(ge=0)
    unload: Literal["per_stop", "per_uav"] = "per_stop"
    uavs: int | None = Field(default=None, ge=1)


class UAVModel(BaseModel):
    model_config = STRICT

    speed: float = Field(gt=0)
    range: float = Field(gt=0)
    battery: Literal["distance", "endurance"] = "distance"


class ScenarioModel(BaseModel):
    model_config = STRICT

    name: str = Field(default="scenario", min_length=1)
    carrier: CarrierModel
    uav: UAVModel
    tasks: list[list[float]] = Field(min_length=1)

    @field_validator("tasks", mode="before")
    @classmethod
    def _tasks_are_xyz(cls, value: Any) -> Any:
        if isinstance(value, list):
            for index, task in enumerate(value):
                if isinstance(task, list) and len(task) != 3:
                    raise ValueError(f"task {index} must be [x, y, z], got {len(task)} numbers")
        return value

    def to_scenario(self) -> Scenario:
        c, u = self.carrier, self.uav
        carrier = CarrierSpec(
            start=(float(c.start[0]), float(c.start[1])),
            heading=float(c.heading),
            max_speed=float(c.max_speed),
            acceleration=float(c.acceleration),
            turn_rate=float(c.turn_rate),
            unload_time=float(c.unload_time),
            unload=c.unload,
            uavs=c.uavs if c.uavs is not None else len(self.tasks),
        )
        uav = UAVSpec(speed=float(u.speed), range=float(u.range), battery=u.battery)
        tasks = tuple((float(x), float(y), float(z)) for x, y, z in self.tasks)
        return Scenario(name=self.name, carrier=carrier, uav=uav, tasks=tasks)


def plain_data(value: Any) -> Any:
    """Python values as a YAML file would give them: mappings → dict, sequences → list.

    Tuples and numpy arrays become lists and numpy scalars Python numbers, so that
    the strict file validation accepts what a Python caller naturally passes.
    """
    if isinstance(value, Mapping):
        return {key: plain_data(item) for key, item in value.items()}
    if isinstance(value, str | bytes):
        return value
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return plain_data(value.tolist())
    if isinstance(value, Sequence):
        return [plain_data(item) for item in value]
    return value


def scenario_from_mapping(
    data: dict[str, Any],
    source: str,
    overrides: Sequence[tuple[str, Any]] = (),
) -> Scenario:
    """Validate a raw scenario mapping (after applying dotted overrides)."""
    data = apply_assignments(data, overrides, ScenarioModel, source)
    model = validate_model(ScenarioModel, data, source)
    range_ = model.uav.range
    for index, (_, _, z) in enumerate(model.tasks):
        if z < 0:
            raise InputError(source, f"z = {z} < 0: tasks lie above the ground", ["tasks", index])
        if z > range_:
            raise InputError(
                source,
                f"task {index} is {z} m high, above the UAV range {range_} m: "
                "no ground point reaches it",
                ["tasks", index],
            )
    uavs = model.carrier.uavs
    if uavs is not None and uavs < len(model.tasks):
        raise InputError(
            source, f"{uavs} UAVs are fewer than the {len(model.tasks)} tasks", ["carrier", "uavs"]
        )
    return model.to_scenario()


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Load and validate a scenario file; ``overrides`` are ``KEY=VALUE`` strings."""
    path = Path(path)
    data = load_yaml_mapping(path)
    assignments = [parse_assignment(text) for text in overrides]
    return scenario_from_mapping(data, str(path), assignments)


def parse_scenario_text(text: str, source: str = "<scenario>") -> Scenario:
    """Validate scenario YAML given as text (used by tests and importers)."""
    return scenario_from_mapping(parse_yaml_mapping(text, source), source)


def scenario_to_mapping(scenario: Scenario) -> dict[str, Any]:
    """The scenario as the plain mapping of the file format."""
    c, u = scenario.carrier, scenario.uav
    return {
        "name": scenario.name,
        "carrier": {
            "start": list(c.start),
            "heading": c.heading,
            "max_speed": c.max_speed,
            "acceleration": c.acceleration,
            "turn_rate": c.turn_rate,
            "unload_time": c.unload_time,
            "unload": c.unload,
            "uavs": c.uavs,
        },
        "uav": {"speed": u.speed, "range": u.range, "battery": u.battery},
        "tasks": [list(task) for task in scenario.tasks],
    }


def dump_scenario(scenario: Scenario, path: str | Path, comment: str = "") -> None:
    """Write a scenario file; ``comment`` lines go on top as YAML comments."""
    header = "".join(f"# {line}\n" if line else "#\n" for line in comment.splitlines())
    body = yaml.safe_dump(scenario_to_mapping(scenario), sort_keys=False, default_flow_style=None)
    write_text_atomic(path, header + body, what="the scenario")
