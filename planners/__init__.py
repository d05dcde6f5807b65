"""Pluggable deployment planners (no SimPy here): registry, geometry, lower bounds."""

from planners.api import PlannerError, make_plan, predict
from planners.base import Planner, PlannerParams, build_params
from planners.bounds import lower_bound
from planners.registry import get_planner, planner_names, registry

__all__ = [
    "Planner",
    "PlannerError",
    "PlannerParams",
    "build_params",
    "get_planner",
    "lower_bound",
    "make_plan",
    "planner_names",
    "predict",
    "registry",
]
