"""Recordings larger than memory: Algorithm S and triangulation on Dask arrays.

:func:`mvfactor.reconstruct` hands a Dask array of tracks (or :class:`ChunkedTracks`,
the same with labels) to :func:`reconstruct_chunked`. The tracks are processed in blocks
of whole frames -- the blocks of the array along its frame axis -- by the same numerics
as the in-memory path, so the results are the same up to rounding:

- **Algorithm S** (complete tracks, or ``robust=False``): pass 1 accumulates every
  block's 2F x 2F Gram matrix of the complete columns of W
  (:func:`mvfactor.affine.factorization.gram_sums`, centred within the block and merged by
  the parallel-variance formula); the eigenvectors, the metric upgrade and the gauge are
  computed on that small matrix (:func:`~mvfactor.affine.factorization.fit_from_gram`); the
  3-D points are pass 2, block by block (:func:`~mvfactor.affine.factorization.project_points`),
  returned lazily. The Gram route rather than a tall-skinny QR
  (``dask.array.linalg.tsqr``) of W^T: measured in ``BENCHMARKS.md`` (``bench_dask``).
- **Gaps and confidence** (the robust Algorithm S of :mod:`mvfactor.affine.robust`): the
  cameras, the robust scale of every reweighting round and the jump limit are fitted
  once on the calibration frames, gathered into memory
  (:func:`mvfactor.affine.robust.fit_robust_model`); every block is then triangulated with
  them fixed (:func:`mvfactor.affine.robust.robust_points`), with two frames of overlap either
  side for the temporal jump test. One eager pass sums the centroid and the
  reprojection errors; the points are a second, lazy pass.
- **Pinhole cameras** (``calibration=`` or ``camera="perspective"``): the cameras are
  given, or self-calibrated in memory on the gathered calibration frames; every block is
  triangulated with them fixed (:func:`mvfactor.triangulation.triangulate`).

What is computed when: :func:`reconstruct_chunked` runs the passes that the cameras and
the summary numbers need (reading the tracks once or twice) and returns
``Reconstruction.points3d`` (and for the robust path ``observation_status``,
``withheld``) as Dask arrays with the input's frame chunks, computed when asked for
(``.compute()``, or :func:`mvfactor.io.zarr_store.write_points3d_zarr` block by block).
Any Dask scheduler runs it: the default threads, or a ``dask.distributed`` client.

What it cannot do: Algorithm R (a factorization per frame, aligned over the whole
recording) is in memory only; the perspective self-calibration sees only the gathered
calibration frames (its affine start too), so it is close to, not equal to, the
in-memory one; the robust scale of a pinhole triangulation (``robust_sigma``) is the
calibration frames'.
"""

from __future__ import annotations

import ctypes
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from mvfactor.affine.factorization import (
    GramFit,
    GramSums,
    check_columns,
    fit_from_gram,
    gram_sums,
    project_points,
    rough_centre,
    warn_if_model_misfits,
)
from mvfactor.affine.measurement import CHUNK_COLUMNS
from mvfactor.affine.overlap.start import metric_motion
from mvfactor.affine.robust import JUMP_WINDOW
from mvfactor.affine.stage import affine_cameras, placement
from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.optional import require_dask
from mvfactor.result import Reconstruction
from mvfactor.skeletons import bone_indices, mirror_pairs
from mvfactor.vocabulary import (
    ALGORITHMS,
    ALONE,
    CAMERA_MODELS,
    DOWN_WEIGHTED,
    REJECTED,
    UNITS,
    USED,
    ambiguities,
    check_choice,
)

if TYPE_CHECKING:
    from mvfactor.affine.robust import RobustModel

__all__ = [
    "ChunkedTracks",
    "as_chunked_tracks",
    "is_chunked",
    "is_dask",
    "reconstruct_chunked",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Frames per block when the input is not chunked along frames yet: 8 views x 25
#: points x 10,000 frames are 32 MiB of tracks.
DEFAULT_CHUNK_FRAMES = 10_000
#: The robust path's temporal jump test reads this many frames either side of a block.
_OVERLAP = JUMP_WINDOW


def is_dask(value: object) -> bool:
    """Return whether ``value`` is a Dask collection (told without importing Dask)."""
    return type(value).__module__.split(".")[0] == "dask"


def is_chunked(value: object) -> bool:
    """Return whether :func:`mvfactor.reconstruct` hands ``value`` to this backend.

    A Dask array or :class:`ChunkedTracks` (told without importing Dask).
    """
    return is_dask(value) or isinstance(value, ChunkedTracks)


#: Tracks above this many bytes make the process return freed memory to the system.
TRIM_ABOVE_BYTES = 2**30
#: glibc's M_TRIM_THRESHOLD (mallopt), and the value Dask's own workers are given.
_M_TRIM_THRESHOLD = -1
_TRIM_THRESHOLD_BYTES = 65536
_trimmed = False


def _return_freed_memory() -> None:
    """Make glibc give freed memory back to the system (once per process).

    Block after block, each thread allocates and frees tens of MiB; by default glibc keeps
    what was freed in per-thread arenas, so the process's resident memory grew to about
    600-650 MiB on the 1.2 GiB benchmark instead of about 260 MiB (BENCHMARKS.md). Dask's
    distributed workers are started with ``MALLOC_TRIM_THRESHOLD_=65536`` for the same
    reason; this sets the same for the process that runs the threaded scheduler, for tracks
    above :data:`TRIM_ABOVE_BYTES` (it costs about 10% of the time, measured, which smaller
    recordings need not pay). A no-op where glibc is absent.
    """
    global _trimmed
    if _trimmed:
        return
    _trimmed = True
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD_BYTES)
    except (OSError, AttributeError):
        pass


