"""Reading back an output folder of ``mvfactor reconstruct``, for reports and figures.

A result folder (see :mod:`mvfactor.io.results`) holds ``points3d.csv``, ``cameras.json``
and ``summary.json``, ``calibration.toml`` for pinhole cameras and, after
``mvfactor evaluate``, ``evaluation.json``. :func:`read_result_folder` reads them into one
:class:`ResultFolder`: the 3-D points on the recording's frame axis, the cameras rebuilt
as objects that can project, the summary, the evaluation, and -- when they can still be
read -- the 2-D detections the result was computed from, which ``summary.json`` records
under ``input`` (paths, format, keypoints, person, individual, frame offsets, fps) and
``min_confidence``. Detections that cannot be re-read (moved, deleted) are no error: the
folder is returned without them, with a note saying why.

A result of several people (``--people all``) reads the same way: its points are labelled
``"N:keypoint"`` (``points3d.csv`` has a ``person`` column, see :mod:`mvfactor.io.points3d`)
and :attr:`ResultFolder.people` holds the person numbers. Its detections are not re-read:
which detection is which person is decided by the association, which the folder does not
hold.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.cameras import AffineCamera
from mvfactor.errors import InputError, MvfactorError
from mvfactor.io.atomic import PathLike
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.tracks import Tracks

__all__ = ["ResultFolder", "read_result_folder"]

FloatArray = NDArray[np.float64]

_EXPECTED = "expected the output folder of `mvfactor reconstruct`"


@dataclass(frozen=True, eq=False)
class ResultFolder:
    """What an output folder of ``mvfactor reconstruct`` holds, read back.

    Attributes
    ----------
    folder : Path
    summary : dict
        ``summary.json``.
    cameras_document : dict
        ``cameras.json``.
    cameras : tuple of AffineCamera, or of CalibratedCamera
        One per view, in the world frame of the points.
    views, points : tuple of str
    frames : (n_frames,) int array
        The frame numbers of the recording.
    points3d : (n_frames, n_points, 3) array
        NaN where a point was not reconstructed.
    fps : float or None
    evaluation : dict or None
        ``evaluation.json`` when ``mvfactor evaluate`` was run.
    tracks : Tracks or None
        The detections, on the same views, frames and points, with detections below the
        run's ``min_confidence`` set to not seen; None when they could not be re-read.
    notes : tuple of str
        What could not be read, and why (for the report to say).
    people : tuple of int or None
        Several people: their numbers, from 1 (the points are labelled ``"N:keypoint"``,
        person-major); None for one subject.

    """

    folder: Path
    summary: dict[str, Any]
    cameras_document: dict[str, Any]
    cameras: tuple[AffineCamera, ...] | tuple[CalibratedCamera, ...]
    views: tuple[str, ...]
    points: tuple[str, ...]
    frames: NDArray[np.int64]
    points3d: FloatArray
    fps: float | None
    evaluation: dict[str, Any] | None
    tracks: Tracks | None
    notes: tuple[str, ...]
    people: tuple[int, ...] | None = None

    @property
    def is_affine(self) -> bool:
        """True for the factorization's affine cameras."""
        return all(isinstance(c, AffineCamera) for c in self.cameras)

    def reproject(self) -> FloatArray:
        """Return the 3-D points in every camera, (n_views, n_frames, n_points, 2) pixels."""
        from mvfactor.result import project_any

        return project_any(self.cameras, self.points3d)


def _read_json(path: Path, what: str) -> dict[str, Any]:
    if not path.is_file():
        raise InputError(f"{path}: not found; {_EXPECTED} ({what}).")
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read it ({exc}); {_EXPECTED}.") from None
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{path}, line {exc.lineno}: not valid JSON ({exc.msg}); {_EXPECTED}."
        ) from None
    if not isinstance(document, dict):
        raise InputError(f"{path}: expected a JSON object, got {type(document).__name__}.")
    return document


def _labels(document: dict[str, Any], key: str, path: Path) -> tuple[str, ...]:
    value = document.get(key)
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise InputError(f"{path}: expected `{key}` to be a list of names; {_EXPECTED}.")
    return tuple(value)


