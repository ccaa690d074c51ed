"""Simulated cameras: the paper's identical affine or pinhole cameras, and the lab's real ones.

- :class:`SimulatedCamera`: one camera with a known projection model
  (:data:`CAMERA_MODELS`), placed by :func:`place_cameras` (a fan in front of or beside
  the subject, as in the paper) or :func:`ring_cameras` (evenly all around); both aim
  identical level cameras at the subject with :func:`aimed_cameras`;
- :func:`lab_cameras`: :class:`~mvfactor.io.calibration.CalibratedCamera` objects all
  around a motion lab, each with its own focal length, principal point and lens
  distortion (OpenCV's model), for :func:`mvfactor.simulation.simulate_lab`.

Conventions. World frame in metres, Z up. ``X_c = R (X - position)`` are camera
coordinates; the rows of ``R`` are the camera axes i (image x, to the right), j (image
y, down) and k (the viewing direction), ``k = i x j``, as in OpenCV and
:mod:`mvfactor.cameras`. Images have their origin at the top-left corner, x to the
right and y down, in pixels, pixel centres at whole numbers. Projection models of a
:class:`SimulatedCamera`, with ``X0`` its ``reference_point``:

- ``"perspective"``: ``u = focal * X_c[:2] / X_c[2] + principal_point``;
- ``"weak-perspective"``: ``u = scale * R[:2] (X - X0) + p(X0)``, with
  ``scale = focal / depth(X0)`` and ``p`` the perspective projection. Every
  camera looks at ``X0``, so this is the first-order (Taylor) approximation of
  the perspective camera about ``X0``;
- ``"orthographic"``: the same formula with one ``scale`` shared by all cameras.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.simulation.checks import (
    check_choice,
    check_count,
    check_finite,
    check_fraction,
    check_image_size,
    check_non_negative,
    check_positive,
    check_seed,
)

__all__ = [
    "AZIMUTH_JITTER",
    "CAMERA_HEIGHTS",
    "CAMERA_MODELS",
    "DISTANCE_JITTER",
    "IMAGE_MARGIN",
    "MAX_ROLL_DEG",
    "MAX_VIEWS",
    "LabRig",
    "SimulatedCamera",
    "aimed_cameras",
    "lab_cameras",
    "look_at",
    "place_cameras",
    "ring_cameras",
]

FloatArray = NDArray[np.float64]

_DEG = math.pi / 180.0

#: The projection models :class:`SimulatedCamera` knows.
CAMERA_MODELS: tuple[str, ...] = ("orthographic", "weak-perspective", "perspective")

#: The most cameras the simulators place (:func:`place_cameras`, :func:`ring_cameras`,
#: :func:`mvfactor.simulation.simulate_lab`).
MAX_VIEWS = 64

#: Fraction of the half-width and half-height of the image kept free around the
#: projected motion, when the focal length is chosen.
IMAGE_MARGIN = 0.1


#: The lab's camera heights above the floor, metres, and the largest roll, degrees.
CAMERA_HEIGHTS = (1.0, 2.5)
MAX_ROLL_DEG = 1.0

#: Relative jitter of the lab's camera distances, and of the azimuths (fraction of the spacing).
DISTANCE_JITTER = 0.10
AZIMUTH_JITTER = 0.15


# ------------------------------------------- the paper's identical cameras


@dataclass(frozen=True, eq=False)
class SimulatedCamera:
    """A virtual camera with known parameters (see the module docstring for conventions).

    Attributes
    ----------
    name : str
        The view label, ``"cam1"``, ``"cam2"``, ...
    model : str
        One of :data:`CAMERA_MODELS`: how :meth:`project` maps points to pixels.
    rotation : (3, 3) array
        World-to-camera rotation; its rows are the camera axes i (image x, to the
        right), j (image y, down) and k (viewing direction), det +1.
    position : (3,) array
        Camera centre in world metres.
    focal : float
        Focal length in pixels of the perspective model.
    principal_point : (2,) array
        Image of the optical axis in pixels: the image centre, ``((w - 1) / 2, (h - 1) / 2)``
        in OpenCV's convention (pixel centres at integer coordinates).
    image_size : (int, int)
        ``(width, height)`` in pixels.
    reference_point : (3,) array
        The world point (metres) the affine models are linearised about; every
        camera of :func:`place_cameras` looks at it.
    scale : float
        Pixels per metre of the affine models: ``focal / depth(reference_point)``
        for weak perspective (and, for information, perspective); one value common
        to all cameras for orthographic.

    """

    name: str
    model: str
    rotation: FloatArray
    position: FloatArray
    focal: float
    principal_point: FloatArray
    image_size: tuple[int, int]
    reference_point: FloatArray
    scale: float

    def __post_init__(self) -> None:
        check_choice(self.model, "model", CAMERA_MODELS)
        for name, shape in (
            ("rotation", (3, 3)),
            ("position", (3,)),
            ("principal_point", (2,)),
            ("reference_point", (3,)),
        ):
            value = np.array(getattr(self, name), dtype=np.float64)
            if value.shape != shape or not np.isfinite(value).all():
                raise InputError(
                    f"Expected `{name}` to be finite with shape {shape}, got shape {value.shape}."
                )
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "focal", check_positive(self.focal, "focal"))
        object.__setattr__(self, "scale", check_positive(self.scale, "scale"))
        width, height = self.image_size
        object.__setattr__(self, "image_size", (int(width), int(height)))

    @property
    def depth(self) -> float:
        """Depth of ``reference_point`` along the viewing direction k, metres."""
        return float(self.rotation[2] @ (self.reference_point - self.position))

    @property
    def affine_matrix(self) -> FloatArray:
        """(2, 4) array ``[A | b]`` of the affine models: ``u = A X + b``, X in metres.

        ``A = scale * R[:2]``; for a perspective camera this is the weak-perspective
        approximation about ``reference_point``.
        """
        a = self.scale * self.rotation[:2]
        b = _perspective(self, self.reference_point) - a @ self.reference_point
        return np.hstack([a, b[:, None]])

    def project(self, points: ArrayLike) -> FloatArray:
        """Project world points into the image with the camera's model.

        Parameters
        ----------
        points : (..., 3) array_like
            World coordinates in metres.

        Returns
        -------
        (..., 2) array
            Image coordinates in pixels (x right, y down, origin top-left). For the
            perspective model, points at or behind the camera centre give NaN.

        """
        points = np.asarray(points, dtype=np.float64)
        if points.shape[-1:] != (3,):
            raise InputError(f"Expected `points` to have shape (..., 3), got {points.shape}.")
        if self.model == "perspective":
            return _perspective(self, points)
        return points @ self.affine_matrix[:, :3].T + self.affine_matrix[:, 3]


def _perspective(camera: SimulatedCamera, points: FloatArray) -> FloatArray:
    """Pinhole projection (..., 3) metres -> (..., 2) pixels; NaN at or behind the centre."""
    local = (points - camera.position) @ camera.rotation.T
    depth = local[..., 2:]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = camera.focal * local[..., :2] / np.where(depth > 0, depth, np.nan)
    return uv + camera.principal_point


def _fit(half: FloatArray, extent: FloatArray) -> float:
    """Return the largest magnification that keeps ``extent`` inside the image's margin."""
    return float((1.0 - IMAGE_MARGIN) * np.min(half / np.maximum(extent, 1e-12)))


