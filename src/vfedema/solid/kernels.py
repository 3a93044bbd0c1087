"""Compiled element loops for the time-stepping hot path (numba).

The voicing run evaluates the residual of eq. (3) three to four times per time step,
8,191 steps per run. These loops compute the same element quantities as the JAX forms
in :mod:`vfedema.solid.forms` (which stay the reference, and give the tangents), but
gather straight from the free-dof vector and scatter straight into the result, in one
pass over the elements with no temporaries. Equality with the JAX forms is tested.

Conventions: ``edof`` (n_el, 3k) free-dof index of each element dof, -1 where fixed;
per-cell swelling constants ``sa = mu^(-2/3)``, ``sb = (1 - mu^(2/3))/2`` and
``sc = mu^(m+1/3)``, and the law code (0 SVK, 1 neo-Hookean; see
:func:`swelling_constants`). CGS units as in ``forms``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


def threads() -> int:
    """Threads the element loops use: numba's setting (``NUMBA_NUM_THREADS``, or
    ``numba.set_num_threads``; parallel voicing runs set 1 per process)."""
    import numba

    return int(numba.get_num_threads())


def swelling_constants(mu: np.ndarray, m: np.ndarray, law: str = "svk") -> tuple:
    """(mu^(-2/3), (1 - mu^(2/3))/2, mu^(m+1/3)) per cell and the law's code: eq. (4)
    is S = sc (lam tr(Eb) I + 2 G Eb) with Eb = sa (E + sb I); the neo-Hookean option
    S = sc (G (I - C^-1 / sa) + lam ln J_e C^-1 / sa), ln J_e = ln J + 3/2 ln sa."""
    from .materials import LAW_CODES

    mu = np.asarray(mu, dtype=float)
    m = np.broadcast_to(np.asarray(m, dtype=float), mu.shape)
    return mu ** (-2.0 / 3.0), 0.5 * (1.0 - mu ** (2.0 / 3.0)), mu ** (m + 1.0 / 3.0), LAW_CODES[law]


@njit(cache=True, inline="always")
def _gather(x, edof, e, k, out):
    """out (k, 3) <- element dofs of x (zero where fixed)."""
    for a in range(k):
        for i in range(3):
            d = edof[e, 3 * a + i]
            out[a, i] = x[d] if d >= 0 else 0.0


@njit(cache=True, inline="always")
def _grad(ue, dN, e, H):
    """H_ij = sum_a u_ai dN_aj for tet e."""
    for i in range(3):
        for j in range(3):
            H[i, j] = ue[0, i] * dN[e, 0, j] + ue[1, i] * dN[e, 1, j] + ue[2, i] * dN[e, 2, j] + ue[3, i] * dN[e, 3, j]


@njit(cache=True, inline="always")
def _deformation(x, edof, dN, e, ue, F):
    _gather(x, edof, e, 4, ue)
    _grad(ue, dN, e, F)
    for i in range(3):
        F[i, i] += 1.0


@njit(cache=True, inline="always")
def _stress(F, lam, g, sa, sb, sc, law, S):
    """S <- second Piola-Kirchhoff stress for deformation gradient F: eq. (4) (law 0)
    or the neo-Hookean option (law 1)."""
    if law == 1:
        _stress_nh(F, lam, g, sa, sc, S)
        return
    for i in range(3):
        for j in range(3):
            c = F[0, i] * F[0, j] + F[1, i] * F[1, j] + F[2, i] * F[2, j]
            if i == j:
                S[i, j] = sa * (0.5 * (c - 1.0) + sb)
            else:
                S[i, j] = sa * 0.5 * c  # Eb for now
    tr = S[0, 0] + S[1, 1] + S[2, 2]
    for i in range(3):
        for j in range(3):
            S[i, j] = sc * (2.0 * g * S[i, j] + (lam * tr if i == j else 0.0))


@njit(cache=True, inline="always")
def _stress_nh(F, lam, g, sa, sc, S):
    """S <- sc (G (I - C^-1/sa) + lam ln J_e C^-1/sa), :func:`~vfedema.solid.materials.swelling_nh_stress`."""
    c00 = F[0, 0] * F[0, 0] + F[1, 0] * F[1, 0] + F[2, 0] * F[2, 0]
    c11 = F[0, 1] * F[0, 1] + F[1, 1] * F[1, 1] + F[2, 1] * F[2, 1]
    c22 = F[0, 2] * F[0, 2] + F[1, 2] * F[1, 2] + F[2, 2] * F[2, 2]
    c01 = F[0, 0] * F[0, 1] + F[1, 0] * F[1, 1] + F[2, 0] * F[2, 1]
    c02 = F[0, 0] * F[0, 2] + F[1, 0] * F[1, 2] + F[2, 0] * F[2, 2]
    c12 = F[0, 1] * F[0, 2] + F[1, 1] * F[1, 2] + F[2, 1] * F[2, 2]
    # cofactors of the symmetric C
    a00 = c11 * c22 - c12 * c12
    a01 = c02 * c12 - c01 * c22
    a02 = c01 * c12 - c02 * c11
    a11 = c00 * c22 - c02 * c02
    a12 = c01 * c02 - c00 * c12
    a22 = c00 * c11 - c01 * c01
    det = c00 * a00 + c01 * a01 + c02 * a02
    s = 1.0 / (sa * det)  # mu^(2/3) / det C
    t = lam * (0.5 * np.log(det) + 1.5 * np.log(sa)) - g  # lam ln J_e - G
    S[0, 0] = sc * (g + t * s * a00)
    S[1, 1] = sc * (g + t * s * a11)
    S[2, 2] = sc * (g + t * s * a22)
    S[0, 1] = S[1, 0] = sc * t * s * a01
    S[0, 2] = S[2, 0] = sc * t * s * a02
    S[1, 2] = S[2, 1] = sc * t * s * a12


@njit(cache=True, inline="always")
def _at(x, d):
    """x at free dof ``d``; 0 where the dof is fixed (d = -1)."""
    return x[d] if d >= 0 else 0.0


@njit(cache=True, inline="always")
def _add(out, d, value):
    """out[d] += value at a free dof ``d`` (nothing where fixed)."""
    if d >= 0:
        out[d] += value


@njit(cache=True, inline="always")
def _gradient(x, edof, dN, e):
    """The 9 entries (row-major) of grad u = sum_a u_a dN_a^T of tet ``e``, as scalars."""
    d0, d1, d2, d3 = dN[e, 0], dN[e, 1], dN[e, 2], dN[e, 3]
    r = edof[e]
    ax, ay, az = _at(x, r[0]), _at(x, r[1]), _at(x, r[2])
    bx, by, bz = _at(x, r[3]), _at(x, r[4]), _at(x, r[5])
    cx, cy, cz = _at(x, r[6]), _at(x, r[7]), _at(x, r[8])
    ex, ey, ez = _at(x, r[9]), _at(x, r[10]), _at(x, r[11])
    return (
        ax * d0[0] + bx * d1[0] + cx * d2[0] + ex * d3[0],
        ax * d0[1] + bx * d1[1] + cx * d2[1] + ex * d3[1],
        ax * d0[2] + bx * d1[2] + cx * d2[2] + ex * d3[2],
        ay * d0[0] + by * d1[0] + cy * d2[0] + ey * d3[0],
        ay * d0[1] + by * d1[1] + cy * d2[1] + ey * d3[1],
        ay * d0[2] + by * d1[2] + cy * d2[2] + ey * d3[2],
        az * d0[0] + bz * d1[0] + cz * d2[0] + ez * d3[0],
        az * d0[1] + bz * d1[1] + cz * d2[1] + ez * d3[1],
        az * d0[2] + bz * d1[2] + cz * d2[2] + ez * d3[2],
    )


@njit(cache=True, inline="always")
def _svk_stress(F00, F01, F02, F10, F11, F12, F20, F21, F22, lam, g, sa, sb, sc):
    """(S00, S11, S22, S01, S02, S12) of eq. (4), S = sc (lam tr(Eb) I + 2 G Eb) with
    Eb = sa (E + sb I), E = (F^T F - I)/2: :func:`_stress` (law 0) in scalars."""
    e00 = sa * (0.5 * (F00 * F00 + F10 * F10 + F20 * F20 - 1.0) + sb)
    e11 = sa * (0.5 * (F01 * F01 + F11 * F11 + F21 * F21 - 1.0) + sb)
    e22 = sa * (0.5 * (F02 * F02 + F12 * F12 + F22 * F22 - 1.0) + sb)
    e01 = sa * 0.5 * (F00 * F01 + F10 * F11 + F20 * F21)
    e02 = sa * 0.5 * (F00 * F02 + F10 * F12 + F20 * F22)
    e12 = sa * 0.5 * (F01 * F02 + F11 * F12 + F21 * F22)
    tr = lam * (e00 + e11 + e22)
    g2 = 2.0 * g
    return (
        sc * (g2 * e00 + tr),
        sc * (g2 * e11 + tr),
        sc * (g2 * e22 + tr),
        sc * g2 * e01,
        sc * g2 * e02,
        sc * g2 * e12,
    )


@njit(cache=True, inline="always")
def _svk_range(x, edof, dN, vol, lam, g, sa, sb, sc, lo, hi, out):
    """:func:`_elastic_range` for the SVK law (0) in scalars, without the small
    per-tet arrays: about 1.5x faster on the paper mesh (interleaved medians in one
    process: 0.38 -> 0.24 ms a call on 2 threads, 0.68 -> 0.44 ms serial)."""
    for e in range(lo, hi):
        H00, H01, H02, H10, H11, H12, H20, H21, H22 = _gradient(x, edof, dN, e)
        F00, F11, F22 = 1.0 + H00, 1.0 + H11, 1.0 + H22
        S00, S11, S22, S01, S02, S12 = _svk_stress(
            F00, H01, H02, H10, F11, H12, H20, H21, F22, lam[e], g[e], sa[e], sb[e], sc[e]
        )
        w = vol[e]
        P00 = w * (F00 * S00 + H01 * S01 + H02 * S02)
        P01 = w * (F00 * S01 + H01 * S11 + H02 * S12)
        P02 = w * (F00 * S02 + H01 * S12 + H02 * S22)
        P10 = w * (H10 * S00 + F11 * S01 + H12 * S02)
        P11 = w * (H10 * S01 + F11 * S11 + H12 * S12)
        P12 = w * (H10 * S02 + F11 * S12 + H12 * S22)
        P20 = w * (H20 * S00 + H21 * S01 + F22 * S02)
        P21 = w * (H20 * S01 + H21 * S11 + F22 * S12)
        P22 = w * (H20 * S02 + H21 * S12 + F22 * S22)
        r = edof[e]
        for a in range(4):
            da = dN[e, a]
            _add(out, r[3 * a], P00 * da[0] + P01 * da[1] + P02 * da[2])
            _add(out, r[3 * a + 1], P10 * da[0] + P11 * da[1] + P12 * da[2])
            _add(out, r[3 * a + 2], P20 * da[0] + P21 * da[1] + P22 * da[2])


@njit(cache=True, inline="always")
def _elastic_range(x, edof, dN, vol, lam, g, sa, sb, sc, law, lo, hi, out):
    if law == 0:
        _svk_range(x, edof, dN, vol, lam, g, sa, sb, sc, lo, hi, out)
        return
    ue = np.empty((4, 3))
    F = np.empty((3, 3))
    S = np.empty((3, 3))
    P = np.empty((3, 3))
    for e in range(lo, hi):
        _deformation(x, edof, dN, e, ue, F)
        _stress(F, lam[e], g[e], sa[e], sb[e], sc[e], law, S)
        for i in range(3):
            for j in range(3):
                P[i, j] = vol[e] * (F[i, 0] * S[0, j] + F[i, 1] * S[1, j] + F[i, 2] * S[2, j])
        for a in range(4):
            for i in range(3):
                d = edof[e, 3 * a + i]
                if d >= 0:
                    out[d] += P[i, 0] * dN[e, a, 0] + P[i, 1] * dN[e, a, 1] + P[i, 2] * dN[e, a, 2]


@njit(cache=True)
def elastic_force(x, edof, dN, vol, lam, g, sa, sb, sc, law, out):
    """Add the internal force int S : dE (dyn) of every tet to ``out`` (n_free,):
    r_a = vol (F S) grad N_a, as :func:`vfedema.solid.forms.elastic_force`."""
    _elastic_range(x, edof, dN, vol, lam, g, sa, sb, sc, law, 0, edof.shape[0], out)


@njit(cache=True, parallel=True)
def elastic_force_threads(x, edof, dN, vol, lam, g, sa, sb, sc, law, out, n_chunks):
    """:func:`elastic_force` on ``n_chunks`` threads, each over its own block of tets
    into its own buffer (no write races); the buffers are summed at the end."""
    n_el = edof.shape[0]
    buf = np.zeros((n_chunks, out.size))
    for c in prange(n_chunks):
        lo, hi = c * n_el // n_chunks, (c + 1) * n_el // n_chunks
        _elastic_range(x, edof, dN, vol, lam, g, sa, sb, sc, law, lo, hi, buf[c])
    for c in range(n_chunks):
        out += buf[c]


@njit(cache=True)
def pressure_force(x, edof, tris, X, p, out):
    """Add the follower-pressure forces (dyn) of every surface triangle to ``out``:
    f_a = n_area sum_b p_b (1 + delta_ab)/12, as :func:`vfedema.solid.forms.pressure_force`.
    ``tris`` (n_tri, 3) node indices, ``X`` (n_nodes, 3) reference coordinates (cm),
    ``p`` (n_nodes,) nodal pressure (dyn/cm^2)."""
    ue = np.empty((3, 3))
    y = np.empty((3, 3))
    n = np.empty(3)
    for t in range(tris.shape[0]):
        s = p[tris[t, 0]] + p[tris[t, 1]] + p[tris[t, 2]]
        if s == 0.0 and p[tris[t, 0]] == 0.0 and p[tris[t, 1]] == 0.0:
            continue  # no pressure on it (a quarter of the paper fold's medial surface, downstream of separation)
        _gather(x, edof, t, 3, ue)
        for a in range(3):
            for i in range(3):
                y[a, i] = X[tris[t, a], i] + ue[a, i]
        e10, e11, e12 = y[1, 0] - y[0, 0], y[1, 1] - y[0, 1], y[1, 2] - y[0, 2]
        e20, e21, e22 = y[2, 0] - y[0, 0], y[2, 1] - y[0, 1], y[2, 2] - y[0, 2]
        n[0] = 0.5 * (e11 * e22 - e12 * e21)
        n[1] = 0.5 * (e12 * e20 - e10 * e22)
        n[2] = 0.5 * (e10 * e21 - e11 * e20)
        for a in range(3):
            w = (s + p[tris[t, a]]) / 12.0
            for i in range(3):
                d = edof[t, 3 * a + i]
                if d >= 0:
                    out[d] += w * n[i]


@njit(cache=True, inline="always")
def _svk_damage_range(x, v, edof, dN, lam, g, sa, sb, sc, eta, lo, hi, vd, ser):
    """:func:`_damage_range` for the SVK law and eq. (8) as printed (ser_form 0), in
    scalars: eta |sym grad v|^2 and [S : sym(F^T grad v)]_+ (= S : F^T grad v, S
    being symmetric)."""
    for e in range(lo, hi):
        H00, H01, H02, H10, H11, H12, H20, H21, H22 = _gradient(x, edof, dN, e)
        G00, G01, G02, G10, G11, G12, G20, G21, G22 = _gradient(v, edof, dN, e)
        F00, F11, F22 = 1.0 + H00, 1.0 + H11, 1.0 + H22
        S00, S11, S22, S01, S02, S12 = _svk_stress(
            F00, H01, H02, H10, F11, H12, H20, H21, F22, lam[e], g[e], sa[e], sb[e], sc[e]
        )
        e01, e02, e12 = 0.5 * (G01 + G10), 0.5 * (G02 + G20), 0.5 * (G12 + G21)
        vd[e] += eta[e] * (G00 * G00 + G11 * G11 + G22 * G22 + 2.0 * (e01 * e01 + e02 * e02 + e12 * e12))
        # A = F^T grad v, A_ij = sum_k F_ki G_kj
        A00 = F00 * G00 + H10 * G10 + H20 * G20
        A11 = H01 * G01 + F11 * G11 + H21 * G21
        A22 = H02 * G02 + H12 * G12 + F22 * G22
        A01 = F00 * G01 + H10 * G11 + H20 * G21
        A10 = H01 * G00 + F11 * G10 + H21 * G20
        A02 = F00 * G02 + H10 * G12 + H20 * G22
        A20 = H02 * G00 + H12 * G10 + F22 * G20
        A12 = H01 * G02 + F11 * G12 + H21 * G22
        A21 = H02 * G01 + H12 * G11 + F22 * G21
        w = S00 * A00 + S11 * A11 + S22 * A22 + S01 * (A01 + A10) + S02 * (A02 + A20) + S12 * (A12 + A21)
        ser[e] += max(w, 0.0)  # the positive part without a branch (its sign is random across cells)


@njit(cache=True, inline="always")
def _damage_range(x, v, edof, dN, lam, g, sa, sb, sc, law, eta, ser_form, lo, hi, vd, ser):
    if law == 0 and ser_form == 0:
        _svk_damage_range(x, v, edof, dN, lam, g, sa, sb, sc, eta, lo, hi, vd, ser)
    else:
        _general_damage_range(x, v, edof, dN, lam, g, sa, sb, sc, law, eta, ser_form, lo, hi, vd, ser)


@njit(cache=True, inline="always")
def _general_damage_range(x, v, edof, dN, lam, g, sa, sb, sc, law, eta, ser_form, lo, hi, vd, ser):
    """Both laws, both strain-energy-rate forms, on small per-tet arrays."""
    ue = np.empty((4, 3))
    ve = np.empty((4, 3))
    F = np.empty((3, 3))
    Gv = np.empty((3, 3))
    Fv = np.empty((3, 3))
    S = np.empty((3, 3))
    Sv = np.empty((3, 3))
    for e in range(lo, hi):
        _deformation(x, edof, dN, e, ue, F)
        _gather(v, edof, e, 4, ve)
        _grad(ve, dN, e, Gv)
        _stress(F, lam[e], g[e], sa[e], sb[e], sc[e], law, S)
        d = 0.0
        w = 0.0
        for i in range(3):
            for j in range(3):
                eps = 0.5 * (Gv[i, j] + Gv[j, i])
                d += eps * eps
        if ser_form == 1:
            # the research code's form: S(E(u)) : E(v) + S(E(v)) : E(u), E(v) the
            # Green-Lagrange strain of I + grad v (see vfedema.damage)
            for i in range(3):
                for j in range(3):
                    Fv[i, j] = Gv[i, j] + (1.0 if i == j else 0.0)
            _stress(Fv, lam[e], g[e], sa[e], sb[e], sc[e], law, Sv)
            for i in range(3):
                for j in range(3):
                    ev = 0.5 * (
                        Fv[0, i] * Fv[0, j] + Fv[1, i] * Fv[1, j] + Fv[2, i] * Fv[2, j] - (1.0 if i == j else 0.0)
                    )
                    eu = 0.5 * (F[0, i] * F[0, j] + F[1, i] * F[1, j] + F[2, i] * F[2, j] - (1.0 if i == j else 0.0))
                    w += S[i, j] * ev + Sv[i, j] * eu
        else:
            for i in range(3):
                for j in range(3):
                    # E_dot_ij = sym(F^T Gv)_ij, eq. (8)
                    ed = 0.5 * (
                        F[0, i] * Gv[0, j]
                        + F[1, i] * Gv[1, j]
                        + F[2, i] * Gv[2, j]
                        + Gv[0, i] * F[0, j]
                        + Gv[1, i] * F[1, j]
                        + Gv[2, i] * F[2, j]
                    )
                    w += S[i, j] * ed
        vd[e] += eta[e] * d
        if w > 0.0:
            ser[e] += w


@njit(cache=True, parallel=True)
def damage_rates(x, v, edof, dN, lam, g, sa, sb, sc, law, eta, ser_form, vd, ser, n_chunks=1):
    """Add each tet's viscous dissipation eta eps(v):eps(v) (eq. 7) to ``vd`` and its
    positive strain energy rate [S : E_dot]_+ (eq. 8; ``ser_form`` 1: the research
    code's form, see :mod:`vfedema.voicing.damage`) to ``ser`` (erg cm^-3 s^-1), as
    :func:`vfedema.voicing.damage.damage_rates`; on ``n_chunks`` threads (disjoint cells)."""
    n_el = edof.shape[0]
    for c in prange(n_chunks):
        lo, hi = c * n_el // n_chunks, (c + 1) * n_el // n_chunks
        _damage_range(x, v, edof, dN, lam, g, sa, sb, sc, law, eta, ser_form, lo, hi, vd, ser)


@njit(cache=True)
def min_det_f(x, edof, dN):
    """Smallest det F over the tets (an inverted element has det F <= 0)."""
    ue = np.empty((4, 3))
    F = np.empty((3, 3))
    best = np.inf
    for e in range(edof.shape[0]):
        _deformation(x, edof, dN, e, ue, F)
        det = (
            F[0, 0] * (F[1, 1] * F[2, 2] - F[1, 2] * F[2, 1])
            - F[0, 1] * (F[1, 0] * F[2, 2] - F[1, 2] * F[2, 0])
            + F[0, 2] * (F[1, 0] * F[2, 1] - F[1, 1] * F[2, 0])
        )
        best = min(best, det)
    return best


# --- the SVK element loops in blocks of tets (vectorised) ------------------------------
#
# Element by element, the loops above spend about half their time on the arithmetic of
# F, S and P, which LLVM does not vectorise there (gathers, branches and many arrays).
# Here the tets go in blocks of BLOCK: a block's displacements are gathered into a small
# scratch (fixed dofs and padding read a zero slot at index n_free), the arithmetic runs
# over the block's lanes reading the scratch and the block's own slice of the per-tet
# data at constant offsets, so that it vectorises (AVX-512 where there is), and the
# forces are scattered back tet by tet, in the order of :func:`elastic_force` (which the
# result equals to the bit on one thread). Measured on the paper mesh
# (docs/validation/numerics-notes.md, "Where a voicing step's time goes"): 0.15 against
# 0.25 ms a call on one thread, 0.09 against 0.13-0.18 ms on two.

BLOCK = 32  # tets per block (32, 64 and 128 measured; 32 the fastest)
# rows of the per-tet block data: dN (4 x 3, node-major), vol, lam, G, sa, sb, sc, eta
_VOL, _LAM, _G, _SA, _SB, _SC, _ETA = 12, 13, 14, 15, 16, 17, 18
BLOCK_ROWS = 19


def element_blocks(edof, dN, vol, lam, g, sa, sb, sc, eta, n_free: int) -> tuple[np.ndarray, np.ndarray]:
    """(edb, data): the element dofs ``edof`` (n_el, 12) and per-tet data in blocks of
    ``BLOCK`` tets, row-major within a block (block b, row k, lane j at
    (b * rows + k) * BLOCK + j): ``edb`` int32 with fixed dofs and the padding of the
    last block at ``n_free`` (a zero slot), ``data`` float64 with the ``BLOCK_ROWS`` rows
    dN (node-major), vol (cm^3), lam, G (dyn/cm^2), the swelling constants sa, sb, sc
    (:func:`swelling_constants`) and eta (poise), zero in the padding."""
    n_el = edof.shape[0]
    nb = -(-n_el // BLOCK)
    pad = nb * BLOCK
    ed = np.full((12, pad), n_free, dtype=np.int32)
    ed[:, :n_el] = np.where(edof >= 0, edof, n_free).T
    rows = np.zeros((BLOCK_ROWS, pad))
    rows[:12, :n_el] = np.asarray(dN, dtype=float).reshape(n_el, 12).T
    for k, a in zip((_VOL, _LAM, _G, _SA, _SB, _SC, _ETA), (vol, lam, g, sa, sb, sc, eta), strict=True):
        rows[k, :n_el] = np.broadcast_to(np.asarray(a, dtype=float), (n_el,))

    def blocked(a):
        return np.ascontiguousarray(a.reshape(a.shape[0], nb, BLOCK).transpose(1, 0, 2)).ravel()

    return blocked(ed), blocked(rows)


@njit(cache=True, inline="always")
def _gather_block(x, e, W, base):
    """W[base + k] <- x[e[k]] for the block's 12 * BLOCK element dofs."""
    for k in range(12 * BLOCK):
        W[base + k] = x[e[k]]


@njit(cache=True, inline="always")
def _gradient_rows(W, r, D, j, B):
    """The 9 entries (row-major) of grad w of lane ``j`` from the block scratch rows
    r ... r + 11 (node-major values of w) and the block's dN in ``D``."""
    ax, ay, az = W[(r + 0) * B + j], W[(r + 1) * B + j], W[(r + 2) * B + j]
    bx, by, bz = W[(r + 3) * B + j], W[(r + 4) * B + j], W[(r + 5) * B + j]
    cx, cy, cz = W[(r + 6) * B + j], W[(r + 7) * B + j], W[(r + 8) * B + j]
    ex, ey, ez = W[(r + 9) * B + j], W[(r + 10) * B + j], W[(r + 11) * B + j]
    d00, d01, d02 = D[0 * B + j], D[1 * B + j], D[2 * B + j]
    d10, d11, d12 = D[3 * B + j], D[4 * B + j], D[5 * B + j]
    d20, d21, d22 = D[6 * B + j], D[7 * B + j], D[8 * B + j]
    d30, d31, d32 = D[9 * B + j], D[10 * B + j], D[11 * B + j]
    return (
        ax * d00 + bx * d10 + cx * d20 + ex * d30,
        ax * d01 + bx * d11 + cx * d21 + ex * d31,
        ax * d02 + bx * d12 + cx * d22 + ex * d32,
        ay * d00 + by * d10 + cy * d20 + ey * d30,
        ay * d01 + by * d11 + cy * d21 + ey * d31,
        ay * d02 + by * d12 + cy * d22 + ey * d32,
        az * d00 + bz * d10 + cz * d20 + ez * d30,
        az * d01 + bz * d11 + cz * d21 + ez * d31,
        az * d02 + bz * d12 + cz * d22 + ez * d32,
    )


@njit(cache=True, inline="always")
def _lane_law(D, j, B):
    """(lam, G, sa, sb, sc) of lane ``j`` of the block data ``D``: the constants of
    eq. (4)'s stress (:func:`_svk_stress`)."""
    return D[_LAM * B + j], D[_G * B + j], D[_SA * B + j], D[_SB * B + j], D[_SC * B + j]


@njit(cache=True, inline="always")
def _svk_block(W, D):
    """The block's element forces (rows 12-23 of the scratch ``W``) from its gathered
    displacements (rows 0-11) and data ``D``: the arithmetic of :func:`_svk_range`, lane
    by lane, in the same order of operations."""
    B = BLOCK
    for j in range(B):
        H00, H01, H02, H10, H11, H12, H20, H21, H22 = _gradient_rows(W, 0, D, j, B)
        d00, d01, d02 = D[0 * B + j], D[1 * B + j], D[2 * B + j]
        d10, d11, d12 = D[3 * B + j], D[4 * B + j], D[5 * B + j]
        d20, d21, d22 = D[6 * B + j], D[7 * B + j], D[8 * B + j]
        d30, d31, d32 = D[9 * B + j], D[10 * B + j], D[11 * B + j]
        F00, F11, F22 = 1.0 + H00, 1.0 + H11, 1.0 + H22
        lam, g, sa, sb, sc = _lane_law(D, j, B)
        S00, S11, S22, S01, S02, S12 = _svk_stress(F00, H01, H02, H10, F11, H12, H20, H21, F22, lam, g, sa, sb, sc)
        w = D[_VOL * B + j]
        P00 = w * (F00 * S00 + H01 * S01 + H02 * S02)
        P01 = w * (F00 * S01 + H01 * S11 + H02 * S12)
        P02 = w * (F00 * S02 + H01 * S12 + H02 * S22)
        P10 = w * (H10 * S00 + F11 * S01 + H12 * S02)
        P11 = w * (H10 * S01 + F11 * S11 + H12 * S12)
        P12 = w * (H10 * S02 + F11 * S12 + H12 * S22)
        P20 = w * (H20 * S00 + H21 * S01 + F22 * S02)
        P21 = w * (H20 * S01 + H21 * S11 + F22 * S12)
        P22 = w * (H20 * S02 + H21 * S12 + F22 * S22)
        W[12 * B + j] = P00 * d00 + P01 * d01 + P02 * d02
        W[13 * B + j] = P10 * d00 + P11 * d01 + P12 * d02
        W[14 * B + j] = P20 * d00 + P21 * d01 + P22 * d02
        W[15 * B + j] = P00 * d10 + P01 * d11 + P02 * d12
        W[16 * B + j] = P10 * d10 + P11 * d11 + P12 * d12
        W[17 * B + j] = P20 * d10 + P21 * d11 + P22 * d12
        W[18 * B + j] = P00 * d20 + P01 * d21 + P02 * d22
        W[19 * B + j] = P10 * d20 + P11 * d21 + P12 * d22
        W[20 * B + j] = P20 * d20 + P21 * d21 + P22 * d22
        W[21 * B + j] = P00 * d30 + P01 * d31 + P02 * d32
        W[22 * B + j] = P10 * d30 + P11 * d31 + P12 * d32
        W[23 * B + j] = P20 * d30 + P21 * d31 + P22 * d32


@njit(cache=True, inline="always")
def _svk_blocks(xp, edb, data, b0, b1, out):
    """out (n_free + 1,) += the element forces of blocks b0 ... b1 - 1 (the last entry
    takes what fixed dofs and padding would get)."""
    B = BLOCK
    W = np.empty(24 * B)
    for b in range(b0, b1):
        e = edb[b * 12 * B : (b + 1) * 12 * B]
        _gather_block(xp, e, W, 0)
        _svk_block(W, data[b * BLOCK_ROWS * B : (b + 1) * BLOCK_ROWS * B])
        for j in range(B):  # tet by tet, as elastic_force adds them
            for k in range(12):
                out[e[k * B + j]] += W[(12 + k) * B + j]


@njit(cache=True, inline="always")
def _padded(x):
    """x with a zero appended (the slot of fixed dofs and padding)."""
    xp = np.empty(x.size + 1)
    xp[: x.size] = x
    xp[x.size] = 0.0
    return xp


@njit(cache=True, parallel=True)
def elastic_force_blocks(x, edb, data, out, n_chunks):
    """:func:`elastic_force` of the SVK law (0) on the blocks of :func:`element_blocks`:
    add the internal force (dyn) of every tet to ``out`` (n_free,), on ``n_chunks``
    threads (each over its own range of blocks into its own buffer)."""
    xp = _padded(x)
    nb = edb.size // (12 * BLOCK)
    if n_chunks <= 1:  # into out itself (padded), as elastic_force adds
        buf = _padded(out)
        _svk_blocks(xp, edb, data, 0, nb, buf)
        out[:] = buf[: x.size]
        return
    bufs = np.zeros((n_chunks, x.size + 1))
    for c in prange(n_chunks):
        _svk_blocks(xp, edb, data, c * nb // n_chunks, (c + 1) * nb // n_chunks, bufs[c])
    for c in range(n_chunks):
        out += bufs[c, : x.size]


@njit(cache=True, inline="always")
def _svk_damage_block(W, D):
    """The block's viscous dissipation and positive strain energy rate (rows 24 and 25
    of ``W``) from its gathered displacements (rows 0-11) and velocities (12-23): the
    arithmetic of :func:`_svk_damage_range`, lane by lane."""
    B = BLOCK
    for j in range(B):
        H00, H01, H02, H10, H11, H12, H20, H21, H22 = _gradient_rows(W, 0, D, j, B)
        G00, G01, G02, G10, G11, G12, G20, G21, G22 = _gradient_rows(W, 12, D, j, B)
        F00, F11, F22 = 1.0 + H00, 1.0 + H11, 1.0 + H22
        lam, g, sa, sb, sc = _lane_law(D, j, B)
        S00, S11, S22, S01, S02, S12 = _svk_stress(F00, H01, H02, H10, F11, H12, H20, H21, F22, lam, g, sa, sb, sc)
        e01, e02, e12 = 0.5 * (G01 + G10), 0.5 * (G02 + G20), 0.5 * (G12 + G21)
        W[24 * B + j] = D[_ETA * B + j] * (
            G00 * G00 + G11 * G11 + G22 * G22 + 2.0 * (e01 * e01 + e02 * e02 + e12 * e12)
        )
        A00 = F00 * G00 + H10 * G10 + H20 * G20
        A11 = H01 * G01 + F11 * G11 + H21 * G21
        A22 = H02 * G02 + H12 * G12 + F22 * G22
        A01 = F00 * G01 + H10 * G11 + H20 * G21
        A10 = H01 * G00 + F11 * G10 + H21 * G20
        A02 = F00 * G02 + H10 * G12 + H20 * G22
        A20 = H02 * G00 + H12 * G10 + F22 * G20
        A12 = H01 * G02 + F11 * G12 + H21 * G22
        A21 = H02 * G01 + H12 * G11 + F22 * G21
        w = S00 * A00 + S11 * A11 + S22 * A22 + S01 * (A01 + A10) + S02 * (A02 + A20) + S12 * (A12 + A21)
        W[25 * B + j] = max(w, 0.0)


@njit(cache=True, inline="always")
def _svk_stress_of_c(c00, c11, c22, c01, c02, c12, lam, g, sa, sb, sc):
    """(S00, S11, S22, S01, S02, S12) of eq. (4) from C = F^T F, in the order of operations
    of :func:`_stress` (law 0), which the research code's strain-energy-rate form uses."""
    e00 = sa * (0.5 * (c00 - 1.0) + sb)
    e11 = sa * (0.5 * (c11 - 1.0) + sb)
    e22 = sa * (0.5 * (c22 - 1.0) + sb)
    e01, e02, e12 = sa * 0.5 * c01, sa * 0.5 * c02, sa * 0.5 * c12
    tr = e00 + e11 + e22
    g2 = 2.0 * g
    return (
        sc * (g2 * e00 + lam * tr),
        sc * (g2 * e11 + lam * tr),
        sc * (g2 * e22 + lam * tr),
        sc * (g2 * e01 + 0.0),
        sc * (g2 * e02 + 0.0),
        sc * (g2 * e12 + 0.0),
    )


@njit(cache=True, inline="always")
def _gram(F00, F01, F02, F10, F11, F12, F20, F21, F22):
    """(c00, c11, c22, c01, c02, c12) of C = F^T F, c_ij = F_0i F_0j + F_1i F_1j + F_2i F_2j."""
    return (
        F00 * F00 + F10 * F10 + F20 * F20,
        F01 * F01 + F11 * F11 + F21 * F21,
        F02 * F02 + F12 * F12 + F22 * F22,
        F00 * F01 + F10 * F11 + F20 * F21,
        F00 * F02 + F10 * F12 + F20 * F22,
        F01 * F02 + F11 * F12 + F21 * F22,
    )


@njit(cache=True, inline="always")
def _svk_damage_reference_block(W, D):
    """:func:`_svk_damage_block` with the research code's strain-energy-rate form
    (ser_form 1, :mod:`vfedema.voicing.damage`), [S(E(u)) : E(v) + S(E(v)) : E(u)]_+, in
    the order of operations of :func:`_general_damage_range` (law 0)."""
    B = BLOCK
    for j in range(B):
        H00, H01, H02, H10, H11, H12, H20, H21, H22 = _gradient_rows(W, 0, D, j, B)
        G00, G01, G02, G10, G11, G12, G20, G21, G22 = _gradient_rows(W, 12, D, j, B)
        lam, g, sa, sb, sc = _lane_law(D, j, B)
        # eta |sym grad v|^2 over the nine entries, row by row
        e01, e02, e12 = 0.5 * (G01 + G10), 0.5 * (G02 + G20), 0.5 * (G12 + G21)
        e00, e11, e22 = 0.5 * (G00 + G00), 0.5 * (G11 + G11), 0.5 * (G22 + G22)
        d = e00 * e00 + e01 * e01 + e02 * e02 + e01 * e01 + e11 * e11 + e12 * e12 + e02 * e02 + e12 * e12 + e22 * e22
        W[24 * B + j] = D[_ETA * B + j] * d
        # E(u) and S(E(u)); E(v) of I + grad v and S(E(v))
        u00, u11, u22, u01, u02, u12 = _gram(H00 + 1.0, H01, H02, H10, H11 + 1.0, H12, H20, H21, H22 + 1.0)
        v00, v11, v22, v01, v02, v12 = _gram(G00 + 1.0, G01, G02, G10, G11 + 1.0, G12, G20, G21, G22 + 1.0)
        S00, S11, S22, S01, S02, S12 = _svk_stress_of_c(u00, u11, u22, u01, u02, u12, lam, g, sa, sb, sc)
        T00, T11, T22, T01, T02, T12 = _svk_stress_of_c(v00, v11, v22, v01, v02, v12, lam, g, sa, sb, sc)
        t00 = S00 * (0.5 * (v00 - 1.0)) + T00 * (0.5 * (u00 - 1.0))
        t11 = S11 * (0.5 * (v11 - 1.0)) + T11 * (0.5 * (u11 - 1.0))
        t22 = S22 * (0.5 * (v22 - 1.0)) + T22 * (0.5 * (u22 - 1.0))
        t01 = S01 * (0.5 * (v01 - 0.0)) + T01 * (0.5 * (u01 - 0.0))
        t02 = S02 * (0.5 * (v02 - 0.0)) + T02 * (0.5 * (u02 - 0.0))
        t12 = S12 * (0.5 * (v12 - 0.0)) + T12 * (0.5 * (u12 - 0.0))
        w = t00 + t01 + t02 + t01 + t11 + t12 + t02 + t12 + t22
        W[25 * B + j] = max(w, 0.0)


@njit(cache=True, parallel=True)
def damage_rates_blocks(x, v, edb, data, ser_form, vd, ser, n_chunks=1):
    """:func:`damage_rates` of the SVK law on the blocks of :func:`element_blocks`: add
    each tet's viscous dissipation to ``vd`` and its positive strain energy rate (eq. 8
    as printed, ``ser_form`` 0, or the research code's form, 1) to ``ser``
    (erg cm^-3 s^-1), on ``n_chunks`` threads (disjoint blocks); equal to the
    element-by-element loops to the bit."""
    B = BLOCK
    xp, vp = _padded(x), _padded(v)
    nb = edb.size // (12 * B)
    n_el = vd.size
    for c in prange(n_chunks):
        W = np.empty(26 * B)
        for b in range(c * nb // n_chunks, (c + 1) * nb // n_chunks):
            e = edb[b * 12 * B : (b + 1) * 12 * B]
            _gather_block(xp, e, W, 0)
            _gather_block(vp, e, W, 12 * B)
            Db = data[b * BLOCK_ROWS * B : (b + 1) * BLOCK_ROWS * B]
            if ser_form == 1:
                _svk_damage_reference_block(W, Db)
            else:
                _svk_damage_block(W, Db)
            for j in range(min(B, n_el - b * B)):
                vd[b * B + j] += W[24 * B + j]
                ser[b * B + j] += W[25 * B + j]
