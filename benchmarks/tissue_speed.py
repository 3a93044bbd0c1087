"""Wall time of a tissue run (run by hand; prints figures and ratios).

    python benchmarks/tissue_speed.py [PRESET] [--out DIR] [--at T_H] [--set k=v ...]

Runs (or resumes) ``vfedema tissue PRESET`` and prints the wall time, tissue steps,
voicing runs per step and the swelling/compensation results at the end and at tissue
time ``--at`` (default 0.15 h, where the paper reports its fast case), against the
targets (``paper-vd-fast`` to 0.16 h in <= 45 s, issue 30; ``reference-vd-fast`` in
<= 15 min), with the machine probe (``machine_probe.py``) before and after.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import vfedema
from vfedema.api import tissue_case
from vfedema.cli import Bars
from vfedema.io import TissueStore, tissue_file
from vfedema.tissue.compensation import CompensationError
from vfedema.tissue.statistics import statistics_at, swelling_statistics

TARGET_S = {"paper-vd-fast": 45.0, "reference-vd-fast": 15 * 60.0}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("preset", nargs="?", default="paper-vd-fast")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--at", type=float, default=0.15, help="tissue time (h) to report the results at")
    ap.add_argument("--set", action="append", default=[])
    args = ap.parse_args()
    from machine_probe import report  # benchmarks/, on the path of a script run from there

    vfedema.enable_x64()
    out = args.out or Path("runs") / f"bench-{args.preset}"
    report("before")
    t0 = time.perf_counter()
    stopped = ""
    try:
        with Bars() as bars:
            tissue_case(args.preset, out, overrides=tuple(args.set), resume=True, progress=bars)
    except CompensationError as exc:  # the steps so far are kept; report them
        stopped = str(exc)
    wall = time.perf_counter() - t0
    report("after")
    d = TissueStore(tissue_file(out)).read_all()
    if stopped:
        print(f"STOPPED before the final time: {stopped[:400]}")
    s = swelling_statistics(d)
    print(
        f"case {args.preset}: {len(d['t_h'])} tissue steps to {d['t_h'][-1]:.4f} h, "
        f"{int(np.sum(d['runs']))} voicing runs ({np.mean(d['runs'][1:]) if len(d['runs']) > 1 else 0:.1f}/step)"
    )
    print(f"wall (this call; resumed work is not counted) {wall:.0f} s")
    if args.preset in TARGET_S:
        print(f"target {TARGET_S[args.preset]:.0f} s: ratio {TARGET_S[args.preset] / max(wall, 1e-9):.2f}")
    print(
        f"p_sub {d['psub_pa'][0]:.1f} -> {d['psub_pa'][-1]:.1f} Pa ({100 * (d['psub_pa'][-1] / d['psub_pa'][0] - 1):+.1f}%)"
    )
    print(
        f"peak local dmu {100 * (d['mu'][-1].max() - 1):.1f}%, mean dmu cover {100 * s['cover'][-1]:.2f}%, "
        f"body {100 * s['body'][-1]:.2f}%, volume fraction > 5%: {100 * s['above_5'][-1]:.1f}%"
    )
    at = statistics_at(d, args.at)
    if at is None:
        print(f"did not reach {args.at} h")
    else:
        print(
            f"at {args.at} h: p_sub {at['psub_increase_pct']:+.1f}%, peak dmu {at['peak_dmu_pct']:.1f}%, mean dmu "
            f"{at['mean_dmu_pct']:.2f}% (cover {at['mean_dmu_cover_pct']:.2f}%, body {at['mean_dmu_body_pct']:.2f}%), "
            f"volume > 5%: {at['volume_above_5_pct']:.1f}%  (paper, fast VD case: +25%, 20%, 2% / 2%, 10%)"
        )


if __name__ == "__main__":
    main()
