"""Issue 14: how steady the growth-rate analysis's finite differences are; run by hand:

    python benchmarks/fd_steadiness.py paper [--out DIR] [--sizes 0.005,0.01,0.02]
                                             [--differences forward,central]

Runs the growth-rate analysis (eqs. 13-17) of the preset with each difference and each
size of the a-priori swelling (``growth.cover_volume_increase``: 0.5%, 1%, 2% of the
cover volume by default) and prints, per damage measure, D (erg cm^-3 s^-1), its two
terms (swelling, compensation), dp_sub/dmu . d (Pa), and the split of D over the cells
the collision reaches (D_contact) and the rest of the fold (D_interior), each with its
spread over the sizes, (max - min) / mean. Target (issue 14): <= 3%.

An analysis already in ``--out`` (its ``growth_rate.json``) is read, not re-run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

TERMS = (
    ("D", "D"),
    ("d_ddbar_dmu_d", "swelling term"),
    ("d_ddbar_dpsub_dpsub_dmu", "compensation term"),
    ("dpsub_dmu_d_pa", "dp_sub/dmu . d (Pa)"),
    ("D_contact", "D over the contact cells"),
    ("D_interior", "D over the rest"),
)


def analysis(preset: str, d: Path, difference: str, size: float) -> dict:
    f = d / "growth_rate.json"
    if not f.exists():
        from vfedema.tissue.growth import growth_rate_case

        sets = [f"growth.difference={difference}", f"growth.cover_volume_increase={size}"]
        growth_rate_case(preset, d, overrides=sets)
    return json.loads(f.read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("preset")
    ap.add_argument("--out", type=Path, default=Path("runs/bench-fd"))
    ap.add_argument("--sizes", default="0.005,0.01,0.02")
    ap.add_argument("--differences", default="forward,central")
    a = ap.parse_args()
    sizes = [float(s) for s in a.sizes.split(",")]
    for diff in a.differences.split(","):
        reps = [analysis(a.preset, a.out / f"{a.preset}-{diff}-{s:g}", diff, s) for s in sizes]
        walls = ", ".join(f"{r['wall_s']:.0f}" for r in reps)
        print(f"\n{diff} differences; sizes {', '.join(f'{100 * s:g}%' for s in sizes)}; wall {walls} s")
        for m in reps[0]["measures"]:
            print(f"  {m}")
            for key, label in TERMS:
                vals = np.array([r["measures"][m].get(key, np.nan) for r in reps], dtype=float)
                spread = np.ptp(vals) / abs(np.mean(vals)) if np.all(np.isfinite(vals)) else np.nan
                print(f"    {label:28s}" + "".join(f"{v:12.5g}" for v in vals) + f"   spread {100 * spread:5.1f}%")
            cells = reps[0]["measures"][m].get("contact_cells")
            print(f"    contact cells (base run): {cells}")


if __name__ == "__main__":
    main()
