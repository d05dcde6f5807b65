"""Shared pieces of the benchmark suite: sections, goals, tables, timing and guarded runs.

Every benchmark module has ``run(config) -> Section``; a section holds its
markdown (tables built from measured values, never typed) and the performance
goals it checked, so the runner can list met and missed goals at the top of
docs/benchmarks.md. Times are wall-clock seconds from ``time.perf_counter``.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: The public instances live next to the repository, never inside it.
INSTANCES = ROOT.parent / "shared" / "instances"


@dataclass(frozen=True)
class Config:
    """How big the run is: ``quick`` shrinks every size for a smoke test of the suite."""

    quick: bool = False


@dataclass(frozen=True)
class Goal:
    """One performance goal and how this run did against it."""

    name: str
    target: str
    measured: str
    met: bool
    note: str = ""


@dataclass
class Section:
    """A part of docs/benchmarks.md."""

    title: str
    body: str
    goals: list[Goal] = field(default_factory=list)
    seconds: float = 0.0


def replace_region(text: str, name: str, body: str, source: str = "the doc") -> str:
    """Replace what lies between ``<!-- name:begin -->`` and ``<!-- name:end -->``.

    Generated sections of hand-written docs live between such markers, so a
    script rewrites its own numbers and nothing else.
    """
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    if begin not in text or end not in text:
        raise SystemExit(f"{source}: markers {begin} … {end} are missing")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{body.strip()}\n{end}{tail}"


def marked(name: str, body: str) -> str:
    """``body`` between the markers of region ``name``, as a section of ``make bench`` holds
    it, so that the region's own script can later rewrite it alone."""
    return f"<!-- {name}:begin -->\n{body}\n<!-- {name}:end -->"


def rewrite_region(path: Path, name: str, body: str) -> None:
    """:func:`replace_region` on a file, in place."""
    text = path.read_text(encoding="utf-8")
    path.write_text(replace_region(text, name, body, str(path)), encoding="utf-8")


def section_script(
    description: str,
    doc: Path,
    name: str,
    section: Callable[[], str],
    argv: list[str] | None = None,
) -> int:
    """The command line of a script that generates one doc region: write it, or ``--print``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--print", action="store_true", help="print instead of writing the doc")
    args = parser.parse_args(argv)
    body = section()
    if args.print:
        print(body)
    else:
        rewrite_region(doc, name, body)
        print(f"wrote {doc} ({name})")
    return 0


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A markdown table; floats are printed with :func:`fmt`."""
    cells = [[fmt(value) for value in row] for row in rows]
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in cells]
    return "\n".join(lines)


def fmt(value: Any) -> str:
    """Numbers to 4 significant digits (integers as they are), None as a dash."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer):
        return f"{int(value):,}"
    if isinstance(value, float | np.floating):
        number = float(value)
        if not math.isfinite(number):
            return "–"
        if number != 0.0 and (abs(number) >= 1e5 or abs(number) < 1e-3):
            return f"{number:.3g}"
        return f"{number:.4g}"
    return str(value)


def best_time(function: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """The fastest of ``repeat`` calls (s) and the last call's result."""
    best, result = math.inf, None
    for _ in range(max(repeat, 1)):
        started = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - started)
    return best, result


def growth_exponent(sizes: Sequence[float], seconds: Sequence[float]) -> float:
    """Least-squares slope of log(time) against log(size): time ∝ size^k."""
    if len(sizes) < 2:
        return math.nan
    slope, _ = np.polyfit(np.log(np.asarray(sizes)), np.log(np.asarray(seconds)), 1)
    return float(slope)


@dataclass(frozen=True)
class Guarded:
    """The result of a call run in a child process with a time limit."""

    value: Any = None
    error: str | None = None  # one line: the exception, or "timed out after N s"
    timed_out: bool = False
    wall: float = 0.0  # seconds, including the fork


def _child(connection: Any, function: Callable[..., Any], args: tuple[Any, ...]) -> None:
    try:
        connection.send(("ok", function(*args)))
    except BaseException as error:  # report every failure to the parent, then exit
        line = str(error).splitlines()[0] if str(error) else ""
        kind = "refused" if error.__class__.__name__ == "InputError" else "error"
        connection.send((kind, f"{error.__class__.__name__}: {line}"))
        if kind == "error":
            traceback.print_exc()
    finally:
        connection.close()


def guarded(function: Callable[..., Any], args: tuple[Any, ...], timeout: float) -> Guarded:
    """Run ``function(*args)`` in a forked child; kill that child if it runs past ``timeout``.

    A planner that hangs or is far slower than expected then costs the suite
    ``timeout`` seconds, not the whole budget.
    """
    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_child, args=(send, function, args))
    started = time.perf_counter()
    child.start()
    send.close()
    message: tuple[str, Any] | None = None
    if receive.poll(timeout):
        try:
            message = receive.recv()
        except EOFError:
            message = None
    wall = time.perf_counter() - started
    if message is None:
        if child.is_alive():
            child.terminate()
            child.join()
            return Guarded(error=f"timed out after {timeout:g} s", timed_out=True, wall=wall)
        child.join()
        return Guarded(error=f"the process died (exit {child.exitcode})", wall=wall)
    child.join()
    kind, value = message
    if kind == "ok":
        return Guarded(value=value, wall=wall)
    return Guarded(error=f"{kind}: {value}", wall=wall)
