"""``refine``: local search on the true makespan, starting from the best baseline.

The start is the best (noiseless makespan, eq. 2) of the baselines ``lee2016``,
``tsp`` and ``nearest`` (:mod:`planners.baselines`, imported directly, not looked up
in the registry). The search then changes the discrete
structure — move a task to another stop, give a task its own stop, merge two
stops, split a stop in two, move a stop elsewhere in the order (relocate), reverse
a run of stops (2-opt) — and re-optimises the positions of the stops each move
touches (:mod:`planners.stop_positions`, with the rest of the route fixed).
Short missions also take best-of-neighbourhood steps (every one-move structure
ranked with its stops at their minimax points, the best few re-optimised). A
move is kept when it lowers the makespan, or leaves it unchanged and lowers the
sum of the stops' finishing times (which keeps the search moving on plateaus
where one early, long flight sets the makespan). After a run of failed moves the
search restarts from a fresh greedy construction, the best route reversed, or
a random kick of the best route (iterated local search). On a site with obstacles the
search is :mod:`planners.site_search` instead (same start and budget): its moves keep
stops in the carrier's free space with geodesic reach, and it scores the true makespan
with the site's paths. All random choices come from one
``numpy`` generator seeded with ``seed``. Times in seconds, positions in metres.
On long routes a greedy reinsertion is local (:class:`Splice`): only the stops near
the task are tried, each scored by re-timing only the stops it changes, so one move
costs O(stops) work, not O(stops²).

When stops are free (τ = 0) the search starts instead, if it is better, from the shortest
tour through every task's reach disc (:mod:`planners.touring`, the Close-Enough TSP;
closed when ``carrier.return_to_start`` is set), which gets most of the budget. The
budget is ``time_limit`` × clip(m / 12 × max(1, sqrt(m / 100)), 1, 50) (:func:`search_budget`:
1 s up to 12 tasks, 8.3 s at 100, 50 s from 331 on), in seconds of CPU
of the planning process (``time.process_time``), so that the same budget buys the same
search on an idle and on a loaded machine.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from dessim.kinematics import PLAN_SLACK, REACH_INSET, reach_radii
from dessim.plan import Stop
from dessim.scenario import Scenario
from planners.base import PlannerParams
from planners.baselines import best_baseline, plan_makespan, stops_in_range
from planners.geometry import nearest_reachable_point
from planners.site_search import search_site
from planners.stop_positions import (
    Chain,
    FloatArray,
    Group,
    RouteTimes,
    minimax_point,
    optimise_chain,
    optimise_route,
    retreat,
    route_times,
    run_times,
    single_threaded,
    stop_lateness,
    unloading_order,
)
from planners.touring import disc_tour

#: Routes up to this many stops get a whole-route position optimisation first.
WHOLE_ROUTE_STOPS = 12
#: Most free stops in one window re-optimisation.
WINDOW_STOPS = 4
#: A move whose quick makespan is worse by more than this (s) is not re-optimised.
GATE = 0.5
#: SLSQP iterations for a whole short route (every move on one is re-optimised).
WHOLE_ITERATIONS = 30
#: SLSQP iterations for one window.
WINDOW_ITERATIONS = 20
#: Failed moves in a row (per stop, plus a base) before a restart from a kicked best route.
STALE_PER_STOP = 2
STALE_BASE = 10
#: Missions up to this many tasks also take best-of-neighbourhood steps (every one-move
#: structure ranked with stops at their minimax points; the best SHORTLIST re-optimised).
NEIGHBOURHOOD_TASKS = 8
SHORTLIST = 3
#: Missions up to this many tasks also restart from fresh random greedy constructions.
FRESH_TASKS = 30
#: Most tasks one ruin-and-recreate move takes out.
RUIN_TASKS = 3
#: How many nearby stops a move considers as partners.
NEIGHBOURS = 5
#: Routes longer than this many stops: greedy insertion (:meth:`RouteSearch.insert_task`)
#: tries only the INSERT_NEAR stops nearest the task and re-times only what it changes.
INSERT_ALL_STOPS = 100
INSERT_NEAR = 8
#: Spliced scores this close (s) to the best are compared again on the whole route.
SPLICE_TIE = 1e-6
#: The search budget is ``time_limit`` up to BUDGET_TASKS tasks, then grows in proportion
#: to m, and beyond BUDGET_STEEPER tasks as m^1.5, up to BUDGET_CAP × ``time_limit``.
BUDGET_TASKS = 12
BUDGET_STEEPER = 100
BUDGET_CAP = 50.0
#: Share of the budget the disc tour (:mod:`planners.touring`) gets when stops are free.
TOURING_SHARE = 0.8
#: Relative inset of the disc tour's reach radii (its points are inside the discs).
TOURING_SLACK = 1e-9


@dataclass(frozen=True)
class RefineParams(PlannerParams):
    """``time_limit`` s of search, in seconds of CPU (ignored when ``max_iterations`` is
    set, so that a run is reproducible whatever the machine); ``max_iterations`` move
    attempts; ``seed``."""

    time_limit: float = 1.0
    max_iterations: int | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.time_limit >= 0.0 or not math.isfinite(self.time_limit):
            raise ValueError(f"time_limit must be a finite number ≥ 0, got {self.time_limit}")
        if self.max_iterations is not None and self.max_iterations < 0:
            raise ValueError(f"max_iterations must be ≥ 0, got {self.max_iterations}")


@dataclass
class Route:
    """A structure with positions and each stop's lateness (mutable only inside refine)."""

    groups: list[Group]
    positions: FloatArray
    lateness: FloatArray

    def copy(self) -> Route:
        return Route(list(self.groups), self.positions.copy(), self.lateness.copy())

    def delete_stop(self, k: int) -> None:
        """Remove stop ``k`` with its tasks, position and lateness."""
        del self.groups[k]
        self.positions = np.delete(self.positions, k, axis=0)
        self.lateness = np.delete(self.lateness, k)

    def remove_task(self, task: int, k: int) -> bool:
        """Take ``task`` out of stop ``k``; the stop goes too if it is left empty (then
        True)."""
        rest = tuple(q for q in self.groups[k] if q != task)
        if rest:
            self.groups[k] = rest
            return False
        self.delete_stop(k)
        return True