def _camera(item: Any, model: str, where: str) -> AffineCamera | CalibratedCamera:
    if not isinstance(item, dict) or not isinstance(item.get("name"), str):
        raise InputError(f"{where}: expected an object with a `name`.")
    try:
        if "projection" in item:
            projection = np.asarray(item["projection"], dtype=np.float64)
            offset = np.asarray(item["offset"], dtype=np.float64)
            if projection.shape != (2, 3) or offset.shape != (2,):
                raise ValueError("`projection` must be 2 x 3 and `offset` 2 numbers")
            return AffineCamera(item["name"], model, projection[0], projection[1], offset)
        return CalibratedCamera(
            name=item["name"],
            size=tuple(item["size"]),
            matrix=np.asarray(item["matrix"], dtype=np.float64),
            distortions=np.asarray(item["distortions"], dtype=np.float64),
            rotation=np.asarray(item["rotation"], dtype=np.float64),
            translation=np.asarray(item["translation"], dtype=np.float64),
            fisheye=item.get("model") == "fisheye",
        )
    except (KeyError, TypeError, ValueError) as exc:
        detail = f"no `{exc.args[0]}`" if isinstance(exc, KeyError) else str(exc)
        raise InputError(
            f"{where}: expected an affine camera (projection, offset) or a pinhole camera "
            f"(size, matrix, distortions, rotation, translation): {detail}."
        ) from None


def _cameras(
    document: dict[str, Any], views: tuple[str, ...], path: Path
) -> tuple[AffineCamera, ...] | tuple[CalibratedCamera, ...]:
    items = document.get("cameras")
    if not isinstance(items, list) or len(items) != len(views):
        raise InputError(
            f"{path}: expected `cameras` to list one camera per view ({len(views)}); {_EXPECTED}."
        )
    model = str(document.get("camera_model", "weak-perspective"))
    cameras = [_camera(item, model, f"{path}, camera {n + 1}") for n, item in enumerate(items)]
    affine = [c for c in cameras if isinstance(c, AffineCamera)]
    pinhole = [c for c in cameras if isinstance(c, CalibratedCamera)]
    if affine and pinhole:
        raise InputError(f"{path}: expected all cameras affine or all pinhole, got both.")
    return tuple(affine) if affine else tuple(pinhole)


def _input_tracks(
    summary: dict[str, Any], views: tuple[str, ...], points: tuple[str, ...]
) -> tuple[Tracks | None, str | None]:
    """Re-read the detections recorded in the summary; (None, why) when they cannot be."""
    from mvfactor.io.load import read_tracks
    from mvfactor.io.multiview import parse_frame_offsets

    recorded = summary.get("input")
    if not isinstance(recorded, dict) or not recorded.get("paths"):
        return None, "summary.json does not record the input detections"
    try:
        with warnings.catch_warnings():  # the run already said all this
            warnings.simplefilter("ignore")
            tracks = read_tracks(
                [Path(p) for p in recorded["paths"]],
                recorded.get("format") or "auto",
                keypoints=recorded.get("keypoints"),
                person=recorded.get("person"),
                individual=recorded.get("individual"),
                frame_offsets=parse_frame_offsets(recorded.get("frame_offsets") or ()),
                fps=recorded.get("fps"),
            )
        if tracks.confidence is not None:  # without any, the run warned already
            tracks = tracks.with_min_confidence(float(summary.get("min_confidence") or 0.0))
    except (MvfactorError, OSError, TypeError, ValueError) as exc:
        return None, f"the input detections could not be re-read ({exc})"
    if tracks.views != views or tracks.points != points:
        return None, (
            "the input detections re-read now have other views or points than the result "
            "(the files changed since)"
        )
    return tracks, None


