"""DeepLabCut's 2-D keypoints: one ``.csv`` or ``.h5`` file per camera.

DeepLabCut (DLC) writes the keypoints of one video as a table whose columns carry a
header of several rows. A single-animal CSV file looks like::

    scorer,DLC_resnet50_x,DLC_resnet50_x,DLC_resnet50_x,DLC_resnet50_x,...
    bodyparts,snout,snout,snout,leftear,...
    coords,x,y,likelihood,x,...
    0,101.3,55.2,0.99,88.0,...
    1,102.0,55.9,0.98,87.5,...

- Header rows: the first column holds the words ``scorer``, ``bodyparts`` and ``coords``
  (multi-animal files have a fourth row, ``individuals``, between ``scorer`` and
  ``bodyparts``). The other columns come in groups, one per body part (and individual),
  with coords ``x``, ``y``, ``likelihood`` (video analysis) or ``x``, ``y`` (labelled
  frames, ``CollectedData_*.csv``), the columns of one group side by side.
- Data rows: the first column is the frame index, an integer (``0, 1, 2, ...``) or, in
  labelled frames, an image path such as ``labeled-data/vid/img012.png`` whose last number
  is the frame (12). Newer DLC versions split that path over three columns
  (``labeled-data,vid,img012.png``), with empty header cells above them; that is read too.
- Values: ``x``, ``y`` in pixels (x right, y down, as DLC gives them), ``likelihood`` in
  [0, 1]. An empty cell or ``NaN`` is missing: a point with x or y missing is not seen.
- Multi-animal files: one individual is read (``individual=``, by default the first).
  Body parts that DLC tracks once per video rather than per animal ("unique body parts")
  sit under the individual ``single``; they are not part of any animal and are left out
  unless ``individual="single"`` is asked for. :func:`read_deeplabcut_detections` reads
  every individual instead (:class:`mvfactor.people.Detections`, ``--people all``).

The ``.h5`` files DLC writes next to the CSV hold the same table as a pandas DataFrame
(key ``df_with_missing``), with column levels ``scorer``/``bodyparts``/``coords`` or
``scorer``/``individuals``/``bodyparts``/``coords``; reading them needs pandas and PyTables
(``pip install 'mvfactor[deeplabcut]'``). CSV files need nothing beyond mvfactor.

See :mod:`mvfactor.tracks` for the conventions of the arrays and
:func:`mvfactor.io.multiview.stack_views` for how the cameras are joined.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike
from mvfactor.io.multiview import (
    ViewDetections,
    ViewTracks,
    as_paths,
    stack_view_detections,
    stack_views,
    view_names_from_files,
)
from mvfactor.io.text import parse_float, read_bytes, read_text
from mvfactor.tracks import Tracks

if TYPE_CHECKING:
    from mvfactor.people.detections import Detections

__all__ = ["read_deeplabcut", "read_deeplabcut_detections"]

FloatArray = NDArray[np.float64]

_EXPECTED = (
    "a DeepLabCut CSV file (header rows `scorer`, [`individuals`,] `bodyparts`, `coords`) "
    "or .h5 file"
)
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_GROUP_COORDS = (("x", "y"), ("x", "y", "likelihood"))
_UNIQUE_INDIVIDUAL = "single"
_LAST_NUMBER = re.compile(r"(\d+)\D*$")


def read_deeplabcut(
    paths: PathLike | Sequence[PathLike],
    *,
    individual: str | None = None,
    frame_offsets: Mapping[str, int] | None = None,
    fps: float | None = None,
) -> Tracks:
    """Read the 2-D keypoints of several cameras from DeepLabCut files, one per camera.

    Parameters
    ----------
    paths : str or os.PathLike, or a sequence of them
        One DLC ``.csv`` or ``.h5`` file per camera, in camera order (see the module
        description for the layout). The format is told by the content, not the suffix.
    individual : str, optional
        For multi-animal files: the individual to read, by name (``"single"`` for the
        unique body parts). Default: the first individual of each file other than
        ``single``. Ignored for single-animal files.
    frame_offsets : mapping of view name to int, optional
        Added to that camera's frame numbers so that equal numbers mean the same instant
        (see :func:`~mvfactor.io.multiview.stack_views`).
    fps : float, optional
        The frame rate, stored in the result (DLC files do not hold it).

    Returns
    -------
    Tracks
        ``xy`` (n_views, n_frames, n_points, 2) in pixels, NaN where not seen;
        ``confidence`` (n_views, n_frames, n_points), DLC's likelihood (NaN where not
        seen), or None when no file has a likelihood column; ``views`` the file stems
        (the names of their folders when the stems are all the same); ``points`` the body
        parts in the order of the first file; ``frames`` the frames every camera covers.

    Raises
    ------
    InputError
        If a file cannot be read or is not such a file (missing header rows, a wrong
        ``coords`` row, ragged rows, non-numeric values, a likelihood outside [0, 1], a
        frame index that is not a number, a frame given twice), if an individual is
        unknown, or if the cameras' body parts differ. The message names the file and,
        for CSV files, the line, e.g.
        ``cam1.csv, line 7: expected a number in column 5 (snout y), got 'abc'.``

    """
    files = as_paths(paths)
    names = view_names_from_files(files)
    views = [_read_view(path, name, individual) for path, name in zip(files, names, strict=True)]
    return stack_views(views, frame_offsets, fps)


def read_deeplabcut_detections(
    paths: PathLike | Sequence[PathLike],
    *,
    frame_offsets: Mapping[str, int] | None = None,
    fps: float | None = None,
) -> Detections:
    """Read every individual of several cameras' DeepLabCut files, one file per camera.

    Parameters
    ----------
    paths, frame_offsets, fps
        As for :func:`read_deeplabcut`.

    Returns
    -------
    Detections
        One slot per individual of a multi-animal file, in the order of its header, and
        ``identity`` the individual's index there (-1 where it has no keypoint in a frame);
        the unique body parts (individual ``single``) are left out, not being part of any
        animal. A single-animal file has one slot, identity 0. Keypoints as the first
        file's first individual names them; frames and confidences as
        :func:`read_deeplabcut`.

    Raises
    ------
    InputError
        As :func:`read_deeplabcut`, and when the individuals of a file have different body
        parts, or a file holds only unique body parts.
    """
    files = as_paths(paths)
    names = view_names_from_files(files)
    views = [_read_view_detections(path, name) for path, name in zip(files, names, strict=True)]
    return stack_view_detections(views, frame_offsets, fps)


def _read_view_detections(path: Path, name: str) -> ViewDetections:
    head = read_bytes(path, _EXPECTED, size=len(_HDF5_SIGNATURE))
    table = _read_h5(path) if head == _HDF5_SIGNATURE else _read_csv_table(path)
    if table.individuals is None:
        animals: list[str | None] = [None]
    else:
        animals = [a for a in dict.fromkeys(table.individuals) if a != _UNIQUE_INDIVIDUAL]
        if not animals:
            raise InputError(
                f"{table.name}: holds only the unique body parts (individual "
                f"{_UNIQUE_INDIVIDUAL!r}); expected at least one individual animal."
            )
    each = [_select(table, name, animal) for animal in animals]
    points = each[0].points
    for animal, view in zip(animals, each, strict=True):
        if set(view.points) != set(points):
            raise InputError(
                f"{table.name}: individual {animal!r} has the body parts {list(view.points)}; "
                f"expected those of {animals[0]!r}, {list(points)}."
            )
    order = [[view.points.index(p) for p in points] for view in each]
    xy = np.stack([view.xy[:, k] for view, k in zip(each, order, strict=True)], axis=1)
    confidence = None
    if each[0].confidence is not None:
        confidence = np.stack(
            [view.confidence[:, k] for view, k in zip(each, order, strict=True)],  # type: ignore[index]
            axis=1,
        )
    present = ~np.isnan(xy[..., 0]).all(axis=-1)
    identity = np.where(present, np.arange(len(animals))[None, :], -1).astype(np.int64)
    return ViewDetections(
        name=name,
        xy=xy,
        confidence=confidence,
        identity=identity,
        frames=each[0].frames,
        points=points,
        source=table.name,
    )


# ---------------------------------------------------------------------------------------------
# Helpers for readers that take one file per camera (shared with sleap and movement).


# ---------------------------------------------------------------------------------------------
# One file: a table with its header, then the columns of one individual.


@dataclass(frozen=True)
class _Table:
    """A DLC table as read from either format, before an individual is chosen."""

    name: str
    individuals: tuple[str, ...] | None  # per data column; None for single-animal files
    bodyparts: tuple[str, ...]  # per data column
    coords: tuple[str, ...]  # per data column
    frames: NDArray[np.int64]  # per row
    values: FloatArray  # (n_rows, n_columns)
    row_where: Callable[[int], str]  # "cam1.csv, line 7" for row i
    column_label: Callable[[int], str]  # "column 5 (snout y)" for column j


def _read_view(path: Path, name: str, individual: str | None) -> ViewTracks:
    head = read_bytes(path, _EXPECTED, size=len(_HDF5_SIGNATURE))
    table = _read_h5(path) if head == _HDF5_SIGNATURE else _read_csv_table(path)
    return _select(table, name, individual)


def _select(table: _Table, view_name: str, individual: str | None) -> ViewTracks:
    """Pick one individual's columns of ``table`` and return them as one camera's tracks."""
    columns = list(range(len(table.bodyparts)))
    if table.individuals is not None:
        chosen = _choose_individual(table.name, table.individuals, individual)
        columns = [j for j in columns if table.individuals[j] == chosen]
    groups: dict[str, dict[str, int]] = {}
    for j in columns:
        groups.setdefault(table.bodyparts[j], {})[table.coords[j]] = j
    points = tuple(groups)
    x = [groups[p]["x"] for p in points]
    y = [groups[p]["y"] for p in points]
    xy = np.stack([table.values[:, x], table.values[:, y]], axis=-1)
    seen = ~(np.isnan(xy[..., 0]) | np.isnan(xy[..., 1]))
    xy[~seen] = np.nan
    confidence = None
    if all("likelihood" in groups[p] for p in points):
        likelihood_columns = [groups[p]["likelihood"] for p in points]
        confidence = table.values[:, likelihood_columns]
        bad = np.argwhere(~np.isnan(confidence) & ((confidence < 0.0) | (confidence > 1.0)))
        if bad.size:
            row, k = (int(i) for i in bad[0])
            raise InputError(
                f"{table.row_where(row)}: expected a likelihood in [0, 1] in "
                f"{table.column_label(likelihood_columns[k])}, got {float(confidence[row, k])!r}."
            )
        confidence = np.where(seen, confidence, np.nan)
    frames = table.frames
    order = np.argsort(frames, kind="stable")
    sorted_frames = frames[order]
    repeated = np.flatnonzero(np.diff(sorted_frames) == 0)
    if repeated.size:
        first, second = int(order[repeated[0]]), int(order[repeated[0] + 1])
        raise InputError(
            f"{table.row_where(second)}: frame {int(frames[second])} is given again (first "
            f"at {table.row_where(first).removeprefix(table.name + ', ')}); expected each "
            "frame once."
        )
    return ViewTracks(
        name=view_name,
        xy=xy[order],
        confidence=None if confidence is None else confidence[order],
        frames=sorted_frames,
        points=points,
        source=table.name,
    )


def _choose_individual(name: str, individuals: Sequence[str], individual: str | None) -> str:
    names = list(dict.fromkeys(individuals))
    if individual is None:
        animals = [n for n in names if n != _UNIQUE_INDIVIDUAL]
        return animals[0] if animals else names[0]
    if individual not in names:
        listed = ", ".join(repr(n) for n in names)
        raise InputError(f"{name}: has no individual {individual!r}; expected one of {listed}.")
    return individual


def _check_header(
    name: str,
    individuals: Sequence[str] | None,
    bodyparts: Sequence[str],
    coords: Sequence[str],
    where: Callable[[str, int], str],
) -> None:
    """Check the column header: one x, y[, likelihood] group per body part, side by side.

    ``where(row, j)`` says where the header cell of data column ``j`` in header row
    ``row`` (``"bodyparts"``, ``"coords"``, ...) is, for messages.
    """
    if not bodyparts:
        raise InputError(f"{name}: has no body part columns; expected {_EXPECTED}.")
    groups: dict[tuple[str, str], list[str]] = {}
    previous: tuple[str, str] | None = None
    for j, (part, coord) in enumerate(zip(bodyparts, coords, strict=True)):
        animal = "" if individuals is None else individuals[j]
        if individuals is not None and not animal:
            raise InputError(
                f"{where('individuals', j)}: expected an individual's name, got none."
            )
        if not part:
            raise InputError(f"{where('bodyparts', j)}: expected a body part name, got none.")
        key = (animal, part)
        if key in groups and key != previous:
            who = f"body part {part!r}" + (f" of {animal!r}" if animal else "")
            raise InputError(
                f"{where('bodyparts', j)}: {who} appears again, apart from its first "
                "columns; expected the columns of each body part side by side."
            )
        groups.setdefault(key, []).append(coord)
        previous = key
    with_likelihood = None
    for (animal, part), group in groups.items():
        if tuple(group) not in _GROUP_COORDS:
            who = f"body part {part!r}" + (f" of {animal!r}" if animal else "")
            first = _first_column(bodyparts, individuals, animal, part)
            hint = " (3-D coordinates are not 2-D keypoints)" if "z" in group else ""
            raise InputError(
                f"{where('coords', first)}: expected the coords of {who} to be x, y, "
                f"likelihood (or x, y), got {', '.join(group) or 'none'}{hint}."
            )
        has = len(group) == 3
        if with_likelihood is None:
            with_likelihood = has
        elif has != with_likelihood:
            first = _first_column(bodyparts, individuals, animal, part)
            raise InputError(
                f"{where('coords', first)}: some body parts have a likelihood column and "
                "others not; expected x, y, likelihood for every body part, or x, y for every "
                "one."
            )


def _first_column(
    bodyparts: Sequence[str], individuals: Sequence[str] | None, animal: str, part: str
) -> int:
    for j, p in enumerate(bodyparts):
        if p == part and (individuals is None or individuals[j] == animal):
            return j
    return 0


def _frame_from_label(text: str, where: str) -> int:
    """Return the frame number of a DLC index cell: an integer, or an image name's last number."""
    label = text.strip()
    try:
        return int(label)
    except ValueError:
        pass
    try:
        number: float | None = float(label)
    except ValueError:
        number = None  # not a number: an image name such as labeled-data/vid/img012.png
    if number is not None:
        if math.isfinite(number) and number.is_integer():
            return int(number)
    else:
        match = _LAST_NUMBER.search(re.split(r"[/\\]", label)[-1])
        if match:
            return int(match.group(1))
    raise InputError(
        f"{where}: expected an integer frame index or an image name with a frame number "
        f"(e.g. img012.png) in the first column, got {label!r}."
    )


