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


@dataclass(frozen=True)
class TissueParameters:
    """K (cm^3/erg, Table II; for the impact stress cm^2/dyn), H (1/h), measure, Euler
    step limits, final time (h), the integrator and its tolerance.

    ``K_from``: "" (use ``K``), or "fast", "slow", "critical": take K from the
    growth-rate analysis of this very configuration (eq. 17; K_fast gives
    lambda = growth.lambda_fast, K_slow lambda = growth.lambda_slow, K_c lambda = 0),
    which is how the paper defines its cases. ``K`` is then ignored.

    ``K_cover``, ``K_body`` (cm^3/erg) and ``H_cover``, ``H_body`` (1/h): K and H per
    layer (the paper's discussion expects both to differ between cover and body);
    unset (None), a layer takes the single ``K`` and ``H``. The growth-rate analysis
    swells the cover only, so its rates use H_cover and its K (K_c, K_fast, K_slow) is
    the cover's: with ``K_from`` that K is K_cover (which must then be unset), and
    K_body is its own value if set, else the same K.

    ``forcing``: "damage" (eq. 12: d mu/dt = K dbar - H (mu - 1)) or "damage-change"
    (d mu/dt = K (dbar - dbar_1) - H (mu - 1), dbar_1 the unswollen fold's damage at
    the nominal p_sub): the perturbation dynamics about the unswollen state, for which
    mu = 1 is a fixed point and eqs. (13)-(16) without their forcing term K dbar_1 are
    the linearisation; a run started at 1 + eps v along a growth mode v (``vfedema
    modes``) then grows at lambda = K sigma - H. It needs ``compensation.target =
    "unswollen"`` (the loudness of that linearisation).
    """

    K: float = 1.2e-5
    H: float = math.log(2.0) / 5.0
    measure: str = "viscous_dissipation"
    dt_max_h: float = 1.0
    dmu_max: float = 0.05
    t_final_h: float = 0.16
    K_from: str = ""
    K_cover: float | None = None
    K_body: float | None = None
    H_cover: float | None = None
    H_body: float | None = None
    forcing: str = "damage"
    # the tissue-time integrator of eq. (12): "euler" (the paper's rule, dmu_max per
    # step) or "adaptive" (AB2 with an error estimate per step: tol in mu, in the norm
    # error_norm, "rms" by volume or "max" over cells; see tissue.ode). The default tol
    # lies below the local errors of the paper's rule (dmu_max 0.05) on paper-vd-fast,
    # 1.0e-4 to 4.4e-4 in the rms norm, whose p_sub increase at 0.16 h is 1.6 points off
    integrator: str = "euler"
    tol: float = 1e-4
    error_norm: str = "rms"

    def __post_init__(self):
        for name, allowed in (
            ("integrator", INTEGRATORS),
            ("error_norm", ERROR_NORMS),
            ("forcing", FORCINGS),
            ("K_from", K_FROM),
            ("measure", MEASURES),
        ):
            if getattr(self, name) not in allowed:
                raise ParameterError(f"tissue.{name} = {getattr(self, name)!r} must be one of {list(allowed)}")
        if not self.tol > 0:
            raise ParameterError(f"tissue.tol = {self.tol} must be > 0 (an absolute error in mu)")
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
    """dp_fd_pa: finite-difference step (Pa); tol_pa: tolerance on p_rms (Pa);
    max_iter: voicing runs allowed; psub bounds (Pa); ``target``: the loudness held,
    "start" (the p_rms of the run's start state at ``voicing.psub_pa``: the paper's,
    whose runs start unswollen) or "unswollen" (that of the unswollen fold, mu = 1, at
    ``voicing.psub_pa``, whatever ``[swelling]`` the run starts from: step 0 is then
    compensated too; the linearisation of the growth modes holds this target)."""

    dp_fd_pa: float = 10.0
    tol_pa: float = 1e-4
    max_iter: int = 10
    psub_min_pa: float = 50.0
    psub_max_pa: float = 3000.0
    # voicing runs per round of the search, side by side where the executor has room:
    # 0 = automatic (one run a round with warm starts, whose first guess and slope are
    # good; else 2), 1 = one run a round (the plain secant search); the search, and so
    # the numbers, depend on this and not on where the runs go
    workers: int = 0
    fail_gap_pa: float = 5.0  # narrowest gap (Pa) searched below a p_sub whose voicing run fails
    target: str = "start"
    # the first slope without one known, one run a round: "difference" (a run at p_sub +
    # dp_fd_pa, the reference code's) or "proportional" (p_rms / p_sub, see
    # compensation.proportional_slope: one run fewer at paper-vd-slow's first step, but on
    # a coarse fold with 400-step runs it took the search onto a branch whose target it
    # could not reach, where "difference" reached it; so not the default)
    first_slope: str = "difference"
    # a trial run of the search whose p_rms, over its first 8 or more settled cycles,
    # misses the target by more than early_stop x tol_pa stops there ("periods" runs
    # only; its p_rms is all the search needs of it, and it is never the one accepted);
    # 0 = every run averages all its cycles. The margin over 1 is what 8 cycles can
    # be off from the run's 20: on long warm runs of paper-vd-fast (102-107 settled
    # cycles) at most 0.06 tol_pa, and the voice rule settles with its blocks within
    # 1e-3 of each other in RMS dQ/dt, 0.25 tol_pa. paper-vd-fast: 4 of 11 runs stopped
    # (95 s in all); paper-vd-slow: 10 of 22 (171 s, against 214 s with 0)
    early_stop: float = 1.25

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
    """cover_volume_increase (fraction), dpsub_pa (FD step, Pa), lambda_fast/slow (1/h),
    difference: "forward" (the paper's) or "central" for the derivatives in swelling;
    error_bars: the terms' uncertainty from two sizes of dmu* and both differences;
    dmu_peak_max: the largest a-priori swelling of a cell (a volume-ratio increase) for
    the impact stress, which lives in a few cells: its dmu* is scaled down to it (the
    paper's measures keep the paper's dmu*: :meth:`apriori_size`)."""

    cover_volume_increase: float = 0.01
    dpsub_pa: float = 10.0
    lambda_fast: float = 1.0
    lambda_slow: float = -0.1
    difference: str = "forward"
    dmu_peak_max: float = 0.2
    # error bars of the terms from the analysis's own runs: the swollen runs at +-dmu*
    # and +-dmu*/2 (four per measure), their four finite differences (forward and
    # central at both sizes), their spread and the extrapolation to a zero step
    # (tissue.growth.fd_uncertainty); the reported terms stay those of ``difference``
    # at dmu*
    error_bars: bool = True

    def apriori_size(self, measure: str = "impact_stress") -> tuple[float, float | None]:
        """(cover volume increase, peak cap or None) of the a-priori swelling dmu* of
        ``measure``: the paper's two measures take the paper's dmu* as it defines it
        (+``cover_volume_increase`` of the cover volume, whatever its peak: the
        research code's strain energy rate peaks above 0.2, and capping it shrank its
        finite-difference step and moved its D by 22% on the paper fold); the impact
        stress, which lives in a few cells, is capped at ``dmu_peak_max``."""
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
    """The growth-mode analysis (``vfedema modes``): the ``count`` leading eigenpairs of
    the compensated damage Jacobian G on the cells of ``region`` (cover, body, all, or
    cover-interior: the cover less the cells the collision reaches in the base run),
    by ARPACK to the relative tolerance ``tol`` within ``max_matvecs`` matvecs; each
    matvec is one voicing run (``difference = "forward"``) or two side by side
    ("central") at the swelling 1 +- s v, with s such that s v has the volume-weighted
    norm of the growth-rate analysis's a-priori dmu* times ``step`` (1 = the same size),
    and no cell changes by more than ``growth.dmu_peak_max``."""

    count: int = 4
    region: str = "cover"
    tol: float = 0.1
    max_matvecs: int = 60
    difference: str = "central"
    step: float = 1.0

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
