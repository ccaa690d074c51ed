"""The paper's experiment simulator: moved to :mod:`mvfactor.simulation`.

This module re-exports its public names from there, so that ``from mvfactor.simulate
import simulate, POINT_NAMES, ...`` keeps working. New code imports from
:mod:`mvfactor.simulation` (:mod:`~mvfactor.simulation.paper`,
:mod:`~mvfactor.simulation.body`, :mod:`~mvfactor.simulation.cameras`).
"""

from mvfactor.simulation.body import POINT_NAMES, SKELETON_EDGES
from mvfactor.simulation.cameras import (
    CAMERA_MODELS,
    IMAGE_MARGIN,
    MAX_VIEWS,
    SimulatedCamera,
    place_cameras,
)
from mvfactor.simulation.paper import MOTIONS, Simulation, human_motion, simulate

__all__ = [
    "CAMERA_MODELS",
    "IMAGE_MARGIN",
    "MAX_VIEWS",
    "MOTIONS",
    "POINT_NAMES",
    "SKELETON_EDGES",
    "SimulatedCamera",
    "Simulation",
    "human_motion",
    "place_cameras",
    "simulate",
]
