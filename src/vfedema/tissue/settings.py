"""Parameters of the tissue time scale (tissue ODE, compensation, growth-rate analysis):
plain data, no JAX or numba, so that :mod:`vfedema.config` can import it cheaply."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError

# the damage measures dbar of eq. (12) can be (eqs. 7-8), by their field names
MEASURES = ("viscous_dissipation", "strain_energy_rate")
# tissue.K_from -> the GrowthRate field it reads ("" = use tissue.K as given)
K_FROM = {"": None, "fast": "K_fast", "slow": "K_slow", "critical": "K_c"}


@dataclass(frozen=True)
class TissueParameters:
    """K (cm^3/erg, Table II), H (1/h), measure, Euler step limits, final time (h).

    ``K_from``: "" (use ``K``), or "fast", "slow", "critical": take K from the
    growth-rate analysis of this very configuration (eq. 17; K_fast gives
    lambda = growth.lambda_fast, K_slow lambda = growth.lambda_slow, K_c lambda = 0),
    which is how the paper defines its cases. ``K`` is then ignored.
    """

    K: float = 1.2e-5
    H: float = math.log(2.0) / 5.0
    measure: str = "viscous_dissipation"
    dt_max_h: float = 1.0
    dmu_max: float = 0.05
    t_final_h: float = 0.16
    K_from: str = ""

    def __post_init__(self):
        if self.K_from not in K_FROM:
            raise ParameterError(f"tissue.K_from = {self.K_from!r} must be one of {list(K_FROM)}")
        if self.measure not in MEASURES:
            raise ParameterError(f"tissue.measure = {self.measure!r} must be one of {list(MEASURES)}")
        if not self.K >= 0:
            raise ParameterError(f"tissue.K = {self.K} must be >= 0 (cm^3/erg)")
        if not self.H >= 0:
            raise ParameterError(f"tissue.H = {self.H} must be >= 0 (1/h)")
        if not (self.dt_max_h > 0 and self.dmu_max > 0 and self.t_final_h >= 0):
            raise ParameterError("tissue.dt_max_h, tissue.dmu_max must be > 0 and tissue.t_final_h >= 0")


@dataclass(frozen=True)
class CompensationOptions:
    """dp_fd_pa: finite-difference step (Pa); tol_pa: tolerance on p_rms (Pa);
    max_iter: voicing runs allowed; psub bounds (Pa)."""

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

    def __post_init__(self):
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


@dataclass(frozen=True)
class GrowthParameters:
    """cover_volume_increase (fraction), dpsub_pa (FD step, Pa), lambda_fast/slow (1/h),
    difference: "forward" (the paper's) or "central" for the derivatives in swelling."""

    cover_volume_increase: float = 0.01
    dpsub_pa: float = 10.0
    lambda_fast: float = 1.0
    lambda_slow: float = -0.1
    difference: str = "forward"

    def __post_init__(self):
        if self.difference not in ("forward", "central"):
            raise ParameterError(f"growth.difference = {self.difference!r} must be 'forward' or 'central'")
        if not 0 < self.cover_volume_increase < 0.5:
            raise ParameterError(f"growth.cover_volume_increase = {self.cover_volume_increase} must be in (0, 0.5)")
        if not self.dpsub_pa > 0:
            raise ParameterError(f"growth.dpsub_pa = {self.dpsub_pa} must be > 0")