def look_at(position: FloatArray, target: FloatArray) -> FloatArray:
    """Return the level (no roll) rotation whose k axis points from ``position`` to ``target``.

    ``position`` and ``target`` are (3,) world points (Z up), not on one vertical line.
    The (3, 3) world-to-camera rotation's rows are i (horizontal, image x), j (image y,
    downwards) and k (the viewing direction).
    """
    k = target - position
    k /= np.linalg.norm(k)
    i = np.cross(k, [0.0, 0.0, 1.0])
    i /= np.linalg.norm(i)
    j = np.cross(k, i)
    return np.stack([i, j, k])


def place_cameras(
    n_views: int = 3,
    model: str = "weak-perspective",
    *,
    points: ArrayLike,
    image_size: tuple[int, int] = (640, 480),
    seed: int = 0,
    center_azimuth: float = 0.0,
) -> tuple[SimulatedCamera, ...]:
    """Place cameras around a subject as in a motion lab, each seeing all of ``points``.

    The rule, before a small seeded jitter (azimuth by up to a fifth of the
    spacing and at most 5 deg, height by 0.1 m, distance by 3 %):

    - every camera looks at the centroid ``c`` of ``points``, level (image x
      horizontal, no roll);
    - azimuths (seen from above, counter-clockwise from +X, about ``c``) are
      evenly spread over ``center_azimuth +- h`` with ``h = 45 + 15 (n_views - 2)``
      deg, at most 135 deg: +-45 for two views, -60 / 0 / +60 for three (the
      paper's left, centre and right views, from the subject's right to its
      left), the front and both sides for eight or more;
    - heights of 1.0 to 2.5 m above the floor and distances to ``c`` from ``d``
      to ``2 d``, ``d = max(3 m, 3 r)`` with ``r`` the largest distance of a point
      from ``c``, follow two interleaved low-discrepancy sequences, so that
      neighbouring cameras differ in height and distance (for the paper's motions:
      3-6 m for sitting and standing, about 8-17 m for walking);
    - all cameras have the same focal length (identical cameras, as in the
      paper): the largest at which the perspective and the weak-perspective images
      of ``points`` in every camera keep a margin of :data:`IMAGE_MARGIN` of the
      half-width and half-height of the image. The nearest cameras therefore fill
      their images and the weak-perspective scales ``focal / distance`` differ by
      up to a factor of two. The orthographic ``scale``, common to all cameras, is
      the largest with the same margin in every camera.

    The geometry and focal lengths do not depend on ``model``: changing the model
    only changes how the same cameras project.

    Parameters
    ----------
    n_views : int
        Number of cameras, 2 to 64.
    model : {"orthographic", "weak-perspective", "perspective"}
        The projection model of every camera.
    points : (..., 3) array_like
        World points in metres that every camera must see, e.g. the
        ``(n_frames, n_points, 3)`` output of :func:`~mvfactor.simulation.paper.human_motion`.
    image_size : (int, int)
        ``(width, height)`` of the images in pixels.
    seed : int
        Seed of the jitter.
    center_azimuth : float
        Azimuth in degrees of the middle of the fan of cameras: 0 in front of a
        subject facing +X, 90 on its left side.

    Returns
    -------
    tuple of SimulatedCamera, length n_views
        Named ``"cam1"``, ``"cam2"``, ... in order of increasing azimuth.

    Raises
    ------
    InputError
        For a bad argument.

    """
    n_views = check_count(n_views, "n_views", 2, MAX_VIEWS)
    check_choice(model, "model", CAMERA_MODELS)
    width, height = check_image_size(image_size)
    rng = np.random.default_rng(check_seed(seed))
    center_azimuth = check_finite(center_azimuth, "center_azimuth")
    world = np.asarray(points, dtype=np.float64)
    if world.ndim < 1 or world.shape[-1] != 3 or world.size == 0:
        raise InputError(f"Expected `points` to have shape (..., 3), got {world.shape}.")
    world = world.reshape(-1, 3)
    if not np.isfinite(world).all():
        raise InputError("Expected `points` to be finite.")
    target = world.mean(axis=0)
    radius = float(np.linalg.norm(world - target, axis=1).max())
    if radius == 0.0:
        raise InputError("Expected `points` to be spread out, got all points at one place.")

    index = np.arange(n_views)
    half_span = min(45.0 + 15.0 * (n_views - 2), 135.0)
    spacing = 2.0 * half_span / (n_views - 1)
    jitter = rng.uniform(-1.0, 1.0, size=(n_views, 3))
    azimuth = np.radians(
        center_azimuth - half_span + spacing * index + min(5.0, 0.2 * spacing) * jitter[:, 0]
    )
    golden = (math.sqrt(5.0) - 1.0) / 2.0
    heights = np.clip(1.0 + 1.5 * ((0.5 + golden * index) % 1.0) + 0.1 * jitter[:, 1], 1.0, 2.5)
    nearest = max(3.0, 3.0 * radius)
    distance = nearest * (1.0 + (0.2 + (math.sqrt(2.0) - 1.0) * index) % 1.0)
    distance *= 1.0 + 0.03 * jitter[:, 2]
    rise = np.clip(heights - target[2], -0.7 * distance, 0.7 * distance)
    across = np.sqrt(distance**2 - rise**2)
    positions = target + np.stack(
        [across * np.cos(azimuth), across * np.sin(azimuth), rise], axis=-1
    )

    return aimed_cameras(model, positions, distance, target, world, (width, height))


