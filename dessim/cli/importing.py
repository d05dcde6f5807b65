"""``dessim import FORMAT FILE -o scenario.yaml``: public benchmark instances as scenarios.

The scenario file starts with comments saying where each value came from,
headed by the command that wrote it. Coordinates are metres.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from dessim.cli import add_set_option

#: The instance formats (``dessim.importers.FORMATS``, repeated so that ``--help``
#: needs no import of the library; tests/cli checks that they agree).
FORMATS: tuple[str, ...] = ("cetsp", "behdani", "tspd")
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


def run_import(args: argparse.Namespace) -> int:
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
    parser.add_argument("format", metavar="FORMAT", choices=FORMATS, help=" | ".join(FORMATS))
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
    add_set_option(parser)
    parser.set_defaults(handler=run_import)
