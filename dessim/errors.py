"""Errors that dessim reports to its users.

Bad input (a malformed scenario, plan, noise or study file, an unknown planner,
an infeasible mission) raises :class:`InputError`, whose message is one
readable line naming the source and the field. The source is a file path, or
the name of a library argument (``rate``, ``workers``, ``params``); the
library never speaks of command-line flags: the command line maps argument
names to its flags when it prints the error (``dessim.cli``), and exits with
status 2. Anything else is an internal error (status 1).

``InputError`` pickles, so it crosses process-pool and Dask boundaries as itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def format_location(path: Sequence[str | int]) -> str:
    """Render a field path such as ``("carrier", "max_speed")`` as ``carrier.max_speed``."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


class InputError(Exception):
    """Bad input: one line naming the source (a file or an argument), the field and the problem."""

    def __init__(self, source: str, message: str, field: Sequence[str | int] = ()) -> None:
        self.source = source
        self.path: tuple[str | int, ...] = tuple(field)
        self.field = format_location(self.path)
        self.problem = message
        super().__init__(self.render(source))

    def render(self, source: str) -> str:
        """The one-line message with ``source`` in place of the original source name."""
        where = f"{source}: {self.field}" if self.field else source
        return f"{where}: {self.problem}"

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.source, self.problem, self.path))
