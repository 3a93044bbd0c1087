"""Tissue-time error: a tissue case with the Euler rule at several dmu_max and with the
adaptive integrator at several tol, run by hand on an idle machine:

    python benchmarks/tissue_integrators.py paper-vd-fast --t 0.15,0.16 [--out DIR]
        [--euler 0.05,0.025,0.0125] [--adaptive 2e-4,1e-4] [--set k=v ...]

Each run is ``vfedema tissue CASE --set tissue.dmu_max=V`` (or ``--set
tissue.integrator=adaptive --set tissue.tol=V``) in ``DIR/<kind>-<V>/``; a run already
there (with its ``bench_wall.json``) is read, not rerun, so the runs can be made one at
a time. Prints per run: tissue steps, voicing runs, wall time, and at each time the
headline measures (p_sub increase, peak cell, top-1% mean, mean, cover and body means,
volume above 5%); then the Euler levels' observed order and extrapolated value of each
(:func:`vfedema.convergence.fit_power_law`) and each run's distance from it. Target
(``paper-vd-fast`` to 0.16 h): the adaptive run at its default tol within 1 point of
the extrapolated p_sub increase and 2% of the means and the volume above 5%, in no more
wall time than Euler at dmu_max 0.025. The machine's speed (``machine_probe.py``) is
printed before and after.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

MEASURES = (
    "psub_increase_pct",
    "peak_dmu_pct",
    "top1_mean_dmu_pct",
    "mean_dmu_pct",
    "mean_dmu_cover_pct",
    "mean_dmu_body_pct",
    "volume_above_5_pct",
)


def _run(case: str, out: Path, sets: list[str]) -> float:
    wall = out / "bench_wall.json"
    if wall.exists():
        return json.loads(wall.read_text())["wall_s"]
    cmd = [sys.executable, "-m", "vfedema.cli", "tissue", case, "--out", str(out), "--no-progress"]
    cmd += [x for s in sets for x in ("--set", s)]
    if (out / "tissue.h5").exists():
        cmd.append("--resume")
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    wall_s = time.perf_counter() - t0
    wall.write_text(json.dumps({"wall_s": wall_s}))
    return wall_s


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("--out", type=Path, default=Path("runs/bench-integrators"))
    ap.add_argument("--t", default="0.16", help="tissue times (h), comma separated")
    ap.add_argument("--euler", default="0.05,0.025,0.0125")
    ap.add_argument("--adaptive", default="2e-4,1e-4")
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).parent))
    import numpy as np
    from machine_probe import report

    from vfedema.convergence import fit_power_law
    from vfedema.io import TissueStore
    from vfedema.tissue.statistics import statistics_at

    times = [float(t) for t in a.t.split(",")]
    runs = [("euler", float(v), [f"tissue.dmu_max={v}"]) for v in a.euler.split(",") if v]
    runs += [("adaptive", float(v), ["tissue.integrator=adaptive", f"tissue.tol={v}"]) for v in a.adaptive.split(",")]
    report("before")
    rows = []
    for kind, v, sets in runs:
        d_out = a.out / f"{kind}-{v:g}"
        wall = _run(a.case, d_out, [*a.set, *sets])
        d = TissueStore(d_out / "tissue.h5").read_all()
        row = {"kind": kind, "level": v, "steps": len(d["t_h"]) - 1, "runs": int(np.sum(d["runs"])), "wall_s": wall}
        for t in times:
            s = statistics_at(d, t) or {}
            row.update({f"{m}@{t:g}": s.get(m) for m in MEASURES})
            row[f"peak_region@{t:g}"] = s.get("peak_region")
        rows.append(row)
        print(f"{kind} {v:g}: {row['steps']} steps, {row['runs']} voicing runs, {wall:.0f} s", flush=True)
    report("after")
    euler = sorted((r for r in rows if r["kind"] == "euler"), key=lambda r: -r["level"])
    for t in times:
        print(f"\nat {t:g} h")
        head = ["run", *MEASURES, "peak region"]
        print(" | ".join(head))
        for r in rows:
            vals = [f"{r[f'{m}@{t:g}']:.3f}" if r[f"{m}@{t:g}"] is not None else "-" for m in MEASURES]
            print(" | ".join([f"{r['kind']} {r['level']:g}", *vals, str(r[f"peak_region@{t:g}"])]))
        ext = {}
        for m in MEASURES:
            pts = [(r["level"], r[f"{m}@{t:g}"]) for r in euler if r[f"{m}@{t:g}"] is not None]
            fit = fit_power_law(*zip(*pts)) if len(pts) >= 3 else None
            ext[m] = fit[1] if fit else None
            note = f"order {fit[0]:.2f}, extrapolated {fit[1]:.3f}" if fit else "no order (not monotone or < 3 levels)"
            print(f"  {m}: {note}")
        for r in rows:
            diffs = []
            for m in MEASURES:
                v, e = r[f"{m}@{t:g}"], ext[m]
                if v is None or e is None:
                    diffs.append("-")
                elif m == "psub_increase_pct":
                    diffs.append(f"{v - e:+.2f} pt")
                else:
                    diffs.append(f"{100 * (v / e - 1):+.1f}%")
            print(f"  {r['kind']} {r['level']:g} against the extrapolation: " + ", ".join(diffs))


if __name__ == "__main__":
    main()
