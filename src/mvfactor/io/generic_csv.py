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

import codecs
import csv
import io
import math
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike, atomic_write
from mvfactor.tracks import Tracks, as_tracks

if TYPE_CHECKING:
    from _csv import Reader as CsvReader

__all__ = ["read_csv", "write_csv"]

_REQUIRED = ("view", "frame", "point", "x", "y")
_OPTIONAL = ("confidence",)
_HEADER_HINT = "view, frame, point, x, y [, confidence]"
_INT64_LIMIT = 2**63
_MISSING_TEXT = frozenset({"", "nan", "+nan", "-nan"})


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
    name, columns, rows = _open_table(path, _REQUIRED, _OPTIONAL, _HEADER_HINT)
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
        view = _parse_label(row[i_view], "view", where)
        frame = _parse_frame(row[i_frame], "frame", where)
        point = _parse_label(row[i_point], "point", where)
        x = _parse_float(row[i_x], "x", where)
        y = _parse_float(row[i_y], "y", where)
        conf = nan if i_conf is None else _parse_confidence(row[i_conf], "confidence", where)
        value = (x, y, conf) if not (math.isnan(x) or math.isnan(y)) else (nan, nan, nan)
        v = view_index.setdefault(view, len(view_index))
        p = point_index.setdefault(point, len(point_index))
        key = (v, frame, p)
        earlier = first_row.get(key)
        if earlier is not None:
            if not _same_values(values[earlier], value):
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
        raise _prefixed(name, exc) from None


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
    _check_labels(tracks.views, "views")
    _check_labels(tracks.points, "points")
    _check_frames(tracks.frames)
    observed = tracks.observed
    keep = observed.copy()
    if keep.size:
        keep[:, 0, :] = True
        keep[0, ~observed.any(axis=(0, 2)), 0] = True
    index = np.argwhere(keep)  # in C order: view, then frame, then point
    x = _format_floats(tracks.xy[..., 0][keep])
    y = _format_floats(tracks.xy[..., 1][keep])
    header = list(_REQUIRED)
    columns = [x, y]
    if tracks.confidence is not None:
        header.append("confidence")
        confidence = np.where(observed, tracks.confidence, np.nan)
        columns.append(_format_floats(confidence[keep]))
    views, points = tracks.views, tracks.points
    frames = [str(int(f)) for f in tracks.frames]
    with atomic_write(path, "w", newline="") as file:
        writer = csv.writer(file, lineterminator="\n")
        writer.writerow(header)
        for k, (v, f, p) in enumerate(index.tolist()):
            writer.writerow([views[v], frames[f], points[p], *(c[k] for c in columns)])


# ---------------------------------------------------------------------------------------------
# Helpers shared with the other CSV formats (points3d).


def _open_table(
    path: PathLike, required: Sequence[str], optional: Sequence[str], header_hint: str
) -> tuple[str, dict[str, int], Iterator[tuple[int, list[str]]]]:
    """Read a CSV file's header; return its name, column positions and the data rows.

    The rows come as ``(line number, fields)``; blank rows are skipped, ragged ones raise.
    """
    name = os.fspath(path)
    expected = f"a comma-separated file with the header {header_hint}"
    text = _read_text(path, expected)
    reader = csv.reader(io.StringIO(text, newline=""))
    header: list[str] | None = None
    try:
        for row in reader:
            if _is_blank(row):
                continue
            header = row
            break
    except csv.Error as exc:
        raise InputError(f"{name}, line {reader.line_num}: {exc}; expected {expected}.") from None
    if header is None:
        raise InputError(f"{name}: the file is empty; expected {expected}.")
    names = [field.strip().lower() for field in header]
    columns: dict[str, int] = {}
    for column in (*required, *optional):
        positions = [i for i, n in enumerate(names) if n == column]
        if len(positions) > 1:
            raise InputError(
                f"{name}: column `{column}` appears {len(positions)} times in the header; "
                f"expected {header_hint}, each once."
            )
        if positions:
            columns[column] = positions[0]
    absent = [c for c in (*required, *optional) if c not in columns]
    _refuse_near_misses(name, names, absent, header_hint)
    missing = [c for c in required if c not in columns]
    if missing:
        listed = ", ".join(f"`{c}`" for c in missing)
        message = f"{name}: missing column(s) {listed} in the header; expected {header_hint}."
        if len(header) == 1:
            for sep, what in ((";", "semicolons"), ("\t", "tabs")):
                if sep in header[0]:
                    message += f" The header is separated by {what}; use commas."
                    break
        raise InputError(message)
    return name, columns, _data_rows(name, reader, len(header))


def _refuse_near_misses(name: str, names: Sequence[str], absent: Sequence[str], hint: str) -> None:
    """Refuse a column whose name is a misspelling of an expected one that is absent.

    Other columns are ignored, so a ``confidance`` column would otherwise be dropped
    without a word (and ``--min-confidence`` do nothing).
    """
    import difflib

    for field in names:
        close = difflib.get_close_matches(field, absent, n=1, cutoff=0.8)
        if close:
            raise InputError(
                f"{name}: unknown column `{field}` in the header: did you mean "
                f"`{close[0]}`? Rename it (a column to ignore needs a name unlike {hint})."
            )


def _data_rows(name: str, reader: CsvReader, n_fields: int) -> Iterator[tuple[int, list[str]]]:
    line_num = 0
    try:
        for row in reader:
            line_num = reader.line_num
            if _is_blank(row):
                continue
            if len(row) != n_fields:
                extra = row[n_fields:]
                if len(row) < n_fields or not _is_blank(extra):
                    raise InputError(
                        f"{name}, line {line_num}: expected {n_fields} comma-separated fields "
                        f"as in the header, got {len(row)}."
                    )
            yield line_num, row
    except csv.Error as exc:
        line_num = reader.line_num
        raise InputError(f"{name}, line {line_num}: {exc}.") from None


