"""The pose datasets of the ``movement`` package (xarray), read and written as NetCDF.

`movement <https://movement.neuroinformatics.dev>`_ holds pose tracks in an
:class:`xarray.Dataset`:

- ``position`` with dims ``(time, space, keypoint, individual)``: coordinates in pixels,
  ``space`` labelled ``x``, ``y`` (``z`` for 3-D poses), NaN where missing;
- ``confidence`` with dims ``(time, keypoint, individual)``, NaN where there is no score;
- coordinates ``time`` (frame numbers, or seconds when the frame rate is known: frame /
  fps), ``space``, ``keypoint`` and ``individual`` (the names);
- attrs ``fps`` (when known), ``time_unit`` (``"frames"`` or ``"seconds"``),
  ``source_software``, ``ds_type`` (``"poses"``).

A multi-view dataset (``movement.io.load_multiview_dataset``, which joins per-camera
datasets with :func:`xarray.concat`) has one more dim, ``view``, in front:
``position`` ``(view, time, space, keypoint, individual)`` and ``confidence``
``(view, time, keypoint, individual)``, with the camera names as the ``view`` coordinate.
Dims are found by name, so any order is read; the plural names of movement before 0.1
(``individuals``, ``keypoints``, ``views``) are accepted too.

:func:`write_movement` writes such a multi-view dataset (one individual, ``id_0``) as a
NetCDF file that :func:`read_movement`, ``xarray.open_dataset`` and movement read back.

Several people: :func:`read_movement_detections` reads every individual (as the slots of
:class:`mvfactor.people.Detections`, identity the individual's index);
:func:`write_movement` given :class:`~mvfactor.people.Detections` writes one individual
``id_K`` per identity K (:func:`detections_to_movement`). 3-D points of several people
(labels ``"N:keypoint"``) are written with individuals ``person1``, ``person2``, ...
(:func:`points3d_to_movement` with ``people=True``), and read back by
:func:`read_movement_points3d`.
"""

from __future__ import annotations

import importlib.util
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike, atomic_write
from mvfactor.io.multiview import (
    ViewDetections,
    ViewTracks,
    stack_view_detections,
    stack_views,
    view_names_from_files,
)
from mvfactor.io.points3d import Points3D, by_person
from mvfactor.io.text import read_bytes
from mvfactor.tracks import Tracks, as_tracks

if TYPE_CHECKING:
    import xarray as xr

    from mvfactor.people.detections import Detections

__all__ = [
    "detections_to_movement",
    "points3d_to_movement",
    "read_movement",
    "read_movement_detections",
    "read_movement_points3d",
    "tracks_to_movement",
    "write_movement",
    "write_movement_points3d",
]

FloatArray = NDArray[np.float64]

_EXTRA = "pip install 'mvfactor[movement]'"
_EXPECTED = "a movement poses dataset (NetCDF) with `position` (time, space, keypoint, individual)"
# movement before 0.1 named its dims in the plural.
_DIM_ALIASES = {"individuals": "individual", "keypoints": "keypoint", "views": "view"}
_POSITION_DIMS = ("view", "time", "space", "keypoint", "individual")
_CONFIDENCE_DIMS = ("view", "time", "keypoint", "individual")
_INT32 = np.iinfo(np.int32)
# Time stamps in seconds are frame / fps; reading back, frame = time * fps must be this
# close to an integer. float64 keeps it within ~1e-12 frames for any real recording.
_FRAME_TOLERANCE = 1e-6
#: The individuals of several people's 3-D points: person1, person2, ...
_PERSON = "person"