def aimed_cameras(
    model: str,
    positions: FloatArray,
    distances: FloatArray,
    target: FloatArray,
    world: FloatArray,
    image_size: tuple[int, int],
) -> tuple[SimulatedCamera, ...]:
    """Identical level cameras at ``positions`` looking at ``target``, all seeing ``world``.

    ``positions`` (n, 3) metres, ``distances`` (n,) their distances to ``target`` (the
    depths of the affine models' reference point), ``world`` (m, 3) the points every image
    must hold. The common focal length and the orthographic scale are the largest that
    keep :data:`IMAGE_MARGIN` free (see :func:`place_cameras`).
    """
    width, height = image_size
    half = np.array([width, height], dtype=np.float64) / 2.0
    rotations = [look_at(position, target) for position in positions]
    focal = common_scale = math.inf
    for rotation, position, depth in zip(rotations, positions, distances, strict=True):
        local = (world - position) @ rotation.T
        pinhole = local[:, :2] / local[:, 2:]  # perspective image at unit focal length
        flat = (world - target) @ rotation[:2].T  # orthographic image at unit scale
        extent = np.abs(np.vstack([pinhole, flat / depth])).max(axis=0)
        focal = min(focal, _fit(half, extent))
        common_scale = min(common_scale, _fit(half, np.abs(flat).max(axis=0)))
    return tuple(
        SimulatedCamera(
            name=f"cam{number}",
            model=model,
            rotation=rotation,
            position=position,
            focal=focal,
            principal_point=half - 0.5,  # OpenCV's centre: pixel centres at integers
            image_size=(width, height),
            reference_point=target,
            scale=common_scale if model == "orthographic" else focal / float(depth),
        )
        for number, (rotation, position, depth) in enumerate(
            zip(rotations, positions, distances, strict=True), start=1
        )
    )


