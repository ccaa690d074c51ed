"""Sub-frame time offsets: the delays that make the cameras agree on one 3-D motion.

At the true delays, every camera's track, read at its own delay (interpolated between its
frames), is the image of one 3-D motion. This refines the delays jointly with the cameras
by alternation: (1) shift the tracks by the current delays and reconstruct
(:func:`mvfactor.reconstruct.reconstruct`: cameras and 3-D); (2) per camera, one robust
Gauss-Newton step on its delay: the reprojection residual ``r = x(t - d) - P X(t)`` is
linear in a small change of ``d`` through the track's time derivative ``g = dx/dt``
(central differences over +-2 frames of the reprojected model, less noisy than
the track), ``r(d + e) = r - g e``, so
``e = sum(w g.r) / sum(w g.g)`` with Huber weights ``w`` at the residuals' robust scale;
repeat. Differences never span a gap (a sample without both neighbours does not count).
The uncertainty of a delay is ``s / sqrt(sum(w g.g))``: the robust residual scale ``s``
over the square root of the cost's curvature.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import DegenerateDataWarning
from mvfactor.model_check import WRONG_MODEL
from mvfactor.tracks import Tracks

__all__ = ["refine_delays"]

FloatArray = NDArray[np.float64]

HUBER_K = 1.345  # in robust standard deviations: 95 % efficiency for Gaussian noise
MAX_STEP = 0.5  # frames per Gauss-Newton step
SPAN = 2  # frames either side of the central difference


def _huber_weights(residual: FloatArray, scale: float) -> FloatArray:
    size = np.abs(residual) / (HUBER_K * scale)
    return np.where(size <= 1.0, 1.0, 1.0 / np.maximum(size, 1e-12))


def refine_delays(
    tracks: Tracks,
    offsets_frames: Mapping[str, float],
    *,
    estimate: Sequence[str],
    iterations: int = 4,
    tolerance: float = 0.005,
    reconstruct_options: Mapping[str, Any] | None = None,
) -> tuple[dict[str, float], dict[str, float], int]:
    """Refine the time offsets of some cameras to a fraction of a frame.

    Parameters
    ----------
    tracks : Tracks
        Every camera on its own clock (as for :func:`mvfactor.sync.apply_offsets`).
    offsets_frames : mapping of view name to float
        The starting offsets in frames (the whole-frame estimate); views not named 0.
    estimate : sequence of str
        The views whose offsets are refined; the others keep theirs.
    iterations : int
        Most alternations of reconstruction and delay steps.
    tolerance : float
        Stop when no delay moves by more than this many frames.
    reconstruct_options : mapping, optional
        Keyword arguments of :func:`mvfactor.reconstruct.reconstruct` (``camera``,
        ``image_size``, ``min_confidence``, ...).

    Returns
    -------
    offsets : dict of view name to float
        The refined offsets in frames (every view).
    uncertainty : dict of view name to float
        One standard deviation in frames (0 for the views not estimated).
    iterations : int
        The alternations made.
    """
    from mvfactor.errors import InputWarning
    from mvfactor.reconstruct import reconstruct
    from mvfactor.sync.resample import apply_offsets

    options = dict(reconstruct_options or {})
    offsets = {view: float(offsets_frames.get(view, 0.0)) for view in tracks.views}
    sigma = {view: 0.0 for view in tracks.views}
    done = 0
    for iteration in range(1, iterations + 1):
        done = iteration
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InputWarning)
            shifted = apply_offsets(tracks, offsets)
        with warnings.catch_warnings():  # the final reconstruction says it, once
            warnings.filterwarnings("ignore", WRONG_MODEL, DegenerateDataWarning)
            result = reconstruct(shifted, **options)
        predicted = result.reproject()
        xy = shifted.xy
        if "min_confidence" in options and shifted.confidence is not None:
            xy = shifted.with_min_confidence(float(options["min_confidence"])).xy
        # The time derivative of the model's image (less noisy than the track's, whose
        # noise in the derivative would shrink the steps), over +-SPAN frames.
        derivative = np.full_like(predicted, np.nan)
        derivative[:, SPAN:-SPAN] = (predicted[:, 2 * SPAN :] - predicted[:, : -2 * SPAN]) / (
            2.0 * SPAN
        )
        steps: dict[str, float] = {}
        for v, view in enumerate(tracks.views):
            if view not in estimate and v > 0:
                continue
            r = (xy[v] - predicted[v]).reshape(-1, 2)
            g = derivative[v].reshape(-1, 2)
            ok = np.isfinite(r).all(axis=1) & np.isfinite(g).all(axis=1)
            if ok.sum() < 10:
                continue
            r, g = r[ok], g[ok]
            scale = max(1.4826 * float(np.median(np.abs(r - np.median(r, axis=0)))), 1e-6)
            w = _huber_weights(np.linalg.norm(r, axis=1), scale)
            curvature = float(np.sum(w * np.sum(g * g, axis=1)))
            if curvature <= 0:
                continue
            steps[view] = float(np.sum(w * np.sum(g * r, axis=1))) / curvature
            sigma[view] = scale / np.sqrt(curvature)
        # The first camera's clock is the reference: its own step (the 3-D drifting
        # from it) is taken off the others', so the delays do not all drift together.
        gauge = steps.pop(tracks.views[0], 0.0) if tracks.views[0] not in estimate else 0.0
        sigma[tracks.views[0]] = 0.0
        largest = 0.0
        for view, step in steps.items():
            if view not in estimate:
                continue
            move = float(np.clip(step - gauge, -MAX_STEP, MAX_STEP))
            offsets[view] += move
            largest = max(largest, abs(move))
        if largest <= tolerance:
            break
    return offsets, sigma, done
