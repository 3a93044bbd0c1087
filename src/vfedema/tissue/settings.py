"""Parameters of the tissue time scale (tissue ODE, compensation, growth-rate analysis):
plain data, no JAX or numba, so that :mod:`vfedema.config` can import it cheaply."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

# the damage measures dbar of eq. (12) can be, by their field names: the paper's two
# (eqs. 7-8, erg cm^-3 s^-1) and the impact stress (the time-averaged contact pressure
# per cell, dyn/cm^2: voicing.contact.impact_map), which the paper names as the usual one
PAPER_MEASURES = ("viscous_dissipation", "strain_energy_rate")
MEASURES = (*PAPER_MEASURES, "impact_stress")
# the unit of each measure, and of K (K dbar is read as a rate per hour, as in Table II)
MEASURE_UNITS = {
    "viscous_dissipation": "erg cm^-3 s^-1",
    "strain_energy_rate": "erg cm^-3 s^-1",
    "impact_stress": "dyn cm^-2",
}
K_UNITS = {"viscous_dissipation": "cm^3/erg", "strain_energy_rate": "cm^3/erg", "impact_stress": "cm^2/dyn"}
# tissue.K_from -> the GrowthRate field it reads ("" = use tissue.K as given)
K_FROM = {"": None, "fast": "K_fast", "slow": "K_slow", "critical": "K_c"}


FORCINGS = ("damage", "damage-change")
INTEGRATORS = ("euler", "adaptive")
ERROR_NORMS = ("rms", "max")
CORRECTORS = ("trapezoid", "none")


@dataclass(frozen=True)
class TissueParameters:
    """The tissue time-scale model, paper eq. (12): d mu/dt = K dbar - H (mu - 1) per cell
    (t in hours; K dbar is read as a rate per hour, Table II), its damage measure, how K
    is chosen, and the integrator of mu over tissue time (:mod:`.ode`).

    With ``K_from`` K comes from the growth-rate analysis of this very configuration
    (eq. 17), which is how the paper defines its cases. That analysis swells the cover
    only, so its K is the cover's (``K_cover`` must then be unset) and its rates use
    ``H_cover``. ``forcing = "damage-change"`` is the perturbation dynamics about the
    unswollen fold, for which mu = 1 is a fixed point and eqs. (13)-(16) without their
    forcing term are the linearisation: a run started along a growth mode v (``vfedema
    modes``) grows at lambda = K sigma - H.
    """

    K: float = 1.2e-5
    """[cm^3/erg] Damage sensitivity K of eq. (12) (cm^2/dyn for the impact stress); 1.2e-5: Table II's fast
    viscous-dissipation case. Ignored with K_from."""
    H: float = math.log(2.0) / 5.0
    """[1/h] Healing rate H of eq. (12): ln 2 / 5 h, a 5 h half-life (Sec. II B)."""
    measure: str = "viscous_dissipation"
    """[-] "viscous_dissipation" | "strain_energy_rate" | "impact_stress": the damage rate dbar (eqs. 7, 8, or
    the time-averaged contact pressure per cell)."""
    dt_max_h: float = 1.0
    """[h] Longest tissue step, either integrator (the paper's 1 h)."""
    dmu_max: float = 0.05
    """[1] Euler rule: the largest change of mu in any cell per step, dt = min(dt_max_h, dmu_max / max|d mu/dt|)
    (the paper's 5%; also the adaptive integrator's first step)."""
    t_final_h: float = 0.16
    """[h] Tissue time at which the run ends."""
    K_from: str = ""
    """[-] "" | "fast" | "slow" | "critical": K as given (""), or K_fast (lambda = growth.lambda_fast), K_slow
    (lambda = growth.lambda_slow) or K_c (lambda = 0) of the growth-rate analysis, eq. (17)."""
    K_cover: float | None = None
    """[cm^3/erg] K of the cover layer (unset: K, or with K_from the analysis's K)."""
    K_body: float | None = None
    """[cm^3/erg] K of the body layer (unset: K, or with K_from the analysis's K)."""
    H_cover: float | None = None
    """[1/h] H of the cover layer (unset: H); the growth-rate analysis uses it."""
    H_body: float | None = None
    """[1/h] H of the body layer (unset: H)."""
    forcing: str = "damage"
    """[-] "damage" | "damage-change": K dbar (eq. 12), or K (dbar - dbar_1) with dbar_1 the unswollen fold's damage
    at the nominal p_sub (needs compensation.target = "unswollen")."""
    integrator: str = "euler"
    """[-] "euler" | "adaptive": the paper's forward Euler (steps by dmu_max), or AB2 with a local error
    estimate per step held below tol."""
    tol: float = 2e-4
    """[1] Adaptive integrator: tolerance on each step's local error in mu (absolute; AB2's estimate, of which the
    corrected swelling's error is about 1/5), in the norm error_norm."""
    error_norm: str = "rms"
    """[-] "rms" | "max": the adaptive integrator's error norm, volume-weighted RMS over cells or max over cells."""
    corrector: str = "trapezoid"
    """[-] "trapezoid" | "none": the adaptive integrator's accepted mu, the trapezoidal rule's through the new rate
    (predictor-corrector, one run per step; local error about 1/5 of AB2's, which tol still bounds), or AB2's (the
    swelling the run was made at)."""
    safety: float = 0.8
    """[1] Adaptive integrator: the step-size controller's safety factor, h_new = h safety (tol / err)^(1/(p+1)),
    in (0, 1]: lower aims further below tol, with fewer rejected steps and more steps (0.9 before 0.8 was chosen)."""
    early_reject: float = 1.5
    """[1] Adaptive integrator: a step whose local error, estimated after a round of its compensation from the damage
    interpolated to the target SPL, exceeds early_reject x tol is rejected then, without finishing the compensation
    (0: never; else >= 1)."""

    def __post_init__(self):
        for name, allowed in (
            ("integrator", INTEGRATORS),
            ("error_norm", ERROR_NORMS),
            ("corrector", CORRECTORS),
            ("forcing", FORCINGS),
            ("K_from", K_FROM),
            ("measure", MEASURES),
        ):
            if getattr(self, name) not in allowed:
                raise ParameterError(f"tissue.{name} = {getattr(self, name)!r} must be one of {list(allowed)}")
        if not self.tol > 0:
            raise ParameterError(f"tissue.tol = {self.tol} must be > 0 (an absolute error in mu)")
        if not 0 < self.safety <= 1:
            raise ParameterError(
                f"tissue.safety = {self.safety} must be in (0, 1] (the step controller's safety factor)"
            )
        if not (self.early_reject == 0 or self.early_reject >= 1):
            raise ParameterError(
                f"tissue.early_reject = {self.early_reject} must be 0 (off) or >= 1 (a multiple of tissue.tol: "
                "below tol a step must finish its compensation)"
            )
        if not self.K >= 0:
            raise ParameterError(f"tissue.K = {self.K} must be >= 0 (cm^3/erg)")
        if not self.H >= 0:
            raise ParameterError(f"tissue.H = {self.H} must be >= 0 (1/h)")
        if not (self.dt_max_h > 0 and self.dmu_max > 0 and self.t_final_h >= 0):
            raise ParameterError("tissue.dt_max_h, tissue.dmu_max must be > 0 and tissue.t_final_h >= 0")
        for name in ("K_cover", "K_body", "H_cover", "H_body"):
            v = getattr(self, name)
            if v is not None and not v >= 0:
                unit = "cm^3/erg" if name[0] == "K" else "1/h"
                raise ParameterError(f"tissue.{name} = {v} must be >= 0 ({unit})")
        if self.K_from and self.K_cover is not None:
            raise ParameterError(
                f"tissue.K_cover = {self.K_cover} and tissue.K_from = {self.K_from!r} both set the cover's K: "
                "unset one (with K_from, the growth-rate analysis gives K_cover)"
            )

    def layer(self, name: str, K: float) -> tuple[float, float]:
        """(K in cm^3/erg, H in 1/h) of layer ``name`` ("cover" or "body"): its own
        values where set, else the single K ``K`` (``tissue.K`` or the growth-rate
        analysis's) and ``tissue.H``."""
        own_K, own_H = (self.K_cover, self.H_cover) if name == "cover" else (self.K_body, self.H_body)
        return (K if own_K is None else own_K), (self.H if own_H is None else own_H)

    @property
    def H_swelling(self) -> float:
        """The healing rate (1/h) of the cover, where the growth-rate analysis swells."""
        return self.layer("cover", self.K)[1]

    def cell_rates(self, K: float, cover: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K per cell in cm^3/erg, H per cell in 1/h) of eq. (12) for the single K
        ``K`` and the cover mask ``cover`` (n_cells,): :meth:`layer` of each cell's layer."""
        cover = np.asarray(cover, dtype=bool)
        (kc, hc), (kb, hb) = self.layer("cover", K), self.layer("body", K)
        return np.where(cover, float(kc), float(kb)), np.where(cover, float(hc), float(hb))


COMPENSATION_TARGETS = ("start", "unswollen")


@dataclass(frozen=True)
class CompensationOptions:
    """The compensation (paper Sec. II A 2, :mod:`.compensation`): the subglottal pressure
    at which the swollen fold's radiated p_rms (its SPL) matches a target, found by a
    secant / regula-falsi search of voicing runs, several side by side per round where
    there is room. The search, and so the numbers, depend on ``workers``, not on where
    the runs go."""

    dp_fd_pa: float = 10.0
    """[Pa] p_sub step of the first slope by a forward difference (first_slope = "difference"), and the spread
    of the first round's side-by-side trial runs."""
    tol_pa: float = 1e-4
    """[Pa] Tolerance on p_rms: a run within it of the target is accepted."""
    max_iter: int = 10
    """[1] Voicing runs one compensation may spend before it fails."""
    psub_min_pa: float = 50.0
    """[Pa] Lowest trial p_sub (the search clamps to [psub_min_pa, psub_max_pa])."""
    psub_max_pa: float = 3000.0
    """[Pa] Highest trial p_sub."""
    workers: int = 0
    """[1] Voicing runs per round of the search (0: one with warm starts, else 2; 1: the plain secant search)."""
    fail_gap_pa: float = 5.0
    """[Pa] Narrowest gap searched below a p_sub whose voicing run fails, before the target is declared unreachable."""
    target: str = "start"
    """[-] "start" | "unswollen": hold the p_rms of the run's start state at voicing.psub_pa (the paper's, whose
    runs start unswollen), or that of the unswollen fold (mu = 1), also compensating step 0 if [swelling] swells it."""
    first_slope: str = "difference"
    """[-] "difference" | "proportional": the first slope, without one known and one run a round: a run at
    p_sub + dp_fd_pa (the reference code's), or p_rms / p_sub (one run fewer, but it can take the search astray)."""
    early_stop: float = 1.25
    """[1] A trial run ("periods" runs only) whose p_rms over its first 8 or more settled cycles misses the target
    by more than early_stop x tol_pa stops there: it cannot be the one accepted (0: never; else > 1)."""

    def __post_init__(self):
        if not (self.early_stop == 0 or self.early_stop > 1):
            raise ParameterError(
                f"compensation.early_stop = {self.early_stop} must be 0 (off) or > 1 (a multiple of tol_pa "
                "beyond which a trial run stops: within the tolerance a run must run to its end)"
            )
        if self.first_slope not in ("proportional", "difference"):
            raise ParameterError(
                f"compensation.first_slope = {self.first_slope!r} must be 'proportional' or 'difference'"
            )
        if self.target not in COMPENSATION_TARGETS:
            raise ParameterError(f"compensation.target = {self.target!r} must be one of {list(COMPENSATION_TARGETS)}")
        if not (self.dp_fd_pa > 0 and self.tol_pa > 0 and self.max_iter >= 1 and self.fail_gap_pa > 0):
            raise ParameterError("compensation.dp_fd_pa, tol_pa, fail_gap_pa must be > 0 and max_iter >= 1")
        if not 0 < self.psub_min_pa < self.psub_max_pa:
            raise ParameterError("compensation: need 0 < psub_min_pa < psub_max_pa")
        if self.workers < 0:
            raise ParameterError(f"compensation.workers = {self.workers} must be >= 0 (0 = automatic)")

    def width(self, warm: bool) -> int:
        """Voicing runs per round of the compensation search; ``warm``: its runs start
        from the last accepted run's end (``voicing.start = "warm"``)."""
        return self.workers or (1 if warm else 2)


def forcing_target_problem(tissue: TissueParameters, compensation: CompensationOptions) -> str | None:
    """Why ``tissue.forcing`` and ``compensation.target`` do not go together, or None:
    "damage-change" (the perturbation dynamics about the unswollen fold) needs the
    unswollen fold's loudness as the target."""
    if tissue.forcing == "damage-change" and compensation.target != "unswollen":
        return (
            "tissue.forcing = 'damage-change' needs compensation.target = 'unswollen' (got "
            f"{compensation.target!r}): the perturbation dynamics about the unswollen fold hold its loudness"
        )
    return None


@dataclass(frozen=True)
class GrowthParameters:
    """The growth-rate analysis (paper Sec. II C, eqs. 13-17, :mod:`.growth`): finite
    differences of the damage and p_rms in p_sub and along an a-priori swelling dmu*
    (cover only, proportional to the unswollen damage), which give D and from it the K of
    a chosen growth rate lambda, K = (lambda + H) / D."""

    cover_volume_increase: float = 0.01
    """[1] Size of dmu*: the fraction by which it raises the cover volume (the paper's 1%)."""
    dpsub_pa: float = 10.0
    """[Pa] p_sub step of the finite difference in p_sub (400 against 410 Pa)."""
    lambda_fast: float = 1.0
    """[1/h] Growth rate lambda of the "fast" cases, whose K is K_fast (1/h, Sec. II C)."""
    lambda_slow: float = -0.1
    """[1/h] Growth rate lambda of the "slow" cases, whose K is K_slow (-0.1/h, Sec. II C)."""
    difference: str = "forward"
    """[-] "forward" | "central": the derivatives in swelling by forward differences (the paper's) or central ones
    (one more run at 1 - dmu*)."""
    dmu_peak_max: float = 0.2
    """[1] Impact stress only: the largest a-priori swelling of a cell (volume-ratio increase); its dmu*, which
    lives in a few cells, is scaled down to it."""
    error_bars: bool = True
    """[-] Give the terms an uncertainty from runs at +-dmu* and +-dmu*/2 (four estimates, their spread and the
    extrapolation to a zero step); the reported terms stay those of difference at dmu*."""

    def apriori_size(self, measure: str = "impact_stress") -> tuple[float, float | None]:
        """(cover volume increase, peak cap or None) of the a-priori swelling dmu* of
        ``measure``: the paper's two measures take the paper's dmu* as it defines it
        (+``cover_volume_increase`` of the cover volume, whatever its peak: a cap would
        shrink the finite-difference step of the research code's strain energy rate,
        whose dmu* peaks above 0.2, and move its D); the impact stress, which lives in a
        few cells, is capped at ``dmu_peak_max``."""
        return self.cover_volume_increase, (None if measure in PAPER_MEASURES else self.dmu_peak_max)

    def __post_init__(self):
        if self.difference not in ("forward", "central"):
            raise ParameterError(f"growth.difference = {self.difference!r} must be 'forward' or 'central'")
        if not 0 < self.cover_volume_increase < 0.5:
            raise ParameterError(f"growth.cover_volume_increase = {self.cover_volume_increase} must be in (0, 0.5)")
        if not self.dpsub_pa > 0:
            raise ParameterError(f"growth.dpsub_pa = {self.dpsub_pa} must be > 0")
        if not 0 < self.dmu_peak_max <= 2.0:
            raise ParameterError(f"growth.dmu_peak_max = {self.dmu_peak_max} must be in (0, 2]")


# the cells a growth-mode analysis perturbs (and whose damage it reads)
MODE_REGIONS = ("cover", "body", "all", "cover-interior")


@dataclass(frozen=True)
class ModesOptions:
    """The growth-mode analysis (``vfedema modes``): the leading eigenpairs of the
    compensated damage Jacobian G on the cells of a region, by ARPACK, each matvec one
    voicing run (forward) or two (central) at the swelling 1 +- s v; s v has the
    volume-weighted norm of the growth-rate analysis's dmu* times ``step``, and no cell
    changes by more than ``growth.dmu_peak_max``."""

    count: int = 4
    """[1] Leading eigenpairs computed."""
    region: str = "cover"
    """[-] "cover" | "body" | "all" | "cover-interior": the cells perturbed and read (cover-interior: the cover less
    the cells the collision reaches in the base run)."""
    tol: float = 0.1
    """[1] ARPACK's relative tolerance on the eigenpairs."""
    max_matvecs: int = 60
    """[1] Most matvecs (Jacobian products, each one or two voicing runs) ARPACK may take; at least count + 5."""
    difference: str = "central"
    """[-] "central" | "forward": each matvec from runs at 1 + s v and 1 - s v, or from 1 + s v and the base run."""
    step: float = 1.0
    """[1] Size of the perturbation s v relative to the growth-rate analysis's dmu* (1: the same norm)."""

    def __post_init__(self):
        if self.region not in MODE_REGIONS:
            raise ParameterError(f"modes.region = {self.region!r} must be one of {list(MODE_REGIONS)}")
        if self.difference not in ("forward", "central"):
            raise ParameterError(f"modes.difference = {self.difference!r} must be 'forward' or 'central'")
        if self.count < 1:
            raise ParameterError(f"modes.count = {self.count} must be >= 1")
        if not (self.tol > 0 and self.step > 0):
            raise ParameterError("modes.tol and modes.step must be > 0")
        if self.max_matvecs < self.count + 5:
            raise ParameterError(f"modes.max_matvecs = {self.max_matvecs} must be >= modes.count + 5")


@dataclass(frozen=True)
class Block:
    """One block of a day's voice use."""

    hours: float
    """[h] Duration of the block (> 0)."""
    duty: float = 1.0
    """[1] Fraction of the block spent voicing, relative to the duty K contains (0: rest; 0-1)."""
    loudness_db: float = 0.0
    """[dB] SPL above the speaker's unswollen target while voicing (e.g. +6 dB for a noisy room)."""

    def __post_init__(self):
        if not (math.isfinite(self.hours) and self.hours > 0):
            raise ParameterError(f"schedule block hours = {self.hours!r} must be a finite number > 0 (h)")
        if not (math.isfinite(self.duty) and 0.0 <= self.duty <= 1.0):
            raise ParameterError(f"schedule block duty = {self.duty!r} must lie in [0, 1]")
        if not (math.isfinite(self.loudness_db) and -40.0 <= self.loudness_db <= 40.0):
            raise ParameterError(f"schedule block loudness_db = {self.loudness_db!r} must lie in [-40, 40] dB")

    @property
    def rest(self) -> bool:
        return self.duty == 0.0


BLOCK_KEYS = ("hours", "duty", "loudness_db")


def block_from_table(i: int, table) -> Block:
    """Block ``i`` of ``schedule.blocks`` from its TOML table (``{hours = 2.0, duty =
    0.3, loudness_db = 6.0}``; ``duty`` defaults to 1, ``loudness_db`` to 0); a
    :class:`~vfedema.errors.ParameterError` naming the block and key for anything else."""
    if isinstance(table, Block):
        return table
    where = f"schedule.blocks[{i}]"
    if not isinstance(table, dict):
        raise ParameterError(f"{where} = {table!r} must be a table such as {{hours = 2.0, duty = 0.3}}")
    bad = [k for k in table if k not in BLOCK_KEYS]
    if bad:
        raise ParameterError(f"{where} has unknown key(s) {bad}; allowed: {list(BLOCK_KEYS)}")
    if "hours" not in table:
        raise ParameterError(f"{where} has no hours (its duration in h)")
    kw = {}
    for k, v in table.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParameterError(f"{where}.{k} = {v!r} must be a number")
        kw[k] = float(v)
    try:
        return Block(**kw)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


@dataclass(frozen=True)
class ScheduleOptions:
    """The ``[schedule]`` section: a day of voicing and rest blocks, repeated for a
    number of days. No blocks (the default): the paper's continuous voicing."""

    blocks: tuple[Block, ...] = ()
    """[-] The day's blocks in order, each {hours (h), duty (0-1, 0: rest), loudness_db (dB)}; empty: continuous
    voicing, as the paper."""
    days: int = 1
    """[1] How many times the day of blocks repeats."""
    duty: float | None = None
    """[1] If set: the duty of every voicing block (a block with duty 0 stays rest), e.g. for a sweep."""
    loudness_db: float | None = None
    """[dB] If set: the loudness of every voicing block, e.g. for a sweep."""
    recovery_fraction: float = 0.1
    """[1] Recovery time: how long after a day's last voicing block the swelling falls below this fraction of
    its maximum of that day."""

    def __post_init__(self):
        blocks = tuple(block_from_table(i, b) for i, b in enumerate(self.blocks))
        object.__setattr__(self, "blocks", blocks)
        if isinstance(self.days, bool) or not isinstance(self.days, int) or self.days < 1:
            raise ParameterError(f"schedule.days = {self.days!r} must be an integer >= 1")
        if self.duty is not None and not (math.isfinite(self.duty) and 0.0 < self.duty <= 1.0):
            raise ParameterError(f"schedule.duty = {self.duty!r} must lie in (0, 1] (rest blocks keep duty 0)")
        if self.loudness_db is not None and not (math.isfinite(self.loudness_db) and -40 <= self.loudness_db <= 40):
            raise ParameterError(f"schedule.loudness_db = {self.loudness_db!r} must lie in [-40, 40] dB")
        if not 0.0 < self.recovery_fraction < 1.0:
            raise ParameterError(f"schedule.recovery_fraction = {self.recovery_fraction!r} must lie in (0, 1)")

    @property
    def active(self) -> bool:
        """Whether a schedule is given (else the tissue run voices continuously)."""
        return bool(self.blocks)

    def effective_blocks(self) -> tuple[Block, ...]:
        """The blocks with the section's ``duty`` and ``loudness_db`` overrides applied."""
        out = []
        for b in self.blocks:
            duty = b.duty if (b.rest or self.duty is None) else self.duty
            loud = b.loudness_db if self.loudness_db is None else self.loudness_db
            out.append(Block(b.hours, duty, loud))
        return tuple(out)
