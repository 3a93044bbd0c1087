"""Linear solvers for the Newton iterations, with factorizations kept across steps.

* :func:`factorize`: a supernodal LDL^T factor of a symmetric matrix
  (:mod:`vfedema.supernodal`, the default), a sparse Cholesky factor (CHOLMOD through
  ``cholespy``) of a symmetric positive definite one, or a sparse LU (SuperLU).
* :class:`ReusedLU`: a factor of the full Jacobian, refactored on demand.
* :class:`ContactUpdatedLU`: a factor of the Jacobian *without* contact, plus an
  exact low-rank (Woodbury) correction for the contact stiffness P B diag(s) P^T on
  the y dofs of the contact-candidate nodes (B = I for lumped contact forces, the
  surface mass for consistent ones). Contact switching on and off then never forces
  a refactorization; see the class for the formula.
"""

from __future__ import annotations

import logging
from typing import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

log = logging.getLogger(__name__)


def nested_dissection(J: sp.spmatrix, groups: np.ndarray | None = None) -> np.ndarray | None:
    """METIS nested-dissection ordering of the symmetric sparsity graph of ``J``
    (pymetis); None if pymetis is unavailable. On the paper mesh it halves the LU fill
    of SuperLU's COLAMD and makes factorization ~10x and each solve ~4x faster
    (benchmarks/solid_speed.py).

    ``groups`` (n,) gives each unknown a group (its mesh node): the graph of groups is
    ordered and each group's unknowns stay together, which keeps the 3x3 nodal blocks
    dense for the supernodal LU (2% less fill and ~20% faster solves on the paper mesh).
    """
    try:
        import pymetis
    except ImportError:  # pragma: no cover - pymetis is a dependency
        return None
    n = J.shape[0]
    A = sp.csr_matrix((np.ones(J.nnz), J.indices, J.indptr), shape=J.shape)
    if groups is not None:
        groups = np.asarray(groups, dtype=np.int64)
        _, g = np.unique(groups, return_inverse=True)
        P = sp.csr_matrix((np.ones(n), (np.arange(n), g)), shape=(n, int(g.max()) + 1))
        A = P.T @ A @ P
    A = (A + A.T).tocsr()
    A.setdiag(0)
    A.eliminate_zeros()
    adj = np.split(A.indices, A.indptr[1:-1])
    perm, _ = pymetis.nested_dissection(adjacency=[a.tolist() for a in adj])
    perm = np.asarray(perm, dtype=np.int64)
    if groups is None:
        return perm
    rank = np.empty(perm.size, dtype=np.int64)
    rank[perm] = np.arange(perm.size)
    return np.lexsort((np.arange(n), rank[g]))


def diagonal_pivot_lu(J: sp.spmatrix, perm: np.ndarray, dtype=np.float64):
    """SuperLU factor of ``J`` (as ``dtype``) in the symmetric ordering ``perm``, with
    diagonal pivots only; RuntimeError on an exactly zero pivot."""
    Jp = J.astype(dtype).tocsr()[perm][:, perm].tocsc()
    return spl.splu(Jp, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})


class SparseLU:
    """LU of a sparse matrix in a given symmetric ordering (diagonal pivots, SuperLU),
    or SuperLU's own COLAMD ordering with partial pivoting if ``perm`` is None or the
    diagonal-pivot factorization meets a zero pivot.

    ``dtype=np.float32`` factors in single precision: for a Newton iteration that only
    needs an approximate inverse of a Jacobian that is already stale, the rounding
    (~1e-7 relative) is far below the staleness, and the factors take half the memory
    traffic per solve. Solutions are returned in float64.
    """

    def __init__(self, J: sp.spmatrix, perm: np.ndarray | None, dtype=np.float64):
        self.perm = perm
        self.shape = J.shape
        self.dtype = np.dtype(dtype)
        if perm is not None:
            try:
                self.lu = diagonal_pivot_lu(J, perm, self.dtype)
                return
            except RuntimeError:  # exactly singular pivot: fall back to partial pivoting
                self.perm = None
        self.lu = spl.splu(J.astype(self.dtype).tocsc(), permc_spec="COLAMD")

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=self.dtype)
        if self.perm is None:
            return self.lu.solve(b).astype(float)
        y = self.lu.solve(b[self.perm])
        x = np.empty(y.shape, dtype=float)
        x[self.perm] = y
        return x


