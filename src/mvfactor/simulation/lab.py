"""A seeded motion lab: a human moving in place, filmed by real (perspective, distorted) cameras.

:mod:`mvfactor.simulation.paper` rebuilds the paper's experiment (three identical,
undistorted cameras, 15 points, a few seconds at 10 Hz). :func:`simulate_lab`
simulates a modern capture session instead, to test self-calibration against a
known truth:

- **The subject** (:func:`~mvfactor.simulation.script.lab_motion`) is the skeleton of
  :mod:`mvfactor.simulation.body` moving in place for the whole recording, the script
  of :mod:`mvfactor.simulation.script`, while it turns slowly about the vertical.
- **The points** are the 15 joint centres followed by markers rigidly attached to the
  11 body segments (:mod:`mvfactor.simulation.markers`).
- **The cameras** stand all around the subject at about ``distance`` from the centre
  :data:`CENTRE_HEIGHT` ``* height`` above the origin, at 1 to 2.5 m above the floor,
  look at that centre and are nearly level. Each has its own focal length, principal
  point and radial distortion k1; they are
  :class:`~mvfactor.io.calibration.CalibratedCamera` objects
  (:func:`~mvfactor.simulation.cameras.lab_cameras`), and the pixels are made by their
  :meth:`~mvfactor.io.calibration.CalibratedCamera.project` (OpenCV's model), so the
  truth is exactly the model that produced the data.
- **The damage** (:mod:`mvfactor.simulation.damage`): Gaussian pixel noise, detections
  missing in occlusion-like blocks of frames, and gross outliers with a lower
  confidence.

World frame in metres, Z up, X the subject's forward direction at the first frame, Y
to its left, origin on the floor below the pelvis at the first frame; images with x
to the right and y down from the top-left corner, pixel centres at whole numbers
(OpenCV), so the image ``(width, height)`` spans ``[0, width) x [0, height)`` and its
centre is ``((width - 1) / 2, (height - 1) / 2)``.

Same arguments, same output, bit for bit: the cameras, the noise, the missing
detections, the outliers and the confidences come from five independent streams
spawned from ``np.random.default_rng``'s ``SeedSequence(seed)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.simulation.body import POINT_INDEX
from mvfactor.simulation.cameras import LabRig, lab_cameras
from mvfactor.simulation.checks import (
    check_count,
    check_non_negative,
    check_positive,
    check_seed,
)
from mvfactor.simulation.damage import DetectorDamage, confidences, gross_errors, occlusion_mask
from mvfactor.simulation.markers import (
    MAX_POINTS,
    MIN_POINTS,
    SEGMENTS,
    lab_points,
    lab_skeleton_edges,
)
from mvfactor.simulation.script import lab_trajectories
from mvfactor.tracks import Tracks

__all__ = ["CENTRE_HEIGHT", "LabSimulation", "simulate_lab"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Height of the point the cameras look at, as a fraction of the subject's height
#: (the middle of the motion's vertical extent, ankles to raised hands).
CENTRE_HEIGHT = 0.55


@dataclass(frozen=True, eq=False)
class LabSimulation:
    """A simulated lab recording with its ground truth.

    Attributes
    ----------
    tracks : Tracks
        The damaged 2-D detections: ``xy`` (n_views, n_frames, n_points, 2) in
        pixels, NaN where missing; ``confidence`` in U(0.7, 1) for clean
        detections, U(0.2, 0.6) for outliers, NaN where missing; views ``"cam1"``
        ... , the point names of :func:`~mvfactor.simulation.markers.lab_points`,
        frames ``0 .. n_frames - 1`` and ``fps``.
    points3d : (n_frames, n_points, 3) array
        The true positions in world metres.
    cameras : tuple of CalibratedCamera
        The true cameras, in the order of the views.
    clean_xy : (n_views, n_frames, n_points, 2) array
        The noise-free projections ``camera.project(points3d)``, all inside the
        images.
    skeleton_edges : tuple of (int, int)
        Rigid links, as pairs of point indices: the 14 bones of
        :data:`~mvfactor.simulation.body.SKELETON_EDGES` first, then one per marker, from a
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

    The motion is :func:`~mvfactor.simulation.script.lab_motion`. The cameras:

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
    rig = LabRig.checked(
        n_views,
        distance,
        focal,
        focal_spread,
        principal_offset,
        k1_max,
        image_size,
        k2_max,
        tangential_max,
    )
    n_points = check_count(n_points, "n_points", MIN_POINTS, MAX_POINTS)
    n_frames = check_count(n_frames, "n_frames", 1, 10**7)
    fps = check_positive(fps, "fps")
    damage = DetectorDamage.checked(noise_px, missing, block_frames, outliers, outlier_px)
    height = check_positive(height, "height")
    seed = check_seed(seed)
    camera_seed = seed if camera_seed is None else check_seed(camera_seed)
    start_time = check_non_negative(start_time, "start_time")

    points3d = lab_trajectories(n_frames, fps, n_points, height, start_time)
    centre = np.array([0.0, 0.0, CENTRE_HEIGHT * height])
    return _film(points3d, fps, centre, rig, damage, seed, camera_seed)


