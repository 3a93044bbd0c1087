"""The two tracts of a voicing run and their ends: the supraglottal tract from the
glottis to the lips (piston radiation load), the trachea from the lungs (pressure
source p_lung behind the reflection r_L) to the glottis, advanced ``substeps`` ticks
per voicing step with the glottis of the step (its jet area) held.

At the glottis the tracts give the pressures that drive the flow,

    p_s = 2 f_s - Z_s U,   p_e = p_sup + 2 b_e + Z_e U,

f_s and b_e the waves arriving there at the step's start (dyn/cm^2), Z = rho c / A of
the sections at the glottis (dyn s/cm^5); a side without a tract has Z = 0 and its
configured pressure (p_sub below, ``fluid.p_sup`` above). The flow closes the pair
(:func:`vfedema.voicing.fluid.bernoulli_tract`); within a step it is solved again at
every tick from the waves arriving then (:func:`~vfedema.voicing.fluid.coupled_flow`),
so the glottis is a resistance to the tracts at every tick: over a tick of tau s the
tracts give the jet tau (p_s - p_e) U = tau rho abs(U)^3 / (2 a_jet^2) >= 0 of their
acoustic energy (erg) and gain none. (Holding U over the ticks instead makes the
glottis a sample-and-hold source that is not passive: lossless tracts then gain energy,
and coarse folds with /a/, /i/ or /u/ diverge at 8-9 kHz; see the vocal-tract theory
page.)
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..fluid import coupled_flow
from ..settings import AcousticParameters, TractParameters, TractState
from .areas import AreaFunction, area_function, resample
from .spectrum import formants
from .waveguide import LipRadiation, Tube, advance_ticks, lung_forward, propagate


@dataclass(frozen=True)
class TractOutput:
    """What the tracts give at the end of a voicing step: the pressure at the lips
    p_mouth (dyn/cm^2) and the volume velocity out of the lips U_lips (cm^3/s)."""

    p_mouth: float
    u_lips: float


@dataclass(frozen=True)
class GlottalTracts:
    """The tracts of a run: ``supra`` (and its ``lips``) and ``sub`` (either None),
    the trachea's lower-end reflection ``lung_reflection``, ``substeps`` ticks of
    ``tick`` s per voicing step, the supraglottal ``p_sup`` (dyn/cm^2), the density of
    the glottal jet ``rho_air`` (g/cm^3) and where the area functions came from
    (``sources``)."""

    supra: Tube | None
    lips: LipRadiation | None
    sub: Tube | None
    lung_reflection: float
    substeps: int
    tick: float
    p_sup: float
    rho_air: float
    sources: dict

    @classmethod
    def build(
        cls, tp: TractParameters, ap: AcousticParameters, dt: float, p_sup: float = 0.0, rho_air: float = 1.2e-3
    ) -> GlottalTracts:
        """The tracts ``tp`` asks for, in the medium ``ap`` (rho, c), ``dt`` (s) the voicing
        step: sections of dx = c dt / substeps; ``p_sup`` and ``rho_air`` those of the flow."""
        tick = dt / tp.substeps
        dx = ap.c * tick
        coeff = tp.loss_coefficient if tp.loss == "perimeter" else 0.0
        supra = lips = sub = None
        sources = {}
        if tp.supraglottal != "none":
            af = area_function(tp.supraglottal, supraglottal=True, length_cm=tp.supraglottal_length_cm)
            supra = Tube.build(resample(af, dx), dx, ap.rho, ap.c, coeff)
            lips = LipRadiation.piston(float(supra.area[-1]), ap.c, tick)
            sources["supraglottal"] = _described(af, supra)
        if tp.subglottal != "none":
            af = area_function(tp.subglottal, supraglottal=False, length_cm=tp.subglottal_length_cm)
            # the file runs from the glottis down; the tube from the lungs (section 0) up
            sub = Tube.build(resample(af, dx)[::-1].copy(), dx, ap.rho, ap.c, coeff)
            sources["subglottal"] = _described(af, sub)
        return cls(
            supra, lips, sub, float(tp.lung_reflection), int(tp.substeps), float(tick), float(p_sup), rho_air, sources
        )

    @property
    def z_sub(self) -> float:
        """Z_s = rho c / A of the trachea's section at the glottis (0 without one)."""
        return float(self.sub.impedance[-1]) if self.sub is not None else 0.0

    @property
    def z_sup(self) -> float:
        """Z_e = rho c / A of the supraglottal section at the glottis (0 without one)."""
        return float(self.supra.impedance[0]) if self.supra is not None else 0.0

    def at_rest(self) -> TractState:
        """No waves in either tract."""
        fe, be = self.supra.at_rest() if self.supra is not None else (None, None)
        fs, bs = self.sub.at_rest() if self.sub is not None else (None, None)
        me = self.supra.at_rest() if self.supra is not None else None
        ms = self.sub.at_rest() if self.sub is not None else None
        return TractState(fe, be, 0.0, 0.0, fs, bs, me, ms)

    def open_pressures(self, state: TractState, p_lung: float) -> tuple[float, float]:
        """(p_s0, p_e0) (dyn/cm^2): the pressures at the glottis at zero flow, 2 f_s
        (or p_lung without a trachea) and p_sup + 2 b_e (or p_sup)."""
        p_s0 = 2.0 * float(state.fp_s[-1]) if self.sub is not None else p_lung
        p_e0 = self.p_sup + (2.0 * float(state.bm_e[0]) if self.supra is not None else 0.0)
        return p_s0, p_e0

    @functools.cached_property
    def _kernel_tubes(self) -> tuple:
        """What :func:`~.waveguide.advance_ticks` needs of the tubes and lips, fixed for
        the run, built once: per tube (r, alpha, beta, Z at the glottis) (and Z at the
        lips for the supraglottal one), zeros where there is none; the lip filter's
        (n0, n1, d0, d1)."""
        none = np.zeros(0)
        e, sb, lp = self.supra, self.sub, self.lips
        supra = (
            (e.r, e.alpha, float(e.beta), self.z_sup, float(e.impedance[-1]))
            if e is not None
            else (none, none, 0.0, 0.0, 1.0)
        )
        sub = (sb.r, sb.alpha, float(sb.beta), self.z_sub) if sb is not None else (none, none, 0.0, 0.0)
        lips = (lp.n0, lp.n1, lp.d0, lp.d1) if lp is not None else (1.0, 0.0, 1.0, 0.0)
        return supra, sub, lips

    def advance(self, state: TractState, a_jet: float, p_lung: float) -> tuple[TractState, TractOutput]:
        """``substeps`` ticks through a glottis of jet area ``a_jet`` (cm^2) with the lung
        pressure ``p_lung`` (dyn/cm^2) held, the flow solved at each tick from the waves
        arriving then: the state at the end of the step and its output. In one compiled
        call (:func:`~.waveguide.advance_ticks`), equal to :meth:`advance_composed` to the
        bit (measured on the paper run with /a/ and the trachea: about 0.15 ms a step
        less than the composed form's eight calls a step)."""
        e, sb = self.supra, self.sub
        me, ms = state.means_e, state.means_s
        supra_tube, sub_tube, lips = self._kernel_tubes
        fe, be, mfe, mbe, lf, lb, fs, bs, mfs, mbs, p_mouth, u_lips = advance_ticks(
            int(self.substeps),
            float(a_jet),
            float(p_lung),
            float(self.p_sup),
            float(self.rho_air),
            _kernel_waves(e, state.fp_e, state.bm_e, me),
            supra_tube,
            (*lips, float(state.lip_f), float(state.lip_b)),
            _kernel_waves(sb, state.fp_s, state.bm_s, ms),
            sub_tube,
            float(self.lung_reflection),
        )
        new = TractState(
            fe if e is not None else None,
            be if e is not None else None,
            float(lf),
            float(lb),
            fs if sb is not None else None,
            bs if sb is not None else None,
            (mfe, mbe) if me is not None else None,
            (mfs, mbs) if ms is not None else None,
        )
        return new, TractOutput(float(p_mouth), float(u_lips))

    def advance_composed(self, state: TractState, a_jet: float, p_lung: float) -> tuple[TractState, TractOutput]:
        """:meth:`advance` composed in Python from :func:`~.waveguide.propagate`,
        :meth:`~.waveguide.LipRadiation.reflect`, :func:`~.waveguide.lung_forward` and
        :func:`~vfedema.voicing.fluid.coupled_flow` (the reference its compiled form is
        tested against)."""
        fe, be, lf, lb, fs, bs = state.fp_e, state.bm_e, state.lip_f, state.lip_b, state.fp_s, state.bm_s
        me, ms = state.means_e, state.means_s
        z_s, z_e, z = self.z_sub, self.z_sup, self.z_sub + self.z_sup
        p_mouth = u_lips = 0.0
        for _ in range(self.substeps):
            p_s0 = 2.0 * float(fs[-1]) if fs is not None else p_lung
            p_e0 = self.p_sup + (2.0 * float(be[0]) if be is not None else 0.0)
            u = float(coupled_flow(a_jet, p_s0 - p_e0, z, self.rho_air))
            if self.supra is not None:
                t = self.supra
                b_lip = self.lips.reflect(float(fe[-1]), lf, lb)
                lf, lb = float(fe[-1]), b_lip
                p_mouth = lf + lb
                u_lips = (lf - lb) / float(t.impedance[-1])
                fe, be, me = propagate(t, fe, be, float(be[0]) + z_e * u, b_lip, me)
            if self.sub is not None:
                t = self.sub
                f_lung = lung_forward(p_lung, float(bs[0]), self.lung_reflection)
                fs, bs, ms = propagate(t, fs, bs, f_lung, float(fs[-1]) - z_s * u, ms)
        return TractState(fe, be, lf, lb, fs, bs, me, ms), TractOutput(p_mouth, u_lips)

    def formants_hz(self, n: int = 4) -> list[float]:
        """The first ``n`` formants of the supraglottal tract (Hz; :func:`.spectrum.formants`),
        empty without one."""
        if self.supra is None:
            return []
        return formants(self.supra, self.lips, self.tick, n)


def _kernel_waves(tube: Tube | None, fp, bm, means) -> tuple:
    """A tube's waves for :func:`~.waveguide.advance_ticks`: (on, fp, bm, m_f, m_b,
    with_means), empty arrays where there is no tube or no running means."""
    none = np.zeros(0)
    if tube is None:
        return False, none, none, none, none, False
    mf, mb = means if means is not None else (none, none)
    return True, fp, bm, mf, mb, means is not None


def _described(af: AreaFunction, tube: Tube) -> str:
    return f"{af.source}; {af.length:.4g} cm resampled to {tube.n} sections of {tube.dx:.4g} cm ({tube.length:.4g} cm)"
