"""Where chunks run: in this process, in a local process pool, or on a Dask cluster.

Every executor takes the same chunk tasks and yields their results as they
finish, in any order; the results store puts rows in order, so the study's
output is the same whatever runs it. Chunks are whole blocks of 256
replications: a local pool gets one block per task (≥ 100 replications keeps
the pool overhead small), Dask four blocks per task (its per-task cost is
higher, so ≥ 1,000 replications per task).

Bad input found by a task (an :class:`~dessim.errors.InputError`, which pickles)
comes back from any executor as a :class:`TaskInputError`: the same error, plus
which task raised it, so the caller can say which cell and planner it was.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from typing import Any, Protocol, TypeVar

from dessim.errors import InputError

TaskT = TypeVar("TaskT")
ResultT = TypeVar("ResultT")

LOCAL_BLOCKS_PER_CHUNK = 1
DASK_BLOCKS_PER_CHUNK = 4
DASK_CONNECT_TIMEOUT = "10s"


class TaskInputError(InputError):
    """The InputError that task number ``index`` (of the tasks given to ``run``) raised."""

    def __init__(self, error: InputError, index: int) -> None:
        super().__init__(error.source, error.problem, error.path)
        self.error = error
        self.index = index

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.error, self.index))


class Executor(Protocol):
    """Runs chunk tasks and yields their results as they complete; a task's InputError
    is raised as a :class:`TaskInputError` naming the task."""

    description: str
    blocks_per_chunk: int

    def run(
        self, function: Callable[[TaskT], ResultT], tasks: Sequence[TaskT]
    ) -> Iterator[ResultT]: ...

    def close(self) -> None: ...


def available_cores() -> int:
    """Cores this process may use (its CPU affinity where the OS reports it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class InProcessExecutor:
    """One worker: run the chunks here, one after another (no process start-up at all)."""

    blocks_per_chunk = LOCAL_BLOCKS_PER_CHUNK

    def __init__(self) -> None:
        self.description = "1 worker (in process)"

    def run(
        self, function: Callable[[TaskT], ResultT], tasks: Sequence[TaskT]
    ) -> Iterator[ResultT]:
        for index, task in enumerate(tasks):
            try:
                result = function(task)
            except InputError as error:
                raise TaskInputError(error, index) from error
            yield result

    def close(self) -> None:
        pass


def _ignore_interrupts() -> None:
    """Workers leave Ctrl-C to the main process, which stops the pool and reports once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalPoolExecutor:
    """A pool of worker processes on this machine (fork where the OS has it: fastest start)."""

    blocks_per_chunk = LOCAL_BLOCKS_PER_CHUNK

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.description = f"{workers} local worker processes"
        method = "fork" if sys.platform.startswith("linux") else None
        self._pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context(method),
            initializer=_ignore_interrupts,
        )

    def run(
        self, function: Callable[[TaskT], ResultT], tasks: Sequence[TaskT]
    ) -> Iterator[ResultT]:
        futures: list[Future[ResultT]] = [self._pool.submit(function, task) for task in tasks]
        index = {future: number for number, future in enumerate(futures)}
        try:
            for future in as_completed(futures):
                try:
                    result = future.result()
                except InputError as error:
                    raise TaskInputError(error, index[future]) from error
                yield result
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """Chunks sent to an existing Dask distributed scheduler (``tcp://HOST:PORT``)."""

    blocks_per_chunk = DASK_BLOCKS_PER_CHUNK

    def __init__(self, address: str) -> None:
        try:
            from distributed import Client
        except ImportError:  # dask is an optional extra
            raise InputError(
                "scheduler", "Dask is not installed: pip install 'dessim[dask]'"
            ) from None
        try:
            self._client: Any = Client(  # type: ignore[no-untyped-call]
                address, timeout=DASK_CONNECT_TIMEOUT
            )
        except (OSError, TimeoutError, ValueError) as error:
            raise InputError(
                "scheduler", f"cannot reach the Dask scheduler {address}: {error}"
            ) from None
        workers = len(self._client.scheduler_info().get("workers", {}))
        self.description = f"Dask scheduler {address} ({workers} workers)"

    def run(
        self, function: Callable[[TaskT], ResultT], tasks: Sequence[TaskT]
    ) -> Iterator[ResultT]:
        from distributed import as_completed as dask_as_completed

        futures = self._client.map(function, list(tasks), pure=False)
        index = {future.key: number for number, future in enumerate(futures)}
        try:
            for future in dask_as_completed(futures):  # type: ignore[no-untyped-call]
                try:
                    result = future.result()
                except InputError as error:
                    raise TaskInputError(error, index[future.key]) from error
                yield result
        finally:
            self._client.cancel(futures)

    def close(self) -> None:
        self._client.close()


def make_executor(workers: int | None, scheduler: str | None, chunks: int) -> Executor:
    """The executor for a run: Dask when a scheduler is given, else a local pool of
    ``workers`` processes (default all cores, never more than there are chunks)."""
    if scheduler is not None and scheduler != "local":
        return DaskExecutor(scheduler)
    if workers is not None and workers < 1:
        raise InputError("workers", f"must be at least 1 (got {workers})")
    count = min(workers if workers is not None else available_cores(), max(chunks, 1))
    if count <= 1:
        return InProcessExecutor()
    return LocalPoolExecutor(count)
