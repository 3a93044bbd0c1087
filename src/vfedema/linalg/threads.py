"""Who may use the cores during a Newton loop: the compiled element loops, not BLAS.

The element loops (numba on OpenMP threads) are the parallel part of a step. The only
BLAS calls in it are small, above all the ``np.linalg.norm`` of the Newton convergence
test, a ``ddot``. OpenBLAS runs ``ddot`` on all cores once the vector has more than
10,000 entries, and its threads and OpenMP's then spin against each other on the same
cores: a norm next to an element loop cost 8 ms instead of 0.5-1 ms (2 cores, measured
at 9,999 and 10,001 entries). That was a cost cliff of the finer meshes: the 16,644-tet mesh of
the refinement series has fewer than 10,000 free dofs, the 24,948-tet mesh more, and its
step went from 10.5 ms to 40 ms (the element force loop 0.7 ms -> 7.7 ms per call).
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits


def serial_blas() -> threadpool_limits:
    """A context in which BLAS (OpenBLAS, MKL, ...) uses one thread; the element loops
    keep theirs (:func:`vfedema.solid.kernels.threads`)."""
    return threadpool_limits(limits=1, user_api="blas")
