"""Simulators with ground truth: try the method, test it, measure it.

Two recordings, both seeded (same arguments, bit-identical output):

- :func:`simulate`: the paper's experiment (Tan, Kawabata & Ishikawa): a human
  standing up and sitting down, or walking, 15 points, 3 (or more) identical affine
  or pinhole cameras, 10 Hz (:mod:`~mvfactor.simulation.paper`);
- :func:`simulate_lab`: a modern capture session: a subject moving in place for
  minutes, joints and markers, 6 calibrated cameras with lens distortion all around,
  detector noise, occlusions and outliers (:mod:`~mvfactor.simulation.lab`);
  :func:`simulate_people`: up to five of them walking through each other's lines of
  sight, as per-camera detections (:mod:`~mvfactor.simulation.people`);
  :func:`unsynchronised_lab`: the lab with cameras started late or running at other
  rates (:mod:`~mvfactor.simulation.unsynchronised`).

The parts, bottom up: :mod:`~mvfactor.simulation.checks` (argument checks),
:mod:`~mvfactor.simulation.body` (the skeleton, its kinematics),
:mod:`~mvfactor.simulation.cameras` (the simulated cameras and their placement),
:mod:`~mvfactor.simulation.markers` and :mod:`~mvfactor.simulation.script` (the lab's
marker set and motion script), :mod:`~mvfactor.simulation.damage` (what a detector
does to pixels) and :mod:`~mvfactor.simulation.visibility` (what a camera cannot see).

Conventions, everywhere: world frame in metres, Z up, X the subject's forward
direction at the first frame, Y to its left, origin on the floor below the pelvis at
the first frame; images with x to the right and y down from the top-left corner, in
pixels, pixel centres at whole numbers (OpenCV).

These modules were ``mvfactor.simulate`` and ``mvfactor.simulate_lab`` (and
``mvfactor.sync._lab``); those paths still import the same objects.
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

from mvfactor.simulation.body import POINT_NAMES, SKELETON_EDGES
from mvfactor.simulation.cameras import (
    CAMERA_MODELS,
    SimulatedCamera,
    place_cameras,
    ring_cameras,
)
from mvfactor.simulation.paper import MOTIONS, Simulation, human_motion, simulate

if TYPE_CHECKING:
    from mvfactor.simulation.lab import CENTRE_HEIGHT, LabSimulation, simulate_lab
    from mvfactor.simulation.markers import SEGMENTS, lab_points
    from mvfactor.simulation.people import PeopleSimulation, simulate_people
    from mvfactor.simulation.script import SCRIPT, SCRIPT_PERIOD, TURN_PERIOD, lab_motion
    from mvfactor.simulation.unsynchronised import unsynchronised_lab
    from mvfactor.simulation.visibility import SIDE_MARGIN_DEG, body_sides, hidden_by_own_body

#: The lab's simulators, loaded when first asked for (PEP 562): ``import mvfactor`` binds
#: the paper's :func:`simulate` only, so the command line does not start by reading them.
_LAZY = {
    "lab": ("CENTRE_HEIGHT", "LabSimulation", "simulate_lab"),
    "markers": ("SEGMENTS", "lab_points"),
    "people": ("PeopleSimulation", "simulate_people"),
    "script": ("SCRIPT", "SCRIPT_PERIOD", "TURN_PERIOD", "lab_motion"),
    "unsynchronised": ("unsynchronised_lab",),
    "visibility": ("SIDE_MARGIN_DEG", "body_sides", "hidden_by_own_body"),
}
_HOME = {name: module for module, names in _LAZY.items() for name in names}

__all__ = [
    "CAMERA_MODELS",
    "CENTRE_HEIGHT",
    "MOTIONS",
    "POINT_NAMES",
    "SCRIPT",
    "SCRIPT_PERIOD",
    "SEGMENTS",
    "SIDE_MARGIN_DEG",
    "SKELETON_EDGES",
    "TURN_PERIOD",
    "LabSimulation",
    "PeopleSimulation",
    "SimulatedCamera",
    "Simulation",
    "body_sides",
    "hidden_by_own_body",
    "human_motion",
    "lab_motion",
    "lab_points",
    "place_cameras",
    "ring_cameras",
    "simulate",
    "simulate_lab",
    "simulate_people",
    "unsynchronised_lab",
]


def __getattr__(name: str) -> Any:
    if name in _HOME:
        return getattr(import_module(f"mvfactor.simulation.{_HOME[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
