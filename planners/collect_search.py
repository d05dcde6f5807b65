"""``refine`` on collect missions: local search over launches, recoveries and stop positions.

The decision variables are the carrier's stops (order and ground points, metres),
which stop launches each UAV and which stop j ≥ i recovers it. The score is the
noiseless collect makespan of :class:`planners.collect.CollectModel` (seconds), with
the sum of the stops' departures as a tie-break that keeps the search moving on
plateaus; a plan in which some UAV's flight time (hovering and queueing included)
exceeds the endurance of the margin-reduced scenario scores infinite and is never
kept.

The starts (:func:`starts`) are the launch-and-wait plans of ``tsp`` and ``nearest``
(:func:`planners.collect.launch_and_wait`), one stop below every task in their orders,
each reversed, *wide* starts (:func:`wide_routes`: launch groups wider than a round trip
allows, each UAV recovered below its task), and all but the wide ones *blocked*
(:func:`blocked`: blocks of stops launch without waiting, then the block's points are
visited again to recover). The best few
get a coordinate descent on their recovery stops, and the best of all, never worse than
the best launch-and-wait plan, starts the search; the result is never worse than that
plan either. :func:`plan_collect` searches from the :data:`PROBES` best distinct
descended starts (probes) and then continues from the best probe's route; every search
ends with a compass search on the stop positions (:meth:`CollectSearch.polish`). The
moves:

- **leapfrog**: move a UAV's recovery to another stop at or after its launch (the
  carrier launches, drives on, and collects it further along), or to the best one;
- **relaunch**: launch a UAV at another stop no later than its recovery;
- **nudge**: move one stop (a random step whose size adapts per stop, or a step
  towards the ground points of the tasks it launches and recovers), which
  re-optimises positions for the round trip, out and back;
- **merge** two consecutive stops, **gather** one stop's landings at another, **swap**
  two consecutive stops, **swap pairs** (two stops and the stops recovering their UAVs),
  **reverse** a run or **relocate** a stop in the order, **isolate** a UAV
  at a stop of its own, and **rendezvous**: insert a stop that launches nothing and
  recovers UAVs of the stops around it;
- **regroup** a UAV's launch to another launch stop (or a stop of its own) and
  **exchange** two UAVs' launch stops: the changed stops go to the minimax points of their
  new groups, the moved UAVs' recoveries are re-chosen and the changed stops re-fitted
  (:meth:`CollectSearch.refit`); kept only if they improve.

A move is kept when it improves the score or beats the score of :data:`LATE` moves ago
(late acceptance). After a run of failed moves the search restarts from a random kick of
the best route.
All random choices come from one ``numpy`` generator seeded with ``seed``; the run
stops after ``max_iterations`` move attempts, or ``time_limit`` seconds when that is
not set (as ``refine`` on deployment).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from dessim.scenario import Scenario
from planners.collect import (
    CollectModel,
    CollectRoute,
    below_every_task,
    launch_and_wait,
    route_from_stops,
)
from planners.stop_positions import minimax_point

#: How many stops after a UAV's launch the greedy pass and ``best_recovery`` look at.
LOOKAHEAD = 4
#: Failed moves in a row (per stop, plus a base) before a restart from a kicked best route.
STALE_PER_STOP = 3
STALE_BASE = 20
#: Late-acceptance history length: a move is kept if it beats the score of LATE moves ago.
LATE = 30
#: regroup and exchange re-fit the positions of the stops they change when the result is
#: within this share of the current makespan, with at most this many evaluations.
REFIT_MARGIN = 0.05
REFIT_EVALUATIONS = 96
#: First nudge step, as a fraction of the one-way range.
STEP = 0.25
#: Smallest nudge step (m).
MIN_STEP = 1e-3

Score = tuple[float, float]


def baseline_route(scenario: Scenario) -> tuple[str, CollectRoute]:
    """The best launch-and-wait route of ``tsp`` and ``nearest`` (first of equal wins)."""
    routes = baseline_routes(scenario)
    model = CollectModel(scenario)
    return min(routes, key=lambda item: model.score(*route_parts(item[1])))


def baseline_routes(scenario: Scenario) -> list[tuple[str, CollectRoute]]:
    """The launch-and-wait routes of ``tsp`` and ``nearest``."""
    from planners.nearest import NearestPlanner
    from planners.tsp import TSPPlanner

    return [
        (planner.name, launch_and_wait(scenario, planner(), planner.Params()))
        for planner in (TSPPlanner, NearestPlanner)
    ]


def route_parts(route: CollectRoute) -> tuple[Any, Any, Any]:
    return route.positions, route.launches, route.recover_at


def two_pass(route: CollectRoute, reverse: bool) -> CollectRoute:
    """The launch stops of ``route`` without waiting, then the same points again (in the
    same or the reverse order) as stops that only recover: each UAV lands at its own point."""
    return blocked(route, len(route.positions), reverse)


def blocked(route: CollectRoute, block: int, reverse: bool) -> CollectRoute:
    """``route``'s launch stops in blocks of ``block``: each block's stops launch without
    waiting, then its points are visited again (same or reverse order) to recover them."""
    m = len(route.recover_at)
    launch = route.launch_stop(m)
    positions: list[tuple[float, float]] = []
    launches: list[tuple[int, ...]] = []
    twin: dict[int, int] = {}
    n = len(route.positions)
    for begin in range(0, n, max(block, 1)):
        members = list(range(begin, min(n, begin + block)))
        for i in members:
            positions.append(route.positions[i])
            launches.append(route.launches[i])
        for i in members[::-1] if reverse else members:
            twin[i] = len(positions)
            positions.append(route.positions[i])
            launches.append(())
    return CollectRoute(positions, launches, [twin[launch[q]] for q in range(m)])


def collect_below(scenario: Scenario, route: CollectRoute, reverse: bool) -> CollectRoute:
    """``route``'s launch stops without waiting, then one stop directly below every task
    (in launch order, or reversed) that recovers that task's UAV."""
    xy = [(float(t[0]), float(t[1])) for t in scenario.task_array]
    order = [q for group in route.launches for q in group]
    if reverse:
        order = order[::-1]
    n = len(route.positions)
    recover_at = [0] * len(route.recover_at)
    for k, q in enumerate(order):
        recover_at[q] = n + k
    return CollectRoute(
        [*route.positions, *(xy[q] for q in order)],
        [*route.launches, *([()] * len(order))],
        recover_at,
    )