# ---------------------------------------------------------------------------------------------
# The CSV format.


def _read_csv_table(path: Path) -> _Table:
    name = os.fspath(path)
    text = read_text(path, _EXPECTED)
    reader = csv.reader(io.StringIO(text, newline=""))
    rows: list[tuple[int, list[str]]] = []
    try:
        for row in reader:
            if row and any(cell.strip() for cell in row):
                rows.append((reader.line_num, row))
    except csv.Error as exc:
        raise InputError(f"{name}, line {reader.line_num}: {exc}; expected {_EXPECTED}.") from None
    if not rows:
        raise InputError(f"{name}: the file is empty; expected {_EXPECTED}.")

    def word(i: int) -> str:
        return rows[i][1][0].strip().lower() if i < len(rows) else ""

    def fail_header(i: int, expected: str) -> InputError:
        if i >= len(rows):
            return InputError(
                f"{name}: the file ends after {len(rows)} row(s); expected a header row "
                f"starting with `{expected}` ({_EXPECTED})."
            )
        line, row = rows[i]
        return InputError(
            f"{name}, line {line}: expected a header row starting with `{expected}` "
            f"({_EXPECTED}), got {row[0].strip()!r}."
        )

    if word(0) != "scorer":
        raise fail_header(0, "scorer")
    labels: tuple[str, ...]
    if word(1) == "individuals":
        labels = ("scorer", "individuals", "bodyparts", "coords")
    elif word(1) == "bodyparts":
        labels = ("scorer", "bodyparts", "coords")
    else:
        raise fail_header(1, "bodyparts` or `individuals")
    for i, label in enumerate(labels):
        if word(i) != label:
            raise fail_header(i, label)
    n_header = len(labels)
    n_fields = len(rows[0][1])
    for line, row in rows[1:n_header]:
        if len(row) != n_fields:
            raise InputError(
                f"{name}, line {line}: expected {n_fields} comma-separated fields as in "
                f"the first header row, got {len(row)}."
            )
    header = {label: [cell.strip() for cell in rows[i][1]] for i, label in enumerate(labels)}
    coords_line = rows[n_header - 1][0]
    lines = {label: rows[i][0] for i, label in enumerate(labels)}
    # Newer DLC splits the image path of labelled frames over three index columns, with
    # empty header cells above them.
    first = 1
    while first < n_fields and not header["coords"][first]:
        first += 1
    for j in range(first, n_fields):
        coord = header["coords"][j]
        if coord not in ("x", "y", "likelihood"):
            raise InputError(
                f"{name}, line {coords_line}, column {j + 1}: expected coords x, y or "
                f"likelihood, got {coord!r}."
            )

    def header_where(label: str, j: int) -> str:
        return f"{name}, line {lines[label]}, column {first + j + 1}"

    individuals = tuple(header["individuals"][first:]) if "individuals" in header else None
    bodyparts = tuple(header["bodyparts"][first:])
    coords = tuple(header["coords"][first:])
    _check_header(name, individuals, bodyparts, coords, header_where)

    n_values = n_fields - first
    data_lines: list[int] = []
    frames: list[int] = []
    values: list[list[float]] = []
    nan = math.nan
    for line, row in rows[n_header:]:
        where = f"{name}, line {line}"
        if len(row) != n_fields and (
            len(row) < n_fields or any(cell.strip() for cell in row[n_fields:])
        ):
            raise InputError(
                f"{where}: expected {n_fields} comma-separated fields as in the header, "
                f"got {len(row)}."
            )
        frames.append(_frame_from_label(row[first - 1], where))
        cells = row[first:n_fields]
        try:
            numbers = [float(cell) if cell.strip() else nan for cell in cells]
        except ValueError:
            numbers = [
                parse_float(cell, _describe(bodyparts, coords, individuals, j, first), where)
                for j, cell in enumerate(cells)
            ]
        values.append(numbers)
        data_lines.append(line)
    if not values:
        raise InputError(
            f"{name}: no data rows after the header; expected one row per frame below the "
            "`coords` row."
        )
    table = np.asarray(values, dtype=np.float64).reshape(len(values), n_values)
    infinite = np.argwhere(np.isinf(table))
    if infinite.size:
        i, j = (int(k) for k in infinite[0])
        raise InputError(
            f"{name}, line {data_lines[i]}: expected a finite number (or an empty cell for a "
            f"missing value) in {_describe(bodyparts, coords, individuals, j, first)}, got "
            f"{rows[n_header + i][1][first + j].strip()!r}."
        )
    return _Table(
        name=name,
        individuals=individuals,
        bodyparts=bodyparts,
        coords=coords,
        frames=np.asarray(frames, dtype=np.int64),
        values=table,
        row_where=lambda i: f"{name}, line {data_lines[i]}",
        column_label=lambda j: _describe(bodyparts, coords, individuals, j, first),
    )


