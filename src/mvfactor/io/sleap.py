"""SLEAP's analysis HDF5 files: one per camera.

SLEAP saves its predictions in ``.slp`` files; the *analysis* file is the export meant for
analysis (``sleap-convert --format analysis predictions.slp``, or "Export Analysis HDF5" in
the GUI, or ``sleap_io.save_analysis_h5``). It holds dense arrays for one video. Read with
h5py, as in Python, the datasets are (SLEAP writes them transposed for MATLAB, so the
shapes below are the reverse of those its MATLAB documentation lists):

===================  =====================================  ====================================
dataset              shape in Python (h5py)                 meaning
===================  =====================================  ====================================
``tracks``           (n_tracks, 2, n_nodes, n_frames)       x, y in pixels, NaN where missing
``node_names``       (n_nodes,) bytes                       the keypoints (SLEAP's nodes)
``point_scores``     (n_tracks, n_nodes, n_frames)          confidence of each point
``track_names``      (n_tracks,) bytes, may be empty        the animals (SLEAP's tracks)
``track_occupancy``  (n_frames, n_tracks)                   whether the track is in the frame
===================  =====================================  ====================================

(``instance_scores``, ``tracking_scores``, ``edge_names`` ... may be there too; they are not
needed.) sleap-io, which writes these files for SLEAP >= 1.4, stores the order of the axes
in each dataset's ``dims`` attribute (e.g. ``["track", "xy", "node", "frame"]``) and can
write another order (its "standard" preset, ``(n_frames, n_tracks, n_nodes, 2)``); when the
attribute is there it is followed. Files without it have SLEAP's order above (or, with the
file attribute ``transpose`` false, the untransposed ``(n_frames, n_nodes, 2, n_tracks)``).

- Column ``k`` of the frame axis is frame ``k`` of the video: SLEAP exports every frame from
  the first (``all_frames=True``), so frame numbers start at 0.
- One track (one animal) is read per file: ``track=`` by name or index, default the first;
  :func:`read_sleap_detections` reads every track (:class:`mvfactor.people.Detections`).
  A file without tracks (a single animal, never tracked) has one unnamed track.
- Coordinates are SLEAP's, in pixels, x right, y down. NaN is missing, and so is a frame in
  which ``track_occupancy`` says the track is absent.
- SLEAP's point scores are peaks of confidence maps, which may exceed 1 slightly (1.05 is
  seen) or, with a zero peak threshold, dip below 0: they are clipped to [0, 1].

Reading needs h5py (``pip install 'mvfactor[sleap]'``).
"""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Mapping, Sequence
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
from mvfactor.io.text import read_bytes
from mvfactor.tracks import Tracks

if TYPE_CHECKING:
    from mvfactor.people.detections import Detections

__all__ = ["read_sleap", "read_sleap_detections"]

FloatArray = NDArray[np.float64]

_EXPECTED = "a SLEAP analysis HDF5 file (sleap-convert --format analysis)"
_AXES = ("track", "xy", "node", "frame")
# The axis orders of `tracks` when the file does not name them (see the module description).
_SLEAP_ORDER = ("track", "xy", "node", "frame")
_UNTRANSPOSED_ORDER = ("frame", "node", "xy", "track")