@dataclass(frozen=True, eq=False)
class ChunkedTracks:
    """2-D tracks held as Dask arrays, in blocks of whole frames, with their labels.

    Parameters
    ----------
    xy : dask array (n_views, n_frames, n_points, 2) float64
        Pixels (x right, y down), NaN where not seen; one block along every axis but
        the frames.
    confidence : dask array (n_views, n_frames, n_points), optional
        In [0, 1], NaN where not seen; the same frame blocks as ``xy``.
    views, points : tuple of str
    frames : (n_frames,) int array
    fps : float or None

    Notes
    -----
    Build it with :func:`as_chunked_tracks` (or read one with
    :func:`mvfactor.io.zarr_store.read_tracks_zarr`); the values are checked as they
    are read (infinite values, confidence outside [0, 1] raise then).

    """

    xy: Any
    confidence: Any = None
    views: tuple[str, ...] = ()
    points: tuple[str, ...] = ()
    frames: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    fps: float | None = None

    @property
    def n_views(self) -> int:
        """Number of cameras (F)."""
        return int(self.xy.shape[0])

    @property
    def n_frames(self) -> int:
        """Number of frames (T)."""
        return int(self.xy.shape[1])

    @property
    def n_points(self) -> int:
        """Number of points (P)."""
        return int(self.xy.shape[2])

    @property
    def frame_chunks(self) -> tuple[int, ...]:
        """Frames per block."""
        return tuple(int(n) for n in self.xy.chunks[1])

    def gather(self, frames: NDArray[np.intp]) -> tuple[FloatArray, FloatArray | None]:
        """Read some frames into memory: ``xy`` and ``confidence`` of those frames."""
        dask = require_dask()
        index = np.asarray(frames, dtype=np.intp)
        parts = [self.xy[:, index]]
        if self.confidence is not None:
            parts.append(self.confidence[:, index])
        values = dask.compute(*parts)
        xy = _clean(np.asarray(values[0], dtype=np.float64))
        confidence = None if len(values) == 1 else np.asarray(values[1], dtype=np.float64)
        if confidence is not None:
            confidence = np.where(np.isnan(xy[..., 0]), np.nan, confidence)
        return xy, confidence


