"""Every person in the scene: detections of several people per camera, associated.

See :mod:`mvfactor.people.detections` for the data model,
:mod:`mvfactor.people.layout` for how several people share one point axis, and
:mod:`mvfactor.people.association` for :func:`associate_people` (with its parts:
:mod:`~mvfactor.people.tracklets` within a camera, :mod:`~mvfactor.people.epipolar`
for the calibration-free seed, :mod:`~mvfactor.people.identities` over time).
"""

from typing import TYPE_CHECKING, Any

from mvfactor.people.layout import person_point, person_points, split_person_point

if TYPE_CHECKING:
    from mvfactor.people.association import Association, associate_people
    from mvfactor.people.detections import Detections

__all__ = [
    "Association",
    "Detections",
    "associate_people",
    "person_point",
    "person_points",
    "split_person_point",
]


def __getattr__(name: str) -> Any:
    # the association needs SciPy's optimiser: loaded when first asked for, so that the
    # label helpers of people.layout, which every stage uses, stay light (PEP 562)
    if name in ("Association", "associate_people"):
        from mvfactor.people import association

        return getattr(association, name)
    if name == "Detections":
        from mvfactor.people.detections import Detections

        return Detections
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
