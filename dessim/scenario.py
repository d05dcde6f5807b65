"""The mission scenario: one carrier robot (CR), its UAVs and their 3D tasks.

Units throughout dessim: metres, seconds, radians (heading 0 = +x,
counter-clockwise positive). The carrier lives on the ground plane z = 0; a task
is a point (x, y, z) with z ≥ 0. The types here are frozen and already valid;
:mod:`dessim.scenario_file` builds them from YAML and reports bad input.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
import numpy.typing as npt

UnloadMode = Literal["per_stop", "per_uav"]
BatteryModel = Literal["distance", "endurance"]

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


@dataclass(frozen=True)
class UAVSpec:
    """Every UAV is the same: cruise speed v_R and range d_max on one battery."""

    speed: float  # v_R, m/s
    range: float  # d_max, m
    battery: BatteryModel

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

    @property
    def task_count(self) -> int:
        return len(self.tasks)

    @cached_property
    def task_array(self) -> npt.NDArray[np.float64]:
        """Tasks as an (m, 3) float array (read-only)."""
        array = np.array(self.tasks, dtype=float).reshape(-1, 3)
        array.setflags(write=False)
        return array

    def with_range(self, new_range: float) -> Scenario:
        """The same scenario with another UAV range (used for planning margins)."""
        return dataclasses.replace(self, uav=dataclasses.replace(self.uav, range=new_range))