def read_sleap(
    paths: PathLike | Sequence[PathLike],
    *,
    track: str | int | None = None,
    frame_offsets: Mapping[str, int] | None = None,
    fps: float | None = None,
) -> Tracks:
    """Read the 2-D keypoints of several cameras from SLEAP analysis files, one per camera.

    Parameters
    ----------
    paths : str or os.PathLike, or a sequence of them
        One SLEAP analysis HDF5 file (``*.analysis.h5``) per camera, in camera order (see
        the module description for the layout).
    track : str or int, optional
        The track (animal) to read from each file: its name in ``track_names`` or its index.
        Default: the first track.
    frame_offsets : mapping of view name to int, optional
        Added to that camera's frame numbers so that equal numbers mean the same instant
        (see :func:`~mvfactor.io.multiview.stack_views`).
    fps : float, optional
        The frame rate, stored in the result (the analysis file does not hold it).

    Returns
    -------
    Tracks
        ``xy`` (n_views, n_frames, n_points, 2) in pixels, NaN where not seen;
        ``confidence`` (n_views, n_frames, n_points), the point scores clipped to [0, 1]
        (NaN where not seen or not scored, e.g. for labelled instances), or None when no
        file has ``point_scores``; ``views`` the file stems without ``.analysis`` (the
        names of their folders when the stems are all the same); ``points`` the node names
        in the order of the first file; ``frames`` the frames every camera covers.

    Raises
    ------
    InputError
        If a file cannot be read or is not an analysis file (not HDF5, a missing
        ``tracks`` or ``node_names`` dataset, shapes that do not agree), if the track is
        unknown, or if the cameras' nodes differ. The message names the file and the
        dataset, e.g. ``cam1.analysis.h5: dataset `point_scores` has shape (1, 3, 9);
        expected (1, 4, 9) = (n_tracks, n_nodes, n_frames) as `tracks` says.``

    """
    if isinstance(track, bool) or not isinstance(track, str | int | np.integer | None):
        raise InputError(f"Expected `track` to be a track name or index, got {track!r}.")
    files = as_paths(paths)
    names = view_names_from_files(files, suffix=".analysis")
    views = [_read_view(path, name, track) for path, name in zip(files, names, strict=True)]
    return stack_views(views, frame_offsets, fps)


def read_sleap_detections(
    paths: PathLike | Sequence[PathLike],
    *,
    frame_offsets: Mapping[str, int] | None = None,
    fps: float | None = None,
) -> Detections:
    """Read every track of several cameras' SLEAP analysis files, one file per camera.

    Parameters
    ----------
    paths, frame_offsets, fps
        As for :func:`read_sleap`.

    Returns
    -------
    Detections
        One slot per track of a file, in the file's order, ``identity`` the track's index
        (-1 in a frame where the track has no point, or where ``track_occupancy`` says it is
        absent: its points are then NaN too). Points, frames and confidences as
        :func:`read_sleap` reads one track.

    Raises
    ------
    InputError
        As :func:`read_sleap`.
    """
    files = as_paths(paths)
    names = view_names_from_files(files, suffix=".analysis")
    views = [_read_view_detections(path, name) for path, name in zip(files, names, strict=True)]
    return stack_view_detections(views, frame_offsets, fps)


def _read_view_detections(path: Path, view_name: str) -> ViewDetections:
    """Every track of one file: each read as :func:`read_sleap` reads one."""
    name = os.fspath(path)
    first = _read_view(path, view_name, 0)  # checks the file
    h5py = importlib.import_module("h5py")  # importable: _read_view read the file with it

    with h5py.File(name, "r") as file:
        positions = file["tracks"]
        n_tracks = dict(zip(_axis_order(file, positions, name), positions.shape, strict=True))[
            "track"
        ]
        each = [first] + [_read_file(file, name, view_name, k) for k in range(1, n_tracks)]
    xy = np.stack([view.xy for view in each], axis=1)
    confidence = None
    if first.confidence is not None:
        confidence = np.stack([v.confidence for v in each if v.confidence is not None], axis=1)
    present = ~np.isnan(xy[..., 0]).all(axis=-1)
    identity = np.where(present, np.arange(n_tracks)[None, :], -1).astype(np.int64)
    return ViewDetections(
        name=view_name,
        xy=xy,
        confidence=confidence,
        identity=identity,
        frames=first.frames,
        points=first.points,
        source=name,
    )


