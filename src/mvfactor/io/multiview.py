"""Putting per-camera tracks together into one multi-view :class:`~mvfactor.Tracks`.

Most 2-D trackers (OpenPose, DeepLabCut, SLEAP) write one file or folder per camera.
Their readers return one :class:`ViewTracks` per camera and :func:`stack_views` joins
them: it lines the cameras up by frame number (after the offsets given for cameras that
started recording at another time), keeps the frames every camera covers, and orders the
points as the first camera names them.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError, InputWarning
from mvfactor.io.atomic import PathLike
from mvfactor.tracks import Tracks

if TYPE_CHECKING:
    from mvfactor.people.detections import Detections

__all__ = [
    "ViewDetections",
    "ViewTracks",
    "as_paths",
    "input_label",
    "keep_every_frame",
    "named_after_folders",
    "parse_frame_offsets",
    "stack_view_detections",
    "stack_views",
    "view_names_from_files",
]

FloatArray = NDArray[np.float64]


def input_label(inputs: Sequence[PathLike]) -> Path:
    """Return what messages call several inputs: their common folder (one input: itself).

    Relative and absolute paths together are compared as absolute ones; inputs with no
    common folder at all (Windows drives) are called after the first.
    """
    paths = [Path(p) for p in inputs]
    if len(paths) == 1:
        return paths[0]
    try:
        return Path(os.path.commonpath(paths))
    except ValueError:  # relative beside absolute, or different drives
        try:
            return Path(os.path.commonpath([p.absolute() for p in paths]))
        except ValueError:
            return paths[0]


# True inside keep_every_frame(): stack_views keeps every frame of every camera.
_EVERY_FRAME: ContextVar[bool] = ContextVar("mvfactor_every_frame", default=False)


@contextmanager
def keep_every_frame() -> Iterator[None]:
    """Within this block, :func:`stack_views` keeps the frames of every camera.

    The result's frames then run from the earliest to the latest frame of any camera
    (after the offsets), NaN where a camera did not record, and nothing is trimmed:
    what the synchronisation (:mod:`mvfactor.sync`) needs, as each camera's time span
    is only known once its offset is; :func:`mvfactor.sync.apply_offsets` trims after.
    Every reader goes through :func:`stack_views`, so this applies to all of them.
    """
    token = _EVERY_FRAME.set(True)
    try:
        yield
    finally:
        _EVERY_FRAME.reset(token)


# The files inside camera folders (anipose's layout) and the camera each one is.
_FOLDER_NAMES: ContextVar[dict[Path, str] | None] = ContextVar(
    "mvfactor_folder_names", default=None
)


@contextmanager
def named_after_folders(files: Sequence[Path], names: Sequence[str]) -> Iterator[None]:
    """Within this block, the cameras of these files are called ``names``.

    For one camera folder per camera, each holding that camera's file (anipose's
    ``back/``, ``mid/``, ...): the folder the user gave names the camera, not the file
    inside it (``minimal_back_proofread.analysis.h5``). :func:`view_names_from_files`,
    which every per-camera reader uses, answers with them.
    """
    token = _FOLDER_NAMES.set(
        {Path(f).absolute(): str(n) for f, n in zip(files, names, strict=True)}
    )
    try:
        yield
    finally:
        _FOLDER_NAMES.reset(token)


@dataclass(frozen=True, eq=False)
class ViewTracks:
    """One camera's 2-D tracks, as a per-camera reader returns them.

    Attributes
    ----------
    name : str
        The camera's label.
    xy : (n_frames, n_points, 2) array
        Pixels, NaN where not seen.
    confidence : (n_frames, n_points) array or None
    frames : (n_frames,) int array
        The camera's own frame numbers, increasing.
    points : tuple of str
        The point labels, one per column of ``xy``.
    source : str
        Where it was read from, for messages.
    """

    name: str
    xy: FloatArray
    confidence: FloatArray | None
    frames: NDArray[np.int64]
    points: tuple[str, ...]
    source: str


def as_paths(paths: PathLike | Sequence[PathLike]) -> list[Path]:
    """Return ``paths`` as a list of paths: one path alone, or each of a sequence."""
    if isinstance(paths, str | os.PathLike):
        return [Path(paths)]
    files = [Path(p) for p in paths]
    if not files:
        raise InputError("Expected at least one file (one per camera), got none.")
    return files


def view_names_from_files(files: Sequence[Path], suffix: str = "") -> list[str]:
    """Name each camera after its file: the stem, or the folder when the stems coincide.

    ``suffix`` is removed from the end of the stems (e.g. ``.analysis`` for SLEAP's
    ``*.analysis.h5``). Files read from camera folders (:func:`named_after_folders`) are
    named after those folders.
    """
    given = _FOLDER_NAMES.get()
    if given and all(Path(f).absolute() in given for f in files):
        return [given[Path(f).absolute()] for f in files]
    stems = [f.stem.removesuffix(suffix) if suffix else f.stem for f in files]
    stems = [stem or f.stem for stem, f in zip(stems, files, strict=True)]
    if len(set(stems)) == len(stems):
        return stems
    folders = [f.absolute().parent.name for f in files]
    if len(set(stems)) == 1 and all(folders) and len(set(folders)) == len(folders):
        return folders
    listed = ", ".join(os.fspath(f) for f in files)
    raise InputError(
        f"Cannot name the cameras after their files ({listed}): expected distinct file "
        "names, or the same name in distinct folders (the folder then names the camera)."
    )


def parse_frame_offsets(items: Sequence[str]) -> dict[str, int]:
    """Parse ``VIEW=N`` strings (the ``--frame-offset`` option) into a mapping.

    Raises
    ------
    InputError
        For an item that is not ``VIEW=N`` with an integer N, or a view given twice.
    """
    offsets: dict[str, int] = {}
    for item in items:
        view, sep, number = item.rpartition("=")
        try:
            if not sep or not view:
                raise ValueError
            offset = int(number)
        except ValueError:
            raise InputError(
                f"--frame-offset {item!r}: expected VIEW=N with an integer N, e.g. cam2=-3."
            ) from None
        if view in offsets:
            raise InputError(f"--frame-offset: view {view!r} is given twice.")
        offsets[view] = offset
    return offsets


def _same_points(views: Sequence[ViewTracks] | Sequence[ViewDetections]) -> tuple[str, ...]:
    """Return the first view's point labels, after checking every view has the same set."""
    points = views[0].points
    for view in views[1:]:
        if set(view.points) != set(points):
            missing = [p for p in points if p not in view.points]
            extra = [p for p in view.points if p not in points]
            raise InputError(
                f"{view.source}: its points differ from those of {views[0].source} "
                f"(missing {missing}, extra {extra}); expected the same keypoints in every "
                "view."
            )
    return points


