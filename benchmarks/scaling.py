"""Cost of a voicing step against the mesh size (issue 18; run by hand, prints a table).

    python benchmarks/scaling.py [--steps N] [--out DIR] [--generate] [MESH.msh ...]

For each mesh (default: the M5 refinement series in ``../shared/reference/meshes/``, 11
to 30 layers; ``--generate`` builds the same levels with ``vfedema mesh m5``, sizes
and layer counts as in the series' names) one ``reference`` voicing run of ``--steps``
steps (default 8,191: the whole paper run, contact included) in its own process, and
from it: ms/step and its split, Newton iterations, the factor's stored entries and
bytes, the process's peak memory. Then the table, a least-squares slope of log(cost)
against log(tets), the issue's targets, and a log-log figure (``DIR/scaling.png``) with
the rows in ``DIR/scaling.json``.

The split times the functions of the step by category, each exclusively (a function
called inside another one counts for itself): ``residual`` (the step residual, one
compiled call: element forces, sparse products, follower pressure and contact forces),
``solve`` (triangular solves), ``factor`` (Jacobian assembly and factorization),
``contact`` (the contact stiffness and low-rank contact update of the solves), ``fluid``
(Bernoulli flow and its nodal pressure), ``damage`` (eqs. 7-8 per step) and ``other``
(the loop's remaining time: Newton bookkeeping, recording, Python). The timers cost
about 1 us per call (a few tens per step).
"""

from __future__ import annotations

import argparse
import functools
import json
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

from vfedema.convergence import SERIES  # the levels of the shared refinement series

SHARED = Path(__file__).resolve().parents[2] / "shared" / "reference" / "meshes"
TARGET_MS_PER_KTET = 0.7
TARGET_SLOPE = 1.15
TARGET_NZ30_RUN_S = 360.0
CATEGORIES = ("residual", "solve", "factor", "contact", "fluid", "damage", "other")


# --- one mesh, in its own process ---------------------------------------------------------
class _Timers:
    """Exclusive wall time per category of the wrapped functions."""

    def __init__(self):
        self.total = dict.fromkeys(CATEGORIES, 0.0)
        self.stack: list[list] = []  # [category, start, time of wrapped callees]

    def wrap(self, owner, name: str, category: str) -> None:
        fn = getattr(owner, name)

        @functools.wraps(fn)
        def timed(*args, **kw):
            self.stack.append([category, time.perf_counter(), 0.0])
            try:
                return fn(*args, **kw)
            finally:
                cat, t0, inner = self.stack.pop()
                dt = time.perf_counter() - t0
                self.total[cat] += dt - inner
                if self.stack:
                    self.stack[-1][2] += dt

        setattr(owner, name, timed)


def run_one(mesh: str, steps: int) -> dict:
    import numpy as np

    import vfedema
    from vfedema.linalg import ldl, reuse
    from vfedema.voicing import model as vmodel
    from vfedema.voicing import run as vrun

    vfedema.enable_x64()
    base_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    timers = _Timers()
    timers.wrap(vmodel.StepResidual, "__call__", "residual")
    timers.wrap(vmodel.ContactCoupling, "stiffness", "contact")
    timers.wrap(reuse.ContactUpdatedLU, "solve", "contact")  # its inner LDL^T solves count as solve
    timers.wrap(ldl.SupernodalLDL, "solve", "solve")
    timers.wrap(reuse.ReusedLU, "factor", "factor")
    timers.wrap(reuse.ContactUpdatedLU, "factor", "factor")
    timers.wrap(vmodel.VoicingModel, "flow", "fluid")
    timers.wrap(vmodel.VoicingModel, "nodal_pressure", "fluid")
    timers.wrap(vmodel.VoicingModel, "damage_rates", "damage")
    factor = {}
    orig_init = ldl.SupernodalLDL.__init__

    def init(self, *a, **kw):
        orig_init(self, *a, **kw)
        factor.update(entries=int(self.vptr[-1]), bytes=int(self.nbytes), n=int(self.shape[0]))

    ldl.SupernodalLDL.__init__ = init

    from vfedema.config import load_config, voicing_settings
    from vfedema.mesh.from_config import mesh_from_config
    from vfedema.solid import Discretization, cell_fields

    cfg = load_config("reference", (f"mesh.source={mesh}", f"time.n_steps={steps}"))
    m = mesh_from_config(cfg.mesh)
    settings = voicing_settings(cfg)
    disc = Discretization.build(m)
    model = vmodel.VoicingModel(disc, cell_fields(m, settings.solid, np.ones(m.n_cells)), settings)
    res = vrun.run_voicing(model)
    s = res.summary
    loop_s = float(s["wall_s"])
    split = {k: v for k, v in timers.total.items() if k != "other"}
    split["other"] = loop_s - sum(split.values())
    return {
        "mesh": Path(mesh).name,
        "tets": int(m.n_cells),
        "nodes": int(m.n_nodes),
        "free_dofs": int(model.n),
        "steps": int(s["steps"]),
        "loop_s": loop_s,
        "ms_per_step": 1e3 * loop_s / int(s["steps"]),
        "ms_per_step_per_ktet": 1e6 * loop_s / int(s["steps"]) / m.n_cells,
        "split_ms_per_step": {k: 1e3 * v / int(s["steps"]) for k, v in split.items()},
        "newton_iters_mean": float(s["newton_iters_mean"]),
        "factorizations": int(s["factorizations"]),
        "factor_entries": factor.get("entries"),
        "factor_mb": factor.get("bytes", 0) / 2**20,
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "peak_mb_before_model": base_mb,
        "f0_hz": s.get("f0_hz"),
        "spl_db": s.get("spl_db"),
    }


