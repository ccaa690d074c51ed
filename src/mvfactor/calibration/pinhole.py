r"""The pinhole camera model of the self-calibration, as arrays (one row per camera).

    (x, y, z) = R_f X + t_f,   x' = x / z,  y' = y / z,  r^2 = x'^2 + y'^2
    g = 1 + k1 r^2 + k2 r^4 + k3 r^6
    x'' = x' g + 2 p1 x' y' + p2 (r^2 + 2 x'^2),   y'' = y' g + p1 (r^2 + 2 y'^2) + 2 p2 x' y'
    u = f_f (x'' + s_f y'') + c_x,   v = f_f a_f y'' + c_y

OpenCV's model (``cv2.projectPoints`` with distortion k1, k2, p1, p2, k3), and the pixel
aspect ratio a = f_y / f_x and skew s = K[0, 1] / f_x of MATLAB's and Bouguet's camera
calibration (OpenCV's has none: a = 1, s = 0 by default); the cameras are returned as
:class:`~mvfactor.io.calibration.CalibratedCamera`, whose ``matrix`` K carries them.
:class:`Intrinsics` says which of the intrinsic parameters the bundle adjustment
estimates (``distortion``: which of OpenCV's coefficients, named by them in OpenCV's
order: ``"k1"``, ``"k1k2"``, ``"k1k2p1p2"``, ``"k1k2p1p2k3"``);
:func:`observation_jacobian` gives each observation's derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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

#: ``--distortion``: the distortion coefficients estimated, by name -> their indices in
#: OpenCV's vector (k1, k2, p1, p2, k3); the others are 0.
DISTORTION_TERMS: dict[str, tuple[int, ...]] = {
    "none": (),
    "k1": (0,),
    "k1k2": (0, 1),
    "k1k2p1p2": (0, 1, 2, 3),
    "k1k2p1p2k3": (0, 1, 2, 3, 4),
}
#: ``"auto"``: the data choose among the others (:mod:`mvfactor.calibration.selection`).
AUTO = "auto"
DISTORTION_MODELS = (*DISTORTION_TERMS, AUTO)
#: The names of OpenCV's distortion coefficients, in its order.
COEFFICIENT_NAMES = ("k1", "k2", "p1", "p2", "k3")


@dataclass(frozen=True)
class Intrinsics:
    """Which intrinsic parameters the bundle adjustment estimates.

    Attributes
    ----------
    distortion : {"none", "k1", "k1k2", "k1k2p1p2", "k1k2p1p2k3", "auto"}
        The distortion coefficients estimated, named as OpenCV's (k1, k2 radial, p1, p2
        tangential, k3 radial); the others are 0. ``"auto"``: chosen by the data (the
        simplest model whose richer neighbours neither lower the cost significantly nor
        stay well determined; see :func:`mvfactor.calibration.selfcal.self_calibrate`).
    shared : bool or "auto"
        One focal length (and principal point offset and distortion) for all cameras --
        identical cameras -- instead of one per camera. ``"auto"``: shared by cameras of
        one image size unless one per camera lowers the robust cost significantly (the
        test of ``distortion="auto"``; :func:`mvfactor.calibration.selfcal.self_calibrate`).
    principal_point : bool or "auto"
        Estimate the principal points; otherwise they stay at the start (the image
        centre when the image size is known). ``"auto"``: estimated when the data
        determine them (as ``distortion="auto"``).
    aspect : bool
        Estimate the pixel aspect ratio f_y / f_x (otherwise kept, 1 from the start).
    skew : bool
        Estimate the skew K[0, 1] / f_x (otherwise kept, 0 from the start). OpenCV's
        model has neither; MATLAB's and Bouguet's calibrations have both.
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
    shared: bool | str = False
    principal_point: bool | str = False
    keypoint_offsets_px: float | None = None
    fixed: bool = False
    aspect: bool = False
    skew: bool = False

    def __post_init__(self) -> None:
        if self.distortion not in DISTORTION_MODELS:
            raise InputError(
                f"Expected `distortion` to be one of {', '.join(DISTORTION_MODELS)}, "
                f"got {self.distortion!r}."
            )
        if self.fixed and (
            self.distortion != "none"
            or self.shared is True
            or self.principal_point
            or self.aspect
            or self.skew
        ):
            raise InputError(
                "Known intrinsics (`fixed`) leave nothing to estimate: expected no "
                "distortion model, shared intrinsics, principal point, aspect or skew to refine."
            )
        if not (isinstance(self.shared, bool | np.bool_) or self.shared == AUTO):
            raise InputError(
                f"Expected `shared` to be True, False or 'auto', got {self.shared!r}."
            )
        if not (isinstance(self.principal_point, bool | np.bool_) or self.principal_point == AUTO):
            raise InputError(
                "Expected `principal_point` to be True, False or 'auto', got "
                f"{self.principal_point!r}."
            )

    @property
    def terms(self) -> tuple[int, ...]:
        """Indices of the estimated coefficients in OpenCV's (k1, k2, p1, p2, k3)."""
        if self.distortion == AUTO:
            raise ValueError("distortion='auto' has no terms until the data chose them")
        return DISTORTION_TERMS[self.distortion]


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
    distortion : (F, 5) array
        OpenCV's distortion coefficients k1, k2, p1, p2, k3 (an (F, 4) array is taken as
        k3 = 0, as OpenCV does).
    aspect : (F,) array, optional
        Pixel aspect ratio f_y / f_x; default 1 (square pixels).
    skew : (F,) array, optional
        Skew K[0, 1] / f_x; default 0.

    """

    rotations: FloatArray
    translations: FloatArray
    focal: FloatArray
    principal: FloatArray
    distortion: FloatArray
    aspect: FloatArray = field(default_factory=lambda: np.ones(0))
    skew: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        coefficients = np.asarray(self.distortion, dtype=np.float64)
        if coefficients.ndim != 2 or coefficients.shape[1] not in (4, 5):
            raise ValueError(f"distortion must be (F, 4) or (F, 5), got {coefficients.shape}")
        if coefficients.shape[1] == 4:
            coefficients = np.column_stack([coefficients, np.zeros(len(coefficients))])
        object.__setattr__(self, "distortion", coefficients)
        n_views = len(self.focal)
        for name, default in (("aspect", 1.0), ("skew", 0.0)):
            values = np.asarray(getattr(self, name), dtype=np.float64)
            object.__setattr__(
                self, name, np.full(n_views, default) if values.size == 0 else values
            )

    @property
    def matrices(self) -> FloatArray:
        """(F, 3, 3) intrinsic matrices K."""
        k = np.zeros((len(self.focal), 3, 3))
        k[:, 0, 0] = self.focal
        k[:, 0, 1] = self.focal * self.skew
        k[:, 1, 1] = self.focal * self.aspect
        k[:, :2, 2] = self.principal
        k[:, 2, 2] = 1.0
        return k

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
                self.matrices.reshape(shape + (3, 3)),
                self.distortion.reshape(shape + (5,)),
            )
        local = np.einsum("nij,nj->ni", self.rotations[camera_index], points)
        local += self.translations[camera_index]
        return _distort(local, self.matrices[camera_index], self.distortion[camera_index])

    def centres(self) -> FloatArray:
        """(F, 3) camera centres ``-R_f^T t_f``."""
        return -np.einsum("fji,fj->fi", self.rotations, self.translations)

    def to_cameras(
        self, names: tuple[str, ...], sizes: list[tuple[int, int]]
    ) -> tuple[CalibratedCamera, ...]:
        """Return the cameras as CalibratedCamera (OpenCV's conventions), one size each."""
        from scipy.spatial.transform import Rotation

        rotvecs = Rotation.from_matrix(self.rotations).as_rotvec()
        matrices = self.matrices
        return tuple(
            CalibratedCamera(
                name=name,
                size=sizes[f],
                matrix=matrices[f],
                distortions=self.distortion[f].copy()
                if self.distortion[f, 4] != 0
                else self.distortion[f, :4].copy(),
                rotation=rotvecs[f],
                translation=self.translations[f],
            )
            for f, name in enumerate(names)
        )


def _distort(local: FloatArray, matrix: FloatArray, coefficients: FloatArray) -> FloatArray:
    """Camera coordinates (..., 3) -> pixels (..., 2); NaN at or behind the camera.

    ``matrix`` (..., 3, 3): K (upper triangular); ``coefficients`` (..., 5): k1, k2, p1,
    p2, k3; both broadcast against the points.
    """
    z = local[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = np.where(z > 0, 1.0 / z, np.nan)
    x = local[..., 0] * inverse
    y = local[..., 1] * inverse
    k1, k2, p1, p2, k3 = np.moveaxis(coefficients, -1, 0)
    r2 = x * x + y * y
    gain = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xy = 2.0 * x * y
    xd = x * gain + p1 * xy + p2 * (r2 + 2.0 * x * x)
    yd = y * gain + p1 * (r2 + 2.0 * y * y) + p2 * xy
    u = matrix[..., 0, 0] * xd + matrix[..., 0, 1] * yd + matrix[..., 0, 2]
    v = matrix[..., 1, 1] * yd + matrix[..., 1, 2]
    return np.stack([u, v], axis=-1)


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
    terms: int | tuple[int, ...],
    aspect: bool = False,
    skew: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """Return the Jacobians of each observation's pixel: camera side and point side.

    Shapes (m, 2, 6 + n_intr) and (m, 2, 3).

    Camera-side columns: rotation increment w (``R <- exp([w]x) R``), translation, then log
    focal length f_x, principal point (if ``n_pp``), the distortion coefficients
    ``terms``: indices into OpenCV's (k1, k2, p1, p2, k3), in that order (an int n: the
    first n, i.e. k1 (, k2)), then the aspect ratio and the skew if asked for.
    """
    terms = tuple(range(terms)) if isinstance(terms, int) else terms
    rot = cams.rotations[view]
    rotated = np.einsum("mij,mj->mi", rot, points)
    local = rotated + cams.translations[view]
    inv_z = 1.0 / local[:, 2]
    x = local[:, 0] * inv_z
    y = local[:, 1] * inv_z
    r2 = x * x + y * y
    k1, k2, p1, p2, k3 = cams.distortion[view].T
    f = cams.focal[view]
    a = cams.aspect[view]
    s = cams.skew[view]
    gain = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    slope = k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3)  # d gain / d r2
    xy2 = 2.0 * x * y
    xd = x * gain + p1 * xy2 + p2 * (r2 + 2.0 * x * x)
    yd = y * gain + p1 * (r2 + 2.0 * y * y) + p2 * xy2
    # d(u, v) / d(x'', y''), then d(x'', y'') / d(x, y)
    pixel = np.zeros((len(view), 2, 2))
    pixel[:, 0, 0] = f
    pixel[:, 0, 1] = f * s
    pixel[:, 1, 1] = f * a
    cross = 2.0 * (x * y * slope + p1 * x + p2 * y)
    dd_dxy = np.empty((len(view), 2, 2))
    dd_dxy[:, 0, 0] = gain + 2.0 * x * x * slope + 2.0 * p1 * y + 6.0 * p2 * x
    dd_dxy[:, 0, 1] = cross
    dd_dxy[:, 1, 0] = cross
    dd_dxy[:, 1, 1] = gain + 2.0 * y * y * slope + 6.0 * p1 * y + 2.0 * p2 * x
    duv_dxy = np.einsum("mij,mjk->mik", pixel, dd_dxy)
    dxy_dlocal = np.zeros((len(view), 2, 3))
    dxy_dlocal[:, 0, 0] = inv_z
    dxy_dlocal[:, 1, 1] = inv_z
    dxy_dlocal[:, 0, 2] = -x * inv_z
    dxy_dlocal[:, 1, 2] = -y * inv_z
    d_local = np.einsum("mij,mjk->mik", duv_dxy, dxy_dlocal)  # (m, 2, 3)
    n_intr = 1 + n_pp + len(terms) + int(aspect) + int(skew)
    jc = np.empty((len(view), 2, 6 + n_intr))
    jc[:, :, :3] = -np.einsum("mij,mjk->mik", d_local, _skew(rotated))
    jc[:, :, 3:6] = d_local
    jc[:, 0, 6] = f * (xd + s * yd)
    jc[:, 1, 6] = f * a * yd
    if n_pp:
        jc[:, :, 7:9] = np.eye(2)
    # d(x'', y'') / d coefficient, for k1, k2, p1, p2, k3
    partials = {
        0: (x * r2, y * r2),
        1: (x * r2 * r2, y * r2 * r2),
        2: (xy2, r2 + 2.0 * y * y),
        3: (r2 + 2.0 * x * x, xy2),
        4: (x * r2**3, y * r2**3),
    }
    column = 7 + n_pp
    for term in terms:
        dx, dy = partials[term]
        jc[:, 0, column] = f * (dx + s * dy)
        jc[:, 1, column] = f * a * dy
        column += 1
    if aspect:
        jc[:, 0, column] = 0.0
        jc[:, 1, column] = f * yd
        column += 1
    if skew:
        jc[:, 0, column] = f * yd
        jc[:, 1, column] = 0.0
    jp = np.einsum("mij,mjk->mik", d_local, rot)
    return jc, jp
