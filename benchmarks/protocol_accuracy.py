"""Issue 14: how far the voicing protocols of a tissue run are from the long-time mean,
at states of a tissue run (run by hand; prints a table):

    python benchmarks/protocol_accuracy.py TISSUE_H5 [--steps 0,2,6] [--preset paper] [--long 16384]

For each tissue step k of ``TISSUE_H5`` (its swelling and compensated p_sub), three
voicing runs:

- **paper**: the paper's protocol (from rest, 0.4096 s, latter half);
- **series**: the tissue run's own (the preset's defaults: warm from step k-1's end,
  whole periods once settled; step 0 from rest);
- **long**: warm from step k-1's end (rest for step 0), ``--long`` steps (0.82 s by
  default), averaged over their latter half (64 cycles after 64 cycles), the
  reference.

Printed against the long run: per-cell damage (relative L2, plain and weighted by the
cell volumes) of both measures, SPL (dB), mean flow, F0, closed quotient, and each
run's steps and wall time. The per-cell damage of the swollen paper fold is not
periodic (the cells under the contact ring, some states beat), so even the long run
holds the noise of its 64 cycles; the series run's own noise, the change of its mean
damage between its window's halves, is printed below each table.
"""

from __future__ import annotations

import argparse
import time


def main() -> None:
    from vfedema import enable_x64
    from vfedema.config import load_config
    from vfedema.io import TissueStore
    from vfedema.tissue.evaluator import VoicingEvaluator
    from vfedema.voicing.cycles import relative_change

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tissue_h5")
    ap.add_argument("--steps", default="0,2,6")
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--long", type=int, default=16384)
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args()
    enable_x64()
    store = TissueStore(a.tissue_h5)
    evs = {
        "paper": VoicingEvaluator(load_config(a.preset, ["voicing.start=rest", "voicing.average=latter-half", *a.set])),
        "series": VoicingEvaluator(load_config(a.preset, list(a.set))),
        "long": VoicingEvaluator(
            load_config(a.preset, ["voicing.average=latter-half", f"time.n_steps={a.long}", *a.set])
        ),
    }
    vol = evs["long"].volumes
    for k in (int(x) for x in a.steps.split(",")):
        st = store.read_step(k)
        start = store.read_step(k - 1).end if k > 0 else None
        out, wall = {}, {}
        for name, ev in evs.items():
            t0 = time.perf_counter()
            out[name] = ev.run(st.mu, st.psub_pa, start)
            wall[name] = time.perf_counter() - t0
        ref = out["long"]
        print(f"\nstep {k}: t = {st.t_h:.4g} h, p_sub = {st.psub_pa:.2f} Pa, max dmu = {st.mu.max() - 1:.4f}")
        print(
            f"{'':8s}{'steps':>7s}{'wall s':>8s}{'vd L2':>8s}{'vd vol':>8s}{'ser L2':>8s}{'ser vol':>8s}"
            f"{'dSPL dB':>9s}{'flow':>9s}{'F0':>9s}{'dCQ':>8s}"
        )
        for name, o in out.items():
            s, r = o.summary, ref.summary
            print(
                f"{name:8s}{s['steps']:7d}{wall[name]:8.1f}"
                f"{100 * relative_change(o.viscous_dissipation, ref.viscous_dissipation):7.2f}%"
                f"{100 * relative_change(o.viscous_dissipation, ref.viscous_dissipation, vol):7.2f}%"
                f"{100 * relative_change(o.strain_energy_rate, ref.strain_energy_rate):7.2f}%"
                f"{100 * relative_change(o.strain_energy_rate, ref.strain_energy_rate, vol):7.2f}%"
                f"{s['spl_db'] - r['spl_db']:+9.4f}"
                f"{100 * (s['mean_flow_cm3s'] / r['mean_flow_cm3s'] - 1):+8.3f}%"
                f"{100 * (s['f0_hz'] / r['f0_hz'] - 1):+8.3f}%"
                f"{s['closed_quotient'] - r['closed_quotient']:+8.4f}"
            )
        halves = out["series"].summary["protocol"].get("damage_halves_change")
        if halves is not None:
            print(f"series run's damage halves change (volume-weighted): {100 * halves:.2f}%")


if __name__ == "__main__":
    main()