#: One-way ranges of the wide starts, as fractions of what a UAV can fly out when it
#: lands directly below its task (the rest of its endurance after service and landing).
WIDE = (0.5, 0.7, 0.9)


def wide_routes(scenario: Scenario) -> list[CollectRoute]:
    """Starts with launch groups wider than a round trip allows: ``tsp``'s stops at a
    one-way range of :data:`WIDE` × what a UAV landing below its task can fly out, each
    UAV recovered by a stop below its task (:func:`collect_below`, both orders)."""
    from planners.tsp import TSPPlanner

    model = CollectModel(scenario)
    top = float(model.tasks[:, 2].max(initial=0.0))
    budget = model.limit - max(model.service, default=0.0) - model.recover
    reach = model.speed * budget - top
    result: list[CollectRoute] = []
    for fraction in WIDE:
        one_way = fraction * reach
        if one_way <= top:
            continue
        stops = TSPPlanner().stops(scenario.with_range(one_way), TSPPlanner.Params())
        route = route_from_stops(scenario, stops).with_own()
        result += [collect_below(scenario, route, False), collect_below(scenario, route, True)]
    return result


def below_in_order(scenario: Scenario, route: CollectRoute) -> CollectRoute:
    """One stop directly below each task, in ``route``'s launch order, launch and wait."""
    order = [q for group in route.launches for q in group]
    return below_every_task(scenario, order)


def reversed_route(route: CollectRoute) -> CollectRoute:
    """``route``'s stops in reverse order, launch and wait (far stops first)."""
    return CollectRoute(
        route.positions[::-1], route.launches[::-1], [0] * len(route.recover_at)
    ).with_own()


#: Block sizes of the blocked starts (0: the whole route in one block).
BLOCKS = (2, 3, 4, 6, 8, 0)
#: How many of the best starts get a coordinate descent on their recoveries.
START_DESCENTS = 3
#: Beyond START_DESCENTS, starts are descended only within this share of the time limit.
START_SHARE = 0.3
#: Missions up to this many tasks descend from every start.
SMALL_TASKS = 12
#: How many of the best descended starts get a search of their own (a probe), and the
#: share of the budget the probes split; the best probe's route gets the rest.
PROBES = 4
PROBE_SHARE = 0.5
#: Compass-search evaluations per stop at the end of each probe and of the final search.
POLISH_PER_STOP = 200


