"""``exact``: branch and bound over every stop structure of a small mission.

A structure is an ordered partition of the tasks into stops (which tasks share a
stop, and the order of the stops). ``exact`` enumerates them depth first, one
stop at a time, and for each complete structure optimises the stop positions
continuously (:func:`planners.stop_positions.optimise_route`, SLSQP from two
start layouts). Branches are cut with a lower bound that holds for every
completion of a partial structure (see :func:`ExactSearch.extend`), against an
incumbent from ``refine`` (started, like ``refine`` itself, from the best baseline of
:mod:`planners.baselines`). Makespans are the closed form of eq. (1)–(2); seconds
and metres.

What it guarantees:

- every ordered partition whose stops can each reach all their tasks is either
  position-optimised or proven by a valid lower bound to be no better than the
  incumbent;
- the result is never worse than ``refine`` run with ``incumbent_iterations``
  iterations, and so never worse than the best of lee2016, tsp and nearest
  (after the enumeration, ``refine`` is run once more from the best plan found,
  with another seed, and kept if it improves it);
- it refuses missions of more than ``max_tasks`` tasks (default 7: 47,293
  ordered partitions) with an :class:`~dessim.errors.InputError`;
- it stops enumerating after ``time_limit`` seconds (default 7 s of this
  process's CPU time, counted from the start of planning, so that other load on a
  shared machine does not cut the search short; the search runs single-threaded)
  and returns the best plan found; the plan's ``stats`` say whether the
  enumeration finished (``proven`` 1) or was cut short (``proven`` 0), and how
  many structures were optimised and pruned.

What it does NOT guarantee: global optimality. For a fixed structure the
position problem is non-convex (turn angles, the concave drive time), and SLSQP
finds a local optimum from each start, so the figure is the best known, not a
certified optimum. With ``per_uav`` unloading the UAVs of a stop leave
longest-flight-first at the found positions (optimal for those positions), and
positions and order are alternated a few rounds; that is a local method too.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from dessim.errors import InputError
from dessim.kinematics import drive_time, reach_radii, unload_duration
from dessim.plan import Stop
from dessim.scenario import Scenario
from planners.base import PlannerParams
from planners.baselines import best_baseline, plan_makespan, stops_in_range
from planners.bounds import task_lower_bound
from planners.refine import RefineParams, refine_route
from planners.stop_positions import (
    FloatArray,
    Group,
    minimax_point,
    optimise_route,
    retreat,
    single_threaded,
    unloading_order,
)

#: A structure whose first optimisation comes within this fraction of the incumbent is
#: optimised again from a second start layout (the minimax points of its stops).
SECOND_START_WITHIN = 0.05
#: A branch is cut when its lower bound comes within this many seconds of the incumbent
#: (a time tolerance of the search, not a range slack).
PRUNE_TOLERANCE = 1e-9
#: per_uav: most rounds of re-ordering a structure's UAVs and re-optimising its positions.
ORDER_ROUNDS = 3


@dataclass(frozen=True)
class ExactParams(PlannerParams):
    """``max_tasks``: refuse larger missions; ``incumbent_iterations``: refine iterations for
    the first incumbent; ``position_iterations``: SLSQP iterations per structure and start;
    ``time_limit``: seconds after which the enumeration stops (the plan is then not proven
    to be the best the enumeration can find; ``stats.proven`` is 0)."""

    max_tasks: int = 7
    incumbent_iterations: int = 40
    position_iterations: int = 60
    time_limit: float = 7.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.max_tasks < 1:
            raise ValueError(f"max_tasks must be ≥ 1, got {self.max_tasks}")
        if self.incumbent_iterations < 0 or self.position_iterations < 1:
            raise ValueError("incumbent_iterations must be ≥ 0 and position_iterations ≥ 1")
        if not self.time_limit > 0.0:
            raise ValueError(f"time_limit must be > 0, got {self.time_limit}")


def members(mask: int) -> Group:
    return tuple(q for q in range(mask.bit_length()) if mask >> q & 1)


class ExactSearch:
    """Depth-first branch and bound over ordered partitions (tasks as bit masks)."""

    def __init__(self, scenario: Scenario, params: ExactParams, deadline: float = math.inf) -> None:
        self.scenario = scenario
        self.params = params
        #: ``time.process_time()`` value (CPU s) after which no further structure is optimised.
        self.deadline = deadline
        self.complete = True
        carrier, uav = scenario.carrier, scenario.uav
        tasks = scenario.task_array
        m = scenario.task_count
        self.m = m
        xy, z = tasks[:, :2], tasks[:, 2]
        self.z = z
        reach = reach_radii(z, uav.range, squared_range=uav.range**2)
        centre_gap = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        # Least ground distance between any point that reaches task i and any that reaches j.
        self.disc_gap = np.maximum(centre_gap - reach[:, None] - reach[None, :], 0.0)
        start = np.asarray(carrier.start, dtype=float)
        self.start_gap = np.maximum(np.hypot(*(xy - start).T) - reach, 0.0)
        self.anchor: dict[int, FloatArray] = {}
        self.spread: dict[int, float] = {}
        for mask in sorted(range(1, 1 << m), key=lambda s: s.bit_count()):
            group = members(mask)
            if len(group) > 1:
                if any((mask & ~(1 << q)) not in self.anchor for q in group):
                    continue  # a sub-group already cannot share a stop
                if np.any(self.disc_gap[np.ix_(group, group)] > 0.0):
                    continue
            point, farthest = minimax_point(scenario, group)
            if farthest <= uav.range:
                self.anchor[mask] = point
                self.spread[mask] = farthest
        self.groups_by_task: dict[int, list[int]] = {
            q: sorted((s for s in self.anchor if s >> q & 1), key=lambda s: -s.bit_count())
            for q in range(m)
        }
        # Earliest arrival of each task over every plan, less the unloads (planners.bounds).
        self.task_bound = np.array([task_lower_bound(scenario, q) for q in range(m)])
        self.incumbent = math.inf
        self.best: list[Stop] = []
        self.structures = 0
        self.optimised = 0
        self.pruned = 0

    def offer(self, stops: list[Stop]) -> None:
        if not stops_in_range(self.scenario, stops):
            return
        value = plan_makespan(self.scenario, stops)
        if value < self.incumbent:
            self.incumbent, self.best = value, stops

    def stop_finish_bound(self, mask: int, arrive: float) -> float:
        """Least latest-UAV-arrival of a stop serving ``mask`` that the carrier reaches at
        ``arrive``: the first launch is τ after arrival, the longest flight is at least the
        group's minimax flight, and (per_uav) the last UAV leaves after |group|·τ."""
        carrier, speed = self.scenario.carrier, self.scenario.uav.speed
        bound = arrive + carrier.unload_time + self.spread[mask] / speed
        if carrier.unload == "per_uav":
            group = members(mask)
            bound = max(
                bound,
                arrive
                + len(group) * carrier.unload_time
                + float(self.z[list(group)].min()) / speed,
            )
        return bound

    def extend(
        self, prefix: list[int], remaining: int, depart: float, finish: float, unloaded: float
    ) -> None:
        """Try every feasible next stop after ``prefix`` (the carrier leaves its last stop
        no earlier than ``depart``, after unloads totalling ``unloaded``; the prefix's UAVs
        finish no earlier than ``finish``).

        Lower bound for a child with next group S and tasks R left after it: the carrier
        reaches S's stop no earlier than depart + drive_time(g), g the least distance
        between the previous stop's and S's reach regions (drive time grows with distance,
        and over several legs it is at least that of the straight run, by concavity);
        every r in R is reached no earlier than S's departure plus the drive to r's reach
        disc, one τ and its height z_r / v_R. Turns are bounded below by 0. Besides, a task
        served after unloads totalling U cannot arrive before U plus its own earliest
        arrival over all plans (:func:`planners.bounds.task_lower_bound`, which counts one
        τ), since the unloads only delay the carrier.
        """
        carrier = self.scenario.carrier
        v_max, accel = carrier.max_speed, carrier.acceleration
        last = prefix[-1] if prefix else 0
        last_tasks = members(last)
        candidates = [s for s in self.anchor if s & remaining == s]
        for mask in candidates:
            if time.process_time() > self.deadline:
                self.complete = False
                return
            group = members(mask)
            if prefix:
                gap = float(self.disc_gap[np.ix_(last_tasks, group)].max())
            else:
                gap = float(self.start_gap[list(group)].max())
            arrive = depart + drive_time(gap, v_max, accel)
            bound = max(finish, self.stop_finish_bound(mask, arrive))
            bound = max(bound, unloaded + float(self.task_bound[list(group)].max()))
            left = remaining & ~mask
            stay = unload_duration(carrier.unload, carrier.unload_time, len(group))
            leave = arrive + stay
            if left:
                rest = list(members(left))
                bound = max(bound, unloaded + stay + float(self.task_bound[rest].max()))
                gaps = self.disc_gap[np.ix_(group, rest)].max(axis=0)
                for r, g in zip(rest, gaps, strict=True):
                    reach_r = leave + drive_time(float(g), v_max, accel) + carrier.unload_time
                    bound = max(bound, reach_r + float(self.z[r]) / self.scenario.uav.speed)
            if bound >= self.incumbent - PRUNE_TOLERANCE:
                self.pruned += 1
                continue
            structure = [*prefix, mask]
            if left:
                self.extend(structure, left, leave, bound, unloaded + stay)
            else:
                self.structures += 1
                self.optimise(structure)

    def optimise(self, structure: list[int]) -> None:
        """Optimise the positions of one complete structure from two start layouts."""
        scenario = self.scenario
        groups = [members(mask) for mask in structure]
        anchors = np.array([self.anchor[mask] for mask in structure])
        pulled = anchors.copy()
        previous = np.asarray(scenario.carrier.start, dtype=float)
        for k, group in enumerate(groups):
            pulled[k] = retreat(scenario, group, previous, anchors[k])
            previous = pulled[k]
        self.optimised += 1
        iterations = self.params.position_iterations
        positions, value = optimise_route(scenario, groups, [pulled], max_iterations=iterations)
        if value < self.incumbent * (1.0 + SECOND_START_WITHIN):
            positions, _ = optimise_route(
                scenario, groups, [positions, anchors], max_iterations=iterations
            )
        # per_uav: the optimum depends on the unloading order and the best order on the
        # positions; alternate (longest flight first, re-optimise) while the order changes.
        for _ in range(ORDER_ROUNDS):
            ordered = [
                unloading_order(scenario, g, p) for g, p in zip(groups, positions, strict=True)
            ]
            self.offer(
                [
                    Stop((float(p[0]), float(p[1])), g)
                    for g, p in zip(ordered, positions, strict=True)
                ]
            )
            if ordered == groups:
                break
            groups = ordered
            positions, _ = optimise_route(scenario, groups, [positions], max_iterations=iterations)

    def run(self) -> list[Stop]:
        self.extend([], (1 << self.m) - 1, 0.0, 0.0, 0.0)
        return self.best