class CholeskyFactor:
    """Sparse Cholesky factor of a symmetric positive definite matrix (CHOLMOD via
    ``cholespy``, its own fill-reducing ordering), single or double precision.

    On the paper mesh's step Jacobian a float32 solve takes 0.8 ms against 1.5 ms for
    the float32 SuperLU LU: the factor is half the size, and a solve is bound by
    reading it. Raises ``ValueError`` if the matrix is not positive definite.
    """

    def __init__(self, J: sp.spmatrix, dtype=np.float32):
        import cholespy

        self.shape = J.shape
        self.dtype = np.dtype(dtype)
        C = sp.csc_matrix(J)
        C.sort_indices()
        cls = cholespy.CholeskySolverF if self.dtype == np.float32 else cholespy.CholeskySolverD
        self._f = cls(
            J.shape[0],
            C.indptr.astype(np.int32),
            C.indices.astype(np.int32),
            C.data.astype(self.dtype),
            cholespy.MatrixType.CSC,
        )

    def solve(self, b: np.ndarray) -> np.ndarray:
        bb = np.ascontiguousarray(b, dtype=self.dtype)
        x = np.empty_like(bb)
        self._f.solve(bb, x)
        return x.astype(float)


def cholesky_available() -> bool:
    try:
        import cholespy  # noqa: F401
    except ImportError:
        return False
    return True


def factorize(J: sp.spmatrix, *, method: str = "cholesky", perm: np.ndarray | None = None, dtype=np.float64):
    """Factor ``J`` for repeated solves.

    * ``"ldl"``: supernodal LDL^T (J symmetric) in the ordering ``perm``
      (:class:`vfedema.supernodal.SupernodalLDL`);
    * ``"cholesky"``: CHOLMOD (J symmetric positive definite), its own ordering;
    * ``"lu"``: SuperLU in the symmetric ordering ``perm``.

    If an LDL^T or Cholesky factorization breaks down, or cholespy is missing, it falls
    back to LU with a warning."""
    if method == "ldl":
        from .ldl import SupernodalLDL

        if perm is not None:
            try:
                return SupernodalLDL(J, perm, dtype)
            except ValueError as exc:
                log.warning("%s; using LU", exc)
        else:
            log.warning("no fill-reducing ordering (pymetis missing) for LDL^T; using LU")
    elif method == "cholesky":
        if cholesky_available():
            try:
                return CholeskyFactor(J, dtype)
            except ValueError as exc:
                log.warning("Cholesky factorization failed (%s); using LU", exc)
        else:
            log.warning("cholespy is not installed; using LU")
    elif method != "lu":
        raise ValueError(f"linear solver method {method!r} must be 'ldl', 'cholesky' or 'lu'")
    return SparseLU(J, perm, dtype)


class _Ordering:
    """A fill-reducing ordering computed once, on the first matrix seen."""

    def __init__(self, enabled: bool = True, groups: np.ndarray | None = None):
        self.enabled = enabled
        self.groups = groups
        self.perm = None
        self.done = False

    def __call__(self, J: sp.spmatrix):
        if not self.done:
            self.perm = nested_dissection(J, self.groups) if self.enabled else None
            self.done = True
        return self.perm


