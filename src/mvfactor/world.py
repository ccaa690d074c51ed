"""A world frame a user recognises: which way is up, where the floor is, how big things are.

A reconstruction comes out in camera 1's frame (x right, y down, z along its viewing
direction). Lab cameras are nearly always mounted level: whatever their pitch, their
image x axis i_f is horizontal. So the world's vertical is the direction perpendicular
to every camera's i_f -- found exactly, for level cameras looking from different
directions, as the least singular direction of the stacked unit i_f -- pointing up
against the cameras' image-down axes j_f. When the cameras all face the same way
(their i_f nearly parallel) the mean image-down axis is used instead.
:func:`level_rotation` turns the reconstruction so that up is +Y (OpenSim's
convention) or +Z, with camera 1's image x axis, made horizontal, as the world's X.

:func:`to_world` applies that to a whole reconstruction (points and cameras, of any camera
model): levelled, the origin on the floor (the lowest points of the recording) below the
subject's centroid at the first frame, and metric when a known length or the subject's
height is given. Affine cameras leave the mirror undetermined: :func:`to_world` resolves
it from the body's handedness where the point names allow
(:func:`mvfactor.handedness.body_handedness`), reflecting the reconstruction when the
body comes out as its mirror image, and warns where they do not; for pinhole cameras
(perspective, a calibration) it only checks that the body agrees. What it cannot know:
the levelling assumes level cameras (no roll); without a known length the scale stays
arbitrary and the summary says so.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.affine.alignment import SimilarityTransform
from mvfactor.cameras import AffineCamera
from mvfactor.errors import DegenerateDataWarning, InputError
from mvfactor.handedness import Handedness, body_handedness
from mvfactor.io.calibration import CalibratedCamera

if TYPE_CHECKING:
    from mvfactor.result import Reconstruction

__all__ = [
    "ASSUMED_SCALE_PERCENT",
    "ASSUMED_STATURE",
    "SEGMENT_FRACTIONS",
    "UP_AXES",
    "UP_MODES",
    "down_from_cameras",
    "level_rotation",
    "proportion_scale",
    "resolve_mirror",
    "to_world",
    "transform_camera",
]

Camera = AffineCamera | CalibratedCamera

FloatArray = NDArray[np.float64]

UP_AXES = ("y", "z")
#: ``--up``: level the world from the cameras, or keep camera 1's axes.
UP_MODES = ("auto", "none")
#: The floor is this percentile of the points' heights (robust to a stray low point).
FLOOR_PERCENTILE = 0.5
#: The subject's height: this percentile over the frames of the points' vertical extent.
HEIGHT_PERCENTILE = 95.0

# Below this ratio of singular values the cameras' x axes span no plane: they all
# face about the same way (within ~10 degrees) and do not fix the vertical.
_PARALLEL_RIGHT_AXES = 0.15


def _axes(camera: Camera) -> tuple[FloatArray, FloatArray]:
    """Return a camera's image x (right) and y (down) axes in world coordinates, unit length."""
    if isinstance(camera, CalibratedCamera):
        rotation = camera.rotation_matrix
        return rotation[0], rotation[1]
    return camera.i / np.linalg.norm(camera.i), camera.j / np.linalg.norm(camera.j)


def down_from_cameras(cameras: Sequence[Camera]) -> FloatArray:
    """Return the world's down direction, assuming level cameras.

    Parameters
    ----------
    cameras : sequence of AffineCamera or CalibratedCamera

    Returns
    -------
    (3,) unit array
        Perpendicular to every camera's image x axis (least squares), on the side of
        the image-down axes; their normalised mean if the x axes are nearly parallel.
    """
    rights = np.stack([_axes(c)[0] for c in cameras])
    downs = np.stack([_axes(c)[1] for c in cameras])
    mean_down = downs.mean(axis=0)
    _, s, vt = np.linalg.svd(rights)
    if len(s) < 2 or s[1] < _PARALLEL_RIGHT_AXES * s[0]:
        return mean_down / np.linalg.norm(mean_down)
    down = vt[-1]
    return down if down @ mean_down > 0 else -down


