"""The simulated body: 15 feature points on a skeleton of rigid bones, and its kinematics.

The skeleton is a tree rooted at the pelvis (:data:`SKELETON_EDGES`) whose bone
lengths are fixed fractions of the stature (:class:`Body`, after Winter). A pose is
the world orientation of each segment (:class:`Pose`); :func:`forward_kinematics`
places the joints from the pelvis outwards, so no bone ever changes length. The
motions of :mod:`mvfactor.simulation.paper` and :mod:`mvfactor.simulation.script`
are written with the rotations :func:`rotation_x`, :func:`rotation_y`,
:func:`rotation_z` and the smooth step :func:`minimum_jerk`.

World frame (metres): Z up, X the subject's forward direction, Y to its left
(right-handed). The 15 points (:data:`POINT_NAMES`) are joint centres, except
``"head"`` (the top of the head, so that its height is the stature when standing
upright), ``"neck"`` (the base of the neck, between the shoulders) and ``"pelvis"``
(the middle of the pelvis, a little above the hip joints).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "POINT_INDEX",
    "POINT_NAMES",
    "SKELETON_EDGES",
    "Body",
    "Pose",
    "forward_kinematics",
    "minimum_jerk",
    "rotate",
    "rotation_x",
    "rotation_y",
    "rotation_z",
]

FloatArray = NDArray[np.float64]

#: The 15 feature points, in the order of the point axis of every array here.
POINT_NAMES: tuple[str, ...] = (
    "head",
    "neck",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "pelvis",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
)

#: The index of each name of :data:`POINT_NAMES` on the point axis.
POINT_INDEX: dict[str, int] = {name: index for index, name in enumerate(POINT_NAMES)}

#: The bones, as pairs of indices into :data:`POINT_NAMES` (parent, child): a tree
#: rooted at the pelvis, for drawing stick figures. Every bone is rigid.
SKELETON_EDGES: tuple[tuple[int, int], ...] = tuple(
    (POINT_INDEX[parent], POINT_INDEX[child])
    for parent, child in (
        ("neck", "head"),
        ("neck", "right_shoulder"),
        ("right_shoulder", "right_elbow"),
        ("right_elbow", "right_wrist"),
        ("neck", "left_shoulder"),
        ("left_shoulder", "left_elbow"),
        ("left_elbow", "left_wrist"),
        ("pelvis", "neck"),
        ("pelvis", "right_hip"),
        ("right_hip", "right_knee"),
        ("right_knee", "right_ankle"),
        ("pelvis", "left_hip"),
        ("left_hip", "left_knee"),
        ("left_knee", "left_ankle"),
    )
)


@dataclass(frozen=True)
class Body:
    """Segment lengths and offsets of the skeleton, metres (fractions of stature, after Winter)."""

    ankle_height: float  # ankle joint above the floor, standing
    shank: float  # knee -> ankle
    thigh: float  # hip -> knee
    hip_half_width: float  # pelvis -> hip joint, sideways
    hip_drop: float  # pelvis -> hip joint, downwards
    trunk: float  # pelvis -> neck
    head: float  # neck -> top of the head
    shoulder_half_width: float  # neck -> shoulder joint, sideways
    shoulder_drop: float  # neck -> shoulder joint, downwards
    upper_arm: float  # shoulder -> elbow
    forearm: float  # elbow -> wrist

    @classmethod
    def of_height(cls, height: float) -> Body:
        """Return the body of stature ``height`` metres (the top of the head, standing)."""
        # Heights of the landmarks standing upright, as fractions of stature
        # (Winter, Biomechanics and Motor Control of Human Movement, Fig. 4.1):
        # ankle 0.039, knee 0.285, hip 0.530, shoulder 0.818, top of head 1.0.
        return cls(
            ankle_height=0.039 * height,
            shank=0.246 * height,
            thigh=0.245 * height,
            hip_half_width=0.05 * height,
            hip_drop=0.03 * height,
            trunk=0.27 * height,
            head=0.17 * height,
            shoulder_half_width=0.10 * height,
            shoulder_drop=0.012 * height,
            upper_arm=0.186 * height,
            forearm=0.146 * height,
        )


def rotation_x(angle: FloatArray) -> FloatArray:
    """(n,) radians -> (n, 3, 3) rotations about X (tilts +Z towards -Y)."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    return np.stack(
        [np.stack([one, zero, zero], -1), np.stack([zero, c, -s], -1), np.stack([zero, s, c], -1)],
        -2,
    )