class ReusedLU:
    """A factor of ``jacobian(x)`` (:func:`factorize`), kept until :meth:`factor` is
    called again."""

    def __init__(
        self,
        jacobian: Callable[[np.ndarray], sp.spmatrix],
        *,
        nested_dissection: bool = True,
        groups: np.ndarray | None = None,
        dtype=np.float64,
        method: str = "lu",
    ):
        self.jacobian = jacobian
        self.lu = None
        self.factorizations = 0
        self.dtype = dtype
        self.method = method
        self._ordering = _Ordering(nested_dissection and method in ("lu", "ldl"), groups)

    @property
    def ready(self) -> bool:
        return self.lu is not None

    def factor(self, x: np.ndarray) -> None:
        J = self.jacobian(x)
        self.lu = factorize(J, method=self.method, perm=self._ordering(J), dtype=self.dtype)
        self.factorizations += 1

    def solve(self, b: np.ndarray, x: np.ndarray) -> np.ndarray:
        return self.lu.solve(b)

    def contact_changed(self, x: np.ndarray) -> bool:
        """Whether the contact set at ``x`` differs from the one the solves use: never
        here, where contact (if any) is in the factor itself."""
        return False


class ContactUpdatedLU(ReusedLU):
    """A factor (:func:`factorize`) of the contact-free Jacobian with an exact
    Woodbury update for contact.

    ``jacobian0(x)``: Jacobian without the contact term; ``dofs``: the m free dofs that
    may carry contact stiffness; ``stiffness(x)``: their current stiffness s (>= 0,
    zero where not in contact); ``coupling``: the m x m sparse B of the contact
    Jacobian P B diag(s) P^T (P the columns ``dofs`` of the identity; B = I for a
    diagonal contact stiffness).

    For the active set A: with the update columns U = J0^-1 P B[:, A] (one solve per
    candidate when it first comes into contact, kept until the next factorization),

        (J0 + P B_A S_A P_A^T)^-1 b = y - U (S_A^-1 + P_A^T U)^-1 P_A^T y,  y = J0^-1 b.
    """

    def __init__(
        self,
        jacobian0: Callable[[np.ndarray], sp.spmatrix],
        dofs: np.ndarray,
        stiffness: Callable[[np.ndarray], np.ndarray],
        coupling: sp.spmatrix,
        **factor_options,
    ):
        super().__init__(jacobian0, **factor_options)
        self.dofs = np.asarray(dofs)
        self.stiffness = stiffness
        self.B = sp.csc_matrix(coupling)
        self._last_act: np.ndarray | None = None  # contact set of the last solve

    def factor(self, x: np.ndarray) -> None:
        super().factor(x)
        n, m = self.lu.shape[0], self.dofs.size
        self.Ut = np.zeros((m, n))  # row k: J0^-1 P B e_k, filled on demand
        self.have = np.zeros(m, dtype=bool)

    def contact_changed(self, x: np.ndarray) -> bool:
        """Whether the contact set at ``x`` differs from that of the last solve (a slow
        Newton iteration is then contact switching, which refactoring does not cure)."""
        last = self._last_act
        return last is not None and not np.array_equal(np.flatnonzero(self.stiffness(x) > 0), last)

    def _rows(self, act: np.ndarray) -> None:
        new = act[~self.have[act]]
        if new.size:
            E = np.zeros((self.Ut.shape[1], new.size))
            Bn = self.B[:, new]
            E[self.dofs[Bn.indices], np.repeat(np.arange(new.size), np.diff(Bn.indptr))] = Bn.data
            self.Ut[new] = self.lu.solve(E).T
            self.have[new] = True

    def solve(self, b: np.ndarray, x: np.ndarray) -> np.ndarray:
        y = self.lu.solve(b)
        d = self.stiffness(x)
        act = np.flatnonzero(d > 0)
        self._last_act = act
        if act.size == 0:
            return y
        self._rows(act)
        Ut = self.Ut[act]  # (|A|, n)
        cap = Ut[:, self.dofs[act]].T + np.diag(1.0 / d[act])
        w = np.linalg.solve(cap, y[self.dofs[act]])
        return y - Ut.T @ w
