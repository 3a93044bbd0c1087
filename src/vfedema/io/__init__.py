"""Output files: HDF5 results with provenance, JSON summaries, atomic writes."""

from .files import atomic_path, provenance, write_json
from .voicing_h5 import read_voicing_h5, write_voicing_h5

__all__ = ["atomic_path", "provenance", "read_voicing_h5", "write_json", "write_voicing_h5"]