def as_chunked_tracks(
    tracks: Any,
    confidence: Any = None,
    *,
    views: Sequence[str] | None = None,
    points: Sequence[str] | None = None,
    frames: Sequence[int] | NDArray[np.integer[Any]] | None = None,
    fps: float | None = None,
    chunk_frames: int | None = None,
) -> ChunkedTracks:
    """Return tracks as :class:`ChunkedTracks`: Dask arrays in blocks of whole frames.

    Parameters
    ----------
    tracks : ChunkedTracks, dask array or array_like (n_views, n_frames, n_points, 2)
        Pixels, NaN where not seen. A numpy array is wrapped (it must fit in memory).
    confidence : (n_views, n_frames, n_points) dask array or array_like, optional
        Replaces that of ``tracks``.
    views, points, frames, fps : optional
        Labels, as for :class:`~mvfactor.tracks.Tracks` (defaults ``view0..``,
        ``point0..``, ``0 .. n_frames - 1``).
    chunk_frames : int, optional
        Frames per block; default the array's own blocks (``DEFAULT_CHUNK_FRAMES`` for
        an array that is not a Dask array).

    Raises
    ------
    InputError
        Wrong shapes, or labels that do not match them.

    """
    dask = require_dask()
    da = dask.array
    from mvfactor.tracks import as_labels, given_labels

    if isinstance(tracks, ChunkedTracks):
        views = tracks.views if views is None else views
        points = tracks.points if points is None else points
        frames = tracks.frames if frames is None else frames
        fps = tracks.fps if fps is None else fps
        confidence = tracks.confidence if confidence is None else confidence
        tracks = tracks.xy
    if chunk_frames is not None and (isinstance(chunk_frames, bool) or chunk_frames < 1):
        raise InputError(f"Expected `chunk_frames` to be a whole number >= 1, got {chunk_frames}.")
    xy = tracks if is_dask(tracks) else da.from_array(np.asarray(tracks, dtype=np.float64))
    if xy.ndim != 4 or xy.shape[-1] != 2:
        raise InputError(
            f"Expected `tracks` to have shape (n_views, n_frames, n_points, 2), got {xy.shape}."
        )
    if not (np.issubdtype(xy.dtype, np.floating) or np.issubdtype(xy.dtype, np.integer)):
        raise InputError(f"Expected `tracks` to hold numbers, got dtype {xy.dtype}.")
    n_views, n_frames, n_points, _ = (int(n) for n in xy.shape)
    if n_frames == 0 or n_points == 0:
        raise InputError(f"Expected `tracks` to hold frames and points, got shape {xy.shape}.")
    frame_blocks: Any = xy.chunks[1] if is_dask(tracks) else DEFAULT_CHUNK_FRAMES
    if chunk_frames is not None:
        frame_blocks = min(chunk_frames, n_frames)
    xy = xy.astype(np.float64).rechunk({0: -1, 1: frame_blocks, 2: -1, 3: -1})
    if confidence is not None:
        conf = (
            confidence
            if is_dask(confidence)
            else da.from_array(np.asarray(confidence, dtype=np.float64))
        )
        if tuple(conf.shape) != (n_views, n_frames, n_points):
            raise InputError(
                "Expected `confidence` to have shape (n_views, n_frames, n_points) = "
                f"{(n_views, n_frames, n_points)}, got {tuple(conf.shape)}."
            )
        confidence = conf.astype(np.float64).rechunk({0: -1, 1: xy.chunks[1], 2: -1})
    frame_numbers = np.arange(n_frames, dtype=np.int64)
    if frames is not None and len(frames) > 0:
        frame_numbers = np.asarray(frames)
        if frame_numbers.shape != (n_frames,) or not np.issubdtype(
            frame_numbers.dtype, np.integer
        ):
            raise InputError(
                f"Expected `frames` to be {n_frames} integer frame numbers, got "
                f"{frame_numbers.dtype} of shape {frame_numbers.shape}."
            )
        frame_numbers = frame_numbers.astype(np.int64)
    if fps is not None and not (np.isfinite(float(fps)) and float(fps) > 0):
        raise InputError(f"Expected `fps` to be a positive number, got {fps}.")
    return ChunkedTracks(
        xy=xy,
        confidence=confidence,
        views=as_labels(given_labels(views), n_views, "view", "views"),
        points=as_labels(given_labels(points), n_points, "point", "points"),
        frames=frame_numbers,
        fps=None if fps is None else float(fps),
    )


# ---------------------------------------------------------------------------------------------
# Block functions (module level, so that dask.distributed workers can unpickle them)


def _clean(xy: FloatArray) -> FloatArray:
    """Make a point with only one of x, y not seen (as :class:`~mvfactor.tracks.Tracks`)."""
    if np.isfinite(np.sum(xy)):  # one pass decides the common case: nothing missing
        return xy
    nan = np.isnan(xy)
    half = nan[..., 0] != nan[..., 1]
    if half.any():
        xy = xy.copy()
        xy[half] = np.nan
    return xy


def _prepare(
    xy: FloatArray, confidence: FloatArray | None, min_confidence: float
) -> tuple[FloatArray, FloatArray | None]:
    """Return a block's tracks as the in-memory path sees them (``with_min_confidence``)."""
    xy = _clean(np.asarray(xy, dtype=np.float64))
    if confidence is None:
        return xy, None
    confidence = np.asarray(confidence, dtype=np.float64)
    if min_confidence > 0.0:
        low = confidence < min_confidence
        xy = np.where(low[..., None], np.nan, xy)
        confidence = np.where(low, np.nan, confidence)
    return xy, confidence


@dataclass(frozen=True)
class _Scan:
    """Pass 1 over one block: the centred Gram sums and what the checks need."""

    gram: FloatArray  # (2F, 2F), centred on ``mean``
    mean: FloatArray  # (2F,) mean of the complete columns (pixels)
    n_complete: int
    n_columns: int
    observed: FloatArray  # (F,) detections per view
    n_infinite: int
    confidence_min: float
    confidence_max: float
    kept_min: float  # the least confidence kept by min_confidence

    def __add__(self, other: _Scan) -> _Scan:
        n = self.n_complete + other.n_complete
        if n == 0 or other.n_complete == 0:
            gram, mean = self.gram, self.mean
        elif self.n_complete == 0:
            gram, mean = other.gram, other.mean
        else:  # Chan, Golub & LeVeque's pairwise update of the centred sums
            delta = other.mean - self.mean
            mean = self.mean + delta * (other.n_complete / n)
            gram = (
                self.gram
                + other.gram
                + np.outer(delta, delta) * (self.n_complete * other.n_complete / n)
            )
        return _Scan(
            gram,
            mean,
            n,
            self.n_columns + other.n_columns,
            self.observed + other.observed,
            self.n_infinite + other.n_infinite,
            min(self.confidence_min, other.confidence_min),
            max(self.confidence_max, other.confidence_max),
            min(self.kept_min, other.kept_min),
        )


