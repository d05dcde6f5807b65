"""The ``dessim`` command line: the top layer, and the only code that knows flag names.

Exit status: 0 success, 2 bad input (usage, an invalid file, an infeasible
scenario, a file that ``init`` would overwrite) with one readable line on stderr
and no traceback, 3 work stopped from outside (a worker process killed: one line
saying what is kept and how to go on, such as resuming the study), 1 an internal
error. Each group of subcommands lives in its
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
import io
import os
import re
import sys
import traceback
from collections.abc import Sequence
from typing import Any, NoReturn

from dessim.errors import InputError, StoppedWork, one_line

#: Library argument names → the flags that set them, for error messages: the
#: library names its arguments (``InputError("workers", ...)``), never flags.
FLAGS: dict[str, str] = {
    "overrides": "--set",
    "params": "--param",
    "policy": "--policy",
    "policy_params": "--policy-param",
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
    return (
        clean(error.render(FLAGS.get(error.source, error.source)))
        .replace("\n", "\\n")
        .replace("\r", "\\r")
    )


#: Characters never printed raw: C0 controls but tab and newline, DEL, C1 controls, and
#: the bidirectional overrides that reorder what a terminal shows. A carriage return
#: (which lets a value overwrite what was printed before it on its line) is escaped too,
#: but for the one that starts a progress bar's redraw (:func:`clean`).
_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u200e\u200f\u202a-\u202e\u2066-\u2069]")


def clean(text: str) -> str:
    """``text`` with terminal control characters shown as escapes (``\\x1b``), never raw:
    file names, scenario names and trace metadata are user input and reach a terminal."""
    redraw = text.startswith("\r")  # a progress bar going back to the line's start
    escaped = _CONTROL.sub(lambda match: ascii(match.group())[1:-1], text[redraw:])
    return "\r" * redraw + escaped


class _CleanStream(io.TextIOBase):
    """A text stream that passes everything written through :func:`clean`."""

    def __init__(self, target: Any) -> None:
        self._target = target

    def write(self, text: str) -> int:
        self._target.write(clean(text))
        return len(text)

    def flush(self) -> None:
        self._target.flush()

    def isatty(self) -> bool:
        return bool(getattr(self._target, "isatty", lambda: False)())

    def fileno(self) -> int:
        return int(self._target.fileno())

    @property
    def encoding(self) -> str:  # type: ignore[override]
        return str(getattr(self._target, "encoding", "utf-8"))


def seed_number(text: str) -> int:
    """``--seed``: an integer from 0 to 2**63 - 1 (what ``numpy.random.default_rng`` takes
    and a study's seed may be)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, not {text[:40]!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be from 0 to 2**63 - 1, not {text[:40]}")
    return value


#: Largest seed accepted.
MAX_SEED = 2**63 - 1


#: Modules that add subcommands, in the order ``dessim --help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "dessim.cli.mission",
    "dessim.cli.importing",
    "dessim.cli.trace",
    "dessim.cli.study",
    "dessim.cli.init",
    "dessim.cli.policies",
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


def declare_paths(
    parser: argparse.ArgumentParser, inputs: Sequence[str], outputs: Sequence[str]
) -> None:
    """Name the options (by ``dest``) of a subcommand that are files it reads and files
    it writes: :func:`check_paths` refuses an output that is one of the inputs."""
    parser.set_defaults(input_options=tuple(inputs), output_options=tuple(outputs))


def check_paths(args: argparse.Namespace) -> None:
    """Refuse, before anything is read, an output path that is an input of the command."""
    from dessim.files import refuse_overwriting_inputs

    def given(names: Sequence[str]) -> list[str]:
        values = [getattr(args, name, None) for name in names]
        return [str(value) for value in values if value]

    outputs = given(getattr(args, "output_options", ()))
    if outputs:
        refuse_overwriting_inputs(given(getattr(args, "input_options", ())), outputs)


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
    """Run one command; returns the exit status. Output is passed through :func:`clean`."""
    stdout, stderr = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = _CleanStream(stdout), _CleanStream(stderr)
    try:
        return _main(argv)
    finally:
        sys.stdout, sys.stderr = stdout, stderr


def _main(argv: Sequence[str] | None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        check_paths(args)
        status: int = args.handler(args)
        return status
    except InputError as error:
        print(f"error: {error_line(error)}", file=sys.stderr)
        return 2
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except StoppedWork as error:  # a worker process died; the work can go on (resume)
        print(f"error: {one_line(str(error))}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except RecursionError:
        print("error: the input is nested too deeply", file=sys.stderr)
        return 2
    except MemoryError:
        print("error: out of memory (the input is too large)", file=sys.stderr)
        return 2
    except Exception as error:  # an internal error: say so in one line, details on request
        text = str(error).splitlines()[0][:300] if str(error) else ""
        print(f"internal error: {error.__class__.__name__}: {text}", file=sys.stderr)
        if os.environ.get("DESSIM_DEBUG"):
            traceback.print_exc()
        else:
            print("(set DESSIM_DEBUG=1 for the traceback)", file=sys.stderr)
        return 1
