"""Parameter sweeps: voicing runs, growth-rate analyses or tissue runs over a grid of
configuration values.

A sweep is the cartesian product of ``--vary section.key=v1,v2,...`` axes over one
base configuration. Each grid point is one analysis of its own configuration, kept in
``DIR/points/NNNN/`` (its own files and ``point.json``); the table of all points is
``DIR/sweep.csv`` and ``DIR/sweep.json`` (units in the JSON). Every run goes through
one executor (:mod:`vfedema.execution`: a local Dask cluster, or a scheduler): voicing
points are its tasks, side by side, their files sent back and written here; growth-rate
and tissue points are driven from here, as many at a time as the executor has room for
(one on two cores), each with its own voicing runs side by side on the executor. A
point is done once its ``point.json`` exists, so
a sweep that is killed and started again with the same command runs only the points
still missing (a tissue run killed part-way resumes from its last step). A run that
fails (inverted element, diverging Newton solve) or a tissue run that stops (no p_sub
restores the SPL) is a result of the sweep, recorded with its message, not an error
of the sweep.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from .config import (
    Config,
    ConfigError,
    apply_overrides,
    config_differences,
    config_from_toml,
    load_config,
    parse_override,
    to_toml,
)
from .execution import ExecutionError, ExecutionOptions, Executor, open_executor
from .io import TissueStore, atomic_path, provenance, tissue_file, write_json, write_table
from .measures import (
    AC_FLOW,
    BY_KEY,
    CLINICAL,
    CLOSED_QUOTIENT,
    DAMAGE,
    DAMAGE_SUMMARY,
    F0,
    MAX_ABS_U,
    MEAN_FLOW,
    P_RMS,
    PSUB,
    SPL,
    TISSUE,
    VIBRATION_AMPLITUDE,
    unit_table,
)
from .mesh.from_config import mesh_from_config, swelling_from_config
from .progress import Progress
from .solid.static import NewtonError
from .tissue.compensation import CompensationError
from .tissue.growth import growth_rate_case, runs_side_by_side
from .tissue.modes import modes_case
from .tissue.statistics import statistics_at
from .tissue_setup import run_tissue
from .voicing.case import run_voicing_case
from .voicing.run import VoicingFailed

SWEEP_TASK = "sweep points"

# Columns of the table for each analysis a sweep can run per point, with their units
# (the measures' from vfedema.measures).
# "voicing": one voicing run's measures (latter half of the run).
VOICING_COLUMNS = {
    **unit_table((F0, SPL, P_RMS, MEAN_FLOW, AC_FLOW, CLOSED_QUOTIENT, MAX_ABS_U, VIBRATION_AMPLITUDE)),
    **unit_table(CLINICAL),
    **unit_table(DAMAGE_SUMMARY),
    **unit_table(BY_KEY[k] for k in ("newton_iters_mean", "wall_s")),
}
# "growth-rate": the growth-rate analysis (eqs. 13-17) for the damage measures
# (vd: viscous dissipation, ser: strain energy rate), and the unswollen base run.
_GROWTH_TERMS = {  # the unit of each term: {d} the measure's, {K} that of its K
    "D": "{d} (eq. 17)",
    "K_c": "{K} (lambda = 0)",
    "K_fast": "{K} (lambda = growth.lambda_fast)",
    "K_slow": "{K} (lambda = growth.lambda_slow)",
    "d_ddbar_dmu_d": "{d} (swelling term d . dd/dmu . d)",
    "dpsub_dmu_d_pa": "Pa (compensation: dp_sub/dmu . d)",
    "D_interior": "{d} (D less the cells in contact)",
    "K_c_interior": "{K} (H / D_interior)",
    "D_uncertainty": "{d} (largest distance of a finite-difference estimate of D from D_extrapolated)",
    "D_extrapolated": "{d} (D extrapolated to a zero swelling step)",
    "D_spread": "1 ((max - min) / |D_extrapolated| over the finite-difference estimates of D)",
    "K_c_uncertainty": "{K}",
    "K_fast_uncertainty": "{K}",
}
# the impact stress's terms (is_*) are filled where the analysis computed them
# (tissue.measure = "impact_stress")
_SHORT = {d.symbol: d.key for d in DAMAGE}
_BASE_RUN = unit_table((F0, SPL), "(unswollen base run)")
GROWTH_COLUMNS = {
    **_BASE_RUN,
    **{f"{d.symbol}_{t}": u.format(d=d.unit, K=d.k_unit) for d in DAMAGE for t, u in _GROWTH_TERMS.items()},
    "wall_s": BY_KEY["wall_s"].unit,
}
# "tissue": a tissue run (to tissue.t_final_h), measured at its last
# completed step (percentages of the volume ratio mu - 1, volume-weighted means).
TISSUE_COLUMNS = {
    "t_reached_h": "h (tissue time of the last completed step)",
    "tissue_steps": "1",
    "voicing_runs": "1",
    "K": "cm^3/erg (the K of eq. 12 used)",
    "psub_pa": f"{PSUB.unit} (compensated p_sub at the last step)",
    **unit_table(TISSUE),
    # a scheduled run ([schedule]; vfedema.tissue.voice_use): empty without one
    "day1_voicing_end_peak_dmu_pct": "% (peak cell at the end of day 1's last voicing block)",
    "day1_voicing_end_mean_dmu_pct": "% (volume mean at the end of day 1's last voicing block)",
    "last_day_voicing_end_peak_dmu_pct": "% (peak cell at the end of the last day's last voicing block)",
    "last_day_end_mean_dmu_pct": "% (volume mean at the end of the last day reached)",
    "recovery_mean_h": "h (last day: after its last voicing block until the mean falls below recovery_fraction of its maximum)",
    "recovery_peak_h": "h (the same for the peak cell)",
    "time_dose_s": "s (time voiced, whole run)",
    "dissipation_dose_erg_cm3": "erg cm^-3 (viscous dissipation integrated over the time voiced, volume mean)",
    "wall_s": BY_KEY["wall_s"].unit,
}
SCHEDULE_COLUMNS = (
    "day1_voicing_end_peak_dmu_pct",
    "day1_voicing_end_mean_dmu_pct",
    "last_day_voicing_end_peak_dmu_pct",
    "last_day_end_mean_dmu_pct",
    "recovery_mean_h",
    "recovery_peak_h",
    "time_dose_s",
    "dissipation_dose_erg_cm3",
)
# "modes": the growth-mode analysis ([modes]; tissue.measure), its leading mode against
# the paper's one direction; K in the unit of 1/measure (cm^3/erg, or cm^2/dyn)
MODES_COLUMNS = {
    **_BASE_RUN,
    "sigma1_re": "measure unit (Re of the leading eigenvalue of G)",
    "sigma1_im": "measure unit (Im of the leading eigenvalue)",
    "residual1": "1 (fresh-matvec residual of mode 1)",
    "additivity1": "1 (the part of residual1 the matvec adds by not being linear: its additivity defect)",
    "critical_K": "1/measure (K_c* = H / Re sigma_1; empty: no K makes a mode grow)",
    "paper_K_c": "1/measure (H / D along the a-priori dmu*, eq. 17)",
    "critical_K_over_paper_K_c": "1",
    "cosine_mode1": "1 (|cos| between mode 1 and dmu*, volume-weighted)",
    "lambda1_fast_per_h": "1/h (Re lambda_1 at Table II's fast K)",
    "lambda1_slow_per_h": "1/h (Re lambda_1 at Table II's slow K)",
    "step_spread": "1 (finite-difference error of a matvec)",
    "matvecs": "1",
    "wall_s": "s",
}
ANALYSES = {"voicing": VOICING_COLUMNS, "growth-rate": GROWTH_COLUMNS, "tissue": TISSUE_COLUMNS, "modes": MODES_COLUMNS}
# analyses by the name a point.json written before the tissue run's rename records
_STORED_NAMES = {"progress": "tissue"}
# analyses that run one point at a time, each using the cores for its own runs
_SERIAL = ("growth-rate", "tissue", "modes")


@dataclass(frozen=True)
class Axis:
    """One swept configuration key (``section.key``) and its values."""

    key: str
    values: tuple


def _number_range(text: str, key: str = "") -> tuple[float, ...]:
    """``start:stop:step`` -> start, start + step, ... up to stop (inclusive when on
    the grid, to a relative 1e-9 of the step); ``key``: the swept key, named in the
    errors. Each of the three must be a finite number."""
    what = f"--vary {key}={text}" if key else f"range {text!r}"
    try:
        start, stop, step = (float(v) for v in text.split(":"))
    except ValueError as exc:
        raise ConfigError(f"{what}: expected start:stop:step with numbers") from exc
    for name, v in (("start", start), ("stop", stop), ("step", step)):
        if not math.isfinite(v):
            raise ConfigError(f"{what}: {name} = {v!r} is not a finite number")
    if step == 0 or (stop - start) / step < 0:
        raise ConfigError(f"{what}: the step must be nonzero and lead from start to stop")
    count = (stop - start) / step  # inf when the span overflows
    if not count < 10_000:
        raise ConfigError(f"{what} has more than 10,000 values")
    n = math.floor(count + 1e-9) + 1
    return tuple(round(start + i * step, 12) for i in range(n))


def parse_axis(item: str) -> Axis:
    """``section.key=v1,v2,...`` (each value a TOML literal, else a string) or
    ``section.key=start:stop:step`` for numbers."""
    section, key, _ = parse_override(item, "--vary")  # checks the section.key=... form
    rhs = item.split("=", 1)[1].strip()
    if not rhs:
        raise ConfigError(f"--vary {item!r}: no values")
    if rhs.count(":") == 2 and "," not in rhs:
        values = _number_range(rhs, f"{section}.{key}")
    else:
        items = [v.strip() for v in rhs.split(",")]
        if not all(items):  # never an empty string value, nor a default
            raise ConfigError(f"--vary {item!r}: an empty value (two commas, or one at an end)")
        values = tuple(parse_override(f"{section}.{key}={v}", "--vary")[2] for v in items)
        bad = [v for v in values if isinstance(v, float) and not math.isfinite(v)]
        if bad:
            raise ConfigError(f"--vary {item!r}: {bad[0]!r} is not a finite number")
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


def sweep_points(
    config, axes: list[Axis], overrides: tuple[str, ...] = (), *, paired: bool = False
) -> list[SweepPoint]:
    """The grid (first axis varying slowest), or with ``paired`` the axes' values taken
    side by side (point i has the i-th value of every axis; e.g. the layer count and size
    factor of a mesh refinement series); each point's configuration checked: a bad key
    or an out-of-range value is refused here, before any run starts."""
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"a key is swept twice: {keys}")
    if any(k.startswith("execution.") for k in keys):
        raise ConfigError(f"--vary {keys}: the execution keys say where runs go, not what they compute")
    lengths = {a.key: len(a.values) for a in axes}
    if paired and len(set(lengths.values())) > 1:
        raise ConfigError(f"a paired sweep needs as many values on every axis: {lengths}")
    combos = zip(*(a.values for a in axes), strict=True) if paired else itertools.product(*(a.values for a in axes))
    points = []
    for i, combo in enumerate(combos):
        sets = tuple(overrides) + tuple(f"{k}={_literal(v)}" for k, v in zip(keys, combo))
        cfg = apply_overrides(config, sets) if isinstance(config, Config) else load_config(config, sets)
        values = {k: getattr(getattr(cfg, k.split(".")[0]), k.split(".")[1]) for k in keys}  # as coerced
        # where the runs go is the sweep's, not the point's: it is no part of the point's identity
        points.append(SweepPoint(i, values, dataclasses.replace(cfg, execution=ExecutionOptions())))
    return points


# ------------------------------------------------------------------ running points
def _growth_summary(report: dict) -> dict:
    base = report["runs"]["base"]
    out = {m.key: base.get(m.key) for m in (F0, SPL)}
    for short, measure in _SHORT.items():
        g = report["measures"].get(measure, {})
        out.update({f"{short}_{t}": g.get(t) for t in _GROWTH_TERMS})
    return out


def _modes_summary(report: dict) -> dict:
    base, a = report.get("base_run", {}), report.get("apriori") or {}
    lam = report.get("lambda_per_h", {})
    out = {m.key: base.get(m.key) for m in (F0, SPL)}
    out["sigma1_re"], out["sigma1_im"] = report["sigma"][0]
    out["residual1"] = report["residuals"][0]
    out["additivity1"] = (report.get("additivity_defects") or [None])[0]
    out["critical_K"] = report.get("critical_K")
    out.update({k: a.get(k) for k in ("paper_K_c", "critical_K_over_paper_K_c", "cosine_mode1")})
    for speed in ("fast", "slow"):
        rates = lam.get(f"table_ii_{speed}")
        out[f"lambda1_{speed}_per_h"] = rates[0][0] if rates else None
    out["step_spread"] = (report.get("noise") or {}).get("step_spread")
    out["matvecs"] = report["cost"]["matvecs"]
    return out


def _tissue_summary(path: Path) -> dict:
    """The tissue run's measures at its last completed step (see TISSUE_COLUMNS)."""
    store = TissueStore(path)
    d = store.read_all()
    t = float(d["t_h"][-1])
    out = {"t_reached_h": t, "tissue_steps": len(d["t_h"]) - 1, "voicing_runs": int(sum(d["runs"]))}
    out["K"] = float(store.attrs().get("K", float("nan")))
    stats = statistics_at(d, t).items()
    # NaN (an error bar that was not computed) as None: a JSON table reads back equal
    out.update({k: None if v != v else v for k, v in stats if k not in ("t_h", "peak_region")})
    out.update(_voice_use_columns(d))
    return out


