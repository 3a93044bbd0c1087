"""P1 geometry: shape-function gradients on tetrahedra and surface triangles (cm)."""

from __future__ import annotations

import numpy as np


def tet_shape_gradients(points: np.ndarray, tets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reference gradients of the four P1 shape functions of each tetrahedron.

    Returns ``(dN, vol)`` with ``dN`` (n_cells, 4, 3) in cm^-1 (dN[e, a, j] = dN_a/dX_j)
    and ``vol`` (n_cells,) in cm^3.
    """
    p = points[tets]  # (ne, 4, 3)
    J = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]], axis=2)  # dX/dxi
    det = np.linalg.det(J)
    Jinv = np.linalg.inv(J)  # dxi/dX (ne, 3, 3)
    ref = np.array([[-1.0, -1.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    dN = np.einsum("ak,ekj->eaj", ref, Jinv)
    return dN, det / 6.0


def tri_geometry(points: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference geometry of surface triangles.

    Returns ``(dNs, area, normal)``: tangential gradients of the three P1 shape
    functions (n_tri, 3, 3) in cm^-1, areas (n_tri,) in cm^2, and unit normals
    (n_tri, 3) following the triangle orientation (outward for mesh facets).
    """
    p = points[tris]
    e1 = p[:, 1] - p[:, 0]
    e2 = p[:, 2] - p[:, 0]
    n = np.cross(e1, e2)
    nn = np.linalg.norm(n, axis=1)
    T = np.stack([e1, e2], axis=2)  # (nt, 3, 2)
    G = np.einsum("eia,eib->eab", T, T)
    grads12 = np.einsum("eia,eab->eib", T, np.linalg.inv(G))  # (nt, 3, 2): columns grad N1, grad N2
    g1 = grads12[:, :, 0]
    g2 = grads12[:, :, 1]
    dNs = np.stack([-g1 - g2, g1, g2], axis=1)
    return dNs, 0.5 * nn, n / nn[:, None]


def lumped_node_areas(points: np.ndarray, tris: np.ndarray, n_nodes: int) -> np.ndarray:
    """Reference area (cm^2) attributed to each node: a third of each adjacent triangle."""
    _, area, _ = tri_geometry(points, tris)
    return np.bincount(tris.ravel(), weights=np.repeat(area / 3.0, 3), minlength=n_nodes)
