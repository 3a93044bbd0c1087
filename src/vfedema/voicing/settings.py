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


# fluid.separation: the rules that place the separation node (:mod:`vfedema.voicing.fluid`)
SEPARATIONS = ("nearest", "crossing")


@dataclass(frozen=True)
class FluidParameters:
    """The quasi-steady 1D Bernoulli flow of each coronal node plane (paper eqs. 5-6,
    :mod:`.fluid`): air density, supraglottal pressure, the separation rule, the area at
    closure and where the symmetry (mid-glottis) plane y_mid lies."""

    rho_air: float = 1.2e-3
    """[g/cm^3] Air density rho of the Bernoulli flow, eqs. (5)-(6)."""
    p_sup: float = 0.0
    """[dyn/cm^2] Supraglottal pressure p_sep of eq. (5): the surface pressure from the separation node on."""
    r_sep: float = 1.2
    """[1] Separation ratio: the flow separates where the area has grown to r_sep times its minimum (1.2, Sec. II A)."""
    separation: str = "nearest"
    """[-] "nearest" | "crossing": the separation node is the node downstream of the minimum whose area is nearest
    r_sep a_min (the research code's rule, behind the published results), or the first one whose area exceeds it
    (the paper's words, a/a_min > r_sep), which makes the nodal pressures those of the continuous Bernoulli profile
    and the load continuous in time (:mod:`vfedema.voicing.fluid`)."""
    area_floor: float = 0.006
    """[cm] Smallest channel area per unit depth, a = max(2 (y_mid - y), area_floor), at closure (0.006 = 2 x 0.003)."""
    half_gap: float = 0.03
    """[cm] Symmetry plane y_mid = max y of the unswollen mesh + half_gap (0.03: a 0.6 mm glottal gap)."""

    def __post_init__(self):
        if not self.rho_air > 0:
            raise ParameterError(f"fluid.rho_air = {self.rho_air} must be > 0 (g/cm^3)")
        if not self.r_sep >= 1.0:
            raise ParameterError(f"fluid.r_sep = {self.r_sep} must be >= 1")
        if self.separation not in SEPARATIONS:
            raise ParameterError(f"fluid.separation = {self.separation!r} must be one of {list(SEPARATIONS)}")
        if not self.area_floor > 0:
            raise ParameterError(f"fluid.area_floor = {self.area_floor} must be > 0 (cm)")
        if not self.half_gap > 0:
            raise ParameterError(f"fluid.half_gap = {self.half_gap} must be > 0 (cm)")


@dataclass(frozen=True)
class ContactParameters:
    """Cubic penalty contact of the pressure surface with the plane y_c = y_mid - offset
    (:mod:`.contact`): t = k max(y - y_c, 0)^3, and how t becomes nodal forces."""

    k: float = 1e15
    """[dyn/cm^5] Penalty stiffness k of the contact pressure t = k max(g, 0)^3 (0: no contact force)."""
    offset: float = 0.003
    """[cm] Distance of the contact plane y_c below the symmetry plane y_mid (fluid.half_gap)."""
    distribution: str = "consistent"
    """[-] "consistent" | "lumped": nodal forces by the P1 surface mass matrix (the reference code's) or nodal areas."""

    def __post_init__(self):
        if self.distribution not in ("lumped", "consistent"):
            raise ParameterError(f"contact.distribution = {self.distribution!r} must be 'lumped' or 'consistent'")
        if not self.k >= 0:
            raise ParameterError(f"contact.k = {self.k} must be >= 0 (dyn/cm^5)")
        if not self.offset >= 0:
            raise ParameterError(f"contact.offset = {self.offset} must be >= 0 (cm)")


