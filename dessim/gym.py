"""A mission as a Gymnasium environment whose agent is the policy (extra ``gym``).

``DeployEnv(scenario, plan, noise)`` runs the mission on the SimPy model
(:func:`dessim.simulation.operate`) and stops at each of its decision events
(``arrive``, ``launch``, ``lost``, ``fault``): one :meth:`~DeployEnv.step` per
decision. ``reset(seed=s)`` draws the replication's factors and faults exactly as
``dessim simulate --seed s`` does
(:func:`dessim.api.run_factors`), so an agent that always follows the plan reproduces
``dessim simulate`` to the bit (``env.outcome`` after the last step).

- **Observation** (a ``Box`` of :data:`OBSERVATION_FIELDS`): the clock (s), the
  carrier's x, y (m), heading (rad) and whether it moves, the UAVs aboard and the spares
  among them, the fractions of tasks served, flying, given up and still to launch, the
  mean UAV and carrier speed factors realised so far (1 before any), and the decision's
  kind, one-hot. Nothing in it is a draw still to come.
- **Actions** (``Discrete(4)``, :data:`ACTIONS`): 0 follow the plan; 1 send a spare UAV
  to the task of the decision's failed UAV (from this stop, or the next); 2 wait τ
  where it is; 3 abort the decision's UAV (it lands where it is). An action that does
  not apply (no failed UAV, no spare aboard, no UAV in flight) is followed as 0, and the
  step's ``info["applied"]`` is False.
- **Reward**: minus the seconds elapsed since the previous decision (the first step's
  since the start: an episode's rewards add up to minus the makespan), and at the end minus
  :attr:`DeployEnv.given_up_penalty` (s, default 100) per task not served.

Each step replays the run from its start with the actions so far (the model is
deterministic given the seed), so an episode of n decisions costs n partial runs: fine
for missions of tens of tasks, and it keeps the environment a plain function of
(seed, actions). Deploy missions only, like every policy that acts.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from dessim.api import run_factors
from dessim.noise import NO_NOISE, Factors, NoiseSpec
from dessim.plan import Plan
from dessim.policy import DECISION_KINDS, Action, Decision, MissionState
from dessim.scenario import Scenario
from dessim.simulation import OperationsOutcome, Snapshot, operate

#: The actions, by index.
ACTIONS = ("follow_plan", "spare", "wait", "abort")
#: What each entry of an observation is.
OBSERVATION_FIELDS = (
    "time",
    "carrier_x",
    "carrier_y",
    "carrier_heading",
    "carrier_moving",
    "aboard",
    "spares_aboard",
    "served",
    "flying",
    "given_up",
    "pending",
    "uav_factor",
    "leg_factor",
    *(f"kind_{kind}" for kind in DECISION_KINDS),
)

ObsType = npt.NDArray[np.float64]


class _Pause(Exception):
    """Raised by the replaying policy at the decision the agent must answer."""

    def __init__(self, decision: Decision, snapshot: Snapshot) -> None:
        self.decision, self.snapshot = decision, snapshot


class _Replay:
    """A policy that answers with the agent's actions so far, then pauses the run."""

    def __init__(self, actions: Sequence[int], env: DeployEnv) -> None:
        self.actions, self.env, self.asked = actions, env, 0
        self.applied: list[bool] = []

    def decide(self, decision: Decision, state: MissionState) -> Action:
        snapshot = cast(Snapshot, state)
        if self.asked == len(self.actions):
            raise _Pause(decision, snapshot)
        choice = self.actions[self.asked]
        self.asked += 1
        action = self.env.action_for(choice, decision, snapshot)
        self.applied.append(action is not None or choice == 0)
        return Action.FOLLOW_PLAN if action is None else action


