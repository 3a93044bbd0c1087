"""What each part of a voicing step costs where the step runs it (run by hand):

    python benchmarks/step_parts.py [--config paper] [--steps 3000] [--calls 200]

Runs the case for ``--steps`` steps from rest to reach a state of its motion, then
times each compiled part of a Newton iteration at that state, every call preceded by a
triangular solve with the step's factor, so that each part finds the caches as the step
leaves them (the factor's 4.5 MB and the element data's 2 MB do not fit the 2 MB of L2;
timed alone and repeated, a part runs up to 1.5x faster). Prints microseconds per call
(the mean of ``--calls`` calls, three rounds) of: the step residual at its first point
and at a later one (:func:`vfedema.voicing.step_kernel.residual_into`), the elastic
force in blocks of tets (the run's) and element by element (the machine probe's), the
linear part's products (C v + M a + K_epi x at the first point, K_lin dx later), the
follower pressure, the damage rates, and the solve with its contact update, with the
machine probe (``machine_probe.py``) before and after.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from vfedema import enable_x64
from vfedema.config import load_config, voicing_settings
from vfedema.linalg.spmv import _block_matvec_add, _block_matvec_sum_add
from vfedema.mesh.from_config import mesh_from_config, swelling_from_config
from vfedema.solid import Discretization, cell_fields, kernels
from vfedema.voicing.run import VoicingModel, _StepLoad, run_voicing
from vfedema.voicing.step_kernel import residual_into


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="paper")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--calls", type=int, default=200)
    a = ap.parse_args()
    from machine_probe import report  # benchmarks/, on the path of a script run from there

    enable_x64()
    cfg = load_config(a.config)
    mesh = mesh_from_config(cfg.mesh)
    settings = voicing_settings(cfg)
    model = VoicingModel(
        Discretization.build(mesh),
        cell_fields(mesh, settings.solid, swelling_from_config(cfg.swelling, mesh)),
        settings,
    )
    state = run_voicing(model, n_steps=a.steps).final_state
    load = _StepLoad()
    load.p = model.nodal_pressure(model.flow(state.u, settings.psub))
    lin = model.linear_solver(settings.newmark, load)
    lin.factor(state.u)
    R = model.step_residual(state, load.p)
    x = state.u.copy()
    r = R(x)
    later = x + 1e-7
    lin_args, _, solid_args, _, pressure_args, _ = R._bound
    bptr, bind, K_lin, C, m, sptr, sind, K_epi = lin_args
    s, d = model.solid, model.disc
    out = np.zeros_like(x)
    vd, ser = np.zeros(mesh.n_cells), np.zeros(mesh.n_cells)
    nt = kernels.threads()
    old = (x, s.edof, d.dN, d.vol, s.lam, s.g, *s.swell, out, nt)
    parts = {
        "residual, first point": lambda: residual_into(x, True, x, out.copy(), *R._bound, nt, out),
        "residual, later point": lambda: residual_into(later, False, R._x, R._lin.copy(), *R._bound, nt, out),
        "elastic force, blocks": lambda: kernels.elastic_force_blocks(x, *s.blocks, out, nt),
        "elastic force, element by element": lambda: kernels.elastic_force_threads(*old),
        "C v + M a + K_epi x": lambda: _block_matvec_sum_add(bptr, bind, C, x, m, x, sptr, sind, K_epi, x, out, nt),
        "K_lin dx": lambda: _block_matvec_add(bptr, bind, K_lin, x, out, nt),
        "follower pressure": lambda: kernels.pressure_force(x, *pressure_args, out),
        "damage rates": lambda: model.damage_rates(x, state.v, vd, ser),
        "solve with contact update": lambda: lin.solve(-r, x),
    }
    for f in parts.values():
        f()
    report("before")
    print(f"{a.config}: state at step {a.steps}, {mesh.n_cells} tets, {x.size} free dofs, {nt} threads")
    for k in range(3):
        took = dict.fromkeys(parts, 0.0)
        for _ in range(a.calls):
            for name, f in parts.items():
                lin.solve(-r, x)  # the caches as a step leaves them
                t = time.perf_counter()
                f()
                took[name] += time.perf_counter() - t
        print(f"round {k + 1}: " + ", ".join(f"{n} {v / a.calls * 1e6:.0f} us" for n, v in took.items()))
    report("after")


if __name__ == "__main__":
    main()