def _voice_use_columns(d) -> dict:
    """The schedule columns of TISSUE_COLUMNS of a stored tissue run ``d`` (None without a schedule)."""
    from .tissue.voice_use import voice_use_report

    out = dict.fromkeys(SCHEDULE_COLUMNS)
    rep = voice_use_report(d)
    if rep is None or not rep["days"]:
        return out
    first, last = rep["days"][0], rep["days"][-1]

    def at(day, where, key):
        return (day.get(where) or {}).get(key)

    out["day1_voicing_end_peak_dmu_pct"] = at(first, "end_of_voicing", "peak_dmu_pct")
    out["day1_voicing_end_mean_dmu_pct"] = at(first, "end_of_voicing", "mean_dmu_pct")
    out["last_day_voicing_end_peak_dmu_pct"] = at(last, "end_of_voicing", "peak_dmu_pct")
    out["last_day_end_mean_dmu_pct"] = at(last, "end_of_day", "mean_dmu_pct")
    out["recovery_mean_h"] = (last.get("recovery_h") or {}).get("mean")
    out["recovery_peak_h"] = (last.get("recovery_h") or {}).get("peak")
    out["time_dose_s"] = rep["doses"]["time_dose_s"]
    out["dissipation_dose_erg_cm3"] = rep["doses"]["dissipation_dose_erg_cm3"]
    return out


