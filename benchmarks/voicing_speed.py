"""Speed of one full voicing run (run by hand; prints figures and ratios).

    python benchmarks/voicing_speed.py [--config paper] [--steps N] [--profile] [--set k=v ...]

Runs the ``paper`` case (8,191 steps on the 9,675-tet paper mesh) and prints wall
time, s/step, Newton iterations, factorizations and peak memory, against issue 30's
targets (the time-stepping loop <= 10 s, memory <= 1 GB) and the reference code
(1.47 s/step on this machine), with the machine probe (``machine_probe.py``) before and
after. With ``--profile`` it prints where the time goes (cProfile, top functions).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import resource
import time

import vfedema
from vfedema.api import run_voicing_case

REFERENCE_S_PER_STEP = 1.47
TARGET_RUN_S = 10.0  # issue 30: the paper run's 8,191 steps
TARGET_MB = 1024.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="paper")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args()
    from machine_probe import report  # benchmarks/, on the path of a script run from there

    vfedema.enable_x64()
    report("before")
    t0 = time.perf_counter()
    prof = cProfile.Profile() if args.profile else None
    if prof:
        prof.enable()
    res = run_voicing_case(args.config, None, overrides=tuple(args.set), n_steps=args.steps)
    if prof:
        prof.disable()
    wall = time.perf_counter() - t0
    s = res.summary
    steps = s["steps"]
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"config {args.config}  mesh {s['mesh_tets']} tets  steps {steps}")
    print(f"wall (incl. mesh, static state, JIT)  {wall:8.1f} s")
    print(f"time-stepping loop                    {s['wall_s']:8.1f} s   ({s['s_per_step'] * 1e3:.2f} ms/step)")
    print(f"Newton iterations/step (mean, max)    {s['newton_iters_mean']:8.2f}   {s['newton_iters_max']}")
    print(f"factorizations                        {s['factorizations']:8d}")
    print(f"peak memory                           {peak_mb:8.0f} MB   target {TARGET_MB:.0f} MB")
    full = s["s_per_step"] * 8191
    print(
        f"projected 8,191-step run              {full:8.1f} s   target {TARGET_RUN_S:.0f} s: ratio {TARGET_RUN_S / full:.2f}"
    )
    print(f"speed-up vs reference code            {REFERENCE_S_PER_STEP / s['s_per_step']:8.1f}x  (1.47 s/step)")
    print(
        f"F0 {s.get('f0_hz', float('nan')):.2f} Hz   SPL {s.get('spl_db', float('nan')):.2f} dB   "
        f"mean flow {s.get('mean_flow_cm3s', float('nan')):.1f} cm^3/s"
    )
    report("after")
    if prof:
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)


if __name__ == "__main__":
    main()
