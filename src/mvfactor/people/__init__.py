"""Every person in the scene: detections of several people per camera, associated.

See :mod:`mvfactor.people.detections` for the data model,
:mod:`mvfactor.people.layout` for how several people share one point axis, and
:mod:`mvfactor.people.association` for :func:`associate_people` (with its parts:
:mod:`~mvfactor.people.tracklets` within a camera, :mod:`~mvfactor.people.epipolar`
for the calibration-free seed, :mod:`~mvfactor.people.identities` over time).
"""

from mvfactor.people.association import Association, associate_people
from mvfactor.people.detections import Detections
from mvfactor.people.layout import person_point, person_points, split_person_point

__all__ = [
    "Association",
    "Detections",
    "associate_people",
    "person_point",
    "person_points",
    "split_person_point",
]