def _start_tissue(cfg, out_dir: Path, executor: Executor):
    """Run the tissue run, or resume it if this point's earlier run was killed."""
    store = TissueStore(tissue_file(out_dir))
    resume = store.exists()
    if resume and store.n_steps() and store.attrs().get("config") != to_toml(cfg):
        raise ConfigError(f"{store.path} holds a tissue run of another configuration; use a new output directory")
    run_tissue(cfg, out_dir, resume=resume, executor=executor)


def _finish_point(out_dir: str | Path, rec: dict, summary: dict, wall_s: float, cfg_toml: str) -> dict:
    rec["summary"] = summary
    rec["wall_s"] = wall_s
    rec["config_toml"] = cfg_toml
    write_json(Path(out_dir) / "point.json", rec)  # written last: the point is done
    return rec


def run_point(cfg_toml: str, out_dir: str, values: dict, index: int, analysis: str, executor: Executor) -> dict:
    """One growth-rate or tissue sweep point, driven from here with its voicing runs on
    ``executor``: a growth-rate analysis (``growth_rate.json``, ``growth_rate.h5``) or a
    tissue run (``tissue.h5``, ``tissue.xdmf``; a point killed part-way resumes from its
    last step). A voicing point is :func:`voicing_point` on the executor and
    :func:`write_voicing_point` here. Writes ``point.json`` last and returns that record."""
    cfg = config_from_toml(cfg_toml, f"sweep point {index}")
    t0 = time.perf_counter()
    rec = {"index": index, "values": values, "analysis": analysis, "status": "complete", "message": ""}
    try:
        if analysis == "growth-rate":
            summary = _growth_summary(growth_rate_case(cfg, out_dir, executor=executor))
        elif analysis == "modes":
            report = modes_case(cfg, out_dir, executor=executor)
            summary = _modes_summary(report)
            if report["status"] != "converged":
                rec.update(status="not converged", message=report.get("note", ""))
        elif analysis == "tissue":
            _start_tissue(cfg, Path(out_dir), executor)
            summary = _tissue_summary(tissue_file(out_dir))
        else:
            raise ConfigError(f"sweep analysis {analysis!r} is not driven point by point")
    except NewtonError as exc:  # no swollen static state to start from
        summary = {"steps": 0}
        rec.update(status="failed", message=f"static state: {exc}")
    except CompensationError as exc:  # a tissue run that stopped: its steps so far are results
        summary = _tissue_summary(tissue_file(out_dir))
        rec.update(status="stopped", message=str(exc))
    except ExecutionError:  # the executor is gone: the sweep stops, this point stays to do
        raise
    except RuntimeError as exc:  # a run of the growth-rate analysis failed, or a tissue run could not start
        summary = {}
        rec.update(status="failed", message=str(exc))
    return _finish_point(out_dir, rec, summary, time.perf_counter() - t0, cfg_toml)


