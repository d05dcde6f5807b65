"""``exact`` on collect missions (m ≤ max_tasks): every launch structure, then local search.

A collect plan has three discrete parts: which UAVs launch together (launch groups),
the order of the stops, and the stop j ≥ i at which each UAV launched at stop i is
recovered. This module enumerates the first two completely — every ordered partition
of the tasks into groups whose tasks one ground point reaches (4,683 for m = 6) — and,
for each, the recovery assignments with the stops at their groups' minimax points
(:func:`planners.stop_positions.minimax_point`): all of them when there are at most
:data:`EXHAUSTIVE` assignments, otherwise by coordinate descent (each UAV in turn moved
to its best recovery stop until none moves), once with recoveries at the launch stops
and once with the launch points visited a second time to recover (the launch tour,
then the recovery tour). The :data:`SHORTLIST` best structures are then improved by
the collect local search
(:func:`planners.collect_search.search_route`, which also moves stops, merges, splits
and adds rendezvous stops); the incumbent is ``refine``'s collect plan with
``incumbent_iterations``·:data:`INCUMBENT_SCALE` move attempts, and the best is kept.

What it guarantees: it is never worse than ``refine`` run with ``incumbent_iterations``
move attempts, and so never worse than launch and wait. What it does NOT guarantee:
optimality — the stop positions are continuous and only locally optimised, and the
screening of recovery assignments uses fixed positions. The figure is the best known.
Times in seconds, positions in metres.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Iterator
from typing import Any

from dessim.errors import InputError
from dessim.scenario import Scenario
from planners.collect import CollectModel, CollectRoute
from planners.collect_search import compact, plan_collect, search_route, two_pass
from planners.refine import RefineParams
from planners.stop_positions import minimax_point

#: The largest collect mission exact plans, whatever ``max_tasks`` says (4,683 ordered
#: partitions at 6 tasks; 47,293 at 7 would take minutes).
COLLECT_MAX_TASKS = 6
#: Recovery assignments of one structure up to this many are all tried.
EXHAUSTIVE = 64
#: refine's collect moves per ``incumbent_iterations`` (its moves are cheaper than deploy's):
#: 40 → 4,000, the iterations of benchmarks/collect_quality.py.
INCUMBENT_SCALE = 100
#: How many screened structures the local search improves.
SHORTLIST = 8
#: Move attempts of the local search from each shortlisted structure.
POLISH_ITERATIONS = 400

Score = tuple[float, float]


def ordered_partitions(masks: list[int], remaining: int) -> Iterator[list[int]]:
    """Every ordered partition of ``remaining`` (a bit mask) into groups from ``masks``."""
    if remaining == 0:
        yield []
        return
    for mask in masks:
        if mask & remaining == mask:
            for rest in ordered_partitions(masks, remaining & ~mask):
                yield [mask, *rest]


def members(mask: int) -> tuple[int, ...]:
    return tuple(q for q in range(mask.bit_length()) if mask >> q & 1)


class ExactCollect:
    """The enumeration state: the model, the reachable groups, the shortlist."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.model = CollectModel(scenario)
        self.m = scenario.task_count
        self.anchor: dict[int, tuple[float, float]] = {}
        for mask in sorted(range(1, 1 << self.m), key=lambda s: s.bit_count()):
            group = members(mask)
            if len(group) > 1 and any((mask & ~(1 << q)) not in self.anchor for q in group):
                continue  # a sub-group already has no common stop
            point, farthest = minimax_point(scenario, group)
            # Out and back from one point: a group fits only if its farthest round trip does.
            if 2.0 * farthest / self.model.speed <= self.model.limit:
                self.anchor[mask] = (float(point[0]), float(point[1]))
        self.masks = sorted(self.anchor, key=lambda s: (-s.bit_count(), s))
        self.shortlist: list[tuple[float, float, int, CollectRoute]] = []  # max-heap by score
        self.structures = 0
        self.assignments = 0

    def score(self, route: CollectRoute) -> Score:
        return self.model.score(route.positions, route.launches, route.recover_at)

    def keep(self, route: CollectRoute, score: Score) -> None:
        if not math.isfinite(score[0]):
            return
        entry = (-score[0], -score[1], self.assignments, route.copy())
        if len(self.shortlist) < SHORTLIST:
            heapq.heappush(self.shortlist, entry)
        elif entry[:2] > self.shortlist[0][:2]:
            heapq.heapreplace(self.shortlist, entry)

    def assign(self, structure: list[int]) -> None:
        """Screen the recovery assignments of one structure (stops at minimax points): at
        the launch stops, and with the launch points visited a second time to recover."""
        groups = [members(mask) for mask in structure]
        k = len(groups)
        route = CollectRoute([self.anchor[mask] for mask in structure], groups, [0] * self.m)
        route.with_own()
        launch = route.launch_stop(self.m)
        options = [range(launch[q], k) for q in range(self.m)]
        if math.prod(len(o) for o in options) <= EXHAUSTIVE:
            for choice in itertools.product(*options):
                route.recover_at = list(choice)
                self.assignments += 1
                ordered = route.ordered(self.model)
                self.keep(ordered, self.score(ordered))
        else:
            self.descend(route)
        self.descend(two_pass(route.with_own(), False))

    def descend(self, route: CollectRoute) -> None:
        """Coordinate descent on the recovery stops of ``route``; the result is kept."""
        launch = route.launch_stop(self.m)
        n = len(route.positions)
        best = self.score(route.ordered(self.model))
        moved = True
        while moved:
            moved = False
            for q in range(self.m):
                for j in range(launch[q], n):
                    if j == route.recover_at[q]:
                        continue
                    trial = route.copy()
                    trial.recover_at[q] = j
                    self.assignments += 1
                    value = self.score(trial.ordered(self.model))
                    if value < best:
                        route, best, moved = trial, value, True
        self.keep(compact(route).ordered(self.model), best)

    def run(self) -> None:
        full = (1 << self.m) - 1
        for structure in ordered_partitions(self.masks, full):
            self.structures += 1
            self.assign(structure)


def plan_exact_collect(scenario: Scenario, params: Any) -> CollectRoute:
    """exact's collect plan (``params`` is a :class:`planners.exact.ExactParams`)."""
    limit = min(params.max_tasks, COLLECT_MAX_TASKS)
    if scenario.task_count > limit:
        raise InputError(
            "params",
            f"the collect mission has {scenario.task_count} tasks, more than exact plans "
            f"({limit}: max_tasks={params.max_tasks}, at most {COLLECT_MAX_TASKS} for collect); "
            "use refine",
            ["max_tasks"],
        )
    search = ExactCollect(scenario)
    incumbent = plan_collect(
        scenario, RefineParams(max_iterations=params.incumbent_iterations * INCUMBENT_SCALE)
    )
    best, best_score = incumbent, search.score(incumbent)
    search.run()
    for seed, (_, _, _, route) in enumerate(sorted(search.shortlist, reverse=True)):
        found, _ = search_route(scenario, route, seed=seed + 1, max_iterations=POLISH_ITERATIONS)
        value = search.score(found)
        if value < best_score:
            best, best_score = found, value
    return best.ordered(search.model)
