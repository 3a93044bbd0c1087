"""Figures: a tissue run's (Figs. 3-9) and a sweep's."""

from .tissue import fig_flow_cq, fig_medial_surface, fig_psub, fig_swelling, fig_swelling_maps, plot_run, plot_sweep, statistics_at, swelling_statistics  # noqa: F401
