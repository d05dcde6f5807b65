"""Instance sets: a study over a family of scenarios, each one a value of the ``instance`` axis.

``scenarios:`` (instead of ``scenario:``) names the instances, as one source or a
list of sources:

- ``a.yaml`` — a scenario file (relative to the study file); its name is the file's stem;
- ``{glob: "instances/*.yaml"}`` — every scenario file matching, in sorted order;
- ``{generate: {tasks: [10, 50], seeds: 20}}`` — :func:`dessim.generate.random_scenario`
  for every task count × seed 0 … seeds − 1 (``seeds`` may list the seeds), named
  ``random-m<tasks>-s<seed>``; ``size`` and ``height`` (m) as in that function;
- ``{import: {format: tspd, path: FILE or glob: PATTERN, range: R}}`` — public
  benchmark files read with :mod:`dessim.importers` (``range`` in m where the file
  has none), named after the file;
- ``{name: NAME, scenario: {...}}`` — a scenario inline (the resolved study.yaml
  writes every instance this way, so a results folder is self-contained).

A ``glob`` or ``import`` source with ``optional: true`` that matches no file gives
no instances (so a study can name data that is not on every machine, such as
``../shared/instances/``); without it, no match is an error. Instance names must be
unique. Each instance is a value of the axis ``instance`` (a column of runs),
crossed with the sweep like any other axis.
"""

from __future__ import annotations

import glob as globbing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dessim.boundary import load_yaml_mapping
from dessim.errors import InputError, short_repr

#: The name of the instance axis (and of its column in runs).
INSTANCE_AXIS = "instance"
#: The most instances a study may name.
MAX_INSTANCES = 2_000


@dataclass(frozen=True)
class Instance:
    """One scenario of an instance set: its name, its scenario mapping and where it came from."""

    name: str
    data: Mapping[str, Any]
    source: str


def _paths(
    pattern: str, base: Path, source: str, where: list[str | int], optional: bool
) -> list[Path]:
    full = pattern if Path(pattern).is_absolute() else str(base / pattern)
    found = sorted(Path(p) for p in globbing.glob(full) if Path(p).is_file())
    if not found and not optional:
        raise InputError(
            source,
            f"no file matches {short_repr(pattern)} (relative to {base}); "
            "add optional: true to skip a source that may be absent",
            where,
        )
    return found


def _list(value: Any, source: str, where: list[str | int], kind: type) -> list[Any]:
    values = value if isinstance(value, list) else [value]
    if not values or not all(isinstance(v, kind) and not isinstance(v, bool) for v in values):
        raise InputError(
            source, f"must be a {kind.__name__} or a list of them (got {short_repr(value)})", where
        )
    return values


def _generated(spec: Any, source: str, where: list[str | int]) -> list[Instance]:
    from dessim.generate import random_scenario
    from dessim.scenario import scenario_to_mapping

    if not isinstance(spec, Mapping):
        raise InputError(source, "must be a mapping {tasks: …, seeds: …}", where)
    unknown = set(spec) - {"tasks", "seeds", "size", "height"}
    if unknown:
        raise InputError(source, f"unknown key {short_repr(sorted(unknown)[0])}", where)
    if "tasks" not in spec:
        raise InputError(source, "needs tasks (a task count or a list of them)", where)
    tasks = _list(spec["tasks"], source, [*where, "tasks"], int)
    raw_seeds = spec.get("seeds", 1)
    if isinstance(raw_seeds, int) and not isinstance(raw_seeds, bool):
        if raw_seeds < 1:
            raise InputError(source, "must be at least 1", [*where, "seeds"])
        seeds = list(range(raw_seeds))
    else:
        seeds = _list(raw_seeds, source, [*where, "seeds"], int)
    extent: dict[str, float] = {"size": 100.0, "height": 30.0}  # random_scenario's defaults
    for key in ("size", "height"):
        if key in spec:
            value = spec[key]
            if not isinstance(value, int | float) or isinstance(value, bool) or value <= 0:
                raise InputError(source, "must be a positive number of metres", [*where, key])
            extent[key] = float(value)
    if len(tasks) * len(seeds) > MAX_INSTANCES:
        raise InputError(source, f"more than {MAX_INSTANCES} instances", where)
    result = []
    for count in tasks:
        if not 1 <= count <= 10_000:
            raise InputError(source, "a task count is 1 … 10000", [*where, "tasks"])
        for seed in seeds:
            scenario = random_scenario(count, seed, size=extent["size"], height=extent["height"])
            result.append(Instance(scenario.name, scenario_to_mapping(scenario), f"{source}"))
    return result