def stack_views(
    views: Sequence[ViewTracks],
    frame_offsets: Mapping[str, int] | None = None,
    fps: float | None = None,
) -> Tracks:
    """Join per-camera tracks into multi-view tracks on a common frame axis.

    Parameters
    ----------
    views : sequence of ViewTracks
        One per camera, in camera order. Their point labels must be the same set.
    frame_offsets : mapping of view name to int, optional
        Added to that camera's frame numbers, so that equal numbers mean the same
        instant: give ``cam2=5`` when cam2's frame 0 was taken at the others' frame 5
        (it started recording 5 frames late).
    fps : float, optional
        The frame rate, stored in the result.

    Returns
    -------
    Tracks
        Frames are the common range of all cameras (after the offsets); a frame a
        camera lacks inside that range is NaN for it. When the cameras cover
        different ranges the result is trimmed and an :class:`InputWarning` says so
        (inside :func:`keep_every_frame`: all frames of all cameras, nothing trimmed).

    Raises
    ------
    InputError
        No views, repeated view names, an offset for an unknown view, differing point
        labels, or no frame that every camera covers.
    """
    if not views:
        raise InputError("Expected at least one view, got none.")
    names = [view.name for view in views]
    for name in names:
        if names.count(name) > 1:
            raise InputError(f"Two views are both named {name!r}; expected distinct names.")
    offsets = dict(frame_offsets or {})
    unknown = sorted(set(offsets) - set(names))
    if unknown:
        raise InputError(
            f"--frame-offset names unknown view(s) {', '.join(map(repr, unknown))}; "
            f"the views are {', '.join(map(repr, names))}."
        )
    points = _same_points(views)
    shifted = [view.frames.astype(np.int64) + offsets.get(view.name, 0) for view in views]
    empty = [view.source for view, frames in zip(views, shifted, strict=True) if frames.size == 0]
    if empty:
        raise InputError(f"{empty[0]}: has no frames; expected at least one.")
    every = _EVERY_FRAME.get()
    first = (min if every else max)(int(frames.min()) for frames in shifted)
    last = (max if every else min)(int(frames.max()) for frames in shifted)
    if first > last:
        ranges = ", ".join(
            f"{view.name} {int(f.min())}..{int(f.max())}"
            for view, f in zip(views, shifted, strict=True)
        )
        raise InputError(
            f"The views share no frame (frame ranges after offsets: {ranges}); check "
            "--frame-offset."
        )
    common = np.arange(first, last + 1)
    trimmed = [
        view.name
        for view, f in zip(views, shifted, strict=True)
        if int(f.min()) < first or int(f.max()) > last
    ]
    if trimmed and not every:
        warnings.warn(
            f"The views cover different frames; kept the {common.size} frames {first}..{last} "
            f"that all of them cover (trimmed {', '.join(trimmed)}).",
            InputWarning,
            stacklevel=2,
        )
    n_points = len(points)
    xy = np.full((len(views), common.size, n_points, 2), np.nan)
    has_confidence = any(view.confidence is not None for view in views)
    confidence = np.full(xy.shape[:3], np.nan) if has_confidence else None
    for v, (view, frames) in enumerate(zip(views, shifted, strict=True)):
        order = [view.points.index(p) for p in points]
        keep = (frames >= first) & (frames <= last)
        rows = frames[keep] - first
        xy[v, rows] = view.xy[keep][:, order]
        if confidence is not None:
            confidence[v, rows] = (
                1.0 if view.confidence is None else view.confidence[keep][:, order]
            )
    return Tracks(xy, confidence, views=tuple(names), points=points, frames=common, fps=fps)


