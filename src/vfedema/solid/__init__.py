"""The swelling hyperelastic solid of paper eq. (3)-(4): forms, assembly, static solve."""

from .assembly import DofMap, SparsePattern
from .model import Discretization, SolidModel
from .properties import CellFields, SolidParameters, cell_fields

__all__ = ["CellFields", "Discretization", "DofMap", "SolidModel", "SolidParameters", "SparsePattern", "cell_fields"]
