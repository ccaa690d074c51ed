"""Zarr stores of tracks and 3-D points, for recordings larger than memory.

Tracks: a zarr **array** ``(n_views, n_frames, n_points, 2)`` of pixels (NaN where not
seen), or a zarr **group** holding that array as ``tracks``, optionally ``confidence``
``(n_views, n_frames, n_points)`` in [0, 1], and optionally the attributes ``views``,
``points`` (lists of labels), ``frames`` (list of integers) and ``fps``. They are read
lazily, as Dask arrays in blocks of whole frames (:func:`read_tracks_zarr`).

3-D points: :func:`write_points3d_zarr` writes a group ``points3d.zarr`` with the array
``points3d`` ``(n_frames, n_points, 3)`` float64 (NaN where not reconstructed), in
blocks of the result's frames, ``frames`` ``(n_frames,)`` int64, and the attributes
``points``, ``fps`` and ``units``. It is written block by block into a temporary folder
beside the target and renamed into place once complete, so an interrupted run leaves no
partial store.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.io.atomic import final_folder
from mvfactor.optional import require_dask

__all__ = ["is_zarr_path", "read_tracks_zarr", "write_points3d_zarr", "write_tracks_zarr"]

_INSTALL = 'pip install "mvfactor[dask]"'


def _zarr() -> Any:
    try:
        import zarr
    except ImportError:
        raise InputError(f"Zarr stores need zarr and Dask: {_INSTALL}.") from None
    return zarr


def is_zarr_path(path: str | os.PathLike[str]) -> bool:
    """Return whether ``path`` names a zarr store (its suffix is ``.zarr``)."""
    return Path(path).suffix.lower() == ".zarr"


def read_tracks_zarr(path: str | os.PathLike[str], chunk_frames: int | None = None) -> Any:
    """Read tracks from a zarr store lazily, as :class:`~mvfactor.chunked.ChunkedTracks`.

    Parameters
    ----------
    path : path
        A zarr array ``(n_views, n_frames, n_points, 2)``, or a group with ``tracks``
        (and optional ``confidence``, attributes ``views``, ``points``, ``frames``,
        ``fps``); see the module description.
    chunk_frames : int, optional
        Frames per block; default the store's own chunks along the frames.

    Returns
    -------
    ChunkedTracks
        Nothing is read but the metadata; the values are read block by block when a
        computation asks for them.

    Raises
    ------
    InputError
        Not a zarr store, the wrong shape or dtype, labels that do not fit; or zarr /
        Dask not installed.

    """
    zarr = _zarr()
    from mvfactor.chunked import as_chunked_tracks

    da = require_dask().array
    where = Path(path).absolute()  # the workers of a running scheduler have another cwd
    if not where.exists():
        raise InputError(f"{path}: not found; expected a zarr store of tracks.")
    try:
        node = zarr.open(str(where), mode="r")
    except Exception as exc:  # noqa: BLE001 - zarr raises several kinds
        raise InputError(f"{path}: not a readable zarr store ({exc}).") from None
    attrs: dict[str, Any] = {}
    confidence = None
    if isinstance(node, zarr.Group):
        attrs = dict(node.attrs)
        if "tracks" not in node:
            raise InputError(
                f"{path}: a zarr group without an array `tracks`; expected `tracks` "
                "(n_views, n_frames, n_points, 2) and optionally `confidence`."
            )
        tracks = node["tracks"]
        if "confidence" in node:
            confidence = node["confidence"]
    else:
        tracks = node
        attrs = dict(node.attrs)
    if not isinstance(tracks, zarr.Array):
        raise InputError(f"{path}: `tracks` is not a zarr array.")
    if tracks.ndim != 4 or tracks.shape[-1] != 2:
        raise InputError(
            f"{path}: expected tracks of shape (n_views, n_frames, n_points, 2), got "
            f"{tuple(tracks.shape)}."
        )
    for name, array in (("tracks", tracks), ("confidence", confidence)):
        if array is not None and not (
            np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)
        ):
            raise InputError(f"{path}: expected `{name}` to hold numbers, got {array.dtype}.")
    if confidence is not None and (
        not isinstance(confidence, zarr.Array)
        or tuple(confidence.shape) != tuple(tracks.shape[:3])
    ):
        shape = getattr(confidence, "shape", None)
        raise InputError(
            f"{path}: expected `confidence` of shape (n_views, n_frames, n_points) = "
            f"{tuple(tracks.shape[:3])}, got {shape}."
        )
    frames_per_block = chunk_frames or int(tracks.chunks[1])
    xy = da.from_zarr(tracks, chunks=(-1, frames_per_block, -1, -1))
    conf = None
    if confidence is not None:
        conf = da.from_zarr(confidence, chunks=(-1, frames_per_block, -1))
    try:
        return as_chunked_tracks(
            xy,
            conf,
            views=attrs.get("views"),
            points=attrs.get("points"),
            frames=attrs.get("frames"),
            fps=attrs.get("fps"),
            chunk_frames=frames_per_block,
        )
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def write_tracks_zarr(
    path: str | os.PathLike[str],
    shape: tuple[int, int, int],
    blocks: Any,
    *,
    chunk_frames: int = 10_000,
    views: Sequence[str] | None = None,
    points: Sequence[str] | None = None,
    fps: float | None = None,
) -> Path:
    """Write tracks to a zarr group block by block, never holding them all in memory.

    Parameters
    ----------
    path : path
        The store to create (replaced if it exists).
    shape : (n_views, n_frames, n_points)
    blocks : iterable of (t0, array (n_views, t1 - t0, n_points, 2))
        Consecutive blocks of frames, pixels, NaN where not seen; or one array.
    chunk_frames : int
        Frames per zarr chunk.
    views, points, fps : optional
        Stored as attributes.

    Returns
    -------
    Path

    """
    zarr = _zarr()
    n_views, n_frames, n_points = shape
    where = Path(path)
    if where.exists():
        shutil.rmtree(where)
    group = zarr.open_group(str(where), mode="w")
    array = group.create_array(
        "tracks",
        shape=(n_views, n_frames, n_points, 2),
        chunks=(n_views, min(chunk_frames, n_frames), n_points, 2),
        dtype="float64",
        fill_value=np.nan,
    )
    if isinstance(blocks, np.ndarray):
        blocks = [(0, blocks)]
    for t0, block in blocks:
        array[:, t0 : t0 + block.shape[1]] = block
    attrs: dict[str, Any] = {}
    if views is not None:
        attrs["views"] = list(views)
    if points is not None:
        attrs["points"] = list(points)
    if fps is not None:
        attrs["fps"] = float(fps)
    group.attrs.update(attrs)
    return where


def write_points3d_zarr(
    path: str | os.PathLike[str],
    points3d: Any,
    frames: NDArray[np.int64],
    points: Sequence[str],
    fps: float | None,
    units: str = "",
    compute: Sequence[Any] = (),
) -> list[Any]:
    """Write 3-D points to a zarr group, block by block, atomically.

    Parameters
    ----------
    path : path
        The store, e.g. ``OUT/points3d.zarr``; its folder must exist. Replaced only once
        the new store is complete.
    points3d : dask array or array (n_frames, n_points, 3)
        Computed block by block as it is written (any Dask scheduler).
    frames : (n_frames,) int array
    points : sequence of str
    fps : float or None
    units : str
        A note on the unit of the coordinates.
    compute : sequence of Dask values
        Computed in the same pass as the points (e.g. counts of the result).

    Returns
    -------
    list
        The values of ``compute``.

    """
    zarr = _zarr()
    dask = require_dask()
    da = dask.array
    target = Path(path).absolute()  # written by workers that may have another cwd
    folder = target.parent
    if not folder.is_dir():
        raise InputError(f"{path}: cannot write, the folder {str(folder)!r} does not exist.")
    array = (
        points3d
        if hasattr(points3d, "chunks") and not isinstance(points3d, np.ndarray)
        else (da.from_array(np.asarray(points3d, dtype=np.float64)))
    )
    tmp = folder / f".{target.name}.{secrets.token_hex(6)}.tmp"
    try:
        group = zarr.open_group(str(tmp), mode="w")
        block = int(max(array.chunks[0])) if array.shape[0] else 1
        store = group.create_array(
            "points3d",
            shape=tuple(int(n) for n in array.shape),
            chunks=(block, int(array.shape[1]), 3),
            dtype="float64",
            fill_value=np.nan,
        )
        group.create_array("frames", data=np.asarray(frames, dtype=np.int64))
        group.attrs.update(
            {"points": list(points), "fps": fps, "units": units, "layout": "frame, point, xyz"}
        )
        # zarr chunks and Dask blocks are aligned (one zarr chunk per block, the last
        # shorter), so the parallel writes never share a chunk.
        aligned = array.rechunk({0: block, 1: -1, 2: -1})
        stored = da.store(aligned, store, lock=False, compute=False)
        values = dask.compute(stored, *compute)
        _replace_folder(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return list(values[1:])


def _replace_folder(tmp: Path, target: Path) -> None:
    """Move the folder ``tmp`` onto ``target``, replacing an older one."""
    old = None
    if target.exists():
        old = target.with_name(f".{target.name}.{secrets.token_hex(6)}.old")
        os.replace(target, old)
    try:
        os.replace(tmp, target)
    except OSError as exc:
        if old is not None:
            with contextlib.suppress(OSError):
                os.replace(old, target)
        raise InputError(f"{target}: cannot write: {exc.strerror or exc}.") from exc
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def dask_client(address: str | None) -> Any:
    """Connect to a running ``dask.distributed`` scheduler, or start a local cluster.

    Parameters
    ----------
    address : str or None
        The scheduler's address (``tcp://host:8786``); None starts a
        :class:`distributed.LocalCluster` of one single-threaded worker process per core,
        closed on exit.

    Yields
    ------
    distributed.Client
        The default scheduler of every Dask computation inside the ``with`` block.

    """
    import logging

    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError(f"--backend dask needs dask.distributed: {_INSTALL}.") from None
    if address is not None:
        try:
            client = Client(address, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {address}: cannot connect ({exc}).") from None
        try:
            yield client
        finally:
            client.close()
        return
    cluster = LocalCluster(
        n_workers=max(1, min(os.cpu_count() or 1, 4)),
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


#: Written by :func:`reconstruct_to_zarr` into the output folder.
ZARR_RESULT_FILES = ("points3d.zarr", "cameras.json", "summary.json")


def reconstruct_to_zarr(
    inputs: Sequence[Path],
    out: Path,
    options: dict[str, Any],
    read_inputs: Any,
    read_args: tuple[Any, ...],
    scheduler: str | None,
    chunk_frames: int | None,
    echo: Any,
) -> list[Path]:
    """Run ``mvfactor reconstruct --backend dask``: tracks in blocks, points3d.zarr out.

    Parameters
    ----------
    inputs : sequence of Path
        One zarr store (:func:`read_tracks_zarr`), or any inputs ``read_inputs`` reads
        into memory (then split into blocks).
    out : Path
        The output folder: ``points3d.zarr``, ``cameras.json``, ``summary.json``.
    options : dict
        Keyword arguments of :func:`mvfactor.reconstruct`.
    read_inputs : callable
        ``read_inputs(inputs, *read_args)`` reads in-memory tracks; the last of
        ``read_args`` is the frame rate (``--fps``), applied to a zarr store too.
    scheduler : str or None
        See :func:`dask_client`.
    chunk_frames : int or None
        Frames per block.
    echo : callable
        Prints a line.

    Returns
    -------
    list of Path
        The files written. Nothing is written when the reconstruction fails; the
        points are written to a temporary store and renamed into place.

    """
    import dataclasses

    from mvfactor.chunked import as_chunked_tracks, chunked_counts
    from mvfactor.errors import MvfactorError
    from mvfactor.io.atomic import to_jsonable, write_json_atomic
    from mvfactor.io.multiview import input_label
    from mvfactor.io.results import cameras_document
    from mvfactor.pipeline import reconstruct

    fps = read_args[-1]
    label = input_label(inputs)
    if any(is_zarr_path(p) for p in inputs):
        if len(inputs) != 1:
            raise InputError(
                f"{label}: expected one zarr store of tracks, got {len(inputs)} inputs."
            )
        tracks = read_tracks_zarr(inputs[0], chunk_frames)
        if fps is not None:
            tracks = dataclasses.replace(tracks, fps=float(fps))
    else:
        memory = read_inputs(list(inputs), *read_args)
        tracks = as_chunked_tracks(
            memory.xy,
            memory.confidence,
            views=memory.views,
            points=memory.points,
            frames=memory.frames,
            fps=memory.fps,
            chunk_frames=chunk_frames,
        )
    with dask_client(scheduler):
        try:
            result = reconstruct(tracks, **options)
        except MvfactorError as exc:  # the data's fault: say which input
            raise type(exc)(f"{label}: {exc}") from None
        out.mkdir(parents=True, exist_ok=True)
        counts = chunked_counts(result)
        finite = (~_dask_isnan(result.points3d[..., 0])).sum()
        (n_reconstructed,) = write_points3d_zarr(
            out / ZARR_RESULT_FILES[0],
            result.points3d,
            result.frames,
            result.points,
            result.fps,
            result.units,
            compute=[finite],
        )
    n_frames, n_points = len(result.frames), len(result.points)
    blocks = cast(Any, result.points3d).chunks[0]
    light = dataclasses.replace(
        result, points3d=np.zeros((0, n_points, 3)), observation_status=None, withheld=None
    )
    summary = light.summary()
    summary["n_frames"] = n_frames
    summary["counts"]["points_reconstructed"] = int(n_reconstructed)
    summary["counts"]["points_left_out"] = n_frames * n_points - int(n_reconstructed)
    if counts is not None:
        summary["robust"] = {
            "sigma_px": result.robust_sigma,
            "observations_used": counts["used"],
            "observations_down_weighted": counts["down_weighted"],
            "observations_rejected": counts["rejected"],
            "observations_alone": counts["alone"],
            "points_withheld": counts["withheld"],
        }
    summary["backend"] = {
        "engine": "dask",
        "scheduler": scheduler or "local cluster",
        "frame_blocks": len(blocks),
        "frames_per_block": int(max(blocks)),
        "world": "camera 1's axes, not levelled (the dask backend has no --up auto)",
    }
    summary["inputs"] = [str(p) for p in inputs]
    summary["min_confidence"] = options.get("min_confidence", 0.0)
    paths = [out / name for name in ZARR_RESULT_FILES]
    write_json_atomic(paths[1], to_jsonable(cameras_document(result)))
    write_json_atomic(paths[2], to_jsonable(summary))
    rms = ", ".join(
        f"{view} {value:.2f}"
        for view, value in zip(result.views, result.reprojection_rms, strict=True)
    )
    echo(
        f"{result.camera_model} ({result.algorithm}, dask): {int(n_reconstructed)} of "
        f"{n_frames * n_points} points reconstructed; reprojection RMS px: {rms}."
    )
    echo(f"Wrote {', '.join(p.name for p in paths)} to {final_folder(out)}/.")
    return paths


def _dask_isnan(values: Any) -> Any:
    return require_dask().array.isnan(values)
