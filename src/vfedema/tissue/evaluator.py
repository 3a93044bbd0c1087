"""Voicing runs for a swelling field mu and a p_sub, as the tissue time scale needs them:
:class:`VoicingEvaluator` (one mesh, the static swollen state cached per field),
:class:`VoicingPool` (worker processes that each hold one) and :func:`run_parallel`.

Data flows one way: config -> mesh -> :class:`VoicingEvaluator` -> :class:`VoicingOutcome`
(damage, voice measures) -> the tissue run (:mod:`.loop`) or the growth-rate analysis
(:mod:`.growth`).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from .. import enable_x64
from ..config import Config, config_from_dict, to_toml, voicing_settings
from ..errors import RunFailedError
from ..mesh.from_config import mesh_from_config, swelling_from_config
from ..progress import Progress, step_counter
from ..units import PA

log = logging.getLogger(__name__)


@dataclass
class VoicingOutcome:
    """What the tissue time scale needs from one voicing run (CGS, p in Pa)."""

    psub_pa: float
    p_rms_pa: float
    viscous_dissipation: np.ndarray
    strain_energy_rate: np.ndarray
    summary: dict
    u_static: np.ndarray  # (n_nodes, 3) swollen static state (cm)
    q_mid_latter: np.ndarray  # mid-plane flow per unit depth over the latter half (cm^2/s)
    flow_latter: np.ndarray  # total flow over the latter half (cm^3/s)

    def damage(self, measure: str) -> np.ndarray:
        return getattr(self, measure)


class VoicingEvaluator:
    """Voicing runs on one mesh for any swelling field and p_sub; the static swollen
    state is computed once per swelling field."""

    def __init__(self, cfg: Config, *, progress: Progress | None = None):
        enable_x64()
        from ..solid import Discretization

        self.cfg = cfg
        self.settings = voicing_settings(cfg)
        self.mesh = mesh_from_config(cfg.mesh)
        self.disc = Discretization.build(self.mesh)
        self._static: dict[bytes, np.ndarray] = {}
        self.runs = 0  # voicing runs so far (they are numbered in the progress reports)
        self.progress = progress

    @property
    def cover(self) -> np.ndarray:
        return self.mesh.region_mask("cover")

    @property
    def volumes(self) -> np.ndarray:
        return self.disc.vol

    def unswollen_mu(self) -> np.ndarray:
        return swelling_from_config(self.cfg.swelling, self.mesh)

    def run(self, mu: np.ndarray, psub_pa: float) -> VoicingOutcome:
        from ..solid import cell_fields
        from ..voicing.run import VoicingModel, run_voicing

        mu = np.asarray(mu, dtype=float)
        model = VoicingModel(self.disc, cell_fields(self.mesh, self.settings.solid, mu), self.settings)
        key = mu.tobytes()
        if key not in self._static:
            self._static = {key: model.static_state()}  # keep only the current field
        steps = step_counter(self.progress, f"voicing run {self.runs + 1} ({psub_pa:.1f} Pa)", self.settings.n_steps)
        res = run_voicing(model, psub=psub_pa * PA, u0=self._static[key], progress=steps)
        self.runs += 1
        i0 = res.t.size // 2
        mid = model.planes.nearest(0.5 * (model.planes.z[0] + model.planes.z[-1]))
        return VoicingOutcome(
            psub_pa=psub_pa,
            p_rms_pa=res.summary["p_rms_pa"],
            viscous_dissipation=res.viscous_dissipation,
            strain_energy_rate=res.strain_energy_rate,
            summary=res.summary,
            u_static=res.u0,
            q_mid_latter=res.q[i0:, mid].copy(),
            flow_latter=res.flow[i0:].copy(),
        )


# ------------------------------------------------------------- parallel voicing runs
_POOL_EVALUATOR: VoicingEvaluator | None = None


def _exit_with_parent(ppid: int) -> None:
    """End this worker if its parent (the tissue loop) is gone, e.g. killed: a pool
    worker would otherwise wait on its queue for ever."""
    import threading

    def watch():
        while os.getppid() == ppid:
            time.sleep(2.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def threads_per_worker(workers: int) -> int:
    """numba threads for each of ``workers`` processes sharing the machine's cores."""
    return max(1, (os.cpu_count() or 1) // workers)


def worker_setup(threads: int, ppid: int | None = None) -> None:
    """Start of a voicing worker process: its numba threads, float64 JAX, and an exit
    when the parent ``ppid`` is gone."""
    import numba

    if ppid is not None:
        _exit_with_parent(ppid)
    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    enable_x64()


def _pool_init(cfg_toml: str, threads: int, ppid: int | None = None) -> None:
    """Worker initializer of :class:`VoicingPool`: one evaluator (mesh, discretization,
    static-state cache) per worker process, kept for all its runs."""
    import tomllib

    global _POOL_EVALUATOR
    worker_setup(threads, ppid)
    _POOL_EVALUATOR = VoicingEvaluator(config_from_dict(tomllib.loads(cfg_toml)))


@dataclass(frozen=True)
class RunFailure:
    """A voicing run that stopped early (inverted element, Newton divergence): the
    p_sub it ran at (Pa) and why. Returned rather than raised by the evaluators that
    compensation uses, so that it crosses process boundaries as plain data."""

    psub_pa: float
    message: str

    def __str__(self) -> str:
        return self.message


def _run_or_failure(ev: VoicingEvaluator, mu: np.ndarray, psub_pa: float) -> VoicingOutcome | RunFailure:
    from ..voicing.run import VoicingFailed

    try:
        return ev.run(mu, psub_pa)
    except VoicingFailed as exc:
        return RunFailure(float(psub_pa), str(exc))


def _prms_and_result(o: VoicingOutcome | RunFailure) -> tuple[float, object]:
    """(p_rms_pa, outcome) for compensation; p_rms = NaN for a failed run."""
    return (float("nan"), o) if isinstance(o, RunFailure) else (o.p_rms_pa, o)


def _pool_run(mu: np.ndarray, psub_pa: float) -> VoicingOutcome | RunFailure:
    return _run_or_failure(_POOL_EVALUATOR, mu, psub_pa)


class VoicingPool:
    """Worker processes that each hold a :class:`VoicingEvaluator` for ``cfg`` and run
    voicing jobs side by side (the cores are shared out among the workers' threads).
    Use as a context manager."""

    def __init__(self, cfg: Config, workers: int):
        self.workers = int(workers)
        threads = threads_per_worker(self.workers)
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=mp.get_context("spawn"),
            initializer=_pool_init,
            initargs=(to_toml(cfg), threads, os.getpid()),
        )

    def run_many(self, jobs: list[tuple[np.ndarray, float]]) -> list[VoicingOutcome | RunFailure]:
        """The runs' outcomes, in order; a run that failed gives a :class:`RunFailure`."""
        futs = [self._pool.submit(_pool_run, np.asarray(mu, dtype=float), float(p)) for mu, p in jobs]
        return [f.result() for f in futs]

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def run_parallel(cfg: Config, jobs: list[tuple[np.ndarray, float]], workers: int | None = None) -> list[VoicingOutcome]:
    """Independent voicing runs on the machine's cores (a :class:`VoicingPool` for
    this batch; in this process if one worker suffices)."""
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    if workers <= 1 or len(jobs) == 1:
        ev = VoicingEvaluator(cfg)
        return [ev.run(mu, p) for mu, p in jobs]
    with VoicingPool(cfg, workers) as pool:
        out = pool.run_many(jobs)
    failed = [o for o in out if isinstance(o, RunFailure)]
    if failed:
        raise RunFailedError(
            "; ".join(f"voicing run at p_sub = {f.psub_pa:.6g} Pa failed: {f.message}" for f in failed)
        )
    return out
