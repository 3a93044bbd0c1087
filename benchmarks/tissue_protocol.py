"""Issue 14: the voicing protocol of tissue runs and growth-rate analyses, the paper's
(from rest, 0.4096 s, latter half) against warm starts and whole settled periods; run
by hand on an idle machine:

    python benchmarks/tissue_protocol.py tissue paper-vd-fast [--out DIR] [--only new|paper] [--set k=v ...]
    python benchmarks/tissue_protocol.py growth paper         [--out DIR] [--only new|paper] [--set k=v ...]

- tissue: the preset's tissue run with each protocol (``--set voicing.start=rest
  --set voicing.average=latter-half`` for the paper's, the preset's own settings for
  the other); prints each run's wall time, voicing runs per tissue step, the mean wall
  time of a voicing run and of its steps, and the end values (p_sub increase, peak and
  mean swelling, volume above 5%) with their differences. Targets: paper-vd-fast to
  0.16 h <= 4 min, paper-vd-slow to 10 h <= 6 min, a voicing run <= 8 s, <= 1.5 runs
  per tissue step; end values within 1 point (peak, p_sub) and 2% (means).
- growth: the growth-rate analysis with each protocol; wall time, D, K_fast.

A run already in ``--out`` (with its ``bench_wall.json``) is read, not re-run,
so the two protocols can be run one at a time (``--only``). The machine's speed
(``machine_probe.py``) is printed before and after.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

PAPER = ("voicing.start=rest", "voicing.average=latter-half")
PROTOCOLS = {"paper": PAPER, "new": ()}
TARGETS = {"paper-vd-fast": 4 * 60.0, "paper-vd-slow": 6 * 60.0}


def _tissue_numbers(path: Path, wall_s: float) -> dict:
    from vfedema.io import TissueStore
    from vfedema.tissue.statistics import statistics_at

    d = TissueStore(path).read_all()
    t_end = float(d["t_h"][-1])
    s = statistics_at(d, t_end)
    runs = np.asarray(d["runs"])[1:]
    run_walls = [x.get("wall_s", np.nan) for x in d["summary"]]
    # every run of every step: the compensation's trial runs too (those stopped early
    # included), where the step records them, else the accepted run alone
    all_walls = [w for x in d["summary"] for w in x.get("compensation_run_walls_s") or [x.get("wall_s", np.nan)]]
    stopped = sum(int(x.get("compensation_runs_stopped_early", 0)) for x in d["summary"])
    steps = [x.get("steps", np.nan) for x in d["summary"]]
    iters = [x.get("newton_iters_mean", np.nan) for x in d["summary"]]
    return {
        "wall_s": wall_s,
        "t_end_h": t_end,
        "tissue_steps": int(runs.size),
        "runs_per_step": float(runs.mean()) if runs.size else float("nan"),
        "voicing_run_wall_s (accepted runs)": float(np.nanmean(run_walls)),
        "voicing_run_wall_s (accepted warm runs, steps >= 1)": float(np.nanmean(run_walls[1:])),
        "voicing_run_wall_s (all runs)": float(np.nanmean(all_walls)),
        "voicing_runs_stopped_early": stopped,
        "voicing_steps_per_run": float(np.nanmean(steps)),
        "newton_iters_per_step": float(np.nanmean(iters)),
        **{k: v for k, v in s.items() if k not in ("t_h",)},
    }


def _timed(d: Path, run) -> float:
    """Wall time (s) of ``run()`` writing into ``d``, run once: later calls read it back
    from ``d/bench_wall.json``."""
    wall_file = d / "bench_wall.json"
    if not wall_file.exists():
        t0 = time.perf_counter()
        run()
        d.mkdir(parents=True, exist_ok=True)
        wall_file.write_text(json.dumps({"wall_s": time.perf_counter() - t0}))
    return json.loads(wall_file.read_text())["wall_s"]


def _protocols(only: str | None, extra: tuple[str, ...] = ()):
    """(name, overrides) of each protocol run, ``extra`` (``--set``) added to each."""
    return [(name, (*sets, *extra)) for name, sets in PROTOCOLS.items() if not only or name == only]


def tissue(preset: str, out: Path, only: str | None, extra: tuple[str, ...] = ()) -> None:
    from vfedema.api import tissue_case

    rows = {}
    for name, sets in _protocols(only, extra):
        d = out / f"{preset}-{name}"
        sets_ = (*sets, "output.figures=never", "output.audio=false")
        wall = _timed(d, lambda d=d, sets_=sets_: tissue_case(preset, d, overrides=sets_, figures=False))
        rows[name] = _tissue_numbers(d / "tissue.h5", wall)
    _print_rows(rows, TARGETS.get(preset))


def growth(preset: str, out: Path, only: str | None, extra: tuple[str, ...] = ()) -> None:
    from vfedema.tissue.growth import growth_rate_case

    rows = {}
    for name, sets in _protocols(only, extra):
        d = out / f"growth-{preset}-{name}"
        wall = _timed(d, lambda d=d, sets=sets: growth_rate_case(preset, d, overrides=sets))
        rep = json.loads((d / "growth_rate.json").read_text())
        rows[name] = {"wall_s": wall}
        for m, g in rep["measures"].items():
            rows[name].update(
                {f"{m}.D": g["D"], f"{m}.K_fast": g["K_fast"], f"{m}.dpsub_dmu_d_pa": g["dpsub_dmu_d_pa"]}
            )
        rows[name]["voicing_run_wall_s"] = float(np.mean([r["wall_s"] for r in rep["runs"].values()]))
    _print_rows(rows, 60.0)


def _print_rows(rows: dict, target_s: float | None) -> None:
    names = list(rows)
    keys = list(next(iter(rows.values())))
    print(f"{'':44s}" + "".join(f"{n:>16s}" for n in names) + ("   new/paper" if len(names) == 2 else ""))
    for k in keys:
        vals = [rows[n].get(k) for n in names]
        line = f"{k:44s}" + "".join(f"{v:16.6g}" if isinstance(v, (int, float)) else f"{v!s:>16s}" for v in vals)
        if len(names) == 2 and all(isinstance(v, (int, float)) for v in vals) and vals[0]:
            line += f"   {vals[1] / vals[0]:.4g}"
        print(line)
    if target_s is not None and "new" in rows:
        print(f"target wall (new protocol): <= {target_s:.0f} s; measured {rows['new']['wall_s']:.0f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["tissue", "growth"])
    ap.add_argument("preset")
    ap.add_argument("--out", type=Path, default=Path("runs/bench-protocol"))
    ap.add_argument("--only", choices=list(PROTOCOLS))
    ap.add_argument("--set", action="append", default=[], help="a configuration override for both protocols")
    a = ap.parse_args()
    from machine_probe import report  # benchmarks/, on the path of a script run from there

    report("before")
    (tissue if a.what == "tissue" else growth)(a.preset, a.out, a.only, tuple(a.set))
    report("after")


if __name__ == "__main__":
    main()
