"""Planners by name: lazy specs for the built-ins, :func:`register`, and entry points.

Every planner is known by a name and a spec, ``"module:Class"`` (Gymnasium style):
nothing is imported until the planner is asked for, so ``import planners`` imports no
planner module. The built-ins are listed in :data:`BUILTINS`; a program adds its own
with :func:`register` (a class or a spec); an installed package registers
``name = "module:PlannerClass"`` under the entry-point group ``dessim.planners``.
Neither can shadow a built-in. An unknown name gets a "did you mean". Errors are
:class:`~dessim.errors.InputError` naming the argument (``planner``, ``name``,
``spec``), never a command-line flag.
"""

from __future__ import annotations

import difflib
import importlib
from functools import cache
from importlib.metadata import EntryPoint, entry_points
from typing import Any, cast

from dessim.errors import InputError
from planners.base import Planner, collect_support

ENTRY_POINT_GROUP = "dessim.planners"

#: The built-in planners: name → ``"module:Class"``, in the order they are listed.
BUILTINS: dict[str, str] = {
    "lee2016": "planners.lee2016:Lee2016Planner",
    "nearest": "planners.nearest:NearestPlanner",
    "tsp": "planners.tsp:TSPPlanner",
    "refine": "planners.refine:RefinePlanner",
    "exact": "planners.exact:ExactPlanner",
}

#: Planners added by :func:`register`, in registration order.
_registered: dict[str, str | type[Planner]] = {}
#: Classes already loaded from a spec, by name.
_loaded: dict[str, type[Planner]] = {}


@cache
def _entry_points() -> dict[str, EntryPoint]:
    """The group's entry points by name (reading metadata imports nothing)."""
    return {entry.name: entry for entry in entry_points(group=ENTRY_POINT_GROUP)}


def _specs() -> dict[str, str | type[Planner] | EntryPoint]:
    """Every known planner's spec: built-ins, then registered, then entry points."""
    specs: dict[str, str | type[Planner] | EntryPoint] = dict(BUILTINS)
    for name, spec in _registered.items():
        specs.setdefault(name, spec)
    for name, entry in _entry_points().items():
        specs.setdefault(name, entry)
    return specs


def _check_spec(spec: str) -> None:
    module, sep, attribute = spec.partition(":")
    if not sep or not module or not attribute:
        raise InputError("spec", f"expected 'module:Class', got {spec!r}")


def register(name: str, planner: str | type[Planner]) -> None:
    """Make ``planner`` (a class, or a ``"module:Class"`` spec loaded on first use)
    available as ``name``. A name already taken is refused."""
    if not name or not isinstance(name, str):
        raise InputError("name", f"a planner name must be a non-empty string, got {name!r}")
    if name in _specs():
        raise InputError("name", f"planner {name!r} is already registered")
    if isinstance(planner, str):
        _check_spec(planner)
    _registered[name] = planner


def _load(name: str, spec: str | type[Planner] | EntryPoint) -> type[Planner]:
    if name in _loaded:
        return _loaded[name]
    loaded: Any
    if isinstance(spec, EntryPoint):
        loaded = spec.load()
    elif isinstance(spec, str):
        module, _, attribute = spec.partition(":")
        loaded = importlib.import_module(module)
        for part in attribute.split("."):
            loaded = getattr(loaded, part)
    else:
        loaded = spec
    _loaded[name] = loaded
    return cast("type[Planner]", loaded)


def planner_names() -> list[str]:
    """Every planner's name, without importing any planner."""
    return list(_specs())


def planner_class(name: str, source: str = "planner") -> type[Planner]:
    """The class of the named planner (imported now if need be), or an InputError with a
    suggestion; ``source`` is the argument (or file) the name came from."""
    specs = _specs()
    if name not in specs:
        close = difflib.get_close_matches(name, specs, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise InputError(source, f"unknown planner {name!r} (known: {', '.join(specs)}){hint}")
    return _load(name, specs[name])


def get_planner(name: str, source: str = "planner") -> Planner:
    """An instance of the named planner (see :func:`planner_class`)."""
    return planner_class(name, source)()


def registry() -> dict[str, type[Planner]]:
    """Every planner by name, each imported: built-ins first, then registered ones, then
    entry points."""
    return {name: _load(name, spec) for name, spec in _specs().items()}


def collect_planners() -> list[str]:
    """The planners that plan collect missions (each is imported to read its ``collect``);
    a planner that fails to import is left out."""
    names = []
    for name, spec in _specs().items():
        try:
            planner = _load(name, spec)
        except Exception:  # a broken plug-in must not hide the others
            continue
        if collect_support(planner) is not None:
            names.append(name)
    return names
