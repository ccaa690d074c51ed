"""3-D points: the :class:`Points3D` container, and its CSV and NumPy ``.npz`` files.

Other 3-D formats have their own modules: OpenSim's TRC (:mod:`mvfactor.io.trc`) and C3D
(:mod:`mvfactor.io.c3d`); all of them read into a :class:`Points3D`.

CSV: one row per reconstructed point, ``frame,point,x,y,z``; for several people (a
reconstruction of ``--people all``, whose points are labelled ``"N:keypoint"``, see
:mod:`mvfactor.people.layout`) a leading column ``person`` (the person's number, from 1) and
``point`` the keypoint's name: ``person,frame,point,x,y,z``, rows by person, then frame.
Reading such a file gives the labels ``"N:keypoint"`` back.

A file looks like::

    frame,point,x,y,z
    0,knee,0.125,-0.5,2.25
    0,ankle,,,
    1,knee,0.130859375,-0.49,2.2

The columns may come in any order (other columns are ignored, names match ignoring case and
surrounding spaces); ``frame`` is an integer, ``point`` a label, ``x``, ``y``, ``z`` the
coordinates in the units and frame of the reconstruction. A point not reconstructed in a
frame has no row, or empty (or ``nan``) coordinates. The same rules and error messages as
for the tracks CSV (:mod:`mvfactor.io.generic_csv`) apply. The CSV holds neither the frame
rate nor the units: they read back as None.

NPZ: a NumPy archive with the arrays

============  =============================  ========================================
key           shape, dtype                   meaning
============  =============================  ========================================
``points3d``  (n_frames, n_points, 3) float  coordinates, NaN where not reconstructed
``frames``    (n_frames,) int                frame numbers
``points``    (n_points,) str                point labels
``fps``       () float                       frame rate in Hz (NaN: unknown)
``units``     () str                         ``"m"``, ``"mm"``... (empty: unknown)
============  =============================  ========================================

For several people (points labelled ``"N:keypoint"``, ``people=True``) ``points3d`` has a
person axis, as movement's ``individual`` dimension: ``points3d`` (n_frames, n_individuals,
n_keypoints, 3), ``points`` (n_keypoints,) the keypoint names and ``individuals``
(n_individuals,) str, ``person1``, ``person2``, ... (``person`` and the number N).
:func:`read_points3d_npz` reads such an archive back as points labelled ``"N:keypoint"``,
person-major.

:func:`write_points3d_npz` writes all of them (``fps`` and ``units`` only when known);
:func:`read_points3d_npz` needs only ``points3d`` (frames default to ``0 .. n_frames - 1``,
labels to ``point0, point1, ...``) and refuses pickled (object) arrays.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike, atomic_write, save_npz_atomic
from mvfactor.io.npz import (  # the same checks as the tracks' archive
    archive_array,
    array_fps,
    array_frames,
    array_labels,
    array_numbers,
    open_npz,
)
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

__all__ = [
    "PeoplePoints3D",
    "Points3D",
    "by_person",
    "read_points3d_csv",
    "read_points3d_npz",
    "write_points3d_csv",
    "write_points3d_npz",
]

_COLUMNS = ("frame", "point", "x", "y", "z")
_PERSON = "person"
#: The optional last column: each point's standard deviation.
_SIGMA = "sigma"
_HEADER_HINT = "frame, point, x, y, z"
_NPZ_EXPECTED = "a NumPy .npz archive with an array `points3d` of shape (n_frames, n_points, 3)"


@dataclass(frozen=True, eq=False)
class Points3D:
    """3-D positions of ``n_points`` labelled points over ``n_frames`` frames.

    What every 3-D reader of :mod:`mvfactor.io` returns (CSV, NPZ, TRC, C3D). The arrays
    are validated and converted once, on construction.

    Parameters
    ----------
    xyz : (n_frames, n_points, 3) array_like
        The coordinates, float64, NaN where a point is absent in a frame. A point with any
        coordinate NaN counts as absent: all three are set to NaN. Infinite values are
        refused.
    frames : (n_frames,) array_like of int
        Distinct frame numbers (int64), in the order of the frames of ``xyz``.
    points : (n_points,) sequence of str
        Distinct point labels.
    fps : float, optional
        Frame rate in Hz; None when the file does not say (CSV).
    units : str, optional
        Length unit of the coordinates, as the file states it: ``"m"`` or ``"mm"`` in
        practice; None when unknown or arbitrary (CSV, a reconstruction up to scale).

    Raises
    ------
    InputError
        If an array has the wrong shape or type, frames or labels repeat, ``fps`` is not
        a positive number or ``units`` is an empty string.

    """

    xyz: NDArray[np.float64]
    frames: NDArray[np.int64]
    points: tuple[str, ...]
    fps: float | None = None
    units: str | None = None

    def __post_init__(self) -> None:
        xyz = _as_points3d(self.xyz, "xyz")
        n_frames, n_points, _ = xyz.shape
        absent = np.isnan(xyz)
        partial = absent.any(axis=-1) & ~absent.all(axis=-1)
        if partial.any():
            xyz = xyz.copy()
            xyz[partial] = np.nan
        frames = _as_frames(self.frames, n_frames)
        check_frames(frames)
        if isinstance(self.points, str):
            raise InputError(
                f"Expected `points` to be a sequence of {n_points} labels, got a string."
            )
        labels = tuple(str(p) for p in np.asarray(self.points, dtype=object).ravel())
        if len(labels) != n_points:
            raise InputError(
                f"Expected `points` to have {n_points} labels (one per point of `xyz`), "
                f"got {len(labels)}."
            )
        seen: set[str] = set()
        for label in labels:
            if label in seen:
                raise InputError(f"Expected `points` to be distinct labels, got {label!r} twice.")
            seen.add(label)
        fps = _as_fps(self.fps)
        units = self.units
        if units is not None and (not isinstance(units, str) or not units.strip()):
            raise InputError(
                f"Expected `units` to be a non-empty string (e.g. 'm', 'mm') or None, "
                f"got {units!r}."
            )
        object.__setattr__(self, "xyz", xyz)
        object.__setattr__(self, "frames", frames)
        object.__setattr__(self, "points", labels)
        object.__setattr__(self, "fps", fps)
        object.__setattr__(self, "units", units)

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.xyz.shape[0])

    @property
    def n_points(self) -> int:
        """Number of points (markers)."""
        return int(self.xyz.shape[1])

    @property
    def present(self) -> NDArray[np.bool_]:
        """(n_frames, n_points) bool: True where the point has coordinates."""
        return ~np.isnan(self.xyz[..., 0])


@dataclass(frozen=True, eq=False)
class PeoplePoints3D:
    """The points of several people on a person axis: what the multi-person files hold.

    Attributes
    ----------
    people : tuple of int
        The person numbers, from 1, increasing.
    keypoints : tuple of str
        The keypoint names, shared by every person.
    xyz : (n_frames, n_people, n_keypoints, 3) array
        NaN where a person's keypoint is not reconstructed (or the person lacks it).
    """

    people: tuple[int, ...]
    keypoints: tuple[str, ...]
    xyz: NDArray[np.float64]

    def labels(self) -> tuple[str, ...]:
        """Return the labels ``"N:keypoint"`` of the people and keypoints, person-major."""
        from mvfactor.people.layout import person_points

        return person_points(self.people, self.keypoints)

    def flat(self) -> NDArray[np.float64]:
        """Return ``xyz`` as (n_frames, n_people * n_keypoints, 3), ordered as :meth:`labels`."""
        n_frames = self.xyz.shape[0]
        return self.xyz.reshape(n_frames, -1, 3)


def by_person(xyz: ArrayLike, points: Sequence[str]) -> PeoplePoints3D:
    """Put points labelled ``"N:keypoint"`` (:mod:`mvfactor.people.layout`) on a person axis.

    Parameters
    ----------
    xyz : (n_frames, n_points, 3) array_like
    points : (n_points,) sequence of str
        Every label ``"N:keypoint"``; the people sorted by number, the keypoints in order
        of first appearance.

    Raises
    ------
    InputError
        If a label is not ``"N:keypoint"``.
    """
    from mvfactor.people.layout import split_person_point

    values = _as_points3d(xyz, "xyz")
    split = [split_person_point(label) for label in points]
    people = tuple(sorted({p for p, _ in split}))
    keypoints = tuple(dict.fromkeys(k for _, k in split))
    out = np.full((values.shape[0], len(people), len(keypoints), 3), np.nan)
    rows = [people.index(p) for p, _ in split]
    columns = [keypoints.index(k) for _, k in split]
    out[:, rows, columns] = values
    return PeoplePoints3D(people, keypoints, out)


def validated_points3d(
    xyz: ArrayLike,
    frames: ArrayLike,
    points: Sequence[str],
    fps: float | None,
    units: str | None,
) -> Points3D:
    """Return a writer's arguments as a validated :class:`Points3D` (errors name the argument).

    What the 3-D writers (CSV, NPZ, TRC, C3D) check first: ``xyz`` (n_frames, n_points, 3)
    finite or NaN, ``frames`` (n_frames,) distinct integers, ``points`` (n_points,) distinct
    labels (a string is refused, not split into characters), ``fps`` positive or None,
    ``units`` a non-empty string or None.

    Raises
    ------
    InputError
        As :class:`Points3D`, the message naming the argument (``Expected `xyz` ...``).

    """
    if isinstance(points, str):
        raise InputError("Expected `points` to be a sequence of labels, got a string.")
    return Points3D(
        xyz=_as_points3d(xyz, "xyz"),
        frames=np.asarray(frames),
        points=tuple(points),
        fps=fps,
        units=units,
    )


def write_points3d_csv(
    path: PathLike,
    points3d: ArrayLike,
    frames: ArrayLike,
    points: Sequence[str],
    *,
    people: bool = False,
    sigma: ArrayLike | None = None,
) -> None:
    r"""Write 3-D points to a CSV file, one row per reconstructed point.

    The columns are ``frame,point,x,y,z``, one row per reconstructed point, in frame order
    and then point order as given. With ``people``, the points are several people's,
    labelled ``"N:keypoint"``: the columns are ``person,frame,point,x,y,z`` with ``person``
    the number N and ``point`` the keypoint, the rows in person order, then frame order,
    then keypoint order. A point with any NaN coordinate counts as not
    reconstructed and gets no row (so a frame or a label with no reconstructed point does
    not appear in the file). Numbers are written in the shortest form that reads back to the
    same float64 value. The file is UTF-8 with ``\n`` line endings, written atomically: the
    same input gives identical bytes.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist. An existing file is replaced.
    points3d : (n_frames, n_points, 3) array_like
        The 3-D points, NaN where not reconstructed.
    frames : (n_frames,) array_like of int
        Distinct frame numbers.
    points : (n_points,) sequence of str
        Distinct point labels, non-empty and without leading or trailing white space.
    people : bool
        Whether the points are several people's (labels ``"N:keypoint"``).
    sigma : (n_frames, n_points) array_like, optional
        Each point's standard deviation (:mod:`mvfactor.point_uncertainty`), in the
        points' units: a last column ``sigma`` (empty where it is NaN).

    Raises
    ------
    InputError
        If the shapes do not agree, a coordinate is infinite, frames or labels repeat, a
        label is not ``"N:keypoint"`` with ``people``, or the file cannot be written.

    """
    checked = validated_points3d(points3d, frames, points, None, None)  # validates once
    spread = None if sigma is None else np.asarray(sigma, dtype=np.float64)
    if spread is not None and spread.shape != checked.xyz.shape[:2]:
        raise InputError(
            f"Expected `sigma` of shape {checked.xyz.shape[:2]} (frames, points), got "
            f"{spread.shape}."
        )
    if people:
        _write_people_csv(path, checked, spread)
        return
    xyz, frame_numbers, labels = checked.xyz, checked.frames, checked.points
    check_labels(labels, "points")
    check_frames(frame_numbers)
    reconstructed: NDArray[np.bool_] = ~np.any(np.isnan(xyz), axis=-1)
    keep = reconstructed
    values = xyz[keep]
    columns = [format_floats(values[:, k]) for k in range(3)]
    header: tuple[str, ...] = _COLUMNS
    if spread is not None:
        columns.append(_sigma_text(spread[keep]))
        header = (*_COLUMNS, _SIGMA)
    frame_text = [str(int(f)) for f in frame_numbers]
    with atomic_write(path, "w", newline="") as file:
        writer = csv.writer(file, lineterminator="\n")
        writer.writerow(header)
        for k, (f, p) in enumerate(np.argwhere(keep).tolist()):
            writer.writerow([frame_text[f], labels[p], *(c[k] for c in columns)])


def _sigma_text(values: NDArray[np.float64]) -> list[str]:
    """Format the sigma column: shortest round-tripping numbers, empty where NaN."""
    finite = np.isfinite(values)
    text = format_floats(np.where(finite, values, 0.0))
    return [t if ok else "" for t, ok in zip(text, finite.tolist(), strict=True)]


def _write_people_csv(
    path: PathLike, checked: Points3D, sigma: NDArray[np.float64] | None = None
) -> None:
    """Write the ``person,frame,point,x,y,z`` file of :func:`write_points3d_csv`."""
    from mvfactor.people.layout import split_person_point

    check_labels(checked.points, "points")
    check_frames(checked.frames)
    split = [split_person_point(label) for label in checked.points]
    order = sorted(range(len(split)), key=lambda j: split[j][0])  # stable: keypoint order kept
    xyz = checked.xyz[:, order]
    keep = ~np.any(np.isnan(xyz), axis=-1)  # (n_frames, n_points) in person-major order
    person_of = np.array([split[j][0] for j in order], dtype=np.int64)
    # person, then frame, then keypoint
    cells = np.argwhere(keep)
    rank = np.lexsort((cells[:, 1], cells[:, 0], person_of[cells[:, 1]]))
    cells = cells[rank]
    values = xyz[cells[:, 0], cells[:, 1]]
    columns = [format_floats(values[:, k]) for k in range(3)]
    header: tuple[str, ...] = (_PERSON, *_COLUMNS)
    if sigma is not None:
        columns.append(_sigma_text(sigma[:, order][cells[:, 0], cells[:, 1]]))
        header = (*header, _SIGMA)
    frame_text = [str(int(f)) for f in checked.frames]
    with atomic_write(path, "w", newline="") as file:
        writer = csv.writer(file, lineterminator="\n")
        writer.writerow(header)
        for k, (f, j) in enumerate(cells.tolist()):
            person, keypoint = split[order[j]]
            writer.writerow([str(person), frame_text[f], keypoint, *(c[k] for c in columns)])


def read_points3d_csv(path: PathLike) -> Points3D:
    """Read 3-D points from a CSV file with columns ``frame,point,x,y,z``.

    A file with a ``person`` column too (``person,frame,point,x,y,z``, several people)
    reads as points labelled ``"N:keypoint"`` (N the person, ``point`` the keypoint), as
    :func:`write_points3d_csv` was given them.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file, with a header row naming the columns (see the module description).

    Returns
    -------
    Points3D
        ``xyz`` (n_frames, n_points, 3) float64, NaN where a point has no row or empty
        coordinates; ``frames`` the sorted distinct frame numbers of the file; ``points``
        the labels in order of first appearance; ``fps`` and ``units`` None (the CSV does
        not hold them).

    Raises
    ------
    InputError
        If the file cannot be read or is not such a CSV file; the message names the file,
        the line and what was expected.

    """
    name, columns, rows = open_table(path, _COLUMNS, (_PERSON,), _HEADER_HINT)
    i_frame, i_point, i_x, i_y, i_z = (columns[c] for c in _COLUMNS)
    i_person = columns.get(_PERSON)
    point_index: dict[str, int] = {}
    first_row: dict[tuple[int, int], int] = {}
    frames: list[int] = []
    points: list[int] = []
    values: list[tuple[float, float, float]] = []
    lines: list[int] = []
    for line, row in rows:
        where = f"{name}, line {line}"
        frame = parse_frame(row[i_frame], "frame", where)
        point = parse_label(row[i_point], "point", where)
        if i_person is not None:
            point = _person_label(row[i_person], point, where)
        value = (
            parse_float(row[i_x], "x", where),
            parse_float(row[i_y], "y", where),
            parse_float(row[i_z], "z", where),
        )
        if any(math.isnan(c) for c in value):
            value = (math.nan, math.nan, math.nan)
        p = point_index.setdefault(point, len(point_index))
        earlier = first_row.get((frame, p))
        if earlier is not None:
            if not same_values(values[earlier], value):
                raise InputError(
                    f"{where}: conflicting duplicate of line {lines[earlier]} for frame "
                    f"{frame}, point {point!r}."
                )
            continue
        first_row[(frame, p)] = len(values)
        frames.append(frame)
        points.append(p)
        values.append(value)
        lines.append(line)
    if not values:
        raise InputError(
            f"{name}: no data rows after the header; expected one row per 3-D point with "
            f"columns {_HEADER_HINT}."
        )
    frame_array = np.asarray(frames, dtype=np.int64)
    frame_numbers = np.unique(frame_array)
    xyz = np.full((len(frame_numbers), len(point_index), 3), np.nan)
    xyz[np.searchsorted(frame_numbers, frame_array), np.asarray(points, dtype=np.intp)] = (
        np.asarray(values, dtype=np.float64)
    )
    labels = tuple(point_index)
    if i_person is not None:
        xyz, labels = _person_major(xyz, labels)
    return Points3D(xyz=xyz, frames=frame_numbers, points=labels)


def _person_major(
    xyz: NDArray[np.float64], labels: tuple[str, ...]
) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    """Reorder a person file's points person-major, every person the same keypoints.

    A CSV row exists only for a reconstructed point, so the order of first appearance
    differs between people (a keypoint person 2 lacks in its first frames comes later):
    the persons go in increasing order, each with every keypoint any person has, in the
    order they first appear in the file (all-NaN where that person never has it).
    """
    from mvfactor.people.layout import person_points, split_person_point

    split = [split_person_point(label) for label in labels]
    people = sorted({person for person, _ in split})
    keypoints = tuple(dict.fromkeys(keypoint for _, keypoint in split))
    ordered = person_points(people, keypoints)
    column = {label: k for k, label in enumerate(labels)}
    out = np.full((xyz.shape[0], len(ordered), 3), np.nan)
    for k, label in enumerate(ordered):
        if label in column:
            out[:, k] = xyz[:, column[label]]
    return out, ordered


def _person_label(text: str, keypoint: str, where: str) -> str:
    """Return the label ``"N:keypoint"`` of a row of a ``person`` file."""
    from mvfactor.people.layout import person_point

    stripped = text.strip()
    if not stripped.isdigit() or int(stripped) < 1:
        raise InputError(
            f"{where}: expected a person number (an integer from 1) in column `person`, "
            f"got {stripped!r}."
        )
    return person_point(int(stripped), keypoint)


def _as_points3d(points3d: ArrayLike, name: str = "points3d") -> NDArray[np.float64]:
    try:
        xyz = np.asarray(points3d, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Expected `{name}` to be an array of numbers: {exc}.") from None
    if xyz.ndim != 3 or xyz.shape[-1] != 3:
        raise InputError(
            f"Expected `{name}` to have shape (n_frames, n_points, 3), got {xyz.shape}."
        )
    if np.isinf(xyz).any():
        raise InputError(f"Expected `{name}` to be finite or NaN, got infinite values.")
    return xyz


def _as_frames(frames: ArrayLike, n_frames: int) -> NDArray[np.int64]:
    array = np.asarray(frames)
    if n_frames == 0 and array.size == 0:
        return np.zeros(0, dtype=np.int64)
    if array.shape != (n_frames,) or not np.issubdtype(array.dtype, np.integer):
        raise InputError(
            f"Expected `frames` to be {n_frames} integer frame numbers (one per frame of "
            f"`points3d`), got {array.dtype} of shape {array.shape}."
        )
    return array.astype(np.int64)


def _as_fps(fps: Any) -> float | None:
    if fps is None:
        return None
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise InputError(f"Expected `fps` to be a positive number, got {fps!r}.") from None
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"Expected `fps` to be a positive number, got {value}.")
    return value


# ---------------------------------------------------------------------------------------------
# NPZ


def write_points3d_npz(
    path: PathLike,
    xyz: ArrayLike,
    frames: ArrayLike,
    points: Sequence[str],
    *,
    fps: float | None = None,
    units: str | None = None,
    people: bool = False,
) -> None:
    """Write 3-D points to a NumPy ``.npz`` archive that :func:`read_points3d_npz` reads back.

    The keys are ``points3d`` (float64), ``frames`` (int64), ``points`` (unicode), and
    ``fps`` (float64) and ``units`` (unicode) when given. Every number is kept exactly. The
    archive is compressed, written atomically, and the same input gives identical bytes;
    the name is used as given (no ``.npz`` is appended).

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist. An existing file is replaced.
    xyz : (n_frames, n_points, 3) array_like
        The 3-D points, NaN where absent (a point with one NaN coordinate is written with
        all three NaN).
    frames : (n_frames,) array_like of int
        Distinct frame numbers.
    points : (n_points,) sequence of str
        Distinct point labels, without NUL characters.
    fps : float, optional
        Frame rate in Hz.
    units : str, optional
        Length unit of the coordinates, e.g. ``"m"`` or ``"mm"``.
    people : bool
        The points are several people's, labelled ``"N:keypoint"``: write them on a person
        axis (see the module description).

    Raises
    ------
    InputError
        If the arrays do not agree (see :class:`Points3D`), a label is not ``"N:keypoint"``
        with ``people``, or the file cannot be written.

    """
    data = validated_points3d(xyz, frames, points, fps, units)
    for label in data.points:
        if "\x00" in label:
            raise InputError(
                f"Expected `points` labels without NUL characters (NumPy strings drop "
                f"them), got {label!r}."
            )
    arrays: dict[str, NDArray[Any]] = {
        "points3d": data.xyz,
        "frames": data.frames,
        "points": np.asarray(data.points, dtype=np.str_).reshape(len(data.points)),
    }
    if people:
        split = by_person(data.xyz, data.points)
        arrays["points3d"] = split.xyz
        arrays["points"] = np.asarray(split.keypoints, dtype=np.str_).reshape(-1)
        arrays["individuals"] = np.asarray(
            [f"{_INDIVIDUAL}{p}" for p in split.people], dtype=np.str_
        ).reshape(-1)
    if data.fps is not None:
        arrays["fps"] = np.asarray(data.fps, dtype=np.float64)
    if data.units is not None:
        arrays["units"] = np.asarray(data.units, dtype=np.str_)
    save_npz_atomic(path, **arrays)


def read_points3d_npz(path: PathLike) -> Points3D:
    """Read 3-D points from a NumPy ``.npz`` archive (see the module description for keys).

    Parameters
    ----------
    path : str or os.PathLike
        The archive, holding at least ``points3d`` of shape (n_frames, n_points, 3).

    Returns
    -------
    Points3D
        ``xyz`` as stored (float64, NaN where absent), the frame numbers, labels, frame
        rate and units when the archive has them: frames ``0 .. n_frames - 1``, labels
        ``point0, point1, ...``, ``fps`` and ``units`` None otherwise (also for an ``fps``
        of NaN or an empty ``units``).

    Raises
    ------
    InputError
        If the file cannot be read, is not an ``.npz`` archive, lacks ``points3d``, or an
        array has the wrong type or shape; the message names the file and the key.

    """
    name = os.fspath(path)
    with open_npz(
        path, _NPZ_EXPECTED, "points3d", "(n_frames, n_points, 3) coordinates"
    ) as archive:
        keys = set(archive.files)
        xyz = array_numbers(name, "points3d", archive_array(name, archive, "points3d"))
        people: tuple[int, ...] | None = None
        if "individuals" in keys:
            people = _individuals(name, archive_array(name, archive, "individuals"), xyz)
            xyz = xyz.reshape(xyz.shape[0], -1, 3)
        if xyz.ndim != 3 or xyz.shape[-1] != 3:
            raise InputError(
                f"{name}: expected array `points3d` to have shape (n_frames, n_points, 3), "
                f"got {xyz.shape}."
            )
        n_frames, n_points, _ = xyz.shape
        frames = np.arange(n_frames, dtype=np.int64)
        if "frames" in keys:
            frames = array_frames(name, archive_array(name, archive, "frames"), n_frames)
        points = tuple(f"point{i}" for i in range(n_points))
        if people is not None:
            from mvfactor.people.layout import person_points

            n_keypoints = n_points // max(len(people), 1)
            keypoints = tuple(f"point{i}" for i in range(n_keypoints))
            if "points" in keys:
                keypoints = array_labels(
                    name, "points", archive_array(name, archive, "points"), n_keypoints, "keypoint"
                )
            points = person_points(people, keypoints)
        elif "points" in keys:
            points = array_labels(
                name, "points", archive_array(name, archive, "points"), n_points, "point"
            )
        fps = None
        if "fps" in keys:
            fps = array_fps(name, archive_array(name, archive, "fps"))
        units = None
        if "units" in keys:
            units = _units(name, archive_array(name, archive, "units"))
    try:
        return Points3D(xyz=xyz, frames=frames, points=points, fps=fps, units=units)
    except InputError as exc:
        raise file_error(name, exc) from None


_INDIVIDUAL = "person"


def _individuals(name: str, array: NDArray[Any], xyz: NDArray[np.float64]) -> tuple[int, ...]:
    """Return the person numbers of an archive's ``individuals`` (``person1``, ...)."""
    if xyz.ndim != 4 or xyz.shape[-1] != 3:
        raise InputError(
            f"{name}: has `individuals`, so expected array `points3d` to have shape "
            f"(n_frames, n_individuals, n_keypoints, 3), got {xyz.shape}."
        )
    names = array_labels(name, "individuals", array, xyz.shape[1], "individual")
    people: list[int] = []
    for label in names:
        number = label.removeprefix(_INDIVIDUAL)
        if not label.startswith(_INDIVIDUAL) or not number.isdigit() or int(number) < 1:
            raise InputError(
                f"{name}: array `individuals` holds {label!r}; expected names "
                f"{_INDIVIDUAL}1, {_INDIVIDUAL}2, ... (the person numbers)."
            )
        people.append(int(number))
    if len(set(people)) != len(people):
        raise InputError(f"{name}: array `individuals` names a person twice: {list(names)}.")
    return tuple(people)


def _units(name: str, array: NDArray[Any]) -> str | None:
    if array.size != 1 or array.dtype.kind not in "US":
        raise InputError(
            f"{name}: expected array `units` to be one string (e.g. 'm' or 'mm'), "
            f"got dtype {array.dtype} of shape {array.shape}."
        )
    value = array.reshape(()).item()
    if isinstance(value, bytes):
        try:
            value = value.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(
                f"{name}: array `units` holds bytes that are not UTF-8 text."
            ) from None
    text = str(value).strip()
    return text or None