def starts(scenario: Scenario) -> list[CollectRoute]:
    """Start routes for the search: the launch-and-wait routes of ``tsp`` and ``nearest``,
    one stop below every task in their orders, and all of these in blocks (:func:`blocked`)."""
    bases: list[CollectRoute] = []
    for _, route in baseline_routes(scenario):
        backwards = reversed_route(route)
        bases += [route, below_in_order(scenario, route), backwards]
        bases.append(below_in_order(scenario, backwards))
    result = list(bases) + wide_routes(scenario)
    for route in bases:
        for block in BLOCKS:
            size = block or len(route.positions)
            if size < len(route.positions) or block == 0:
                result += [blocked(route, size, False), blocked(route, size, True)]
    return result


class CollectSearch:
    """The local search state: the model, the current route, its score and step sizes."""

    def __init__(self, scenario: Scenario, route: CollectRoute, rng: np.random.Generator) -> None:
        self.model = CollectModel(scenario)
        self.rng = rng
        self.m = scenario.task_count
        self.xy = [(float(t[0]), float(t[1])) for t in self.model.tasks]
        self.base_step = max(STEP * scenario.uav.range, 10 * MIN_STEP)
        self.current = route.ordered(self.model)
        self.score = self.measure(self.current)
        self.steps = [self.base_step] * len(route.positions)
        #: Late acceptance: a move is also kept when it beats this score (set by the loop).
        self.threshold: Score | None = None
        #: Minimax ground points of launch groups (sorted task tuples), see :meth:`anchor`.
        self.anchors: dict[tuple[int, ...], tuple[float, float]] = {}

    # -- scoring ------------------------------------------------------------------

    def measure(self, route: CollectRoute) -> Score:
        return self.model.score(route.positions, route.launches, route.recover_at)

    def consider(self, candidate: CollectRoute) -> bool:
        """Keep ``candidate`` (re-ordered, empty stops dropped) if it scores better."""
        candidate = compact(candidate).ordered(self.model)
        score = self.measure(candidate)
        if score < self.score or (self.threshold is not None and score < self.threshold):
            if len(candidate.positions) != len(self.current.positions):
                self.steps = [self.base_step] * len(candidate.positions)
            self.current, self.score = candidate, score
            return True
        return False

    def strict(self, candidate: CollectRoute) -> bool:
        """:meth:`consider` without late acceptance: keep ``candidate`` only if better."""
        threshold, self.threshold = self.threshold, None
        try:
            return self.consider(candidate)
        finally:
            self.threshold = threshold

    # -- moves ----------------------------------------------------------------------

    def pick_task(self) -> int:
        return int(self.rng.integers(self.m))

    def pick_stop(self) -> int:
        return int(self.rng.integers(len(self.current.positions)))

    def leapfrog(self) -> bool:
        """Move one UAV's recovery to another stop at or after its launch."""
        route = self.current
        q = self.pick_task()
        first = route.launch_stop(self.m)[q]
        choices = [
            j
            for j in range(first, min(len(route.positions), route.recover_at[q] + LOOKAHEAD))
            if j != route.recover_at[q]
        ]
        if not choices:
            return False
        candidate = route.copy()
        candidate.recover_at[q] = int(self.rng.choice(choices))
        return self.consider(candidate)

    def best_recovery(self, q: int | None = None) -> bool:
        """Give one UAV the best recovery stop among its launch stop and the next few."""
        route = self.current
        q = self.pick_task() if q is None else q
        first = route.launch_stop(self.m)[q]
        n = len(route.positions)
        improved = False
        for j in range(first, min(n, first + LOOKAHEAD + 1)):
            if len(self.current.positions) != n:
                break  # a stop emptied and was dropped: the indices moved
            if j == self.current.recover_at[q]:
                continue
            candidate = self.current.copy()
            candidate.recover_at[q] = j
            improved |= self.consider(candidate)
        return improved

    def descend(self) -> None:
        """Coordinate descent on the recovery stops: every UAV in turn moved to its best
        stop at or after its launch, until none moves."""
        moved = True
        while moved:
            moved = False
            for q in range(self.m):
                route = self.current
                first = route.launch_stop(self.m)[q]
                n = len(route.positions)
                for j in range(first, n):
                    if len(self.current.positions) != n:
                        break
                    if j == self.current.recover_at[q]:
                        continue
                    candidate = self.current.copy()
                    candidate.recover_at[q] = j
                    moved |= self.consider(candidate)

    def relaunch(self) -> bool:
        """Launch one UAV at a neighbouring stop (no later than its recovery)."""
        route = self.current
        q = self.pick_task()
        here = route.launch_stop(self.m)[q]
        n = len(route.positions)
        near = range(max(0, here - 2), min(n, here + 3)) if self.rng.random() < 0.7 else range(n)
        choices = [j for j in near if j != here]
        if not choices:
            return False
        j = int(self.rng.choice(choices))
        candidate = route.copy()
        candidate.launches[here] = tuple(t for t in route.launches[here] if t != q)
        candidate.launches[j] = (*route.launches[j], q)
        candidate.recover_at[q] = max(candidate.recover_at[q], j)
        if not candidate.launches[here] and here not in candidate.recover_at:
            pass  # compact() drops the emptied stop
        return self.consider(candidate)

    def nudge(self) -> bool:
        """Move one stop: a random step, or a step towards the tasks it serves."""
        route = self.current
        i = self.pick_stop()
        step = self.steps[i]
        x, y = route.positions[i]
        served = set(route.launches[i]) | {q for q, j in enumerate(route.recover_at) if j == i}
        if served and self.rng.random() < 0.3:
            cx = sum(self.xy[q][0] for q in served) / len(served)
            cy = sum(self.xy[q][1] for q in served) / len(served)
            gap = math.hypot(cx - x, cy - y)
            if gap > 0.0:
                s = min(1.0, step / gap) * float(self.rng.random())
                target = (x + s * (cx - x), y + s * (cy - y))
            else:
                return False
        else:
            angle = float(self.rng.uniform(0.0, 2.0 * math.pi))
            length = step * float(self.rng.random())
            target = (x + length * math.cos(angle), y + length * math.sin(angle))
        candidate = route.copy()
        candidate.positions[i] = target
        if self.consider(candidate):
            if i < len(self.steps):
                self.steps[i] = min(step * 1.5, 4.0 * self.base_step)
            return True
        self.steps[i] = max(step * 0.8, MIN_STEP)
        return False

    def merge(self) -> bool:
        """Merge two consecutive stops into one at either position or their midpoint."""
        route = self.current
        n = len(route.positions)
        if n < 2:
            return False
        i = int(self.rng.integers(n - 1))
        a, b = route.positions[i], route.positions[i + 1]
        for point in (a, b, ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)):
            candidate = route.copy()
            candidate.positions[i] = point
            candidate.launches[i] = (*route.launches[i], *route.launches[i + 1])
            candidate.launches[i + 1] = ()
            candidate.recover_at = [i if j == i + 1 else j for j in route.recover_at]
            if self.consider(candidate):
                return True
        return False

    def gather(self) -> bool:
        """Land the UAVs of one stop at another (each no earlier than its launch), the
        receiving stop moved to either point or their midpoint."""
        route = self.current
        n = len(route.positions)
        if n < 2:
            return False
        i, j = (int(x) for x in self.rng.choice(n, size=2, replace=False))
        where = route.launch_stop(self.m)
        moving = [q for q, k in enumerate(route.recover_at) if k == i]
        if not moving or any(where[q] > j for q in moving):
            return False
        a, b = route.positions[i], route.positions[j]
        for point in (b, ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2), a):
            candidate = route.copy()
            candidate.positions[j] = point
            for q in moving:
                candidate.recover_at[q] = j
            if self.consider(candidate):
                return True
        return False

    def swap(self) -> bool:
        """Swap two consecutive stops (a recovery before its launch moves to the launch)."""
        route = self.current
        n = len(route.positions)
        if n < 2:
            return False
        i = int(self.rng.integers(n - 1))
        candidate = route.copy()
        candidate.positions[i], candidate.positions[i + 1] = (
            route.positions[i + 1],
            route.positions[i],
        )
        candidate.launches[i], candidate.launches[i + 1] = route.launches[i + 1], route.launches[i]
        renumber = {i: i + 1, i + 1: i}
        candidate.recover_at = [renumber.get(j, j) for j in route.recover_at]
        where = candidate.launch_stop(self.m)
        candidate.recover_at = [max(j, where[q]) for q, j in enumerate(candidate.recover_at)]
        return self.consider(candidate)

    def swap_pairs(self) -> bool:
        """Swap two stops and, with them, the stops that recover their UAVs: the launch
        tour and the recovery tour change order together."""
        route = self.current
        n = len(route.positions)
        if n < 2:
            return False
        a, b = sorted(int(x) for x in self.rng.choice(n, size=2, replace=False))
        back_a = {route.recover_at[q] for q in route.launches[a]}
        back_b = {route.recover_at[q] for q in route.launches[b]}
        order = list(range(n))
        order[a], order[b] = b, a
        if len(back_a) == 1 and len(back_b) == 1 and back_a != back_b:
            c, d = back_a.pop(), back_b.pop()
            if {c, d}.isdisjoint({a, b}):
                order[c], order[d] = d, c
        candidate = route.reordered(order, self.m)
        return self.consider(candidate)

    def reverse_run(self) -> bool:
        """Reverse a run of stops (2-opt); a recovery before its launch moves to the launch."""
        route = self.current
        n = len(route.positions)
        if n < 3:
            return False
        i, j = sorted(int(x) for x in self.rng.choice(n, size=2, replace=False))
        order = [*range(i), *range(j, i - 1, -1), *range(j + 1, n)]
        candidate = route.reordered(order, self.m)
        return self.consider(candidate)

    def relocate_stop(self) -> bool:
        """Move one stop elsewhere in the order (recoveries follow; none before a launch)."""
        route = self.current
        n = len(route.positions)
        if n < 3:
            return False
        i, j = (int(x) for x in self.rng.choice(n, size=2, replace=False))
        order = [k for k in range(n) if k != i]
        order.insert(j, i)
        candidate = route.reordered(order, self.m)
        return self.consider(candidate)

    def isolate(self) -> bool:
        """Give one UAV a stop of its own, just after its launch stop, nearer its task."""
        route = self.current
        q = self.pick_task()
        here = route.launch_stop(self.m)[q]
        if len(route.launches[here]) < 2:
            return False
        x, y = route.positions[here]
        s = float(self.rng.uniform(0.2, 0.8))
        point = (x + s * (self.xy[q][0] - x), y + s * (self.xy[q][1] - y))
        candidate = insert_stop(route, here + 1, point)
        candidate.launches[here] = tuple(t for t in route.launches[here] if t != q)
        candidate.launches[here + 1] = (q,)
        candidate.recover_at[q] = max(candidate.recover_at[q], here + 1)
        return self.consider(candidate)

    def polish(self, budget: int) -> None:
        """Compass search on the stop positions: each stop in turn tries steps along the
        axes and diagonals, halving the step when none improves, down to MIN_STEP or until
        ``budget`` evaluations are spent (deterministic)."""
        directions = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)]
        directions += [(a * math.sqrt(0.5), b * math.sqrt(0.5)) for a in (1, -1) for b in (1, -1)]
        step = self.base_step / 4.0
        spent = 0
        while step >= MIN_STEP and spent < budget:
            improved = False
            for i in range(len(self.current.positions)):
                for dx, dy in directions:
                    if i >= len(self.current.positions) or spent >= budget:
                        break
                    x, y = self.current.positions[i]
                    candidate = self.current.copy()
                    candidate.positions[i] = (x + step * dx, y + step * dy)
                    spent += 1
                    if self.strict(candidate):
                        improved = True
                        break
            if not improved:
                step /= 2.0

    # -- regrouping: launch groups change, stops re-placed at their minimax points -------

    def anchor(self, group: tuple[int, ...]) -> tuple[float, float]:
        """The minimax ground point of ``group`` (:func:`minimax_point`, cached)."""
        key = tuple(sorted(group))
        if key not in self.anchors:
            point, _ = minimax_point(self.model.scenario, key)
            self.anchors[key] = (float(point[0]), float(point[1]))
        return self.anchors[key]

    def settle(self, candidate: CollectRoute, moved: list[int]) -> CollectRoute:
        """``candidate`` with each UAV of ``moved`` in turn at its best recovery stop at or
        after its launch (by score; the first of equal wins)."""
        n = len(candidate.positions)
        for q in moved:
            first = candidate.launch_stop(self.m)[q]
            best, best_score = candidate, self.measure(candidate.ordered(self.model))
            for j in range(first, n):
                if j == candidate.recover_at[q]:
                    continue
                trial = candidate.copy()
                trial.recover_at[q] = j
                score = self.measure(trial.ordered(self.model))
                if score < best_score:
                    best, best_score = trial, score
            candidate = best
        return candidate

    def refit(self, candidate: CollectRoute, stops: set[int]) -> CollectRoute:
        """``candidate`` after a short compass search on the positions of ``stops`` (at most
        :data:`REFIT_EVALUATIONS` scores), tried only when it is within :data:`REFIT_MARGIN`
        of the current makespan."""
        used = set(candidate.recover_at)
        kept = [i for i, g in enumerate(candidate.launches) if g or i in used]
        chosen = [new for new, old in enumerate(kept) if old in stops]
        candidate = compact(candidate).ordered(self.model)
        score = self.measure(candidate)
        if not score[0] <= self.score[0] * (1.0 + REFIT_MARGIN):
            return candidate
        directions = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)]
        step, spent = self.base_step / 8.0, 0
        while step >= self.base_step / 128.0 and spent < REFIT_EVALUATIONS:
            improved = False
            for i in chosen:
                for dx, dy in directions:
                    x, y = candidate.positions[i]
                    trial = candidate.copy()
                    trial.positions[i] = (x + step * dx, y + step * dy)
                    spent += 1
                    value = self.measure(trial)
                    if value < score:
                        candidate, score, improved = trial, value, True
            if not improved:
                step /= 2.0
        return candidate

    def regroup(self) -> bool:
        """Move one UAV's launch to another launch stop (or to a stop of its own just
        after its own), both stops re-placed at the minimax points of their new groups,
        and its recovery re-chosen."""
        route = self.current
        q = self.pick_task()
        here = route.launch_stop(self.m)[q]
        targets = [i for i, g in enumerate(route.launches) if g and i != here]
        candidate = route.copy()
        if not targets or self.rng.random() < 0.2:
            if len(route.launches[here]) < 2:
                return False
            candidate = insert_stop(route, here + 1, self.xy[q])
            j, source = here + 1, here
        else:
            j, source = int(self.rng.choice(targets)), here
        candidate.launches[source] = tuple(t for t in candidate.launches[source] if t != q)
        if candidate.recover_at[q] == source:
            candidate.recover_at[q] = j
        candidate.launches[j] = (*candidate.launches[j], q)
        candidate.positions[j] = self.anchor(candidate.launches[j])
        if candidate.launches[source]:
            candidate.positions[source] = self.anchor(candidate.launches[source])
        where = candidate.launch_stop(self.m)
        candidate.recover_at = [max(k, where[t]) for t, k in enumerate(candidate.recover_at)]
        settled = self.settle(candidate, [q])
        return self.strict(self.refit(settled, {source, j, settled.recover_at[q]}))

    def exchange(self) -> bool:
        """Exchange two UAVs between their launch stops, both stops re-placed at the
        minimax points of their new groups, and both recoveries re-chosen."""
        route = self.current
        where = route.launch_stop(self.m)
        q = self.pick_task()
        others = [t for t in range(self.m) if where[t] != where[q]]
        if not others:
            return False
        r = int(self.rng.choice(others))
        a, b = where[q], where[r]
        candidate = route.copy()
        candidate.launches[a] = tuple(r if t == q else t for t in route.launches[a])
        candidate.launches[b] = tuple(q if t == r else t for t in route.launches[b])
        candidate.positions[a] = self.anchor(candidate.launches[a])
        candidate.positions[b] = self.anchor(candidate.launches[b])
        own = {q: b, r: a}
        for t, k in ((q, a), (r, b)):
            if route.recover_at[t] == k:
                candidate.recover_at[t] = own[t]
        where = candidate.launch_stop(self.m)
        candidate.recover_at = [max(k, where[t]) for t, k in enumerate(candidate.recover_at)]
        settled = self.settle(candidate, [q, r])
        return self.strict(
            self.refit(settled, {a, b, settled.recover_at[q], settled.recover_at[r]})
        )

    def rendezvous(self) -> bool:
        """Insert a stop that only recovers, between two stops (or after the last)."""
        route = self.current
        n = len(route.positions)
        i = int(self.rng.integers(n))
        a = route.positions[i]
        if i + 1 < n:
            b = route.positions[i + 1]
            s = float(self.rng.uniform(0.25, 0.75))
            point = (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]))
        else:
            angle = float(self.rng.uniform(0.0, 2.0 * math.pi))
            point = (
                a[0] + self.base_step * math.cos(angle),
                a[1] + self.base_step * math.sin(angle),
            )
        candidate = insert_stop(route, i + 1, point)
        where = candidate.launch_stop(self.m)
        movable = [
            q for q in range(self.m) if where[q] <= i and candidate.recover_at[q] in (i, i + 2)
        ]
        if not movable:
            return False
        chosen = [q for q in movable if self.rng.random() < 0.5] or movable[:1]
        for q in chosen:
            candidate.recover_at[q] = i + 1
        return self.consider(candidate)

    def kick(self, route: CollectRoute, moves: int) -> CollectRoute:
        """A random feasible perturbation of ``route``: leapfrogs and nudges taken blindly."""
        kicked = route.copy()
        for _ in range(moves):
            trial = kicked.copy()
            q = self.pick_task()
            first = trial.launch_stop(self.m)[q]
            n = len(trial.positions)
            if self.rng.random() < 0.5:
                trial.recover_at[q] = int(self.rng.integers(first, min(n, first + LOOKAHEAD)))
            else:
                i = int(self.rng.integers(n))
                x, y = trial.positions[i]
                angle = float(self.rng.uniform(0.0, 2.0 * math.pi))
                trial.positions[i] = (
                    x + self.base_step * math.cos(angle),
                    y + self.base_step * math.sin(angle),
                )
            trial = trial.ordered(self.model)
            if math.isfinite(self.measure(trial)[0]):
                kicked = trial
        return kicked


