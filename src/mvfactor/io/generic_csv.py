"""The generic tracks CSV: one row per detection, ``view,frame,point,x,y[,confidence]``.

The simplest way to bring 2-D tracks from any tracker into mvfactor. A file looks like::

    view,frame,point,x,y,confidence
    cam1,0,knee,512.5,301.25,0.98
    cam1,0,ankle,498.0,420.5,0.91
    cam2,0,knee,,,
    cam2,1,knee,610.0,288.75,0.87

- The first row is the header. The columns ``view``, ``frame``, ``point``, ``x`` and ``y``
  are required, ``confidence`` is optional; they may come in any order, other columns are
  ignored, and the names are matched ignoring case and surrounding spaces. A column whose
  name is close to an expected one that is absent (``confidance``) is refused, not ignored.
- ``view`` and ``point`` are labels (any text; surrounding spaces are removed). Views and
  points are numbered in the order in which they first appear in the file.
- ``frame`` is an integer frame number (``3`` or ``3.0``, not ``3.5``). The frames of the
  result are the sorted distinct frame numbers present in the file.
- ``x`` and ``y`` are pixel coordinates, x to the right and y down from the top-left corner
  of the image. A point not seen is either absent from the file or a row whose ``x`` or
  ``y`` is empty or the text ``nan`` (any case). Infinite values are refused.
- ``confidence`` is a detection score in [0, 1]. An empty field (or ``nan``) means no score
  for that detection: it is stored as NaN. When the column exists but holds no value at all,
  the tracks get no confidence (``Tracks.confidence`` is None).
- Two rows for the same view, frame and point must agree; identical repeats are accepted.
- The file is UTF-8 text (a byte order mark is accepted), comma-separated; blank lines are
  skipped.

See :mod:`mvfactor.tracks` for the conventions of the arrays.
"""

from __future__ import annotations

import csv
import math

import numpy as np

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike, atomic_write
from mvfactor.io.text import (
    check_frames,
    check_labels,
    file_error,
    format_floats,
    open_table,
    parse_float,
    parse_frame,
    parse_label,
    same_values,
)
from mvfactor.tracks import Tracks, as_tracks

__all__ = ["read_csv", "write_csv"]

_REQUIRED = ("view", "frame", "point", "x", "y")
_OPTIONAL = ("confidence",)
_HEADER_HINT = "view, frame, point, x, y [, confidence]"


def read_csv(path: PathLike) -> Tracks:
    """Read 2-D tracks from a generic CSV file (see the module description for the layout).

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file, with a header row naming the columns ``view``, ``frame``, ``point``,
        ``x``, ``y`` and optionally ``confidence``.

    Returns
    -------
    Tracks
        ``xy`` of shape (n_views, n_frames, n_points, 2) in pixels, NaN where a point has
        no row (or an empty ``x``/``y``); ``confidence`` (n_views, n_frames, n_points) when
        the file has a ``confidence`` column with at least one value, NaN where not seen or
        not given, else None; ``views`` and ``points`` in order of first appearance;
        ``frames`` the sorted distinct frame numbers; ``fps`` None (the file does not say).

    Raises
    ------
    InputError
        If the file cannot be read or is not such a CSV file. The message names the file,
        the line and what was expected, e.g.
        ``tracks.csv, line 7: expected a number in column `x`, got 'abc'.``

    """
    name, columns, rows = open_table(path, _REQUIRED, _OPTIONAL, _HEADER_HINT)
    i_view, i_frame, i_point, i_x, i_y = (columns[c] for c in _REQUIRED)
    i_conf = columns.get("confidence")

    view_index: dict[str, int] = {}
    point_index: dict[str, int] = {}
    first_row: dict[tuple[int, int, int], int] = {}
    views: list[int] = []
    frames: list[int] = []
    points: list[int] = []
    values: list[tuple[float, float, float]] = []
    lines: list[int] = []
    nan = math.nan
    for line, row in rows:
        where = f"{name}, line {line}"
        view = parse_label(row[i_view], "view", where)
        frame = parse_frame(row[i_frame], "frame", where)
        point = parse_label(row[i_point], "point", where)
        x = parse_float(row[i_x], "x", where)
        y = parse_float(row[i_y], "y", where)
        conf = nan if i_conf is None else _parse_confidence(row[i_conf], "confidence", where)
        value = (x, y, conf) if not (math.isnan(x) or math.isnan(y)) else (nan, nan, nan)
        v = view_index.setdefault(view, len(view_index))
        p = point_index.setdefault(point, len(point_index))
        key = (v, frame, p)
        earlier = first_row.get(key)
        if earlier is not None:
            if not same_values(values[earlier], value):
                raise InputError(
                    f"{where}: conflicting duplicate of line {lines[earlier]} for view "
                    f"{view!r}, frame {frame}, point {point!r}."
                )
            continue
        first_row[key] = len(values)
        views.append(v)
        frames.append(frame)
        points.append(p)
        values.append(value)
        lines.append(line)
    if not values:
        raise InputError(
            f"{name}: no data rows after the header; expected one row per detection "
            f"with columns {_HEADER_HINT}."
        )

    frame_numbers = np.unique(np.asarray(frames, dtype=np.int64))
    v_idx = np.asarray(views, dtype=np.intp)
    f_idx = np.searchsorted(frame_numbers, np.asarray(frames, dtype=np.int64))
    p_idx = np.asarray(points, dtype=np.intp)
    table = np.asarray(values, dtype=np.float64)
    xy = np.full((len(view_index), len(frame_numbers), len(point_index), 2), np.nan)
    xy[v_idx, f_idx, p_idx] = table[:, :2]
    confidence = None
    if i_conf is not None and not np.isnan(table[:, 2]).all():
        confidence = np.full(xy.shape[:3], np.nan)
        confidence[v_idx, f_idx, p_idx] = table[:, 2]
    try:
        return Tracks(
            xy=xy,
            confidence=confidence,
            views=tuple(view_index),
            points=tuple(point_index),
            frames=frame_numbers,
        )
    except InputError as exc:
        raise file_error(name, exc) from None


