"""Parameter sweeps: voicing runs, growth-rate analyses or tissue runs over a grid of
configuration values.

A sweep is the cartesian product of ``--vary section.key=v1,v2,...`` axes over one
base configuration. Each grid point is one analysis of its own configuration, kept in
``DIR/points/NNNN/`` (its own files and ``point.json``); the table of all points is
``DIR/sweep.csv`` and ``DIR/sweep.json`` (units in the JSON). Voicing points run side
by side on the machine's cores; growth-rate and tissue points one at a time, each with
its own voicing runs side by side. A point is done once its ``point.json`` exists, so
a sweep that is killed and started again with the same command runs only the points
still missing (a tissue run killed part-way resumes from its last step). A run that
fails (inverted element, diverging Newton solve) or a tissue run that stops (no p_sub
restores the SPL) is a result of the sweep, recorded with its message, not an error
of the sweep.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import multiprocessing as mp
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from .config import (
    Config,
    ConfigError,
    apply_overrides,
    config_from_dict,
    load_config,
    parse_override,
    to_toml,
)
from .damage import MEASURES

# Columns of the table for each analysis a sweep can run per point, with their units.
# "voicing": one voicing run's measures (latter half of the run).
VOICING_COLUMNS = {
    "f0_hz": "Hz",
    "spl_db": "dB SPL at the radiation distance",
    "p_rms_pa": "Pa",
    "mean_flow_cm3s": "cm^3/s",
    "ac_flow_cm3s": "cm^3/s (peak to peak)",
    "closed_quotient": "1",
    "max_abs_u_cm": "cm",
    "vd_volume_mean": "erg cm^-3 s^-1 (viscous dissipation, volume mean)",
    "vd_max": "erg cm^-3 s^-1 (viscous dissipation, cell max)",
    "ser_volume_mean": "erg cm^-3 s^-1 (strain energy rate, volume mean)",
    "newton_iters_mean": "1",
    "wall_s": "s",
}
# "growth-rate": the growth-rate analysis (eqs. 13-17) for both damage measures
# (vd: viscous dissipation, ser: strain energy rate), and the unswollen base run.
_GROWTH_TERMS = {
    "D": "erg cm^-3 s^-1 (eq. 17)",
    "K_c": "cm^3/erg (lambda = 0)",
    "K_fast": "cm^3/erg (lambda = growth.lambda_fast)",
    "K_slow": "cm^3/erg (lambda = growth.lambda_slow)",
    "d_ddbar_dmu_d": "erg cm^-3 s^-1 (swelling term d . dd/dmu . d)",
    "dpsub_dmu_d_pa": "Pa (compensation: dp_sub/dmu . d)",
}
_SHORT = dict(zip(("vd", "ser"), MEASURES))
GROWTH_COLUMNS = {
    "f0_hz": "Hz (unswollen base run)",
    "spl_db": "dB SPL (unswollen base run)",
    **{f"{m}_{t}": u for m in _SHORT for t, u in _GROWTH_TERMS.items()},
    "wall_s": "s",
}
# "progress": a tissue run (the tissue loop to tissue.t_final_h), measured at its last
# completed step (percentages of the volume ratio mu - 1, volume-weighted means).
PROGRESS_COLUMNS = {
    "t_reached_h": "h (tissue time of the last completed step)",
    "tissue_steps": "1",
    "voicing_runs": "1",
    "K": "cm^3/erg (the K of eq. 12 used)",
    "psub_pa": "Pa (compensated p_sub at the last step)",
    "psub_increase_pct": "% over the unswollen p_sub",
    "peak_dmu_pct": "% (largest cell swelling)",
    "mean_dmu_pct": "% (volume mean)",
    "mean_dmu_cover_pct": "% (cover volume mean)",
    "mean_dmu_body_pct": "% (body volume mean)",
    "volume_above_5_pct": "% of the volume with dmu > 5%",
    "volume_above_10_pct": "% of the volume with dmu > 10%",
    "wall_s": "s",
}
ANALYSES = {"voicing": VOICING_COLUMNS, "growth-rate": GROWTH_COLUMNS, "progress": PROGRESS_COLUMNS}
# analyses that run one point at a time, each using the cores for its own runs
_SERIAL = ("growth-rate", "progress")


@dataclass(frozen=True)
class Axis:
    """One swept configuration key (``section.key``) and its values."""

    key: str
    values: tuple


def _number_range(text: str) -> tuple[float, ...]:
    """``start:stop:step`` -> start, start + step, ... up to stop (inclusive when on
    the grid, to a relative 1e-9 of the step)."""
    try:
        start, stop, step = (float(v) for v in text.split(":"))
    except ValueError as exc:
        raise ConfigError(f"range {text!r}: expected start:stop:step with numbers") from exc
    if step == 0 or (stop - start) / step < 0:
        raise ConfigError(f"range {text!r}: the step must be nonzero and lead from start to stop")
    n = math.floor((stop - start) / step + 1e-9) + 1
    if n > 10_000:
        raise ConfigError(f"range {text!r} has {n} values (at most 10,000)")
    return tuple(round(start + i * step, 12) for i in range(n))


def parse_axis(item: str) -> Axis:
    """``section.key=v1,v2,...`` (each value a TOML literal, else a string) or
    ``section.key=start:stop:step`` for numbers."""
    section, key, _ = parse_override(item)  # checks the section.key=... form
    rhs = item.split("=", 1)[1].strip()
    if not rhs:
        raise ConfigError(f"--vary {item!r}: no values")
    if rhs.count(":") == 2 and "," not in rhs:
        values = _number_range(rhs)
    else:
        values = tuple(parse_override(f"{section}.{key}={v}")[2] for v in rhs.split(","))
    if len(set(map(repr, values))) != len(values):
        raise ConfigError(f"--vary {item!r}: a value is repeated")
    return Axis(f"{section}.{key}", values)


def _literal(v) -> str:
    """A value as a ``--set`` right-hand side (TOML literal)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(v)