class DeployEnv(gym.Env[ObsType, np.int64]):
    """A deploy mission, one step per decision event (module docstring)."""

    def __init__(
        self,
        scenario: Scenario,
        plan: Plan,
        noise: NoiseSpec = NO_NOISE,
        given_up_penalty: float = 100.0,
    ) -> None:
        if scenario.mission != "deploy":
            raise ValueError("dessim.gym runs deploy missions only")
        self.metadata = {"render_modes": []}
        self.scenario, self.plan, self.noise = scenario, plan, noise
        self.given_up_penalty = float(given_up_penalty)
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.observation_space = spaces.Box(
            low=-np.inf, high=np.inf, shape=(len(OBSERVATION_FIELDS),), dtype=np.float64
        )
        self.factors: Factors | None = None
        self.actions: list[int] = []
        self.clock = 0.0
        self.outcome: OperationsOutcome | None = None
        self.seed_value: int | None = None

    def action_for(self, choice: int, decision: Decision, snapshot: Snapshot) -> Action | None:
        """The model's action for the agent's ``choice``, or None when it does not apply."""
        name = ACTIONS[int(choice)]
        uavs = [u for u in snapshot.uavs if u.uav in decision.uavs]
        if name == "spare":
            tasks = [u.task for u in uavs if u.task in snapshot.tasks_given_up]
            if tasks and snapshot.spares_aboard > 0:
                return Action.spare(tasks[0])
        elif name == "wait":
            if not snapshot.carrier_moving:
                return Action.wait(self.scenario.carrier.unload_time)
        elif name == "abort":
            flying = [u.uav for u in uavs if u.status == "flying"]
            if flying:
                return Action.abort(flying[0])
        return None

    def _run(self) -> tuple[_Pause | None, _Replay]:
        replay = _Replay(self.actions, self)
        try:
            self.outcome = operate(self.scenario, self.plan, self.factors, replay, noise=self.noise)
        except _Pause as pause:
            return pause, replay
        return None, replay

    def _observe(self, pause: _Pause) -> ObsType:
        s = pause.snapshot
        m = max(self.scenario.task_count, 1)
        uav = list(s.realised_uav_factors.values())
        legs = list(s.realised_leg_factors)
        values = [
            s.time,
            s.carrier_position[0],
            s.carrier_position[1],
            s.carrier_heading,
            float(s.carrier_moving),
            float(s.aboard),
            float(s.spares_aboard),
            len(s.tasks_done) / m,
            len(s.tasks_flying) / m,
            len(s.tasks_given_up) / m,
            len(s.tasks_pending) / m,
            float(np.mean(uav)) if uav else 1.0,
            float(np.mean(legs)) if legs else 1.0,
            *(float(pause.decision.kind == kind) for kind in DECISION_KINDS),
        ]
        return np.array(values, dtype=np.float64)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsType, dict[str, Any]]:
        super().reset(seed=seed)
        self.seed_value = seed if seed is not None else int(self.np_random.integers(2**63))
        self.factors = run_factors(self.noise, self.seed_value, self.scenario.task_count)
        self.actions, self.clock, self.outcome = [], 0.0, None
        pause, _ = self._run()
        if pause is None:  # a mission with no decision at all
            return np.zeros(len(OBSERVATION_FIELDS)), {"done_at_reset": True}
        return self._observe(pause), {"decision": pause.decision.kind}

    def step(self, action: np.int64 | int) -> tuple[ObsType, float, bool, bool, dict[str, Any]]:
        if not self.action_space.contains(np.int64(action)):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        self.actions.append(int(action))
        pause, replay = self._run()
        applied = replay.applied[-1] if replay.applied else True
        if pause is None:
            outcome = cast(OperationsOutcome, self.outcome)
            elapsed = outcome.makespan - self.clock
            missed = outcome.task_count - outcome.tasks_served
            reward = -elapsed - self.given_up_penalty * missed
            self.clock = outcome.makespan
            info = {"applied": applied, "outcome": outcome}
            return np.zeros(len(OBSERVATION_FIELDS)), reward, True, False, info
        reward = -(pause.decision.time - self.clock)
        self.clock = pause.decision.time
        info = {"applied": applied, "decision": pause.decision.kind}
        return self._observe(pause), reward, False, False, info