def _people(
    summary: dict[str, Any], points: tuple[str, ...], path: Path
) -> tuple[int, ...] | None:
    """Return the person numbers of a result of several people (None for one subject).

    A summary without ``people`` whose every point is labelled ``"N:keypoint"`` is taken to
    be of several people too.
    """
    from mvfactor.people.layout import split_person_point

    recorded = summary.get("people")
    if recorded is not None:
        # {"1": {"frames": ..., ...}, "2": ...}: per person number, what was found
        if not isinstance(recorded, dict) or not all(
            isinstance(p, str) and p.isdigit() and int(p) >= 1 for p in recorded
        ):
            raise InputError(
                f"{path}: expected `people` to map person numbers (from 1) to what was "
                f"found of them, got {recorded!r}."
            )
        return tuple(sorted(int(p) for p in recorded))
    try:
        split = [split_person_point(label) for label in points]
    except InputError:
        return None
    return tuple(sorted({p for p, _ in split}))


def read_result_folder(folder: PathLike, *, detections: bool = True) -> ResultFolder:
    """Read an output folder of ``mvfactor reconstruct``.

    Parameters
    ----------
    folder : path
        The folder given to ``reconstruct -o``.
    detections : bool
        Also re-read the 2-D detections the result was computed from (from the paths in
        ``summary.json``); when False, or when they cannot be read, ``tracks`` is None.

    Returns
    -------
    ResultFolder

    Raises
    ------
    InputError
        When the folder, ``summary.json``, ``cameras.json`` or ``points3d.csv`` is missing
        or malformed; the message names the file and what was expected.

    """
    from mvfactor.io.points3d import read_points3d_csv

    root = Path(folder)
    if not root.is_dir():
        raise InputError(f"{root}: not a folder; {_EXPECTED}.")
    summary_path = root / "summary.json"
    summary = _read_json(summary_path, "summary.json")
    views = _labels(summary, "views", summary_path)
    points = _labels(summary, "points", summary_path)
    cameras_path = root / "cameras.json"
    document = _read_json(cameras_path, "cameras.json")
    cameras = _cameras(document, views, cameras_path)
    points_path = root / "points3d.csv"
    if not points_path.is_file():
        raise InputError(f"{points_path}: not found; {_EXPECTED} (points3d.csv).")
    stored = read_points3d_csv(points_path)
    unknown = [name for name in stored.points if name not in points]
    if unknown:
        raise InputError(
            f"{points_path}: point {unknown[0]!r} is not among the points of summary.json; "
            "expected the files of one run."
        )
    notes: list[str] = []
    people = _people(summary, points, summary_path)
    tracks: Tracks | None = None
    why: str | None = None
    if people is not None:
        why = (
            "the detections of several people are not re-read (which detection is which "
            "person is the association's, not stored in the folder)"
        )
    elif detections:
        tracks, why = _input_tracks(summary, views, points)
    if why:
        notes.append(why)
    n_frames = summary.get("n_frames")
    if tracks is not None and np.isin(stored.frames, tracks.frames).all():
        frames = tracks.frames
    else:
        if tracks is not None:
            notes.append("the input detections cover other frames than points3d.csv")
            tracks = None
        frames = stored.frames
        first = int(frames[0])
        if isinstance(n_frames, int) and n_frames > len(frames):
            full = np.arange(first, first + n_frames)
            if np.isin(frames, full).all():  # frames with no point at all are absent
                frames = full
    points3d = np.full((len(frames), len(points), 3), np.nan)
    columns = np.array([points.index(name) for name in stored.points], dtype=np.intp)
    rows = np.searchsorted(frames, stored.frames)
    points3d[np.ix_(rows, columns)] = stored.xyz
    evaluation_path = root / "evaluation.json"
    evaluation = _read_json(evaluation_path, "") if evaluation_path.is_file() else None
    fps = summary.get("fps")
    return ResultFolder(
        folder=root,
        summary=summary,
        cameras_document=document,
        cameras=cameras,
        views=views,
        points=points,
        frames=np.asarray(frames, dtype=np.int64),
        points3d=points3d,
        fps=float(fps) if isinstance(fps, int | float) else None,
        evaluation=evaluation,
        tracks=tracks,
        notes=tuple(notes),
        people=people,
    )
