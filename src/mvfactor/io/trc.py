r"""OpenSim's TRC marker file: 3-D marker trajectories as tab-separated text.

The layout is the one the OpenSim documentation gives ("Marker (.trc) Files": three header
lines, two rows of column labels, a blank row, then one row per frame) and that OpenSim's
``TRCFileAdapter`` reads and writes. For two markers at 60 Hz, in metres::

    PathFileType<TAB>4<TAB>(X/Y/Z)<TAB>walk.trc
    DataRate<TAB>CameraRate<TAB>NumFrames<TAB>NumMarkers<TAB>Units<TAB>OrigDataRate<TAB>...
    60.0<TAB>60.0<TAB>2<TAB>2<TAB>m<TAB>60.0<TAB>1<TAB>2
    Frame#<TAB>Time<TAB>RKnee<TAB><TAB><TAB>LKnee<TAB><TAB>
    <TAB><TAB>X1<TAB>Y1<TAB>Z1<TAB>X2<TAB>Y2<TAB>Z2

    1<TAB>0.0<TAB>0.125<TAB>0.5<TAB>-1.25<TAB>0.25<TAB>0.5<TAB>-1.0
    2<TAB>0.016666666666666666<TAB>0.13<TAB>0.5<TAB>-1.25<TAB>NaN<TAB>NaN<TAB>NaN

(the second line goes on with ``OrigDataStartFrame<TAB>OrigNumFrames``).

- Line 1 starts with ``PathFileType``; the rest (file type 4, ``(X/Y/Z)``, the file name)
  is informative. Line 2 names the eight header fields, line 3 gives their values:
  ``DataRate`` is the frame rate in Hz, ``NumFrames`` the number of data rows,
  ``NumMarkers`` the number of markers, ``Units`` the length unit of the coordinates
  (``m`` or ``mm``), ``OrigDataStartFrame`` the frame number at time 0.
- Line 4: ``Frame#``, ``Time``, then each marker's name over its three columns (the name,
  then two empty fields). Line 5: two empty fields, then ``X1 Y1 Z1 X2 ...``.
- Each data row: the frame number, the time in seconds, then X, Y, Z of every marker.
  A marker not seen in a frame has ``NaN`` or empty fields; OpenSim reads a marker with
  any empty coordinate as NaN, and so does :func:`read_trc`.

Writing (:func:`write_trc`) follows OpenSim's own writer and documentation where Pose2Sim's
files differ: there is a blank line after line 5 (Pose2Sim writes none; OpenSim skips blank
lines there, so both read). A missing marker is written ``NaN NaN NaN``, not as empty fields:
OpenSim's tokenizer drops a trailing empty field (OpenSim 4; earlier versions drop every
empty field), so a row whose last marker is empty would be one field short for it, while
``std::stod`` reads ``NaN`` anywhere (OpenSim's own writer prints ``nan`` there). Numbers are
written in Python's shortest round-trip form (``repr``: up to 17 significant digits, an
exponent such as ``1e-05`` where shorter), which C++'s ``std::stod`` -- OpenSim's parser --
reads back to the same float64, so a TRC round trip is exact. The one exception: a
subnormal value (magnitude below 2.2e-308) is written as 0, because ``std::stod`` refuses
it (it throws ``out_of_range`` and OpenSim would stop reading the file). The frame numbers
are written as given and the time of frame ``f`` is ``(f - OrigDataStartFrame) / DataRate``
(the documentation's formula) with ``OrigDataStartFrame`` the first frame, so the first row
is at time 0. OpenSim uses only the time column; it must increase, so the frames must too.

Reading (:func:`read_trc`) takes OpenSim's, Pose2Sim's and our files: fields are separated
by tabs (line 1 by any white space), ``\r\n`` line endings are accepted, and the frame
numbers come from the ``Frame#`` column (the time column must hold numbers but is otherwise
not used). Errors name the file, the line and what was expected.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike, atomic_write
from mvfactor.io.points3d import Points3D, validated_points3d
from mvfactor.io.text import (
    file_error,
    is_blank,
    parse_float,
    parse_frame,
    read_text,
)

__all__ = ["read_trc", "write_trc"]

_KEYS = (
    "DataRate",
    "CameraRate",
    "NumFrames",
    "NumMarkers",
    "Units",
    "OrigDataRate",
    "OrigDataStartFrame",
    "OrigNumFrames",
)
_EXPECTED = "an OpenSim TRC marker file (tab-separated, first line starting with PathFileType)"
_HEADER_LINES = 5
_SMALLEST_NORMAL = float(np.finfo(np.float64).tiny)  # 2.2250738585072014e-308


def write_trc(
    path: PathLike,
    xyz: ArrayLike,
    frames: ArrayLike,
    points: Sequence[str],
    *,
    fps: float,
    units: str = "m",
) -> None:
    r"""Write 3-D marker trajectories to an OpenSim TRC file (layout in the module description).

    The header says ``PathFileType 4 (X/Y/Z) <file name>``; ``DataRate``, ``CameraRate``
    and ``OrigDataRate`` are ``fps``, ``NumFrames`` and ``OrigNumFrames`` the number of
    frames, ``OrigDataStartFrame`` the first frame number. Each row holds the frame number
    as given, the time ``(frame - frames[0]) / fps`` and the coordinates in the shortest
    form that reads back to the same float64 (subnormal values, below 2.2e-308 in
    magnitude, as 0: OpenSim cannot read them); a marker with a NaN coordinate is written
    as ``NaN`` three times. The file is UTF-8 with ``\n`` line endings, written atomically: the
    same input gives identical bytes.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist. An existing file is replaced.
    xyz : (n_frames, n_points, 3) array_like
        Marker positions in ``units``, NaN where a marker is missing. OpenSim's ground
        frame is Y up.
    frames : (n_frames,) array_like of int
        Increasing frame numbers (OpenSim needs increasing times). Gaps are allowed: the
        times follow the numbers. OpenSim's own files number the rows from 1.
    points : (n_points,) sequence of str
        Distinct marker names, non-empty, without tabs, line breaks or leading or trailing
        white space (the names OpenSim matches to the model's markers).
    fps : float
        Frame rate in Hz.
    units : str, default "m"
        Length unit of ``xyz``, one word: ``"m"`` or ``"mm"`` (OpenSim scales by it).

    Raises
    ------
    InputError
        If the shapes do not agree, a coordinate is infinite, there is no frame or no
        marker, the frames do not increase, a name or the unit cannot be written, or the
        file cannot be written.

    """
    data = validated_points3d(xyz, frames, points, fps, units)
    if data.fps is None:
        raise InputError("Expected `fps` to be a positive number (the TRC DataRate), got None.")
    if data.units is None or any(c.isspace() for c in data.units):
        raise InputError(f"Expected `units` to be one word such as 'm' or 'mm', got {units!r}.")
    if data.n_frames == 0 or data.n_points == 0:
        raise InputError(
            "Expected at least one frame and one marker to write a TRC file, got "
            f"`xyz` of shape {data.xyz.shape}."
        )
    for label in data.points:
        if not label or label != label.strip() or any(c in label for c in "\t\n\r\x00"):
            raise InputError(
                "Expected `points` labels to be non-empty, without tabs, line breaks, NUL "
                "characters or leading or trailing white space (a TRC file would not keep "
                f"them), got {label!r}."
            )
    steps = np.diff(data.frames)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0])
        raise InputError(
            "Expected `frames` to increase (OpenSim needs increasing times), got frame "
            f"{int(data.frames[k + 1])} after {int(data.frames[k])}."
        )
    n_frames, n_points = data.n_frames, data.n_points
    first = int(data.frames[0])
    rate = repr(data.fps)
    times = (data.frames - first).astype(np.float64) / data.fps
    header = [
        f"PathFileType\t4\t(X/Y/Z)\t{Path(path).name}",
        "\t".join(_KEYS),
        "\t".join(
            [rate, rate, str(n_frames), str(n_points), data.units, rate, str(first)]
            + [str(n_frames)]
        ),
        "Frame#\tTime\t" + "\t\t\t".join(data.points) + "\t\t",
        "\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, n_points + 1)),
        "",
    ]
    present = data.present
    values = data.xyz
    subnormal = (values != 0) & (np.abs(values) < _SMALLEST_NORMAL)
    if subnormal.any():  # std::stod, OpenSim's parser, throws out_of_range on them
        values = np.where(subnormal, np.copysign(0.0, values), values)
    with atomic_write(path, "w", newline="\n") as file:
        file.write("\n".join(header) + "\n")
        for f in range(n_frames):
            row = values[f].tolist()
            fields = [str(int(data.frames[f])), repr(float(times[f]))]
            for p in range(n_points):
                if present[f, p]:
                    fields.extend(repr(v) for v in row[p])
                else:
                    fields.extend(("NaN", "NaN", "NaN"))
            file.write("\t".join(fields) + "\n")


def read_trc(path: PathLike) -> Points3D:
    """Read 3-D marker trajectories from an OpenSim TRC file (layout in the module description).

    Parameters
    ----------
    path : str or os.PathLike
        The TRC file: OpenSim's, Pose2Sim's (e.g. ``pose-3d/*.trc``) or :func:`write_trc`'s.

    Returns
    -------
    Points3D
        ``xyz`` (n_frames, n_points, 3) in the file's units, NaN where a marker has an
        empty (or ``NaN``) coordinate; ``frames`` from the ``Frame#`` column, in file
        order; ``points`` the marker names of line 4; ``fps`` the ``DataRate``; ``units``
        the ``Units`` field as written (``"m"``, ``"mm"``...).

    Raises
    ------
    InputError
        If the file cannot be read or is not such a TRC file: a wrong header line, a
        ``NumMarkers`` or ``NumFrames`` that disagrees with the labels or the data rows,
        a row with too few fields, a field that is not a number, a repeated frame number,
        or a blank line inside the data (where OpenSim would stop reading). The message
        names the file, the line and what was expected, e.g.
        ``walk.trc, line 9: expected a number in column `Y3`, got 'abc'.``

    """
    name = os.fspath(path)
    lines = _trc_lines(name, read_text(path, _EXPECTED))
    fps, n_frames, n_markers, units = _header_values(name, lines)
    markers = _marker_names(name, lines, n_markers)
    frames, rows = _data_rows(name, lines, n_markers, n_frames)
    xyz = np.asarray(rows, dtype=np.float64).reshape(len(rows), n_markers, 3)
    try:
        return Points3D(
            xyz=xyz,
            frames=np.asarray(frames, dtype=np.int64),
            points=tuple(markers),
            fps=fps,
            units=units,
        )
    except InputError as exc:
        raise file_error(name, exc) from None


def _trc_lines(name: str, text: str) -> list[str]:
    """Split a TRC file into lines (CRLF endings accepted); check line 1 and the header length."""
    lines = [line.rstrip("\r") for line in text.split("\n")]
    if not any(line.strip() for line in lines):
        raise InputError(f"{name}: the file is empty; expected {_EXPECTED}.")
    if not lines[0].split() or lines[0].split()[0] != "PathFileType":
        raise InputError(
            f"{name}, line 1: expected a line starting with `PathFileType`, got "
            f"{_shorten(lines[0])}; expected {_EXPECTED}."
        )
    if len([line for line in lines if line.strip()]) < _HEADER_LINES:
        raise InputError(
            f"{name}: the header is cut short ({len(lines)} lines, expected at least "
            f"{_HEADER_LINES}: PathFileType, the keys, their values, the marker names and "
            f"X1 Y1 Z1...); expected {_EXPECTED}."
        )
    return lines


def _header_values(name: str, lines: list[str]) -> tuple[float, int, int, str]:
    """Return ``DataRate``, ``NumFrames``, ``NumMarkers`` and ``Units`` of lines 2 and 3."""
    keys = _fields(lines[1])
    if tuple(keys) != _KEYS:
        hint = " (the fields must be separated by tabs)" if "\t" not in lines[1] else ""
        raise InputError(
            f"{name}, line 2: expected the header fields {' '.join(_KEYS)}{hint}, got "
            f"{_shorten(lines[1])}."
        )
    values = _fields(lines[2])
    if len(values) != len(_KEYS):
        raise InputError(
            f"{name}, line 3: expected {len(_KEYS)} tab-separated values for "
            f"{' '.join(_KEYS)}, got {len(values)}."
        )
    header = dict(zip(_KEYS, values, strict=True))
    where = f"{name}, line 3"
    fps = parse_float(header["DataRate"], "DataRate", where)
    if not fps > 0:  # also NaN (an empty or 'nan' DataRate)
        raise InputError(
            f"{where}: expected a positive frame rate for `DataRate`, got {header['DataRate']!r}."
        )
    n_frames = _parse_count(header["NumFrames"], "NumFrames", where)
    n_markers = _parse_count(header["NumMarkers"], "NumMarkers", where)
    return fps, n_frames, n_markers, header["Units"]


def _marker_names(name: str, lines: list[str], n_markers: int) -> list[str]:
    """Return the marker names of line 4; check them and the coordinate labels of line 5."""
    labels = [field.strip() for field in lines[3].split("\t")]
    if labels[:2] != ["Frame#", "Time"]:
        raise InputError(
            f"{name}, line 4: expected the column labels to start with `Frame#` and `Time`, "
            f"got {_shorten(lines[3])}."
        )
    markers = [label for label in labels[2:] if label]
    if len(markers) != n_markers:
        raise InputError(
            f"{name}, line 4: expected {n_markers} marker names (NumMarkers on line 3), "
            f"got {len(markers)}."
        )
    seen: dict[str, int] = {}
    for k, marker in enumerate(markers, start=1):
        if marker in seen:
            raise InputError(
                f"{name}, line 4: marker name {marker!r} appears twice (markers {seen[marker]} "
                f"and {k}); expected distinct names."
            )
        seen[marker] = k
    axes = _fields(lines[4])
    expected_axes = [f"{a}{k}" for k in range(1, n_markers + 1) for a in "XYZ"]
    if axes != expected_axes:
        bad = next(
            (i for i, (a, b) in enumerate(zip(axes, expected_axes, strict=False)) if a != b),
            min(len(axes), len(expected_axes)),
        )
        got = repr(axes[bad]) if bad < len(axes) else "the end of the line"
        want = expected_axes[bad] if bad < len(expected_axes) else "the end of the line"
        raise InputError(
            f"{name}, line 5: expected the coordinate labels X1 Y1 Z1 ... X{n_markers} "
            f"Y{n_markers} Z{n_markers}, got {got} where {want} belongs."
        )
    return markers


def _data_rows(
    name: str, lines: list[str], n_markers: int, n_frames: int
) -> tuple[list[int], list[list[float]]]:
    """Return the frame numbers and the coordinates (3 per marker) of the data rows.

    Blank lines before the first row and after the last are skipped; one between rows is
    refused (OpenSim stops reading there), as are a repeated frame number and a count of
    rows other than ``NumFrames``.
    """
    n_fields = 2 + 3 * n_markers
    frames: list[int] = []
    rows: list[list[float]] = []
    first_line: dict[int, int] = {}
    data_lines: list[int] = []
    start = _HEADER_LINES
    while start < len(lines) and not lines[start].strip():
        start += 1
    end = len(lines)
    while end > start and not lines[end - 1].strip():
        end -= 1
    for index in range(start, end):
        line_number = index + 1
        where = f"{name}, line {line_number}"
        line = lines[index]
        if not line.strip():
            raise InputError(
                f"{where}: blank line inside the data (OpenSim stops reading at it); expected "
                "one row per frame up to the end of the file."
            )
        fields = line.split("\t")
        if len(fields) < n_fields or (len(fields) > n_fields and not is_blank(fields[n_fields:])):
            raise InputError(
                f"{where}: expected {n_fields} tab-separated fields (Frame#, Time and X, Y, Z "
                f"of {n_markers} markers), got {len(fields)}."
            )
        frame = parse_frame(fields[0], "Frame#", where)
        time = parse_float(fields[1], "Time", where)
        if math.isnan(time):
            raise InputError(f"{where}: expected a time in seconds in column `Time`, got none.")
        earlier = first_line.get(frame)
        if earlier is not None:
            raise InputError(
                f"{where}: frame {frame} appears twice (lines {earlier} and {line_number}); "
                "expected one row per frame."
            )
        first_line[frame] = line_number
        frames.append(frame)
        rows.append(_parse_coordinates(fields[2:n_fields], where))
        data_lines.append(line_number)
    if not rows:
        raise InputError(
            f"{name}: no data rows after the header; expected one row per frame with "
            f"Frame#, Time and X, Y, Z of {n_markers} markers."
        )
    if len(rows) != n_frames:
        raise InputError(
            f"{name}, line 3: NumFrames is {n_frames} but the file has {len(rows)} data rows "
            f"(lines {data_lines[0]}-{data_lines[-1]})."
        )
    return frames, rows


def _fields(line: str) -> list[str]:
    """Return the non-empty tab-separated fields of a header line, stripped, as OpenSim does."""
    return [field.strip() for field in line.split("\t") if field.strip()]


def _shorten(line: str, width: int = 60) -> str:
    return repr(line if len(line) <= width else line[:width] + "...")


def _parse_count(text: str, key: str, where: str) -> int:
    """Parse a count such as ``21`` (or ``21.0``, which some writers print)."""
    stripped = text.strip()
    try:
        value = float(stripped) if "_" not in stripped else math.nan
    except ValueError:
        value = math.nan
    if math.isfinite(value) and value >= 0 and value.is_integer():
        return int(value)
    raise InputError(f"{where}: expected a whole number for `{key}`, got {stripped!r}.")


def _parse_coordinates(fields: list[str], where: str) -> list[float]:
    """X, Y, Z of every marker; empty or 'nan' is NaN, anything else must be a finite number."""
    try:
        if any("_" in field for field in fields):
            raise ValueError  # float() would take '1_0'; parse_float says why not
        values = [float(field) for field in fields]
    except ValueError:
        values = []
    if len(values) == len(fields) and all(math.isfinite(v) for v in values):
        return values
    parsed: NDArray[np.float64] = np.empty(len(fields))
    for k, field in enumerate(fields):
        column = f"{'XYZ'[k % 3]}{k // 3 + 1}"
        parsed[k] = parse_float(field, column, where)
    return parsed.tolist()
