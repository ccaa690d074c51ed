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

What the delay trades against is taken out of ``g`` before the step: the part of ``g`` a
small change of the camera's own parameters could explain (its linearisation on the 3-D
points: an affine camera's 8 parameters, a perspective camera's 11 projective ones; none
for known cameras) is projected out, by weighted least squares over all its detections.
A subject walking at constant speed moves every point alike, a change of the camera's
translation explains it, and the delay is then (rightly) not determined.

The uncertainty of a delay is from a moving-block bootstrap over time (blocks of
``max(5, n / 10)`` frames, so that the detector's noise and the model's misfit, both
correlated in time, stay together) of the last Gauss-Newton step: the root mean square of
the replicates' steps, or of the steps of each third of the recording alone when larger
(a misfit that changes over the recording), combined with 1.5 times the last move when
the alternation stopped before converging. The curvature's ``s / sqrt(sum(w g.g))`` of
independent noise was measured 100x too small on real walking motion (0.002-0.004 frame
for errors up to 0.49). What it cannot see: a misfit of the camera model the same over the
whole recording (measured, the simulated lab through the weak-perspective model: the
delays 0.08-0.16 frame low, at sigma 0.09-0.14).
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

__all__ = ["bootstrap_step", "camera_directions", "profiled_derivative", "refine_delays"]

FloatArray = NDArray[np.float64]

HUBER_K = 1.345  # in robust standard deviations: 95 % efficiency for Gaussian noise
MAX_STEP = 0.5  # frames per Gauss-Newton step
SPAN = 2  # frames either side of the central difference
N_BOOT = 200  # bootstrap replicates of the delay step


def camera_directions(points3d: FloatArray, pixels: FloatArray, projective: bool) -> FloatArray:
    """Image motions a small change of one camera's parameters makes, per detection.

    Parameters
    ----------
    points3d : (n, 3) array
        The 3-D points of the camera's detections (any frame: the camera's own).
    pixels : (n, 2) array
        Their predicted pixels.
    projective : bool
        False: an affine camera (``x = A X + b``: 8 parameters); True: a projective one
        (``x = (P_1 X~) / (P_3 X~)`` linearised: 11), which holds every pinhole camera.

    Returns
    -------
    (2 n, n_params) array
        Row ``2 i`` the change of detection ``i``'s x per parameter, ``2 i + 1`` of its y.
    """
    n = points3d.shape[0]
    scale = float(np.sqrt(np.mean(np.sum((points3d - points3d.mean(0)) ** 2, axis=1)))) or 1.0
    homogeneous = np.c_[(points3d - points3d.mean(0)) / scale, np.ones(n)]
    columns = 12 if projective else 8
    out = np.zeros((2 * n, columns))
    out[0::2, 0:4] = homogeneous
    out[1::2, 4:8] = homogeneous
    if projective:
        centred = pixels - pixels.mean(0)
        size = float(np.sqrt(np.mean(np.sum(centred**2, axis=1)))) or 1.0
        out[0::2, 8:12] = -(centred[:, :1] / size) * homogeneous
        out[1::2, 8:12] = -(centred[:, 1:] / size) * homogeneous
    return out


def profiled_derivative(
    derivative: FloatArray, weights: FloatArray, directions: FloatArray | None
) -> FloatArray:
    """Return the part of the image's time derivative no change of the camera explains.

    ``derivative`` (n, 2), ``weights`` (n,), ``directions`` (2 n, n_params) from
    :func:`camera_directions` (None: the camera is known, nothing is taken out).
    Weighted least squares residual of the derivative on the directions.
    """
    if directions is None:
        return derivative
    root = np.sqrt(np.repeat(weights, 2))
    flat = derivative.reshape(-1)
    theta, *_ = np.linalg.lstsq(directions * root[:, None], flat * root, rcond=None)
    return np.asarray((flat - directions @ theta).reshape(-1, 2), dtype=np.float64)