def ring_cameras(
    n_views: int,
    points3d: ArrayLike,
    model: str = "weak-perspective",
    *,
    radius: float | None = None,
    radius_jitter: float = 0.05,
    elevation_deg: float = 10.0,
    height_jitter: float = 0.1,
    azimuth_jitter_deg: float = 5.0,
    start_azimuth_deg: float = 0.0,
    image_size: tuple[int, int] = (1920, 1080),
    seed: int = 0,
) -> tuple[SimulatedCamera, ...]:
    """Place cameras evenly in a ring around a subject, all aimed at its centre.

    The rule, before a small seeded jitter:

    - the centre ``c`` is the centroid of the finite points of ``points3d`` over all
      frames; every camera looks at it, level (image x horizontal, no roll);
    - camera ``v`` (0-based) stands at the azimuth ``start_azimuth_deg + 360 v /
      n_views`` degrees (seen from above, counter-clockwise from +X about ``c``: 0 in
      front of a subject facing +X, 90 on its left), jittered by
      U(-``azimuth_jitter_deg``, ``azimuth_jitter_deg``);
    - at ``radius * (1 + U(-radius_jitter, radius_jitter))`` from ``c`` (default
      radius ``max(3 m, 3 r)``, ``r`` the largest distance of a point from ``c``, as
      :func:`place_cameras`), ``elevation_deg`` above ``c`` as seen from
      it, the height then jittered by U(-``height_jitter``, ``height_jitter``) metres
      (and kept within 0.7 of the distance above or below ``c``);
    - the cameras are identical (:func:`place_cameras`' rule): the
      largest common focal length at which the perspective and the weak-perspective
      images of every point in every camera keep a margin of
      :data:`IMAGE_MARGIN` of the half-width and half-height, so
      the subject (or the whole walkway, for a walk) fills most of the limiting image
      dimension of the nearest camera. The orthographic scale is the largest common
      one with the same margin. The geometry does not depend on ``model``.

    Parameters
    ----------
    n_views : int
        Number of cameras, 3 to 64 (4 to 8 is the usual ring).
    points3d : (..., 3) array_like
        World points in metres (Z up) every camera must hold in its image, e.g. the
        ``(n_frames, n_points, 3)`` motion; NaN entries are ignored.
    model : {"orthographic", "weak-perspective", "perspective"}
        The projection model of every camera.
    radius : float, optional
        Nominal distance of the cameras from the centre, metres.
    radius_jitter : float
        Relative jitter of the distances, in [0, 0.5): the weak-perspective scales
        differ by as much.
    elevation_deg : float
        Nominal angle of the cameras above the centre, seen from it, -45 to 45 degrees.
    height_jitter : float
        Largest change of each camera's height, metres, non-negative.
    azimuth_jitter_deg : float
        Largest change of each azimuth, degrees, non-negative and less than half the
        spacing ``180 / n_views`` (so the cameras keep their order).
    start_azimuth_deg : float
        Nominal azimuth of the first camera, degrees.
    image_size : (int, int)
        ``(width, height)`` of the images in pixels.
    seed : int
        Seed of the jitter (one stream): same arguments, the same cameras.

    Returns
    -------
    tuple of SimulatedCamera, length n_views
        Named ``"cam1"``, ``"cam2"``, ... in order of increasing nominal azimuth.

    Raises
    ------
    InputError
        For a bad argument, or ``points3d`` without a finite point or all at one place.
    """
    n_views = check_count(n_views, "n_views", 3, MAX_VIEWS)
    check_choice(model, "model", CAMERA_MODELS)
    width, image_height = check_image_size(image_size)
    seed = check_seed(seed)
    world = np.asarray(points3d, dtype=np.float64)
    if world.ndim < 1 or world.shape[-1] != 3:
        raise InputError(f"Expected `points3d` to have shape (..., 3), got {world.shape}.")
    world = world.reshape(-1, 3)
    world = world[np.isfinite(world).all(axis=1)]
    if world.size == 0:
        raise InputError("Expected `points3d` to hold at least one finite point.")
    target = world.mean(axis=0)
    spread = float(np.linalg.norm(world - target, axis=1).max())
    if spread == 0.0:
        raise InputError("Expected `points3d` to be spread out, got all points at one place.")
    radius = max(3.0, 3.0 * spread) if radius is None else check_positive(radius, "radius")
    radius_jitter = check_fraction(radius_jitter, "radius_jitter")
    if radius_jitter >= 0.5:
        raise InputError(f"Expected `radius_jitter` to lie in [0, 0.5), got {radius_jitter}.")
    elevation = check_finite(elevation_deg, "elevation_deg")
    if not -45.0 <= elevation <= 45.0:
        raise InputError(f"Expected `elevation_deg` to lie in [-45, 45], got {elevation}.")
    height_jitter = check_non_negative(height_jitter, "height_jitter")
    azimuth_jitter = check_non_negative(azimuth_jitter_deg, "azimuth_jitter_deg")
    if azimuth_jitter >= 180.0 / n_views:
        raise InputError(
            f"Expected `azimuth_jitter_deg` below half the spacing of {n_views} cameras "
            f"({180.0 / n_views:g} deg), got {azimuth_jitter}."
        )
    start = check_finite(start_azimuth_deg, "start_azimuth_deg")

    jitter = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n_views, 3))
    azimuth = (start + 360.0 * np.arange(n_views) / n_views + azimuth_jitter * jitter[:, 0]) * _DEG
    distances = radius * (1.0 + radius_jitter * jitter[:, 1])
    rise = distances * math.sin(elevation * _DEG) + height_jitter * jitter[:, 2]
    rise = np.clip(rise, -0.7 * distances, 0.7 * distances)
    across = np.sqrt(distances**2 - rise**2)
    positions = target + np.stack(
        [across * np.cos(azimuth), across * np.sin(azimuth), rise], axis=-1
    )
    return aimed_cameras(model, positions, distances, target, world, (width, image_height))


