"""Reading gmsh ``.msh`` files (formats 2.2 and 4.x) into a :class:`~vfedema.mesh.core.Mesh`."""

from __future__ import annotations

import logging
from pathlib import Path

import meshio
import numpy as np

from .core import Mesh, MeshError, make_mesh

log = logging.getLogger(__name__)


def read_msh(path: str | Path) -> Mesh:  # noqa: C901 (to split: issue 12 follow-up)
    """Read a gmsh mesh with physical groups ``body``, ``cover`` (volumes) and
    ``pressure``, ``fixed`` (surfaces).

    Cells of other types (lines, points) and other physical groups are ignored.
    Raises :class:`MeshError` naming what is missing.
    """
    path = Path(path)
    if not path.exists():
        raise MeshError(f"mesh file {str(path)!r} does not exist")
    if path.is_dir():
        raise MeshError(f"mesh file {str(path)!r} is a directory, not a .msh file")
    try:
        m = meshio.read(path, file_format="gmsh")
    except (Exception, SystemExit) as exc:  # meshio raises various errors (even SystemExit) on bad files
        raise MeshError(f"cannot read {str(path)!r} as a gmsh mesh: {exc}") from exc
    names_by_tag: dict[tuple[int, int], str] = {}
    for name, (tag, dim) in m.field_data.items():
        names_by_tag[(int(dim), int(tag))] = name
    if "gmsh:physical" not in m.cell_data:
        raise MeshError(f"{path.name}: mesh has no physical groups (regions body/cover, surfaces pressure/fixed)")
    tets, tet_tags, tris, tri_tags = [], [], [], []
    for block, tags in zip(m.cells, m.cell_data["gmsh:physical"]):
        if block.type == "tetra":
            tets.append(block.data)
            tet_tags.append(tags)
        elif block.type == "triangle":
            tris.append(block.data)
            tri_tags.append(tags)
        elif block.type in ("tetra10", "triangle6"):
            raise MeshError(f"{path.name}: quadratic cells ({block.type}) are not supported; use linear tetrahedra")
    if not tets:
        raise MeshError(f"{path.name}: mesh has no tetrahedra")
    tets_a = np.concatenate(tets).astype(np.int64)
    tet_tags_a = np.concatenate(tet_tags).astype(np.int64)
    region_names: list[str] = []
    cell_region = np.full(tets_a.shape[0], -1, dtype=np.int64)
    for tag in np.unique(tet_tags_a):
        name = names_by_tag.get((3, int(tag)), f"volume-{int(tag)}")
        region_names.append(name)
        cell_region[tet_tags_a == tag] = len(region_names) - 1
    facets: dict[str, np.ndarray] = {}
    if tris:
        tris_a = np.concatenate(tris).astype(np.int64)
        tri_tags_a = np.concatenate(tri_tags).astype(np.int64)
        for tag in np.unique(tri_tags_a):
            name = names_by_tag.get((2, int(tag)), f"surface-{int(tag)}")
            facets[name] = tris_a[tri_tags_a == tag]
    # drop nodes not used by any tetrahedron (gmsh may keep geometry points)
    used = np.unique(tets_a)
    points = np.asarray(m.points, dtype=np.float64)
    if points.shape[1] == 2:
        raise MeshError(f"{path.name}: mesh is 2D; a 3D extruded mesh is needed")
    if used.size != points.shape[0]:
        remap = np.full(points.shape[0], -1, dtype=np.int64)
        remap[used] = np.arange(used.size)
        points = points[used]
        tets_a = remap[tets_a]
        for name in list(facets):
            t = remap[facets[name]]
            if np.any(t < 0):
                raise MeshError(f"{path.name}: surface {name!r} uses nodes that belong to no tetrahedron")
            facets[name] = t
    return make_mesh(points, tets_a, cell_region, tuple(region_names), facets, source=str(path))
