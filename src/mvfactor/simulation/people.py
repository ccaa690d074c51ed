"""Several people walking through each other's lines of sight in the lab, seen by detectors.

:func:`simulate_people` puts up to five subjects of :mod:`mvfactor.simulation.script`
in the lab of :func:`~mvfactor.simulation.simulate_lab`, walking back and forth along
lines that cross, and returns what per-camera 2-D detectors give: keypoints hidden
behind other people (:func:`~mvfactor.simulation.visibility.hidden_by_others`), the
damage of :mod:`mvfactor.simulation.damage`, the detections of each frame in a random
order of slots, and each camera's own 2-D track numbers with identity switches, with
the truth of which slot is whom.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.people.detections import Detections
from mvfactor.simulation.cameras import MAX_VIEWS, LabRig, lab_cameras
from mvfactor.simulation.checks import (
    check_count,
    check_image_size,
    check_non_negative,
    check_positive,
    check_seed,
)
from mvfactor.simulation.damage import DetectorDamage, confidences, gross_errors, occlusion_mask
from mvfactor.simulation.lab import CENTRE_HEIGHT
from mvfactor.simulation.markers import MAX_POINTS, MIN_POINTS, lab_points
from mvfactor.simulation.script import lab_trajectories
from mvfactor.simulation.visibility import hidden_by_others
from mvfactor.tracks import Tracks

__all__ = ["PEOPLE_HEIGHTS", "PeopleSimulation", "simulate_people"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: Statures (metres) of the simulated people, in order: distinct enough (4 % apart or
#: more) for their segment lengths to tell them apart.
PEOPLE_HEIGHTS = (1.62, 1.78, 1.70, 1.88, 1.55)


@dataclass(frozen=True, eq=False)
class PeopleSimulation:
    """A simulated recording of several people walking through each other's sight lines.

    Attributes
    ----------
    detections : Detections
        What per-camera detectors give: ``xy`` (n_views, n_frames, n_people, n_points,
        2) pixels, the slots of each frame in a random order, NaN where a keypoint is
        not detected (hidden by another person, outside the image, missing) and in
        empty slots; confidences as :func:`~mvfactor.simulation.lab.simulate_lab`'s;
        ``identity`` -1 or each camera's own 2-D tracks (see :func:`simulate_people`).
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
    of :func:`~mvfactor.simulation.script.lab_motion` (person p starting ``4 p`` seconds
    into it, so they do different things) while walking back and forth along a straight
    line through the middle of the room, ``amplitude`` metres either way; the lines cross
    near the centre at angles spread over half a turn, so the people pass in front of
    each other in every camera. The cameras are those of
    :func:`~mvfactor.simulation.lab.simulate_lab`, placed all around at about
    ``distance`` from the centre.

    The damage, in order: a keypoint is **hidden** when another, nearer person's body
    covers it in that camera (:data:`~mvfactor.simulation.visibility.BODY_RADIUS` around
    the image of each bone); keypoints outside an image are not detected; then Gaussian
    noise of ``noise_px``, ``missing`` of the detections removed in blocks of
    ``block_frames`` frames, and ``outliers`` moved by U(``outlier_px``) pixels
    (confidence U(0.2, 0.6) instead of U(0.7, 1)). A person with no keypoint left in a
    camera and frame has no detection there. The detections of each frame fill its
    slots in a random order.

    Parameters
    ----------
    n_people : int
        1 to 5.
    n_views, n_points, n_frames, fps, focal, k1_max, noise_px, missing, block_frames, \