@dataclass(frozen=True)
class SweepPoint:
    index: int
    values: dict  # swept key -> value
    config: Config

    @property
    def name(self) -> str:
        return f"{self.index:04d}"


def sweep_points(config, axes: list[Axis], overrides: tuple[str, ...] = ()) -> list[SweepPoint]:
    """The grid (first axis varying slowest), each point's configuration checked: a
    bad key or an out-of-range value is refused here, before any run starts."""
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"a key is swept twice: {keys}")
    points = []
    for i, combo in enumerate(itertools.product(*(a.values for a in axes))):
        sets = tuple(overrides) + tuple(f"{k}={_literal(v)}" for k, v in zip(keys, combo))
        cfg = apply_overrides(config, sets) if isinstance(config, Config) else load_config(config, sets)
        values = {k: getattr(getattr(cfg, k.split(".")[0]), k.split(".")[1]) for k in keys}  # as coerced
        points.append(SweepPoint(i, values, cfg))
    return points


# ------------------------------------------------------------------ running points
def _growth_summary(report: dict) -> dict:
    base = report["runs"]["base"]
    out = {"f0_hz": base.get("f0_hz"), "spl_db": base.get("spl_db")}
    for short, measure in _SHORT.items():
        g = report["measures"][measure]
        out.update({f"{short}_{t}": g[t] for t in _GROWTH_TERMS})
    return out


def _progress_summary(path: Path) -> dict:
    """The tissue run's measures at its last completed step (see PROGRESS_COLUMNS)."""
    from .io import ProgressStore
    from .plot import statistics_at

    store = ProgressStore(path)
    d = store.read_all()
    t = float(d["t_h"][-1])
    out = {"t_reached_h": t, "tissue_steps": len(d["t_h"]) - 1, "voicing_runs": int(sum(d["runs"]))}
    out["K"] = float(store.attrs().get("K", float("nan")))
    out.update({k: v for k, v in statistics_at(d, t).items() if k != "t_h"})
    return out


