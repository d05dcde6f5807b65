"""``refine`` on a site with obstacles: local search on the true makespan with paths.

The free-plane search of :mod:`planners.refine` places stops with straight legs and
spherical reach (its stop positions are optimised by SLSQP in the empty plane), so on a
site with obstacles (:mod:`dessim.site`) refine searches here instead. It starts from
the best baseline (repaired by :func:`planners.obstacles.feasible_stops`) and scores
every candidate by the true noiseless makespan of eq. (2) with the site's paths — the
carrier's least-time polyline legs (eq. (1)'s f(w, w′)) and the UAVs' flight paths —
through :func:`planners.baselines.plan_makespan`, ties broken by the carrier's
distance. Every move keeps the plan feasible on the site: each stop in the carrier's
free space connected to its start, and reaching each of its tasks along its flight path
within the margin-reduced range (geodesic reach).

Moves, chosen at random with the weights of :data:`SITE_MOVES`:

- ``reverse_run``: reverse a run of stops (2-opt on the true leg times);
- ``relocate_stop``: move one stop elsewhere in the order;
- ``move_task``: give a task to one of the :data:`NEIGHBOURS` nearest stops that reaches it;
- ``merge_stops``: serve two nearby stops' tasks from one of their positions, or from
  their midpoint, where that point reaches all of them;
- ``shift_stop``: move a stop part of the way (:data:`STEPS`) towards the previous stop,
  the next one or its tasks' ground centroid, where it still reaches its tasks;
- ``split_stop``: give one of a stop's tasks its own new stop, right after it, at the
  task's witness (:meth:`dessim.site.ObstacleSite.witness`).

A move is kept when it lowers the score; the search runs until the budget of
:mod:`planners.refine` (CPU seconds) or ``max_iterations`` moves. All random choices
come from one ``numpy`` generator seeded with ``seed``. Times in seconds, positions in
metres.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from dessim.plan import Plan, Stop
from dessim.scenario import Point2, Scenario
from dessim.schedule import evaluate
from dessim.site import ObstacleSite, site_of
from planners.obstacles import site_feasible

#: The moves and their relative weights.
SITE_MOVES: tuple[tuple[str, float], ...] = (
    ("reverse_run", 2.0),
    ("relocate_stop", 2.0),
    ("move_task", 2.0),
    ("merge_stops", 2.0),
    ("shift_stop", 3.0),
    ("split_stop", 1.0),
)
#: How many nearby stops a move considers as partners.
NEIGHBOURS = 5
#: The fractions of the way a ``shift_stop`` move tries.
STEPS = (0.15, 0.4, 0.7)

Score = tuple[float, float]


def site_score(scenario: Scenario, stops: list[Stop]) -> Score:
    """(makespan, carrier distance) with the site's paths; (inf, inf) when the site
    refuses the stops (:func:`planners.obstacles.site_feasible`) or no stop is left."""
    if not stops or not site_feasible(scenario, stops):
        return (math.inf, math.inf)
    schedule = evaluate(scenario, Plan(scenario.name, "refine", tuple(stops)))
    return (schedule.makespan, schedule.carrier_distance)


class SiteSearch:
    """The current stops, their score, and the moves of the module docstring."""

    def __init__(self, scenario: Scenario, stops: list[Stop], rng: np.random.Generator) -> None:
        site = site_of(scenario)
        assert isinstance(site, ObstacleSite)
        self.scenario, self.site, self.rng = scenario, site, rng
        self.stops = list(stops)
        self.score = site_score(scenario, self.stops)

    def attempt(self, candidate: list[Stop]) -> bool:
        """Keep ``candidate`` if it scores lower."""
        score = site_score(self.scenario, candidate)
        if score < self.score:
            self.stops, self.score = candidate, score
            return True
        return False

    def serves(self, position: Point2, tasks: tuple[int, ...]) -> bool:
        """Whether a stop at ``position`` may serve ``tasks``: a free, reachable point
        whose flight path to each is within the range."""
        if self.site.stop_problem(position) is not None:
            return False
        return all(self.site.reaches(position, self.scenario.tasks[q]) for q in tasks)

    def _pick(self) -> int:
        return int(self.rng.integers(len(self.stops)))

    def _neighbours(self, index: int) -> list[int]:
        """The :data:`NEIGHBOURS` other stops nearest stop ``index``."""
        at = np.asarray(self.stops[index].position)
        others = [k for k in range(len(self.stops)) if k != index]
        if not others:
            return []
        places = np.asarray([self.stops[k].position for k in others])
        order = np.argsort(np.hypot(*(places - at).T), kind="stable")[:NEIGHBOURS]
        return [others[k] for k in order.tolist()]

    def reverse_run(self) -> bool:
        if len(self.stops) < 2:
            return False
        i, j = sorted(self.rng.choice(len(self.stops), 2, replace=False).tolist())
        return self.attempt([*self.stops[:i], *self.stops[i : j + 1][::-1], *self.stops[j + 1 :]])

    def relocate_stop(self) -> bool:
        if len(self.stops) < 2:
            return False
        i, j = self.rng.choice(len(self.stops), 2, replace=False).tolist()
        stops = list(self.stops)
        stops.insert(j, stops.pop(i))
        return self.attempt(stops)

    def move_task(self) -> bool:
        index = self._pick()
        source = self.stops[index]
        if not source.tasks:
            return False
        task = source.tasks[int(self.rng.integers(len(source.tasks)))]
        for other in self._neighbours(index):
            target = self.stops[other]
            if not self.serves(target.position, (task,)):
                continue
            stops = list(self.stops)
            stops[other] = Stop(target.position, (*target.tasks, task))
            stops[index] = Stop(source.position, tuple(q for q in source.tasks if q != task))
            if self.attempt([s for s in stops if s.tasks]):
                return True
        return False

    def merge_stops(self) -> bool:
        index = self._pick()
        partners = self._neighbours(index)
        if not partners:
            return False
        other = partners[int(self.rng.integers(len(partners)))]
        a, b = self.stops[index], self.stops[other]
        tasks = (*a.tasks, *b.tasks)
        middle = ((a.position[0] + b.position[0]) / 2.0, (a.position[1] + b.position[1]) / 2.0)
        for position in (a.position, b.position, middle):
            if not self.serves(position, tasks):
                continue
            for keep in (index, other):
                stops = list(self.stops)
                stops[keep] = Stop(position, tasks)
                del stops[other if keep == index else index]
                if self.attempt(stops):
                    return True
        return False

    def shift_stop(self) -> bool:
        index = self._pick()
        stop = self.stops[index]
        before = self.stops[index - 1].position if index else self.scenario.carrier.start
        targets = [before]
        if index + 1 < len(self.stops):
            targets.append(self.stops[index + 1].position)
        ground = np.asarray([self.scenario.tasks[q][:2] for q in stop.tasks]).mean(axis=0)
        targets.append((float(ground[0]), float(ground[1])))
        target = targets[int(self.rng.integers(len(targets)))]
        for step in STEPS:
            position = (
                stop.position[0] + step * (target[0] - stop.position[0]),
                stop.position[1] + step * (target[1] - stop.position[1]),
            )
            if position == stop.position or not self.serves(position, stop.tasks):
                continue
            stops = list(self.stops)
            stops[index] = Stop(position, stop.tasks)
            if self.attempt(stops):
                return True
        return False

    def split_stop(self) -> bool:
        index = self._pick()
        stop = self.stops[index]
        if len(stop.tasks) < 2:
            return False
        task = stop.tasks[int(self.rng.integers(len(stop.tasks)))]
        witness = self.site.witness(self.scenario.tasks[task])
        if witness is None:
            return False
        stops = list(self.stops)
        stops[index] = Stop(stop.position, tuple(q for q in stop.tasks if q != task))
        stops.insert(index + 1, Stop(witness, (task,)))
        return self.attempt(stops)


def search_site(
    scenario: Scenario,
    start: list[Stop],
    seed: int,
    budget: float,
    max_iterations: int | None,
    started: float,
) -> list[Stop]:
    """The stops after the search from ``start`` (never scoring worse): ``budget`` CPU
    seconds from ``started`` (a ``time.process_time()`` value), or exactly
    ``max_iterations`` moves when that is set (reproducible on any machine)."""
    if scenario.is_collect or not start:
        return list(start)
    rng = np.random.default_rng(seed)
    search = SiteSearch(scenario, start, rng)
    if not math.isfinite(search.score[0]):
        return list(start)
    moves: list[Callable[[], bool]] = [getattr(search, name) for name, _ in SITE_MOVES]
    weights = np.array([weight for _, weight in SITE_MOVES])
    weights /= weights.sum()
    iterations = 0
    while True:
        if max_iterations is not None:
            if iterations >= max_iterations:
                break
        elif time.process_time() - started >= budget:
            break
        iterations += 1
        moves[int(rng.choice(len(moves), p=weights))]()
    return search.stops
