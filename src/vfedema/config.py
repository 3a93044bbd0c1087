"""Typed configuration: TOML -> frozen dataclasses, validated at the edge.

Sections map to the parameter dataclasses of the model; every Table I parameter has
a key. Unknown sections or keys, wrong types and out-of-range values are refused
with a message naming the key, its value and what is allowed. Presets shipped with
the package (``vfedema/presets/*.toml``) are loaded by name.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass, fields, is_dataclass, replace
from importlib import resources
from pathlib import Path

from .errors import UserError
from .execution.settings import ExecutionOptions
from .io.checked import read_text
from .solid.settings import MU_RANGE, NU_RANGE, SolidParameters
from .tissue.settings import (
    CompensationOptions,
    GrowthParameters,
    ModesOptions,
    ScheduleOptions,
    TissueParameters,
    forcing_target_problem,
)
from .units import PA
from .voicing.settings import (
    BETA_RANGE,
    GAMMA_RANGE,
    N_STEPS,
    PSUB_PA,
    AcousticParameters,
    ContactParameters,
    DamageParameters,
    FluidParameters,
    NewmarkParameters,
    OutputOptions,
    ProtocolOptions,
    SolverOptions,
    TractParameters,
    VoicingSettings,
)


class ConfigError(UserError, ValueError):
    """A configuration that cannot be used; the message names the key."""


@dataclass(frozen=True)
class MeshConfig:
    """The mesh: the M5 fold generated with gmsh from the parameters below (the paper's
    9,675-tet mesh at the defaults; :func:`vfedema.mesh.m5.generate_m5`), or a .msh file."""

    source: str = "m5"
    """[-] "m5" (generate the M5 mesh from the keys below) or the path of a gmsh .msh file (the keys unused)."""
    size_factor: float = 0.75
    """[1] Multiplies every element size (gmsh -clscale): 0.025 cm at the medial line, up to 0.125 cm, times this."""
    nz: int = 15
    """[1] Structured element layers along z (anterior-posterior); node planes at z = k length / nz."""
    glottal_angle_deg: float = 3.0
    """[deg] Angle of the medial surface, positive rising toward superior (the paper's 3 deg)."""
    length: float = 1.5
    """[cm] Anterior-posterior length of the fold (the extrusion in z)."""


@dataclass(frozen=True)
class SwellingConfig:
    """The swelling field mu (the local volume ratio, 1 = unswollen) a voicing run or a
    tissue run starts from: uniform per layer, or per cell from a file."""

    mu_cover: float = 1.0
    """[1] Swelling volume ratio mu of every cover cell (1: unswollen)."""
    mu_body: float = 1.0
    """[1] Swelling volume ratio mu of every body cell (1: unswollen)."""
    file: str = ""
    """[-] Per-cell mu overriding mu_cover, mu_body: a .npy, an .h5 with dataset "mu", or a tissue run's
    progress store ("": the uniform values)."""
    step: int = -1
    """[1] The tissue step taken from a tissue run's store in file (0: its unswollen start, -1: the last completed)."""


@dataclass(frozen=True)
class TimeConfig:
    """The voicing time scale: Newmark's time step and parameters and the number of steps
    of a run (:class:`~vfedema.voicing.settings.NewmarkParameters`)."""

    dt: float = NewmarkParameters.dt
    """[s] Newmark time step (5e-5 s, Table I)."""
    n_steps: int = N_STEPS
    """[1] Time steps of a run (8,191 of 5e-5 s: the paper's T = 0.4096 s, Table I); with voicing.average =
    "periods" the most a run may take."""
    gamma: float = NewmarkParameters.gamma
    """[1] Newmark gamma (1/2; > 1/2 adds numerical damping)."""
    beta: float = NewmarkParameters.beta
    """[1] Newmark beta (1/4: the average-acceleration rule)."""


@dataclass(frozen=True)
class VoicingConfig:
    """A voicing run's subglottal pressure and its onset, and how the run starts and what
    it averages (:class:`~vfedema.voicing.settings.ProtocolOptions`, whose checks apply)."""

    psub_pa: float = PSUB_PA
    """[Pa] Subglottal pressure of a voicing run (400 Pa nominal, Table I); a tissue run's SPL target is set at it."""
    psub_ramp_s: float = 0.0
    """[s] Time over which p_sub ramps linearly from 0 in a run from rest (0: a step at t = 0, the paper's)."""
    start: str = ProtocolOptions.start
    """[-] "rest" | "warm": from the static swollen state at rest (the paper's), or from the end of the run before
    in a tissue run or growth-rate analysis, carried onto the new static state (a run of its own: at rest)."""
    average: str = ProtocolOptions.average
    """[-] "auto" | "latter-half" | "periods": the latter half of time.n_steps steps (the paper's), or whole cycles
    once settled; "auto": "periods" in tissue runs and growth-rate analyses, else "latter-half"."""
    periods: int = ProtocolOptions.periods
    """[1] Glottal cycles to average ("repeat": at least; 0: the rule's own, voice_periods or 10)."""
    settle_tol: float = ProtocolOptions.settle_tol
    """[1] Relative tolerance of the settling rule (0: the rule's own, 1e-3 for "voice", 0.02 for "repeat")."""
    settle: str = ProtocolOptions.settle
    """[-] "auto" | "voice" | "repeat": settled once period, mean flow and RMS dQ/dt agree over two blocks of 4
    cycles, or once cycles repeat (damage fields too); "auto": "repeat" for finite-difference analyses, else "voice"."""
    voice_periods: int = ProtocolOptions.voice_periods
    """[1] Cycles the voice rule averages where periods = 0 (fewer are faster but noisier under the contact)."""

    def __post_init__(self):
        self.protocol()  # checks start, average, settle and voice_periods

    def protocol(self) -> ProtocolOptions:
        return ProtocolOptions(
            self.start,
            self.average,
            self.periods,
            self.settle_tol,
            settle=self.settle,
            voice_periods=self.voice_periods,
        )


@dataclass(frozen=True)
class Config:
    mesh: MeshConfig = MeshConfig()
    swelling: SwellingConfig = SwellingConfig()
    solid: SolidParameters = SolidParameters()
    fluid: FluidParameters = FluidParameters()
    contact: ContactParameters = ContactParameters()
    acoustics: AcousticParameters = AcousticParameters()
    time: TimeConfig = TimeConfig()
    solver: SolverOptions = SolverOptions()
    output: OutputOptions = OutputOptions()
    damage: DamageParameters = DamageParameters()
    voicing: VoicingConfig = VoicingConfig()
    tissue: TissueParameters = TissueParameters()
    compensation: CompensationOptions = CompensationOptions()
    growth: GrowthParameters = GrowthParameters()
    modes: ModesOptions = ModesOptions()
    execution: ExecutionOptions = ExecutionOptions()
    schedule: ScheduleOptions = ScheduleOptions()
    tract: TractParameters = TractParameters()


# allowed ranges (inclusive) of numeric keys; None = unbounded on that side
RANGES: dict[str, tuple[float | None, float | None]] = {
    "mesh.size_factor": (0.2, 5.0),
    "mesh.nz": (2, 200),
    "mesh.glottal_angle_deg": (-10.0, 15.0),
    "mesh.length": (0.1, 5.0),
    "swelling.mu_cover": MU_RANGE,
    "swelling.mu_body": MU_RANGE,
    "solid.e_body": (1.0, 1e9),
    "solid.e_cover": (1.0, 1e9),
    "solid.nu": NU_RANGE,
    "solid.eta": (0.0, 1e4),
    "solid.rho": (1e-3, 100.0),
    "solid.m_body": (-5.0, 5.0),
    "solid.m_cover": (-5.0, 5.0),
    "solid.e_epi": (0.0, 1e10),
    "solid.nu_epi": NU_RANGE,
    "solid.d_epi": (0.0, 0.1),
    "fluid.rho_air": (1e-5, 1.0),
    "fluid.p_sup": (-1e5, 1e5),
    "fluid.r_sep": (1.0, 5.0),
    "fluid.area_floor": (1e-6, 0.1),
    "fluid.half_gap": (1e-4, 0.5),
    "contact.k": (0.0, 1e20),
    "contact.offset": (0.0, 0.1),
    "acoustics.rho": (1e-5, 1.0),
    "acoustics.c": (1.0, 1e7),
    "acoustics.r": (1.0, 1e5),
    "acoustics.tukey_alpha": (0.0, 1.0),
    "tract.supraglottal_length_cm": (1.0, 50.0),
    "tract.subglottal_length_cm": (1.0, 50.0),
    "tract.loss_coefficient": (0.0, 0.05),
    "tract.lung_reflection": (-1.0, 0.95),
    "tract.substeps": (1, 64),
    "time.dt": (1e-7, 1e-3),
    "time.n_steps": (1, 1_000_000),  # 50 s of voicing at the paper's dt
    "time.gamma": GAMMA_RANGE,
    "time.beta": BETA_RANGE,
    "solver.abs_tol": (1e-14, 1.0),
    "solver.rel_tol": (0.0, 1e-2),
    "solver.max_iter": (1, 200),
    "solver.slow_ratio": (1e-3, 1.0),
    "solver.max_reuse_iters": (1, 100),
    "solver.keep_factors": (0, 64),
    "solver.predict_ratio": (0.0, 0.99),  # 0: every update's residual is checked
    "output.field_every": (0, 10_000_000),
    "output.audio_full_scale_pa": (1e-3, 1e4),
    "output.audio_seconds": (0.0, 60.0),
    "voicing.psub_pa": (0.0, 5000.0),
    "voicing.psub_ramp_s": (0.0, 0.2),
    "voicing.periods": (0, 10_000),  # 0: the settling rule's own
    "voicing.settle_tol": (0.0, 1.0),  # 0: the settling rule's own
    "voicing.voice_periods": (2, 10_000),
    "tissue.K": (0.0, 1.0),
    "tissue.H": (0.0, 100.0),
    "tissue.K_cover": (0.0, 1.0),
    "tissue.K_body": (0.0, 1.0),
    "tissue.H_cover": (0.0, 100.0),
    "tissue.H_body": (0.0, 100.0),
    "tissue.dt_max_h": (1e-6, 100.0),
    "tissue.dmu_max": (1e-4, 0.5),
    "tissue.t_final_h": (0.0, 1000.0),
    "tissue.tol": (1e-7, 0.5),
    "compensation.dp_fd_pa": (0.01, 500.0),
    "compensation.tol_pa": (1e-9, 1.0),
    "compensation.max_iter": (1, 100),
    "compensation.psub_min_pa": (1.0, 5000.0),
    "compensation.psub_max_pa": (1.0, 10000.0),
    "compensation.workers": (0, 256),
    "compensation.fail_gap_pa": (0.01, 1000.0),
    "growth.cover_volume_increase": (1e-4, 0.2),
    "growth.dpsub_pa": (0.01, 500.0),
    "growth.lambda_fast": (-100.0, 100.0),
    "growth.lambda_slow": (-100.0, 100.0),
    "growth.dmu_peak_max": (1e-3, 2.0),
    "modes.count": (1, 200),
    "modes.tol": (1e-12, 1.0),
    "modes.max_matvecs": (6, 100_000),
    "modes.step": (1e-3, 10.0),
    "execution.workers": (0, 4096),
    "schedule.days": (1, 3650),
    "schedule.duty": (0.0, 1.0),
    "schedule.loudness_db": (-40.0, 40.0),
    "schedule.recovery_fraction": (0.0, 1.0),
    "execution.threads_per_run": (0, 1024),
}


def _coerce_bool(key: str, value):
    if not isinstance(value, bool):
        raise ConfigError(f"{key} = {value!r} must be true or false")
    return value


def _coerce_int(key: str, value):
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{key} = {value!r} must be an integer")
    return value


def _coerce_float(key: str, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key} = {value!r} must be a number")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{key} = {value!r} must be finite")
    return value


