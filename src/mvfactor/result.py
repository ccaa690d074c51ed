"""The result of every path: :class:`Reconstruction`, and the ``summary.json`` it writes.

At the bottom of the package: the stages build a Reconstruction and the writers read one,
so it imports nothing of theirs (the camera and uncertainty types only for annotations).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.cameras import AffineCamera
from mvfactor.cameras import project as project_points
from mvfactor.vocabulary import ALONE, DOWN_WEIGHTED, REJECTED, USED

if TYPE_CHECKING:
    from mvfactor.io.calibration import CalibratedCamera
    from mvfactor.point_uncertainty import PointUncertainty

__all__ = ["Reconstruction", "frame_runs", "project_any"]

FloatArray = NDArray[np.float64]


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
        The robust Algorithm S only (see :mod:`mvfactor.affine.robust`): for every observation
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
                "frames": frame_runs(frames),
                "n_frames": int(frames.size),
                "points_reconstructed": int(np.count_nonzero(present[:, index])),
            }
        return people


def frame_runs(frames: NDArray[np.int64]) -> list[list[int]]:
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
