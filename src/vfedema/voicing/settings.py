"""Parameters of a voicing run (flow, contact, acoustics, Newmark, Newton, output) and
its defaults: plain data, no JAX or numba, so that :mod:`vfedema.config` can import it
cheaply. The physics that uses each lives in :mod:`.fluid`, :mod:`.contact`,
:mod:`.acoustics`, :mod:`.newmark`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError
from ..solid.settings import SolidParameters
from ..units import PA

# defaults of a voicing run, given once (config.VoicingConfig and TimeConfig take them)
PSUB_PA = 400.0  # subglottal pressure (Pa), Table I
N_STEPS = 8191  # Newmark steps (at dt = 5e-5 s: 0.41 s)
# Newmark's beta and gamma: the range the configuration accepts and the parameters check
# (beta >= 1/4 and gamma >= 1/2: unconditionally stable)
BETA_RANGE = (0.25, 0.5)
GAMMA_RANGE = (0.5, 1.0)


@dataclass(frozen=True)
class FluidParameters:
    """rho_air (g/cm^3), p_sup (dyn/cm^2), r_sep (-), area_floor (cm), half_gap (cm).

    ``half_gap`` places the symmetry plane y_mid = max y of the unswollen mesh + half_gap
    (0.03 cm: a 0.6 mm glottal gap).
    """

    rho_air: float = 1.2e-3
    p_sup: float = 0.0
    r_sep: float = 1.2
    area_floor: float = 0.006
    half_gap: float = 0.03

    def __post_init__(self):
        if not self.rho_air > 0:
            raise ParameterError(f"fluid.rho_air = {self.rho_air} must be > 0 (g/cm^3)")
        if not self.r_sep >= 1.0:
            raise ParameterError(f"fluid.r_sep = {self.r_sep} must be >= 1")
        if not self.area_floor > 0:
            raise ParameterError(f"fluid.area_floor = {self.area_floor} must be > 0 (cm)")
        if not self.half_gap > 0:
            raise ParameterError(f"fluid.half_gap = {self.half_gap} must be > 0 (cm)")


@dataclass(frozen=True)
class ContactParameters:
    """k (dyn/cm^5), the offset (cm) of the contact plane below y_mid, and how the
    nodal contact pressure becomes nodal forces (``distribution``, see the module)."""

    k: float = 1e15
    offset: float = 0.003
    distribution: str = "consistent"

    def __post_init__(self):
        if self.distribution not in ("lumped", "consistent"):
            raise ParameterError(f"contact.distribution = {self.distribution!r} must be 'lumped' or 'consistent'")
        if not self.k >= 0:
            raise ParameterError(f"contact.k = {self.k} must be >= 0 (dyn/cm^5)")
        if not self.offset >= 0:
            raise ParameterError(f"contact.offset = {self.offset} must be >= 0 (cm)")


@dataclass(frozen=True)
class AcousticParameters:
    """rho (g/cm^3), c (cm/s), r (cm) and the record eq. (9) is applied to:

    * ``"periods"`` (default): the last whole number of F0 periods of the latter half,
      so that the DFT's periodic extension has no jump (a jump in the flow would add a
      spurious click to dQ/dt and make p_rms depend on where the record ends);
    * ``"none"``: the latter half as it is;
    * ``"tukey"``: the latter half with a Tukey window (``tukey_alpha``), as the
      reference code does.
    """

    rho: float = 1.225e-3
    c: float = 34300.0
    r: float = 100.0
    window: str = "periods"
    tukey_alpha: float = 0.15

    def __post_init__(self):
        if self.window not in ("periods", "none", "tukey"):
            raise ParameterError(f"acoustics.window = {self.window!r} must be 'periods', 'none' or 'tukey'")
        for name in ("rho", "c", "r"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"acoustics.{name} = {getattr(self, name)} must be > 0")


@dataclass(frozen=True)
class NewmarkState:
    """Time (s), u, v, a at step n; ``a_prev`` is a_{n-1}, ``u_prev`` and ``u_prev2``
    are u_{n-1} and u_{n-2} (None until there are such steps), used only by the
    predictor (plain data, here so that the parameters' methods below can name it
    without importing the stepper)."""

    t: float
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    a_prev: np.ndarray | None = None
    u_prev: np.ndarray | None = None
    u_prev2: np.ndarray | None = None


@dataclass(frozen=True)
class WarmStart:
    """Where a run ended, for the next run to start from (issue 14): the displacement
    relative to the run's static swollen state ``w`` (free dofs, cm), the velocity and
    acceleration (cm/s, cm/s^2; ``a_prev`` the step before, for the predictor) and the
    period of its last cycles (s; 0 if unknown)."""

    w: np.ndarray
    v: np.ndarray
    a: np.ndarray
    a_prev: np.ndarray | None
    period_s: float = 0.0

    def state(self, x_static: np.ndarray) -> NewmarkState:
        """The Newmark state at t = 0 on a (new) static state ``x_static``."""
        if self.w.shape != x_static.shape:
            raise ParameterError(
                f"warm start: the state has {self.w.size} dofs, the model {x_static.size} (another mesh?)"
            )
        return NewmarkState(0.0, x_static + self.w, self.v.copy(), self.a.copy(), self.a_prev)


@dataclass(frozen=True)
class NewmarkParameters:
    dt: float = 5e-5
    gamma: float = 0.5
    beta: float = 0.25

    def __post_init__(self):
        if not self.dt > 0:
            raise ParameterError(f"time.dt = {self.dt} must be > 0 (s)")
        (b0, b1), (g0, g1) = BETA_RANGE, GAMMA_RANGE
        if not (b0 <= self.beta <= b1 and g0 <= self.gamma <= g1):
            raise ParameterError(
                f"Newmark beta = {self.beta}, gamma = {self.gamma} out of range [{b0}, {b1}], [{g0}, {g1}]"
            )

    @property
    def c_a(self) -> float:
        return 1.0 / (self.beta * self.dt**2)

    @property
    def c_v(self) -> float:
        return self.gamma / (self.beta * self.dt)

    def kinematics(self, u_new: np.ndarray, s: NewmarkState) -> tuple[np.ndarray, np.ndarray]:
        """(v_{n+1}, a_{n+1}) for a trial u_{n+1}."""
        dt, b, g = self.dt, self.beta, self.gamma
        a = (u_new - s.u - dt * s.v) / (b * dt * dt) - (0.5 / b - 1.0) * s.a
        v = s.v + dt * ((1.0 - g) * s.a + g * a)
        return v, a

    def affine(self, s: NewmarkState) -> tuple[np.ndarray, np.ndarray]:
        """(a0, v0) with a_{n+1} = c_a u_{n+1} + a0 and v_{n+1} = c_v u_{n+1} + v0: the
        kinematics are affine in the unknown, so the linear terms of the step residual
        are (c_a M + c_v C + K) u + M a0 + C v0."""
        dt, b, g = self.dt, self.beta, self.gamma
        a0 = -(s.u + dt * s.v) / (b * dt * dt) - (0.5 / b - 1.0) * s.a
        v0 = s.v + dt * ((1.0 - g) * s.a + g * a0)
        return a0, v0

    def predictor(self, s: NewmarkState, kind: str = "acceleration") -> np.ndarray:
        """Newton's starting point for u_{n+1} (cm; ``solver.predictor``).

        "displacement": the parabola through the last three displacements,
        3 u_n - 3 u_{n-1} + u_{n-2}. "acceleration": Newmark's displacement update with
        a_{n+1} extrapolated linearly, a_{n+1} ~ 2 a_n - a_{n-1}: u_n + dt v_n +
        dt^2 ((1/2 - beta) a_n + beta (2 a_n - a_{n-1})), which "displacement" falls
        back to until three displacements are known (and any other ``kind`` takes);
        without a_{n-1} (the first step from rest), the constant-acceleration u_n + dt
        v_n + dt^2/2 a_n. It only sets Newton's starting point (against the
        constant-acceleration one, the acceleration predictor cut the first residual 4x
        and the iterations by 5% over 3,000 steps of the paper case)."""
        dt, b = self.dt, self.beta
        if kind == "displacement" and s.u_prev is not None and s.u_prev2 is not None:
            return 3.0 * (s.u - s.u_prev) + s.u_prev2
        if s.a_prev is None:
            return s.u + dt * s.v + 0.5 * dt * dt * s.a
        return s.u + dt * s.v + dt * dt * ((0.5 - b) * s.a + b * (2.0 * s.a - s.a_prev))


# solver.predictor: "auto", or one of NewmarkParameters.predictor's kinds
PREDICTORS = ("auto", "displacement", "acceleration")


@dataclass(frozen=True)
class SolverOptions:
    """Newton options per time step.

    Converged when ||R|| <= max(abs_tol, rel_tol ||R(predictor)||) (dyn). The defaults
    (5e-2 dyn, 1e-5) are looser than the reference code's (1e-8, 1e-10). Measured on
    the full paper run (8,191 steps, LDL^T solver, consistent contact) against
    1e-8/1e-10: with 1e-3 dyn, F0, SPL, p_rms, mean and AC flow, max |u| and the volume
    means of both damage measures changed by <= 1.3e-5 relative, the flow history by
    8.3e-5 of its maximum, the per-cell viscous dissipation by 4.0e-4 and the strain
    energy rate by 8.1e-5 (L2, relative), for 2.44 instead of 6.24 Newton iterations
    per step; 1e-2 dyn the same (3.5e-4 per cell). Now, unswollen from rest: 2.11
    iterations per step at 1e-2 against 2.62 at 1e-3 (22.7 s against 26.3 s), F0, SPL
    and mean flow unchanged to the digits printed; the ``paper-vd-fast`` tissue run
    (warm starts) 2.63 against 3.26 (166 s against 191 s), its end values (p_sub,
    peak, mean swelling, volume above 5%) the same to 1e-4 relative. 5e-2 dyn, on two
    swollen warm runs of ``paper-vd-fast`` (0.12 h, 0.16 h; 3,366 and 3,621
    steps) against 1e-3: per-cell viscous dissipation and strain energy rate within
    3.3e-5 and 1.0e-5 (1e-2: 9.8e-5, 4.4e-5; volume-weighted L2, relative), SPL within
    3.2e-5 dB, mean and AC flow within 1.7e-6, F0 within 2e-7, for 2.10 and 2.16
    iterations per step against 2.37 and 2.50 at 1e-2 (3.02, 3.15 at 1e-3); 0.1 dyn
    took 1.98 and 2.04 but moved the fields by 1.5e-4. The residual's
    norm over all dofs shrinks only as h^(1/2) under refinement (nodal forces ~ h^2,
    sqrt(dofs) ~ h^(-3/2)), so the tolerance holds on the refinement series' finer
    meshes too.
    ``reuse``: keep the factorized Jacobian across iterations and steps; refactor when
    the residual falls by less than ``slow_ratio`` per iteration (unless the contact
    set changed in that iteration, as the linear solver's ``contact_changed(x)``
    says), or after ``max_reuse_iters`` iterations of one step. (With contact added exactly by the
    low-rank update, slow iterations come from contact switching, which refactoring
    does not cure: 0.9 instead of 0.5 cut a paper run's factorizations from 153 to 37.)
    ``contact_update``: keep contact out of the factorization and add it exactly by a
    low-rank update (see :mod:`vfedema.linalg`), so contact switching needs no
    refactorization.
    ``linear_solver``: "ldl" (default) and "cholesky" factor the symmetric part of the
    step Jacobian (everything but the follower-pressure tangent, which is
    non-symmetric and, left out, did not change the iterations: 2.312 vs 2.312 per
    step over 3,000 paper steps): "ldl" as a supernodal LDL^T kept in float32 blocks
    (:mod:`vfedema.linalg.ldl`; 3x faster solves than CHOLMOD's), "cholesky" by
    CHOLMOD (cholespy; its factor is float64 whatever ``precision`` says). "lu"
    factors the full Jacobian by SuperLU.
    ``keep_factors``: how many factors are kept to be taken again instead of
    refactoring where one was computed nearer the current iterate
    (:class:`~vfedema.linalg.reuse.ReusedLU`; 0 = none): the motion repeats every
    cycle, and on a swollen warm run 8 kept factors cut 18 factorizations to 7.
    ``contact_step``: "cubic" (default) puts the gaps of contact nodes that a Newton
    update moves out of deep penetration where the cubic penalty wants them
    (:meth:`~vfedema.voicing.model.ContactCoupling.cubic_step`; 2.50 instead of 2.81
    iterations per step on a swollen warm run), "newton" keeps the plain update.
    ``predict_ratio``: an update is accepted without evaluating the residual it leads
    to when the residual before it times max(``predict_ratio``, the step's last ratio
    of successive residuals) is within the tolerance: the contraction that Newton's
    iterations show predicts that it converges, so the residual that would only
    confirm it (one of about three per step) is not computed; 0 checks every update.
    Measured on the Newton histories of a swollen warm run (3,621 steps): with
    0.2 the residuals per step fall from 3.08 to 2.70, and every update so accepted
    had, evaluated, a residual below 0.48 of the tolerance (0.1: 2.52 per step, but 1%
    of them above the tolerance, up to 1.8 times it). With the displacement predictor
    (warm runs of tissue steps 4 and 6, 3,366 and 3,492 steps): 2.45 and 2.43 residuals
    a step against 2.74 and 2.75 checking every update, every update so accepted below
    0.29 and 0.58 of the tolerance.
    ``predictor``: where Newton starts each step (:meth:`NewmarkParameters.predictor`):
    "displacement", the parabola through the last three displacements; "acceleration",
    Newmark's update with the acceleration extrapolated; "auto" (default) the first for
    runs from a warm start, the second from rest (:meth:`for_start`). On warm runs of
    ``paper-vd-fast`` (tissue steps 2, 4, 6; 3,098-3,492 steps; interleaved in one
    process) "displacement" took 1.67, 1.74, 1.75 Newton iterations per step against
    1.80, 2.07, 2.19, and 2.34-2.47 against 2.36-3.02 ms a step (1-3% less at step 2,
    12-18% at steps 4 and 6). Its first residual is larger (median 28 against 5 dyn
    on step 6), but lies in what Newton removes at once: Newmark's trapezoidal rule
    keeps the stiff modes' acceleration ringing undamped, and the acceleration
    predictor extrapolates that ringing. Against a run at 1e-4 dyn (step 6), both are
    as close: per-cell viscous dissipation 9.2e-4 against 5.0e-4 (volume-weighted L2;
    at 1e-2 dyn "displacement" gave 5.5e-4: the contact cells, not the tolerance),
    strain energy rate 1.5e-4 against 1.8e-4, p_rms 4e-6 against 3.4e-5. From rest it
    saves nothing (the paper's 8,192-step run: 1.526 against 1.529 iterations) and
    moves the results more (p_rms 3.6e-5, volume-mean viscous dissipation 1.1e-4 from
    those at 1e-4 dyn, against 5.5e-6 and 1.3e-5), hence "auto". With few steps per
    period (the test beam's 60) the acceleration predictor is the better one.
    ``precision``: "single" factors in float32 (the factor is only an approximate
    inverse for the Newton iteration, whose residual stays float64: the iterations
    did not change), "double" in float64.
    """

    abs_tol: float = 5e-2
    rel_tol: float = 1e-5
    max_iter: int = 30
    reuse: bool = True
    slow_ratio: float = 0.9
    max_reuse_iters: int = 10
    contact_update: bool = True
    linear_solver: str = "ldl"
    precision: str = "single"
    contact_step: str = "cubic"
    keep_factors: int = 8
    predict_ratio: float = 0.2
    predictor: str = "auto"

    def __post_init__(self):
        if self.predictor not in PREDICTORS:
            raise ParameterError(f"solver.predictor = {self.predictor!r} must be one of {list(PREDICTORS)}")
        if not 0.0 <= self.predict_ratio < 1.0:
            raise ParameterError(
                f"solver.predict_ratio = {self.predict_ratio} must be in [0, 1) (0: check every update)"
            )
        if self.contact_step not in ("cubic", "newton"):
            raise ParameterError(f"solver.contact_step = {self.contact_step!r} must be 'cubic' or 'newton'")
        if self.precision not in ("single", "double"):
            raise ParameterError(f"solver.precision = {self.precision!r} must be 'single' or 'double'")
        if self.linear_solver not in ("ldl", "cholesky", "lu"):
            raise ParameterError(f"solver.linear_solver = {self.linear_solver!r} must be 'ldl', 'cholesky' or 'lu'")

    @property
    def factor_dtype(self):
        return np.float32 if self.precision == "single" else np.float64

    def for_start(self, warm: bool) -> SolverOptions:
        """These options for a run from rest (``warm`` False) or from a warm start, with
        ``predictor = "auto"`` resolved: "displacement" for a warm start, "acceleration"
        from rest."""
        if self.predictor != "auto":
            return self
        return replace(self, predictor="displacement" if warm else "acceleration")


@dataclass(frozen=True)
class OutputOptions:
    """field_every: store full u, v every N steps (0 = never); probes: node indices whose
    displacement history is recorded.

    What a run leaves for people to hear and see (:mod:`vfedema.voicing.sound`,
    :mod:`vfedema.plot.products`): ``audio`` writes ``voice.wav`` (a tissue run
    ``voice_over_time.wav``), 32767 = ``audio_full_scale_pa`` Pa at the observation
    distance for every run (one fixed gain, so loudness differences are kept), each
    whole-period record repeated to at least ``audio_seconds``; ``figures``: "auto"
    (figures, animations at the end of a single voicing run or tissue run, not of the
    runs of a sweep), "always" or "never"."""

    field_every: int = 100
    probes: tuple[int, ...] = ()
    audio: bool = True
    audio_full_scale_pa: float = 0.5
    audio_seconds: float = 1.0
    figures: str = "auto"

    def __post_init__(self):
        if self.figures not in ("auto", "always", "never"):
            raise ParameterError(f"output.figures = {self.figures!r} must be 'auto', 'always' or 'never'")


# damage.ser_form -> the code the compiled damage loop takes (see :mod:`.damage`)
SER_FORMS = {"paper": 0, "reference-code": 1}


@dataclass(frozen=True)
class DamageParameters:
    """``ser_form``: the positive strain energy rate of paper eq. (8) (``"paper"``,
    the default), or the research code's quantity of that name (``"reference-code"``,
    see :mod:`vfedema.voicing.damage`; Table II's strain-energy-rate K belong to it).
    It is defined for the SVK law only."""

    ser_form: str = "paper"

    def __post_init__(self):
        if self.ser_form not in SER_FORMS:
            raise ParameterError(f"damage.ser_form = {self.ser_form!r} must be one of {sorted(SER_FORMS)}")


# voicing.start, voicing.average and voicing.settle: the values a configuration may hold
STARTS = ("rest", "warm")
AVERAGES = ("auto", "latter-half", "periods")
SETTLES = ("auto", "voice", "repeat")
SETTLE_PAIRS = 3  # the repeat rule: consecutive cycles that must each agree within settle_tol with one repeat before
# each rule's tolerance where voicing.settle_tol = 0: relative change of the voice measures' block means
# (voice), of each cycle from one repeat before, damage fields included (repeat)
SETTLE_TOL_DEFAULT = {"voice": 1e-3, "repeat": 0.02}
REPEAT_PERIODS = 10  # the repeat rule's cycles (at least) where voicing.periods = 0


@dataclass(frozen=True)
class ProtocolOptions:
    """How a voicing run starts and what it averages (issue 14; :mod:`.cycles`).

    ``start``: "rest" (the paper's: the static swollen state at rest) or "warm" (where
    an earlier run of the same series exists, as in a tissue run or a growth-rate
    analysis, start from its end, carried onto the new static state; a run of its own
    starts at rest either way).
    ``average``: "latter-half" (the paper's: a run of ``time.n_steps`` steps, averaged
    over its latter half), "periods" (run until the glottal cycles have settled, by the
    rule ``settle``, then average ``periods`` whole cycles; ``time.n_steps`` is then the
    longest a run may take, and a run that does not settle by then says so and uses
    the latter half) or "auto" ("periods" in tissue runs and growth-rate analyses,
    "latter-half" for a voicing run of its own).
    ``settle``: "voice" (the transient is over once period, mean flow and RMS dQ/dt,
    averaged over two consecutive blocks of 4 cycles, agree within ``settle_tol``; the
    average then takes ``periods`` cycles from the first of them), "repeat" (the last
    ``settle_pairs`` cycles each within ``settle_tol`` of the cycle one repeat of the
    motion before, damage fields included; the average takes whole repeats, at least
    ``periods`` cycles) or "auto" (the default: "repeat" for the finite differences of
    the growth-rate analysis and the growth modes, whose nearby states repeat and whose
    differences need each cell's mean exact, "voice" for tissue runs and everything
    else; see :func:`vfedema.config.analysis_config`). ``settle_tol = 0`` and ``periods = 0``
    (the defaults): the rule's own tolerance and number of cycles
    (:data:`SETTLE_TOL_DEFAULT`: 1e-3 for "voice", 0.02 for "repeat"; ``voice_periods``
    cycles for "voice", :data:`REPEAT_PERIODS` = 10 for "repeat").
    ``voice_periods``: the cycles the voice rule averages where ``periods = 0`` (20).
    Fewer are faster but noisier. On three states of ``paper-vd-fast`` (unswollen,
    0.12 h, 0.16 h; long warm runs of 102-107 settled cycles) the per-cell viscous
    dissipation of a 16-cycle window is off the long mean by 0.24%, 0.41%, 0.14%
    (volume-weighted L2, mean over window positions; 20 cycles: 0.19%, 0.27%, 0.13%),
    the strain energy rate by 0.04-0.08% and the RMS dQ/dt (the radiated p_rms) by
    <= 0.04%; but that noise sits in the few cells under the contact, which hold the
    peak swelling, and a ``paper-vd-fast`` run with 16 ended 2.8 points of peak
    swelling below the paper's protocol (20: within 0.2 points).
    :mod:`.cycles` says why and what each costs."""

    start: str = "warm"
    average: str = "auto"
    periods: int = 0
    settle_tol: float = 0.0
    settle_pairs: int = SETTLE_PAIRS
    settle: str = "auto"
    voice_periods: int = 20

    def __post_init__(self):
        if self.start not in STARTS:
            raise ParameterError(f"voicing.start = {self.start!r} must be one of {list(STARTS)}")
        if self.average not in AVERAGES:
            raise ParameterError(f"voicing.average = {self.average!r} must be one of {list(AVERAGES)}")
        if self.settle not in SETTLES:
            raise ParameterError(f"voicing.settle = {self.settle!r} must be one of {list(SETTLES)}")
        if self.periods < 0 or self.settle_pairs < 1:
            raise ParameterError(f"voicing.periods = {self.periods} must be >= 0 (0: the rule's own)")
        if self.voice_periods < 2:
            raise ParameterError(f"voicing.voice_periods = {self.voice_periods} must be >= 2 (cycles)")
        if not self.settle_tol >= 0:
            raise ParameterError(f"voicing.settle_tol = {self.settle_tol} must be >= 0 (0: the rule's own)")

    @property
    def rule(self) -> str:
        """The settling rule in use: ``settle``, "voice" for "auto" (an analysis of
        finite differences has made it "repeat" before its runs start)."""
        return "voice" if self.settle == "auto" else self.settle

    @property
    def cycles(self) -> int:
        """The cycles to average (at least, for "repeat"): ``periods``, or the rule's own if 0."""
        return self.periods or (self.voice_periods if self.rule == "voice" else REPEAT_PERIODS)

    @property
    def tolerance(self) -> float:
        """The settling tolerance in use: ``settle_tol``, or the rule's own if 0."""
        return self.settle_tol or SETTLE_TOL_DEFAULT[self.rule]

    def resolved(self, series: bool) -> ProtocolOptions:
        """``average = "auto"`` made "periods" for the runs of a series (``series``: a
        tissue run, a growth-rate analysis), "latter-half" for a run of its own."""
        if self.average != "auto":
            return self
        return replace(self, average="periods" if series else "latter-half")

    @property
    def warm(self) -> bool:
        return self.start == "warm"


@dataclass(frozen=True)
class VoicingSettings:
    """Everything but the mesh and the swelling field that defines a voicing run."""

    solid: SolidParameters = SolidParameters()
    fluid: FluidParameters = FluidParameters()
    contact: ContactParameters = ContactParameters()
    acoustics: AcousticParameters = AcousticParameters()
    newmark: NewmarkParameters = NewmarkParameters()
    solver: SolverOptions = SolverOptions()
    output: OutputOptions = OutputOptions()
    damage: DamageParameters = DamageParameters()
    protocol: ProtocolOptions = ProtocolOptions()
    psub: float = PSUB_PA * PA  # dyn/cm^2
    psub_ramp_s: float = 0.0  # s: p_sub ramps linearly from 0 over this time (0: a step at t = 0)
    n_steps: int = N_STEPS
