r"""DeepFly3D ``df3d_result*.pkl`` files: a tethered fly's 2-D keypoints and its cameras.

DeepFly3D (NeLy-EPFL) saves its result as a Python pickle of one dict:

- ``points2d``: (n_cameras, n_frames, 38, 2), the keypoints each camera's network found,
  in pixels; ``0, 0`` where a camera does not see the keypoint (cameras 0-2 are on one
  side of the fly and hold keypoints 0-18, cameras 4-6 on the other and hold 19-37,
  camera 3 in front holds all 38);
- ``0`` .. ``6``: per camera its calibration, ``R`` (3 x 3, world to camera), ``tvec``
  (3,), ``intr`` (K, 3 x 3) and ``distort`` (5: OpenCV's k1, k2, p1, p2, k3), from
  DeepFly3D's own bundle adjustment on the fly's keypoints (not an independent
  calibration);
- ``points3d``: (n_frames, 38, 3), DeepFly3D's triangulation (after its Procrustes
  alignment, in the units of its calibration).

Axes: in the pixel files read here, ``points2d[..., 0]`` is x (column, to 960 in the
960 x 480 images) and ``points2d[..., 1]`` is y (row, down), and the calibration
projects DeepFly3D's own ``points3d`` onto them in OpenCV's convention, as stored (a
median of 2.7-3.8 px per camera on the shared sample; 48 px in camera 3, whose keypoints
on the far legs and the body DeepFly3D itself does not use; with x and y swapped,
300-430 px). DeepFly3D's README describes a newer layout, ``points2d`` normalised to
[0, 1] as (row, column); a calibration in (row, column) is a mirror image of an OpenCV
camera, so such files are refused rather than guessed at.

The keypoints are named as DeepFly3D's 38-point skeleton (``df3d/skeleton_fly.py``:
per leg body-coxa, coxa-femur, femur-tibia, tibia-tarsus, tarsus tip; then the antenna
and three abdominal stripes, the **left** side first): ``LFCoxa`` .. ``LFClaw``,
``LM...``, ``LH...``, ``LAntenna``, ``LStripe1..3``, then the same on the right
(``RFCoxa`` ..), as df3dPostProcessing's first ``tracked_joints`` spelled them. The
side is DeepFly3D's own: its ``skeleton_fly.py`` makes keypoints 0-18 "visible_left",
seen by cameras 0-2, which its ``config.py`` calls ``left_cameras`` (4-6 the
``right_cameras``); and in the shared sample's world (proper rotations, positive focal
lengths, x along the image width: a right-handed world, not a mirror image) keypoints
0-18 lie on the fly's left when its antennae point forward and its claws down. (A later
df3dPostProcessing names 0-18 right, for the normalised (row, column) layout, whose
world is the mirror image.) The cameras are ``camera_0`` .. ``camera_6``, as DeepFly3D
names their images (``camera_0_img_0.jpg``).

A pickle runs code when loaded: these files are read by an unpickler that builds only
dicts, lists, tuples, numbers, strings and NumPy arrays, and refuses anything else
(naming the file) before it is called.
"""

from __future__ import annotations

import codecs
import importlib
import os
import pickle
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.tracks import Tracks

__all__ = ["DEEPFLY3D_POINTS", "read_deepfly3d", "read_deepfly3d_calibration"]

FloatArray = NDArray[np.float64]

_EXPECTED = "a DeepFly3D result pickle (df3d_result*.pkl) holding `points2d`"

_SIDE_POINTS = (
    *(f"{leg}{joint}" for leg in "FMH" for joint in ("Coxa", "Femur", "Tibia", "Tarsus", "Claw")),
    "Antenna",
    "Stripe1",
    "Stripe2",
    "Stripe3",
)

DEEPFLY3D_POINTS: tuple[str, ...] = tuple(
    f"{side}{name}" for side in "LR" for name in _SIDE_POINTS
)
"""DeepFly3D's 38 keypoints in the order of ``points2d``: left side (0-18), right (19-37).

Per side: the front (F), middle (M) and hind (H) leg's Coxa (body-coxa joint), Femur
(coxa-femur), Tibia (femur-tibia), Tarsus (tibia-tarsus) and Claw (tarsus tip), then the
Antenna and three abdominal Stripes.
"""

#: DeepFly3D's default image size (width, height) in pixels, that of the shared sample.
DEFAULT_IMAGE_SIZE = (960, 480)


def _numpy_module(name: str) -> Any:
    """``numpy._core.<name>`` (NumPy 2) or ``numpy.core.<name>`` (NumPy 1)."""
    try:
        return importlib.import_module(f"numpy._core.{name}")
    except ImportError:  # pragma: no cover - NumPy 1
        return importlib.import_module(f"numpy.core.{name}")


