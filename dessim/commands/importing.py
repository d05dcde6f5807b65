"""``dessim import FORMAT FILE -o scenario.yaml``: public benchmark instances as scenarios."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from dessim.commands import add_set_option
from dessim.errors import InputError
from dessim.importers import FORMATS, import_scenario
from dessim.scenario_file import dump_scenario


def run_import(args: argparse.Namespace) -> int:
    scenario, comment = import_scenario(args.format, args.file, args.range, args.overrides)
    try:
        dump_scenario(scenario, args.output, comment)
    except OSError as error:
        raise InputError(args.output, f"cannot write the scenario ({error.strerror})") from None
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
    add_set_option(parser)
    parser.set_defaults(handler=run_import)