def level_rotation(cameras: Sequence[Camera], up: str = "y") -> FloatArray:
    """Return the rotation that makes the cameras' mean up direction a world axis.

    Parameters
    ----------
    cameras : sequence of AffineCamera or CalibratedCamera
        The cameras of a reconstruction (camera 1 first).
    up : {"y", "z"}
        The world axis that points up: ``"y"`` for OpenSim (X right, Y up, Z towards
        camera 1), ``"z"`` for most motion-capture systems (X right, Y away from
        camera 1, Z up).

    Returns
    -------
    (3, 3) array
        A rotation R (det +1): ``points @ R.T`` are the points in the levelled frame.
    """
    if up not in UP_AXES:
        raise InputError(f"Expected `up` to be one of {', '.join(UP_AXES)}, got {up!r}.")
    down = down_from_cameras(cameras)
    right = _axes(cameras[0])[0]
    right = right - (right @ down) * down
    norm = np.linalg.norm(right)
    if norm < 1e-6:
        raise InputError("Camera 1 looks straight down: its image x axis gives no horizontal.")
    right /= norm
    upward = -down
    if up == "y":
        return np.stack([right, upward, np.cross(right, upward)])
    return np.stack([right, np.cross(upward, right), upward])


def transform_camera(camera: Camera, transform: SimilarityTransform) -> Camera:
    """Express a camera in the world ``X' = s R X + t`` (the same images of the same scene).

    A pinhole camera ``x_cam = R_c X + t_c`` becomes ``R_c' = R_c R^T``,
    ``t_c' = s t_c - R_c' t`` (its camera frame scaled by s, which leaves the pixels
    unchanged); an affine camera ``x = i . X + o`` becomes ``i' = R i / s``,
    ``o' = o - i' . t``.
    """
    s, rotation, shift = transform.scale, transform.rotation, transform.translation
    if isinstance(camera, CalibratedCamera):
        from scipy.spatial.transform import Rotation

        new_rotation = camera.rotation_matrix @ rotation.T
        return replace(
            camera,
            rotation=Rotation.from_matrix(new_rotation).as_rotvec(),
            translation=s * camera.translation - new_rotation @ shift,
        )
    i = rotation @ camera.i / s
    j = rotation @ camera.j / s
    offset = camera.offset - np.array([i @ shift, j @ shift])
    return replace(camera, i=i, j=j, offset=offset)


#: Long-bone lengths of the average adult as fractions of stature H: Winter, D. A. (2009),
#: *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley, Fig. 4.1, after
#: Drillis, R. & Contini, R. (1966), *Body segment parameters*, Report 1166-03, New York
#: University. Upper arm (shoulder-elbow) 0.186 H, forearm (elbow-wrist) 0.146 H, thigh
#: (hip-knee) 0.245 H, leg (knee-ankle) 0.246 H. The keypoints of BODY_25, BODY_25B,
#: COCO_17 and HALPE_26 share these names. Widths (shoulders, hips) are left out: a
#: detector's shoulder and hip keypoints are not the table's bony landmarks.
SEGMENT_FRACTIONS: dict[tuple[str, str], float] = {
    ("LShoulder", "LElbow"): 0.186,
    ("RShoulder", "RElbow"): 0.186,
    ("LElbow", "LWrist"): 0.146,
    ("RElbow", "RWrist"): 0.146,
    ("LHip", "LKnee"): 0.245,
    ("RHip", "RKnee"): 0.245,
    ("LKnee", "LAnkle"): 0.246,
    ("RKnee", "RAnkle"): 0.246,
}
#: The stature assumed: about the mean of adult men and women pooled (men about 1.75 m,
#: women about 1.62 m in Europe and North America; NCD-RisC, eLife 2016;5:e13410).
ASSUMED_STATURE = 1.70
#: How far the assumed scale may be off for one adult, percent: the spread of adult
#: stature (about +-6 % for men and women pooled) and of the segments' proportions; on
#: the Pose2Sim demo (a 1.72 m subject) the scale came out 0.2 % off on Pose2Sim's own
#: calibrated TRC, 5 % too large on the weak-perspective reconstruction and 8 % on the
#: perspective one (their limbs come out short against the whole body), against the TRC
#: (tests/test_pose2sim_demo.py measures them).
ASSUMED_SCALE_PERCENT = 10
#: The keypoint sets whose names :data:`SEGMENT_FRACTIONS` uses.
HUMAN_KEYPOINT_SETS = ("BODY_25", "BODY_25B", "COCO_17", "HALPE_26")


