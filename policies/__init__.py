"""Policies: what the carrier does when the mission does not go to plan.

A policy is asked by the SimPy model (:mod:`dessim.simulation`) at each decision
event and answers with a :class:`dessim.policy.Action`. The built-ins
(:data:`policies.registry.BUILTINS`) are ``open_loop`` (follow the plan: the open-loop
model runs, bit for bit), ``replan``, ``guard`` and ``spare``; docs/policies.md shows
how to write one. This package sits between the model and the studies: it may import
the model (``dessim``) and the planners (``replan`` plans), never SimPy, the studies or
the CLI, and the model never imports it (import-linter contracts in pyproject.toml).
"""

from __future__ import annotations

from policies.registry import build_policy, policy_class, policy_names, register, registry

__all__ = ["build_policy", "policy_class", "policy_names", "register", "registry"]
