"""Where the independent runs of a command go (plain data; see :mod:`vfedema.execution`)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError

SCHEDULER_ENV = "VFEDEMA_SCHEDULER"  # a scheduler address from the environment


@dataclass(frozen=True)
class ExecutionOptions:
    """``scheduler``: the address of a running Dask scheduler (``"tcp://host:8786"``,
    started with ``dask scheduler`` / ``dask worker`` or dask-jobqueue); ``""`` starts a
    local cluster for the command. ``workers``: the local cluster's worker processes (0 =
    one per core). ``threads_per_run``: the numba threads of each voicing run (0 = the
    cores shared out among the local workers; 1 on a scheduler's workers)."""

    scheduler: str = ""
    workers: int = 0
    threads_per_run: int = 0

    def __post_init__(self):
        if self.workers < 0:
            raise ParameterError(f"execution.workers = {self.workers} must be >= 0 (0 = one per core)")
        if self.threads_per_run < 0:
            raise ParameterError(f"execution.threads_per_run = {self.threads_per_run} must be >= 0 (0 = automatic)")
        s = self.scheduler.strip()
        if s and "://" not in s and ":" not in s:
            raise ParameterError(
                f"execution.scheduler = {self.scheduler!r} is not a scheduler address (expected e.g. tcp://host:8786)"
            )
