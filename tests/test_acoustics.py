"""Voice measures: piston-in-baffle radiation (eqs. 9-10), F0, closed quotient."""

import numpy as np
import pytest

from vfedema.voicing.acoustics import (
    AcousticParameters,
    closed_quotient,
    fundamental_frequency,
    radiated_pressure,
    rms,
    spl_db,
)

DT = 5e-5


def test_sinusoidal_flow_radiates_closed_form():
    """Q = Q0 sin(2 pi f t): p(t) = rho/(2 pi r) dQ/dt, so p_rms = rho Q0 f / (r sqrt 2)."""
    f, Q0 = 157.3, 180.0
    t = np.arange(4096) * DT  # 0.2048 s: not a whole number of periods
    q = 300.0 + Q0 * np.sin(2 * np.pi * f * t)
    ap = AcousticParameters()
    exact = ap.rho * Q0 * f / (ap.r * np.sqrt(2))
    assert rms(radiated_pressure(q, DT, ap)) == pytest.approx(exact, rel=2e-3)
    # without trimming to whole periods the wrap-around jump adds a spurious click
    raw = rms(radiated_pressure(q, DT, AcousticParameters(window="none")))
    assert abs(raw / exact - 1) > 5 * abs(rms(radiated_pressure(q, DT, ap)) / exact - 1)


def test_spl_reference_and_f0():
    assert spl_db(2e-4) == pytest.approx(0.0)  # 20 uPa
    assert spl_db(2e-3) == pytest.approx(20.0)
    t = np.arange(4096) * DT
    q = np.maximum(np.sin(2 * np.pi * 143.7 * t), 0.0) ** 2  # a pulse train with harmonics
    assert fundamental_frequency(q, DT) == pytest.approx(143.7, rel=2e-3)


def test_closed_quotient():
    q = np.array([10.0, 10.0, 14.0, 20.0, 100.0, 200.0, 100.0, 20.0, 14.0, 10.0])
    assert closed_quotient(q) == pytest.approx(0.5)  # samples below 15
