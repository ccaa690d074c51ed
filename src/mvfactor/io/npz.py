"""Tracks as a NumPy ``.npz`` archive: the arrays of :class:`~mvfactor.tracks.Tracks` by name.

The archive holds

=============  =====================================  =============================
key            shape, dtype                           meaning
=============  =====================================  =============================
``tracks``     (n_views, n_frames, n_points, 2) float  pixels, NaN where not seen
``confidence`` (n_views, n_frames, n_points) float     in [0, 1], NaN where not seen
``views``      (n_views,) str                          camera labels
``points``     (n_points,) str                         point labels
``frames``     (n_frames,) int                         frame numbers
``fps``        () float                                frame rate in Hz
=============  =====================================  =============================

Only ``tracks`` is required; other keys are ignored. Pickled (object) arrays are refused,
so that loading a file cannot run code. Write one from Python with
``numpy.savez("tracks.npz", tracks=xy)`` or with :func:`write_npz`.
"""

from __future__ import annotations

import os
import zipfile
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike, save_npz_atomic
from mvfactor.io.text import file_error, read_bytes
from mvfactor.tracks import Tracks, as_tracks

__all__ = ["read_npz", "write_npz"]

_EXPECTED = "a NumPy .npz archive with an array `tracks` of shape (n_views, n_frames, n_points, 2)"
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")
_NPY_MAGIC = b"\x93NUMPY"


def read_npz(path: PathLike) -> Tracks:
    """Read 2-D tracks from a NumPy ``.npz`` archive (see the module description for keys).

    Parameters
    ----------
    path : str or os.PathLike
        The archive, holding at least ``tracks`` of shape (n_views, n_frames, n_points, 2).

    Returns
    -------
    Tracks
        ``xy`` (n_views, n_frames, n_points, 2) in pixels with NaN where not seen, and the
        confidence, labels, frame numbers and frame rate when the archive has them (else
        None or the defaults of :class:`~mvfactor.tracks.Tracks`). An ``fps`` of NaN
        means unknown (None).

    Raises
    ------
    InputError
        If the file cannot be read, is not an ``.npz`` archive, lacks ``tracks``, or an
        array has the wrong type or shape. The message names the file and the key, e.g.
        ``tracks.npz: missing array `tracks`; expected (n_views, n_frames, n_points, 2)
        pixel coordinates.``

    """
    name = os.fspath(path)
    with open_npz(
        path, _EXPECTED, "tracks", "(n_views, n_frames, n_points, 2) pixel coordinates"
    ) as archive:
        keys = set(archive.files)
        xy = array_numbers(name, "tracks", archive_array(name, archive, "tracks"))
        if xy.ndim != 4 or xy.shape[-1] != 2:
            raise InputError(
                f"{name}: expected array `tracks` to have shape "
                f"(n_views, n_frames, n_points, 2), got {xy.shape}."
            )
        n_views, n_frames, n_points, _ = xy.shape
        confidence = None
        if "confidence" in keys:
            confidence = array_numbers(
                name, "confidence", archive_array(name, archive, "confidence")
            )
        views: tuple[str, ...] = ()
        if "views" in keys:
            views = array_labels(
                name, "views", archive_array(name, archive, "views"), n_views, "view"
            )
        points: tuple[str, ...] = ()
        if "points" in keys:
            points = array_labels(
                name, "points", archive_array(name, archive, "points"), n_points, "point"
            )
        frames = np.zeros(0, dtype=np.int64)
        if "frames" in keys:
            frames = array_frames(name, archive_array(name, archive, "frames"), n_frames)
        fps = None
        if "fps" in keys:
            fps = array_fps(name, archive_array(name, archive, "fps"))
    try:
        return Tracks(
            xy=xy, confidence=confidence, views=views, points=points, frames=frames, fps=fps
        )
    except InputError as exc:
        raise file_error(name, exc) from None


def write_npz(path: PathLike, tracks: Tracks) -> None:
    """Write 2-D tracks to a NumPy ``.npz`` archive that :func:`read_npz` reads back exactly.

    The keys are ``tracks``, ``views``, ``points`` (unicode arrays), ``frames`` (int64), and
    ``confidence`` and ``fps`` when the tracks have them. The archive is compressed, written
    atomically, and the same tracks give identical bytes. The name is used as given (no
    ``.npz`` is appended).

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist. An existing file is replaced.
    tracks : Tracks
        The tracks, ``xy`` of shape (n_views, n_frames, n_points, 2).

    Raises
    ------
    InputError
        If the file cannot be written.

    """
    tracks = as_tracks(tracks)
    arrays: dict[str, NDArray[Any]] = {"tracks": tracks.xy}
    if tracks.confidence is not None:
        arrays["confidence"] = tracks.confidence
    arrays["views"] = np.asarray(tracks.views, dtype=np.str_)
    arrays["points"] = np.asarray(tracks.points, dtype=np.str_)
    arrays["frames"] = np.asarray(tracks.frames, dtype=np.int64)
    if tracks.fps is not None:
        arrays["fps"] = np.asarray(tracks.fps, dtype=np.float64)
    save_npz_atomic(path, **arrays)


