"""Where chunks run: in this process, in a local process pool, or on a Dask cluster.

Every executor takes the same chunk tasks and yields their results as they
finish, in any order; the results store puts rows in order, so the study's
output is the same whatever runs it. Chunks are whole blocks of 256
replications: a local pool gets one block per task (≥ 100 replications keeps
the pool overhead small), Dask four blocks per task (its per-task cost is
higher, so ≥ 1,000 replications per task).

Tasks are submitted as the executor takes them, a bounded window at a time
(:data:`LOCAL_TASKS_IN_FLIGHT` per worker, :data:`DASK_TASKS_IN_FLIGHT` per Dask
thread), so nothing held in memory grows with the number of replications.

Pool workers die with the study process: on Linux each asks the kernel for
SIGTERM when its parent dies (``prctl(PR_SET_PDEATHSIG)``), and on every system a
watchdog thread in each worker exits when ``os.getppid()`` is no longer the
process that started the pool (checked every :data:`PARENT_CHECK_SECONDS`), so
a ``kill -9`` of ``dessim study`` leaves no orphaned workers behind.

A task may name a part it shares with many other tasks (``task.split()`` →
(shared, own), and ``type(task).join(shared, own)`` to rebuild it; a study's
chunks share their cell's scenario, noise and plans). Dask sends each shared
part to the workers once (``Client.scatter``) and each task only its own part,
so a chunk costs the scheduler a few hundred bytes instead of a pickled cell.

Bad input found by a task (an :class:`~dessim.errors.InputError`, which pickles)
comes back from any executor as a :class:`TaskInputError`: the same error, plus
which task raised it, so the caller can say which cell and planner it was.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol, TypeVar

from dessim.errors import InputError, StoppedWork

TaskT = TypeVar("TaskT")
ResultT = TypeVar("ResultT")

LOCAL_BLOCKS_PER_CHUNK = 1
DASK_BLOCKS_PER_CHUNK = 4
DASK_CONNECT_TIMEOUT = "10s"
#: Tasks submitted but not yet finished, per local worker and per Dask worker thread.
LOCAL_TASKS_IN_FLIGHT = 2
DASK_TASKS_IN_FLIGHT = 4
#: How often (s) a pool worker's watchdog checks that its parent is still alive.
PARENT_CHECK_SECONDS = 1.0
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def check_workers(workers: int | None) -> None:
    """Refuse a worker count below 1 (None: all cores), the same for every command."""
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise InputError("workers", f"must be at least 1 (got {workers})")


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
    #: Tasks that can run at once (worker processes, or Dask worker threads).
    slots: int

    def run(
        self, function: Callable[[TaskT], ResultT], tasks: Iterable[TaskT]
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
    slots = 1

    def __init__(self) -> None:
        self.description = "1 worker (in process)"

    def run(
        self, function: Callable[[TaskT], ResultT], tasks: Iterable[TaskT]
    ) -> Iterator[ResultT]:
        for index, task in enumerate(tasks):
            try:
                result = function(task)
            except InputError as error:
                raise TaskInputError(error, index) from error
            yield result

    def close(self) -> None:
        pass


def _watch_parent(parent: int) -> None:
    """Exit this worker as soon as the process that started it is gone."""
    while True:
        time.sleep(PARENT_CHECK_SECONDS)
        if os.getppid() != parent:
            os._exit(1)


def die_with_parent(parent: int) -> None:
    """Make this process exit when ``parent`` (its parent now) dies: the kernel's
    parent-death signal on Linux, and a watchdog thread everywhere."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):  # no libc prctl: the watchdog still works
            pass
    if os.getppid() != parent:  # the parent died before the signal was asked for
        os._exit(1)
    threading.Thread(
        target=_watch_parent, args=(parent,), name="dessim-parent-watchdog", daemon=True
    ).start()


