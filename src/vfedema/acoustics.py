"""Voice output measures from the glottal flow (paper eqs. 9-10).

Radiated pressure of a piston in a baffle at distance r: for each Fourier component
p_hat = j rho c k q_hat exp(-j k r) / (2 pi r), k = 2 pi f / c (the paper's "k = f/c"
is a typo), i.e. p(t) = rho / (2 pi r) dQ/dt (t - r/c). SPL = 20 log10(p_rms / 20 uPa)
with p_rms the true RMS of the radiated waveform. CGS: rho g/cm^3, c cm/s, r cm,
Q cm^3/s, p dyn/cm^2 (0.1 Pa).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

P_REF = 2e-4  # 20 uPa in dyn/cm^2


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
            raise ValueError(f"acoustics.window = {self.window!r} must be 'periods', 'none' or 'tukey'")
        for name in ("rho", "c", "r"):
            if not getattr(self, name) > 0:
                raise ValueError(f"acoustics.{name} = {getattr(self, name)} must be > 0")


def whole_periods(x: np.ndarray, dt: float, f0: float) -> np.ndarray:
    """The last samples of ``x`` that span a whole number of periods 1/f0 (or all of it)."""
    x = np.asarray(x)
    n_periods = np.floor(x.size * dt * f0)
    if not np.isfinite(n_periods) or n_periods < 1:
        return x
    n = int(round(n_periods / (f0 * dt)))
    return x[-min(n, x.size) :]


def radiated_pressure(flow: np.ndarray, dt: float, ap: AcousticParameters) -> np.ndarray:
    """Radiated pressure waveform (dyn/cm^2) of a flow waveform ``flow`` (cm^3/s) sampled
    every ``dt`` s, by eq. (9) applied to its DFT (the record taken as periodic)."""
    q = np.asarray(flow, dtype=float)
    if ap.window == "periods":
        q = whole_periods(q, dt, fundamental_frequency(q, dt))
    elif ap.window == "tukey":
        from scipy.signal.windows import tukey

        q = q * tukey(q.size, ap.tukey_alpha)
    qh = np.fft.rfft(q)
    f = np.fft.rfftfreq(q.size, dt)
    k = 2 * np.pi * f / ap.c
    ph = 1j * ap.rho * ap.c * k * qh * np.exp(-1j * k * ap.r) / (2 * np.pi * ap.r)
    return np.fft.irfft(ph, n=q.size)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def spl_db(p_rms: float) -> float:
    """Sound pressure level (dB re 20 uPa) of an RMS pressure in dyn/cm^2, eq. (10)."""
    return float(20.0 * np.log10(max(p_rms, 1e-300) / P_REF))


def fundamental_frequency(x: np.ndarray, dt: float, *, pad: int = 16) -> float:
    """F0 (Hz): the peak of the zero-padded spectrum of ``x`` minus its mean, refined by
    a parabola through the log magnitudes of the peak and its neighbours."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = x.size * pad
    mag = np.abs(np.fft.rfft(x * np.hanning(x.size), n=n))
    f = np.fft.rfftfreq(n, dt)
    i = int(np.argmax(mag[1:]) + 1)
    if 1 <= i < mag.size - 1 and np.all(mag[i - 1 : i + 2] > 0):
        a, b, c = np.log(mag[i - 1 : i + 2])
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
        return float(f[i] + shift * (f[1] - f[0]))
    return float(f[i])


def closed_quotient(q: np.ndarray, factor: float = 1.5) -> float:
    """Fraction of samples with flow below ``factor`` times its minimum (paper Fig. 7)."""
    q = np.asarray(q)
    return float(np.mean(q < factor * np.min(q)))