def read_movement(
    path_or_dataset: PathLike | xr.Dataset | Sequence[PathLike | xr.Dataset],
    *,
    individual: str | None = None,
    frame_offsets: Mapping[str, int] | None = None,
) -> Tracks:
    """Read 2-D tracks from a movement poses dataset, or from one dataset per camera.

    Parameters
    ----------
    path_or_dataset : str, os.PathLike or xarray.Dataset, or a sequence of them
        A NetCDF file (read with :func:`xarray.open_dataset`) or a dataset in memory. One
        dataset with a ``view`` dim holds every camera; a sequence gives one single-view
        dataset per camera, in camera order, joined with
        :func:`~mvfactor.io.multiview.stack_views`.
    individual : str, optional
        The individual to read, by name. Default: the first.
    frame_offsets : mapping of view name to int, optional
        For a sequence of datasets: added to that camera's frame numbers so that equal
        numbers mean the same instant (see :func:`~mvfactor.io.multiview.stack_views`).

    Returns
    -------
    Tracks
        ``xy`` (n_views, n_frames, n_points, 2) in pixels, NaN where not seen;
        ``confidence`` (n_views, n_frames, n_points) clipped to [0, 1], NaN where not seen
        or not scored, or None when the dataset has no score at all; ``views`` the ``view``
        coordinate (for a sequence: each dataset's scalar ``view`` coordinate, else the file
        stems, else ``view0, view1, ...``); ``points`` the keypoints; ``frames`` the
        ``time`` coordinate in frames (seconds times ``fps``); ``fps`` the ``fps`` attr.

    Raises
    ------
    InputError
        If xarray (or, for a NetCDF4 file, h5netcdf) is missing, a file cannot be read,
        the dataset lacks ``position`` or has other dims, the poses are 3-D, the time
        stamps are not whole frames, the individual is unknown, the datasets of a sequence
        have different frame rates, or the cameras' keypoints differ.

    """
    xarray = _import_xarray("reading movement datasets")
    if isinstance(path_or_dataset, str | os.PathLike | xarray.Dataset):
        dataset, name = _load(path_or_dataset, xarray)
        views, fps = _read_dataset(dataset, name, individual, single=False)
        if frame_offsets:
            return stack_views([_sorted(view, name) for view in views], frame_offsets, fps)
        _sorted(views[0], name)  # checks that no frame is repeated
        return _join_aligned(views, fps)
    loaded, unnamed, stems = _load_each(list(path_or_dataset), xarray)
    views = []
    rates: list[tuple[str, float | None]] = []
    for k, (dataset, name) in enumerate(loaded):
        (view,), fps = _read_dataset(dataset, name, individual, single=True)
        if k in unnamed:
            view = _renamed(view, stems[k] if stems is not None else f"view{k}")
        views.append(_sorted(view, name))
        rates.append((name, fps))
    return stack_views(views, frame_offsets, _common_rate(rates))


def read_movement_detections(
    path_or_dataset: PathLike | xr.Dataset | Sequence[PathLike | xr.Dataset],
    *,
    frame_offsets: Mapping[str, int] | None = None,
) -> Detections:
    """Read every individual of a movement poses dataset, or of one dataset per camera.

    Parameters
    ----------
    path_or_dataset, frame_offsets
        As for :func:`read_movement`.

    Returns
    -------
    Detections
        One slot per individual, in the order of the ``individual`` coordinate, and
        ``identity`` its index (-1 in a frame where it has no keypoint). An individual
        means something within one camera only: the same name in two cameras need not be
        the same animal. Views, points, frames (sorted), confidences and ``fps`` as
        :func:`read_movement` reads one individual.

    Raises
    ------
    InputError
        As :func:`read_movement`; also when the datasets of a sequence have different
        frame rates.
    """
    xarray = _import_xarray("reading movement datasets")
    if isinstance(path_or_dataset, str | os.PathLike | xarray.Dataset):
        dataset, name = _load(path_or_dataset, xarray)
        each, fps = _every_individual(dataset, name, single=False)
        views = [
            _view_detections([_sorted(views[k], name) for views in each])
            for k in range(len(each[0]))
        ]
        return stack_view_detections(views, frame_offsets, fps)
    loaded, unnamed, stems = _load_each(list(path_or_dataset), xarray)
    cameras: list[ViewDetections] = []
    rates: list[tuple[str, float | None]] = []
    for k, (dataset, name) in enumerate(loaded):
        each, fps = _every_individual(dataset, name, single=True)
        singles = [_sorted(views[0], name) for views in each]
        if k in unnamed:
            singles = [_renamed(v, stems[k] if stems is not None else f"view{k}") for v in singles]
        cameras.append(_view_detections(singles))
        rates.append((name, fps))
    return stack_view_detections(cameras, frame_offsets, _common_rate(rates))


def _load_each(
    items: list[Any], xarray: Any
) -> tuple[list[tuple[Any, str]], list[int], list[str] | None]:
    """Load one dataset per camera; which have no ``view`` name, and their files' names."""
    if not items:
        raise InputError("Expected at least one dataset (one per camera), got none.")
    loaded = [_load(item, xarray) for item in items]
    unnamed = [k for k, (dataset, _) in enumerate(loaded) if "view" not in dataset.coords]
    paths = [Path(item) for item in items if isinstance(item, str | os.PathLike)]
    stems = view_names_from_files(paths) if unnamed and len(paths) == len(items) else None
    return loaded, unnamed, stems


def _common_rate(rates: list[tuple[str, float | None]]) -> float | None:
    """Return the one frame rate of the datasets that state one (None when none does)."""
    known = [(n, f) for n, f in rates if f is not None]
    if any(f != known[0][1] for _, f in known):
        listed = ", ".join(f"{n}: {f}" for n, f in known)
        raise InputError(
            f"The datasets have different frame rates ({listed}); expected one rate for "
            "every camera."
        )
    return known[0][1] if known else None