def proportion_scale(points3d: FloatArray, points: Sequence[str]) -> float | None:
    """Return the factor that makes a human body average-adult sized, in metres.

    Parameters
    ----------
    points3d : (n_frames, n_points, 3) array
        A reconstruction, any unit.
    points : sequence of str
        Its point names; the segments of :data:`SEGMENT_FRACTIONS` found among them are
        used.

    Returns
    -------
    float or None
        ``ASSUMED_STATURE`` divided by the stature the body's segments imply (the median,
        over the segments, of each segment's median length over the frames divided by its
        fraction of stature). None when fewer than 4 of the segments are reconstructed:
        the points are then not a known human body. For one adult the result is within
        about :data:`ASSUMED_SCALE_PERCENT` percent of the true scale; a child, or a very
        short or tall adult, is off by more.
    """
    index = {name: n for n, name in enumerate(points)}
    statures = []
    for (a, b), fraction in SEGMENT_FRACTIONS.items():
        if a in index and b in index:
            length = np.linalg.norm(points3d[:, index[a]] - points3d[:, index[b]], axis=-1)
            length = length[np.isfinite(length)]
            if length.size:
                statures.append(float(np.median(length)) / fraction)
    if len(statures) < 4 or not np.median(statures) > 0:
        return None
    return ASSUMED_STATURE / float(np.median(statures))


def _bodies(result: Reconstruction, points3d: FloatArray) -> tuple[FloatArray, tuple[str, ...]]:
    """Each person's keypoints as frames of one body: (n_frames * n_people, n_keypoints, 3).

    For one subject the points themselves. With several people (``result.people``, points
    person-major, :mod:`mvfactor.people.layout`) every person counts as more frames of
    the same keypoints, so that lengths and heights are measured per person and pooled.
    """
    if not result.people:
        return points3d, result.points
    from mvfactor.people.layout import split_person_point

    n_people = len(result.people)
    keypoints = tuple(split_person_point(p)[1] for p in result.points)
    n_keypoints = len(keypoints) // n_people
    n_frames = points3d.shape[0]
    body = points3d.reshape(n_frames, n_people, n_keypoints, 3).reshape(-1, n_keypoints, 3)
    return body, keypoints[:n_keypoints]


def _mean_distance(points3d: FloatArray, a: int, b: int) -> float:
    distance = np.linalg.norm(points3d[:, a] - points3d[:, b], axis=-1)
    distance = distance[np.isfinite(distance)]
    if distance.size == 0:
        raise InputError("The two points of --known-length are never reconstructed together.")
    return float(distance.mean())