def _scan_block(
    xy: FloatArray, confidence: FloatArray | None, min_confidence: float, chunk_columns: int
) -> _Scan:
    raw = np.asarray(xy, dtype=np.float64)
    complete = bool(np.isfinite(np.sum(raw)))  # one pass: no NaN and no inf
    n_infinite = 0 if complete else int(np.count_nonzero(np.isinf(raw)))
    conf_min, conf_max, kept_min = np.inf, -np.inf, np.inf
    if confidence is not None:
        values = np.asarray(confidence, dtype=np.float64)
        n_infinite += int(np.count_nonzero(np.isinf(values)))
        finite = values[np.isfinite(values)]
        if finite.size:
            conf_min, conf_max = float(finite.min()), float(finite.max())
        kept = finite[finite >= min_confidence]
        kept_min = float(kept.min()) if kept.size else np.inf
    n_views = raw.shape[0]
    if n_infinite:  # refused once the pass is over; nothing else to add up
        zeros = np.zeros(2 * n_views)
        return _Scan(
            np.zeros((2 * n_views, 2 * n_views)),
            zeros,
            0,
            raw.shape[1] * raw.shape[2],
            np.zeros(n_views),
            n_infinite,
            conf_min,
            conf_max,
            kept_min,
        )
    xy, confidence = _prepare(raw, confidence, min_confidence)
    shift = rough_centre(xy)
    sums = gram_sums(xy, shift, chunk_columns)
    n = sums.n_complete
    mean_shifted = sums.sums / n if n else np.zeros(2 * n_views)
    gram = sums.gram - n * np.outer(mean_shifted, mean_shifted)
    if complete and confidence is None:
        observed = np.full(n_views, float(xy.shape[1] * xy.shape[2]))
    else:
        observed = (~np.isnan(xy[..., 0])).sum(axis=(1, 2)).astype(np.float64)
    return _Scan(
        gram=gram,
        mean=shift.T.reshape(-1) + mean_shifted,
        n_complete=n,
        n_columns=xy.shape[1] * xy.shape[2],
        observed=observed,
        n_infinite=n_infinite,
        confidence_min=conf_min,
        confidence_max=conf_max,
        kept_min=kept_min,
    )


def _points_block(
    xy: FloatArray,
    confidence: FloatArray | None,
    fit: GramFit,
    min_confidence: float,
    chunk_columns: int,
) -> FloatArray:
    xy, _ = _prepare(xy, confidence, min_confidence)
    return project_points(xy, fit, chunk_columns)[0]


def _gap_sums_block(
    xy: FloatArray,
    confidence: FloatArray | None,
    fit: GramFit,
    min_confidence: float,
    chunk_columns: int,
) -> tuple[FloatArray, FloatArray]:
    xy, _ = _prepare(xy, confidence, min_confidence)
    if np.isfinite(xy.sum()):
        return np.zeros(xy.shape[0]), np.zeros(xy.shape[0])
    _, sq_sum, count = project_points(xy, fit, chunk_columns)
    return sq_sum, count


def _own_rows(frame_index: NDArray[np.int64], n_frames: int) -> slice:
    """Return the rows of an overlapped block that are its own (blocks have >= 3 frames)."""
    left = 0 if frame_index[0] == 0 else _OVERLAP
    right = 0 if frame_index[-1] == n_frames - 1 else _OVERLAP
    return slice(left, len(frame_index) - right)


def _robust_block(
    xy: FloatArray,
    confidence: FloatArray | None,
    frame_index: NDArray[np.int64],
    model: RobustModel,
    min_confidence: float,
) -> tuple[FloatArray, FloatArray, NDArray[np.int8], BoolArray, slice]:
    from mvfactor.affine.robust import robust_points

    xy, confidence = _prepare(xy, confidence, min_confidence)
    points, status, withheld = robust_points(model, xy, confidence, int(frame_index[0]))
    return xy, points, status, withheld, _own_rows(frame_index, model.n_frames)


def _robust_sums_block(
    xy: FloatArray,
    confidence: FloatArray | None,
    frame_index: NDArray[np.int64],
    model: RobustModel,
    min_confidence: float,
) -> tuple[FloatArray, int, FloatArray, FloatArray, NDArray[np.int64], int]:
    from mvfactor.affine.robust import robust_sums

    xy, points, status, withheld, own = _robust_block(
        xy, confidence, frame_index, model, min_confidence
    )
    n_views, n_local, n_points, _ = xy.shape
    points = points.reshape(n_local, n_points, 3)[own].reshape(-1, 3)
    status = status.reshape(n_views, n_local, n_points)[:, own]
    total, n_finite, sq_sum, count = robust_sums(model, xy[:, own], points, status)
    counts = np.bincount(status.ravel(), minlength=5).astype(np.int64)
    n_withheld = int(np.count_nonzero(withheld.reshape(n_local, n_points)[own]))
    return total, n_finite, sq_sum, count, counts, n_withheld


