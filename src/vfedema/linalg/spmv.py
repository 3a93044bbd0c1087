"""Sparse matrix-vector products of constant matrices that share one CSR pattern, on
threads.

The step residual of a voicing run needs M a + C v + K_epi x at a step's first point
and K_lin d at each Newton update d (:class:`vfedema.voicing.model.StepResidual`);
scipy's CSR product runs on one thread, reads an index per entry and writes a fresh
vector. Here:

* where every node has its three dofs (the pattern is made of full 3x3 blocks), the
  matrices are stored as blocks with one column index per block: the products read 9x
  fewer indices (on the 54,630-tet mesh 9.3 MB of entries and 0.5 MB of indices
  instead of 9.3 MB and 4.6-9.3 MB);
* the rows are split over the element loops' threads (``numba.get_num_threads``);
* A1 x1 + A2 x2 is one pass over the pattern, and the results are added into ``out``;
* a matrix whose every 3x3 block is a multiple of the identity (a mass matrix) can be
  stored as one scalar per block (:meth:`SharedPattern.scalar_operand`), and one that
  lives on a few blocks only (the membrane's, on the surface nodes) as those blocks
  (:meth:`SharedPattern.sub_operand`): :meth:`SharedPattern.matvec_sum_add` then reads
  C (full blocks), M (scalars) and K (its own blocks) in one pass, about half the
  memory traffic of two full products.

Each row is summed in the order of scipy's CSR product (columns ascending), so the
results equal it.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def _matvec_add(indptr, indices, data, x, out, n_chunks):
    n = indptr.size - 1
    for c in prange(n_chunks):
        for i in range(c * n // n_chunks, (c + 1) * n // n_chunks):
            acc = 0.0
            for k in range(indptr[i], indptr[i + 1]):
                acc += data[k] * x[indices[k]]
            out[i] += acc


@njit(cache=True, parallel=True)
def _matvec2_add(indptr, indices, data1, x1, data2, x2, out, n_chunks):
    n = indptr.size - 1
    for c in prange(n_chunks):
        for i in range(c * n // n_chunks, (c + 1) * n // n_chunks):
            a1 = 0.0
            a2 = 0.0
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                a1 += data1[k] * x1[j]
                a2 += data2[k] * x2[j]
            out[i] += a1 + a2


@njit(cache=True, inline="always")
def _block_row(bptr, bind, data, x, i):
    """Row block i of a 3x3-block matrix times x: three sums, each in column order."""
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    for k in range(bptr[i], bptr[i + 1]):
        j = 3 * bind[k]
        b = data[k]
        for c in range(3):
            xc = x[j + c]
            a0 += b[0, c] * xc
            a1 += b[1, c] * xc
            a2 += b[2, c] * xc
    return a0, a1, a2


@njit(cache=True, inline="always")
def _scalar_block_row(bptr, bind, scal, x, i):
    """Row block i of a matrix of scalar blocks (s I3, one ``scal`` per block) times x:
    :func:`_block_row` with the identity's three sums."""
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    for k in range(bptr[i], bptr[i + 1]):
        j = 3 * bind[k]
        m = scal[k]
        a0 += m * x[j]
        a1 += m * x[j + 1]
        a2 += m * x[j + 2]
    return a0, a1, a2


