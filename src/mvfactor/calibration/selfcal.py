r"""Perspective cameras from the subject alone: self-calibration by bundle adjustment.

Lab cameras a few metres from a person are not affine; the weak-perspective
factorization leaves errors of centimetres. It is, however, the ideal start for the full
pinhole model, which this package fits to every observation:

    (x, y, z) = R_f X + t_f,   x' = x / z,  y' = y / z,  r^2 = x'^2 + y'^2
    u = f_f x' (1 + k1 r^2 + k2 r^4) + c_x,   v = f_f y' (1 + k1 r^2 + k2 r^4) + c_y

(OpenCV's model, shown here with its radial terms only; :mod:`~mvfactor.calibration.pinhole`
has all of it: tangential p1 p2, k3, aspect ratio and skew. The cameras are returned as
:class:`~mvfactor.io.calibration.CalibratedCamera`.) The steps:

1. **Start** (:func:`pinhole_from_affine`): each weak-perspective camera ``s_f R_f[:2]``
   with image offset ``o_f`` becomes a pinhole camera with the same rotation, focal length
   ``f0`` (a guess: the larger image side), distance ``Z_f = f0 / s_f`` to the world
   origin, and translation ``t_f = ((o_f - c) Z_f / f0, Z_f)``; the points are the
   factorization's.
2. **The mirror**: the affine start cannot tell the motion from its mirror image (depth
   reversed); perspective can. Both starts are adjusted for a few iterations and the one
   with the lower cost is kept; the ratio of the two costs says how clearly it won. From
   the wrong one the adjustment drifts towards the affine limit (focal lengths of tens of
   thousands of pixels) and stalls (see ``NOTES.md``).
3. **Bundle adjustment** (:func:`bundle_adjust`) of the rotations, translations, focal
   lengths (per camera, or one shared), optionally principal points, distortion, aspect
   and skew (``"auto"``: chosen by the data, :mod:`~mvfactor.calibration.selection`), and
   the 3-D points of a well-spread subset of frames (:func:`calibration_frames`), with
   ``scipy.optimize.least_squares`` (trust region, sparse Jacobian pattern), a Huber loss
   on the reprojection error in pixels, and residuals weighted by the square root of the
   detection confidence. Optionally the body itself adds a constraint: the distance
   between the two ends of each bone stays the same over the recording (one unknown
   length per bone).
4. The cameras fixed, every frame is triangulated (:func:`mvfactor.triangulation.triangulate`),
   so the cost grows linearly with the number of frames.

What the result cannot know: the world's position, orientation and scale (a similarity
transform; :mod:`mvfactor.world` fixes them by convention or from a known length).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.calibration.bundle import HUBER_PX, PRINCIPAL_PRIOR_PX, BundleResult, bundle_adjust
from mvfactor.calibration.pinhole import Intrinsics, PinholeParameters
from mvfactor.calibration.selection import (
    ModelStep,
    automatic_base,
    choose_model,
    residual_scale,
)
from mvfactor.calibration.start import pinhole_from_affine
from mvfactor.calibration.uncertainty import CameraUncertainty, camera_uncertainty
from mvfactor.cameras import nearest_rotation
from mvfactor.errors import DegenerateDataWarning, FactorizationError
from mvfactor.io.calibration import CalibratedCamera

__all__ = [
    "AFFINE_LIMIT",
    "MAX_CALIBRATION_FRAMES",
    "PROBE_ITERATIONS",
    "SelfCalibration",
    "calibration_frames",
    "self_calibrate",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

#: At most this many frames calibrate the cameras; the others are triangulated after.
MAX_CALIBRATION_FRAMES = 150
#: A focal length beyond this many times the image size is the affine limit: the
#: perspective effects are too weak to measure (or the mirror start was wrong).
AFFINE_LIMIT = 20.0
#: Iterations of each mirror hypothesis before the better one is chosen.
PROBE_ITERATIONS = 5
#: At most this many re-adjustments with the principal points' prior weakened to the
#: residual scale (each while it still halves): exact data need two or three.
PRIOR_ROUNDS = 3


def calibration_frames(observed: BoolArray, limit: int = MAX_CALIBRATION_FRAMES) -> IntArray:
    """Pick at most ``limit`` frames, spread over the recording, to calibrate on.

    Parameters
    ----------
    observed : (F, n_frames, n_points) bool array
    limit : int

    Returns
    -------
    (k,) int array
        Sorted frame indices: the recording cut into ``limit`` equal spans, and from each
        the frame with the most points seen by two or more views (ties: the earliest), so
        that the subset covers the whole motion and skips frames where the subject is
        mostly hidden.

    """
    n_frames = observed.shape[1]
    useful = np.count_nonzero(np.count_nonzero(observed, axis=0) >= 2, axis=1)
    if n_frames <= limit:
        return np.flatnonzero(useful > 0)
    edges = np.linspace(0, n_frames, limit + 1).round().astype(np.intp)
    picks = [
        int(start) + int(np.argmax(useful[start:stop]))
        for start, stop in zip(edges[:-1], edges[1:], strict=True)
        if stop > start
    ]
    picks_array = np.unique(np.asarray(picks, dtype=np.intp))
    return picks_array[useful[picks_array] > 0]


@dataclass(frozen=True, eq=False)
class SelfCalibration:
    """Cameras calibrated from the subject, and how they were found.

    Attributes
    ----------
    cameras : tuple of CalibratedCamera
        One per view, in OpenCV's conventions, in the world of the bundle adjustment
        (arbitrary position, orientation and scale).
    frames : (k,) int array
        The frames (indices into the tracks) the cameras were calibrated on.
    mirror_costs : (2,) array
        The bundle adjustment's cost after :data:`PROBE_ITERATIONS` iterations from the
        affine start as it is, and from its mirror image.
    mirrored : bool
        True when the mirror image of the affine start won.
    bundle : BundleResult
        The final bundle adjustment.
    principal_point_estimated : bool
        True when the principal points were estimated (no image size, or asked for).
    uncertainty : CameraUncertainty or None
        The cameras' standard deviations at the solution
        (:func:`~mvfactor.calibration.uncertainty.camera_uncertainty`).
    model : Intrinsics
        The intrinsics estimated (with ``"auto"``: those the data chose).
    model_steps : tuple of ModelStep
        With ``"auto"``: each step tried, what it gave and whether it was kept
        (:mod:`mvfactor.calibration.selection`).

    """

    cameras: tuple[CalibratedCamera, ...]
    frames: IntArray
    mirror_costs: FloatArray
    mirrored: bool
    bundle: BundleResult
    principal_point_estimated: bool
    uncertainty: CameraUncertainty | None = None
    model: Intrinsics = Intrinsics()
    model_steps: tuple[ModelStep, ...] = ()

    @property
    def mirror_cost_ratio(self) -> float:
        """Cost of the rejected mirror hypothesis over the kept one's (>= 1; large: clear)."""
        kept = self.mirror_costs[int(self.mirrored)]
        other = self.mirror_costs[1 - int(self.mirrored)]
        return float(other / kept) if kept > 0 else float("inf")

    def to_dict(self) -> dict[str, object]:
        """Return a JSON-ready description for ``summary.json``."""
        bundle = self.bundle
        extra: dict[str, object] = {}
        if self.uncertainty is not None:
            extra["uncertainty"] = self.uncertainty.to_list()
        return {
            "calibration_frames": len(self.frames),
            "mirror": {
                "cost_as_factorized": float(self.mirror_costs[0]),
                "cost_mirrored": float(self.mirror_costs[1]),
                "kept": "mirrored" if self.mirrored else "as factorized",
                "cost_ratio": self.mirror_cost_ratio,
                "note": "both depth orders of the affine start were adjusted for "
                f"{PROBE_ITERATIONS} iterations; the one perspective fits better was kept. "
                "A ratio near 1 means the data barely tell the motion from its mirror "
                "image.",
            },
            "bundle_adjustment": {
                "iterations": bundle.n_iterations,
                "max_iterations": bundle.max_iterations,
                "converged": bundle.converged,
                "stop": bundle.stop,
                "rms_px": bundle.rms_px,
            },
            "principal_point_estimated": self.principal_point_estimated,
            "model": {
                "distortion": self.model.distortion,
                "principal_point": bool(self.model.principal_point),
                "aspect": self.model.aspect,
                "skew": self.model.skew,
                "steps": [step.to_dict() for step in self.model_steps],
            },
            "intrinsics": [
                {
                    "name": camera.name,
                    "focal_px": float(camera.matrix[0, 0]),
                    "principal_point_px": camera.matrix[:2, 2].tolist(),
                    "k1": float(camera.distortions[0]),
                    "k2": float(camera.distortions[1]),
                    "distortions": camera.distortions.tolist(),
                    "aspect": float(camera.matrix[1, 1] / camera.matrix[0, 0]),
                    "skew_px": float(camera.matrix[0, 1]),
                }
                for camera in self.cameras
            ],
            **extra,
        }