def _robust_out_block(
    xy: FloatArray,
    confidence: FloatArray | None,
    frame_index: NDArray[np.int64],
    model: RobustModel,
    min_confidence: float,
    normalise: tuple[FloatArray, FloatArray, float],
) -> FloatArray:
    """(t, P, 3 + F + 1): the normalised points, the status of each view, withheld."""
    xy, points, status, withheld, own = _robust_block(
        xy, confidence, frame_index, model, min_confidence
    )
    centre, gauge, k = normalise
    n_views, n_local, n_points, _ = xy.shape
    points = k * (points - centre) @ gauge.T
    out = np.empty((n_local, n_points, 3 + n_views + 1))
    out[..., :3] = points.reshape(n_local, n_points, 3)
    out[..., 3 : 3 + n_views] = np.moveaxis(status.reshape(n_views, n_local, n_points), 0, -1)
    out[..., -1] = withheld.reshape(n_local, n_points)
    return out[own]


def _triangulate_block(
    xy: FloatArray,
    confidence: FloatArray | None,
    cameras: tuple[CalibratedCamera, ...],
    min_confidence: float,
) -> FloatArray:
    from mvfactor.triangulation import triangulate

    xy, confidence = _prepare(xy, confidence, min_confidence)
    return triangulate(xy, cameras, confidence)


def _triangulated_sums_block(
    xy: FloatArray,
    confidence: FloatArray | None,
    cameras: tuple[CalibratedCamera, ...],
    min_confidence: float,
) -> tuple[FloatArray, FloatArray, int]:
    from mvfactor.triangulation import reprojection_errors

    points = _triangulate_block(xy, confidence, cameras, min_confidence)
    xy, _ = _prepare(xy, confidence, min_confidence)
    distance = reprojection_errors(cameras, points, xy)
    used = np.isfinite(distance)
    observed = ~np.isnan(xy[..., 0])
    return (
        np.nansum(distance**2, axis=(1, 2)),
        np.count_nonzero(used, axis=(1, 2)).astype(np.float64),
        int(np.count_nonzero(np.all(observed, axis=0))),
    )


# ---------------------------------------------------------------------------------------------
# The passes


def _blocks(tracks: ChunkedTracks, overlap: bool = False) -> list[tuple[Any, Any, Any]]:
    """Delayed (xy, confidence, frame index) per block, overlapped by 2 frames if asked."""
    dask = require_dask()
    da = dask.array
    xy, conf = tracks.xy, tracks.confidence
    index = da.arange(tracks.n_frames, chunks=(xy.chunks[1],), dtype=np.int64)
    if overlap:
        xy, conf, index = _overlapped(tracks)
    xy_blocks = xy.to_delayed().reshape(-1)
    conf_blocks = [None] * len(xy_blocks) if conf is None else conf.to_delayed().reshape(-1)
    index_blocks = index.to_delayed().reshape(-1)
    return list(zip(xy_blocks, conf_blocks, index_blocks, strict=True))


def _overlapped(tracks: ChunkedTracks) -> tuple[Any, Any, Any]:
    da = require_dask().array
    xy, conf = tracks.xy, tracks.confidence
    index = da.arange(tracks.n_frames, chunks=(xy.chunks[1],), dtype=np.int64)
    if len(xy.chunks[1]) == 1:
        return xy, conf, index
    depth = {0: 0, 1: _OVERLAP, 2: 0, 3: 0}
    xy = da.overlap.overlap(xy, depth=depth, boundary="none", allow_rechunk=False)
    if conf is not None:
        conf = da.overlap.overlap(
            conf, depth={0: 0, 1: _OVERLAP, 2: 0}, boundary="none", allow_rechunk=False
        )
    index = da.overlap.overlap(index, depth={0: _OVERLAP}, boundary="none", allow_rechunk=False)
    return xy, conf, index


def _scan(
    tracks: ChunkedTracks, min_confidence: float, extra: Sequence[Any] = ()
) -> tuple[_Scan, list[Any]]:
    """Pass 1 over every block (and any other Dask values, computed in the same pass)."""
    dask = require_dask()
    scan = dask.delayed(_scan_block, pure=True)
    parts = [scan(x, c, min_confidence, CHUNK_COLUMNS) for x, c, _ in _blocks(tracks)]
    values = dask.compute(*parts, *extra)
    total = values[0]
    for part in values[1 : len(parts)]:
        total = total + part
    return total, list(values[len(parts) :])


def _check_scan(scan: _Scan, tracks: ChunkedTracks) -> None:
    if scan.n_infinite:
        raise InputError(
            f"Expected `tracks` to be finite or NaN, got {scan.n_infinite} infinite values."
        )
    if tracks.confidence is not None and (scan.confidence_min < 0 or scan.confidence_max > 1):
        raise InputError("Expected `confidence` to lie in [0, 1] (or be NaN).")
    if tracks.n_views < 2:
        raise InputError(
            f"Expected at least 2 views, got {tracks.n_views}: one camera cannot see depth."
        )
    for view, n_seen in zip(tracks.views, scan.observed, strict=True):
        if n_seen == 0:
            raise InputError(f"View {view!r} has no detections; expected at least one.")


