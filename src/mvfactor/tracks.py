"""The data model: 2-D tracks of several cameras, validated once at the boundary.

Conventions (used everywhere in mvfactor):

- ``xy``: float64 array ``(n_views, n_frames, n_points, 2)``, image coordinates in
  pixels, x to the right and y down, origin at the top-left corner of the image.
  NaN where a point is not seen in a view.
- ``confidence``: float64 array ``(n_views, n_frames, n_points)`` in [0, 1], or
  None (every observed point counts fully).
- ``views``, ``points``: labels (strings); ``frames``: integer frame numbers.
- 3-D points are ``(n_frames, n_points, 3)``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError, InputWarning

__all__ = [
    "IMAGE_MARGIN",
    "Tracks",
    "as_tracks",
    "check_image_extent",
    "detection_weights",
    "image_sizes",
    "observation_weights",
    "require_detections",
]

FloatArray = NDArray[np.float64]


def given_labels(
    values: Sequence[Any] | NDArray[Any] | None,
) -> Sequence[Any] | NDArray[Any] | None:
    """Return None when no labels were given (None or empty), else the labels as given."""
    return None if values is None or len(values) == 0 else values


def as_labels(
    values: Sequence[Any] | NDArray[Any] | None, n: int, prefix: str, name: str
) -> tuple[str, ...]:
    """Return ``n`` distinct labels as strings, or the defaults when ``values`` is None.

    The defaults are ``prefix`` and the index, zero-padded to the width of the count
    (``point00 .. point14`` for 15). ``name`` is the argument's name for the message.

    Raises
    ------
    InputError
        If there are not ``n`` labels, or one repeats.

    """
    if values is None:
        width = len(str(max(n - 1, 0)))
        return tuple(f"{prefix}{i:0{width}d}" for i in range(n))
    labels = tuple(str(v) for v in np.asarray(values, dtype=object).ravel())
    if len(labels) != n:
        raise InputError(f"Expected `{name}` to have {n} labels, got {len(labels)}.")
    seen: set[str] = set()
    for label in labels:
        if label in seen:
            raise InputError(f"Expected `{name}` to be unique, got {label!r} twice.")
        seen.add(label)
    return labels


@dataclass(frozen=True, eq=False)
class Tracks:
    """2-D tracks of ``n_points`` feature points in ``n_views`` synchronised cameras.

    Parameters
    ----------
    xy : (n_views, n_frames, n_points, 2) array_like
        Image coordinates in pixels (x right, y down); NaN where not seen. A point
        with only one of x, y given counts as not seen.
    confidence : (n_views, n_frames, n_points) array_like, optional
        Detection confidence in [0, 1]; NaN where not seen.
    views, points : sequence of str, optional
        Camera and point labels; default ``view0, view1, ...`` and ``point0, ...``,
        zero-padded to the width of the count (``point00 .. point14`` for 15).
    frames : sequence of int, optional
        Frame numbers, default ``0 .. n_frames - 1``.
    fps : float, optional
        Frame rate in Hz, when known.

    """

    xy: FloatArray
    confidence: FloatArray | None = None
    views: tuple[str, ...] = field(default=())
    points: tuple[str, ...] = field(default=())
    frames: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    fps: float | None = None

    def __post_init__(self) -> None:
        xy = as_float_array(self.xy, "tracks")
        if xy.ndim != 4 or xy.shape[-1] != 2:
            raise InputError(
                "Expected `tracks` to have shape (n_views, n_frames, n_points, 2), "
                f"got {xy.shape}."
            )
        # One pass decides the common case: a finite sum means no NaN and no inf (a sum
        # that overflows, of huge values, goes the slow way below).
        with np.errstate(over="ignore"):
            complete = bool(np.isfinite(np.sum(xy)))
        if not complete:
            if np.isinf(xy).any():
                raise InputError("Expected `tracks` to be finite or NaN, got infinite values.")
            nan = np.isnan(xy)
            half_missing = nan[..., 0] != nan[..., 1]
            if half_missing.any():
                xy = xy.copy()
                xy[half_missing] = np.nan
            complete = not nan.any()
        n_views, n_frames, n_points, _ = xy.shape
        confidence = self.confidence
        if confidence is not None:
            confidence = as_float_array(confidence, "confidence")
            if confidence.shape != xy.shape[:3]:
                raise InputError(
                    "Expected `confidence` to have shape (n_views, n_frames, n_points) = "
                    f"{xy.shape[:3]}, got {confidence.shape}."
                )
            finite = confidence[np.isfinite(confidence)]
            if np.isinf(confidence).any() or ((finite < 0) | (finite > 1)).any():
                raise InputError("Expected `confidence` to lie in [0, 1] (or be NaN).")
        frames = self.frames
        if frames is None or len(frames) == 0:
            frames = np.arange(n_frames, dtype=np.int64)
        else:
            frames = np.asarray(frames)
            if frames.shape != (n_frames,) or not np.issubdtype(frames.dtype, np.integer):
                raise InputError(
                    f"Expected `frames` to be {n_frames} integer frame numbers, "
                    f"got {frames.dtype} of shape {frames.shape}."
                )
            frames = frames.astype(np.int64)
        fps = self.fps
        if fps is not None:
            try:
                fps = float(fps)
            except (TypeError, ValueError):
                raise InputError(f"Expected `fps` to be a positive number, got {fps!r}.") from None
            if not (np.isfinite(fps) and fps > 0):
                raise InputError(f"Expected `fps` to be a positive number, got {fps}.")
        object.__setattr__(self, "xy", xy)
        object.__setattr__(self, "_complete", complete)
        object.__setattr__(self, "confidence", confidence)
        object.__setattr__(
            self, "views", as_labels(given_labels(self.views), n_views, "view", "views")
        )
        object.__setattr__(
            self, "points", as_labels(given_labels(self.points), n_points, "point", "points")
        )
        object.__setattr__(self, "frames", frames)
        object.__setattr__(self, "fps", None if fps is None else float(fps))

    @property
    def n_views(self) -> int:
        """Number of cameras (the paper's F)."""
        return int(self.xy.shape[0])

    @property
    def n_frames(self) -> int:
        """Number of frames (the paper's T)."""
        return int(self.xy.shape[1])

    @property
    def n_points(self) -> int:
        """Number of feature points (the paper's P)."""
        return int(self.xy.shape[2])

    @property
    def is_complete(self) -> bool:
        """True when every point is seen in every view and frame (no NaN)."""
        return bool(self._complete)  # type: ignore[attr-defined]

    @property
    def observed(self) -> NDArray[np.bool_]:
        """(n_views, n_frames, n_points) bool: True where the point is seen."""
        return ~np.isnan(self.xy[..., 0])

    def with_min_confidence(self, min_confidence: float) -> Tracks:
        """Return tracks where detections below ``min_confidence`` count as not seen.

        Without confidence values, nothing is removed, and a threshold above 0 warns
        (:class:`~mvfactor.errors.InputWarning`): it does nothing then.
        """
        if not 0.0 <= min_confidence <= 1.0:
            raise InputError(f"Expected `min_confidence` in [0, 1], got {min_confidence}.")
        if self.confidence is None and min_confidence > 0.0:
            warnings.warn(
                f"min_confidence {min_confidence} does nothing: the input has no confidence "
                "values (a misspelled or missing confidence column?).",
                InputWarning,
                stacklevel=2,
            )
        if self.confidence is None or min_confidence == 0.0:
            return self
        low = self.confidence < min_confidence  # NaN (unknown) confidence keeps the point
        xy = self.xy.copy()
        xy[low] = np.nan
        confidence = self.confidence.copy()
        confidence[low] = np.nan
        return replace(self, xy=xy, confidence=confidence)


def as_float_array(values: ArrayLike, name: str) -> FloatArray:
    """Return ``values`` as a float64 array; refuse what is not numbers, naming ``name``."""
    try:
        return np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Expected `{name}` to be an array of numbers: {exc}.") from None


def as_tracks(tracks: Tracks | ArrayLike, confidence: ArrayLike | None = None) -> Tracks:
    """Return ``tracks`` as a validated :class:`Tracks`.

    Parameters
    ----------
    tracks : Tracks or (n_views, n_frames, n_points, 2) array_like
        The 2-D tracks, in pixels, NaN where not seen.
    confidence : (n_views, n_frames, n_points) array_like, optional
        Replaces the confidence of ``tracks`` when given.

    """
    if isinstance(tracks, Tracks):
        if confidence is None:
            return tracks
        return replace(tracks, confidence=cast(FloatArray, confidence))
    # Tracks.__post_init__ converts and validates; the casts only inform the type checker.
    return Tracks(xy=cast(FloatArray, tracks), confidence=cast(FloatArray | None, confidence))


def detection_weights(xy: FloatArray, confidence: FloatArray | None) -> FloatArray:
    """Return each detection's weight, (n_views, n_frames, n_points).

    ``xy`` (n_views, n_frames, n_points, 2) pixels, NaN where not seen; ``confidence``
    (n_views, n_frames, n_points) or None. The weight is the confidence (1 without one,
    or where it is NaN), 0 where not seen.
    """
    weights = np.ones(xy.shape[:3]) if confidence is None else np.nan_to_num(confidence, nan=1.0)
    return np.where(np.isnan(xy[..., 0]), 0.0, weights)


def observation_weights(tracks: Tracks) -> FloatArray:
    """Return each detection's weight: :func:`detection_weights` of the tracks."""
    return detection_weights(tracks.xy, tracks.confidence)


def require_detections(tracks: Tracks, min_confidence: float = 0.0) -> int:
    """Return the number of detections; InputError naming a view that has none.

    ``min_confidence``: the threshold the tracks were cut at, named in the message.
    """
    if tracks.is_complete:
        return int(tracks.xy[..., 0].size)
    observed = tracks.observed
    seen = np.any(observed, axis=(1, 2)).tolist()
    for view, any_seen in zip(tracks.views, seen, strict=True):
        if not any_seen:
            below = (
                f" with a confidence of at least {min_confidence} (--min-confidence)"
                if min_confidence > 0.0
                else ""
            )
            raise InputError(f"View {view!r} has no detections{below}; expected at least one.")
    return int(np.count_nonzero(observed))


def image_sizes(
    image_size: tuple[int, int] | Sequence[tuple[int, int]] | None, n_views: int
) -> list[tuple[int, int]] | None:
    """One (width, height) per camera, in whole pixels, from one size or one per camera."""
    if image_size is None:
        return None
    array = np.asarray(image_size, dtype=np.float64)
    if array.shape == (2,):
        array = np.tile(array, (n_views, 1))
    if (
        array.shape != (n_views, 2)
        or not np.isfinite(array).all()
        or (array <= 0).any()
        or (array != np.round(array)).any()
    ):
        raise InputError(
            "Expected `image_size` to be (width, height) in whole pixels, for all cameras or "
            f"one per camera ({n_views}), got {image_size!r}."
        )
    return [(int(w), int(h)) for w, h in array]


#: Detections may reach beyond the image by this fraction of its size (a keypoint
#: extrapolated past the border); further, the image size is wrong.
IMAGE_MARGIN = 0.02


def check_image_extent(tracks: Tracks, sizes: Sequence[tuple[int, int]], source: str) -> None:
    """Refuse detections beyond the image size by more than :data:`IMAGE_MARGIN` of it.

    Parameters
    ----------
    tracks : Tracks
        After ``min_confidence``.
    sizes : sequence of (width, height)
        One per view.
    source : str
        Where the sizes come from, for the message ("given", "of the calibration").

    Raises
    ------
    InputError
        Naming the first such camera, the size and the extent seen; when the detections
        would fit the size with width and height swapped, it says so.

    """
    for f, (view, (width, height)) in enumerate(zip(tracks.views, sizes, strict=True)):
        xy = tracks.xy[f]
        if not np.isfinite(xy[..., 0]).any():
            continue
        low = np.nanmin(xy, axis=(0, 1))
        high = np.nanmax(xy, axis=(0, 1))
        size = np.array([width, height], dtype=np.float64)
        margin = IMAGE_MARGIN * size
        if (low >= -margin).all() and (high <= size - 1 + margin).all():
            continue
        swapped = size[::-1]
        hint = (
            "; the width and height may be swapped"
            if (low >= -IMAGE_MARGIN * swapped).all()
            and (high <= swapped - 1 + IMAGE_MARGIN * swapped).all()
            else ""
        )
        raise InputError(
            f"{view}: detections reach x {low[0]:.0f}-{high[0]:.0f}, y {low[1]:.0f}-"
            f"{high[1]:.0f} px, beyond the image size {width} x {height} (width x height) "
            f"{source}{hint}."
        )
