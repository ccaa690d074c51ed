"""OpenPose JSON keypoints, one file per frame and one folder per camera, as multi-view tracks.

OpenPose (and tools that write its format: Pose2Sim, AlphaPose, RTMLib, MMPose exporters)
writes one JSON file per video frame::

    {"version": 1.3,
     "people": [{"person_id": [-1],
                 "pose_keypoints_2d": [x0, y0, c0, x1, y1, c1, ...],
                 ...},
                ...]}

- ``people`` lists every person detected in the frame, in no particular order, possibly
  none. Pose2Sim writes ``{"people": [{}]}`` for a frame in which it associated nobody.
- ``pose_keypoints_2d`` holds, for each keypoint of the pose model (see
  :mod:`mvfactor.io.keypoints`), its image position ``x``, ``y`` in pixels (x to the right
  and y down from the top-left corner of the image) and a detection confidence ``c``,
  nominally in [0, 1]. A keypoint not detected is written ``0, 0, 0``. The other members
  (``face_keypoints_2d``, ``hand_*``, ``*_3d``) are ignored.
- The frame number is the last run of digits in the file name: OpenPose names its files
  ``<video>_000000000012_keypoints.json``, Pose2Sim's demonstration ``cam01.0012.json``.

The folders: each camera's files are in a folder of their own; Pose2Sim puts them in
``pose/cam01_json/``, ``pose/cam02_json/``, ... (raw detections) and
``pose-associated/camNN_json/`` (after its person association, one person per frame).
:func:`read_openpose` reads such a set of folders into one :class:`~mvfactor.Tracks`,
following a single person (the subject) in every camera; :func:`read_openpose_detections`
keeps every person instead (:class:`mvfactor.people.Detections`, ``--people all``).

See :mod:`mvfactor.tracks` for the conventions of the arrays.
"""

from __future__ import annotations

import json
import math
import os
import re
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mvfactor import progress
from mvfactor.errors import InputError, InputWarning, option_text
from mvfactor.io.atomic import PathLike
from mvfactor.io.keypoints import KEYPOINT_SETS, canonical_name, keypoint_set
from mvfactor.io.multiview import (
    ViewDetections,
    ViewTracks,
    stack_view_detections,
    stack_views,
)
from mvfactor.tracks import Tracks

if TYPE_CHECKING:
    from mvfactor.people.detections import Detections

__all__ = ["read_openpose", "read_openpose_detections"]

FloatArray = NDArray[np.float64]

#: How many folders up (from a camera's folder) to look for a Pose2Sim ``Config.toml``.
_CONFIG_LEVELS = 4
#: Longest gap, in frames, that a person's track bridges while it is being built. Longer
#: gaps of the subject are bridged afterwards, when its track is extended (re-acquisition).
_LINK_GAP = 30
#: Keypoints that two sightings must share to be compared (fewer: not the same person).
_MIN_COMMON = 3
#: Pixels always allowed between two sightings, on top of the fraction of the person's size.
_FLOOR_PX = 10.0
#: How many of the best-scoring tracks are extended and compared to choose the subject.
_N_CANDIDATES = 5
_LAST_DIGITS = re.compile(r"(\d+)\D*$")
_DIGITS = re.compile(r"(\d+)")


