"""High-level Python API: one function per CLI command (the CLI is a thin layer).

>>> import vfedema.api as vf
>>> mesh = vf.load_mesh("paper")                       # generated paper mesh
>>> out = vf.static_swollen(mesh, mu_cover=1.1)         # swollen equilibrium, p = 0
>>> out["medial_uy_mid_cm"]
"""

from __future__ import annotations

import hashlib
import logging
import tempfile
import time
from pathlib import Path

import numpy as np

from . import enable_x64
from .mesh import Mesh, read_msh

log = logging.getLogger(__name__)


def mesh_cache_dir() -> Path:
    d = Path(tempfile.gettempdir()) / "vfedema-meshes"
    d.mkdir(parents=True, exist_ok=True)
    return d


def generate_mesh(path: str | Path | None = None, **m5_params) -> Path:
    """Generate an M5 mesh (see :func:`vfedema.mesh.m5.generate_m5`); without ``path``
    it is cached by its parameters in the temp directory."""
    from .mesh.m5 import generate_m5

    if path is None:
        key = hashlib.sha1(repr(sorted(m5_params.items())).encode()).hexdigest()[:12]
        path = mesh_cache_dir() / f"m5-{key}.msh"
        if path.exists():
            return path
        tmp = path.with_suffix(f".{np.random.randint(1 << 30)}.tmp.msh")
        generate_m5(tmp, **m5_params)
        tmp.replace(path)
        return path
    return generate_m5(path, **m5_params)


def load_mesh(source: str | Path | Mesh = "paper", **m5_params) -> Mesh:
    """A mesh from a ``.msh`` path, or ``"paper"``/``"m5"`` for a generated M5 mesh
    (keyword arguments go to the generator), or a :class:`Mesh` as is."""
    if isinstance(source, Mesh):
        return source
    if str(source) in ("paper", "m5"):
        return read_msh(generate_mesh(None, **m5_params))
    return read_msh(source)


def medial_node(mesh: Mesh, z: float = 0.7) -> int:
    """The most medial (max y) node of the node plane nearest ``z`` (cm)."""
    ip = mesh.planes.nearest(z)
    nodes = np.flatnonzero(mesh.planes.plane_of_node == ip)
    return int(nodes[np.argmax(mesh.points[nodes, 1])])


def static_swollen(
    mesh: str | Path | Mesh = "paper",
    *,
    mu_cover: float = 1.0,
    mu_body: float = 1.0,
    m: float = -0.8,
    nu: float = 0.4,
    **solid_overrides,
) -> dict:
    """Static equilibrium of a uniformly swollen fold under zero pressure.

    ``mu_cover``, ``mu_body``: swelling volume ratios (1 = unswollen); ``m``: swelling
    stiffness exponent (both regions); ``nu``: bulk Poisson ratio (the membrane keeps
    its own). Returns a JSON-ready dict (lengths in cm, time in s).
    """
    enable_x64()
    from .solid import Discretization, SolidParameters, cell_fields
    from .solid.static import solve_static

    t0 = time.perf_counter()
    mesh = load_mesh(mesh)
    params = SolidParameters(nu=nu, m_body=m, m_cover=m, **solid_overrides)
    mu = np.where(mesh.region_mask("cover"), mu_cover, mu_body)
    disc = Discretization.build(mesh)
    res = solve_static(disc, cell_fields(mesh, params, mu), params)
    i = medial_node(mesh, 0.7)
    return {
        "mesh": mesh.source,
        "mu_cover": mu_cover,
        "mu_body": mu_body,
        "m": m,
        "nu": nu,
        "max_abs_u_cm": float(np.max(np.linalg.norm(res.u, axis=1))),  # max nodal |u|
        "max_abs_u_component_cm": float(np.max(np.abs(res.u))),
        "max_uy_cm": float(np.max(res.u[:, 1])),
        "medial_uy_mid_cm": float(res.u[i, 1]),
        "medial_node_xyz_cm": [float(v) for v in mesh.points[i]],
        "newton_iterations": res.newton_iters,
        "load_steps": res.load_steps,
        "residual_norm_dyn": res.residual_norm,
        "solve_wall_s": res.wall_s,
        "wall_s": time.perf_counter() - t0,
    }