def _imported(spec: Any, base: Path, source: str, where: list[str | int]) -> list[Instance]:
    from dessim.importers import FORMATS, import_scenario
    from dessim.scenario import scenario_to_mapping

    if not isinstance(spec, Mapping):
        raise InputError(source, "must be a mapping {format: …, path: … or glob: …}", where)
    unknown = set(spec) - {"format", "path", "glob", "range", "optional"}
    if unknown:
        raise InputError(source, f"unknown key {short_repr(sorted(unknown)[0])}", where)
    format_ = spec.get("format")
    if format_ not in FORMATS:
        raise InputError(
            source, f"format is one of {', '.join(FORMATS)} (got {short_repr(format_)})", where
        )
    pattern = spec.get("path", spec.get("glob"))
    if not isinstance(pattern, str) or ("path" in spec) == ("glob" in spec):
        raise InputError(source, "give one of path or glob (a string)", where)
    reach = spec.get("range")
    if reach is not None and (not isinstance(reach, int | float) or isinstance(reach, bool)):
        raise InputError(source, "must be a number of metres", [*where, "range"])
    optional = bool(spec.get("optional", False))
    result = []
    for path in _paths(pattern, base, source, where, optional):
        try:
            scenario, _ = import_scenario(format_, path, float(reach) if reach else None)
        except InputError as error:
            raise InputError(source, f"{path.name}: {error.problem}", where) from None
        result.append(Instance(path.stem, scenario_to_mapping(scenario), str(path)))
    return result


def _source(entry: Any, base: Path, source: str, where: list[str | int]) -> list[Instance]:
    if isinstance(entry, str):
        path = Path(entry) if Path(entry).is_absolute() else base / entry
        if not path.is_file():
            raise InputError(source, f"no such scenario file {short_repr(str(path))}", where)
        return [Instance(path.stem, load_yaml_mapping(path), str(path))]
    if not isinstance(entry, Mapping) or not entry:
        raise InputError(
            source,
            "an instance source is a scenario file, {glob: …}, {generate: …}, {import: …} "
            f"or {{name: …, scenario: …}} (got {short_repr(entry)})",
            where,
        )
    if "scenario" in entry:
        name, data = entry.get("name"), entry["scenario"]
        if set(entry) - {"name", "scenario"} or not isinstance(name, str):
            raise InputError(source, "an inline instance is {name: NAME, scenario: {…}}", where)
        if not isinstance(data, Mapping):
            raise InputError(source, "must be a scenario mapping", [*where, "scenario"])
        return [Instance(name, dict(data), f"{source}: {INSTANCE_AXIS} {name}")]
    if len(entry) == 1 and "generate" in entry:
        return _generated(entry["generate"], source, [*where, "generate"])
    if len(entry) == 1 and "import" in entry:
        return _imported(entry["import"], base, source, [*where, "import"])
    if "glob" in entry and set(entry) <= {"glob", "optional"}:
        pattern = entry["glob"]
        if not isinstance(pattern, str):
            raise InputError(source, "must be a string", [*where, "glob"])
        optional = bool(entry.get("optional", False))
        return [
            Instance(path.stem, load_yaml_mapping(path), str(path))
            for path in _paths(pattern, base, source, where, optional)
        ]
    key = sorted(entry)[0]
    raise InputError(
        source,
        f"unknown instance source {short_repr(key)} (glob, generate, import, or name + scenario)",
        where,
    )


def load_instances(raw: Any, base: Path, source: str) -> tuple[Instance, ...]:
    """The instances of a ``scenarios:`` value; ``base`` is the study file's folder."""
    entries: Sequence[Any] = raw if isinstance(raw, list) else [raw]
    found: list[Instance] = []
    for index, entry in enumerate(entries):
        where: list[str | int] = ["scenarios", index] if isinstance(raw, list) else ["scenarios"]
        found.extend(_source(entry, base, source, where))
        if len(found) > MAX_INSTANCES:
            raise InputError(source, f"more than {MAX_INSTANCES} instances", ["scenarios"])
    if not found:
        raise InputError(
            source, "names no instance (every optional source is absent)", ["scenarios"]
        )
    names: set[str] = set()
    for instance in found:
        if instance.name in names:
            raise InputError(
                source,
                f"two instances are named {short_repr(instance.name)}; instance names must "
                "be unique (rename a file, or list it inline with a name)",
                ["scenarios"],
            )
        names.add(instance.name)
    return tuple(found)
