"""What every engine reports: stop timings and per-UAV results.

The closed form (:mod:`dessim.schedule`), the batch engine (:mod:`dessim.batch`) and the
SimPy model (:mod:`dessim.simulation`) describe one mission in these records, for every
kind of mission. A deploy UAV's flight ends at its task (``arrival``) or where its
battery ran dry (``failed_at``); a collect UAV's (:class:`CollectUAV`) ends when it is
stowed on the carrier again or lost. Times are seconds from the mission start,
positions metres, energy a fraction of a full battery.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from dessim.scenario import Point2, Point3


@dataclass(frozen=True)
class StopTiming:
    """When the carrier reaches a stop and when it leaves (seconds)."""

    position: Point2
    arrive: float
    depart: float


@dataclass(frozen=True)
class UAVResult:
    """One UAV's flight: launch, arrival (None if it ran dry) and where it failed.

    In a collect mission ``arrival`` is the end of the UAV's landing and ``failed_at``
    its loss. The closed form and the SimPy model both report their UAVs in this type.
    """

    uav: int
    task: int
    stop: int
    launch: float
    arrival: float | None
    failed_at: float | None
    failure_position: Point3 | None
    energy_left: float  # fraction of a full battery

    @property
    def end(self) -> float:
        """When this UAV's flight ended, by arrival or by depletion."""
        return self.arrival if self.arrival is not None else float(self.failed_at or 0.0)

    def to_dict(self) -> dict[str, Any]:
        return {
            "uav": self.uav,
            "task": self.task,
            "stop": self.stop,
            "launch": self.launch,
            "arrival": self.arrival,
            "failed_at": self.failed_at,
            "failure_position": (
                list(self.failure_position) if self.failure_position is not None else None
            ),
            "energy_left": self.energy_left,
        }


@dataclass(frozen=True)
class CollectUAV:
    """One UAV of a collect mission (times in s from the mission start, None if not reached).

    ``served`` is its arrival at the task (service begins), ``returning`` the end of
    the service, ``reached`` its arrival at the recovery stop's ground point,
    ``landing`` the start and ``stowed`` the end of its landing. A lost UAV has
    ``lost_at`` = launch + endurance and ``lost_position``.
    """

    uav: int
    task: int
    stop: int
    recover_stop: int
    launch: float
    served: float | None
    returning: float | None
    reached: float | None
    landing: float | None
    stowed: float | None
    lost_at: float | None
    lost_position: Point3 | None
    endurance: float

    @property
    def lost(self) -> bool:
        return self.lost_at is not None

    @property
    def end(self) -> float:
        """When this UAV's mission ended: stowed, or lost."""
        return self.stowed if self.stowed is not None else float(self.lost_at or 0.0)

    @property
    def flight_time(self) -> float:
        """Seconds from launch to the end of the landing (the endurance if it was lost)."""
        return self.endurance if self.stowed is None else self.stowed - self.launch

    @property
    def airtime_fraction(self) -> float:
        """Flight time over endurance (1 for a lost UAV)."""
        return 1.0 if self.stowed is None else (self.stowed - self.launch) / self.endurance

    @property
    def energy_left(self) -> float:
        return 0.0 if self.stowed is None else max(0.0, 1.0 - self.airtime_fraction)

    def result(self) -> UAVResult:
        """The common per-UAV result: ``arrival`` is the end of the landing."""
        return UAVResult(
            self.uav,
            self.task,
            self.stop,
            self.launch,
            self.stowed,
            self.lost_at,
            self.lost_position,
            self.energy_left,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "uav": self.uav,
            "task": self.task,
            "stop": self.stop,
            "recover_stop": self.recover_stop,
            "launch": self.launch,
            "served": self.served,
            "returning": self.returning,
            "reached": self.reached,
            "landing": self.landing,
            "stowed": self.stowed,
            "lost": self.lost,
            "lost_at": self.lost_at,
            "lost_position": list(self.lost_position) if self.lost_position else None,
            "flight_time": self.flight_time,
            "energy_left": self.energy_left,
        }


@dataclass(frozen=True)
class CollectSummary:
    """What a collect mission adds to an outcome: every UAV (in launch order) and the
    carrier's waiting, the time it spent at stops after its launches until it left (s)."""

    uavs: tuple[CollectUAV, ...]
    carrier_wait_time: float

    @property
    def landed_uavs(self) -> int:
        return sum(1 for u in self.uavs if not u.lost)

    @property
    def lost_uavs(self) -> int:
        return sum(1 for u in self.uavs if u.lost)

    @property
    def max_airtime_fraction(self) -> float:
        """The largest flight time over endurance (1 when a UAV was lost)."""
        return max(u.airtime_fraction for u in self.uavs)

    def to_dict(self) -> dict[str, Any]:
        """The outcome fields of a collect mission (``simulate --json``)."""
        return {
            "mission": "collect",
            "landed_uavs": self.landed_uavs,
            "lost_uavs": self.lost_uavs,
            "carrier_wait_time": self.carrier_wait_time,
            "max_airtime_fraction": self.max_airtime_fraction,
            "uavs": [u.to_dict() for u in self.uavs],
        }
