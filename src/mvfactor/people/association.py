"""Every person, associated across cameras and over time, without a calibration.

:func:`associate_people` turns :class:`~mvfactor.people.Detections` (any number of
people per camera, in any order) into one :class:`~mvfactor.Tracks` holding every
person's keypoints, person-major (:mod:`mvfactor.people.layout`), ready for
:func:`mvfactor.reconstruct.reconstruct`: the calibration then uses all people at once.

0. **Cleaning**: keypoints beyond the image (when its size is known) are dropped and
   counted; each camera's detections are linked into tracklets
   (:mod:`mvfactor.people.tracklets`), and a detection whose left and right the
   detector swapped is exchanged back where its neighbours in the tracklet say so
   (:func:`~mvfactor.people.tracklets.left_right_flips`).
1. **Seed** (:mod:`mvfactor.people.epipolar`): per camera the 2-D track
   (:mod:`mvfactor.people.tracklets`) that together form the person most consistent
   across cameras, by epipolar geometry; the cameras are calibrated on that person alone
   (:func:`~mvfactor.reconstruct.reconstruct` with ``camera``).
2. **Per frame**, with those cameras: every person followed so far is predicted (their
   last 3-D keypoints moved by their recent velocity) and projected into every camera;
   each camera's detections are assigned to them by
   :func:`scipy.optimize.linear_sum_assignment` on the confidence-weighted median
   keypoint distance, gated at :data:`GATE` of the person's size in that image
   (:data:`GATE_AFFINE` with affine cameras). The assigned detections are
   triangulated, and a camera whose detection then reprojects beyond the gate is
   dropped (when three or more see the person). A detection left over that holds
   keypoints of a person the person's own detection in that camera lacks, each within
   :data:`PART_GATE` of where they project and clearly nearer that person than any
   other (:func:`_parts`), is a part of that person: a detector's split (the legs
   apart from the upper body) or the one or two keypoints of someone mostly hidden
   (measured, 5 simulated people with detector faults, known cameras: PCP 87.7 ->
   88.3, the split detections' loss 0.9 -> 0.3 points). Detections left over then
   start new people when they are consistent (triangulated together, every one within
   :data:`NEW_GATE` of the size) in at least ``new_person_views`` cameras
   (:data:`NEW_PERSON_VIEWS` = 3 by default, two when there are only two): two
   cameras alone cannot tell a person from a "ghost" where the epipolar lines of two
   people cross. Measured: with 2, the Pose2Sim demo's bystander (seen by two of its
   four cameras) comes out; with 3, only the subject.
   With affine cameras, a detection that fits two people almost equally
   (:data:`AMBIGUOUS_RATIO`) is given to nobody and counted (``Association.ambiguous``):
   the affine model cannot separate those people there, and says so rather than
   mixing them (3 people at 8 m: 158 -> 138 detections given to the wrong person; the
   rest are stretches where the misfit makes another's detection the nearer one, which
   no per-frame rule sees; a rule against each camera's own tracklets removed 95 more
   but, tracklets switching at crossings, cost 30 % coverage at 16 m).
3. **Identities over time** (:mod:`mvfactor.people.identities`): pieces of one person
   are joined by 3-D continuity, or, after a longer absence, by body proportions; a
   returning person not clearly recognised gets a new number. People are numbered
   from 1 in order of first appearance; pieces of fewer than :data:`MIN_FRAMES` frames
   are dropped as spurious.

   Then (pinhole cameras) each person's gross outlier views are left out
   (:func:`_drop_outlier_views`: a view that, left out, lets the others fit; two views
   that disagree; a keypoint triangulated off the body), counted in
   ``Association.outlier_views_dropped`` (on the Pose2Sim two-person trial: 272 of
   about 17,000 detected keypoints, person 2's error against Pose2Sim's 36 -> 28 mm,
   the reprojection RMS 7-13 -> 6-8 px).
4. **Re-calibration on everyone** is the caller's: reconstruct ``Association.tracks``.
   A second association pass with those cameras (``cameras=``) raised the worst
   person's coverage from 99.4 to 99.8 % (5 simulated people, perspective) and from 88
   to 96 % (3 people, weak perspective), with no switch either way; it costs one more
   pass (no calibration), and is left to the caller.

Triangulation is the project's: :func:`mvfactor.affine.factorization.triangulate_affine` for
affine cameras, :func:`mvfactor.triangulation.triangulate` for pinhole ones.

The camera model matters: people walking over metres a few metres from the cameras
misfit the affine models by 5-10 % of their size, and ``camera="weak-perspective"``
then gives some detections to the wrong person (BENCHMARKS.md, section ``people``);
``camera="perspective"`` gave none in every simulated case measured.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from mvfactor.cameras import AffineCamera, motion_matrix
from mvfactor.errors import DegenerateDataWarning, InputError, InputWarning
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.model_check import WRONG_MODEL
from mvfactor.people.detections import Detections
from mvfactor.people.epipolar import EPIPOLAR_TOLERANCE, Seed, choose_seed
from mvfactor.people.identities import Piece, join_pieces
from mvfactor.people.layout import person_points
from mvfactor.people.tracklets import (
    detection_sizes,
    left_right_flips,
    mirror_index,
    tracklets,
)
from mvfactor.tracks import Tracks

__all__ = [
    "GATE",
    "GATE_AFFINE",
    "MIN_FRAMES",
    "NEW_GATE",
    "NEW_GATE_AFFINE",
    "NEW_PERSON_VIEWS",
    "Association",
    "associate_people",
]

FloatArray = NDArray[np.float64]

#: A detection is assigned to a predicted person when its median keypoint distance to
#: the prediction is within this fraction of the person's size in that image.
GATE = 0.15

#: A group of unassigned detections is one new person when each reprojects within this
#: fraction of the person's size (no prediction to allow for: the noise level).
NEW_GATE = 0.08

#: :data:`GATE` and :data:`NEW_GATE` with affine cameras (``camera="weak-perspective"``
#: or ``"orthographic"``), whose model misfits people walking over a few metres by 5-10 %
#: of their size (measured on :func:`~mvfactor.simulate_lab.simulate_people` at 12-20 m).
GATE_AFFINE = 0.25
NEW_GATE_AFFINE = 0.15

#: Cameras that must agree on a group of unassigned detections to start a new person.
NEW_PERSON_VIEWS = 3

#: People (after joining) followed for fewer frames are dropped as spurious.
MIN_FRAMES = 5

#: A view of a keypoint reprojecting beyond this many times the person's median
#: reprojection error is a gross outlier, left out (when 2 others remain), in up to
#: :data:`OUTLIER_PASSES` passes.
OUTLIER_FACTOR = 4.0
OUTLIER_PASSES = 2

#: A keypoint triangulated farther than this many times its person's usual reach from
#: the person's median keypoint is left out (:func:`_drop_off_body`). Measured: 1.5
#: left out good keypoints of raised arms (5 simulated people, known cameras, 1.5
#: points of PCP for the worst person); 1.75 and 2 leave out the same, and none of
#: either value's drops is on the Pose2Sim two-person trial.
OFF_BODY = 1.75

#: With affine cameras, a detection whose cost for another person (or a person whose
#: cost for another detection) is within this factor of the chosen pair's is left to
#: nobody: the affine model's misfit (5-10 % of a person's size) is then as large as
#: the difference, and which person it is cannot be told.
AMBIGUOUS_RATIO = 1.5

#: A leftover detection is part of a followed person when each of its keypoints
#: reprojects within this fraction of the person's size (:func:`_parts`) ...
PART_GATE = 0.1

#: ... and every other person is this many times farther.
PART_RATIO = 2.0

#: Followed people not seen for more than this many frames are no longer predicted.
MAX_GAP = 10


@dataclass(frozen=True, eq=False)
class Association:
    """Every person's detections, associated across cameras and over time.

    Attributes
    ----------
    tracks : Tracks
        ``(n_views, n_frames, n_people * n_points, 2)`` pixels: every person's keypoints,
        person-major, labelled ``"N:keypoint"``; NaN where a person is not detected.
    people : tuple of int
        The person numbers, from 1, in order of first appearance.
    assignment : (n_views, n_frames, n_slots) int array
        The person each detection was given to, 0 for none.
    present : (n_people, n_frames) bool array
        Frames where the person was triangulated (seen by two or more cameras).
    seed : Seed or None
        The person the cameras were calibrated on first (None when cameras were given).
    seed_reconstruction : Reconstruction or None
        That calibration.
    beyond_image : dict
        Camera label -> keypoints dropped as lying beyond that camera's image (the image
        size given, or the given cameras'); empty when no size is known.
    outlier_views_dropped : int
        Detected keypoints left out as gross outliers of their person's triangulation.
    left_right_swaps : int
        Detections whose left and right were exchanged back
        (:func:`~mvfactor.people.tracklets.left_right_flips`).
    ambiguous : int
        Detections given to nobody because, with affine cameras, they fit two people
        almost equally (:data:`AMBIGUOUS_RATIO`): the affine model cannot separate
        those people there; ``camera="perspective"`` can.
    """

    tracks: Tracks
    people: tuple[int, ...]
    assignment: NDArray[np.int64]
    present: NDArray[np.bool_]
    seed: Seed | None
    seed_reconstruction: Any
    beyond_image: dict[str, int] = field(default_factory=dict)
    outlier_views_dropped: int = 0
    left_right_swaps: int = 0
    ambiguous: int = 0

    def summary(self) -> dict[str, Any]:
        """Return what ``summary.json`` -> ``people`` holds, JSON-ready."""
        n_points = self.tracks.n_points // max(len(self.people), 1)
        observed = self.tracks.observed.reshape(
            self.tracks.n_views, self.tracks.n_frames, len(self.people), n_points
        )
        frames = self.tracks.frames
        listed = []
        for index, person in enumerate(self.people):
            present = self.present[index]
            edges = np.flatnonzero(np.diff(np.concatenate([[0], present.astype(int), [0]])))
            ranges = [
                [int(frames[a]), int(frames[b - 1])]
                for a, b in zip(edges[::2], edges[1::2], strict=True)
            ]
            listed.append(
                {
                    "person": person,
                    "frames_present": int(present.sum()),
                    "frame_ranges": ranges,
                    "detections": int(np.count_nonzero(self.assignment == person)),
                    "observations": int(observed[:, :, index].sum()),
                    "points_seen_by_2_views": int((observed[:, :, index].sum(axis=0) >= 2).sum()),
                }
            )
        return {
            "n_people": len(self.people),
            "people": listed,
            "seed": None if self.seed is None else self.seed.to_dict(self.tracks.views),
            "new_person_views": NEW_PERSON_VIEWS,
            "keypoints_beyond_image_dropped": self.beyond_image,
            "outlier_views_dropped": self.outlier_views_dropped,
            "left_right_swaps_undone": self.left_right_swaps,
            "ambiguous_detections_left_out": self.ambiguous,
            "returning_people": "re-identified by body proportions when clear, "
            "otherwise given a new number",
        }


class _Geometry:
    """Projection and triangulation with the seed's cameras (affine or pinhole)."""

    def __init__(self, cameras: tuple[Any, ...]) -> None:
        self.cameras = cameras
        self.affine = all(isinstance(c, AffineCamera) for c in cameras)
        # the affine models misfit people walking over metres: wider gates
        self.gate, self.new_gate = (
            (GATE_AFFINE, NEW_GATE_AFFINE) if self.affine else (GATE, NEW_GATE)
        )
        if self.affine:
            self.motion = motion_matrix(list(cameras))
            self.offsets = np.stack([c.offset for c in cameras])

    def project(self, points: FloatArray) -> FloatArray:
        """(..., 3) -> (n_views, ..., 2) pixels."""
        if self.affine:
            return np.stack([c.project(points) for c in self.cameras])
        return np.stack([c.project(points) for c in self.cameras])

    def triangulate(self, xy: FloatArray, weights: FloatArray) -> FloatArray:
        """(n_views, n, 2) pixels (NaN not seen), (n_views, n) weights -> (n, 3)."""
        if self.affine:
            from mvfactor.affine.factorization import triangulate_affine

            centred = xy - self.offsets[:, None, :]
            rows = np.concatenate([centred[..., 0], centred[..., 1]])
            observed = ~np.isnan(xy[..., 0])
            return triangulate_affine(self.motion, rows, observed, weights)
        from mvfactor.triangulation import triangulate

        calibrated = [c for c in self.cameras if isinstance(c, CalibratedCamera)]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            out = triangulate(xy[:, None], calibrated, np.clip(weights, 0, 1)[:, None])
        return np.asarray(out[0], dtype=np.float64)