def insert_stop(route: CollectRoute, index: int, point: tuple[float, float]) -> CollectRoute:
    """``route`` with an empty stop at ``index`` (later stops renumbered)."""
    candidate = route.copy()
    candidate.positions.insert(index, point)
    candidate.launches.insert(index, ())
    candidate.recover_at = [j + 1 if j >= index else j for j in route.recover_at]
    return candidate


def compact(route: CollectRoute) -> CollectRoute:
    """``route`` without the stops that neither launch nor recover anything."""
    used = set(route.recover_at)
    keep = [i for i, g in enumerate(route.launches) if g or i in used]
    if len(keep) == len(route.launches):
        return route
    renumber = {old: new for new, old in enumerate(keep)}
    return CollectRoute(
        [route.positions[i] for i in keep],
        [route.launches[i] for i in keep],
        [renumber[j] for j in route.recover_at],
    )


#: The moves and their weights.
MOVES: tuple[tuple[str, float], ...] = (
    ("leapfrog", 3.0),
    ("best_recovery", 2.0),
    ("relaunch", 2.0),
    ("nudge", 6.0),
    ("merge", 1.0),
    ("gather", 1.0),
    ("swap", 1.0),
    ("reverse_run", 1.0),
    ("swap_pairs", 1.0),
    ("relocate_stop", 1.0),
    ("isolate", 1.0),
    ("rendezvous", 1.0),
    ("regroup", 1.0),
    ("exchange", 1.0),
)


