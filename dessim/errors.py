"""Errors that dessim reports to its users.

Bad input (a malformed scenario, plan, noise or study file, an unknown planner,
an infeasible mission) raises :class:`InputError`, whose message is one
readable line naming the source and the field. The source is a file path, or
the name of a library argument (``rate``, ``workers``, ``params``); the
library never speaks of command-line flags: the command line maps argument
names to its flags when it prints the error (``dessim.cli``), and exits with
status 2. Work stopped by something outside the input and outside dessim (a worker
process killed by a signal or the out-of-memory killer) raises :class:`StoppedWork`,
one line saying what happened and how to go on; the command line exits with status 3.
Anything else is an internal error (status 1).

``InputError`` pickles, so it crosses process-pool and Dask boundaries as itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: Keys longer than this (characters) are cut in a field path.
_LONG_KEY = 80


def format_location(path: Sequence[str | int]) -> str:
    """Render a field path such as ``("carrier", "max_speed")`` as ``carrier.max_speed``."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            name = str(part) if len(str(part)) <= _LONG_KEY else str(part)[: _LONG_KEY - 3] + "..."
            text += f".{name}" if text else name
    return text


#: Every character that ends a line for ``str.splitlines``, and how a message shows it.
_LINE_BREAKS = {
    code: f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"
    for code in (0x0A, 0x0B, 0x0C, 0x0D, 0x1C, 0x1D, 0x1E, 0x85, 0x2028, 0x2029)
}


class StoppedWork(Exception):
    """Work stopped from outside (a worker process died); nothing is wrong with the input,
    and what was finished is kept. The message is one line ending with what to do."""


def one_line(text: str) -> str:
    """``text`` with its line breaks escaped (``\\x0a``), so a message stays one line."""
    return text.translate(_LINE_BREAKS)


class InputError(Exception):
    """Bad input: one line naming the source (a file or an argument), the field and the problem."""

    def __init__(self, source: str, message: str, field: Sequence[str | int] = ()) -> None:
        self.source = source
        self.path: tuple[str | int, ...] = tuple(field)
        self.field = format_location(self.path)
        self.problem = message
        super().__init__(self.render(source))

    def render(self, source: str) -> str:
        """The one-line message with ``source`` in place of the original source name (line
        breaks that came with a key or value from the file are shown escaped)."""
        where = f"{source}: {self.field}" if self.field else source
        return one_line(f"{where}: {self.problem}")

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.source, self.problem, self.path))


#: Integers with more bits than this are described by their size, not written out
#: (Python refuses to print an int of more than 4300 digits, and a message need not).
_LONG_INT_BITS = 256


def short_repr(value: Any, limit: int = 200) -> str:
    """``repr(value)`` cut to at most ``limit`` characters, for error messages.

    The walk stops as soon as ``limit`` characters are written, so a value whose full
    repr is enormous (a YAML alias bomb shares one list a billion times) costs no more
    than ``limit`` characters of work; a cut repr ends with ``...``. Integers too long to
    print usefully read ``<an integer of N digits>``.
    """
    parts: list[str] = []
    budget = [max(limit, 4) - 3]

    def put(text: str) -> bool:
        if budget[0] <= 0:
            return False
        parts.append(text[: budget[0]])
        budget[0] -= len(text)
        return budget[0] > 0

    def walk(item: Any, depth: int) -> bool:
        if depth > 50:
            return put("...")
        if isinstance(item, dict):
            if not put("{"):
                return False
            for number, (key, child) in enumerate(item.items()):
                if number and not put(", "):
                    return False
                if not walk(key, depth + 1) or not put(": ") or not walk(child, depth + 1):
                    return False
            return put("}")
        if isinstance(item, list | tuple | set | frozenset):
            brackets = {list: "[]", tuple: "()"}.get(type(item), "{}")
            opening, closing = brackets[0], brackets[1]
            if not put(opening):
                return False
            for number, child in enumerate(item):
                if number and not put(", "):
                    return False
                if not walk(child, depth + 1):
                    return False
            if isinstance(item, tuple) and len(item) == 1 and not put(","):
                return False
            return put(closing)
        if isinstance(item, int) and not isinstance(item, bool):
            if item.bit_length() > _LONG_INT_BITS:
                digits = int(item.bit_length() * 0.30103) + 1
                return put(f"<an integer of about {digits} digits>")
            return put(repr(item))
        if isinstance(item, str) and len(item) > limit:
            return put(repr(item[: limit + 1]))
        try:
            return put(repr(item))
        except Exception:  # a repr that fails must not hide the message around it
            return put(f"<{type(item).__name__}>")

    complete = walk(value, 0)
    text = "".join(parts)
    if complete and budget[0] >= 0:
        return text
    return text + "..."
