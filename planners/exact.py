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
from dessim.plan import Stop
from dessim.scenario import Scenario
from planners.base import PlannerParams
from planners.baselines import best_baseline, plan_makespan, stops_in_range
from planners.bounds import Cells, Prefix, StructureBounds, lower_bound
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
        #: ``time.process_time()`` value (CPU s) after which no further structure is tried.
        self.deadline = deadline
        self.complete = True
        uav = scenario.uav
        m = scenario.task_count
        self.m = m
        self.anchor: dict[int, FloatArray] = {}
        for mask in sorted(range(1, 1 << m), key=lambda s: s.bit_count()):
            group = members(mask)
            if len(group) > 1 and any((mask & ~(1 << q)) not in self.anchor for q in group):
                continue  # a sub-group already cannot share a stop
            point, farthest = minimax_point(scenario, group)
            if farthest <= uav.range:
                self.anchor[mask] = point
        #: Larger groups first: fewer stops tend to find good incumbents early.
        self.masks = sorted(self.anchor, key=lambda s: (-s.bit_count(), s))
        self.bounds = StructureBounds(scenario)
        self.incumbent = math.inf
        self.best: list[Stop] = []
        self.structures = 0
        self.optimised = 0
        self.pruned = 0
        #: The complete structures that were position-optimised (not refuted).
        self.tried: list[list[int]] = []

    def offer(self, stops: list[Stop]) -> None:
        if not stops_in_range(self.scenario, stops):
            return
        value = plan_makespan(self.scenario, stops)
        if value < self.incumbent:
            self.incumbent, self.best = value, stops

    def extend(
        self, states: list[Prefix], cells: Cells | None, prefix: list[int], remaining: int
    ) -> None:
        """Try every feasible next stop after ``prefix`` (``state``: what the bounds know
        after it). A child is cut when :class:`planners.bounds.StructureBounds` refutes
        that any plan starting with it finishes before the incumbent (less
        :data:`PRUNE_TOLERANCE`): its next stop, or a task left after it, cannot make it; a
        complete structure is also tested on cell grids before its positions are optimised
        (:meth:`planners.bounds.StructureBounds.cells_refuted`)."""
        state = states[-1] if states else self.bounds.root()
        for mask in self.masks:
            if mask & remaining != mask:
                continue
            if time.process_time() > self.deadline:
                self.complete = False
                return
            limit = self.incumbent - PRUNE_TOLERANCE
            bounds = self.bounds
            child = bounds.child(state, mask, limit)
            left = remaining & ~mask
            if child is None or (left and bounds.rest_refuted(child, left, limit)):
                self.pruned += 1
                continue
            grid = bounds.cells_child(cells, mask, child, limit)
            if grid is None or (left and bounds.cells_rest_refuted(grid, child, left, limit)):
                self.pruned += 1
                continue
            structure = [*prefix, mask]
            if left:
                self.extend([*states, child], grid, structure, left)
            elif bounds.refined_refuted(structure, [*states, child], limit):
                self.pruned += 1
            else:
                self.structures += 1
                self.tried.append(structure)
                self.optimise(structure)

    def certified_bound(self, floor: float) -> float:
        """After a complete search: no plan beats this (s). Every structure not tried was
        refuted at an incumbent ≥ the final one; a tried one has its own structure bound
        (:meth:`planners.bounds.StructureBounds.structure_bound`); ``floor`` is valid anyway."""
        bound = self.incumbent
        for structure in self.tried:
            if bound <= floor:
                return floor
            bound = min(bound, self.bounds.structure_bound(structure, floor, bound, True))
        return max(bound, floor)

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
        self.extend([], None, [], (1 << self.m) - 1)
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
        #: ``proven`` (1 if the search finished within ``time_limit``, else 0),
        #: ``bound`` (a makespan no plan beats, s), ``gap`` ((makespan − bound)/makespan),
        #: ``structures`` (complete structures reached), ``optimised``, ``pruned``.
        self.last_stats: dict[str, float] = {}

    def stops(self, scenario: Scenario, params: PlannerParams) -> list[Stop]:
        assert isinstance(params, ExactParams)
        started = time.process_time()
        if scenario.is_collect:
            from planners.exact_collect import plan_exact_collect

            route = plan_exact_collect(scenario, params)
            stops = route.stops()
            # Nothing is proven on collect missions (module planners.exact_collect).
            self.last_stats = gap_stats(scenario, stops, lower_bound(scenario), proven=False)
            return stops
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
            for incumbent in other_plans(scenario, params):
                search.offer(incumbent)
            best = search.run()
            # The position problem is non-convex: a local search from the best structure
            # (other seed) sometimes finds better positions through neighbouring structures.
            polished, _ = refine_route(
                scenario, best, RefineParams(max_iterations=params.incumbent_iterations, seed=1)
            )
            search.offer(polished)
            floor = lower_bound(scenario)
            bound = search.certified_bound(floor) if search.complete else floor
            self.last_stats = {
                **gap_stats(scenario, search.best, bound, proven=search.complete),
                "structures": float(search.structures),
                "optimised": float(search.optimised),
                "pruned": float(search.pruned),
            }
            return search.best


def other_plans(scenario: Scenario, params: ExactParams) -> list[list[Stop]]:
    """The incumbents exact starts from: the best of lee2016, tsp and nearest, and refine
    from it with ``incumbent_iterations`` move attempts (reproducible on any load)."""
    _, start = best_baseline(scenario)
    found, _ = refine_route(
        scenario, start, RefineParams(max_iterations=params.incumbent_iterations)
    )
    return [start, found]


def gap_stats(
    scenario: Scenario, stops: list[Stop], bound: float, proven: bool
) -> dict[str, float]:
    """``proven``, ``bound`` and the relative ``gap`` (makespan − bound)/makespan of a plan."""
    makespan = plan_makespan(scenario, stops)
    gap = max(makespan - bound, 0.0) / makespan if makespan > 0.0 else 0.0
    return {"proven": float(proven), "bound": bound, "gap": gap}