outliers, outlier_px
        As :func:`~mvfactor.simulation.lab.simulate_lab` (``n_points`` 15 to 100).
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
    n_people = check_count(n_people, "n_people", 1, len(PEOPLE_HEIGHTS))
    n_views = check_count(n_views, "n_views", 2, MAX_VIEWS)
    n_points = check_count(n_points, "n_points", MIN_POINTS, MAX_POINTS)
    n_frames = check_count(n_frames, "n_frames", 1, 10**7)
    fps = check_positive(fps, "fps")
    distance = check_positive(distance, "distance")
    focal = check_positive(focal, "focal")
    size = check_image_size(image_size)
    amplitude = check_non_negative(amplitude, "amplitude")
    k1_max = check_non_negative(k1_max, "k1_max")
    damage = DetectorDamage.checked(noise_px, missing, block_frames, outliers, outlier_px)
    if identities not in ("tracks", "none"):
        raise InputError(f"Expected `identities` 'tracks' or 'none', got {identities!r}.")
    switches = check_count(switches, "switches", 0, 10**6)
    seed = check_seed(seed)
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(7)]
    camera_rng, path_rng, noise_rng, missing_rng, outlier_rng, confidence_rng, slot_rng = rngs
    present = _presence(away, n_people, n_frames)

    heights = np.array(PEOPLE_HEIGHTS[:n_people])
    points3d = _walking_people(heights, n_frames, fps, n_points, amplitude, path_rng)
    centre = np.array([0.0, 0.0, CENTRE_HEIGHT * float(heights.mean())])
    rig = LabRig(n_views, distance, focal, 0.15, 30.0, k1_max, size)
    cameras = lab_cameras(camera_rng, rig, centre)
    clean, depth = _projected(cameras, points3d)
    hidden = np.stack(
        [
            hidden_by_others(clean[v], depth[v], float(camera.matrix[0, 0]), present)
            for v, camera in enumerate(cameras)
        ]
    )
    inside = (clean >= 0.0).all(axis=-1) & (clean < np.array(size)).all(axis=-1) & (depth > 0.1)
    seen = inside & ~hidden & present[None, :, :, None]
    xy, confidence, detected = _damaged(
        clean, seen, damage, (noise_rng, missing_rng, outlier_rng, confidence_rng)
    )
    track = _camera_tracks(detected, identities == "tracks", switches, slot_rng)
    slots = _into_slots(xy, confidence, track, detected, slot_rng)
    truth = points3d.copy()
    truth[~present] = np.nan
    views = tuple(camera.name for camera in cameras)
    names, _ = lab_points(n_points)
    detections = Detections(slots[0], slots[1], slots[2], views=views, points=names, fps=fps)
    return PeopleSimulation(
        detections=detections,
        points3d=truth,
        cameras=cameras,
        slot_person=slots[3],
        present=present,
        hidden=hidden,
        heights=heights,
    )


def _presence(away: tuple[tuple[int, int, int], ...], n_people: int, n_frames: int) -> BoolArray:
    """(n_people, n_frames) bool: True while present, from the checked ``away`` entries."""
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
    return present


def _walking_people(
    heights: FloatArray,
    n_frames: int,
    fps: float,
    n_points: int,
    amplitude: float,
    rng: np.random.Generator,
) -> FloatArray:
    """(n_people, n_frames, n_points, 3) metres: person p's script from ``4 p`` s, walked."""
    n_people = len(heights)
    paths = _walk_paths(n_people, n_frames, fps, amplitude, rng)
    points3d = np.empty((n_people, n_frames, n_points, 3))
    for p in range(n_people):
        points3d[p] = lab_trajectories(n_frames, fps, n_points, float(heights[p]), 4.0 * p)
        points3d[p, ..., :2] += paths[p][:, None, :]
    return points3d