def _read_view(path: Path, view_name: str, track: str | int | None) -> ViewTracks:
    name = os.fspath(path)
    read_bytes(path, _EXPECTED, size=0)  # a clear message for a missing file or a folder
    try:
        import h5py  # type: ignore[import-untyped]
    except ImportError:
        raise InputError(
            f"{name}: reading SLEAP files needs h5py: pip install 'mvfactor[sleap]'"
        ) from None
    if not h5py.is_hdf5(name):
        raise InputError(f"{name}: is not an HDF5 file; expected {_EXPECTED}.")
    try:
        with h5py.File(name, "r") as file:
            return _read_file(file, name, view_name, track)
    except OSError as exc:
        raise InputError(f"{name}: cannot read the HDF5 file: {exc}.") from None


def _read_file(file: Any, name: str, view_name: str, track: str | int | None) -> ViewTracks:
    if "tracks" not in file:
        hint = ""
        if "frames" in file and "instances" in file:
            hint = (
                " This is a SLEAP labels file (.slp); export its analysis file with "
                "`sleap-convert --format analysis FILE`."
            )
        raise InputError(f"{name}: has no dataset `tracks`; expected {_EXPECTED}.{hint}")
    positions = _dataset(file, "tracks", name)
    if positions.ndim != 4:
        raise InputError(
            f"{name}: dataset `tracks` has shape {positions.shape}; expected 4 dimensions, "
            "(n_tracks, 2, n_nodes, n_frames)."
        )
    order = _axis_order(file, positions, name)
    sizes = dict(zip(order, positions.shape, strict=True))
    if sizes["xy"] != 2 or sizes["track"] == 0:
        shape = ", ".join("2" if a == "xy" else f"n_{a}s" for a in order)
        what = "x, y of size 2" if sizes["xy"] != 2 else "at least one track"
        raise InputError(
            f"{name}: dataset `tracks` has shape {positions.shape}; expected ({shape}) with "
            f"{what}."
        )
    n_tracks, n_nodes, n_frames = sizes["track"], sizes["node"], sizes["frame"]
    # (frame, track, node, xy), whatever the stored order.
    xyz = np.transpose(_floats(positions, "tracks", name), [order.index(a) for a in _CANONICAL])
    if "node_names" not in file:
        raise InputError(f"{name}: has no dataset `node_names`; expected {_EXPECTED}.")
    nodes = _strings(_dataset(file, "node_names", name), "node_names", name)
    if len(nodes) != n_nodes:
        raise InputError(
            f"{name}: dataset `node_names` holds {len(nodes)} names; expected {n_nodes}, "
            f"one per node of `tracks` {positions.shape}."
        )
    track_names = [f"track_{i}" for i in range(n_tracks)]
    if "track_names" in file:
        given = _strings(_dataset(file, "track_names", name), "track_names", name)
        if given:
            if len(given) != n_tracks:
                raise InputError(
                    f"{name}: dataset `track_names` holds {len(given)} names; expected "
                    f"{n_tracks}, one per track of `tracks` {positions.shape}."
                )
            track_names = given
    k = _choose_track(name, track_names, track)
    xy = np.ascontiguousarray(xyz[:, k])  # (n_frames, n_nodes, 2)

    sub_order = tuple(a for a in order if a != "xy")
    if "track_occupancy" in file:
        occupancy_set = _dataset(file, "track_occupancy", name)
        occupancy_order = _named_order(occupancy_set, ("frame", "track"), name) or (
            ("track", "frame") if order == _UNTRANSPOSED_ORDER else ("frame", "track")
        )
        occupancy = _shaped(occupancy_set, "track_occupancy", occupancy_order, sizes, name)
        absent = ~occupancy[:, k].astype(bool)
        xy[absent] = np.nan
    seen = ~(np.isnan(xy[..., 0]) | np.isnan(xy[..., 1]))
    xy[~seen] = np.nan

    confidence = None
    if "point_scores" in file:
        scores_set = _dataset(file, "point_scores", name)
        scores_order = _named_order(scores_set, ("track", "node", "frame"), name) or sub_order
        scores = _shaped(scores_set, "point_scores", scores_order, sizes, name)[:, k]
        confidence = np.where(seen, np.clip(scores, 0.0, 1.0), np.nan)
    infinite = np.isinf(xy).any(axis=-1)
    if infinite.any():
        frame, node = (int(i) for i in np.argwhere(infinite)[0])
        raise InputError(
            f"{name}: dataset `tracks` holds an infinite coordinate (track "
            f"{track_names[k]!r}, node {nodes[node]!r}, frame {frame}); expected finite "
            "numbers or NaN."
        )
    return ViewTracks(
        name=view_name,
        xy=xy,
        confidence=confidence,
        frames=np.arange(n_frames, dtype=np.int64),
        points=tuple(nodes),
        source=name,
    )


