"""The Dask executor: a ``LocalCluster`` started for the command, or a running
scheduler (``--scheduler``), through one :class:`distributed.Client`.

Each worker process holds a ``_VfedemaWorker`` plugin (registered by the client,
so workers that join or restart later get it too) with the worker's
:class:`~.executor.WorkerCache`. Tasks run with one Dask thread per worker process
(numba and JAX hold the GIL in places), and each run sets its numba threads.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import CancelledError

from distributed import Client, LocalCluster
from distributed.diagnostics.plugin import WorkerPlugin

from .executor import PLUGIN, ExecutionError, WorkerCache, set_run_threads

log = logging.getLogger(__name__)

_LOST = "the command stopped; finished work is kept: run the same command again to resume"


# A worker's event loop wakes for diagnostics (a stack-sampling profiler every 10 ms, a
# latency tick every 20 ms, memory and system monitors every 0.1 and 0.5 s); each wake
# takes the GIL from the voicing run, whose Newton loop is Python between compiled
# kernels (the cost is in docs/validation/numerics-notes.md). The profiler stops; the
# others slow down (memory limits are still enforced, once a second).
_STOPPED = ("profile", "profile-cycle")
_SLOWER_MS = {"tick": 1000, "memory_monitor": 1000, "monitor": 5000}


class _VfedemaWorker(WorkerPlugin):
    """On each worker: float64 JAX, the cache of what its tasks keep
    (:func:`~.executor.worker_cache`), and quieter diagnostics (above)."""

    name = PLUGIN
    idempotent = True

    def setup(self, worker) -> None:
        from .. import enable_x64

        enable_x64()
        self.cache = WorkerCache()
        callbacks = getattr(worker, "periodic_callbacks", {})
        for name in _STOPPED:
            if name in callbacks:
                callbacks[name].stop()
        for name, ms in _SLOWER_MS.items():
            if name in callbacks:
                callbacks[name].callback_time = max(callbacks[name].callback_time, ms)


def _run_task(fn: Callable, threads: int, *args):
    """A task on a worker: its numba threads (``threads``, per Dask thread), then ``fn``."""
    set_run_threads(threads)
    return fn(*args)


class DaskFuture:
    """A submitted run: ``result()`` gives its value, raises its error, or an
    :class:`~.executor.ExecutionError` if the scheduler was lost."""

    def __init__(self, future, executor: DaskExecutor):
        self.raw = future
        self._executor = executor

    def result(self):
        from distributed.scheduler import KilledWorker

        try:
            return self.raw.result()
        except KilledWorker as exc:
            raise ExecutionError(
                f"a run was lost with its worker {self._executor.allowed_failures + 1} times "
                f"(out of memory, or killed) on {self._executor.where}: {_LOST}"
            ) from exc
        except CancelledError as exc:
            if self._executor.lost_scheduler(exc):
                raise ExecutionError(
                    f"lost the connection to the Dask scheduler at {self._executor.where}: {_LOST}"
                ) from None
            raise
        except OSError as exc:  # the connection broke while asking
            raise ExecutionError(
                f"lost the connection to the Dask scheduler at {self._executor.where}: {_LOST} ({exc})"
            ) from None

    def done(self) -> bool:
        return self.raw.done()

    def cancel(self) -> None:
        self.raw.cancel()


class DaskExecutor:
    """Tasks on the workers of ``client``'s cluster (``cluster``: a local cluster this
    executor owns and closes). ``threads_per_run``: numba threads of each run."""

    def __init__(
        self,
        client: Client,
        *,
        cluster: LocalCluster | None = None,
        threads_per_run: int,
        where: str,
        local_cores: int | None = None,
    ):
        import dask

        self.client = client
        self.cluster = cluster
        self.threads = int(threads_per_run)
        # the cores a local cluster's runs share (None: a remote cluster, or numba threads set by the user)
        self.local_cores = local_cores
        self.where = where
        self.allowed_failures = int(dask.config.get("distributed.scheduler.allowed-failures"))
        self._futures: set = set()
        self._closed = False

    @property
    def width(self) -> int:
        """Runs side by side: the worker threads the cluster has now (at least 1)."""
        try:
            return max(1, sum(self.client.nthreads().values()))
        except (OSError, CancelledError):
            return 1

    @contextlib.contextmanager
    def share(self, width: int) -> Iterator[None]:
        """Meanwhile the caller has at most ``width`` runs side by side and nothing else
        runs here: on a local cluster each run gets the cores of the workers it leaves
        idle, cores // min(width, workers) numba threads (a tissue run's warm runs, one
        after another, get both cores of a two-worker cluster instead of one); elsewhere
        the threads stay as they are."""
        if self.local_cores is None:
            yield
            return
        before = self.threads
        self.threads = max(1, self.local_cores // max(1, min(int(width), self.width)))
        try:
            yield
        finally:
            self.threads = before

    @property
    def dashboard(self) -> str | None:
        """The dashboard's address, when there is one (bokeh installed)."""
        try:
            import bokeh  # noqa: F401
        except ImportError:
            return None
        link = self.client.dashboard_link
        return link or None

    def submit(self, fn: Callable, *args) -> DaskFuture:
        if self._closed:
            raise ExecutionError(f"the executor on {self.where} is closed")
        raw = self.client.submit(_run_task, fn, self.threads, *args, pure=False)
        self._futures.add(raw)
        raw.add_done_callback(self._futures.discard)
        return DaskFuture(raw, self)

    def as_completed(self, futures: Iterable[DaskFuture]) -> Iterator[DaskFuture]:
        from distributed import as_completed

        futures = list(futures)
        by_key = {f.raw.key: f for f in futures}
        for raw in as_completed([f.raw for f in futures], loop=self.client.loop):
            yield by_key[raw.key]

    def gather(self, futures: Iterable[DaskFuture]) -> list:
        return [f.result() for f in futures]

    def lost_scheduler(self, exc: BaseException) -> bool:
        """Whether ``exc`` (a cancellation) comes from a lost scheduler connection."""
        reason = getattr(exc, "reason", "") or ""
        return "connection" in reason or self.client.status in ("closing", "closed", "connecting")

    def cancel_all(self) -> None:
        """Cancel every run not yet finished (queued or running)."""
        pending = [f for f in list(self._futures) if not f.done()]
        if pending and self.client.status == "running":
            try:
                self.client.cancel(pending, force=True)
            except (OSError, CancelledError, RuntimeError):
                pass
        self._futures.clear()

    def close(self) -> None:
        """Cancel what is left and close the client (and the local cluster and its
        worker processes, if this executor started them)."""
        if self._closed:
            return
        self._closed = True
        self.cancel_all()
        lost = self.client.status != "running"
        try:
            with _quiet(lost):  # a lost scheduler was reported once, by the caller
                self.client.close(timeout=10)
        except (OSError, RuntimeError, TimeoutError):
            pass
        if self.cluster is not None:
            try:
                self.cluster.close(timeout=20)
            except (OSError, RuntimeError, TimeoutError):
                pass

    def describe(self) -> str:
        n = self.width
        kind = "a local Dask cluster" if self.cluster is not None else f"the Dask scheduler at {self.where}"
        threads = f", {self.threads} numba thread(s) per run" if self.threads else ""
        return f"{kind}: {n} worker thread(s){threads}"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@contextlib.contextmanager
