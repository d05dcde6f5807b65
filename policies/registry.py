"""Policies by name: lazy specs for the built-ins and :func:`register` (Gymnasium style).

A name maps to ``"module:Class"``, imported when the policy is first asked for, so
``import policies`` imports no policy (and ``replan`` no planner). A class is built with
its parameters, a mapping that a study's ``policies:`` entry or ``--policy-param`` gives
(``Class(params, noise)``); an unknown parameter or a bad value is an
:class:`~dessim.errors.InputError` naming ``params`` and the field. ``open_loop`` is
:data:`dessim.policy.FOLLOW_PLAN` itself, which the model never asks.
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Mapping
from typing import Any, Protocol, cast

from dessim.errors import InputError
from dessim.noise import NO_NOISE, NoiseSpec
from dessim.policy import FOLLOW_PLAN, Policy

#: The built-in policies: name → ``"module:Class"``, in the order they are listed.
BUILTINS: dict[str, str] = {
    "open_loop": "policies.builtin:OpenLoop",
    "replan": "policies.replan:Replan",
    "guard": "policies.builtin:Guard",
    "spare": "policies.builtin:Spare",
}

_registered: dict[str, str | type[Any]] = {}
_loaded: dict[str, type[Any]] = {}


class PolicyClass(Protocol):
    """What the registry holds: a class built from its parameters and the noise model."""

    name: str
    description: str

    def __call__(self, params: Mapping[str, Any], noise: NoiseSpec) -> Policy: ...


def _specs() -> dict[str, str | type[Any]]:
    specs: dict[str, str | type[Any]] = dict(BUILTINS)
    for name, spec in _registered.items():
        specs.setdefault(name, spec)
    return specs


def register(name: str, policy: str | type[Any]) -> None:
    """Make ``policy`` (a class, or a ``"module:Class"`` spec loaded on first use)
    available as ``name``; a name already taken is refused."""
    if not name or not isinstance(name, str):
        raise InputError("name", f"a policy name must be a non-empty string, got {name!r}")
    if name in _specs():
        raise InputError("name", f"policy {name!r} is already registered")
    if isinstance(policy, str):
        module, sep, attribute = policy.partition(":")
        if not sep or not module or not attribute:
            raise InputError("spec", f"expected 'module:Class', got {policy!r}")
    _registered[name] = policy


def policy_names() -> list[str]:
    """Every policy's name, without importing any."""
    return list(_specs())


def policy_class(name: str, source: str = "policy") -> PolicyClass:
    """The class of the named policy (imported now), or an InputError with a suggestion."""
    specs = _specs()
    if not isinstance(name, str) or name not in specs:
        close = difflib.get_close_matches(str(name), specs, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise InputError(source, f"unknown policy {name!r} (known: {', '.join(specs)}){hint}")
    if name not in _loaded:
        spec = specs[name]
        if isinstance(spec, str):
            module, _, attribute = spec.partition(":")
            loaded: Any = importlib.import_module(module)
            for part in attribute.split("."):
                loaded = getattr(loaded, part)
        else:
            loaded = spec
        _loaded[name] = loaded
    return cast(PolicyClass, _loaded[name])


def build_policy(
    name: str,
    params: Mapping[str, Any] | None = None,
    noise: NoiseSpec = NO_NOISE,
    source: str = "policy",
) -> Policy:
    """The named policy built with ``params`` for a mission under ``noise`` (the noise
    model, which a policy may read; never the draws). ``open_loop`` gives
    :data:`dessim.policy.FOLLOW_PLAN`."""
    cls = policy_class(name, source)
    if params is not None and not isinstance(params, Mapping):
        raise InputError("policy_params", f"must be a mapping, got {params!r}")
    policy = cls(dict(params or {}), noise)
    return FOLLOW_PLAN if isinstance(policy, OpenLoopMarker) else policy


def registry() -> dict[str, PolicyClass]:
    """Every policy by name, each imported."""
    return {name: policy_class(name) for name in _specs()}


class OpenLoopMarker:
    """Base of the ``open_loop`` class: :func:`build_policy` swaps it for FOLLOW_PLAN."""


def check_params(
    params: Mapping[str, Any], allowed: Mapping[str, type | tuple[type, ...]]
) -> dict[str, Any]:
    """The parameters, each a known key of the right type (InputError naming it)."""
    for key, value in params.items():
        if key not in allowed:
            known = ", ".join(allowed) or "none"
            raise InputError("policy_params", f"unknown parameter {key!r} (known: {known})", [key])
        kind = allowed[key]
        if isinstance(value, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)):
            raise InputError("policy_params", f"must be {_kind_name(kind)}, got {value!r}", [key])
        if not isinstance(value, kind):
            raise InputError("policy_params", f"must be {_kind_name(kind)}, got {value!r}", [key])
    return dict(params)


def _kind_name(kind: type | tuple[type, ...]) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(k.__name__ for k in kinds)