_CANONICAL = ("frame", "track", "node", "xy")


def _dataset(file: Any, key: str, name: str) -> Any:
    item = file[key]
    if not hasattr(item, "shape"):  # an h5py.Group
        raise InputError(f"{name}: `{key}` is a group; expected a dataset ({_EXPECTED}).")
    return item


def _axis_order(file: Any, positions: Any, name: str) -> tuple[str, ...]:
    named = _named_order(positions, _AXES, name)
    if named is not None:
        return named
    transposed = file.attrs.get("transpose", True)
    return _SLEAP_ORDER if bool(np.asarray(transposed).all()) else _UNTRANSPOSED_ORDER


def _named_order(dataset: Any, axes: tuple[str, ...], name: str) -> tuple[str, ...] | None:
    """Return the axis names in the ``dims`` attribute sleap-io writes, or None."""
    if "dims" not in dataset.attrs:
        return None
    raw = dataset.attrs["dims"]
    if isinstance(raw, bytes | np.bytes_):
        raw = bytes(raw).decode("utf-8", "replace")
    try:
        dims = json.loads(raw) if isinstance(raw, str) else [_text(d) for d in raw]
    except (TypeError, ValueError):
        dims = None
    if not isinstance(dims, list) or sorted(map(str, dims)) != sorted(axes):
        raise InputError(
            f"{name}: dataset `{dataset.name.lstrip('/')}` has the attribute dims = {raw!r}; "
            f"expected the axis names {', '.join(axes)} in some order."
        )
    return tuple(str(d) for d in dims)


def _shaped(
    dataset: Any, key: str, order: tuple[str, ...], sizes: dict[str, int], name: str
) -> FloatArray:
    """Read ``dataset`` (axes ``order``) and return it as (frame, track[, node]) floats."""
    expected = tuple(sizes[a] for a in order)
    if dataset.shape != expected:
        names = ", ".join(f"n_{a}s" for a in order)
        raise InputError(
            f"{name}: dataset `{key}` has shape {dataset.shape}; expected {expected} = "
            f"({names}) as `tracks` says."
        )
    target = [a for a in ("frame", "track", "node") if a in order]
    return np.transpose(_floats(dataset, key, name), [order.index(a) for a in target])


def _floats(dataset: Any, key: str, name: str) -> FloatArray:
    try:
        return np.asarray(dataset[()], dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(
            f"{name}: dataset `{key}` holds {dataset.dtype} values; expected numbers."
        ) from None


def _strings(dataset: Any, key: str, name: str) -> list[str]:
    values = np.asarray(dataset[()])
    if values.ndim != 1:
        raise InputError(
            f"{name}: dataset `{key}` has shape {values.shape}; expected a list of names."
        )
    return [_text(v) for v in values.tolist()]


def _text(value: Any) -> str:
    if isinstance(value, bytes | np.bytes_):
        return bytes(value).decode("utf-8", "replace")
    return str(value)


def _choose_track(name: str, track_names: list[str], track: str | int | None) -> int:
    listed = ", ".join(repr(t) for t in track_names)
    if track is None:
        return 0
    if isinstance(track, str):
        if track not in track_names:
            raise InputError(f"{name}: has no track {track!r}; expected one of {listed}.")
        return track_names.index(track)
    index = int(track)
    if not 0 <= index < len(track_names):
        raise InputError(
            f"{name}: has no track number {index}; expected 0 .. {len(track_names) - 1} "
            f"(the tracks are {listed})."
        )
    return index
