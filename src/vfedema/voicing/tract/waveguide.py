"""Kelly-Lochbaum concatenated tubes: forward and backward pressure waves per section,
scattering at the junctions, a per-section loss and the lip radiation load.

A tube is N sections of length dx = c tau, tau the tract's time step ("tick"), so a
wave crosses a section in one tick. The state holds, per section k, the forward wave
``fp[k]`` arriving at its outer (downstream) end and the backward wave ``bm[k]``
arriving at its inner end (dyn/cm^2). One tick (:func:`propagate`) scatters the waves
meeting at every junction and moves the outgoing ones across their sections, with the
section's amplitude factor alpha_k. At the junction of sections k and k + 1 the
pressure and volume velocity are continuous, so with the pressure-wave reflection
coefficient r_k = (A_k - A_{k+1}) / (A_k + A_{k+1}) and psi = r_k (f - b):

    f_out = f + psi   (into k + 1),   b_out = b + psi   (into k)

(Kelly & Lochbaum 1962; Story 1995, eqs. 2.9-2.10; psi as in Liljencrants 1985).
Volume velocity in a section: U = A (f - b) / (rho c); acoustic impedance Z = rho c / A.
Units: CGS (cm, cm^2, s, dyn/cm^2, cm^3/s, erg).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

# cm: the section length the loss coefficient is given for (c / (2 x 44.1 kHz), c = 350 m/s)
LOSS_REFERENCE_DX = 0.396825
# s: the time constant of the waves' running means, below which (f < 1 / (2 pi T), 8 Hz) the loss fades
DC_TIME = 0.02
LIP_RESISTANCE = 128.0 / (9.0 * np.pi**2)  # R / (rho c / A) of the piston load (Flanagan 1972)


def junction_reflection(area: np.ndarray) -> np.ndarray:
    """Pressure-wave reflection coefficients r_k = (A_k - A_{k+1}) / (A_k + A_{k+1})
    (1) of the N - 1 junctions of sections of ``area`` (N,) cm^2, for a wave coming
    from section k: 0 between equal areas, +1 into a closed end, -1 into an open one."""
    a = np.asarray(area, dtype=float)
    return (a[:-1] - a[1:]) / (a[:-1] + a[1:])


def section_attenuation(area: np.ndarray, dx: float, coefficient: float) -> np.ndarray:
    """Amplitude factor alpha_k (1) of a wave crossing section k of area ``area``
    (cm^2) and length ``dx`` (cm): (1 - coefficient / sqrt(A_k))^(dx / 0.396825 cm).
    Wall vibration and viscous boundary-layer losses scale with the perimeter over the
    area, ~ 1 / sqrt(A), per unit length; ``coefficient`` (cm) = 0.002 is the value of the
    wave-reflection model of Liljencrants (1985) and Story (1995), as in Titze's
    LeTalker, given there per section of 0.396825 cm. Frequency independent in the
    voice's band; :func:`propagate` keeps it off the waves' running means (the mean flow
    meets no resistance from it). 0: a lossless tube (alpha = 1)."""
    a = np.asarray(area, dtype=float)
    if coefficient == 0.0:
        return np.ones_like(a)
    return (1.0 - coefficient / np.sqrt(a)) ** (dx / LOSS_REFERENCE_DX)


@dataclass(frozen=True)
class Tube:
    """A concatenated-tube tract: ``area`` (N,) cm^2 per section of length ``dx`` (cm),
    the amplitude factor ``alpha`` (N,) per section crossing, the junctions'
    reflection coefficients ``r`` (N - 1,), the medium's ``rho`` (g/cm^3) and ``c``
    (cm/s), and ``beta`` (1), the weight of a tick's wave in the running means the loss
    spares (tau / DC_TIME, tau = dx / c; 0 with no loss)."""

    area: np.ndarray
    dx: float
    alpha: np.ndarray
    r: np.ndarray
    rho: float
    c: float
    beta: float = 0.0

    @classmethod
    def build(cls, area: np.ndarray, dx: float, rho: float, c: float, loss_coefficient: float = 0.0) -> Tube:
        area = np.asarray(area, dtype=float)
        alpha = section_attenuation(area, dx, loss_coefficient)
        beta = min(dx / c / DC_TIME, 1.0) if loss_coefficient > 0 else 0.0
        return cls(area, float(dx), alpha, junction_reflection(area), rho, c, beta)

    def loss_response(self, q: np.ndarray) -> np.ndarray:
        """The amplitude factor of each section at q = exp(-j omega tau), (N, n_q):
        alpha + (1 - alpha) beta / (1 - (1 - beta) q), 1 at zero frequency."""
        m = self.beta / (1.0 - (1.0 - self.beta) * np.asarray(q))
        return self.alpha[:, None] + (1.0 - self.alpha)[:, None] * m[None, :]

    @property
    def n(self) -> int:
        return self.area.size

    @property
    def length(self) -> float:
        """N dx (cm)."""
        return self.n * self.dx

    @property
    def impedance(self) -> np.ndarray:
        """Characteristic acoustic impedance Z_k = rho c / A_k (dyn s/cm^5) per section."""
        return self.rho * self.c / self.area

    def at_rest(self) -> tuple[np.ndarray, np.ndarray]:
        """(fp, bm): no waves."""
        return np.zeros(self.n), np.zeros(self.n)


def propagate(
    tube: Tube, fp: np.ndarray, bm: np.ndarray, f_in: float, b_in: float, means: tuple | None = None
) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, tuple]:
    """One tick: the waves (``fp``, ``bm``) scattered at the N - 1 junctions, with
    ``f_in`` the forward wave leaving the inner end (into section 0) and ``b_in`` the
    backward wave leaving the outer end (into section N - 1), all moved across their
    sections (times alpha). Returns the new (fp, bm).

    With ``means`` = (m_f, m_b), the running means of the waves entering each section
    (dyn/cm^2), m <- m + beta (w - m), the loss acts on the wave's departure from its mean
    only, w -> m + alpha (w - m): returns (fp, bm, new means)."""
    psi = tube.r * (fp[:-1] - bm[1:])
    f_new = np.empty_like(fp)
    b_new = np.empty_like(bm)
    f_new[0] = f_in
    f_new[1:] = fp[:-1] + psi
    b_new[:-1] = bm[1:] + psi
    b_new[-1] = b_in
    if means is None:
        return f_new * tube.alpha, b_new * tube.alpha
    mf, mb = means
    mf = mf + tube.beta * (f_new - mf)
    mb = mb + tube.beta * (b_new - mb)
    return mf + tube.alpha * (f_new - mf), mb + tube.alpha * (b_new - mb), (mf, mb)


def acoustic_energy(tube: Tube, fp: np.ndarray, bm: np.ndarray) -> float:
    """Acoustic energy (erg) of the waves in the tube: sum_k A_k dx (f_k^2 + b_k^2) /
    (rho c^2), a travelling wave's energy density being p^2 / (rho c^2). A lossless
    junction conserves A (f^2 + b^2) summed over its two sides, so a lossless tube with
    closed ends keeps this to round-off."""
    return float(np.sum(tube.area * (fp * fp + bm * bm)) * tube.dx / (tube.rho * tube.c**2))


@dataclass(frozen=True)
class LipRadiation:
    """The reflection at the lips as a first-order digital filter of the incident
    forward wave f: b_n = (n0 f_n + n1 f_{n-1} - d1 b_{n-1}) / d0, i.e. the reflection
    r(q) = (n0 + n1 q) / (d0 + d1 q), q = exp(-j omega tau)."""

    n0: float
    n1: float
    d0: float
    d1: float

    @classmethod
    def piston(cls, area: float, c: float, tick: float) -> LipRadiation:
        """The radiation load of a piston of area ``area`` (cm^2) in a baffle, low-frequency
        form: a resistance R and an inertance L in parallel, normalised by Z_c = rho c / A,
        R / Z_c = 128 / (9 pi^2), L / Z_c = 8 sqrt(A / pi) / (3 pi c) (s) (Flanagan 1972,
        Speech Analysis, Synthesis and Perception, eq. 3.41; Ishizaka & Flanagan 1972).
        z(s) = R L s / (R + L s); r = (z - 1) / (z + 1), discretised by the bilinear
        transform s = (2 / tau)(1 - q) / (1 + q) at the tick ``tau`` (s): its pole
        ((R + 1) L K - R) / ((R + 1) L K + R), K = 2 / tau, lies inside the unit circle
        for any tau (stable), r(0) = -1 (an open end at low frequency) and r = (R - 1) /
        (R + 1) at the Nyquist frequency."""
        R = LIP_RESISTANCE
        LK = 8.0 * np.sqrt(area / np.pi) / (3.0 * np.pi * c) * 2.0 / tick
        return cls((R - 1.0) * LK - R, -(R - 1.0) * LK - R, (R + 1.0) * LK + R, -(R + 1.0) * LK + R)

    @classmethod
    def open_end(cls) -> LipRadiation:
        """An ideal open end, r = -1 (p = 0 at the lips)."""
        return cls(-1.0, 0.0, 1.0, 0.0)

    def reflect(self, f: float, f_prev: float, b_prev: float) -> float:
        """The reflected wave b_n (dyn/cm^2) of the incident ``f`` = f_n, from the last
        incident and reflected waves."""
        return (self.n0 * f + self.n1 * f_prev - self.d1 * b_prev) / self.d0

    def response(self, q: np.ndarray) -> np.ndarray:
        """r(q) at q = exp(-j omega tau)."""
        return (self.n0 + self.n1 * q) / (self.d0 + self.d1 * q)


def lung_forward(p_lung: float, b: float, reflection: float) -> float:
    """The forward wave (dyn/cm^2) leaving the lungs' end of the trachea: a source of
    pressure ``p_lung`` (dyn/cm^2) behind a reflection ``reflection`` = r_L, f = (1 - r_L)
    / 2 p_lung + r_L b, with ``b`` the backward wave arriving there. Its impedance is
    Z (1 + r_L) / (1 - r_L), so at zero flow the pressure there is p_lung; r_L = -1 is an
    ideal pressure release (p = p_lung), Titze's LeTalker takes r_L = -0.8."""
    return 0.5 * (1.0 - reflection) * p_lung + reflection * b


