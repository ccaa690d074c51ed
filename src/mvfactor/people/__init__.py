"""Every person in the scene: detections of several people per camera, associated.

See :mod:`mvfactor.people.detections` for the data model and
:mod:`mvfactor.people.layout` for how several people share one point axis.
"""

from mvfactor.people.detections import Detections
from mvfactor.people.layout import person_point, person_points, split_person_point

__all__ = ["Detections", "person_point", "person_points", "split_person_point"]
