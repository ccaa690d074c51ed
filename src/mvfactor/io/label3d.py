r"""Label3D / DANNCE ``*_label3d_dannce.mat`` files: manual 2-D labels and their cameras.

Label3D (the labelling tool of DANNCE) saves one MATLAB file per session, read with
``scipy.io.loadmat``:

- ``camnames``: the camera names;
- ``labelData``: per camera ``data_2d`` (n_frames, 2 n_points): x, y of each keypoint in
  MATLAB's pixels (the first pixel's centre at (1, 1)), NaN where not labelled, and
  ``data_frame`` (n_frames,) the frame numbers; ``data_3d`` the labels' 3-D points;
- ``params``: per camera MATLAB's camera calibration: ``K`` the transposed intrinsic
  matrix (``[fx 0 0; s fy 0; cx cy 1]``), ``r``, ``t`` with ``x_cam = X r + t`` (row
  vectors: OpenCV's R is ``r.T``), ``RDistort`` radial (k1, k2 (, k3)) and ``TDistort``
  tangential (p1, p2) coefficients, as in OpenCV's model;
- ``skeleton`` (optional, Label3D saves it; DANNCE's demo keeps it in a separate
  ``*_skeleton.mat``): ``joint_names``, the keypoints' names, and ``joints_idx``.

:func:`read_label3d` gives the labels as :class:`~mvfactor.Tracks` and
:func:`read_label3d_calibration` the cameras as
:class:`~mvfactor.io.calibration.CalibratedCamera`, both in OpenCV's pixels (origin at
the first pixel's centre: MATLAB's minus 1). The image size is not in the file; give it.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.tracks import Tracks

__all__ = ["read_label3d", "read_label3d_calibration"]

FloatArray = NDArray[np.float64]

_EXPECTED = "a Label3D/DANNCE .mat file with camnames, labelData and params"


def _load(path: PathLike) -> dict[str, Any]:
    from scipy.io import loadmat
    from scipy.io.matlab import MatReadError

    name = os.fspath(path)
    try:
        document: dict[str, Any] = loadmat(name, simplify_cells=True)
    except FileNotFoundError:
        raise InputError(f"{name}: no such file.") from None
    except NotImplementedError:  # MATLAB v7.3 files are HDF5
        raise InputError(
            f"{name}: a MATLAB v7.3 (HDF5) file; expected {_EXPECTED} saved as v7 or older."
        ) from None
    except (MatReadError, ValueError, TypeError, OSError) as exc:
        raise InputError(
            f"{name}: cannot be read as MATLAB ({exc}); expected {_EXPECTED}."
        ) from None
    for key in ("camnames", "labelData"):
        if key not in document:
            raise InputError(f"{name}: has no `{key}`; expected {_EXPECTED}.")
    return document


def _per_camera(document: dict[str, Any], key: str, name: str) -> list[Any]:
    names = np.atleast_1d(document["camnames"])
    items = document[key]
    items = [items] if isinstance(items, dict) else list(np.atleast_1d(items))
    if len(items) != len(names):
        raise InputError(
            f"{name}: `{key}` has {len(items)} entries for {len(names)} cameras; expected one "
            "per camera."
        )
    return items


def read_label3d(path: PathLike, *, fps: float | None = None) -> Tracks:
    """Read the 2-D labels of a Label3D / DANNCE ``.mat`` file.

    Parameters
    ----------
    path : str or os.PathLike
    fps : float, optional
        The frame rate (the file does not say).

    Returns
    -------
    Tracks
        One view per camera (``camnames``), points named as the file's ``skeleton``
        (``joint_names``, as Label3D saves it) or else ``point00``... in the file's order,
        the labelled frames only (``data_frame``; a frame one camera did not label is NaN
        there), pixels in OpenCV's convention (MATLAB's minus 1), no confidence.

    Raises
    ------
    InputError
        If the file cannot be read, lacks a key, or a camera's ``data_2d`` is not
        (n_frames, 2 n_points) with as many frames as ``data_frame`` and the same
        number of points as the first camera.

    """
    name = os.fspath(path)
    document = _load(path)
    views = tuple(str(v) for v in np.atleast_1d(document["camnames"]))
    labels = _per_camera(document, "labelData", name)
    per_view = []
    n_points = None
    for view, label in zip(views, labels, strict=True):
        where = f"{name}, camera {view!r}"
        if not isinstance(label, dict) or "data_2d" not in label or "data_frame" not in label:
            raise InputError(f"{where}: has no data_2d and data_frame; expected {_EXPECTED}.")
        data = np.atleast_2d(np.asarray(label["data_2d"], dtype=np.float64))
        frames = np.atleast_1d(np.asarray(label["data_frame"])).astype(np.int64)
        if data.shape[1] % 2 or data.shape[0] != frames.size:
            raise InputError(
                f"{where}: data_2d has shape {data.shape} for {frames.size} frames; expected "
                "(n_frames, 2 n_points): x, y per keypoint."
            )
        if n_points is not None and data.shape[1] // 2 != n_points:
            raise InputError(
                f"{where}: {data.shape[1] // 2} keypoints, the first camera {n_points}; "
                "expected the same keypoints in every camera."
            )
        n_points = data.shape[1] // 2
        per_view.append((frames, data.reshape(len(frames), n_points, 2) - 1.0))
    all_frames = np.unique(np.concatenate([frames for frames, _ in per_view]))
    assert n_points is not None
    xy = np.full((len(views), all_frames.size, n_points, 2), np.nan)
    for v, (frames, data) in enumerate(per_view):
        xy[v, np.searchsorted(all_frames, frames)] = data
    width = len(str(max(n_points - 1, 0)))
    points = _joint_names(document, n_points) or tuple(
        f"point{p:0{width}d}" for p in range(n_points)
    )
    return Tracks(xy=xy, views=views, points=points, frames=all_frames, fps=fps)


def _joint_names(document: dict[str, Any], n_points: int) -> tuple[str, ...] | None:
    """Return the keypoints' names of the file's ``skeleton`` (Label3D saves one), if any."""
    skeleton = document.get("skeleton")
    names = skeleton.get("joint_names") if isinstance(skeleton, dict) else None
    if names is None:
        return None
    names = tuple(str(n) for n in np.atleast_1d(names))
    return names if len(names) == n_points and len(set(names)) == n_points else None


def read_label3d_calibration(
    path: PathLike, image_size: tuple[int, int] | None = None
) -> tuple[CalibratedCamera, ...]:
    """Read the cameras of a Label3D / DANNCE ``.mat`` file as OpenCV cameras.

    Parameters
    ----------
    path : str or os.PathLike
    image_size : (width, height), optional
        The images' size in pixels (not in the file); default twice the principal point,
        rounded -- a guess, to be replaced by the true size when known.

    Returns
    -------
    tuple of CalibratedCamera
        ``matrix`` ``K.T`` with the principal point moved by -1 (MATLAB's pixels start at
        1), skew kept in ``matrix[0, 1]``; ``distortions`` (k1, k2, p1, p2, k3) from
        ``RDistort`` and ``TDistort``; rotation ``r.T``; translation ``t``, in the file's
        units (millimetres in DANNCE).

    Raises
    ------
    InputError
        If the file cannot be read, has no ``params``, or a camera's parameters have the
        wrong shape.

    """
    from scipy.spatial.transform import Rotation

    name = os.fspath(path)
    document = _load(path)
    if "params" not in document:
        raise InputError(f"{name}: has no `params` (the cameras); expected {_EXPECTED}.")
    views = [str(v) for v in np.atleast_1d(document["camnames"])]
    cameras = []
    for view, params in zip(views, _per_camera(document, "params", name), strict=True):
        where = f"{name}, camera {view!r}"
        try:
            matrix = np.asarray(params["K"], dtype=np.float64).T.copy()
            rotation = np.asarray(params["r"], dtype=np.float64).T
            translation = np.asarray(params["t"], dtype=np.float64).ravel()
            radial = np.atleast_1d(np.asarray(params.get("RDistort", [0, 0]), dtype=np.float64))
            tangential = np.atleast_1d(
                np.asarray(params.get("TDistort", [0, 0]), dtype=np.float64)
            )
        except (KeyError, TypeError, ValueError, IndexError):
            raise InputError(
                f"{where}: params lack K, r or t as numbers; expected MATLAB camera parameters."
            ) from None
        if (
            matrix.shape != (3, 3)
            or rotation.shape != (3, 3)
            or translation.shape != (3,)
            or radial.size not in (2, 3)
            or tangential.size != 2
        ):
            raise InputError(
                f"{where}: expected K and r 3 x 3, t 3, RDistort 2 or 3 and TDistort 2 "
                f"numbers; got {matrix.shape}, {rotation.shape}, {translation.shape}, "
                f"{radial.size}, {tangential.size}."
            )
        matrix[:2, 2] -= 1.0
        distortions = np.concatenate([radial[:2], tangential, radial[2:]])
        size = image_size or (int(round(2 * matrix[0, 2] + 1)), int(round(2 * matrix[1, 2] + 1)))
        cameras.append(
            CalibratedCamera(
                name=view,
                size=size,
                matrix=matrix,
                distortions=distortions,
                rotation=Rotation.from_matrix(rotation).as_rotvec(),
                translation=translation,
            )
        )
    return tuple(cameras)