class ExactPlanner:
    name: ClassVar[str] = "exact"
    description: ClassVar[str] = (
        "reference for small missions (m ≤ max_tasks): branch and bound over all stop structures"
    )
    Params: ClassVar[type[PlannerParams]] = ExactParams
    collect: ClassVar[str] = "native"  # collect missions: planners.exact_collect

    def __init__(self) -> None:
        #: Statistics of the last :meth:`stops` call, added to the plan's ``stats``:
        #: ``proven`` (1 if the enumeration finished within ``time_limit``, else 0),
        #: ``structures`` (complete structures reached), ``optimised``, ``pruned``.
        self.last_stats: dict[str, float] = {}

    def stops(self, scenario: Scenario, params: PlannerParams) -> list[Stop]:
        assert isinstance(params, ExactParams)
        started = time.process_time()
        if scenario.is_collect:
            from planners.exact_collect import plan_exact_collect

            return plan_exact_collect(scenario, params).stops()
        if scenario.task_count > params.max_tasks:
            raise InputError(
                "params",
                f"the scenario has {scenario.task_count} tasks, more than max_tasks="
                f"{params.max_tasks} (the enumeration grows like the ordered Bell numbers; "
                "use refine, or raise max_tasks)",
                ["max_tasks"],
            )
        with single_threaded():
            search = ExactSearch(scenario, params, started + params.time_limit)
            _, start = best_baseline(scenario)
            search.offer(start)
            found, _ = refine_route(
                scenario, start, RefineParams(max_iterations=params.incumbent_iterations)
            )
            search.offer(found)
            best = search.run()
            # The position problem is non-convex: a local search from the best structure
            # (other seed) sometimes finds better positions through neighbouring structures.
            polished, _ = refine_route(
                scenario, best, RefineParams(max_iterations=params.incumbent_iterations, seed=1)
            )
            search.offer(polished)
            self.last_stats = {
                "proven": float(search.complete),
                "structures": float(search.structures),
                "optimised": float(search.optimised),
                "pruned": float(search.pruned),
            }
            return search.best
