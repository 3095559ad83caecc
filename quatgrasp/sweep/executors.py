"""Where a sweep's tasks run: local worker processes, or a Dask distributed cluster.

Both executors take one picklable function and a list of picklable tasks and yield `(task index, result)`
as each task finishes, so the sweep's parent process can write every run's log as results arrive and stay
its only writer. A task that dies with its worker is run again; a task that raises fails the sweep.
"""

from __future__ import annotations

import multiprocessing
import os
import socket
import urllib.parse
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from importlib import metadata
from typing import Any, Protocol

from quatgrasp.errors import InputError

#: How many times a task may lose its worker (killed, out of memory, crashed) before the sweep gives up.
MAX_WORKER_LOSSES = 3


class Executor(Protocol):
    """Runs `fn(task)` for every task somewhere and yields `(index, result)` in completion order."""

    workers: int

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """Yield `(index into tasks, fn(tasks[index]))` as each task finishes."""
        ...

    def close(self, interrupted: bool = False) -> None:
        """Release the workers (or the connection to the cluster); `interrupted` stops running tasks too."""
        ...


def default_jobs() -> int:
    """One worker per core this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


class LocalExecutor:
    """A pool of local worker processes (spawned, so no MuJoCo or GL state is inherited from the parent).

    When a worker process dies, Python breaks the whole pool; the tasks still unfinished are then resubmitted
    to a fresh pool, each at most `MAX_WORKER_LOSSES` times, so a dead worker costs only the work in flight.
    """

    def __init__(self, jobs: int | None = None, initializer: Callable[[], None] | None = None) -> None:
        self.workers = max(1, jobs if jobs is not None else default_jobs())
        self._context = multiprocessing.get_context("spawn")
        self._initializer = initializer
        self._pool: ProcessPoolExecutor | None = None

    def _fresh_pool(self) -> ProcessPoolExecutor:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=self._context,
                                         initializer=self._initializer)
        return self._pool

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """Yield `(index, fn(tasks[index]))` in completion order, resubmitting tasks lost with a worker."""
        pending = list(range(len(tasks)))
        losses = dict.fromkeys(pending, 0)
        while pending:
            pool = self._pool or self._fresh_pool()
            futures: dict[Future, int] = {pool.submit(fn, tasks[index]): index for index in pending}
            broken = False
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for future in done:
                    index = futures.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    pending.remove(index)
                    yield index, result
            if broken:
                for index in pending:
                    losses[index] += 1
                    if losses[index] > MAX_WORKER_LOSSES:
                        raise RuntimeError(f"task {index} lost its worker {losses[index]} times; giving up")
                self._fresh_pool()

    def close(self, interrupted: bool = False) -> None:
        """Stop the worker processes; queued tasks are cancelled, running ones finish unless `interrupted`."""
        if self._pool is None:
            return
        if interrupted:
            # The pool has no public way to stop running tasks; its worker processes are terminated directly.
            for process in list(getattr(self._pool, "_processes", {}).values()):
                process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None:
        self.close(interrupted=kind is not None)


class DaskExecutor:
    """Tasks sent to a Dask distributed scheduler (`dask scheduler`, `dask worker ADDRESS` on each machine).

    The workers need quatgrasp installed (`pip install 'quatgrasp[cluster]'`). Results travel back to this
    process, which writes them into the sweep folder. The scheduler itself reruns a task whose worker died
    (up to its `distributed.scheduler.allowed-failures`); `retries` also reruns tasks that raised.
    """

    def __init__(self, address: str, connect_timeout_s: float = 10.0, retries: int = 1) -> None:
        try:
            from distributed import Client
        except ImportError as error:
            raise InputError(
                f"--scheduler {address}: Dask is not installed; install the extra: pip install 'quatgrasp[cluster]'"
            ) from error
        self.address = address
        self.retries = retries
        _check_reachable(address, connect_timeout_s)
        try:
            self._client = Client(address, timeout=connect_timeout_s, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as error:
            reason = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise InputError(f"--scheduler {address}: cannot reach the Dask scheduler ({reason})") from error
        try:
            self._check_workers(connect_timeout_s)
        except InputError:
            self._client.close()
            raise
        self.workers = max(1, sum(self._client.nthreads().values()))

    def _check_workers(self, timeout_s: float) -> None:
        """At least one worker is connected and every worker can import quatgrasp (else tasks would fail late)."""
        try:
            self._client.wait_for_workers(1, timeout=timeout_s)
        except (TimeoutError, OSError) as error:
            raise InputError(f"--scheduler {self.address}: no Dask worker joined within {timeout_s:g} s; "
                             f"start one with: dask worker {self.address}") from error
        try:
            self._client.run(metadata.version, "quatgrasp")
        except Exception as error:  # noqa: BLE001 - whatever a worker raised, it cannot run quatgrasp tasks
            raise InputError(f"--scheduler {self.address}: a worker cannot find quatgrasp ({type(error).__name__}); "
                             "install it on every worker: pip install 'quatgrasp[cluster]'") from error

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """Yield `(index, fn(tasks[index]))` as the cluster finishes each task."""
        from distributed import as_completed

        futures = [self._client.submit(fn, task, pure=False, retries=self.retries) for task in tasks]
        index_of = {future.key: index for index, future in enumerate(futures)}
        try:
            for future in as_completed(futures, loop=self._client.loop):
                result = future.result()
                index = index_of[future.key]
                future.release()
                yield index, result
        finally:
            self._client.cancel([future for future in futures if not future.done()])

    def close(self, interrupted: bool = False) -> None:
        """Disconnect from the scheduler (the cluster keeps running; this sweep's tasks are cancelled)."""
        self._client.close()

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None:
        self.close(interrupted=kind is not None)


def _check_reachable(address: str, timeout_s: float) -> None:
    """Fail at once (rather than after Dask's connect retries) when a tcp:// scheduler refuses connections."""
    parsed = urllib.parse.urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        host, port = parsed.hostname, parsed.port
    except ValueError as error:
        raise InputError(f"--scheduler {address}: not an address like tcp://HOST:PORT ({error})") from error
    if parsed.scheme != "tcp" or not host or not port:
        return
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise InputError(f"--scheduler {address}: cannot reach the Dask scheduler ({reason})") from error


def make_executor(jobs: int | None = None, scheduler: str | None = None,
                  initializer: Callable[[], None] | None = None) -> LocalExecutor | DaskExecutor:
    """The Dask executor when a scheduler address is given, otherwise local processes (`jobs`, default cores).

    `initializer` runs once in each local worker process (Dask workers are started by the user).
    """
    if jobs is not None and jobs < 1:
        raise InputError(f"--jobs: must be at least 1, got {jobs}")
    if scheduler:
        if jobs is not None:
            raise InputError("--jobs: not used with --scheduler (the cluster's workers decide); give one of them")
        return DaskExecutor(scheduler)
    return LocalExecutor(jobs, initializer)