def to_world(
    result: Reconstruction,
    up: str = "auto",
    up_axis: str = "y",
    *,
    known_length: tuple[str, str, float] | None = None,
    subject_height: float | None = None,
    assume_proportions: bool = True,
    resolve: bool = True,
) -> Reconstruction:
    """Return the reconstruction in a world a user recognises.

    Parameters
    ----------
    result : Reconstruction
        Any camera model.
    up : {"auto", "none"}
        ``"auto"``: the vertical from the cameras' image axes (:func:`level_rotation`,
        which assumes level cameras), ``up_axis`` pointing up, camera 1's image x axis
        made horizontal as X; the origin on the floor -- the
        :data:`FLOOR_PERCENTILE` percentile of the points' heights -- below the centroid
        of the first frame's points. ``"none"``: the reconstruction's own axes and origin.
    up_axis : {"y", "z"}
        ``"y"`` for OpenSim (X right, Y up, Z towards camera 1); ``"z"`` for most
        motion-capture systems (X right, Y away from camera 1, Z up).
    known_length : (str, str, float), optional
        Two point names and their distance in metres: the scale makes the mean distance
        between them over the recording that length.
    subject_height : float, optional
        The subject's height in metres, matched to the :data:`HEIGHT_PERCENTILE`
        percentile over the frames of the points' vertical extent (keypoints stop short
        of the top of the head and the soles, so this is rougher than a known length).
        Needs ``up="auto"``.
    assume_proportions : bool, default True
        Without a known length or height, and for a human body of a known keypoint set
        (:data:`HUMAN_KEYPOINT_SETS`; :func:`proportion_scale`): scale it to average adult
        proportions, in metres, about :data:`ASSUMED_SCALE_PERCENT` percent off for one
        adult (``units`` and ``world["scale"]`` say so). False leaves the scale arbitrary.
        Never applied to a given calibration, whose unit is the file's.
    resolve : bool, default True
        Resolve the affine cameras' mirror from the body's handedness
        (:func:`resolve_mirror`; ``world["handedness"]`` says what was found and done),
        and warn (DegenerateDataWarning) where it cannot be resolved or, for pinhole
        cameras, where the body disagrees. False keeps the mirror as factorized.

    Returns
    -------
    Reconstruction
        Points and cameras moved together (the images are unchanged), ``units`` saying
        whether the scale is metric, and ``world`` describing the transform.

    """
    if up not in UP_MODES:
        raise InputError(f"Expected `up` to be one of {', '.join(UP_MODES)}, got {up!r}.")
    if up_axis not in UP_AXES:
        raise InputError(f"Expected `up_axis` to be one of {', '.join(UP_AXES)}, got {up_axis!r}.")
    if known_length is not None and subject_height is not None:
        raise InputError("Give either a known length or the subject's height, not both.")
    if subject_height is not None and up != "auto":
        raise InputError("The subject's height needs the vertical: use up='auto'.")
    if not np.isfinite(result.points3d[..., 0]).any():
        raise InputError("No point was reconstructed: there is no world to set up.")
    result, handedness, flip = resolve_mirror(result) if resolve else (result, None, np.eye(3))
    points = result.points3d
    rotation = np.eye(3)
    shift = np.zeros(3)
    vertical = 1 if up_axis == "y" else 2
    info: dict[str, Any] = {"up": up}
    if handedness is not None:
        info["handedness"] = _handedness_info(result, handedness, flip)
    if up == "auto":
        rotation = level_rotation(result.cameras, up=up_axis)
        levelled = points @ rotation.T
        heights = levelled[..., vertical]
        floor = float(np.nanpercentile(heights, FLOOR_PERCENTILE))
        first = next(t for t in range(len(points)) if np.isfinite(levelled[t, :, 0]).any())
        centre = np.nanmean(levelled[first], axis=0)
        centre[vertical] = floor
        shift = -centre
        info.update(
            {
                "up_axis": up_axis,
                "vertical": "from the cameras' image axes, assuming level cameras (no roll)",
                "origin": f"on the floor (the {FLOOR_PERCENTILE}th percentile of the heights) "
                f"below the centroid of the points at frame {int(result.frames[first])}",
            }
        )
    scale = 1.0
    units = result.units
    body, body_names = _bodies(result, points)
    if known_length is not None:
        a, b, metres = known_length
        index = {name: n for n, name in enumerate(body_names)}
        for name in (a, b):
            if name not in index:
                raise InputError(
                    f"Unknown point {name!r} in --known-length; the points are "
                    f"{', '.join(body_names)}."
                )
        if not (np.isfinite(metres) and metres > 0):
            raise InputError(f"Expected a known length above 0 metres, got {metres}.")
        scale = metres / _mean_distance(body, index[a], index[b])
        units = f"m (the mean distance {a}-{b} over the recording set to {metres} m)"
        info["scale"] = {"known_length": [a, b, metres], "factor": scale}
    elif subject_height is not None:
        # the levelled heights, per person (a subject height needs up="auto")
        heights = _bodies(result, levelled)[0][..., vertical]
        scale, units = _height_scale(heights, subject_height, info)
    elif result.camera_model == "calibrated":
        info["scale"] = "the calibration file's unit"
    else:
        assumed = proportion_scale(body, body_names) if assume_proportions else None
        info["scale"] = "arbitrary: give a known length or the subject's height for metres"
        if assumed is not None:
            scale, units = assumed, _say_assumed(assumed, info)
    transform = SimilarityTransform(scale, rotation, scale * shift)
    info["transform"] = {
        "note": "X_world = scale * rotation @ X + translation, X in the reconstruction's "
        "own frame (rotation a reflection, determinant -1, when the mirror was resolved "
        "by reflecting it)",
        "scale": scale,
        "rotation": (rotation @ flip).tolist(),
        "translation": (scale * shift).tolist(),
    }
    cameras = tuple(transform_camera(camera, transform) for camera in result.cameras)
    calibration = result.calibration
    if calibration is not None and "uncertainty" in calibration:
        # the centres' standard deviations are lengths: they scale with the world
        calibration = dict(calibration)
        calibration["uncertainty"] = [
            {**item, "centre": None if item["centre"] is None else item["centre"] * scale}
            for item in calibration["uncertainty"]
        ]
    uncertainty = result.point_uncertainty
    return replace(
        result,
        points3d=transform(points),
        cameras=cameras,  # type: ignore[arg-type]
        point_uncertainty=None if uncertainty is None else uncertainty.scaled(scale),
        units=units,
        world=info,
        calibration=calibration,
        ambiguities=_world_ambiguities(result, info),
    )


