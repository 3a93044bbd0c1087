"""Leading eigenmodes of a matvec-only operator (vfedema.tissue.modes_core) on synthetic
operators with known eigenpairs."""

import json

import numpy as np
import pytest

from vfedema.errors import ParameterError, UserError
from vfedema.tissue.modes_core import (
    ModeResult,
    ModesError,
    leading_modes,
    matvec_noise,
    rayleigh_quotient,
    residual_split,
)

N = 60


class Counter:
    """G @ x, counting calls and checking that only real float64 (n,) vectors come in;
    with ``noise`` > 0 adds Gaussian noise of that relative 2-norm (seeded)."""

    def __init__(self, G, noise=0.0, seed=7):
        self.G, self.noise, self.calls, self.rng = G, noise, 0, np.random.default_rng(seed)

    def __call__(self, x):
        assert isinstance(x, np.ndarray) and x.dtype == np.float64 and x.shape == (len(self.G),)
        self.calls += 1
        y = self.G @ x
        return y + self.noise * np.linalg.norm(y) / np.sqrt(len(y)) * self.rng.standard_normal(len(y))


def basis(seed=3, n=N):
    """A well-conditioned random real eigenvector basis S."""
    S = np.eye(n) + 0.5 * np.random.default_rng(seed).standard_normal((n, n)) / np.sqrt(n)
    assert np.linalg.cond(S) < 20
    return S


def tail(n, seed=4, hi=1.0):
    return np.random.default_rng(seed).uniform(-1.0, hi, n)


def cos(a, b):
    return abs(np.vdot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b))


def test_real_leading_eigenpairs_match():
    S = basis()
    lam = np.concatenate([[3.0, 2.0, 1.5], tail(N - 3)])
    mv = Counter(S @ np.diag(lam) @ np.linalg.inv(S))
    r = leading_modes(mv, N, 3, tol=1e-10)
    np.testing.assert_allclose(r.sigma, [3.0, 2.0, 1.5], rtol=1e-9)
    assert np.all(r.sigma.imag == 0) and np.all(r.vectors.imag == 0)
    for i in range(3):
        assert cos(r.vectors[:, i], S[:, i]) > 1 - 1e-10
    assert np.all(r.residuals < 1e-8) and np.all(r.converged)
    assert r.matvecs == mv.calls <= 60
    np.testing.assert_allclose(np.linalg.norm(r.vectors, axis=0), 1.0, rtol=1e-12)
    top = r.vectors[np.argmax(np.abs(r.vectors), axis=0), range(3)]
    assert np.all(top.real > 0)


def test_complex_pair_and_check_matvec_count():
    S = basis(5)
    B = np.diag(np.concatenate([[0.0, 0.0, 1.2], tail(N - 3, hi=0.8)]))
    B[:2, :2] = [[2.0, 1.0], [-1.0, 2.0]]  # eigenvalues 2 +- 1i, eigenvector [1, i] for 2 + 1i
    G = S @ B @ np.linalg.inv(S)
    mv = Counter(G)
    r = leading_modes(mv, N, 3, tol=1e-10)
    np.testing.assert_allclose(r.sigma, [2 + 1j, 2 - 1j, 1.2], rtol=1e-9)
    assert cos(r.vectors[:, 0], S[:, 0] + 1j * S[:, 1]) > 1 - 1e-10
    np.testing.assert_allclose(r.vectors[:, 1], r.vectors[:, 0].conj(), atol=1e-12)
    np.testing.assert_allclose(G @ r.vectors - r.vectors * r.sigma, 0.0, atol=1e-8)
    assert np.all(r.residuals < 1e-8) and r.matvecs == mv.calls
    # the check is 3 fresh matvecs (real and imaginary part of the pair, one for 1.2);
    # without it the same (deterministic) run
    mv2 = Counter(G)
    r2 = leading_modes(mv2, N, 3, tol=1e-10, check=False)
    assert r2.matvecs == mv2.calls == r.matvecs - 3 and np.all(np.isnan(r2.residuals))
    np.testing.assert_array_equal(r2.sigma, r.sigma)
    np.testing.assert_array_equal(r2.vectors, r.vectors)