def _with_min_chunk(tracks: ChunkedTracks, minimum: int) -> ChunkedTracks:
    """Merge blocks of fewer than ``minimum`` frames into their neighbours."""
    chunks = list(tracks.frame_chunks)
    if min(chunks) >= minimum or len(chunks) == 1:
        return tracks
    merged: list[int] = []
    for n in chunks:
        if merged and (merged[-1] < minimum or n < minimum):
            merged[-1] += n
        else:
            merged.append(n)
    if len(merged) > 1 and merged[-1] < minimum:
        merged[-2] += merged.pop()
    xy = tracks.xy.rechunk({1: tuple(merged)})
    conf = None if tracks.confidence is None else tracks.confidence.rechunk({1: tuple(merged)})
    return ChunkedTracks(xy, conf, tracks.views, tracks.points, tracks.frames, tracks.fps)


def reconstruct_chunked(
    tracks: Any,
    algorithm: str = "S",
    camera: str = "weak-perspective",
    confidence: Any = None,
    *,
    min_confidence: float = 0.0,
    robust: bool | None = None,
    image_size: Any = None,
    distortion: str = "none",
    shared_intrinsics: bool | str = "auto",
    refine_principal_point: bool | str = False,
    bones: Sequence[tuple[str, str]] | None = None,
    calibration: Sequence[CalibratedCamera] | None = None,
    accept_poor_calibration: bool = False,
    refine_aspect: bool = False,
    refine_skew: bool = False,
) -> Reconstruction:
    """:func:`mvfactor.reconstruct` for tracks held as Dask arrays, block by block.

    Parameters
    ----------
    tracks : ChunkedTracks or dask array (n_views, n_frames, n_points, 2)
        Pixels, NaN where not seen, in blocks of whole frames (see
        :func:`as_chunked_tracks`).
    algorithm, camera, confidence, min_confidence, robust, image_size, distortion, \
shared_intrinsics, refine_principal_point, bones, calibration, accept_poor_calibration, \
refine_aspect, refine_skew
        As for :func:`mvfactor.reconstruct`; ``algorithm="R"`` is refused.

    Returns
    -------
    Reconstruction
        ``points3d`` a Dask array (n_frames, n_points, 3) with the input's frame blocks
        (the robust path: ``observation_status`` and ``withheld`` too); everything else
        computed. Equal to the in-memory result up to rounding, except for the
        perspective self-calibration (see the module description).

    Raises
    ------
    InputError, FactorizationError
        As :func:`mvfactor.reconstruct`; InputError also without Dask installed.

    """
    data = as_chunked_tracks(tracks, confidence)
    if data.xy.nbytes > TRIM_ABOVE_BYTES:
        _return_freed_memory()
    if not 0.0 <= min_confidence <= 1.0:
        raise InputError(f"Expected `min_confidence` in [0, 1], got {min_confidence}.")
    algorithm = check_choice(str(algorithm).upper(), ALGORITHMS, "algorithm")
    camera = check_choice(camera, CAMERA_MODELS, "camera")
    if algorithm == "R":
        raise InputError(
            "Algorithm R is in memory only; expected algorithm='S' for Dask tracks "
            "(or compute the tracks into a numpy array)."
        )
    if calibration is not None:
        cameras = tuple(calibration)
        if len(cameras) != data.n_views:
            raise InputError(
                f"Expected one calibrated camera per view ({data.n_views}: "
                f"{', '.join(data.views)}), got {len(cameras)}."
            )
        scan, _ = _scan(data, min_confidence)
        _check_scan(scan, data)
        info = {"source": "given", "cameras": [c.name for c in cameras]}
        return _triangulated(data, cameras, min_confidence, "calibrated", None, info, scan)
    if camera == "perspective":
        return _perspective(
            data,
            min_confidence,
            robust,
            image_size,
            distortion,
            shared_intrinsics,
            refine_principal_point,
            bones if bone_indices(bones, data.points) else None,
            accept_poor_calibration,
            refine_aspect,
            refine_skew,
        )
    from mvfactor.affine.robust import model_frames

    gathered, calibration_at = model_frames(data.n_frames, data.n_points)
    scan, _ = _scan(data, min_confidence)
    _check_scan(scan, data)
    complete = scan.n_complete == scan.n_columns
    if robust is None:
        informative = data.confidence is not None and scan.kept_min < 1.0
        robust = not complete or informative
    if robust:  # the model's frames, read once (one more pass over the store)
        xy_g, conf_g = data.gather(gathered)
        xy_g, conf_g = _prepare(xy_g, conf_g, min_confidence)
        return _robust(data, camera, min_confidence, xy_g, conf_g, gathered, calibration_at, scan)
    return _plain(data, camera, min_confidence, scan)


def _observations(scan: _Scan) -> int:
    return int(scan.observed.sum())


def _rms(sq_sum: FloatArray, count: FloatArray) -> FloatArray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(np.sqrt(sq_sum / count))