def _describe(
    bodyparts: Sequence[str],
    coords: Sequence[str],
    individuals: Sequence[str] | None,
    j: int,
    first: int,
) -> str:
    who = bodyparts[j] if individuals is None else f"{individuals[j]} {bodyparts[j]}"
    return f"column {first + j + 1} ({who} {coords[j]})"


# ---------------------------------------------------------------------------------------------
# The .h5 format (a pandas DataFrame in an HDF5 file, written by PyTables).


def _read_h5(path: Path) -> _Table:
    name = os.fspath(path)
    extra = "pip install 'mvfactor[deeplabcut]'"
    try:
        import pandas as pd  # type: ignore[import-untyped]
    except ImportError:
        raise InputError(f"{name}: reading DeepLabCut .h5 files needs pandas: {extra}") from None
    try:
        import tables  # type: ignore[import-untyped]  # noqa: F401  (read_hdf needs it)
    except ImportError:
        raise InputError(
            f"{name}: reading DeepLabCut .h5 files needs PyTables (`tables`): {extra} "
            "(or read DLC's .csv file of the same video)."
        ) from None
    expected = "a DeepLabCut .h5 file (a pandas DataFrame, as DLC writes it)"
    try:
        try:
            frame: Any = pd.read_hdf(path)
        except ValueError as exc:
            if "key must be provided" not in str(exc):
                raise
            frame = pd.read_hdf(path, key="df_with_missing")
    except Exception as exc:  # pandas and PyTables raise many kinds for a foreign file
        raise InputError(f"{name}: cannot read it as {expected}: {exc}") from None
    if not isinstance(frame, pd.DataFrame):
        raise InputError(f"{name}: holds a {type(frame).__name__}; expected {expected}.")
    columns = frame.columns
    levels = [str(n) if n is not None else "" for n in columns.names]
    single = ["scorer", "bodyparts", "coords"]
    multi = ["scorer", "individuals", "bodyparts", "coords"]
    if levels not in (single, multi):
        if columns.nlevels == 3 and not any(levels):
            levels = single
        elif columns.nlevels == 4 and not any(levels):
            levels = multi
        else:
            raise InputError(
                f"{name}: the table's column levels are {levels}; expected {single} or {multi}."
            )
    header = {
        level: tuple(str(v).strip() for v in columns.get_level_values(k))
        for k, level in enumerate(levels)
    }
    individuals = header.get("individuals")
    bodyparts, coords = header["bodyparts"], header["coords"]

    def column_label(j: int) -> str:
        who = bodyparts[j] if individuals is None else f"{individuals[j]} {bodyparts[j]}"
        return f"column {j + 1} ({who} {coords[j]})"

    def header_where(level: str, j: int) -> str:
        return f"{name}, {column_label(j)}"

    for j, coord in enumerate(coords):
        if coord not in ("x", "y", "likelihood"):
            raise InputError(
                f"{header_where('coords', j)}: expected coords x, y or likelihood, got {coord!r}."
            )
    _check_header(name, individuals, bodyparts, coords, header_where)
    index = frame.index
    labels = list(index.get_level_values(index.nlevels - 1))

    def row_where(i: int) -> str:
        return f"{name}, row {i + 1} (index {labels[i]!r})"

    try:
        values = frame.to_numpy(dtype=np.float64)
    except (TypeError, ValueError):
        for j in range(frame.shape[1]):
            column = frame.iloc[:, j]
            for i, value in enumerate(column.tolist()):
                try:
                    float(value)
                except (TypeError, ValueError):
                    raise InputError(
                        f"{row_where(i)}: expected a number in {column_label(j)}, got {value!r}."
                    ) from None
        raise InputError(f"{name}: expected numbers in every column of the table.") from None
    if values.shape[0] == 0:
        raise InputError(f"{name}: the table has no rows; expected one row per frame.")
    infinite = np.argwhere(np.isinf(values))
    if infinite.size:
        i, j = (int(k) for k in infinite[0])
        raise InputError(
            f"{row_where(i)}: expected a finite number in {column_label(j)}, got "
            f"{float(values[i, j])!r}."
        )
    frames = [_frame_from_label(str(label), row_where(i)) for i, label in enumerate(labels)]
    return _Table(
        name=name,
        individuals=individuals,
        bodyparts=bodyparts,
        coords=coords,
        frames=np.asarray(frames, dtype=np.int64),
        values=values,
        row_where=row_where,
        column_label=column_label,
    )