def _start_worker(parent: int) -> None:
    """Pool worker set-up: die with the study process, and leave Ctrl-C to it (it stops
    the pool and reports once)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent)


class LocalPoolExecutor:
    """A pool of worker processes on this machine (fork where the OS has it: fastest start)."""

    blocks_per_chunk = LOCAL_BLOCKS_PER_CHUNK

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.slots = workers
        self.description = f"{workers} local worker processes"
        method = "fork" if sys.platform.startswith("linux") else None
        self._pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context(method),
            initializer=_start_worker,
            initargs=(os.getpid(),),
        )

    def run(
        self, function: Callable[[TaskT], ResultT], tasks: Iterable[TaskT]
    ) -> Iterator[ResultT]:
        source = enumerate(tasks)
        pending: dict[Future[ResultT], int] = {}

        def top_up() -> None:
            for number, task in source:
                pending[self._pool.submit(function, task)] = number
                if len(pending) >= self.workers * LOCAL_TASKS_IN_FLIGHT:
                    return

        try:
            top_up()
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                finished = sorted((pending.pop(future), future) for future in done)
                top_up()
                for number, future in finished:
                    try:
                        result = future.result()
                    except InputError as error:
                        raise TaskInputError(error, number) from error
                    yield result
        except BrokenProcessPool:
            raise StoppedWork(
                "a worker process died (killed by a signal, or by the out-of-memory killer)"
            ) from None
        finally:
            for future in pending:
                future.cancel()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


#: Dask worker settings for CPU-bound chunks (docs/studies.md): a worker's own threads
#: (the statistical profiler every 10 ms, the event-loop health tick every 20 ms, the
#: memory and system monitors) take the GIL from the chunk and cost 10–16 % of its CPU
#: under the defaults, about 3 % with these (measured on a 2-core LocalCluster).
DASK_WORKER_CONFIG: dict[str, object] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}

#: Shared task parts a Dask run keeps scattered at once (the cells in flight).
SCATTERED_PARTS = 64


def warm_worker() -> None:
    """Import what chunks need (SimPy model, batch engine, pyarrow), so that no worker's
    first chunk pays for it while the others wait."""
    import importlib

    for name in ("studies.engines", "dessim.simulation", "dessim.batch", "pyarrow"):
        importlib.import_module(name)


def _joined_call(
    function: Callable[[Any], Any], join: Callable[[Any, Any], Any], part: Any, own: Any
) -> Any:
    """On a Dask worker: rebuild a task from its scattered shared part and run it."""
    return function(join(part, own))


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
        workers = self._client.scheduler_info().get("workers", {})
        threads = sum(int(info.get("nthreads", 1)) for info in workers.values())
        self._client.run(warm_worker)  # every worker imports the model now, in parallel
        self.slots = max(threads, 1)
        self.in_flight = self.slots * DASK_TASKS_IN_FLIGHT
        self.description = f"Dask scheduler {address} ({len(workers)} workers)"

    def run(
        self, function: Callable[[TaskT], ResultT], tasks: Iterable[TaskT]
    ) -> Iterator[ResultT]:
        from distributed import as_completed as dask_as_completed

        source = enumerate(tasks)
        pending: dict[str, tuple[int, Any]] = {}
        completed: Any = dask_as_completed()  # type: ignore[no-untyped-call]
        shared: dict[int, tuple[Any, Any]] = {}  # id(shared part) → (the part, its future)

        def submit(task: Any) -> Any:
            split = getattr(task, "split", None)
            if split is None:
                return self._client.submit(function, task, pure=False)
            part, own = split()
            if id(part) not in shared:
                if len(shared) >= SCATTERED_PARTS:  # tasks come in order: drop the oldest
                    shared.pop(next(iter(shared)))
                future = self._client.scatter(part, hash=False)
                shared[id(part)] = (part, future)
            return self._client.submit(
                _joined_call, function, type(task).join, shared[id(part)][1], own, pure=False
            )

        def top_up() -> None:
            for number, task in source:
                future = submit(task)
                pending[future.key] = (number, future)
                completed.add(future)
                if len(pending) >= self.in_flight:
                    return

        try:
            top_up()
            for future in completed:
                number, _ = pending.pop(future.key)
                top_up()
                try:
                    result = future.result()
                except InputError as error:
                    raise TaskInputError(error, number) from error
                yield result
        finally:
            self._client.cancel([future for _, future in pending.values()])
            shared.clear()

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