def read_openpose(
    paths: PathLike | Sequence[PathLike],
    *,
    keypoints: str | Sequence[str] = "auto",
    person: int | None = None,
    max_displacement: float = 0.2,
    frame_offsets: Mapping[str, int] | None = None,
    fps: float | None = None,
) -> Tracks:
    """Read the OpenPose JSON files of several cameras and follow one person in each.

    Parameters
    ----------
    paths : str, os.PathLike, or sequence of them
        Where the JSON files are (file names ending in ``.json``, any case; other files
        and names beginning with ``.`` are ignored). One of:

        - a folder holding one sub-folder per camera, e.g. Pose2Sim's ``pose/`` or
          ``pose-associated/`` with ``cam01_json/``, ``cam02_json/``, ...: the cameras are
          the sub-folders whose names end in ``_json`` (all sub-folders holding JSON files
          when none does), sorted by name, with numbers compared as numbers (``cam2``
          before ``cam10``);
        - a list of folders, one per camera, in camera order;
        - a single folder of JSON files: one camera (reading it is allowed; a
          reconstruction needs at least two cameras).

        Each camera is named after its folder, less a trailing ``_json``: ``cam01``.
    keypoints : str or sequence of str
        The pose model, which names the keypoints: ``"auto"`` (the default) to tell it from
        the number of keypoints per person (17: ``COCO_17``; 26: ``HALPE_26``; 25:
        ``BODY_25B`` when a Pose2Sim ``Config.toml`` in the first camera's folder or in one
        of the 4 folders above it says ``pose_model = 'BODY_25B'`` in its ``[pose]``
        section, else ``BODY_25``, with an :class:`~mvfactor.errors.InputWarning`); a name
        of :data:`mvfactor.io.keypoints.KEYPOINT_SETS` (case, ``_`` and ``-`` do not
        matter); or the keypoint names themselves, in the model's output order.
    person : int, optional
        Who the subject is. None (the default): chosen automatically, see Notes. An integer
        ``i``: the person at position ``i`` (from 0) of ``people`` in the first file of
        every camera, then followed through the other frames as in the Notes.
    max_displacement : float
        How far the subject may move between two frames in which it is seen, as the median
        distance of its keypoints, in units of its size in the image (the longer side of
        the box around its keypoints), on top of 10 pixels always allowed. The default 0.2
        tolerates fast motion at 25 to 30 frames per second while refusing a person
        standing next to the subject; raise it for very fast motion or a low frame rate.
    frame_offsets : mapping of str to int, optional
        Added to a camera's frame numbers so that equal numbers mean the same instant (see
        :func:`mvfactor.io.multiview.stack_views`), e.g. ``{"cam02": 5}``.
    fps : float, optional
        The frame rate in Hz. When not given, the ``frame_rate`` of the ``[project]``
        section of a Pose2Sim ``Config.toml`` found as for ``keypoints``, if it is a number.

    Returns
    -------
    Tracks
        ``xy`` (n_views, n_frames, n_points, 2) in pixels and ``confidence`` (n_views,
        n_frames, n_points): the subject's keypoints, NaN where a keypoint is not detected
        (``0, 0, 0``) and in whole frames where the subject is not found (no person, an
        empty person ``{}``, or only other people). Views in camera order; points named as
        the keypoint set does; frames the frame numbers common to all cameras (after the
        offsets), a frame missing in one camera's folder being NaN for it.

    Raises
    ------
    InputError
        If a folder is missing or holds no JSON file; if two files of a camera have the
        same frame number, or a file name has none; if a file is not valid JSON (the message
        gives the line and column) or not an object with a list ``people`` of objects with
        a list ``pose_keypoints_2d`` of numbers, 3 per keypoint, the same number in every
        file and as many as the keypoint set has; for an unknown keypoint set or a count no
        known set has; for a ``person`` index that the first file of a camera does not
        have. The message names the file and what was expected.

    Warns
    -----
    InputWarning
        When 25 keypoints were taken to be ``BODY_25`` for want of a Pose2Sim
        configuration saying ``BODY_25B``; when confidences above 1 (which OpenPose
        sometimes writes) were set to 1; when a ``Config.toml`` could not be read; when the
        cameras cover different frames (the result keeps those they share).

    Notes
    -----
    Following the subject, in each camera separately:

    1. Tracks. The people detected in successive frames are linked into tracks. A detection
       continues a track last seen at most 30 frames earlier when the median distance
       between its keypoints and the track's last known keypoints, over at least 3
       keypoints detected in both, is below ``10 px + max_displacement * size``, the size
       being the longer side of the box around the keypoints. The closest pairs are linked
       first and a track takes one person per frame. A detection with fewer than 3
       detected keypoints is not used. A detection whose closest track
       already has one in that frame and shares at most a fifth of its keypoints with it
       is a part of the same person that the detector split off (e.g. the legs): it is
       merged in, the more confident value winning for a keypoint both parts have.
    2. Scores. A track scores the sum, over its frames, of the mean confidence of its
       detected keypoints times its size in pixels: the person seen longest, largest and
       most clearly scores highest, which in a laboratory recording is the subject rather
       than a bystander in the background.
    3. Re-acquisition. A track is extended over longer gaps: the first track to begin after
       it ends whose first detection is within the limit of step 1 from its last known
       keypoints is appended, and so on; likewise backwards in time.
    4. Choice. The subject is, of the 5 best-scoring tracks so extended, the one with the
       highest total score; with ``person=i``, the track (extended) holding that person of
       the first frame.

    In a frame where the subject is not found the camera has no keypoints: another
    person's keypoints are never used in its place. A subject that leaves the image and
    comes back far from where it left is not re-acquired.

    Confidences below some threshold are not removed here: use
    :meth:`mvfactor.Tracks.with_min_confidence` on the result (or the reconstruction's
    ``min_confidence``).

    Examples
    --------
    >>> tracks = read_openpose("S00_P00_T01_BalancingTrial/pose-associated")  # doctest: +SKIP
    >>> tracks.views, tracks.n_frames, tracks.points[:3]  # doctest: +SKIP
    (('cam01', 'cam02', 'cam03', 'cam04'), 100, ('Nose', 'LEye', 'REye'))

    """
    if person is not None and (
        isinstance(person, bool) or not isinstance(person, int | np.integer) or person < 0
    ):
        raise InputError(f"Expected `person` to be None or an integer >= 0, got {person!r}.")
    tolerance = _tolerance(max_displacement)
    notes: list[str] = []
    folders, cameras, names, config_fps = _read_cameras(paths, keypoints, notes)
    if fps is None:
        fps = config_fps
    followed = [_follow_subject(camera, names, person, tolerance) for camera in cameras]
    views = [view for view, _ in followed]
    chosen = [who for _, who in followed if who is not None]
    if chosen:  # several people: say who was followed, so that a wrong choice shows
        how = "asked for" if person is not None else "chosen as the subject"
        parents = {folder.parent for folder in folders}
        where = _display(folders[0].parent) if len(folders) > 1 and len(parents) == 1 else ""
        notes.append(
            f"{where or ', '.join(map(_display, folders))}: several people are detected; followed "
            f"({how}): {'; '.join(chosen)}. Give {option_text('person=N', '--person N')} to "
            "follow the N-th person of the first file instead (from 0)."
        )
    for note in notes:
        warnings.warn(note, InputWarning, stacklevel=2)
    return stack_views(views, frame_offsets=frame_offsets, fps=fps)


