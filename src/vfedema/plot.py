"""Figures like the paper's (Figs. 3-9) from a tissue run's ``progress.h5`` (PNG).

* fig3_swelling_maps.png  swelling (percent) in coronal sections over time (Figs. 3, 9)
* fig4_psub.png           compensatory p_sub vs tissue time (Figs. 4, 8a)
* fig5_swelling.png       mean swelling total/cover/body, at two points, volume
                          fraction above 5/10/15 percent (Figs. 5, 8b)
* fig6_medial_surface.png mid-plane surface shape over time (Fig. 6)
* fig7_flow_cq.png        mean flow and closed quotient vs time (Fig. 7)

and, for a parameter sweep (:mod:`vfedema.sweep`), ``sweep.png``.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from .io import ProgressStore  # noqa: E402


def layer_sections(points, tets, plane_z):
    """Group the tets of each element layer by the 2D triangle they come from.

    Returns a list over layers of (triangles (n_tri, 3, 2) in x-y, cell groups: list of
    arrays of cell indices, one per triangle)."""
    cz = points[tets, 2].mean(axis=1)
    layer = np.clip(np.searchsorted(plane_z, cz) - 1, 0, plane_z.size - 2)
    out = []
    for L in range(plane_z.size - 1):
        cells = np.flatnonzero(layer == L)
        groups: dict[tuple, list[int]] = {}
        corners: dict[tuple, np.ndarray] = {}
        for c in cells:
            xy = np.round(points[tets[c], :2], 9)
            uniq = np.unique(xy, axis=0)
            key = tuple(map(tuple, uniq))
            groups.setdefault(key, []).append(c)
            corners[key] = uniq
        tris = np.array([corners[k] for k in groups if corners[k].shape[0] == 3])
        cell_groups = [np.array(v) for k, v in groups.items() if corners[k].shape[0] == 3]
        out.append((tris, cell_groups))
    return out


def _finish(fig, axes, path, xlabel="tissue time (h)"):
    for ax in np.ravel(axes):
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _pick_steps(t, n=4):
    idx = np.unique(np.round(np.linspace(0, t.size - 1, min(n, t.size))).astype(int))
    return idx


def fig_swelling_maps(d, path, n_rows=4, n_cols=4):
    sections = layer_sections(d["points"], d["tets"], d["plane_z"])
    n_layers = len(sections)
    mid = n_layers // 2
    cols = [mid + k * max(1, n_layers // (2 * n_cols)) for k in range(n_cols)]
    cols = [c for c in cols if c < n_layers]
    rows = _pick_steps(d["t_h"], n_rows)
    vol = d["volumes"]
    dmu = 100 * (d["mu"] - 1)
    vmax = max(float(np.max(dmu)), 1e-6)
    fig, axes = plt.subplots(
        len(rows),
        len(cols),
        figsize=(2.8 * len(cols) + 1.2, 2.3 * len(rows) + 0.6),
        squeeze=False,
        layout="constrained",
    )
    for i, k in enumerate(rows):
        for j, L in enumerate(cols):
            tris, groups = sections[L]
            vals = np.array([np.sum(dmu[k, g] * vol[g]) / np.sum(vol[g]) for g in groups])
            ax = axes[i, j]
            pc = PolyCollection(tris, array=vals, cmap="viridis", clim=(0, vmax), edgecolors="none")
            ax.add_collection(pc)
            ax.set_xlim(d["points"][:, 0].min(), d["points"][:, 0].max())
            ax.set_ylim(d["points"][:, 1].min(), d["points"][:, 1].max() * 1.02)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                zc = 0.5 * (d["plane_z"][L] + d["plane_z"][L + 1])
                ax.set_title(f"layer z = {zc:.2f} cm", fontsize=9)
            if j == 0:
                ax.set_ylabel(f"t = {d['t_h'][k]:.3f} h", fontsize=9)
    cb = fig.colorbar(pc, ax=axes, shrink=0.8)
    cb.set_label("swelling  $\\Delta\\mu$ (%)")
    fig.suptitle(f"Swelling in coronal sections ({d.get('measure', '')})")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig_psub(d, path):
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(d["t_h"], d["psub_pa"], "o-")
    ax.set_ylabel("compensatory $p_{sub}$ (Pa)")
    _finish(fig, ax, path)


def swelling_statistics(d) -> dict:
    """Volume-weighted mean swelling (fractions) total/cover/body and the volume
    fraction above thresholds, per step; plus the two tracked cells."""
    vol = d["volumes"]
    dmu = d["mu"] - 1
    names = list(json.loads(d["region_names"]))
    cover = d["cell_region"] == names.index("cover")
    body = d["cell_region"] == names.index("body")
    stats = {
        "total": dmu @ vol / vol.sum(),
        "cover": dmu[:, cover] @ vol[cover] / vol[cover].sum(),
        "body": dmu[:, body] @ vol[body] / vol[body].sum(),
    }
    for th in (0.05, 0.10, 0.15):
        stats[f"above_{int(th * 100)}"] = ((dmu > th) * vol).sum(axis=1) / vol.sum()
    # two points in the mid layer: the most swollen cover and body cells at the end
    cz = d["points"][d["tets"], 2].mean(axis=1)
    z = d["plane_z"]
    zm = 0.5 * (z[0] + z[-1])
    mid_layer = np.abs(cz - zm) <= (z[1] - z[0])
    for name, mask in (("cover", cover), ("body", body)):
        cand = np.flatnonzero(mid_layer & mask)
        c = cand[np.argmax(dmu[-1, cand])]
        stats[f"point_{name}"] = dmu[:, c]
        stats[f"point_{name}_xyz"] = d["points"][d["tets"][c]].mean(axis=0)
    return stats


def statistics_at(d, t_h: float) -> dict | None:
    """The issue's result measures at tissue time ``t_h`` (h), linear in time between
    the two steps around it; None if the run did not get there. Percentages: p_sub
    increase over step 0, peak local dmu, volume-mean dmu total/cover/body, volume
    fraction with dmu above 5 / 10 %."""
    t = np.asarray(d["t_h"])
    if len(t) == 0 or t[-1] < t_h:
        return None
    s = swelling_statistics(d)
    peak = d["mu"].max(axis=1) - 1
    psub = np.asarray(d["psub_pa"])
    i = max(int(np.searchsorted(t, t_h)), 1) if len(t) > 1 else 0
    w = 0.0 if len(t) == 1 else (t_h - t[i - 1]) / (t[i] - t[i - 1])

    def at(a):
        a = np.asarray(a)
        return float(a[0]) if len(t) == 1 else float((1 - w) * a[i - 1] + w * a[i])

    return {
        "t_h": float(t_h),
        "psub_pa": at(psub),
        "psub_increase_pct": 100 * (at(psub) / float(psub[0]) - 1),
        "peak_dmu_pct": 100 * at(peak),
        "mean_dmu_pct": 100 * at(s["total"]),
        "mean_dmu_cover_pct": 100 * at(s["cover"]),
        "mean_dmu_body_pct": 100 * at(s["body"]),
        "volume_above_5_pct": 100 * at(s["above_5"]),
        "volume_above_10_pct": 100 * at(s["above_10"]),
    }


def fig_swelling(d, path):
    s = swelling_statistics(d)
    t = d["t_h"]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for k in ("total", "cover", "body"):
        axes[0].plot(t, 100 * s[k], "o-", label=k)
    axes[0].set_ylabel("mean $\\Delta\\mu$ (%)")
    axes[0].legend()
    for k in ("cover", "body"):
        xyz = s[f"point_{k}_xyz"]
        axes[1].plot(t, 100 * s[f"point_{k}"], "o-", label=f"{k} ({xyz[0]:.2f}, {xyz[1]:.2f}) cm")
    axes[1].set_ylabel("local $\\Delta\\mu$ (%)")
    axes[1].legend(fontsize=8)
    for th in (5, 10, 15):
        axes[2].plot(t, 100 * s[f"above_{th}"], "o-", label=f"$\\Delta\\mu$ > {th}%")
    axes[2].set_ylabel("volume fraction (%)")
    axes[2].legend()
    _finish(fig, axes, path)


def fig_medial_surface(d, path):
    sn = d["surface_nodes"]
    mid = sn.shape[0] // 2
    nodes = sn[mid]
    X = d["points"][nodes]
    fig, ax = plt.subplots(figsize=(5, 4))
    cmap = plt.get_cmap("viridis")
    n = d["t_h"].size
    for k in range(n):
        u = d["u_static"][k][nodes]
        ax.plot(X[:, 0] + u[:, 0], X[:, 1] + u[:, 1], "-", color=cmap(k / max(n - 1, 1)), label=f"{d['t_h'][k]:.3f} h")
    ax.set_ylabel("y (cm)")
    ax.set_ylim(X[:, 1].max() - 0.15, X[:, 1].max() + 0.04)
    ax.set_title(f"surface at z = {d['plane_z'][mid]:.2f} cm")
    ax.legend(fontsize=7)
    _finish(fig, ax, path, xlabel="x (cm)")


def fig_flow_cq(d, path):
    t = d["t_h"]
    length = d["plane_z"][-1] - d["plane_z"][0]
    q_mid = np.array([s.get("mean_q_mid_cm2s", np.nan) for s in d["summary"]])
    q_ap = np.array([s.get("mean_flow_cm3s", np.nan) for s in d["summary"]]) / length
    cq = np.array([s.get("closed_quotient", np.nan) for s in d["summary"]])
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    axes[0].plot(t, q_mid, "o-", label="coronal mid-plane")
    axes[0].plot(t, q_ap, "s-", label="average over planes")
    axes[0].set_ylabel("mean flow per unit depth (cm$^2$/s)")
    axes[0].legend()
    axes[1].plot(t, cq, "o-")
    axes[1].set_ylabel("closed quotient (mid plane)")
    _finish(fig, axes, path)


def plot_run(run_dir: str | Path, fmt: str = "png") -> list[Path]:
    """All figures for ``run_dir/progress.h5`` (or a path to it) and its
    ``swelling_maps.gif``, the figures of a voicing run directory (``voicing.h5``,
    :mod:`vfedema.voicing_plots`, with its ``voicing.xdmf`` and ``index.html``), or the
    sweep figure of a sweep directory (``sweep.json``); returns the files."""
    run_dir = Path(run_dir)
    if (run_dir / "voicing.h5").exists():  # issue 17: a voicing run's figures
        from .run_outputs import voicing_products

        return voicing_products(run_dir, figures=True, fmt=fmt)
    if (run_dir / "sweep.json").exists() or run_dir.name == "sweep.json":
        return plot_sweep(run_dir if run_dir.is_dir() else run_dir.parent)
    h5 = run_dir if run_dir.suffix == ".h5" else run_dir / "progress.h5"
    if not h5.exists():
        raise FileNotFoundError(f"no progress.h5 (tissue run) or sweep.json (sweep) in {run_dir}")
    d = ProgressStore(h5).read_all()
    out = h5.parent
    files = []
    for name, fn in (
        ("fig3_swelling_maps.png", fig_swelling_maps),
        ("fig4_psub.png", fig_psub),
        ("fig5_swelling.png", fig_swelling),
        ("fig6_medial_surface.png", fig_medial_surface),
        ("fig7_flow_cq.png", fig_flow_cq),
    ):
        name = name.replace(".png", f".{fmt}")
        fn(d, out / name)
        files.append(out / name)
    from .animations import animate_swelling  # issue 17: Fig. 3 as a movie

    gif = animate_swelling(out)
    return files + ([gif] if gif else [])


def plot_sweep(sweep_dir: str | Path) -> list[Path]:
    """``sweep.png``: the voice measures (or growth-rate results) of a sweep against
    its first swept key, one line per combination of the other keys; failed points are
    marked on the x axis."""
    from .sweep import read_sweep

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
            (line,) = ax.plot([r["values"][x_key] for r in ok], [r["summary"][m] for r in ok], "o-", ms=4, label=label)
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
