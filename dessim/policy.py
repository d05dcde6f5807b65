"""Decision points of the SimPy model: where a policy is asked what to do next.

The carrier of the discrete-event model (:mod:`dessim.simulation`) reaches a
*decision event* when it arrives at a stop (``arrive``), after each launch (``launch``),
after each landing (``landing``) and when a UAV is lost or runs dry (``lost``). At each it
asks its :class:`Policy`, with the :class:`Decision` (what happened, when, where) and a
read-only :class:`MissionState` of the run so far, what to do next, and the policy
answers with an :class:`Action`. The default policy, :class:`FollowPlan`, answers
:attr:`Action.FOLLOW_PLAN` every time: the model then runs the plan as given, which is
today's behaviour bit for bit. This module is the hook only; the state never exposes
the replication's random factors, so a policy cannot read what is still to come.
Times are seconds from the mission start.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from typing import NamedTuple, Protocol, runtime_checkable

#: The decision events, in the order they can occur at a stop.
DECISION_KINDS = ("arrive", "launch", "landing", "lost")


class Decision(NamedTuple):
    """A decision event: its kind (one of :data:`DECISION_KINDS`), the simulation time (s),
    the stop it happened at (None for a loss away from one) and the UAVs concerned."""

    kind: str
    time: float
    stop: int | None
    uavs: tuple[int, ...] = ()


class Action(enum.Enum):
    """What the carrier does next. Only following the plan exists yet."""

    FOLLOW_PLAN = "follow_plan"


class MissionState(Protocol):
    """What a policy may see of a run: what has happened so far, never a future draw."""

    @property
    def time(self) -> float:
        """The simulation clock (s)."""
        ...

    @property
    def stop(self) -> int | None:
        """The stop the carrier is at or last left (None before the first)."""
        ...

    @property
    def uav_status(self) -> Sequence[str]:
        """Per UAV (launch order): ``carried``, ``flying``, ``arrived``, ``depleted``,
        ``hovering``, ``landing``, ``stowed`` or ``lost``."""
        ...


@runtime_checkable
class Policy(Protocol):
    """Asked at every decision event what the carrier does next."""

    def decide(self, decision: Decision, state: MissionState) -> Action: ...


class FollowPlan:
    """The default policy: follow the plan, whatever happens (open loop)."""

    def decide(self, decision: Decision, state: MissionState) -> Action:
        return Action.FOLLOW_PLAN

    def __repr__(self) -> str:
        return "FollowPlan()"


#: The one default policy object; the model skips asking it (it always follows the plan).
FOLLOW_PLAN = FollowPlan()