def voicing_point(cfg_toml: str, mesh, mu) -> dict:
    """A voicing sweep point as an executor task: the run in a scratch directory of the
    worker, its files sent back as bytes (the worker needs no access to the sweep's
    directory). ``{"status", "message", "summary", "files", "wall_s"}``."""
    cfg = config_from_toml(cfg_toml, "sweep point")
    t0 = time.perf_counter()
    status, message = "complete", ""
    with tempfile.TemporaryDirectory(prefix="vfedema-point-") as tmp:
        try:
            summary = run_voicing_case(cfg, tmp, mesh=mesh, mu=mu).summary
        except VoicingFailed as exc:  # stopped early: its measures cover only part of the run
            summary = {"steps": exc.partial.summary.get("steps", 0)}
            status, message = "failed", str(exc)
        except NewtonError as exc:  # no swollen static state to start from
            summary = {"steps": 0}
            status, message = "failed", f"static state: {exc}"
        files = {p.name: p.read_bytes() for p in sorted(Path(tmp).iterdir()) if p.is_file()}
    return {
        "status": status,
        "message": message,
        "summary": summary,
        "files": files,
        "wall_s": time.perf_counter() - t0,
    }


def write_voicing_point(out_dir: str | Path, done: dict, values: dict, index: int, cfg_toml: str) -> dict:
    """The files of a :func:`voicing_point` written into ``out_dir`` (each atomically),
    then its ``point.json``; that record."""
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    for name, data in done["files"].items():
        with atomic_path(out_dir / name) as tmp:
            tmp.write_bytes(data)
    rec = {
        "index": index,
        "values": values,
        "analysis": "voicing",
        "status": done["status"],
        "message": done["message"],
    }
    wall_s = done["wall_s"] + time.perf_counter() - t0  # the run and the writing of its files
    return _finish_point(out_dir, rec, done["summary"], wall_s, cfg_toml)