def _sizes(image_size: Any, cameras: Sequence[Any] | None, n_views: int) -> FloatArray | None:
    """(n_views, 2) width and height of each image, pixels; None when not known."""
    if image_size is not None:
        array = np.asarray(image_size, dtype=np.float64)
        if array.shape == (2,):
            array = np.tile(array, (n_views, 1))
        if array.shape != (n_views, 2):
            raise InputError(
                f"Expected `image_size` (width, height) once or once per camera ({n_views}), "
                f"got {image_size!r}."
            )
        return array
    if (
        cameras is not None
        and len(cameras) == n_views
        and all(isinstance(c, CalibratedCamera) for c in cameras)
    ):
        return np.array([c.size for c in cameras], dtype=np.float64)
    return None


def _weighted_median(distance: FloatArray, weight: FloatArray) -> FloatArray:
    """Weighted median along the last axis (NaN distances and 0 weights left out)."""
    weight = np.where(np.isnan(distance), 0.0, weight)
    filled = np.where(np.isnan(distance), np.inf, distance)
    order = np.argsort(filled, axis=-1)
    d = np.take_along_axis(filled, order, axis=-1)
    w = np.take_along_axis(weight, order, axis=-1)
    cumulative = np.cumsum(w, axis=-1)
    total = cumulative[..., -1:]
    index = np.argmax(cumulative >= 0.5 * total, axis=-1)
    out = np.take_along_axis(d, index[..., None], axis=-1)[..., 0]
    return np.where((total[..., 0] > 0) & ((weight > 0).sum(axis=-1) >= 3), out, np.inf)


