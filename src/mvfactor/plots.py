"""Moved to :mod:`mvfactor.report.plots` (the paper's figures); this module re-exports it."""

from mvfactor.report.plots import (
    MISSING_GREY,
    plot_error_map,
    plot_recovered_points,
    plot_relative_error,
    plot_singular_values,
    plot_stick_figures,
)

__all__ = [
    "MISSING_GREY",
    "plot_error_map",
    "plot_recovered_points",
    "plot_relative_error",
    "plot_singular_values",
    "plot_stick_figures",
]
