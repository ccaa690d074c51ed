"""Simulated unsynchronised lab recordings: moved to :mod:`mvfactor.simulation.unsynchronised`.

Re-exported here so that ``from mvfactor.sync._lab import unsynchronised_lab`` keeps
working; new code imports :func:`mvfactor.simulation.unsynchronised_lab`.
"""

from mvfactor.simulation.unsynchronised import unsynchronised_lab

__all__ = ["unsynchronised_lab"]
