"""Estimating every camera's time offset from the keypoints alone (``--sync auto``)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError, InputWarning
from mvfactor.sync.consistency import joint_residual
from mvfactor.sync.resample import _dense, apply_offsets
from mvfactor.sync.signals import correlation_by_lag, motion_signals
from mvfactor.tracks import Tracks

__all__ = ["SyncEstimate", "block_lags", "estimate_offsets", "whole_frame_offsets"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SyncEstimate:
    """The cameras' time offsets, estimated from their 2-D tracks.

    Attributes
    ----------
    offsets_frames : dict of view name to float
        Frames to add to each camera's frame numbers (``--frame-offset``'s sign:
        positive when it started late), on the first camera's clock (its offset 0,
        unless given by hand).
    uncertainty_frames : dict of view name to float
        How far off each offset may be, in frames (0 for the first camera and those given
        by hand). Whole frames: the largest difference between the recording's offset and
        those of its first, middle and last thirds alone (at least 0.5, the rounding);
        sub-frame: one standard deviation from the cost's curvature, which covers the
        noise only, not a camera model's misfit.
    method : str
        How they were found.
    fixed : tuple of str
        The views whose offsets were given, not estimated.
    signals_before, signals_after : (n_views, n_frames) arrays
        The cameras' motion signals (:func:`mvfactor.sync.motion_signals`) as read and
        after the offsets, for the report.
    """

    offsets_frames: dict[str, float]
    uncertainty_frames: dict[str, float]
    method: str
    fixed: tuple[str, ...] = ()
    signals_before: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    signals_after: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))

    def summary(self) -> dict[str, Any]:
        """Return the JSON-ready ``sync`` entry of summary.json."""
        return {
            "offsets_frames": {k: round(float(v), 4) for k, v in self.offsets_frames.items()},
            "uncertainty_frames": {
                k: round(float(v), 4) for k, v in self.uncertainty_frames.items()
            },
            "method": self.method,
            "fixed": list(self.fixed),
        }


def whole_frame_offsets(
    tracks: Tracks,
    *,
    fixed: Mapping[str, int] | None = None,
    max_lag: int | None = None,
    sweeps: int = 3,
) -> dict[str, int]:
    """Whole-frame offsets: cross-correlation of motion signals, decided by geometry.

    First, each camera's motion signal is cross-correlated with the first camera's
    (:func:`mvfactor.sync.signals.correlation_by_lag`) and its best lag is the start.
    Then, camera by camera (``sweeps`` times over all), every lag within ``max_lag`` is
    scored by the joint rank-3 affine residual of all cameras at their current offsets
    (:func:`mvfactor.sync.consistency.joint_residual`, no calibration needed) and the
    lowest is kept: correspondences of different instants do not fit one 3-D motion.

    Parameters
    ----------
    tracks : Tracks
        Every camera on its own clock (NaN where it did not record).
    fixed : mapping of view name to int, optional
        Offsets known already; not estimated.
    max_lag : int, optional
        Largest offset magnitude tried, frames; default a third of the frames.
    sweeps : int
        Passes of the camera-by-camera search.

    Returns
    -------
    dict of view name to int
        Offsets in frames, the first camera's 0 (unless fixed).
    """
    tracks = _dense(tracks)
    fixed = dict(fixed or {})
    n = tracks.n_frames
    if max_lag is None:
        max_lag = max(1, n // 3)
    lags = np.arange(-max_lag, max_lag + 1)
    signals = motion_signals(tracks)
    free = [v for v, view in enumerate(tracks.views) if view not in fixed and v > 0]
    still = np.zeros(tracks.n_views, dtype=np.int64)
    for v, view in enumerate(tracks.views):
        still[v] = int(fixed.get(view, 0))
    correlated = still.copy()
    for v in free:
        corr = correlation_by_lag(signals[0], signals[v], lags)
        if np.isfinite(corr).any():
            correlated[v] = still[0] + int(lags[np.nanargmax(corr)])
    best_cost, offsets = np.inf, still
    for start in (still, correlated):
        found = _descend(tracks.xy, start, free, lags, sweeps)
        cost = joint_residual(tracks.xy, found)
        if cost < best_cost:
            best_cost, offsets = cost, found
    return {view: int(offsets[v]) for v, view in enumerate(tracks.views)}


def block_lags(
    xy: FloatArray, offsets: NDArray[np.int64], view: int, n_blocks: int = 3, reach: int = 3
) -> NDArray[np.int64]:
    """Return the best whole-frame offset of one camera in each of ``n_blocks`` stretches of time.

    The common time span is cut in ``n_blocks`` equal parts; in each, the lags within
    ``reach`` of the offset found are scored by the joint rank-3 residual of those frames
    alone. Where the motion determines the offset, every part finds the same; where it
    moves too little for the model's misfit and the detector's noise (a subject standing
    nearly still), the parts disagree.
    """
    n_views, n_frames = xy.shape[:2]
    low, high = int(np.max(offsets)), int(np.min(offsets)) + n_frames
    edges = np.linspace(low, high, n_blocks + 1).round().astype(np.int64)
    found = np.zeros(n_blocks, dtype=np.int64)
    trials = offsets[view] + np.arange(-reach, reach + 1)
    for b in range(n_blocks):
        masked = xy.copy()
        for u in range(n_views):
            when = np.arange(n_frames) + offsets[u]  # each own frame on the common clock
            masked[u, (when < edges[b]) | (when >= edges[b + 1])] = np.nan
        costs = []
        for value in trials:
            trial = offsets.copy()
            trial[view] = value
            costs.append(joint_residual(masked, trial))
        found[b] = trials[int(np.argmin(costs))] if np.isfinite(costs).any() else offsets[view]
    return found


def _descend(
    xy: FloatArray,
    start: NDArray[np.int64],
    free: list[int],
    lags: NDArray[np.int64],
    sweeps: int,
) -> NDArray[np.int64]:
    """Camera-by-camera search of the lags with the lowest joint rank-3 residual.

    The first sweep tries every lag; the later ones the lags within 2 of the current.
    After each sweep the free cameras are also moved together by up to 2 frames.
    """
    offsets = start.copy()
    for sweep in range(sweeps):
        changed = False
        for v in free:
            if sweep == 0:
                trials = offsets[0] + lags
            else:
                trials = offsets[v] + np.arange(-2, 3)
                trials = trials[np.abs(trials - offsets[0]) <= lags[-1]]
            costs = np.full(trials.size, np.inf)
            for i, value in enumerate(trials):
                trial = offsets.copy()
                trial[v] = value
                costs[i] = joint_residual(xy, trial)
            if np.isfinite(costs).any():
                best = int(trials[int(np.argmin(costs))])
                changed |= best != offsets[v]
                offsets[v] = best
        # The free cameras together against the others (the reference): a consistent
        # group off by the same lag is a minimum no single camera's move leaves.
        together = []
        for shift in (-2, -1, 0, 1, 2):
            trial = offsets.copy()
            trial[free] += shift
            together.append(joint_residual(xy, trial))
        shift = (-2, -1, 0, 1, 2)[int(np.argmin(together))]
        if shift:
            offsets[free] += shift
            changed = True
        if not changed and sweep > 0:
            break
    return offsets


def estimate_offsets(
    tracks: Tracks,
    *,
    fixed: Mapping[str, float] | None = None,
    subframe: bool = True,
    max_lag: int | None = None,
    camera: str = "weak-perspective",
    image_size: Any = None,
    min_confidence: float = 0.0,
    iterations: int = 4,
) -> SyncEstimate:
    """Estimate each camera's time offset from its 2-D tracks, without a calibration.

    Parameters
    ----------
    tracks : Tracks
        Every camera on its own clock: frame ``n`` of camera ``v`` is its own ``n``-th
        frame, NaN where it did not record (read with
        :func:`mvfactor.io.multiview.keep_every_frame` so that no frame is trimmed).
    fixed : mapping of view name to float, optional
        Offsets known already (``--frame-offset``): kept, not estimated.
    subframe : bool
        Refine to a fraction of a frame (:func:`mvfactor.sync.subframe.refine_delays`:
        reconstructions at the current offsets alternating with Gauss-Newton steps on
        the delays); False: whole frames only.
    max_lag : int, optional
        Largest whole-frame offset tried; default a third of the frames.
    camera, image_size, min_confidence
        As for :func:`mvfactor.reconstruct.reconstruct`, used by the sub-frame stage
        (``min_confidence`` also for the whole-frame stage).
    iterations : int
        Most alternations of the sub-frame stage.

    Returns
    -------
    SyncEstimate

    Raises
    ------
    InputError
        Fewer than two cameras, or an offset given for an unknown view.

    Warns
    -----
    InputWarning
        When the first, middle and last thirds of the recording disagree on a camera's
        whole-frame offset by more than a frame of standard error (:func:`block_lags`):
        the motion barely determines it.
    """
    if tracks.n_views < 2:
        raise InputError(f"Expected at least two cameras to synchronise, got {tracks.n_views}.")
    fixed = dict(fixed or {})
    unknown = sorted(set(fixed) - set(tracks.views))
    if unknown:
        raise InputError(
            f"Fixed offsets name unknown view(s) {', '.join(map(repr, unknown))}; the views "
            f"are {', '.join(map(repr, tracks.views))}."
        )
    tracks = _dense(tracks)
    seen = tracks.with_min_confidence(min_confidence) if min_confidence > 0 else tracks
    whole_fixed = {view: int(round(float(value))) for view, value in fixed.items()}
    whole = whole_frame_offsets(seen, fixed=whole_fixed, max_lag=max_lag)
    offsets: dict[str, float] = {view: float(whole[view]) for view in tracks.views}
    offsets.update({view: float(value) for view, value in fixed.items()})
    estimated = [view for view in tracks.views[1:] if view not in fixed]
    as_array = np.array([whole[view] for view in tracks.views], dtype=np.int64)
    parts = {view: block_lags(seen.xy, as_array, tracks.views.index(view)) for view in estimated}
    # how far each third of the recording puts the offset from the whole's: where the
    # motion determines it they agree within a frame (detector noise); beyond, the
    # offset is not known to a frame
    spread = {view: float(np.max(np.abs(lags - whole[view]))) for view, lags in parts.items()}
    loose = {view: parts[view] for view in estimated if spread[view] > 1}
    if loose:
        told = "; ".join(
            f"{view}: {', '.join(f'{int(n):+d}' for n in lags)}" for view, lags in loose.items()
        )
        warnings.warn(
            f"The motion barely determines the time offset of {', '.join(loose)}: the first, "
            f"middle and last third of the recording give {told} frames (summary.json: "
            "sync.uncertainty_frames). Record a clear movement every camera sees (a jump), "
            "or give the offsets by hand (--frame-offset VIEW=N).",
            InputWarning,
            stacklevel=2,
        )
    uncertainty = {
        view: max(0.5, spread[view]) if view in estimated else 0.0 for view in tracks.views
    }
    method = "motion-signal cross-correlation + rank-3 affine consistency (whole frames)"
    if subframe and estimated:
        from mvfactor.sync.subframe import refine_delays

        options: dict[str, Any] = {"camera": camera, "min_confidence": min_confidence}
        if camera == "perspective":
            # an intermediate model: the quality gate is for the final calibration
            options["accept_poor_calibration"] = True
        if image_size is not None:
            options["image_size"] = image_size
        offsets, sigma, _ = refine_delays(
            tracks,
            offsets,
            estimate=estimated,
            iterations=iterations,
            reconstruct_options=options,
        )
        uncertainty = {view: float(sigma[view]) for view in tracks.views}
        method += f"; sub-frame: {camera} reprojection, robust Gauss-Newton on the delays"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        after = motion_signals(apply_offsets(tracks, offsets))
    return SyncEstimate(
        offsets_frames=offsets,
        uncertainty_frames=uncertainty,
        method=method,
        fixed=tuple(view for view in tracks.views if view in fixed),
        signals_before=motion_signals(tracks),
        signals_after=after,
    )
