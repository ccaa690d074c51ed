"""Estimating every camera's time offset from the keypoints alone (``--sync auto``)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError, InputWarning
from mvfactor.sync.consistency import frame_costs, joint_residual
from mvfactor.sync.resample import apply_offsets, dense_frames
from mvfactor.sync.signals import correlation_by_lag, motion_signals
from mvfactor.tracks import Tracks

__all__ = [
    "SyncEstimate",
    "WholeFrameEvidence",
    "block_lags",
    "estimate_offsets",
    "mean_costs",
    "whole_frame_evidence",
    "whole_frame_offsets",
]

FloatArray = NDArray[np.float64]

# A whole-frame offset is "determined" when 2 frames of motion raise the rank-3 misfit by
# MIN_RISE (relative), the block bootstrap's RMS is within MAX_BOOTSTRAP_RMS and the
# thirds' within MAX_THIRDS_RMS (both to a fraction of a frame). Measured: the simulated
# lab 8.9-11 %, bootstrap 0.06-0.09, thirds 0.13-0.59 (all exact); the Pose2Sim demo's
# balancing 2.4-3.5 %, bootstrap 0.21-0.27, thirds 0.83-1.54 (1 frame off); the
# sleap-anipose mouse (nearly still) below 0.6 % (5-28 frames off, bootstrap from 0.0).
MIN_RISE = 0.02
# The whole-frame cost fits the rank-3 model to stretches of WINDOW frames alone
# (:func:`mvfactor.sync.consistency.frame_costs`): over a walk across a room the affine
# model's misfit hides the offset (real walking mocap through 6 perspective cameras: the
# cost's rise 1-4 %, one camera a frame off, fitted over all 84 frames; 3-13 % and every
# camera within a frame, fitted over 40). Shorter stretches absorb the offset into the
# fit (20 frames: the simulated lab a frame off).
WINDOW = 40
MAX_BOOTSTRAP_RMS = 0.35
MAX_THIRDS_RMS = 0.7
# Clock drifts beyond this (relative) are not taken for one (59.94 Hz among 60 Hz: 0.001).
MAX_DRIFT = 0.01
# Sub-frame delays of a larger standard deviation are not applied.
MAX_SUBFRAME_SIGMA = 0.5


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
        One standard deviation of each offset, in frames (0 for the first camera and
        those given by hand). "determined": the sub-frame step's, from a block bootstrap
        over time of its Gauss-Newton step with the cameras' own parameters profiled
        out (:func:`mvfactor.sync.subframe.refine_delays`); "whole frames only": at least
        0.5 (the rounding) plus the distance of the cost's fractional minimum from the
        whole frame (``centre - offset``), or the whole-frame evidence's
        (:class:`WholeFrameEvidence`) when larger; "not determined": the whole range
        searched (``max_lag``): the search's minimum says nothing about where it is.
    status : dict of view name to str
        "reference" (the first camera), "given" (by hand), "determined" (to a fraction
        of a frame), "whole frames only" (the whole frame is determined, its fraction
        is not: none applied) or "not determined" (not even the whole frame).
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
    status: dict[str, str] = field(default_factory=dict)
    evidence: dict[str, WholeFrameEvidence] = field(default_factory=dict)
    signals_before: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    signals_after: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))

    def summary(self) -> dict[str, Any]:
        """Return the JSON-ready ``sync`` entry of summary.json."""
        return {
            "offsets_frames": {k: round(float(v), 4) for k, v in self.offsets_frames.items()},
            "uncertainty_frames": {
                k: round(float(v), 4) for k, v in self.uncertainty_frames.items()
            },
            "status": dict(self.status),
            "method": self.method,
            "fixed": list(self.fixed),
        }

    def undetermined(self) -> list[str]:
        """Return the views whose offset is "not determined"."""
        return [view for view, state in self.status.items() if state == "not determined"]

    def refusal(self) -> str:
        """One line naming each undetermined camera and the motion it would need."""
        parts = []
        for view in self.undetermined():
            evidence = self.evidence.get(view)
            if evidence is None:
                parts.append(f"{view}: no frame seen by every camera")
                continue
            need = MIN_RISE / max(evidence.rise, 1e-3)
            if not np.isfinite(evidence.bootstrap_rms):
                parts.append(
                    f"{view}: fewer than 10 frames with a point seen by every camera (the "
                    "rank-3 consistency needs them; measured on the DeepFly3D fly: none)"
                )
            elif evidence.drifting:
                first, last = evidence.thirds[0], evidence.thirds[-1]
                parts.append(
                    f"{view}: its offset moves steadily from {first:+.1f} to {last:+.1f} "
                    "frames from the first to the last third of the recording: its clock "
                    f"may run {100 * abs(evidence.drift):.2f} % "
                    f"{'slower' if evidence.drift > 0 else 'faster'} than the first "
                    "camera's (59.94 Hz among 60 Hz is 0.10 %; give the rates: --fps VIEW=HZ)"
                )
            elif evidence.rise < MIN_RISE:
                parts.append(
                    f"{view}: 2 frames of motion raise the cameras' misfit by "
                    f"{100 * evidence.rise:.1f} %, {100 * MIN_RISE:.0f} % needed (about "
                    f"{need:.0f}x larger or faster movements)"
                )
            else:
                parts.append(
                    f"{view}: the parts of the recording disagree by "
                    f"{evidence.thirds_rms:.1f} frames RMS"
                )
        return (
            "The motion does not determine the time offset of "
            + "; ".join(parts)
            + ". Record a clear movement every camera sees (a jump), give the offsets "
            "by hand (--frame-offset VIEW=N), or --accept-poor-sync."
        )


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
    tracks = dense_frames(tracks)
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
    candidates = np.stack(
        [_descend(tracks.xy, start, free, lags, sweeps) for start in (still, correlated)]
    )
    costs = mean_costs(tracks.xy, candidates)
    offsets = candidates[int(np.argmin(costs))] if np.isfinite(costs).any() else still
    return {view: int(offsets[v]) for v, view in enumerate(tracks.views)}


def block_lags(
    xy: FloatArray, offsets: NDArray[np.int64], view: int, n_blocks: int = 3, reach: int = 3
) -> FloatArray:
    """Return the best offset of one camera in each of ``n_blocks`` stretches of time.

    The common time span is cut in ``n_blocks`` equal parts; in each, the lags within
    ``reach`` of the offset found are scored by the joint rank-3 residual of those frames
    alone (the model refitted to them) and the lowest is refined to a fraction of a
    frame by the parabola through it and its neighbours (:func:`parabola_minimum`).
    Where the motion determines the offset, every part finds the same; where it moves
    too little for the model's misfit and the detector's noise (a subject standing
    nearly still), the parts disagree.
    """
    n_views, n_frames = xy.shape[:2]
    low, high = int(np.max(offsets)), int(np.min(offsets)) + n_frames
    edges = np.linspace(low, high, n_blocks + 1).round().astype(np.int64)
    found = np.full(n_blocks, float(offsets[view]))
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
        if np.isfinite(costs).any():
            found[b] = trials[0] + parabola_minimum(np.asarray(costs))
    return found


def parabola_minimum(costs: FloatArray) -> float:
    """Return the position (in samples) of the minimum of evenly spaced costs.

    The lowest sample, moved by the vertex of the parabola through it and its two
    neighbours (by at most half a sample; not at the ends, nor where it is not convex).
    ``costs`` may hold ``inf``.
    """
    i = int(np.argmin(costs))
    if 0 < i < costs.size - 1 and np.isfinite(costs[i - 1 : i + 2]).all():
        left, mid, right = costs[i - 1], costs[i], costs[i + 1]
        bend = left - 2.0 * mid + right
        if bend > 0:
            return i + float(np.clip(0.5 * (left - right) / bend, -0.5, 0.5))
    return float(i)


def mean_costs(xy: FloatArray, trial_offsets: NDArray[np.int64]) -> FloatArray:
    """Mean rank-3 misfit in pixels of each trial over the frames every trial covers.

    :func:`mvfactor.sync.consistency.frame_costs` averaged over the frames; ``inf`` where a
    trial has no frame with a correspondence seen by every camera.
    """
    costs = frame_costs(xy, trial_offsets, WINDOW)
    out = np.full(costs.shape[0], np.inf)
    if costs.shape[1] == 0:
        return out
    finite = np.isfinite(costs).all(axis=0)  # frames every trial scores: the same frames
    if finite.sum() < 3:
        return out
    return np.asarray(costs[:, finite].mean(axis=1), dtype=np.float64)


@dataclass(frozen=True)
class WholeFrameEvidence:
    """What the recording says about one camera's whole-frame offset.

    Attributes
    ----------
    offset : int
        The offset found (frames, ``--frame-offset``'s sign).
    bootstrap_rms : float
        Root mean square difference, in frames, between the whole recording's lowest-cost
        lag and each block-bootstrap replicate's (both to a fraction of a frame; blocks
        of consecutive frames, so that detector noise correlated in time stays together).
    thirds : (3,) float array
        The lag each third of the recording finds alone (:func:`block_lags`).
    thirds_rms : float
        Root mean square of ``thirds`` minus the whole recording's lag (both to a
        fraction of a frame, :func:`parabola_minimum`): the model's misfit correlated
        over longer than a block (a subject moving differently in each part) shows here.
    rise : float
        Relative rise of the mean cost from its lowest lag to 2 frames either side (the
        smaller side): how much the motion over 2 frames stands out of the misfit.
    drift : float
        The change of the thirds' lags per frame (first to last third, frames per
        frame): a clock running slower than the reference's by ``drift`` (relative).
    centre : float
        The whole recording's lowest-cost lag to a fraction of a frame
        (:func:`parabola_minimum`), the other cameras at their whole frames: it is pulled
        towards their mean delay, so it is not a sub-frame estimate; ``centre - offset``
        says how far the whole frame may be from the truth beyond the rounding.
    """

    offset: int
    bootstrap_rms: float
    thirds: FloatArray
    thirds_rms: float
    rise: float
    centre: float
    drift: float = 0.0

    @property
    def sigma(self) -> float:
        """One standard deviation of the whole-frame offset in frames (the larger measure)."""
        return max(self.bootstrap_rms, self.thirds_rms)

    @property
    def drifting(self) -> bool:
        """Whether the thirds' lags move steadily, by a frame or more (a clock drift).

        Steadily: each third further than the one before by over 0.2 frame, the middle
        within a quarter of the change from the line between the others, and a rate
        within :data:`MAX_DRIFT` (a clock off by more is another frame rate, not a drift;
        the Pose2Sim demo's thirds, 6.1 to 8.7 frames over 100, are a disagreement).
        """
        if self.thirds.size != 3:
            return False
        first, middle, last = (float(x) for x in self.thirds)
        change = last - first
        steps = np.diff(self.thirds)
        return bool(
            (np.all(steps > 0.2) or np.all(steps < -0.2))
            and abs(change) >= 1.0
            and abs(middle - 0.5 * (first + last)) <= 0.25 * abs(change)
            and abs(self.drift) <= MAX_DRIFT
        )

    @property
    def determined(self) -> bool:
        """Whether the whole frame is known (see :data:`MIN_RISE` and the RMS limits)."""
        return (
            not self.drifting
            and self.rise >= MIN_RISE
            and self.bootstrap_rms <= MAX_BOOTSTRAP_RMS
            and self.thirds_rms <= MAX_THIRDS_RMS
        )


def whole_frame_evidence(
    xy: FloatArray,
    offsets: NDArray[np.int64],
    view: int,
    *,
    reach: int = 4,
    n_boot: int = 200,
    seed: int = 0,
) -> WholeFrameEvidence:
    """Measure how well the recording determines one camera's whole-frame offset.

    The per-frame rank-3 misfit (:func:`mvfactor.sync.consistency.frame_costs`) at the
    lags within ``reach`` of ``offsets[view]`` (the others held) is resampled in moving
    blocks of ``max(5, n / 10)`` frames (``n_boot`` replicates, seeded) and each
    replicate's lowest lag noted; the thirds of the recording are searched alone
    (:func:`block_lags`). Neither sees a misfit common to the whole recording (a
    detector's bias the same in every frame); the rise of the cost measures the
    motion against it.
    """
    trials = offsets[view] + np.arange(-reach, reach + 1)
    matrix = np.repeat(offsets[None], trials.size, axis=0)
    matrix[:, view] = trials
    costs = frame_costs(xy, matrix, WINDOW)
    costs = costs[:, np.isfinite(costs).all(axis=0)]
    n = costs.shape[1]
    thirds = block_lags(xy, offsets, view)
    thirds_rms = float(np.sqrt(np.mean((thirds - offsets[view]) ** 2.0)))
    if n < 10 or not np.isfinite(costs).all():
        return WholeFrameEvidence(
            int(offsets[view]), float("inf"), thirds, thirds_rms, 0.0, float(offsets[view])
        )
    mean = costs.mean(axis=1)
    centre = trials[0] + parabola_minimum(mean)  # the whole recording's, to a fraction
    thirds_rms = float(np.sqrt(np.mean((thirds - centre) ** 2.0)))
    rng = np.random.default_rng(seed)
    block = max(5, n // 10)
    n_blocks = int(np.ceil(n / block))
    starts = rng.integers(0, n - block + 1, size=(n_boot, n_blocks))
    rows = (starts[:, :, None] + np.arange(block)).reshape(n_boot, -1)[:, :n]
    replicate = costs[:, rows].mean(axis=2)  # (n_trials, n_boot)
    picked = trials[0] + np.array([parabola_minimum(replicate[:, k]) for k in range(n_boot)])
    bootstrap_rms = float(np.sqrt(np.mean((picked - centre) ** 2.0)))
    at = float(np.min(mean))
    low = int(np.argmin(mean))
    sides = [mean[j] for j in (low - 2, low + 2) if 0 <= j < mean.size]
    rise = (float(min(sides)) - at) / max(at, 1e-12) if sides else 0.0
    drift = float(thirds[-1] - thirds[0]) / max(2.0 * n / 3.0, 1.0)
    return WholeFrameEvidence(
        int(offsets[view]), bootstrap_rms, thirds, thirds_rms, rise, float(centre), drift
    )


def _descend(
    xy: FloatArray,
    start: NDArray[np.int64],
    free: list[int],
    lags: NDArray[np.int64],
    sweeps: int,
) -> NDArray[np.int64]:
    """Camera-by-camera search of the lags with the lowest rank-3 misfit (:func:`mean_costs`).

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
            matrix = np.repeat(offsets[None], trials.size, axis=0)
            matrix[:, v] = trials
            costs = mean_costs(xy, matrix)
            if np.isfinite(costs).any():
                best = int(trials[int(np.argmin(costs))])
                changed |= best != offsets[v]
                offsets[v] = best
        # The free cameras together against the others (the reference): a consistent
        # group off by the same lag is a minimum no single camera's move leaves.
        shifts = np.arange(-2, 3)
        matrix = np.repeat(offsets[None], shifts.size, axis=0)
        matrix[:, free] += shifts[:, None]
        together = mean_costs(xy, matrix)
        shift = int(shifts[int(np.argmin(together))]) if np.isfinite(together).any() else 0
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
    calibration: Sequence[Any] | None = None,
    intrinsics: Sequence[Any] | None = None,
) -> SyncEstimate:
    """Estimate each camera's time offset from its 2-D tracks.

    Whole frames first (:func:`whole_frame_offsets`, no calibration), with their evidence
    (:func:`whole_frame_evidence`); then, for the cameras whose whole frame is determined,
    the fraction (:func:`mvfactor.sync.subframe.refine_delays`), kept only where its
    standard deviation is within :data:`MAX_SUBFRAME_SIGMA`.

    Parameters
    ----------
    tracks : Tracks
        Every camera on its own clock: frame ``n`` of camera ``v`` is its own ``n``-th
        frame, NaN where it did not record (read with
        :func:`mvfactor.io.multiview.keep_every_frame` so that no frame is trimmed).
    fixed : mapping of view name to float, optional
        Offsets known already (``--frame-offset``): kept, not estimated.
    subframe : bool
        Refine to a fraction of a frame; False: whole frames only.
    max_lag : int, optional
        Largest whole-frame offset tried; default a third of the frames.
    camera, image_size, min_confidence, calibration, intrinsics
        As for :func:`mvfactor.reconstruct.reconstruct`, used by the sub-frame stage
        (``min_confidence`` also for the whole-frame stage): with ``calibration`` the
        known cameras, with ``intrinsics`` (``camera="perspective"``) the known
        intrinsics, with ``camera="perspective"`` the pinhole model.
    iterations : int
        Most alternations of the sub-frame stage.

    Returns
    -------
    SyncEstimate
        With a ``status`` per camera; an undetermined camera keeps its search's offset
        (not to be trusted: :meth:`SyncEstimate.refusal` says so in one line).

    Raises
    ------
    InputError
        Fewer than two cameras, or an offset given for an unknown view.

    Warns
    -----
    InputWarning
        Naming the cameras whose offset is "whole frames only" or "not determined".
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
    tracks = dense_frames(tracks)
    if max_lag is None:
        max_lag = max(1, tracks.n_frames // 3)
    seen = tracks.with_min_confidence(min_confidence) if min_confidence > 0 else tracks
    whole_fixed = {view: int(round(float(value))) for view, value in fixed.items()}
    whole = whole_frame_offsets(seen, fixed=whole_fixed, max_lag=max_lag)
    offsets: dict[str, float] = {view: float(whole[view]) for view in tracks.views}
    offsets.update({view: float(value) for view, value in fixed.items()})
    estimated = [view for view in tracks.views[1:] if view not in fixed]
    as_array = np.array([whole[view] for view in tracks.views], dtype=np.int64)
    evidence = {
        view: whole_frame_evidence(seen.xy, as_array, tracks.views.index(view))
        for view in estimated
    }
    status = {view: "given" for view in fixed}
    status.setdefault(tracks.views[0], "reference")
    uncertainty = {view: 0.0 for view in tracks.views}
    for view in estimated:
        if evidence[view].determined:
            status[view] = "whole frames only"
            # the rounding, and how far the fraction the cost points to lies from it
            leaning = abs(evidence[view].centre - evidence[view].offset)
            uncertainty[view] = max(0.5 + leaning, evidence[view].sigma)
        else:
            status[view] = "not determined"
            uncertainty[view] = max(float(max_lag), evidence[view].sigma)
    method = "motion-signal cross-correlation + rank-3 affine consistency (whole frames)"
    refine = [view for view in estimated if status[view] == "whole frames only"]
    if subframe and refine:
        method += _subframe(
            tracks,
            offsets,
            refine,
            status,
            uncertainty,
            iterations,
            _reconstruct_options(camera, image_size, min_confidence, calibration, intrinsics),
        )
    _warn_status(status, uncertainty, subframe)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        after = motion_signals(apply_offsets(tracks, offsets))
    return SyncEstimate(
        offsets_frames=offsets,
        uncertainty_frames=uncertainty,
        method=method,
        fixed=tuple(view for view in tracks.views if view in fixed),
        status={view: status[view] for view in tracks.views},
        evidence=evidence,
        signals_before=motion_signals(tracks),
        signals_after=after,
    )


def _reconstruct_options(
    camera: str,
    image_size: Any,
    min_confidence: float,
    calibration: Sequence[Any] | None,
    intrinsics: Sequence[Any] | None,
) -> dict[str, Any]:
    """Return the sub-frame stage's :func:`mvfactor.reconstruct.reconstruct` options."""
    options: dict[str, Any] = {"camera": camera, "min_confidence": min_confidence}
    if calibration is not None:
        return {"calibration": tuple(calibration), "min_confidence": min_confidence}
    if camera == "perspective":
        # an intermediate model: the quality gate is for the final calibration
        options["accept_poor_calibration"] = True
        if intrinsics is not None:
            options["intrinsics"] = tuple(intrinsics)
    if image_size is not None and "intrinsics" not in options:
        options["image_size"] = image_size
    return options


def _subframe(
    tracks: Tracks,
    offsets: dict[str, float],
    refine: list[str],
    status: dict[str, str],
    uncertainty: dict[str, float],
    iterations: int,
    options: dict[str, Any],
) -> str:
    """Refine ``refine``'s offsets in place where the fraction is measured; the method."""
    from mvfactor.sync.subframe import refine_delays

    found, sigma, _ = refine_delays(
        tracks, offsets, estimate=refine, iterations=iterations, reconstruct_options=options
    )
    for view in refine:
        moved = abs(found[view] - offsets[view])
        if sigma[view] <= MAX_SUBFRAME_SIGMA and moved < 1.5:
            offsets[view] = float(found[view])
            uncertainty[view] = float(sigma[view])
            status[view] = "determined"
    if "calibration" in options:
        model = "the known cameras' (--calibration)"
    elif "intrinsics" in options:
        model = "perspective with the known intrinsics"
    else:
        model = str(options["camera"])
    return (
        f"; sub-frame: {model} reprojection, robust Gauss-Newton on the delays, "
        "uncertainty from a block bootstrap over time with the cameras profiled out"
    )


def _warn_status(
    status: Mapping[str, str], uncertainty: Mapping[str, float], subframe: bool
) -> None:
    """Name the cameras whose offset is not known (to a fraction of a frame, if asked)."""
    for state, what in (
        ("not determined", "the motion does not determine the time offset"),
        (
            "whole frames only",
            "the time offset is known to whole frames only (no fraction applied)",
        ),
    ):
        views = [view for view, value in status.items() if value == state]
        if views and (subframe or state == "not determined"):
            told = ", ".join(f"{view} (+-{uncertainty[view]:.2f} frames)" for view in views)
            warnings.warn(
                f"Sync: {what} of {told} (summary.json: sync.status).",
                InputWarning,
                stacklevel=3,
            )
