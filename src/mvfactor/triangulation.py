r"""Triangulation of 2-D keypoints seen by several calibrated cameras.

The cameras are :class:`~mvfactor.io.calibration.CalibratedCamera` objects (OpenCV's
pinhole or fisheye model, as in anipose and Pose2Sim). For every (frame, point) seen by at
least two views, :func:`triangulate`

1. undistorts the pixels to normalised image coordinates ``(x / z, y / z)``
   (:func:`undistort_pixels`, the inverse of :meth:`CalibratedCamera.project`, as
   ``cv2.undistortPoints``);
2. solves the linear triangulation: with ``P = [R | t]`` the camera's 3 x 4 matrix, rows
   ``P1, P2, P3``, each view gives two equations ``(x P3 - P1) . (X, 1) = 0`` and
   ``(y P3 - P2) . (X, 1) = 0``, weighted by confidence times the squared focal length;
   their least-squares solution is that of a 3 x 3 system ``A X = b`` per point;
3. refines each point by ``refine_steps`` Gauss-Newton steps on the reprojection error in
   normalised coordinates times the focal length (pixels, up to the distortion), with
   Huber weights (threshold :data:`HUBER_PX` pixels) when ``robust``, so that one gross
   detection error moves the point little.

Everything is vectorised over points: the per-point 3 x 3 systems are assembled as one
matrix product (their entries are linear in a few per-view coefficients) and solved in
closed form (the symmetric adjugate), which is several times faster than
``np.linalg.solve`` on a stack of 3 x 3 matrices and tells the singular ones (a relative
determinant below 1e-10) from the others. Points are processed in blocks of a few
thousand: the intermediate arrays stay in the processor's cache, and a multi-threaded BLAS
runs the small matrix products on one thread (threading them is slower, by far on a busy
machine).

A point is NaN when fewer than two views see it (with a positive weight), when its system
is singular (rays nearly parallel), or when the solution is not in front of every camera
that sees it.

:func:`triangulate_normalised` is the same solver for coordinates that are already
undistorted and for any 3 x 4 matrices ``[R | t]``; :func:`reprojection_errors` measures
a result in pixels with the full camera model.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor import progress
from mvfactor.affine.overlap.start import RAYLEIGH_MEDIAN
from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera, as_cameras
from mvfactor.people.layout import people_of_points
from mvfactor.point_uncertainty import PointUncertainty, given_camera_uncertainty
from mvfactor.result import Reconstruction
from mvfactor.tracks import Tracks, as_tracks, check_image_extent, observation_weights
from mvfactor.vocabulary import UNITS, ambiguities

__all__ = [
    "HUBER_PX",
    "projection_matrices",
    "reconstruct_with_cameras",
    "reprojection_errors",
    "triangulate",
    "triangulated_reconstruction",
    "triangulate_normalised",
    "undistort_pixels",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

HUBER_PX = 5.0
"""Huber threshold of the robust refinement, in pixels: larger residuals get weight
``HUBER_PX / residual``."""

#: Points per block of undistortion; the solver works on sub-blocks whose largest matrix
#: product (6 x 4 n_views x points) has at most ``_PRODUCT`` multiply-adds.
_BLOCK = 32768
_PRODUCT = 400_000
#: The undistortion stops when no coordinate moved more than this (normalised units).
_TOLERANCE = 1e-12
#: At most this many undistortion iterations; a point still moving by more than
#: ``_UNCONVERGED`` after them (a distortion that cannot be inverted there) is NaN.
_MAX_ITERATIONS = 50
_UNCONVERGED = 1e-9
#: A 3 x 3 system whose determinant is below this fraction of the product of its
#: diagonal (Hadamard's bound) is singular.
_SINGULAR = 1e-10
#: Entries (i, j) of a symmetric 3 x 3 matrix, in the order of the solver's rows.
_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


# ---------------------------------------------------------------------------------------------
# Undistortion


class _Undistorter:
    """Pixels to normalised coordinates for one camera (K and the distortion inverted)."""

    def __init__(self, camera: CalibratedCamera) -> None:
        self.kinv = np.linalg.inv(camera.matrix)
        self.fisheye = camera.fisheye
        k = camera.distortions
        self.k = np.zeros(5)
        self.k[: len(k)] = k
        self.distorted = bool(np.any(k != 0))

    def __call__(self, u: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        m = self.kinv
        xd = m[0, 0] * u + m[0, 1] * v + m[0, 2] if m[0, 1] != 0 else m[0, 0] * u + m[0, 2]
        yd = m[1, 0] * u + m[1, 1] * v + m[1, 2] if m[1, 0] != 0 else m[1, 1] * v + m[1, 2]
        if m[2, 0] != 0 or m[2, 1] != 0 or m[2, 2] != 1:
            w = m[2, 0] * u + m[2, 1] * v + m[2, 2]
            xd = xd / w
            yd = yd / w
        if self.fisheye:
            return self._fisheye(xd, yd)
        if not self.distorted:
            return xd, yd
        return self._pinhole(xd, yd)

    def _pinhole(self, x0: FloatArray, y0: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Invert OpenCV's radial-tangential model by fixed-point iteration (as OpenCV)."""
        k1, k2, p1, p2, k3 = (float(c) for c in self.k)
        tangential = p1 != 0 or p2 != 0
        x, y = x0, y0
        x_prev, y_prev = x, y
        change = math.inf
        for _ in range(_MAX_ITERATIONS):
            x2 = x * x
            y2 = y * y
            r2 = x2 + y2
            inverse = r2 * k3 if k3 else np.zeros_like(r2)
            inverse += k2
            inverse *= r2
            inverse += k1
            inverse *= r2
            inverse += 1.0
            np.divide(1.0, inverse, out=inverse)
            if tangential:
                xy = x * y
                x_new = x2 + x2
                x_new += r2
                x_new *= p2
                x_new += (2.0 * p1) * xy
                np.subtract(x0, x_new, out=x_new)
                y_new = y2 + y2
                y_new += r2
                y_new *= p1
                y_new += (2.0 * p2) * xy
                np.subtract(y0, y_new, out=y_new)
                x_new *= inverse
                y_new *= inverse
            else:
                x_new = x0 * inverse
                y_new = y0 * inverse
            x_prev, y_prev = x, y
            x, y = x_new, y_new
            change = max(
                float(np.fmax.reduce(np.abs(x - x_prev), axis=None, initial=0.0)),
                float(np.fmax.reduce(np.abs(y - y_prev), axis=None, initial=0.0)),
            )
            if not change > _TOLERANCE:
                break
        r2 = x * x + y * y
        bad = ~(1.0 + r2 * (k1 + r2 * (k2 + r2 * k3)) > 0)  # NaN too
        if change > _UNCONVERGED:
            bad |= (np.abs(x - x_prev) > _UNCONVERGED) | (np.abs(y - y_prev) > _UNCONVERGED)
        if bad.any():
            x = np.where(bad, np.nan, x)
            y = np.where(bad, np.nan, y)
        return x, y

    def _fisheye(self, xd: FloatArray, yd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Invert ``theta_d = theta (1 + k1 theta^2 + ... + k4 theta^8)`` by Newton."""
        k1, k2, k3, k4 = (float(c) for c in self.k[:4])
        theta_d = np.sqrt(xd * xd + yd * yd)
        theta = step = theta_d
        change = 0.0
        if self.distorted:
            for _ in range(_MAX_ITERATIONS):
                t2 = theta * theta
                f = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - theta_d
                slope = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)))
                step = f / slope
                theta = theta - step
                change = float(np.fmax.reduce(np.abs(step), axis=None, initial=0.0))
                if not change > _TOLERANCE:
                    break
        bad = ~((theta >= 0) & (theta < 0.5 * math.pi))  # NaN too
        if change > _UNCONVERGED:
            bad |= np.abs(step) > _UNCONVERGED
        positive = theta_d > 0
        scale = np.where(positive, np.tan(theta) / np.where(positive, theta_d, 1.0), 1.0)
        scale[bad] = np.nan
        return xd * scale, yd * scale


def undistort_pixels(camera: CalibratedCamera, pixels: ArrayLike) -> FloatArray:
    """Return the normalised image coordinates ``(x / z, y / z)`` of pixels.

    The inverse of :meth:`CalibratedCamera.project`: K is inverted, then the distortion,
    by fixed-point iteration as in ``cv2.undistortPoints`` (by Newton's method on
    ``theta_d(theta)`` for a fisheye camera, as ``cv2.fisheye.undistortPoints``), iterated
    until no point moves by more than 1e-12 (at most 50 iterations) rather than OpenCV's
    fixed five. Without distortion, only K is inverted. A skewed K is inverted in full
    (OpenCV ignores the skew; calibrations have none).

    Parameters
    ----------
    camera : CalibratedCamera
        The camera that took the pixels.
    pixels : (..., 2) array_like
        Pixel coordinates (x right, y down); NaN where missing.

    Returns
    -------
    (..., 2) ndarray of float64
        Normalised coordinates. NaN (both coordinates) for a pixel with a NaN coordinate
        and for a pixel the distortion model cannot reach (where the iteration does not
        converge).

    Raises
    ------
    InputError
        If ``camera`` is not a CalibratedCamera or ``pixels`` not an array of shape
        (..., 2).

    """
    if not isinstance(camera, CalibratedCamera):
        raise InputError(
            f"Expected `camera` to be a CalibratedCamera, got {type(camera).__name__}."
        )
    try:
        uv = np.asarray(pixels, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Expected `pixels` to be an array of numbers: {exc}.") from None
    if uv.ndim == 0 or uv.shape[-1] != 2:
        raise InputError(f"Expected `pixels` to have shape (..., 2), got {uv.shape}.")
    flat = uv.reshape(-1, 2)
    out = np.empty(flat.shape, dtype=np.float64)
    with np.errstate(all="ignore"):
        out[:, 0], out[:, 1] = _Undistorter(camera)(flat[:, 0], flat[:, 1])
    out[np.isnan(out).any(axis=1)] = np.nan  # a pixel with one coordinate is missing
    return out.reshape(uv.shape)


# ---------------------------------------------------------------------------------------------
# The solver


def _solve_symmetric(a: FloatArray, b: FloatArray) -> tuple[FloatArray, BoolArray]:
    """Solve symmetric 3 x 3 systems: ``a`` (6, n) rows a00 a01 a02 a11 a12 a22, ``b`` (3, n).

    Returns the (3, n) solutions (zero where singular) and whether each system is regular
    (determinant above ``_SINGULAR`` times Hadamard's bound, the product of the diagonal).
    """
    a00, a01, a02, a11, a12, a22 = a
    c00 = a11 * a22
    c00 -= a12 * a12
    c01 = a02 * a12
    c01 -= a01 * a22
    c02 = a01 * a12
    c02 -= a02 * a11
    c11 = a00 * a22
    c11 -= a02 * a02
    c12 = a01 * a02
    c12 -= a00 * a12
    c22 = a00 * a11
    c22 -= a01 * a01
    det = a00 * c00
    det += a01 * c01
    det += a02 * c02
    bound = a00 * a11
    bound *= a22
    bound *= _SINGULAR
    regular = det > bound  # False for NaN
    inverse = np.divide(1.0, det, out=np.zeros_like(det), where=regular)
    b0 = b[0] * inverse
    b1 = b[1] * inverse
    b2 = b[2] * inverse
    out = np.empty((3, len(det)))
    for row, (d0, d1, d2) in enumerate(((c00, c01, c02), (c01, c11, c12), (c02, c12, c22))):
        np.multiply(d0, b0, out=out[row])
        out[row] += d1 * b1
        out[row] += d2 * b2
    return out, regular


class _Solver:
    """Linear triangulation and Gauss-Newton refinement for fixed cameras.

    ``projections`` (V, 3, 4): rows P1, P2, P3 of each view, whose third row gives the
    depth (positive in front of the camera). ``scales`` (V,): residuals in normalised
    coordinates are multiplied by these (focal lengths: pixels). ``huber``: the Huber
    threshold in scaled units, or None for least squares.

    With c = w (x^2 + y^2, x, y, 1) per view, the normal equations of the linear
    triangulation are ``A X = b`` with, over the views (r_i = P_i[:3], t_i = P_i[3]),

        A = sum c0 r3 r3' - c1 (r3 r1' + r1 r3') - c2 (r3 r2' + r2 r3') + c3 (r1 r1' + r2 r2'),
        b = -sum c0 t3 r3 - c1 (t3 r1 + t1 r3) - c2 (t3 r2 + t2 r3) + c3 (t1 r1 + t2 r2);

    a Gauss-Newton step has the same A with c = s (xh^2 + yh^2, xh, yh, 1), s = w / z^2
    (xh, yh the projection, z its depth) and ``b = -J'W r = -sum (w / z) (dx r1 + dy r2 -
    (xh dx + yh dy) r3)``, (dx, dy) the residual. A and b are matrix products of constant
    matrices with these coefficients.
    """

    def __init__(
        self, projections: FloatArray, scales: FloatArray, huber: float | None, steps: int
    ) -> None:
        n_views = len(projections)
        self.n_views = n_views
        self.steps = steps
        r1, r2, r3 = (projections[:, i, :3] for i in range(3))  # (V, 3)
        t1, t2, t3 = (projections[:, i, 3] for i in range(3))  # (V,)
        lhs = np.empty((6, 4, n_views))
        for k, (i, j) in enumerate(_UPPER):
            lhs[k, 0] = r3[:, i] * r3[:, j]
            lhs[k, 1] = -(r3[:, i] * r1[:, j] + r1[:, i] * r3[:, j])
            lhs[k, 2] = -(r3[:, i] * r2[:, j] + r2[:, i] * r3[:, j])
            lhs[k, 3] = r1[:, i] * r1[:, j] + r2[:, i] * r2[:, j]
        rhs = np.empty((3, 4, n_views))
        for i in range(3):
            rhs[i, 0] = -t3 * r3[:, i]
            rhs[i, 1] = t3 * r1[:, i] + t1 * r3[:, i]
            rhs[i, 2] = t3 * r2[:, i] + t2 * r3[:, i]
            rhs[i, 3] = -(t1 * r1[:, i] + t2 * r2[:, i])
        gradient = np.empty((3, 3, n_views))
        gradient[:, 0] = -r1.T
        gradient[:, 1] = -r2.T
        gradient[:, 2] = r3.T
        self.lhs = lhs.reshape(6, 4 * n_views)
        self.rhs = rhs.reshape(3, 4 * n_views)
        self.gradient = gradient.reshape(3, 3 * n_views)
        self.projections = np.ascontiguousarray(projections.reshape(3 * n_views, 4))
        self.depths = np.ascontiguousarray(projections[:, 2])
        self.scales2 = (scales * scales)[:, None]
        self.huber = None if huber is None else (huber / scales)[:, None]

    def solve(self, x: FloatArray, y: FloatArray, w: FloatArray) -> FloatArray:
        """Triangulate one block: x, y, w (V, n), finite, w > 0 where seen (0 elsewhere).

        Returns (3, n) points, NaN where not triangulated.
        """
        n_views, n = x.shape
        w = w * self.scales2
        seen = w > 0
        c = np.empty((4, n_views, n))
        np.multiply(w, x, out=c[1])
        np.multiply(w, y, out=c[2])
        c[3] = w
        np.multiply(c[1], x, out=c[0])
        c[0] += c[2] * y
        flat = c.reshape(4 * n_views, n)
        points, good = _solve_symmetric(self.lhs @ flat, self.rhs @ flat)
        good &= np.count_nonzero(seen, axis=0) >= 2
        homogeneous = np.ones((4, n))
        homogeneous[:3] = points
        if self.steps and self.huber is not None:
            w = w * self.huber
        g = np.empty((3, n_views, n))
        flat_g = g.reshape(3 * n_views, n)
        for _ in range(self.steps):
            camera = (self.projections @ homogeneous).reshape(n_views, 3, n)
            inverse_z = np.divide(1.0, camera[:, 2])
            xh = camera[:, 0] * inverse_z
            yh = camera[:, 1] * inverse_z
            dx = xh - x
            dy = yh - y
            weight_z = w * inverse_z
            if self.huber is not None:
                norm = dx * dx
                norm += dy * dy
                np.sqrt(norm, out=norm)
                weight_z /= np.maximum(norm, self.huber, out=norm)
            s = np.multiply(weight_z, inverse_z, out=c[3])
            np.multiply(s, xh, out=c[1])
            np.multiply(s, yh, out=c[2])
            np.multiply(c[1], xh, out=c[0])
            c[0] += c[2] * yh
            np.multiply(weight_z, dx, out=g[0])
            np.multiply(weight_z, dy, out=g[1])
            np.multiply(g[0], xh, out=g[2])
            g[2] += g[1] * yh
            step, _ = _solve_symmetric(self.lhs @ flat, self.gradient @ flat_g)
            homogeneous[:3] += step
        points = homogeneous[:3]
        depth = self.depths @ homogeneous  # (V, n)
        good &= ~(seen & ~(depth > 0)).any(axis=0)
        good &= np.isfinite(points).all(axis=0)
        points[:, ~good] = np.nan
        return points


def _check_steps(refine_steps: int) -> int:
    if isinstance(refine_steps, bool) or not isinstance(refine_steps, int | np.integer):
        raise InputError(
            f"Expected `refine_steps` to be a whole number >= 0, got {refine_steps!r}."
        )
    if refine_steps < 0:
        raise InputError(f"Expected `refine_steps` to be >= 0, got {refine_steps}.")
    return int(refine_steps)


def check_cameras(cameras: Sequence[CalibratedCamera], n_views: int) -> list[CalibratedCamera]:
    """Return the cameras as a list, refusing any count but one per view."""
    listed = list(as_cameras(cameras))
    if len(listed) != n_views:
        raise InputError(
            f"Expected one camera per view: the tracks have {n_views} views but "
            f"{len(listed)} cameras were given."
        )
    return listed


def projection_matrices(cameras: Sequence[CalibratedCamera]) -> FloatArray:
    """Return the (n_views, 3, 4) matrices ``[R | t]`` of the cameras (world to camera)."""
    listed = list(cameras)
    check_cameras(listed, len(listed))
    out = np.empty((len(listed), 3, 4))
    for index, camera in enumerate(listed):
        out[index, :, :3] = camera.rotation_matrix
        out[index, :, 3] = camera.translation
    return out


def _weights_block(
    x: FloatArray, y: FloatArray, confidence: FloatArray | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Zero the unseen entries of a block of x, y (V, n) and return them with their weights."""
    seen = ~(np.isnan(x) | np.isnan(y))
    if confidence is None:
        weights = seen.astype(np.float64)
    else:
        weights = np.where(seen, np.where(np.isnan(confidence), 1.0, confidence), 0.0)
    if not seen.all():
        x = np.where(seen, x, 0.0)
        y = np.where(seen, y, 0.0)
    return x, y, weights


def _run(
    solver: _Solver, n: int, block: Callable[[slice], tuple[FloatArray, FloatArray, FloatArray]]
) -> FloatArray:
    """Triangulate ``n`` points, ``block(rows)`` giving x, y and weights (V, len(rows)).

    The inputs are prepared in blocks of ``_BLOCK`` points, solved in sub-blocks small
    enough that a multi-threaded BLAS runs their matrix products on one thread (threading
    such small products costs far more than it saves, most of all on a busy machine).
    """
    out = np.empty((n, 3))
    step = max(256, min(_BLOCK, 2 ** int(math.log2(max(1.0, _PRODUCT / (24 * solver.n_views))))))
    with np.errstate(all="ignore"), progress.task("triangulating", n, unit="points") as bar:
        for start in range(0, n, _BLOCK):
            rows = slice(start, min(start + _BLOCK, n))
            x, y, w = block(rows)
            for sub in range(0, rows.stop - start, step):
                part = slice(sub, sub + step)
                out[start + sub : start + sub + step] = solver.solve(
                    x[:, part], y[:, part], w[:, part]
                ).T
            bar.advance(rows.stop - start)
    return out


def triangulate(
    tracks: Tracks | ArrayLike,
    cameras: Sequence[CalibratedCamera],
    confidence: ArrayLike | None = None,
    *,
    min_confidence: float = 0.0,
    refine_steps: int = 3,
    robust: bool = True,
) -> FloatArray:
    """Triangulate 2-D tracks seen by calibrated cameras into 3-D points.

    Linear triangulation of the undistorted detections, weighted by confidence, then
    ``refine_steps`` Gauss-Newton steps on the reprojection error (Huber-weighted when
    ``robust``); see the module description.

    Parameters
    ----------
    tracks : Tracks or (n_views, n_frames, n_points, 2) array_like
        Pixel coordinates, NaN where a point is not seen.
    cameras : sequence of CalibratedCamera
        One camera per view, in the order of the views (e.g. from
        :func:`~mvfactor.io.calibration.read_calibration`).
    confidence : (n_views, n_frames, n_points) array_like, optional
        Replaces the confidence of ``tracks``. Each detection's weight is its confidence
        (1 when there is none, or it is NaN); a detection of confidence 0 is not used.
    min_confidence : float, default 0
        Detections of lower confidence count as not seen.
    refine_steps : int, default 3
        Gauss-Newton steps after the linear solution; 0 returns the linear solution.
    robust : bool, default True
        Huber weights (threshold :data:`HUBER_PX` pixels) in the refinement, so that a
        gross detection error in one view is down-weighted.

    Returns
    -------
    (n_frames, n_points, 3) ndarray of float64
        World points, in the units of the cameras' translations. NaN where fewer than two
        views see the point, where the views' rays are (nearly) parallel, and where the
        solution is not in front of every camera that sees it.

    Raises
    ------
    InputError
        If the tracks are malformed, there is not one camera per view, or an option is
        out of range.

    """
    data = as_tracks(tracks, confidence).with_min_confidence(min_confidence)
    listed = check_cameras(cameras, data.n_views)
    steps = _check_steps(refine_steps)
    n_views, n_frames, n_points = data.n_views, data.n_frames, data.n_points
    n = n_frames * n_points
    xy = data.xy.reshape(n_views, n, 2)
    conf = None if data.confidence is None else data.confidence.reshape(n_views, n)
    scales = np.array([0.5 * (c.matrix[0, 0] + c.matrix[1, 1]) for c in listed])
    solver = _Solver(
        projection_matrices(listed), np.abs(scales), HUBER_PX if robust else None, steps
    )
    undistorters = [_Undistorter(camera) for camera in listed]

    def block(rows: slice) -> tuple[FloatArray, FloatArray, FloatArray]:
        x = np.empty((n_views, rows.stop - rows.start))
        y = np.empty_like(x)
        for view, undistort in enumerate(undistorters):
            x[view], y[view] = undistort(xy[view, rows, 0], xy[view, rows, 1])
        return _weights_block(x, y, None if conf is None else conf[:, rows])

    out = _run(solver, n, block)
    return out.reshape(n_frames, n_points, 3)


def triangulate_normalised(
    xy: ArrayLike,
    projections: ArrayLike,
    weights: ArrayLike | None = None,
    *,
    scales: ArrayLike | None = None,
    refine_steps: int = 3,
    huber: float | None = None,
) -> FloatArray:
    """Triangulate normalised image coordinates with known 3 x 4 camera matrices.

    The solver of :func:`triangulate` without the undistortion: ``xy`` are already
    ``(x / z, y / z)`` in each camera (e.g. from :func:`undistort_pixels`) and
    ``projections`` the matrices ``[R | t]`` (any 3 x 4 matrices whose third row gives
    a depth that is positive in front of the camera).

    Parameters
    ----------
    xy : (n_views, ..., 2) array_like
        Normalised coordinates; NaN where not seen.
    projections : (n_views, 3, 4) array_like
        The camera matrices, e.g. from :func:`projection_matrices`.
    weights : (n_views, ...) array_like, optional
        Non-negative weight of each observation (default 1; NaN counts as 1); 0 means not
        used.
    scales : (n_views,) array_like, optional
        The residuals of each view are multiplied by its scale (the focal length in
        pixels makes them pixels); default 1.
    refine_steps : int, default 3
        Gauss-Newton steps on the scaled reprojection error after the linear solution.
    huber : float, optional
        Huber threshold of the refinement in scaled units (:data:`HUBER_PX` with focal
        lengths as scales); default None, least squares.

    Returns
    -------
    (..., 3) ndarray of float64
        The points; NaN where fewer than two views see a point, the system is singular,
        or the point is not in front of every camera that sees it.

    Raises
    ------
    InputError
        If the shapes disagree, or a weight, scale or the threshold is out of range.

    """
    try:
        coordinates = np.asarray(xy, dtype=np.float64)
        matrices = np.asarray(projections, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"Expected `xy` and `projections` to be arrays of numbers: {exc}."
        ) from None
    if coordinates.ndim < 2 or coordinates.shape[-1] != 2:
        raise InputError(
            f"Expected `xy` to have shape (n_views, ..., 2), got {coordinates.shape}."
        )
    n_views = coordinates.shape[0]
    if matrices.shape != (n_views, 3, 4) or not np.isfinite(matrices).all():
        raise InputError(
            f"Expected `projections` to be {n_views} finite 3 x 4 matrices (one per view "
            f"of `xy`), got shape {matrices.shape}."
        )
    if np.isinf(coordinates).any():
        raise InputError("Expected `xy` to be finite or NaN, got infinite values.")
    shape = coordinates.shape[1:-1]
    n = math.prod(shape)
    flat_xy = coordinates.reshape(n_views, n, 2)
    flat_w: FloatArray | None = None
    if weights is not None:
        flat_w = np.asarray(weights, dtype=np.float64)
        if flat_w.shape != coordinates.shape[:-1]:
            raise InputError(
                f"Expected `weights` to have shape {coordinates.shape[:-1]}, got {flat_w.shape}."
            )
        if np.isinf(flat_w).any() or (flat_w < 0).any():
            raise InputError("Expected `weights` to be finite and >= 0 (or NaN).")
        flat_w = flat_w.reshape(n_views, n)
    if scales is None:
        factors = np.ones(n_views)
    else:
        factors = np.asarray(scales, dtype=np.float64)
        if factors.shape != (n_views,) or not (np.isfinite(factors) & (factors > 0)).all():
            raise InputError(f"Expected `scales` to be {n_views} positive numbers.")
    if huber is not None and not (math.isfinite(huber) and huber > 0):
        raise InputError(f"Expected `huber` to be a positive number or None, got {huber}.")
    solver = _Solver(matrices, factors, huber, _check_steps(refine_steps))

    def block(rows: slice) -> tuple[FloatArray, FloatArray, FloatArray]:
        return _weights_block(
            flat_xy[:, rows, 0], flat_xy[:, rows, 1], None if flat_w is None else flat_w[:, rows]
        )

    out = _run(solver, n, block)
    return out.reshape(*shape, 3)


def reprojection_errors(
    cameras: Sequence[CalibratedCamera], points3d: ArrayLike, xy: Tracks | ArrayLike
) -> FloatArray:
    """Distance in pixels between each detection and the projection of its 3-D point.

    The projection is the full camera model (:meth:`CalibratedCamera.project`).

    Parameters
    ----------
    cameras : sequence of CalibratedCamera
        One camera per view.
    points3d : (n_frames, n_points, 3) array_like
        World points; NaN where missing.
    xy : Tracks or (n_views, n_frames, n_points, 2) array_like
        The detections, in pixels; NaN where not seen.

    Returns
    -------
    (n_views, n_frames, n_points) ndarray of float64
        NaN where the point is not seen, is missing, or is behind the camera.

    Raises
    ------
    InputError
        If the shapes disagree or there is not one camera per view.

    """
    pixels = as_tracks(xy).xy
    listed = check_cameras(cameras, pixels.shape[0])
    try:
        points = np.asarray(points3d, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Expected `points3d` to be an array of numbers: {exc}.") from None
    if points.shape != (*pixels.shape[1:3], 3):
        raise InputError(
            f"Expected `points3d` to have shape {(*pixels.shape[1:3], 3)} (the frames and "
            f"points of the tracks), got {points.shape}."
        )
    out = np.empty(pixels.shape[:3])
    for view, camera in enumerate(listed):
        difference = camera.project(points) - pixels[view]
        out[view] = np.hypot(difference[..., 0], difference[..., 1])
    return out


def triangulated_reconstruction(
    tracks: Tracks,
    cameras: tuple[CalibratedCamera, ...],
    points3d: FloatArray,
    camera_model: str,
    affine: Reconstruction | None,
    calibration: dict[str, Any] | None,
    distance: FloatArray | None = None,
    uncertainty: PointUncertainty | None = None,
) -> Reconstruction:
    """Return a Reconstruction of points triangulated with pinhole cameras.

    ``camera_model``: "calibrated" (given cameras) or "perspective" (self-calibrated, with
    ``affine`` the weak-perspective start, whose singular values it reports);
    ``calibration``: the summary's ``calibration`` entry; ``distance``: the reprojection
    errors of ``points3d`` (:func:`reprojection_errors`), when already computed.
    """
    if distance is None:
        distance = reprojection_errors(cameras, points3d, tracks.xy)
    used = np.isfinite(distance)
    count = np.count_nonzero(used, axis=(1, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt(np.nansum(distance**2, axis=(1, 2)) / count)
    observed = tracks.observed
    finite = distance[used]
    sigma = float(np.median(finite) / RAYLEIGH_MEDIAN) if finite.size else None
    return Reconstruction(
        points3d=points3d,
        cameras=cameras,
        singular_values=affine.singular_values if affine else np.zeros(0),
        residual_rms=affine.residual_rms if affine else float("nan"),
        reprojection_rms=rms,
        n_reprojected=count.astype(np.int64),
        algorithm="S" if affine else "triangulation",
        camera_model=camera_model,
        views=tracks.views,
        points=tracks.points,
        frames=tracks.frames,
        fps=tracks.fps,
        n_observations=int(np.count_nonzero(observed)),
        n_complete_columns=int(np.count_nonzero(np.all(observed, axis=0))),
        raw_points3d=None,
        frame_transforms=None,
        metric_forced=affine.metric_forced if affine else 0,
        units=UNITS[camera_model],
        ambiguities=ambiguities(camera_model, tracks.views[0]),
        robust_sigma=sigma,
        calibration=calibration,
        point_uncertainty=uncertainty,
    )


def reconstruct_with_cameras(
    tracks: Tracks, cameras: tuple[CalibratedCamera, ...]
) -> Reconstruction:
    """Triangulate every frame with known cameras, one per view in order.

    The ``calibration=`` stage of :func:`mvfactor.reconstruct`; every point's sigma comes
    from the detection noise (the cameras taken as exact).
    """
    if len(cameras) != tracks.n_views:
        raise InputError(
            f"Expected one calibrated camera per view ({tracks.n_views}: "
            f"{', '.join(tracks.views)}), got {len(cameras)}."
        )
    check_image_extent(tracks, [camera.size for camera in cameras], "of the calibration")
    points3d = triangulate(tracks, cameras)
    info = {"source": "given", "cameras": [camera.name for camera in cameras]}
    uncertainty = given_camera_uncertainty(
        cameras, points3d, tracks.xy, observation_weights(tracks), HUBER_PX,
        people_of_points(tracks.points),
    )  # fmt: skip
    return triangulated_reconstruction(
        tracks, cameras, points3d, "calibrated", None, info, uncertainty=uncertainty
    )
