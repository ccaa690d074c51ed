r"""The pinhole camera model of the self-calibration, as arrays (one row per camera).

    (x, y, z) = R_f X + t_f,   x' = x / z,  y' = y / z,  r^2 = x'^2 + y'^2
    u = f_f x' (1 + k1 r^2 + k2 r^4) + c_x,   v = f_f y' (1 + k1 r^2 + k2 r^4) + c_y

OpenCV's model with square pixels, no skew and no tangential distortion; the cameras are
returned as :class:`~mvfactor.io.calibration.CalibratedCamera`. :class:`Intrinsics` says
which of the intrinsic parameters the bundle adjustment estimates;
:func:`observation_jacobian` gives each observation's derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera

__all__ = [
    "DISTORTION_MODELS",
    "Intrinsics",
    "PinholeParameters",
    "observation_jacobian",
    "rotate",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

#: ``--distortion``: the radial coefficients estimated.
DISTORTION_MODELS = ("none", "k1", "k1k2")
N_RADIAL = {"none": 0, "k1": 1, "k1k2": 2}


@dataclass(frozen=True)
class Intrinsics:
    """Which intrinsic parameters the bundle adjustment estimates.

    Attributes
    ----------
    distortion : {"none", "k1", "k1k2"}
        Radial distortion coefficients estimated (the others are 0).
    shared : bool
        One focal length (and principal point offset and distortion) for all cameras --
        identical cameras -- instead of one per camera.
    principal_point : bool
        Estimate the principal points; otherwise they stay at the start (the image
        centre when the image size is known).
    keypoint_offsets_px : float or None
        Also estimate, per camera and point, a constant 2-D offset of the detections (a
        detector's view-dependent bias: a hip seen from the front and from the side),
        with a Gaussian prior of this standard deviation in pixels; None: no offsets.
    fixed : bool
        Known intrinsics: no intrinsic parameter is estimated, the focal lengths,
        principal points and distortion stay those of the start (only the poses and the
        points move). Excludes the three options above.

    """

    distortion: str = "none"
    shared: bool = False
    principal_point: bool = False
    keypoint_offsets_px: float | None = None
    fixed: bool = False

    def __post_init__(self) -> None:
        if self.distortion not in DISTORTION_MODELS:
            raise InputError(
                f"Expected `distortion` to be one of {', '.join(DISTORTION_MODELS)}, "
                f"got {self.distortion!r}."
            )
        if self.fixed and (self.distortion != "none" or self.shared or self.principal_point):
            raise InputError(
                "Known intrinsics (`fixed`) leave nothing to estimate: expected no "
                "distortion model, shared intrinsics or principal point to refine."
            )


@dataclass(frozen=True, eq=False)
class PinholeParameters:
    """Pinhole cameras as arrays, one row per camera (the bundle adjustment's state).

    Attributes
    ----------
    rotations : (F, 3, 3) array
        World-to-camera rotations R_f.
    translations : (F, 3) array
        ``X_cam = R_f X + t_f``.
    focal : (F,) array
        Focal lengths, pixels.
    principal : (F, 2) array
        Principal points, pixels.
    radial : (F, 2) array
        k1, k2.

    """

    rotations: FloatArray
    translations: FloatArray
    focal: FloatArray
    principal: FloatArray
    radial: FloatArray

    def project(self, points: FloatArray, camera_index: IntArray | None = None) -> FloatArray:
        """Project points: (F, n, 3) or (n, 3) -> pixels (F, n, 2).

        With ``camera_index`` (n,), point n is projected by camera ``camera_index[n]`` only
        and the result is (n, 2).
        """
        if camera_index is None:
            local = np.einsum("fij,...nj->f...ni", self.rotations, points)
            local = local + self.translations.reshape((-1,) + (1,) * (local.ndim - 2) + (3,))
            shape = (-1,) + (1,) * (local.ndim - 2)
            return _distort(
                local,
                self.focal.reshape(shape),
                self.principal.reshape(shape + (2,)),
                self.radial[:, 0].reshape(shape),
                self.radial[:, 1].reshape(shape),
            )
        local = np.einsum("nij,nj->ni", self.rotations[camera_index], points)
        local += self.translations[camera_index]
        return _distort(
            local,
            self.focal[camera_index],
            self.principal[camera_index],
            self.radial[camera_index, 0],
            self.radial[camera_index, 1],
        )

    def centres(self) -> FloatArray:
        """(F, 3) camera centres ``-R_f^T t_f``."""
        return -np.einsum("fji,fj->fi", self.rotations, self.translations)

    def to_cameras(
        self, names: tuple[str, ...], sizes: list[tuple[int, int]]
    ) -> tuple[CalibratedCamera, ...]:
        """Return the cameras as CalibratedCamera (OpenCV's conventions), one size each."""
        from scipy.spatial.transform import Rotation

        rotvecs = Rotation.from_matrix(self.rotations).as_rotvec()
        return tuple(
            CalibratedCamera(
                name=name,
                size=sizes[f],
                matrix=np.array(
                    [
                        [self.focal[f], 0.0, self.principal[f, 0]],
                        [0.0, self.focal[f], self.principal[f, 1]],
                        [0.0, 0.0, 1.0],
                    ]
                ),
                distortions=np.array([self.radial[f, 0], self.radial[f, 1], 0.0, 0.0]),
                rotation=rotvecs[f],
                translation=self.translations[f],
            )
            for f, name in enumerate(names)
        )


def _distort(
    local: FloatArray,
    focal: FloatArray,
    principal: FloatArray,
    k1: FloatArray,
    k2: FloatArray,
) -> FloatArray:
    """Camera coordinates (..., 3) -> pixels (..., 2); NaN at or behind the camera."""
    z = local[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = np.where(z > 0, 1.0 / z, np.nan)
    x = local[..., 0] * inverse
    y = local[..., 1] * inverse
    r2 = x * x + y * y
    gain = focal * (1.0 + r2 * (k1 + r2 * k2))
    return np.stack([gain * x, gain * y], axis=-1) + principal


def rotate(rotations: FloatArray, increments: FloatArray) -> FloatArray:
    """``exp([w]x) R`` for each camera."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_rotvec(increments).as_matrix() @ rotations)


def _skew(a: FloatArray) -> FloatArray:
    """(..., 3) -> (..., 3, 3) cross-product matrices [a]x."""
    zero = np.zeros(a.shape[:-1])
    return np.stack(
        [
            np.stack([zero, -a[..., 2], a[..., 1]], axis=-1),
            np.stack([a[..., 2], zero, -a[..., 0]], axis=-1),
            np.stack([-a[..., 1], a[..., 0], zero], axis=-1),
        ],
        axis=-2,
    )


def observation_jacobian(
    cams: PinholeParameters,
    points: FloatArray,
    view: IntArray,
    n_pp: int,
    n_radial: int,
) -> tuple[FloatArray, FloatArray]:
    """Return the Jacobians of each observation's pixel: camera side and point side.

    Shapes (m, 2, 6 + n_intr) and (m, 2, 3).

    Camera-side columns: rotation increment w (``R <- exp([w]x) R``), translation, then log
    focal length, principal point (if estimated), k1 (, k2).
    """
    rot = cams.rotations[view]
    rotated = np.einsum("mij,mj->mi", rot, points)
    local = rotated + cams.translations[view]
    inv_z = 1.0 / local[:, 2]
    x = local[:, 0] * inv_z
    y = local[:, 1] * inv_z
    r2 = x * x + y * y
    k1 = cams.radial[view, 0]
    k2 = cams.radial[view, 1]
    f = cams.focal[view]
    gain = 1.0 + r2 * (k1 + r2 * k2)
    slope = k1 + 2.0 * k2 * r2  # d gain / d r2
    # d(u, v) / d(x, y)
    duv_dxy = np.empty((len(view), 2, 2))
    duv_dxy[:, 0, 0] = f * (gain + 2.0 * x * x * slope)
    duv_dxy[:, 0, 1] = f * 2.0 * x * y * slope
    duv_dxy[:, 1, 0] = duv_dxy[:, 0, 1]
    duv_dxy[:, 1, 1] = f * (gain + 2.0 * y * y * slope)
    dxy_dlocal = np.zeros((len(view), 2, 3))
    dxy_dlocal[:, 0, 0] = inv_z
    dxy_dlocal[:, 1, 1] = inv_z
    dxy_dlocal[:, 0, 2] = -x * inv_z
    dxy_dlocal[:, 1, 2] = -y * inv_z
    d_local = np.einsum("mij,mjk->mik", duv_dxy, dxy_dlocal)  # (m, 2, 3)
    n_intr = 1 + n_pp + n_radial
    jc = np.empty((len(view), 2, 6 + n_intr))
    jc[:, :, :3] = -np.einsum("mij,mjk->mik", d_local, _skew(rotated))
    jc[:, :, 3:6] = d_local
    jc[:, 0, 6] = f * x * gain
    jc[:, 1, 6] = f * y * gain
    if n_pp:
        jc[:, :, 7:9] = np.eye(2)
    if n_radial:
        jc[:, 0, 7 + n_pp] = f * x * r2
        jc[:, 1, 7 + n_pp] = f * y * r2
    if n_radial > 1:
        jc[:, 0, 8 + n_pp] = f * x * r2 * r2
        jc[:, 1, 8 + n_pp] = f * y * r2 * r2
    jp = np.einsum("mij,mjk->mik", d_local, rot)
    return jc, jp