def _coerce_str(key: str, value):
    if not isinstance(value, str):
        raise ConfigError(f"{key} = {value!r} must be a string")
    return value


def _coerce_int_tuple(key: str, value):
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
        raise ConfigError(f"{key} = {value!r} must be a list of integers")
    return tuple(value)


def _coerce_as(tp, key: str, value):
    """``value`` checked against (and converted to) the field type ``tp``: bool, int,
    float (finite), str or a tuple of ints, or an optional one of these (unset: the key
    left out); other types as given."""
    args = typing.get_args(tp)
    if type(None) in args and len(args) == 2:
        tp = next(a for a in args if a is not type(None))
    if tp is bool:
        return _coerce_bool(key, value)
    if tp is int:
        return _coerce_int(key, value)
    if tp is float:
        return _coerce_float(key, value)
    if tp is str:
        return _coerce_str(key, value)
    if typing.get_origin(tp) is tuple and typing.get_args(tp)[0] is int:
        return _coerce_int_tuple(key, value)
    if typing.get_origin(tp) is tuple:  # a list of tables (schedule.blocks), checked by its section
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key} = {value!r} must be a list of tables")
        return tuple(value)
    return value


def _check_range(key: str, value) -> None:
    """A number outside the key's :data:`RANGES` entry is a :class:`ConfigError`."""
    if key in RANGES and isinstance(value, (int, float)):
        lo, hi = RANGES[key]
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise ConfigError(f"{key} = {value!r} is out of range: allowed [{lo}, {hi}]")


