"""The lab subject's motion: a script of activities in place while the body turns slowly.

A script of squats, arm raises, stepping on the spot and trunk bending and twisting
(:data:`SCRIPT`), repeated every :data:`SCRIPT_PERIOD` seconds, each activity fading
in and out through the neutral standing pose, while the whole body turns about the
vertical (one turn every :data:`TURN_PERIOD` seconds), so that every camera sees the
front, the sides and the back. The joint angles drive the skeleton of
:mod:`mvfactor.simulation.body`; the markers of :mod:`mvfactor.simulation.markers`
ride on its segments. The feet stay on the floor (the lower ankle at its standing
height, the stance foot in place).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from mvfactor.simulation.body import (
    POINT_INDEX,
    POINT_NAMES,
    Body,
    Pose,
    forward_kinematics,
    minimum_jerk,
    rotation_x,
    rotation_y,
    rotation_z,
)
from mvfactor.simulation.checks import check_count, check_positive
from mvfactor.simulation.markers import MAX_POINTS, MIN_POINTS, marker_positions

__all__ = ["SCRIPT", "SCRIPT_PERIOD", "TURN_PERIOD", "lab_motion", "lab_trajectories"]

FloatArray = NDArray[np.float64]

_DEG = math.pi / 180.0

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


def _smooth_window(s: FloatArray, duration: float, taper: float) -> FloatArray:
    """1 inside ``[taper, duration - taper]``, 0 outside ``[0, duration]``, minimum-jerk ramps."""
    return minimum_jerk(s / taper) * minimum_jerk((duration - s) / taper)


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


def _pose(c: dict[str, FloatArray], heading: FloatArray) -> Pose:
    """Segment orientations for the joint angles ``c`` (radians) and ``heading`` (rotations)."""
    pelvis = heading @ rotation_y(c["pelvis_pitch"]) @ rotation_x(c["pelvis_roll"])
    trunk = (
        pelvis
        @ rotation_y(c["trunk_flex"])
        @ rotation_x(c["trunk_side"])
        @ rotation_z(c["trunk_twist"])
    )
    head = trunk @ rotation_y(c["head_flex"]) @ rotation_z(c["head_yaw"])
    upper, fore, thigh, shank = [], [], [], []
    for side, sign in (("r_", -1.0), ("l_", 1.0)):
        arm = trunk @ rotation_y(-c[side + "shoulder_flex"])
        arm = arm @ rotation_x(sign * c[side + "shoulder_abd"])
        upper.append(arm)
        fore.append(arm @ rotation_y(-c[side + "elbow"]))
        leg = pelvis @ rotation_y(-c[side + "hip_flex"]) @ rotation_x(sign * c[side + "hip_abd"])
        thigh.append(leg)
        shank.append(leg @ rotation_y(c[side + "knee"]))
    return Pose(
        pelvis=pelvis,
        trunk=trunk,
        head=head,
        upper_arm=(upper[0], upper[1]),
        forearm=(fore[0], fore[1]),
        thigh=(thigh[0], thigh[1]),
        shank=(shank[0], shank[1]),
    )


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
        Number of points, 15 to 100 (see :func:`~mvfactor.simulation.markers.lab_points`).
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
    n_frames = check_count(n_frames, "n_frames", 1, 10**7)
    fps = check_positive(fps, "fps")
    height = check_positive(height, "height")
    n_points = check_count(n_points, "n_points", MIN_POINTS, MAX_POINTS)
    return lab_trajectories(n_frames, fps, n_points, height)


def lab_trajectories(
    n_frames: int, fps: float, n_points: int, height: float, start_time: float = 0.0
) -> FloatArray:
    """:func:`lab_motion` without its argument checks, from ``start_time`` seconds.

    Frame ``f`` is at ``start_time + f / fps`` seconds of the script (any sign of
    either: two frames at ``fps = 1 / (t1 - t0)`` from ``t0`` sample the instants
    ``t0`` and ``t1``); the first frame's pelvis is above the origin. Returns the
    (n_frames, n_points, 3) positions, metres. For callers that have checked
    ``n_frames`` (at least 1), ``n_points`` (15 to 100) and ``height`` (metres).
    """
    body = Body.of_height(height)
    time = start_time + np.arange(n_frames, dtype=np.float64) / fps
    heading = rotation_z(2.0 * np.pi * time / TURN_PERIOD)
    pose = _pose(_channels(time), heading)
    joints = forward_kinematics(body, np.zeros((n_frames, 3)), pose)
    points = np.empty((n_frames, n_points, 3))
    points[:, : len(POINT_NAMES)] = joints
    points[:, len(POINT_NAMES) :] = marker_positions(joints, pose, n_points, height)
    # Feet on the floor. Each ankle's place is where it is in the neutral standing
    # pose (time 0), turned with the body; the body is moved so that the lower ankle
    # is there (both, averaged, when they are level). The two agree whenever both
    # feet are down, so the weights can switch quickly without a jump.
    sides = [POINT_INDEX["right_ankle"], POINT_INDEX["left_ankle"]]
    neutral = forward_kinematics(
        body, np.zeros((1, 3)), _pose(_channels(np.zeros(1)), rotation_z(np.zeros(1)))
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
    points[..., :2] -= points[0, POINT_INDEX["pelvis"], :2]
    return points