def read_openpose_detections(
    paths: PathLike | Sequence[PathLike],
    *,
    keypoints: str | Sequence[str] = "auto",
    max_displacement: float = 0.2,
    frame_offsets: Mapping[str, int] | None = None,
    fps: float | None = None,
) -> Detections:
    """Read every person of every frame of several cameras' OpenPose JSON files.

    The files, folders, keypoint sets and frame rate are read exactly as by
    :func:`read_openpose`; instead of following one subject, every detection is kept.

    Parameters
    ----------
    paths, keypoints, max_displacement, frame_offsets, fps
        As for :func:`read_openpose`. ``max_displacement`` sets how far a person may move
        between frames and still be linked into the same 2-D track.

    Returns
    -------
    Detections
        ``xy`` (n_views, n_frames, n_slots, n_points, 2) pixels and ``confidence`` (n_views,
        n_frames, n_slots, n_points), NaN where not detected. The slots of a frame are its
        people in the order of the file's ``people`` list, empty persons (``{}``, or no
        keypoint detected) left out, and the parts of one person that the detector split in
        two (see :func:`read_openpose`, Notes, step 1) merged into one slot, at the place of
        its first part. ``identity`` is the camera's 2-D track of each detection, linked
        over time as in step 1 of :func:`read_openpose` (track numbers from 0 in order of
        appearance, per camera); -1 for a person with fewer than 3 detected keypoints,
        which is not linked.

    Raises
    ------
    InputError
        As :func:`read_openpose`.

    Warns
    -----
    InputWarning
        As :func:`read_openpose`.

    Examples
    --------
    >>> detections = read_openpose_detections("S00_P00_T01_BalancingTrial/pose")  # doctest: +SKIP
    >>> detections.n_views, detections.n_frames, detections.n_slots  # doctest: +SKIP
    (4, 100, 3)

    """
    tolerance = _tolerance(max_displacement)
    notes: list[str] = []
    _, cameras, names, config_fps = _read_cameras(paths, keypoints, notes)
    if fps is None:
        fps = config_fps
    views = [_every_person(camera, names, tolerance) for camera in cameras]
    for note in notes:
        warnings.warn(note, InputWarning, stacklevel=2)
    return stack_view_detections(views, frame_offsets=frame_offsets, fps=fps)


def _tolerance(max_displacement: float) -> float:
    try:
        tolerance = float(max_displacement)
    except (TypeError, ValueError):
        tolerance = math.nan
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise InputError(
            f"Expected `max_displacement` to be a positive number, got {max_displacement!r}."
        )
    return tolerance


