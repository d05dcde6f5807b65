"""``dessim import FORMAT FILE -o scenario.yaml``: public benchmark instances as scenarios.

The scenario file starts with comments saying where each value came from,
headed by the command that wrote it. Coordinates are metres.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from pathlib import Path
from typing import Any

from dessim.cli import add_set_option, declare_paths

#: The instance formats (``dessim.importers.FORMATS``, repeated so that ``--help``
#: needs no import of the library; tests/cli checks that they agree).
FORMATS: tuple[str, ...] = ("cetsp", "behdani", "tspd")
#: The map formats (:mod:`dessim.maps`): buildings as obstacles of a site.
SITE_FORMATS: tuple[str, ...] = ("osm", "geojson")
#: The rate presets (``dessim.importers.PRESET_NAMES``, repeated for the same reason).
PRESETS: tuple[str, ...] = ("cetsp",)


def _command(args: argparse.Namespace) -> str:
    words = ["dessim", "import", args.format, args.file, "-o", args.output]
    if args.range is not None:
        words += ["--range", f"{args.range:g}"]
    if args.overlap is not None:
        words += ["--overlap", f"{args.overlap:g}"]
    if args.flat:
        words.append("--flat")
    if args.preset is not None:
        words += ["--preset", args.preset]
    for text in args.overrides:
        words += ["--set", text]
    return shlex.join(words)


def _pair(text: str | None, count: int, flag: str) -> tuple[float, ...] | None:
    from dessim.errors import InputError

    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count or not all(map(math.isfinite, values)):
        raise InputError(flag, f"must be {count} comma-separated numbers, got {text!r}")
    return values


def run_site_import(args: argparse.Namespace) -> int:
    from dessim.maps import ODBL_CREDIT, build_site, read_geojson, read_osm, scenario_data
    from dessim.scenario import dump_scenario, scenario_from_mapping

    footprints = (
        read_osm(args.file)
        if args.format == "osm"
        else read_geojson(args.file, args.height_property)
    )
    origin = _pair(args.origin, 2, "--origin")
    bbox = _pair(args.bbox, 4, "--bbox")
    site = build_site(
        footprints,
        args.file,
        origin=None if origin is None else (origin[0], origin[1]),
        bbox=None if bbox is None else (bbox[0], bbox[1], bbox[2], bbox[3]),
        within=args.within,
        storey=args.storey_height,
        default=args.default_height,
        height=args.height,
    )
    name = Path(args.output).stem
    data = scenario_data(site, name, args.tasks, args.seed, args.range or 500.0)
    scenario = scenario_from_mapping(data, args.output, [])
    counts = site.counts
    words = ["dessim", "import", args.format, args.file, "-o", args.output]
    for flag, value in (
        ("--origin", args.origin),
        ("--bbox", args.bbox),
        ("--within", args.within),
        ("--height", args.height),
        ("--tasks", args.tasks),
        ("--seed", args.seed),
        ("--range", args.range),
    ):
        if value is not None:
            words += [flag, str(value)]
    credit = ODBL_CREDIT if args.format == "osm" else "Footprints from " + Path(args.file).name
    comment = (
        f"Command: `{shlex.join(words)}`\n{credit}\n"
        f"{counts['buildings']} buildings ({counts['parts']} building:part volumes) as "
        f"{counts['obstacles']} obstacles; heights: {counts['height']} from height, "
        f"{counts['levels']} from building:levels × {args.storey_height:g} m, "
        f"{counts['default']} default {args.default_height:g} m, {counts['override']} by --height\n"
        f"Frame: local east-north metres, {site.frame.crs} (origin lat, lon "
        f"{site.frame.origin[0]:.7f}, {site.frame.origin[1]:.7f})\n"
        f"Tasks: {args.tasks} rooftop inspections 5 m above buildings (seed {args.seed})"
    )
    dump_scenario(scenario, args.output, comment)
    print(
        f"{scenario.name}: {counts['buildings']} buildings, {len(scenario.obstacles)} obstacles, "
        f"{scenario.task_count} tasks -> {args.output}",
        file=sys.stderr,
    )
    return 0


def run_import(args: argparse.Namespace) -> int:
    if args.format in SITE_FORMATS:
        return run_site_import(args)
    from dessim.importers import import_scenario
    from dessim.scenario import dump_scenario

    scenario, comment = import_scenario(
        args.format,
        args.file,
        args.range,
        args.overrides,
        overlap=args.overlap,
        flat=args.flat,
        preset=args.preset,
    )
    comment = f"Command: `{_command(args)}`\n{comment}"
    dump_scenario(scenario, args.output, comment)  # atomic; an OSError is an InputError
    print(
        f"{scenario.name}: {scenario.task_count} tasks, range {scenario.uav.range:g} m, "
        f"start {list(scenario.carrier.start)} -> {args.output}",
        file=sys.stderr,
    )
    return 0


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "import",
        help="turn a public benchmark instance (CETSP, Behdani, TSP-D) into a scenario file",
        description=(
            "Map the instance's depot to the carrier start, its targets to tasks and its "
            "radius (CETSP) or #MAXFLY (TSP-D) to the UAV range; the other rates are the "
            "paper's Fig. 7 values (see docs/benchmarks.md)."
        ),
    )
    parser.add_argument(
        "format",
        metavar="FORMAT",
        choices=FORMATS + SITE_FORMATS,
        help=" | ".join(FORMATS + SITE_FORMATS),
    )
    parser.add_argument("file", metavar="FILE", help="the instance file")
    parser.add_argument(
        "-o", "--output", required=True, metavar="SCENARIO.yaml", help="write the scenario here"
    )
    parser.add_argument(
        "--range",
        type=float,
        default=None,
        metavar="R",
        help="UAV range d_max in metres (overrides the file's; required if it has none)",
    )
    parser.add_argument(
        "--overlap",
        type=float,
        default=None,
        metavar="F",
        help="range = the file's radius × F (the CETSP overlap factor of the published results)",
    )
    parser.add_argument(
        "--flat", action="store_true", help="set every target's z to 0 (the published 2D setting)"
    )
    parser.add_argument(
        "--preset",
        choices=PRESETS,
        default=None,
        help="cetsp: instantaneous carrier at 1 m/s, τ = 0, UAV at 1e5 m/s, return to start, "
        "distance battery (makespan × v_max = the closed tour length)",
    )
    site = parser.add_argument_group("maps (osm, geojson): buildings as obstacles")
    site.add_argument(
        "--origin", metavar="LAT,LON", help="the local frame's origin (default: centre)"
    )
    site.add_argument("--bbox", metavar="S,W,N,E", help="keep buildings inside this box (degrees)")
    site.add_argument(
        "--within", type=float, metavar="R", help="keep buildings within R metres of the origin"
    )
    site.add_argument(
        "--storey-height", type=float, default=3.0, metavar="M", help="metres per building:levels"
    )
    site.add_argument(
        "--default-height", type=float, default=10.0, metavar="M", help="height without tags"
    )
    site.add_argument("--height", type=float, metavar="M", help="give every building this height")
    site.add_argument(
        "--height-property", default="height", metavar="NAME", help="GeoJSON height property"
    )
    site.add_argument("--tasks", type=int, default=20, metavar="N", help="rooftop tasks")
    site.add_argument("--seed", type=int, default=0, help="seed of the tasks")
    add_set_option(parser)
    parser.set_defaults(handler=run_import)
    declare_paths(parser, ["file"], ["output"])
