r"""Calibrated cameras in the anipose / Pose2Sim calibration TOML.

The file that aniposelib writes and Pose2Sim, FreeMoCap and others read: one table per
camera, then a ``[metadata]`` table. For example (Pose2Sim's demo, abridged)::

    [cam_01]
    name = "cam_01"
    size = [ 1088.0, 1920.0]
    matrix = [ [ 1681.24, 0.0, 532.97], [ 0.0, 1681.08, 948.14], [ 0.0, 0.0, 1.0]]
    distortions = [ -0.00072, 0.00219, 9.5e-06, 1.08e-05]
    rotation = [ 1.688, 1.048, -0.420]
    translation = [ 0.321, 0.956, 2.891]
    fisheye = false

    [metadata]
    adjusted = false
    error = 0.0

- ``size``: image width and height in pixels. ``matrix``: the intrinsic matrix K
  (focal lengths and principal point in pixels). ``distortions``: OpenCV's k1, k2, p1, p2
  (a fifth, k3, is accepted and kept); for a fisheye camera, the fisheye model's k1..k4.
- ``rotation``: Rodrigues vector (axis times angle, radians) of the rotation R from world
  to camera coordinates; ``translation``: t, in the units of the world (metres in
  Pose2Sim, the board's unit in anipose). A world point X is at ``R X + t`` in the camera
  frame (x right, y down, z forward), whose centre is the world point ``-R^T t``.
- Camera tables are those named ``cam_1``, ``cam_01``... and any other table with a
  camera key (``matrix``, ``rotation``...); a camera table lacking a key is an error. Their
  order in the file is kept (anipose sorts them by table name, which is the same order
  for ``cam_01``, ``cam_02``...). ``[metadata]`` is ignored on reading, but for its
  ``units`` (``"m"``, ``"cm"``, ``"mm"``: the unit of the translations), which mvfactor
  writes and :func:`read_calibration_units` reads; anipose and Pose2Sim write none
  (anipose's unit is that of its board's squares, usually millimetres; Pose2Sim's metres:
  :func:`guess_calibration_units`). ``name`` defaults to the table name, ``fisheye`` to
  false.

:meth:`CalibratedCamera.project` implements OpenCV's projection (``cv2.projectPoints``;
``cv2.fisheye.projectPoints`` when ``fisheye``), so the same calibration gives the same
pixels as in anipose or Pose2Sim.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike, write_text_atomic
from mvfactor.io.text import read_text
from mvfactor.vocabulary import ARBITRARY_UNIT

__all__ = [
    "LENGTH_UNITS",
    "NOT_DETERMINED",
    "CalibratedCamera",
    "as_cameras",
    "guess_calibration_units",
    "read_calibration",
    "read_calibration_units",
    "write_calibration",
]

#: The comment that starts each line of a calibration file naming a camera whose
#: parameters the data left loose (see :func:`write_calibration`).
NOT_DETERMINED = "# mvfactor: not determined:"

#: The length units a calibration or a 3-D file may state, in metres.
LENGTH_UNITS: Mapping[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
#: Cameras further apart than this (median over the pairs, world units) are taken to be
#: in millimetres when the file does not say: a lab's cameras are 0.2-20 m apart.
MILLIMETRE_SPACING = 50.0

FloatArray = NDArray[np.float64]

_EXPECTED = "an anipose/Pose2Sim calibration TOML file with one [cam_N] table per camera"
_CAMERA_KEYS = ("name", "size", "matrix", "distortions", "rotation", "translation", "fisheye")
_REQUIRED = ("size", "matrix", "distortions", "rotation", "translation")
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_CAMERA_TABLE = re.compile(r"cam[_-]?\d+", re.IGNORECASE)
_ESCAPES = {
    '"': '\\"',
    "\\": "\\\\",
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}
_DEFAULT_METADATA: Mapping[str, Any] = {"adjusted": False, "error": 0.0}


@dataclass(frozen=True, eq=False)
class CalibratedCamera:
    """A calibrated pinhole (or fisheye) camera: intrinsics, distortion and pose.

    Parameters
    ----------
    name : str
        The camera's label.
    size : (2,) sequence of int
        Image width and height in pixels (integral floats such as ``1088.0`` are taken).
    matrix : (3, 3) array_like
        Intrinsic matrix K, in pixels.
    distortions : (4,) or (5,) array_like
        OpenCV distortion coefficients k1, k2, p1, p2 (and k3 if five); for a fisheye
        camera, the fisheye model's k1, k2, k3, k4.
    rotation : (3,) array_like
        Rodrigues vector of the world-to-camera rotation R, in radians.
    translation : (3,) array_like
        Translation t of the world-to-camera transform ``x_cam = R X + t``, in world units
        (metres in anipose and Pose2Sim).
    fisheye : bool, default False
        True for OpenCV's fisheye model.

    Raises
    ------
    InputError
        If an array has the wrong shape or a value is not finite, the size is not two
        positive whole numbers, or a fisheye camera has other than four coefficients.

    """

    name: str
    size: tuple[int, int]
    matrix: FloatArray
    distortions: FloatArray
    rotation: FloatArray
    translation: FloatArray
    fisheye: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise InputError(f"Expected `name` to be a string, got {self.name!r}.")
        size = _as_size(self.size)
        matrix = _as_finite(self.matrix, "matrix", (3, 3))
        distortions = _as_finite(self.distortions, "distortions", None)
        if distortions.ndim != 1 or len(distortions) not in (4, 5):
            raise InputError(
                "Expected `distortions` to have shape (4,) (k1, k2, p1, p2) or (5,) "
                f"(k1, k2, p1, p2, k3), got {distortions.shape}."
            )
        if not isinstance(self.fisheye, bool | np.bool_):
            raise InputError(f"Expected `fisheye` to be True or False, got {self.fisheye!r}.")
        if self.fisheye and len(distortions) != 4:
            raise InputError(
                "Expected `distortions` to have shape (4,) (k1, k2, k3, k4) for a fisheye "
                f"camera, got {distortions.shape}."
            )
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "matrix", matrix)
        object.__setattr__(self, "distortions", distortions)
        object.__setattr__(self, "rotation", _as_finite(self.rotation, "rotation", (3,)))
        object.__setattr__(self, "translation", _as_finite(self.translation, "translation", (3,)))
        object.__setattr__(self, "fisheye", bool(self.fisheye))

    @property
    def rotation_matrix(self) -> FloatArray:
        """(3, 3) world-to-camera rotation R, from the Rodrigues vector ``rotation``."""
        from scipy.spatial.transform import Rotation

        return np.asarray(Rotation.from_rotvec(self.rotation).as_matrix(), dtype=np.float64)

    @property
    def centre(self) -> FloatArray:
        """(3,) the camera centre in world coordinates, ``-R^T t``."""
        return np.asarray(-self.rotation_matrix.T @ self.translation, dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready description (what ``cameras.json`` holds)."""
        return {
            "name": self.name,
            "model": "fisheye" if self.fisheye else "pinhole",
            "size": list(self.size),
            "matrix": self.matrix.tolist(),
            "focal_px": float(0.5 * (self.matrix[0, 0] + self.matrix[1, 1])),
            "principal_point_px": self.matrix[:2, 2].tolist(),
            "distortions": self.distortions.tolist(),
            "rotation": self.rotation.tolist(),
            "rotation_matrix": self.rotation_matrix.tolist(),
            "translation": self.translation.tolist(),
            "centre": self.centre.tolist(),
            "viewing_direction": self.rotation_matrix[2].tolist(),
        }

    def project(self, points: ArrayLike) -> FloatArray:
        r"""Project world points to pixels with OpenCV's camera model.

        With ``(x, y, z) = R X + t``, ``x' = x / z`` and ``y' = y / z``,
        ``r^2 = x'^2 + y'^2`` and the distortion k1, k2, p1, p2 (, k3):

        - ``x'' = x' (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x' y' + p2 (r^2 + 2 x'^2)``,
        - ``y'' = y' (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y'^2) + 2 p2 x' y'``,

        and the pixel is ``K (x'', y'', 1)``, as in ``cv2.projectPoints``. For a fisheye
        camera, ``theta = atan(r)``, ``theta_d = theta (1 + k1 theta^2 + k2 theta^4 +
        k3 theta^6 + k4 theta^8)`` and ``(x'', y'') = (theta_d / r) (x', y')``, as in
        ``cv2.fisheye.projectPoints``.

        Parameters
        ----------
        points : (..., 3) array_like
            World points, in the units of ``translation``.

        Returns
        -------
        (..., 2) ndarray of float64
            Pixel coordinates (x right, y down from the top-left corner of the image).
            NaN for a NaN point and for a point at or behind the camera plane
            (``z <= 0``), which the camera cannot see.

        Raises
        ------
        InputError
            If ``points`` is not an array of shape (..., 3).

        """
        try:
            world = np.asarray(points, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(f"Expected `points` to be an array of numbers: {exc}.") from None
        if world.ndim == 0 or world.shape[-1] != 3:
            raise InputError(f"Expected `points` to have shape (..., 3), got {world.shape}.")
        camera = world @ self.rotation_matrix.T + self.translation
        visible = camera[..., 2] > 0  # False for NaN too
        # Points the camera cannot see may divide by zero; they become NaN below.
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            u, v = self._pixels(camera[..., 0] / camera[..., 2], camera[..., 1] / camera[..., 2])
        pixels = np.stack([u, v], axis=-1)
        pixels[~visible] = np.nan
        return pixels

    def _pixels(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Distort normalised coordinates ``(x / z, y / z)`` and apply K."""
        k = self.distortions
        r2 = x * x + y * y
        if self.fisheye:
            r = np.sqrt(r2)
            theta = np.arctan(r)
            t2 = theta * theta
            theta_d = theta * (1 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))))
            scale = np.where(r > 0, theta_d / np.where(r > 0, r, 1.0), 1.0)
            xd, yd = x * scale, y * scale
        else:
            k3 = k[4] if len(k) == 5 else 0.0
            radial = 1 + r2 * (k[0] + r2 * (k[1] + r2 * k3))
            xy = x * y
            xd = x * radial + 2 * k[2] * xy + k[3] * (r2 + 2 * x * x)
            yd = y * radial + k[2] * (r2 + 2 * y * y) + 2 * k[3] * xy
        m = self.matrix
        w = m[2, 0] * xd + m[2, 1] * yd + m[2, 2]
        u = (m[0, 0] * xd + m[0, 1] * yd + m[0, 2]) / w
        v = (m[1, 0] * xd + m[1, 1] * yd + m[1, 2]) / w
        return u, v


def as_cameras(
    cameras: Sequence[CalibratedCamera], name: str = "cameras"
) -> tuple[CalibratedCamera, ...]:
    """Return ``cameras`` as a tuple, or raise an InputError if it holds anything else.

    ``name`` is the argument's name in the message.
    """
    try:
        result = tuple(cameras)
    except TypeError:
        raise InputError(
            f"Expected `{name}` to be a sequence of CalibratedCamera, got "
            f"{type(cameras).__name__}."
        ) from None
    for camera in result:
        if not isinstance(camera, CalibratedCamera):
            raise InputError(
                f"Expected `{name}` to hold CalibratedCamera objects, got {type(camera).__name__}."
            )
    return result


def read_calibration(path: PathLike) -> tuple[CalibratedCamera, ...]:
    """Read the cameras of an anipose / Pose2Sim calibration TOML file.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML file (layout in the module description), e.g. Pose2Sim's
        ``Calib_qualisys.toml``.

    Returns
    -------
    tuple of CalibratedCamera
        The cameras, in the order of their tables in the file.

    Raises
    ------
    InputError
        If the file cannot be read, is not valid TOML (the message gives the line), has no
        camera, or a camera table lacks a key or has a value of the wrong shape or type;
        the message names the file, the table and the key, e.g.
        ``Calib.toml, [cam_02]: expected `matrix` to be 3 x 3 numbers, got [1, 2]``.

    """
    name = os.fspath(path)
    text = read_text(path, _EXPECTED)
    loose = [line[len(NOT_DETERMINED) :].strip() for line in text.splitlines()
             if line.startswith(NOT_DETERMINED)]  # fmt: skip
    if loose:
        import warnings

        from mvfactor.errors import DegenerateDataWarning

        warnings.warn(
            f"{name}: the data it was calibrated from did not determine every camera "
            f"parameter ({'; '.join(loose)}): 3-D triangulated with it from another "
            "recording may be off. Calibrating over several trials of the rig "
            "(mvfactor calibrate) determines them better.",
            DegenerateDataWarning,
            stacklevel=2,
        )
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{name}: not valid TOML: {exc}; expected {_EXPECTED}.") from None
    cameras: list[CalibratedCamera] = []
    names: dict[str, str] = {}
    for section, table in document.items():
        if section == "metadata" or not isinstance(table, dict):
            continue
        if not (_CAMERA_TABLE.fullmatch(section) or any(key in table for key in _CAMERA_KEYS)):
            continue
        where = f"{name}, [{section}]"
        camera = _camera_from_table(table, section, where)
        if camera.name in names:
            raise InputError(
                f"{where}: camera name {camera.name!r} is also the name of "
                f"[{names[camera.name]}]; expected distinct names."
            )
        names[camera.name] = section
        cameras.append(camera)
    if not cameras:
        raise InputError(f"{name}: no camera table found; expected {_EXPECTED}.")
    return tuple(cameras)


def read_calibration_units(path: PathLike) -> str | None:
    """Return the length unit a calibration TOML states (``[metadata] units``), or None.

    Raises
    ------
    InputError
        As :func:`read_calibration`, and for a ``units`` other than those of
        :data:`LENGTH_UNITS`.

    """
    name = os.fspath(path)
    try:
        document = tomllib.loads(read_text(path, _EXPECTED))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{name}: not valid TOML: {exc}; expected {_EXPECTED}.") from None
    metadata = document.get("metadata")
    units = metadata.get("units") if isinstance(metadata, dict) else None
    if units is None:
        return None
    if units not in LENGTH_UNITS and units != ARBITRARY_UNIT:
        raise InputError(
            f"{name}, [metadata]: expected `units` to be one of "
            f"{', '.join([*LENGTH_UNITS, ARBITRARY_UNIT])}, "
            f"got {units!r}."
        )
    return str(units)


def guess_calibration_units(cameras: Sequence[CalibratedCamera]) -> tuple[str, float]:
    """Guess the unit of a calibration that does not state it, from its cameras' spacing.

    Returns ``"mm"`` when the median distance between two camera centres is above
    :data:`MILLIMETRE_SPACING` world units, else ``"m"``, and that median. A guess: cameras
    50 m apart in metres (a stadium) or 5 cm apart in millimetres (a stereo head) are
    taken wrongly; a file's stated ``units`` (:func:`read_calibration_units`) decides.
    """
    centres = np.array([camera.centre for camera in as_cameras(cameras)])
    pairs = [
        float(np.linalg.norm(centres[a] - centres[b]))
        for a in range(len(centres))
        for b in range(a + 1, len(centres))
    ]
    spacing = float(np.median(pairs)) if pairs else float("nan")
    return ("mm" if spacing > MILLIMETRE_SPACING else "m"), spacing


def write_calibration(
    path: PathLike,
    cameras: Sequence[CalibratedCamera],
    metadata: Mapping[str, bool | int | float | str] | None = None,
    *,
    not_determined: Sequence[str] = (),
) -> None:
    r"""Write cameras to an anipose / Pose2Sim calibration TOML file.

    The layout is exactly Pose2Sim's (``Calib_qualisys.toml``): one table per camera,
    named after the camera, with ``name``, ``size`` (as floats), ``matrix``,
    ``distortions``, ``rotation``, ``translation`` and ``fisheye``, each list written as
    ``[ a, b, c]``, a blank line after each table, then ``[metadata]``. Numbers are written
    in the shortest form that reads back to the same float64, so :func:`read_calibration`
    returns the same cameras, and Pose2Sim's own file is written back byte for byte. The
    file is UTF-8 with ``\n`` line endings, written atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist. An existing file is replaced.
    cameras : sequence of CalibratedCamera
        At least one camera, with distinct names; a name that is not a bare TOML key
        (letters, digits, ``_``, ``-``) is quoted in the table header.
    metadata : mapping of str to bool, int, float or str, optional
        The ``[metadata]`` entries; default Pose2Sim's ``adjusted = false`` and
        ``error = 0.0``.
    not_determined : sequence of str
        Cameras whose parameters the data left loose, each as ``"cam01: focal length
        +-4%"``: written as comments at the top of the file (``# mvfactor: not
        determined: ...``, which TOML readers skip), and :func:`read_calibration` warns
        when it reads them.

    Raises
    ------
    InputError
        If there is no camera, a name repeats or is ``metadata``, a metadata value is not a
        finite number, a boolean or a string, or the file cannot be written.

    """
    cameras = as_cameras(cameras)
    if not cameras:
        raise InputError("Expected at least one camera to write, got none.")
    seen: set[str] = set()
    blocks: list[str] = []
    for camera in cameras:
        if camera.name in seen:
            raise InputError(f"Expected distinct camera names, got {camera.name!r} twice.")
        if camera.name == "metadata":
            raise InputError(
                "Expected camera names other than 'metadata' (that table is not a camera)."
            )
        seen.add(camera.name)
        k = camera.matrix
        rows = ", ".join(f"[ {_floats(k[i])}]" for i in range(3))
        blocks.append(
            f"[{_key(camera.name)}]\n"
            f"name = {_string(camera.name)}\n"
            f"size = [ {float(camera.size[0])!r}, {float(camera.size[1])!r}]\n"
            f"matrix = [ {rows}]\n"
            f"distortions = [ {_floats(camera.distortions)}]\n"
            f"rotation = [ {_floats(camera.rotation)}]\n"
            f"translation = [ {_floats(camera.translation)}]\n"
            f"fisheye = {'true' if camera.fisheye else 'false'}\n\n"
        )
    entries = _DEFAULT_METADATA if metadata is None else metadata
    lines = ["[metadata]"]
    for key, value in entries.items():
        lines.append(f"{_key(str(key))} = {_metadata_value(str(key), value)}")
    header = "".join(f"{NOT_DETERMINED} {item}\n" for item in not_determined)
    if header:
        header = (
            "# mvfactor: the data this calibration came from did not determine every camera\n"
            "# parameter; 3-D triangulated with it from another recording may be off.\n" + header
        )
    write_text_atomic(path, header + "".join(blocks) + "\n".join(lines) + "\n")


# ---------------------------------------------------------------------------------------------
# Helpers


def _camera_from_table(table: Mapping[str, Any], section: str, where: str) -> CalibratedCamera:
    missing = [key for key in _REQUIRED if key not in table]
    if missing:
        listed = ", ".join(f"`{key}`" for key in missing)
        raise InputError(
            f"{where}: missing key(s) {listed}; expected a camera with {', '.join(_CAMERA_KEYS)}."
        )
    label = table.get("name", section)
    if not isinstance(label, str):
        raise InputError(f"{where}: expected `name` to be a string, got {label!r}.")
    fisheye = table.get("fisheye", False)
    if not isinstance(fisheye, bool):
        raise InputError(f"{where}: expected `fisheye` to be true or false, got {fisheye!r}.")
    size = _numbers(table["size"], (2,), "size", where, "2 numbers (width, height)")
    matrix = _numbers(table["matrix"], (3, 3), "matrix", where, "3 x 3 numbers")
    distortions = table["distortions"]
    n_dist = len(distortions) if isinstance(distortions, list) and len(distortions) == 5 else 4
    dist = _numbers(distortions, (n_dist,), "distortions", where, "4 or 5 numbers")
    rotation = _numbers(table["rotation"], (3,), "rotation", where, "3 numbers")
    translation = _numbers(table["translation"], (3,), "translation", where, "3 numbers")
    try:
        return CalibratedCamera(
            name=label,
            size=_as_size(size),
            matrix=matrix,
            distortions=dist,
            rotation=rotation,
            translation=translation,
            fisheye=fisheye,
        )
    except InputError as exc:
        message = str(exc)
        if message.startswith("Expected"):
            message = "expected" + message[len("Expected") :]
        raise InputError(f"{where}: {message}") from None


def _numbers(
    value: Any, shape: tuple[int, ...], key: str, where: str, expected: str
) -> FloatArray:
    """Return a TOML list (of lists) of numbers of the given shape as a float64 array."""

    def ok(item: Any, dims: tuple[int, ...]) -> bool:
        if not dims:
            return isinstance(item, int | float) and not isinstance(item, bool)
        return (
            isinstance(item, list)
            and len(item) == dims[0]
            and all(ok(element, dims[1:]) for element in item)
        )

    if not ok(value, shape):
        raise InputError(f"{where}: expected `{key}` to be {expected}, got {_brief(value)}.")
    array = np.asarray(value, dtype=np.float64)
    if not np.isfinite(array).all():
        raise InputError(f"{where}: expected `{key}` to be finite numbers, got {_brief(value)}.")
    return array


def _brief(value: Any, width: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= width else text[:width] + "..."


def _as_finite(values: ArrayLike, name: str, shape: tuple[int, ...] | None) -> FloatArray:
    try:
        array = np.array(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Expected `{name}` to be an array of numbers: {exc}.") from None
    if shape is not None and array.shape != shape:
        raise InputError(f"Expected `{name}` to have shape {shape}, got {array.shape}.")
    if not np.isfinite(array).all():
        raise InputError(f"Expected `{name}` to be finite numbers.")
    return array


def _as_size(size: Any) -> tuple[int, int]:
    try:
        array = np.asarray(size, dtype=np.float64)
    except (TypeError, ValueError):
        array = np.zeros(0)
    if (
        array.shape != (2,)
        or not np.isfinite(array).all()
        or (array <= 0).any()
        or (array != np.round(array)).any()
    ):
        raise InputError(
            f"Expected `size` to be two positive whole numbers (width, height), got {size!r}."
        )
    return int(array[0]), int(array[1])


def _floats(values: NDArray[np.float64]) -> str:
    return ", ".join(repr(float(v)) for v in np.asarray(values).ravel())


def _key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else _string(key)


def _string(text: str) -> str:
    """Return ``text`` as a TOML basic string (control characters escaped)."""
    out = []
    for char in text:
        if char in _ESCAPES:
            out.append(_ESCAPES[char])
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            out.append(f"\\u{ord(char):04x}")
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


def _metadata_value(key: str, value: Any) -> str:
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        if not math.isfinite(float(value)):
            raise InputError(f"Expected metadata `{key}` to be a finite number, got {value}.")
        return repr(float(value))
    if isinstance(value, str):
        return _string(value)
    raise InputError(
        f"Expected metadata `{key}` to be a boolean, a number or a string, got "
        f"{type(value).__name__}."
    )