def _allowed() -> dict[tuple[str, str], Callable[..., Any]]:
    """Return the globals a pickled dict of NumPy arrays needs: array and scalar rebuilding.

    And ``_codecs.encode``, with which Python 3 writes bytes at pickle protocols 0-2 (a
    text-to-bytes conversion, nothing else).
    """
    multiarray = _numpy_module("multiarray")
    numeric = _numpy_module("numeric")
    allowed: dict[tuple[str, str], Callable[..., Any]] = {
        ("numpy", "ndarray"): np.ndarray,
        ("numpy", "dtype"): np.dtype,
        ("_codecs", "encode"): codecs.encode,
    }
    for package in ("numpy.core", "numpy._core"):
        allowed[(f"{package}.multiarray", "_reconstruct")] = multiarray._reconstruct
        allowed[(f"{package}.multiarray", "scalar")] = multiarray.scalar
        allowed[(f"{package}.numeric", "_frombuffer")] = numeric._frombuffer
    return allowed


class _Refused(Exception):
    """The pickle asked for a global outside the allowed set."""


class _ArraysOnly(pickle.Unpickler):
    """An unpickler that rebuilds builtin containers and NumPy arrays, nothing else."""

    _allowed = _allowed()

    def find_class(self, module: str, name: str) -> Any:
        found = self._allowed.get((module, name))
        if found is None:
            raise _Refused(f"{module}.{name}")
        return found


def _load(path: PathLike) -> dict[Any, Any]:
    name = os.fspath(path)
    try:
        with open(name, "rb") as file:
            document = _ArraysOnly(file, encoding="latin1").load()
    except FileNotFoundError:
        raise InputError(f"{name}: no such file.") from None
    except IsADirectoryError:
        raise InputError(f"{name}: is a folder; expected {_EXPECTED}.") from None
    except _Refused as refused:
        raise InputError(
            f"{name}: the pickle asks for {refused}, which a DeepFly3D result does not "
            "hold; refused without loading it (a pickle can run code)."
        ) from None
    except OSError as exc:
        raise InputError(f"{name}: cannot be read ({exc.strerror or exc}).") from None
    except Exception as exc:  # a malformed pickle raises almost anything
        raise InputError(
            f"{name}: cannot be read as a pickle ({type(exc).__name__}: {exc}); "
            f"expected {_EXPECTED}."
        ) from None
    if not isinstance(document, dict):
        raise InputError(
            f"{name}: holds a {type(document).__name__}, not a dict; expected {_EXPECTED}."
        )
    return document


def _points2d(document: dict[Any, Any], name: str) -> FloatArray:
    if "points2d" not in document:
        raise InputError(f"{name}: has no `points2d`; expected {_EXPECTED}.")
    raw = document["points2d"]
    try:
        points = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(
            f"{name}: `points2d` is not an array of numbers; expected (n_cameras, n_frames, "
            "n_keypoints, 2) pixels."
        ) from None
    if points.ndim != 4 or points.shape[-1] != 2 or 0 in points.shape:
        raise InputError(
            f"{name}: `points2d` has shape {points.shape}; expected (n_cameras, n_frames, "
            "n_keypoints, 2) pixels."
        )
    seen = np.isfinite(points).all(axis=-1) & (points != 0).any(axis=-1)
    if seen.any() and np.abs(points[seen]).max() <= 1.0:
        raise InputError(
            f"{name}: `points2d` lies within [0, 1]: DeepFly3D's normalised (row, column) "
            "layout, which this reader does not read; expected pixels (x, y)."
        )
    return points


def read_deepfly3d(path: PathLike, *, fps: float | None = None) -> Tracks:
    """Read the 2-D keypoints of a DeepFly3D result file (``df3d_result*.pkl``).

    Parameters
    ----------
    path : str or os.PathLike
        The pickle DeepFly3D wrote. It is read without running any code from it.
    fps : float, optional
        The frame rate (the file does not say).

    Returns
    -------
    Tracks
        ``xy`` (n_cameras, n_frames, n_keypoints, 2) in pixels, x = ``points2d[..., 0]``
        and y = ``points2d[..., 1]``, NaN where the file holds ``0, 0`` (not seen);
        views ``camera_0`` ..; points :data:`DEEPFLY3D_POINTS` when there are 38, else
        ``point00`` ..; frames ``0 .. n_frames - 1`` (the image numbers DeepFly3D read);
        no confidence (the file keeps none per keypoint that this reader trusts).

        Every keypoint the file holds is kept, including those DeepFly3D itself leaves
        out of its triangulation (in the front camera, camera 3, the hind legs, the
        coxae and the stripes; in the sample they miss its 3-D by 30-560 px) and
        detections on the image's edge (a coordinate exactly 0 or the image size).
        What is seen where is DeepFly3D's decision, not checked here.

    Raises
    ------
    InputError
        If the file is not a pickle, asks for anything but containers, numbers and NumPy
        arrays, is not a dict with ``points2d`` of shape (n_cameras, n_frames,
        n_keypoints, 2), or holds the normalised (row, column) layout.

    """
    name = os.fspath(path)
    points = _points2d(_load(path), name)
    n_cameras, _, n_points, _ = points.shape
    xy = points.copy()
    xy[(points == 0).all(axis=-1)] = np.nan
    labels = DEEPFLY3D_POINTS if n_points == len(DEEPFLY3D_POINTS) else None
    return Tracks(
        xy=xy,
        views=tuple(f"camera_{c}" for c in range(n_cameras)),
        points=labels or (),
        fps=fps,
    )


