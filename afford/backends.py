"""Backends that run the independent jobs of one ``afford experiment`` stage.

A :class:`Backend` maps a picklable function over jobs and yields each result as soon as it is
available, in any order. The set of backends is closed: :func:`make_backend` knows them by name
(:data:`BACKENDS`):

* ``local``: :class:`LocalProcessBackend`, a pool of worker processes on this machine;
* ``serial``: :class:`SerialBackend`, one job after the other in this process (tests, debugging).

Another engine (a cluster) only has to implement the same two methods and be added here.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Protocol, TypeVar

from afford.errors import AffordError

J = TypeVar("J")
R = TypeVar("R")

#: Names accepted by :func:`make_backend`.
BACKENDS: tuple[str, ...] = ("local", "serial")


class Backend(Protocol):
    """Runs independent jobs; yields each result as soon as it is available (any order)."""

    workers: int

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[R]: ...

    def close(self) -> None: ...


class SerialBackend:
    """Runs jobs one after the other in this process (tests, debugging)."""

    workers = 1

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[R]:
        for j in jobs:
            yield fn(j)

    def close(self) -> None:
        pass


class LocalProcessBackend:
    """Runs jobs in ``workers`` local processes (``forkserver`` where available, else ``spawn``).

    One pool serves every ``map`` call until :meth:`close`. Worker processes get single-threaded
    BLAS so that ``workers`` processes use ``workers`` cores.
    """

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self._pool: ProcessPoolExecutor | None = None

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
            for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
                os.environ.setdefault(var, "1")  # inherited by the workers
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx)
        return self._pool

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[R]:
        if not jobs:
            return
        pool = self._get_pool()
        pending: set[Future[R]] = {pool.submit(fn, j) for j in jobs}
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    yield f.result()
        except BaseException:
            for f in pending:
                f.cancel()
            raise

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def make_backend(name: str, workers: int | None = None) -> Backend:
    """The backend called ``name`` (one of :data:`BACKENDS`) with ``workers`` workers.

    ``workers`` is the pool size of ``local`` (None: all cores); ``serial`` always runs one job
    at a time and accepts any ``workers``. An unknown name or ``workers < 1`` is a one-line
    :class:`AffordError`.
    """
    if workers is not None and workers < 1:
        raise AffordError(f"--workers: expected >= 1, got {workers}")
    if name == "local":
        return LocalProcessBackend(workers)
    if name == "serial":
        return SerialBackend()
    raise AffordError(f"--backend: expected one of {', '.join(BACKENDS)}, got {name!r}")


__all__ = ["BACKENDS", "Backend", "LocalProcessBackend", "SerialBackend", "make_backend"]