def bootstrap_step(
    frames: NDArray[np.int64],
    numerator: FloatArray,
    curvature: FloatArray,
    n_frames: int,
    *,
    seed: int = 0,
) -> float:
    """Return the delay step's spread in frames: block bootstrap, or the thirds if larger.

    The root mean square of the step over moving-block bootstrap replicates, or of the
    steps of the first, middle and last third of the recording alone, whichever is
    larger. ``frames`` (n,) each detection's frame row, ``numerator`` (n,) its
    ``w g.r``, ``curvature`` (n,) its ``w g.g``; ``inf`` when a replicate or a third has
    no curvature.
    """
    num = np.bincount(frames, weights=numerator, minlength=n_frames)
    den = np.bincount(frames, weights=curvature, minlength=n_frames)
    block = max(5, n_frames // 10)
    if n_frames < block + 1:
        return float("inf")
    n_blocks = int(np.ceil(n_frames / block))
    rng = np.random.default_rng(seed)
    starts = rng.integers(0, n_frames - block + 1, size=(N_BOOT, n_blocks))
    rows = (starts[:, :, None] + np.arange(block)).reshape(N_BOOT, -1)[:, :n_frames]
    total = den[rows].sum(axis=1)
    if not np.all(total > 0):
        return float("inf")
    steps = num[rows].sum(axis=1) / total
    boot = float(np.sqrt(np.mean(steps**2)))
    # each third of the recording alone: a misfit that changes over the recording (the
    # subject moving elsewhere, in another way) moves these more than the blocks show
    thirds = [
        (num[part].sum(), den[part].sum()) for part in np.array_split(np.arange(n_frames), 3)
    ]
    if not all(d > 0 for _, d in thirds):
        return float("inf")
    spread = float(np.sqrt(np.mean([(n_ / d) ** 2 for n_, d in thirds])))
    return max(boot, spread)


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
        One standard deviation in frames from the block bootstrap of the last step
        (0 for the views not estimated; ``inf`` where the motion gives no curvature).
    iterations : int
        The alternations made.
    """
    from mvfactor.errors import InputWarning
    from mvfactor.pipeline import reconstruct
    from mvfactor.sync.resample import apply_offsets

    options = dict(reconstruct_options or {})
    offsets = {view: float(offsets_frames.get(view, 0.0)) for view in tracks.views}
    sigma = {view: 0.0 for view in tracks.views}
    done = 0
    last: dict[str, float] = {}  # each delay's last move, frames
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
        projective = options.get("camera") == "perspective"
        known = "calibration" in options
        points = result.points3d
        for v, view in enumerate(tracks.views):
            if view not in estimate and v > 0:
                continue
            r = (xy[v] - predicted[v]).reshape(-1, 2)
            g = derivative[v].reshape(-1, 2)
            rows = np.repeat(np.arange(xy.shape[1]), xy.shape[2])
            where = points.reshape(-1, 3)
            ok = (
                np.isfinite(r).all(axis=1)
                & np.isfinite(g).all(axis=1)
                & np.isfinite(where).all(axis=1)
            )
            if ok.sum() < 20:
                sigma[view] = float("inf")
                continue
            r, g, rows, where = r[ok], g[ok], rows[ok], where[ok]
            scale = max(1.4826 * float(np.median(np.abs(r - np.median(r, axis=0)))), 1e-6)
            w = _huber_weights(np.linalg.norm(r, axis=1), scale)
            directions = (
                None
                if known
                else camera_directions(where, predicted[v].reshape(-1, 2)[ok], projective)
            )
            g = profiled_derivative(g, w, directions)
            each = w * np.sum(g * g, axis=1)
            curvature = float(np.sum(each))
            if curvature <= 0:
                sigma[view] = float("inf")
                continue
            numerator = w * np.sum(g * r, axis=1)
            steps[view] = float(np.sum(numerator)) / curvature
            sigma[view] = bootstrap_step(rows, numerator, each, xy.shape[1])
        # The first camera's clock is the reference: its own step (the 3-D drifting
        # from it) is taken off the others', so the delays do not all drift together.
        gauge = steps.pop(tracks.views[0], 0.0) if tracks.views[0] not in estimate else 0.0
        # ... and so is its step's uncertainty, which every relative delay carries
        reference = sigma[tracks.views[0]] if tracks.views[0] not in estimate else 0.0
        sigma[tracks.views[0]] = 0.0
        for view in estimate:
            if view != tracks.views[0]:
                sigma[view] = float(np.hypot(sigma[view], reference))
        largest = 0.0
        last = {}
        for view, step in steps.items():
            if view not in estimate:
                continue
            move = float(np.clip(step - gauge, -MAX_STEP, MAX_STEP))
            offsets[view] += move
            last[view] = abs(move)
            largest = max(largest, abs(move))
        if largest <= tolerance:
            break
    else:
        # stopped before converging: what the steps would still move (they shrink by
        # about a half each, measured on the simulated lab) counts as error too
        for view in estimate:
            if view != tracks.views[0]:
                sigma[view] = float(np.hypot(sigma[view], 1.5 * last.get(view, 0.0)))
    return offsets, sigma, done
