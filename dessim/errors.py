"""Errors that dessim reports to its users.

Bad input (a malformed scenario, plan, noise or study file, an unknown planner,
an infeasible mission) raises :class:`InputError`, whose message is one
readable line naming the file and the field. The command line prints that line
and exits with status 2; anything else is an internal error (status 1).
"""

from __future__ import annotations

from collections.abc import Sequence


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
    """Bad input: one line naming the source (a file or an option), the field and the problem."""

    def __init__(self, source: str, message: str, field: Sequence[str | int] = ()) -> None:
        self.source = source
        self.field = format_location(field)
        self.problem = message
        where = f"{source}: {self.field}" if self.field else source
        super().__init__(f"{where}: {message}")