def write_csv(path: PathLike, tracks: Tracks) -> None:
    r"""Write 2-D tracks to a generic CSV file that :func:`read_csv` reads back exactly.

    The columns are ``view,frame,point,x,y`` and, when ``tracks.confidence`` is not None,
    ``confidence``. There is one row per observed detection, ordered by view, then frame,
    then point, in the order of the :class:`~mvfactor.tracks.Tracks`. So that the round
    trip keeps every label, every frame and their order, the first frame of every view is
    written in full (points not seen get empty ``x`` and ``y``), as is one row for any frame
    in which no point is seen at all. Numbers are written in the shortest form that reads
    back to the same float64 value; NaN confidence is an empty field. The file is UTF-8
    with ``\n`` line endings, written atomically: the same tracks give identical bytes.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist. An existing file is replaced.
    tracks : Tracks
        The tracks to write, ``xy`` of shape (n_views, n_frames, n_points, 2).

    Raises
    ------
    InputError
        If the file cannot be written, if two frames share a number, or if a label is
        empty or begins or ends with white space (it would not read back the same).

    Notes
    -----
    Lost in the round trip: the frame rate (the CSV has no place for it), a confidence
    given where the point is not seen, the order of frames that are not increasing
    (:func:`read_csv` sorts them) and a confidence that is NaN everywhere (read back as
    None).

    """
    tracks = as_tracks(tracks)
    check_labels(tracks.views, "views")
    check_labels(tracks.points, "points")
    check_frames(tracks.frames)
    observed = tracks.observed
    keep = observed.copy()
    if keep.size:
        keep[:, 0, :] = True
        keep[0, ~observed.any(axis=(0, 2)), 0] = True
    index = np.argwhere(keep)  # in C order: view, then frame, then point
    x = format_floats(tracks.xy[..., 0][keep])
    y = format_floats(tracks.xy[..., 1][keep])
    header = list(_REQUIRED)
    columns = [x, y]
    if tracks.confidence is not None:
        header.append("confidence")
        confidence = np.where(observed, tracks.confidence, np.nan)
        columns.append(format_floats(confidence[keep]))
    views, points = tracks.views, tracks.points
    frames = [str(int(f)) for f in tracks.frames]
    with atomic_write(path, "w", newline="") as file:
        writer = csv.writer(file, lineterminator="\n")
        writer.writerow(header)
        for k, (v, f, p) in enumerate(index.tolist()):
            writer.writerow([views[v], frames[f], points[p], *(c[k] for c in columns)])


def _parse_confidence(text: str, column: str, where: str) -> float:
    value = parse_float(text, column, where)
    if not (math.isnan(value) or 0.0 <= value <= 1.0):
        raise InputError(
            f"{where}: expected a confidence in [0, 1] in column `{column}`, got {text.strip()!r}."
        )
    return value
