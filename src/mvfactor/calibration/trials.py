"""One calibration from several recordings (trials) of the same cameras: :func:`calibrate`.

A single short trial may move too little to determine the cameras (a subject balancing on
one leg sees each camera from nearly one side). Several trials of the same fixed cameras
(the same views, in the same order) carry more motion. Each trial has its own frames and
points; the cameras are shared. :func:`stack_trials` concatenates the trials along the
frames (points matched by name, the union of them, NaN where a trial lacks one): for
fixed cameras over stacked frames the weak-perspective factorization is exactly right,
and the perspective self-calibration then runs on calibration frames spread over every
trial (:func:`trial_calibration_frames`), with the junctions between trials not taken
for motion (:func:`separate_trials`). The work is that of
``reconstruct(..., camera="perspective")`` (the same function, so the same start,
checks and quality assessment), plus the residuals of each trial
(:class:`Calibration`).

The cameras are in the world of the stacked reconstruction (levelled by
:func:`mvfactor.world.to_world` in the command line); other trials are then triangulated
with them (``mvfactor reconstruct TRIAL --calibration CALIB/calibration.toml``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.calibration.perspective import perspective_setup, self_calibrated_reconstruction
from mvfactor.calibration.stacking import (
    FRAMES_PER_TRIAL,
    MAX_FRAMES,
    TRIAL_GAP,
    separate_trials,
    stack_trials,
    trial_calibration_frames,
)
from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.result import Reconstruction
from mvfactor.tracks import Tracks, as_tracks

__all__ = [
    "FRAMES_PER_TRIAL",
    "MAX_FRAMES",
    "TRIAL_GAP",
    "Calibration",
    "calibrate",
    "separate_trials",
    "stack_trials",
    "trial_calibration_frames",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class Calibration:
    """Cameras calibrated on several trials, with each trial's residuals.

    Attributes
    ----------
    reconstruction : Reconstruction
        Of the stacked trials (:func:`stack_trials`; frames numbered over all trials):
        its cameras are the calibration.
    tracks : Tracks
        The stacked detections (after ``min_confidence``).
    trial_names : tuple of str
    trial : (n_frames,) int array
        The trial of each frame of ``reconstruction``.

    """

    reconstruction: Reconstruction
    tracks: Tracks
    trial_names: tuple[str, ...]
    trial: IntArray

    @property
    def cameras(self) -> tuple[CalibratedCamera, ...]:
        """The calibrated cameras, one per view."""
        return tuple(c for c in self.reconstruction.cameras if isinstance(c, CalibratedCamera))

    def trial_residuals(self) -> list[dict[str, Any]]:
        """Per trial: frames, and per camera the median and RMS reprojection error (px)."""
        from mvfactor.triangulation import reprojection_errors

        result = self.reconstruction
        distance = reprojection_errors(self.cameras, result.points3d, self.tracks.xy)
        entries = []
        for k, name in enumerate(self.trial_names):
            rows = np.flatnonzero(self.trial == k)
            per_camera = {}
            for f, view in enumerate(result.views):
                values = distance[f, rows]
                values = values[np.isfinite(values)]
                per_camera[view] = {
                    "median_px": float(np.median(values)) if values.size else None,
                    "rms_px": float(np.sqrt(np.mean(values**2))) if values.size else None,
                    "n_observations": int(values.size),
                }
            entries.append(
                {
                    "name": name,
                    "frames": [int(rows[0]), int(rows[-1])] if rows.size else [],
                    "n_frames": int(rows.size),
                    "reprojection_error": per_camera,
                }
            )
        return entries

    def trial_summary(self) -> dict[str, Any]:
        """Return the entries ``summary.json`` adds to the reconstruction's: the trials."""
        return {
            "trials": self.trial_residuals(),
            "trials_note": "the trials are stacked along the frames (points3d.csv numbers "
            "them over all trials; `frames` gives each trial's first and last); the cameras "
            "are shared",
        }

    def summary(self) -> dict[str, Any]:
        """Return what ``summary.json`` holds: the reconstruction's summary and the trials."""
        return {**self.reconstruction.summary(), **self.trial_summary()}


def calibrate(
    trials: Sequence[Tracks | ArrayLike],
    *,
    names: Sequence[str] | None = None,
    min_confidence: float = 0.0,
    robust: bool | None = None,
    image_size: tuple[int, int] | Sequence[tuple[int, int]] | None = None,
    distortion: str = "none",
    shared_intrinsics: bool | str = "auto",
    refine_principal_point: bool | str = False,
    bones: Sequence[tuple[str, str]] | None = None,
    intrinsics: Sequence[CalibratedCamera] | None = None,
    accept_poor_calibration: bool = False,
    refine_aspect: bool = False,
    refine_skew: bool = False,
) -> Calibration:
    """Calibrate pinhole cameras once from several trials of the same cameras.

    Parameters
    ----------
    trials : sequence of Tracks (or (F, n_frames, n_points, 2) arrays)
        One per recording; the same views in the same order (points may differ: the
        union is used, matched by name).
    names : sequence of str, optional
        The trials' names for messages and the summary (default ``trial 1``...).
    min_confidence, robust, image_size, distortion, shared_intrinsics, \
refine_principal_point, bones, intrinsics, accept_poor_calibration, refine_aspect, \
refine_skew
        As :func:`mvfactor.reconstruct` with ``camera="perspective"``.

    Returns
    -------
    Calibration
        The cameras (in the stacked reconstruction's world) and each trial's residuals.

    Raises
    ------
    InputError
        Views that differ between trials, and whatever :func:`mvfactor.reconstruct`
        refuses.
    PoorCalibrationError
        When the quality gate judges the calibration poor, unless
        ``accept_poor_calibration``.

    """
    loaded = [as_tracks(t).with_min_confidence(min_confidence) for t in trials]
    labels = (
        tuple(names) if names is not None else tuple(f"trial {k + 1}" for k in range(len(loaded)))
    )
    stacked, trial = stack_trials(loaded, labels)
    if stacked.n_views < 2:
        raise InputError(f"Expected at least 2 views, got {stacked.n_views}.")
    setup = perspective_setup(
        stacked,
        image_size,
        distortion,
        shared_intrinsics,
        refine_principal_point,
        bones,
        intrinsics,
        refine_aspect=refine_aspect,
        refine_skew=refine_skew,
    )
    result = self_calibrated_reconstruction(
        stacked, setup, robust, accept_poor_calibration, trials=trial
    )
    return Calibration(reconstruction=result, tracks=stacked, trial_names=labels, trial=trial)