def read_deepfly3d_calibration(
    path: PathLike, image_size: tuple[int, int] | None = None
) -> tuple[CalibratedCamera, ...]:
    """Read the cameras of a DeepFly3D result (or ``calib.pkl``) as OpenCV cameras.

    Parameters
    ----------
    path : str or os.PathLike
        A ``df3d_result*.pkl`` or DeepFly3D's ``calib.pkl`` (the per-camera dicts alone).
    image_size : (width, height), optional
        The images' size in pixels; default the file's ``image_shape`` when it has one,
        else 960 x 480 (DeepFly3D's rig, and the shared sample).

    Returns
    -------
    tuple of CalibratedCamera
        One per integer key ``0, 1, ..`` in order, named ``camera_0`` ..: ``matrix`` =
        ``intr``, ``distortions`` = ``distort``, ``rotation`` the Rodrigues vector of
        ``R``, ``translation`` = ``tvec``, in the units of DeepFly3D's calibration (not
        stated in the file). These project in the pixels :func:`read_deepfly3d` gives.
        The principal point DeepFly3D stores (240, 480) is not the centre of a
        960 x 480 image (it is one in (row, column)); with focal lengths near 16,000 px
        the translation absorbs it, so it cannot be taken as a measured principal point.

    Raises
    ------
    InputError
        As :func:`read_deepfly3d` for an unreadable file; if it has no integer camera
        keys; if a camera lacks ``R``, ``tvec`` or ``intr``, or they are not 3 x 3, 3
        and 3 x 3 numbers (``distort`` 4 or 5, zeros when absent).

    """
    from scipy.spatial.transform import Rotation

    name = os.fspath(path)
    document = _load(path)
    keys = sorted(k for k in document if isinstance(k, int | np.integer))
    if not keys:
        raise InputError(
            f"{name}: has no camera entries (integer keys 0, 1, ..); expected a DeepFly3D "
            "result or calib.pkl with R, tvec, intr per camera."
        )
    if "points2d" in document:
        _points2d(document, name)  # refuses the normalised layout: its cameras are mirrored
    size = image_size
    if size is None and "image_shape" in document:
        size = tuple(int(v) for v in np.ravel(document["image_shape"])[:2])  # type: ignore[assignment]
    size = size or DEFAULT_IMAGE_SIZE
    cameras = []
    for key in keys:
        where = f"{name}, camera {int(key)}"
        entry = document[key]
        if not isinstance(entry, dict) or not {"R", "tvec", "intr"} <= entry.keys():
            raise InputError(f"{where}: lacks R, tvec or intr; expected a DeepFly3D camera.")
        try:
            rotation = np.asarray(entry["R"], dtype=np.float64)
            translation = np.asarray(entry["tvec"], dtype=np.float64).ravel()
            matrix = np.asarray(entry["intr"], dtype=np.float64)
            distortions = np.asarray(entry.get("distort", np.zeros(5)), dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(
                f"{where}: R, tvec, intr or distort is not numbers; expected a DeepFly3D camera."
            ) from None
        distortions = distortions.ravel()
        if (
            rotation.shape != (3, 3)
            or translation.shape != (3,)
            or matrix.shape != (3, 3)
            or distortions.size not in (4, 5)
        ):
            raise InputError(
                f"{where}: expected R 3 x 3, tvec 3, intr 3 x 3 and distort 4 or 5 numbers; "
                f"got {rotation.shape}, {translation.shape}, {matrix.shape}, "
                f"{distortions.size}."
            )
        if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6) or (
            np.linalg.det(rotation) < 0
        ):
            raise InputError(f"{where}: R is not a rotation matrix; expected one.")
        cameras.append(
            CalibratedCamera(
                name=f"camera_{int(key)}",
                size=size,
                matrix=matrix,
                distortions=distortions,
                rotation=Rotation.from_matrix(rotation).as_rotvec(),
                translation=translation,
            )
        )
    return tuple(cameras)
