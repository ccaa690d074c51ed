"""Moving cameras' tracks in time: whole-frame shifts, sub-frame interpolation, frame rates.

Every function here reads a camera's 2-D track at non-integer positions on its own frame
axis by linear interpolation between the two neighbouring frames, and only when both are
seen: a gap in a track is never bridged (a position that falls on a frame exactly takes
that frame as it is). The conventions are those of ``--frame-offset``: a camera's offset
is the number of frames to add to its frame numbers, so that equal numbers mean the same
instant (positive: it started late).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError, InputWarning
from mvfactor.tracks import Tracks

__all__ = ["apply_offsets", "dense_frames", "resample_rates", "sample_track", "view_spans"]

FloatArray = NDArray[np.float64]

# A position within this many frames of an integer is read at that frame, so that
# whole-frame shifts copy the samples exactly.
_ON_FRAME = 1e-9


def sample_track(values: FloatArray, positions: FloatArray) -> FloatArray:
    """Read one camera's samples at (possibly fractional) row positions.

    Parameters
    ----------
    values : (n_frames, ...) array
        One camera's samples, one row per frame (e.g. pixels ``(n_frames, n_points, 2)``
        or confidences ``(n_frames, n_points)``), NaN where not seen.
    positions : (n_out,) array
        Row positions to read, in rows of ``values`` (0 = first row).

    Returns
    -------
    (n_out, ...) array
        Linear interpolation between the two rows around each position; NaN where
        either of them is NaN or the position lies outside ``0 .. n_frames - 1``.
    """
    values = np.asarray(values, dtype=np.float64)
    positions = np.asarray(positions, dtype=np.float64)
    n = values.shape[0]
    out = np.full((positions.size, *values.shape[1:]), np.nan)
    nearest = np.rint(positions)
    on_frame = np.abs(positions - nearest) <= _ON_FRAME
    inside = (positions >= -_ON_FRAME) & (positions <= n - 1 + _ON_FRAME)
    exact = on_frame & inside
    out[exact] = values[nearest[exact].astype(np.int64)]
    between = inside & ~on_frame
    if between.any():
        low = np.floor(positions[between]).astype(np.int64)
        weight = (positions[between] - low).reshape(-1, *([1] * (values.ndim - 1)))
        out[between] = (1.0 - weight) * values[low] + weight * values[low + 1]
    return out


def view_spans(tracks: Tracks) -> NDArray[np.int64]:
    """Each camera's time span: the rows of its first and last frame with any detection.

    Returns
    -------
    (n_views, 2) int array
        ``[first, last]`` row indices (into ``tracks.frames``) per camera.

    Raises
    ------
    InputError
        When a camera sees nothing at all.
    """
    seen = np.asarray(tracks.observed.any(axis=2), dtype=bool)
    spans = np.zeros((tracks.n_views, 2), dtype=np.int64)
    for v, view in enumerate(tracks.views):
        rows = np.flatnonzero(seen[v])
        if rows.size == 0:
            raise InputError(f"View {view!r} sees no point in any frame; expected detections.")
        spans[v] = rows[0], rows[-1]
    return spans


def dense_frames(tracks: Tracks) -> Tracks:
    """Return the tracks on consecutive frame numbers (missing ones as NaN rows)."""
    frames = tracks.frames
    if frames.size == 0 or np.all(np.diff(frames) == 1):
        return tracks
    if np.any(np.diff(frames) <= 0):
        raise InputError("Expected increasing frame numbers, got them out of order.")
    full = np.arange(frames[0], frames[-1] + 1)
    rows = frames - frames[0]
    xy = np.full((tracks.n_views, full.size, tracks.n_points, 2), np.nan)
    xy[:, rows] = tracks.xy
    confidence = None
    if tracks.confidence is not None:
        confidence = np.full(xy.shape[:3], np.nan)
        confidence[:, rows] = tracks.confidence
    return replace(tracks, xy=xy, confidence=confidence, frames=full)


def _resample(
    tracks: Tracks, positions: FloatArray, frames: NDArray[np.int64], fps: float | None
) -> Tracks:
    """Every camera read at its own row positions ``positions[v]`` (one per output frame)."""
    xy = np.stack([sample_track(tracks.xy[v], positions[v]) for v in range(tracks.n_views)])
    confidence = None
    if tracks.confidence is not None:
        confidence = np.stack(
            [sample_track(tracks.confidence[v], positions[v]) for v in range(tracks.n_views)]
        )
        confidence[np.isnan(xy[..., 0])] = np.nan
    return Tracks(xy, confidence, views=tracks.views, points=tracks.points, frames=frames, fps=fps)


def _common_frames(
    tracks: Tracks, spans: NDArray[np.int64], to_output: list[tuple[float, float]]
) -> NDArray[np.int64]:
    """Return the integer output frames that every camera's span covers.

    ``to_output[v] = (scale, shift)``: camera v's row r is at output frame
    ``frames[0] + scale * r + shift``.
    """
    low, high = -np.inf, np.inf
    for v, (scale, shift) in enumerate(to_output):
        first = tracks.frames[0] + scale * spans[v, 0] + shift
        last = tracks.frames[0] + scale * spans[v, 1] + shift
        low, high = max(low, first), min(high, last)
    start, stop = int(np.ceil(low - _ON_FRAME)), int(np.floor(high + _ON_FRAME))
    if start > stop:
        raise InputError(
            "The cameras share no instant after the offsets (their time spans do not "
            "overlap); check --frame-offset / --sync."
        )
    return np.arange(start, stop + 1, dtype=np.int64)


def apply_offsets(tracks: Tracks, offsets_frames: Mapping[str, float]) -> Tracks:
    """Shift each camera's tracks in time by its offset, onto the first camera's clock.

    Parameters
    ----------
    tracks : Tracks
        The cameras' tracks, each on its own clock (frame ``n`` of camera ``v`` is its
        own ``n``-th frame). Frames a camera did not record are NaN for it.
    offsets_frames : mapping of view name to float
        Frames to add to that camera's frame numbers (``--frame-offset``'s sign:
        positive when it started late); a camera not named keeps 0. Whole parts shift
        the samples; fractional parts interpolate between neighbouring frames (never
        across a gap).

    Returns
    -------
    Tracks
        The frames that every camera's span (first to last detection) covers after
        the offsets, numbered as the input's (the first camera's numbering when its
        offset is 0). An :class:`~mvfactor.errors.InputWarning` says when frames were
        trimmed.

    Raises
    ------
    InputError
        For an unknown view, a non-finite offset, or no instant common to all cameras.
    """
    offsets = _checked_offsets(tracks, offsets_frames)
    tracks = dense_frames(tracks)
    spans = view_spans(tracks)
    d = np.array([offsets.get(view, 0.0) for view in tracks.views])
    frames = _common_frames(tracks, spans, [(1.0, float(x)) for x in d])
    positions = (frames - tracks.frames[0])[None, :] - d[:, None]
    result = _resample(tracks, positions.astype(np.float64), frames, tracks.fps)
    if frames.size < tracks.n_frames:
        warnings.warn(
            f"After the time offsets the cameras share {frames.size} of the "
            f"{tracks.n_frames} frames; kept frames {frames[0]}..{frames[-1]}.",
            InputWarning,
            stacklevel=2,
        )
    return result


def resample_rates(tracks: Tracks, rates: Mapping[str, float]) -> Tracks:
    """Resample cameras recorded at other frame rates onto the first camera's clock.

    Parameters
    ----------
    tracks : Tracks
        Each camera's frames on its own clock, frame ``n`` of camera ``v`` taken at
        ``n / rates[v]`` seconds (after any ``--frame-offset``, counted in its own frames).
    rates : mapping of view name to float
        Frame rates in Hz. Every camera must have one, unless all the named ones equal
        ``tracks.fps`` (then nothing changes).

    Returns
    -------
    Tracks
        Every camera sampled at the first camera's frames (linear interpolation in time,
        never across a gap), trimmed to the instants every camera covers; ``fps`` is the
        first camera's rate.

    Raises
    ------
    InputError
        For an unknown view, a rate that is not a positive number, or a camera without
        a rate.
    """
    unknown = sorted(set(rates) - set(tracks.views))
    if unknown:
        raise InputError(
            f"--fps names unknown view(s) {', '.join(map(repr, unknown))}; the views are "
            f"{', '.join(map(repr, tracks.views))}."
        )
    given: dict[str, float] = {}
    for view, rate in rates.items():
        value = float(rate)
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"--fps {view}={rate}: expected a positive frame rate in Hz.")
        given[view] = value
    default = tracks.fps
    missing = [view for view in tracks.views if view not in given and default is None]
    if missing:
        raise InputError(
            f"--fps gives the frame rates of some cameras but not of {', '.join(missing)}; "
            "give VIEW=HZ for every camera (or a plain --fps HZ for the others)."
        )
    per_view = [given.get(view, default or 0.0) for view in tracks.views]
    reference = per_view[0]
    if all(rate == reference for rate in per_view):
        return replace(tracks, fps=reference)
    tracks = dense_frames(tracks)
    spans = view_spans(tracks)
    # camera v's row r is at time (frames[0] + r) / rate_v; output frame F at F / reference
    f0 = tracks.frames[0]
    to_output = [(reference / rate, f0 * (reference / rate - 1.0)) for rate in per_view]
    frames = _common_frames(tracks, spans, to_output)
    positions = np.stack([frames * (rate / reference) - f0 for rate in per_view])
    return _resample(tracks, positions, frames, reference)


def _checked_offsets(tracks: Tracks, offsets_frames: Mapping[str, float]) -> dict[str, float]:
    unknown = sorted(set(offsets_frames) - set(tracks.views))
    if unknown:
        raise InputError(
            f"Time offsets name unknown view(s) {', '.join(map(repr, unknown))}; the views "
            f"are {', '.join(map(repr, tracks.views))}."
        )
    offsets: dict[str, float] = {}
    for view, value in offsets_frames.items():
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = np.nan
        if not np.isfinite(number):
            raise InputError(f"Expected a finite time offset for {view!r}, got {value!r}.")
        offsets[view] = number
    return offsets