@dataclass(frozen=True)
class AcousticParameters:
    """The radiated pressure of a piston in a baffle (paper eq. 9, :mod:`.acoustics`) and
    the record of the flow it is applied to. ``window = "periods"`` (the default) keeps
    a whole number of F0 periods, so that the DFT's periodic extension has no jump (a
    jump would add a spurious click to dQ/dt and make p_rms depend on where the record
    ends)."""

    rho: float = 1.225e-3
    """[g/cm^3] Air density rho of the radiated pressure, eq. (9)."""
    c: float = 34300.0
    """[cm/s] Speed of sound c of eq. (9) (343 m/s, the reference code's; the paper prints 340 m/s)."""
    r: float = 100.0
    """[cm] Distance r of the observation point from the source, eq. (9) (1 m)."""
    window: str = "periods"
    """[-] "periods" | "none" | "tukey": the last whole F0 periods of the averaged record, the record as it is,
    or the record under a Tukey window (the reference code's)."""
    tukey_alpha: float = 0.15
    """[1] Taper fraction alpha of the Tukey window (window = "tukey" only; the reference code's 0.15)."""

    def __post_init__(self):
        if self.window not in ("periods", "none", "tukey"):
            raise ParameterError(f"acoustics.window = {self.window!r} must be 'periods', 'none' or 'tukey'")
        for name in ("rho", "c", "r"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"acoustics.{name} = {getattr(self, name)} must be > 0")


TRACT_SUPRAGLOTTAL = ("none", "uniform", "neutral", "a", "i", "u")  # the shapes shipped (and "none")
TRACT_SUBGLOTTAL = ("none", "uniform")
TRACT_LOSSES = ("perimeter", "none")


@dataclass(frozen=True)
class TractParameters:
    """The sub- and supraglottal tracts: Kelly-Lochbaum concatenated tubes whose pressures
    at the glottis drive the Bernoulli flow (:mod:`vfedema.voicing.tract`), in the
    medium of ``[acoustics]`` (rho, c). "none" on both sides (the default) is the
    paper's model: p_sub below the glottis, p_sup above it, and eq. (9) applied to the
    glottal flow."""

    supraglottal: str = "none"
    """[-] "none" | "uniform" | "neutral" | "a" | "i" | "u" | the path of a CSV file (rows: distance from the glottis
    in cm, area in cm^2 from the row before to it): the tract above the glottis; "a", "i", "u" are the MRI area
    functions of Story, Titze & Hoffman (1996) ("none": fluid.p_sup above the glottis, the paper's)."""
    subglottal: str = "none"
    """[-] "none" | "uniform" | the path of a CSV file (as for supraglottal, from the glottis down): the trachea,
    fed at its lower end by the lung pressure voicing.psub_pa ("none": p_sub at the glottis, the paper's)."""
    supraglottal_length_cm: float = 17.5
    """[cm] Length of the "uniform" supraglottal tube (area 3 cm^2)."""
    subglottal_length_cm: float = 14.0
    """[cm] Length of the "uniform" trachea (area 2.5 cm^2; its quarter-wave resonance, c / (4 L) = 610 Hz, near the
    measured first subglottal resonance)."""
    loss: str = "perimeter"
    """[-] "perimeter" | "none": per-section wave attenuation 1 - loss_coefficient / sqrt(A) per 0.396825 cm of
    tube (wall and viscous loss ~ perimeter / area; Liljencrants 1985, Story 1995), or a lossless tube."""
    loss_coefficient: float = 0.002
    """[cm] The attenuation of "perimeter" loss: amplitude factor 1 - loss_coefficient / sqrt(A / cm^2) per
    0.396825 cm (the wave-reflection model of Story 1995 and Titze's LeTalker)."""
    lung_reflection: float = -0.8
    """[1] Reflection coefficient r_L of the trachea's lower end: the forward wave there is (1 - r_L) / 2 p_lung +
    r_L b (-0.8: Titze's LeTalker; -1: an ideal pressure release at the lung pressure)."""
    substeps: int = 4
    """[1] Tract updates per voicing time step: section length dx = acoustics.c time.dt / substeps (area functions
    are resampled to it)."""

    def __post_init__(self):
        for key, shapes in (("supraglottal", TRACT_SUPRAGLOTTAL), ("subglottal", TRACT_SUBGLOTTAL)):
            value = getattr(self, key)
            if value not in shapes and not str(value).lower().endswith(".csv"):
                raise ParameterError(
                    f"tract.{key} = {value!r} must be one of {list(shapes)} or the path of a .csv area function"
                )
        if self.loss not in TRACT_LOSSES:
            raise ParameterError(f"tract.loss = {self.loss!r} must be one of {list(TRACT_LOSSES)}")
        for key in ("supraglottal_length_cm", "subglottal_length_cm"):
            if not getattr(self, key) > 0:
                raise ParameterError(f"tract.{key} = {getattr(self, key)} must be > 0 (cm)")
        if not 0.0 <= self.loss_coefficient < 0.1:
            raise ParameterError(f"tract.loss_coefficient = {self.loss_coefficient} must be in [0, 0.1) (cm)")
        if not -1.0 <= self.lung_reflection < 1.0:
            raise ParameterError(f"tract.lung_reflection = {self.lung_reflection} must be in [-1, 1)")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ParameterError(f"tract.substeps = {self.substeps!r} must be an integer >= 1")

    @property
    def active(self) -> bool:
        """Whether either tract is on (else the paper's flow, unchanged)."""
        return self.supraglottal != "none" or self.subglottal != "none"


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
class TractState:
    """The waves of both tracts (dyn/cm^2; :mod:`vfedema.voicing.tract.waveguide`), None for a side without
    one: supraglottal ``fp_e``, ``bm_e`` (section 0 at the glottis) and the lip filter's
    last incident and reflected waves ``lip_f``, ``lip_b``; subglottal ``fp_s``, ``bm_s``
    (section 0 at the lungs); ``means_e``, ``means_s`` the running means the loss spares
    (:func:`~vfedema.voicing.tract.waveguide.propagate`)."""

    fp_e: np.ndarray | None
    bm_e: np.ndarray | None
    lip_f: float
    lip_b: float
    fp_s: np.ndarray | None
    bm_s: np.ndarray | None
    means_e: tuple | None = None
    means_s: tuple | None = None


