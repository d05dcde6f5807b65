"""The plan check: whether a plan fits its scenario, before any engine runs it.

Structural checks (every task exactly once, valid indices, finite positions, enough
UAVs aboard) and, in a collect mission, the recoveries: every UAV recovered once, at or
after the stop that launched it, and stowed within its endurance when nothing is noisy
(the closed form of :mod:`dessim.schedule` decides that). Refusals are
:class:`~dessim.errors.InputError` naming the plan field.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from dessim.errors import InputError
from dessim.mission import leg_profiles
from dessim.plan import Plan
from dessim.scenario import Scenario
from dessim.schedule import evaluate
from dessim.site import UnreachableStop, site_of


def check_plan(plan: Plan, scenario: Scenario, source: str = "<plan>") -> None:
    """Refuse a plan that does not fit the scenario: every task exactly once, valid indices;
    in a collect mission also every UAV recovered once, at or after its launch, within its
    endurance without noise (:func:`check_recoveries`)."""
    collect = scenario.mission == "collect"
    seen: dict[int, int] = {}
    for stop_index, stop in enumerate(plan.stops):
        if stop.recover and not collect:
            raise InputError(
                source,
                "recover is only for a collect mission (mission: collect)",
                ["stops", stop_index, "recover"],
            )
        if not stop.tasks and not (collect and stop.recover):
            message = (
                "a stop must launch or recover at least one UAV"
                if collect
                else "a stop must unload at least one task"
            )
            raise InputError(source, message, ["stops", stop_index])
        for slot, task in enumerate(stop.tasks):
            where: list[str | int] = ["stops", stop_index, "tasks", slot]
            if not 0 <= task < scenario.task_count:
                raise InputError(
                    source,
                    f"task {task} does not exist (the scenario has {scenario.task_count})",
                    where,
                )
            if task in seen:
                raise InputError(
                    source, f"task {task} is served twice (also at stop {seen[task]})", where
                )
            seen[task] = stop_index
        if not all(math.isfinite(c) for c in stop.position):
            raise InputError(source, "position must be finite", ["stops", stop_index, "position"])
    missing = sorted(set(range(scenario.task_count)) - set(seen))
    if missing:
        raise InputError(source, f"tasks {missing} are not served by any stop", ["stops"])
    if scenario.carrier.uavs < scenario.task_count:
        raise InputError(source, "the carrier carries fewer UAVs than there are tasks")
    if scenario.obstacles:
        check_site(plan, scenario, source)
    if collect:
        check_recoveries(plan, scenario, seen, source)


def check_site(plan: Plan, scenario: Scenario, source: str) -> None:
    """With obstacles: every stop in the carrier's free space, and every leg drivable."""
    site = site_of(scenario)
    for stop_index, stop in enumerate(plan.stops):
        problem = site.stop_problem(stop.position)
        if problem is not None:
            raise InputError(
                source, f"stop {stop_index} at {problem}", ["stops", stop_index, "position"]
            )
    try:
        leg_profiles(scenario, plan)
    except UnreachableStop as error:
        raise InputError(source, str(error), ["stops"]) from None


def check_recoveries(
    plan: Plan, scenario: Scenario, launched_at: Mapping[int, int], source: str
) -> None:
    """A collect plan's recoveries: each UAV lands once, at a stop j ≥ the stop that
    launched it, and without noise no UAV's flight time (launch to landing complete,
    hovering and queueing included) exceeds its endurance."""
    recovered: dict[int, int] = {}
    for stop_index, stop in enumerate(plan.stops):
        for slot, task in enumerate(stop.recover):
            where: list[str | int] = ["stops", stop_index, "recover", slot]
            if not 0 <= task < scenario.task_count:
                raise InputError(
                    source,
                    f"task {task} does not exist (the scenario has {scenario.task_count})",
                    where,
                )
            if task in recovered:
                raise InputError(
                    source,
                    f"the UAV of task {task} is recovered twice (also at stop {recovered[task]})",
                    where,
                )
            if launched_at[task] > stop_index:
                raise InputError(
                    source,
                    f"the UAV of task {task} is recovered at stop {stop_index}, before its "
                    f"launch at stop {launched_at[task]}",
                    where,
                )
            recovered[task] = stop_index
    never = sorted(set(range(scenario.task_count)) - set(recovered))
    if never:
        raise InputError(source, f"the UAVs of tasks {never} are never recovered", ["stops"])
    schedule = evaluate(scenario, plan)
    assert schedule.collect is not None
    for uav in schedule.collect.uavs:
        if uav.lost:
            raise InputError(
                source,
                f"without noise the UAV of task {uav.task} cannot be stowed within its "
                f"endurance of {scenario.uav.endurance:.6g} s (out, service, back, hovering "
                f"and landing): it is lost at {uav.lost_at:.6g} s",
                ["stops", recovered[uav.task], "recover"],
            )
