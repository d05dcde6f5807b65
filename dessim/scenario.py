"""The mission scenario: one carrier robot (CR), its UAVs and their 3D tasks.

Units throughout dessim: metres, seconds, radians (heading 0 = +x,
counter-clockwise positive). The carrier lives on the ground plane z = 0; a task
is a point (x, y, z) with z ≥ 0. The types here are frozen and already valid:
build them from YAML with :func:`dessim.scenario_file.load_scenario`, or in Python
with :meth:`Scenario.create`, which takes the file's sections as mappings, fills
in the file's defaults and runs the file's validation (one path for both).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

UnloadMode = Literal["per_stop", "per_uav"]
BatteryModel = Literal["distance", "endurance"]
MissionKind = Literal["deploy", "collect"]

Point2 = tuple[float, float]
Point3 = tuple[float, float, float]


@dataclass(frozen=True)
class CarrierSpec:
    """The ground carrier robot: start pose, speed limits and unloading."""

    start: Point2
    heading: float
    max_speed: float  # v_C^max, m/s
    acceleration: float  # a_C, m/s^2 (deceleration is the same)
    turn_rate: float  # ω_C, rad/s
    unload_time: float  # τ, s
    unload: UnloadMode
    uavs: int
    #: Whether the mission ends with the carrier back at ``start`` (any heading): the
    #: makespan is then at least the time it gets there after its last stop.
    return_to_start: bool = False
    #: Seconds to land and stow one UAV on the pad (collect missions).
    recover_time: float = 0.0


@dataclass(frozen=True)
class UAVSpec:
    """Every UAV is the same: cruise speed v_R and range d_max on one battery."""

    speed: float  # v_R, m/s
    range: float  # d_max, m
    battery: BatteryModel
    #: Seconds each UAV serves its task airborne (collect missions): one number for
    #: every task, or one per task (a tuple of the scenario's task count).
    service_time: float | tuple[float, ...] = 0.0

    @property
    def endurance(self) -> float:
        """Seconds of flight on a full battery under the endurance model."""
        return self.range / self.speed


@dataclass(frozen=True)
class Scenario:
    """A complete mission: the carrier, the UAVs and the tasks (0-based indices)."""

    name: str
    carrier: CarrierSpec
    uav: UAVSpec
    tasks: tuple[Point3, ...]
    #: ``deploy`` (the paper's mission: UAVs fly to their tasks and stay) or ``collect``
    #: (they serve their tasks and land on the carrier again at their recovery stops).
    mission: MissionKind = "deploy"

    @classmethod
    def create(
        cls,
        tasks: Sequence[Sequence[float]],
        carrier: Mapping[str, Any],
        uav: Mapping[str, Any],
        name: str | None = None,
        mission: str | None = None,
    ) -> Scenario:
        """A validated scenario from the sections of a scenario file, given in Python.

        ``tasks`` are ``(x, y, z)`` in metres; ``carrier`` and ``uav`` take the
        keys of docs/formats.md (``max_speed``, ``acceleration``, ``turn_rate``,
        ``unload_time``; ``speed``, ``range``) with the file's defaults for the
        rest (start (0, 0), heading 0, ``per_stop`` unloading, one UAV per task,
        ``distance`` battery, a ``deploy`` mission). Bad values raise
        :class:`~dessim.errors.InputError` with the message a file would get, naming
        ``Scenario`` as the source.
        """
        from dessim.scenario_file import plain_data, scenario_from_mapping

        data: dict[str, Any] = {
            "carrier": plain_data(carrier),
            "uav": plain_data(uav),
            "tasks": plain_data(tasks),
        }
        if name is not None:
            data["name"] = name
        if mission is not None:
            data["mission"] = mission
        return scenario_from_mapping(data, "Scenario")

    @property
    def task_count(self) -> int:
        return len(self.tasks)

    @cached_property
    def task_array(self) -> npt.NDArray[np.float64]:
        """Tasks as an (m, 3) float array (read-only)."""
        array = np.array(self.tasks, dtype=float).reshape(-1, 3)
        array.setflags(write=False)
        return array

    @property
    def is_collect(self) -> bool:
        return self.mission == "collect"

    @cached_property
    def service_times(self) -> tuple[float, ...]:
        """Each task's nominal service time (s), whether given once or per task."""
        value = self.uav.service_time
        if isinstance(value, tuple):
            return value
        return (float(value),) * self.task_count

    def with_range(self, new_range: float) -> Scenario:
        """The same scenario with another UAV range (used for planning margins)."""
        return dataclasses.replace(self, uav=dataclasses.replace(self.uav, range=new_range))
