"""Read and write tracks and 3-D points in any known format: the dispatchers.

2-D tracks (:func:`read_tracks`), and the detections of every person (:func:`read_detections`,
:data:`DETECTION_FORMATS`: the per-camera formats, whose files hold several people):

========== ============================================ ==================================
format     what                                         recognised by
========== ============================================ ==================================
csv        the generic tracks CSV (all views in one)    ``.csv`` with a ``view`` column
npz        NumPy archive with ``tracks``                ``.npz`` holding ``tracks``
openpose   OpenPose JSON, a folder per camera           a folder
deeplabcut DeepLabCut CSV / H5, a file per camera       ``.csv`` starting ``scorer``, ``.h5``
sleap      SLEAP analysis HDF5, a file per camera       ``.h5`` / ``.hdf5`` with ``tracks``
movement   movement's xarray dataset (NetCDF)           ``.nc``
label3d    Label3D / DANNCE labels (MATLAB), all views  ``.mat``
deepfly3d  DeepFly3D result pickle, all views           ``.pkl``
========== ============================================ ==================================

anipose's layout, one folder per camera each holding that camera's SLEAP, DeepLabCut or
movement file (``session/back/``, ``session/mid/``, ... or the camera folders themselves),
is read as those files, the cameras named after the folders (:func:`camera_folder_layout`).

3-D points (:func:`read_points3d`, :func:`write_points3d`): ``csv`` (frame, point, x, y,
z), ``trc`` (OpenSim), ``c3d``, ``npz`` (with ``points3d``).

Each format lives in a module of its own with ``read_<format>`` (and ``write_<format>``);
this module only chooses among them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mvfactor.errors import InputError, option_text
from mvfactor.io.atomic import PathLike
from mvfactor.io.generic_csv import read_csv, write_csv
from mvfactor.io.multiview import ViewTracks, as_paths, named_after_folders, stack_views
from mvfactor.io.npz import read_npz, write_npz
from mvfactor.io.points3d import (
    Points3D,
    read_points3d_csv,
    read_points3d_npz,
    write_points3d_csv,
    write_points3d_npz,
)
from mvfactor.tracks import Tracks

if TYPE_CHECKING:
    from mvfactor.people.detections import Detections

__all__ = [
    "DETECTION_FORMATS",
    "POINTS3D_FORMATS",
    "TRACK_FORMATS",
    "camera_folder_layout",
    "detect_points3d_format",
    "detect_tracks_format",
    "is_points3d_input",
    "read_detections",
    "read_points3d",
    "read_tracks",
    "write_points3d",
    "write_tracks",
]

TRACK_FORMATS = (
    "csv",
    "npz",
    "openpose",
    "deeplabcut",
    "sleap",
    "movement",
    "label3d",
    "deepfly3d",
)
"""The names of the 2-D track formats :func:`read_tracks` reads."""

#: Formats with one file (or folder) per camera, given in camera order.
PER_CAMERA_FORMATS = ("openpose", "deeplabcut", "sleap", "movement")

#: Formats read from camera folders (anipose's layout, :func:`camera_folder_layout`).
_FOLDER_FORMATS = ("auto", "deeplabcut", "sleap", "movement")

DETECTION_FORMATS = PER_CAMERA_FORMATS
"""The names of the formats :func:`read_detections` reads: those that hold several people."""

POINTS3D_FORMATS = ("csv", "trc", "c3d", "npz")
"""The names of the 3-D formats :func:`read_points3d` reads and :func:`write_points3d` writes."""

_TRACK_WRITERS = {"csv": write_csv, "npz": write_npz}
_FILE_SUFFIXES = (
    ".csv",
    ".npz",
    ".nc",
    ".h5",
    ".hdf5",
    ".json",
    ".trc",
    ".c3d",
    ".mat",
    ".pkl",
)


def _first_line(path: Path) -> str:
    try:
        with path.open("rb") as file:
            return file.readline(4096).decode("utf-8-sig", errors="replace")
    except OSError as exc:
        raise InputError(f"{path}: cannot be read ({exc.strerror or exc}).") from None


def _missing(path: Path) -> InputError:
    return InputError(f"{path}: no such file or folder.")


#: The suffixes of one camera's tracks file in a camera folder (anipose's layout), the
#: preferred first: DeepLabCut writes the same analysis as .h5 and .csv.
_CAMERA_FILE_SUFFIXES = (".h5", ".hdf5", ".nc", ".csv")


def _entries(folder: Path) -> list[Path]:
    """Return the folder's entries that are not hidden, in natural order (cam2, cam10)."""
    import re

    try:
        entries = [p for p in folder.iterdir() if not p.name.startswith(".")]
    except OSError as exc:
        raise InputError(f"{folder}: cannot list the folder: {exc.strerror or exc}.") from None
    return sorted(
        entries,
        key=lambda p: [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", p.name)],
    )


def _holds_json(folder: Path) -> bool:
    return any(p.suffix.lower() == ".json" and p.is_file() for p in _entries(folder))


def camera_file(folder: Path) -> Path | None:
    """Return the one tracks file a camera folder holds, or None when it holds none.

    A tracks file is a SLEAP or DeepLabCut ``.h5``/``.hdf5``, a movement ``.nc`` or a
    DeepLabCut ``.csv`` (its first cell ``scorer``); other files (videos, SLEAP's ``.slp``
    projects, calibrations) are not. DeepLabCut's ``.h5`` and ``.csv`` of one analysis
    (the same name) count as one, and the ``.h5`` is read.

    Raises
    ------
    InputError
        When the folder holds tracks files of several names: which one is the camera's
        cannot be told.
    """
    files = [
        p
        for p in _entries(folder)
        if p.suffix.lower() in _CAMERA_FILE_SUFFIXES
        and p.is_file()
        and (p.suffix.lower() != ".csv" or _first_cell(p) == "scorer")
    ]
    if not files:
        return None
    if len({p.with_suffix("") for p in files}) > 1:
        names = ", ".join(p.name for p in files)
        raise InputError(
            f"{folder}: holds several tracks files ({names}); expected one per camera "
            "folder: give the files themselves, one per camera."
        )
    return min(files, key=lambda p: _CAMERA_FILE_SUFFIXES.index(p.suffix.lower()))


def camera_folder_layout(paths: Sequence[Path]) -> tuple[list[Path], list[str]] | None:
    """Read anipose's layout: one folder per camera, each holding that camera's tracks file.

    ``paths`` is one folder whose sub-folders are the camera folders (``session/`` holding
    ``back/ mid/ side/ top/``, in natural order; sub-folders without a tracks file, and
    the session's own files such as ``calibration.toml`` or anipose's ``points3d.h5``, are
    left alone), or the camera folders themselves, in camera order. Returns the tracks
    files (see :func:`camera_file`), one per camera, and the cameras' names: the
    folders'. None when ``paths`` are not folders, or are OpenPose's (folders of ``.json``
    files).

    Raises
    ------
    InputError
        When some of several camera folders given hold a tracks file and others none,
        or a folder holds several.
    """
    if not paths or not all(p.is_dir() for p in paths) or any(map(_holds_json, paths)):
        return None
    folders = list(paths)
    if len(paths) == 1:  # the session's folder (its own files are anipose's outputs)
        below = [p for p in _entries(paths[0]) if p.is_dir()]
        if any(map(_holds_json, below)):
            return None
        cameras = [p for p in below if camera_file(p) is not None]
        folders = cameras or folders
    files = [camera_file(folder) for folder in folders]
    found = [file for file in files if file is not None]
    if not found:
        return None
    for folder, file in zip(folders, files, strict=True):
        if file is None:
            raise InputError(
                f"{folder}: holds no tracks file; expected one camera's SLEAP, DeepLabCut "
                f"or movement file, as {found[0]} in its folder."
            )
    return found, [folder.name or folder.resolve().name for folder in folders]


def _first_cell(path: Path) -> str:
    return _first_line(path).split(",", 1)[0].strip().strip('"').lower()


#: 3-D formats a user may give where 2-D tracks are read.
_POINTS3D_SUFFIXES = {".trc": "OpenSim TRC", ".c3d": "C3D"}


def detect_tracks_format(paths: PathLike | Sequence[PathLike]) -> str:
    """Return the track format of ``paths`` from their suffix and layout.

    Folders of camera folders holding tracks files (:func:`camera_folder_layout`) have
    the format of those files.

    Raises
    ------
    InputError
        When a path does not exist or its format cannot be told.
    """
    path_list = as_paths(paths)
    first = path_list[0]
    if not first.exists():
        raise _missing(first)
    suffix = first.suffix.lower()
    if first.is_dir():
        if suffix in _FILE_SUFFIXES:
            raise InputError(f"{first}: is a folder; expected a {suffix} file.")
        layout = camera_folder_layout(path_list)
        return "openpose" if layout is None else detect_tracks_format(layout[0])
    if suffix in _POINTS3D_SUFFIXES:
        compare = option_text(
            "mvfactor.evaluate.compare_points on the points read by read_points3d",
            f"mvfactor evaluate RESULT --reference-points {first.name}",
        )
        raise InputError(
            f"{first}: is a 3-D file ({_POINTS3D_SUFFIXES[suffix]}: points in space, not "
            "what cameras saw); expected each camera's 2-D tracks (OpenPose, DeepLabCut, "
            "SLEAP, movement, Label3D, DeepFly3D or the tracks CSV). To compare a "
            f"reconstruction with it: {compare}."
        )
    if suffix == ".csv":
        return "deeplabcut" if _first_cell(first) == "scorer" else "csv"
    if suffix == ".npz":
        return "npz"
    if suffix in (".nc", ".netcdf", ".nc4"):
        return "movement"
    if suffix == ".mat":
        return "label3d"
    if suffix == ".pkl":
        return "deepfly3d"  # read_deepfly3d says so when it holds no `points2d`
    if suffix in (".h5", ".hdf5", ".slp.h5", ".analysis.h5"):
        return _hdf5_kind(first)
    if suffix == ".json":
        raise InputError(
            f"{first}: is one JSON file; OpenPose input is a folder of JSON files per camera "
            "(give the folder)."
        )
    raise InputError(
        f"{first}: cannot tell the tracks format from the suffix {suffix or '(none)'!r}; "
        "expected .csv, .npz, .h5, .nc, .mat, .pkl or an OpenPose folder, or give --format "
        f"(one of {', '.join(TRACK_FORMATS)})."
    )


def _hdf5_kind(path: Path) -> str:
    """SLEAP analysis files hold a dataset `tracks`; DeepLabCut's are pandas tables."""
    try:
        import h5py  # type: ignore[import-untyped]
    except ImportError:
        return "sleap"  # read_sleap then says which extra to install
    try:
        with h5py.File(path, "r") as file:
            return "sleap" if "tracks" in file else "deeplabcut"
    except OSError:
        raise InputError(
            f"{path}: is not an HDF5 file; expected SLEAP or DeepLabCut .h5."
        ) from None


def read_tracks(
    paths: PathLike | Sequence[PathLike],
    format: str = "auto",
    *,
    keypoints: str | None = None,
    person: int | None = None,
    individual: str | None = None,
    frame_offsets: Mapping[str, int] | None = None,
    fps: float | None = None,
) -> Tracks:
    """Read 2-D tracks from a file, a folder, or one file or folder per camera.

    Parameters
    ----------
    paths : path or sequence of paths
        The generic CSV / NPZ, Label3D, DeepFly3D: one file holding every view. OpenPose:
        one folder with a sub-folder per camera, or one folder per camera in camera order.
        DeepLabCut, SLEAP, movement: one file per camera in camera order (a movement file
        may also hold every view).
    format : str
        ``"auto"`` (from the suffix and layout) or one of :data:`TRACK_FORMATS`.
    keypoints : str, optional
        OpenPose: the keypoint set (BODY_25, BODY_25B, COCO_17, HALPE_26); default detected.
    person : int, optional
        OpenPose: the index of the subject among the people of the first frame; default
        chosen automatically.
    individual : str, optional
        DeepLabCut multi-animal / SLEAP track / movement individual to read.
    frame_offsets : mapping of view name to int, optional
        Added to that camera's frame numbers (see :func:`~mvfactor.io.multiview.stack_views`);
        the views are then trimmed to the frames they all cover.
    fps : float, optional
        The frame rate, when the files do not say.

    Returns
    -------
    Tracks
    """
    path_list = as_paths(paths)
    format = str(format).strip().lower()
    layout = camera_folder_layout(path_list) if format in _FOLDER_FORMATS else None
    if layout is not None:  # anipose's: the files inside, named after their folders
        with named_after_folders(*layout):
            return read_tracks(
                layout[0],
                format,
                keypoints=keypoints,
                person=person,
                individual=individual,
                frame_offsets=frame_offsets,
                fps=fps,
            )
    name = detect_tracks_format(path_list) if format == "auto" else format
    if name not in TRACK_FORMATS:
        raise InputError(
            f"Expected `format` to be auto or one of {', '.join(TRACK_FORMATS)}, got {format!r}."
        )
    for path in path_list:
        if not path.exists():
            raise _missing(path)
    _check_options(
        name,
        keypoints=keypoints,
        person=person,
        individual=individual,
        frame_offsets=frame_offsets,
    )
    if name in ("csv", "npz"):
        if len(path_list) != 1:
            raise InputError(
                f"The {name} format holds every view in one file; got {len(path_list)} inputs."
            )
        tracks = read_csv(path_list[0]) if name == "csv" else read_npz(path_list[0])
        if fps is not None:
            tracks = replace(tracks, fps=fps)
        return _with_frame_offsets(tracks, frame_offsets, str(path_list[0]))
    if name == "label3d":
        from mvfactor.io.label3d import read_label3d

        if len(path_list) != 1:
            raise InputError(
                f"A Label3D file holds every view; got {len(path_list)} inputs, expected one."
            )
        return read_label3d(path_list[0], fps=fps)
    if name == "deepfly3d":
        from mvfactor.io.deepfly3d import read_deepfly3d

        if len(path_list) != 1:
            raise InputError(
                f"A DeepFly3D result holds every view; got {len(path_list)} inputs, expected one."
            )
        return _with_frame_offsets(
            read_deepfly3d(path_list[0], fps=fps), frame_offsets, str(path_list[0])
        )
    source: Any = path_list[0] if len(path_list) == 1 else path_list
    if name == "openpose":
        from mvfactor.io.openpose import read_openpose

        return read_openpose(
            source,
            keypoints=keypoints or "auto",
            person=person,
            frame_offsets=frame_offsets,
            fps=fps,
        )
    if name == "deeplabcut":
        from mvfactor.io.deeplabcut import read_deeplabcut

        return read_deeplabcut(source, individual=individual, frame_offsets=frame_offsets, fps=fps)
    if name == "sleap":
        from mvfactor.io.sleap import read_sleap

        return read_sleap(source, track=individual, frame_offsets=frame_offsets, fps=fps)
    from mvfactor.io.movement import read_movement

    tracks = read_movement(source, individual=individual, frame_offsets=frame_offsets)
    return tracks if fps is None else replace(tracks, fps=fps)


def read_detections(
    paths: PathLike | Sequence[PathLike],
    format: str = "auto",
    *,
    keypoints: str | None = None,
    frame_offsets: Mapping[str, int] | None = None,
    fps: float | None = None,
) -> Detections:
    """Read the 2-D detections of every person (or animal) in every camera.

    The counterpart of :func:`read_tracks` for several people (``--people all``): nothing
    is chosen, every person each camera saw is kept, with the camera's own 2-D track of it
    when the format has one (see :class:`mvfactor.people.Detections`).

    Parameters
    ----------
    paths : path or sequence of paths
        As for :func:`read_tracks`: OpenPose, one folder with a sub-folder per camera or one
        folder per camera; DeepLabCut, SLEAP, movement, one file per camera in camera order
        (a movement file may also hold every view).
    format : str
        ``"auto"`` (from the suffix and layout, as :func:`read_tracks`) or one of
        :data:`DETECTION_FORMATS`.
    keypoints : str, optional
        OpenPose: the keypoint set (BODY_25, BODY_25B, COCO_17, HALPE_26); default detected.
    frame_offsets : mapping of view name to int, optional
        Added to that camera's frame numbers (see
        :func:`~mvfactor.io.multiview.stack_view_detections`); the views are then trimmed to
        the frames they all cover.
    fps : float, optional
        The frame rate, when the files do not say.

    Returns
    -------
    Detections
        Per format, the slots and identities are:

        - openpose: a frame's people (split parts merged), identity the reader's own
          linking over time (:func:`mvfactor.io.openpose.read_openpose_detections`);
        - deeplabcut: the individuals of a multi-animal file (the unique body parts,
          ``single``, left out), identity the individual's index; a single-animal file has
          one slot, identity 0;
        - sleap: the tracks, identity the track's index, empty where ``track_occupancy``
          says the track is absent;
        - movement: the individuals, identity the individual's index.

    Raises
    ------
    InputError
        For a format holding one subject (the generic CSV and NPZ, Label3D, DeepFly3D),
        and as
        :func:`read_tracks`.
    """
    path_list = as_paths(paths)
    format = str(format).strip().lower()
    layout = camera_folder_layout(path_list) if format in _FOLDER_FORMATS else None
    if layout is not None:  # anipose's: the files inside, named after their folders
        with named_after_folders(*layout):
            return read_detections(
                layout[0], format, keypoints=keypoints, frame_offsets=frame_offsets, fps=fps
            )
    name = detect_tracks_format(path_list) if format == "auto" else format
    if name not in TRACK_FORMATS:
        raise InputError(
            f"Expected `format` to be auto or one of {', '.join(DETECTION_FORMATS)}, "
            f"got {format!r}."
        )
    if name not in DETECTION_FORMATS:
        raise InputError(
            f"{path_list[0]}: the {name} format holds one subject; the detections of several "
            f"people are read from {', '.join(DETECTION_FORMATS)} input."
        )
    for path in path_list:
        if not path.exists():
            raise _missing(path)
    _check_options(name, keypoints=keypoints, frame_offsets=frame_offsets)
    source: Any = path_list[0] if len(path_list) == 1 else path_list
    if name == "openpose":
        from mvfactor.io.openpose import read_openpose_detections

        return read_openpose_detections(
            source, keypoints=keypoints or "auto", frame_offsets=frame_offsets, fps=fps
        )
    if name == "deeplabcut":
        from mvfactor.io.deeplabcut import read_deeplabcut_detections

        return read_deeplabcut_detections(source, frame_offsets=frame_offsets, fps=fps)
    if name == "sleap":
        from mvfactor.io.sleap import read_sleap_detections

        return read_sleap_detections(source, frame_offsets=frame_offsets, fps=fps)
    from mvfactor.io.movement import read_movement_detections

    detections = read_movement_detections(source, frame_offsets=frame_offsets)
    return detections if fps is None else replace(detections, fps=fps)


def _with_frame_offsets(
    tracks: Tracks, frame_offsets: Mapping[str, int] | None, source: str
) -> Tracks:
    """Re-align the views of one multi-view file by their frame offsets."""
    if not frame_offsets:
        return tracks
    views = [
        ViewTracks(
            name=view,
            xy=tracks.xy[v],
            confidence=None if tracks.confidence is None else tracks.confidence[v],
            frames=tracks.frames,
            points=tracks.points,
            source=f"{source} (view {view!r})",
        )
        for v, view in enumerate(tracks.views)
    ]
    return stack_views(views, frame_offsets, fps=tracks.fps)


def _check_options(name: str, **options: Any) -> None:
    applies = {
        "keypoints": ("openpose",),
        "person": ("openpose",),
        "individual": ("deeplabcut", "sleap", "movement"),
        "frame_offsets": tuple(f for f in TRACK_FORMATS if f != "label3d"),
    }
    for option, value in options.items():
        if value is not None and value != {} and name not in applies[option]:
            flag = option_text(f"`{option}`", "--" + option.replace("_", "-").removesuffix("s"))
            raise InputError(
                f"{flag} applies to {', '.join(applies[option])} input, not to {name}."
            )


def write_tracks(path: PathLike, tracks: Tracks, format: str = "auto") -> None:
    """Write 2-D tracks as the generic CSV or NPZ (``format`` auto: from the suffix)."""
    format = str(format).strip().lower()
    name = Path(path).suffix.lower().lstrip(".") if format == "auto" else format
    if name not in _TRACK_WRITERS:
        raise InputError(
            f"{os.fspath(path)}: tracks are written as {' or '.join(_TRACK_WRITERS)}; "
            f"got {name!r}."
        )
    _TRACK_WRITERS[name](path, tracks)


def is_points3d_input(path: PathLike) -> bool:
    """Tell whether ``path`` holds 3-D points (True) rather than 2-D tracks.

    TRC and C3D files are 3-D; a CSV is 3-D when its header has x, y, z and no ``view``
    column; an NPZ when it holds ``points3d``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".trc", ".c3d"):
        return True
    if suffix == ".csv" and path.is_file():
        header = {c.strip().strip('"').lower() for c in _first_line(path).split(",")}
        return {"x", "y", "z"} <= header and "view" not in header
    if suffix == ".npz" and path.is_file():
        import zipfile

        try:
            with zipfile.ZipFile(path) as archive:
                return "points3d.npy" in archive.namelist()
        except (OSError, zipfile.BadZipFile):
            return False
    return False


def detect_points3d_format(path: PathLike) -> str:
    """Return the 3-D format of ``path`` from its suffix."""
    name = Path(path).suffix.lower().lstrip(".")
    if name not in POINTS3D_FORMATS:
        raise InputError(
            f"{os.fspath(path)}: cannot tell the 3-D format from the suffix; expected one of "
            f"{', '.join('.' + f for f in POINTS3D_FORMATS)}."
        )
    return name


def read_points3d(path: PathLike, format: str = "auto") -> Points3D:
    """Read 3-D points: the 3-D CSV, TRC, C3D or NPZ (``format`` auto: from the suffix)."""
    format = str(format).strip().lower()
    name = detect_points3d_format(path) if format == "auto" else format
    if not Path(path).exists():
        raise _missing(Path(path))
    if name == "csv":
        return read_points3d_csv(path)
    if name == "npz":
        return read_points3d_npz(path)
    if name == "trc":
        from mvfactor.io.trc import read_trc

        return read_trc(path)
    if name == "c3d":
        from mvfactor.io.c3d import read_c3d

        return read_c3d(path)
    raise InputError(
        f"Expected `format` to be auto or one of {', '.join(POINTS3D_FORMATS)}, got {format!r}."
    )


def write_points3d(
    path: PathLike, points: Points3D, format: str = "auto", *, people: bool = False
) -> None:
    """Write 3-D points in the format told by the suffix of ``path`` (or ``format``).

    TRC and C3D need ``points.fps``; every format is written atomically. With ``people``
    the points are several people's (labels ``"N:keypoint"``): the CSV gets a ``person``
    column and the NPZ a person axis (see :mod:`mvfactor.io.points3d`); a TRC or C3D file
    holds one person (write each person's points, see :func:`~mvfactor.io.by_person`).
    """
    format = str(format).strip().lower()
    name = detect_points3d_format(path) if format == "auto" else format
    if name == "csv":
        write_points3d_csv(path, points.xyz, points.frames, points.points, people=people)
        return
    if name == "npz":
        write_points3d_npz(
            path,
            points.xyz,
            points.frames,
            points.points,
            fps=points.fps,
            units=points.units,
            people=people,
        )
        return
    if people and name in ("trc", "c3d"):
        raise InputError(
            f"{os.fspath(path)}: a {name.upper()} file holds one person; expected the points "
            "of one person (one file per person, e.g. points3d_person1.trc)."
        )
    if name not in ("trc", "c3d"):
        raise InputError(
            f"Expected `format` to be auto or one of {', '.join(POINTS3D_FORMATS)}, "
            f"got {format!r}."
        )
    if points.fps is None:
        raise InputError(
            f"{os.fspath(path)}: a {name.upper()} file needs the frame rate; give --fps."
        )
    if name == "trc":
        from mvfactor.io.trc import write_trc

        write_trc(
            path,
            points.xyz,
            points.frames,
            points.points,
            fps=points.fps,
            units=points.units or "m",
        )
        return
    from mvfactor.io.c3d import write_c3d

    write_c3d(
        path, points.xyz, points.frames, points.points, fps=points.fps, units=points.units or "mm"
    )