def _coerce(section: str, f: dataclasses.Field, value):
    """A configuration value for field ``f`` of ``[section]``: of the field's type and
    within its range (booleans are not range-checked)."""
    key = f"{section}.{f.name}"
    tp = typing.get_type_hints(_SECTION_TYPES[section])[f.name]
    value = _coerce_as(tp, key, value)
    if tp is not bool:
        _check_range(key, value)
    return value


_SECTION_TYPES = typing.get_type_hints(Config)


def config_from_dict(data: dict, base: Config | None = None) -> Config:
    """Build a :class:`Config` from nested dicts (as read from TOML) over ``base``."""
    base = base or Config()
    unknown = [k for k in data if k not in _SECTION_TYPES]
    if unknown:
        raise ConfigError(f"unknown configuration section(s) {unknown}; allowed: {sorted(_SECTION_TYPES)}")
    new = {}
    for section, values in data.items():
        if not isinstance(values, dict):
            raise ConfigError(f"[{section}] must be a table of key = value pairs")
        cls = _SECTION_TYPES[section]
        allowed = {f.name: f for f in fields(cls)}
        bad = [k for k in values if k not in allowed]
        if bad:
            raise ConfigError(
                f"unknown key(s) {[f'{section}.{k}' for k in bad]}; allowed in [{section}]: {sorted(allowed)}"
            )
        kw = {k: _coerce(section, allowed[k], v) for k, v in values.items()}
        try:
            new[section] = replace(getattr(base, section), **kw)
        except ValueError as exc:
            raise ConfigError(f"[{section}]: {exc}") from exc
    cfg = replace(base, **new)
    _check_pairs(cfg)
    return cfg


