"""Vocal-fold meshes: the immutable :class:`Mesh`, the gmsh reader and the M5 generator."""

from .core import CoronalPlanes, Mesh, MeshError, make_mesh, tet_volumes
from .box import box_mesh
from .io import read_msh

__all__ = ["box_mesh", "CoronalPlanes", "Mesh", "MeshError", "make_mesh", "read_msh", "tet_volumes"]
