"""The ``dessim`` command line: a thin layer over the library.

Exit status: 0 success, 2 bad input (usage, an invalid file, an infeasible
scenario) with one readable line on stderr and no traceback, 1 an internal
error. Each group of subcommands lives in its own module with a
``register(subparsers)`` function; this module only wires them and maps errors
to exit codes.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
from collections.abc import Sequence
from typing import NoReturn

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
    "dessim.commands.mission",
    "dessim.commands.importing",
    "dessim.commands.trace",
    "studies.commands",
)


class UsageError(Exception):
    """A command-line usage problem (reported like bad input, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


def build_parser() -> argparse.ArgumentParser:
    from dessim import __version__

    parser = _Parser(
        prog="dessim",
        description="Plan, simulate and study carrier-robot deployment of energy-constrained UAVs.",
    )
    parser.add_argument("--version", action="version", version=f"dessim {__version__}")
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


if __name__ == "__main__":
    sys.exit(main())