# ---------------------------------------------------------------------------------------------
# Several people per camera (``--people all``): the same joining, with a slot axis.


@dataclass(frozen=True, eq=False)
class ViewDetections:
    """One camera's detections of every person, as a per-camera reader returns them.

    Attributes
    ----------
    name : str
        The camera's label.
    xy : (n_frames, n_slots, n_points, 2) array
        Pixels, NaN where a slot holds nobody or a keypoint is not detected.
    confidence : (n_frames, n_slots, n_points) array or None
    identity : (n_frames, n_slots) int array
        The camera's own 2-D track of each detection, -1 where unknown or empty (see
        :class:`mvfactor.people.Detections`).
    frames : (n_frames,) int array
        The camera's own frame numbers, increasing.
    points : tuple of str
        The keypoint labels, one per entry of the ``n_points`` axis.
    source : str
        Where it was read from, for messages.
    """

    name: str
    xy: FloatArray
    confidence: FloatArray | None
    identity: NDArray[np.int64]
    frames: NDArray[np.int64]
    points: tuple[str, ...]
    source: str


def stack_view_detections(
    views: Sequence[ViewDetections],
    frame_offsets: Mapping[str, int] | None = None,
    fps: float | None = None,
) -> Detections:
    """Join per-camera detections of several people into :class:`~mvfactor.people.Detections`.

    The cameras are lined up exactly as :func:`stack_views` lines them up (it does the
    joining): frame offsets, the common frame range, the trimming warning, the keypoints
    ordered as the first camera names them. The slot axis is padded with empty slots to the
    most detections any camera holds in one frame.

    Parameters
    ----------
    views : sequence of ViewDetections
        One per camera, in camera order. Their keypoint labels must be the same set.
    frame_offsets : mapping of view name to int, optional
        Added to that camera's frame numbers (see :func:`stack_views`).
    fps : float, optional
        The frame rate, stored in the result.

    Returns
    -------
    Detections
        ``xy`` (n_views, n_frames, n_slots, n_points, 2); ``identity`` -1 in empty slots and
        in frames a camera lacks inside the common range; ``confidence`` None when no camera
        has any, else NaN where not detected (1 for a detected keypoint of a camera without
        confidences, as in :func:`stack_views`).

    Raises
    ------
    InputError
        As :func:`stack_views`.
    """
    from mvfactor.people.detections import Detections

    if not views:
        raise InputError("Expected at least one view, got none.")
    points = _same_points(views)
    n_slots = max(int(view.xy.shape[1]) for view in views)
    width = max(n_slots, 1)  # stack_views needs at least one point
    n_points = len(points)
    labels = tuple(f"{s}.{k}" for s in range(width) for k in range(n_points))
    flat: list[ViewTracks] = []
    for view in views:
        order = [view.points.index(p) for p in points]
        n_frames, have = int(view.xy.shape[0]), int(view.xy.shape[1])
        xy = np.full((n_frames, width, n_points, 2), np.nan)
        xy[:, :have] = view.xy[:, :, order]
        confidence = None
        if view.confidence is not None:
            padded = np.full((n_frames, width, n_points), np.nan)
            padded[:, :have] = view.confidence[:, :, order]
            confidence = padded.reshape(n_frames, -1)
        flat.append(
            ViewTracks(
                name=view.name,
                xy=xy.reshape(n_frames, -1, 2),
                confidence=confidence,
                frames=view.frames,
                points=labels,
                source=view.source,
            )
        )
    joined = stack_views(flat, frame_offsets, fps=fps)
    n_views, n_common = joined.n_views, joined.n_frames
    xy = joined.xy.reshape(n_views, n_common, width, n_points, 2)[:, :, :n_slots]
    confidence = None
    if joined.confidence is not None:
        confidence = joined.confidence.reshape(n_views, n_common, width, n_points)[:, :, :n_slots]
        confidence = np.where(np.isnan(xy[..., 0]), np.nan, confidence)
    identity = np.full((n_views, n_common, n_slots), -1, dtype=np.int64)
    first = int(joined.frames[0])
    offsets = dict(frame_offsets or {})
    for v, view in enumerate(views):
        shifted = view.frames.astype(np.int64) + offsets.get(view.name, 0)
        keep = (shifted >= first) & (shifted < first + n_common)
        have = int(view.xy.shape[1])
        identity[v, shifted[keep] - first, :have] = view.identity[keep]
    identity[np.isnan(xy[..., 0]).all(axis=-1)] = -1
    return Detections(
        xy,
        confidence,
        identity,
        views=joined.views,
        points=points,
        frames=joined.frames,
        fps=joined.fps,
    )
