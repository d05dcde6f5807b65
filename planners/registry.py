"""Planners by name: the built-ins plus those of the ``dessim.planners`` entry-point group.

A third-party package registers ``name = "module:PlannerClass"`` under the
entry-point group ``dessim.planners``; an unknown name gets a "did you mean".
"""

from __future__ import annotations

import difflib
from functools import cache
from importlib.metadata import entry_points

from dessim.errors import InputError
from planners.base import Planner

ENTRY_POINT_GROUP = "dessim.planners"


def _builtins() -> list[type[Planner]]:
    from planners.exact import ExactPlanner
    from planners.lee2016 import Lee2016Planner
    from planners.nearest import NearestPlanner
    from planners.refine import RefinePlanner
    from planners.tsp import TSPPlanner

    found: list[type[Planner]] = [
        Lee2016Planner,
        NearestPlanner,
        TSPPlanner,
        RefinePlanner,
        ExactPlanner,
    ]
    return found


@cache
def registry() -> dict[str, type[Planner]]:
    """Every planner by name: built-ins first, then entry points (which cannot shadow them)."""
    planners: dict[str, type[Planner]] = {p.name: p for p in _builtins()}
    for entry in entry_points(group=ENTRY_POINT_GROUP):
        if entry.name not in planners:
            planners[entry.name] = entry.load()
    return planners


def planner_names() -> list[str]:
    return list(registry())


def get_planner(name: str, source: str = "--planner") -> Planner:
    """An instance of the named planner, or an InputError with a suggestion."""
    planners = registry()
    if name not in planners:
        close = difflib.get_close_matches(name, planners, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise InputError(source, f"unknown planner {name!r} (known: {', '.join(planners)}){hint}")
    return planners[name]()
