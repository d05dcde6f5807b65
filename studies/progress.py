"""Progress of a running study, counted in simulated runs (cell × planner × replication).

On a terminal a tqdm bar shows the count and the rate (runs/s); otherwise (a
log file, CI) a plain line is printed at most every :data:`LINE_INTERVAL`
seconds. The time left is shown only once ``settle`` runs (one block of 256
per worker) have finished in this session, and then from the rate measured
since the first of them: before that, planning and start-up dominate and an
estimate is far off (one said 37 minutes for a study that took 58 s). Either
way a study ends with one summary line saying where the results are.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from studies.executors import available_cores

LINE_INTERVAL = 5.0


def _duration(seconds: float) -> str:
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, rest = divmod(round(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m{rest:02d}s" if hours else f"{minutes}m{rest:02d}s"


class Progress:
    """Counts finished runs out of ``total``; ``done`` were already there (a resume)."""

    def __init__(
        self,
        name: str,
        total: int,
        done: int = 0,
        stream: TextIO | None = None,
        enabled: bool = True,
        settle: int | None = None,
    ) -> None:
        self.name = name
        self.total = total
        self.count = done
        self.start_count = done
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.started = time.perf_counter()
        # one block of 256 runs per local worker (the runner does not say how many)
        self.settle = settle if settle is not None else 256 * available_cores()
        self._settled: tuple[float, int] | None = None  # (time, count) when settled
        self._last_line = self.started
        self._bar: Any = None
        if enabled and self.stream.isatty():
            from tqdm import tqdm  # type: ignore[import-untyped]

            self._bar = tqdm(
                total=total,
                initial=done,
                unit="run",
                unit_scale=True,
                desc=name,
                file=self.stream,
                dynamic_ncols=True,
                bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}, {rate_fmt}]",
            )

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    def update(self, runs: int) -> None:
        self.count += runs
        if self._settled is None and self.count - self.start_count >= self.settle:
            self._settled = (time.perf_counter(), self.count)
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(runs)
            left = self.left()
            if left is not None:
                self._bar.set_postfix_str(f"{_duration(left)} left", refresh=False)
            return
        now = time.perf_counter()
        if now - self._last_line >= LINE_INTERVAL or self.count >= self.total:
            self._last_line = now
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def left(self) -> float | None:
        """Seconds left from the rate measured since ``settle`` runs finished; None
        before that (and while no run has finished since)."""
        if self._settled is None:
            return None
        since, count = self._settled
        seconds = time.perf_counter() - since
        if seconds <= 0 or self.count <= count:
            return None
        return (self.total - self.count) / ((self.count - count) / seconds)

    def line(self) -> str:
        """``name: 8192/21000 runs (39%), 2100 runs/s, 6.1 s left`` (no estimate until
        ``settle`` runs have finished)."""
        fresh = self.count - self.start_count
        rate = fresh / self.elapsed if self.elapsed > 0 else 0.0
        share = self.count / self.total if self.total else 1.0
        left = self.left()
        eta = f", {_duration(left)} left" if left is not None else ""
        return f"{self.name}: {self.count}/{self.total} runs ({share:.0%}), {rate:.0f} runs/s{eta}"

    def expect(self, total: int) -> None:
        """Raise the total to ``total`` runs when more work is known (a study run until a
        precision target learns its size round by round)."""
        if total <= self.total:
            return
        self.total = total
        if self._bar is not None:
            self._bar.total = total
            self._bar.refresh()

    def note(self, message: str) -> None:
        """One line for the user (above the bar on a terminal)."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.write(message, file=self.stream)
        else:
            self.stream.write(message + "\n")
            self.stream.flush()

    def finish_bar(self) -> None:
        """Close the terminal bar (the runs are done; storing and reporting follow)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def close(self, summary: str | None = None) -> None:
        self.finish_bar()
        if summary and self.enabled:
            self.stream.write(summary + "\n")
            self.stream.flush()

    def summary(self, where: str) -> str:
        """The one-line end of a study."""
        fresh = self.count - self.start_count
        resumed = f" ({self.start_count} from an earlier run)" if self.start_count else ""
        return (
            f"{self.name}: {fresh} runs in {_duration(self.elapsed)}{resumed}; results in {where}"
        )