def _start_progress(cfg, out_dir: Path):
    """Run the tissue loop, or resume it if this point's earlier run was killed."""
    from .io import ProgressStore
    from .pipeline import run_progress

    store = ProgressStore(out_dir / "progress.h5")
    resume = store.exists()
    if resume and store.n_steps() and store.attrs().get("config") != to_toml(cfg):
        raise ConfigError(f"{store.path} holds a tissue run of another configuration; use a new output directory")
    from .run_outputs import figures_wanted

    run_progress(cfg, out_dir, resume=resume, figures=figures_wanted(cfg.output, in_sweep=True))


def run_point(
    cfg_toml: str, out_dir: str, values: dict, index: int, analysis: str = "voicing", workers: int | None = None
) -> dict:
    """One sweep point: a voicing run (``DIR/voicing.h5``, ``summary.json``), a
    growth-rate analysis (``growth_rate.json``, ``growth_rate.h5``; its runs
    ``workers`` at a time, default one per core) or a tissue run (``progress.h5``,
    ``progress.xdmf``; its runs side by side as ``compensation.workers`` says; a point
    killed part-way resumes from its last step).
    Writes ``point.json`` last and returns that record."""
    import tomllib

    from .api import growth_rate_case, run_voicing_case
    from .compensation import CompensationError
    from .io import write_json
    from .solid.static import NewtonError
    from .voicing import VoicingFailed

    cfg = config_from_dict(tomllib.loads(cfg_toml))
    t0 = time.perf_counter()
    rec = {"index": index, "values": values, "analysis": analysis, "status": "complete", "message": ""}
    try:
        if analysis == "growth-rate":
            summary = _growth_summary(growth_rate_case(cfg, out_dir, workers=workers))
        elif analysis == "progress":
            _start_progress(cfg, Path(out_dir))
            summary = _progress_summary(Path(out_dir) / "progress.h5")
        else:
            from .run_outputs import figures_wanted  # figures in a sweep: output.figures = "always"

            summary = run_voicing_case(cfg, out_dir, figures=figures_wanted(cfg.output, in_sweep=True)).summary
    except VoicingFailed as exc:  # stopped early: its measures cover only part of the run
        summary = {"steps": exc.partial.summary.get("steps", 0)}
        rec.update(status="failed", message=str(exc))
    except NewtonError as exc:  # no swollen static state to start from
        summary = {"steps": 0}
        rec.update(status="failed", message=f"static state: {exc}")
    except CompensationError as exc:  # a tissue run that stopped: its steps so far are results
        summary = _progress_summary(Path(out_dir) / "progress.h5")
        rec.update(status="stopped", message=str(exc))
    except RuntimeError as exc:  # a run of the growth-rate analysis failed, or a tissue run could not start
        if analysis not in _SERIAL:
            raise
        summary = {}
        rec.update(status="failed", message=str(exc))
    rec["summary"] = summary
    rec["wall_s"] = time.perf_counter() - t0
    rec["config_toml"] = cfg_toml
    write_json(Path(out_dir) / "point.json", rec)  # written last: the point is done
    return rec


def _done(point_dir: Path, cfg_toml: str, analysis: str) -> dict | None:
    f = point_dir / "point.json"
    if not f.exists():
        return None
    rec = json.loads(f.read_text())
    if rec.get("config_toml") != cfg_toml or rec.get("analysis") != analysis:
        raise ConfigError(
            f"{point_dir} holds a point of a different sweep (its configuration or analysis differs); "
            "use a new output directory, or remove that one"
        )
    return rec