def _every_individual(
    dataset: Any, name: str, *, single: bool
) -> tuple[list[list[ViewTracks]], float | None]:
    """Every individual's views of ``dataset`` (read as :func:`read_movement` reads one)."""
    first, fps = _read_dataset(dataset, name, None, single=single)  # checks the dataset
    renames = {old: new for old, new in _DIM_ALIASES.items() if old in dataset.dims}
    position = (dataset.rename(renames) if renames else dataset)["position"]
    individuals = _labels(position, "individual") or [
        f"individual {k}" for k in range(position.sizes["individual"])
    ]
    each = [first] + [
        _read_dataset(dataset, name, who, single=single)[0] for who in individuals[1:]
    ]
    return each, fps


def _view_detections(individuals: list[ViewTracks]) -> ViewDetections:
    """One camera's views of each individual as its detections, a slot per individual."""
    first = individuals[0]
    # an individual's frames are those where it has a time stamp; line them up on all
    frames = np.unique(np.concatenate([view.frames for view in individuals]))
    n_points = len(first.points)
    xy = np.full((frames.size, len(individuals), n_points, 2), np.nan)
    confidence = None if first.confidence is None else np.full(xy.shape[:3], np.nan)
    for k, view in enumerate(individuals):
        rows = np.searchsorted(frames, view.frames)
        order = [view.points.index(p) for p in first.points]
        xy[rows, k] = view.xy[:, order]
        if confidence is not None and view.confidence is not None:
            confidence[rows, k] = view.confidence[:, order]
    present = ~np.isnan(xy[..., 0]).all(axis=-1)
    identity = np.where(present, np.arange(len(individuals))[None, :], -1).astype(np.int64)
    return ViewDetections(
        name=first.name,
        xy=xy,
        confidence=confidence,
        identity=identity,
        frames=frames,
        points=first.points,
        source=first.source,
    )


def detections_to_movement(detections: Detections) -> xr.Dataset:
    """Return the detections of several people as a multi-view movement poses dataset.

    movement's individuals are tracks, so each detection goes to the individual of its
    identity: ``id_K`` holds, in every camera and frame, the detection whose identity is K
    (NaN where there is none). :func:`read_movement_detections` reads it back with the same
    identities, the slots of a frame then ordered by identity.

    Parameters
    ----------
    detections : Detections
        Every detection with its identity (>= 0), at most one detection per identity in a
        camera's frame.

    Returns
    -------
    xarray.Dataset
        ``position`` (view, time, space, keypoint, individual), ``confidence`` (view, time,
        keypoint, individual), individuals ``id_0 .. id_K`` (K the largest identity);
        coordinates and attrs as :func:`tracks_to_movement`.

    Raises
    ------
    InputError
        When a detection has no identity (-1), or two detections of one camera's frame
        share one.
    """
    from mvfactor.people.detections import Detections

    if not isinstance(detections, Detections):
        raise InputError(f"Expected Detections, got {type(detections).__name__}.")
    present = detections.present
    identity = np.asarray(detections.identity, dtype=np.int64)
    unknown = present & (identity < 0)
    if unknown.any():
        first_view, first_frame, _ = (int(i) for i in np.argwhere(unknown)[0])
        raise InputError(
            f"{int(unknown.sum())} detection(s) have no identity (-1; the first in view "
            f"{detections.views[first_view]!r}, frame {int(detections.frames[first_frame])}); "
            "expected every "
            "detection's 2-D track, as movement's individuals are tracks."
        )
    v, t, slot = np.nonzero(present)
    who = identity[v, t, slot]
    key = (v * detections.n_frames + t) * (int(who.max(initial=0)) + 1) + who
    if np.unique(key).size != key.size:
        _, first_index, counts = np.unique(key, return_index=True, return_counts=True)
        k = int(first_index[np.argmax(counts > 1)])
        raise InputError(
            f"View {detections.views[int(v[k])]!r}, frame {int(detections.frames[int(t[k])])}: "
            f"two detections share identity {int(who[k])}; expected one detection per 2-D "
            "track and frame."
        )
    n_individuals = int(who.max(initial=-1)) + 1 or 1
    n_views, n_frames, n_points = detections.n_views, detections.n_frames, detections.n_points
    position = np.full((n_views, n_frames, 2, n_points, n_individuals), np.nan)
    position[v, t, :, :, who] = detections.xy[v, t, slot].transpose(0, 2, 1)
    confidence = np.full((n_views, n_frames, n_points, n_individuals), np.nan)
    if detections.confidence is not None:
        confidence[v, t, :, who] = detections.confidence[v, t, slot]
    xarray = _import_xarray("making movement datasets")
    time, attrs = _time_axis(detections.frames, detections.fps)
    dataset: xr.Dataset = xarray.Dataset(
        data_vars={
            "position": (_POSITION_DIMS, position),
            "confidence": (_CONFIDENCE_DIMS, confidence),
        },
        coords={
            "view": list(detections.views),
            "time": time,
            "space": ["x", "y"],
            "keypoint": list(detections.points),
            "individual": [f"id_{k}" for k in range(n_individuals)],
        },
        attrs=attrs,
    )
    return dataset


