"""The motion-lab simulators: moved to :mod:`mvfactor.simulation`.

This module re-exports their public names from there, so that ``from
mvfactor.simulate_lab import simulate_lab, simulate_people, ring_cameras, ...`` keeps
working. New code imports from :mod:`mvfactor.simulation`.
"""

from mvfactor.simulation.cameras import (
    AZIMUTH_JITTER,
    CAMERA_HEIGHTS,
    DISTANCE_JITTER,
    MAX_ROLL_DEG,
    MAX_VIEWS,
    ring_cameras,
)
from mvfactor.simulation.damage import INLIER_CONFIDENCE, OUTLIER_CONFIDENCE
from mvfactor.simulation.lab import CENTRE_HEIGHT, LabSimulation, simulate_lab
from mvfactor.simulation.markers import MAX_POINTS, MIN_POINTS, SEGMENTS, lab_points
from mvfactor.simulation.people import PEOPLE_HEIGHTS, PeopleSimulation, simulate_people
from mvfactor.simulation.script import SCRIPT, SCRIPT_PERIOD, TURN_PERIOD, lab_motion
from mvfactor.simulation.visibility import (
    BODY_RADIUS,
    SIDE_MARGIN_DEG,
    body_sides,
    hidden_by_own_body,
)

__all__ = [
    "AZIMUTH_JITTER",
    "BODY_RADIUS",
    "CAMERA_HEIGHTS",
    "CENTRE_HEIGHT",
    "DISTANCE_JITTER",
    "INLIER_CONFIDENCE",
    "MAX_POINTS",
    "MAX_ROLL_DEG",
    "MAX_VIEWS",
    "MIN_POINTS",
    "OUTLIER_CONFIDENCE",
    "PEOPLE_HEIGHTS",
    "SCRIPT",
    "SCRIPT_PERIOD",
    "SEGMENTS",
    "SIDE_MARGIN_DEG",
    "TURN_PERIOD",
    "LabSimulation",
    "PeopleSimulation",
    "body_sides",
    "hidden_by_own_body",
    "lab_motion",
    "lab_points",
    "ring_cameras",
    "simulate_lab",
    "simulate_people",
]
