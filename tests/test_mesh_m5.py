"""Tests of the parametric M5 mesh generator (vfedema.mesh.m5)."""

from __future__ import annotations

import math

import meshio
import numpy as np
import pytest

from vfedema.mesh import read_msh
from vfedema.mesh.m5 import generate_m5, m5_profile

# paper mesh M5_BC--GA3.00--DZ1.50e+00--NZ15--CL7.50e-01.msh
REF_TETS, REF_COVER_CM3, REF_BODY_CM3 = 9675, 0.10311, 0.31783


@pytest.fixture(scope="module")
def default_mesh(tmp_path_factory):
    path = generate_m5(tmp_path_factory.mktemp("m5") / "default.msh")
    return path, read_msh(path)


def _medial_slope(mesh, glottal_angle_deg: float) -> float:
    """Least-squares dy/dx of the pressure nodes of plane 0 lying on the medial line."""
    _, p, q = m5_profile(glottal_angle_deg)["outer"][2]
    xy = mesh.points[mesh.planes.surface_nodes[0], :2]
    on = (xy[:, 0] >= p[0] - 1e-9) & (xy[:, 0] <= q[0] + 1e-9)
    assert on.sum() >= 5
    return float(np.polyfit(xy[on, 0], xy[on, 1], 1)[0])


def test_profile_reproduces_reference_points():
    outer, body = m5_profile(3.0, 0.05)["outer"], m5_profile(3.0, 0.05)["body"]
    want_outer = [(0, 0), (0.36579, 0.43593), (0.47285, 0.48931), (0.67683, 0.5), (0.78070, 0.40144), (0.78070, 0)]
    want_body = [
        (0.06527, 0),
        (0.40409, 0.40379),
        (0.47546, 0.43938),
        (0.67945, 0.45007),
        (0.73070, 0.40144),
        (0.73070, 0),
    ]
    for chain, want in ((outer, want_outer), (body, want_body)):
        got = [chain[0][1]] + [seg[-1] for seg in chain]
        np.testing.assert_allclose(got, want, atol=1e-4)
    np.testing.assert_allclose(outer[1][2], (0.48070, 0.33952), atol=1e-4)
    np.testing.assert_allclose(outer[3][2], (0.68200, 0.40144), atol=1e-4)


def test_default_matches_paper_mesh(default_mesh):
    path, m = default_mesh
    info = m.info()
    assert abs(info["tets"] - REF_TETS) <= 0.15 * REF_TETS
    assert info["regions"]["cover"]["volume_cm3"] == pytest.approx(REF_COVER_CM3, rel=0.01)
    assert info["regions"]["body"]["volume_cm3"] == pytest.approx(REF_BODY_CM3, rel=0.01)
    assert info["planes"] == 16
    np.testing.assert_allclose(m.planes.z, np.linspace(0.0, 1.5, 16), atol=1e-9)
    assert info["surface_nodes_per_plane"] == 32
    # structured extrusion: same node count in every plane, 3 tets per prism
    per_plane = np.bincount(m.planes.plane_of_node)
    assert np.all(per_plane == per_plane[0])
    assert info["tets"] % (3 * 15) == 0
    assert np.max(m.points[:, 1]) == pytest.approx(0.5, abs=1e-9)
    assert open(path).readline().strip() == "$MeshFormat" and open(path).readlines()[1].startswith("2.2 ")


def test_fixed_is_base_and_both_end_faces(default_mesh):
    _, m = default_mesh
    p = m.points[m.facets["fixed"]]  # (n, 3, 3)
    on_z0 = np.all(np.abs(p[:, :, 2]) < 1e-9, axis=1)
    on_z1 = np.all(np.abs(p[:, :, 2] - 1.5) < 1e-9, axis=1)
    on_base = np.all(np.abs(p[:, :, 1]) < 1e-9, axis=1)
    assert np.all(on_z0 | on_z1 | on_base)
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    section = (REF_COVER_CM3 + REF_BODY_CM3) / 1.5
    assert area[on_z0].sum() == pytest.approx(section, rel=0.01)
    assert area[on_z1].sum() == pytest.approx(section, rel=0.01)
    assert area[on_base].sum() == pytest.approx(0.78070 * 1.5, rel=1e-4)
    # both regions touch each end face
    for region in ("body", "cover"):
        nodes = np.unique(m.tets[m.region_mask(region)])
        end_nodes = np.unique(m.facets["fixed"][on_z0])
        assert np.intersect1d(nodes, end_nodes).size > 0


