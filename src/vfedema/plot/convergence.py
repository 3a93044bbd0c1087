"""``convergence.png``: a mesh convergence study's measures against the mesh size
(:mod:`vfedema.convergence`)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..io.checked import read_json
from .common import finish as _finish


def plot_convergence(out_dir: str | Path) -> Path:
    """One panel per measure: its value at each level against h (cm, log axis; or the
    tissue-time level, ``size_key``), the paper mesh (or the paper's step) ringed, the
    Richardson estimate of the zero limit dashed with the observed order in the title;
    failed levels marked on the x axis."""
    out_dir = Path(out_dir)
    c = read_json(out_dir / "convergence.json", "convergence table")
    measures = list(c["measures"])
    size = c.get("size_key", "h_cm")  # the mesh size, or a tissue-time level
    levels = sorted(c["levels"], key=lambda lv: -lv[size])
    ncol = min(4, len(measures))
    nrow = -(-len(measures) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.4 * ncol, 2.8 * nrow), squeeze=False)
    for ax, m in zip(axes.ravel(), measures, strict=False):
        ok = [lv for lv in levels if lv["status"] == "complete" and isinstance(lv["summary"].get(m), (int, float))]
        h = np.array([lv[size] for lv in ok])
        f = np.array([lv["summary"][m] for lv in ok])
        ax.semilogx(h, f, "o-", color="k", ms=4)
        paper = [i for i, lv in enumerate(ok) if lv["paper_mesh"]]
        if paper:
            label = "paper mesh" if size == "h_cm" else "paper's step"
            ax.plot(h[paper], f[paper], "o", mfc="none", mec="C3", ms=10, label=label)
        for lv in levels:
            if lv["status"] != "complete":
                ax.plot(lv[size], 0, "x", color="C3", transform=ax.get_xaxis_transform(), clip_on=False)
        rec = c["measures"][m]
        title = m
        if rec["h0_estimate"] is not None:
            ax.axhline(rec["h0_estimate"], ls="--", color="C0", lw=1, label="→ 0 (Richardson)")
            title += f"  (order {rec['order']:.2f})"
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(c["units"].get(m, "")[:40], fontsize=7)
        ax.invert_xaxis()
    for ax in axes.ravel()[len(measures) :]:
        ax.set_visible(False)
    for ax in axes.ravel()[: len(measures)]:
        if ax.get_legend_handles_labels()[1]:
            ax.legend(fontsize=7)
            break
    path = out_dir / "convergence.png"
    _finish(fig, axes.ravel()[: len(measures)], path, xlabel=c.get("size_label", "mesh size h (cm)"))
    return path
