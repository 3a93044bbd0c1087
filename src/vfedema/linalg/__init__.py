"""Sparse linear algebra for the Newton iterations: factorizations (SuperLU, CHOLMOD, the
supernodal LDL^T) and the reused factor with its exact low-rank contact update."""