@dataclass(frozen=True)
class WarmStart:
    """Where a run ended, for the next run to start from: the displacement
    relative to the run's static swollen state ``w`` (free dofs, cm), the velocity and
    acceleration (cm/s, cm/s^2; ``a_prev`` the step before, for the predictor), the
    period of its last cycles (s; 0 if unknown), the waves in its tracts (None: a
    run without tracts, or one whose next run starts them at rest) and its static state
    (None: unknown), from which the next run's static solve at a nearby swelling starts."""

    w: np.ndarray
    v: np.ndarray
    a: np.ndarray
    a_prev: np.ndarray | None
    period_s: float = 0.0
    tract: TractState | None = None
    x_static: np.ndarray | None = None  # the static state of the run that ended (free dofs, cm)

    def state(self, x_static: np.ndarray) -> NewmarkState:
        """The Newmark state at t = 0 on a (new) static state ``x_static``."""
        if self.w.shape != x_static.shape:
            raise ParameterError(
                f"warm start: the state has {self.w.size} dofs, the model {x_static.size} (another mesh?)"
            )
        return NewmarkState(0.0, x_static + self.w, self.v.copy(), self.a.copy(), self.a_prev)


@dataclass(frozen=True)
class NewmarkParameters:
    """Newmark's time step and parameters (the configuration's ``[time]``); with beta = 1/4,
    gamma = 1/2 (the defaults) the trapezoidal rule, unconditionally stable and undamped."""

    dt: float = 5e-5
    """[s] Time step (Table I: 5e-5 s)."""
    gamma: float = 0.5
    """[1] Newmark gamma (1/2; > 1/2 adds numerical damping)."""
    beta: float = 0.25
    """[1] Newmark beta (1/4: the average-acceleration rule)."""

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

    def predictor(self, s: NewmarkState, kind: str = "acceleration") -> np.ndarray:
        """Newton's starting point for u_{n+1} (cm; ``solver.predictor``).

        "displacement": the parabola through the last three displacements,
        3 u_n - 3 u_{n-1} + u_{n-2}. "acceleration": Newmark's displacement update with
        a_{n+1} extrapolated linearly, a_{n+1} ~ 2 a_n - a_{n-1}: u_n + dt v_n +
        dt^2 ((1/2 - beta) a_n + beta (2 a_n - a_{n-1})), which "displacement" falls
        back to until three displacements are known (and any other ``kind`` takes);
        without a_{n-1} (the first step from rest), the constant-acceleration u_n + dt
        v_n + dt^2/2 a_n. It only sets Newton's starting point, not the solution."""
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
    """Newton's options per time step, and the linear solver of its Jacobian.

    A step has converged when ||R|| <= max(abs_tol, rel_tol ||R(predictor)||) (dyn; the
    Euclidean norm over the free dofs). The factor of the step Jacobian is kept across
    iterations and steps (``reuse``), contact added to it exactly by a low-rank update
    (``contact_update``), so that most iterations cost one solve. The defaults are looser
    than the reference code's (1e-8 dyn, 1e-10): for about a third of its Newton iterations they
    move the voice measures by ~1e-5 and the per-cell damage by a few 1e-4 (relative); the
    measurements behind each default are in ``docs/validation/numerics-notes.md``.
    """

    abs_tol: float = 5e-2
    """[dyn] Absolute Newton tolerance on the residual norm (the reference code's: 1e-8)."""
    rel_tol: float = 1e-5
    """[1] Newton tolerance relative to the residual at the predictor (0: the absolute one alone)."""
    max_iter: int = 30
    """[1] Newton iterations allowed per step; more, or a non-finite residual, stop the run (divergence)."""
    reuse: bool = True
    """[-] Keep the factored Jacobian across iterations and steps (false: refactor at every iteration, keep none)."""
    slow_ratio: float = 0.9
    """[1] With reuse: refactor when the residual falls by less than this per iteration (ratio > slow_ratio),
    unless the contact set changed in that iteration."""
    max_reuse_iters: int = 10
    """[1] With reuse: refactor after every max_reuse_iters Newton iterations of one step."""
    contact_update: bool = True
    """[-] Keep contact out of the factor and add its tangent exactly by a low-rank update (:mod:`vfedema.linalg`)."""
    linear_solver: str = "ldl"
    """[-] "ldl" | "cholesky" | "lu": supernodal LDL^T or CHOLMOD of the Jacobian's symmetric part (the
    follower-pressure tangent left out), or SuperLU of the full Jacobian."""
    precision: str = "single"
    """[-] "single" | "double": float32 or float64 factor (the residual stays float64; "cholesky" is float64 always)."""
    contact_step: str = "cubic"
    """[-] "cubic" | "newton": contact gaps an update moves out of deep penetration go where the cubic penalty
    puts them (:meth:`~vfedema.voicing.model.ContactCoupling.cubic_step`), or the plain Newton update."""
    keep_factors: int = 8
    """[1] Factors kept to be taken again instead of refactoring, where one was computed nearer the iterate
    (:class:`~vfedema.linalg.reuse.ReusedLU`; 0: none)."""
    predict_ratio: float = 0.2
    """[1] Accept an update unevaluated when the residual before it times max(predict_ratio, the step's last ratio
    of successive residuals) is within the tolerance (0: evaluate every update)."""
    predictor: str = "auto"
    """[-] "auto" | "displacement" | "acceleration": Newton's start (:meth:`NewmarkParameters.predictor`);
    "auto": "displacement" for runs from a warm start, "acceleration" from rest."""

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
    """What a run stores, and what it leaves for people to hear and see
    (:mod:`vfedema.voicing.sound`, :mod:`vfedema.plot.products`). The WAV gain is one
    fixed value for every run, so that loudness differences between runs are kept."""

    field_every: int = 100
    """[1] Store the full u and v fields every N steps (0: never)."""
    probes: tuple[int, ...] = ()
    """[1] Node indices whose displacement history is recorded (empty: a voicing run of its own records the
    most medial node of the middle node plane)."""
    audio: bool = True
    """[-] Write ``voice.wav`` (a tissue run: ``voice_over_time.wav``) of the radiated pressure."""
    audio_full_scale_pa: float = 0.5
    """[Pa] Radiated pressure at the observation distance that maps to full scale (32767) in the WAV files."""
    audio_seconds: float = 1.0
    """[s] Shortest sound of a run: its whole-period record is repeated to at least this length."""
    figures: str = "auto"
    """[-] "auto" | "always" | "never": figures and animations ("auto": at the end of a voicing or tissue run of
    its own, not for the runs of a sweep)."""

    def __post_init__(self):
        if self.figures not in ("auto", "always", "never"):
            raise ParameterError(f"output.figures = {self.figures!r} must be 'auto', 'always' or 'never'")


