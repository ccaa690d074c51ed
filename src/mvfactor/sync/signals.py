"""Motion signals of each camera and their cross-correlation (the whole-frame lag).

A keypoint's speed in one image depends on the view (a motion along the line of sight
does not show), but *when* the body moves does not. The signal of a camera is therefore
the speed of each keypoint in its image, divided by that keypoint's median speed in that
camera (so that near and far, fast and slow keypoints count alike), averaged over the
keypoints seen: a dimensionless curve of "how much the body moves" against the frame
number, peaking at the same instants in every camera. Pose2Sim synchronises its cameras by
cross-correlating keypoint speeds in the same way (there: vertical speeds, summed).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from numpy.typing import NDArray

from mvfactor.tracks import Tracks

__all__ = ["correlation_by_lag", "motion_signals"]

FloatArray = NDArray[np.float64]

# Fewest overlapping frames for a lag to be scored at all.
MIN_OVERLAP = 10


def motion_signals(tracks: Tracks, *, span: int = 3, smooth: int = 2) -> FloatArray:
    """Return each camera's normalised motion signal.

    Parameters
    ----------
    tracks : Tracks
        2-D tracks, each camera on its own clock (frames in consecutive numbering).
    span : int
        The speed at frame t is the displacement from t - span to t + span over
        2 span frames (a wider difference is less dominated by detection noise).
    smooth : int
        Half-width in frames of the moving average applied to the speeds (0: none).

    Returns
    -------
    (n_views, n_frames) array
        Dimensionless: per frame, the mean over the keypoints seen ``span`` frames
        before and after of their image speed divided by their median speed in that
        camera; zero mean and unit variance over the frames where it is defined, NaN
        where no keypoint qualifies (the first and last ``span`` frames).
    """
    xy = tracks.xy
    speed = np.full(xy.shape[:3], np.nan)
    speed[:, span:-span] = np.linalg.norm(xy[:, 2 * span :] - xy[:, : -2 * span], axis=-1) / (
        2 * span
    )
    with np.errstate(invalid="ignore"), _quiet():
        typical = np.nanmedian(speed, axis=1, keepdims=True)
    typical[~(typical > 0)] = np.nan
    with _quiet():
        signal = np.nanmean(speed / typical, axis=2)
    if smooth > 0:
        signal = _moving_average(signal, smooth)
    with _quiet():
        mean = np.nanmean(signal, axis=1, keepdims=True)
        std = np.nanstd(signal, axis=1, keepdims=True)
    std[~(std > 0)] = 1.0
    return np.asarray((signal - mean) / std, dtype=np.float64)


def correlation_by_lag(
    reference: FloatArray, signal: FloatArray, lags: NDArray[np.int64]
) -> FloatArray:
    """Pearson correlation of two motion signals at each lag.

    Parameters
    ----------
    reference, signal : (n_frames,) arrays
        Two cameras' signals on their own clocks (NaN where undefined).
    lags : (n_lags,) int array
        Candidate offsets of ``signal``'s camera in frames (``--frame-offset``'s sign):
        at lag L, its frame n is compared with the reference's frame n + L.

    Returns
    -------
    (n_lags,) array
        The correlation over the frames both define, NaN when fewer than
        :data:`MIN_OVERLAP` frames overlap.
    """
    n_ref, n_sig = reference.size, signal.size
    out = np.full(lags.size, np.nan)
    for i, lag in enumerate(lags):
        start, stop = max(0, -lag), min(n_sig, n_ref - lag)
        if stop - start < MIN_OVERLAP:
            continue
        a = reference[start + lag : stop + lag]
        b = signal[start:stop]
        both = np.isfinite(a) & np.isfinite(b)
        if both.sum() < MIN_OVERLAP:
            continue
        a, b = a[both] - a[both].mean(), b[both] - b[both].mean()
        norm = np.sqrt((a @ a) * (b @ b))
        out[i] = (a @ b) / norm if norm > 0 else np.nan
    return out


def _moving_average(signal: FloatArray, half_width: int) -> FloatArray:
    """NaN-aware centred moving average along the frames."""
    finite = np.isfinite(signal)
    values = np.where(finite, signal, 0.0)
    kernel = np.ones(2 * half_width + 1)
    total = np.stack([np.convolve(row, kernel, mode="same") for row in values])
    count = np.stack([np.convolve(row, kernel, mode="same") for row in finite.astype(float)])
    with np.errstate(invalid="ignore", divide="ignore"):
        out = total / count
    out[~finite] = np.nan
    return out


@contextmanager
def _quiet() -> Iterator[None]:
    """Silence numpy's all-NaN slice warnings (NaN is the documented answer there)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield
