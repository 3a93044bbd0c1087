"""Every script in examples/ runs and passes its own final assert (in a subprocess, in a
temporary directory for the files it writes)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SRC = Path(__file__).resolve().parents[1] / "src"
SLOW = {"voicing_coarse.py", "growth_rate_small.py"}  # > 10 s


@pytest.mark.parametrize(
    "script",
    [pytest.param(p.name, marks=pytest.mark.slow) if p.name in SLOW else p.name for p in sorted(EXAMPLES.glob("*.py"))],
)
def test_example_runs(script, tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")])}
    r = subprocess.run([sys.executable, str(EXAMPLES / script)], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]