# damage.ser_form -> the code the compiled damage loop takes (see :mod:`.damage`)
SER_FORMS = {"paper": 0, "reference-code": 1}


@dataclass(frozen=True)
class DamageParameters:
    """Which quantity the positive strain energy rate damage measure is (paper eq. 8, or
    the research code's quantity of that name, to which Table II's strain-energy-rate K
    belong; :mod:`vfedema.voicing.damage`)."""

    ser_form: str = "paper"
    """[-] "paper" | "reference-code": max(S : dE/dt, 0) of eq. (8), or the research code's form (SVK law only)."""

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
    """How a voicing run starts and what it averages (:mod:`.cycles`; the configuration's
    ``[voicing]``). The paper's protocol is a run from rest averaged over the latter half
    of ``time.n_steps`` steps; the default averages whole glottal cycles once they have
    settled, and, in a series of runs (a tissue run, a growth-rate analysis), starts each
    from the end of the one before, so that a run holds the settled cycles and not the
    transient; a run that has not settled within ``time.n_steps`` steps says so and
    averages its latter half. The finite differences of the growth-rate analysis and the
    growth modes settle by whole repeats of the motion (:func:`vfedema.config.analysis_config`).
    ``periods = 0`` and ``settle_tol = 0`` take the settling rule's own values
    (``SETTLE_TOL_DEFAULT``, ``voice_periods``, ``REPEAT_PERIODS``)."""

    start: str = "warm"
    """[-] "rest" | "warm": from the static swollen state at rest (the paper's), or from the end of the run before
    in a tissue run or growth-rate analysis, carried onto the new static state (a run of its own: at rest)."""
    average: str = "auto"
    """[-] "auto" | "latter-half" | "periods": the latter half of time.n_steps steps (the paper's), or whole cycles
    once settled; "auto": "periods" in tissue runs and growth-rate analyses, else "latter-half"."""
    periods: int = 0
    """[1] Glottal cycles to average ("repeat": at least; 0: the rule's own, voice_periods or 10)."""
    settle_tol: float = 0.0
    """[1] Relative tolerance of the settling rule (0: the rule's own, 1e-3 for "voice", 0.02 for "repeat")."""
    settle_pairs: int = SETTLE_PAIRS
    """[1] The repeat rule's consecutive cycles that must each be within settle_tol of one repeat before."""
    settle: str = "auto"
    """[-] "auto" | "voice" | "repeat": settled once period, mean flow and RMS dQ/dt agree over two blocks of 4
    cycles, or once cycles repeat (damage fields too); "auto": "repeat" for finite-difference analyses, else "voice"."""
    voice_periods: int = 20
    """[1] Cycles the voice rule averages where periods = 0 (fewer are faster but noisier under the contact)."""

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
    tract: TractParameters = TractParameters()
