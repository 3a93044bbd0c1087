"""One entry point for the factorizations of the step Jacobian: a supernodal LDL^T
factor of a symmetric matrix (:mod:`vfedema.linalg.ldl`, the default), a sparse
Cholesky factor (CHOLMOD through ``cholespy``, :mod:`vfedema.linalg.cholmod`) of a
symmetric positive definite one, or a sparse LU (SuperLU, :mod:`vfedema.linalg.superlu`).
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp

from ..errors import ParameterError
from .cholmod import CholeskyFactor, cholesky_available
from .ldl import SupernodalLDL
from .superlu import SparseLU

log = logging.getLogger(__name__)


def factorize(J: sp.spmatrix, *, method: str = "cholesky", perm: np.ndarray | None = None, dtype=np.float64):
    """Factor ``J`` for repeated solves.

    * ``"ldl"``: supernodal LDL^T (J symmetric) in the ordering ``perm``
      (:class:`vfedema.linalg.ldl.SupernodalLDL`);
    * ``"cholesky"``: CHOLMOD (J symmetric positive definite), its own ordering;
    * ``"lu"``: SuperLU in the symmetric ordering ``perm``.

    If an LDL^T or Cholesky factorization breaks down, or cholespy is missing, it falls
    back to LU with a warning."""
    if method == "ldl":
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
        raise ParameterError(f"linear solver method {method!r} must be 'ldl', 'cholesky' or 'lu'")
    return SparseLU(J, perm, dtype)