@dataclass
class _Followed:
    piece: int
    points: FloatArray  # (K, 3) last known position of each keypoint
    last: int
    velocity: FloatArray  # (3,) per frame


def _centroid(points: FloatArray) -> FloatArray:
    """(K, 3) -> (3,): the mean of the keypoints seen (NaN without any)."""
    seen = ~np.isnan(points[:, 0])
    if not seen.any():
        return np.full(3, np.nan)
    return np.asarray(points[seen].mean(axis=0), dtype=np.float64)


def _size3d(points: FloatArray) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        extent = np.nanmax(points, axis=0) - np.nanmin(points, axis=0)
    return float(np.linalg.norm(np.nan_to_num(extent)))


def _check_arguments(detections: Any, new_person_views: Any, min_confidence: float) -> None:
    """Raise InputError on a bad argument of :func:`associate_people`."""
    if not isinstance(detections, Detections):
        raise InputError(f"Expected `detections` to be Detections, got {type(detections)}.")
    if detections.n_views < 2:
        raise InputError(
            f"Expected at least 2 views, got {detections.n_views}: one camera cannot see depth."
        )
    if isinstance(new_person_views, bool) or not isinstance(new_person_views, int):
        raise InputError(f"Expected `new_person_views` an integer, got {new_person_views!r}.")
    if new_person_views < 2:
        raise InputError(f"Expected `new_person_views` of at least 2, got {new_person_views}.")
    if not 0.0 <= min_confidence <= 1.0:
        raise InputError(f"Expected `min_confidence` in [0, 1], got {min_confidence}.")


_Cleaned = tuple[
    FloatArray, FloatArray | None, NDArray[np.int64], NDArray[np.bool_], NDArray[np.int64]
]


