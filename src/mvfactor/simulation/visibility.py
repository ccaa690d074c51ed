"""Which keypoints a camera cannot see: those behind the body's own side, or behind others.

- :func:`hidden_by_own_body` (with :func:`body_sides`): a keypoint on the far side of
  the body is hidden, by its name's side and the body's lateral axis, so that with a
  ring of cameras (:func:`~mvfactor.simulation.cameras.ring_cameras`) no point need be
  seen by every camera; works on any named keypoints (the simulator's, OpenPose's...).
- :func:`hidden_by_others`: a keypoint behind the bones of a nearer person, for the
  several people of :func:`~mvfactor.simulation.simulate_people`.

Neither knows other occluders (an arm in front of the trunk, props, the image border).
"""

from __future__ import annotations

import math
import re

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError
from mvfactor.simulation.body import POINT_INDEX, SKELETON_EDGES
from mvfactor.simulation.checks import check_finite

__all__ = [
    "BODY_RADIUS",
    "SIDE_MARGIN_DEG",
    "body_sides",
    "hidden_by_others",
    "hidden_by_own_body",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_DEG = math.pi / 180.0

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
      left along +Y, forward is +X, the convention of :mod:`mvfactor.simulation`);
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
    margin = check_finite(margin_deg, "margin_deg")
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


#: Radius (metres) of a body as an occluder: a keypoint is hidden behind another
#: person when its image is within this radius (seen at the occluder's depth) of the
#: image of one of the occluder's bones.
BODY_RADIUS = 0.12


def hidden_by_others(
    pixels: FloatArray, depth: FloatArray, focal: float, present: BoolArray
) -> BoolArray:
    """(n_people, n_frames, n_points) bool: hidden behind another person in one camera.

    ``pixels`` (n_people, n_frames, n_points, 2) of the 15 points of
    :data:`~mvfactor.simulation.body.POINT_NAMES` first (the bones and the pelvis are
    read from them), ``depth`` (n_people, n_frames, n_points) metres along the viewing
    direction, ``focal`` pixels, ``present`` (n_people, n_frames) who is in the scene
    (an absent person hides nothing). A keypoint is hidden when the image of
    a bone of a nearer person (pelvis nearer by 0.1 m or more) passes within
    :data:`BODY_RADIUS` of it, at that person's depth.
    """
    n_people = pixels.shape[0]
    edges = np.array(SKELETON_EDGES)
    hidden = np.zeros(pixels.shape[:3], dtype=bool)
    pelvis = POINT_INDEX["pelvis"]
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
