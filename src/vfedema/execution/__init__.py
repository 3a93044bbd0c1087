"""One executor for every independent run: Dask, from two cores to a cluster.

Every caller that runs things side by side goes through the :class:`Executor` that
:func:`open_executor` gives: the compensation's candidate p_sub values
(:mod:`vfedema.tissue.loop`), the growth-rate analysis's runs
(:mod:`vfedema.tissue.growth`), a sweep's points (:mod:`vfedema.sweep`) and the
reproduction's cases (:mod:`vfedema.reproduce`).

**Where runs go.** A ``LocalCluster`` of worker processes started for the command
(default; ``--workers N`` processes, one task each, the cores shared out as numba
threads), or a running Dask scheduler (``--scheduler ADDRESS``, else the environment
variable ``VFEDEMA_SCHEDULER``, else ``[execution] scheduler`` in the configuration),
started by the user with ``dask scheduler`` / ``dask worker`` or dask-jobqueue. With one
worker, or a command with nothing to run side by side, tasks run in this process
(:class:`~vfedema.execution.executor.SerialExecutor`) and no cluster starts. A
scheduler's address is checked before anything runs: one not of a scheduler's form (the
dashboard's ``http://`` address) at once, and one where no Dask scheduler answers within
a few seconds (``PROBE_TIMEOUT_S`` of :mod:`vfedema.execution.cluster`) then; the error names
where the address was given (``--scheduler``, ``$VFEDEMA_SCHEDULER``, the key).

**What is a task.** Only leaves: one voicing run (a pure function of a configuration,
a mesh, a swelling field and p_sub, returning its damage fields, voice measures and
flow histories as values) or one voicing sweep point (returning its files as bytes).
A worker keeps the evaluator of a configuration (mesh, discretization, static state)
between tasks in its :func:`~vfedema.execution.executor.worker_cache`.

**What stays here.** The drivers (the tissue loop's Euler steps and compensation
search, the growth-rate analysis, a sweep, the reproduction) run in the command's own
process: they submit runs, wait for their futures and write every file. So nested work
is a flat queue of runs: a driver never occupies a worker while it waits, and no
deadlock or idle worker arises however deep the nesting (a sweep of tissue runs whose
growth-rate analysis and compensation each run several voicing runs). Several drivers
go side by side (threads of this process that only wait and write) when the cluster has
room for more runs than one driver keeps in flight.

**Results on a cluster.** Workers never read or write the output directory: they need
no shared disk, and the client writes everything (decided over requiring a shared
directory: nothing to check, nothing to mix up). A run whose worker dies has no side
effect to undo: Dask runs it again elsewhere (up to
``distributed.scheduler.allowed-failures`` times), and the command ends with the same
results. A lost scheduler stops the command with an :class:`~vfedema.execution.executor.ExecutionError`; finished
work is on disk, and the same command resumes (sweeps point by point, tissue runs from
their last step). Ctrl-C cancels queued and running tasks and closes the local cluster.

**Same numbers.** Every task is deterministic and the drivers do not depend on how many
workers there are, so a sweep, a growth-rate analysis or a tissue run gives identical
results serial, on a local cluster and through a scheduler, to the bit when each run has
the same numba threads (``execution.threads_per_run``; the elastic-force sum is split
over them) and to round-off otherwise.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from .executor import ExecutionError, Executor, SerialExecutor, WorkerCache, set_run_threads, worker_cache
from .settings import SCHEDULER_ENV, ExecutionOptions, check_scheduler_address

__all__ = [
    "SCHEDULER_ENV",
    "ExecutionError",
    "ExecutionOptions",
    "Executor",
    "SerialExecutor",
    "WorkerCache",
    "check_scheduler_address",
    "cores",
    "open_executor",
    "scheduler_address",
    "scheduler_source",
    "set_run_threads",
    "worker_cache",
]

log = logging.getLogger(__name__)


def cores() -> int:
    """This machine's cores (at least 1): the default number of local workers, and
    what their threads share."""
    return os.cpu_count() or 1


def scheduler_source(options: ExecutionOptions | None = None, scheduler: str | None = None) -> tuple[str, str]:
    """(the scheduler to connect to, where it was given): ``scheduler`` (the command
    line, ``"--scheduler"``), else ``$VFEDEMA_SCHEDULER``, else ``options.scheduler``
    (``"execution.scheduler"``); ``("", "")`` for a local cluster. An address not of a
    scheduler's form is a :class:`~vfedema.errors.ParameterError` naming its source."""
    given = (
        ("--scheduler", scheduler),
        (f"${SCHEDULER_ENV}", os.environ.get(SCHEDULER_ENV)),
        ("execution.scheduler", options.scheduler if options else None),
    )
    for source, s in given:
        if s and s.strip():
            return check_scheduler_address(s, source), source
    return "", ""


def scheduler_address(options: ExecutionOptions | None = None, scheduler: str | None = None) -> str:
    """The scheduler to connect to (:func:`scheduler_source`); ``""`` for a local cluster."""
    return scheduler_source(options, scheduler)[0]


@contextmanager
def open_executor(
    options: ExecutionOptions | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    needed: int | None = None,
    announce: Callable[[str], None] | None = None,
) -> Iterator[Executor]:
    """The executor of one command, closed at the end (its local cluster's worker
    processes too, also on an error or Ctrl-C, when queued runs are cancelled).

    ``scheduler`` / ``workers``: the command line's ``--scheduler`` and ``--workers``,
    which take precedence over ``options`` (``[execution]``). ``needed``: the most runs
    the command ever has side by side: a local cluster gets no more workers than that,
    and with 1 the runs stay in this process. ``announce(text)`` hears where the runs go
    (and the dashboard's address, when there is one)."""
    options = options or ExecutionOptions()
    say = announce or log.info
    address, source = scheduler_source(options, scheduler)
    if address:
        from .cluster import connect

        ex = connect(address, options.threads_per_run or 1, source=source)
    else:
        n = int(workers or options.workers or cores())
        if needed is not None:
            n = min(n, max(1, int(needed)))
        if n <= 1:
            ex = SerialExecutor(options.threads_per_run)
        else:
            from .cluster import start_local

            threads = options.threads_per_run or max(1, cores() // n)
            ex = start_local(n, threads, None if options.threads_per_run else cores())
    try:
        if not isinstance(ex, SerialExecutor):
            say(f"runs on {ex.describe()}")
            if ex.dashboard:
                say(f"Dask dashboard: {ex.dashboard}")
        yield ex
    except BaseException:
        ex.cancel_all()  # no queued run starts after an error or Ctrl-C
        raise
    finally:
        ex.close()