def _clean(
    detections: Detections,
    xy: FloatArray,
    confidence: FloatArray | None,
    sizes: FloatArray | None,
) -> _Cleaned:
    """Clean the detections the association starts from, and link their tracklets.

    Keypoints beyond the image (``sizes`` (V, 2), when known) dropped; each camera's
    tracklets (:func:`~mvfactor.people.tracklets.tracklets`); left/right swaps undone
    (:func:`~mvfactor.people.tracklets.left_right_flips`). Returns ``xy``,
    ``confidence``, the tracklets, the swaps undone (V, T, S) and the keypoints dropped
    per camera.
    """
    beyond = np.zeros(detections.n_views, dtype=np.int64)
    if sizes is not None:
        # a keypoint beyond the image was not seen by that camera (a composed or
        # extrapolated one, as cam01's of the Pose2Sim two-person trial): dropped, counted
        limit = sizes[:, None, None, None, :]
        outside = ((xy < 0) | (xy > limit)).any(axis=-1) & ~np.isnan(xy[..., 0])
        beyond = outside.reshape(detections.n_views, -1).sum(axis=1)
        if outside.any():
            xy = xy.copy()
            xy[outside] = np.nan
    identity = detections.identity
    if identity is None:  # Detections always sets it; for the type checker
        identity = np.full(xy.shape[:3], -1, dtype=np.int64)
    mirror = mirror_index(detections.points)
    labels = tracklets(xy, identity, mirror)
    flips = np.zeros(labels.shape, dtype=bool)
    if mirror is not None:
        # a detector's left/right swap, undone where the camera's own track says so
        flips = left_right_flips(xy, labels, mirror)
        if flips.any():
            xy = xy.copy()
            xy[flips] = xy[flips][:, mirror]
            if confidence is not None:
                confidence = confidence.copy()
                confidence[flips] = confidence[flips][:, mirror]
    return xy, confidence, labels, flips, beyond


def _calibrate_on_seed(
    detections: Detections,
    xy: FloatArray,
    confidence: FloatArray | None,
    labels: NDArray[np.int64],
    epipolar_tolerance: float,
    camera: str,
    image_size: Any,
    reconstruct_options: Mapping[str, Any] | None,
) -> tuple[Seed, Any]:
    """Choose the seed people and calibrate the cameras on them alone.

    :func:`~mvfactor.people.epipolar.choose_seed`, then
    :func:`~mvfactor.pipeline.reconstruct` on the seed's tracks: returns the seed and
    that Reconstruction.

    ``xy`` (V, T, S, K, 2) and ``confidence`` the cleaned detections, ``labels`` their
    tracklets (V, T, S); the rest as :func:`associate_people`.
    """
    from mvfactor.pipeline import reconstruct

    seed = choose_seed(xy, labels, detections.views, epipolar_tolerance)
    masked = Detections(xy, confidence, views=detections.views, points=detections.points)
    seed_tracks = masked.slot_tracks(seed.slots)
    if seed.extra:  # people linking the cameras the first does not reach
        parts = [seed_tracks, *(masked.slot_tracks(slots) for slots in seed.extra)]
        confidences = [part.confidence for part in parts]
        seed_tracks = Tracks(
            np.concatenate([part.xy for part in parts], axis=2),
            None
            if any(c is None for c in confidences)
            else np.concatenate([c for c in confidences if c is not None], axis=2),
            views=detections.views,
            points=person_points(range(1, len(parts) + 1), detections.points),
            frames=detections.frames,
            fps=detections.fps,
        )
    options = dict(reconstruct_options or {})
    if image_size is not None:
        options["image_size"] = image_size
    with warnings.catch_warnings():  # the final reconstruction says it, once
        warnings.filterwarnings("ignore", WRONG_MODEL, DegenerateDataWarning)
        seed_fit = reconstruct(seed_tracks, camera=camera, **options)
    return seed, seed_fit


