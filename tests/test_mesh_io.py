"""Reading the shared paper mesh, refusing incomplete meshes, and reading swelling fields."""

import numpy as np
import pytest

from vfedema.mesh import MeshError, box_mesh, make_mesh, read_msh


def test_shared_paper_mesh_counts(paper_mesh):
    m = paper_mesh
    assert m.n_nodes == 2064
    assert m.n_cells == 9675
    assert m.planes.n_planes == 16
    assert m.planes.n_surface == 32
    np.testing.assert_allclose(m.planes.z, np.linspace(0, 1.5, 16), atol=1e-9)
    info = m.info()
    assert info["regions"]["body"]["cells"] == 4950
    assert info["regions"]["cover"]["cells"] == 4725
    assert info["regions"]["cover"]["volume_cm3"] == pytest.approx(0.10311, rel=1e-4)
    assert info["regions"]["body"]["volume_cm3"] == pytest.approx(0.31783, rel=1e-4)
    assert info["surfaces"]["pressure"]["triangles"] == 930
    assert info["surfaces"]["fixed"]["triangles"] == 730


def test_surface_nodes_ordered_inferior_to_superior(paper_mesh):
    pl = paper_mesh.planes
    X = paper_mesh.points
    for ip in range(pl.n_planes):
        nodes = pl.surface_nodes[ip]
        assert np.all(np.diff(pl.surface_s[ip]) > 0)
        assert X[nodes[0], 0] == pytest.approx(0.0)  # inferior end (0, 0)
        assert X[nodes[-1], 0] == pytest.approx(0.78070, abs=1e-4)  # superior end
        assert np.allclose(X[nodes, 2], pl.z[ip])
        # the medial-most node lies on the medial line, max y = 0.5
        assert X[nodes, 1].max() == pytest.approx(0.5)


def test_facets_point_outward(paper_mesh):
    X = paper_mesh.points
    t = paper_mesh.facets["fixed"]
    n = np.cross(X[t[:, 1]] - X[t[:, 0]], X[t[:, 2]] - X[t[:, 0]])
    c = X[t].mean(axis=1)
    base = np.abs(c[:, 1]) < 1e-9
    assert np.all(n[base, 1] < 0)  # base y = 0: outward is -y
    end0 = np.abs(c[:, 2]) < 1e-9
    assert np.all(n[end0, 2] < 0)
    assert base.sum() + end0.sum() + (np.abs(c[:, 2] - 1.5) < 1e-9).sum() == t.shape[0]


def test_missing_region_and_surface_are_refused():
    good = box_mesh()
    facets = dict(good.facets)
    with pytest.raises(MeshError, match="cover"):
        make_mesh(good.points, good.tets, np.zeros(good.n_cells, int), ("body",), facets)
    del facets["pressure"]
    with pytest.raises(MeshError, match="pressure"):
        make_mesh(good.points, good.tets, good.cell_region, good.region_names, facets)


def test_mesh_without_plane_structure_is_refused():
    good = box_mesh(nz=3)
    pts = good.points.copy()
    rng = np.random.default_rng(0)
    pts[:, 2] += rng.uniform(0, 0.05, pts.shape[0])  # break the node planes
    with pytest.raises(MeshError, match="plane"):
        make_mesh(pts, good.tets, good.cell_region, good.region_names, dict(good.facets))


def test_read_missing_file_and_bad_file(tmp_path):
    with pytest.raises(MeshError, match="does not exist"):
        read_msh(tmp_path / "none.msh")
    bad = tmp_path / "bad.msh"
    bad.write_text("not a mesh")
    with pytest.raises(MeshError, match="cannot read"):
        read_msh(bad)


def test_swelling_from_files(tmp_path):
    """swelling.file: a .npy, an .h5 with 'mu', or a step of a tissue run's progress.h5;
    a wrong size, a missing step or a non-positive mu is refused by name."""
    import h5py

    from vfedema.config import load_config
    from vfedema.mesh.from_config import mesh_from_config, swelling_from_config

    cfg = load_config("coarse")
    mesh = mesh_from_config(cfg.mesh)
    n = mesh.n_cells

    def mu_of(**kw):
        return swelling_from_config(type(cfg.swelling)(**kw), mesh)

    np.testing.assert_array_equal(mu_of(mu_cover=1.1), np.where(mesh.region_mask("cover"), 1.1, 1.0))
    np.save(tmp_path / "mu.npy", np.full(n, 1.02))
    assert mu_of(file=str(tmp_path / "mu.npy"))[0] == 1.02
    with h5py.File(tmp_path / "progress.h5", "w") as f:
        for k in range(3):
            f[f"steps/{k:05d}/mu"] = np.full(n, 1.0 + 0.01 * k)
    assert mu_of(file=str(tmp_path / "progress.h5"))[0] == pytest.approx(1.02)
    assert mu_of(file=str(tmp_path / "progress.h5"), step=1)[0] == pytest.approx(1.01)
    with pytest.raises(ValueError, match="holds 3 tissue steps"):
        mu_of(file=str(tmp_path / "progress.h5"), step=3)
    np.save(tmp_path / "short.npy", np.ones(n - 1))
    with pytest.raises(ValueError, match=f"{n - 1} values for a mesh of {n} cells"):
        mu_of(file=str(tmp_path / "short.npy"))
    np.save(tmp_path / "neg.npy", np.r_[np.ones(n - 1), -1.0])
    with pytest.raises(ValueError, match="must be finite and > 0"):
        mu_of(file=str(tmp_path / "neg.npy"))
    with pytest.raises(FileNotFoundError, match="does not exist"):
        mu_of(file=str(tmp_path / "nothing.npy"))