#: Parsing a text file holds about this many times its size (the text, then the
#: rows as Python objects, then the arrays).
TEXT_PARSE_FACTOR = 20.0


def _require_memory_to_parse(path: PathLike) -> None:
    """Refuse a text file too large to parse in memory, pointing to the Dask backend."""
    from mvfactor.limits import require_memory

    try:
        size = Path(path).stat().st_size
    except OSError:
        return  # the read that follows says what is wrong
    require_memory(
        TEXT_PARSE_FACTOR * size,
        f"{os.fspath(path)}: parsing this {size / 2**20:.0f} MiB text file",
    )


def _read_text(path: PathLike, expected: str) -> str:
    """Return the content of a UTF-8 text file, or raise an InputError naming it."""
    name = os.fspath(path)
    _require_memory_to_parse(path)
    data = _read_bytes(path, expected)
    if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        raise InputError(f"{name}: is UTF-16 text; save it as UTF-8 ({expected}).")
    if b"\x00" in data:
        raise InputError(
            f"{name}: looks like a binary file (it holds NUL bytes); expected {expected}."
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        start = exc.start + (len(codecs.BOM_UTF8) if data.startswith(codecs.BOM_UTF8) else 0)
        line = data.count(b"\n", 0, start) + 1
        raise InputError(
            f"{name}, line {line}: cannot decode byte 0x{data[start]:02x} as UTF-8 text; "
            f"expected {expected}, saved as UTF-8."
        ) from None


def _read_bytes(path: PathLike, expected: str, size: int = -1) -> bytes:
    """Return the content of a file (its first ``size`` bytes if not -1).

    Raise an InputError naming the file and what was expected if it cannot be read.
    """
    name = os.fspath(path)
    file = Path(path)
    if file.is_dir():
        raise InputError(f"{name}: is a folder; expected {expected}.")
    try:
        with file.open("rb") as stream:
            return stream.read(size)
    except FileNotFoundError:
        raise InputError(f"{name}: no such file; expected {expected}.") from None
    except PermissionError:
        raise InputError(f"{name}: permission denied, cannot read the file.") from None
    except OSError as exc:
        raise InputError(f"{name}: cannot read the file: {exc.strerror or exc}.") from None


def _is_blank(fields: Sequence[str]) -> bool:
    return all(not field.strip() for field in fields)


def _parse_label(text: str, column: str, where: str) -> str:
    label = text.strip()
    if not label:
        raise InputError(f"{where}: expected a label in column `{column}`, got an empty field.")
    return label


def _parse_frame(text: str, column: str, where: str) -> int:
    stripped = text.strip()
    expected = f"{where}: expected an integer frame number in column `{column}`"
    if not stripped:
        raise InputError(f"{expected}, got an empty field.")
    value: int | None = None
    if "_" not in stripped:
        try:
            value = int(stripped)
        except ValueError:
            try:
                number = float(stripped)
            except ValueError:
                number = math.nan
            if math.isfinite(number) and number.is_integer():
                value = int(number)
    if value is None:
        raise InputError(f"{expected}, got {stripped!r}.")
    if not -_INT64_LIMIT <= value < _INT64_LIMIT:
        raise InputError(f"{expected} that fits in 64 bits, got {stripped!r}.")
    return value


def _parse_float(text: str, column: str, where: str) -> float:
    """Parse a coordinate: empty or 'nan' is missing (NaN); infinity is refused."""
    stripped = text.strip()
    if stripped.lower() in _MISSING_TEXT:
        return math.nan
    try:
        if "_" in stripped:
            raise ValueError(stripped)
        value = float(stripped)
    except ValueError:
        raise InputError(
            f"{where}: expected a number in column `{column}`, got {stripped!r}."
        ) from None
    if not math.isfinite(value):
        raise InputError(
            f"{where}: expected a finite number (or an empty field for a missing value) "
            f"in column `{column}`, got {stripped!r}."
        )
    return value


def _parse_confidence(text: str, column: str, where: str) -> float:
    value = _parse_float(text, column, where)
    if not (math.isnan(value) or 0.0 <= value <= 1.0):
        raise InputError(
            f"{where}: expected a confidence in [0, 1] in column `{column}`, got {text.strip()!r}."
        )
    return value


def _same_values(a: Sequence[float], b: Sequence[float]) -> bool:
    return all(u == v or (math.isnan(u) and math.isnan(v)) for u, v in zip(a, b, strict=True))


def _format_floats(values: np.ndarray) -> list[str]:
    """Shortest text that reads back to the same float64; NaN as an empty field."""
    return ["" if math.isnan(v) else repr(v) for v in values.astype(np.float64).tolist()]


def _check_labels(labels: Sequence[str], name: str) -> None:
    for label in labels:
        if not label or label != label.strip() or "\x00" in label:
            raise InputError(
                f"Expected `{name}` labels to be non-empty, without leading or trailing "
                f"white space or NUL characters (a CSV file would not keep them), got {label!r}."
            )


def _check_frames(frames: np.ndarray) -> None:
    unique, counts = np.unique(frames, return_counts=True)
    repeated = np.flatnonzero(counts > 1)
    if repeated.size:
        first = repeated[0]
        raise InputError(
            "Expected `frames` to be distinct frame numbers, got frame "
            f"{int(unique[first])} {int(counts[first])} times."
        )


def _prefixed(name: str, exc: InputError) -> InputError:
    message = str(exc)
    if message.startswith("Expected"):
        message = "expected" + message[len("Expected") :]
    return InputError(f"{name}: {message}")