def _read_cameras(
    paths: PathLike | Sequence[PathLike], keypoints: str | Sequence[str], notes: list[str]
) -> tuple[list[Path], list[_Camera], tuple[str, ...], float | None]:
    """Read every camera's files: the folders, cameras, keypoint names and Config frame rate."""
    names = _explicit_keypoints(keypoints)
    folders = _camera_folders(paths)
    if names is None:
        count = _ValueCount(None, "auto")
    elif isinstance(keypoints, str):
        count = _ValueCount(3 * len(names), canonical_name(keypoints))
    else:
        count = _ValueCount(3 * len(names), "the `keypoints` names given")
    cameras = [_read_camera(folder, count, notes) for folder in folders]
    config = _Pose2SimConfig.find(folders[0], notes)
    if names is None:
        if count.n_values is None:
            raise InputError(
                f"{', '.join(map(_display, folders))}: no person is detected in any file, so "
                "the keypoint set cannot be told; pass keypoints=... (e.g. 'BODY_25B')."
            )
        names = _detected_keypoints(count.n_values // 3, count.first_file or "", config, notes)
    return folders, cameras, names, config.frame_rate


# ---------------------------------------------------------------------------------------------
# Folders, files and frame numbers.


def _display(path: Path) -> str:
    return os.fspath(path)


def _natural_key(name: str) -> list[tuple[int, int | str]]:
    """Sort key comparing runs of digits as numbers: cam2 before cam10."""
    return [(0, int(part)) if part.isdigit() else (1, part) for part in _DIGITS.split(name)]


def _json_names(folder: Path) -> list[str]:
    """Return the names of the JSON files directly in ``folder`` (hidden files left out)."""
    try:
        with os.scandir(folder) as entries:
            return [
                entry.name
                for entry in entries
                if entry.name.lower().endswith(".json")
                and not entry.name.startswith(".")
                and entry.is_file()
            ]
    except OSError as exc:
        raise InputError(
            f"{_display(folder)}: cannot list the folder: {exc.strerror or exc}."
        ) from None


def _check_folder(folder: Path) -> None:
    if folder.is_file():
        raise InputError(
            f"{_display(folder)}: is a file; expected a folder of OpenPose JSON files (one per "
            "frame), or a folder of one such folder per camera."
        )
    if not folder.is_dir():
        raise InputError(
            f"{_display(folder)}: no such folder; expected a folder of OpenPose JSON files."
        )


def _camera_folders(paths: PathLike | Sequence[PathLike]) -> list[Path]:
    """Return the camera folders in camera order, from any layout read_openpose accepts."""
    if isinstance(paths, str | os.PathLike):
        root = Path(paths)
        _check_folder(root)
        if _json_names(root):
            return [root]
        try:
            subfolders = [
                root / entry.name
                for entry in os.scandir(root)
                if entry.is_dir() and not entry.name.startswith(".")
            ]
        except OSError as exc:
            raise InputError(
                f"{_display(root)}: cannot list the folder: {exc.strerror or exc}."
            ) from None
        subfolders.sort(key=lambda folder: _natural_key(folder.name))
        cameras = [f for f in subfolders if f.name.lower().endswith("_json")]
        if not cameras:
            cameras = [f for f in subfolders if _json_names(f)]
        if not cameras:
            below = [f"{sub.name}/" for sub in _pose_folders_below(root)]
            hint = f" It holds {' and '.join(below)}: give one of those." if below else ""
            raise InputError(
                f"{_display(root)}: holds no .json file and no sub-folder of .json files; "
                "expected one camera's OpenPose JSON files (one per frame), or one folder of "
                "them per camera (e.g. cam01_json/, cam02_json/), or one folder per camera "
                f"holding its SLEAP or DeepLabCut file (anipose's layout).{hint}"
            )
        return cameras
    folders = [Path(p) for p in paths]
    if not folders:
        raise InputError("Expected at least one folder of OpenPose JSON files, got none.")
    for folder in folders:
        _check_folder(folder)
    return folders


def _pose_folders_below(folder: Path) -> list[Path]:
    """Pose2Sim's ``pose/`` and ``pose-associated/`` when they are in ``folder`` (a trial)."""
    return [folder / name for name in ("pose", "pose-associated") if (folder / name).is_dir()]


def _view_name(folder: Path) -> str:
    name = folder.name or folder.resolve().name
    if name.lower().endswith("_json") and len(name) > len("_json"):
        name = name[: -len("_json")]
    return name


def _frame_files(folder: Path) -> tuple[NDArray[np.int64], list[str]]:
    """Return the camera's frame numbers, increasing, and its files' names in that order."""
    names = _json_names(folder)
    if not names:
        hint = ""
        if any(sub.is_dir() and _json_names(sub) for sub in folder.iterdir()):
            hint = (
                " It has sub-folders of them: to read one camera per sub-folder, pass the "
                "folder itself rather than a list."
            )
        below = [sub.name for sub in _pose_folders_below(folder)]
        if below and not hint:
            hint = f" It holds {' and '.join(f'{b}/' for b in below)}: give that instead."
        raise InputError(
            f"{_display(folder)}: holds no .json file; expected one OpenPose JSON file per "
            f"frame.{hint}"
        )
    numbered: dict[int, str] = {}
    for name in names:
        match = _LAST_DIGITS.search(name[: -len(".json")])
        if match is None:
            raise InputError(
                f"{_display(folder / name)}: no frame number in the file name; expected a name "
                "ending in digits, e.g. video_000000000012_keypoints.json or cam01.0012.json."
            )
        number = int(match.group(1))
        other = numbered.setdefault(number, name)
        if other != name:
            first, second = sorted((other, name))
            raise InputError(
                f"{_display(folder / first)} and {second}: both are frame {number}; expected "
                "one file per frame in each camera's folder."
            )
    frames = np.array(sorted(numbered), dtype=np.int64)
    return frames, [numbered[int(f)] for f in frames]


# ---------------------------------------------------------------------------------------------
# Reading the JSON files.


@dataclass
class _ValueCount:
    """The number of values per person, as required or as first seen, for messages."""

    n_values: int | None
    keypoints: str  # the keypoint set asked for, for messages
    first_file: str | None = None

    def check(self, n: int, file: str, person: int) -> None:
        where = f"{file}, person {person}"
        if n % 3:
            raise InputError(
                f"{where}: `pose_keypoints_2d` has {n} values; expected 3 per keypoint "
                "(x, y, confidence), a multiple of 3."
            )
        if self.n_values is None:
            self.n_values, self.first_file = n, file
            return
        if n != self.n_values:
            if self.first_file is None:
                expected = (
                    f"{self.n_values // 3} keypoints ({self.n_values} values) of {self.keypoints}"
                )
            else:
                expected = (
                    f"{self.n_values // 3} keypoints ({self.n_values} values) as in "
                    f"{self.first_file}"
                )
            raise InputError(
                f"{where}: `pose_keypoints_2d` has {n // 3} keypoints ({n} values); expected "
                f"{expected}."
            )


@dataclass
class _Camera:
    """One camera's detections as read: every person of every frame."""

    name: str
    source: str
    frames: NDArray[np.int64]
    files: list[str]
    #: per frame, (n_people, n_keypoints, 3): x, y, confidence; NaN where not detected
    people: list[FloatArray]


def _kind(value: Any) -> str:
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, bool):
        return "a boolean"
    if value is None:
        return "null"
    return "a number"


def _read_camera(folder: Path, count: _ValueCount, notes: list[str]) -> _Camera:
    frames, files = _frame_files(folder)
    people: list[FloatArray] = []
    clipped = _Clipped()
    with progress.task(f"reading {_display(folder)}", total=len(files), unit="files") as bar:
        for name in files:
            people.append(_read_file(folder / name, count, clipped))
            bar.advance()
    if clipped.n:
        notes.append(
            f"{_display(folder)}: {clipped.n} keypoint confidence(s) above 1 (the largest "
            f"{clipped.largest:.6g}, in {clipped.where}) were set to 1; mvfactor keeps "
            "confidences in [0, 1]."
        )
    return _Camera(_view_name(folder), _display(folder), frames, files, people)


@dataclass
class _Clipped:
    n: int = 0
    largest: float = 1.0
    where: str = ""


_EXPECTED_FILE = "expected a JSON object with a list `people`"


