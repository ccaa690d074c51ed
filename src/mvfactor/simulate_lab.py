"""A seeded motion lab: a human moving in place, filmed by real (perspective, distorted) cameras.

:mod:`mvfactor.simulate` rebuilds the paper's experiment (three identical,
undistorted cameras, 15 points, a few seconds at 10 Hz). This module simulates a
modern capture session instead, to test self-calibration against a known truth:

- **The subject** (:func:`lab_motion`) is the skeleton of :mod:`mvfactor.simulate`
  (constant bone lengths in anthropometric proportions of ``height``) moving in
  place for the whole recording: a script of squats, arm raises, stepping on the
  spot and trunk bending and twisting, repeated every :data:`SCRIPT_PERIOD`
  seconds, each activity fading in and out through the neutral standing pose, while
  the whole body turns slowly about the vertical (one turn every
  :data:`TURN_PERIOD` seconds), so that every camera sees the front, the sides and
  the back. The feet stay on the floor (the lower ankle at its standing height, the
  stance foot in place).
- **The points** are the 15 joint centres of :data:`mvfactor.simulate.POINT_NAMES`
  followed by markers rigidly attached to the 11 body segments (:data:`SEGMENTS`),
  like a marker set: each at a fixed place along its segment and around its axis,
  in the segment's own frame. Their order and positions depend only on their
  number, and a smaller set is always the beginning of a larger one
  (:func:`lab_points`).
- **The cameras** stand all around the subject at about ``distance`` from the
  centre :data:`CENTRE_HEIGHT` ``* height`` above the origin, at 1 to 2.5 m above
  the floor, look at that centre and are nearly level. Each has its own focal
  length, principal point and radial distortion k1; they are
  :class:`~mvfactor.io.calibration.CalibratedCamera` objects, and the pixels are
  made by their :meth:`~mvfactor.io.calibration.CalibratedCamera.project` (OpenCV's
  model), so the truth is exactly the model that produced the data.
- **The damage**: Gaussian pixel noise, detections missing in occlusion-like blocks
  of frames, and gross outliers with a lower confidence.
- **A ring and the body's own side** (:func:`ring_cameras`,
  :func:`hidden_by_own_body`): identical cameras evenly around any motion (the
  simulator's or a recorded one), and which keypoints each cannot see because they
  are on the far side of the body, so that no point need be seen by every camera.

Conventions are those of :mod:`mvfactor.simulate`: world frame in metres, Z up, X
the subject's forward direction at the first frame, Y to its left, origin on the
floor below the pelvis at the first frame; images with x to the right and y down
from the top-left corner, pixel centres at whole numbers (OpenCV), so the image
``(width, height)`` spans ``[0, width) x [0, height)`` and its centre is
``((width - 1) / 2, (height - 1) / 2)``.

Same arguments, same output, bit for bit: the cameras, the noise, the missing
detections, the outliers and the confidences come from five independent streams
spawned from ``np.random.default_rng``'s ``SeedSequence(seed)``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.people.detections import Detections
from mvfactor.simulate import (
    POINT_NAMES,
    SKELETON_EDGES,
    SimulatedCamera,
    _aimed_cameras,
    _apply,
    _Body,
    _count,
    _finite,
    _forward_kinematics,
    _image_size,
    _minimum_jerk,
    _model,
    _Pose,
    _positive,
    _rotation_x,
    _rotation_y,
    _rotation_z,
    _seed,
)
from mvfactor.tracks import Tracks

__all__ = [
    "CENTRE_HEIGHT",
    "SCRIPT",
    "SCRIPT_PERIOD",
    "SEGMENTS",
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

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: The activities of the script, in order, with their durations in seconds. Each
#: starts and ends in the neutral standing pose.
SCRIPT: tuple[tuple[str, float], ...] = (
    ("squats", 5.0),
    ("arm raises", 5.0),
    ("stepping in place", 4.5),
    ("bend and twist", 5.0),
)

#: Seconds after which the script repeats.
SCRIPT_PERIOD: float = sum(duration for _, duration in SCRIPT)

#: Seconds per full turn of the whole body about the vertical (counter-clockwise).
TURN_PERIOD = 20.0

#: Height of the point the cameras look at, as a fraction of the subject's height
#: (the middle of the motion's vertical extent, ankles to raised hands).
CENTRE_HEIGHT = 0.55

#: The body segments: name -> the joints (names of :data:`POINT_NAMES`) that move
#: rigidly with it. The markers of a segment move rigidly with these joints.
SEGMENTS: Mapping[str, tuple[str, ...]] = {
    "head": ("neck", "head"),
    "trunk": ("pelvis", "neck", "right_shoulder", "left_shoulder"),
    "pelvis": ("pelvis", "right_hip", "left_hip"),
    "right_thigh": ("right_hip", "right_knee"),
    "left_thigh": ("left_hip", "left_knee"),
    "right_shank": ("right_knee", "right_ankle"),
    "left_shank": ("left_knee", "left_ankle"),
    "right_upper_arm": ("right_shoulder", "right_elbow"),
    "left_upper_arm": ("left_shoulder", "left_elbow"),
    "right_forearm": ("right_elbow", "right_wrist"),
    "left_forearm": ("left_elbow", "left_wrist"),
}

#: The fewest and most points :func:`simulate_lab` places on the body.
MIN_POINTS, MAX_POINTS = len(POINT_NAMES), 100

#: The most cameras :func:`simulate_lab` places.
MAX_VIEWS = 64

#: Camera heights above the floor, metres, and the largest roll, degrees.
CAMERA_HEIGHTS = (1.0, 2.5)
MAX_ROLL_DEG = 1.0

#: Relative jitter of the camera distances, and of the azimuths (fraction of the spacing).
DISTANCE_JITTER = 0.10
AZIMUTH_JITTER = 0.15

#: Confidence ranges of the clean detections and of the outliers.
INLIER_CONFIDENCE = (0.7, 1.0)
OUTLIER_CONFIDENCE = (0.2, 0.6)

_INDEX = {name: index for index, name in enumerate(POINT_NAMES)}
_DEG = math.pi / 180.0
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


# ------------------------------------------------------------------------ markers


@dataclass(frozen=True)
class _Segment:
    """Where the markers of one segment go, lengths as fractions of the height.

    A marker sits at ``(a cos phi, lateral * b sin phi, z)`` in the segment's frame
    (x forward, y to the left, z along the segment, its origin at ``origin``), with
    ``z`` from ``z_near`` (nearer the origin) to ``z_far``; ``lateral`` mirrors the left
    and right sides.
    """

    name: str
    origin: str
    share: int  # markers among the first 32 extra points
    z_near: float
    z_far: float
    a: float
    b: float
    phi0: float
    lateral: float


def _segments() -> tuple[_Segment, ...]:
    body = _Body.of_height(1.0)
    segments = [
        _Segment("head", "neck", 2, 0.45 * body.head, 0.85 * body.head, 0.058, 0.046, 0.0, 1.0),
        _Segment("trunk", "pelvis", 4, 0.25 * body.trunk, 0.9 * body.trunk, 0.06, 0.09, 0.0, 1.0),
        _Segment("pelvis", "pelvis", 2, -0.02, 0.02, 0.065, 0.085, 0.25 * math.pi, 1.0),
    ]
    for name, origin, length, low, high, radius in (
        ("thigh", "hip", body.thigh, 0.25, 0.8, 0.045),
        ("shank", "knee", body.shank, 0.2, 0.8, 0.032),
        ("upper_arm", "shoulder", body.upper_arm, 0.25, 0.8, 0.03),
        ("forearm", "elbow", body.forearm, 0.2, 0.8, 0.024),
    ):
        for side, lateral in (("right_", -1.0), ("left_", 1.0)):
            segments.append(
                _Segment(
                    side + name,
                    side + origin,
                    3,
                    -low * length,
                    -high * length,
                    radius,
                    radius,
                    0.5 * math.pi,
                    lateral,
                )
            )
    return tuple(segments)


_SEGMENTS = _segments()


def _marker_plan(n_markers: int) -> list[tuple[int, int]]:
    """Return (segment index, marker number on it) of the first ``n_markers`` markers.

    Marker ``k`` of a segment with share ``s`` comes at ``(k + 1/2) / s``, ties in the
    order of :data:`SEGMENTS`: the first 32 markers are exactly the shares (2 on the
    head, 4 on the trunk, 2 on the pelvis, 3 on each limb segment) and further ones
    are spread in the same proportions.
    """
    candidates = sorted(
        ((k + 0.5) / segment.share, index, k)
        for index, segment in enumerate(_SEGMENTS)
        for k in range(n_markers)
    )
    return [(index, k) for _, index, k in candidates[:n_markers]]


def _marker_offset(segment: _Segment, k: int, height: float) -> FloatArray:
    """(3,) metres: marker ``k`` of ``segment`` in the segment's frame."""
    along = (0.5 + k * _GOLDEN) % 1.0
    phi = segment.phi0 + 2.0 * math.pi * (1.0 - _GOLDEN) * k  # the golden angle
    z = segment.z_near + along * (segment.z_far - segment.z_near)
    return height * np.array(
        [segment.a * math.cos(phi), segment.lateral * segment.b * math.sin(phi), z]
    )


