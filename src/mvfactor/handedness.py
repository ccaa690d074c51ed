"""Which of the two mirror images is the subject: the body's handedness.

Affine cameras cannot tell a scene from its mirror image: the reflection of the points and
the cameras together gives exactly the same images (the factorization's depth reversal).
A body can. A person's left side is on the left when the face and the toes point forward
and the head is up; so is any animal's whose points are named left and right
(:func:`mvfactor.skeletons.mirror_pairs`) and which has a front (nose, snout, head,
antennae before tail, abdomen) and a top (the body above its paws, claws or tarsi; else
the cameras' up). In a right-handed frame, with F the body's forward direction, L its
left and U its up, the triple product ``(F x L) . U`` is positive for the subject and
negative for its mirror image.

:func:`body_handedness` measures it frame by frame, each direction from named points:

- **left** L: the mean of (left point - right point) over the mirror pairs;
- **forward** F, humans: the nose ahead of the ears (or of the head and neck), the toes
  ahead of the heels; only when neither is named, the knees ahead of the hip-ankle line
  where a knee is bent by more than :data:`KNEE_BEND` of the leg's length (knees bend
  forward, the simulator's 15 joints have no face or feet). Animals: the mean of the
  front points minus that of the back points (:data:`FRONT_WORDS`, :data:`BACK_WORDS`);
- **up** U, humans: the head, neck and shoulders above the hips and legs. Animals: the
  body above its feet (:data:`FOOT_WORDS`). Without either, the direction given (the
  cameras' up, :func:`mvfactor.world.down_from_cameras`, which assumes upright cameras).

Each cue gives ``s = (F x L) . U / (|F| |L| |U|)`` per frame (+1 for a body with its
three directions perpendicular, in a right-handed frame); the frame's score is their mean.
The handedness is the sign of the median score over the frames, taken as determined when
that median is at least :data:`MIN_SCORE` and at least :data:`MIN_AGREEMENT` of the frames
agree. What it cannot know: a body whose left and right points are named the wrong way
round (a detector's convention, or a camera whose images are mirrored) comes out mirrored
with full confidence; an animal without named feet filmed by cameras that are not upright
(mounted upside down) gets the wrong up.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.skeletons import mirror_pairs

__all__ = [
    "BACK_WORDS",
    "FOOT_WORDS",
    "FRONT_WORDS",
    "KNEE_BEND",
    "MIN_AGREEMENT",
    "MIN_SCORE",
    "Handedness",
    "body_handedness",
]

FloatArray = NDArray[np.float64]

#: The handedness is determined when the median score over the frames is at least this
#: (a right-angled body frame scores 1). The references score 0.85-1.0 (humans, mice, a
#: fly); the weak-perspective reconstructions of the same recordings 0.5-0.95 (tests).
MIN_SCORE = 0.25
#: ... and at least this fraction of the frames agree in sign.
MIN_AGREEMENT = 0.75
#: A knee counts as bent (and so shows the front) when it lies this fraction of the
#: hip-ankle distance off the hip-ankle line: straight legs, as in a static trial, are
#: often slightly hyperextended (the knee a few percent behind the line).
KNEE_BEND = 0.1

#: Name words (case-insensitive, anywhere in the name) of an animal's front...
FRONT_WORDS = ("nose", "snout", "head", "antenna", "beak", "mouth", "eye", "ear", "proboscis")
#: ... and of its back end.
BACK_WORDS = ("tail", "abdomen", "stripe", "rump", "genital", "cloaca")
#: Name words of an animal's feet (below the body when it stands).
FOOT_WORDS = ("paw", "claw", "tarsus", "foot", "feet", "hoof", "toe")

#: Human keypoints: the upper body and the lower body (BODY_25, BODY_25B, COCO_17,
#: HALPE_26 and the simulator's names, compared without case and separators).
_HUMAN_UPPER = ("nose", "leye", "reye", "lear", "rear", "head", "neck", "lshoulder",
                "rshoulder", "leftshoulder", "rightshoulder")  # fmt: skip
_HUMAN_LOWER = ("lhip", "rhip", "midhip", "hip", "pelvis", "lknee", "rknee", "lankle",
                "rankle", "lefthip", "righthip", "leftknee", "rightknee", "leftankle",
                "rightankle")  # fmt: skip
_HUMAN_SETS = ("BODY_25", "BODY_25B", "COCO_17", "HALPE_26", "mvfactor simulation")


def _listing(names: Sequence[str], most: int = 4) -> str:
    """Join the first names with commas, the rest as "..."."""
    return ", ".join(names[:most]) + (", ..." if len(names) > most else "")


def _key(name: str) -> str:
    return re.sub(r"[^a-z0-9]", "", name.lower())


@dataclass(frozen=True)
class Handedness:
    """The body's handedness in a reconstruction.

    Attributes
    ----------
    sign : int
        +1: the body is as a real one in a right-handed frame (its left on its left);
        -1: it is the mirror image; 0: not determined (see ``reason``).
    score : float
        The median over the frames of the per-frame score (-1 to 1; NaN: no frame).
    agreement : float
        The fraction of the scored frames whose sign is the median's.
    n_frames : int
        The frames scored (every person's frames, for several people).
    cues : tuple of str
        Which points gave the left, forward and up directions.
    reason : str
        Why it is not determined ("" when it is).
    """

    sign: int
    score: float
    agreement: float
    n_frames: int
    cues: tuple[str, ...] = ()
    reason: str = ""
    per_frame: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)

    @property
    def determined(self) -> bool:
        """Whether the body tells its handedness (``sign`` is not 0)."""
        return self.sign != 0

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready description (``summary.json``'s ``world.handedness``)."""
        return {
            "determined": self.determined,
            "body_found": {1: "its own handedness", -1: "its mirror image", 0: "undetermined"}[
                self.sign
            ],
            "score": None if not np.isfinite(self.score) else round(float(self.score), 3),
            "agreement": round(float(self.agreement), 3),
            "n_frames": self.n_frames,
            "cues": list(self.cues),
            **({"reason": self.reason} if self.reason else {}),
            "rule": f"determined when the median score is at least {MIN_SCORE} and at "
            f"least {MIN_AGREEMENT:.0%} of the frames agree; the score is (F x L) . U of "
            "the body's unit forward, left and up directions",
        }


def _mean(points3d: FloatArray, index: Sequence[int]) -> FloatArray | None:
    if not index:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a frame with none of them: NaN
        return np.nanmean(points3d[:, list(index)], axis=1)


def _score(forward: FloatArray, left: FloatArray, up: FloatArray) -> FloatArray:
    with np.errstate(invalid="ignore", divide="ignore"):
        norms = (
            np.linalg.norm(forward, axis=-1)
            * np.linalg.norm(left, axis=-1)
            * np.linalg.norm(up, axis=-1)
        )
        return np.einsum("ti,ti->t", np.cross(forward, left), up) / norms


def _human_cues(
    points3d: FloatArray, keys: list[str]
) -> tuple[list[tuple[str, FloatArray]], tuple[str, FloatArray] | None]:
    """Return the forward cues and the up direction of a human body, from its names."""
    index = {key: k for k, key in enumerate(keys)}

    def pick(*names: str) -> list[int]:
        return [index[n] for n in names if n in index]

    upper = _mean(points3d, [index[k] for k in _HUMAN_UPPER if k in index])
    lower = _mean(points3d, [index[k] for k in _HUMAN_LOWER if k in index])
    up = None
    if upper is not None and lower is not None:
        up = ("the head, neck and shoulders above the hips and legs", upper - lower)
    forward: list[tuple[str, FloatArray]] = []
    nose = _mean(points3d, pick("nose"))
    behind = _mean(points3d, pick("lear", "rear")) if pick("lear", "rear") else None
    behind_name = "the ears"
    if behind is None and pick("head", "neck"):
        behind, behind_name = _mean(points3d, pick("head", "neck")), "the head and neck"
    if nose is not None and behind is not None:
        forward.append((f"the nose ahead of {behind_name}", nose - behind))
    toes = _mean(points3d, pick("lbigtoe", "rbigtoe", "lsmalltoe", "rsmalltoe"))
    heels = _mean(points3d, pick("lheel", "rheel"))
    if toes is not None and heels is not None:
        forward.append(("the toes ahead of the heels", toes - heels))
    if not forward:
        knees = _knee_cue(points3d, index)
        if knees is not None:
            forward.append(("the bent knees ahead of the hip-ankle lines", knees))
    return forward, up


def _knee_cue(points3d: FloatArray, index: dict[str, int]) -> FloatArray | None:
    """Per frame, the sum over the bent legs of knee - mid(hip, ankle); NaN if none bent."""
    total = np.zeros(points3d.shape[::2])
    bent = np.zeros(points3d.shape[0], dtype=bool)
    found = False
    for side in (("lhip", "lknee", "lankle"), ("rhip", "rknee", "rankle"),
                 ("lefthip", "leftknee", "leftankle"),
                 ("righthip", "rightknee", "rightankle")):  # fmt: skip
        if not all(k in index for k in side):
            continue
        found = True
        hip, knee, ankle = (points3d[:, index[k]] for k in side)
        offset = knee - 0.5 * (hip + ankle)
        leg = ankle - hip
        with np.errstate(invalid="ignore", divide="ignore"):
            along = np.einsum("ti,ti->t", offset, leg) / np.einsum("ti,ti->t", leg, leg)
            offset = offset - along[:, None] * leg
            is_bent = np.linalg.norm(offset, axis=-1) > KNEE_BEND * np.linalg.norm(leg, axis=-1)
        total += np.where(is_bent[:, None], offset, 0.0)
        bent |= is_bent
    if not found:
        return None
    total[~bent] = np.nan
    return total


def _animal_cues(
    points3d: FloatArray, names: Sequence[str]
) -> tuple[list[tuple[str, FloatArray]], tuple[str, FloatArray] | None]:
    """Return the forward cue and the up direction of an animal, from its point names."""
    lower = [name.lower() for name in names]

    def having(words: tuple[str, ...], exclude: tuple[str, ...] = ()) -> list[int]:
        return [
            k
            for k, name in enumerate(lower)
            if any(w in name for w in words) and not any(w in name for w in exclude)
        ]

    front, back = having(FRONT_WORDS, (*BACK_WORDS, "rear")), having(BACK_WORDS)
    forward: list[tuple[str, FloatArray]] = []
    if front and back:
        ahead = _mean(points3d, front)
        behind = _mean(points3d, back)
        assert ahead is not None and behind is not None
        said = (
            f"{_listing([names[k] for k in front])} ahead of {_listing([names[k] for k in back])}"
        )
        forward.append((said, ahead - behind))
    feet = having(FOOT_WORDS, ("tail",))
    body = [k for k in range(len(names)) if k not in feet]
    if feet and body:
        above, below = _mean(points3d, body), _mean(points3d, feet)
        assert above is not None and below is not None
        return forward, (f"the body above {_listing([names[k] for k in feet])}", above - below)
    return forward, None


_NO_FRONT = (
    "no named points show which way the body faces (a nose, toes, bent knees; an animal's "
    "nose, snout, head or antennae and its tail or abdomen)"
)
_NO_UP = (
    "no named points show which way is up (a head above hips, an animal's paws, claws, "
    "tarsi) and no up direction was given"
)


def _undetermined(cues: Sequence[str], reason: str) -> Handedness:
    return Handedness(0, float("nan"), 0.0, 0, tuple(cues), reason)


def body_handedness(
    points3d: ArrayLike, names: Sequence[str], up: ArrayLike | None = None
) -> Handedness:
    """Measure whether a body is itself or its mirror image (module docstring).

    Parameters
    ----------
    points3d : (n_frames, n_points, 3) array_like
        A reconstruction in any right-handed or left-handed frame, any unit; NaN where
        not reconstructed.
    names : sequence of str
        The point names (human keypoint sets, the simulator's, or an animal's).
    up : (3,) array_like, optional
        The world's up in the same frame, used for an animal without named feet.

    Returns
    -------
    Handedness
    """
    points = np.asarray(points3d, dtype=np.float64)
    names = list(names)
    pairs = mirror_pairs(names)
    if not pairs:
        return _undetermined((), "no points are named left and right")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a frame without any pair: NaN
        left = np.nanmean(np.stack([points[:, a] - points[:, b] for a, b in pairs]), axis=0)
    cues = [f"left: {len(pairs)} left/right pairs ({_listing([names[a] for a, _ in pairs])})"]
    from mvfactor.skeletons import skeleton_for

    human = skeleton_for(names)[0] in _HUMAN_SETS
    if human:
        forward, upward = _human_cues(points, [_key(n) for n in names])
    else:
        forward, upward = _animal_cues(points, names)
    if upward is None and up is not None:  # no named top and bottom: the cameras' up
        direction = np.broadcast_to(np.asarray(up, dtype=np.float64), points.shape[::2])
        upward = ("the cameras' up (assuming upright cameras)", direction)
    if not forward:
        return _undetermined(cues, _NO_FRONT)
    if upward is None:
        return _undetermined(cues, _NO_UP)
    cues += [f"forward: {', '.join(name for name, _ in forward)}", f"up: {upward[0]}"]
    scores = np.stack([_score(direction, left, upward[1]) for _, direction in forward])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        per_frame = np.nanmean(scores, axis=0)
    per_frame = per_frame[np.isfinite(per_frame)]
    if per_frame.size == 0:
        return _undetermined(cues, "the named points are never reconstructed together")
    score = float(np.median(per_frame))
    agreement = float(np.mean(np.sign(per_frame) == np.sign(score)))
    sign = int(np.sign(score)) if abs(score) >= MIN_SCORE and agreement >= MIN_AGREEMENT else 0
    reason = ""
    if not sign and agreement < MIN_AGREEMENT:
        reason = (
            f"the body's cues disagree over the frames (median score {score:+.2f}, "
            f"{agreement:.0%} of {per_frame.size} frames agree)"
        )
    elif not sign:
        reason = (
            f"the body's forward, left and up directions come out nearly in one plane "
            f"(median score {score:+.2f} over {per_frame.size} frames): the named points "
            "may not be where their names say"
        )
    return Handedness(sign, score, agreement, int(per_frame.size), tuple(cues), reason, per_frame)