def run_sweep(
    config,
    axes: list[Axis],
    out_dir: str | Path,
    *,
    overrides: tuple[str, ...] = (),
    analysis: str = "voicing",
    workers: int | None = None,
    progress: bool = False,
) -> dict:
    """Run every point of the grid not yet done in ``out_dir``; write the table.

    ``analysis``: ``"voicing"`` (one run per point, points side by side on the cores),
    ``"growth-rate"`` or ``"progress"`` (one analysis or tissue run per point, one point
    at a time: each runs its own voicing runs side by side). Returns the ``sweep.json`` content (axes,
    units, one record per point)."""
    from .build import mesh_from_config, swelling_from_config
    from .io import provenance, write_json

    if not axes:
        raise ConfigError("a sweep needs at least one --vary section.key=values")
    if analysis not in ANALYSES:
        raise ConfigError(f"sweep analysis {analysis!r}: expected one of {sorted(ANALYSES)}")
    out_dir = Path(out_dir)
    points = sweep_points(config, axes, overrides)
    tomls = [to_toml(p.config) for p in points]
    records: dict[int, dict] = {}
    todo = []
    for p, t in zip(points, tomls):
        rec = _done(out_dir / "points" / p.name, t, analysis)
        if rec is None:
            todo.append((p, t))
        else:
            records[p.index] = rec
    meshes = {mc: mesh_from_config(mc) for mc in {p.config.mesh for p, _ in todo}}  # each generated once
    for p, _ in todo:  # a bad swelling field is an input error, found before any run
        swelling_from_config(p.config.swelling, meshes[p.config.mesh])
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(points), initial=len(records), desc="sweep points", unit="run")
    inner = None
    if analysis in _SERIAL:  # one point at a time, its own runs side by side
        workers, inner = 1, workers
    else:
        workers = max(1, min(workers or (os.cpu_count() or 1), len(todo) or 1))
    try:
        if workers == 1:
            for p, t in todo:
                records[p.index] = run_point(t, str(out_dir / "points" / p.name), p.values, p.index, analysis, inner)
                if bar:
                    bar.update(1)
        else:
            from .pipeline import threads_per_worker, worker_setup

            pool = ProcessPoolExecutor(
                max_workers=workers,
                mp_context=mp.get_context("spawn"),
                initializer=worker_setup,
                initargs=(threads_per_worker(workers), os.getpid()),
            )
            try:
                futs = [
                    pool.submit(run_point, t, str(out_dir / "points" / p.name), p.values, p.index, analysis)
                    for p, t in todo
                ]
                for f in as_completed(futs):
                    rec = f.result()
                    records[rec["index"]] = rec
                    if bar:
                        bar.update(1)
            finally:  # on an error or Ctrl-C no further point starts; finished points are kept
                pool.shutdown(wait=True, cancel_futures=True)
    finally:
        if bar:
            bar.close()
    out = {
        "analysis": analysis,
        "axes": {a.key: list(a.values) for a in axes},
        "overrides": list(overrides),
        "units": ANALYSES[analysis],
        "points": [{k: v for k, v in records[i].items() if k != "config_toml"} for i in sorted(records)],
        "ran_now": len(todo),
        "wall_s": time.perf_counter() - t0,
        "provenance": provenance(),
    }
    write_json(out_dir / "sweep.json", out)
    write_table(out_dir / "sweep.csv", [a.key for a in axes], list(ANALYSES[analysis]), out["points"])
    return out


def write_table(path: Path, keys: list[str], columns: list[str], records: list[dict]) -> None:
    """One row per point: the swept values, status, the results' columns, message."""
    from .io import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["index", *keys, "status", *columns, "message"])
            for r in records:
                s = r["summary"]
                w.writerow(
                    [
                        r["index"],
                        *(r["values"][k] for k in keys),
                        r["status"],
                        *(s.get(m, "") for m in columns),
                        r["message"],
                    ]
                )


def read_sweep(path: str | Path) -> dict:
    path = Path(path)
    f = path if path.suffix == ".json" else path / "sweep.json"
    if not f.exists():
        raise FileNotFoundError(f"no sweep.json in {path}")
    return json.loads(f.read_text())
