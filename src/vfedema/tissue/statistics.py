"""Measures of a tissue run's swelling (the numbers of the paper's Figs. 5 and 8 and of
the tissue sweep), from the dict :meth:`vfedema.io.TissueStore.read_all` gives."""

from __future__ import annotations

import json

import numpy as np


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
