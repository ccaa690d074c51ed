"""The old home of :func:`reconstruct` and :class:`Reconstruction`; these paths still work.

The pipeline is :mod:`mvfactor.pipeline`, the result type :mod:`mvfactor.result`, the
shared words (camera models, units) :mod:`mvfactor.vocabulary`. Prefer
``from mvfactor import reconstruct, Reconstruction``.
"""

from mvfactor.limits import MAX_PIXEL
from mvfactor.people.layout import people_of_points
from mvfactor.pipeline import reconstruct
from mvfactor.result import Reconstruction, project_any
from mvfactor.tracks import IMAGE_MARGIN, check_image_extent
from mvfactor.vocabulary import ALGORITHMS, CAMERA_MODELS, length_unit

__all__ = [
    "ALGORITHMS",
    "CAMERA_MODELS",
    "IMAGE_MARGIN",
    "MAX_PIXEL",
    "Reconstruction",
    "check_image_extent",
    "length_unit",
    "people_of_points",
    "project_any",
    "reconstruct",
]
