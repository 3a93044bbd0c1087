"""Output files: HDF5 results with provenance, JSON summaries, XDMF, atomic writes."""

from .audio import read_wav, write_wav
from .files import atomic_path, provenance, write_json
from .progress_h5 import ProgressStore, StepRecord
from .voicing_h5 import read_voicing_h5, write_voicing_h5
from .voicing_xdmf import write_voicing_xdmf
from .xdmf import write_progress_xdmf

__all__ = [
    "ProgressStore",
    "StepRecord",
    "atomic_path",
    "provenance",
    "read_voicing_h5",
    "read_wav",
    "write_json",
    "write_progress_xdmf",
    "write_voicing_h5",
    "write_voicing_xdmf",
    "write_wav",
]