def _same_configuration(stored: str | None, cfg_toml: str, analysis: str | None = None) -> bool:
    """Whether a stored point's configuration is ``cfg_toml``'s: the same text, or, read
    by today's code (a key added since then takes the value it ran with,
    :func:`~vfedema.config.config_from_toml`), the same configuration. With ``analysis``
    (``vfedema.reads.ANALYSES``), keys it reads in neither configuration
    (:func:`vfedema.reads.unread`) and the execution keys (where runs go, not what they
    compute) may differ: a default changed since, of a key the point never read (e.g.
    ``tissue.tol`` for an Euler tissue run), does not make it another point."""
    if stored == cfg_toml:
        return True
    if not isinstance(stored, str):
        return False
    try:
        old, new = config_from_toml(stored), config_from_toml(cfg_toml)
    except ConfigError:
        return False
    if analysis is None:
        return old == new
    from .reads import unread

    return all(
        key.startswith("execution.")
        or (unread(old, analysis, key) is not None and unread(new, analysis, key) is not None)
        for key, _, _ in config_differences(old, new)
    )


def _done(point_dir: Path, cfg_toml: str, analysis: str) -> dict | None:
    f = point_dir / "point.json"
    if not f.exists():
        return None
    from .io.checked import read_json

    rec = read_json(f, "sweep point record")
    rec["analysis"] = _STORED_NAMES.get(rec.get("analysis", ""), rec.get("analysis", ""))
    if rec["analysis"] != analysis or not _same_configuration(rec.get("config_toml"), cfg_toml, analysis):
        raise ConfigError(
            f"{point_dir} holds a point of a different sweep (its configuration or analysis differs); "
            "use a new output directory, or remove that one"
        )
    return rec


