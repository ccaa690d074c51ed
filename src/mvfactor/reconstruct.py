"""The main entry point: :func:`reconstruct` and its result, :class:`Reconstruction`."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.cameras import AffineCamera
from mvfactor.cameras import project as project_points
from mvfactor.errors import DegenerateDataWarning, InputError
from mvfactor.factorization import AffineFit, algorithm_r, algorithm_s
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.metric import CAMERA_MODELS as AFFINE_MODELS
from mvfactor.model_check import WRONG_MODEL, perspective_effects
from mvfactor.point_uncertainty import WITH_CAMERAS, PointUncertainty, subject_size
from mvfactor.tracks import Tracks, as_tracks

__all__ = ["ALGORITHMS", "CAMERA_MODELS", "Reconstruction", "length_unit", "reconstruct"]

#: ``camera=``: the affine models of the factorization, and the full pinhole model.
CAMERA_MODELS = (*AFFINE_MODELS, "perspective")

FloatArray = NDArray[np.float64]

ALGORITHMS = ("S", "R")

_UNITS = {
    "orthographic": "pixel: the cameras are orthographic with unit scale, so one 3-D unit "
    "is one image pixel",
    "weak-perspective": "arbitrary: one 3-D unit is one pixel at the cameras' mean scale "
    "(the mean of s_f^2 is 1); the true size is not recoverable",
    "perspective": "arbitrary: one 3-D unit is the mean distance of the cameras from the "
    "subject; images alone cannot tell the true size (give a known length)",
    "calibrated": "those of the calibration file's translations (metres in Pose2Sim's, the "
    "board's unit, often millimetres, in anipose's)",
}


def length_unit(units: str) -> str:
    """Return what to write after a length of a reconstruction whose ``units`` are these.

    ``units`` is :attr:`Reconstruction.units`: ``"m (...)"`` (a metric world) gives
    ``"m"``, and likewise ``"cm"``, ``"mm"``; the orthographic model's pixels ``"px"``;
    the perspective model's arbitrary scale ``"x the cameras' mean distance"`` (its one
    unit); any other arbitrary scale ``"arbitrary units"``; a given calibration's world
    ``"calibration units"`` (the file's, which it may not state).
    """
    head = units.split(" ", 1)[0].rstrip(":")
    if head in ("m", "cm", "mm"):
        return head
    if units == _UNITS["orthographic"]:
        return "px"
    if units == _UNITS["perspective"]:
        return "x the cameras' mean distance"
    if units.startswith("arbitrary"):
        return "arbitrary units"
    return "calibration units"


def _ambiguities(
    camera: str, first_view: str, robust: bool = False, placement: tuple[str, ...] = ()
) -> tuple[str, ...]:
    if camera == "calibrated":
        return ("none beyond the calibration's: the world frame and unit are the file's",)
    if camera == "perspective":
        return (
            "rotation and translation: the world axes are those of camera "
            f"{first_view!r} (x right, y down, z along its viewing direction) and the origin "
            "the centroid of the points, by convention (see the output's world frame)",
            "scale: arbitrary unless a known length or the subject's height is given; "
            "the shape, the focal lengths and the cameras' relative positions are not",
            "mirror: resolved by perspective (see calibration.mirror in the summary for "
            "how clearly)",
        )
    origin = (
        "translation: the origin is the centroid of the reconstructed points"
        if robust
        else "translation: the origin is the centroid of the points seen by every view over "
        "all frames (the paper's Eq. 2)"
    )
    notes = [
        f"rotation: the world axes are those of camera {first_view!r} (x right, y down in its "
        "image, z along its viewing direction) by convention; the true orientation of the "
        "world (which way is up) is not recoverable from affine cameras",
        origin,
        f"mirror: the reflection z -> -z in camera {first_view!r}'s frame (depth reversal), "
        "with the cameras reflected alike, gives exactly the same images; the result may be "
        "the mirror image of the true motion",
    ]
    if camera == "weak-perspective":
        notes.insert(2, "scale: arbitrary (see units); only ratios of lengths are meaningful")
    return (*notes, *placement)


@dataclass(frozen=True, eq=False)
class Reconstruction:
    """The 3-D motion and cameras recovered by :func:`reconstruct`.

    Attributes
    ----------
    points3d : (n_frames, n_points, 3) array
        3-D points in the world frame (see ``ambiguities``), NaN where a point
        could not be reconstructed (seen by fewer than two views).
    cameras : tuple of AffineCamera, or of CalibratedCamera
        One per view, in the input's order: affine cameras for the orthographic and
        weak-perspective models, pinhole cameras (OpenCV's model) for ``"perspective"``
        and a given calibration.
    singular_values : array
        Of the centred measurement matrix W, (min(2F, PT),) for Algorithm S;
        of every W(t), (n_frames, min(2F, P)), for Algorithm R.
    residual_rms : float
        The rank-3 residual: RMS over the entries of the centred measurement
        matrices of the points seen by every view, pixels.
    reprojection_rms : (n_views,) array
        Per camera, the RMS distance (pixels) between each observed point and
        the reprojection of its 3-D point. For Algorithm S the part of the points
        seen by every view is computed from the Gram matrix, accurate to about
        1e-8 of the image spread (so about 1e-6 px, not 0, for exact data).
    n_reprojected : (n_views,) int array
        The observations those errors are computed over.
    algorithm, camera_model : str
    views, points : tuple of str
    frames : (n_frames,) int array
    fps : float or None
    n_observations : int
        Detections in the input (after ``min_confidence``).
    n_complete_columns : int
        (frame, point) pairs seen by every view: those the factorization used.
    raw_points3d : (n_frames, n_points, 3) array or None
        Algorithm R only: each frame in its own coordinate frame, as the paper's
        Algorithm R returns it (before the frames are aligned).
    frame_transforms : (n_frames, 3, 3) array or None
        Algorithm R only: ``points3d[t] = raw_points3d[t] @ frame_transforms[t].T``.
    metric_forced : int
        How many metric upgrades (1 for S, frames for R) had to be forced.
    observation_status : (n_views, n_frames, n_points) int8 array or None
        The robust Algorithm S only (see :mod:`mvfactor.robust`): for every observation
        0 not seen, 1 used, 2 down-weighted, 3 rejected as an outlier, 4 alone (the only
        view of its point).
    withheld : (n_frames, n_points) bool array or None
        The robust Algorithm S only: points seen by two or more views but left out
        because their views disagree (a gross error that cannot be located).
    robust_sigma : float or None
        The robust standard deviation of the reprojection residuals, pixels per axis.
    calibration : dict or None
        Perspective model: how the cameras were calibrated (mirror test, bundle
        adjustment, intrinsics), JSON-ready.
    world : dict or None
        Set by :func:`mvfactor.world.to_world`: how the world frame and scale were chosen.
    point_uncertainty : PointUncertainty or None
        Every returned point's standard deviation (:mod:`mvfactor.point_uncertainty`),
        in the result's units; None where it was not computed (Algorithm R, the Dask
        backend).
    people : tuple of int or None
        Several people (``--people all``): their numbers, from 1. The points are then
        every person's keypoints, person-major, labelled ``"N:keypoint"``
        (:mod:`mvfactor.people.layout`). None for one subject.
    units : str
    ambiguities : tuple of str
        What the data cannot determine.
    perspective_effects : dict or None
        Affine models, Algorithm S: the perspective left in the residuals and whether the
        affine model misfits (:func:`mvfactor.model_check.perspective_effects`).

    """

    points3d: FloatArray
    cameras: tuple[AffineCamera, ...] | tuple[CalibratedCamera, ...]
    singular_values: FloatArray
    residual_rms: float
    reprojection_rms: FloatArray
    n_reprojected: NDArray[np.int64]
    algorithm: str
    camera_model: str
    views: tuple[str, ...]
    points: tuple[str, ...]
    frames: NDArray[np.int64]
    fps: float | None
    n_observations: int
    n_complete_columns: int
    raw_points3d: FloatArray | None
    frame_transforms: FloatArray | None
    metric_forced: int
    units: str
    ambiguities: tuple[str, ...]
    observation_status: NDArray[np.int8] | None = None
    withheld: NDArray[np.bool_] | None = None
    robust_sigma: float | None = None
    calibration: dict[str, Any] | None = None
    world: dict[str, Any] | None = None
    people: tuple[int, ...] | None = None
    perspective_effects: dict[str, Any] | None = None
    point_uncertainty: PointUncertainty | None = None

    def __post_init__(self) -> None:
        uncertainty = self.point_uncertainty
        if uncertainty is not None and uncertainty.sigma.shape != self.points3d.shape[:2]:
            raise ValueError(
                f"point_uncertainty.sigma has shape {uncertainty.sigma.shape}, expected "
                f"{self.points3d.shape[:2]} (the points3d's frames and points): replace it "
                "(or set it to None) with the points."
            )

    @property
    def n_reconstructed(self) -> int:
        """(frame, point) pairs with a 3-D point."""
        return int(np.count_nonzero(~np.isnan(self.points3d[..., 0])))

    @property
    def n_left_out(self) -> int:
        """(frame, point) pairs without one (NaN in ``points3d``)."""
        return int(self.points3d[..., 0].size) - self.n_reconstructed

    def reproject(self) -> FloatArray:
        """Return the 3-D points projected into every camera, (n_views, n_frames, n_points, 2)."""
        return project_any(self.cameras, self.points3d)

    def summary(self) -> dict[str, Any]:
        """Return what ``summary.json`` holds: a JSON-ready description of the result."""
        sv = self.singular_values
        summary: dict[str, Any] = {
            "algorithm": self.algorithm,
            "camera_model": self.camera_model,
            "n_views": len(self.views),
            "n_frames": len(self.frames),
            "n_points": len(self.points),
            "views": list(self.views),
            "points": list(self.points),
            "fps": self.fps,
            "units": self.units,
            "ambiguities": list(self.ambiguities),
        }
        if sv.ndim == 1:
            summary["singular_values"] = sv.tolist()
        else:
            summary["singular_values_median_over_frames"] = np.nanmedian(sv, axis=0).tolist()
        summary.update(
            {
                "rank3_residual_rms_px": self.residual_rms,
                "reprojection_error_px": {
                    view: {"rms": float(rms), "n_observations": int(n)}
                    for view, rms, n in zip(
                        self.views, self.reprojection_rms, self.n_reprojected, strict=True
                    )
                },
                "counts": {
                    "observations": self.n_observations,
                    "observations_used": int(self.n_reprojected.sum()),
                    "complete_columns": self.n_complete_columns,
                    "points_reconstructed": self.n_reconstructed,
                    "points_left_out": self.n_left_out,
                },
                "metric_upgrade_forced": self.metric_forced,
            }
        )
        if self.people:
            summary["people"] = self._people_summary(self.people)
        if self.point_uncertainty is not None:
            summary["points3d"] = {
                "uncertainty": self.point_uncertainty.summary(self.points, self.units)
            }
        if self.calibration is not None:
            summary["calibration"] = self.calibration
        if self.perspective_effects is not None:
            summary["perspective_effects"] = self.perspective_effects
        if self.world is not None:
            summary["world"] = self.world
        if self.observation_status is not None and self.withheld is not None:
            from mvfactor.robust import ALONE, DOWN_WEIGHTED, REJECTED, USED

            status = self.observation_status
            summary["robust"] = {
                "sigma_px": self.robust_sigma,
                "observations_used": int(np.count_nonzero(status == USED)),
                "observations_down_weighted": int(np.count_nonzero(status == DOWN_WEIGHTED)),
                "observations_rejected": int(np.count_nonzero(status == REJECTED)),
                "observations_alone": int(np.count_nonzero(status == ALONE)),
                "points_withheld": int(np.count_nonzero(self.withheld)),
                "note": "rejected: beyond 5 robust standard deviations; alone: the only "
                "view of its point; withheld: seen by 2+ views that disagree, so the "
                "wrong one cannot be told",
            }
        return summary

    def _people_summary(self, numbers: tuple[int, ...]) -> dict[str, Any]:
        """Per person: the frames where any of its points is reconstructed, and counts."""
        n_people = len(numbers)
        n_frames = len(self.frames)
        present = ~np.isnan(self.points3d[..., 0]).reshape(n_frames, n_people, -1)
        people: dict[str, Any] = {}
        for index, person in enumerate(numbers):
            frames = self.frames[present[:, index].any(axis=1)]
            people[str(person)] = {
                "frames": _runs(frames),
                "n_frames": int(frames.size),
                "points_reconstructed": int(np.count_nonzero(present[:, index])),
            }
        return people


def _runs(frames: NDArray[np.int64]) -> list[list[int]]:
    """Increasing frame numbers as runs of consecutive ones, [[first, last], ...]."""
    if frames.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(frames) != 1)
    starts = np.r_[frames[0], frames[breaks + 1]]
    ends = np.r_[frames[breaks], frames[-1]]
    return [[int(a), int(b)] for a, b in zip(starts, ends, strict=True)]


def project_any(
    cameras: tuple[AffineCamera, ...] | tuple[CalibratedCamera, ...], points3d: FloatArray
) -> FloatArray:
    """Project (n_frames, n_points, 3) points into every camera: (n_views, ..., 2) pixels."""
    affine = [camera for camera in cameras if isinstance(camera, AffineCamera)]
    if len(affine) == len(cameras):
        return project_points(affine, points3d)
    return np.stack([camera.project(points3d) for camera in cameras])


def _check_choice(value: str, choices: tuple[str, ...], name: str) -> str:
    if value not in choices:
        raise InputError(
            f"Expected `{name}` to be one of {', '.join(map(repr, choices))}, got {value!r}."
        )
    return value


def reconstruct(
    tracks: Tracks | ArrayLike,
    algorithm: str = "S",
    camera: str = "weak-perspective",
    confidence: ArrayLike | None = None,
    *,
    min_confidence: float = 0.0,
    robust: bool | None = None,
    image_size: tuple[int, int] | Sequence[tuple[int, int]] | None = None,
    distortion: str = "none",
    shared_intrinsics: bool | str = "auto",
    refine_principal_point: bool | str = False,
    bones: Sequence[tuple[str, str]] | None = None,
    calibration: Sequence[CalibratedCamera] | None = None,
    accept_poor_calibration: bool = False,
    intrinsics: Sequence[CalibratedCamera] | None = None,
    refine_aspect: bool = False,
    refine_skew: bool = False,
) -> Reconstruction:
    """Recover 3-D motion and cameras from 2-D tracks, by factorization.

    The affine models are the paper's factorization. ``camera="perspective"`` starts
    from the weak-perspective factorization and calibrates pinhole cameras by bundle
    adjustment (:mod:`mvfactor.calibration`), then triangulates every frame with them
    (:func:`mvfactor.triangulation.triangulate`). With ``calibration`` the cameras are
    given and every frame is triangulated with them.

    Parameters
    ----------
    tracks : Tracks or (n_views, n_frames, n_points, 2) array_like
        Pixel coordinates of every point in every view and frame (x right,
        y down), NaN where not seen. The views must be synchronised.
        A Dask array (or :class:`mvfactor.chunked.ChunkedTracks`), chunked along the
        frames, is processed block by block and ``points3d`` comes back as a Dask array
        (:mod:`mvfactor.chunked`).
    algorithm : {"S", "R"}
        ``"S"`` (default): one factorization of all frames together (the paper's
        Algorithm S, Eq. 4-5), one common frame for the whole motion.
        ``"R"``: one factorization per frame (Algorithm R, Eq. 1-3), the frames
        then aligned onto a common reference by orthogonal Procrustes.
    camera : {"weak-perspective", "orthographic", "perspective"}
        The camera model. ``"weak-perspective"`` (scaled orthography) allows each
        camera its own scale, as cameras at different distances have;
        ``"orthographic"`` (the paper) assumes one scale for all; ``"perspective"`` the
        pinhole model with focal lengths, principal points and radial distortion,
        calibrated from the tracks (best for cameras within a few metres).
    confidence : (n_views, n_frames, n_points) array_like, optional
        Detection confidence in [0, 1]; replaces that of ``tracks``.
    min_confidence : float, default 0
        Detections with a lower confidence count as not seen. The default keeps every
        detection, however unsure; OpenPose-like detectors usually want about 0.3 (the
        command line's ``--min-confidence`` is the same and has the same default).
    robust : bool, optional
        Algorithm S only: fit the model to every observation (not only the points every
        view sees), weighted by confidence, with gross errors rejected
        (:mod:`mvfactor.robust`). Default: when some points are missing or a confidence
        below 1 is given. ``False`` runs the paper's plain Algorithm S on the complete
        columns, with the partly seen points triangulated afterwards.
    image_size : (width, height) or sequence of them, optional
        Perspective: the image size in pixels, for all cameras or one per camera; the
        principal points start (and by default stay) at the image centres. Without it
        they are estimated, poorly, and a warning says so.
    distortion : {"none", "k1", "k1k2", "k1k2p1p2", "k1k2p1p2k3", "auto"}
        Perspective: the distortion coefficients estimated, named as OpenCV's (k1, k2, k3
        radial, p1, p2 tangential). ``"auto"``: the data choose the principal points (unless
        ``refine_principal_point``), the distortion, the aspect ratio and the skew
        (:mod:`mvfactor.calibration.selection`; what was chosen is in
        ``calibration["model"]``).
    shared_intrinsics : bool or "auto", default "auto"
        Perspective: one focal length (and distortion, principal point offset) for all
        cameras -- identical cameras -- instead of one per camera. ``"auto"``: shared by
        cameras of one image size unless one focal length per camera lowers the robust
        cost significantly (``summary.json`` -> ``calibration.model`` says what was chosen
        and why).
    refine_principal_point : bool or "auto"
        Perspective: estimate the principal points too (``"auto"``: when the data
        determine them).
    bones : sequence of (str, str), optional
        Perspective: pairs of point names whose distance stays constant (the body's
        segments), an extra constraint on the calibration.
    calibration : sequence of CalibratedCamera, optional
        Known cameras, one per view in order (e.g. :func:`mvfactor.read_calibration`):
        no factorization, every frame triangulated with them.
    accept_poor_calibration : bool
        Perspective: return a self-calibration the quality gate
        (:func:`mvfactor.calibration.quality.assess`) judges poor, instead of raising
        PoorCalibrationError; its verdict is in ``calibration["quality"]`` either way.
    intrinsics : sequence of CalibratedCamera, optional
        Perspective: cameras of known intrinsics (e.g. :func:`mvfactor.read_calibration`
        of an anipose/Pose2Sim file), matched to the views by name, or by order when the
        names differ; their K, distortion and image size are used and their poses
        ignored: only the extrinsics are estimated (:mod:`mvfactor.calibration.known`).
        Excludes ``distortion``, ``shared_intrinsics``, ``refine_principal_point``,
        ``refine_aspect`` and ``refine_skew``;
        ``image_size``, if given, must be the cameras'.
    refine_aspect, refine_skew : bool
        Perspective: estimate the pixel aspect ratio fy / fx, the skew K[0, 1] (OpenCV's
        model has neither; MATLAB's and Bouguet's calibrations have both).

    Returns
    -------
    Reconstruction
        The 3-D points ``(n_frames, n_points, 3)``, the cameras, the singular
        values and the residuals. The world frame, unit and mirror are fixed by
        convention: see ``Reconstruction.ambiguities``.

    Raises
    ------
    InputError
        Malformed tracks, fewer than 2 views, a view with no detections, fewer
        than 4 points seen by every view, detections beyond the image size given (or
        the calibration's) by more than :data:`IMAGE_MARGIN` of it.
    FactorizationError
        The data cannot determine the motion (rank below 3, no metric upgrade).
    PoorCalibrationError
        Perspective: the self-calibration is poor (the error names the camera and the
        reason), unless ``accept_poor_calibration``.

    """
    if _is_chunked(tracks) or _is_chunked(confidence):  # larger than memory: Dask
        from mvfactor.chunked import reconstruct_chunked

        if intrinsics is not None:
            raise InputError("`intrinsics`: not with the Dask backend (chunked tracks).")
        return reconstruct_chunked(
            tracks,
            algorithm,
            camera,
            confidence,
            min_confidence=min_confidence,
            robust=robust,
            image_size=image_size,
            distortion=distortion,
            shared_intrinsics=shared_intrinsics,
            refine_principal_point=refine_principal_point,
            bones=bones,
            calibration=calibration,
            accept_poor_calibration=accept_poor_calibration,
            refine_aspect=refine_aspect,
            refine_skew=refine_skew,
        )
    tracks = as_tracks(tracks, confidence).with_min_confidence(min_confidence)
    algorithm = _check_choice(str(algorithm).upper(), ALGORITHMS, "algorithm")
    camera = _check_choice(camera, CAMERA_MODELS, "camera")
    if not _require_memory(tracks, algorithm, camera, robust, calibration is not None):
        _require_pixels(tracks)  # the plain Algorithm S checks its Gram matrix instead
    if tracks.n_views < 2:
        raise InputError(
            f"Expected at least 2 views, got {tracks.n_views}: one camera cannot see depth."
        )
    if calibration is not None:
        if intrinsics is not None:
            raise InputError("Give `calibration` (known cameras) or `intrinsics`, not both.")
        return _with_calibration(tracks, tuple(calibration))
    if not tracks.is_complete:
        from mvfactor.overlap import require_connected

        require_connected(tracks.observed, tracks.views)
    if camera == "perspective":
        sizes, model, bone_index, known = _perspective_options(
            tracks,
            image_size,
            distortion,
            shared_intrinsics,
            refine_principal_point,
            bones,
            intrinsics,
            refine_aspect=refine_aspect,
            refine_skew=refine_skew,
        )
        return _perspective(
            tracks, sizes, model, bone_index, robust, accept_poor_calibration, known=known
        )
    if intrinsics is not None:
        raise InputError(f"`intrinsics` applies to camera='perspective' only, got {camera!r}.")
    if tracks.is_complete:
        n_observations = tracks.xy[..., 0].size
    else:
        observed = tracks.observed
        n_observations = int(np.count_nonzero(observed))
        seen = np.any(observed, axis=(1, 2)).tolist()
        for view, any_seen in zip(tracks.views, seen, strict=True):
            if not any_seen:
                below = (
                    f" with a confidence of at least {min_confidence} (--min-confidence)"
                    if min_confidence > 0.0
                    else ""
                )
                raise InputError(f"View {view!r} has no detections{below}; expected at least one.")
    xy = tracks.xy
    if robust is None:
        informative = tracks.confidence is not None and bool(
            np.nanmin(tracks.confidence, initial=1.0) < 1.0
        )
        robust = not tracks.is_complete or informative
    status = withheld = None
    sigma = None
    placement: tuple[str, ...] = ()
    if algorithm == "R":
        fit: AffineFit = algorithm_r(xy, camera)
    elif robust:
        from mvfactor.robust import algorithm_s_robust
        from mvfactor.skeletons import mirror_pairs

        robust_fit = algorithm_s_robust(xy, camera, tracks.confidence, mirror_pairs(tracks.points))
        fit, status, withheld, sigma = (
            robust_fit.fit,
            robust_fit.status,
            robust_fit.withheld,
            robust_fit.sigma,
        )
        placement = _placement(robust_fit.bridges, tracks.views)
    else:
        fit = algorithm_s(xy, camera)
    n_views = tracks.n_views
    cameras = tuple(
        AffineCamera(
            name=view,
            model=camera,
            i=fit.motion[f].copy(),
            j=fit.motion[n_views + f].copy(),
            offset=fit.offset[f].copy(),
        )
        for f, view in enumerate(tracks.views)
    )
    count = fit.reprojection_count
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt(fit.reprojection_sq_sum / count)
    uncertainty = None if algorithm == "R" else _affine_uncertainty(tracks, cameras, fit, status)
    return Reconstruction(
        points3d=fit.points3d,
        cameras=cameras,
        singular_values=fit.singular_values,
        residual_rms=fit.residual_rms,
        reprojection_rms=rms,
        n_reprojected=count.astype(np.int64),
        algorithm=algorithm,
        camera_model=camera,
        views=tracks.views,
        points=tracks.points,
        frames=tracks.frames,
        fps=tracks.fps,
        n_observations=n_observations,
        n_complete_columns=fit.n_complete_columns,
        raw_points3d=fit.raw_points3d,
        frame_transforms=fit.frame_transforms,
        metric_forced=fit.metric_forced,
        units=_UNITS[camera],
        ambiguities=_ambiguities(
            camera, tracks.views[0], robust=status is not None, placement=placement
        ),
        observation_status=status,
        withheld=withheld,
        robust_sigma=sigma,
        point_uncertainty=uncertainty,
        perspective_effects=_perspective_effects(tracks, cameras, fit, algorithm, status),
    )


def people_of_points(points: Sequence[str]) -> list[int] | None:
    """Each point's person when the labels are several people's (``"N:keypoint"``), else None."""
    from mvfactor.people.layout import split_person_point

    try:
        people = [split_person_point(label)[0] for label in points]
    except InputError:
        return None
    return people if len(set(people)) > 1 else None


def _observation_weights(tracks: Tracks) -> FloatArray:
    """Each detection's weight: its confidence (1 without one), 0 where not seen."""
    confidence = tracks.confidence
    weights = (
        np.ones(tracks.xy.shape[:3]) if confidence is None else np.nan_to_num(confidence, nan=1.0)
    )
    return np.where(tracks.observed, weights, 0.0)


def _affine_uncertainty(
    tracks: Tracks, cameras: tuple[AffineCamera, ...], fit: AffineFit, status: Any
) -> PointUncertainty | None:
    """Return the factorization's points' sigmas, from the observations it used."""
    from mvfactor.point_uncertainty import affine_uncertainty
    from mvfactor.robust import DOWN_WEIGHTED, USED

    weights = _observation_weights(tracks)
    if status is not None:
        weights = np.where((status == USED) | (status == DOWN_WEIGHTED), weights, 0.0)
    return affine_uncertainty(
        cameras, fit.points3d, tracks.xy, weights, people_of_points(tracks.points)
    )


def _perspective_effects(
    tracks: Tracks,
    cameras: tuple[AffineCamera, ...],
    fit: AffineFit,
    algorithm: str,
    status: NDArray[np.int8] | None,
) -> dict[str, Any] | None:
    """Algorithm S: the perspective left in the affine residuals; warn when it is large."""
    if algorithm != "S":
        return None
    from mvfactor.robust import USED

    used = None if status is None else status == USED
    effects = perspective_effects(tracks.xy, cameras, fit.points3d, used)
    if effects["affine_misfits"]:
        rms = ", ".join(f"{c['residual_px']:.0f}" for c in effects["cameras"])
        warnings.warn(
            f"{WRONG_MODEL} for these cameras: perspective is measurable in its residuals "
            f"({effects['term_rms_px']:.1f} px RMS of perspective, the same depth order in "
            f"{effects['sign_agreement']:.0%} of the cameras; residuals {rms} px): the "
            "subject is too deep for its distance from the cameras. Use the perspective "
            "model: --camera perspective, with --image-size W H or --intrinsics "
            "(camera='perspective' in Python).",
            DegenerateDataWarning,
            stacklevel=3,
        )
    return effects


def _placement(bridges: tuple[Any, ...], views: tuple[str, ...]) -> tuple[str, ...]:
    """Return the ambiguity notes of a start tied by single cameras, also said as a warning."""
    from mvfactor.overlap import placement_notes

    notes = placement_notes(bridges, views)
    for note in notes:
        text = note.removeprefix("placement: ")
        warnings.warn(text[0].upper() + text[1:], DegenerateDataWarning, stacklevel=3)
    return notes


def _is_chunked(value: object) -> bool:
    """Dask arrays and ChunkedTracks go to mvfactor.chunked (told without importing Dask)."""
    module = type(value).__module__
    return module.split(".")[0] == "dask" or module == "mvfactor.chunked"


#: Coordinates beyond this many pixels are no image's (and would overflow when squared).
MAX_PIXEL = 1e9


def _require_pixels(tracks: Tracks) -> None:
    """Refuse coordinates no image has (they would overflow the Gram matrix)."""
    xy = tracks.xy
    if xy.size == 0 or not tracks.is_complete and np.isnan(xy).all():
        return
    largest = max(abs(float(np.nanmax(xy))), abs(float(np.nanmin(xy))))
    if largest > MAX_PIXEL:
        raise InputError(
            f"Expected pixel coordinates within +-{MAX_PIXEL:.0e}, got {largest:.3g}: these "
            "are not image coordinates."
        )


def _require_memory(
    tracks: Tracks, algorithm: str, camera: str, robust: bool | None, calibrated: bool
) -> bool:
    """Refuse, pointing to the Dask backend, work that would not fit in memory.

    Returns True for the plain Algorithm S (complete tracks, affine cameras).
    """
    from mvfactor.limits import (
        PEAK_FACTOR_COMPLETE,
        PEAK_FACTOR_OTHER,
        PEAK_FACTOR_ROBUST,
        ROBUST_FIXED_BYTES,
        require_memory,
    )

    plain = (
        tracks.is_complete
        and algorithm == "S"
        and camera in AFFINE_MODELS
        and not calibrated
        and robust is not True
        and (tracks.confidence is None or bool(np.nanmin(tracks.confidence, initial=1.0) >= 1))
    )
    affine_s = algorithm == "S" and camera in AFFINE_MODELS and not calibrated
    if plain:
        needed = PEAK_FACTOR_COMPLETE * tracks.xy.nbytes
    elif affine_s:  # the robust Algorithm S
        needed = ROBUST_FIXED_BYTES + PEAK_FACTOR_ROBUST * tracks.xy.nbytes
    else:
        needed = PEAK_FACTOR_OTHER * tracks.xy.nbytes
    n_views, n_frames, n_points, _ = tracks.xy.shape
    require_memory(
        needed,
        f"Reconstructing {n_views} views x {n_frames:,} frames x {n_points} points in memory",
    )
    return plain


def _image_sizes(
    image_size: tuple[int, int] | Sequence[tuple[int, int]] | None, n_views: int
) -> list[tuple[int, int]] | None:
    """One (width, height) per camera, from one size or one per camera."""
    if image_size is None:
        return None
    array = np.asarray(image_size, dtype=np.float64)
    if array.shape == (2,):
        array = np.tile(array, (n_views, 1))
    if (
        array.shape != (n_views, 2)
        or not np.isfinite(array).all()
        or (array <= 0).any()
        or (array != np.round(array)).any()
    ):
        raise InputError(
            "Expected `image_size` to be (width, height) in whole pixels, for all cameras or "
            f"one per camera ({n_views}), got {image_size!r}."
        )
    return [(int(w), int(h)) for w, h in array]


#: Detections may reach beyond the image by this fraction of its size (a keypoint
#: extrapolated past the border); further, the image size is wrong.
IMAGE_MARGIN = 0.02


def check_image_extent(tracks: Tracks, sizes: Sequence[tuple[int, int]], source: str) -> None:
    """Refuse detections beyond the image size by more than :data:`IMAGE_MARGIN` of it.

    Parameters
    ----------
    tracks : Tracks
        After ``min_confidence``.
    sizes : sequence of (width, height)
        One per view.
    source : str
        Where the sizes come from, for the message ("given", "of the calibration").

    Raises
    ------
    InputError
        Naming the first such camera, the size and the extent seen; when the detections
        would fit the size with width and height swapped, it says so.

    """
    for f, (view, (width, height)) in enumerate(zip(tracks.views, sizes, strict=True)):
        xy = tracks.xy[f]
        if not np.isfinite(xy[..., 0]).any():
            continue
        low = np.nanmin(xy, axis=(0, 1))
        high = np.nanmax(xy, axis=(0, 1))
        size = np.array([width, height], dtype=np.float64)
        margin = IMAGE_MARGIN * size
        if (low >= -margin).all() and (high <= size - 1 + margin).all():
            continue
        swapped = size[::-1]
        hint = (
            "; the width and height may be swapped"
            if (low >= -IMAGE_MARGIN * swapped).all()
            and (high <= swapped - 1 + IMAGE_MARGIN * swapped).all()
            else ""
        )
        raise InputError(
            f"{view}: detections reach x {low[0]:.0f}-{high[0]:.0f}, y {low[1]:.0f}-"
            f"{high[1]:.0f} px, beyond the image size {width} x {height} (width x height) "
            f"{source}{hint}."
        )


def _bone_indices(
    bones: Sequence[tuple[str, str]] | None, points: tuple[str, ...]
) -> tuple[tuple[int, int], ...]:
    """Point-name pairs -> index pairs; an unknown name is an error."""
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


def _calibrated_result(
    tracks: Tracks,
    cameras: tuple[CalibratedCamera, ...],
    points3d: FloatArray,
    camera_model: str,
    affine: Reconstruction | None,
    calibration: dict[str, Any] | None,
    distance: FloatArray | None = None,
    uncertainty: PointUncertainty | None = None,
) -> Reconstruction:
    """Return a Reconstruction of points triangulated with pinhole cameras.

    ``distance``: the reprojection errors of ``points3d``
    (:func:`~mvfactor.triangulation.reprojection_errors`), when already computed.
    """
    from mvfactor.overlap.start import _RAYLEIGH_MEDIAN
    from mvfactor.triangulation import reprojection_errors

    if distance is None:
        distance = reprojection_errors(cameras, points3d, tracks.xy)
    used = np.isfinite(distance)
    count = np.count_nonzero(used, axis=(1, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt(np.nansum(distance**2, axis=(1, 2)) / count)
    observed = tracks.observed
    finite = distance[used]
    sigma = float(np.median(finite) / _RAYLEIGH_MEDIAN) if finite.size else None
    return Reconstruction(
        points3d=points3d,
        cameras=cameras,
        singular_values=affine.singular_values if affine else np.zeros(0),
        residual_rms=affine.residual_rms if affine else float("nan"),
        reprojection_rms=rms,
        n_reprojected=count.astype(np.int64),
        algorithm="S" if affine else "triangulation",
        camera_model=camera_model,
        views=tracks.views,
        points=tracks.points,
        frames=tracks.frames,
        fps=tracks.fps,
        n_observations=int(np.count_nonzero(observed)),
        n_complete_columns=int(np.count_nonzero(np.all(observed, axis=0))),
        raw_points3d=None,
        frame_transforms=None,
        metric_forced=affine.metric_forced if affine else 0,
        units=_UNITS[camera_model],
        ambiguities=_ambiguities(camera_model, tracks.views[0]),
        robust_sigma=sigma,
        calibration=calibration,
        point_uncertainty=uncertainty,
    )


def _with_calibration(tracks: Tracks, cameras: tuple[CalibratedCamera, ...]) -> Reconstruction:
    """Triangulate every frame with known cameras."""
    from mvfactor.triangulation import triangulate

    if len(cameras) != tracks.n_views:
        raise InputError(
            f"Expected one calibrated camera per view ({tracks.n_views}: "
            f"{', '.join(tracks.views)}), got {len(cameras)}."
        )
    check_image_extent(tracks, [camera.size for camera in cameras], "of the calibration")
    from mvfactor.point_uncertainty import given_camera_uncertainty
    from mvfactor.triangulation import HUBER_PX

    points3d = triangulate(tracks, cameras)
    info = {"source": "given", "cameras": [camera.name for camera in cameras]}
    uncertainty = given_camera_uncertainty(
        cameras, points3d, tracks.xy, _observation_weights(tracks), HUBER_PX,
        people_of_points(tracks.points),
    )  # fmt: skip
    return _calibrated_result(
        tracks, cameras, points3d, "calibrated", None, info, uncertainty=uncertainty
    )


def _perspective(
    tracks: Tracks,
    sizes: list[tuple[int, int]] | None,
    intrinsics: Any,
    bones: tuple[tuple[int, int], ...],
    robust: bool | None = None,
    accept_poor: bool = False,
    *,
    known: tuple[tuple[CalibratedCamera, ...], str] | None = None,
    trials: NDArray[np.intp] | None = None,
) -> Reconstruction:
    """Self-calibrate pinhole cameras on a subset of frames, then triangulate every frame.

    The weak-perspective factorization that starts the calibration runs on the calibration
    frames only (:func:`mvfactor.calibration.calibration_frames`), so the cost of a long
    recording beyond them is the triangulation's, linear in the frames. The quality gate
    (:func:`mvfactor.calibration.quality.assess`) judges the result, and raises
    PoorCalibrationError on a poor one unless ``accept_poor``.

    ``known``: cameras of known intrinsics (one per view) and how they were matched
    ("name" or "order"); the calibration sees the detections undistorted through them
    (:func:`mvfactor.calibration.known.ideal_pixels`) and estimates the poses only.
    ``trials``: (n_frames,) the trial of each frame when several recordings of the same
    cameras are stacked (:func:`mvfactor.calibration.trials.calibrate`): the calibration
    frames are spread over the trials, and the affine start does not take a junction
    for motion.
    """
    from mvfactor.calibration import calibration_frames, self_calibrate
    from mvfactor.calibration.quality import assess
    from mvfactor.errors import FactorizationError, PoorCalibrationError
    from mvfactor.triangulation import reprojection_errors, triangulate

    work = tracks
    focal = principal = None
    if known is not None:
        from mvfactor.calibration.known import ideal_pixels

        ideal, focal, principal = ideal_pixels(known[0], tracks.xy)
        work = replace(tracks, xy=ideal)
    if trials is None:
        frames = calibration_frames(work.observed)
    else:
        from mvfactor.calibration.trials import trial_calibration_frames

        frames = trial_calibration_frames(work.observed, trials)
    if frames.size == 0:
        raise InputError("No frame has a point seen by two views: nothing to calibrate on.")
    subset = replace(
        work,
        xy=work.xy[:, frames],
        confidence=None if work.confidence is None else work.confidence[:, frames],
        frames=work.frames[frames],
    )
    start, kept = subset, np.arange(frames.size)
    if trials is not None:
        from mvfactor.calibration.trials import separate_trials

        start, kept = separate_trials(subset, trials[frames])
    affine: Reconstruction | None = None
    # held back until the gate has spoken: a refused calibration is one line, its reason
    with warnings.catch_warnings(record=True) as held:
        warnings.simplefilter("default")
        try:
            with warnings.catch_warnings():
                # the affine start of a perspective scene is expected to misfit
                warnings.filterwarnings(
                    "ignore", "the weak-perspective model", DegenerateDataWarning
                )
                warnings.filterwarnings("ignore", WRONG_MODEL, DegenerateDataWarning)
                # the plain Algorithm S on the complete columns: a start only, among
                # others (the epipolar ones are robust to gross errors, and the robust
                # bundle adjustment decides), at a fraction of the robust path's cost
                affine = reconstruct(
                    start,
                    algorithm="S",
                    camera="weak-perspective",
                    robust=_affine_start_robust(start, robust),
                )
        except FactorizationError as error:  # one start among several: the others may hold
            warnings.warn(
                f"The weak-perspective start failed ({error}); the cameras are calibrated "
                "from the epipolar starts only.",
                DegenerateDataWarning,
                stacklevel=3,
            )
        affine_cameras = (
            [] if affine is None else [c for c in affine.cameras if isinstance(c, AffineCamera)]
        )
        calibration = self_calibrate(
            subset.xy,
            subset.confidence,
            np.stack([c.rotation for c in affine_cameras]) if affine is not None else None,
            np.array([c.scale for c in affine_cameras]) if affine is not None else None,
            np.stack([c.offset for c in affine_cameras]) if affine is not None else None,
            affine.points3d[kept] if affine is not None else None,
            views=tracks.views,
            image_sizes=sizes,
            intrinsics=intrinsics,
            bones=bones,
            max_frames=max(frames.size, 1),  # the frames picked above, all of them
            known_intrinsics=None if focal is None or principal is None else (focal, principal),
        )
    cameras, normalising = _normalised_world(calibration.cameras, calibration.bundle.points)
    info = calibration.to_dict()
    if known is not None:
        from mvfactor.calibration.known import with_poses_of

        cameras = with_poses_of(known[0], cameras)
        info["intrinsics"] = [
            {
                "name": camera.name,
                "focal_px": float(0.5 * (camera.matrix[0, 0] + camera.matrix[1, 1])),
                "principal_point_px": camera.matrix[:2, 2].tolist(),
                "k1": float(camera.distortions[0]),
                "k2": float(camera.distortions[1]),
                "distortions": camera.distortions.tolist(),
            }
            for camera in cameras
        ]
        info["known_intrinsics"] = {
            "matched_by": known[1],
            "cameras": [camera.name for camera in known[0]],
            "note": "K, distortion and image size given, held fixed; only the poses "
            "(and the points) were estimated",
        }
    points3d = triangulate(tracks, cameras)
    distances = reprojection_errors(cameras, points3d, tracks.xy)
    uncertainty = _perspective_uncertainty(calibration, work, points3d, normalising)
    try:
        quality = assess(
            calibration, cameras, distances, accept_poor=accept_poor, points=uncertainty
        )
    except PoorCalibrationError as refusal:  # the remedy the calibration found comes first
        if not calibration.advice:
            raise
        raise refusal.led_by(calibration.advice) from None
    for caught in held:
        warnings.warn_explicit(caught.message, caught.category, caught.filename, caught.lineno)
    loose = quality.not_determined()
    if loose is not None:
        warnings.warn(loose[0].upper() + loose[1:] + ".", DegenerateDataWarning, stacklevel=3)
    info["quality"] = quality.to_dict()
    return _calibrated_result(
        tracks, cameras, points3d, "perspective", affine, info, distances, uncertainty
    )


def _affine_start_robust(tracks: Tracks, robust: bool | None) -> bool:
    """Whether the weak-perspective start of a self-calibration runs the robust path.

    The plain Algorithm S by default (a start among others, at a fraction of the cost);
    the robust one when too few points are seen by every camera: it alone starts from
    cameras that see some points together (:mod:`mvfactor.overlap`).
    """
    from mvfactor.overlap.start import MIN_START_COLUMNS

    if robust is not None:
        return robust
    return int(np.count_nonzero(tracks.observed.all(axis=0))) < MIN_START_COLUMNS


def _perspective_options(
    tracks: Tracks,
    image_size: tuple[int, int] | Sequence[tuple[int, int]] | None,
    distortion: str,
    shared_intrinsics: bool | str,
    refine_principal_point: bool | str,
    bones: Sequence[tuple[str, str]] | None,
    intrinsics: Sequence[CalibratedCamera] | None,
    *,
    refine_aspect: bool = False,
    refine_skew: bool = False,
) -> tuple[
    list[tuple[int, int]] | None,
    Any,
    tuple[tuple[int, int], ...],
    tuple[tuple[CalibratedCamera, ...], str] | None,
]:
    """Return the arguments of :func:`_perspective` from :func:`reconstruct`'s options."""
    from mvfactor.calibration import Intrinsics
    from mvfactor.calibration.pinhole import AUTO

    sizes = _image_sizes(image_size, tracks.n_views)
    bone_index = _bone_indices(bones, tracks.points)
    if intrinsics is not None:
        known, sizes = _known_intrinsics(
            intrinsics,
            tracks.views,
            sizes,
            distortion,
            shared_intrinsics,
            refine_principal_point,
            refine_aspect or refine_skew,
        )
        check_image_extent(tracks, sizes, "of the known intrinsics")
        return sizes, Intrinsics(fixed=True), bone_index, known
    if sizes is not None:
        check_image_extent(tracks, sizes, "given")
    model = Intrinsics(
        distortion=distortion,
        shared=shared_intrinsics,
        # "auto" distortion: the principal points chosen by the data too, unless asked
        principal_point=refine_principal_point or (AUTO if distortion == AUTO else False),
        aspect=refine_aspect,
        skew=refine_skew,
    )
    return sizes, model, bone_index, None


def _known_intrinsics(
    cameras: Sequence[CalibratedCamera],
    views: tuple[str, ...],
    sizes: list[tuple[int, int]] | None,
    distortion: str,
    shared_intrinsics: bool | str,
    refine_principal_point: bool | str,
    refine_aspect_or_skew: bool = False,
) -> tuple[tuple[tuple[CalibratedCamera, ...], str], list[tuple[int, int]]]:
    """Match known cameras to the views; their image sizes (a given size must agree)."""
    from mvfactor.calibration.known import match_cameras

    given = [
        name
        for name, value in (
            ("distortion", distortion != "none"),
            ("shared_intrinsics", shared_intrinsics is True),
            ("refine_principal_point", refine_principal_point),
            ("refine_aspect or refine_skew", refine_aspect_or_skew),
        )
        if value
    ]
    if given:
        raise InputError(
            f"`intrinsics` are known and held fixed; expected no {', '.join(given)} with them."
        )
    matched, how = match_cameras(cameras, views)
    known_sizes = [camera.size for camera in matched]
    if sizes is not None:
        for view, size, camera in zip(views, sizes, matched, strict=True):
            if tuple(size) != tuple(camera.size):
                raise InputError(
                    f"Image size {size[0]} x {size[1]} given for view {view!r}, but its known "
                    f"intrinsics ({camera.name!r}) are for {camera.size[0]} x "
                    f"{camera.size[1]}; give no image size with known intrinsics."
                )
    return (matched, how), known_sizes


def _normalised_world(
    cameras: tuple[CalibratedCamera, ...], points: FloatArray
) -> tuple[tuple[CalibratedCamera, ...], Any]:
    """Cameras in camera 1's axes, origin at the points' centroid, mean camera distance 1.

    Returns them and the similarity that took the adjustment's world there.
    """
    from mvfactor.alignment import SimilarityTransform
    from mvfactor.world import transform_camera

    centroid = np.nanmean(points.reshape(-1, 3), axis=0)
    rotation = cameras[0].rotation_matrix
    distance = float(np.mean([np.linalg.norm(c.centre - centroid) for c in cameras]))
    scale = 1.0 / distance
    transform = SimilarityTransform(scale, rotation, -scale * rotation @ centroid)
    moved = tuple(cast(CalibratedCamera, transform_camera(c, transform)) for c in cameras)
    return moved, transform


def _perspective_uncertainty(
    calibration: Any, work: Tracks, points3d: FloatArray, transform: Any
) -> PointUncertainty | None:
    """Return the points' sigmas (the normalised world's units) from the self-calibration."""
    from mvfactor.calibration.uncertainty import point_sigma
    from mvfactor.triangulation import HUBER_PX

    cameras = calibration.uncertainty
    if cameras is None:
        return None
    # back into the bundle adjustment's world, where its covariance lives
    inside = (points3d - transform.translation) @ transform.rotation / transform.scale
    sigma = point_sigma(
        calibration.bundle, calibration.model, cameras, work.xy, _observation_weights(work),
        inside, HUBER_PX,
    )  # fmt: skip
    size = subject_size(points3d, people_of_points(work.points))
    return PointUncertainty(sigma * transform.scale, WITH_CAMERAS, size, cameras.sigma_px)
