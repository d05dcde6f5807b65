"""Pluggable deployment planners (no SimPy here): the planning API, the registry, bounds.

Importing this package imports no planner: the registry holds ``"module:Class"``
specs and imports a planner when it is asked for (:mod:`planners.registry`).
"""

from planners.api import PlannerError, make_plan, predict
from planners.base import Planner, PlannerParams, build_params
from planners.bounds import lower_bound
from planners.registry import get_planner, planner_class, planner_names, register, registry

__all__ = [
    "Planner",
    "PlannerError",
    "PlannerParams",
    "build_params",
    "get_planner",
    "lower_bound",
    "make_plan",
    "planner_class",
    "planner_names",
    "predict",
    "register",
    "registry",
]