def route_from_stops(scenario: Scenario, stops: list[Stop]) -> Route:
    groups = [tuple(stop.tasks) for stop in stops]
    positions = np.array([stop.position for stop in stops], dtype=float).reshape(-1, 2)
    lateness = np.array(
        [stop_lateness(scenario, g, p) for g, p in zip(groups, positions, strict=True)]
    )
    return Route(groups, positions, lateness)


def route_to_stops(route: Route) -> list[Stop]:
    return [
        Stop((float(p[0]), float(p[1])), tuple(g))
        for g, p in zip(route.groups, route.positions, strict=True)
    ]


@dataclass(frozen=True)
class Splice:
    """A route's exact times and running extremes, to score a local edit of it in O(1)
    stops: replacing stops ``first:end`` by one stop changes the legs into that stop and
    the next, the turns up to the first unchanged moving leg after it, and shifts every
    later stop by one constant (its finishing times all move by the same Δ)."""

    times: RouteTimes
    finish: FloatArray
    prefix_max: FloatArray
    prefix_sum: FloatArray
    suffix_max: FloatArray
    suffix_sum: FloatArray
    moving: npt.NDArray[np.bool_]

    @staticmethod
    def of(scenario: Scenario, route: Route) -> Splice:
        times = route_times(scenario, route.groups, route.positions, route.lateness)
        finish = times.finish
        start = np.asarray(scenario.carrier.start, dtype=float)
        previous = np.vstack([start, route.positions[:-1]])
        moving = np.hypot(*(route.positions - previous).T) > 0.0
        return Splice(
            times,
            finish,
            np.maximum.accumulate(finish),
            np.cumsum(finish),
            np.maximum.accumulate(finish[::-1])[::-1],
            np.cumsum(finish[::-1])[::-1],
            moving,
        )

    def score(
        self,
        scenario: Scenario,
        route: Route,
        first: int,
        end: int,
        group: Group,
        position: FloatArray,
        lateness: float,
    ) -> tuple[float, float]:
        """(makespan, sum of finishing times) of ``route`` with stops ``first:end`` replaced
        by one stop (``end == first``: a stop inserted there), as :meth:`RouteSearch.measure`
        up to rounding."""
        count = len(route.groups)
        last = end  # the old stops end..last are re-timed too
        while last + 1 < count and not (last >= end + 1 and self.moving[last]):
            last += 1
        if last >= count:
            last = count - 1
        if first > 0:
            origin = route.positions[first - 1]
            heading = float(self.times.heading[first - 1])
            clock = float(self.times.depart[first - 1])
        else:
            carrier = scenario.carrier
            origin = np.asarray(carrier.start, dtype=float)
            heading, clock = carrier.heading, 0.0
        groups = [group, *route.groups[end : last + 1]]
        positions = np.vstack([position[None, :], route.positions[end : last + 1]])
        late = np.concatenate([[lateness], route.lateness[end : last + 1]])
        window = run_times(scenario, origin, heading, clock, groups, positions, late)
        finish = window.finish
        makespan = float(np.max(finish))
        total = float(np.sum(finish))
        if first > 0:
            makespan = max(makespan, float(self.prefix_max[first - 1]))
            total += float(self.prefix_sum[first - 1])
        after = last + 1 if end <= last else end
        if after < count:
            shift = float(window.depart[-1] - self.times.depart[after - 1])
            makespan = max(makespan, float(self.suffix_max[after]) + shift)
            total += float(self.suffix_sum[after]) + shift * (count - after)
        return makespan, total