def _plain(data: ChunkedTracks, camera: str, min_confidence: float, scan: _Scan) -> Reconstruction:
    """Algorithm S on the complete columns; the others triangulated (pass 2, lazy)."""
    dask = require_dask()
    da = dask.array
    if scan.n_complete == 0:
        check_columns(0)
    sums = GramSums(gram=scan.gram, sums=np.zeros_like(scan.mean), n_complete=scan.n_complete)
    shift = scan.mean.reshape(2, data.n_views).T
    fit = fit_from_gram(sums, shift, camera)
    sq_sum, count = fit.sq_sum, fit.count
    if scan.n_complete < scan.n_columns:  # the partly seen points' reprojection errors
        gap = dask.delayed(_gap_sums_block, pure=True)
        parts = dask.compute(
            *[gap(x, c, fit, min_confidence, CHUNK_COLUMNS) for x, c, _ in _blocks(data)]
        )
        sq_sum = sq_sum + sum(p[0] for p in parts)
        count = count + sum(p[1] for p in parts)
    points3d = da.blockwise(
        _points_block,
        "tpk",
        data.xy,
        "ftpc",
        data.confidence,
        None if data.confidence is None else "ftp",
        fit,
        None,
        min_confidence,
        None,
        CHUNK_COLUMNS,
        None,
        new_axes={"k": 3},
        dtype=np.float64,
        concatenate=True,
        meta=np.empty((0, 0, 0)),
    )
    return Reconstruction(
        points3d=points3d,
        cameras=affine_cameras(data.views, camera, fit.motion, fit.offset),
        singular_values=fit.singular_values,
        residual_rms=fit.residual_rms,
        reprojection_rms=_rms(sq_sum, count),
        n_reprojected=count.astype(np.int64),
        algorithm="S",
        camera_model=camera,
        views=data.views,
        points=data.points,
        frames=data.frames,
        fps=data.fps,
        n_observations=_observations(scan),
        n_complete_columns=fit.n_complete,
        raw_points3d=None,
        frame_transforms=None,
        metric_forced=int(fit.forced),
        units=UNITS[camera],
        ambiguities=ambiguities(camera, data.views[0], robust=False),
    )


def _robust(
    data: ChunkedTracks,
    camera: str,
    min_confidence: float,
    xy_g: FloatArray,
    conf_g: FloatArray | None,
    gathered: NDArray[np.intp],
    calibration_at: NDArray[np.intp],
    scan: _Scan,
) -> Reconstruction:
    """Run the robust Algorithm S: model on the gathered frames, then every block with it."""
    dask = require_dask()
    da = dask.array
    from mvfactor.affine.robust import check_views, fit_robust_model, normalise_cameras

    model, _, _, _ = fit_robust_model(
        xy_g, conf_g, camera, gathered, calibration_at, data.n_frames, mirror_pairs(data.points)
    )
    data = _with_min_chunk(data, _OVERLAP + 1)
    sums_block = dask.delayed(_robust_sums_block, pure=True)
    parts = dask.compute(
        *[sums_block(x, c, i, model, min_confidence) for x, c, i in _blocks(data, overlap=True)]
    )
    total = sum(p[0] for p in parts)
    n_finite = sum(p[1] for p in parts)
    sq_sum = sum(p[2] for p in parts)
    count = sum(p[3] for p in parts)
    status_counts = sum(p[4] for p in parts)
    check_views(np.asarray(count))
    centre = np.asarray(total) / n_finite if n_finite else np.zeros(3)
    rotations, scales, offsets, gauge, k = normalise_cameras(model, camera, centre)
    motion = metric_motion(rotations, scales)
    warn_if_model_misfits(motion, camera, "Algorithm S (robust)")
    xy_o, conf_o, index_o = _overlapped(data)
    n_views = data.n_views
    packed = da.blockwise(
        _robust_out_block,
        "tpk",
        xy_o,
        "ftpc",
        conf_o,
        None if conf_o is None else "ftp",
        index_o,
        "t",
        model,
        None,
        min_confidence,
        None,
        (centre, gauge, k),
        None,
        new_axes={"k": 3 + n_views + 1},
        adjust_chunks={"t": data.frame_chunks},
        dtype=np.float64,
        concatenate=True,
        meta=np.empty((0, 0, 0)),
    )
    status = da.moveaxis(packed[..., 3 : 3 + n_views], -1, 0).astype(np.int8)
    reconstruction = Reconstruction(
        points3d=packed[..., :3],
        cameras=affine_cameras(data.views, camera, motion, offsets),
        singular_values=model.start.singular_values,
        residual_rms=model.start.residual_rms,
        reprojection_rms=_rms(np.asarray(sq_sum), np.asarray(count)),
        n_reprojected=np.asarray(count).astype(np.int64),
        algorithm="S",
        camera_model=camera,
        views=data.views,
        points=data.points,
        frames=data.frames,
        fps=data.fps,
        n_observations=_observations(scan),
        n_complete_columns=model.start.n_complete_columns,
        raw_points3d=None,
        frame_transforms=None,
        metric_forced=model.start.metric_forced,
        units=UNITS[camera],
        ambiguities=ambiguities(
            camera, data.views[0], robust=True, placement=placement(model.bridges, data.views)
        ),
        observation_status=status,
        withheld=packed[..., -1] > 0.5,
        robust_sigma=model.sigmas[-1],
    )
    object.__setattr__(reconstruction, "_chunked_counts", _counts(status_counts, parts))
    return reconstruction