def _time_axis(
    frames: NDArray[np.int64], fps: float | None
) -> tuple[NDArray[Any], dict[str, Any]]:
    """Return movement's ``time`` coordinate and attrs: frames, or seconds given the rate."""
    attrs: dict[str, Any] = {"source_software": "mvfactor", "ds_type": "poses"}
    if fps is None:
        attrs["time_unit"] = "frames"
        return np.asarray(frames).copy(), attrs
    attrs["time_unit"] = "seconds"
    attrs["fps"] = fps
    return np.asarray(frames, dtype=np.float64) / fps, attrs


def tracks_to_movement(tracks: Tracks, *, individual: str = "id_0") -> xr.Dataset:
    """Return ``tracks`` as a multi-view movement poses dataset.

    Parameters
    ----------
    tracks : Tracks
        The tracks, ``xy`` of shape (n_views, n_frames, n_points, 2).
    individual : str
        The name of the one individual (movement's default name is ``id_0``).

    Returns
    -------
    xarray.Dataset
        ``position`` (view, time, space, keypoint, individual) float64 and ``confidence``
        (view, time, keypoint, individual) float64 (NaN everywhere when ``tracks`` has no
        confidence, as movement does); coordinates ``view`` (the views), ``time`` (the
        frame numbers, or frame / fps in seconds when ``tracks.fps`` is set), ``space``
        (``x``, ``y``), ``keypoint`` (the points), ``individual``; attrs
        ``source_software`` (``"mvfactor"``), ``ds_type`` (``"poses"``), ``time_unit`` and
        ``fps`` (when known).

    """
    xarray = _import_xarray("making movement datasets")
    tracks = as_tracks(tracks)
    position = tracks.xy.transpose(0, 1, 3, 2)[..., np.newaxis]  # view, time, space, kp, ind
    if tracks.confidence is None:
        confidence = np.full(tracks.xy.shape[:3], np.nan)
    else:
        confidence = tracks.confidence
    attrs: dict[str, Any] = {"source_software": "mvfactor", "ds_type": "poses"}
    if tracks.fps is None:
        time: NDArray[Any] = tracks.frames.copy()
        attrs["time_unit"] = "frames"
    else:
        time = tracks.frames.astype(np.float64) / tracks.fps
        attrs["time_unit"] = "seconds"
        attrs["fps"] = tracks.fps
    dataset: xr.Dataset = xarray.Dataset(
        data_vars={
            "position": (_POSITION_DIMS, position),
            "confidence": (_CONFIDENCE_DIMS, confidence[..., np.newaxis]),
        },
        coords={
            "view": list(tracks.views),
            "time": time,
            "space": ["x", "y"],
            "keypoint": list(tracks.points),
            "individual": [individual],
        },
        attrs=attrs,
    )
    return dataset