def associate_people(
    detections: Detections,
    *,
    camera: str = "weak-perspective",
    image_size: tuple[int, int] | None = None,
    min_confidence: float = 0.0,
    epipolar_tolerance: float = EPIPOLAR_TOLERANCE,
    new_person_views: int = NEW_PERSON_VIEWS,
    reconstruct_options: Mapping[str, Any] | None = None,
    cameras: Sequence[Any] | None = None,
) -> Association:
    """Associate every person's detections across cameras and over time, calibration-free.

    Parameters
    ----------
    detections : Detections
        Several people per camera, in any order (see :class:`Detections`).
    camera : str
        The camera model the cameras are calibrated with on the seed person
        (:func:`mvfactor.reconstruct.reconstruct`'s ``camera``).
    image_size : (width, height), optional
        For ``camera="perspective"``, as :func:`~mvfactor.reconstruct.reconstruct`
        (one for all cameras or one per camera). With it (or with calibrated
        ``cameras``, their sizes), keypoints beyond the image are dropped as not seen,
        and counted (``Association.beyond_image``).
    min_confidence : float
        Detections below it count as not seen, everywhere.
    epipolar_tolerance : float
        The largest relative epipolar residual of the best matching pair of 2-D tracks
        (:data:`~mvfactor.people.epipolar.EPIPOLAR_TOLERANCE`).
    new_person_views : int
        Cameras that must agree on unassigned detections to start a new person
        (:data:`NEW_PERSON_VIEWS`; at most the number of cameras). 2 also finds people
        only two cameras see, at the risk of "ghosts" where two people's epipolar
        lines cross.
    reconstruct_options : mapping, optional
        Further arguments of :func:`~mvfactor.reconstruct.reconstruct` for the seed's
        calibration.
    cameras : sequence of AffineCamera or CalibratedCamera, optional
        Cameras to associate with instead of calibrating on a seed (e.g. those of
        everyone reconstructed from a first association: a second pass); ``camera``,
        ``image_size``, ``epipolar_tolerance`` and ``reconstruct_options`` are then
        not used.

    Returns
    -------
    Association
        The associated tracks (reconstruct them for the 3-D of everyone), the people
        and what each detection was given to.

    Raises
    ------
    InputError
        No person consistent across cameras (the message says why), fewer than two
        views, or a bad argument.
    """
    _check_arguments(detections, new_person_views, min_confidence)
    xy = detections.xy
    confidence = detections.confidence
    if confidence is None and min_confidence > 0.0:
        warnings.warn(
            f"min_confidence {min_confidence} does nothing: the detections have no "
            "confidence values.",
            InputWarning,
            stacklevel=2,
        )
    if confidence is not None and min_confidence > 0:
        low = confidence < min_confidence
        xy = xy.copy()
        xy[low] = np.nan
    xy, confidence, labels, flips, beyond = _clean(
        detections, xy, confidence, _sizes(image_size, cameras, detections.n_views)
    )
    weight = np.ones(xy.shape[:4]) if confidence is None else np.nan_to_num(confidence, nan=1.0)
    weight = np.where(np.isnan(xy[..., 0]), 0.0, weight)

    seed: Seed | None = None
    seed_fit = None
    if cameras is None:
        seed, seed_fit = _calibrate_on_seed(
            detections, xy, confidence, labels, epipolar_tolerance, camera, image_size,
            reconstruct_options,
        )  # fmt: skip
        cameras = seed_fit.cameras
    elif len(cameras) != detections.n_views or not all(
        isinstance(c, AffineCamera | CalibratedCamera) for c in cameras
    ):
        raise InputError(
            f"Expected `cameras` to be {detections.n_views} AffineCamera or CalibratedCamera "
            f"(one per view, e.g. a Reconstruction's), got {len(cameras)}."
        )
    geometry = _Geometry(tuple(cameras))

    assignment, is_part, pieces, piece_present, ambiguous = _follow(
        xy, weight, geometry, detections.points, min(new_person_views, detections.n_views)
    )
    owner = join_pieces(pieces)
    # people: owners with enough frames, numbered by first appearance
    frames_of: dict[int, NDArray[np.bool_]] = {}
    for index, who in enumerate(owner):
        frames_of[who] = (
            frames_of.get(who, np.zeros(detections.n_frames, dtype=bool)) | (piece_present[index])
        )
    kept = [who for who in sorted(frames_of, key=lambda w: pieces[w].first)]
    kept = [who for who in kept if frames_of[who].sum() >= MIN_FRAMES]
    number = {who: n for n, who in enumerate(kept, start=1)}
    piece_number = np.array([number.get(owner[i], 0) for i in range(len(pieces))] + [0])
    final = np.where(assignment >= 0, piece_number[assignment], 0)

    n_people = len(kept)
    out, out_conf = _gather(xy, confidence, final, is_part, n_people)
    # pinhole cameras only: the affine models misfit people by 5-10 % of their size,
    # structured (most far from the image centre), and good views would go (measured:
    # 3 people at 16 m, weak perspective, 3-D error 31 -> 41 mm with it)
    dropped = (
        _drop_outlier_views(geometry, out, out_conf) if n_people and not geometry.affine else 0
    )
    people = tuple(range(1, n_people + 1))
    n_views, n_frames = xy.shape[:2]
    tracks = Tracks(
        out.reshape(n_views, n_frames, -1, 2),
        None if out_conf is None else out_conf.reshape(n_views, n_frames, -1),
        views=detections.views,
        points=person_points(people, detections.points),
        frames=detections.frames,
        fps=detections.fps,
    )
    present = np.stack([frames_of[who] for who in kept]) if kept else np.zeros((0, n_frames), bool)
    return Association(
        tracks=tracks,
        people=people,
        assignment=final.astype(np.int64),
        present=present,
        seed=seed,
        seed_reconstruction=seed_fit,
        beyond_image=dict(zip(detections.views, (int(n) for n in beyond), strict=True)),
        outlier_views_dropped=dropped,
        left_right_swaps=int(flips.sum()),
        ambiguous=ambiguous,
    )


def _gather(
    xy: FloatArray,
    confidence: FloatArray | None,
    final: NDArray[np.int64],
    part: NDArray[np.bool_],
    n_people: int,
) -> tuple[FloatArray, FloatArray | None]:
    """Each person's detections: (V, T, n_people, K, 2) pixels and (V, T, n_people, K).

    The parts of a person (``part`` (V, T, S), :func:`_parts`) fill only the keypoints
    its own detection in that camera and frame lacks.
    """
    n_views, n_frames, _, n_points = xy.shape[:4]
    out = np.full((n_views, n_frames, n_people, n_points, 2), np.nan)
    out_conf = None if confidence is None else np.full(out.shape[:4], np.nan)
    for chosen in (~part, part):
        v, t, s = np.nonzero((final > 0) & chosen)
        p = final[v, t, s] - 1
        fill = np.isnan(out[v, t, p, :, 0]) & ~np.isnan(xy[v, t, s, :, 0])  # (n, K)
        out[v, t, p] = np.where(fill[..., None], xy[v, t, s], out[v, t, p])
        if out_conf is not None and confidence is not None:
            out_conf[v, t, p] = np.where(fill, confidence[v, t, s], out_conf[v, t, p])
    if out_conf is not None:
        out_conf[np.isnan(out[..., 0])] = np.nan
    return out, out_conf


