"""The executor interface, the serial executor, and what a task may keep on its worker.

An executor hands out tasks (``submit(fn, *args)``) as futures and gives their results
back (``result()``, ``as_completed``, ``gather``). :class:`SerialExecutor`
runs each task in this process when its result is first asked for; the Dask executor
(:mod:`.cluster`) sends it to a worker process. Both run the same task functions, so a
command's numbers do not depend on where its runs went.
"""

from __future__ import annotations

import contextlib
import threading
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator
from contextvars import ContextVar
from typing import Any, Protocol

from ..errors import UserError


class ExecutionError(UserError, RuntimeError):
    """The executor cannot go on: no scheduler at the address, the connection to it lost,
    a run lost with its worker too often. Finished work is kept; the same command run
    again resumes."""


class WorkerCache:
    """What a worker process keeps between its tasks (e.g. one voicing evaluator per
    configuration: mesh, discretization, static state), the ``size`` last used."""

    def __init__(self, size: int = 4):
        self.size = int(size)
        self._items: OrderedDict = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key, make: Callable[[], Any]):
        """The value kept under ``key``, made by ``make()`` the first time."""
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                return self._items[key]
            value = make()
            self._items[key] = value
            while len(self._items) > self.size:
                self._items.popitem(last=False)
            return value

    def __len__(self) -> int:
        return len(self._items)


PLUGIN = "vfedema"  # the name of the worker plugin that holds a Dask worker's cache

# the cache of the serial executor whose task is running in this context
_TASK_CACHE: ContextVar[WorkerCache | None] = ContextVar("vfedema_task_cache", default=None)


def worker_cache() -> WorkerCache:
    """The :class:`WorkerCache` of the worker running the current task: a Dask worker's
    (held by the plugin :mod:`.cluster` registers on it) or the serial executor's."""
    cache = _TASK_CACHE.get()
    if cache is not None:
        return cache
    from distributed import get_worker

    try:
        worker = get_worker()
    except ValueError:
        raise RuntimeError("worker_cache() was called outside an executor task") from None
    plugin = worker.plugins.get(PLUGIN)
    if getattr(plugin, "cache", None) is None:  # a worker that has not set the plugin up (yet)
        plugin = worker.plugins.setdefault(PLUGIN, _Holder())
        plugin.cache = getattr(plugin, "cache", None) or WorkerCache()
    return plugin.cache


class _Holder:
    cache: WorkerCache | None = None


def set_run_threads(threads: int) -> None:
    """The numba threads of the runs on this thread of this process (numba's setting is
    per thread); 0 leaves numba's default."""
    if threads > 0:
        import numba

        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))


class Future(Protocol):
    def result(self) -> Any: ...

    def done(self) -> bool: ...

    def cancel(self) -> None: ...


class Executor(Protocol):
    """What every parallel caller uses: ``width`` runs side by side, ``submit``,
    ``as_completed``, ``gather``, ``cancel_all`` and ``close``."""

    where: str

    @property
    def width(self) -> int: ...

    def submit(self, fn: Callable, *args) -> Future: ...

    def share(self, width: int) -> contextlib.AbstractContextManager[None]: ...

    def as_completed(self, futures: Iterable[Future]) -> Iterator[Future]: ...

    def gather(self, futures: Iterable[Future]) -> list: ...

    def cancel_all(self) -> None: ...

    def close(self) -> None: ...


class _Deferred:
    """A serial task: run when its result is first asked for, once."""

    def __init__(self, fn: Callable, args: tuple, cache: WorkerCache, threads: int):
        self._call = (fn, args)
        self._cache = cache
        self._threads = threads
        self._lock = threading.Lock()
        self._state: tuple | None = None  # ("ok", value) or ("error", exception)
        self._cancelled = False

    def result(self):
        with self._lock:
            if self._state is None:
                if self._cancelled:
                    from concurrent.futures import CancelledError

                    raise CancelledError("the run was cancelled before it started")
                fn, args = self._call
                token = _TASK_CACHE.set(self._cache)
                try:
                    set_run_threads(self._threads)
                    self._state = ("ok", fn(*args))
                except Exception as exc:  # kept, and raised to every caller
                    self._state = ("error", exc)
                finally:
                    _TASK_CACHE.reset(token)
                self._call = None
        kind, value = self._state
        if kind == "error":
            raise value
        return value

    def done(self) -> bool:
        return self._state is not None

    def cancel(self) -> None:
        self._cancelled = True


class SerialExecutor:
    """Every task in this process, one after the other, each when its result is first
    asked for (so a caller that submits a batch and then takes the results in order
    runs them in that order). ``threads_per_run`` numba threads (0: numba's default,
    the machine's cores)."""

    where = "this process"

    def __init__(self, threads_per_run: int = 0):
        self.threads = int(threads_per_run)
        self.cache = WorkerCache()
        self._pending: list[_Deferred] = []

    @property
    def width(self) -> int:
        return 1

    @contextlib.contextmanager
    def share(self, width: int) -> Iterator[None]:
        """:meth:`~vfedema.execution.cluster.DaskExecutor.share`: nothing to share here
        (one run at a time, on ``threads_per_run``)."""
        yield

    def submit(self, fn: Callable, *args) -> _Deferred:
        f = _Deferred(fn, args, self.cache, self.threads)
        self._pending = [p for p in self._pending if not p.done()] + [f]
        return f

    def as_completed(self, futures: Iterable[Future]) -> Iterator[Future]:
        for f in futures:
            try:
                f.result()
            except Exception:  # the caller sees it when it asks the future
                pass
            yield f

    def gather(self, futures: Iterable[Future]) -> list:
        return [f.result() for f in futures]

    def cancel_all(self) -> None:
        for f in self._pending:
            f.cancel()
        self._pending = []

    def close(self) -> None:
        self.cancel_all()

    def describe(self) -> str:
        return "runs one at a time in this process"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