def _check_pairs(cfg: Config) -> None:
    """Keys of two sections that only work together, refused when the configuration is
    read (ConfigError naming both)."""
    if cfg.damage.ser_form == "reference-code" and cfg.solid.law != "svk":
        raise ConfigError(
            f"damage.ser_form = 'reference-code' is defined for solid.law = 'svk' only (got {cfg.solid.law!r})"
        )
    why = forcing_target_problem(cfg.tissue, cfg.compensation)
    if why:
        raise ConfigError(why)
    loud = [b.loudness_db for b in cfg.schedule.effective_blocks() if not b.rest and b.loudness_db != 0.0]
    if cfg.tissue.forcing == "damage-change" and loud:
        raise ConfigError(
            f"tissue.forcing = 'damage-change' subtracts the unswollen fold's damage at the nominal loudness; "
            f"schedule blocks at {loud[0]:+g} dB would need it at theirs: use tissue.forcing = 'damage' or "
            "loudness_db = 0"
        )


def preset_names() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("vfedema.presets").iterdir() if p.name.endswith(".toml"))


def _resolve_source(source: str | Path, relative_to: Path | None = None) -> str | Path:
    """A preset name (str) or the path of a TOML file; a relative path in a file's
    ``extends`` is taken from that file's directory (``relative_to``)."""
    s = str(source)
    if s in preset_names() and not (relative_to is not None and (relative_to / s).is_file()):
        return s
    p = Path(s)
    if relative_to is not None and not p.is_absolute():
        p = relative_to / p
    return p


