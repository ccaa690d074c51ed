"""The lab's marker set: points rigidly attached to the 11 body segments, after the 15 joints.

Each marker sits at a fixed place along its segment and around its axis, in the
segment's own frame (:class:`~mvfactor.simulation.body.Pose`), like a motion-capture
marker set. Their order and positions depend only on their number, and a smaller set
is always the beginning of a larger one (:func:`lab_points`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.simulation.body import POINT_INDEX, POINT_NAMES, SKELETON_EDGES, Body, Pose, rotate
from mvfactor.simulation.checks import check_count

__all__ = [
    "MAX_POINTS",
    "MIN_POINTS",
    "SEGMENTS",
    "lab_points",
    "lab_skeleton_edges",
    "marker_positions",
]

FloatArray = NDArray[np.float64]

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0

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

#: The fewest and most points :func:`mvfactor.simulation.simulate_lab` places on the body.
MIN_POINTS, MAX_POINTS = len(POINT_NAMES), 100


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
    body = Body.of_height(1.0)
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
    """Return the names of the points of the simulated lab and the segment of each.

    The points of :func:`~mvfactor.simulation.lab.simulate_lab` and
    :func:`~mvfactor.simulation.script.lab_motion`.

    Parameters
    ----------
    n_points : int
        Number of points, 15 to 100: the 15 joint centres of
        :data:`~mvfactor.simulation.body.POINT_NAMES`, then ``n_points - 15`` markers named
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
    n_points = check_count(n_points, "n_points", MIN_POINTS, MAX_POINTS)
    plan = _marker_plan(n_points - len(POINT_NAMES))
    names = POINT_NAMES + tuple(f"{_SEGMENTS[i].name}_{k + 1}" for i, k in plan)
    segments = ("",) * len(POINT_NAMES) + tuple(_SEGMENTS[i].name for i, _ in plan)
    return names, segments


def _orientation(pose: Pose, name: str) -> FloatArray:
    """(n_frames, 3, 3): the orientation of the segment ``name`` (a key of :data:`SEGMENTS`)."""
    if name in ("head", "trunk", "pelvis"):
        rotation: FloatArray = getattr(pose, name)
        return rotation
    side, part = name.split("_", 1)
    pair: tuple[FloatArray, FloatArray] = getattr(pose, part)
    return pair[0 if side == "right" else 1]


def marker_positions(joints: FloatArray, pose: Pose, n_points: int, height: float) -> FloatArray:
    """Return the (n_frames, n_points - 15, 3) markers, metres, of a posed body.

    ``joints`` (n_frames, 15, 3) are the joint centres of
    :func:`~mvfactor.simulation.body.forward_kinematics` for ``pose``, and ``height``
    the stature the markers' offsets scale with. Marker ``m`` is the point
    ``15 + m`` of :func:`lab_points` (``n_points``), rigid with its segment. The
    arguments are not checked here.
    """
    plan = _marker_plan(n_points - len(POINT_NAMES))
    markers = np.empty((len(joints), len(plan), 3))
    for column, (index, k) in enumerate(plan):
        segment = _SEGMENTS[index]
        offset = _marker_offset(segment, k, height)
        markers[:, column] = joints[:, POINT_INDEX[segment.origin]] + rotate(
            _orientation(pose, segment.name), (offset[0], offset[1], offset[2])
        )
    return markers


def lab_skeleton_edges(n_points: int) -> tuple[tuple[int, int], ...]:
    """Return the rigid links of the ``n_points`` points of :func:`lab_points`.

    The 14 bones of :data:`~mvfactor.simulation.body.SKELETON_EDGES` first, then for
    each marker a link (joint index, marker index) from the nearer end of its segment.
    ``n_points`` is not checked here.
    """
    edges = list(SKELETON_EDGES)
    plan = _marker_plan(n_points - len(POINT_NAMES))
    for column, (index, k) in enumerate(plan, start=len(POINT_NAMES)):
        segment = _SEGMENTS[index]
        # Trunk and pelvis markers hang on the pelvis; a limb or head marker on the
        # distal half of its segment on the distal joint, otherwise on the origin.
        distal = segment.name not in ("trunk", "pelvis") and (0.5 + k * _GOLDEN) % 1.0 > 0.5
        joint = SEGMENTS[segment.name][1] if distal else segment.origin
        edges.append((POINT_INDEX[joint], column))
    return tuple(edges)