def write_movement(path: PathLike, tracks: Tracks | Detections) -> None:
    """Write ``tracks`` as a multi-view movement poses dataset in a NetCDF file.

    The dataset is :func:`tracks_to_movement`'s. :func:`read_movement` reads it back
    exactly: the same coordinates, confidence, labels, frame numbers and frame rate (a
    confidence that is NaN everywhere reads back as None). Given the
    :class:`~mvfactor.people.Detections` of several people, the dataset is
    :func:`detections_to_movement`'s (an individual per identity), which
    :func:`read_movement_detections` reads back.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write (``.nc`` by convention); its folder must exist. An existing file
        is replaced atomically.
    tracks : Tracks or Detections
        The tracks, ``xy`` of shape (n_views, n_frames, n_points, 2), or the detections,
        ``xy`` (n_views, n_frames, n_slots, n_points, 2), each with its identity.

    Raises
    ------
    InputError
        If xarray is missing, the file cannot be written, two frames share a number, a
        frame number does not fit in 32 bits, or a label holds a NUL character; for
        detections, as :func:`detections_to_movement`.

    Notes
    -----
    The file is NetCDF3 (64-bit offset), written by scipy's NetCDF module through xarray.
    NetCDF4 (HDF5, through h5netcdf or netCDF4) would hold the same data, but NetCDF3 was
    chosen because scipy is already a dependency of mvfactor (no extra package to write),
    because its bytes depend only on the data (HDF5 files carry time stamps and allocation
    details; mvfactor's writers give identical bytes for identical input), and because
    every NetCDF reader, xarray's with any engine and so movement, opens it. Its limits do
    not bite here: float64 and text are kept exactly, and 32-bit integers hold any frame
    number of a real recording (checked).

    """
    from mvfactor.people.detections import Detections

    if not isinstance(tracks, Detections):
        tracks = as_tracks(tracks)
    frames = tracks.frames
    if frames.size and (frames.min() < _INT32.min or frames.max() > _INT32.max):
        raise InputError(
            f"{path}: frame numbers {int(frames.min())}..{int(frames.max())} do not fit in "
            "32 bits; expected numbers a NetCDF3 file can hold."
        )
    unique, counts = np.unique(frames, return_counts=True)
    if (counts > 1).any():
        raise InputError(
            f"Expected `frames` to be distinct frame numbers, got frame "
            f"{int(unique[np.argmax(counts > 1)])} {int(counts.max())} times."
        )
    for label in (*tracks.views, *tracks.points):
        if "\x00" in label:
            raise InputError(
                f"Expected labels without NUL characters (NetCDF text would drop them), "
                f"got {label!r}."
            )
    if isinstance(tracks, Detections):
        dataset = detections_to_movement(tracks)
    else:
        dataset = tracks_to_movement(tracks)
    data = dataset.to_netcdf(path=None, engine="scipy", format="NETCDF3_64BIT")
    with atomic_write(path, "wb") as file:
        file.write(bytes(data))


def points3d_to_movement(
    points: Points3D,
    *,
    individual: str = "id_0",
    people: bool = False,
    sigma: NDArray[np.float64] | None = None,
) -> xr.Dataset:
    """Return 3-D points as a movement poses dataset (``space`` x, y, z).

    Parameters
    ----------
    points : Points3D
        ``xyz`` (n_frames, n_points, 3), NaN where not reconstructed.
    individual : str
        The name of the one individual.
    people : bool
        The points are several people's, labelled ``"N:keypoint"``: one individual
        ``personN`` per person (``individual`` is then not used), ``keypoint`` the keypoint
        names.

    Returns
    -------
    xarray.Dataset
        ``position`` (time, space, keypoint, individual) and ``confidence`` (time,
        keypoint, individual; 1 where reconstructed, NaN elsewhere); ``time`` in seconds
        when ``points.fps`` is known, else frame numbers; attrs as
        :func:`tracks_to_movement`, plus ``units`` when known.
    """
    xarray = _import_xarray("making movement datasets")
    keypoints = list(points.points)
    individuals = [individual]
    xyz = np.asarray(points.xyz, dtype=np.float64)[:, np.newaxis]  # time, individual, kp, 3
    if people:
        split = by_person(points.xyz, points.points)
        xyz, keypoints = split.xyz, list(split.keypoints)
        individuals = [f"{_PERSON}{p}" for p in split.people]
    position = xyz.transpose(0, 3, 2, 1)
    reconstructed = np.isfinite(xyz).all(axis=-1)
    confidence = np.where(reconstructed, 1.0, np.nan).transpose(0, 2, 1)
    extra: dict[str, Any] = {}
    if sigma is not None:  # carried through the people's split as a coordinate would be
        spread = np.repeat(np.asarray(sigma, dtype=np.float64)[..., None], 3, axis=-1)
        spread = by_person(spread, points.points).xyz if people else spread[:, np.newaxis]
        extra["position_sigma"] = xarray.DataArray(
            spread[..., 0].transpose(0, 2, 1),
            dims=("time", "keypoint", "individual"),
            attrs={
                "long_name": "standard deviation of the position (RMS length of its error)",
                "units": points.units or "",
            },
        )
    attrs: dict[str, Any] = {"source_software": "mvfactor", "ds_type": "poses"}
    if points.fps is None:
        time: NDArray[Any] = np.asarray(points.frames).copy()
        attrs["time_unit"] = "frames"
    else:
        time = np.asarray(points.frames, dtype=np.float64) / points.fps
        attrs["time_unit"] = "seconds"
        attrs["fps"] = points.fps
    if points.units is not None:
        attrs["units"] = points.units
    dataset: xr.Dataset = xarray.Dataset(
        data_vars={
            "position": (("time", "space", "keypoint", "individual"), position),
            "confidence": (("time", "keypoint", "individual"), confidence),
            **extra,
        },
        coords={
            "time": time,
            "space": ["x", "y", "z"],
            "keypoint": keypoints,
            "individual": individuals,
        },
        attrs=attrs,
    )
    return dataset


