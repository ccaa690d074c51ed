"""The words every stage shares: camera models, algorithms, units, observation status.

A module at the bottom of the package (it imports nothing of mvfactor but the errors), so
that the readers, the stages and the result can all use one spelling of each choice.
"""

from __future__ import annotations

from mvfactor.errors import InputError

__all__ = [
    "AFFINE_MODELS",
    "ALGORITHMS",
    "ALONE",
    "CAMERA_MODELS",
    "DOWN_WEIGHTED",
    "NOT_SEEN",
    "REJECTED",
    "UNITS",
    "USED",
    "ARBITRARY_UNIT",
    "ambiguities",
    "check_choice",
    "is_metric",
    "length_unit",
]

#: The affine camera models of the paper's factorization (Sec. 2): one scale for all
#: cameras (orthographic), or one per camera (weak perspective, scaled orthography).
AFFINE_MODELS: tuple[str, ...] = ("orthographic", "weak-perspective")

#: ``camera=``: the affine models of the factorization, and the full pinhole model.
CAMERA_MODELS: tuple[str, ...] = (*AFFINE_MODELS, "perspective")

#: ``algorithm=``: the paper's Algorithm S (all frames stacked, Eq. 4-5) and R (Eq. 1-3).
ALGORITHMS: tuple[str, ...] = ("S", "R")

#: The status of every observation after the robust Algorithm S (:mod:`mvfactor.affine.robust`):
#: not seen, used, down-weighted, rejected as an outlier, alone (the only view of its point).
NOT_SEEN, USED, DOWN_WEIGHTED, REJECTED, ALONE = 0, 1, 2, 3, 4

#: What one 3-D unit is, per camera model (``Reconstruction.units`` before a world is set).
UNITS: dict[str, str] = {
    "orthographic": "pixel: the cameras are orthographic with unit scale, so one 3-D unit "
    "is one image pixel",
    "weak-perspective": "arbitrary: one 3-D unit is one pixel at the cameras' mean scale "
    "(the mean of s_f^2 is 1); the true size is not recoverable",
    "perspective": "arbitrary: one 3-D unit is the mean distance of the cameras from the "
    "subject; images alone cannot tell the true size (give a known length)",
    "calibrated": "those of the calibration file's translations (metres in Pose2Sim's, the "
    "board's unit, often millimetres, in anipose's)",
}


#: A calibration file's ``[metadata] units`` when its translations have no metric unit:
#: cameras self-calibrated without a known length (one unit is then the mean distance of
#: the cameras from the subject, or whatever the world step chose).
ARBITRARY_UNIT = "arbitrary"


def is_metric(units: str, camera_model: str) -> bool:
    """Return whether a result's lengths are real ones (for TRC, C3D, OpenSim).

    A world scaled to metres (``units`` ``"m (...)"``), or a given calibration's world
    unless its file states an arbitrary unit (:data:`ARBITRARY_UNIT`).
    """
    if units.startswith(ARBITRARY_UNIT):
        return False
    return units.startswith("m (") or camera_model == "calibrated"


def check_choice(value: str, choices: tuple[str, ...], name: str) -> str:
    """Return ``value`` if it is one of ``choices``; else InputError naming option ``name``."""
    if value not in choices:
        raise InputError(
            f"Expected `{name}` to be one of {', '.join(map(repr, choices))}, got {value!r}."
        )
    return value


def length_unit(units: str) -> str:
    """Return what to write after a length of a reconstruction whose ``units`` are these.

    ``units`` is :attr:`Reconstruction.units`: ``"m (...)"`` (a metric world) gives
    ``"m"``, and likewise ``"cm"``, ``"mm"``; the orthographic model's pixels ``"px"``;
    the perspective model's arbitrary scale ``"x the cameras' mean distance"`` (its one
    unit); any other arbitrary scale ``"arbitrary units"``; a given calibration's world
    ``"calibration units"`` (the file's, which it may not state).
    """
    head = units.split(" ", 1)[0].rstrip(":")
    if head in ("m", "cm", "mm"):
        return head
    if units == UNITS["orthographic"]:
        return "px"
    if units == UNITS["perspective"]:
        return "x the cameras' mean distance"
    if units.startswith("arbitrary"):
        return "arbitrary units"
    return "calibration units"


def ambiguities(
    camera: str, first_view: str, robust: bool = False, placement: tuple[str, ...] = ()
) -> tuple[str, ...]:
    """Return what the data cannot determine for results of this camera model.

    ``camera``: one of :data:`CAMERA_MODELS` or ``"calibrated"`` (given cameras);
    ``first_view``: the camera whose axes are the world's; ``robust``: the origin is the
    centroid of every reconstructed point, not of the complete columns (Eq. 2);
    ``placement``: notes of cameras tied to the others by one camera only
    (:func:`mvfactor.affine.overlap.placement_notes`), appended.
    """
    if camera == "calibrated":
        return ("none beyond the calibration's: the world frame and unit are the file's",)
    if camera == "perspective":
        return (
            "rotation and translation: the world axes are those of camera "
            f"{first_view!r} (x right, y down, z along its viewing direction) and the origin "
            "the centroid of the points, by convention (see the output's world frame)",
            "scale: arbitrary unless a known length or the subject's height is given; "
            "the shape, the focal lengths and the cameras' relative positions are not",
            "mirror: resolved by perspective (see calibration.mirror in the summary for "
            "how clearly)",
        )
    origin = (
        "translation: the origin is the centroid of the reconstructed points"
        if robust
        else "translation: the origin is the centroid of the points seen by every view over "
        "all frames (the paper's Eq. 2)"
    )
    notes = [
        f"rotation: the world axes are those of camera {first_view!r} (x right, y down in its "
        "image, z along its viewing direction) by convention; the true orientation of the "
        "world (which way is up) is not recoverable from affine cameras",
        origin,
        f"mirror: the reflection z -> -z in camera {first_view!r}'s frame (depth reversal), "
        "with the cameras reflected alike, gives exactly the same images; the result may be "
        "the mirror image of the true motion",
    ]
    if camera == "weak-perspective":
        notes.insert(2, "scale: arbitrary (see units); only ratios of lengths are meaningful")
    return (*notes, *placement)