def search_route(
    scenario: Scenario,
    start: CollectRoute,
    *,
    seed: int = 0,
    max_iterations: int | None = None,
    time_limit: float = 1.0,
    started: float | None = None,
    polish: int = 0,
) -> tuple[CollectRoute, dict[str, float]]:
    """The best route found from ``start`` (never worse than it) and search figures."""
    started = time.perf_counter() if started is None else started
    rng = np.random.default_rng(seed)
    search = CollectSearch(scenario, start, rng)
    search.descend()
    best, best_score = search.current.copy(), search.score
    names = [name for name, _ in MOVES]
    weights = np.array([w for _, w in MOVES])
    weights /= weights.sum()
    moves: dict[str, Callable[[], Any]] = {name: getattr(search, name) for name in names}
    stale = iterations = accepted = restarts = 0
    history: list[Score] = [search.score] * LATE
    while True:
        if max_iterations is not None:
            if iterations >= max_iterations:
                break
        elif time.perf_counter() - started >= time_limit:
            break
        slot = iterations % LATE
        iterations += 1
        search.threshold = history[slot]
        kept = moves[names[int(rng.choice(len(names), p=weights))]]()
        search.threshold = None
        if search.score < history[slot]:
            history[slot] = search.score
        if kept:
            accepted += 1
            stale = 0
            if search.score < best_score:
                best, best_score = search.current.copy(), search.score
        else:
            stale += 1
        if stale >= STALE_PER_STOP * len(search.current.positions) + STALE_BASE:
            restarts += 1
            stale = 0
            kicked = search.kick(best, 1 + int(rng.integers(3)))
            search.current, search.score = kicked, search.measure(kicked)
            search.steps = [search.base_step] * len(kicked.positions)
    if polish:
        search.current, search.score = best, best_score
        search.polish(polish)
        best, best_score = search.current.copy(), search.score
    figures = {
        "iterations": float(iterations),
        "accepted": float(accepted),
        "restarts": float(restarts),
    }
    return best, figures