def open_npz(path: PathLike, expected: str, required: str, meaning: str) -> np.lib.npyio.NpzFile:
    """Open an .npz archive that must hold the array ``required``, or explain what is wrong.

    Parameters
    ----------
    path : path
    expected : str
        What the file should be, for messages ("a NumPy .npz archive with ...").
    required : str
        The key it must hold.
    meaning : str
        What that array holds, for the message when it is missing.

    Returns
    -------
    numpy.lib.npyio.NpzFile
        Open; use it as a context manager.
    """
    name = os.fspath(path)
    head = read_bytes(path, expected, size=len(_NPY_MAGIC))
    if head.startswith(_NPY_MAGIC):
        raise InputError(
            f"{name}: is a single .npy array, not an .npz archive; expected {expected} "
            f"(save it with numpy.savez(file, {required}=array))."
        )
    if not head.startswith(_ZIP_MAGIC):
        raise InputError(f"{name}: is not an .npz archive; expected {expected}.")
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(
            f"{name}: cannot read the archive ({exc}); expected {expected}."
        ) from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise InputError(f"{name}: is not an .npz archive; expected {expected}.")
    if required not in archive.files:
        found = ", ".join(f"`{k}`" for k in sorted(archive.files)) or "none"
        archive.close()
        raise InputError(
            f"{name}: missing array `{required}`; expected {meaning} (arrays found: {found})."
        )
    return archive


def archive_array(name: str, archive: np.lib.npyio.NpzFile, key: str) -> NDArray[Any]:
    """Return the array ``key`` of an open archive (:func:`open_npz`), refusing pickled data.

    ``name`` is the file's name, for the message.

    Raises
    ------
    InputError
        If the array holds Python objects (pickled: not loaded, so that reading a file
        cannot run code) or cannot be read.

    """
    try:
        return np.asarray(archive[key])
    except ValueError as exc:
        if "pickle" in str(exc):
            raise InputError(
                f"{name}: array `{key}` holds Python objects (pickled data), which are not "
                "loaded for safety; save it as numbers or strings."
            ) from None
        raise InputError(f"{name}: cannot read array `{key}`: {exc}.") from None
    except (OSError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(f"{name}: cannot read array `{key}`: {exc}.") from None


def array_numbers(name: str, key: str, array: NDArray[Any]) -> NDArray[np.float64]:
    """Return an archive's array ``key`` as float64; refuse one that does not hold real numbers."""
    if array.dtype.kind not in "fiu":
        raise InputError(
            f"{name}: expected array `{key}` to hold real numbers, got dtype {array.dtype}."
        )
    return array.astype(np.float64)


def array_labels(
    name: str, key: str, array: NDArray[Any], count: int, what: str
) -> tuple[str, ...]:
    """Return an archive's array ``key`` as ``count`` text labels (one per ``what``).

    Unicode, UTF-8 bytes and integers are taken (integers as their decimal text).

    Raises
    ------
    InputError
        If the array is not one-dimensional of length ``count``, holds bytes that are not
        UTF-8, or holds anything else (floats, objects).

    """
    if array.ndim != 1 or len(array) != count:
        raise InputError(
            f"{name}: expected array `{key}` to hold {count} labels (one per {what}), "
            f"got shape {array.shape}."
        )
    if array.dtype.kind == "U":
        return tuple(str(label) for label in array.tolist())
    if array.dtype.kind == "S":
        try:
            return tuple(label.decode("utf-8") for label in array.tolist())
        except UnicodeDecodeError:
            raise InputError(
                f"{name}: array `{key}` holds bytes that are not UTF-8 text."
            ) from None
    if array.dtype.kind in "iu":
        return tuple(str(label) for label in array.tolist())
    raise InputError(
        f"{name}: expected array `{key}` to hold text labels, got dtype {array.dtype}."
    )


def array_frames(name: str, array: NDArray[Any], count: int) -> NDArray[np.int64]:
    """Return an archive's array ``frames`` as ``count`` int64 frame numbers.

    Integers, and floats that are all whole numbers, are taken.

    Raises
    ------
    InputError
        If the shape is not ``(count,)`` or the values are not whole numbers.

    """
    if array.ndim != 1 or len(array) != count:
        raise InputError(
            f"{name}: expected array `frames` to hold {count} frame numbers (one per frame "
            f"of `tracks`), got shape {array.shape}."
        )
    if array.dtype.kind in "iu":
        return array.astype(np.int64)
    if array.dtype.kind == "f" and np.isfinite(array).all() and (array == np.round(array)).all():
        return array.astype(np.int64)
    raise InputError(
        f"{name}: expected array `frames` to hold integer frame numbers, got dtype {array.dtype}."
    )


def array_fps(name: str, array: NDArray[Any]) -> float | None:
    """Return an archive's array ``fps`` (one number, Hz); NaN means unknown, None.

    Raises
    ------
    InputError
        If it is not one real number, or is not positive.

    """
    if array.size != 1 or array.dtype.kind not in "fiu":
        raise InputError(
            f"{name}: expected array `fps` to be one number (frames per second), "
            f"got dtype {array.dtype} of shape {array.shape}."
        )
    value = float(array.reshape(()))
    if np.isnan(value):
        return None
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"{name}: expected `fps` to be a positive number, got {value}.")
    return value
