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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, NamedTuple, Protocol, runtime_checkable

if TYPE_CHECKING:
    from dessim.noise import NoiseSpec
    from dessim.scenario import Scenario

#: The decision events, in the order they can occur at a stop; ``fault`` is a launch
#: failure or a carrier breakdown (a UAV failure in flight is ``lost``), asked by the
#: SimPy model (:mod:`dessim.simulation`) in an operated deploy run only.
DECISION_KINDS = ("arrive", "launch", "landing", "lost", "fault")


class Decision(NamedTuple):
    """A decision event: its kind (one of :data:`DECISION_KINDS`), the simulation time (s),
    the stop it happened at (None for a loss away from one) and the UAVs concerned."""

    kind: str
    time: float
    stop: int | None
    uavs: tuple[int, ...] = ()


@dataclass(frozen=True)
class Action:
    """What the carrier does next (:data:`ACTION_KINDS`). Build one with the class methods;
    :attr:`FOLLOW_PLAN` is the one "carry on" answer.

    - ``follow_plan``: carry on with the plan as it stands;
    - ``replan``: replace the rest of the plan (every task not yet launched) with
      ``stops``, each ``(position, tasks)``; the carrier drives to them in order, from
      where it is (a stop at its own position costs no drive);
    - ``wait``: the carrier waits ``seconds`` where it is before it goes on;
    - ``move_stop``: the next stop the carrier launches from (the current one, when it is
      at a stop with UAVs still to launch) moves to ``position``;
    - ``spare``: a spare UAV flies to ``task``, from the current stop at once when the
      carrier is at one, else from the next stop;
    - ``abort``: UAV ``uav`` ends its flight where it is (it lands there; its task is
      not served by it).

    An action the run cannot carry out (no spare aboard, a task already served, a UAV not
    flying) raises :class:`ValueError`: a policy's bug, not bad input.
    """

    kind: str
    stops: tuple[tuple[tuple[float, float], tuple[int, ...]], ...] = ()
    seconds: float = 0.0
    position: tuple[float, float] | None = None
    task: int | None = None
    uav: int | None = None

    FOLLOW_PLAN: ClassVar[Action]

    @staticmethod
    def replan(stops: Sequence[tuple[Sequence[float], Sequence[int]]]) -> Action:
        return Action(
            "replan",
            stops=tuple(
                ((float(p[0]), float(p[1])), tuple(int(t) for t in tasks)) for p, tasks in stops
            ),
        )

    @staticmethod
    def wait(seconds: float) -> Action:
        return Action("wait", seconds=float(seconds))

    @staticmethod
    def move_stop(position: Sequence[float]) -> Action:
        return Action("move_stop", position=(float(position[0]), float(position[1])))

    @staticmethod
    def spare(task: int) -> Action:
        return Action("spare", task=int(task))

    @staticmethod
    def abort(uav: int) -> Action:
        return Action("abort", uav=int(uav))


Action.FOLLOW_PLAN = Action("follow_plan")

#: The kinds of :class:`Action`.
ACTION_KINDS = ("follow_plan", "replan", "wait", "move_stop", "spare", "abort")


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


class UAVState(Protocol):
    """One launched UAV in an :class:`OperationsState`."""

    @property
    def uav(self) -> int: ...
    @property
    def task(self) -> int: ...
    @property
    def status(self) -> str: ...
    @property
    def position(self) -> tuple[float, float, float]: ...
    @property
    def energy(self) -> float: ...
    @property
    def launch(self) -> float: ...


class OperationsState(MissionState, Protocol):
    """What the SimPy model (:mod:`dessim.simulation`) shows a policy of a deploy run: the carrier's
    pose, every launched UAV (status, position, energy left), the tasks done, in flight,
    given up and still to launch (``route``, the rest of the plan), the spares aboard,
    the speed factors realised so far, the scenario and the noise *model* (its
    distributions, never a draw)."""

    @property
    def carrier_position(self) -> tuple[float, float]: ...
    @property
    def carrier_heading(self) -> float: ...
    @property
    def carrier_moving(self) -> bool: ...
    @property
    def uavs(self) -> Sequence[UAVState]: ...
    @property
    def aboard(self) -> int: ...
    @property
    def spares_aboard(self) -> int: ...
    @property
    def route(self) -> Sequence[tuple[tuple[float, float], tuple[int, ...]]]: ...
    @property
    def tasks_done(self) -> frozenset[int]: ...
    @property
    def tasks_flying(self) -> frozenset[int]: ...
    @property
    def tasks_given_up(self) -> frozenset[int]: ...
    @property
    def tasks_pending(self) -> tuple[int, ...]: ...
    @property
    def realised_uav_factors(self) -> Mapping[int, float]: ...
    @property
    def realised_leg_factors(self) -> Sequence[float]: ...
    @property
    def scenario(self) -> Scenario: ...
    @property
    def noise(self) -> NoiseSpec: ...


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
