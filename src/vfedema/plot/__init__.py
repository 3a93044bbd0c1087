"""Figures: a tissue run's (Figs. 3-9, :mod:`.tissue`), a sweep's (:mod:`.sweep`), a mesh convergence study's (:mod:`.convergence`), a
voicing run's (:mod:`.voicing`, :mod:`.animations`), and the run pages (:mod:`.page`);
:mod:`.products` makes what a finished run leaves for people to see and hear.

Importing it does not choose matplotlib's backend: the CLI chooses Agg.
"""

from .convergence import plot_convergence
from .products import plot_run
from .sweep import plot_sweep
from .tissue import (
    fig_flow_cq,
    fig_medial_surface,
    fig_psub,
    fig_swelling,
    fig_swelling_maps,
    plot_tissue_run,
)

__all__ = [
    "plot_convergence",
    "fig_flow_cq",
    "fig_medial_surface",
    "fig_psub",
    "fig_swelling",
    "fig_swelling_maps",
    "plot_run",
    "plot_tissue_run",
    "plot_sweep",
]