class RouteSearch:
    """The local search state: the scenario, the current route and its score."""

    def __init__(self, scenario: Scenario, route: Route, rng: np.random.Generator) -> None:
        self.scenario = scenario
        self.rng = rng
        self.xy = scenario.task_array[:, :2]
        range_ = scenario.uav.range
        self.reach = reach_radii(
            scenario.task_array[:, 2], range_, PLAN_SLACK, squared_range=range_**2
        )
        self.gate = GATE
        self.current = route
        self.score = self.measure(route)
        self.anchors: dict[frozenset[int], FloatArray] = {}
        self.fitting: dict[frozenset[int], bool] = {}

    # -- scoring ---------------------------------------------------------------

    def measure(self, route: Route) -> tuple[float, float]:
        """(makespan, sum of stop finishing times): lexicographic, lower is better."""
        times = route_times(self.scenario, route.groups, route.positions, route.lateness)
        finish = times.finish
        return float(np.max(finish)), float(np.sum(finish))

    def settle(self, route: Route, touched: list[int]) -> None:
        """Re-order the touched stops' UAVs (per_uav) and refresh their lateness."""
        for k in touched:
            group = unloading_order(self.scenario, route.groups[k], route.positions[k])
            route.groups[k] = group
            route.lateness[k] = stop_lateness(self.scenario, group, route.positions[k])

    def pulled(self, route: Route) -> Route:
        """Each stop moved (within reach of its tasks) towards the one before it."""
        result = route.copy()
        previous = np.asarray(self.scenario.carrier.start, dtype=float)
        for k, group in enumerate(route.groups):
            result.positions[k] = retreat(self.scenario, group, previous, route.positions[k])
            previous = result.positions[k]
        self.settle(result, list(range(len(result.groups))))
        return result

    def anchor(self, group: Group) -> FloatArray:
        """The group's minimax point (:func:`minimax_point`), cached by task set."""
        key = frozenset(group)
        if key not in self.anchors:
            self.anchors[key] = minimax_point(self.scenario, group)[0]
        return self.anchors[key]

    def optimise_whole(self, route: Route) -> Route:
        """Re-optimise every stop position of a short route."""
        anchors = np.array([self.anchor(group) for group in route.groups])
        positions, _ = optimise_route(
            self.scenario, route.groups, [anchors], max_iterations=WHOLE_ITERATIONS
        )
        result = Route(list(route.groups), positions, route.lateness.copy())
        self.settle(result, list(range(len(result.groups))))
        return result

    def optimise_window(self, route: Route, touched: list[int]) -> Route:
        """Re-optimise the positions of the stops around ``touched``, the rest fixed."""
        count = len(route.groups)
        if not touched:
            return route
        first = max(min(touched) - 1, 0)
        last_free = min(max(touched) + 1, count - 1, first + WINDOW_STOPS - 1)
        last = min(last_free + 2, count - 1)
        times = route_times(self.scenario, route.groups, route.positions, route.lateness)
        carrier = self.scenario.carrier
        if first == 0:
            origin = np.asarray(carrier.start, dtype=float)
            heading, clock = carrier.heading, 0.0
        else:
            origin = route.positions[first - 1]
            heading, clock = float(times.heading[first - 1]), float(times.depart[first - 1])
        tail = (
            float(np.max(times.finish[last + 1 :]) - times.arrive[last])
            if last < count - 1
            else -math.inf
        )
        free = np.zeros(last - first + 1, dtype=bool)
        free[: last_free - first + 1] = True
        chain = Chain(
            origin,
            heading,
            clock,
            tuple(route.groups[first : last + 1]),
            route.positions[first : last + 1].copy(),
            free,
            tail,
        )
        points = optimise_chain(
            self.scenario, chain, max_iterations=WINDOW_ITERATIONS, tolerance=1e-7
        )
        result = route.copy()
        result.positions[first : last + 1] = points
        self.settle(result, list(range(first, last_free + 1)))
        return result

    def consider(self, candidate: Route, touched: list[int]) -> bool:
        """Keep ``candidate`` (quick positions, then re-optimised) if it scores better."""
        self.settle(candidate, touched)
        quick = self.measure(candidate)
        if quick < self.score:
            self.current, self.score = candidate, quick
            return True
        small = len(candidate.groups) <= WHOLE_ROUTE_STOPS
        if not small and quick[0] > self.score[0] + self.gate:
            return False
        polished = (
            self.optimise_whole(candidate) if small else self.optimise_window(candidate, touched)
        )
        score = self.measure(polished)
        if score < self.score:
            self.current, self.score = polished, score
            return True
        return False

    # -- geometry helpers ------------------------------------------------------

    def near_stops(self, point: FloatArray, exclude: int, count: int = NEIGHBOURS) -> list[int]:
        gaps = np.hypot(*(self.current.positions - point).T)
        if len(gaps) <= WHOLE_ROUTE_STOPS:
            count = len(gaps)
        if 0 <= exclude < len(gaps):
            gaps[exclude] = np.inf
        order = np.argsort(gaps, kind="stable")[:count]
        return [int(k) for k in order if np.isfinite(gaps[k])]

    def joined_position(self, group: Group, position: FloatArray, task: int) -> FloatArray | None:
        """A position reaching ``group`` and ``task``: from ``position`` towards the task."""
        if self.reaches_task(task, position):
            return position
        target = self.xy[task]
        gap = float(np.hypot(*(position - target)))
        toward = target + (position - target) * (self.reach[task] * (1.0 - REACH_INSET) / gap)
        moved = retreat(self.scenario, group, toward, position)
        return moved if self.reaches_task(task, moved) else None

    def reaches_task(self, task: int, position: FloatArray) -> bool:
        return bool(np.hypot(*(position - self.xy[task])) <= self.reach[task])

    def common_position(
        self, first: Group, at_first: FloatArray, second: Group, at_second: FloatArray
    ) -> FloatArray | None:
        """A point of the segment between two stops that reaches both groups, if any."""
        span = float(np.hypot(*(at_second - at_first)))
        if span == 0.0:
            return at_first.copy()
        reach_first = retreat(self.scenario, first, at_second, at_first)
        reach_second = retreat(self.scenario, second, at_first, at_second)
        high = float(np.hypot(*(reach_first - at_first))) / span
        low = 1.0 - float(np.hypot(*(reach_second - at_second))) / span
        if high < low:
            return None
        return np.asarray(at_first + 0.5 * (low + high) * (at_second - at_first))

    # -- moves -----------------------------------------------------------------

    def stop_of(self, task: int) -> int:
        for k, group in enumerate(self.current.groups):
            if task in group:
                return k
        raise KeyError(task)

    def relocate_task(self) -> bool:
        """Move one task to a nearby stop (its old stop disappears if left empty)."""
        route = self.current
        task = int(self.rng.integers(self.scenario.task_count))
        source = self.stop_of(task)
        for target in self.near_stops(self.xy[task], source):
            position = self.joined_position(route.groups[target], route.positions[target], task)
            if position is None:
                continue
            candidate = route.copy()
            candidate.groups[target] = (*candidate.groups[target], task)
            candidate.positions[target] = position
            touched = [target]
            if not candidate.remove_task(task, source):
                touched.append(source)
            else:
                touched = [k - (k > source) for k in touched]
                touched += [k for k in (source - 1, source) if 0 <= k < len(candidate.groups)]
            if self.consider(candidate, sorted(set(touched))):
                return True
        return False

    def isolate_task(self) -> bool:
        """Serve one task from a stop of its own, next to its old stop."""
        route = self.current
        task = int(self.rng.integers(self.scenario.task_count))
        source = self.stop_of(task)
        if len(route.groups[source]) < 2:
            return False
        for slot in (source, source + 1):
            before = (
                route.positions[slot - 1]
                if slot > 0
                else np.asarray(self.scenario.carrier.start, dtype=float)
            )
            point = self.new_stop_point(before, task)
            candidate = route.copy()
            candidate.groups[source] = tuple(q for q in route.groups[source] if q != task)
            candidate.groups.insert(slot, (task,))
            candidate.positions = np.insert(candidate.positions, slot, point, axis=0)
            candidate.lateness = np.insert(candidate.lateness, slot, 0.0)
            moved_source = source + (slot <= source)
            if self.consider(candidate, sorted({slot, moved_source})):
                return True
        return False

    def merge_stops(self) -> bool:
        """Serve two nearby stops' tasks from one stop."""
        route = self.current
        count = len(route.groups)
        if count < 2:
            return False
        first = int(self.rng.integers(count))
        for second in self.near_stops(route.positions[first], first, 3):
            a, b = sorted((first, second))
            point = self.common_position(
                route.groups[a], route.positions[a], route.groups[b], route.positions[b]
            )
            if point is None:
                continue
            for keep in (a, b):
                candidate = route.copy()
                candidate.groups[keep] = route.groups[a] + route.groups[b]
                candidate.positions[keep] = point
                drop = b if keep == a else a
                candidate.delete_stop(drop)
                index = keep - (drop < keep)
                touched = {index} | {k for k in (drop - 1, drop) if 0 <= k < len(candidate.groups)}
                if self.consider(candidate, sorted(touched)):
                    return True
        return False

    def split_stop(self) -> bool:
        """Split a stop's tasks in two by their two farthest-apart tasks."""
        route = self.current
        big = [k for k, g in enumerate(route.groups) if len(g) > 1]
        if not big:
            return False
        k = big[int(self.rng.integers(len(big)))]
        group = route.groups[k]
        points = self.xy[list(group)]
        gaps = np.hypot(
            points[:, None, 0] - points[None, :, 0], points[:, None, 1] - points[None, :, 1]
        )
        i, j = np.unravel_index(int(np.argmax(gaps)), gaps.shape)
        near_i = np.hypot(*(points - points[i]).T) <= np.hypot(*(points - points[j]).T)
        if near_i.all():  # tasks at one ground point: split off one of them
            near_i[int(self.rng.integers(len(group)))] = False
        parts = [
            tuple(q for q, s in zip(group, near_i, strict=True) if s),
            tuple(q for q, s in zip(group, near_i, strict=True) if not s),
        ]
        position = route.positions[k]
        places = [
            retreat(self.scenario, part, self.xy[list(part)].mean(axis=0), position)
            for part in parts
        ]
        for order in ((0, 1), (1, 0)):
            candidate = route.copy()
            candidate.groups[k : k + 1] = [parts[order[0]], parts[order[1]]]
            candidate.positions = np.insert(candidate.positions, k + 1, places[order[1]], axis=0)
            candidate.positions[k] = places[order[0]]
            candidate.lateness = np.insert(candidate.lateness, k, 0.0)
            if self.consider(candidate, [k, k + 1]):
                return True
        return False

    def relocate_stop(self) -> bool:
        """Move one stop to just before or after one of its nearest stops."""
        route = self.current
        count = len(route.groups)
        if count < 3:
            return False
        k = int(self.rng.integers(count))
        for other in self.near_stops(route.positions[k], k, 3):
            for slot in (other, other + 1):
                if slot in (k, k + 1):
                    continue
                order = [s for s in range(count) if s != k]
                insert_at = order.index(other) + (slot == other + 1)
                order.insert(insert_at, k)
                candidate = Route(
                    [route.groups[s] for s in order],
                    route.positions[order].copy(),
                    route.lateness[order].copy(),
                )
                new_k = order.index(k)
                touched = {new_k} | {order.index(s) for s in (k - 1, k + 1) if 0 <= s < count}
                if self.consider(candidate, sorted(touched)):
                    return True
        return False

    def reverse_run(self) -> bool:
        """2-opt: reverse the stops between a stop and one of its nearest stops."""
        route = self.current
        count = len(route.groups)
        if count < 3:
            return False
        k = int(self.rng.integers(count))
        for other in self.near_stops(route.positions[k], k, 3):
            a, b = sorted((k, other))
            order = list(range(a)) + list(range(b, a - 1, -1)) + list(range(b + 1, count))
            candidate = Route(
                [route.groups[s] for s in order],
                route.positions[order].copy(),
                route.lateness[order].copy(),
            )
            if self.consider(candidate, [a, b]):
                return True
        return False

    def fits(self, group: Group) -> bool:
        """Whether one stop can reach every task of ``group`` (cached minimax test)."""
        key = frozenset(group)
        if key not in self.fitting:
            point, farthest = minimax_point(self.scenario, group)
            self.fitting[key] = farthest <= self.scenario.uav.range
            self.anchors[key] = point
        return self.fitting[key]

    def structures_near(self, groups: list[Group]) -> list[list[Group]]:
        """Every structure one move away: a task to another or a new stop, two stops
        merged, a stop split in two, a stop moved in the order, a run reversed."""
        count = len(groups)
        found: list[list[Group]] = []
        for a, group in enumerate(groups):
            for task in group:
                rest = tuple(q for q in group if q != task)
                base = (
                    [*groups[:a], rest, *groups[a + 1 :]]
                    if rest
                    else [*groups[:a], *groups[a + 1 :]]
                )
                for b in range(count):
                    if b == a:
                        continue
                    target = b if rest or b < a else b - 1
                    joined = (*base[target], task)
                    if self.fits(joined):
                        found.append([*base[:target], joined, *base[target + 1 :]])
                if rest:
                    for slot in range(len(base) + 1):
                        found.append([*base[:slot], (task,), *base[slot:]])
            if len(group) > 1:
                tasks = list(group)
                for size in range(1, len(tasks) // 2 + 1):
                    for part in itertools.combinations(tasks, size):
                        other = tuple(q for q in tasks if q not in part)
                        for pair in ((part, other), (other, part)):
                            found.append([*groups[:a], *pair, *groups[a + 1 :]])
        for a, b in itertools.combinations(range(count), 2):
            union = groups[a] + groups[b]
            if self.fits(union):
                for keep in (a, b):
                    merged = list(groups)
                    merged[keep] = union
                    del merged[b if keep == a else a]
                    found.append(merged)
        for a in range(count):
            others = [*groups[:a], *groups[a + 1 :]]
            for slot in range(count):
                if slot != a:
                    found.append([*others[:slot], groups[a], *others[slot:]])
        for a, b in itertools.combinations(range(count), 2):
            found.append([*groups[:a], *groups[a : b + 1][::-1], *groups[b + 1 :]])
        return found

    def best_neighbour(self) -> bool:
        """Short missions: rank every one-move structure by its score with each stop at its
        minimax point, re-optimise the positions of the best few, keep the best if better."""
        route = self.current
        ranked: list[tuple[tuple[float, float], int, Route]] = []
        seen = {tuple(frozenset(g) for g in route.groups)}
        for index, groups in enumerate(self.structures_near(route.groups)):
            key = tuple(frozenset(g) for g in groups)
            if key in seen:
                continue
            seen.add(key)
            positions = np.array([self.anchor(g) for g in groups])
            option = Route(list(groups), positions, np.zeros(len(groups)))
            self.settle(option, list(range(len(groups))))
            ranked.append((self.measure(option), index, option))
        ranked.sort(key=lambda item: (item[0], item[1]))
        shortlist = ranked[:SHORTLIST]
        if len(ranked) > SHORTLIST:
            shortlist.append(ranked[SHORTLIST + int(self.rng.integers(len(ranked) - SHORTLIST))])
        best: tuple[tuple[float, float], Route] | None = None
        for _, _, option in shortlist:
            polished = self.optimise_whole(option)
            score = self.measure(polished)
            if best is None or score < best[0]:
                best = (score, polished)
        if best is not None and best[0] < self.score:
            self.current, self.score = best[1], best[0]
            return True
        return False

    def polish(self) -> bool:
        """Re-optimise the positions around the stop that finishes last, or a random one."""
        route = self.current
        count = len(route.groups)
        times = route_times(self.scenario, route.groups, route.positions, route.lateness)
        if self.rng.random() < 0.5:
            k = int(np.argmax(times.finish))
        else:
            k = int(self.rng.integers(count))
        if count <= WHOLE_ROUTE_STOPS:
            candidate = self.optimise_whole(route)
        else:
            candidate = self.optimise_window(route, [max(k - 1, 0), min(k + 1, count - 1)])
        score = self.measure(candidate)
        if score < self.score:
            self.current, self.score = candidate, score
            return True
        return False

    def insert_task(self, route: Route, task: int) -> Route:
        """Greedy insertion: the best (quick score) of joining each stop or a new stop anywhere
        (routes of more than :data:`INSERT_ALL_STOPS` stops: near the task only,
        :meth:`insert_task_near`)."""
        if len(route.groups) > INSERT_ALL_STOPS:
            return self.insert_task_near(route, task)
        best: tuple[tuple[float, float], Route] | None = None
        start = np.asarray(self.scenario.carrier.start, dtype=float)
        count = len(route.groups)
        options: list[Route] = []
        for target in range(count):
            position = self.joined_position(route.groups[target], route.positions[target], task)
            if position is None:
                continue
            option = route.copy()
            option.groups[target] = (*option.groups[target], task)
            option.positions[target] = position
            self.settle(option, [target])
            options.append(option)
        for slot in range(count + 1):
            before = route.positions[slot - 1] if slot > 0 else start
            point = self.new_stop_point(before, task)
            option = route.copy()
            option.groups.insert(slot, (task,))
            option.positions = np.insert(option.positions, slot, point, axis=0)
            option.lateness = np.insert(option.lateness, slot, 0.0)
            self.settle(option, [slot])
            options.append(option)
        for option in options:
            score = self.measure(option)
            if best is None or score < best[0]:
                best = (score, option)
        assert best is not None
        return best[1]

    def new_stop_point(self, before: FloatArray, task: int) -> FloatArray:
        """Where a new stop serving only ``task`` goes after the point ``before``: the
        nearest point from which the task is in range (with the plan's slack)."""
        return np.array(
            nearest_reachable_point(
                (float(before[0]), float(before[1])),
                self.scenario.tasks[task],
                self.scenario.uav.range * (1.0 - PLAN_SLACK),
            )
        )

    def insert_task_near(self, route: Route, task: int) -> Route:
        """:meth:`insert_task` for a long route: joining one of the :data:`INSERT_NEAR` stops
        nearest the task, or a new stop just before or after one of them, each scored by
        re-timing only the stops the insertion changes (:meth:`Splice.score`)."""
        start = np.asarray(self.scenario.carrier.start, dtype=float)
        base = Splice.of(self.scenario, route)
        gaps = np.hypot(*(route.positions - self.xy[task]).T)
        near = sorted(int(k) for k in np.argsort(gaps, kind="stable")[:INSERT_NEAR])
        options: list[tuple[int, int, Group, FloatArray]] = []
        for target in near:
            position = self.joined_position(route.groups[target], route.positions[target], task)
            if position is not None:
                options.append((target, target + 1, (*route.groups[target], task), position))
        for slot in sorted({k + d for k in near for d in (0, 1)}):
            before = route.positions[slot - 1] if slot > 0 else start
            point = self.new_stop_point(before, task)
            options.append((slot, slot, (task,), point))
        scored: list[tuple[tuple[float, float], int, int, Group, FloatArray, float]] = []
        for first, end, group, position in options:
            group = unloading_order(self.scenario, group, position)
            lateness = stop_lateness(self.scenario, group, position)
            score = base.score(self.scenario, route, first, end, group, position, lateness)
            scored.append((score, first, end, group, position, lateness))
        assert scored
        lowest = min(item[0] for item in scored)
        # Options that tie up to rounding are told apart by their whole-route score, as
        # the exhaustive insertion does (the first of equals wins).
        close = [
            item
            for item in scored
            if item[0][0] <= lowest[0] + SPLICE_TIE and item[0][1] <= lowest[1] + SPLICE_TIE
        ]
        best: tuple[tuple[float, float], Route] | None = None
        for _, first, end, group, position, lateness in close:
            result = route.copy()
            result.groups[first:end] = [group]
            if end == first:
                result.positions = np.insert(result.positions, first, position, axis=0)
                result.lateness = np.insert(result.lateness, first, lateness)
            else:
                result.positions[first] = position
                result.lateness[first] = lateness
            if len(close) == 1:
                return result
            score = self.measure(result)
            if best is None or score < best[0]:
                best = (score, result)
        assert best is not None
        return best[1]

    def ruin_recreate(self) -> bool:
        """Take out a task and its nearest neighbours, then reinsert them greedily."""
        route = self.current
        m = self.scenario.task_count
        seed = int(self.rng.integers(m))
        size = min(m, 1 + int(self.rng.integers(RUIN_TASKS)))
        gaps = np.hypot(*(self.xy - self.xy[seed]).T)
        removed = [int(q) for q in np.argsort(gaps, kind="stable")[:size]]
        taken = set(removed)
        kept = [
            (tuple(q for q in g if q not in taken), p, late, len(g))
            for g, p, late in zip(route.groups, route.positions, route.lateness, strict=True)
        ]
        kept = [item for item in kept if item[0]]
        if not kept:
            return False
        partial = Route(
            [g for g, _, _, _ in kept],
            np.array([p for _, p, _, _ in kept], dtype=float),
            np.zeros(len(kept)),
        )
        if len(kept) > INSERT_ALL_STOPS:  # long route: re-settle only the stops that lost tasks
            partial.lateness = np.array([late for _, _, late, _ in kept], dtype=float)
            self.settle(partial, [k for k, item in enumerate(kept) if len(item[0]) < item[3]])
        else:
            self.settle(partial, list(range(len(kept))))
        self.rng.shuffle(removed)
        for task in removed:
            partial = self.insert_task(partial, task)
        touched = [k for k, g in enumerate(partial.groups) if taken.intersection(g)]
        return self.consider(partial, touched)

    def construct(self) -> Route:
        """A fresh route: every task inserted greedily (:meth:`insert_task`) in random order."""
        order = [int(q) for q in self.rng.permutation(self.scenario.task_count)]
        first = order[0]
        point = self.new_stop_point(np.asarray(self.scenario.carrier.start, dtype=float), first)
        route = Route([(first,)], point[None, :], np.zeros(1))
        self.settle(route, [0])
        for task in order[1:]:
            route = self.insert_task(route, task)
        if len(route.groups) <= WHOLE_ROUTE_STOPS:
            route = self.optimise_whole(route)
        return route

    def perturb(self, route: Route, moves: int) -> Route:
        """A random kick from ``route``: a few random moves kept whatever their score
        (a task to a random nearby stop, a stop to a random place in the order, a stop
        split in two), then the positions re-optimised on short routes."""
        kicked = route.copy()
        for _ in range(moves):
            kind = int(self.rng.integers(3))
            count = len(kicked.groups)
            if kind == 1 and count >= 2:
                k, slot = (int(v) for v in self.rng.integers(count, size=2))
                order = [s for s in range(count) if s != k]
                order.insert(slot, k)
                kicked = Route(
                    [kicked.groups[s] for s in order],
                    kicked.positions[order].copy(),
                    kicked.lateness[order].copy(),
                )
                continue
            big = [k for k, g in enumerate(kicked.groups) if len(g) > 1]
            if kind == 2 and big:
                k = big[int(self.rng.integers(len(big)))]
                group = list(kicked.groups[k])
                self.rng.shuffle(group)
                cut = 1 + int(self.rng.integers(len(group) - 1))
                kicked.groups[k : k + 1] = [tuple(group[:cut]), tuple(group[cut:])]
                kicked.positions = np.insert(kicked.positions, k, kicked.positions[k], axis=0)
                kicked.lateness = np.insert(kicked.lateness, k, 0.0)
                continue
            task = int(self.rng.integers(self.scenario.task_count))
            source = next(k for k, g in enumerate(kicked.groups) if task in g)
            gaps = np.hypot(*(kicked.positions - self.xy[task]).T)
            gaps[source] = np.inf
            options = [
                int(k) for k in np.argsort(gaps, kind="stable")[:NEIGHBOURS] if np.isfinite(gaps[k])
            ]
            self.rng.shuffle(options)
            for target in options:
                position = self.joined_position(
                    kicked.groups[target], kicked.positions[target], task
                )
                if position is None:
                    continue
                kicked.groups[target] = (*kicked.groups[target], task)
                kicked.positions[target] = position
                kicked.remove_task(task, source)
                break
        self.settle(kicked, list(range(len(kicked.groups))))
        if len(kicked.groups) <= WHOLE_ROUTE_STOPS:
            kicked = self.optimise_whole(kicked)
        return kicked


MOVES = (
    ("relocate_task", 3.0),
    ("merge_stops", 2.0),
    ("isolate_task", 1.0),
    ("split_stop", 1.0),
    ("relocate_stop", 1.0),
    ("reverse_run", 1.0),
    ("polish", 1.0),
    ("ruin_recreate", 2.0),
)


def refine_route(
    scenario: Scenario, start: list[Stop], params: RefineParams, started: float | None = None
) -> tuple[list[Stop], dict[str, float]]:
    """Run the search from ``start``; returns the best stops found and search figures.

    The time limit runs from ``started`` (a ``time.process_time()`` value: seconds of CPU of
    this process, so that a loaded machine does not cut the search; default now).
    """
    started = time.process_time() if started is None else started
    rng = np.random.default_rng(params.seed)
    route = route_from_stops(scenario, start)
    if len(route.groups) <= WHOLE_ROUTE_STOPS:
        positions, _ = optimise_route(scenario, route.groups, [route.positions], max_iterations=60)
        route = Route(route.groups, positions, route.lateness.copy())
        route.lateness = np.array(
            [stop_lateness(scenario, g, p) for g, p in zip(route.groups, positions, strict=True)]
        )
    search = RouteSearch(scenario, route, rng)
    best, best_score = search.current.copy(), search.score
    names = [name for name, _ in MOVES]
    weights = np.array([w for _, w in MOVES])
    weights /= weights.sum()
    stale_limit = STALE_PER_STOP * len(route.groups) + STALE_BASE
    stale = iterations = accepted = restarts = 0
    while True:
        if params.max_iterations is not None:
            if iterations >= params.max_iterations:
                break
        elif time.process_time() - started >= params.time_limit:
            break
        iterations += 1
        if scenario.task_count <= NEIGHBOURHOOD_TASKS and rng.random() < 0.5:
            move = "best_neighbour"
        else:
            move = names[int(rng.choice(len(names), p=weights))]
        if getattr(search, move)():
            accepted += 1
            stale = 0
            if search.score < best_score:
                best, best_score = search.current.copy(), search.score
        else:
            stale += 1
        if stale >= stale_limit:
            restarts += 1
            stale = 0
            if scenario.task_count <= FRESH_TASKS and restarts % 3 == 0:
                kicked = search.construct()
            elif restarts % 3 == 1:
                # The whole route backwards: far stops first lets their long flights run
                # while the carrier comes back, a change no short run of moves makes.
                backwards = Route(
                    best.groups[::-1], best.positions[::-1].copy(), best.lateness[::-1].copy()
                )
                kicked = search.perturb(backwards, int(rng.integers(2)))
            else:
                kicked = search.perturb(best, 1 + int(rng.integers(3)))
            search.current, search.score = kicked, search.measure(kicked)
    stops = route_to_stops(best)
    figures = {
        "iterations": float(iterations),
        "accepted": float(accepted),
        "restarts": float(restarts),
    }
    return stops, figures


def search_budget(time_limit: float, task_count: int) -> float:
    """Seconds of search: ``time_limit`` up to :data:`BUDGET_TASKS` tasks, then in
    proportion to m (about 8.3 s at 100 tasks with the default 1 s), beyond
    :data:`BUDGET_STEEPER` tasks as m^1.5 (both the kicks a large tour needs and the
    cost of each grow with m: 23.6 s at 200, 43.3 s at 300), at most
    :data:`BUDGET_CAP` × ``time_limit`` (50 s from 331 tasks on)."""
    linear = task_count / BUDGET_TASKS
    steeper = math.sqrt(max(1.0, task_count / BUDGET_STEEPER))
    return time_limit * min(max(1.0, linear * steeper), BUDGET_CAP)


def free_stops(scenario: Scenario) -> bool:
    """Whether a stop costs no time (τ = 0): the makespan is then driven by the carrier's
    path, and the shortest tour through the reach discs (:mod:`planners.touring`) is the
    natural start."""
    return scenario.carrier.unload_time == 0.0


def returns_to_start(scenario: Scenario) -> bool:
    """``carrier.return_to_start``: the disc tour is then closed."""
    return scenario.carrier.return_to_start


def touring_stops(scenario: Scenario, params: RefineParams, started: float) -> list[Stop] | None:
    """Stops at the touching points of the shortest tour through every task's reach disc
    (closed when the carrier returns to its start, else open), one stop per point; tasks
    whose points coincide share the stop. ``None`` if a task is out of reach."""
    tasks = scenario.task_array
    range_ = scenario.uav.range
    radii = reach_radii(tasks[:, 2], range_, TOURING_SLACK, squared_range=range_**2)
    if np.any(radii <= 0.0):  # a task at the height of the range: only right below it
        return None
    left = max(params.time_limit - (time.process_time() - started), 0.0)
    tour = disc_tour(
        tasks[:, :2],
        radii,
        np.asarray(scenario.carrier.start, dtype=float),
        returns_to_start(scenario),
        seed=params.seed,
        kicks=params.max_iterations,
        time_limit=left,
    )
    stops: list[Stop] = []
    for task, point in zip(tour.order, tour.points, strict=True):
        position = (float(point[0]), float(point[1]))
        if stops and stops[-1].position == position:
            stops[-1] = Stop(position, (*stops[-1].tasks, task))
        else:
            stops.append(Stop(position, (task,)))
    return stops if stops_in_range(scenario, stops) else None


class RefinePlanner:
    name: ClassVar[str] = "refine"
    description: ClassVar[str] = (
        "best of lee2016/tsp/nearest, improved by local search on the true makespan"
    )
    Params: ClassVar[type[PlannerParams]] = RefineParams
    collect: ClassVar[str] = "native"  # collect missions: planners.collect_search

    def stops(self, scenario: Scenario, params: PlannerParams) -> list[Stop]:
        assert isinstance(params, RefineParams)
        if scenario.is_collect:
            from planners.collect_search import plan_collect

            return plan_collect(scenario, params).stops()
        started = time.process_time()  # CPU seconds: the budget is work, not wall time
        budget = search_budget(params.time_limit, scenario.task_count)
        with single_threaded():
            _, start = best_baseline(scenario)
            if scenario.obstacles:  # paths around obstacles: planners.site_search
                return search_site(
                    scenario, start, params.seed, budget, params.max_iterations, started
                )
            if free_stops(scenario):
                share = RefineParams(
                    params.margin, TOURING_SHARE * budget, params.max_iterations, params.seed
                )
                toured = touring_stops(scenario, share, started)
                if toured is not None and plan_makespan(scenario, toured) < plan_makespan(
                    scenario, start
                ):
                    start = toured
            params = RefineParams(params.margin, budget, params.max_iterations, params.seed)
            found, _ = refine_route(scenario, start, params, started)
            if stops_in_range(scenario, found) and plan_makespan(scenario, found) < plan_makespan(
                scenario, start
            ):
                return found
            return start