def _drop_outlier_views(geometry: _Geometry, xy: FloatArray, confidence: FloatArray | None) -> int:
    """Leave out, in place, the views of a keypoint that are gross outliers.

    ``xy`` (n_views, n_frames, n_people, n_points, 2) pixels, ``confidence`` the same
    without the last axis (NaN set where a view is left out). Each person's keypoints
    are triangulated with ``geometry``'s cameras. A keypoint is suspect when a view
    reprojects beyond :data:`OUTLIER_FACTOR` times the median reprojection error of that
    person (all views, frames and keypoints). Seen by three or more views, it is
    triangulated again without each view in turn, and the view whose absence leaves the
    others fitting best is left out (as Pose2Sim does; the view reprojecting worst in
    the fit of all is often a good one that the outlier pulled away), while the others
    still disagree, :data:`OUTLIER_PASSES` times. Seen by two views that disagree that
    much, both are left out: which one is wrong cannot be told (measured on the Pose2Sim
    two-person trial: a nose seen by two cameras 30-120 px apart triangulated 2 m from
    the head). Returns the number of detections left out.
    """
    n_views = xy.shape[0]
    shape = xy.shape[1:4]
    flat = xy.reshape(n_views, -1, 2)  # a view of xy: edits reach the caller's array
    conf = None if confidence is None else confidence.reshape(n_views, -1)
    person = np.broadcast_to(np.arange(shape[1])[None, :, None], shape).reshape(-1)

    def fit(keep: NDArray[np.bool_], columns: Any = slice(None)) -> FloatArray:
        """(V, n) reprojection errors of the views ``keep`` (V, n) of ``columns``."""
        mine = flat[:, columns]
        weights = np.ones(keep.shape) if conf is None else np.nan_to_num(conf[:, columns], nan=1.0)
        weights = np.where(keep, np.clip(weights, 1e-6, None), 0.0)
        points = geometry.triangulate(np.where(keep[..., None], mine, np.nan), weights)
        error = np.linalg.norm(geometry.project(points) - mine, axis=-1)
        return np.asarray(np.where(keep, error, np.nan), dtype=np.float64)

    seen = ~np.isnan(flat[..., 0])
    error = fit(seen)
    scale = np.full(shape[1], np.inf)
    for p in range(shape[1]):
        if np.isfinite(error[:, person == p]).any():
            scale[p] = float(np.nanmedian(error[:, person == p]))
    limit = OUTLIER_FACTOR * scale[person]  # (N,)
    dropped = 0
    for _ in range(OUTLIER_PASSES):
        seen = ~np.isnan(flat[..., 0])
        suspect = np.max(np.where(seen, error, -1.0), axis=0) > limit
        pair = suspect & (seen.sum(axis=0) == 2)
        many = np.flatnonzero(suspect & (seen.sum(axis=0) >= 3))
        flat[:, pair] = np.nan
        if conf is not None:
            conf[:, pair] = np.nan
        dropped += 2 * int(pair.sum())
        if many.size == 0:
            break
        # each view left out in turn: how well the others then fit
        rest = np.full((n_views, many.size), np.inf)
        for v in range(n_views):
            keep = seen[:, many].copy()
            keep[v] = False
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                others = np.nanmax(fit(keep, many), axis=0)
            rest[v] = np.where(seen[v, many], np.nan_to_num(others, nan=np.inf), np.inf)
        leave = np.argmin(rest, axis=0)
        flat[leave, many] = np.nan
        if conf is not None:
            conf[leave, many] = np.nan
        dropped += int(many.size)
        error = fit(~np.isnan(flat[..., 0]))
    return dropped + _drop_off_body(geometry, flat, conf, shape)