def _read_file(path: Path, count: _ValueCount, clipped: _Clipped) -> FloatArray:
    """One frame's people as (n_people, n_keypoints, 3), NaN where not detected.

    An empty person ``{}`` (or an empty ``pose_keypoints_2d``) is a row of NaN, so that the
    rows stay the positions in ``people``.
    """
    where = _display(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{where}: cannot read the file: {exc.strerror or exc}.") from None
    try:
        document = json.loads(data)
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{where}, line {exc.lineno}, column {exc.colno}: not valid JSON ({exc.msg}); "
            f"{_EXPECTED_FILE}."
        ) from None
    except UnicodeDecodeError:
        raise InputError(f"{where}: is not UTF-8 text; {_EXPECTED_FILE}.") from None
    if not isinstance(document, dict):
        raise InputError(f"{where}: {_EXPECTED_FILE}, got {_kind(document)}.")
    entries = document.get("people")
    if not isinstance(entries, list):
        got = "no `people`" if entries is None else f"`people` as {_kind(entries)}"
        raise InputError(f"{where}: {_EXPECTED_FILE}, got {got}.")
    rows: list[list[Any] | None] = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise InputError(
                f"{where}: person {i} of `people` is {_kind(entry)}; expected an object with "
                "a list `pose_keypoints_2d`."
            )
        values = entry.get("pose_keypoints_2d")
        if values is None and not entry:
            rows.append(None)  # Pose2Sim's {}: nobody
            continue
        if not isinstance(values, list):
            got = "no `pose_keypoints_2d`" if values is None else f"{_kind(values)}"
            raise InputError(
                f"{where}: person {i} of `people` has {got}; expected a list "
                "`pose_keypoints_2d` of numbers, x, y, confidence per keypoint."
            )
        if not values:
            rows.append(None)
            continue
        count.check(len(values), where, i)
        rows.append(values)
    n_values = count.n_values or 0
    out = np.full((len(rows), n_values // 3, 3), np.nan)
    given = [i for i, row in enumerate(rows) if row is not None]
    if not given:
        return out
    try:
        table = np.array([rows[i] for i in given])
    except (TypeError, ValueError, OverflowError):
        table = np.array([], dtype=object)
    if table.dtype.kind not in "iuf":
        raise InputError(
            f"{where}: `pose_keypoints_2d` holds values that are not numbers; expected "
            "numbers, x, y, confidence per keypoint."
        )
    values3 = table.astype(np.float64).reshape(len(given), -1, 3)
    if np.isinf(values3).any():
        raise InputError(
            f"{where}: `pose_keypoints_2d` holds infinite values; expected finite numbers."
        )
    x, y, c = values3[..., 0], values3[..., 1], values3[..., 2]
    if (c < 0).any():
        raise InputError(
            f"{where}: `pose_keypoints_2d` holds a negative confidence ({c[c < 0].min():g}); "
            "expected confidences in [0, 1]."
        )
    above = c > 1
    if above.any():
        if clipped.n == 0:
            clipped.where = where
        clipped.n += int(above.sum())
        clipped.largest = max(clipped.largest, float(c[above].max()))
        c[above] = 1.0
    undetected = ((x == 0) & (y == 0) & (c == 0)) | np.isnan(x) | np.isnan(y)
    values3[undetected] = np.nan
    out[given] = values3
    return out


# ---------------------------------------------------------------------------------------------
# The keypoint set and Pose2Sim's configuration.


def _explicit_keypoints(keypoints: str | Sequence[str]) -> tuple[str, ...] | None:
    """Return the keypoint names asked for, or None for "auto"."""
    if isinstance(keypoints, str):
        if keypoints.strip().lower() == "auto":
            return None
        return keypoint_set(keypoints)
    names = tuple(keypoints)
    if not names or not all(isinstance(n, str) and n.strip() for n in names):
        raise InputError(
            "Expected `keypoints` to be 'auto', the name of a keypoint set "
            f"({', '.join(KEYPOINT_SETS)}) or a non-empty sequence of non-empty keypoint "
            f"names, got {keypoints!r}."
        )
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise InputError(f"Expected the `keypoints` names to be distinct, got {twice!r} twice.")
    return names


@dataclass(frozen=True)
class _Pose2SimConfig:
    """What a Pose2Sim project's ``Config.toml`` files say, nearest folder first."""

    pose_model: str | None = None
    pose_model_file: str | None = None
    frame_rate: float | None = None

    @classmethod
    def find(cls, folder: Path, notes: list[str]) -> _Pose2SimConfig:
        """Look in ``folder`` and up to 4 folders above it; the nearest value of a key wins.

        As in Pose2Sim, a trial's configuration overrides its participant's, which
        overrides the session's; a key absent (or commented out) is looked for higher up.
        """
        start = folder.resolve()
        pose_model: str | None = None
        pose_model_file: str | None = None
        frame_rate: float | None = None
        found_rate = False
        for directory in [start, *start.parents][: _CONFIG_LEVELS + 1]:
            file = directory / "Config.toml"
            if not file.is_file():
                continue
            try:
                with file.open("rb") as stream:
                    config = tomllib.load(stream)
            except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
                notes.append(f"{file}: cannot be read as TOML ({exc}); it was ignored.")
                continue
            pose = config.get("pose")
            if pose_model is None and isinstance(pose, dict):
                model = pose.get("pose_model")
                if isinstance(model, str):
                    pose_model, pose_model_file = model, os.fspath(file)
            project = config.get("project")
            if not found_rate and isinstance(project, dict) and "frame_rate" in project:
                found_rate = True
                rate = project["frame_rate"]
                if (
                    isinstance(rate, int | float)
                    and not isinstance(rate, bool)
                    and math.isfinite(rate)
                    and rate > 0
                ):
                    frame_rate = float(rate)
        return cls(pose_model, pose_model_file, frame_rate)


def _detected_keypoints(
    n_keypoints: int, first_file: str, config: _Pose2SimConfig, notes: list[str]
) -> tuple[str, ...]:
    """Return the keypoint set of ``n_keypoints`` keypoints (see read_openpose's Notes)."""
    if n_keypoints == 25:
        model: str | None = None
        if config.pose_model is not None:
            try:
                model = canonical_name(config.pose_model)
            except InputError:
                model = None
        if model in ("BODY_25", "BODY_25B"):
            return KEYPOINT_SETS[model]
        said = (
            f" ({config.pose_model_file} says pose_model = {config.pose_model!r})"
            if config.pose_model is not None
            else ""
        )
        notes.append(
            f"{first_file}: 25 keypoints per person, taken to be OpenPose's BODY_25{said}; "
            "pass keypoints='BODY_25B' (or keypoints='BODY_25' to silence this warning) to "
            "say which model wrote them."
        )
        return KEYPOINT_SETS["BODY_25"]
    by_count = {17: "COCO_17", 26: "HALPE_26"}
    if n_keypoints in by_count:
        return KEYPOINT_SETS[by_count[n_keypoints]]
    sizes = ", ".join(f"{name} {len(names)}" for name, names in KEYPOINT_SETS.items())
    raise InputError(
        f"{first_file}: {n_keypoints} keypoints per person, a number no known keypoint set "
        f"has ({sizes}); pass keypoints=[...] with their names, in order."
    )


# ---------------------------------------------------------------------------------------------
# Following the subject.


@dataclass
class _Track:
    """Sightings of one person in one camera, linked over time."""

    #: (frame index, rows of that frame's people): one row, or the parts of a person that
    #: the detector split in two (see _merge)
    members: list[tuple[int, tuple[int, ...]]]
    first_xy: FloatArray  # (n_keypoints, 2) the first sighting
    last_xy: FloatArray  # the last sighting
    head: FloatArray  # each keypoint's first known position
    tail: FloatArray  # each keypoint's last known position
    tail_size: float  # the extent of `tail`
    first_frame: int  # frame numbers
    last_frame: int
    score: float

    @classmethod
    def start(
        cls, t: int, rows: tuple[int, ...], frame: int, xy: FloatArray, size: float, score: float
    ) -> _Track:
        return cls([(t, rows)], xy, xy, xy.copy(), xy.copy(), size, frame, frame, score)

    def add(self, t: int, rows: tuple[int, ...], frame: int, xy: FloatArray, score: float) -> None:
        self.members.append((t, rows))
        seen = ~np.isnan(xy[:, 0])
        self.tail[seen] = xy[seen]
        self.tail_size = float(_extent(self.tail))
        unknown = np.isnan(self.head[:, 0]) & seen
        self.head[unknown] = xy[unknown]
        self.last_xy, self.last_frame = xy, frame
        self.score += score


def _extent(xy: FloatArray) -> FloatArray:
    """(..., n_keypoints, 2) -> (...): the longer side of the box around the keypoints.

    0 where no keypoint is known.
    """
    seen = ~np.isnan(xy[..., 0])
    low = np.where(seen[..., None], xy, np.inf).min(axis=-2)
    high = np.where(seen[..., None], xy, -np.inf).max(axis=-2)
    size = np.where(seen.any(axis=-1), (high - low).max(axis=-1), 0.0)
    return np.asarray(size, dtype=np.float64)


def _scores(values: FloatArray) -> FloatArray:
    """(..., n_keypoints, 3) -> (...): mean confidence of the detected keypoints times extent.

    The score of a sighting: it favours the person seen largest and most clearly.
    """
    confidence = values[..., 2]
    known = ~np.isnan(confidence)
    mean = np.where(known, confidence, 0.0).sum(axis=-1) / np.maximum(known.sum(axis=-1), 1)
    return np.asarray(mean * _extent(values[..., :2]), dtype=np.float64)


def _merge(people: FloatArray, rows: tuple[int, ...]) -> FloatArray:
    """(n_people, n_keypoints, 3) -> (n_keypoints, 3): one person from its detected parts.

    The first row is the main part; a keypoint it lacks, or has with a lower confidence,
    is taken from the next rows.
    """
    values = people[rows[0]].copy()
    for row in rows[1:]:
        part = people[row]
        take = ~np.isnan(part[:, 0]) & (np.isnan(values[:, 0]) | (part[:, 2] > values[:, 2]))
        values[take] = part[take]
    return values


def _nanmedian(values: FloatArray) -> tuple[FloatArray, NDArray[np.intp]]:
    """Median over the last axis ignoring NaN (NaN when none), and the number of values."""
    n = np.count_nonzero(~np.isnan(values), axis=-1)
    ordered = np.sort(values, axis=-1)  # NaN sort last
    low = np.maximum((n - 1) // 2, 0)[..., None]
    high = np.maximum(n // 2, 0)[..., None]
    median = (
        0.5
        * (np.take_along_axis(ordered, low, axis=-1) + np.take_along_axis(ordered, high, axis=-1))[
            ..., 0
        ]
    )
    return np.where(n > 0, median, np.nan), n


def _costs(
    candidates: FloatArray,
    candidate_sizes: FloatArray,
    references: FloatArray,
    reference_sizes: FloatArray,
    tolerance: float,
    min_common: int,
) -> FloatArray:
    """(n, K, 2), (m, K, 2) -> (n, m): median keypoint distance over its limit; inf if too far.

    The limit is ``10 px + tolerance * size``, the size being the larger of the two extents
    (``candidate_sizes`` (n,), ``reference_sizes`` (m,)); a pair sharing fewer than
    ``min_common`` detected keypoints is too far.
    """
    gaps = candidates[:, None] - references[None]
    distance = np.hypot(gaps[..., 0], gaps[..., 1])
    median, common = _nanmedian(distance)
    size = np.maximum(candidate_sizes[:, None], reference_sizes[None])
    cost = median / (_FLOOR_PX + tolerance * size)
    return np.where((common >= min_common) & (cost <= 1.0), cost, np.inf)


def _link(camera: _Camera, tolerance: float, min_common: int) -> tuple[list[_Track], list[int]]:
    """Link the camera's detections into tracks; also return the track of each first-frame row.

    The second value lists, for each row of the first frame, the index of its track (-1 for
    a row without enough detected keypoints). Pairs of a detection and a track are taken
    closest first; a detection whose closest track already has one this frame is merged
    into it when the two share at most a fifth of its keypoints (OpenPose sometimes splits
    a person, e.g. its upper and lower body, into two "people"), else it goes to its next
    closest track, or starts a new one.
    """
    tracks: list[_Track] = []
    active: list[int] = []
    first_rows = [-1] * len(camera.people[0]) if camera.people else []
    # The size and score of every sighting, computed at once for speed.
    everyone = np.concatenate(camera.people)
    ends = np.cumsum([len(people) for people in camera.people]).tolist()
    all_sizes, all_scores = _extent(everyone[..., :2]), _scores(everyone)
    all_seen = ~np.isnan(everyone[..., 0])
    all_usable = np.count_nonzero(all_seen, axis=-1) >= min_common
    for t, (frame, people) in enumerate(zip(camera.frames.tolist(), camera.people, strict=True)):
        begin, end = (ends[t - 1] if t else 0), ends[t]
        rows = np.flatnonzero(all_usable[begin:end])
        if not rows.size:
            continue
        xy = people[..., :2]
        seen, sizes, scores = all_seen[begin:end], all_sizes[begin:end], all_scores[begin:end]
        active = [i for i in active if frame - tracks[i].last_frame <= _LINK_GAP]
        groups: dict[int, list[int]] = {}  # position in `active` -> rows of this frame
        placed: set[int] = set()
        if active:
            cost = _costs(
                xy[rows],
                sizes[rows],
                np.stack([tracks[i].tail for i in active]),
                np.array([tracks[i].tail_size for i in active]),
                tolerance,
                min_common,
            )
            order = np.argsort(cost, axis=None, kind="stable")
            for flat in order[: np.count_nonzero(np.isfinite(cost))].tolist():
                k, a = divmod(flat, len(active))
                row = int(rows[k])
                if row in placed:
                    continue
                group = groups.get(a)
                if group is None:
                    groups[a] = [row]
                    placed.add(row)
                    continue
                shared = np.count_nonzero(seen[row] & seen[group].any(axis=0))
                if shared <= max(1, 0.2 * np.count_nonzero(seen[row])):
                    group.append(row)
                    placed.add(row)
        for a, group in groups.items():
            if len(group) == 1:
                xy_t, score = xy[group[0]], float(scores[group[0]])
            else:
                merged = _merge(people, tuple(group))
                xy_t, score = merged[:, :2], float(_scores(merged))
            tracks[active[a]].add(t, tuple(group), frame, xy_t, score)
        for row in rows.tolist():
            if row not in placed:
                if t == 0:
                    first_rows[row] = len(tracks)
                active.append(len(tracks))
                tracks.append(
                    _Track.start(t, (row,), frame, xy[row], float(sizes[row]), float(scores[row]))
                )
    return tracks, first_rows


def _chain_costs(
    sightings: list[FloatArray], reference: FloatArray, tolerance: float, min_common: int
) -> FloatArray:
    """Return the costs (see _costs) of joining each of ``sightings`` to ``reference``."""
    candidates = np.stack(sightings)
    return _costs(
        candidates,
        _extent(candidates),
        reference[None],
        _extent(reference)[None],
        tolerance,
        min_common,
    )[:, 0]


def _extend(subject: int, tracks: list[_Track], tolerance: float, min_common: int) -> list[int]:
    """Return the subject's track and those appended to it across longer gaps, in order."""
    chain = [subject]
    # Forward: the first track to begin after the chain ends and near where it ended.
    end, reference = tracks[subject].last_frame, tracks[subject].tail
    later = sorted(
        (i for i, track in enumerate(tracks) if track.first_frame > end),
        key=lambda i: tracks[i].first_frame,
    )
    k = 0
    while k < len(later):
        start = tracks[later[k]].first_frame
        group = []
        while k < len(later) and tracks[later[k]].first_frame == start:
            group.append(later[k])
            k += 1
        if start <= end:
            continue
        cost = _chain_costs([tracks[i].first_xy for i in group], reference, tolerance, min_common)
        best = int(np.argmin(cost))
        if np.isfinite(cost[best]):
            chain.append(group[best])
            end, reference = tracks[group[best]].last_frame, tracks[group[best]].tail
    # Backward: the last track to end before the chain begins and near where it began.
    begin, reference = tracks[subject].first_frame, tracks[subject].head
    earlier = sorted(
        (i for i, track in enumerate(tracks) if track.last_frame < begin),
        key=lambda i: -tracks[i].last_frame,
    )
    k = 0
    while k < len(earlier):
        stop = tracks[earlier[k]].last_frame
        group = []
        while k < len(earlier) and tracks[earlier[k]].last_frame == stop:
            group.append(earlier[k])
            k += 1
        if stop >= begin:
            continue
        cost = _chain_costs([tracks[i].last_xy for i in group], reference, tolerance, min_common)
        best = int(np.argmin(cost))
        if np.isfinite(cost[best]):
            chain.insert(0, group[best])
            begin, reference = tracks[group[best]].first_frame, tracks[group[best]].head
    return chain


def _follow_subject(
    camera: _Camera, names: tuple[str, ...], person: int | None, tolerance: float
) -> tuple[ViewTracks, str | None]:
    """Return the camera's tracks of its subject (see read_openpose's Notes).

    Also return, when some frame holds several people, who was followed: which person
    of the first file, in how many frames.
    """
    n_frames, n_keypoints = len(camera.frames), len(names)
    for t, people in enumerate(camera.people):
        if people.shape[1] != n_keypoints:  # only when no person was read: empty rows
            camera.people[t] = np.full((len(people), n_keypoints, 3), np.nan)
    min_common = min(_MIN_COMMON, n_keypoints)
    tracks, first_rows = _link(camera, tolerance, min_common)
    chain: list[int] = []
    if person is not None:
        first = f"{camera.source}{os.sep}{camera.files[0]}"
        if person >= len(first_rows):
            raise InputError(
                f"{first}: has {len(first_rows)} people; expected at least {person + 1} to "
                f"follow {option_text(f'person={person}', f'--person {person}')} (counted "
                "from 0)."
            )
        if first_rows[person] < 0:
            raise InputError(
                f"{first}: person {person} has fewer than {min_common} detected keypoints; "
                "expected a detected person to follow (choose another `person`, or None)."
            )
        chain = _extend(first_rows[person], tracks, tolerance, min_common)
    elif tracks:
        best = sorted(range(len(tracks)), key=lambda i: -tracks[i].score)[:_N_CANDIDATES]
        chains = [_extend(i, tracks, tolerance, min_common) for i in best]
        chain = max(chains, key=lambda c: sum(tracks[i].score for i in c))
    values = np.full((n_frames, n_keypoints, 3), np.nan)
    found: dict[int, tuple[int, ...]] = {}
    for index in chain:
        for t, rows in tracks[index].members:
            values[t] = _merge(camera.people[t], rows)
            found[t] = rows
    view = ViewTracks(
        name=camera.name,
        xy=values[..., :2],
        confidence=values[..., 2],
        frames=camera.frames,
        points=names,
        source=camera.source,
    )
    if not any(len(people) > 1 for people in camera.people):
        return view, None
    if 0 in found:
        first = f"person {found[0][0]} of {len(camera.people[0])} in its first file"
    elif found:
        first = f"not in its first file, first found in frame {int(camera.frames[min(found)])}"
    else:
        first = "nobody"
    return view, f"{camera.name}: {first}, found in {len(found)} of {n_frames} frames"


def _every_person(camera: _Camera, names: tuple[str, ...], tolerance: float) -> ViewDetections:
    """Return every detection of the camera, its split parts merged, with its 2-D track."""
    n_frames, n_keypoints = len(camera.frames), len(names)
    for t, people in enumerate(camera.people):
        if people.shape[1] != n_keypoints:  # only when no person was read: empty rows
            camera.people[t] = np.full((len(people), n_keypoints, 3), np.nan)
    tracks, _ = _link(camera, tolerance, min(_MIN_COMMON, n_keypoints))
    # Per frame: (first row, rows, track) of each detection; linked ones from their tracks.
    found: list[list[tuple[int, tuple[int, ...], int]]] = [[] for _ in range(n_frames)]
    for index, track in enumerate(tracks):
        for t, rows in track.members:
            found[t].append((rows[0], rows, index))
    for t, people in enumerate(camera.people):
        linked = {row for _, rows, _ in found[t] for row in rows}
        detected = ~np.isnan(people[..., 0]).all(axis=-1)
        for row in np.flatnonzero(detected).tolist():
            if row not in linked:  # too few keypoints to be linked: an unknown track
                found[t].append((row, (row,), -1))
        found[t].sort()
    n_slots = max((len(f) for f in found), default=0)
    values = np.full((n_frames, n_slots, n_keypoints, 3), np.nan)
    identity = np.full((n_frames, n_slots), -1, dtype=np.int64)
    for t, detections in enumerate(found):
        for slot, (_, rows, index) in enumerate(detections):
            values[t, slot] = _merge(camera.people[t], rows)
            identity[t, slot] = index
    return ViewDetections(
        name=camera.name,
        xy=values[..., :2],
        confidence=values[..., 2],
        identity=identity,
        frames=camera.frames,
        points=names,
        source=camera.source,
    )