# --- the series ---------------------------------------------------------------------------
def _series_meshes(generate: bool, out: Path) -> list[str]:
    if generate:
        paths = []
        for nz, cl in SERIES:
            p = out / f"m5-nz{nz}-cl{cl:g}.msh"
            if not p.exists():
                subprocess.run(
                    ["vfedema", "mesh", "m5", str(p), "--nz", str(nz), "--size-factor", str(cl)],
                    check=True,
                    stdout=subprocess.DEVNULL,
                )
            paths.append(str(p))
        return paths
    if not SHARED.is_dir():
        sys.exit(f"no mesh series at {SHARED}: pass meshes, or --generate")
    found = []
    for p in sorted(SHARED.glob("*.msh")):
        m = re.search(r"NZ(\d+)--CL([\d.e+-]+)\.msh$", p.name)
        if m and any(int(m[1]) == nz and abs(float(m[2]) - cl) < 1e-9 for nz, cl in SERIES):
            found.append(str(p))
    return found


def _slope(rows: list[dict], key: str) -> float:
    import numpy as np

    x = np.log([r["tets"] for r in rows])
    y = np.log([r[key] for r in rows])
    return float(np.polyfit(x, y, 1)[0]) if len(rows) > 1 else float("nan")


def _figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    tets = np.array([r["tets"] for r in rows])
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.loglog(tets, [r["ms_per_step"] for r in rows], "o-", color="k", label="whole step")
    for cat in ("residual", "solve", "contact", "other"):
        ax.loglog(tets, [max(r["split_ms_per_step"][cat], 1e-3) for r in rows], ".--", label=cat)
    ax.loglog(tets, TARGET_MS_PER_KTET * tets / 1e3, ":", color="r", label="target 0.7 ms per 1,000 tets")
    ax.set_xlabel("tetrahedra")
    ax.set_ylabel("wall time per voicing step (ms)")
    ax.set_title(f"voicing step cost, slope {_slope(rows, 'ms_per_step'):.2f}")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("meshes", nargs="*")
    ap.add_argument("--steps", type=int, default=8191)
    ap.add_argument("--out", default="runs/scaling")
    ap.add_argument("--generate", action="store_true")
    ap.add_argument("--one", help=argparse.SUPPRESS)  # internal: one mesh, JSON to stdout
    args = ap.parse_args()
    if args.one:
        print(json.dumps(run_one(args.one, args.steps)))
        return
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meshes = args.meshes or _series_meshes(args.generate, out)
    rows = []
    for mesh in meshes:
        proc = subprocess.run(
            [sys.executable, __file__, "--one", mesh, "--steps", str(args.steps)], capture_output=True, text=True
        )
        if proc.returncode != 0:
            print(f"{Path(mesh).name}: failed\n{proc.stderr[-2000:]}", flush=True)
            continue
        row = json.loads(proc.stdout.strip().splitlines()[-1])
        rows.append(row)
        sp = row["split_ms_per_step"]
        print(
            f"{row['tets']:7d} tets {row['free_dofs']:6d} dofs  {row['ms_per_step']:7.2f} ms/step "
            f"({row['ms_per_step_per_ktet']:.3f} per 1,000 tets)  Newton {row['newton_iters_mean']:.2f}  "
            f"factor {row['factor_entries'] / 1e6:.2f} M entries  peak {row['peak_mb']:.0f} MB  | "
            + " ".join(f"{k} {sp[k]:.2f}" for k in CATEGORIES),
            flush=True,
        )
    if not rows:
        return
    rows.sort(key=lambda r: r["tets"])
    (out / "scaling.json").write_text(json.dumps(rows, indent=1))
    _figure(rows, out / "scaling.png")
    slope = _slope(rows, "ms_per_step")
    worst = max(r["ms_per_step_per_ktet"] for r in rows)
    print(f"\nslope of ms/step against tets: {slope:.3f}  (target <= {TARGET_SLOPE})")
    print(f"slope of peak memory growth against tets: {_slope(rows, 'peak_mb'):.3f}")
    print(
        f"worst ms/step per 1,000 tets: {worst:.3f}  (target <= {TARGET_MS_PER_KTET}): ratio {TARGET_MS_PER_KTET / worst:.2f}"
    )
    big = rows[-1]
    full = big["ms_per_step"] * 8191 / 1e3
    print(
        f"largest mesh ({big['tets']} tets): 8,191-step run {full:.0f} s of time stepping  "
        f"(target {TARGET_NZ30_RUN_S:.0f} s on NZ30: ratio {TARGET_NZ30_RUN_S / full:.2f})"
    )
    print(f"table {out / 'scaling.json'}, figure {out / 'scaling.png'}")


if __name__ == "__main__":
    main()