def _drop_off_body(
    geometry: _Geometry, flat: FloatArray, conf: FloatArray | None, shape: tuple[int, ...]
) -> int:
    """Leave out (in place) the keypoints that triangulate far from their body.

    ``flat`` (V, n_frames * n_people * n_points, 2). A keypoint farther from the median
    of its person's keypoints in that frame than :data:`OFF_BODY` times the person's
    usual reach (the median over frames of the farthest keypoint's distance) is left out
    in every view: two views can agree on a wrong point along their epipolar line.
    """
    seen = ~np.isnan(flat[..., 0])
    weights = np.ones(seen.shape) if conf is None else np.nan_to_num(conf, nan=1.0)
    points = geometry.triangulate(flat, np.where(seen, np.clip(weights, 1e-6, None), 0.0))
    points = points.reshape(*shape, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        centre = np.nanmedian(points, axis=2, keepdims=True)
        distance = np.linalg.norm(points - centre, axis=-1)  # (T, P, K)
        reach = np.nanmedian(np.nanmax(distance, axis=2), axis=0)  # (P,)
    far = np.nan_to_num(distance, nan=0.0) > OFF_BODY * np.nan_to_num(reach, nan=np.inf)[:, None]
    far = far.reshape(-1) & seen.any(axis=0)
    flat[:, far] = np.nan
    if conf is not None:
        conf[:, far] = np.nan
    return int(seen[:, far].sum())


def _follow(
    xy: FloatArray,
    weight: FloatArray,
    geometry: _Geometry,
    names: tuple[str, ...],
    new_views: int,
) -> tuple[NDArray[np.int64], NDArray[np.bool_], list[Piece], list[NDArray[np.bool_]], int]:
    """Follow every person frame by frame: the piece of each detection (V, T, S), -1 none.

    Also returns which detections are parts of a person (:func:`_parts`; (V, T, S)
    bool), the pieces, each piece's frames, and the detections left out as ambiguous
    (affine cameras only: within :data:`AMBIGUOUS_RATIO` of fitting two people, or a
    person fitting two of them).
    """
    from mvfactor.skeletons import skeleton_for

    n_views, n_frames, n_slots, n_points = xy.shape[:4]
    _, bones = skeleton_for(names)
    assignment = np.full((n_views, n_frames, n_slots), -1, dtype=np.int64)
    part = np.zeros(assignment.shape, dtype=bool)
    ambiguous = 0
    pieces: list[Piece] = []
    present: list[NDArray[np.bool_]] = []
    followed: list[_Followed] = []
    bone_index = np.array(bones, dtype=np.intp).reshape(-1, 2)
    for t in range(n_frames):
        frame_xy = xy[:, t]  # (V, S, K, 2)
        frame_w = weight[:, t]
        detected = frame_w.sum(axis=-1) > 0  # (V, S)
        followed = [f for f in followed if t - f.last <= MAX_GAP]
        taken = np.zeros((n_views, n_slots), dtype=bool)
        chosen = np.full((len(followed), n_views), -1, dtype=np.int64)
        if followed:
            predicted = np.stack([f.points + f.velocity * (t - f.last) for f in followed])
            projected = geometry.project(predicted)  # (V, A, K, 2)
            gate = geometry.gate * detection_sizes(projected)  # (V, A)
            for v in range(n_views):
                slots = np.flatnonzero(detected[v])
                if slots.size == 0:
                    continue
                d = np.linalg.norm(projected[v][:, None] - frame_xy[v, slots][None], axis=-1)
                cost = _weighted_median(d, np.broadcast_to(frame_w[v, slots][None], d.shape))
                big = np.where(cost <= gate[v][:, None], cost, 1e12)
                rows, cols = linear_sum_assignment(big)
                for r, c in zip(rows, cols, strict=True):
                    if big[r, c] >= 1e12:
                        continue
                    if geometry.affine and _ambiguous(big, r, c):
                        ambiguous += 1  # left to nobody rather than perhaps the wrong one
                        continue
                    chosen[r, v] = slots[c]
                    taken[v, slots[c]] = True
            points3d = _triangulate_chosen(geometry, frame_xy, frame_w, chosen)
            # drop a camera that disagrees with the others, when 3+ see the person
            reprojected = geometry.project(points3d)
            for a in range(len(followed)):
                views = np.flatnonzero(chosen[a] >= 0)
                if views.size < 3:
                    continue
                errors = []
                for w in views.tolist():
                    d = np.linalg.norm(reprojected[w, a] - frame_xy[w, chosen[a, w]], axis=-1)
                    errors.append(
                        float(_weighted_median(d[None], frame_w[w, chosen[a, w]][None])[0])
                    )
                worst = int(np.argmax(errors))
                # the person's size in that image as projected, not the detection's (a
                # partly hidden person's detection is smaller)
                limit = geometry.gate * float(detection_sizes(reprojected[views[worst], a]))
                if errors[worst] > limit:
                    taken[views[worst], chosen[a, views[worst]]] = False
                    chosen[a, views[worst]] = -1
            points3d = _triangulate_chosen(geometry, frame_xy, frame_w, chosen)
            for a, f in enumerate(followed):
                views = np.flatnonzero(chosen[a] >= 0)
                if views.size < 2 or np.isnan(points3d[a, :, 0]).all():
                    for w in views.tolist():
                        taken[w, chosen[a, w]] = False
                    continue
                _update(f, points3d[a], t, pieces, present, bone_index)
                assignment[views, t, chosen[a, views]] = f.piece
            # each keypoint where last seen (now, or before when not triangulated now)
            latest = np.stack([f.points if f.last == t else f.points * np.nan for f in followed])
            for v, slot, a in _parts(geometry, frame_xy, frame_w, detected & ~taken, chosen,
                                     latest):  # fmt: skip
                assignment[v, t, slot] = followed[a].piece
                part[v, t, slot] = taken[v, slot] = True
        # leftovers: new people
        for group, points in _new_groups(
            geometry, frame_xy, frame_w, detected & ~taken, new_views
        ):
            piece = Piece(t, t, _centroid(points), _centroid(points), _size3d(points))
            pieces.append(piece)
            present.append(np.zeros(n_frames, dtype=bool))
            f = _Followed(len(pieces) - 1, points.copy(), t, np.zeros(3))
            _update(f, points, t, pieces, present, bone_index)
            followed.append(f)
            for v, slot in group:
                assignment[v, t, slot] = f.piece
    return assignment, part, pieces, present, ambiguous


def _parts(
    geometry: _Geometry,
    frame_xy: FloatArray,
    frame_w: FloatArray,
    free: NDArray[np.bool_],
    chosen: NDArray[np.int64],
    points3d: FloatArray,
) -> list[tuple[int, int, int]]:
    """Leftover detections that are parts of a followed person: ``(view, slot, person)``.

    A detector splits one person into two detections (the upper body and the legs), or
    finds only one or two keypoints of a person mostly hidden: the per-camera
    assignment gives each person one detection, and the rest is left over. A leftover
    detection ``free`` (V, S) is a part of followed person ``a`` (``points3d`` (A, K, 3),
    each keypoint where it was last triangulated, NaN for people not triangulated in
    this frame; ``chosen`` (A, V) its detections) when every keypoint
    it holds reprojects within :data:`PART_GATE` of that person's size in the image,
    at least one of them is one the person's chosen detection in that camera lacks,
    and the next nearest person is :data:`PART_RATIO` times farther (a wrist between
    two people is nobody's).
    """
    found: list[tuple[int, int, int]] = []
    if not free.any() or not len(points3d):
        return found
    projected = geometry.project(points3d)  # (V, A, K, 2)
    sizes = detection_sizes(projected)  # (V, A)
    for v, slot in zip(*np.nonzero(free), strict=True):
        seen = frame_w[v, slot] > 0  # (K,)
        d = np.linalg.norm(projected[v][:, seen] - frame_xy[v, slot][seen][None], axis=-1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            worst = np.where(np.isnan(d).any(axis=1), np.inf, np.max(d, axis=1)) / sizes[v]
        worst = np.nan_to_num(worst, nan=np.inf)
        order = np.argsort(worst)
        a = int(order[0])
        if worst[a] > PART_GATE or (worst.size > 1 and worst[order[1]] < PART_RATIO * worst[a]):
            continue
        mine = chosen[a, v]
        lacks = seen if mine < 0 else seen & (frame_w[v, mine] <= 0)
        if lacks.any():
            found.append((int(v), int(slot), a))
    return found


def _ambiguous(cost: FloatArray, row: int, column: int) -> bool:
    """Whether detection ``column`` fits another person, or person ``row`` another detection.

    Within :data:`AMBIGUOUS_RATIO` of the chosen pair's cost (``cost`` gated: 1e12
    beyond the gate).
    """
    best = cost[row, column]
    others = np.concatenate([np.delete(cost[:, column], row), np.delete(cost[row], column)])
    return bool((others < 1e12).any() and others.min() < AMBIGUOUS_RATIO * max(best, 1e-9))


def _update(
    f: _Followed,
    points: FloatArray,
    t: int,
    pieces: list[Piece],
    present: list[NDArray[np.bool_]],
    bones: NDArray[np.intp],
) -> None:
    piece = pieces[f.piece]
    centre = _centroid(points)
    if t > f.last:
        # the median displacement of the keypoints seen then and now: the centroid of the
        # keypoints seen would jump when some are hidden
        moved = points - f.points
        seen_both = ~np.isnan(moved[:, 0])
        if seen_both.sum() >= 3:
            step = np.median(moved[seen_both], axis=0) / (t - f.last)
            f.velocity = 0.5 * f.velocity + 0.5 * step
    seen = ~np.isnan(points[:, 0])
    f.points = np.where(seen[:, None], points, f.points)
    f.last = t
    piece.last = t
    if np.isfinite(centre).all():
        piece.last_centroid = centre
    piece.size = max(piece.size, _size3d(points))
    if bones.size and len(piece.lengths) < 400:
        piece.lengths.append(np.linalg.norm(points[bones[:, 0]] - points[bones[:, 1]], axis=-1))
    present[f.piece][t] = True


def _triangulate_chosen(
    geometry: _Geometry, frame_xy: FloatArray, frame_w: FloatArray, chosen: NDArray[np.int64]
) -> FloatArray:
    """Triangulate the people of ``chosen`` (A, V) slots together: (A, K, 3)."""
    n_people, n_views = chosen.shape
    n_points = frame_xy.shape[2]
    xy = np.full((n_views, n_people, n_points, 2), np.nan)
    w = np.zeros((n_views, n_people, n_points))
    a, v = np.nonzero(chosen >= 0)
    xy[v, a] = frame_xy[v, chosen[a, v]]
    w[v, a] = frame_w[v, chosen[a, v]]
    xy[w <= 0] = np.nan
    out = geometry.triangulate(xy.reshape(n_views, -1, 2), w.reshape(n_views, -1))
    return out.reshape(n_people, n_points, 3)


def _new_groups(
    geometry: _Geometry,
    frame_xy: FloatArray,
    frame_w: FloatArray,
    free: NDArray[np.bool_],
    min_views: int,
) -> list[tuple[list[tuple[int, int]], FloatArray]]:
    """Return groups of free detections (one per camera) consistent in ``min_views`` views."""
    n_views = frame_xy.shape[0]
    free = free.copy()
    groups: list[tuple[list[tuple[int, int]], FloatArray]] = []
    while True:
        candidates = [(v, int(s)) for v in range(n_views) for s in np.flatnonzero(free[v])]
        pairs = [
            (a, b) for i, a in enumerate(candidates) for b in candidates[i + 1 :] if a[0] != b[0]
        ]
        if not pairs or len({v for v, _ in candidates}) < min_views:
            return groups
        chosen = np.full((len(pairs), n_views), -1, dtype=np.int64)
        for index, ((va, sa), (vb, sb)) in enumerate(pairs):
            chosen[index, va], chosen[index, vb] = sa, sb
        points = _triangulate_chosen(geometry, frame_xy, frame_w, chosen)
        projected = geometry.project(points)  # (V, n_pairs, K, 2)
        gate = geometry.new_gate * detection_sizes(projected)  # (V, n_pairs)
        best: tuple[int, float, list[tuple[int, int]]] | None = None
        for index, (first, second) in enumerate(pairs):
            group = [first, second]
            costs = []
            for v, s in group:
                d = np.linalg.norm(projected[v, index] - frame_xy[v, s], axis=-1)
                costs.append(float(_weighted_median(d[None], frame_w[v, s][None])[0]))
            if max(costs) > gate[group[0][0], index] or max(costs) > gate[group[1][0], index]:
                continue
            for v in range(n_views):
                if v in (first[0], second[0]):
                    continue
                slots = np.flatnonzero(free[v])
                if slots.size == 0:
                    continue
                d = np.linalg.norm(projected[v, index][None] - frame_xy[v, slots], axis=-1)
                cost = _weighted_median(d, frame_w[v, slots])
                k = int(np.argmin(cost))
                if cost[k] <= gate[v, index]:
                    group.append((v, int(slots[k])))
                    costs.append(float(cost[k]))
            key = (len(group), -float(np.mean(costs)))
            if best is None or key > (best[0], best[1]):
                best = (len(group), -float(np.mean(costs)), group)
        if best is None or best[0] < min_views:
            return groups
        group = best[2]
        mine = np.full((1, n_views), -1, dtype=np.int64)
        for v, s in group:
            mine[0, v] = s
        points = _triangulate_chosen(geometry, frame_xy, frame_w, mine)[0]
        # every member must agree with the group's own triangulation
        reprojected = geometry.project(points)
        limits = geometry.new_gate * detection_sizes(reprojected)
        agree = []
        for v, s in group:
            d = np.linalg.norm(reprojected[v] - frame_xy[v, s], axis=-1)
            agree.append(float(_weighted_median(d[None], frame_w[v, s][None])[0]) <= limits[v])
        if not all(agree):
            # not a person: leave the pair that started it out of later searches
            free[group[0][0], group[0][1]] = False
            continue
        for v, s in group:
            free[v, s] = False
        groups.append((group, points))