def test_weighted_self_adjoint_modes_are_real_and_w_orthogonal():
    rng = np.random.default_rng(11)
    w = rng.uniform(0.1, 10.0, N)
    Q = np.linalg.qr(rng.standard_normal((N, N)))[0]
    lam = np.concatenate([[5.0, 4.0, 3.0], tail(N - 3)])
    sw = np.sqrt(w)
    G = (Q * lam) @ Q.T * sw[None, :] / sw[:, None]  # W^-1/2 Q L Q^T W^1/2: W G symmetric
    np.testing.assert_allclose(w[:, None] * G, (w[:, None] * G).T, atol=1e-10)
    mv = Counter(G)
    r = leading_modes(mv, N, 3, tol=1e-10, weights=w)
    np.testing.assert_allclose(r.sigma, [5.0, 4.0, 3.0], rtol=1e-9)
    assert np.all(r.sigma.imag == 0)
    V = r.vectors.real
    np.testing.assert_allclose(V.T @ (w[:, None] * V), np.eye(3), atol=1e-9)
    assert abs(V[:, 0] @ V[:, 1]) > 1e-3  # not orthogonal without the weights
    assert r.cosine(V[:, 0]) == pytest.approx(1.0) and r.cosine(V[:, 1]) < 1e-9
    assert r.cosine(V[:, 1], np.ones(N)) > 1e-3
    assert np.all(r.residuals < 1e-8) and r.matvecs == mv.calls


def test_noisy_matvec_leading_eigenvalue_and_honest_residual():
    S = basis()
    lam = np.concatenate([[3.0, 2.0, 1.5], tail(N - 3)])
    G = S @ np.diag(lam) @ np.linalg.inv(S)
    mv = Counter(G, noise=0.01)
    r = leading_modes(mv, N, 2)
    assert r.sigma[0].real == pytest.approx(3.0, rel=0.03) and np.all(r.converged)
    assert cos(r.vectors[:, 0], S[:, 0]) > 0.99
    assert 0.003 < r.residuals[0] < 0.05  # of the order of the noise, not ARPACK's ~tol * 0
    assert r.matvecs == mv.calls
    noise = matvec_noise(mv, S[:, 0], repeats=8)
    assert 0.006 < noise < 0.015
    assert matvec_noise(Counter(G), S[:, 0]) == 0.0


def test_no_convergence_raises_with_partial_pairs():
    S = basis()
    lam = np.concatenate([[10.0], 1.0 + 1e-3 * np.arange(5), tail(N - 6, hi=0.9)])
    mv = Counter(S @ np.diag(lam) @ np.linalg.inv(S))
    with pytest.raises(ModesError, match=r"did not converge to k=3 .*max_matvecs=14") as err:
        leading_modes(mv, N, 3, tol=1e-12, max_matvecs=14)
    assert isinstance(err.value, UserError)
    part = err.value.result
    assert part is not None and not np.any(part.converged)
    assert part.sigma[0] == pytest.approx(10.0) and part.residuals[0] < 1e-8
    assert part.matvecs == mv.calls <= 14 + 3 + 1  # ARPACK's budget plus the check
    with pytest.raises(ParameterError, match="max_matvecs=5"):
        leading_modes(mv, N, 3, max_matvecs=5)


def test_bad_arguments():
    mv = Counter(np.eye(10))
    for kw in ({"k": 9}, {"k": 0}, {"weights": -np.ones(10)}, {"v0": np.zeros(10)}, {"v0": np.ones(3)}):
        with pytest.raises(ParameterError):
            leading_modes(mv, 10, **({"k": 2} | kw))
    with pytest.raises(ParameterError, match="shape"):
        leading_modes(lambda x: np.ones(3), 10, 2)
    with pytest.raises(ModesError, match="non-finite"):
        leading_modes(lambda x: np.full(10, np.nan), 10, 2)


def test_growth_rates_critical_K_and_as_dict():
    sigma = np.array([2 + 1j, 2 - 1j, 0.5])
    r = ModeResult(sigma, np.eye(4, 3, dtype=complex), np.array([1e-3, 1e-3, np.nan]), np.ones(3, bool), 7)
    H = 0.1
    assert r.critical_K(H) == pytest.approx(0.05)
    np.testing.assert_allclose(r.growth_rates(1e-2, H), 1e-2 * sigma - H)
    np.testing.assert_allclose(r.growth_rates(r.critical_K(H), H).real[:2], 0.0, atol=1e-15)
    assert r.growth_rates([1.0, 2.0], H).shape == (2, 3)
    d = json.loads(json.dumps(r.as_dict(H), allow_nan=False))
    assert d["sigma"][1] == [2.0, -1.0] and d["residuals"][2] is None and d["critical_K"] == pytest.approx(0.05)
    assert d["matvecs"] == 7 and "vectors" not in d
    stable = ModeResult(np.array([-0.5 + 0j]), np.ones((4, 1), complex), np.zeros(1), np.ones(1, bool), 1)
    assert stable.critical_K(H) == np.inf
    d = json.loads(json.dumps(stable.as_dict(H), allow_nan=False))
    assert d["critical_K"] is None and "decays" in d["critical_K_note"]