def _read_text(p: Path) -> str:
    """A configuration file's UTF-8 text, read by :func:`vfedema.io.checked.read_text`
    (a problem with the file is a :class:`ConfigError`)."""
    try:
        return read_text(p, "configuration file")
    except UserError as exc:
        raise ConfigError(str(exc)) from None


def _read_toml(source: str | Path) -> tuple[dict, str]:
    if isinstance(source, str) and source in preset_names():
        text = resources.files("vfedema.presets").joinpath(f"{source}.toml").read_text()
    else:
        p = Path(source)
        if p.suffix != ".toml" and not p.exists():
            raise ConfigError(f"configuration {str(source)!r} is neither a .toml file nor a preset ({preset_names()})")
        if not p.exists():
            raise ConfigError(f"configuration file {str(p)!r} does not exist")
        text = _read_text(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: invalid TOML: {exc}") from exc
    if not isinstance(source, str) and not any(v != {} for v in data.values()):
        # an empty file must not run the built-in defaults unasked (they are no preset)
        raise ConfigError(
            f"configuration file {str(source)!r} sets nothing (it is empty, or holds only comments or empty "
            'sections): name a preset to run its values (e.g. paper), or start the file with extends = "paper"'
        )
    return data, text


def _source_chain(source: str | Path) -> list[tuple[str | Path, dict, str]]:
    """``source`` and the files it ``extends``, nearest first: (source, data, text)
    each, with ``extends`` checked (a string, no loop)."""
    chain = []
    seen: list[str] = []
    src: str | Path | None = _resolve_source(source)
    while src is not None:
        key = f"preset {src}" if isinstance(src, str) else str(Path(src).resolve())
        if key in seen:
            loop = " -> ".join([*seen, key])
            raise ConfigError(f"configuration 'extends' loop: {loop} (a file extends itself through this chain)")
        seen.append(key)
        data, text = _read_toml(src)
        extends = data.pop("extends", None)
        if extends is not None and (not isinstance(extends, str) or not extends.strip()):
            raise ConfigError(f"{src}: extends = {extends!r} must be a string (a preset name or a .toml path)")
        chain.append((src, data, text))
        src = _resolve_source(extends, Path(src).parent if isinstance(src, Path) else None) if extends else None
    return chain


def parse_override(item: str, flag: str = "--set") -> tuple[str, str, object]:
    """``section.key=value`` (value as a TOML literal, else a string); ``flag``: the
    option it was given with, named in the error."""
    if "=" not in item or "." not in item.split("=", 1)[0]:
        raise ConfigError(f"{flag} {item!r}: expected section.key=value")
    lhs, rhs = item.split("=", 1)
    section, key = lhs.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {rhs.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs.strip()
    return section, key, value


def load_config(source: str | Path = "paper", overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """A preset name or TOML path, with ``section.key=value`` overrides applied on top."""
    cfg = Config()
    for _, data, _ in reversed(_source_chain(source)):
        cfg = config_from_dict(data, cfg)
    return apply_overrides(cfg, overrides)


def _header(text: str) -> list[str]:
    """The leading comment lines of a TOML text (a preset's explanation)."""
    out = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        out.append(line)
    return out


def show_config(source: str | Path = "paper", overrides: list[str] | tuple[str, ...] = ()) -> str:
    """The fully resolved configuration as TOML text (after ``extends`` and
    ``overrides``), headed by the explanations of the files it was built from. The text
    loads back (:func:`load_config`) to the same configuration."""
    cfg = load_config(source, overrides)
    lines = [
        f"# vfedema configuration resolved from {str(source)!r}"
        + (f" with --set {' '.join(overrides)}" if overrides else "")
    ]
    for src, _, text in _source_chain(source):
        head = _header(text)
        if head:
            lines += ["#", f"# from {src}:", *head]
    lines.append("")
    return "\n".join(lines) + "\n" + to_toml(cfg)


def apply_overrides(cfg: Config, overrides: list[str] | tuple[str, ...]) -> Config:
    """``cfg`` with ``section.key=value`` overrides applied (each checked)."""
    extra: dict[str, dict] = {}
    for item in overrides:
        section, key, value = parse_override(item)
        extra.setdefault(section, {})[key] = value
    return config_from_dict(extra, cfg) if extra else cfg


# Keys a stored tissue run may be resumed with changed: they change how far it runs or
# what else it writes, never the numbers of the steps it has (or will) compute.
RESUME_SAFE_KEYS = (
    "tissue.t_final_h",
    "output.field_every",
    "output.probes",
    "compensation.workers",
    "execution.scheduler",
    "execution.workers",
    "execution.threads_per_run",
)


def config_differences(old: Config, new: Config) -> list[tuple[str, object, object]]:
    """``(section.key, old value, new value)`` for every key in which two
    configurations differ."""
    a, b = config_to_dict(old), config_to_dict(new)
    out = []
    for section in a:
        for key in a[section]:
            if a[section][key] != b[section][key]:
                out.append((f"{section}.{key}", a[section][key], b[section][key]))
    return out


# (section, key, what a stored configuration without the key held): written before
# the key existed, it ran as the values given
_STORED_BEFORE = (
    # plain Newton updates, and each refactorization a factorization
    ("solver", "contact_step", {"contact_step": "newton", "keep_factors": 0}),
    # Newton started from Newmark's acceleration predictor
    ("solver", "predictor", {"predictor": "acceleration"}),
    # the compensation's first slope was a difference
    ("compensation", "first_slope", {"first_slope": "difference"}),
    # every trial run of the compensation ran to its end
    ("compensation", "early_stop", {"early_stop": 0.0}),
    # one trial run of the compensation at a time (the plain secant search)
    ("compensation", "workers", {"workers": 1}),
    # the contact's nodal forces by nodal areas
    ("contact", "distribution", {"distribution": "lumped"}),
    # every last Newton update evaluated
    ("solver", "predict_ratio", {"predict_ratio": 0.0}),
    # no factors kept for reuse (texts that have solver.contact_step but not this key)
    ("solver", "keep_factors", {"keep_factors": 0}),
)


def config_from_toml(text: str, what: str = "stored configuration") -> Config:
    """A :class:`Config` from a TOML text written by :func:`to_toml`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{what}: invalid TOML: {exc}") from exc
    voicing = data.get("voicing")
    if isinstance(voicing, dict) and "psub_pa" in voicing and "start" not in voicing:
        # written before voicing.start and voicing.average existed: its runs were the
        # paper's protocol (from rest, latter half)
        data["voicing"] = {**voicing, "start": "rest", "average": "latter-half"}
    elif isinstance(voicing, dict) and "start" in voicing and "settle" not in voicing:
        # written before voicing.settle existed: its whole-period runs settled by the
        # repeat rule (its periods and settle_tol are stored with it)
        data["voicing"] = {**voicing, "settle": "repeat"}
    solver = data.get("solver")
    if isinstance(solver, dict) and "linear_solver" not in solver:
        raise ConfigError(
            f"{what}: written before solver.linear_solver existed, by a version whose float64 LU and Newton "
            "predictor no configuration reproduces today: run it again"
        )
    for section, key, held in _STORED_BEFORE:
        sec = data.get(section)
        if isinstance(sec, dict) and key not in sec:
            data[section] = {**sec, **held}
    tissue = data.get("tissue")
    if isinstance(tissue, dict) and tissue.get("integrator") == "adaptive":
        # an adaptive run written before these keys existed ran with what they now switch
        # on or off (an Euler run never reads them, so it keeps today's defaults):
        # AB2's swelling accepted, the controller's safety 0.9, no early rejection
        held = {"corrector": "none", "safety": 0.9, "early_reject": 0.0}
        data["tissue"] = {**{k: v for k, v in held.items() if k not in tissue}, **tissue}
    return config_from_dict(data)


def config_to_dict(cfg) -> dict:
    """Nested plain dict (TOML-ready) of a config dataclass."""
    out = {}
    for f in fields(cfg):
        v = getattr(cfg, f.name)
        if is_dataclass(v):
            out[f.name] = config_to_dict(v)
        elif isinstance(v, tuple):
            out[f.name] = [config_to_dict(x) if is_dataclass(x) else x for x in v]
        else:
            out[f.name] = v
    return out


def _toml_value(v) -> str:
    """A value as a TOML literal (bool, string, number, list, inline table)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items() if x is not None) + "}"
    return repr(v)


# sections to_toml leaves out when they hold these defaults
_LEFT_OUT_AT_DEFAULT = {
    "execution": ExecutionOptions(),
    "modes": ModesOptions(),
    "schedule": ScheduleOptions(),
    "tract": TractParameters(),
}


def to_toml(cfg: Config) -> str:
    """Serialise a config to TOML text (used for provenance in outputs, and as the
    identity of a stored run). The ``[execution]`` section, where the runs go and not
    what they compute, is left out when it holds the defaults."""
    lines = []
    for section, values in config_to_dict(cfg).items():
        # where the runs go, and the growth-mode analysis's options, are left out when
        # they hold the defaults (so that the text, a stored run's identity, is the same
        # as before these sections existed)
        if section in _LEFT_OUT_AT_DEFAULT and getattr(cfg, section) == _LEFT_OUT_AT_DEFAULT[section]:
            continue
        lines.append(f"[{section}]")
        for k, v in values.items():
            if v is None:  # an optional key left unset: TOML has no null
                continue
            lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)


def analysis_config(cfg: Config) -> Config:
    """``cfg`` for the runs of an analysis by finite differences (the growth-rate
    analysis, the growth modes): ``voicing.settle = "auto"`` made "repeat". Their runs
    are nearby states of a fold whose motion repeats (every 9 cycles unswollen, every
    4 to 21 swollen by 1%), and their differences are a few percent of each cell's
    damage, so each run's mean must be exact per cell, as whole repeats make it; the
    voice rule's 20 cycles hold a fraction of a repeat's ringing at the contact."""
    if cfg.voicing.settle != "auto":
        return cfg
    return replace(cfg, voicing=replace(cfg.voicing, settle="repeat"))


def voicing_settings(cfg: Config, *, series: bool = False) -> VoicingSettings:
    """The physics and numerics of a voicing run (psub converted Pa -> dyn/cm^2);
    ``series``: for the runs of a tissue run or growth-rate analysis (which resolves
    ``voicing.average = "auto"``)."""
    return VoicingSettings(
        solid=cfg.solid,
        fluid=cfg.fluid,
        contact=cfg.contact,
        acoustics=cfg.acoustics,
        newmark=NewmarkParameters(dt=cfg.time.dt, gamma=cfg.time.gamma, beta=cfg.time.beta),
        solver=cfg.solver,
        output=cfg.output,
        damage=cfg.damage,
        protocol=cfg.voicing.protocol().resolved(series),
        psub=cfg.voicing.psub_pa * PA,
        psub_ramp_s=cfg.voicing.psub_ramp_s,
        n_steps=cfg.time.n_steps,
        tract=cfg.tract,
    )
