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
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.reconstruct import Reconstruction
from mvfactor.robust import JUMP_WINDOW
from mvfactor.tracks import Tracks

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
BoolArray = NDArray[np.bool_]

#: Calibration frames per trial, and in all: each trial brings as many frames as one
#: recording would, so more trials bring more motion (the bundle adjustment's time is
#: linear in the frames).
FRAMES_PER_TRIAL = 150
MAX_FRAMES = 600

#: Empty frames put between two trials for the affine start, so that the robust jump
#: test, which looks JUMP_WINDOW frames either side, never spans a junction.
TRIAL_GAP = JUMP_WINDOW


def stack_trials(
    trials: Sequence[Tracks], names: Sequence[str] | None = None
) -> tuple[Tracks, IntArray]:
    """Concatenate trials of the same cameras along the frames.

    Parameters
    ----------
    trials : sequence of Tracks
        At least one; all with the same views in the same order.
    names : sequence of str, optional
        What error messages call each trial (default ``trial 1``, ...).

    Returns
    -------
    tracks : Tracks
        Frames numbered 0 .. n - 1 over the trials in order; the points the union of
        the trials' (by name, in order of first appearance), NaN in a trial without
        one; the confidence 1 where a trial has none; the frame rate when all agree.
    trial : (n,) int array
        The trial of each frame.

    Raises
    ------
    InputError
        When a trial's views are not the first trial's (one line naming both).

    """
    if not trials:
        raise InputError("Expected at least one trial, got none.")
    labels = list(names) if names is not None else [f"trial {k + 1}" for k in range(len(trials))]
    if len(labels) != len(trials):
        raise InputError(f"Expected one name per trial ({len(trials)}), got {len(labels)}.")
    views = trials[0].views
    for label, trial in zip(labels[1:], trials[1:], strict=True):
        if trial.views != views:
            raise InputError(
                f"{label}: views {', '.join(trial.views)} differ from {labels[0]}'s "
                f"{', '.join(views)}; expected the same cameras in the same order."
            )
    points: list[str] = []
    for trial in trials:
        points.extend(p for p in trial.points if p not in points)
    n_views, n_points = len(views), len(points)
    blocks_xy, blocks_conf = [], []
    with_confidence = any(trial.confidence is not None for trial in trials)
    for trial in trials:
        xy = np.full((n_views, trial.n_frames, n_points, 2), np.nan)
        conf = np.full((n_views, trial.n_frames, n_points), np.nan)
        columns = [points.index(p) for p in trial.points]
        xy[:, :, columns] = trial.xy
        seen = np.isfinite(trial.xy[..., 0])
        conf[:, :, columns] = np.where(
            seen, 1.0 if trial.confidence is None else trial.confidence, np.nan
        )
        blocks_xy.append(xy)
        blocks_conf.append(conf)
    rates = {trial.fps for trial in trials}
    stacked = Tracks(
        xy=np.concatenate(blocks_xy, axis=1),
        confidence=np.concatenate(blocks_conf, axis=1) if with_confidence else None,
        views=views,
        points=tuple(points),
        fps=rates.pop() if len(rates) == 1 else None,
    )
    trial_of = np.repeat(np.arange(len(trials)), [trial.n_frames for trial in trials])
    return stacked, trial_of.astype(np.intp)


def trial_calibration_frames(
    observed: BoolArray, trial: IntArray, limit: int | None = None
) -> IntArray:
    """Pick calibration frames spread over every trial, not only the longest.

    Each trial gets an equal share of ``limit``, at most :data:`FRAMES_PER_TRIAL` and its
    useful frames (what a short trial leaves goes to the others), picked within it by
    :func:`mvfactor.calibration.calibration_frames`.

    Parameters
    ----------
    observed : (F, n_frames, n_points) bool array
    trial : (n_frames,) int array
        The trial of each frame (:func:`stack_trials`).
    limit : int, optional
        Default :data:`MAX_FRAMES`.

    Returns
    -------
    (k,) int array
        Sorted frame indices.

    """
    from mvfactor.calibration.selfcal import calibration_frames

    limit = MAX_FRAMES if limit is None else limit
    ids = np.unique(trial)
    spans = [np.flatnonzero(trial == k) for k in ids]
    useful = np.count_nonzero(np.count_nonzero(observed, axis=0) >= 2, axis=1) > 0
    available = np.array(
        [min(int(np.count_nonzero(useful[span])), FRAMES_PER_TRIAL) for span in spans]
    )
    share = np.zeros(len(spans), dtype=int)
    left = limit
    while left > 0 and np.any(share < available):
        open_ = np.flatnonzero(share < available)
        step = max(left // len(open_), 1)
        for k in open_:
            take = min(step, available[k] - share[k], left)
            share[k] += take
            left -= take
            if left == 0:
                break
    picks = [
        span[calibration_frames(observed[:, span], int(n))]
        for span, n in zip(spans, share, strict=True)
        if n > 0
    ]
    return np.sort(np.concatenate(picks)) if picks else np.zeros(0, dtype=np.intp)


def separate_trials(subset: Tracks, trial: IntArray) -> tuple[Tracks, IntArray]:
    """Insert :data:`TRIAL_GAP` empty frames wherever the trial changes.

    Parameters
    ----------
    subset : Tracks
        Consecutive frames of stacked trials (e.g. the calibration frames).
    trial : (n_frames,) int array
        The trial of each.

    Returns
    -------
    tracks : Tracks
        With the empty frames (frame numbers 0 .. m - 1).
    kept : (n_frames,) int array
        Where each frame of ``subset`` is in ``tracks``.

    """
    junctions = np.flatnonzero(np.diff(trial) != 0) + 1
    kept = np.arange(subset.n_frames) + TRIAL_GAP * np.searchsorted(
        junctions, np.arange(subset.n_frames), side="right"
    )
    n = subset.n_frames + TRIAL_GAP * len(junctions)
    xy = np.full((subset.n_views, n, subset.n_points, 2), np.nan)
    xy[:, kept] = subset.xy
    confidence = None
    if subset.confidence is not None:
        confidence = np.full((subset.n_views, n, subset.n_points), np.nan)
        confidence[:, kept] = subset.confidence
    gapped = replace(subset, xy=xy, confidence=confidence, frames=np.arange(n, dtype=np.int64))
    return gapped, kept.astype(np.intp)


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
    from mvfactor.reconstruct import _perspective, _perspective_options
    from mvfactor.tracks import as_tracks

    loaded = [as_tracks(t).with_min_confidence(min_confidence) for t in trials]
    labels = (
        tuple(names) if names is not None else tuple(f"trial {k + 1}" for k in range(len(loaded)))
    )
    stacked, trial = stack_trials(loaded, labels)
    if stacked.n_views < 2:
        raise InputError(f"Expected at least 2 views, got {stacked.n_views}.")
    sizes, model, bone_index, known = _perspective_options(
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
    result = _perspective(
        stacked,
        sizes,
        model,
        bone_index,
        robust,
        accept_poor_calibration,
        known=known,
        trials=trial,
    )
    return Calibration(reconstruction=result, tracks=stacked, trial_names=labels, trial=trial)
