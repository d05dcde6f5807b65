"""The ``dessim`` command line: the top layer, and the only code that knows flag names.

Exit status: 0 success, 2 bad input (usage, an invalid file, an infeasible
scenario, a file that ``init`` would overwrite) with one readable line on stderr
and no traceback, 1 an internal error. Each group of subcommands lives in its
own module with a ``register(subparsers)`` function; this module only wires
them, owns the shared options and maps errors to exit codes. The library raises
:class:`~dessim.errors.InputError` naming its arguments (``overrides``,
``workers``); :data:`FLAGS` turns those names into the flags that set them.

Starting is cheap: the subcommand modules import the library inside their
handlers, so ``dessim --help`` loads neither numpy's heavy friends nor SimPy.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
from collections.abc import Sequence
from typing import Any, NoReturn

from dessim.errors import InputError

#: Library argument names → the flags that set them, for error messages: the
#: library names its arguments (``InputError("workers", ...)``), never flags.
FLAGS: dict[str, str] = {
    "overrides": "--set",
    "params": "--param",
    "planner": "--planner",
    "plan": "--plan",
    "rate": "--trace-rate",
    "frames": "--frames",
    "dpi": "--dpi",
    "workers": "--workers",
    "scheduler": "--scheduler",
    "allow_remote": "--allow-remote",
    "out": "--out",
    "resume": "--resume",
    "force": "--force",
    "range": "--range",
    "seed": "--seed",
}


def error_line(error: InputError) -> str:
    """The one line printed for bad input: argument names become the flags that set them."""
    return error.render(FLAGS.get(error.source, error.source))


#: Modules that add subcommands, in the order ``dessim --help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "dessim.cli.mission",
    "dessim.cli.importing",
    "dessim.cli.trace",
    "dessim.cli.study",
    "dessim.cli.init",
)


class UsageError(Exception):
    """A command-line usage problem (reported like bad input, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


class _VersionAction(argparse.Action):
    """``--version``: reads the installed version only when asked."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, help="show the version and exit")

    def __call__(self, parser: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> NoReturn:
        from dessim import __version__

        print(f"dessim {__version__}")
        parser.exit()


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


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = _Parser(
        prog="dessim",
        description="Plan, simulate and study carrier-robot deployment of energy-constrained UAVs.",
    )
    parser.add_argument("--version", action=_VersionAction)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    subparsers.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns the exit status."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        status: int = args.handler(args)
        return status
    except InputError as error:
        print(f"error: {error_line(error)}", file=sys.stderr)
        return 2
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as error:  # an internal error: say so in one line, details on request
        print(f"internal error: {error.__class__.__name__}: {error}", file=sys.stderr)
        if os.environ.get("DESSIM_DEBUG"):
            traceback.print_exc()
        else:
            print("(set DESSIM_DEBUG=1 for the traceback)", file=sys.stderr)
        return 1