def _film(
    points3d: FloatArray,
    fps: float,
    centre: FloatArray,
    rig: LabRig,
    damage: DetectorDamage,
    seed: int,
    camera_seed: int,
) -> LabSimulation:
    """Film the (n_frames, n_points, 3) motion with the rig's cameras aimed at ``centre``.

    The cameras come from stream 0 of ``SeedSequence(camera_seed)``, the damage from
    streams 1-4 of ``SeedSequence(seed)``; the arguments have been checked.
    """
    n_frames, n_points = points3d.shape[:2]
    camera_rng = np.random.default_rng(np.random.SeedSequence(camera_seed).spawn(5)[0])
    cameras = lab_cameras(camera_rng, rig, centre)
    clean_xy = _clean_pixels(cameras, points3d, rig.image_size)
    xy, confidence, removed, outlier = _damaged(clean_xy, damage, seed, rig.image_size)
    names, point_segments = lab_points(n_points)
    views = tuple(camera.name for camera in cameras)
    frames = np.arange(n_frames, dtype=np.int64)
    return LabSimulation(
        tracks=Tracks(xy, confidence, views=views, points=names, frames=frames, fps=fps),
        points3d=points3d,
        cameras=cameras,
        clean_xy=clean_xy,
        skeleton_edges=lab_skeleton_edges(n_points),
        segments=_segment_points(point_segments),
        centre=centre,
        missing=removed,
        outlier=outlier,
    )


def _clean_pixels(
    cameras: tuple[CalibratedCamera, ...], points3d: FloatArray, image_size: tuple[int, int]
) -> FloatArray:
    """(n_views, n_frames, n_points, 2) projections; refuse a subject leaving an image."""
    clean_xy = np.stack([camera.project(points3d) for camera in cameras])
    for camera, xy in zip(cameras, clean_xy, strict=True):
        inside = (xy >= 0.0) & (xy < np.array(image_size))  # False for NaN
        if not inside.all():
            raise InputError(
                f"Expected the subject to stay inside the image of every camera, but it "
                f"leaves that of {camera.name}; increase `distance`, reduce `focal` or "
                "enlarge `image_size`."
            )
    return clean_xy


def _damaged(
    clean_xy: FloatArray, damage: DetectorDamage, seed: int, image_size: tuple[int, int]
) -> tuple[FloatArray, FloatArray, BoolArray, BoolArray]:
    """Damage the clean pixels: return (xy, confidence, removed, outlier).

    The noise, the missing blocks, the outliers and the confidences come from streams
    1-4 of ``SeedSequence(seed)`` (stream 0 is the cameras'). An outlier's step is
    reversed when it would leave the image; missing detections are NaN in ``xy`` and
    ``confidence``.
    """
    _, noise_rng, missing_rng, outlier_rng, confidence_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(5)
    )
    shape = clean_xy.shape[:3]
    xy = clean_xy + damage.noise_px * noise_rng.standard_normal(clean_xy.shape)
    removed = occlusion_mask(missing_rng, shape, damage.missing, damage.block_frames)
    remaining = np.flatnonzero(~removed)
    chosen, step = gross_errors(outlier_rng, remaining, damage.outliers, damage.outlier_px)
    chosen = np.sort(chosen)  # the steps were drawn after the choice, independently of it
    outlier = np.zeros(shape, dtype=bool)
    outlier.flat[chosen] = True
    flat = xy.reshape(-1, 2)  # a view of xy
    start = flat[chosen]
    limit = np.array(image_size)
    leaves = ((start + step < 0.0) | (start + step >= limit)).any(axis=1)
    step[leaves] *= -1.0
    flat[chosen] = start + step
    confidence = confidences(confidence_rng, outlier)
    xy[removed] = np.nan
    confidence[removed] = np.nan
    return xy, confidence, removed, outlier


def _segment_points(point_segments: tuple[str, ...]) -> dict[str, tuple[int, ...]]:
    """For each key of :data:`SEGMENTS`, its joints' indices then its markers'."""
    return {
        name: tuple(POINT_INDEX[joint] for joint in joints)
        + tuple(i for i, segment in enumerate(point_segments) if segment == name)
        for name, joints in SEGMENTS.items()
    }
