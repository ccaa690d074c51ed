"""The data model of several people (or animals) per camera, not yet associated.

A detector or 2-D tracker run on each camera on its own sees every person in view, but
nothing says which person in one camera is which person in another. :class:`Detections`
holds what the readers give for that case (``--people all``); :mod:`mvfactor.people`
associates them across cameras and over time.

Conventions (those of :mod:`mvfactor.tracks`, with one more axis):

- ``xy``: float64 ``(n_views, n_frames, n_slots, n_points, 2)``, pixels, x right, y down,
  origin top-left; NaN where a slot holds nobody or a keypoint is not detected.
- ``confidence``: ``(n_views, n_frames, n_slots, n_points)`` in [0, 1], or None.
- ``identity``: int64 ``(n_views, n_frames, n_slots)``: the camera's own 2-D track of the
  detection (a SLEAP track, a DeepLabCut or movement individual, or an OpenPose track
  linked over time by the reader), -1 where the slot is empty or the track is unknown.
  An identity means something **within one camera only**: identity 0 in two cameras need
  not be the same person.
- A slot is only a place: the slots of a frame are its detections in any order.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError
from mvfactor.tracks import Tracks, as_float_array, given_labels

__all__ = ["Detections"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Detections:
    """2-D detections of any number of people in ``n_views`` synchronised cameras.

    Parameters
    ----------
    xy : (n_views, n_frames, n_slots, n_points, 2) array_like
        Pixels (x right, y down); NaN where not detected or the slot is empty.
    confidence : (n_views, n_frames, n_slots, n_points) array_like, optional
        Detection confidence in [0, 1]; NaN where not detected.
    identity : (n_views, n_frames, n_slots) array_like of int, optional
        The camera's own 2-D track of each detection, -1 when unknown or empty.
        Default: -1 everywhere (no tracking within the cameras).
    views, points : sequence of str, optional
        Camera and keypoint labels (default as :class:`~mvfactor.Tracks`).
    frames : sequence of int, optional
        Frame numbers, default ``0 .. n_frames - 1``.
    fps : float, optional
        Frame rate in Hz, when known.
    """

    xy: FloatArray
    confidence: FloatArray | None = None
    identity: NDArray[np.int64] | None = None
    views: tuple[str, ...] = field(default=())
    points: tuple[str, ...] = field(default=())
    frames: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    fps: float | None = None

    def __post_init__(self) -> None:
        xy = as_float_array(self.xy, "detections")
        if xy.ndim != 5 or xy.shape[-1] != 2:
            raise InputError(
                "Expected `detections` to have shape (n_views, n_frames, n_slots, n_points, "
                f"2), got {xy.shape}."
            )
        if np.isinf(xy).any():
            raise InputError("Expected `detections` to be finite or NaN, got infinite values.")
        nan = np.isnan(xy)
        half = nan[..., 0] != nan[..., 1]
        if half.any():
            xy = xy.copy()
            xy[half] = np.nan
        confidence = self.confidence
        if confidence is not None:
            confidence = as_float_array(confidence, "confidence")
            if confidence.shape != xy.shape[:4]:
                raise InputError(
                    "Expected `confidence` to have shape (n_views, n_frames, n_slots, "
                    f"n_points) = {xy.shape[:4]}, got {confidence.shape}."
                )
            finite = confidence[np.isfinite(confidence)]
            if np.isinf(confidence).any() or ((finite < 0) | (finite > 1)).any():
                raise InputError("Expected `confidence` to lie in [0, 1] (or be NaN).")
        identity = self.identity
        if identity is None:
            identity = np.full(xy.shape[:3], -1, dtype=np.int64)
        else:
            identity = np.asarray(identity)
            if identity.shape != xy.shape[:3] or not np.issubdtype(identity.dtype, np.integer):
                raise InputError(
                    "Expected `identity` to be integers of shape (n_views, n_frames, "
                    f"n_slots) = {xy.shape[:3]}, got {identity.dtype} of shape "
                    f"{identity.shape}."
                )
            identity = identity.astype(np.int64)
        # Tracks validates the labels, frames and fps the same way: it checks one slot's.
        flat = Tracks(
            xy[:, :, :1].reshape(xy.shape[0], xy.shape[1], -1, 2)
            if xy.shape[2]
            else np.full((xy.shape[0], xy.shape[1], xy.shape[3], 2), np.nan),
            views=cast(tuple[str, ...], given_labels(self.views) or ()),
            points=cast(tuple[str, ...], given_labels(self.points) or ()),
            frames=self.frames,
            fps=self.fps,
        )
        object.__setattr__(self, "xy", xy)
        object.__setattr__(self, "confidence", confidence)
        object.__setattr__(self, "identity", identity)
        object.__setattr__(self, "views", flat.views)
        object.__setattr__(self, "points", flat.points)
        object.__setattr__(self, "frames", flat.frames)
        object.__setattr__(self, "fps", flat.fps)

    @property
    def n_views(self) -> int:
        """Number of cameras."""
        return int(self.xy.shape[0])

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.xy.shape[1])

    @property
    def n_slots(self) -> int:
        """The most detections any camera holds in one frame."""
        return int(self.xy.shape[2])

    @property
    def n_points(self) -> int:
        """Keypoints per person."""
        return int(self.xy.shape[3])

    @property
    def present(self) -> NDArray[np.bool_]:
        """(n_views, n_frames, n_slots) bool: True where the slot holds a detection."""
        return np.asarray(~np.isnan(self.xy[..., 0]).all(axis=-1), dtype=bool)

    def slot_tracks(self, slots: ArrayLike) -> Tracks:
        """Return the tracks of one chosen detection per camera and frame.

        Parameters
        ----------
        slots : (n_views, n_frames) array_like of int
            The slot taken in each camera and frame, -1 for none.
        """
        chosen = np.asarray(slots, dtype=np.int64)
        if chosen.shape != (self.n_views, self.n_frames):
            raise InputError(
                f"Expected `slots` of shape {(self.n_views, self.n_frames)}, got {chosen.shape}."
            )
        v, t = np.indices(chosen.shape)
        safe = np.clip(chosen, 0, max(self.n_slots - 1, 0))
        xy = (
            self.xy[v, t, safe].copy()
            if self.n_slots
            else np.full((self.n_views, self.n_frames, self.n_points, 2), np.nan)
        )
        xy[chosen < 0] = np.nan
        confidence = None
        if self.confidence is not None and self.n_slots:
            confidence = self.confidence[v, t, safe].copy()
            confidence[chosen < 0] = np.nan
        return Tracks(
            xy, confidence, views=self.views, points=self.points, frames=self.frames, fps=self.fps
        )
