"""The ``replan`` policy: re-plan the tasks not yet launched when the world has moved on.

At every stop (``arrive``) and after every fault or lost UAV, ``replan`` plans the tasks
not yet launched again, from the carrier's current position and heading, with a planner
of :mod:`planners` (``params.planner``, default ``tsp``; ``params.margin`` is passed on),
under speeds **re-estimated from the realised factors**: the estimator is the mean of the
speed factors realised so far (UAV flights that ended, at their task, run dry or
failed; carrier legs driven to the end), 1 before any, times the nominal v_R and
v_C^max. For an ``endurance`` battery the reach scales with the estimated UAV speed as well.

It re-plans only once something differs from the plan's world (a realised factor ≠ 1 or
a fault so far), and it adopts the new plan only if the closed form
(:func:`dessim.schedule.evaluate`) predicts, under the same estimates, that it ends no
later than the rest of the current plan and that every flight of it fits the estimated
reach when the current one does not: with noise and faults off it therefore never acts
(and equals ``open_loop``). A task that is out of reach even from under it under the
estimate is left out of the sub-problem and stays where the plan had it. Collect
missions are not re-planned (policies act on deploy missions only: dessim.simulation).
Times are seconds, positions metres.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, cast

from dessim.errors import InputError
from dessim.kinematics import flight_distance, within_range
from dessim.noise import NoiseSpec
from dessim.plan import Plan, Stop
from dessim.policy import Action, Decision, MissionState, OperationsState
from dessim.scenario import Scenario
from dessim.schedule import evaluate
from policies.registry import check_params


def estimated_scenario(ops: OperationsState, tasks: list[int]) -> Scenario:
    """The sub-problem of ``tasks`` from the carrier's pose, at the estimated speeds."""
    scenario = ops.scenario
    uav_factors = list(ops.realised_uav_factors.values())
    leg_factors = list(ops.realised_leg_factors)
    uav_factor = sum(uav_factors) / len(uav_factors) if uav_factors else 1.0
    leg_factor = sum(leg_factors) / len(leg_factors) if leg_factors else 1.0
    uav = scenario.uav
    range_ = uav.range * uav_factor if uav.battery == "endurance" else uav.range
    carrier = dataclasses.replace(
        scenario.carrier,
        start=ops.carrier_position,
        heading=ops.carrier_heading,
        max_speed=scenario.carrier.max_speed * leg_factor,
        uavs=max(len(tasks), 1),
        return_to_start=False,
    )
    return dataclasses.replace(
        scenario,
        carrier=carrier,
        uav=dataclasses.replace(uav, speed=uav.speed * uav_factor, range=range_),
        tasks=tuple(scenario.tasks[t] for t in tasks),
    )


class Replan:
    """Re-plan the tasks not yet launched, at every stop and after every fault."""

    name = "replan"
    description = "re-plan the tasks not yet launched at each stop and fault (params.planner)"
    decision_kinds = frozenset({"arrive", "fault", "lost"})

    def __init__(self, params: Mapping[str, Any], noise: NoiseSpec) -> None:
        checked = check_params(params, {"planner": str, "margin": (int, float)})
        from planners.registry import planner_class

        self.planner = str(checked.get("planner", "tsp"))
        planner_class(self.planner, "policy_params")  # an unknown planner is refused now
        self.margin = float(checked.get("margin", 0.0))
        if not 0.0 <= self.margin < 1.0:
            raise InputError(
                "policy_params", f"margin must lie in [0, 1), got {self.margin:g}", ["margin"]
            )
        #: How many times it planned, and how many plans it adopted.
        self.replans = 0
        self.adopted = 0
        self.just_adopted = False

    def begin(self) -> None:
        """A new replication."""
        self.just_adopted = False

    def decide(self, decision: Decision, state: MissionState) -> Action:
        ops = cast(OperationsState, state)
        if self.just_adopted and decision.kind == "arrive":
            # The first stop of a plan just adopted is flown as planned (no chase of a
            # moving optimum from stop to stop).
            self.just_adopted = False
            return Action.FOLLOW_PLAN
        if ops.carrier_moving or not ops.route or ops.route[0][0] != ops.carrier_position:
            return Action.FOLLOW_PLAN  # plans from a stop; a leg under way is finished first
        nominal = all(f == 1.0 for f in ops.realised_uav_factors.values()) and all(
            f == 1.0 for f in ops.realised_leg_factors
        )
        faulted = bool(ops.tasks_given_up) or any(u.status == "failed" for u in ops.uavs)
        if nominal and not faulted:
            return Action.FOLLOW_PLAN
        pending = list(ops.tasks_pending)
        if not pending:
            return Action.FOLLOW_PLAN
        sub = estimated_scenario(ops, pending)
        reachable = [i for i, task in enumerate(sub.tasks) if task[2] <= sub.uav.range]
        if len(reachable) < len(pending):
            return Action.FOLLOW_PLAN  # some task is beyond the estimated reach anyway
        from planners.api import make_plan

        self.replans += 1
        try:
            result = make_plan(sub, self.planner, {"margin": self.margin})
        except InputError:
            return Action.FOLLOW_PLAN
        new = result.plan
        index = {t: i for i, t in enumerate(pending)}
        current = Plan(
            "current",
            "current",
            tuple(Stop(p, tuple(index[t] for t in ts)) for p, ts in ops.route if ts),
        )
        if not current.stops:
            return Action.FOLLOW_PLAN
        if _fits(sub, current) and evaluate(sub, current).makespan <= evaluate(sub, new).makespan:
            return Action.FOLLOW_PLAN
        if not _fits(sub, new):
            return Action.FOLLOW_PLAN
        self.adopted += 1
        self.just_adopted = True
        return Action.replan(
            [(stop.position, [pending[t] for t in stop.tasks]) for stop in new.stops]
        )


def _fits(scenario: Scenario, plan: Plan) -> bool:
    """Whether every flight of ``plan`` is within the scenario's (estimated) reach."""
    return all(
        within_range(flight_distance(stop.position, scenario.tasks[t]), scenario.uav.range)
        for stop in plan.stops
        for t in stop.tasks
    )
