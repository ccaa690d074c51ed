"""Which keypoints are joined by a bone, for drawing stick figures.

A pose model's keypoints are only names (see :mod:`mvfactor.io.keypoints`); to draw a
body the figures and the report need to know which pairs form its segments.
:data:`SKELETONS` gives them, by name, for each keypoint set mvfactor reads (and for the
simulator's 15 points), and :func:`skeleton_for` finds the set a reconstruction's point
names belong to and returns its bones as index pairs.

The bones follow each model's own drawing (OpenPose's BODY_25 and BODY_25B pairs, the
MS-COCO skeleton, Halpe's), with the face joined to the body by the nose so that the
figure is in one piece.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from mvfactor.errors import InputError
from mvfactor.io.keypoints import KEYPOINT_SETS
from mvfactor.simulation.body import POINT_NAMES, SKELETON_EDGES

__all__ = ["SKELETONS", "bone_indices", "mirror_pairs", "skeleton_for", "skeleton_of_people"]

_FACE = (("Nose", "LEye"), ("Nose", "REye"), ("LEye", "LEar"), ("REye", "REar"))
_ARMS = (
    ("LShoulder", "LElbow"),
    ("LElbow", "LWrist"),
    ("RShoulder", "RElbow"),
    ("RElbow", "RWrist"),
)
_LEGS = (("LHip", "LKnee"), ("LKnee", "LAnkle"), ("RHip", "RKnee"), ("RKnee", "RAnkle"))
_FEET = (
    ("LAnkle", "LHeel"),
    ("LAnkle", "LBigToe"),
    ("LBigToe", "LSmallToe"),
    ("RAnkle", "RHeel"),
    ("RAnkle", "RBigToe"),
    ("RBigToe", "RSmallToe"),
)
_NECK = (("Neck", "Nose"), ("Neck", "LShoulder"), ("Neck", "RShoulder"))

#: Bones by keypoint set: pairs of point names.
SKELETONS: dict[str, tuple[tuple[str, str], ...]] = {
    "COCO_17": (
        *_FACE,
        ("LShoulder", "RShoulder"),
        ("LShoulder", "LHip"),
        ("RShoulder", "RHip"),
        ("LHip", "RHip"),
        *_ARMS,
        *_LEGS,
    ),
    "BODY_25": (
        *_FACE,
        *_NECK,
        ("Neck", "MidHip"),
        ("MidHip", "LHip"),
        ("MidHip", "RHip"),
        *_ARMS,
        *_LEGS,
        *_FEET,
    ),
    "BODY_25B": (
        *_FACE,
        *_NECK,
        ("Neck", "Head"),
        ("LShoulder", "LHip"),
        ("RShoulder", "RHip"),
        ("LHip", "RHip"),
        *_ARMS,
        *_LEGS,
        *_FEET,
    ),
    "HALPE_26": (
        *_FACE,
        *_NECK,
        ("Neck", "Head"),
        ("Neck", "Hip"),
        ("Hip", "LHip"),
        ("Hip", "RHip"),
        *_ARMS,
        *_LEGS,
        *_FEET,
    ),
    "mvfactor simulation": tuple(
        (POINT_NAMES[parent], POINT_NAMES[child]) for parent, child in SKELETON_EDGES
    ),
}


def _names_of(set_name: str) -> tuple[str, ...]:
    if set_name in KEYPOINT_SETS:
        return KEYPOINT_SETS[set_name]
    names: list[str] = []
    for bone in SKELETONS[set_name]:
        names.extend(n for n in bone if n not in names)
    return tuple(names)


def skeleton_for(
    points: Sequence[str], keypoints: str | None = None
) -> tuple[str | None, tuple[tuple[int, int], ...]]:
    """Return the keypoint set that ``points`` are, and its bones as index pairs.

    Parameters
    ----------
    points : sequence of str
        A reconstruction's point names, in its order.
    keypoints : str, optional
        The set's name when known (``--keypoints``); otherwise it is told from the names:
        the points must be the keypoints of one set, in any order, or some of them (then
        the bones between those).

    Returns
    -------
    name : str or None
        The key of :data:`SKELETONS`, or None when the points are not a known set.
    bones : tuple of (int, int)
        Pairs of indices into ``points``; empty when the set is not known (draw the
        points alone then).

    """
    index = {name: i for i, name in enumerate(points)}
    candidates = list(SKELETONS)
    if keypoints is not None:
        wanted = "".join(c for c in keypoints.upper() if c not in "_- ")
        candidates = [n for n in candidates if n.replace("_", "") == wanted] or candidates
    exact = [n for n in candidates if set(_names_of(n)) == set(index)]
    # a subset of one set's keypoints (e.g. a TRC of some of them): its bones among them
    within = sorted(
        (n for n in candidates if index and set(index) <= set(_names_of(n))),
        key=lambda n: len(_names_of(n)),
    )
    for name in exact or within[:1]:
        bones = tuple(
            (index[a], index[b]) for a, b in SKELETONS[name] if a in index and b in index
        )
        return name, bones
    return None, ()


def skeleton_of_people(
    points: Sequence[str], people: Sequence[int] | None, keypoints: str | None = None
) -> tuple[str | None, tuple[tuple[int, int], ...]]:
    """Return :func:`skeleton_for` of each person's points, as index pairs into ``points``.

    ``people`` are the person numbers of a result of several people (points labelled
    ``"N:keypoint"``, :mod:`mvfactor.people.layout`); None for one subject, then the same
    as :func:`skeleton_for`.
    """
    if people is None:
        return skeleton_for(points, keypoints)
    from mvfactor.people.layout import split_person_point

    split = [split_person_point(label) for label in points]
    set_name: str | None = None
    bones: list[tuple[int, int]] = []
    for person in people:
        index = [j for j, (p, _) in enumerate(split) if p == person]
        name, own = skeleton_for([split[j][1] for j in index], keypoints)
        set_name = set_name or name
        bones += [(index[a], index[b]) for a, b in own]
    return set_name, tuple(bones)


#: A side token of a point name: "left"/"right" anywhere (any case), or a single L/R
#: starting the name before a capital, digit or separator ("LHip", "RFCoxa", "L_knee"), or
#: ending it after a separator ("hip_L") or, capital, after a small letter (DANNCE's
#: "EarL", "HindpawR").
_SIDE = re.compile(
    r"(?i:left|right)|^[LR](?=[A-Z0-9_\-. ])|(?<=[_\-. ])[LRlr]$|(?<=[a-z])[LR]$"
    r"|^[lr](?=[_\-. ])"
)
_SWAP = {"l": "r", "r": "l", "left": "right", "right": "left"}


def _swapped(token: str) -> str:
    other = _SWAP[token.lower()]
    if token.isupper():
        return other.upper()
    return other.capitalize() if token[0].isupper() else other


def mirror_pairs(point_names: Sequence[str]) -> tuple[tuple[int, int], ...]:
    """Return the (left, right) index pairs of points whose names differ only by their side.

    ``"LHip"``/``"RHip"``, ``"left_wrist"``/``"right_wrist"``, ``"hip_L"``/``"hip_R"``,
    DANNCE's ``"EarL"``/``"EarR"``, DeepFly3D's ``"LFCoxa"``/``"RFCoxa"``: the same part
    of a bilaterally symmetric body on its two sides. Each pair once, the left (or first)
    index first, in name order.
    """
    index = {name: k for k, name in enumerate(point_names)}
    pairs = []
    for k, name in enumerate(point_names):
        match = _SIDE.search(name)
        if match is None or match.group().lower() not in ("l", "left"):
            continue
        other = name[: match.start()] + _swapped(match.group()) + name[match.end() :]
        if other in index and index[other] != k:
            pairs.append((k, index[other]))
    return tuple(pairs)


def bone_indices(
    bones: Sequence[tuple[str, str]] | None, points: tuple[str, ...]
) -> tuple[tuple[int, int], ...]:
    """Point-name pairs -> index pairs into ``points``; an unknown name is an InputError."""
    if not bones:
        return ()
    index = {name: n for n, name in enumerate(points)}
    pairs = []
    for a, b in bones:
        for name in (a, b):
            if name not in index:
                raise InputError(
                    f"Unknown point {name!r} in `bones`; the points are {', '.join(points)}."
                )
        pairs.append((index[a], index[b]))
    return tuple(pairs)
