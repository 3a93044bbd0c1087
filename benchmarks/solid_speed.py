"""Speed of the solid kernels on the paper mesh (run by hand; prints figures and ratios).

    python benchmarks/solid_speed.py [MESH.msh]

Targets on the 2-core workstation (issue 2): residual <= 5 ms, tangent <= 50 ms,
sparse pattern built once.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import scipy.sparse.linalg as spl

import vfedema
from vfedema.api import load_mesh
from vfedema.linalg import CholeskyFactor, SparseLU, SupernodalLDL, nested_dissection
from vfedema.solid import Discretization, SolidModel, SolidParameters, cell_fields


def best(fn, n=20):
    fn()
    ts = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts), float(np.median(ts))


_JUNK = np.ones(8_000_000)  # 64 MB, twice the L3 cache


def cold(fn, n=20):
    """Like :func:`best`, but with the caches flushed before each call (the time loop
    runs the residual between solves, which evicts the factor)."""
    fn()
    ts = []
    for _ in range(n):
        _JUNK[::8] += 1.0
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts), float(np.median(ts))


def main() -> None:
    vfedema.enable_x64()
    mesh = load_mesh(sys.argv[1] if len(sys.argv) > 1 else "paper")
    t = time.perf_counter()
    disc = Discretization.build(mesh)
    t_pattern = time.perf_counter() - t
    params = SolidParameters()
    mu = np.where(mesh.region_mask("cover"), 1.1, 1.0)
    t = time.perf_counter()
    model = SolidModel(disc, cell_fields(mesh, params, mu), params)
    t_model = time.perf_counter() - t
    rng = np.random.default_rng(0)
    x = rng.standard_normal(model.n) * 1e-3
    p = rng.uniform(0, 4000, mesh.n_nodes)
    rows = [
        ("pattern + geometry (once)", (t_pattern, t_pattern), None),
        ("model: M, C, K_epi (once per mu)", (t_model, t_model), None),
        ("elastic residual", best(lambda: model.elastic_residual(x)), 5e-3),
        ("elastic tangent (CSR data)", best(lambda: model.elastic_tangent_data(x)), 50e-3),
        ("pressure residual", best(lambda: model.pressure_residual(x, p)), None),
        ("pressure tangent (CSR data)", best(lambda: model.pressure_tangent_data(x, p)), None),
    ]
    K = model.static_tangent(x, p) + model.M * (4 / 5e-5**2) + model.C * (2 / 5e-5)
    Kc = K.tocsc()
    rows.append(("CSR -> CSC conversion", best(lambda: K.tocsc(), 5), None))
    rows.append(("splu factorization (COLAMD)", best(lambda: spl.splu(Kc), 3), None))
    lu = spl.splu(Kc)
    b = rng.standard_normal(model.n)
    rows.append(("splu solve (COLAMD)", best(lambda: lu.solve(b)), None))
    perm = nested_dissection(K)
    rows.append(("LU factorization (METIS nested dissection)", best(lambda: SparseLU(K, perm), 3), None))
    lu_nd = SparseLU(K, perm)
    rows.append(("LU solve (nested dissection)", best(lambda: lu_nd.solve(b)), None))
    groups = disc.dofmap.free_dofs // 3
    perm_n = nested_dissection(K, groups)
    lu32 = SparseLU(K, perm_n, np.float32)
    rows.append(("LU solve (node-grouped ND, float32)", best(lambda: lu32.solve(b)), None))
    Ks = (
        model.disc.pattern.csr(model.elastic_tangent_data(x) + model.Kepi_data)
        + model.M * (4 / 5e-5**2)
        + model.C * (2 / 5e-5)
    )
    rows.append(("Cholesky factorization (CHOLMOD)", best(lambda: CholeskyFactor(Ks, np.float32), 3), None))
    ch = CholeskyFactor(Ks, np.float32)
    rows.append(("Cholesky solve (float64 factor)", best(lambda: ch.solve(b)), None))
    rows.append(("  same, caches flushed first", cold(lambda: ch.solve(b)), None))
    perm_s = nested_dissection(Ks, groups)
    rows.append(
        ("LDL^T factorization (supernodal, float32)", best(lambda: SupernodalLDL(Ks, perm_s, np.float32), 3), None)
    )
    ldl = SupernodalLDL(Ks, perm_s, np.float32)
    rows.append(("LDL^T solve (float32 blocks)", best(lambda: ldl.solve(b)), None))
    rows.append(("  same, caches flushed first", cold(lambda: ldl.solve(b)), None))
    print(f"LDL^T factor: {ldl.starts.size - 1} supernodes, {ldl.nbytes / 1e6:.1f} MB")
    print(f"mesh: {mesh.n_nodes} nodes, {mesh.n_cells} tets, {model.n} free dofs, nnz {disc.pattern.nnz}")
    print(f"{'operation':44s} {'best ms':>9s} {'median ms':>10s} {'target ms':>10s} {'target/best':>11s}")
    for name, (b_, m_), target in rows:
        tgt = f"{target * 1e3:10.1f}" if target else " " * 10
        ratio = f"{target / b_:11.2f}" if target else ""
        print(f"{name:44s} {b_ * 1e3:9.2f} {m_ * 1e3:10.2f} {tgt} {ratio}")


if __name__ == "__main__":
    main()