def _per_point(analysis: str, cfg: Config) -> int:
    """The voicing runs one point keeps in flight."""
    if analysis == "growth-rate":
        return runs_side_by_side(cfg)
    if analysis == "tissue":
        return cfg.compensation.width(cfg.voicing.start == "warm")
    if analysis == "modes":
        return 2 if cfg.modes.difference == "central" else 1
    return 1


def _run_voicing_points(todo, out_dir: Path, executor: Executor, meshes, mus, on_done, task=voicing_point) -> None:
    """Voicing points as executor tasks (``task``, of :func:`voicing_point`'s signature),
    side by side; each written here as it comes back."""
    futs = {}
    for p, t in todo:
        futs[executor.submit(task, t, meshes[p.config.mesh], mus[p.index])] = (p, t)
    for f in executor.as_completed(list(futs)):
        p, t = futs[f]
        on_done(write_voicing_point(out_dir / "points" / p.name, f.result(), p.values, p.index, t))


def _drive_points(todo, out_dir: Path, analysis: str, executor: Executor, on_done) -> None:
    """Growth-rate or tissue points driven from here: one at a time when the executor
    has room for one point's runs, else as many side by side as it has room for (threads
    of this process that submit runs, wait and write files)."""
    if not todo:
        return
    drivers = max(1, executor.width // max(1, _per_point(analysis, todo[0][0].config)))
    if drivers == 1 or len(todo) == 1:
        for p, t in todo:
            on_done(run_point(t, str(out_dir / "points" / p.name), p.values, p.index, analysis, executor))
        return
    import concurrent.futures as cf

    threads = cf.ThreadPoolExecutor(max_workers=min(drivers, len(todo)), thread_name_prefix="vfedema-point")
    try:
        futs = [
            threads.submit(run_point, t, str(out_dir / "points" / p.name), p.values, p.index, analysis, executor)
            for p, t in todo
        ]
        pending = set(futs)
        while pending:  # short waits, so that Ctrl-C reaches this thread
            done, pending = cf.wait(pending, timeout=0.5, return_when=cf.FIRST_COMPLETED)
            for f in done:
                on_done(f.result())
    except BaseException:
        executor.cancel_all()  # the drivers' waiting runs end; no new point starts
        raise
    finally:
        threads.shutdown(wait=True, cancel_futures=True)


def run_sweep(
    config,
    axes: list[Axis],
    out_dir: str | Path,
    *,
    overrides: tuple[str, ...] = (),
    analysis: str = "voicing",
    workers: int | None = None,
    executor: Executor | None = None,
    scheduler: str | None = None,
    announce=None,
    progress: Progress | None = None,
    paired: bool = False,
    meshes: dict | None = None,
    task=voicing_point,
) -> dict:
    """Run every point of the grid (``paired``: of the axes side by side, see
    :func:`sweep_points`) not yet done in ``out_dir``; write the table. ``meshes``: meshes
    already built, by mesh configuration (the others are built here).

    ``analysis``: ``"voicing"`` (one run per point, points side by side),
    ``"growth-rate"``, ``"tissue"`` or ``"modes"`` (one analysis or tissue run per point,
    each with its own voicing runs side by side). The runs go to ``executor``, else to one
    opened for the sweep (``scheduler``, ``workers`` and the configuration's
    ``[execution]``; :func:`vfedema.execution.open_executor`, which ``announce(text)``
    hears). ``progress(task, done, total)``, if given, hears of the
    points done. ``task``: what runs a voicing point on the executor (:func:`voicing_point`,
    or a stand-in of its signature, e.g. an analytic function of the point's configuration).
    Returns the ``sweep.json`` content (axes, units, one record per point)."""
    if not axes:
        raise ConfigError("a sweep needs at least one --vary section.key=values")
    if analysis not in ANALYSES:
        raise ConfigError(f"sweep analysis {analysis!r}: expected one of {sorted(ANALYSES)}")
    out_dir = Path(out_dir)
    base = config if isinstance(config, Config) else load_config(config, overrides)
    points = sweep_points(config, axes, overrides, paired=paired)
    _check_read(points, axes, analysis)
    tomls = [to_toml(p.config) for p in points]
    records: dict[int, dict] = {}
    todo = []
    for p, t in zip(points, tomls):
        rec = _done(out_dir / "points" / p.name, t, analysis)
        if rec is None:
            todo.append((p, t))
        else:
            records[p.index] = rec
    given = meshes or {}
    meshes = {mc: given.get(mc) or mesh_from_config(mc) for mc in {p.config.mesh for p, _ in todo}}  # once each
    # a bad swelling field is an input error, found before any run
    mus = {p.index: swelling_from_config(p.config.swelling, meshes[p.config.mesh]) for p, _ in todo}
    t0 = time.perf_counter()

    def point_done(rec: dict | None = None) -> None:
        if rec is not None:
            records[rec["index"]] = rec
        if progress is not None:
            progress(SWEEP_TASK, len(records), len(points))

    point_done()
    if todo:
        needed = sum(_per_point(analysis, p.config) for p, _ in todo)
        with _executor(executor, base.execution, scheduler, workers, needed, announce) as ex:
            if analysis in _SERIAL:
                _drive_points(todo, out_dir, analysis, ex, point_done)
            else:
                _run_voicing_points(todo, out_dir, ex, meshes, mus, point_done, task)
    out = {
        "analysis": analysis,
        "axes": {a.key: list(a.values) for a in axes},
        "paired": paired,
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


def _check_read(points: list[SweepPoint], axes: list[Axis], analysis: str) -> None:
    """A swept key that the analysis reads at none of the points (:mod:`vfedema.reads`)
    is refused: every point would be the same run."""
    from .reads import unread_message

    for a in axes:
        why = [unread_message(p.config, analysis, a.key) for p in points]
        if all(why):
            raise ConfigError(f"--vary {a.key}: {why[0]}; every point would be the same run")


def _executor(executor, options, scheduler, workers, needed, announce):
    """``executor`` as a context that leaves it open, or a new one for this sweep."""
    import contextlib

    if executor is not None:
        return contextlib.nullcontext(executor)
    return open_executor(options, scheduler=scheduler, workers=workers, needed=needed, announce=announce)
