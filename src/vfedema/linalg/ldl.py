"""Supernodal LDL^T solves of the symmetric step Jacobian, in single precision.

A time step of the voicing run spends half its time in triangular solves with the
factor of the step Jacobian (2.6 solves per step, 8,191 steps). CHOLMOD (through
``cholespy``) holds that factor in double precision only and solves through a
reference BLAS: on the paper mesh 0.6 ms per solve with the factor in cache, 1.7 ms
with the caches flushed, 1.6 ms in the time loop. This module keeps the factor in
float32 blocks (4.5 MB) that the solve streams through with contiguous, vectorised
loops: 0.35 ms in cache, 0.5-0.65 ms flushed (``benchmarks/solid_speed.py``); a full
paper voicing run went from 63-66 s to 38 s.

The factor is SuperLU's, computed in a given symmetric fill-reducing ordering with
diagonal pivots only: for a symmetric matrix A = L U with L unit lower triangular and
U = D L^T, so A^-1 = P^T L^-T D^-1 L^-1 P and only L and D are kept. Columns of L with
the same structure below the diagonal (a *supernode*; the three dofs of a mesh node
have the same structure, so they usually fall in the same one) are packed as one dense
block:

* ``diag``: the w x w diagonal block, column-major (only its strict lower part is used);
* ``off``: the nr x w block of rows below it, column-major (each column contiguous), with
  its row indices ``rows`` stored once per supernode.

Forward solve per supernode: triangular solve in the block, then t = off y_s (axpy over
the block's columns) scattered into y. Backward: gather t = x[rows], x_s -= off^T t
(dot per column), then the transposed triangular solve.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit

from .superlu import diagonal_pivot_lu

MAX_WIDTH = 256  # widest supernode packed as one block (columns)


@njit(cache=True)
def supernode_starts(indptr, indices, max_width):
    """First column of each supernode of the lower triangular CSC structure (sorted
    row indices, diagonal first), plus n at the end: column j joins the supernode of
    column j - 1 if the structure of j - 1 below its diagonal equals that of j."""
    n = indptr.size - 1
    starts = np.empty(n + 1, np.int64)
    ns = 0
    starts[0] = 0
    for j in range(1, n):
        a0, a1 = indptr[j - 1], indptr[j]
        b0, b1 = indptr[j], indptr[j + 1]
        same = (a1 - a0 == b1 - b0 + 1) and (j - starts[ns] < max_width)
        if same:
            for k in range(b1 - b0):
                if indices[a0 + 1 + k] != indices[b0 + k]:
                    same = False
                    break
        if not same:
            ns += 1
            starts[ns] = j
    ns += 1
    starts[ns] = n
    return starts[: ns + 1].copy()


@njit(cache=True)
def _pack_sizes(indptr, starts):
    ns = starts.size - 1
    rptr = np.zeros(ns + 1, np.int64)
    vptr = np.zeros(ns + 1, np.int64)
    for s in range(ns):
        c0, w = starts[s], starts[s + 1] - starts[s]
        nr = indptr[c0 + 1] - indptr[c0] - w
        rptr[s + 1] = rptr[s] + nr
        vptr[s + 1] = vptr[s] + w * w + nr * w
    return rptr, vptr


@njit(cache=True)
def _pack(indptr, indices, data, starts, rptr, vptr, rows, vals):
    ns = starts.size - 1
    for s in range(ns):
        c0, w = starts[s], starts[s + 1] - starts[s]
        r0, nr = rptr[s], rptr[s + 1] - rptr[s]
        v0 = vptr[s]
        o = v0 + w * w
        p = indptr[c0]
        for r in range(nr):
            rows[r0 + r] = indices[p + w + r]
        for j in range(w):
            q = indptr[c0 + j]  # column c0 + j: rows c0 + j ... c0 + w - 1, then the nr rows
            for i in range(j, w):
                vals[v0 + j * w + i] = data[q + i - j]
            for r in range(nr):
                vals[o + j * nr + r] = data[q + w - j + r]


@njit(cache=True, fastmath=True)
def ldl_solve(starts, rptr, vptr, rows, vals, dinv, perm, b, out, zero):  # noqa: C901 (a numba kernel: one loop nest on purpose)
    """out = A^-1 b for the packed factor (see the module docstring); ``perm`` the
    symmetric ordering (factor row k is original row perm[k]); arithmetic in the dtype
    of ``vals`` (``zero`` is a 0 of that dtype), b and out float64.

    The inner loops run over slices (``col``, ``yt``, ``tt``), indexed from 0 by the
    loop variable: with computed indices (``vals[base + r]``) numba keeps its
    negative-index check, the loops do not vectorise and the solve is 5x slower."""
    n = b.size
    y = np.empty(n, vals.dtype)
    for i in range(n):
        y[i] = b[perm[i]]
    ns = starts.size - 1
    t = np.empty(n, vals.dtype)
    for s in range(ns):  # forward: L y = P b
        c0, w = starts[s], starts[s + 1] - starts[s]
        v0 = vptr[s]
        yv = y[c0 : c0 + w]
        for j in range(w):
            col = vals[v0 + j * w + j + 1 : v0 + (j + 1) * w]
            yt = yv[j + 1 :]
            yj = yv[j]
            for i in range(col.size):
                yt[i] -= col[i] * yj
        o = v0 + w * w
        r0, nr = rptr[s], rptr[s + 1] - rptr[s]
        tt = t[:nr]
        for r in range(nr):
            tt[r] = zero
        for j in range(w):
            col = vals[o + j * nr : o + (j + 1) * nr]
            yj = yv[j]
            for r in range(nr):
                tt[r] += col[r] * yj
        rs = rows[r0 : r0 + nr]
        for r in range(nr):
            y[rs[r]] -= tt[r]
    for i in range(n):
        y[i] *= dinv[i]
    for s in range(ns - 1, -1, -1):  # backward: L^T x = D^-1 y
        c0, w = starts[s], starts[s + 1] - starts[s]
        v0 = vptr[s]
        o = v0 + w * w
        r0, nr = rptr[s], rptr[s + 1] - rptr[s]
        yv = y[c0 : c0 + w]
        tt = t[:nr]
        rs = rows[r0 : r0 + nr]
        for r in range(nr):
            tt[r] = y[rs[r]]
        for j in range(w):
            col = vals[o + j * nr : o + (j + 1) * nr]
            acc = zero
            for r in range(nr):
                acc += col[r] * tt[r]
            yv[j] -= acc
        for j in range(w - 1, -1, -1):
            col = vals[v0 + j * w + j + 1 : v0 + (j + 1) * w]
            yt = yv[j + 1 :]
            acc = zero
            for i in range(col.size):
                acc += col[i] * yt[i]
            yv[j] -= acc
    for i in range(n):
        out[perm[i]] = y[i]


class SupernodalLDL:
    """LDL^T factor of a symmetric matrix ``J`` in the symmetric ordering ``perm``,
    kept as packed supernodal blocks in ``dtype`` (float32 or float64).

    Raises ``ValueError`` if the diagonal-pivot factorization breaks down (zero or
    non-finite pivot, or SuperLU had to pivot off the diagonal).
    """

    def __init__(self, J: sp.spmatrix, perm: np.ndarray, dtype=np.float32):
        self.shape = J.shape
        self.dtype = np.dtype(dtype)
        n = J.shape[0]
        self.perm = np.ascontiguousarray(perm, dtype=np.int64)
        try:
            lu = diagonal_pivot_lu(J, self.perm, self.dtype)
        except RuntimeError as exc:
            raise ValueError(f"LDL^T factorization failed: {exc}") from exc
        if not (np.array_equal(lu.perm_r, np.arange(n)) and np.array_equal(lu.perm_c, np.arange(n))):
            raise ValueError("LDL^T factorization needed off-diagonal pivots")
        d = lu.U.diagonal().astype(np.float64)
        if not (np.all(np.isfinite(d)) and np.all(d != 0)):
            raise ValueError("LDL^T factorization has a zero or non-finite pivot")
        L = lu.L.tocsc()
        L.sort_indices()
        indptr = L.indptr.astype(np.int64)
        self.starts = supernode_starts(indptr, L.indices, MAX_WIDTH)
        self.rptr, self.vptr = _pack_sizes(indptr, self.starts)
        self.rows = np.empty(self.rptr[-1], np.uint32)  # unsigned: no negative-index checks in the loop
        self.vals = np.zeros(self.vptr[-1], self.dtype)
        _pack(indptr, L.indices, L.data, self.starts, self.rptr, self.vptr, self.rows, self.vals)
        self.dinv = (1.0 / d).astype(self.dtype)
        self._zero = self.dtype.type(0)

    @property
    def nbytes(self) -> int:
        return self.vals.nbytes + self.rows.nbytes

    def solve(self, b: np.ndarray) -> np.ndarray:
        """A^-1 b (float64) for a vector or the columns of a matrix."""
        b = np.asarray(b, dtype=np.float64)
        if b.ndim == 2:
            return np.column_stack([self.solve(b[:, k]) for k in range(b.shape[1])]).reshape(b.shape)
        b = np.ascontiguousarray(b)
        out = np.empty(b.size)
        ldl_solve(self.starts, self.rptr, self.vptr, self.rows, self.vals, self.dinv, self.perm, b, out, self._zero)
        return out
