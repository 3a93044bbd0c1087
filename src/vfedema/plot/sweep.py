"""``sweep.png``: a parameter sweep's results (:mod:`vfedema.sweep`) against its first key."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..io import read_sweep
from .common import finish as _finish


def plot_sweep(sweep_dir: str | Path) -> list[Path]:
    """``sweep.png``: the voice measures (or growth-rate results) of a sweep against
    its first swept key, one line per combination of the other keys; failed points are
    marked on the x axis."""
    sweep_dir = Path(sweep_dir)
    s = read_sweep(sweep_dir)
    keys = list(s["axes"])
    x_key, others = keys[0], keys[1:]
    analysis = s.get("analysis", "voicing")
    if analysis == "progress":
        panels = [
            ("t_reached_h", "tissue time reached (h)"),
            ("psub_increase_pct", "p$_{sub}$ increase (%)"),
            ("peak_dmu_pct", "peak $\\Delta\\mu$ (%)"),
            ("mean_dmu_pct", "mean $\\Delta\\mu$ (%)"),
            ("mean_dmu_cover_pct", "mean $\\Delta\\mu$, cover (%)"),
            ("volume_above_5_pct", "volume with $\\Delta\\mu$ > 5% (%)"),
        ]
    elif analysis == "growth-rate":
        panels = [
            ("vd_K_c", "K$_c$, viscous dissipation (cm$^3$/erg)"),
            ("vd_K_fast", "K$_{fast}$, viscous dissipation (cm$^3$/erg)"),
            ("vd_dpsub_dmu_d_pa", "d$p_{sub}$/d$\\mu \\cdot d$, viscous dissipation (Pa)"),
            ("ser_K_c", "K$_c$, strain energy rate (cm$^3$/erg)"),
            ("ser_K_fast", "K$_{fast}$, strain energy rate (cm$^3$/erg)"),
            ("spl_db", "SPL, unswollen (dB)"),
        ]
    else:
        panels = [
            ("spl_db", "SPL (dB)"),
            ("f0_hz", "F0 (Hz)"),
            ("mean_flow_cm3s", "mean flow (cm$^3$/s)"),
            ("closed_quotient", "closed quotient"),
            ("vd_volume_mean", "mean viscous dissipation\n(erg cm$^{-3}$ s$^{-1}$)"),
            ("max_abs_u_cm", "max |u$_i$| (cm)"),
        ]
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5))
    groups: dict[tuple, list[dict]] = {}
    for r in s["points"]:
        groups.setdefault(tuple(r["values"][k] for k in others), []).append(r)
    for g, recs in groups.items():
        label = ", ".join(f"{k} = {v}" for k, v in zip(others, g)) or None
        recs = sorted(recs, key=lambda r: r["values"][x_key])
        # a stopped tissue run is a result (at the time it reached); a failed run is not
        ok = [r for r in recs if r["status"] in ("complete", "stopped")]
        bad = [r for r in recs if r["status"] == "failed"]
        for ax, (m, ylabel) in zip(axes.ravel(), panels):
            (line,) = ax.plot(
                [r["values"][x_key] for r in ok],
                [np.nan if r["summary"].get(m) is None else r["summary"][m] for r in ok],
                "o-",
                ms=4,
                label=label,
            )
            if bad:
                ax.plot(
                    [r["values"][x_key] for r in bad],
                    [0.0] * len(bad),
                    "x",
                    color=line.get_color(),
                    ms=8,
                    clip_on=False,
                    transform=ax.get_xaxis_transform(),
                )
            ax.set_ylabel(ylabel)
    if others:
        axes[0, 0].legend(fontsize=8)
    title = "x: run failed (inverted element or diverging Newton solve)"
    if analysis == "progress":
        title = "each tissue run at its last completed step (stopped runs: where no p_sub restores the SPL); " + title
    fig.suptitle(title, fontsize=9)
    out = sweep_dir / "sweep.png"
    _finish(fig, axes, out, xlabel=x_key)
    return [out]
