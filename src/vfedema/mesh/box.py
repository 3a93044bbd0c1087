"""Structured box meshes: closed-form checks and fast tests on the same code paths.

A box [0, lx] x [0, ly] x [0, lz] cut into hexahedra, each split into 6 tetrahedra
(Kuhn split, conforming). Region ``cover`` is y > (1 - cover_fraction) ly, ``body`` the
rest; surface ``pressure`` is the face y = ly (the "medial" face), ``fixed`` the faces
named in ``fixed`` (default: base y = 0 and both end faces z = 0, z = lz, as on M5).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from .core import Mesh, make_mesh

_KUHN = np.array([[0, 1, 3, 7], [0, 1, 5, 7], [0, 2, 3, 7], [0, 2, 6, 7], [0, 4, 5, 7], [0, 4, 6, 7]])
_FACES = {
    "x0": (0, 0.0),
    "x1": (0, 1.0),
    "y0": (1, 0.0),
    "y1": (1, 1.0),
    "z0": (2, 0.0),
    "z1": (2, 1.0),
}


def box_mesh(
    lx: float = 1.0,
    ly: float = 0.5,
    lz: float = 1.0,
    nx: int = 4,
    ny: int = 2,
    nz: int = 4,
    *,
    cover_fraction: float = 0.5,
    fixed: tuple[str, ...] = ("y0", "z0", "z1"),
) -> Mesh:
    """Box mesh (cm) with the regions and surfaces the model expects."""
    for name, n in (("nx", nx), ("ny", ny), ("nz", nz)):
        if int(n) < 1:
            raise ParameterError(f"box_mesh: {name} = {n} must be >= 1")
    unknown = [f for f in fixed if f not in _FACES]
    if unknown:
        raise ParameterError(f"box_mesh: unknown face(s) {unknown}; choose from {sorted(_FACES)}")
    xs, ys, zs = np.linspace(0, lx, nx + 1), np.linspace(0, ly, ny + 1), np.linspace(0, lz, nz + 1)
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    points = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])

    def nid(i, j, k):
        return (i * (ny + 1) + j) * (nz + 1) + k

    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    i, j, k = i.ravel(), j.ravel(), k.ravel()
    corners = np.stack(
        [nid(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)) for c in range(8)], axis=1
    )  # corner c = bits (x, y, z)
    tets = corners[:, _KUHN].reshape(-1, 4)
    centroid_y = points[tets, 1].mean(axis=1)
    cell_region = np.where(centroid_y > (1.0 - cover_fraction) * ly, 1, 0)
    # boundary triangles
    faces = np.concatenate([tets[:, [0, 1, 2]], tets[:, [0, 1, 3]], tets[:, [0, 2, 3]], tets[:, [1, 2, 3]]])
    key = np.sort(faces, axis=1)
    uniq, count = np.unique(key, axis=0, return_counts=True)
    bnd = uniq[count == 1]
    ext = np.array([lx, ly, lz])
    facets = {}

    def on_face(face):
        axis, side = _FACES[face]
        return np.all(np.abs(points[bnd, axis] - side * ext[axis]) < 1e-12 * max(ext), axis=1)

    facets["pressure"] = bnd[on_face("y1")]
    facets["fixed"] = np.concatenate([bnd[on_face(f)] for f in fixed]) if fixed else np.zeros((0, 3), int)
    return make_mesh(points, tets, cell_region, ("body", "cover"), facets, source="box")
