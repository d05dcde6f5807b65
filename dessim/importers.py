"""Importers for public benchmark instances: CETSP (Mennell), Behdani & Smith, and TSP-D.

None of these files describes the carrier/UAV deployment problem itself; they
are real point sets from the nearest published problem families. The importer
maps the depot to the carrier start (ground plane, z = 0), every target to a
task (x, y, z in metres; z = 0 for 2D files), and the file's radius (CETSP) or
``#MAXFLY`` (TSP-D) to the UAV range d_max; the ``range_`` argument overrides
it and is required where the file has none. Carrier and UAV rates default to the paper's
Figure 7 values (:data:`DEFAULTS`), except that a TSP-D file's speed factors
set the UAV speed relative to the carrier. The formats are described in
docs/benchmarks.md; bad or truncated files raise an :class:`InputError` naming
the line.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dessim.boundary import apply_assignments, parse_assignment, read_text
from dessim.errors import InputError, short_repr
from dessim.scenario import (
    MAX_TASKS,
    Point2,
    Point3,
    Scenario,
    ScenarioModel,
    scenario_from_mapping,
)

FORMATS: tuple[str, ...] = ("cetsp", "behdani", "tspd")

#: Carrier and UAV parameters of an imported scenario: the paper's Figure 7 rates
#: (Sec. 4.2: v_C^max 15 m/s, a_C 10 m/s², ω_C 3 rad/s, τ 4 s, v_R 1 m/s), heading
#: +x, one τ per stop (eq. 1) and a distance battery, as data/scenarios/paper_fig7.yaml.
DEFAULTS: dict[str, dict[str, Any]] = {
    "carrier": {
        "heading": 0.0,
        "max_speed": 15.0,
        "acceleration": 10.0,
        "turn_rate": 3.0,
        "unload_time": 4.0,
        "unload": "per_stop",
    },
    "uav": {"speed": 1.0, "battery": "distance"},
}

#: ``--preset cetsp``: the limit of the model in which makespan × v_max is the carrier's
#: tour length, so that the published Close-Enough TSP values apply: instantaneous
#: acceleration and turning, τ = 0, the carrier back at its start, a distance battery,
#: and a UAV at the largest allowed speed, 1e5 m/s, against a carrier at 1 m/s: a flight
#: of ρ metres takes ρ·1e-5 s, so the makespan exceeds the tour length / v_max by at most
#: max ρ · 1e-5 s (3e-4 s for the largest radius, 30 m, of the shipped instances). The
#: disc tour that refine searches (planners.touring) does not depend on the UAV speed at
#: all, so this choice changes no tour.
PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "cetsp": {
        "carrier": {
            "heading": 0.0,
            "max_speed": 1.0,
            "acceleration": math.inf,
            "turn_rate": math.inf,
            "unload_time": 0.0,
            "unload": "per_stop",
            "return_to_start": True,
        },
        "uav": {"speed": 1e5, "battery": "distance"},
    },
}
PRESET_NAMES: tuple[str, ...] = tuple(PRESETS)

#: A number in an instance file: plain ASCII decimal notation only (no ``_`` digit
#: separators, no non-ASCII digits, no ``inf``/``nan``), as ``float`` alone would allow.
_NUMBER = r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
_NUMBER_TOKEN = re.compile(rf"{_NUMBER}\Z")
#: Truck and drone costs per distance (TSP-D) lie in [MIN_COST, MAX_COST].
MIN_COST = 1e-6
MAX_COST = 1e6
_DEPOT_COMMENT = re.compile(
    rf"^//\s*depot\s*(?::|is)\s*({_NUMBER})\s*,?\s*({_NUMBER})\s*(?:,?\s*({_NUMBER}))?\s*$",
    re.IGNORECASE,
)


@dataclass(frozen=True)
class Instance:
    """A parsed instance file, before it becomes a scenario."""

    name: str
    format: str
    source: str
    depot: Point2
    targets: tuple[Point3, ...]
    target_lines: tuple[int, ...]  # 1-based line of each target in the file
    range: float | None  # d_max from the file, metres (None: the file has none)
    range_origin: str  # where the range came from, e.g. "radius column (line 5)"
    uav_speed: float | None  # UAV speed implied by the file (TSP-D speed factors), m/s
    notes: tuple[str, ...]  # what the importer read and chose, for the scenario's header


def _numbers(text: str, source: str, line: int, expected: str) -> list[float]:
    tokens = text.split()
    if not all(_NUMBER_TOKEN.match(token) for token in tokens):
        raise InputError(
            source,
            f"expected numbers `{expected}`, got {short_repr(text.strip(), 80)}",
            [f"line {line}"],
        )
    values = [float(token) for token in tokens]
    for value in values:
        if not math.isfinite(value):
            raise InputError(source, f"non-finite number in {text.strip()!r}", [f"line {line}"])
    return values


def _lines(path: Path) -> list[str]:
    text = read_text(path)
    if not text.strip():
        raise InputError(str(path), "the file is empty")
    return text.splitlines()


def read_cetsp(path: str | Path) -> Instance:
    """Mennell's CETSP files (3D and 2D): ``x y z radius demand`` per target, a depot comment.

    Lines starting with ``//`` are comments; the depot is the comment
    ``//Depot: x, y, z`` or ``//Depot is x, y, z`` (z must be 0: the carrier is on
    the ground). Demand is ignored. Radii that differ between targets give the
    smallest as the range, so every flight also fits each target's own radius.
    """
    path = Path(path)
    source = str(path)
    depot: Point2 | None = None
    targets: list[Point3] = []
    lines: list[int] = []
    radii: list[float] = []
    for number, raw in enumerate(_lines(path), start=1):
        text = raw.strip()
        if not text:
            continue
        if text.startswith("//"):
            match = _DEPOT_COMMENT.match(text)
            if match:
                if depot is not None:
                    raise InputError(source, "a second depot comment", [f"line {number}"])
                z = float(match.group(3) or 0.0)
                if z != 0.0:
                    raise InputError(
                        source,
                        f"the depot is at z = {z}, but the carrier drives on the ground (z = 0)",
                        [f"line {number}"],
                    )
                depot = (float(match.group(1)), float(match.group(2)))
            continue
        values = _numbers(text, source, number, "x y z radius demand")
        if len(values) != 5:
            raise InputError(
                source,
                f"expected 5 numbers `x y z radius demand`, got {len(values)}",
                [f"line {number}"],
            )
        x, y, z, radius, _demand = values
        if z < 0.0:
            raise InputError(
                source, f"z = {z} < 0: targets lie above the ground", [f"line {number}"]
            )
        if radius <= 0.0:
            raise InputError(source, f"radius {radius} must be positive", [f"line {number}"])
        targets.append((x, y, z))
        lines.append(number)
        radii.append(radius)
    if not targets:
        raise InputError(source, "no target lines `x y z radius demand`")
    if depot is None:
        raise InputError(
            source, "no depot comment (`//Depot: x, y, 0` or `//Depot is x, y, 0`): truncated?"
        )
    smallest = min(radii)
    origin_line = lines[radii.index(smallest)]
    notes = [f"depot (comment) -> carrier start {list(depot)}"]
    if max(radii) > smallest:
        notes.append(
            f"radii differ ({smallest} to {max(radii)} m): the smallest is the range, "
            "so every flight fits each target's own radius"
        )
    return Instance(
        name=path.stem,
        format="cetsp",
        source=source,
        depot=depot,
        targets=tuple(targets),
        target_lines=tuple(lines),
        range=smallest,
        range_origin=f"radius column (line {origin_line})",
        uav_speed=None,
        notes=tuple(notes),
    )


def read_behdani(path: str | Path) -> Instance:
    """Behdani & Smith's ``tp-X-Y`` files: the depot ``x y``, then one target ``x y`` a line.

    The coverage radius is not in the file (it varies per test problem), so the
    range must be given; targets are on the ground (z = 0).
    """
    path = Path(path)
    source = str(path)
    points: list[tuple[int, float, float]] = []
    for number, raw in enumerate(_lines(path), start=1):
        text = raw.strip()
        if not text:
            continue
        values = _numbers(text, source, number, "x y")
        if len(values) != 2:
            raise InputError(
                source, f"expected 2 numbers `x y`, got {len(values)}", [f"line {number}"]
            )
        points.append((number, values[0], values[1]))
    if len(points) < 2:
        raise InputError(source, "needs the depot line and at least one target line")
    (_, dx, dy), rest = points[0], points[1:]
    return Instance(
        name=path.stem,
        format="behdani",
        source=source,
        depot=(dx, dy),
        targets=tuple((x, y, 0.0) for _, x, y in rest),
        target_lines=tuple(number for number, _, _ in rest),
        range=None,
        range_origin="not in the file",
        uav_speed=None,
        notes=(f"depot (first line) -> carrier start {[dx, dy]}", "targets on the ground, z = 0"),
    )


def read_tspd(path: str | Path) -> Instance:
    """Agatz, Bouman & Schmidt's TSP-D files.

    ``/* */`` comments are ignored; an optional ``#MAXFLY d`` gives the drone's
    range; then the truck's and the drone's cost per unit distance, the number
    of nodes N (with the depot) and N lines ``x y name``, the depot first.
    The drone flies at truck_cost / drone_cost times the carrier's v_max.
    """
    path = Path(path)
    source = str(path)
    maxfly: tuple[float, int] | None = None
    header: list[tuple[int, float]] = []
    nodes: list[tuple[int, float, float]] = []
    count: int | None = None
    last = 0
    for number, raw in enumerate(_lines(path), start=1):
        last = number
        text = re.sub(r"/\*.*?\*/", " ", raw).strip()
        if "/*" in text or "*/" in text:
            raise InputError(source, "unterminated /* */ comment", [f"line {number}"])
        if not text:
            continue
        where = [f"line {number}"]
        if text.upper().startswith("#MAXFLY"):
            values = _numbers(text[len("#MAXFLY") :], source, number, "#MAXFLY distance")
            if len(values) != 1 or values[0] <= 0.0:
                raise InputError(source, "#MAXFLY needs one positive distance", where)
            if maxfly is not None:
                raise InputError(
                    source, f"#MAXFLY given twice (lines {maxfly[1]} and {number})", where
                )
            maxfly = (values[0], number)
            continue
        if len(header) < 3:
            values = _numbers(text, source, number, "one number")
            if len(values) != 1:
                raise InputError(source, f"expected one number, got {len(values)}", where)
            if values[0] <= 0.0:
                raise InputError(source, f"{values[0]} must be positive", where)
            if len(header) < 2 and not MIN_COST <= values[0] <= MAX_COST:
                raise InputError(
                    source,
                    f"a cost per distance must be from {MIN_COST:g} to {MAX_COST:g}, "
                    f"got {values[0]}",
                    where,
                )
            header.append((number, values[0]))
            if len(header) == 3:
                if not values[0].is_integer() or not 2 <= values[0] <= MAX_TASKS + 1:
                    raise InputError(
                        source,
                        f"the number of nodes must be an integer from 2 to {MAX_TASKS + 1:,}, "
                        f"got {values[0]}",
                        where,
                    )
                count = int(values[0])
            continue
        parts = text.split()
        if len(parts) != 3:
            raise InputError(source, f"expected `x y name`, got {text!r}", where)
        x, y = _numbers(" ".join(parts[:2]), source, number, "x y name")
        nodes.append((number, x, y))
        if count is not None and len(nodes) > count:
            raise InputError(source, f"more than the {count} nodes the header announces", where)
    if count is None:
        raise InputError(
            source, f"truncated at line {last}: expected truck cost, drone cost and node count"
        )
    if len(nodes) < count:
        raise InputError(
            source,
            f"truncated at line {last}: the header announces {count} nodes, the file has "
            f"{len(nodes)}",
        )
    truck, drone = header[0][1], header[1][1]
    ratio = truck / drone
    (_, dx, dy), rest = nodes[0], nodes[1:]
    max_speed = float(DEFAULTS["carrier"]["max_speed"])
    notes = [
        f"depot (first node) -> carrier start {[dx, dy]}",
        "targets on the ground, z = 0",
        f"cost per distance: truck {truck}, drone {drone} -> UAV speed = {ratio:g} x carrier "
        f"v_max = {ratio * max_speed:g} m/s",
    ]
    return Instance(
        name=path.stem,
        format="tspd",
        source=source,
        depot=(dx, dy),
        targets=tuple((x, y, 0.0) for _, x, y in rest),
        target_lines=tuple(number for number, _, _ in rest),
        range=None if maxfly is None else maxfly[0],
        range_origin="not in the file" if maxfly is None else f"#MAXFLY (line {maxfly[1]})",
        uav_speed=ratio * max_speed,
        notes=tuple(notes),
    )


READERS = {"cetsp": read_cetsp, "behdani": read_behdani, "tspd": read_tspd}


def read_instance(format_: str, path: str | Path) -> Instance:
    """Parse an instance file of the given format (one of :data:`FORMATS`)."""
    if format_ not in READERS:
        raise InputError("format", f"unknown format {format_!r} (one of {', '.join(FORMATS)})")
    return READERS[format_](path)


def minimum_feasible_range(instance: Instance) -> float:
    """The smallest range that reaches every target: its highest z (a stop right below)."""
    return max(z for _, _, z in instance.targets)


def instance_extent(instance: Instance) -> float:
    """Diagonal of the ground bounding box of the depot and the targets (m)."""
    xs = [instance.depot[0], *(x for x, _, _ in instance.targets)]
    ys = [instance.depot[1], *(y for _, y, _ in instance.targets)]
    return math.hypot(max(xs) - min(xs), max(ys) - min(ys))


def _missing_range(instance: Instance) -> InputError:
    highest = minimum_feasible_range(instance)
    hint = (
        "every target is on the ground, so any R > 0 is feasible"
        if highest == 0.0
        else f"R ≥ {highest:g} m, the highest target, is feasible"
    )
    return InputError(
        "range",
        f"required: {instance.source} gives no range (d_max) for the UAVs; give R in metres "
        f"({hint}; the targets span {instance_extent(instance):.3g} m)",
    )


def adjusted(instance: Instance, overlap: float | None = None, flat: bool = False) -> Instance:
    """The instance as the published CETSP benchmarks define their variants: every
    radius × ``overlap`` (BnB_CETSP's overlap factor) and, with ``flat``, every z = 0
    (the published 2D results)."""
    if overlap is not None and not (math.isfinite(overlap) and overlap > 0.0):
        raise InputError("overlap", f"must be a positive factor, got {overlap}")
    targets = tuple((x, y, 0.0) for x, y, _ in instance.targets) if flat else instance.targets
    notes = list(instance.notes)
    reach = instance.range
    origin = instance.range_origin
    if overlap is not None and overlap != 1.0:
        if reach is None:
            raise InputError("overlap", f"{instance.source} has no radius to scale")
        reach = reach * overlap
        origin = f"{origin} × overlap {overlap:g}"
        notes.append(f"overlap factor {overlap:g}: range = file radius × {overlap:g}")
    if flat:
        notes.append("flat: every target's z set to 0 (the published 2D setting)")
    return Instance(
        instance.name,
        instance.format,
        instance.source,
        instance.depot,
        targets,
        instance.target_lines,
        reach,
        origin,
        instance.uav_speed,
        tuple(notes),
    )


def instance_mapping(
    instance: Instance, range_: float | None = None, preset: str | None = None
) -> dict[str, Any]:
    """The scenario mapping (file format) of an instance; ``range_`` overrides the file's.

    Without a range from either, ``uav.range`` is left out (to be set by an override).
    ``preset`` (one of :data:`PRESETS`) replaces the default rates.
    """
    if preset is not None and preset not in PRESETS:
        raise InputError("preset", f"unknown preset {preset!r} (one of {', '.join(PRESETS)})")
    defaults = PRESETS[preset] if preset is not None else DEFAULTS
    reach = range_ if range_ is not None else instance.range
    uav = dict(defaults["uav"])
    if reach is not None:
        uav["range"] = float(reach)
    if instance.uav_speed is not None and preset is None:
        uav["speed"] = instance.uav_speed
    return {
        "name": instance.name,
        "carrier": dict(
            defaults["carrier"],
            start=[instance.depot[0], instance.depot[1]],
            uavs=len(instance.targets),
        ),
        "uav": uav,
        "tasks": [list(target) for target in instance.targets],
    }


def _check_reachable(instance: Instance, reach: Any, origin: str, argument: str) -> None:
    if not isinstance(reach, int | float) or isinstance(reach, bool):
        return  # scenario validation reports the wrong type
    high = [k for k, (_, _, z) in enumerate(instance.targets) if z > reach]
    if not high:
        return
    need = minimum_feasible_range(instance)
    top = max(high, key=lambda k: instance.targets[k][2])
    raise InputError(
        argument,
        f"{instance.source}: the range {reach:g} m ({origin}) is below the height of "
        f"{len(high)} of {len(instance.targets)} targets, which no ground stop can reach: tasks "
        f"{', '.join(map(str, high))} (the highest: task {top} on line "
        f"{instance.target_lines[top]}, z = {instance.targets[top][2]:g} m); give a range "
        f"R ≥ {need:g} m, the minimum feasible range (R > {need:g} leaves room to place "
        "stops off the vertical)",
    )


def import_scenario(
    format_: str,
    path: str | Path,
    range_: float | None = None,
    overrides: Sequence[str] = (),
    *,
    overlap: float | None = None,
    flat: bool = False,
    preset: str | None = None,
) -> tuple[Scenario, str]:
    """Read an instance file and build a validated scenario plus its provenance comment.

    ``overrides`` are ``KEY=VALUE`` dotted assignments of scenario values, applied
    after the file's values and ``range_`` (metres). The comment says where every
    value came from; errors name the argument to change (``range``, ``overrides``)
    or the instance file. ``overlap`` and ``flat``: :func:`adjusted`; ``preset``: the
    rates of :data:`PRESETS` instead of :data:`DEFAULTS`.
    """
    if range_ is not None and not (math.isfinite(range_) and range_ > 0.0):
        raise InputError("range", f"must be a positive number of metres, got {range_}")
    instance = adjusted(read_instance(format_, path), overlap, flat)
    data = instance_mapping(instance, range_, preset)
    assignments = [parse_assignment(text) for text in overrides]
    data = apply_assignments(data, assignments, ScenarioModel, "overrides")
    argument = "range"
    if any(key == "uav.range" for key, _ in assignments):
        origin, argument = "the override uav.range", "overrides"
    elif range_ is not None:
        origin = "the range argument"
    else:
        origin = f"the file's {instance.range_origin}"
    if "range" not in data["uav"]:
        raise _missing_range(instance)
    _check_reachable(instance, data["uav"]["range"], origin, argument)
    scenario = scenario_from_mapping(data, f"{instance.source} (imported)")
    lines = [
        f"Imported as {format_} from {Path(instance.source).name}",
        f"({len(instance.targets)} targets; range {scenario.uav.range:g} m from {origin}).",
        *instance.notes,
        (
            f"carrier and UAV rates: the {preset} preset (dessim.importers.PRESETS) unless "
            "overridden"
            if preset is not None
            else "carrier and UAV rates: the paper's Fig. 7 defaults unless noted above or "
            "overridden"
        ),
    ]
    lines += [f"override {text}" for text in overrides]
    return scenario, "\n".join(lines)