@njit(cache=True, parallel=True)
def _block_matvec_add(bptr, bind, data, x, out, n_chunks):
    nb = bptr.size - 1
    for c in prange(n_chunks):
        for i in range(c * nb // n_chunks, (c + 1) * nb // n_chunks):
            a0, a1, a2 = _block_row(bptr, bind, data, x, i)
            out[3 * i] += a0
            out[3 * i + 1] += a1
            out[3 * i + 2] += a2


@njit(cache=True, parallel=True)
def _block_matvec2_add(bptr, bind, data1, x1, data2, x2, out, n_chunks):
    nb = bptr.size - 1
    for c in prange(n_chunks):
        for i in range(c * nb // n_chunks, (c + 1) * nb // n_chunks):
            a0, a1, a2 = _block_row(bptr, bind, data1, x1, i)
            b0, b1, b2 = _block_row(bptr, bind, data2, x2, i)
            out[3 * i] += a0 + b0
            out[3 * i + 1] += a1 + b1
            out[3 * i + 2] += a2 + b2


@njit(cache=True, parallel=True)
def _block_matvec_sum_add(bptr, bind, full, x1, scal, x2, sptr, sind, sub, x3, out, n_chunks):
    """out += full x1 + (scal (x) I3) x2 + sub x3; ``scal`` one scalar per block of the
    pattern, ``sub`` 3x3 blocks in their own block structure (``sptr``, ``sind``)."""
    nb = bptr.size - 1
    for c in prange(n_chunks):
        for i in range(c * nb // n_chunks, (c + 1) * nb // n_chunks):
            a0, a1, a2 = _block_row(bptr, bind, full, x1, i)
            b0, b1, b2 = _scalar_block_row(bptr, bind, scal, x2, i)
            c0, c1, c2 = _block_row(sptr, sind, sub, x3, i)
            out[3 * i] += a0 + b0 + c0
            out[3 * i + 1] += a1 + b1 + c1
            out[3 * i + 2] += a2 + b2 + c2


def _blocks(indptr: np.ndarray, indices: np.ndarray):
    """(block indptr, block column indices, CSR position of each block entry (nb, 3, 3))
    if the pattern is made of full 3x3 blocks of consecutive dofs (rows 3i, 3i+1, 3i+2
    with the same columns, in triples 3j, 3j+1, 3j+2), else None."""
    n = indptr.size - 1
    counts = np.diff(indptr)
    if n % 3 or np.any(counts % 3):
        return None
    c3 = counts[0::3]
    if not (np.array_equal(c3, counts[1::3]) and np.array_equal(c3, counts[2::3])):
        return None
    t = np.arange(c3.sum()) - np.repeat(np.cumsum(c3) - c3, c3)  # place within the row
    entries = [np.repeat(indptr[r:n:3], c3) + t for r in range(3)]  # rows 3i + r
    cols = indices[entries[0]]
    if not all(np.array_equal(indices[e], cols) for e in entries[1:]):
        return None
    cols = cols.reshape(-1, 3)
    if not (np.all(cols[:, 0] % 3 == 0) and np.all(cols[:, 1:] == cols[:, :1] + np.array([1, 2]))):
        return None
    pos = np.stack([e.reshape(-1, 3) for e in entries], axis=1).astype(np.int64)  # (nb, row, col)
    bptr = np.concatenate([[0], np.cumsum(c3 // 3)]).astype(np.int32)
    return bptr, (cols[:, 0] // 3).astype(np.int32), pos


class SharedPattern:
    """Products with constant matrices in one CSR pattern (``indptr``, ``indices``,
    e.g. :class:`vfedema.solid.assembly.SparsePattern`): :meth:`operand` stores a
    matrix's CSR data once in the layout the products read (3x3 blocks where the
    pattern allows, else CSR)."""

    def __init__(self, indptr: np.ndarray, indices: np.ndarray):
        self.indptr = np.ascontiguousarray(indptr, dtype=np.int32)
        self.indices = np.ascontiguousarray(indices, dtype=np.int32)
        self.n = self.indptr.size - 1
        blocks = _blocks(self.indptr, self.indices)
        self.blocked = blocks is not None
        if self.blocked:
            self.bptr, self.bind, self._pos = blocks

    def operand(self, data: np.ndarray) -> np.ndarray:
        """A matrix's CSR ``data`` (nnz,) in the products' layout."""
        data = np.asarray(data, dtype=float)
        return np.ascontiguousarray(data[self._pos]) if self.blocked else np.ascontiguousarray(data)

    def scalar_operand(self, data: np.ndarray) -> np.ndarray | None:
        """A matrix's CSR ``data`` as one scalar per 3x3 block (nb,), if the pattern is
        blocked and every block is that scalar times the identity (a mass matrix), else None."""
        if not self.blocked:
            return None
        b = np.asarray(data, dtype=float)[self._pos]
        s = np.ascontiguousarray(b[:, 0, 0])
        return s if np.array_equal(b, s[:, None, None] * np.eye(3)) else None

    def sub_operand(self, data: np.ndarray) -> tuple:
        """A matrix's CSR ``data`` kept on its nonzero 3x3 blocks only, (block indptr,
        block columns, blocks (k, 3, 3)), or its nonzero CSR entries (indptr, indices,
        data) if the pattern is not blocked."""
        data = np.asarray(data, dtype=float)
        if self.blocked:
            b = data[self._pos]
            keep = np.any(b != 0.0, axis=(1, 2))
            row = np.repeat(np.arange(self.bptr.size - 1), np.diff(self.bptr))
            ptr = np.concatenate([[0], np.cumsum(np.bincount(row[keep], minlength=self.bptr.size - 1))])
            return ptr.astype(np.int32), np.ascontiguousarray(self.bind[keep]), np.ascontiguousarray(b[keep])
        keep = data != 0.0
        row = np.repeat(np.arange(self.n), np.diff(self.indptr))
        ptr = np.concatenate([[0], np.cumsum(np.bincount(row[keep], minlength=self.n))])
        return ptr.astype(np.int32), np.ascontiguousarray(self.indices[keep]), np.ascontiguousarray(data[keep])

    def matvec_sum_add(self, full, x1, scal, x2, sub, x3, out: np.ndarray) -> np.ndarray:
        """out += F x1 + M x2 + K x3 in one pass over the pattern, F an :meth:`operand`, M
        a :meth:`scalar_operand` (or, where there is none, an :meth:`operand`), K a
        :meth:`sub_operand`; returns ``out``."""
        x1, x2, x3 = (np.ascontiguousarray(x, dtype=float) for x in (x1, x2, x3))
        if self.blocked and scal.ndim == 1:
            _block_matvec_sum_add(self.bptr, self.bind, full, x1, scal, x2, *sub, x3, out, self._chunks())
            return out
        self.matvec2_add(full, x1, scal, x2, out)
        if self.blocked:
            _block_matvec_add(*sub, x3, out, self._chunks())
        else:
            _matvec_add(*sub, x3, out, self._chunks())
        return out

    def _chunks(self) -> int:
        return max(1, min(int(numba.get_num_threads()), self.n))

    def matvec_add(self, A: np.ndarray, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """out += A x for an :meth:`operand` A; returns ``out``."""
        x = np.ascontiguousarray(x, dtype=float)
        if self.blocked:
            _block_matvec_add(self.bptr, self.bind, A, x, out, self._chunks())
        else:
            _matvec_add(self.indptr, self.indices, A, x, out, self._chunks())
        return out

    def matvec2_add(self, A1: np.ndarray, x1, A2: np.ndarray, x2, out: np.ndarray) -> np.ndarray:
        """out += A1 x1 + A2 x2 (operands) in one pass over the pattern; returns ``out``."""
        x1 = np.ascontiguousarray(x1, dtype=float)
        x2 = np.ascontiguousarray(x2, dtype=float)
        if self.blocked:
            _block_matvec2_add(self.bptr, self.bind, A1, x1, A2, x2, out, self._chunks())
        else:
            _matvec2_add(self.indptr, self.indices, A1, x1, A2, x2, out, self._chunks())
        return out