# ------------------------------------------------ the lab's calibrated cameras


def _rolled_look_at(position: FloatArray, target: FloatArray, roll: float) -> FloatArray:
    """:func:`look_at`, then rolled by ``roll`` radians about the viewing direction."""
    i, j, k = look_at(position, target)
    c, s = math.cos(roll), math.sin(roll)
    return np.stack([c * i + s * j, -s * i + c * j, k])


def _rotation_vector(rotation: FloatArray) -> FloatArray:
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_matrix(rotation).as_rotvec(), dtype=np.float64)


@dataclass(frozen=True)
class LabRig:
    """The lab's camera rig: how many calibrated cameras, how far, and their lenses.

    Attributes
    ----------
    n_views : int
        Number of cameras, 2 to :data:`MAX_VIEWS`.
    distance : float
        Nominal distance in metres from the cameras to the point they look at.
    focal : float
        Nominal focal length in pixels.
    focal_spread : float
        Relative spread of the focal lengths, in [0, 1).
    principal_offset : float
        Largest offset in pixels of the principal point from the image centre, per
        axis, non-negative.
    k1_max : float
        Largest magnitude of the radial distortion k1, non-negative.
    image_size : (int, int)
        ``(width, height)`` of the images in pixels.
    k2_max, tangential_max : float
        Largest magnitudes of the radial distortion k2 and of the tangential p1, p2.
    """

    n_views: int
    distance: float
    focal: float
    focal_spread: float
    principal_offset: float
    k1_max: float
    image_size: tuple[int, int]
    k2_max: float = 0.0
    tangential_max: float = 0.0

    @classmethod
    def checked(
        cls,
        n_views: int,
        distance: float,
        focal: float,
        focal_spread: float,
        principal_offset: float,
        k1_max: float,
        image_size: tuple[int, int],
        k2_max: float = 0.0,
        tangential_max: float = 0.0,
    ) -> LabRig:
        """Check the arguments (k1 and k2 at most 0.5, p1 and p2 at most 0.05).

        Raises ``InputError`` naming the first bad argument.
        """
        n_views = check_count(n_views, "n_views", 2, MAX_VIEWS)
        distance = check_positive(distance, "distance")
        focal = check_positive(focal, "focal")
        focal_spread = check_fraction(focal_spread, "focal_spread")
        principal_offset = check_non_negative(principal_offset, "principal_offset")
        k1_max = check_non_negative(k1_max, "k1_max")
        if k1_max > 0.5:
            raise InputError(f"Expected `k1_max` to be at most 0.5, got {k1_max}.")
        k2_max = check_non_negative(k2_max, "k2_max")
        if k2_max > 0.5:
            raise InputError(f"Expected `k2_max` to be at most 0.5, got {k2_max}.")
        tangential_max = check_non_negative(tangential_max, "tangential_max")
        if tangential_max > 0.05:
            raise InputError(
                f"Expected `tangential_max` to be at most 0.05, got {tangential_max}."
            )
        size = check_image_size(image_size)
        return cls(
            n_views,
            distance,
            focal,
            focal_spread,
            principal_offset,
            k1_max,
            size,
            k2_max,
            tangential_max,
        )


