"""The two forms of the positive strain energy rate (``damage.ser_form``) on one tet
with affine fields, against hand computations: eq. (8)'s S : sym(F^T grad v), and the
research code's S(E(u)) : E(v) + S(E(v)) : E(u) with E(w) = 1/2((I + grad w)^T (I +
grad w) - I)."""

import numpy as np
import pytest

from vfedema import damage
from vfedema.config import ConfigError, load_config
from vfedema.solid.materials import lame

# one reference tet and its shape-function gradients (4, 3), cm^-1
X = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]])
DN = np.array([[-10.0, -10.0, -10.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]])
TETS = np.array([[0, 1, 2, 3]])
LAM, G = lame(2.5e4, 0.45)  # dyn/cm^2
ETA = 5.0  # poise


def _rates(Hu, Gv, mu=1.0, m=0.0, form="paper"):
    """Both measures for displacement gradient Hu and velocity gradient Gv (affine)."""
    u, v = X @ Hu.T, X @ Gv.T
    vd, ser = damage.damage_rates(
        u,
        v,
        TETS,
        DN[None],
        np.array([LAM]),
        np.array([G]),
        np.array([mu]),
        np.array([m]),
        np.array([ETA]),
        ser_form=form,
    )
    return float(vd[0]), float(ser[0])


def _svk(E, mu=1.0, m=0.0):
    """Eq. (4) by hand: S = mu^(m+1/3) (lam tr(Eb) I + 2 G Eb), Eb = mu^(-2/3) E + 1/2(mu^(-2/3) - 1) I."""
    Eb = mu ** (-2 / 3) * E + 0.5 * (mu ** (-2 / 3) - 1) * np.eye(3)
    return mu ** (m + 1 / 3) * (LAM * np.trace(Eb) * np.eye(3) + 2 * G * Eb)


def _gl(H):
    return 0.5 * (H + H.T + H.T @ H)


HU = np.array([[0.03, 0.01, 0.0], [-0.005, 0.02, 0.004], [0.0, 0.006, 0.025]])  # dimensionless, in tension
GV = np.array([[3.0, -2.0, 0.5], [1.5, 4.0, -1.0], [0.0, 2.0, 3.5]])  # s^-1, stretching


def test_static_field_gives_zero_rates():
    """v = 0: no viscous dissipation and no strain energy rate, for both forms (mu = 1)."""
    for form in damage.SER_FORMS:
        assert _rates(HU, np.zeros((3, 3)), form=form) == (0.0, 0.0)


def test_paper_form_by_hand():
    S = _svk(_gl(HU))
    F = np.eye(3) + HU
    w = np.sum(S * 0.5 * (F.T @ GV + GV.T @ F))
    assert w > 0
    vd, ser = _rates(HU, GV)
    e = 0.5 * (GV + GV.T)
    assert vd == pytest.approx(ETA * np.sum(e * e), rel=1e-13)
    assert ser == pytest.approx(w, rel=1e-12)


def test_reference_form_by_hand_and_its_quadratic_term():
    """The research code's form at mu = 1 is [2 S : sym grad v + S : grad v^T grad v]_+;
    near the reference configuration (F -> I) it is twice eq. (8) plus the quadratic
    term S : grad v^T grad v (units erg cm^-3 s^-2, not a rate)."""
    S = _svk(_gl(HU))
    expect = np.sum(S * _gl(GV)) + np.sum(_svk(_gl(GV)) * _gl(HU))
    assert expect == pytest.approx(2 * np.sum(S * 0.5 * (GV + GV.T)) + np.sum(S * (GV.T @ GV)), rel=1e-12)
    _, ser = _rates(HU, GV, form="reference-code")
    assert ser == pytest.approx(max(expect, 0.0), rel=1e-12)
    # against eq. (8) at small u, where E_dot -> sym grad v
    small = 1e-3 * HU
    _, ser_p = _rates(small, GV, form="paper")
    _, ser_r = _rates(small, GV, form="reference-code")
    S = _svk(_gl(small))
    quad = np.sum(S * (GV.T @ GV))
    lin = np.sum(S * 0.5 * (GV + GV.T))
    assert ser_r - 2 * ser_p == pytest.approx(quad, rel=1e-2)
    assert abs(quad) > abs(lin)  # at these rates the quadratic term dominates, as on the paper run


def test_reference_form_swollen_has_a_rest_value():
    """With mu != 1 the research code's form is [S(E(0)) : E(u)]_+ at rest (v = 0): the
    swelling prestress S(0) does work on E(u). Eq. (8) gives 0."""
    mu, m = 1.2, -0.8
    S0 = _svk(np.zeros((3, 3)), mu, m)
    expect = max(np.sum(S0 * _gl(HU)) + np.sum(_svk(_gl(HU), mu, m) * np.zeros((3, 3))), 0.0)
    assert _rates(HU, np.zeros((3, 3)), mu, m, form="reference-code")[1] == pytest.approx(expect, rel=1e-12)
    assert _rates(HU, np.zeros((3, 3)), mu, m, form="paper")[1] == 0.0


def test_ser_form_config():
    assert load_config("paper").damage.ser_form == "paper"
    assert load_config("reference").damage.ser_form == "reference-code"
    with pytest.raises(ConfigError, match="damage.ser_form"):
        load_config("paper", ["damage.ser_form=eq8"])
    with pytest.raises(ConfigError, match="svk"):
        load_config("reference", ["solid.law=neo-hookean"])
