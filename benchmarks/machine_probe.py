"""How fast this machine is right now: one call of the paper fold's element force
(ms, the median of 5 x 100 calls), element by element as the voicing runs computed it
until they took it in blocks of tets (a fixed workload, so that the figures of every
session compare). On this
project's 2-core machine it reads 0.21-0.25 ms when the machine is fast and 0.3-0.7
ms when it is not, with nothing else running; the other benchmarks print it before
and after their timings, so that a time comes with the state it was taken in:

    python benchmarks/machine_probe.py
"""

from __future__ import annotations

import time

import numpy as np


def element_force_ms() -> float:
    from vfedema import enable_x64
    from vfedema.config import load_config, voicing_settings
    from vfedema.mesh.from_config import mesh_from_config
    from vfedema.solid import Discretization, SolidModel, cell_fields, kernels

    enable_x64()
    cfg = load_config("paper")
    mesh = mesh_from_config(cfg.mesh)
    params = voicing_settings(cfg).solid
    model = SolidModel(Discretization.build(mesh), cell_fields(mesh, params, np.ones(mesh.n_cells)), params)
    x = 1e-3 * np.random.default_rng(0).standard_normal(model.n)
    out = np.zeros(model.n)
    # the element-by-element loop, a fixed workload: the run's own (in blocks of tets since
    # the probe was first used) would change what the probe's figures mean
    d = model.disc
    args = (x, model.edof, d.dN, d.vol, model.lam, model.g, *model.swell, out, kernels.threads())
    kernels.elastic_force_threads(*args)  # compiled, caches warm
    times = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(100):
            kernels.elastic_force_threads(*args)
        times.append((time.perf_counter() - t) / 100 * 1e3)
    return float(np.median(times))


def report(label: str) -> None:
    print(f"machine probe ({label}): element force {element_force_ms():.3f} ms a call, {time.strftime('%H:%M:%S')}")


if __name__ == "__main__":
    report("now")
