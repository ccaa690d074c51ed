"""The paper's measurement matrices (Tan, Kawabata & Ishikawa, Eq. 1, 2 and 4).

This module is the only place where tracks ``(n_views, n_frames, n_points, 2)``
are rearranged into measurement matrices; every algorithm calls it.

Row layout, as in Tomasi & Kanade and the paper's Eq. 1: with F cameras the
2F rows are the x coordinates of cameras 1..F followed by their y coordinates,

    row f      : x_fp(t)   (f = 0 .. F-1)
    row F + f  : y_fp(t)

Column layout of the stacked matrix (Eq. 4): W = (W(1) | W(2) | ... | W(T)), so
column ``t * P + p`` holds point p at frame t.

Centring (Eq. 2): each row is centred by the centroid of camera f's image
points over *all* PT points, not frame by frame, which puts the world origin at
the centroid of the whole motion for Algorithm R and Algorithm S alike. Points
that some camera misses have no place in a complete measurement matrix; the
centroid is taken over the complete columns only (points seen by every view),
so that it is the image of one 3-D point, the centroid of those columns.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "complete_columns",
    "image_centroids",
    "measurement_matrix",
    "measurement_matrix_at",
    "measurement_matrices",
    "iter_measurement_chunks",
    "complex_rows",
    "rows_to_xy",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Columns per chunk when the stacked matrix is walked in pieces: a chunk of
#: 2F x 8192 float64 (1 MiB for F = 8) stays in the processor's cache while it
#: is centred, multiplied and projected. Measured in benchmarks/bench_core.py.
CHUNK_COLUMNS = 8192


def complete_columns(xy: FloatArray) -> BoolArray:
    """Return where a point is seen by every view.

    Parameters
    ----------
    xy : (n_views, n_frames, n_points, 2) array
        Image coordinates, NaN where not seen.

    Returns
    -------
    (n_frames, n_points) bool array
        True for the columns of the measurement matrix that are complete.

    """
    observed: BoolArray = ~np.isnan(xy[..., 0])
    return np.asarray(observed.all(axis=0))


def image_centroids(xy: FloatArray, columns: BoolArray | None = None) -> FloatArray:
    """Return each camera's image centroid over all frames and points (Eq. 2).

    Parameters
    ----------
    xy : (n_views, n_frames, n_points, 2) array
        Image coordinates, NaN where not seen.
    columns : (n_frames, n_points) bool array, optional
        The (frame, point) columns to average over; default the complete ones.

    Returns
    -------
    (n_views, 2) array
        ``(1/PT) sum_t sum_p (x_fp(t), y_fp(t))`` for each camera f.

    """
    if columns is None:
        columns = complete_columns(xy)
    n_columns = int(np.count_nonzero(columns))
    if n_columns == 0:
        return np.full((xy.shape[0], 2), np.nan)
    return xy[:, columns].sum(axis=1) / n_columns


def _rows(xy: FloatArray) -> FloatArray:
    """(n_views, ..., 2) -> (2 n_views, prod(...)), x rows then y rows."""
    n_views = xy.shape[0]
    return np.moveaxis(xy, -1, 0).reshape(2 * n_views, -1)


def rows_to_xy(rows: FloatArray, n_frames: int, n_points: int) -> FloatArray:
    """Undo the row layout: (2F, n_frames * n_points) -> (F, n_frames, n_points, 2)."""
    n_views = rows.shape[0] // 2
    return np.moveaxis(rows.reshape(2, n_views, n_frames, n_points), 0, -1)


def measurement_matrix_at(
    xy: FloatArray, t: int, centroid: FloatArray | None = None
) -> FloatArray:
    """Return the paper's W(t) of Eq. 1 for frame index ``t``.

    Parameters
    ----------
    xy : (n_views, n_frames, n_points, 2) array
    t : int
        Frame index (0-based).
    centroid : (n_views, 2) array, optional
        The Eq. 2 centroids; default :func:`image_centroids` of ``xy``.

    Returns
    -------
    (2 n_views, n_points) array
        Centred coordinates, rows x_1..x_F then y_1..y_F; NaN where not seen.

    """
    if centroid is None:
        centroid = image_centroids(xy)
    return _rows(xy[:, t] - centroid[:, None, :])


def measurement_matrices(xy: FloatArray, centroid: FloatArray | None = None) -> FloatArray:
    """Return W(t) of Eq. 1 for every frame at once, for Algorithm R.

    Returns
    -------
    (n_frames, 2 n_views, n_points) array
        ``out[t]`` is :func:`measurement_matrix_at` ``(xy, t)``.

    """
    if centroid is None:
        centroid = image_centroids(xy)
    centred = xy - centroid[:, None, None, :]
    # (F, T, P, 2) -> (T, 2, F, P) -> (T, 2F, P)
    n_views, n_frames, n_points, _ = xy.shape
    return np.ascontiguousarray(centred.transpose(1, 3, 0, 2)).reshape(
        n_frames, 2 * n_views, n_points
    )


def measurement_matrix(xy: FloatArray, centroid: FloatArray | None = None) -> FloatArray:
    """Return the stacked measurement matrix W of Eq. 4, for Algorithm S.

    Returns
    -------
    (2 n_views, n_frames * n_points) array
        ``(W(1) | W(2) | ... | W(T))``; column ``t * n_points + p`` is point p at
        frame t. This materialises the whole matrix; the algorithms walk it in
        chunks with :func:`iter_measurement_chunks` instead.

    """
    if centroid is None:
        centroid = image_centroids(xy)
    return _rows(xy - centroid[:, None, None, :])


def iter_measurement_chunks(
    xy: FloatArray,
    shift: FloatArray,
    chunk_columns: int = CHUNK_COLUMNS,
    only: Collection[int] | None = None,
) -> Iterator[tuple[int, int, FloatArray]]:
    """Walk the stacked W of Eq. 4 in blocks of whole frames.

    Parameters
    ----------
    xy : (n_views, n_frames, n_points, 2) array
    shift : (n_views, 2) array
        Subtracted from every camera's coordinates (the Eq. 2 centroid, or any
        nearby point: a shift keeps sums of squares free of cancellation).
    chunk_columns : int
        Approximate number of columns per block.
    only : collection of int, optional
        Yield only the blocks starting at these frames.

    Yields
    ------
    t0, t1 : int
        The frames ``t0 .. t1 - 1`` this block holds.
    block : (2 n_views, (t1 - t0) * n_points) array
        The columns of W for those frames. The buffer is reused: copy it to keep it.

    """
    n_views, n_frames, n_points, _ = xy.shape
    frames_per_chunk = max(1, chunk_columns // max(n_points, 1))
    buffer = np.empty((2, n_views, min(frames_per_chunk, n_frames) * n_points))
    shift_rows = np.ascontiguousarray(shift.T)[:, :, None]  # (2, F, 1)
    for t0 in range(0, n_frames, frames_per_chunk):
        if only is not None and t0 not in only:
            continue
        t1 = min(t0 + frames_per_chunk, n_frames)
        n_columns = (t1 - t0) * n_points
        out = buffer[:, :, :n_columns]
        # (F, n, 2) -> (2, F, n): one long strided loop per row, the fastest copy numpy does
        source = xy[:, t0:t1].reshape(n_views, n_columns, 2)
        np.subtract(np.moveaxis(source, -1, 0), shift_rows, out=out)
        yield t0, t1, out.reshape(2 * n_views, n_columns)


def complex_rows(xy: FloatArray, t0: int = 0, t1: int | None = None) -> NDArray[np.complex128]:
    """View frames ``t0 .. t1 - 1`` of W as F complex rows x + i y, without copying.

    Row f, column ``(t - t0) * n_points + p`` holds ``x_fp(t) + i y_fp(t)``
    (uncentred): the same numbers as rows f and F + f of Eq. 4, in the tracks'
    own memory layout. A product with this view reads the tracks in place,
    where the real row layout needs a transposing copy.

    Parameters
    ----------
    xy : (n_views, n_frames, n_points, 2) float64 array
        Must have unit stride along its last axis (any C-ordered array does).
    t0, t1 : int
        The frames.

    Returns
    -------
    (n_views, (t1 - t0) * n_points) complex128 array
        A view of ``xy``.

    """
    n_views, _, n_points, _ = xy.shape
    block = xy[:, t0:t1]
    return block.view(np.complex128).reshape(n_views, block.shape[1] * n_points)