def write_movement_points3d(
    path: PathLike,
    points: Points3D,
    *,
    people: bool = False,
    sigma: NDArray[np.float64] | None = None,
) -> None:
    """Write 3-D points as a movement poses dataset, NetCDF3 as :func:`write_movement`.

    With ``people``, several people's points (labels ``"N:keypoint"``) on movement's
    ``individual`` dimension, ``person1``, ``person2``, ... (see :func:`points3d_to_movement`).
    ``sigma`` (n_frames, n_points), each point's standard deviation in the points' units,
    is written as the variable ``position_sigma`` (time, keypoint, individual).
    """
    data = points3d_to_movement(points, people=people, sigma=sigma).to_netcdf(
        path=None, engine="scipy", format="NETCDF3_64BIT"
    )
    with atomic_write(path, "wb") as file:
        file.write(bytes(data))


def read_movement_points3d(path_or_dataset: PathLike | xr.Dataset) -> Points3D:
    """Read the 3-D points of a movement poses dataset (``space`` x, y, z).

    Parameters
    ----------
    path_or_dataset : str, os.PathLike or xarray.Dataset
        A NetCDF file, e.g. as :func:`write_movement_points3d` writes it, or a dataset.

    Returns
    -------
    Points3D
        ``xyz`` (n_frames, n_points, 3). One individual: the points are its keypoints.
        Several, all named ``personN`` (as :func:`write_movement_points3d` names them with
        ``people``): the points are labelled ``"N:keypoint"``, person-major. Several
        otherwise: labelled ``"individual:keypoint"``. ``frames`` from ``time`` (seconds
        times ``fps``), ``fps`` and ``units`` from the attrs when there.

    Raises
    ------
    InputError
        If xarray is missing, the file cannot be read, or ``position`` is not
        (time, space, keypoint, individual) with ``space`` x, y, z.
    """
    from mvfactor.people.layout import person_point

    xarray = _import_xarray("reading movement datasets")
    dataset, name = _load(path_or_dataset, xarray)
    renames = {old: new for old, new in _DIM_ALIASES.items() if old in dataset.dims}
    if renames:
        dataset = dataset.rename(renames)
    position = dataset.get("position")
    dims = ("time", "space", "keypoint", "individual")
    if position is None or set(position.dims) != set(dims):
        got = "no `position`" if position is None else f"`position` with dims {position.dims}"
        raise InputError(f"{name}: has {got}; expected 3-D poses with dims {dims}.")
    space = _labels(position, "space") or []
    if set(space) != {"x", "y", "z"}:
        raise InputError(f"{name}: the `space` coordinate is {space}; expected x, y, z.")
    fps = _fps(dataset, name)
    frames = _frames(dataset, position, fps, name)
    values = np.array(position.transpose("time", "individual", "keypoint", "space").values)
    values = values[..., [space.index(c) for c in ("x", "y", "z")]]
    keypoints = _labels(position, "keypoint") or list(_default_points(values.shape[2]))
    individuals = _labels(position, "individual") or ["id_0"]
    if len(individuals) == 1:
        labels = list(keypoints)
    else:
        numbers = [i.removeprefix(_PERSON) for i in individuals]
        pairs = zip(individuals, numbers, strict=True)
        named = all(i.startswith(_PERSON) and n.isdigit() for i, n in pairs)
        labels = [
            person_point(int(n), k) if named else f"{i}:{k}"
            for i, n in zip(individuals, numbers, strict=True)
            for k in keypoints
        ]
    units = dataset.attrs.get("units")
    return Points3D(
        xyz=values.reshape(values.shape[0], -1, 3),
        frames=frames,
        points=tuple(labels),
        fps=fps,
        units=str(units) if units else None,
    )


# ---------------------------------------------------------------------------------------------


def _import_xarray(doing: str) -> Any:
    try:
        import xarray
    except ImportError:
        raise InputError(f"{doing.capitalize()} needs xarray: {_EXTRA}") from None
    return xarray


