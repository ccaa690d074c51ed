"""C3D, the binary motion-capture file: 3-D marker trajectories through ezc3d.

Only the POINT data are read and written (markers; analog channels, force plates and
events are left out). Needs the optional dependency ezc3d (``pip install 'mvfactor[c3d]'``),
imported only when a C3D file is read or written.

Conventions:

- Coordinates are stored as 32-bit floats: a round trip returns the float32 nearest to
  each value written, exactly (``xyz.astype(np.float32)``), not the float64.
- A missing marker is written with the residual -1 (C3D's mark of an invalid point) and
  zero coordinates; on reading, a point whose residual is negative (ezc3d gives NaN
  coordinates for it) is NaN. A point written by :func:`write_c3d` has residual 0 (the
  C3D value for a computed rather than measured point).
- Frame numbers are ezc3d's: the header's first frame counts from 0 (the file stores it
  counting from 1, so ``Qualisys.c3d``, whose header says 705, starts at frame 704), and the
  frames are consecutive. :func:`write_c3d` writes frame ``frames[0]`` as the header's
  first frame the same way.
- The frame rate is ``POINT:RATE`` and the units ``POINT:UNITS`` (``"mm"`` in most files).

Why ezc3d: it is maintained (by pyomeca; 1.7.2 is the version tested here); it is a C++
library with binary wheels on PyPI (manylinux and others), so nothing is compiled on
install; it reads the three vendors' files of our test data (Qualisys, Vicon, Optotrak,
which come from its own test suite); it reads back what it writes (the tests check our
files with ezc3d's own reader); and it hands over whole NumPy arrays (points, residuals,
parameters) rather than a frame at a time. The pure-Python ``c3d`` package (py-c3d, also
maintained) needs no compiled code, which is its advantage, but its reader yields one
frame at a time from a Python loop (slow on long trials) and leaves the caller to
interpret invalid points; for these files ezc3d is the better-tested choice.

A truncated file (its header announces more frames than it holds, as ``Optotrak.c3d``
does: 1149 announced, 29 present) is read as far as it goes, with an
:class:`~mvfactor.errors.InputWarning` saying so.
"""

from __future__ import annotations

import os
import struct
import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mvfactor.errors import InputError, InputWarning
from mvfactor.io.atomic import PathLike, atomic_write
from mvfactor.io.points3d import Points3D, validated_points3d
from mvfactor.io.text import file_error, read_bytes

__all__ = ["read_c3d", "write_c3d"]

_EXPECTED = "a C3D motion-capture file"
_NEEDS_EZC3D = "reading/writing C3D needs ezc3d: pip install 'mvfactor[c3d]'"
_C3D_KEY = 0x50  # the second byte of every C3D file
_FLOAT32_MAX = float(np.finfo(np.float32).max)
_MAX_FIRST_FRAME = 65534  # the header stores first frame + 1 as a 16-bit word


def _import_ezc3d() -> Any:
    try:
        import ezc3d  # type: ignore[import-untyped]
    except ImportError:
        raise InputError(_NEEDS_EZC3D) from None
    return ezc3d


def read_c3d(path: PathLike) -> Points3D:
    """Read the 3-D marker trajectories (POINT data) of a C3D file.

    Parameters
    ----------
    path : str or os.PathLike
        The C3D file, of any vendor ezc3d reads (Intel, DEC or MIPS number formats,
        integer or float data).

    Returns
    -------
    Points3D
        ``xyz`` (n_frames, n_points, 3) float64 holding the file's float32 (or scaled
        integer) values, NaN where the point is invalid (negative residual); ``frames``
        the consecutive frame numbers from the header's first frame (counted from 0, as
        ezc3d does); ``points`` from ``POINT:LABELS`` (and ``LABELS2``...); ``fps`` from
        ``POINT:RATE`` (None if 0); ``units`` from ``POINT:UNITS`` (None if absent).

    Raises
    ------
    InputError
        If ezc3d is not installed, or the file cannot be read or is not a C3D file; the
        message names the file.

    Warns
    -----
    InputWarning
        If the file holds fewer frames than its header or ``POINT:FRAMES`` announce
        (a truncated file: the frames present are returned), if labels are missing,
        empty or repeated (they are made unique: ``point7``, ``LASI_2``), or if the
        points have different units.

    """
    name = os.fspath(path)
    head = read_bytes(path, _EXPECTED, size=512)
    if len(head) < 512 or head[1] != _C3D_KEY:
        raise InputError(
            f"{name}: is not a C3D file (no C3D header: its second byte is not 0x50); "
            f"expected {_EXPECTED}."
        )
    ezc3d = _import_ezc3d()
    try:
        c3d = ezc3d.c3d(name)
    except (OSError, RuntimeError, ValueError, IndexError) as exc:
        raise InputError(f"{name}: cannot read the C3D file: {exc}.") from None
    point_group = c3d["parameters"].get("POINT", {})
    data = np.asarray(c3d["data"]["points"], dtype=np.float64)
    n_points, n_frames = int(data.shape[1]), int(data.shape[2])
    xyz = np.ascontiguousarray(data[:3].transpose(2, 1, 0))
    residuals = np.asarray(c3d["data"]["meta_points"]["residuals"])
    if residuals.shape == (1, n_points, n_frames):
        xyz[residuals[0].T < 0] = np.nan

    first = int(c3d["header"]["points"]["first_frame"])
    frames = first + np.arange(n_frames, dtype=np.int64)
    _warn_if_truncated(name, path, n_frames, point_group)
    labels = _labels(name, point_group, n_points)
    fps = _value(point_group, "RATE")
    if not isinstance(fps, int | float):
        fps = c3d["header"]["points"]["frame_rate"]
    rate = float(fps) if fps > 0 else None
    units = _units(name, point_group)
    try:
        return Points3D(xyz=xyz, frames=frames, points=labels, fps=rate, units=units)
    except InputError as exc:
        raise file_error(name, exc) from None


