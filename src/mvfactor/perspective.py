r"""Perspective cameras from the subject alone: self-calibration by bundle adjustment.

Lab cameras a few metres from a person are not affine; the weak-perspective
factorization leaves errors of centimetres. It is, however, the ideal start for the full
pinhole model, which this module fits to every observation:

    (x, y, z) = R_f X + t_f,   x' = x / z,  y' = y / z,  r^2 = x'^2 + y'^2
    u = f_f x' (1 + k1 r^2 + k2 r^4) + c_x,   v = f_f y' (1 + k1 r^2 + k2 r^4) + c_y

(OpenCV's model with square pixels, no skew and no tangential distortion; the cameras are
returned as :class:`~mvfactor.io.calibration.CalibratedCamera`). The steps:

1. **Start** (:func:`pinhole_from_affine`): each weak-perspective camera ``s_f R_f[:2]``
   with image offset ``o_f`` becomes a pinhole camera with the same rotation, focal length
   ``f0`` (a guess: the larger image side), distance ``Z_f = f0 / s_f`` to the world
   origin, and translation ``t_f = ((o_f - c) Z_f / f0, Z_f)``; the points are the
   factorization's.
2. **The mirror**: the affine start cannot tell the motion from its mirror image (depth
   reversed); perspective can. Both starts are adjusted for a few iterations and the one
   with the lower cost is kept; the ratio of the two costs says how clearly it won. From
   the wrong one the adjustment drifts towards the affine limit (focal lengths of tens of
   thousands of pixels) and stalls (see ``NOTES.md``).
3. **Bundle adjustment** (:func:`bundle_adjust`) of the rotations, translations, focal
   lengths (per camera, or one shared), optionally principal points and radial distortion,
   and the 3-D points of a well-spread subset of frames (:func:`calibration_frames`), with
   ``scipy.optimize.least_squares`` (trust region, sparse Jacobian pattern), a Huber loss
   on the reprojection error in pixels, and residuals weighted by the square root of the
   detection confidence. Optionally the body itself adds a constraint: the distance
   between the two ends of each bone stays the same over the recording (one unknown
   length per bone).
4. The cameras fixed, every frame is triangulated (:func:`mvfactor.triangulation.triangulate`),
   so the cost grows linearly with the number of frames.

What the result cannot know: the world's position, orientation and scale (a similarity
transform; :mod:`mvfactor.world` fixes them by convention or from a known length).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor import progress
from mvfactor.cameras import nearest_rotation
from mvfactor.errors import DegenerateDataWarning, FactorizationError, InputError
from mvfactor.io.calibration import CalibratedCamera

__all__ = [
    "DISTORTION_MODELS",
    "BundleResult",
    "Intrinsics",
    "SelfCalibration",
    "PinholeParameters",
    "bundle_adjust",
    "calibration_frames",
    "pinhole_from_affine",
    "self_calibrate",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

#: ``--distortion``: the radial coefficients estimated.
DISTORTION_MODELS = ("none", "k1", "k1k2")
_N_RADIAL = {"none": 0, "k1": 1, "k1k2": 2}

#: Huber threshold of the reprojection error, pixels.
HUBER_PX = 4.0
#: At most this many frames calibrate the cameras; the others are triangulated after.
MAX_CALIBRATION_FRAMES = 150
#: A focal length beyond this many times the image size is the affine limit: the
#: perspective effects are too weak to measure (or the mirror start was wrong).
AFFINE_LIMIT = 20.0
#: Estimated principal points have a Gaussian prior of this standard deviation (pixels)
#: about their start, the image centre: lenses put them within a few dozen pixels of it,
#: and the detections of one subject determine them poorly (they trade off against the
#: camera's rotation).
PRINCIPAL_PRIOR_PX = 20.0
#: Iterations of each mirror hypothesis before the better one is chosen.
PROBE_ITERATIONS = 5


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

    """

    distortion: str = "none"
    shared: bool = False
    principal_point: bool = False
    keypoint_offsets_px: float | None = None

    def __post_init__(self) -> None:
        if self.distortion not in DISTORTION_MODELS:
            raise InputError(
                f"Expected `distortion` to be one of {', '.join(DISTORTION_MODELS)}, "
                f"got {self.distortion!r}."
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


def pinhole_from_affine(
    rotations: FloatArray,
    scales: FloatArray,
    offsets: FloatArray,
    principal: FloatArray,
    focal: float,
) -> PinholeParameters:
    """Turn metric affine cameras into pinhole cameras with the same first-order image.

    Parameters
    ----------
    rotations : (F, 3, 3) array
        The affine cameras' rotations (rows i, j, k).
    scales : (F,) array
        Their weak-perspective scales s_f, pixels per world unit.
    offsets : (F, 2) array
        The image of the world origin in each camera, pixels.
    principal : (F, 2) array
        Principal points, pixels.
    focal : float
        The focal length guess f0, pixels.

    Returns
    -------
    PinholeParameters
        Distance ``Z_f = f0 / s_f`` of the origin along the viewing direction,
        ``t_f = ((o_f - c_f) Z_f / f0, Z_f)``: a pinhole camera that sees the origin where
        the affine one did and has the same magnification there.

    """
    depth = focal / scales
    translations = np.column_stack([(offsets - principal) * (depth / focal)[:, None], depth])
    n_views = len(scales)
    return PinholeParameters(
        rotations=rotations.copy(),
        translations=translations,
        focal=np.full(n_views, float(focal)),
        principal=principal.astype(np.float64).copy(),
        radial=np.zeros((n_views, 2)),
    )


def calibration_frames(observed: BoolArray, limit: int = MAX_CALIBRATION_FRAMES) -> IntArray:
    """Pick at most ``limit`` frames, spread over the recording, to calibrate on.

    Parameters
    ----------
    observed : (F, n_frames, n_points) bool array
    limit : int

    Returns
    -------
    (k,) int array
        Sorted frame indices: the recording cut into ``limit`` equal spans, and from each
        the frame with the most points seen by two or more views (ties: the earliest), so
        that the subset covers the whole motion and skips frames where the subject is
        mostly hidden.

    """
    n_frames = observed.shape[1]
    useful = np.count_nonzero(np.count_nonzero(observed, axis=0) >= 2, axis=1)
    if n_frames <= limit:
        return np.flatnonzero(useful > 0)
    edges = np.linspace(0, n_frames, limit + 1).round().astype(np.intp)
    picks = [
        int(start) + int(np.argmax(useful[start:stop]))
        for start, stop in zip(edges[:-1], edges[1:], strict=True)
        if stop > start
    ]
    picks_array = np.unique(np.asarray(picks, dtype=np.intp))
    return picks_array[useful[picks_array] > 0]


@dataclass(frozen=True, eq=False)
class BundleResult:
    """What :func:`bundle_adjust` returns.

    Attributes
    ----------
    cameras : PinholeParameters
    points : (n, 3) array
        The refined points (NaN where not adjusted).
    bone_lengths : (n_bones,) array or None
    cost : float
        Final value of the robust cost (half the sum of the robust squared residuals).
    rms_px : float
        RMS reprojection error of the observations, pixels.
    n_iterations : int
        Accepted Levenberg-Marquardt steps.
    converged : bool
        True when the cost stopped decreasing, False when the iterations ran out.

    """

    cameras: PinholeParameters
    points: FloatArray
    bone_lengths: FloatArray | None
    cost: float
    rms_px: float
    n_iterations: int
    converged: bool


def bundle_adjust(
    start: PinholeParameters,
    points: FloatArray,
    xy: FloatArray,
    weights: FloatArray,
    intrinsics: Intrinsics,
    *,
    bones: tuple[tuple[int, int], ...] = (),
    bone_weight: float = 1.0,
    huber_px: float = HUBER_PX,
    bias_px: float | None = None,
    principal_prior_px: float = PRINCIPAL_PRIOR_PX,
    principal_centre: FloatArray | None = None,
    max_iterations: int = 100,
    tolerance: float = 1e-9,
    description: str = "bundle adjustment",
) -> BundleResult:
    r"""Refine pinhole cameras and points jointly: robust, weighted Levenberg-Marquardt.

    Minimises ``sum c * rho(|e|)`` over the observations, ``e`` the reprojection error in
    pixels, ``c`` the observation's weight and ``rho`` Huber's function with threshold
    ``huber_px`` (by iteratively reweighted Gauss-Newton steps), plus, with ``bones``,
    ``sum (bone_weight * f / Z * (|X_a(t) - X_b(t)| - L_ab))^2`` over the frames: a bone's
    length error in pixels at the body's distance. Each step solves the normal equations
    by the Schur complement on the cameras (and bone lengths), the points eliminated
    frame by frame -- the classical sparse bundle adjustment (Triggs et al., "Bundle
    adjustment -- a modern synthesis", 2000) -- so a step costs time linear in the
    number of frames. Rotations are updated multiplicatively, ``R <- exp([w]x) R``.

    Parameters
    ----------
    start : PinholeParameters
        The starting cameras.
    points : (n_frames, n_points, 3) array
        The starting points, NaN where unknown (those are not adjusted).
    xy : (F, n_frames, n_points, 2) array
        The observations, pixels, NaN where not seen.
    weights : (F, n_frames, n_points) array
        Weight of each observation (its confidence); 0 leaves it out.
    intrinsics : Intrinsics
        Which intrinsics to estimate.
    bones : tuple of (int, int)
        Pairs of point indices whose distance stays constant over the frames.
    bone_weight : float
        Weight of a bone-length residual relative to a reprojection residual.
    huber_px : float
        Huber threshold of the reprojection error, pixels.
    principal_prior_px : float
        Standard deviation of the prior of estimated principal points about
        ``principal_centre``, pixels; the prior weighs like one observation per camera at
        the Huber scale.
    principal_centre : (F, 2) array, optional
        The prior's centre; default the start's principal points.
    bias_px : float, optional
        Estimate a constant offset per camera and point (see
        :attr:`Intrinsics.keypoint_offsets_px`) with a Gaussian prior of this standard
        deviation, pixels.
    max_iterations : int
        Cap on the accepted steps.
    tolerance : float
        Stop when a step lowers the cost by less than this fraction.
    description : str
        What the progress bar (:mod:`mvfactor.progress`) calls this step.

    Returns
    -------
    BundleResult
        Points seen by fewer than two views (with weight > 0) are NaN.

    """
    n_views, n_frames, n_points = weights.shape
    observed = (weights > 0) & np.isfinite(xy[..., 0])
    active = (np.count_nonzero(observed, axis=0) >= 2) & np.isfinite(points[..., 0])
    observed &= active[None]
    view, frame, point = np.nonzero(observed)
    if view.size == 0:
        raise FactorizationError("No point is seen by two views: nothing to calibrate on.")
    target = xy[view, frame, point]
    confidence = weights[view, frame, point]
    slot = point  # index of the point within its frame block

    n_radial = _N_RADIAL[intrinsics.distortion]
    n_pp = 2 if intrinsics.principal_point else 0
    n_intr = 1 + n_pp + n_radial
    n_groups = 1 if intrinsics.shared else n_views
    group = np.zeros(n_views, dtype=np.intp) if intrinsics.shared else np.arange(n_views)
    offset_intr = 6 * n_views
    offset_bones = offset_intr + n_intr * n_groups
    bone_pairs = [
        (a, b) for a, b in bones if np.count_nonzero(active[:, a] & active[:, b]) >= 2 and a != b
    ]
    n_bones = len(bone_pairs)
    offset_bias = offset_bones + n_bones
    n_bias = 2 * n_views * n_points if bias_px else 0
    bias_weight = (huber_px / bias_px) ** 2 if bias_px else 0.0  # data-term units
    n_c = offset_bias + n_bias
    block = 3 * n_points
    # camera-side columns of each observation: its extrinsics, then its intrinsics
    cam_cols = np.concatenate(
        [
            view[:, None] * 6 + np.arange(6),
            offset_intr + group[view][:, None] * n_intr + np.arange(n_intr),
        ]
        + (
            [offset_bias + 2 * (view * n_points + point)[:, None] + np.arange(2)] if n_bias else []
        ),
        axis=1,
    )

    rotations = start.rotations.copy()
    translations = start.translations.copy()
    intr = np.zeros((n_groups, n_intr))
    intr[:, 0] = np.log(start.focal[_first_of_group(group, n_groups)])
    if n_pp:
        intr[:, 1:3] = start.principal[_first_of_group(group, n_groups)]
    if n_radial:
        intr[:, 1 + n_pp :] = start.radial[_first_of_group(group, n_groups), :n_radial]
    fixed_principal = start.principal.copy()
    pts = np.where(active[..., None], points, 0.0)
    pair_active = (
        np.stack([active[:, a] & active[:, b] for a, b in bone_pairs], axis=1)
        if (n_bones)
        else np.zeros((n_frames, 0), dtype=bool)
    )
    lengths = np.array(
        [
            np.median(np.linalg.norm(pts[m, a] - pts[m, b], axis=-1))
            for (a, b), m in zip(bone_pairs, pair_active.T, strict=True)
        ]
    )
    # a bone's relative length error, in pixels of its length at the body's distance
    pixels_per_unit = float(np.median(start.focal / start.translations[:, 2]))
    bone_scale = bone_weight * pixels_per_unit * lengths

    def cameras_of(rot: FloatArray, trans: FloatArray, values: FloatArray) -> PinholeParameters:
        per_view = values[group]
        principal = per_view[:, 1:3] if n_pp else fixed_principal
        radial = np.zeros((n_views, 2))
        radial[:, :n_radial] = per_view[:, 1 + n_pp :]
        return PinholeParameters(rot, trans, np.exp(per_view[:, 0]), principal, radial)

    def errors(
        cams: PinholeParameters, x: FloatArray, bone_length: FloatArray, bias: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        image = cams.project(x[frame, slot], view) - target
        if n_bias:
            image = image + bias.reshape(n_views, n_points, 2)[view, point]
        if not n_bones:
            return image, np.zeros((n_frames, 0))
        a_idx = [a for a, _ in bone_pairs]
        b_idx = [b for _, b in bone_pairs]
        span = np.linalg.norm(x[:, a_idx] - x[:, b_idx], axis=-1)
        return image, np.where(pair_active, bone_scale * (span / bone_length - 1.0), 0.0)

    principal_start = (
        intr[:, 1 : 1 + n_pp].copy()
        if principal_centre is None
        else np.asarray(principal_centre, dtype=np.float64)[_first_of_group(group, n_groups)]
    )
    # priors in the units of the data term: pixels squared at the Huber scale
    pp_weight = (huber_px / principal_prior_px) ** 2 if n_pp else 0.0
    pp_columns = (
        offset_intr + np.arange(n_groups)[:, None] * n_intr + 1 + np.arange(n_pp)
    ).ravel()

    def robust_cost(
        image: FloatArray, bone: FloatArray, bias: FloatArray, values: FloatArray
    ) -> float:
        distance = np.sqrt(np.sum(image**2, axis=1))
        rho = np.where(
            distance <= huber_px, 0.5 * distance**2, huber_px * (distance - 0.5 * huber_px)
        )
        value = float(np.sum(confidence * rho)) + 0.5 * float(np.sum(bone**2))
        if n_bias:
            value += 0.5 * bias_weight * float(np.sum(bias**2))
        if n_pp:
            drift = values[:, 1 : 1 + n_pp] - principal_start
            value += 0.5 * pp_weight * float(np.sum(drift**2))
        return value if np.isfinite(value) else np.inf

    cams = cameras_of(rotations, translations, intr)
    bias = np.zeros(n_bias)
    image, bone = errors(cams, pts, lengths, bias)
    cost = robust_cost(image, bone, bias, intr)
    if not np.isfinite(cost):
        raise FactorizationError("The starting cameras do not see every point in front of them.")
    damping = 1e-4
    converged = False
    iterations = 0
    with progress.task(description, total=max_iterations, unit="iterations") as bar:
        while iterations < max_iterations:
            distance = np.sqrt(np.sum(image**2, axis=1))
            with np.errstate(divide="ignore"):
                huber = np.where(
                    distance <= huber_px, 1.0, huber_px / np.maximum(distance, 1e-300)
                )
            w = confidence * huber  # IRLS weight of each observation's squared error
            jc, jp = _observation_jacobian(cams, pts[frame, slot], view, n_pp, n_radial)
            if n_bias:
                jc = np.concatenate([jc, np.broadcast_to(np.eye(2), (len(view), 2, 2))], axis=2)
            # normal equations, weighted
            wjc = jc * w[:, None, None]
            wjp = jp * w[:, None, None]
            u_values = np.einsum("mki,mkj->mij", wjc, jc)
            pair = (cam_cols[:, :, None] * n_c + cam_cols[:, None, :]).ravel()
            u = _scatter(pair, u_values.ravel(), size=n_c * n_c).reshape(n_c, n_c)
            g_c = _scatter(cam_cols.ravel(), np.einsum("mki,mk->mi", wjc, image).ravel(), size=n_c)
            point_cols = 3 * slot[:, None] + np.arange(3)  # within the frame's block
            w_values = np.einsum("mki,mkj->mij", wjc, jp)  # (m, n_local, 3)
            w_index = (frame[:, None, None] * n_c + cam_cols[:, :, None]) * block + point_cols[
                :, None, :
            ]
            w_full = _scatter(
                w_index.ravel(), w_values.ravel(), size=n_frames * n_c * block
            ).reshape(n_frames, n_c, block)
            v_values = np.einsum("mki,mkj->mij", wjp, jp)
            v_index = (frame[:, None, None] * block + point_cols[:, :, None]) * block + point_cols[
                :, None, :
            ]
            v_full = _scatter(
                v_index.ravel(), v_values.ravel(), size=n_frames * block * block
            ).reshape(n_frames, block, block)
            g_p = _scatter(
                (frame[:, None] * block + point_cols).ravel(),
                np.einsum("mki,mk->mi", wjp, image).ravel(),
                size=n_frames * block,
            ).reshape(n_frames, block)
            if n_bones:
                _add_bones(
                    u,
                    g_c,
                    w_full,
                    v_full,
                    g_p,
                    pts,
                    bone,
                    pair_active,
                    bone_pairs,
                    bone_scale,
                    lengths,
                    offset_bones,
                )
            if n_bias:  # the prior b ~ N(0, bias_px^2) of the per-camera keypoint offsets
                index = np.arange(offset_bias, n_c)
                u[index, index] += bias_weight
                g_c[offset_bias:] += bias_weight * bias
            if n_pp:  # the prior c ~ N(c_start, principal_prior_px^2) of the principal points
                u[pp_columns, pp_columns] += pp_weight
                drift = (intr[:, 1 : 1 + n_pp] - principal_start).ravel()
                g_c[pp_columns] += pp_weight * drift
            inactive = np.repeat(~active, 3, axis=1)  # (n_frames, block)
            v_diag = np.diagonal(v_full, axis1=1, axis2=2).copy()
            u_diag = np.diagonal(u).copy()
            while True:
                step = _schur_step(
                    u, g_c, w_full, v_full, g_p, u_diag, v_diag, inactive, damping, not n_bones
                )
                if step is None:
                    damping *= 10.0
                    if damping > 1e12:
                        break
                    continue
                d_c, d_p = step
                new_rot = _rotate(rotations, d_c[: 6 * n_views].reshape(n_views, 6)[:, :3])
                new_trans = translations + d_c[: 6 * n_views].reshape(n_views, 6)[:, 3:]
                new_intr = intr + d_c[offset_intr:offset_bones].reshape(n_groups, n_intr)
                new_lengths = lengths + d_c[offset_bones:offset_bias]
                new_bias = bias + d_c[offset_bias:]
                new_pts = pts + d_p.reshape(n_frames, n_points, 3)
                new_cams = cameras_of(new_rot, new_trans, new_intr)
                new_image, new_bone = errors(new_cams, new_pts, new_lengths, new_bias)
                new_cost = robust_cost(new_image, new_bone, new_bias, new_intr)
                if new_cost < cost:
                    break
                damping *= 10.0
                if damping > 1e12:
                    step = None
                    break
            if step is None:
                converged = True  # no step lowers the cost: a minimum, to numerical precision
                break
            iterations += 1
            bar.advance()
            decrease = (cost - new_cost) / max(cost, 1e-300)
            rotations, translations, intr, lengths, pts, bias = (
                new_rot,
                new_trans,
                new_intr,
                new_lengths,
                new_pts,
                new_bias,
            )
            cams, image, bone, cost = new_cams, new_image, new_bone, new_cost
            damping = max(damping / 10.0, 1e-9)
            if decrease < tolerance:
                converged = True
                break
    refined = np.where(active[..., None], pts, np.nan)
    rms = float(np.sqrt(np.mean(np.sum(image**2, axis=1))))
    return BundleResult(
        cameras=cams,
        points=refined,
        bone_lengths=lengths if n_bones else None,
        cost=cost,
        rms_px=rms,
        n_iterations=iterations,
        converged=converged,
    )


def _scatter(index: IntArray, values: FloatArray, size: int) -> FloatArray:
    """Sum ``values`` into a vector of length ``size`` at ``index`` (np.bincount)."""
    return np.bincount(index, values, minlength=size).astype(np.float64, copy=False)


def _first_of_group(group: IntArray, n_groups: int) -> IntArray:
    """Return the first camera of each intrinsics group."""
    return np.array([int(np.flatnonzero(group == g)[0]) for g in range(n_groups)])


def _rotate(rotations: FloatArray, increments: FloatArray) -> FloatArray:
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


def _observation_jacobian(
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


def _add_bones(
    u: FloatArray,
    g_c: FloatArray,
    w_full: FloatArray,
    v_full: FloatArray,
    g_p: FloatArray,
    pts: FloatArray,
    bone: FloatArray,
    pair_active: BoolArray,
    bone_pairs: list[tuple[int, int]],
    bone_scale: FloatArray,
    lengths: FloatArray,
    offset_bones: int,
) -> None:
    """Add the terms of the bone residuals ``s_b (|X_a - X_b| / L_b - 1)``, in place."""
    for index, (a, b) in enumerate(bone_pairs):
        on = pair_active[:, index]
        delta = pts[:, a] - pts[:, b]
        span = np.maximum(np.linalg.norm(delta, axis=1), 1e-300)
        gain = np.where(on, bone_scale[index] / lengths[index], 0.0)
        grad = gain[:, None] * delta / span[:, None]  # d residual / d X_a; minus for X_b
        d_length = -gain * span / lengths[index]  # d residual / d L_b
        outer = np.einsum("ti,tj->tij", grad, grad)
        sa, sb = slice(3 * a, 3 * a + 3), slice(3 * b, 3 * b + 3)
        v_full[:, sa, sa] += outer
        v_full[:, sb, sb] += outer
        v_full[:, sa, sb] -= outer
        v_full[:, sb, sa] -= outer
        col = offset_bones + index
        u[col, col] += float(np.sum(d_length**2))
        w_full[:, col, sa] += d_length[:, None] * grad
        w_full[:, col, sb] -= d_length[:, None] * grad
        residual = bone[:, index]
        g_c[col] += float(np.sum(d_length * residual))
        g_p[:, sa] += grad * residual[:, None]
        g_p[:, sb] -= grad * residual[:, None]


def _schur_step(
    u: FloatArray,
    g_c: FloatArray,
    w_full: FloatArray,
    v_full: FloatArray,
    g_p: FloatArray,
    u_diag: FloatArray,
    v_diag: FloatArray,
    inactive: BoolArray,
    damping: float,
    point_blocks: bool = False,
) -> tuple[FloatArray, FloatArray] | None:
    """Solve the damped normal equations for (d_cameras, d_points); None if singular.

    ``point_blocks``: V is block diagonal point by point (no bone couples two points), so
    it is inverted by 3 x 3 blocks rather than frame by frame.
    """
    n_frames, block = g_p.shape
    u_damped = u + np.diag(damping * u_diag + 1e-12 * (1.0 + u_diag))
    v_damped = v_full.copy()
    index = np.arange(block)
    v_damped[:, index, index] += damping * v_diag + 1e-12 * (1.0 + v_diag)
    v_damped[:, index, index] += inactive  # frozen points: identity, zero gradient
    g_frozen = np.where(inactive, 0.0, g_p)
    w_frozen = np.where(inactive[:, None, :], 0.0, w_full)
    try:
        # V^-1 [W^T | g_p] frame by frame
        rhs = np.concatenate([np.swapaxes(w_frozen, 1, 2), g_frozen[..., None]], axis=2)
        if point_blocks:
            n_points = block // 3
            index = np.arange(n_points)
            blocks = v_damped.reshape(n_frames, n_points, 3, n_points, 3)[:, index, :, index, :]
            blocks = np.swapaxes(blocks, 0, 1)  # (n_frames, n_points, 3, 3)
            per_point = rhs.reshape(n_frames, n_points, 3, -1)
            solved = np.linalg.solve(blocks, per_point).reshape(rhs.shape)
        else:
            solved = np.linalg.solve(v_damped, rhs)
        v_inv_wt, v_inv_g = solved[..., :-1], solved[..., -1]
        schur = u_damped - np.einsum("tcp,tpd->cd", w_frozen, v_inv_wt)
        rhs_c = g_c - np.einsum("tcp,tp->c", w_frozen, v_inv_g)
        d_c = -np.linalg.solve(schur, rhs_c)
    except np.linalg.LinAlgError:
        return None
    d_p = -(v_inv_g + np.einsum("tpc,c->tp", v_inv_wt, d_c))
    d_p[inactive] = 0.0
    if not (np.isfinite(d_c).all() and np.isfinite(d_p).all()):
        return None
    return d_c, d_p.reshape(-1)


@dataclass(frozen=True, eq=False)
class SelfCalibration:
    """Cameras calibrated from the subject, and how they were found.

    Attributes
    ----------
    cameras : tuple of CalibratedCamera
        One per view, in OpenCV's conventions, in the world of the bundle adjustment
        (arbitrary position, orientation and scale).
    frames : (k,) int array
        The frames (indices into the tracks) the cameras were calibrated on.
    mirror_costs : (2,) array
        The bundle adjustment's cost after :data:`PROBE_ITERATIONS` iterations from the
        affine start as it is, and from its mirror image.
    mirrored : bool
        True when the mirror image of the affine start won.
    bundle : BundleResult
        The final bundle adjustment.
    principal_point_estimated : bool
        True when the principal points were estimated (no image size, or asked for).

    """

    cameras: tuple[CalibratedCamera, ...]
    frames: IntArray
    mirror_costs: FloatArray
    mirrored: bool
    bundle: BundleResult
    principal_point_estimated: bool

    @property
    def mirror_cost_ratio(self) -> float:
        """Cost of the rejected mirror hypothesis over the kept one's (>= 1; large: clear)."""
        kept = self.mirror_costs[int(self.mirrored)]
        other = self.mirror_costs[1 - int(self.mirrored)]
        return float(other / kept) if kept > 0 else float("inf")

    def to_dict(self) -> dict[str, object]:
        """Return a JSON-ready description for ``summary.json``."""
        bundle = self.bundle
        return {
            "calibration_frames": len(self.frames),
            "mirror": {
                "cost_as_factorized": float(self.mirror_costs[0]),
                "cost_mirrored": float(self.mirror_costs[1]),
                "kept": "mirrored" if self.mirrored else "as factorized",
                "cost_ratio": self.mirror_cost_ratio,
                "note": "both depth orders of the affine start were adjusted for "
                f"{PROBE_ITERATIONS} iterations; the one perspective fits better was kept. "
                "A ratio near 1 means the data barely tell the motion from its mirror "
                "image.",
            },
            "bundle_adjustment": {
                "iterations": bundle.n_iterations,
                "converged": bundle.converged,
                "rms_px": bundle.rms_px,
            },
            "principal_point_estimated": self.principal_point_estimated,
            "intrinsics": [
                {
                    "name": camera.name,
                    "focal_px": float(camera.matrix[0, 0]),
                    "principal_point_px": camera.matrix[:2, 2].tolist(),
                    "k1": float(camera.distortions[0]),
                    "k2": float(camera.distortions[1]),
                }
                for camera in self.cameras
            ],
        }


def self_calibrate(
    xy: FloatArray,
    confidence: FloatArray | None,
    affine_rotations: FloatArray,
    affine_scales: FloatArray,
    affine_offsets: FloatArray,
    affine_points: FloatArray,
    *,
    views: tuple[str, ...],
    image_sizes: list[tuple[int, int]] | None = None,
    intrinsics: Intrinsics = Intrinsics(),
    bones: tuple[tuple[int, int], ...] = (),
    bone_weight: float = 1.0,
    max_frames: int = MAX_CALIBRATION_FRAMES,
    max_iterations: int = 200,
    huber_px: float = HUBER_PX,
) -> SelfCalibration:
    """Calibrate pinhole cameras from a weak-perspective factorization of the same tracks.

    Parameters
    ----------
    xy : (F, n_frames, n_points, 2) array
        The detections, pixels, NaN where not seen.
    confidence : (F, n_frames, n_points) array or None
        Their weights (NaN or None count as 1).
    affine_rotations, affine_scales, affine_offsets : arrays (F, 3, 3), (F,), (F, 2)
        The metric weak-perspective cameras of the factorization.
    affine_points : (n_frames, n_points, 3) array
        The factorization's points (NaN where none).
    views : tuple of str
        Camera names.
    image_sizes : list of (width, height), optional
        Per camera. Without them the principal points are estimated (starting from the
        centre of each camera's detections), and a warning says so.
    intrinsics : Intrinsics
    bones : tuple of (int, int)
        Point pairs of constant distance (see :func:`bundle_adjust`); default none.
    bone_weight : float
    max_frames : int
        At most this many frames calibrate the cameras (:func:`calibration_frames`).
    max_iterations : int
    huber_px : float
        Huber threshold of the reprojection error, pixels.

    Returns
    -------
    SelfCalibration

    Raises
    ------
    FactorizationError
        When no frame has points seen by two views.

    """
    weights = np.ones(xy.shape[:3]) if confidence is None else np.nan_to_num(confidence, nan=1.0)
    weights = np.where(np.isnan(xy[..., 0]), 0.0, weights)
    observed = weights > 0
    frames = calibration_frames(observed, max_frames)
    if frames.size == 0:
        raise FactorizationError("No frame has a point seen by two views: nothing to calibrate.")
    estimate_principal = intrinsics.principal_point
    if image_sizes is None:
        estimate_principal = True
        warnings.warn(
            "No image size given: the principal points are estimated from the detections, "
            "which determine them poorly; give the image size (--image-size W H) to fix them "
            "at the image centre.",
            DegenerateDataWarning,
            stacklevel=3,
        )
        low = np.nanmin(xy, axis=(1, 2))
        high = np.nanmax(xy, axis=(1, 2))
        principal = 0.5 * (low + high)
        sizes = np.maximum(2.0 * high, 1.0)
    else:
        sizes = np.array(image_sizes, dtype=np.float64)
        principal = (sizes - 1.0) / 2.0  # OpenCV: pixel centres at integers
    focal_guess = float(np.max(sizes))
    model = replace(intrinsics, principal_point=estimate_principal)
    # without the image size the start (the detections' centre) is a guess: a weak prior
    principal_prior = PRINCIPAL_PRIOR_PX if image_sizes is not None else float(np.max(sizes))
    sub_xy = xy[:, frames]
    sub_weights = weights[:, frames]
    start_points = affine_points[frames]
    reflect = np.array([1.0, 1.0, -1.0])

    def adjust(start: PinholeParameters, points: FloatArray, **options: Any) -> BundleResult:
        return bundle_adjust(
            start,
            points,
            sub_xy,
            sub_weights,
            model,
            bones=bones,
            bone_weight=bone_weight,
            bias_px=model.keypoint_offsets_px,
            principal_prior_px=principal_prior,
            principal_centre=principal,
            huber_px=huber_px,
            **options,
        )

    probes = []
    for mirrored in (False, True):
        flip = reflect if mirrored else np.ones(3)
        rotations = nearest_rotation(
            np.stack(
                [
                    affine_rotations[:, 0] * flip,
                    affine_rotations[:, 1] * flip,
                    np.cross(affine_rotations[:, 0] * flip, affine_rotations[:, 1] * flip),
                ],
                axis=1,
            )
        )
        start = pinhole_from_affine(
            rotations, affine_scales, affine_offsets, principal, focal_guess
        )
        probes.append(
            adjust(
                start,
                start_points * flip,
                max_iterations=PROBE_ITERATIONS,
                description="mirror test, " + ("mirrored" if mirrored else "as factorized"),
            )
        )
    costs = np.array([probe.cost for probe in probes])
    mirrored = bool(costs[1] < costs[0])
    probe = probes[int(mirrored)]
    bundle = adjust(probe.cameras, probe.points, max_iterations=max_iterations)
    limit = AFFINE_LIMIT * float(np.max(sizes))
    if np.any(bundle.cameras.focal > limit):
        warnings.warn(
            "The focal lengths came out beyond "
            f"{AFFINE_LIMIT:.0f} times the image size (the affine limit): the perspective "
            "effects in these detections are too weak to calibrate the cameras (subject "
            "far or small). Use the weak-perspective camera model.",
            DegenerateDataWarning,
            stacklevel=3,
        )
    size_list = [(int(w), int(h)) for w, h in np.round(sizes)]
    cameras = bundle.cameras.to_cameras(views, size_list)
    return SelfCalibration(
        cameras=cameras,
        frames=frames,
        mirror_costs=costs,
        mirrored=mirrored,
        bundle=bundle,
        principal_point_estimated=estimate_principal,
    )