def _height_scale(
    heights: FloatArray, subject_height: float, info: dict[str, Any]
) -> tuple[float, str]:
    """Return the scale and unit from the subject's height (``info["scale"]`` says so)."""
    if not (np.isfinite(subject_height) and subject_height > 0):
        raise InputError(f"Expected a subject height above 0 metres, got {subject_height}.")
    seen = np.isfinite(heights).any(axis=1)  # a person absent from a frame has no extent
    extent = np.nanmax(heights[seen], axis=1) - np.nanmin(heights[seen], axis=1)
    measured = float(np.nanpercentile(extent, HEIGHT_PERCENTILE)) if extent.size else 0.0
    if not measured > 0:
        raise InputError("The points have no vertical extent: the height cannot set a scale.")
    scale = subject_height / measured
    info["scale"] = {"subject_height": subject_height, "factor": scale}
    return scale, (
        f"m (the {HEIGHT_PERCENTILE:.0f}th percentile of the points' vertical extent "
        f"set to the subject's height, {subject_height} m)"
    )


def _say_assumed(scale: float, info: dict[str, Any]) -> str:
    """Describe the scale assumed from adult proportions in ``info``; return the unit."""
    said = f"assumed from average adult proportions, about ±{ASSUMED_SCALE_PERCENT}%"
    info["scale"] = (
        f"{said}: the limbs' lengths set to those of a {ASSUMED_STATURE} m adult "
        "(Winter 2009, after Drillis & Contini 1966); give a known length or the "
        "subject's height for an exact scale"
    )
    info["scale_assumed"] = {
        "stature_m": ASSUMED_STATURE,
        "factor": scale,
        "uncertainty_percent": ASSUMED_SCALE_PERCENT,
        "segments": [f"{a}-{b}" for a, b in SEGMENT_FRACTIONS],
    }
    return f"m ({said})"