def write_c3d(
    path: PathLike,
    xyz: ArrayLike,
    frames: ArrayLike,
    points: Sequence[str],
    *,
    fps: float,
    units: str = "mm",
) -> None:
    """Write 3-D marker trajectories to a C3D file (POINT data only) with ezc3d.

    The file has ``POINT:RATE`` ``fps``, ``POINT:LABELS`` ``points``, ``POINT:UNITS``
    ``units``, float data (``POINT:SCALE`` -1), no analog channels, and the header's first
    frame ``frames[0]`` (counted from 0, as :func:`read_c3d` reads it). Coordinates are
    stored as float32; a missing point (any NaN coordinate) gets zero coordinates and the
    residual -1, every other point the residual 0. The file is written atomically and the
    same input gives identical bytes.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist. An existing file is replaced. The name
        is used as given (ezc3d's habit of appending ``.c3d`` does not apply).
    xyz : (n_frames, n_points, 3) array_like
        Marker positions in ``units``, NaN where missing; magnitudes must fit in float32.
    frames : (n_frames,) array_like of int
        Consecutive frame numbers (C3D stores every frame from the first to the last), the
        first in 0 .. 65534.
    points : (n_points,) sequence of str
        Distinct marker names, non-empty and without leading or trailing white space.
    fps : float
        Frame rate in Hz.
    units : str, default "mm"
        Length unit of ``xyz`` (``"mm"`` is what most C3D software expects; ``"m"`` too).

    Raises
    ------
    InputError
        If ezc3d is not installed, the shapes do not agree, there is no frame or no marker,
        the frames are not consecutive, a value does not fit in float32, a label or the
        unit cannot be written, or the file cannot be written.

    """
    data = validated_points3d(xyz, frames, points, fps, units)
    if data.fps is None:
        raise InputError("Expected `fps` to be a positive number (POINT:RATE), got None.")
    if data.units is None or data.units != data.units.strip():
        raise InputError(f"Expected `units` to be a word such as 'mm' or 'm', got {units!r}.")
    if data.n_frames == 0 or data.n_points == 0:
        raise InputError(
            "Expected at least one frame and one marker to write a C3D file, got "
            f"`xyz` of shape {data.xyz.shape}."
        )
    for label in data.points:
        if not label or label != label.strip() or "\x00" in label:
            raise InputError(
                "Expected `points` labels to be non-empty, without NUL characters or "
                "leading or trailing white space (a C3D file would not keep them), got "
                f"{label!r}."
            )
    steps = np.diff(data.frames)
    if (steps != 1).any():
        k = int(np.flatnonzero(steps != 1)[0])
        raise InputError(
            "Expected `frames` to be consecutive (C3D stores every frame from the first to "
            f"the last), got frame {int(data.frames[k + 1])} after {int(data.frames[k])}."
        )
    first = int(data.frames[0])
    if not 0 <= first <= _MAX_FIRST_FRAME:
        raise InputError(
            f"Expected the first frame to be in 0 .. {_MAX_FIRST_FRAME} (the C3D header "
            f"stores it in 16 bits), got {first}."
        )
    present = data.present
    if np.abs(data.xyz[present]).max(initial=0.0) > _FLOAT32_MAX:
        raise InputError(
            f"Expected `xyz` to fit in float32 (|value| <= {_FLOAT32_MAX:.4g}): C3D stores "
            "32-bit floats."
        )
    ezc3d = _import_ezc3d()
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [data.fps]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(data.points)
    c3d.add_parameter("POINT", "UNITS", [data.units])
    c3d["header"]["points"]["first_frame"] = first
    values = np.ones((4, data.n_points, data.n_frames))
    values[:3] = np.where(present[..., None], data.xyz, 0.0).transpose(2, 1, 0)
    c3d["data"]["points"] = values
    residuals = np.where(present, 0.0, -1.0).T[None]
    c3d["data"]["meta_points"]["residuals"] = residuals
    with tempfile.TemporaryDirectory(prefix="mvfactor-c3d-") as folder:
        scratch = os.path.join(folder, "points.c3d")
        try:
            c3d.write(scratch)
            content = Path(scratch).read_bytes()
        except (OSError, RuntimeError, ValueError, TypeError) as exc:
            raise InputError(f"{os.fspath(path)}: cannot write the C3D file: {exc}.") from None
    with atomic_write(path, "wb") as file:
        file.write(content)