def _quiet(on: bool):
    """Dask's own log lines (a failed reconnection's traceback) muted while closing."""
    names = ("distributed", "distributed.client", "distributed.utils", "distributed.comm")
    old = {n: logging.getLogger(n).level for n in names}
    if on:
        for n in names:
            logging.getLogger(n).setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for n, level in old.items():
            logging.getLogger(n).setLevel(level)


def start_local(workers: int, threads_per_run: int, local_cores: int | None = None) -> DaskExecutor:
    """A local cluster of ``workers`` processes, one task at a time each; ``local_cores``:
    the cores its runs share (:meth:`DaskExecutor.share`; None: always ``threads_per_run``)."""
    try:
        import bokeh  # noqa: F401

        dashboard = ":0"
    except ImportError:
        dashboard = None
    import dask

    # Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 in its workers (against memory
    # fragmentation of long-lived workers); a voicing run's many short-lived step arrays
    # then cost more time (docs/validation/numerics-notes.md), so this cluster's workers
    # keep glibc's default; the one-thread BLAS settings stay
    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    # The workers log at CRITICAL only: a run's failure reaches the user through its
    # future, and a worker still busy with a run when the cluster closes on that failure
    # logs its lost scheduler heartbeat as an ERROR with a traceback (seen in CI), which
    # is shutdown noise, not news
    with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=dashboard,
            silence_logs=logging.CRITICAL,
            host="127.0.0.1",
        )
    client = Client(cluster, set_as_default=False)
    client.register_plugin(_VfedemaWorker(), name=PLUGIN)
    return DaskExecutor(
        client, cluster=cluster, threads_per_run=threads_per_run, where="a local cluster", local_cores=local_cores
    )


