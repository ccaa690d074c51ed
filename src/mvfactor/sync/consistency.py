"""Geometric consistency of two cameras at a trial time offset, without a calibration.

Two affine cameras seeing the same 3-D points make the stacked image coordinates
``[x1, y1, x2, y2]`` of every (frame, point) lie on a 3-D affine subspace of R^4 (the
rank-3 affine model of the factorization, for two views): one linear constraint per
correspondence, the affine epipolar constraint. When one camera's frames are paired with
the wrong frames of the other, the correspondences are of different instants and the
points leave that subspace by about the motion in between. The lag that fits best is the
one of the true time offset.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["frame_costs", "joint_residual", "pair_residual"]

FloatArray = NDArray[np.float64]

MIN_CORRESPONDENCES = 20


def pair_residual(reference: FloatArray, other: FloatArray, lag: int) -> float:
    """Median distance in pixels of two cameras' correspondences from the rank-3 model.

    Parameters
    ----------
    reference, other : (n_frames, n_points, 2) arrays
        Two cameras' pixels on their own clocks, NaN where not seen.
    lag : int
        Trial offset of ``other`` (``--frame-offset``'s sign): its frame n is paired with
        the reference's frame n + lag.

    Returns
    -------
    float
        The median distance from the best-fitting 3-D affine subspace of the paired
        ``(x1, y1, x2, y2)`` (fitted by SVD, refitted once without the correspondences
        beyond 3 median distances, so that wrong detections do not decide). ``inf``
        with fewer than :data:`MIN_CORRESPONDENCES` correspondences.
    """
    n_ref, n_other = reference.shape[0], other.shape[0]
    start, stop = max(0, -lag), min(n_other, n_ref - lag)
    if stop <= start:
        return float("inf")
    pairs = np.concatenate(
        [reference[start + lag : stop + lag], other[start:stop]], axis=-1
    ).reshape(-1, 4)
    pairs = pairs[np.isfinite(pairs).all(axis=1)]
    if pairs.shape[0] < MIN_CORRESPONDENCES:
        return float("inf")
    keep = np.ones(pairs.shape[0], dtype=bool)
    distance = np.zeros(pairs.shape[0])
    for _ in range(2):
        chosen = pairs[keep]
        centre = chosen.mean(axis=0)
        _, _, vt = np.linalg.svd(chosen - centre, full_matrices=False)
        distance = np.abs((pairs - centre) @ vt[3])
        keep = distance <= 3.0 * np.median(distance[keep])
        if keep.sum() < MIN_CORRESPONDENCES:
            break
    return float(np.median(distance))


def joint_residual(xy: FloatArray, offsets: NDArray[np.int64]) -> float:
    """Median distance in pixels of all cameras' correspondences from the rank-3 model.

    Parameters
    ----------
    xy : (n_views, n_frames, n_points, 2) array
        Every camera's pixels on its own clock, NaN where not seen.
    offsets : (n_views,) int array
        Trial offsets (``--frame-offset``'s sign): camera v's frame n is at the common
        frame n + offsets[v].

    Returns
    -------
    float
        The median distance of the stacked ``(x_1, y_1, ..., x_V, y_V)`` of the
        (frame, point) pairs seen by every camera from their best 3-D affine subspace
        (SVD, refitted twice without those beyond 3 median distances); ``inf`` with
        fewer than :data:`MIN_CORRESPONDENCES` of them or no common frame.
    """
    n_views, n_frames = xy.shape[:2]
    low = int(np.max(offsets))
    high = int(np.min(offsets)) + n_frames - 1
    if high < low:
        return float("inf")
    stacked = np.concatenate(
        [xy[v, low - offsets[v] : high - offsets[v] + 1] for v in range(n_views)], axis=-1
    ).reshape(-1, 2 * n_views)
    stacked = stacked[np.isfinite(stacked).all(axis=1)]
    if stacked.shape[0] < MIN_CORRESPONDENCES:
        return float("inf")
    keep = np.ones(stacked.shape[0], dtype=bool)
    distance = np.zeros(stacked.shape[0])
    for _ in range(3):
        centre = stacked[keep].mean(axis=0)
        centred = stacked - centre
        gram = centred[keep].T @ centred[keep]
        _, vectors = np.linalg.eigh(gram)  # ascending: the last 3 span the model
        distance = np.linalg.norm(centred @ vectors[:, :-3], axis=1)
        keep = distance <= 3.0 * np.median(distance[keep])
        if keep.sum() < MIN_CORRESPONDENCES:
            break
    return float(np.median(distance))


def frame_costs(
    xy: FloatArray, trial_offsets: NDArray[np.int64], window: int | None = None
) -> FloatArray:
    """Per-frame misfit of the rank-3 model at each of several trial offsets.

    Parameters
    ----------
    xy : (n_views, n_frames, n_points, 2) array
        Every camera's pixels on its own clock, NaN where not seen.
    trial_offsets : (n_trials, n_views) int array
        Trial offsets of every camera (``--frame-offset``'s sign): camera v's frame n is
        at the common frame n + offsets[v].

    Returns
    -------
    (n_trials, n_common) array
        For each trial, per frame of the common clock that *every* trial covers, the mean
        over the (frame, point) pairs seen by every camera of their distance in pixels from
        the best 3-D affine subspace of all of them (fitted as in :func:`joint_residual`),
        each distance clipped at 3 median distances; NaN for a frame without such a pair.
        The same frames for every trial, so that the rows compare: a cost over the frames
        each trial happens to cover would favour the trials whose overlap holds less
        motion (measured on the sleap-anipose mouse: 8-15 frames off).

    With ``window`` (frames), the model is fitted to each stretch of ``window``
    consecutive frames alone (the last one takes the remainder): the affine model holds
    over a short stretch of a subject crossing a room, where its misfit over the whole
    walk would hide the time offset.
    """
    n_views, n_frames, n_points = xy.shape[:3]
    trial_offsets = np.asarray(trial_offsets, dtype=np.int64).reshape(-1, n_views)
    low = int(np.max(trial_offsets))
    high = int(np.min(trial_offsets)) + n_frames - 1
    n_trials = trial_offsets.shape[0]
    if high < low:
        return np.full((n_trials, 0), np.nan)
    n_common = high - low + 1
    out = np.full((n_trials, n_common), np.nan)
    frame_of_row = np.repeat(np.arange(n_common), n_points)
    size = n_common if window is None else max(int(window), 1)
    starts = list(range(0, n_common, size))
    if len(starts) > 1 and n_common - starts[-1] < size // 2:
        starts.pop()  # a short remainder joins the stretch before it
    bounds = [*starts, n_common]
    for i, trial in enumerate(trial_offsets):
        stacked = np.concatenate(
            [xy[u, low - trial[u] : high - trial[u] + 1] for u in range(n_views)], axis=-1
        ).reshape(-1, 2 * n_views)
        for first, last in zip(bounds[:-1], bounds[1:], strict=True):
            part = slice(first * n_points, last * n_points)
            out[i, first:last] = _stretch_costs(
                stacked[part], frame_of_row[part] - first, last - first
            )
    return out


def _stretch_costs(stacked: FloatArray, frame_of_row: NDArray[np.int64], n: int) -> FloatArray:
    """Per-frame clipped distances from the rank-3 subspace fitted to these rows alone."""
    out = np.full(n, np.nan)
    seen = np.isfinite(stacked).all(axis=1)
    if seen.sum() < MIN_CORRESPONDENCES:
        return out
    rows, frames = stacked[seen], frame_of_row[seen]
    keep = np.ones(rows.shape[0], dtype=bool)
    distance = np.zeros(rows.shape[0])
    for _ in range(3):
        centre = rows[keep].mean(axis=0)
        centred = rows - centre
        _, vectors = np.linalg.eigh(centred[keep].T @ centred[keep])
        distance = np.linalg.norm(centred @ vectors[:, :-3], axis=1)
        keep = distance <= 3.0 * np.median(distance[keep])
        if keep.sum() < MIN_CORRESPONDENCES:
            break
    clipped = np.minimum(distance, 3.0 * np.median(distance))
    total = np.bincount(frames, weights=clipped, minlength=n)
    count = np.bincount(frames, minlength=n)
    with np.errstate(invalid="ignore", divide="ignore"):
        out[:] = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    return out
