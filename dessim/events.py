"""Mission events: what the SimPy model tells its observers.

Every event is (time in seconds, kind, entity, data). Entities are ``carrier``,
``uav/N`` (N = launch order, 0-based) and ``mission``. Kinds, in the order they
can occur: ``start``; per leg ``leg`` (the whole profile), ``turn``,
``accelerate``, ``cruise``, ``decelerate`` (phase starts; zero-length phases are
skipped), ``arrive``; per stop ``unload`` (one per unload), ``launch`` (one per
UAV), ``depart``; per UAV ``arrival`` or ``depleted``; with
``carrier.return_to_start`` a last ``leg`` (numbered one past the last stop's) and
its phases, then ``home``; finally ``end``. A collect mission
(recovered UAVs, :mod:`dessim.mission`) has per UAV ``launch``, ``serving`` (at the
task), ``returning`` (service over, flying back), ``waiting`` (over its recovery
stop, hovering), ``landing`` and ``stowed``, or ``lost`` where its battery ran dry.
docs/formats.md lists the data fields of each kind.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, NamedTuple


class Event(NamedTuple):
    """One thing that happened at a simulation time (seconds from mission start).

    A named tuple rather than a frozen dataclass: the model creates one per
    event, and tuple construction is several times cheaper.
    """

    time: float
    kind: str
    entity: str
    data: Mapping[str, Any]


Observer = Callable[[Event], None]

CARRIER = "carrier"
MISSION = "mission"


def uav_entity(uav: int) -> str:
    return f"uav/{uav}"