def _value(group: Any, key: str) -> Any:
    """Return the first value of a parameter, or None if absent or empty."""
    if key not in group:
        return None
    values = group[key]["value"]
    if isinstance(values, np.ndarray):
        values = values.ravel().tolist()
    return values[0] if len(values) else None


def _strings(group: Any, key: str) -> list[str]:
    if key not in group:
        return []
    values = group[key]["value"]
    if isinstance(values, np.ndarray):
        values = values.ravel().tolist()
    return [str(v) for v in values]


def _labels(name: str, group: Any, n_points: int) -> tuple[str, ...]:
    """Return POINT:LABELS, LABELS2... for ``n_points`` points, unique (warn if renamed)."""
    labels = _strings(group, "LABELS")
    k = 2
    while f"LABELS{k}" in group:
        labels.extend(_strings(group, f"LABELS{k}"))
        k += 1
    labels = [label.strip() for label in labels[:n_points]]
    problems: list[str] = []
    if len(labels) < n_points:
        problems.append(f"{n_points - len(labels)} of the {n_points} points have no label")
        labels.extend("" for _ in range(n_points - len(labels)))
    given = set(labels)
    unique: list[str] = []
    used: set[str] = set()
    for i, label in enumerate(labels):
        base = label or f"point{i + 1}"
        new, j = base, 1
        while new in used or (new != label and new in given):
            j += 1
            new = f"{base}_{j}"
        if not label and "empty labels" not in problems:
            problems.append("empty labels")
        elif label and new != label and "repeated labels" not in problems:
            problems.append("repeated labels")
        used.add(new)
        unique.append(new)
    if problems:
        warnings.warn(
            f"{name}: POINT:LABELS has {', '.join(problems)}; renamed to make the labels "
            "unique (pointN for the N-th point, LABEL_2 for a repeat).",
            InputWarning,
            stacklevel=3,
        )
    return tuple(unique)


def _units(name: str, group: Any) -> str | None:
    units = {u.strip() for u in _strings(group, "UNITS")} - {""}
    if len(units) > 1:
        warnings.warn(
            f"{name}: POINT:UNITS lists different units ({', '.join(sorted(units))}); "
            "the units are unknown (None).",
            InputWarning,
            stacklevel=3,
        )
        return None
    return units.pop() if units else None


def _warn_if_truncated(name: str, path: PathLike, n_frames: int, group: Any) -> None:
    """Warn when the header or POINT:FRAMES announce more frames than the file holds."""
    announced: list[tuple[int, str]] = []
    span = _header_frame_span(path)
    if span is not None:
        first, last = span
        count = last - first + 1
        announced.append((count, f"its header announces {count} (frames {first}-{last})"))
    frames = _value(group, "FRAMES")
    if isinstance(frames, int | float) and frames > 0:
        announced.append((int(frames), f"POINT:FRAMES announces {int(frames)}"))
    short = [what for count, what in announced if count > n_frames]
    if short:
        warnings.warn(
            f"{name}: the file holds {n_frames} frames but {' and '.join(short)}: it looks "
            f"truncated; reading the {n_frames} frames it holds.",
            InputWarning,
            stacklevel=3,
        )


def _header_frame_span(path: PathLike) -> tuple[int, int] | None:
    """Return the first and last frame (from 1) of the C3D header, or None if unreadable.

    The header's words are 16-bit, in the byte order of the processor type that the
    parameter section names (84 Intel and 85 DEC: little-endian, 86 MIPS: big-endian).
    """
    try:
        with open(path, "rb") as stream:
            head = stream.read(512)
            stream.seek((head[0] - 1) * 512 + 3)
            processor = stream.read(1)
    except (OSError, IndexError, ValueError):
        return None
    if len(head) < 512 or len(processor) != 1:
        return None
    order = ">" if processor[0] == 86 else "<"
    first, last = struct.unpack_from(f"{order}HH", head, 6)
    if first < 1 or last < first:
        return None
    return int(first), int(last)