def test_only_physical_elements_and_conforming_interface(default_mesh):
    path, m = default_mesh
    raw = meshio.read(path)
    n_tri = sum(len(b.data) for b in raw.cells if b.type == "triangle")
    assert n_tri == len(m.facets["pressure"]) + len(m.facets["fixed"])  # no interface / interior faces
    assert set(raw.field_data) >= {"body", "cover", "pressure", "fixed"}
    assert tuple(raw.field_data["body"]) == (1, 3) and tuple(raw.field_data["cover"]) == (2, 3)
    assert tuple(raw.field_data["pressure"]) == (3, 2) and tuple(raw.field_data["fixed"]) == (4, 2)
    # body and cover share the nodes of their interface, and no node is duplicated
    shared = np.intersect1d(np.unique(m.tets[m.region_mask("body")]), np.unique(m.tets[m.region_mask("cover")]))
    assert shared.size > 16 * 10
    assert np.unique(np.round(m.points, 9), axis=0).shape[0] == m.n_nodes
    # pressure surface excludes the base
    assert np.all(m.points[m.surface_node_set("pressure"), 1] > -1e-12)
    assert not np.any(np.all(np.abs(m.points[m.facets["pressure"]][:, :, 1]) < 1e-9, axis=1))


def test_nz_and_size_factor_change_counts(tmp_path, default_mesh):
    _, ref = default_mesh
    m8 = read_msh(generate_m5(tmp_path / "nz8.msh", nz=8))
    assert m8.planes.n_planes == 9
    assert m8.n_cells * 15 == ref.n_cells * 8  # same 2D section, fewer layers
    assert m8.planes.n_surface == ref.planes.n_surface
    coarse = read_msh(generate_m5(tmp_path / "sf1.msh", size_factor=1.0))
    fine = read_msh(generate_m5(tmp_path / "sf05.msh", size_factor=0.5))
    assert coarse.n_cells < ref.n_cells < fine.n_cells
    assert coarse.planes.n_surface < ref.planes.n_surface < fine.planes.n_surface
    # 2D sizes scale ~ 1/size_factor^2 (reference meshes: 6885 and 17010 tets)
    assert 0.85 * 6885 <= coarse.n_cells <= 1.15 * 6885
    assert 0.85 * 17010 <= fine.n_cells <= 1.15 * 17010


@pytest.mark.parametrize("angle", [0.0, 10.0, -5.0])
def test_glottal_angle_sets_medial_slope(tmp_path, default_mesh, angle):
    _, ref = default_mesh
    assert _medial_slope(ref, 3.0) == pytest.approx(math.tan(math.radians(3.0)), abs=1e-6)
    m = read_msh(generate_m5(tmp_path / "ga.msh", glottal_angle_deg=angle))
    assert _medial_slope(m, angle) == pytest.approx(math.tan(math.radians(angle)), abs=1e-6)
    box = m.info()["bounding_box_cm"]
    np.testing.assert_allclose(box["min"][:2], [0.0, 0.0], atol=1e-9)
    assert box["max"][0] == pytest.approx(0.78070, abs=1e-4)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"size_factor": 0.0}, "size_factor"),
        ({"size_factor": 10.0}, "size_factor"),
        ({"nz": 1}, "nz"),
        ({"nz": 2.5}, "nz"),
        ({"glottal_angle_deg": 20.0}, "glottal_angle_deg"),
        ({"glottal_angle_deg": float("nan")}, "glottal_angle_deg"),
        ({"length": 0.0}, "length"),
        ({"cover_thickness": 0.0}, "cover_thickness"),
        ({"cover_thickness": 0.2}, "cover_thickness"),
        ({"msh_version": 3.0}, "msh_version"),
    ],
)
def test_invalid_arguments_raise(tmp_path, kwargs, name):
    with pytest.raises(ValueError, match=name):
        generate_m5(tmp_path / "bad.msh", **kwargs)
    assert not (tmp_path / "bad.msh").exists()


def test_msh41_output_reads(tmp_path, default_mesh):
    _, ref = default_mesh
    path = generate_m5(tmp_path / "v41.msh", msh_version=4.1)
    assert open(path).readlines()[1].startswith("4.1 ")
    m = read_msh(path)
    assert (m.n_nodes, m.n_cells, m.planes.n_surface) == (ref.n_nodes, ref.n_cells, ref.planes.n_surface)
