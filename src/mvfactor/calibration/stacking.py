"""Several trials of the same cameras as one recording: stacked frames, spread calibration frames.

For fixed cameras over stacked frames the weak-perspective factorization is exactly right;
:func:`stack_trials` concatenates the trials along the frames (points matched by name),
:func:`trial_calibration_frames` spreads the self-calibration's frames over every trial,
and :func:`separate_trials` keeps the affine start from taking a junction for motion.
Used by :func:`mvfactor.calibration.trials.calibrate` through the perspective stage
(:mod:`mvfactor.calibration.perspective`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from mvfactor.affine.robust import JUMP_WINDOW
from mvfactor.errors import InputError
from mvfactor.tracks import Tracks

__all__ = [
    "FRAMES_PER_TRIAL",
    "MAX_FRAMES",
    "TRIAL_GAP",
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