def _counts(status_counts: Any, parts: Sequence[Any]) -> dict[str, int]:
    counts = np.asarray(status_counts)
    return {
        "used": int(counts[USED]),
        "down_weighted": int(counts[DOWN_WEIGHTED]),
        "rejected": int(counts[REJECTED]),
        "alone": int(counts[ALONE]),
        "withheld": int(sum(p[5] for p in parts)),
        "reconstructed": int(sum(p[1] for p in parts)),
    }


def _triangulated(
    data: ChunkedTracks,
    cameras: tuple[CalibratedCamera, ...],
    min_confidence: float,
    camera_model: str,
    affine: Reconstruction | None,
    info: dict[str, Any] | None,
    scan: _Scan,
    sigma: float | None = None,
) -> Reconstruction:
    """Every block triangulated with fixed pinhole cameras (lazy) and the error sums."""
    dask = require_dask()
    da = dask.array
    from mvfactor.triangulation import check_cameras

    check_cameras(cameras, data.n_views)
    sums_block = dask.delayed(_triangulated_sums_block, pure=True)
    parts = dask.compute(*[sums_block(x, c, cameras, min_confidence) for x, c, _ in _blocks(data)])
    sq_sum = sum(p[0] for p in parts)
    count = sum(p[1] for p in parts)
    points3d = da.blockwise(
        _triangulate_block,
        "tpk",
        data.xy,
        "ftpc",
        data.confidence,
        None if data.confidence is None else "ftp",
        cameras,
        None,
        min_confidence,
        None,
        new_axes={"k": 3},
        dtype=np.float64,
        concatenate=True,
        meta=np.empty((0, 0, 0)),
    )
    return Reconstruction(
        points3d=points3d,
        cameras=cameras,
        singular_values=affine.singular_values if affine else np.zeros(0),
        residual_rms=affine.residual_rms if affine else float("nan"),
        reprojection_rms=_rms(np.asarray(sq_sum), np.asarray(count)),
        n_reprojected=np.asarray(count).astype(np.int64),
        algorithm="S" if affine else "triangulation",
        camera_model=camera_model,
        views=data.views,
        points=data.points,
        frames=data.frames,
        fps=data.fps,
        n_observations=_observations(scan),
        n_complete_columns=int(sum(p[2] for p in parts)),
        raw_points3d=None,
        frame_transforms=None,
        metric_forced=affine.metric_forced if affine else 0,
        units=UNITS[camera_model],
        ambiguities=ambiguities(camera_model, data.views[0]),
        robust_sigma=sigma,
        calibration=info,
    )


def _perspective(
    data: ChunkedTracks,
    min_confidence: float,
    robust: bool | None,
    image_size: Any,
    distortion: str,
    shared_intrinsics: bool | str,
    refine_principal_point: bool | str,
    bones: Any,
    accept_poor_calibration: bool = False,
    refine_aspect: bool = False,
    refine_skew: bool = False,
) -> Reconstruction:
    """Self-calibrate in memory on the gathered calibration frames; triangulate every block."""
    from mvfactor.affine.robust import calibration_frames
    from mvfactor.calibration.perspective import (
        perspective_setup,
        self_calibrated_reconstruction,
    )
    from mvfactor.tracks import Tracks

    frames = calibration_frames(data.n_frames, data.n_points)
    extra = [data.xy[:, frames]]
    if data.confidence is not None:
        extra.append(data.confidence[:, frames])
    scan, values = _scan(data, min_confidence, extra)
    _check_scan(scan, data)
    xy_g, conf_g = _prepare(
        np.asarray(values[0]), None if len(values) == 1 else np.asarray(values[1]), 0.0
    )
    subset = Tracks(
        xy=xy_g,
        confidence=conf_g,
        views=data.views,
        points=data.points,
        frames=data.frames[frames],
        fps=data.fps,
    )
    subset = subset.with_min_confidence(min_confidence)
    setup = perspective_setup(
        subset,
        image_size,
        distortion,
        shared_intrinsics,
        refine_principal_point,
        bones or None,
        None,
        refine_aspect=refine_aspect,
        refine_skew=refine_skew,
    )
    calibrated = self_calibrated_reconstruction(subset, setup, robust, accept_poor_calibration)
    cameras = cast(tuple[CalibratedCamera, ...], calibrated.cameras)
    info = dict(calibrated.calibration or {})
    info["calibration_frames"] = int(frames.size)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _triangulated(
            data,
            cameras,
            min_confidence,
            "perspective",
            calibrated,
            info,
            scan,
            calibrated.robust_sigma,
        )


def chunked_counts(result: Reconstruction) -> dict[str, int] | None:
    """Return the robust path's observation counts, summed in its eager pass (or None)."""
    return cast(dict[str, int] | None, getattr(result, "_chunked_counts", None))