def _load(item: Any, xarray: Any) -> tuple[Any, str]:
    """Return the dataset ``item`` is or names (read into memory), and a name for messages."""
    if isinstance(item, xarray.Dataset):
        source = item.attrs.get("source_file")
        return item, f"the dataset{f' from {source}' if source else ''}"
    if not isinstance(item, str | os.PathLike):
        raise InputError(
            f"Expected a path or an xarray.Dataset, got {type(item).__name__} ({item!r})."
        )
    name = os.fspath(item)
    head = read_bytes(item, _EXPECTED, size=8)
    if head.startswith(b"\x89HDF") and not any(
        importlib.util.find_spec(engine) for engine in ("h5netcdf", "netCDF4")
    ):
        raise InputError(f"{name}: reading NetCDF4 (HDF5) files needs h5netcdf: {_EXTRA}")
    try:
        with xarray.open_dataset(name) as opened:
            return opened.load(), name
    except (ValueError, OSError, TypeError, KeyError, RuntimeError) as exc:
        message = str(exc).strip()
        if "did not find a match" in message:  # xarray: no engine recognises the file
            raise InputError(f"{name}: is not a NetCDF file; expected {_EXPECTED}.") from None
        reason = message.splitlines()[0] if message else type(exc).__name__
        raise InputError(
            f"{name}: cannot read it as NetCDF ({reason}); expected {_EXPECTED}."
        ) from None


def _renamed(view: ViewTracks, name: str) -> ViewTracks:
    return ViewTracks(
        name=name,
        xy=view.xy,
        confidence=view.confidence,
        frames=view.frames,
        points=view.points,
        source=view.source,
    )


def _join_aligned(views: list[ViewTracks], fps: float | None) -> Tracks:
    """Stack the views of one dataset, which share its time axis, as they are."""
    xy = np.stack([v.xy for v in views])
    confidence = None
    if views[0].confidence is not None:  # one dataset: every view has it, or none
        confidence = np.stack([v.confidence for v in views if v.confidence is not None])
    return Tracks(
        xy=xy,
        confidence=confidence,
        views=tuple(v.name for v in views),
        points=views[0].points,
        frames=views[0].frames,
        fps=fps,
    )


def _read_dataset(
    dataset: Any, name: str, individual: str | None, *, single: bool
) -> tuple[list[ViewTracks], float | None]:
    """Read every view of ``dataset`` (exactly one when ``single``) and its frame rate."""
    renames = {old: new for old, new in _DIM_ALIASES.items() if old in dataset.dims}
    if renames:
        dataset = dataset.rename(renames)
    if "position" not in dataset.data_vars:
        raise InputError(f"{name}: has no data variable `position`; expected {_EXPECTED}.")
    position = dataset["position"]
    dims = set(position.dims)
    required = {"time", "space", "keypoint", "individual"}
    allowed = required | {"view"}
    if not required <= dims or not dims <= allowed:
        kind = dataset.attrs.get("ds_type")
        hint = " (a bounding-box dataset, not poses)" if kind == "bboxes" else ""
        raise InputError(
            f"{name}: `position` has dims {position.dims}{hint}; expected (time, space, "
            "keypoint, individual), with a `view` dim in front for several cameras."
        )
    if single and "view" in dims:
        raise InputError(
            f"{name}: has a `view` dim ({position.sizes['view']} views); expected one "
            "dataset per camera without one, or pass this dataset alone."
        )
    fps = _fps(dataset, name)
    space = _labels(position, "space")
    if space is None:
        space = ["x", "y"] if position.sizes["space"] == 2 else []
    if "z" in space or set(space) != {"x", "y"}:
        raise InputError(
            f"{name}: the `space` coordinate is {space}; expected the 2-D image coordinates "
            "x, y (3-D poses are not keypoints seen by a camera)."
        )
    individuals = _labels(position, "individual") or [
        f"individual {k}" for k in range(position.sizes["individual"])
    ]
    if not individuals:
        raise InputError(f"{name}: has no individual; expected at least one.")
    if individual is None:
        chosen = 0
    elif individual in individuals:
        chosen = individuals.index(individual)
    else:
        listed = ", ".join(repr(i) for i in individuals)
        raise InputError(f"{name}: has no individual {individual!r}; expected one of {listed}.")
    frames = _frames(dataset, position, fps, name)
    order = ("view", "time", "keypoint", "space")
    xy_all = _array(position.isel(individual=chosen), order, name, "position")
    space_index = [space.index("x"), space.index("y")]
    xy_all = np.ascontiguousarray(xy_all[..., space_index])
    confidence_all = None
    if "confidence" in dataset.data_vars:
        confidence = dataset["confidence"]
        expected = set(position.dims) - {"space"}
        if set(confidence.dims) != expected:
            raise InputError(
                f"{name}: `confidence` has dims {confidence.dims}; expected those of "
                f"`position` without `space`: {tuple(d for d in position.dims if d != 'space')}."
            )
        values = _array(confidence.isel(individual=chosen), order[:3], name, "confidence")
        if not np.isnan(values).all():
            confidence_all = values
    infinite = np.isinf(xy_all).any(axis=-1)
    if infinite.any():
        raise InputError(f"{name}: `position` holds infinite values; expected numbers or NaN.")
    seen = ~np.isnan(xy_all).any(axis=-1)
    xy_all[~seen] = np.nan
    if confidence_all is not None:
        confidence_all = np.where(seen, np.clip(confidence_all, 0.0, 1.0), np.nan)
    keypoints = _labels(position, "keypoint")
    points = tuple(keypoints) if keypoints is not None else _default_points(xy_all.shape[2])
    view_names = _labels(dataset, "view") if "view" in dims else None
    if view_names is None:
        scalar = dataset.coords.get("view")
        if "view" in dims:
            view_names = [f"view{k}" for k in range(xy_all.shape[0])]
        else:
            view_names = [str(scalar.item()) if scalar is not None else "view0"]
    views = [
        ViewTracks(
            name=view_names[k],
            xy=xy_all[k],
            confidence=None if confidence_all is None else confidence_all[k],
            frames=frames,
            points=points,
            source=name,
        )
        for k in range(xy_all.shape[0])
    ]
    if single:
        views = [_sorted(views[0], name)]
    return views, fps