def lab_points(n_points: int = 47) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Return the names of the points of :func:`simulate_lab` and the segment of each.

    Parameters
    ----------
    n_points : int
        Number of points, 15 to 100: the 15 joint centres of
        :data:`mvfactor.simulate.POINT_NAMES`, then ``n_points - 15`` markers named
        ``"<segment>_<k>"`` (``"head_1"``, ``"right_thigh_2"``...). The first 32
        markers put 2 on the head, 4 on the trunk, 2 on the pelvis and 3 on each of
        the 8 limb segments; more are spread in the same proportions. A smaller set
        is always the beginning of a larger one.

    Returns
    -------
    names : tuple of str, length n_points
        The point names.
    segments : tuple of str, length n_points
        For each marker the key of :data:`SEGMENTS` it is attached to; ``""`` for
        the joint centres (each belongs to the segments that list it).

    Raises
    ------
    InputError
        If ``n_points`` is not an integer from 15 to 100.

    """
    n_points = _count(n_points, "n_points", MIN_POINTS, MAX_POINTS)
    plan = _marker_plan(n_points - len(POINT_NAMES))
    names = POINT_NAMES + tuple(f"{_SEGMENTS[i].name}_{k + 1}" for i, k in plan)
    segments = ("",) * len(POINT_NAMES) + tuple(_SEGMENTS[i].name for i, _ in plan)
    return names, segments


# ------------------------------------------------------------------------- motion


def _smooth_window(s: FloatArray, duration: float, taper: float) -> FloatArray:
    """1 inside ``[taper, duration - taper]``, 0 outside ``[0, duration]``, minimum-jerk ramps."""
    return _minimum_jerk(s / taper) * _minimum_jerk((duration - s) / taper)


def _channels(time: FloatArray) -> dict[str, FloatArray]:
    """Return the joint angles (radians) of the script at ``time`` seconds.

    Keys: ``pelvis_pitch``, ``pelvis_roll``, ``trunk_flex``, ``trunk_side``,
    ``trunk_twist``, ``head_flex``, ``head_yaw``, and with the prefixes ``r_`` and
    ``l_``: ``shoulder_flex``, ``shoulder_abd``, ``elbow``, ``hip_flex``, ``hip_abd``,
    ``knee``. Degrees in the script below.
    """
    zero = np.zeros_like(time)
    c: dict[str, FloatArray] = {
        name: zero.copy()
        for name in (
            "pelvis_pitch",
            "pelvis_roll",
            "trunk_flex",
            "trunk_side",
            "trunk_twist",
            "head_flex",
            "head_yaw",
        )
    }
    for side in ("r_", "l_"):
        c[side + "shoulder_flex"] = zero.copy()
        c[side + "shoulder_abd"] = np.full_like(time, 6.0)
        c[side + "elbow"] = np.full_like(time, 12.0)
        c[side + "hip_flex"] = zero.copy()
        c[side + "hip_abd"] = np.full_like(time, 4.0)
        c[side + "knee"] = np.full_like(time, 2.0)
    local = time % SCRIPT_PERIOD
    start = 0.0
    for name, duration in SCRIPT:
        s = local - start
        inside = (s >= 0.0) & (s <= duration)
        s = np.where(inside, s, 0.0)
        window = np.where(inside, _smooth_window(s, duration, 0.6), 0.0)
        _ACTIVITIES[name](c, s, window)
        start += duration
    return {name: value * _DEG for name, value in c.items()}


def _squats(c: dict[str, FloatArray], s: FloatArray, w: FloatArray) -> None:
    """Two squats of 2.5 s, arms raised forward for balance."""
    depth = w * np.sin(np.pi * s / 2.5) ** 2
    c["pelvis_pitch"] += 20.0 * depth
    c["trunk_flex"] += 15.0 * depth
    c["head_flex"] -= 10.0 * depth
    for side in ("r_", "l_"):
        c[side + "hip_flex"] += 90.0 * depth
        c[side + "knee"] += 100.0 * depth
        c[side + "hip_abd"] += 6.0 * depth
        c[side + "shoulder_flex"] += 80.0 * depth
        c[side + "elbow"] -= 8.0 * depth


def _arm_raises(c: dict[str, FloatArray], s: FloatArray, w: FloatArray) -> None:
    """Right arm sideways and left arm forwards and up, then the other way round."""
    first = w * np.where(s < 2.5, np.sin(np.pi * s / 2.5) ** 2, 0.0)
    second = w * np.where(s >= 2.5, np.sin(np.pi * (s - 2.5) / 2.5) ** 2, 0.0)
    c["r_shoulder_abd"] += 90.0 * first
    c["l_shoulder_flex"] += 140.0 * first
    c["l_shoulder_abd"] += 90.0 * second
    c["r_shoulder_flex"] += 140.0 * second
    for side in ("r_", "l_"):
        c[side + "elbow"] += 25.0 * (first + second)
    c["head_yaw"] += 25.0 * (second - first)
    c["head_flex"] -= 10.0 * (first + second)
    c["trunk_side"] += 5.0 * (second - first)


def _stepping(c: dict[str, FloatArray], s: FloatArray, w: FloatArray) -> None:
    """Marching on the spot, 1.6 s per stride, the arms swinging against the legs.

    Each foot is up for 45 % of the stride (a sin^4 bump: smooth, and zero while
    the foot is down), so both feet are down twice per stride.
    """
    lift = {}
    for side, start in (("r_", 0.0), ("l_", 0.5)):
        cycle = (s / 1.6 - start) % 1.0
        lift[side] = w * np.where(cycle < 0.45, np.sin(np.pi * cycle / 0.45) ** 4, 0.0)
    for side, other in (("r_", "l_"), ("l_", "r_")):
        c[side + "hip_flex"] += 55.0 * lift[side]
        c[side + "knee"] += 75.0 * lift[side]
        c[side + "shoulder_flex"] += 30.0 * (lift[other] - lift[side])
        c[side + "elbow"] += 35.0 * w
    c["pelvis_roll"] += 3.0 * (lift["r_"] - lift["l_"])  # the swing side drops
    c["trunk_side"] -= 2.0 * (lift["r_"] - lift["l_"])


def _bend_and_twist(c: dict[str, FloatArray], s: FloatArray, w: FloatArray) -> None:
    """Bend forward reaching down, then twist and bend sideways left and right."""
    bend = w * np.where(s < 2.5, np.sin(np.pi * s / 2.5) ** 2, 0.0)
    x = np.pi * np.clip(s - 2.5, 0.0, 2.5) / 2.5
    sway = w * np.sin(2.0 * x) * np.sin(x)  # left then right, still at both ends
    c["pelvis_pitch"] += 15.0 * bend
    c["trunk_flex"] += 30.0 * bend
    c["head_flex"] += 10.0 * bend
    for side in ("r_", "l_"):
        c[side + "hip_flex"] += 15.0 * bend  # the thighs stay vertical
        c[side + "knee"] += 10.0 * bend
        c[side + "shoulder_flex"] += 45.0 * bend
    c["trunk_twist"] += 50.0 * sway
    c["trunk_side"] += 20.0 * sway
    c["head_yaw"] += 20.0 * sway
    c["r_shoulder_abd"] += 30.0 * np.abs(sway)
    c["l_shoulder_abd"] += 30.0 * np.abs(sway)


_ACTIVITIES = {
    "squats": _squats,
    "arm raises": _arm_raises,
    "stepping in place": _stepping,
    "bend and twist": _bend_and_twist,
}


def _pose(c: dict[str, FloatArray], heading: FloatArray) -> _Pose:
    """Segment orientations for the joint angles ``c`` (radians) and ``heading`` (rotations)."""
    pelvis = heading @ _rotation_y(c["pelvis_pitch"]) @ _rotation_x(c["pelvis_roll"])
    trunk = (
        pelvis
        @ _rotation_y(c["trunk_flex"])
        @ _rotation_x(c["trunk_side"])
        @ _rotation_z(c["trunk_twist"])
    )
    head = trunk @ _rotation_y(c["head_flex"]) @ _rotation_z(c["head_yaw"])
    upper, fore, thigh, shank = [], [], [], []
    for side, sign in (("r_", -1.0), ("l_", 1.0)):
        arm = trunk @ _rotation_y(-c[side + "shoulder_flex"])
        arm = arm @ _rotation_x(sign * c[side + "shoulder_abd"])
        upper.append(arm)
        fore.append(arm @ _rotation_y(-c[side + "elbow"]))
        leg = pelvis @ _rotation_y(-c[side + "hip_flex"]) @ _rotation_x(sign * c[side + "hip_abd"])
        thigh.append(leg)
        shank.append(leg @ _rotation_y(c[side + "knee"]))
    return _Pose(
        pelvis=pelvis,
        trunk=trunk,
        head=head,
        upper_arm=(upper[0], upper[1]),
        forearm=(fore[0], fore[1]),
        thigh=(thigh[0], thigh[1]),
        shank=(shank[0], shank[1]),
    )


def _orientation(pose: _Pose, name: str) -> FloatArray:
    if name in ("head", "trunk", "pelvis"):
        rotation: FloatArray = getattr(pose, name)
        return rotation
    side, part = name.split("_", 1)
    pair: tuple[FloatArray, FloatArray] = getattr(pose, part)
    return pair[0 if side == "right" else 1]


def lab_motion(
    n_frames: int = 1400, *, fps: float = 60.0, n_points: int = 47, height: float = 1.7
) -> FloatArray:
    """Return the 3-D trajectories of the points of a subject moving in place.

    The script (:data:`SCRIPT`, repeated every :data:`SCRIPT_PERIOD` = 19.5 s):
    two squats (knees to 100 deg, trunk leaning 35 deg, arms forward), arm raises
    (one arm sideways to horizontal while the other goes forwards and up to 140
    deg, elbows a little bent, then swapped), stepping on the spot (hips to 55 deg,
    knees to 75 deg, 1.6 s per stride, each foot up for 45 % of it) and a forward
    bend (45 deg) followed by a twist with a side bend to the left and the right.
    Every activity fades in and out over 0.6 s through the neutral standing pose, so
    all joint angles are smooth. Meanwhile the whole body turns about the vertical,
    one turn every :data:`TURN_PERIOD` seconds. The body is placed so that the lower
    ankle is at its standing height and where it stands in the neutral pose, turned
    with the body (both ankles, averaged, when they are level): a foot on the floor
    stays in place, apart from the slow turn and a few millimetres at touchdown.
    Frame 0 is the neutral pose, its pelvis above the origin.

    Parameters
    ----------
    n_frames : int
        Number of frames, at least 1.
    fps : float
        Sampling rate in Hz; frame ``f`` is at ``f / fps`` seconds.
    n_points : int
        Number of points, 15 to 100 (see :func:`lab_points`).
    height : float
        The subject's stature in metres.

    Returns
    -------
    (n_frames, n_points, 3) array
        Positions in metres in the world frame (Z up, X forward at frame 0). Bones
        have constant lengths and every marker moves rigidly with its segment.

    Raises
    ------
    InputError
        For a bad argument.

    """
    n_frames = _count(n_frames, "n_frames", 1, 10**7)
    fps = _positive(fps, "fps")
    height = _positive(height, "height")
    n_points = _count(n_points, "n_points", MIN_POINTS, MAX_POINTS)
    return _lab_motion(n_frames, fps, n_points, height)


def _lab_motion(
    n_frames: int, fps: float, n_points: int, height: float, start_time: float = 0.0
) -> FloatArray:
    body = _Body.of_height(height)
    time = start_time + np.arange(n_frames, dtype=np.float64) / fps
    heading = _rotation_z(2.0 * np.pi * time / TURN_PERIOD)
    pose = _pose(_channels(time), heading)
    joints = _forward_kinematics(body, np.zeros((n_frames, 3)), pose)
    plan = _marker_plan(n_points - len(POINT_NAMES))
    points = np.empty((n_frames, n_points, 3))
    points[:, : len(POINT_NAMES)] = joints
    for column, (index, k) in enumerate(plan, start=len(POINT_NAMES)):
        segment = _SEGMENTS[index]
        offset = _marker_offset(segment, k, height)
        points[:, column] = joints[:, _INDEX[segment.origin]] + _apply(
            _orientation(pose, segment.name), (offset[0], offset[1], offset[2])
        )
    # Feet on the floor. Each ankle's place is where it is in the neutral standing
    # pose (time 0), turned with the body; the body is moved so that the lower ankle
    # is there (both, averaged, when they are level). The two agree whenever both
    # feet are down, so the weights can switch quickly without a jump.
    sides = [_INDEX["right_ankle"], _INDEX["left_ankle"]]
    neutral = _forward_kinematics(
        body, np.zeros((1, 3)), _pose(_channels(np.zeros(1)), _rotation_z(np.zeros(1)))
    )[0, sides]
    ankles = joints[:, sides]
    home = np.einsum("nij,sj->nsi", heading, neutral)
    z = ankles[..., 2]
    right = 0.5 - 0.5 * np.tanh((z[:, 0] - z[:, 1]) / 0.004)  # weight of the right ankle
    weights = np.stack([right, 1.0 - right], axis=-1)
    shift = np.einsum("ns,nsi->ni", weights, home - ankles)
    # The lower ankle at its standing height: a smooth minimum, within 4 mm.
    soft = 0.005
    lowest = -soft * np.logaddexp(-z[:, 0] / soft, -z[:, 1] / soft)
    shift[:, 2] = body.ankle_height - lowest
    points += shift[:, None, :]
    points[..., :2] -= points[0, _INDEX["pelvis"], :2]
    return points


def _edges(n_points: int) -> tuple[tuple[int, int], ...]:
    """Return the 14 bones, then a link from each marker to the nearer end of its segment."""
    edges = list(SKELETON_EDGES)
    plan = _marker_plan(n_points - len(POINT_NAMES))
    for column, (index, k) in enumerate(plan, start=len(POINT_NAMES)):
        segment = _SEGMENTS[index]
        # Trunk and pelvis markers hang on the pelvis; a limb or head marker on the
        # distal half of its segment on the distal joint, otherwise on the origin.
        distal = segment.name not in ("trunk", "pelvis") and (0.5 + k * _GOLDEN) % 1.0 > 0.5
        joint = SEGMENTS[segment.name][1] if distal else segment.origin
        edges.append((_INDEX[joint], column))
    return tuple(edges)


# ------------------------------------------------------------------------ cameras


def _look_at(position: FloatArray, target: FloatArray, roll: float) -> FloatArray:
    """World-to-camera rotation looking from ``position`` at ``target``, rolled by ``roll``."""
    k = target - position
    k = k / np.linalg.norm(k)
    i = np.cross(k, [0.0, 0.0, 1.0])
    i /= np.linalg.norm(i)
    j = np.cross(k, i)
    c, s = math.cos(roll), math.sin(roll)
    return np.stack([c * i + s * j, -s * i + c * j, k])


def _rotation_vector(rotation: FloatArray) -> FloatArray:
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_matrix(rotation).as_rotvec(), dtype=np.float64)


def _place_cameras(
    rng: np.random.Generator,
    n_views: int,
    target: FloatArray,
    distance: float,
    focal: float,
    focal_spread: float,
    principal_offset: float,
    k1_max: float,
    image_size: tuple[int, int],
    k2_max: float = 0.0,
    tangential_max: float = 0.0,
) -> tuple[CalibratedCamera, ...]:
    """Cameras all around ``target`` (see :func:`simulate_lab`), in order of azimuth."""
    spacing = 2.0 * math.pi / n_views
    azimuth = (
        rng.uniform(0.0, 2.0 * math.pi)
        + spacing * np.arange(n_views)
        + AZIMUTH_JITTER * spacing * rng.uniform(-1.0, 1.0, n_views)
    )
    low, high = CAMERA_HEIGHTS
    # One height per stratum of [low, high], in shuffled order: neighbours differ.
    strata = rng.permutation(n_views)
    heights = low + (high - low) * (strata + rng.uniform(0.0, 1.0, n_views)) / n_views
    distances = distance * (1.0 + DISTANCE_JITTER * rng.uniform(-1.0, 1.0, n_views))
    rolls = MAX_ROLL_DEG * _DEG * rng.uniform(-1.0, 1.0, n_views)
    focals = focal * (1.0 + focal_spread * rng.uniform(-1.0, 1.0, n_views))
    offsets = principal_offset * rng.uniform(-1.0, 1.0, (n_views, 2))
    k1 = k1_max * rng.uniform(-1.0, 1.0, n_views)
    # drawn only when asked, so that the default cameras stay those of earlier versions
    k2 = k2_max * rng.uniform(-1.0, 1.0, n_views) if k2_max else np.zeros(n_views)
    tangential = (
        tangential_max * rng.uniform(-1.0, 1.0, (n_views, 2))
        if tangential_max
        else np.zeros((n_views, 2))
    )
    width, height = image_size
    centre = np.array([(width - 1) / 2.0, (height - 1) / 2.0])
    cameras = []
    for number in range(n_views):
        limit = 0.7 * distances[number]  # at most 44 deg up or down, for short distances
        rise = float(np.clip(heights[number] - target[2], -limit, limit))
        across = math.sqrt(distances[number] ** 2 - rise**2)
        position = target + np.array(
            [across * math.cos(azimuth[number]), across * math.sin(azimuth[number]), rise]
        )
        rotation = _look_at(position, target, float(rolls[number]))
        cx, cy = centre + offsets[number]
        cameras.append(
            CalibratedCamera(
                name=f"cam{number + 1}",
                size=(width, height),
                matrix=np.array(
                    [[focals[number], 0.0, cx], [0.0, focals[number], cy], [0.0, 0.0, 1.0]]
                ),
                distortions=np.array([k1[number], k2[number], *tangential[number]]),
                rotation=_rotation_vector(rotation),
                translation=-rotation @ position,
            )
        )
    return tuple(cameras)


# ------------------------------------------------------------------------- damage


def _occlusions(
    rng: np.random.Generator, shape: tuple[int, int, int], fraction: float, block: int
) -> BoolArray:
    """Remove ``round(fraction * size)`` detections in blocks of ``block`` frames.

    A block is one point in one view over ``block`` consecutive frames, starting
    uniformly in ``[1 - block, n_frames - 1]`` (cut at the ends of the recording, so
    every frame is as likely to be hit); blocks may overlap, and the last one is cut
    to hit the count exactly.
    """
    n_views, n_frames, n_points = shape
    removed = np.zeros(shape, dtype=bool)
    n_remove = round(fraction * removed.size)
    length = min(block, n_frames)
    if length == 1:  # independent dropouts: the same law, without a loop
        removed.flat[rng.choice(removed.size, size=n_remove, replace=False)] = True
        return removed
    batch = n_remove // length + 16
    n_done = 0
    while n_done < n_remove:
        views = rng.integers(n_views, size=batch).tolist()
        points = rng.integers(n_points, size=batch).tolist()
        starts = rng.integers(1 - length, n_frames, size=batch).tolist()
        for view, point, start in zip(views, points, starts, strict=True):
            cells = removed[view, max(start, 0) : start + length, point]  # a view
            free = np.flatnonzero(~cells)[: n_remove - n_done]
            cells[free] = True
            n_done += free.size
            if n_done == n_remove:
                break
    return removed


# --------------------------------------------------------------------- simulation


@dataclass(frozen=True, eq=False)
class LabSimulation:
    """A simulated lab recording with its ground truth.

    Attributes
    ----------
    tracks : Tracks
        The damaged 2-D detections: ``xy`` (n_views, n_frames, n_points, 2) in
        pixels, NaN where missing; ``confidence`` in U(0.7, 1) for clean
        detections, U(0.2, 0.6) for outliers, NaN where missing; views ``"cam1"``
        ... , the point names of :func:`lab_points`, frames ``0 .. n_frames - 1``
        and ``fps``.
    points3d : (n_frames, n_points, 3) array
        The true positions in world metres.
    cameras : tuple of CalibratedCamera
        The true cameras, in the order of the views.
    clean_xy : (n_views, n_frames, n_points, 2) array
        The noise-free projections ``camera.project(points3d)``, all inside the
        images.
    skeleton_edges : tuple of (int, int)
        Rigid links, as pairs of point indices: the 14 bones of
        :data:`mvfactor.simulate.SKELETON_EDGES` first, then one per marker, from a
        joint of its segment to the marker.
    segments : mapping of str to tuple of int
        For each key of :data:`SEGMENTS`, the indices of the points that move
        rigidly with the segment (its joints, then its markers).
    centre : (3,) array
        The world point every camera looks at, metres.
    missing : (n_views, n_frames, n_points) bool array
        True where the detection was removed.
    outlier : (n_views, n_frames, n_points) bool array
        True where the detection was moved by a gross error.

    """

    tracks: Tracks
    points3d: FloatArray
    cameras: tuple[CalibratedCamera, ...]
    clean_xy: FloatArray
    skeleton_edges: tuple[tuple[int, int], ...]
    segments: Mapping[str, tuple[int, ...]]
    centre: FloatArray
    missing: BoolArray
    outlier: BoolArray


def simulate_lab(
    *,
    n_views: int = 6,
    n_points: int = 47,
    n_frames: int = 1400,
    fps: float = 60.0,
    distance: float = 3.5,
    focal: float = 1700.0,
    focal_spread: float = 0.15,
    principal_offset: float = 30.0,
    k1_max: float = 0.05,
    image_size: tuple[int, int] = (1088, 1920),
    noise_px: float = 2.0,
    missing: float = 0.10,
    block_frames: int = 15,
    outliers: float = 0.02,
    outlier_px: tuple[float, float] = (40.0, 200.0),
    height: float = 1.7,
    seed: int = 0,
    camera_seed: int | None = None,
    start_time: float = 0.0,
    k2_max: float = 0.0,
    tangential_max: float = 0.0,
) -> LabSimulation:
    """Simulate a motion-lab recording: a subject moving in place, seen by calibrated cameras.

    The motion is :func:`lab_motion`. The cameras:

    - stand all around the subject, at azimuths evenly spread over the full circle
      from a random start, each jittered by up to 15 % of the spacing, and are
      numbered counter-clockwise seen from above;
    - are at ``distance * (1 + U(-0.1, 0.1))`` from the centre
      ``(0, 0, CENTRE_HEIGHT * height)``, at heights above the floor spread over
      1 to 2.5 m (one per stratum, in random order; at most ``0.7 * distance``
      above or below the centre, for short distances), look exactly at the centre
      and are rolled about their optical axis by U(-1, 1) deg;
    - have square pixels and no skew, the focal length
      ``focal * (1 + U(-focal_spread, focal_spread))`` pixels, the principal point
      at the image centre plus U(-principal_offset, principal_offset) pixels in each
      axis, and the distortion ``(k1, k2, p1, p2)`` (OpenCV's) with k1 U(-k1_max, k1_max),
      k2 U(-k2_max, k2_max) and p1, p2 U(-tangential_max, tangential_max) (0 by default).

    The clean pixels are ``camera.project(points3d)``. Then, independently: Gaussian
    noise of ``noise_px`` on each coordinate; ``round(missing * size)`` detections
    removed in occlusion blocks (see below); ``round(outliers * remaining)`` of the
    remaining detections moved by a gross error, a distance U(outlier_px) in a
    uniformly random direction, reversed if it would leave the image.

    The default image, 1088 x 1920 pixels (portrait, as the phones of Pose2Sim's
    demo), frames a standing subject: from 3.5 m at 1700 pixels the body and its
    raised hands span about half of the height and the spread arms two thirds of the
    width, and every point stays inside every image for any seed, with the 10 %
    distance and 15 % focal jitters, the principal point offsets and the distortion.

    Parameters
    ----------
    n_views : int
        Number of cameras, 2 to 64.
    n_points : int
        Number of points, 15 to 100 (see :func:`lab_points`).
    n_frames : int
        Number of frames, at least 1 (1400 at 60 Hz: 23.3 s, the whole script).
    fps : float
        Frame rate in Hz.
    distance : float
        Nominal distance in metres from the cameras to the centre.
    focal : float
        Nominal focal length in pixels.
    focal_spread : float
        Relative spread of the focal lengths, in [0, 1).
    principal_offset : float
        Largest offset in pixels of the principal point from the image centre, per
        axis, non-negative.
    k1_max : float
        Largest magnitude of the radial distortion k1, in [0, 0.5].
    image_size : (int, int)
        ``(width, height)`` of the images in pixels.
    noise_px : float
        Standard deviation of the pixel noise, non-negative.
    missing : float
        Fraction in [0, 1) of the detections removed.
    block_frames : int
        Length in frames of an occlusion block, at least 1 (1: independently at
        random). A block is one point in one view over consecutive frames; blocks
        start uniformly (those near the ends of the recording are cut), may overlap,
        and the last is cut to remove exactly ``round(missing * size)`` detections.
    outliers : float
        Fraction in [0, 1) of the remaining detections made gross errors.
    outlier_px : (float, float)
        Smallest and largest distance of a gross error in pixels,
        ``0 <= low <= high``.
    height : float
        The subject's stature in metres.
    seed : int
        Non-negative seed: same arguments, bit-identical result.
    camera_seed : int, optional
        Seed of the cameras alone (default ``seed``): several trials of the same lab
        (same cameras, other noise, gaps and outliers) share it and differ in ``seed``.
    start_time : float
        Seconds into the motion script at which the recording starts, non-negative
        (trials of different motions: 0 starts with the squats, 5 with the arm raises;
        the body has turned by ``start_time / TURN_PERIOD`` of a turn). The first frame's
        pelvis is above the origin whatever the start.
    k2_max : float
        Largest magnitude of the radial distortion k2, in [0, 0.5]; default 0.
    tangential_max : float
        Largest magnitude of the tangential distortion p1, p2, in [0, 0.05]; default 0.

    Returns
    -------
    LabSimulation
        The damaged tracks, the truth (points, cameras, clean pixels) and the masks.

    Raises
    ------
    InputError
        For a bad argument, or when the subject would leave the image of a camera
        (too near, too long a focal length or too small an image).

    """
    n_views = _count(n_views, "n_views", 2, MAX_VIEWS)
    n_points = _count(n_points, "n_points", MIN_POINTS, MAX_POINTS)
    n_frames = _count(n_frames, "n_frames", 1, 10**7)
    fps = _positive(fps, "fps")
    distance = _positive(distance, "distance")
    focal = _positive(focal, "focal")
    focal_spread = _fraction(focal_spread, "focal_spread")
    principal_offset = _non_negative(principal_offset, "principal_offset")
    k1_max = _non_negative(k1_max, "k1_max")
    if k1_max > 0.5:
        raise InputError(f"Expected `k1_max` to be at most 0.5, got {k1_max}.")
    k2_max = _non_negative(k2_max, "k2_max")
    if k2_max > 0.5:
        raise InputError(f"Expected `k2_max` to be at most 0.5, got {k2_max}.")
    tangential_max = _non_negative(tangential_max, "tangential_max")
    if tangential_max > 0.05:
        raise InputError(f"Expected `tangential_max` to be at most 0.05, got {tangential_max}.")
    width, image_height = _image_size(image_size)
    noise_px = _non_negative(noise_px, "noise_px")
    missing = _fraction(missing, "missing")
    block_frames = _count(block_frames, "block_frames", 1, 10**7)
    outliers = _fraction(outliers, "outliers")
    low, high = _outlier_px(outlier_px)
    height = _positive(height, "height")
    seed = _seed(seed)
    camera_seed = seed if camera_seed is None else _seed(camera_seed)
    start_time = _non_negative(start_time, "start_time")

    names, point_segments = lab_points(n_points)
    points3d = _lab_motion(n_frames, fps, n_points, height, start_time)
    centre = np.array([0.0, 0.0, CENTRE_HEIGHT * height])
    _, noise_rng, missing_rng, outlier_rng, confidence_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(5)
    )
    camera_rng = np.random.default_rng(np.random.SeedSequence(camera_seed).spawn(5)[0])
    cameras = _place_cameras(
        camera_rng,
        n_views,
        centre,
        distance,
        focal,
        focal_spread,
        principal_offset,
        k1_max,
        (width, image_height),
        k2_max,
        tangential_max,
    )
    clean_xy = np.stack([camera.project(points3d) for camera in cameras])
    for camera, xy in zip(cameras, clean_xy, strict=True):
        inside = (xy >= 0.0) & (xy < np.array([width, image_height]))  # False for NaN
        if not inside.all():
            raise InputError(
                f"Expected the subject to stay inside the image of every camera, but it "
                f"leaves that of {camera.name}; increase `distance`, reduce `focal` or "
                "enlarge `image_size`."
            )

    shape = clean_xy.shape[:3]
    xy = clean_xy + noise_px * noise_rng.standard_normal(clean_xy.shape)
    removed = _occlusions(missing_rng, shape, missing, block_frames)
    remaining = np.flatnonzero(~removed)
    n_outliers = round(outliers * remaining.size)
    chosen = np.sort(outlier_rng.choice(remaining, size=n_outliers, replace=False))
    outlier = np.zeros(shape, dtype=bool)
    outlier.flat[chosen] = True
    size = outlier_rng.uniform(low, high, n_outliers)
    angle = outlier_rng.uniform(0.0, 2.0 * np.pi, n_outliers)
    step = size[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    flat = xy.reshape(-1, 2)  # a view of xy
    start = flat[chosen]
    limit = np.array([width, image_height])
    leaves = ((start + step < 0.0) | (start + step >= limit)).any(axis=1)
    step[leaves] *= -1.0
    flat[chosen] = start + step
    confidence = np.where(
        outlier,
        confidence_rng.uniform(*OUTLIER_CONFIDENCE, size=shape),
        confidence_rng.uniform(*INLIER_CONFIDENCE, size=shape),
    )
    xy[removed] = np.nan
    confidence[removed] = np.nan

    tracks = Tracks(
        xy=xy,
        confidence=confidence,
        views=tuple(camera.name for camera in cameras),
        points=names,
        frames=np.arange(n_frames, dtype=np.int64),
        fps=fps,
    )
    segments = {
        name: tuple(_INDEX[joint] for joint in joints)
        + tuple(i for i, segment in enumerate(point_segments) if segment == name)
        for name, joints in SEGMENTS.items()
    }
    return LabSimulation(
        tracks=tracks,
        points3d=points3d,
        cameras=cameras,
        clean_xy=clean_xy,
        skeleton_edges=_edges(n_points),
        segments=segments,
        centre=centre,
        missing=removed,
        outlier=outlier,
    )


# ------------------------------------------------------------------------- people

#: Statures (metres) of the simulated people, in order: distinct enough (4 % apart or
#: more) for their segment lengths to tell them apart.
PEOPLE_HEIGHTS = (1.62, 1.78, 1.70, 1.88, 1.55)

#: Radius (metres) of a body as an occluder: a keypoint is hidden behind another
#: person when its image is within this radius (seen at the occluder's depth) of the
#: image of one of the occluder's bones.
BODY_RADIUS = 0.12


@dataclass(frozen=True, eq=False)
class PeopleSimulation:
    """A simulated recording of several people walking through each other's sight lines.

    Attributes
    ----------
    detections : Detections
        What per-camera detectors give: ``xy`` (n_views, n_frames, n_people, n_points,
        2) pixels, the slots of each frame in a random order, NaN where a keypoint is
        not detected (hidden by another person, outside the image, missing) and in
        empty slots; confidences as :func:`simulate_lab`'s; ``identity`` -1 or each
        camera's own 2-D tracks (see :func:`simulate_people`).
    points3d : (n_people, n_frames, n_points, 3) array
        The true positions, world metres (Z up), NaN while a person is away.
    cameras : tuple of CalibratedCamera
        The true cameras, in the order of the views.
    slot_person : (n_views, n_frames, n_people) int array
        The truth of the slots: which person (0-based, the index of ``points3d``) each
        slot holds, -1 for an empty slot.
    present : (n_people, n_frames) bool array
        True while the person is in the scene.
    hidden : (n_views, n_people, n_frames, n_points) bool array
        True where the keypoint is hidden behind another person in that camera.
    heights : (n_people,) array
        The statures, metres.
    """

    detections: Detections
    points3d: FloatArray
    cameras: tuple[CalibratedCamera, ...]
    slot_person: NDArray[np.int64]
    present: BoolArray
    hidden: BoolArray
    heights: FloatArray

    def person_slots(self, person: int) -> NDArray[np.int64]:
        """(n_views, n_frames): the slot holding ``person`` (0-based), -1 where none."""
        hit = self.slot_person == person
        return np.where(hit.any(axis=-1), hit.argmax(axis=-1), -1).astype(np.int64)

    def person_tracks(self, person: int) -> Tracks:
        """Return the true detections of one person (0-based), as ordinary tracks."""
        return self.detections.slot_tracks(self.person_slots(person))


def _walk_paths(
    n_people: int, n_frames: int, fps: float, amplitude: float, rng: np.random.Generator
) -> FloatArray:
    """(n_people, n_frames, 2) floor positions: back and forth along lines that cross.

    Person p walks along the direction ``pi p / n_people`` (plus a little jitter),
    through a point within 0.3 m of the centre, ``amplitude`` metres either way, one
    return trip every 8-12 s, each from their own phase.
    """
    time = np.arange(n_frames) / fps
    paths = np.empty((n_people, n_frames, 2))
    for p in range(n_people):
        angle = math.pi * p / n_people + rng.uniform(-0.15, 0.15)
        direction = np.array([math.cos(angle), math.sin(angle)])
        across = np.array([-direction[1], direction[0]])
        offset = rng.uniform(-0.3, 0.3)
        period = rng.uniform(8.0, 12.0)
        phase = rng.uniform(0.0, 2.0 * math.pi)
        along = amplitude * np.sin(2.0 * math.pi * time / period + phase)
        paths[p] = along[:, None] * direction + offset * across
    return paths


def _hidden_by_others(
    pixels: FloatArray, depth: FloatArray, focal: float, present: BoolArray
) -> BoolArray:
    """(n_people, n_frames, n_points) bool: hidden behind another person in one camera.

    ``pixels`` (n_people, n_frames, n_points, 2), ``depth`` (n_people, n_frames,
    n_points) metres along the viewing direction. A keypoint is hidden when the image of
    a bone of a nearer person (pelvis nearer by 0.1 m or more) passes within
    :data:`BODY_RADIUS` of it, at that person's depth.
    """
    n_people = pixels.shape[0]
    edges = np.array(SKELETON_EDGES)
    hidden = np.zeros(pixels.shape[:3], dtype=bool)
    pelvis = _INDEX["pelvis"]
    for q in range(n_people):
        a = pixels[q][:, edges[:, 0]]  # (T, E, 2)
        b = pixels[q][:, edges[:, 1]]
        ab = b - a
        length2 = np.maximum(np.einsum("tec,tec->te", ab, ab), 1e-12)
        radius = focal * BODY_RADIUS / depth[q, :, pelvis]  # (T,)
        for p in range(n_people):
            if p == q:
                continue
            x = pixels[p]  # (T, K, 2)
            ax = x[:, :, None, :] - a[:, None]  # (T, K, E, 2)
            s = np.clip(np.einsum("tkec,tec->tke", ax, ab) / length2[:, None], 0.0, 1.0)
            gap = ax - s[..., None] * ab[:, None]
            distance = np.sqrt(np.einsum("tkec,tkec->tke", gap, gap).min(axis=-1))
            behind = depth[p] > depth[q, :, pelvis][:, None] + 0.1
            hit = (distance < radius[:, None]) & behind & present[q][:, None]
            hidden[p] |= hit
    return hidden


def simulate_people(
    n_people: int = 3,
    *,
    n_views: int = 4,
    n_points: int = 15,
    n_frames: int = 600,
    fps: float = 30.0,
    distance: float = 8.0,
    focal: float = 1400.0,
    image_size: tuple[int, int] = (1920, 1088),
    amplitude: float = 1.5,
    k1_max: float = 0.02,
    noise_px: float = 1.0,
    missing: float = 0.05,
    block_frames: int = 10,
    outliers: float = 0.01,
    outlier_px: tuple[float, float] = (40.0, 200.0),
    identities: str = "tracks",
    switches: int = 1,
    away: tuple[tuple[int, int, int], ...] = (),
    seed: int = 0,
) -> PeopleSimulation:
    """Simulate several people walking through each other's lines of sight in the lab.

    Each person (statures :data:`PEOPLE_HEIGHTS`, in order) performs the in-place script
    of :func:`lab_motion` (person p starting ``4 p`` seconds into it, so they do
    different things) while walking back and forth along a straight line through the
    middle of the room, ``amplitude`` metres either way; the lines cross near the centre
    at angles spread over half a turn, so the people pass in front of each other in
    every camera. The cameras are :func:`simulate_lab`'s, placed all around at about
    ``distance`` from the centre.

    The damage, in order: a keypoint is **hidden** when another, nearer person's body
    covers it in that camera (:data:`BODY_RADIUS` around the image of each bone);
    keypoints outside an image are not detected; then Gaussian noise of ``noise_px``,
    ``missing`` of the detections removed in blocks of ``block_frames`` frames, and
    ``outliers`` moved by U(``outlier_px``) pixels (confidence U(0.2, 0.6) instead of
    U(0.7, 1)). A person with no keypoint left in a camera and frame has no detection
    there. The detections of each frame fill its slots in a random order.

    Parameters
    ----------
    n_people : int
        1 to 5.
    n_views, n_points, n_frames, fps, focal, k1_max, noise_px, missing, block_frames, \
outliers, outlier_px
        As :func:`simulate_lab` (``n_points`` 15 to 100).
    distance : float
        Nominal distance of the cameras from the centre, metres.
    image_size : (int, int)
        ``(width, height)`` pixels (landscape by default: people walk sideways).
    amplitude : float
        How far each person walks either way from the middle of their line, metres.
    identities : {"tracks", "none"}
        ``"tracks"``: ``identity`` holds realistic 2-D tracks of each camera: a new track
        number whenever a person comes back into that camera after a frame without a
        detection, and ``switches`` identity switches per camera (from a random frame on,
        two people present exchange their track numbers). ``"none"``: -1 everywhere.
    switches : int
        Identity switches per camera with ``identities="tracks"``.
    away : tuple of (person, first, stop)
        Person (0-based) absent from the scene in frames ``first .. stop - 1`` (seen by
        no camera): leaving and coming back.
    seed : int
        Non-negative seed: same arguments, the same result.

    Returns
    -------
    PeopleSimulation
        The detections and the truth (3-D per person, which slot is whom).

    Raises
    ------
    InputError
        For a bad argument.
    """
    n_people = _count(n_people, "n_people", 1, len(PEOPLE_HEIGHTS))
    n_views = _count(n_views, "n_views", 2, MAX_VIEWS)
    n_points = _count(n_points, "n_points", MIN_POINTS, MAX_POINTS)
    n_frames = _count(n_frames, "n_frames", 1, 10**7)
    fps = _positive(fps, "fps")
    distance = _positive(distance, "distance")
    focal = _positive(focal, "focal")
    width, image_height = _image_size(image_size)
    amplitude = _non_negative(amplitude, "amplitude")
    k1_max = _non_negative(k1_max, "k1_max")
    noise_px = _non_negative(noise_px, "noise_px")
    missing = _fraction(missing, "missing")
    block_frames = _count(block_frames, "block_frames", 1, 10**7)
    outliers = _fraction(outliers, "outliers")
    low, high = _outlier_px(outlier_px)
    if identities not in ("tracks", "none"):
        raise InputError(f"Expected `identities` 'tracks' or 'none', got {identities!r}.")
    switches = _count(switches, "switches", 0, 10**6)
    seed = _seed(seed)
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(7)]
    camera_rng, path_rng, noise_rng, missing_rng, outlier_rng, confidence_rng, slot_rng = rngs

    present = np.ones((n_people, n_frames), dtype=bool)
    for entry in away:
        try:
            person, first, stop = (int(v) for v in entry)
        except (TypeError, ValueError):
            raise InputError(
                f"Expected each of `away` to be (person, first, stop), got {entry!r}."
            ) from None
        if not 0 <= person < n_people or not 0 <= first <= stop <= n_frames:
            raise InputError(
                f"Expected `away` entries with a person in 0..{n_people - 1} and frames "
                f"within 0..{n_frames}, got {entry!r}."
            )
        present[person, first:stop] = False

    heights = np.array(PEOPLE_HEIGHTS[:n_people])
    paths = _walk_paths(n_people, n_frames, fps, amplitude, path_rng)
    points3d = np.empty((n_people, n_frames, n_points, 3))
    for p in range(n_people):
        points3d[p] = _lab_motion(n_frames, fps, n_points, float(heights[p]), 4.0 * p)
        points3d[p, ..., :2] += paths[p][:, None, :]
    centre = np.array([0.0, 0.0, CENTRE_HEIGHT * float(heights.mean())])
    cameras = _place_cameras(
        camera_rng, n_views, centre, distance, focal, 0.15, 30.0, k1_max, (width, image_height)
    )
    names, _ = lab_points(n_points)

    # (V, P, T, K, 2) clean pixels, their depths, what each camera can see
    clean = np.stack([camera.project(points3d) for camera in cameras])
    depth = np.stack(
        [points3d @ camera.rotation_matrix[2] + camera.translation[2] for camera in cameras]
    )
    hidden = np.stack(
        [
            _hidden_by_others(clean[v], depth[v], float(camera.matrix[0, 0]), present)
            for v, camera in enumerate(cameras)
        ]
    )
    inside = (
        (clean >= 0.0).all(axis=-1)
        & (clean < np.array([width, image_height])).all(axis=-1)
        & (depth > 0.1)
    )
    seen = inside & ~hidden & present[None, :, :, None]

    # the usual damage, on (V, T, P * K)
    layout = (n_views, n_frames, n_people * n_points)
    xy = clean + noise_px * noise_rng.standard_normal(clean.shape)
    flat_xy = np.moveaxis(xy, 1, 2).reshape(*layout, 2)
    removed = _occlusions(missing_rng, layout, missing, block_frames)
    flat_seen = np.moveaxis(seen, 1, 2).reshape(layout) & ~removed
    candidates = np.flatnonzero(flat_seen)
    n_outliers = round(outliers * candidates.size)
    chosen = outlier_rng.choice(candidates, size=n_outliers, replace=False)
    outlier = np.zeros(layout, dtype=bool)
    outlier.flat[chosen] = True
    size = outlier_rng.uniform(low, high, n_outliers)
    angle = outlier_rng.uniform(0.0, 2.0 * np.pi, n_outliers)
    moved = flat_xy.reshape(-1, 2)
    moved[chosen] += size[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    confidence = np.where(
        outlier,
        confidence_rng.uniform(*OUTLIER_CONFIDENCE, size=layout),
        confidence_rng.uniform(*INLIER_CONFIDENCE, size=layout),
    )
    flat_xy[~flat_seen] = np.nan
    confidence[~flat_seen] = np.nan
    by_person_xy = flat_xy.reshape(n_views, n_frames, n_people, n_points, 2)
    by_person_conf = confidence.reshape(n_views, n_frames, n_people, n_points)
    detected = np.asarray(
        flat_seen.reshape(n_views, n_frames, n_people, n_points).any(axis=-1), dtype=bool
    )

    # each camera's 2-D tracks: a new number after every frame without a detection
    track = np.full((n_views, n_frames, n_people), -1, dtype=np.int64)
    if identities == "tracks":
        for v in range(n_views):
            counter = 0
            for p in range(n_people):
                starts = detected[v, :, p] & ~np.concatenate([[False], detected[v, :-1, p]])
                numbers = counter + np.cumsum(starts) - 1
                counter += int(starts.sum())
                track[v, :, p] = np.where(detected[v, :, p], numbers, -1)
            for _ in range(switches if n_people > 1 else 0):
                frame = int(slot_rng.integers(n_frames // 4, max(n_frames // 4 + 1, n_frames)))
                a, b = slot_rng.choice(n_people, size=2, replace=False)
                tail = track[v, frame:, a].copy()
                track[v, frame:, a] = track[v, frame:, b]
                track[v, frame:, b] = tail

    # shuffle the detections of every camera and frame into the slots
    out_xy = np.full((n_views, n_frames, n_people, n_points, 2), np.nan)
    out_conf = np.full((n_views, n_frames, n_people, n_points), np.nan)
    out_identity = np.full((n_views, n_frames, n_people), -1, dtype=np.int64)
    slot_person = np.full((n_views, n_frames, n_people), -1, dtype=np.int64)
    order = np.argsort(slot_rng.random((n_views, n_frames, n_people)), axis=-1)
    for v in range(n_views):
        for t in range(n_frames):
            people = order[v, t][detected[v, t, order[v, t]]]
            count = people.size
            out_xy[v, t, :count] = by_person_xy[v, t, people]
            out_conf[v, t, :count] = by_person_conf[v, t, people]
            out_identity[v, t, :count] = track[v, t, people]
            slot_person[v, t, :count] = people
    truth = points3d.copy()
    truth[~present] = np.nan
    detections = Detections(
        out_xy,
        out_conf,
        out_identity,
        views=tuple(camera.name for camera in cameras),
        points=names,
        fps=fps,
    )
    return PeopleSimulation(
        detections=detections,
        points3d=truth,
        cameras=cameras,
        slot_person=slot_person,
        present=present,
        hidden=hidden,
        heights=heights,
    )


# --------------------------------------------------------------------------- ring

#: Default margin of :func:`hidden_by_own_body`, degrees: a keypoint on a round limb is
#: still seen a little past the silhouette of its side.
SIDE_MARGIN_DEG = 10.0

_NAME_TOKENS = re.compile(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+")
_SIDE_WORDS = {"l": 1, "left": 1, "r": -1, "right": -1}


def _name_parts(name: str) -> tuple[int, list[str]]:
    """Split a point name into its side (+1 left, -1 right, 0 none) and its other words.

    Words are separated by anything not a letter or digit and by camel case:
    ``"RBigToe"`` -> right, ``["big", "toe"]``; ``"left_hip"`` -> left, ``["hip"]``;
    ``"l_knee"``, ``"hip_L"``, ``"LeftShoulder"`` and ``"leftear"`` have a side too.
    """
    side, words = 0, []
    for token in _NAME_TOKENS.findall(name):
        word = token.lower()
        found = _SIDE_WORDS.get(word, 0)
        if not found and token.islower():  # "leftear", "rightpaw"
            for prefix in ("left", "right"):
                if word.startswith(prefix) and len(word) > len(prefix):
                    found, word = _SIDE_WORDS[prefix], word[len(prefix) :]
        if found:
            if side and found != side:
                raise InputError(
                    f"Expected each point name to name at most one side, got {name!r}."
                )
            side = found
            if word in _SIDE_WORDS:
                continue
        words.append(word)
    return side, words


def body_sides(point_names: tuple[str, ...] | list[str]) -> tuple[int, ...]:
    """Return the side of the body each point name is on: +1 left, -1 right, 0 midline.

    A name is on a side when one of its words (split at separators and camel case) is
    ``L``/``left`` or ``R``/``right`` (any case), or when a lowercase word starts with
    ``left``/``right``: the simulator's ``"left_wrist"`` and ``"right_thigh_2"``,
    OpenPose's and Pose2Sim's ``"LHip"``, ``"RBigToe"``, and ``"l_knee"``, ``"hip_R"``,
    ``"LeftShoulder"``, ``"leftear"``. Every other name is on the midline (``"Nose"``,
    ``"Neck"``, ``"head"``, ``"pelvis"``, ``"trunk_3"``): the rule reads names only, so
    a midline name of a point that is not on the front of the body (a marker on the
    back) is still taken as facing forward.

    Raises
    ------
    InputError
        If a name names both sides (``"left_right"``).
    """
    return tuple(_name_parts(str(name))[0] for name in point_names)


def _lateral_axis(points3d: FloatArray, names: tuple[str, ...], up: FloatArray) -> FloatArray:
    """(n_frames, 3) unit vectors from the body's right to its left, horizontal; NaN if unknown.

    The mean over the hips and the shoulders, where both sides are finite, of left minus
    right, with its component along ``up`` removed.
    """
    parts = [_name_parts(name) for name in names]
    pairs = []
    for joint in ("hip", "shoulder"):
        left = [i for i, (side, words) in enumerate(parts) if side == 1 and words == [joint]]
        right = [i for i, (side, words) in enumerate(parts) if side == -1 and words == [joint]]
        if left and right:
            pairs.append(points3d[:, left].mean(axis=1) - points3d[:, right].mean(axis=1))
    if not pairs:
        raise InputError(
            "Expected a left and a right hip or shoulder among `point_names` (e.g. "
            f"'LHip' and 'RHip', 'left_shoulder' and 'right_shoulder'), got {list(names)}."
        )
    differences = np.stack(pairs)  # (pairs, n_frames, 3)
    finite = np.isfinite(differences).all(axis=-1)
    total = np.where(finite[..., None], differences, 0.0).sum(axis=0)
    count = finite.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        lateral = total / np.where(count > 0, count, np.nan)[:, None]
    lateral = lateral - (lateral @ up)[:, None] * up
    norm = np.linalg.norm(lateral, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 1e-9, lateral / norm, np.nan)


def hidden_by_own_body(
    points3d: ArrayLike,
    point_names: tuple[str, ...] | list[str],
    camera_centres: ArrayLike,
    margin_deg: float = SIDE_MARGIN_DEG,
    *,
    up: tuple[float, float, float] = (0.0, 0.0, 1.0),
) -> BoolArray:
    """Return which keypoints each camera cannot see because the body's own side is in the way.

    The rule, per frame:

    - the body's **lateral axis** ``l`` is the horizontal (perpendicular to ``up``) unit
      vector from its right to its left: the mean of left minus right over its hips and
      its shoulders (those whose both sides are finite; names by :func:`body_sides`,
      with ``hip`` or ``shoulder`` as their only other word: ``"LHip"``/``"RHip"``,
      ``"left_shoulder"``/``"right_shoulder"``);
    - its **forward axis** is ``f = l x up`` (right-handed: with Z up and the subject's
      left along +Y, forward is +X, the convention of :mod:`mvfactor.simulate`);
    - each keypoint's **outward normal** is ``+l`` for a point on the left side,
      ``-l`` on the right side and ``+f`` on the midline (nose, neck, head, pelvis...),
      by its name (:func:`body_sides`);
    - a camera **sees** a keypoint when the angle between that normal and the
      direction from the keypoint to the camera centre is below ``90 + margin_deg``
      degrees; otherwise the keypoint is hidden.

    With ``margin_deg = 0`` a camera sees a point of a side when it stands on that side
    of the plane through the point perpendicular to the normal; a positive margin lets
    it see a little around the body (limbs are round), a negative one asks for a
    more frontal view. A ring of ``n`` cameras then sees a lateral keypoint from about
    ``n (180 + 2 margin) / 360`` cameras (3 to 4 of 6 with the default margin) and
    almost no keypoint from all of them. The rule knows nothing of other occluders:
    an arm in front of the trunk, a hand behind the back, the other leg.

    Parameters
    ----------
    points3d : (n_frames, n_points, 3) array_like
        Keypoints in metres, in any world frame whose ``up`` is given; NaN where absent.
    point_names : sequence of str, length n_points
        Their names: the side of each and the hips and shoulders come from them.
    camera_centres : (n_views, 3) array_like
        Camera centres in the same frame (``SimulatedCamera.position``).
    margin_deg : float
        Degrees beyond 90 at which a point is still seen, between -90 and 90.
    up : (3,) sequence of float
        The vertical of the world frame (normalised here); Z up by default.

    Returns
    -------
    (n_views, n_frames, n_points) bool array
        True where the keypoint is hidden from the camera. A keypoint that is NaN is
        hidden; in a frame where no hip or shoulder pair is finite (or the pair is
        vertical) the lateral axis is unknown and only the NaN keypoints are hidden.

    Raises
    ------
    InputError
        For arrays of the wrong shape, a margin out of range, names that do not match
        the points or that hold no left and right hip or shoulder.
    """
    points = np.asarray(points3d, dtype=np.float64)
    if points.ndim != 3 or points.shape[-1] != 3:
        raise InputError(
            f"Expected `points3d` to have shape (n_frames, n_points, 3), got {points.shape}."
        )
    names = tuple(str(name) for name in point_names)
    if len(names) != points.shape[1]:
        raise InputError(
            f"Expected one name per point in `point_names` ({points.shape[1]}), got {len(names)}."
        )
    centres = np.asarray(camera_centres, dtype=np.float64)
    if centres.ndim != 2 or centres.shape[-1] != 3 or not np.isfinite(centres).all():
        raise InputError(
            f"Expected `camera_centres` to be finite with shape (n_views, 3), got {centres.shape}."
        )
    margin = _finite(margin_deg, "margin_deg")
    if not -90.0 < margin < 90.0:
        raise InputError(f"Expected `margin_deg` to lie between -90 and 90, got {margin}.")
    vertical = np.asarray(up, dtype=np.float64)
    if vertical.shape != (3,) or not np.isfinite(vertical).all() or not vertical.any():
        raise InputError(f"Expected `up` to be a finite non-zero 3-vector, got {up!r}.")
    vertical = vertical / np.linalg.norm(vertical)

    sides = np.array(body_sides(names), dtype=np.float64)  # (K,)
    lateral = _lateral_axis(points, names, vertical)  # (T, 3)
    forward = np.cross(lateral, vertical)
    normals = np.where(
        (sides == 0)[None, :, None],
        forward[:, None, :],
        sides[None, :, None] * lateral[:, None, :],
    )  # (T, K, 3)
    towards = centres[:, None, None, :] - points[None]  # (V, T, K, 3)
    with np.errstate(invalid="ignore", divide="ignore"):
        cosine = np.einsum("vtki,tki->vtk", towards, normals) / np.linalg.norm(towards, axis=-1)
    unknown = np.asarray(~np.isfinite(lateral).all(axis=-1), dtype=np.bool_)  # (T,)
    absent = np.asarray(~np.isfinite(points).all(axis=-1), dtype=np.bool_)  # (T, K)
    seen = (cosine > -math.sin(margin * _DEG)) | unknown[None, :, None]
    return np.asarray(~seen | absent[None], dtype=np.bool_)


def ring_cameras(
    n_views: int,
    points3d: ArrayLike,
    model: str = "weak-perspective",
    *,
    radius: float | None = None,
    radius_jitter: float = 0.05,
    elevation_deg: float = 10.0,
    height_jitter: float = 0.1,
    azimuth_jitter_deg: float = 5.0,
    start_azimuth_deg: float = 0.0,
    image_size: tuple[int, int] = (1920, 1080),
    seed: int = 0,
) -> tuple[SimulatedCamera, ...]:
    """Place cameras evenly in a ring around a subject, all aimed at its centre.

    The rule, before a small seeded jitter:

    - the centre ``c`` is the centroid of the finite points of ``points3d`` over all
      frames; every camera looks at it, level (image x horizontal, no roll);
    - camera ``v`` (0-based) stands at the azimuth ``start_azimuth_deg + 360 v /
      n_views`` degrees (seen from above, counter-clockwise from +X about ``c``: 0 in
      front of a subject facing +X, 90 on its left), jittered by
      U(-``azimuth_jitter_deg``, ``azimuth_jitter_deg``);
    - at ``radius * (1 + U(-radius_jitter, radius_jitter))`` from ``c`` (default
      radius ``max(3 m, 3 r)``, ``r`` the largest distance of a point from ``c``, as
      :func:`mvfactor.simulate.place_cameras`), ``elevation_deg`` above ``c`` as seen from
      it, the height then jittered by U(-``height_jitter``, ``height_jitter``) metres
      (and kept within 0.7 of the distance above or below ``c``);
    - the cameras are identical (:func:`mvfactor.simulate.place_cameras`' rule): the
      largest common focal length at which the perspective and the weak-perspective
      images of every point in every camera keep a margin of
      :data:`mvfactor.simulate.IMAGE_MARGIN` of the half-width and half-height, so
      the subject (or the whole walkway, for a walk) fills most of the limiting image
      dimension of the nearest camera. The orthographic scale is the largest common
      one with the same margin. The geometry does not depend on ``model``.

    Parameters
    ----------
    n_views : int
        Number of cameras, 3 to 64 (4 to 8 is the usual ring).
    points3d : (..., 3) array_like
        World points in metres (Z up) every camera must hold in its image, e.g. the
        ``(n_frames, n_points, 3)`` motion; NaN entries are ignored.
    model : {"orthographic", "weak-perspective", "perspective"}
        The projection model of every camera.
    radius : float, optional
        Nominal distance of the cameras from the centre, metres.
    radius_jitter : float
        Relative jitter of the distances, in [0, 0.5): the weak-perspective scales
        differ by as much.
    elevation_deg : float
        Nominal angle of the cameras above the centre, seen from it, -45 to 45 degrees.
    height_jitter : float
        Largest change of each camera's height, metres, non-negative.
    azimuth_jitter_deg : float
        Largest change of each azimuth, degrees, non-negative and less than half the
        spacing ``180 / n_views`` (so the cameras keep their order).
    start_azimuth_deg : float
        Nominal azimuth of the first camera, degrees.
    image_size : (int, int)
        ``(width, height)`` of the images in pixels.
    seed : int
        Seed of the jitter (one stream): same arguments, the same cameras.

    Returns
    -------
    tuple of SimulatedCamera, length n_views
        Named ``"cam1"``, ``"cam2"``, ... in order of increasing nominal azimuth.

    Raises
    ------
    InputError
        For a bad argument, or ``points3d`` without a finite point or all at one place.
    """
    n_views = _count(n_views, "n_views", 3, MAX_VIEWS)
    _model(model)
    width, image_height = _image_size(image_size)
    seed = _seed(seed)
    world = np.asarray(points3d, dtype=np.float64)
    if world.ndim < 1 or world.shape[-1] != 3:
        raise InputError(f"Expected `points3d` to have shape (..., 3), got {world.shape}.")
    world = world.reshape(-1, 3)
    world = world[np.isfinite(world).all(axis=1)]
    if world.size == 0:
        raise InputError("Expected `points3d` to hold at least one finite point.")
    target = world.mean(axis=0)
    spread = float(np.linalg.norm(world - target, axis=1).max())
    if spread == 0.0:
        raise InputError("Expected `points3d` to be spread out, got all points at one place.")
    radius = max(3.0, 3.0 * spread) if radius is None else _positive(radius, "radius")
    radius_jitter = _fraction(radius_jitter, "radius_jitter")
    if radius_jitter >= 0.5:
        raise InputError(f"Expected `radius_jitter` to lie in [0, 0.5), got {radius_jitter}.")
    elevation = _finite(elevation_deg, "elevation_deg")
    if not -45.0 <= elevation <= 45.0:
        raise InputError(f"Expected `elevation_deg` to lie in [-45, 45], got {elevation}.")
    height_jitter = _non_negative(height_jitter, "height_jitter")
    azimuth_jitter = _non_negative(azimuth_jitter_deg, "azimuth_jitter_deg")
    if azimuth_jitter >= 180.0 / n_views:
        raise InputError(
            f"Expected `azimuth_jitter_deg` below half the spacing of {n_views} cameras "
            f"({180.0 / n_views:g} deg), got {azimuth_jitter}."
        )
    start = _finite(start_azimuth_deg, "start_azimuth_deg")

    jitter = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n_views, 3))
    azimuth = (start + 360.0 * np.arange(n_views) / n_views + azimuth_jitter * jitter[:, 0]) * _DEG
    distances = radius * (1.0 + radius_jitter * jitter[:, 1])
    rise = distances * math.sin(elevation * _DEG) + height_jitter * jitter[:, 2]
    rise = np.clip(rise, -0.7 * distances, 0.7 * distances)
    across = np.sqrt(distances**2 - rise**2)
    positions = target + np.stack(
        [across * np.cos(azimuth), across * np.sin(azimuth), rise], axis=-1
    )
    return _aimed_cameras(model, positions, distances, target, world, (width, image_height))


# --------------------------------------------------------------------- validation


def _non_negative(value: float, name: str) -> float:
    value = _finite(value, name)
    if value < 0:
        raise InputError(f"Expected `{name}` to be non-negative, got {value}.")
    return value


def _fraction(value: float, name: str) -> float:
    value = _finite(value, name)
    if not 0.0 <= value < 1.0:
        raise InputError(f"Expected `{name}` to lie in [0, 1), got {value}.")
    return value


def _outlier_px(outlier_px: tuple[float, float]) -> tuple[float, float]:
    try:
        low, high = outlier_px
    except (TypeError, ValueError):
        raise InputError(
            f"Expected `outlier_px` to be (low, high) in pixels, got {outlier_px!r}."
        ) from None
    low = _non_negative(low, "outlier_px")
    high = _non_negative(high, "outlier_px")
    if low > high:
        raise InputError(f"Expected `outlier_px` to have low <= high, got {outlier_px!r}.")
    return low, high