def self_calibrate(
    xy: FloatArray,
    confidence: FloatArray | None,
    affine_rotations: FloatArray,
    affine_scales: FloatArray,
    affine_offsets: FloatArray,
    affine_points: FloatArray,
    *,
    views: tuple[str, ...],
    image_sizes: list[tuple[int, int]] | None = None,
    intrinsics: Intrinsics | None = None,
    bones: tuple[tuple[int, int], ...] = (),
    bone_weight: float = 1.0,
    max_frames: int = MAX_CALIBRATION_FRAMES,
    max_iterations: int = 200,
    huber_px: float = HUBER_PX,
    known_intrinsics: tuple[FloatArray, FloatArray] | None = None,
) -> SelfCalibration:
    """Calibrate pinhole cameras from a weak-perspective factorization of the same tracks.

    Parameters
    ----------
    xy : (F, n_frames, n_points, 2) array
        The detections, pixels, NaN where not seen.
    confidence : (F, n_frames, n_points) array or None
        Their weights (NaN or None count as 1).
    affine_rotations, affine_scales, affine_offsets : arrays (F, 3, 3), (F,), (F, 2)
        The metric weak-perspective cameras of the factorization.
    affine_points : (n_frames, n_points, 3) array
        The factorization's points (NaN where none).
    views : tuple of str
        Camera names.
    image_sizes : list of (width, height), optional
        Per camera. Without them the principal points are estimated (starting from the
        centre of each camera's detections), and a warning says so.
    intrinsics : Intrinsics, optional
        Which intrinsics to estimate; default :class:`Intrinsics` ().
    bones : tuple of (int, int)
        Point pairs of constant distance (see :func:`bundle_adjust`); default none.
    bone_weight : float
    max_frames : int
        At most this many frames calibrate the cameras (:func:`calibration_frames`).
    max_iterations : int
    huber_px : float
        Huber threshold of the reprojection error, pixels.
    known_intrinsics : ((F,) array, (F, 2) array), optional
        Focal lengths and principal points (pixels) of cameras whose intrinsics are known
        (``xy`` then ideal, undistorted pixels): the start uses them instead of a guess,
        and with ``intrinsics.fixed`` they stay.

    Returns
    -------
    SelfCalibration

    Raises
    ------
    FactorizationError
        When no frame has points seen by two views.

    """
    intrinsics = Intrinsics() if intrinsics is None else intrinsics
    weights = np.ones(xy.shape[:3]) if confidence is None else np.nan_to_num(confidence, nan=1.0)
    weights = np.where(np.isnan(xy[..., 0]), 0.0, weights)
    observed = weights > 0
    frames = calibration_frames(observed, max_frames)
    if frames.size == 0:
        raise FactorizationError("No frame has a point seen by two views: nothing to calibrate.")
    estimate_principal: bool | str = intrinsics.principal_point
    if image_sizes is None:
        estimate_principal = True
        warnings.warn(
            "No image size given: the principal points are estimated from the detections, "
            "which determine them poorly; give the image size (--image-size W H) to fix them "
            "at the image centre.",
            DegenerateDataWarning,
            stacklevel=3,
        )
        low = np.nanmin(xy, axis=(1, 2))
        high = np.nanmax(xy, axis=(1, 2))
        principal = 0.5 * (low + high)
        sizes = np.maximum(2.0 * high, 1.0)
    else:
        sizes = np.array(image_sizes, dtype=np.float64)
        principal = (sizes - 1.0) / 2.0  # OpenCV: pixel centres at integers
    focal_guess: float | FloatArray = float(np.max(sizes))
    if known_intrinsics is not None:
        focal_guess = np.asarray(known_intrinsics[0], dtype=np.float64)
        principal = np.asarray(known_intrinsics[1], dtype=np.float64)
    model = replace(intrinsics, principal_point=estimate_principal)
    # without the image size the start (the detections' centre) is a guess: a weak prior
    principal_prior = PRINCIPAL_PRIOR_PX if image_sizes is not None else float(np.max(sizes))
    sub_xy = xy[:, frames]
    sub_weights = weights[:, frames]
    start_points = affine_points[frames]
    reflect = np.array([1.0, 1.0, -1.0])

    model, steps = automatic_base(model)  # "auto": start simple, grow below

    def adjust(
        start: PinholeParameters,
        points: FloatArray,
        model: Intrinsics = model,
        sigma_px: float = huber_px,
        **options: Any,
    ) -> BundleResult:
        return bundle_adjust(
            start,
            points,
            sub_xy,
            sub_weights,
            model,
            bones=bones,
            bone_weight=bone_weight,
            bias_px=model.keypoint_offsets_px,
            # a prior against data of scale sigma: it weakens as they fit better
            principal_prior_px=principal_prior * huber_px / min(max(sigma_px, 1e-6), huber_px),
            principal_centre=principal,
            huber_px=huber_px,
            **options,
        )

    probes = []
    for mirrored in (False, True):
        flip = reflect if mirrored else np.ones(3)
        rotations = nearest_rotation(
            np.stack(
                [
                    affine_rotations[:, 0] * flip,
                    affine_rotations[:, 1] * flip,
                    np.cross(affine_rotations[:, 0] * flip, affine_rotations[:, 1] * flip),
                ],
                axis=1,
            )
        )
        start = pinhole_from_affine(
            rotations, affine_scales, affine_offsets, principal, focal_guess
        )
        probes.append(
            adjust(
                start,
                start_points * flip,
                max_iterations=PROBE_ITERATIONS,
                description="mirror test, " + ("mirrored" if mirrored else "as factorized"),
            )
        )
    costs = np.array([probe.cost for probe in probes])
    mirrored = bool(costs[1] < costs[0])
    probe = probes[int(mirrored)]
    bundle = adjust(probe.cameras, probe.points, max_iterations=max_iterations)

    def readjust(result: BundleResult, candidate: Intrinsics, iterations: int = 0) -> BundleResult:
        return adjust(
            result.cameras,
            result.points,
            candidate,
            sigma_px=_residual_scale(result, sub_xy, sub_weights),
            max_iterations=iterations or max_iterations,
        )

    bundle, model, chosen = choose_model(
        readjust, bundle, model, steps, sub_xy, sub_weights, sizes, huber_px
    )
    # the principal points' prior weakens as the data fit better: again while they do
    scale = _residual_scale(bundle, sub_xy, sub_weights)
    for _ in range(PRIOR_ROUNDS if model.principal_point else 0):
        if not scale < huber_px:
            break
        bundle = readjust(bundle, model)
        scale, previous = _residual_scale(bundle, sub_xy, sub_weights), scale
        if not scale < 0.5 * previous:
            break
    limit = AFFINE_LIMIT * float(np.max(sizes))
    if np.any(bundle.cameras.focal > limit):
        warnings.warn(
            "The focal lengths came out beyond "
            f"{AFFINE_LIMIT:.0f} times the image size (the affine limit): the perspective "
            "effects in these detections are too weak to calibrate the cameras (subject "
            "far or small). Use the weak-perspective camera model.",
            DegenerateDataWarning,
            stacklevel=3,
        )
    size_list = [(int(w), int(h)) for w, h in np.round(sizes)]
    cameras = bundle.cameras.to_cameras(views, size_list)
    uncertainty = camera_uncertainty(
        bundle,
        sub_xy,
        sub_weights,
        model,
        views,
        huber_px=huber_px,
        principal_prior_px=principal_prior if model.principal_point else None,
    )
    return SelfCalibration(
        cameras=cameras,
        frames=frames,
        mirror_costs=costs,
        mirrored=mirrored,
        bundle=bundle,
        principal_point_estimated=bool(model.principal_point),
        uncertainty=uncertainty,
        model=model,
        model_steps=tuple(chosen),
    )


def _residual_scale(result: BundleResult, xy: FloatArray, weights: FloatArray) -> float:
    """Robust scale (pixels per axis) of an adjustment's reprojection errors."""
    seen = (weights > 0) & np.isfinite(xy[..., 0]) & np.isfinite(result.points[None, ..., 0])
    view, frame, point = np.nonzero(seen)
    image = result.cameras.project(result.points[frame, point], view) - xy[view, frame, point]
    return residual_scale(image)