def resolve_mirror(result: Reconstruction) -> tuple[Reconstruction, Handedness, FloatArray]:
    """Choose the mirror image of an affine reconstruction from the body's handedness.

    Parameters
    ----------
    result : Reconstruction
        In its own frame (camera 1's), any camera model.

    Returns
    -------
    result : Reconstruction
        Affine cameras whose body came out as its mirror image: the points and the
        cameras reflected through camera 1's image plane (z -> -z in its frame), which
        leaves every image unchanged. Otherwise the result itself.
    handedness : Handedness
        Of the body as ``result`` had it (before any reflection); the up of an animal
        without named feet from the cameras (:func:`down_from_cameras`).
    flip : (3, 3) array
        The reflection applied (the identity when none): ``points_out = points @ flip``.

    Warns
    -----
    DegenerateDataWarning
        Affine cameras and a handedness that the body does not determine: the result may
        be the subject's mirror image. Pinhole cameras and a body that comes out mirrored:
        perspective (or the calibration) and the body's names disagree.
    """
    body, names = _bodies(result, result.points3d)
    handedness = body_handedness(body, names, up=-down_from_cameras(result.cameras))
    affine = all(isinstance(camera, AffineCamera) for camera in result.cameras)
    flip = np.eye(3)
    if affine and handedness.sign < 0:
        axis = np.cross(*_axes(result.cameras[0]))
        axis /= np.linalg.norm(axis)
        flip = np.eye(3) - 2.0 * np.outer(axis, axis)
        mirror = SimilarityTransform(1.0, flip, np.zeros(3))
        result = replace(
            result,
            points3d=result.points3d @ flip,
            cameras=tuple(transform_camera(c, mirror) for c in result.cameras),  # type: ignore[arg-type]
            perspective_effects=_reversed_depth(result.perspective_effects),
        )
    elif affine and handedness.sign == 0:
        warnings.warn(
            "the result may be the subject's mirror image (left and right swapped): affine "
            "cameras cannot tell a scene from its mirror image, and the body could not "
            f"either ({handedness.reason}). Name the points' sides (LHip/RHip, "
            "Ear_L/Ear_R) and a front (nose, head; tail), or use --camera perspective "
            "(camera='perspective').",
            DegenerateDataWarning,
            stacklevel=3,
        )
    elif handedness.sign < 0:
        by = (
            "the calibration's cameras"
            if result.camera_model == "calibrated"
            else "perspective (the mirror test, calibration.mirror)"
        )
        warnings.warn(
            f"the body comes out as its mirror image (its left side on its right when it "
            f"faces forward, {handedness.agreement:.0%} of {handedness.n_frames} frames), "
            f"although {by} fixed the mirror: check the points' left/right names, or "
            "whether a camera's images are mirrored.",
            DegenerateDataWarning,
            stacklevel=3,
        )
    effects = result.perspective_effects
    reversed_depth = (
        effects is not None
        and effects["affine_misfits"]
        and effects["depth_order"] != "as the reconstruction's"
    )
    if affine and handedness.determined and reversed_depth:
        warnings.warn(
            "the body's handedness and the perspective measured in the affine residuals "
            "disagree on the mirror image (perspective_effects in summary.json): check "
            "the points' left/right names, or use --camera perspective.",
            DegenerateDataWarning,
            stacklevel=3,
        )
    return result, handedness, flip


def _reversed_depth(effects: dict[str, Any] | None) -> dict[str, Any] | None:
    """Return the perspective effects once reflected: the depths, so the focals, negated."""
    if effects is None:
        return None
    cameras = [
        {**c, "focal_px": None if c["focal_px"] is None else -c["focal_px"]}
        for c in effects["cameras"]
    ]
    order = effects["depth_order"]
    reverse = "the reverse of the reconstruction's"
    flipped = "as the reconstruction's" if order == reverse else reverse
    return {**effects, "cameras": cameras, "depth_order": flipped}


def _handedness_info(
    result: Reconstruction, handedness: Handedness, flip: FloatArray
) -> dict[str, Any]:
    """``world["handedness"]``: what the body said and what was done about the mirror."""
    info = handedness.to_dict()
    reflected = bool(np.linalg.det(flip) < 0)
    affine = all(isinstance(camera, AffineCamera) for camera in result.cameras)
    if not affine:
        info["mirror"] = (
            "fixed by the calibration"
            if result.camera_model == "calibrated"
            else "fixed by perspective"
        )
        info["agrees"] = None if not handedness.determined else handedness.sign > 0
    else:
        info["mirror"] = (
            "reflected (z -> -z in camera 1's frame) to the body's handedness"
            if reflected
            else "as factorized, the body's handedness"
            if handedness.determined
            else "as factorized: undetermined, may be the mirror image"
        )
    info["reflected"] = reflected
    info["resolved"] = handedness.determined or not affine
    effects = result.perspective_effects
    if affine and effects is not None and effects["affine_misfits"] and handedness.determined:
        # perspective is measurable in the residuals: its depth order is a second opinion
        info["perspective_agrees"] = effects["depth_order"] == "as the reconstruction's"
    right = handedness.sign != 0 and (handedness.sign > 0) != reflected if affine else None
    info["result"] = (
        "the subject's handedness"
        if (right if affine else handedness.sign >= 0)
        else "undetermined: may be the subject's mirror image"
        if affine
        else "the body's mirror image by its names (perspective and the body disagree)"
    )
    return info