def _default_points(n_points: int) -> tuple[str, ...]:
    width = len(str(max(n_points - 1, 0)))
    return tuple(f"point{i:0{width}d}" for i in range(n_points))


def _array(variable: Any, order: tuple[str, ...], name: str, key: str) -> FloatArray:
    """``variable`` as float64 with its dims in ``order`` (a missing ``view`` dim added)."""
    if "view" not in variable.dims:
        variable = variable.expand_dims("view")
    try:
        return np.array(variable.transpose(*order).values, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(
            f"{name}: `{key}` holds {variable.dtype} values; expected numbers."
        ) from None


def _labels(obj: Any, dim: str) -> list[str] | None:
    if dim not in obj.coords:
        return None
    values = np.asarray(obj.coords[dim].values)
    return [v.decode("utf-8") if isinstance(v, bytes) else str(v) for v in values.ravel()]


def _fps(dataset: Any, name: str) -> float | None:
    raw = dataset.attrs.get("fps")
    if raw is None:
        return None
    try:
        fps = float(raw)
    except (TypeError, ValueError):
        fps = math.nan
    if math.isnan(fps) and not isinstance(raw, str):
        return None  # movement leaves NaN or None when the rate is unknown
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"{name}: the attr `fps` is {raw!r}; expected a positive number.")
    return fps


def _frames(dataset: Any, position: Any, fps: float | None, name: str) -> NDArray[np.int64]:
    """Frame numbers from the ``time`` coordinate: frames, or seconds times ``fps``."""
    n_frames = position.sizes["time"]
    if "time" not in dataset.coords:
        return np.arange(n_frames, dtype=np.int64)
    time = np.asarray(dataset.coords["time"].values)
    if np.issubdtype(time.dtype, np.integer):
        return time.astype(np.int64)
    if not np.issubdtype(time.dtype, np.floating):
        raise InputError(
            f"{name}: the `time` coordinate holds {time.dtype} values; expected frame "
            "numbers or seconds."
        )
    unit = str(dataset.attrs.get("time_unit", "seconds" if fps is not None else "frames"))
    if unit == "seconds":
        if fps is None:
            raise InputError(
                f"{name}: the `time` coordinate is in seconds but the attr `fps` is missing; "
                "expected the frame rate to turn times into frame numbers."
            )
        time = time * fps
    elif unit != "frames":
        raise InputError(
            f"{name}: the attr `time_unit` is {unit!r}; expected 'frames' or 'seconds'."
        )
    frames = np.round(time)
    off = ~np.isfinite(time) | (np.abs(time - frames) > _FRAME_TOLERANCE)
    if off.any():
        k = int(np.argmax(off))
        raise InputError(
            f"{name}: time {float(dataset.coords['time'].values[k])!r} (index {k}) is not a whole "
            f"frame ({unit}{f', fps {fps}' if unit == 'seconds' else ''}); expected one time "
            "stamp per frame."
        )
    return frames.astype(np.int64)


def _sorted(view: ViewTracks, name: str) -> ViewTracks:
    """``view`` with increasing frames, as :func:`stack_views` needs; a repeat is an error."""
    order = np.argsort(view.frames, kind="stable")
    frames = view.frames[order]
    repeated = np.flatnonzero(np.diff(frames) == 0)
    if repeated.size:
        raise InputError(
            f"{name}: frame {int(frames[repeated[0]])} appears twice in `time`; expected "
            "each frame once."
        )
    return ViewTracks(
        name=view.name,
        xy=view.xy[order],
        confidence=None if view.confidence is None else view.confidence[order],
        frames=frames,
        points=view.points,
        source=view.source,
    )