def test_rayleigh_quotient():
    S = basis()
    lam = np.concatenate([[3.0, 2.0], tail(N - 2)])
    G = S @ np.diag(lam) @ np.linalg.inv(S)
    mv = Counter(G)
    assert rayleigh_quotient(mv, S[:, 0]) == pytest.approx(3.0, rel=1e-12)
    v, w = np.random.default_rng(1).standard_normal((2, N))
    w = np.abs(w) + 0.1
    assert rayleigh_quotient(mv, v, w) == pytest.approx(v @ (w * (G @ v)) / (v @ (w * v)), rel=1e-12)
    assert mv.calls == 2


def test_residual_split_of_a_combination():
    rng = np.random.default_rng(2)
    A = rng.standard_normal((N, N))
    B = rng.standard_normal((N, 5))
    w = rng.uniform(0.5, 2.0, N)
    c = np.array([1.0, -2.0, 0.5, 0.0, 3.0]) + 1j * np.array([0.0, 1.0, 0.0, -1.0, 0.0])
    x = B @ c
    sigma = 0.7 - 0.2j
    krylov, additivity = residual_split(x, A @ x, sigma, B, A @ B, w)
    assert additivity < 1e-12  # a linear matvec: none
    assert krylov == pytest.approx(np.sqrt(np.sum(w * np.abs(A @ x - sigma * x) ** 2 / np.sum(w * np.abs(A @ x) ** 2))))
    bent = A @ x + 0.1 * np.linalg.norm(A @ x) / np.sqrt(N) * rng.standard_normal(N)
    k2, a2 = residual_split(x, bent, sigma, B, A @ B, np.ones(N))
    assert a2 == pytest.approx(np.linalg.norm(bent - A @ x) / np.linalg.norm(bent), rel=1e-9)
    assert k2 == pytest.approx(np.linalg.norm(A @ x - sigma * x) / np.linalg.norm(bent), rel=1e-9)
    outside = rng.standard_normal(N)
    assert np.all(np.isnan(residual_split(outside, A @ outside, sigma, B, A @ B, w)))


class Bent(Counter):
    """G x plus a part that is homogeneous of degree 1 in x but not additive, of relative
    size ``eps``: eps sqrt(n) |G x| (x / |x|)^3 elementwise."""

    def __init__(self, G, eps):
        super().__init__(G)
        self.eps = eps

    def __call__(self, x):
        y = super().__call__(x)
        u = x / np.linalg.norm(x)
        return y + self.eps * np.sqrt(len(x)) * np.linalg.norm(y) * u**3


def test_modes_report_the_additivity_floor_of_their_residuals():
    S = basis()
    lam = np.concatenate([[3.0, 2.0, 1.5], tail(N - 3)])
    G = S @ np.diag(lam) @ np.linalg.inv(S)
    r = leading_modes(Counter(G), N, 3, tol=1e-10)
    assert r.additivity.shape == (3,) and np.all(r.additivity < 1e-9) and np.all(r.krylov < 1e-8)
    bent = leading_modes(Bent(G, 0.05), N, 3, tol=1e-6)
    # ARPACK's pairs are exact for the combinations of its matvecs (Krylov part ~ tol);
    # the fresh matvec of the vector adds the additivity defect, which the residual then is
    assert np.all(bent.krylov < 1e-4) and np.all(bent.additivity > 0.1)
    np.testing.assert_allclose(bent.residuals, bent.additivity, rtol=1e-3)
    # stopped early, ARPACK leaves a Krylov part that more iterations would remove
    early = leading_modes(Bent(G, 0.05), N, 3, tol=0.3, ncv=8)
    assert np.all(early.residuals <= early.krylov + early.additivity + 1e-12)
    no_check = leading_modes(Counter(G), N, 3, tol=1e-10, check=False)
    assert np.all(np.isnan(no_check.additivity)) and np.all(np.isnan(no_check.krylov))
    d = json.loads(json.dumps(bent.as_dict(), allow_nan=False))
    assert len(d["additivity_defects"]) == len(d["krylov_residuals"]) == 3