def _projected(
    cameras: tuple[CalibratedCamera, ...], points3d: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(n_views, n_people, n_frames, n_points, 2) clean pixels and (...) depths, metres."""
    clean = np.stack([camera.project(points3d) for camera in cameras])
    depth = np.stack(
        [points3d @ camera.rotation_matrix[2] + camera.translation[2] for camera in cameras]
    )
    return clean, depth


def _damaged(
    clean: FloatArray,
    seen: BoolArray,
    damage: DetectorDamage,
    rngs: tuple[np.random.Generator, ...],
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Damage the clean pixels of the keypoints ``seen``; NaN where not detected.

    ``clean`` (V, P, T, K, 2) and ``seen`` (V, P, T, K); ``rngs`` are the noise, missing,
    outlier and confidence streams. Returns by camera, frame and person: ``xy``
    (V, T, P, K, 2), ``confidence`` (V, T, P, K) and ``detected`` (V, T, P), True
    where the person has a keypoint left.
    """
    noise_rng, missing_rng, outlier_rng, confidence_rng = rngs
    n_views, n_people, n_frames, n_points = seen.shape
    layout = (n_views, n_frames, n_people * n_points)
    xy = clean + damage.noise_px * noise_rng.standard_normal(clean.shape)
    flat_xy = np.moveaxis(xy, 1, 2).reshape(*layout, 2)
    removed = occlusion_mask(missing_rng, layout, damage.missing, damage.block_frames)
    flat_seen = np.moveaxis(seen, 1, 2).reshape(layout) & ~removed
    candidates = np.flatnonzero(flat_seen)
    chosen, step = gross_errors(outlier_rng, candidates, damage.outliers, damage.outlier_px)
    outlier = np.zeros(layout, dtype=bool)
    outlier.flat[chosen] = True
    moved = flat_xy.reshape(-1, 2)
    moved[chosen] += step
    confidence = confidences(confidence_rng, outlier)
    flat_xy[~flat_seen] = np.nan
    confidence[~flat_seen] = np.nan
    by_person = (n_views, n_frames, n_people, n_points)
    detected = np.asarray(flat_seen.reshape(by_person).any(axis=-1), dtype=bool)
    return flat_xy.reshape(*by_person, 2), confidence.reshape(by_person), detected


def _camera_tracks(
    detected: BoolArray, numbered: bool, switches: int, rng: np.random.Generator
) -> IntArray:
    """(n_views, n_frames, n_people) each camera's 2-D track numbers, -1 where none.

    With ``numbered``: a new number whenever a person comes back after a frame without a
    detection, then ``switches`` identity switches per camera (two people exchange their
    numbers from a random frame on). Without: -1 everywhere.
    """
    n_views, n_frames, n_people = detected.shape
    track = np.full((n_views, n_frames, n_people), -1, dtype=np.int64)
    if numbered:
        for v in range(n_views):
            counter = 0
            for p in range(n_people):
                starts = detected[v, :, p] & ~np.concatenate([[False], detected[v, :-1, p]])
                numbers = counter + np.cumsum(starts) - 1
                counter += int(starts.sum())
                track[v, :, p] = np.where(detected[v, :, p], numbers, -1)
            for _ in range(switches if n_people > 1 else 0):
                frame = int(rng.integers(n_frames // 4, max(n_frames // 4 + 1, n_frames)))
                a, b = rng.choice(n_people, size=2, replace=False)
                tail = track[v, frame:, a].copy()
                track[v, frame:, a] = track[v, frame:, b]
                track[v, frame:, b] = tail
    return track


def _into_slots(
    xy: FloatArray,
    confidence: FloatArray,
    track: IntArray,
    detected: BoolArray,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray, IntArray, IntArray]:
    """Shuffle the detections of every camera and frame into its slots.

    Returns the slots' ``xy`` (V, T, P, K, 2), ``confidence`` (V, T, P, K), track
    numbers (V, T, P) and the person each slot holds (V, T, P), -1 and NaN in the
    empty slots at the end.
    """
    n_views, n_frames, n_people = detected.shape
    out_xy = np.full(xy.shape, np.nan)
    out_conf = np.full(confidence.shape, np.nan)
    out_identity = np.full((n_views, n_frames, n_people), -1, dtype=np.int64)
    slot_person = np.full((n_views, n_frames, n_people), -1, dtype=np.int64)
    order = np.argsort(rng.random((n_views, n_frames, n_people)), axis=-1)
    for v in range(n_views):
        for t in range(n_frames):
            people = order[v, t][detected[v, t, order[v, t]]]
            count = people.size
            out_xy[v, t, :count] = xy[v, t, people]
            out_conf[v, t, :count] = confidence[v, t, people]
            out_identity[v, t, :count] = track[v, t, people]
            slot_person[v, t, :count] = people
    return out_xy, out_conf, out_identity, slot_person
