"""Solver settings against each other on the warm voicing runs of a stored tissue run,
interleaved (the machine's speed drifts by up to 1.7x within minutes, so variants run
one after another at each step, not one after the other over all steps); run by hand:

    python benchmarks/solver_ab.py runs/vd-fast/tissue.h5 --steps 2,4,6 \
        --variant "" --variant "solver.predict_ratio=0" --variant "solver.abs_tol=0.01"

Each variant is a comma-separated list of ``--set`` overrides of the stored run's
configuration ("" is the stored configuration with this version's defaults for keys
it does not hold). Every run restarts tissue step k at its stored swelling, p_sub and
warm start (the end of step k - 1), as the tissue run did. Prints per run: steps, wall
time (s), Newton iterations per step, ms per step, factorizations / kept factors
taken, and p_rms (Pa) and the volume-mean viscous dissipation (erg cm^-3 s^-1), so
that results as well as times can be compared; then each variant's totals, with the
machine's speed (``machine_probe.py``) before and after.
"""

from __future__ import annotations

import argparse

from vfedema import enable_x64
from vfedema.config import apply_overrides, config_from_toml, voicing_settings
from vfedema.io import TissueStore
from vfedema.mesh.from_config import mesh_from_config
from vfedema.tissue.evaluator import VoicingEvaluator


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store", help="a tissue run's tissue.h5")
    ap.add_argument("--steps", default="2,4,6", help="tissue steps to rerun (>= 1)")
    ap.add_argument("--variant", action="append", default=None, help="comma-separated k=v overrides")
    a = ap.parse_args()
    enable_x64()
    store = TissueStore(a.store)
    stored = config_from_toml(store.attrs()["config"], a.store)
    steps = [int(k) for k in a.steps.split(",")]
    variants = a.variant or [""]
    evs = {}
    for v in variants:
        sets = [o for o in v.split(",") if o]
        cfg = apply_overrides(stored, sets)
        evs[v] = VoicingEvaluator(voicing_settings(cfg, series=True), mesh_from_config(cfg.mesh), swelling=cfg.swelling)
    first, before = store.read_step(steps[0]), store.read_step(steps[0] - 1)
    for ev in evs.values():  # compiles and warms the caches outside the timings
        ev.run(first.mu, first.psub_pa, before.end)
    from machine_probe import report  # benchmarks/, on the path of a script run from there

    report("before")
    totals = {v: [0.0, 0, 0.0] for v in variants}
    for k in steps:
        rec, prev = store.read_step(k), store.read_step(k - 1)
        for v, ev in evs.items():
            s = ev.run(rec.mu, rec.psub_pa, prev.end).summary
            totals[v][0] += s["wall_s"]
            totals[v][1] += s["steps"]
            totals[v][2] += s["newton_iters_mean"] * s["steps"]
            print(
                f"step {k} {v or 'stored':36s} steps {s['steps']} wall {s['wall_s']:.2f} s "
                f"its/step {s['newton_iters_mean']:.3f} ms/step {s['wall_s'] / s['steps'] * 1e3:.3f} "
                f"factors {s['factorizations']}/{s['factor_reuses']} p_rms {s['p_rms_pa']:.7g} Pa "
                f"vd {s['vd_volume_mean']:.7g}",
                flush=True,
            )
    for v, (wall, n, its) in totals.items():
        print(
            f"TOTAL {v or 'stored':36s} wall {wall:.2f} s, {n} steps, its/step {its / n:.3f}, ms/step {wall / n * 1e3:.3f}"
        )
    report("after")


if __name__ == "__main__":
    main()
