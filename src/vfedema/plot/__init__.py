"""Figures: a tissue run's (Figs. 3-9, :mod:`.tissue`) and a sweep's (:mod:`.sweep`).

Importing it does not choose matplotlib's backend: the CLI chooses Agg.
"""

from .sweep import plot_sweep
from .tissue import fig_flow_cq, fig_medial_surface, fig_psub, fig_swelling, fig_swelling_maps, plot_run

__all__ = [
    "fig_flow_cq",
    "fig_medial_surface",
    "fig_psub",
    "fig_swelling",
    "fig_swelling_maps",
    "plot_run",
    "plot_sweep",
]