def _mirror_note(result: Reconstruction, info: dict[str, Any], note: str) -> str:
    """Return the ``mirror:`` ambiguity as the body's handedness left it."""
    handedness = info.get("handedness")
    if handedness is None:
        return note
    first = result.views[0] if result.views else "1"
    cues = "; ".join(handedness["cues"])
    if handedness["mirror"].startswith("fixed"):  # pinhole cameras: checked, not changed
        agrees = handedness.get("agrees")
        if agrees is None:
            return f"{note}; the body's handedness could not check it ({handedness['reason']})"
        said = "agrees" if agrees else "DISAGREES (its left side comes out on its right)"
        return f"{note}; the body's handedness {said} ({cues})"
    if handedness["determined"]:
        done = (
            f"the reconstruction was reflected (z -> -z in camera {first!r}'s frame, the "
            "cameras alike, the images unchanged) so that"
            if handedness["reflected"]
            else "as factorized,"
        )
        second = {
            True: "; the perspective measured in the residuals agrees",
            False: "; the perspective measured in the residuals DISAGREES",
        }.get(handedness.get("perspective_agrees"), "")
        return (
            "mirror: resolved from the body's handedness, as affine cameras cannot: "
            f"{done} the body's left side is on its left when it faces forward ({cues}; "
            f"{handedness['agreement']:.0%} of {handedness['n_frames']} frames agree){second}"
        )
    return (
        f"mirror: NOT resolved: the reflection z -> -z in camera {first!r}'s frame gives the "
        "same images and the body could not tell them apart "
        f"({handedness.get('reason')}); the result may be the mirror image of the subject"
    )


def _world_ambiguities(result: Reconstruction, info: dict[str, Any]) -> tuple[str, ...]:
    """Return the reconstruction's ambiguities as this world fixed them (not camera 1's)."""
    first = result.views[0] if result.views else "1"
    levelled = (
        "rotation: levelled, "
        f"{str(info.get('up_axis', 'y')).upper()} up: the vertical from the cameras' image "
        "axes, assuming level cameras (no roll); the horizontal heading is camera "
        f"{first}'s image x axis by convention",
        f"translation: the origin {info.get('origin')}",
    )
    scale = info.get("scale")
    metric = f"scale: {_scale_text(scale)}" if isinstance(scale, dict) else None
    if isinstance(scale, str) and scale.startswith("assumed"):
        metric = f"scale: metres, {scale}"
    notes: list[str] = []
    for note in result.ambiguities:
        if note.startswith("none beyond"):  # a given calibration
            if info["up"] == "auto":
                notes.extend(levelled)
            else:
                notes.append("rotation and translation: the calibration file's world")
            notes.append(metric or "scale: the calibration file's unit")
            if info.get("handedness", {}).get("agrees") is False:
                notes.append(_mirror_note(result, info, "mirror: fixed by the calibration"))
        elif info["up"] == "auto" and note.startswith(("rotation", "translation")):
            notes.extend(n for n in levelled if n not in notes)
        elif note.startswith("scale") and metric is not None:
            notes.append(metric)
        elif note.startswith("mirror"):
            notes.append(_mirror_note(result, info, note))
        else:
            notes.append(note)
    return tuple(notes)


def _scale_text(scale: dict[str, Any]) -> str:
    if "known_length" in scale:
        a, b, metres = scale["known_length"]
        return f"metres, from the mean distance {a}-{b} set to {metres} m"
    if "subject_height" in scale:
        return f"metres, from the subject's height set to {scale['subject_height']} m"
    return str(scale.get("note", scale))