# how long a scheduler has to answer who it is before the command gives up on it
PROBE_TIMEOUT_S = 5.0


def _identity(address: str, timeout_s: float) -> dict:
    """Who answers at ``address``: the reply of a Dask server to its "identity" request
    (``{"type": "Scheduler", ...}`` from a scheduler), asked on an event loop of its own
    in a thread of its own and given up after ``timeout_s`` (a server that is not
    Dask's, such as a web server, never completes Dask's handshake)."""
    import asyncio
    import threading

    from distributed.comm import connect as comm_connect

    async def ask():
        # Dask's connect gives up on a refused or unreachable address after timeout_s,
        # but waits on for a handshake that a server of another kind never sends
        comm = await asyncio.wait_for(comm_connect(address, timeout=timeout_s), timeout_s + 0.5)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await asyncio.wait_for(comm.read(), timeout_s)
        finally:
            comm.abort()

    out: dict = {}

    def run():
        try:
            out["reply"] = asyncio.run(ask())
        except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
            out["error"] = exc

    t = threading.Thread(target=run, name="vfedema-scheduler-probe", daemon=True)
    t.start()
    t.join(3 * timeout_s)
    if "error" in out:
        raise out["error"]
    if "reply" not in out:
        raise TimeoutError(f"no answer in {timeout_s:g} s")
    return out["reply"]


def _where(address: str, source: str) -> str:
    return f"{address} (from {source})" if source and not source.startswith("--") else address


def connect(
    address: str,
    threads_per_run: int,
    *,
    timeout_s: float = 20.0,
    source: str = "",
    probe_timeout_s: float | None = None,
) -> DaskExecutor:
    """The running scheduler at ``address`` (``source``: where the address was given,
    e.g. ``$VFEDEMA_SCHEDULER``, named in the messages). Within ``probe_timeout_s``
    (default ``PROBE_TIMEOUT_S``) a Dask scheduler must answer there, else an
    :class:`~vfedema.execution.executor.ExecutionError`, at once and without waiting
    for a client to close: nothing listens, something else does (a web server, the
    dashboard), or a Dask worker does."""
    where = _where(address, source)
    probe = PROBE_TIMEOUT_S if probe_timeout_s is None else probe_timeout_s
    try:
        who = _identity(address, probe)
    except Exception as exc:  # noqa: BLE001 - whatever answers there (or fails to), it is no scheduler
        closed = type(exc).__name__ == "CommClosedError"  # it hung up on Dask's handshake
        if isinstance(exc, OSError) and str(exc) and not closed:  # nothing answers, or no such host
            why = str(exc)
        else:  # a handshake that never comes, that ends, or that does not decode
            why = "something answers there, but not as a Dask scheduler does (a web server, the dashboard?)"
        raise ExecutionError(f"cannot reach the Dask scheduler at {where}: {why}") from None
    kind = who.get("type") if isinstance(who, dict) else None
    if kind != "Scheduler":
        raise ExecutionError(
            f"the Dask server at {where} is a {kind or 'server of another kind'}, not a scheduler: "
            "give the scheduler's address (the one its workers connect to)"
        )
    try:
        client = Client(address, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ExecutionError(f"cannot reach the Dask scheduler at {where}: {exc}") from None
    client.register_plugin(_VfedemaWorker(), name=PLUGIN)
    if not client.nthreads():
        log.warning("the Dask scheduler at %s has no workers yet: runs wait for them", address)
    return DaskExecutor(client, threads_per_run=threads_per_run, where=address)
