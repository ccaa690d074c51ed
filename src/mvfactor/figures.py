"""Moved to :mod:`mvfactor.report.figures` (``mvfactor plot``); this module re-exports it."""

from mvfactor.report.figures import ANIMATIONS, FIGURE_FORMATS, write_figures

__all__ = ["ANIMATIONS", "FIGURE_FORMATS", "write_figures"]
