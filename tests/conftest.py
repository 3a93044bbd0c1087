import os
from pathlib import Path

import pytest

import vfedema

vfedema.enable_x64()

SHARED = Path(__file__).resolve().parents[2] / "shared"
# a short real tissue run on the coarse mesh: 20 ms voicing runs, two compensation
# candidates a round, a few tiny tissue steps to 0.01 h
SHORT_TISSUE = [
    "time.n_steps=400",
    "output.field_every=0",
    "tissue.K=1e-4",
    "tissue.dmu_max=0.003",
    "tissue.t_final_h=0.01",
    "compensation.tol_pa=1e-3",
    "compensation.workers=2",
]
PAPER_MESH = SHARED / "reference" / "meshes" / "M5_BC--GA3.00--DZ1.50e+00--NZ15--CL7.50e-01.msh"


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="run slow physics checks too")


def pytest_collection_modifyitems(config, items):
    # The full set runs in CI (CI=true) or with --runslow; the fast subset by default.
    if config.getoption("--runslow") or os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        return
    skip = pytest.mark.skip(reason="slow physics check: run with --runslow (always run in CI)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def paper_mesh_path():
    if not PAPER_MESH.exists():
        pytest.skip(f"shared reference mesh not found at {PAPER_MESH} (needs ../shared next to the repo)")
    return PAPER_MESH


@pytest.fixture(scope="session")
def paper_mesh(paper_mesh_path):
    from vfedema.mesh import read_msh

    return read_msh(paper_mesh_path)
