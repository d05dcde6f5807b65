"""Subcommands of the ``dessim`` command line, one module per group, and their shared options."""

from __future__ import annotations

import argparse


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` (repeatable): override a scenario value by its dotted path."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value by its dotted path, e.g. uav.range=15 (repeatable)",
    )