def lab_cameras(
    rng: np.random.Generator, rig: LabRig, target: FloatArray
) -> tuple[CalibratedCamera, ...]:
    """Calibrated cameras of ``rig`` all around ``target`` (3,), in order of azimuth.

    The rule is :func:`mvfactor.simulation.simulate_lab`'s (its docstring gives it in
    full): azimuths over the full circle from a random start, jittered by
    :data:`AZIMUTH_JITTER` of the spacing; heights in :data:`CAMERA_HEIGHTS`, one per
    stratum in random order; distances ``distance * (1 + U(-DISTANCE_JITTER,
    DISTANCE_JITTER))`` metres from ``target``; a roll up to :data:`MAX_ROLL_DEG`;
    focal lengths ``focal * (1 + U(-focal_spread, focal_spread))`` pixels, principal
    points ``principal_offset`` pixels about the image centre, k1 within ``k1_max``,
    k2 within ``k2_max`` and p1, p2 within ``tangential_max`` (drawn only when
    non-zero). All the draws come from ``rng``, in a fixed order.
    """
    n_views, distance, focal = rig.n_views, rig.distance, rig.focal
    focal_spread, principal_offset = rig.focal_spread, rig.principal_offset
    k1_max, k2_max, tangential_max = rig.k1_max, rig.k2_max, rig.tangential_max
    image_size = rig.image_size
    spacing = 2.0 * math.pi / n_views
    azimuth = (
        rng.uniform(0.0, 2.0 * math.pi)
        + spacing * np.arange(n_views)
        + AZIMUTH_JITTER * spacing * rng.uniform(-1.0, 1.0, n_views)
    )
    low, high = CAMERA_HEIGHTS
    # One height per stratum of [low, high], in shuffled order: neighbours differ.
    strata = rng.permutation(n_views)
    heights = low + (high - low) * (strata + rng.uniform(0.0, 1.0, n_views)) / n_views
    distances = distance * (1.0 + DISTANCE_JITTER * rng.uniform(-1.0, 1.0, n_views))
    rolls = MAX_ROLL_DEG * _DEG * rng.uniform(-1.0, 1.0, n_views)
    focals = focal * (1.0 + focal_spread * rng.uniform(-1.0, 1.0, n_views))
    offsets = principal_offset * rng.uniform(-1.0, 1.0, (n_views, 2))
    k1 = k1_max * rng.uniform(-1.0, 1.0, n_views)
    # drawn only when asked, so that the default cameras stay those of earlier versions
    k2 = k2_max * rng.uniform(-1.0, 1.0, n_views) if k2_max else np.zeros(n_views)
    tangential = (
        tangential_max * rng.uniform(-1.0, 1.0, (n_views, 2))
        if tangential_max
        else np.zeros((n_views, 2))
    )
    width, height = image_size
    centre = np.array([(width - 1) / 2.0, (height - 1) / 2.0])
    cameras = []
    for number in range(n_views):
        limit = 0.7 * distances[number]  # at most 44 deg up or down, for short distances
        rise = float(np.clip(heights[number] - target[2], -limit, limit))
        across = math.sqrt(distances[number] ** 2 - rise**2)
        position = target + np.array(
            [across * math.cos(azimuth[number]), across * math.sin(azimuth[number]), rise]
        )
        rotation = _rolled_look_at(position, target, float(rolls[number]))
        cx, cy = centre + offsets[number]
        cameras.append(
            CalibratedCamera(
                name=f"cam{number + 1}",
                size=(width, height),
                matrix=np.array(
                    [[focals[number], 0.0, cx], [0.0, focals[number], cy], [0.0, 0.0, 1.0]]
                ),
                distortions=np.array([k1[number], k2[number], *tangential[number]]),
                rotation=_rotation_vector(rotation),
                translation=-rotation @ position,
            )
        )
    return tuple(cameras)