@njit(cache=True)
def _tick(fp, bm, f_in, b_in, r, alpha, beta, mf, mb, with_means):
    """:func:`propagate` compiled: the new (fp, bm); ``mf``, ``mb`` (the running means,
    if ``with_means``) updated in place."""
    n = fp.size
    f_new = np.empty(n)
    b_new = np.empty(n)
    f_new[0] = f_in
    for k in range(n - 1):
        psi = r[k] * (fp[k] - bm[k + 1])
        f_new[k + 1] = fp[k] + psi
        b_new[k] = bm[k + 1] + psi
    b_new[n - 1] = b_in
    for k in range(n):
        if with_means:
            mf[k] = mf[k] + beta * (f_new[k] - mf[k])
            mb[k] = mb[k] + beta * (b_new[k] - mb[k])
            f_new[k] = mf[k] + alpha[k] * (f_new[k] - mf[k])
            b_new[k] = mb[k] + alpha[k] * (b_new[k] - mb[k])
        else:
            f_new[k] = f_new[k] * alpha[k]
            b_new[k] = b_new[k] * alpha[k]
    return f_new, b_new


@njit(cache=True)
def advance_ticks(ticks, a_jet, p_lung, p_sup, rho_air, supra, supra_tube, lips, sub, sub_tube, lung_reflection):
    """The tracts' ``ticks`` ticks of one voicing step in one call, as
    :meth:`~vfedema.voicing.tract.system.GlottalTracts.advance` composes them from
    :func:`propagate`, :meth:`LipRadiation.reflect`, :func:`lung_forward` and
    :func:`~vfedema.voicing.fluid.coupled_flow` (the same operations in the same order):
    the waves ``supra``, ``sub`` = (on, fp, bm, mf, mb, with_means), the tubes
    ``supra_tube`` = (r, alpha, beta, z_glottis, z_lips) and ``sub_tube`` = (r, alpha, beta,
    z_glottis), ``lips`` = (n0, n1, d0, d1, f_prev, b_prev); the arrays are not changed.
    Returns (fe, be, mfe, mbe, lip_f, lip_b, fs, bs, mfs, mbs, p_mouth, u_lips)."""
    on_e, fe, be, mfe, mbe, means_e = supra
    r_e, al_e, beta_e, z_e, z_lips = supra_tube
    on_s, fs, bs, mfs, mbs, means_s = sub
    r_s, al_s, beta_s, z_s = sub_tube
    n0, n1, d0, d1, lf, lb = lips
    mfe, mbe, mfs, mbs = mfe.copy(), mbe.copy(), mfs.copy(), mbs.copy()
    z = z_s + z_e
    p_mouth = u_lips = 0.0
    for _ in range(ticks):
        p_s0 = 2.0 * fs[-1] if on_s else p_lung
        p_e0 = p_sup + (2.0 * be[0] if on_e else 0.0)
        dp = p_s0 - p_e0
        u = 2.0 * dp / (z + np.sqrt(z * z + 2.0 * rho_air * abs(dp) / (a_jet * a_jet)))
        if on_e:
            b_lip = (n0 * fe[-1] + n1 * lf - d1 * lb) / d0
            lf, lb = fe[-1], b_lip
            p_mouth = lf + lb
            u_lips = (lf - lb) / z_lips
            fe, be = _tick(fe, be, be[0] + z_e * u, b_lip, r_e, al_e, beta_e, mfe, mbe, means_e)
        if on_s:
            f_lung = 0.5 * (1.0 - lung_reflection) * p_lung + lung_reflection * bs[0]
            fs, bs = _tick(fs, bs, f_lung, fs[-1] - z_s * u, r_s, al_s, beta_s, mfs, mbs, means_s)
    return fe, be, mfe, mbe, lf, lb, fs, bs, mfs, mbs, p_mouth, u_lips