def rotation_y(angle: FloatArray) -> FloatArray:
    """(n,) radians -> (n, 3, 3) rotations about Y (tilts +Z towards +X, forwards)."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    return np.stack(
        [np.stack([c, zero, s], -1), np.stack([zero, one, zero], -1), np.stack([-s, zero, c], -1)],
        -2,
    )


def rotation_z(angle: FloatArray) -> FloatArray:
    """(n,) radians -> (n, 3, 3) rotations about Z (turns +X towards +Y, to the left)."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    return np.stack(
        [np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1), np.stack([zero, zero, one], -1)],
        -2,
    )


def rotate(rotation: FloatArray, offset: tuple[float, float, float]) -> FloatArray:
    """Rotate one (3,) offset by each of (n, 3, 3) rotations: (n, 3), in the offset's unit."""
    return np.einsum("nij,j->ni", rotation, np.asarray(offset, dtype=np.float64))


@dataclass(frozen=True)
class Pose:
    """World orientations of the segments, each (n_frames, 3, 3); sides are (right, left).

    Each rotation maps the segment's own frame (x forward, y to the left, z up; the
    trunk and the head extend along +z, the limbs along -z) to the world frame.
    """

    pelvis: FloatArray
    trunk: FloatArray
    head: FloatArray
    upper_arm: tuple[FloatArray, FloatArray]
    forearm: tuple[FloatArray, FloatArray]
    thigh: tuple[FloatArray, FloatArray]
    shank: tuple[FloatArray, FloatArray]


def forward_kinematics(body: Body, pelvis: FloatArray, pose: Pose) -> FloatArray:
    """Return the (n_frames, 15, 3) joint positions of a pose, from the pelvis outwards.

    Every bone is a fixed vector of the body rotated by a segment orientation, so
    its length never changes.
    """
    points = np.empty((len(pelvis), len(POINT_NAMES), 3))
    points[:, POINT_INDEX["pelvis"]] = pelvis
    neck = pelvis + rotate(pose.trunk, (0.0, 0.0, body.trunk))
    points[:, POINT_INDEX["neck"]] = neck
    points[:, POINT_INDEX["head"]] = neck + rotate(pose.head, (0.0, 0.0, body.head))
    for side, sign in enumerate((-1.0, 1.0)):
        prefix = ("right_", "left_")[side]
        shoulder = neck + rotate(
            pose.trunk, (0.0, sign * body.shoulder_half_width, -body.shoulder_drop)
        )
        elbow = shoulder + rotate(pose.upper_arm[side], (0.0, 0.0, -body.upper_arm))
        wrist = elbow + rotate(pose.forearm[side], (0.0, 0.0, -body.forearm))
        hip = pelvis + rotate(pose.pelvis, (0.0, sign * body.hip_half_width, -body.hip_drop))
        knee = hip + rotate(pose.thigh[side], (0.0, 0.0, -body.thigh))
        ankle = knee + rotate(pose.shank[side], (0.0, 0.0, -body.shank))
        for name, value in (
            ("shoulder", shoulder),
            ("elbow", elbow),
            ("wrist", wrist),
            ("hip", hip),
            ("knee", knee),
            ("ankle", ankle),
        ):
            points[:, POINT_INDEX[prefix + name]] = value
    return points


def minimum_jerk(s: FloatArray) -> FloatArray:
    """Return the minimum-jerk step 10 s^3 - 15 s^4 + 6 s^5, 0 before s = 0 and 1 after s = 1."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s))