def plan_collect(scenario: Scenario, params: Any) -> CollectRoute:
    """refine's collect plan: the best launch-and-wait route, improved by :func:`search_route`
    (``params`` is a :class:`planners.refine.RefineParams`).

    The descended starts (distinct by score) are each searched for a share
    :data:`PROBE_SHARE` of the budget split :data:`PROBES` ways (seeds ``seed``,
    ``seed + 1``, …); the best probe's route gets the rest of the budget."""
    started = time.perf_counter()
    model = CollectModel(scenario)
    _, start = baseline_route(scenario)
    candidates = starts(scenario)
    ranked = sorted(
        (model.score(*route_parts(route.ordered(model))), k) for k, route in enumerate(candidates)
    )
    start_score = model.score(*route_parts(start))
    descended: dict[Score, CollectRoute] = {start_score: start}
    descents = len(ranked) if scenario.task_count <= SMALL_TASKS else START_DESCENTS
    for count, (_, k) in enumerate(ranked[:descents]):
        timed_out = time.perf_counter() - started >= START_SHARE * params.time_limit
        if count >= START_DESCENTS and params.max_iterations is None and timed_out:
            break
        trial = CollectSearch(scenario, candidates[k], np.random.default_rng(params.seed))
        trial.descend()
        descended.setdefault(trial.score, trial.current)
    probes = [descended[score] for score in sorted(descended)[:PROBES]]
    if params.max_iterations is not None:
        share = params.max_iterations * PROBE_SHARE // len(probes)
        budgets = [(int(share), 0.0)] * len(probes)
        rest = (params.max_iterations - int(share) * len(probes), 0.0)
    else:
        left = max(params.time_limit - (time.perf_counter() - started), 0.0)
        budgets = [(0, left * PROBE_SHARE / len(probes))] * len(probes)
        rest = (0, left * (1.0 - PROBE_SHARE))
    best, best_score = start, start_score
    for k, (route, (iterations, seconds)) in enumerate(zip(probes, budgets, strict=True)):
        found, _ = search_route(
            scenario,
            route,
            seed=params.seed + k,
            max_iterations=iterations if params.max_iterations is not None else None,
            time_limit=seconds,
            polish=POLISH_PER_STOP * len(route.positions),
        )
        score = model.score(*route_parts(found))
        if score < best_score:
            best, best_score = found, score
    found, _ = search_route(
        scenario,
        best,
        seed=params.seed + len(probes),
        max_iterations=rest[0] if params.max_iterations is not None else None,
        time_limit=rest[1],
        polish=POLISH_PER_STOP * len(best.positions),
    )
    if model.score(*route_parts(found)) < best_score:
        best = found
    if model.score(*route_parts(best)) < start_score:
        return best.ordered(model)
    return start
