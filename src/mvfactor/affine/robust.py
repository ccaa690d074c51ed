"""Algorithm S for tracks with gaps and gross errors: every observation used, bad ones rejected.

The plain Algorithm S (:func:`mvfactor.affine.factorization.algorithm_s`) factors only the points
that every camera sees and centres by their centroid (Eq. 2). Real keypoints have gaps and
gross errors, so here the rank-3 model is fitted to the observed entries themselves, with
each camera's translation estimated inside the model rather than by centring:

    x_fn = s_f R_f[:2] X_n + t_f   (weak perspective; s_f = 1 for orthographic)

with the cameras kept metric throughout -- a rotation R_f, a scale s_f and an image offset
t_f per camera -- so the affine drift of plain alternation (a sheared 3-D that still
reprojects well, see ``NOTES.md``) cannot enter. The steps:

1. **Start**: Algorithm S on the complete columns, after trimming the columns that lie far
   off their own rank-3 subspace (robust PCA by trimming), so that gross errors bend
   neither the subspace nor the metric upgrade; where too few points are seen by every
   camera (rigs around a body), from the blocks of cameras that do share complete
   columns, tied by resection and by their shared cameras (:mod:`mvfactor.affine.overlap`).
2. **Refine**: a damped Newton (Levenberg-Marquardt style trust-region) bundle adjustment
   of the metric affine cameras and the points over all observations, weighted by
   confidence, with a Huber loss (``scipy.optimize.least_squares``, sparse Jacobian). This
   is the "damped Newton" route of Buchanan & Fitzgibbon (CVPR 2005) and Hong & Fitzgibbon
   (ICCV 2015), who showed that for matrix factorization with missing data it converges
   from far more starts than alternating least squares; with a good factorization start
   and metric cameras it needs few iterations. For long recordings the cameras are refined
   on at most ``MAX_REFINE_COLUMNS`` columns spread evenly over the frames.
3. **Triangulate** every point with the cameras fixed, by iteratively reweighted least
   squares: Huber weights times confidence (Huber's M-estimate, convex, so nothing is
   rejected early on a contaminated fit), then weight 0 beyond ``REJECT``; a point of three
   or more views that this empties is tried with each view left out in turn. Each
   observation is then classified as used, down-weighted, rejected or alone.

The cameras, the robust scale of each reweighting round and the jump limit are decided on
the calibration frames (every frame of a recording of up to ``MAX_REFINE_COLUMNS``
columns); every point is then triangulated from its own observations alone
(:func:`robust_points`). Memory grows with the number of columns (frames x points) in
step 3; :mod:`mvfactor.chunked` runs the same steps block by block on recordings larger
than memory, with the same result.

A point that only two views see, with one of them wrong, cannot be located from the
geometry: when its two views disagree beyond ``REJECT`` both are rejected and the point is
*withheld* (NaN, counted) rather than returned wrong. An error along the two views'
epipolar direction cannot be seen at all from two views; it shows only as a jump off the
point's own trajectory, so such two-view points are withheld too (``JUMP_LIMIT``).

The robust scale sigma is estimated from the residuals: for 2-D Gaussian noise of
standard deviation sigma per axis the distance follows a Rayleigh law whose median is
sigma sqrt(2 ln 2), so sigma = median / 1.1774.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor import progress
from mvfactor.affine.factorization import AffineFit, warn_if_model_misfits
from mvfactor.affine.overlap.start import (
    Bridge,
    start_cameras,
)
from mvfactor.affine.overlap.start import metric_motion as _motion
from mvfactor.affine.overlap.start import metric_projection as _projection
from mvfactor.affine.overlap.start import robust_sigma as _robust_sigma
from mvfactor.affine.overlap.start import triangulate_metric as _triangulate
from mvfactor.errors import InputError
from mvfactor.tracks import detection_weights
from mvfactor.vocabulary import ALONE, DOWN_WEIGHTED, NOT_SEEN, REJECTED, USED

__all__ = [
    "ALONE",
    "DOWN_WEIGHTED",
    "NOT_SEEN",
    "REJECTED",
    "USED",
    "RobustFit",
    "RobustModel",
    "algorithm_s_robust",
    "calibration_frames",
    "finish_robust",
    "fit_robust_model",
    "model_frames",
    "normalise_cameras",
    "robust_points",
    "robust_sums",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

# Observation status codes of RobustFit.status (defined in mvfactor.vocabulary): not seen;
# used with full weight; used with a reduced (Huber) weight; rejected as an outlier; seen,
# but by this view only (no 3-D point can come of it).

#: Huber threshold, in robust standard deviations: beyond it an observation is down-weighted.
HUBER = 2.5
#: Rejection threshold, in robust standard deviations (a 2-D Gaussian inlier exceeds it
#: with probability exp(-REJECT**2 / 2), 4e-6 at 5).
REJECT = 5.0
#: A point that only two views confirm is withheld when it lies off the cubic through its
#: neighbours in time by this many times the typical amount, and by this fraction of the
#: body's RMS size in a frame (about 0.1 m for a 1.7 m body: the feet of a walk sampled
#: at 10 Hz stray up to about 0.05 m off that cubic).
JUMP_LIMIT = 8.0
JUMP_FLOOR = 0.2
#: Where a neighbour of those four is missing, the trajectory is the quadratic through the
#: neighbours within this many frames either side (see :func:`_off_trajectory`).
JUMP_WINDOW = 4
#: ... and the distance off it counts for 1/JUMP_GAP_SLACK of the same distance off the
#: cubic: three neighbours across a gap predict fast motion less well (the feet of a walk
#: at 10 Hz stray up to twice as far), and a gross error still shows.
JUMP_GAP_SLACK = 2.0
#: The affine bundle adjustment stops when a step lowers the cost by less than this
#: fraction: the reweighted (Huber) steps converge linearly at the end, by ever smaller
#: amounts. Measured (6 x 4000 x 25 simulated lab; the Pose2Sim demo): after the tenth
#: step the cameras are within 0.0013 deg and 1.3e-5 in scale of where 200 steps take
#: them, far below what the noise leaves (0.1 deg).
BUNDLE_FTOL = 1e-6
#: A three-view point whose rejection the geometry cannot confirm keeps its two views only
#: when the rejected one is below this fraction of their confidence (0.1 against 1: a
#: detector's clear doubt; 0.3 is a common detection threshold, not a doubt).
TRUSTED_REJECTION = 0.2
#: Every frame's points are triangulated this many columns (frames x points) at a time.
BLOCK_COLUMNS = 20_000
#: The cameras are refined on at most this many columns (frames x points), spread evenly.
MAX_REFINE_COLUMNS = 20_000


@dataclass(frozen=True)
class RobustFit:
    """What :func:`algorithm_s_robust` returns.

    Attributes
    ----------
    fit : AffineFit
        Cameras and points (``reprojection_*`` over the used and down-weighted
        observations only).
    status : (F, n_frames, n_points) int8 array
        ``NOT_SEEN`` (0), ``USED`` (1), ``DOWN_WEIGHTED`` (2), ``REJECTED`` (3) or
        ``ALONE`` (4).
    withheld : (n_frames, n_points) bool array
        Points seen by two or more views but left out (NaN) because fewer than two of
        their observations survived rejection.
    sigma : float
        The robust standard deviation of the residuals, pixels per axis.
    bridges : tuple of Bridge
        Cameras the start placed through one shared camera
        (:class:`mvfactor.affine.overlap.Bridge`); those not ``determined`` leave a mirror
        and a depth undetermined.
    """

    fit: AffineFit
    status: NDArray[np.int8]
    withheld: BoolArray
    sigma: float
    bridges: tuple[Bridge, ...] = ()


def _project(
    rotations: FloatArray, scales: FloatArray, offsets: FloatArray, points: FloatArray
) -> FloatArray:
    """(F, 3, 3), (F,), (F, 2), (n, 3) -> (F, n, 2) pixels."""
    projected = points @ _projection(rotations, scales).transpose(0, 2, 1)  # (F, n, 2)
    return projected + offsets[:, None]


def _huber_weights(distance: FloatArray, sigma: float, reject: bool = True) -> FloatArray:
    """Huber weight of each residual distance; 0 beyond REJECT when ``reject``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        weight = np.where(distance <= HUBER * sigma, 1.0, HUBER * sigma / distance)
    return np.where(reject & (distance > REJECT * sigma), 0.0, weight)


def _refine_columns(n_frames: int, n_points: int) -> NDArray[np.intp]:
    """Frame indices, evenly spread, whose columns number at most MAX_REFINE_COLUMNS."""
    n_keep = max(1, min(n_frames, MAX_REFINE_COLUMNS // max(n_points, 1)))
    return np.unique(np.linspace(0, n_frames - 1, n_keep).round().astype(np.intp))


def _bundle_adjust(
    rotations: FloatArray,
    scales: FloatArray,
    offsets: FloatArray,
    points: FloatArray,
    xy: FloatArray,
    observed: BoolArray,
    weights: FloatArray,
    sigma: float,
    camera: str,
    max_iterations: int = 50,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Refine metric affine cameras and points jointly: Levenberg-Marquardt, Huber loss.

    ``xy`` (F, n, 2), ``observed`` and ``weights`` (F, n); the points (n, 3) must be
    finite where used. Returns the refined rotations, scales, offsets and points.

    The cost is ``sum w * huber(|s_f R_f[:2] X_n + o_f - x_fn|)`` with the Huber corner
    at ``HUBER * sigma`` pixels. Each step solves the Gauss-Newton normal equations of the
    reweighted problem by the Schur complement on the cameras: the 3 x 3 blocks of the
    points are inverted one by one and only a (6F x 6F) system is solved (5F for the
    orthographic model, whose scale is common and fixed), so a step costs time linear in
    the points. Rotations are updated multiplicatively, R <- exp([d]x) R; the gauge
    (rotation, translation and scale of the whole) is left free, held by the damping.
    """
    from scipy.spatial.transform import Rotation

    n_views = observed.shape[0]
    usable = observed & (weights > 0) & np.isfinite(points[:, 0])[None, :]
    columns = np.flatnonzero(usable.any(axis=0))
    if columns.size == 0:
        return rotations, scales, offsets, points
    # dense over (view, column): a few views, many columns; unused entries weigh 0
    weight = np.where(usable[:, columns], weights[:, columns], 0.0)  # (F, n)
    target = np.where(usable[:, columns, None], xy[:, columns], 0.0)  # (F, n, 2)
    free_scale = camera != "orthographic"
    n_c = 6 if free_scale else 5
    corner = HUBER * sigma
    eye_c, eye_3 = np.eye(n_c), np.eye(3)

    def residual_of(
        rot: FloatArray, scale: FloatArray, offset: FloatArray, pts: FloatArray
    ) -> FloatArray:
        return _project(rot, scale, offset, pts) - target  # (F, n, 2)

    def cost_of(residual: FloatArray) -> float:
        distance = np.sqrt(np.sum(residual**2, axis=-1))
        huber = np.where(distance <= corner, 0.5 * distance**2, corner * (distance - 0.5 * corner))
        return float(np.sum(weight * huber))

    rot, scale, offset = rotations.copy(), scales.copy(), offsets.copy()
    pts = points[columns].copy()
    residual = residual_of(rot, scale, offset, pts)
    current = cost_of(residual)
    damping = 1e-3
    for _ in range(max_iterations):
        distance = np.sqrt(np.sum(residual**2, axis=-1))
        with np.errstate(divide="ignore", invalid="ignore"):
            omega = weight * np.where(distance <= corner, 1.0, corner / distance)  # IRLS
        rotated = pts @ rot.transpose(0, 2, 1)  # R_f X_n, (F, n, 3)
        s = scale[:, None]
        # The residual's Jacobians: camera (F, n_c, n, 2) -- parameter before column, so
        # that every product below is one matrix product on contiguous memory -- and
        # point (F, 2, 3), the same for every column.
        j_camera = np.zeros((n_views, n_c, columns.size, 2))
        # d(s R[:2] X)/d(rotation) = -s [R X]x, rows x and y
        j_camera[:, 1, :, 0], j_camera[:, 2, :, 0] = s * rotated[..., 2], -s * rotated[..., 1]
        j_camera[:, 0, :, 1], j_camera[:, 2, :, 1] = -s * rotated[..., 2], s * rotated[..., 0]
        j_camera[:, 3, :, 0] = 1.0
        j_camera[:, 4, :, 1] = 1.0
        if free_scale:
            j_camera[:, 5] = s[..., None] * rotated[..., :2]
        j_point = rot[:, :2] * scale[:, None, None]  # (F, 2, 3)
        wj_camera = omega[:, None, :, None] * j_camera
        stacked = wj_camera.reshape(n_views, n_c, -1)
        u_blocks = stacked @ j_camera.reshape(n_views, n_c, -1).transpose(0, 2, 1)
        g_camera = (stacked @ residual.reshape(n_views, -1, 1))[..., 0]  # (F, n_c)
        # W[f, c, n] = w J_c^T J_p (F, n_c, n, 3); V_n = sum_f w J_p^T J_p (n, 3, 3)
        w_blocks = wj_camera @ j_point[:, None]
        flat_w = w_blocks.reshape(n_views * n_c, -1)  # (F n_c, 3 n)
        jtj_point = np.matmul(j_point.transpose(0, 2, 1), j_point)  # (F, 3, 3)
        v_blocks = np.tensordot(omega.T, jtj_point, axes=(1, 0))  # (n, 3, 3)
        g_point = ((omega[..., None] * residual) @ j_point).sum(axis=0)  # (n, 3)
        improved = False
        while damping < 1e12:
            u = u_blocks + damping * (np.diagonal(u_blocks, axis1=1, axis2=2)[:, None] * eye_c)
            u += 1e-9 * eye_c
            v = v_blocks + damping * (np.diagonal(v_blocks, axis1=1, axis2=2)[:, None] * eye_3)
            v += 1e-9 * eye_3
            v_inverse = np.linalg.inv(v)
            # W V^-1, column by column (sums of products: numpy's stacked matmul is slow on
            # many 3 x 3 matrices)
            y_blocks = w_blocks[..., 0, None] * v_inverse[:, 0]
            y_blocks += w_blocks[..., 1, None] * v_inverse[:, 1]
            y_blocks += w_blocks[..., 2, None] * v_inverse[:, 2]
            flat_y = y_blocks.reshape(n_views * n_c, -1)
            schur = -flat_y @ flat_w.T  # - W V^-1 W^T
            for f in range(n_views):
                block = slice(f * n_c, (f + 1) * n_c)
                schur[block, block] += u[f]
            right = -g_camera.ravel() + flat_y @ g_point.ravel()
            try:
                step_camera = np.linalg.solve(schur, right)
            except np.linalg.LinAlgError:
                damping *= 10.0
                continue
            coupled = (step_camera @ flat_w).reshape(-1, 3)  # W^T step, (n, 3)
            pulled = g_point + coupled
            step_point = -sum(v_inverse[:, :, j] * pulled[:, j, None] for j in range(3))
            step_camera = step_camera.reshape(n_views, n_c)
            new_rot = Rotation.from_rotvec(step_camera[:, :3]).as_matrix() @ rot
            new_scale = scale * np.exp(step_camera[:, 5]) if free_scale else scale
            new_offset = offset + step_camera[:, 3:5]
            new_pts = pts + step_point
            new_residual = residual_of(new_rot, new_scale, new_offset, new_pts)
            trial = cost_of(new_residual)
            if np.isfinite(trial) and trial <= current:
                improved = current - trial > BUNDLE_FTOL * current
                rot, scale, offset, pts = new_rot, new_scale, new_offset, new_pts
                residual, current = new_residual, trial
                damping = max(damping / 3.0, 1e-9)
                break
            damping *= 4.0
        if not improved:
            break
    refined = points.copy()
    refined[columns] = pts
    return rot, scale, offset, refined


@dataclass(frozen=True)
class RobustModel:
    """Everything the robust triangulation of a point needs, fitted on calibration frames.

    With a model, every (frame, point) is triangulated from its own observations alone
    (:func:`robust_points`), so a recording can be processed in any blocks of frames, in
    turn or in parallel, with the same result. :func:`fit_robust_model` fits it on the
    calibration frames (:func:`calibration_frames`) and their neighbours.

    Attributes
    ----------
    rotations, scales, offsets : (F, 3, 3), (F,), (F, 2) arrays
        The metric affine cameras after the bundle adjustment (before the gauge is fixed).
    sigmas : tuple of float
        The robust standard deviation (pixels) of each reweighting round, estimated on
        the calibration frames' observations.
    last_applied : bool
        Whether the weights of the last round are kept (False when the rounds stopped
        because the calibration frames' weights no longer changed).
    jump_limit : float or None
        The distance off the local cubic beyond which a two-view point is withheld
        (3-D units of the cameras); None: no test (fewer than 5 frames, or no point
        three views confirm).
    start : AffineFit
        The plain Algorithm S of the calibration frames (singular values, rank-3
        residual, complete columns, forced upgrade).
    n_frames : int
        Frames of the whole recording.
    bridges : tuple of Bridge
        Of the start (:class:`mvfactor.affine.overlap.Bridge`).

    """

    rotations: FloatArray
    scales: FloatArray
    offsets: FloatArray
    sigmas: tuple[float, ...]
    last_applied: bool
    jump_limit: float | None
    start: AffineFit
    n_frames: int
    bridges: tuple[Bridge, ...] = ()


def calibration_frames(n_frames: int, n_points: int) -> NDArray[np.intp]:
    """Return the frames the cameras are refined on: evenly spread, <= MAX_REFINE_COLUMNS columns.

    Parameters
    ----------
    n_frames, n_points : int
        Of the whole recording.

    Returns
    -------
    (k,) int array
        Sorted frame indices, the first and the last frame among them; every frame when
        ``n_frames * n_points <= MAX_REFINE_COLUMNS``.

    """
    return _refine_columns(n_frames, n_points)


def model_frames(n_frames: int, n_points: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Return the frames :func:`fit_robust_model` reads, and the calibration frames among them.

    Returns
    -------
    gathered : (m,) int array
        The calibration frames and the ``JUMP_WINDOW`` frames either side of each (the
        temporal jump test looks at a point's neighbours), sorted.
    calibration : (k,) int array
        :func:`calibration_frames`, a subset of ``gathered``.

    """
    calibration = calibration_frames(n_frames, n_points)
    windows = calibration[:, None] + np.arange(-JUMP_WINDOW, JUMP_WINDOW + 1)[None, :]
    gathered = np.unique(np.clip(windows, 0, max(n_frames - 1, 0)))
    return gathered, calibration


def _weights(xy: FloatArray, confidence: FloatArray | None) -> tuple[BoolArray, FloatArray]:
    """Observed mask and base weights (confidence; NaN counts as 1), (F, n_frames, n_points)."""
    return ~np.isnan(xy[..., 0]), detection_weights(xy, confidence)


def _reweight(
    cameras: tuple[FloatArray, FloatArray, FloatArray],
    xy_flat: FloatArray,
    seen: BoolArray,
    weight: FloatArray,
    schedule: tuple[tuple[float, ...], bool] | None = None,
) -> tuple[FloatArray, tuple[float, ...], bool]:
    """Step 3's reweighting rounds; each column's weights depend on its own data only.

    Huber's M-estimate first (a convex problem: no early, wrong rejection), then the
    rejection of what lies beyond REJECT, then the fit without it. The robust scale of
    each round and when to stop are decided on the columns given (the calibration
    frames'); with a ``schedule`` (the sigmas and ``last_applied`` of such a run) they are
    replayed on any others.
    Returns the robust weights (F, n), the sigmas and whether the last round was kept.
    """
    rotations, scales, offsets = cameras
    robust_weight = np.ones(seen.shape)
    sigmas: list[float] = []
    n_rounds = 12 if schedule is None else len(schedule[0])
    for round_ in range(n_rounds):
        rejecting = round_ >= 8
        points = _triangulate(rotations, scales, offsets, xy_flat, seen, weight * robust_weight)
        distance = _standardised(
            _distances(rotations, scales, offsets, points, xy_flat), weight * robust_weight
        )
        if schedule is None:
            sigma = _robust_sigma(distance[seen & (robust_weight > 0)])
        else:
            sigma = schedule[0][round_]
        sigmas.append(sigma)
        updated = _huber_weights(distance, sigma, reject=rejecting)
        updated = np.where(np.isnan(distance), robust_weight, updated)
        if schedule is None:
            if rejecting and np.array_equal(updated, robust_weight):
                return robust_weight, tuple(sigmas), False
        elif round_ == n_rounds - 1 and not schedule[1]:
            return robust_weight, tuple(sigmas), False
        robust_weight = updated
    return robust_weight, tuple(sigmas), True


def _classify(
    cameras: tuple[FloatArray, FloatArray, FloatArray],
    xy: FloatArray,
    weight: FloatArray,
    robust_weight: FloatArray,
    sigma: float,
) -> tuple[FloatArray, NDArray[np.int8], BoolArray]:
    """Rescue, final triangulation and status of (F, n_frames, n_points) observations.

    Returns the points (n_frames * n_points, 3), the status (F, n) and the two-view mask (n,).
    """
    rotations, scales, offsets = cameras
    n_views = xy.shape[0]
    xy_flat = xy.reshape(n_views, -1, 2)
    seen = ~np.isnan(xy_flat[..., 0])
    robust_weight = _rescue_by_leaving_one_out(
        rotations, scales, offsets, xy, seen, weight, robust_weight, sigma
    )
    robust_weight = _drop_ambiguous_pairs(
        rotations, scales, offsets, xy, seen, weight, robust_weight, sigma
    )
    points = _triangulate(rotations, scales, offsets, xy_flat, seen, weight * robust_weight)
    status = np.full(seen.shape, NOT_SEEN, dtype=np.int8)
    status[seen & (robust_weight >= 1.0)] = USED
    status[seen & (robust_weight > 0.0) & (robust_weight < 1.0)] = DOWN_WEIGHTED
    status[seen & (robust_weight == 0.0)] = REJECTED
    two_view = ((robust_weight > 0) & seen).sum(axis=0) == 2
    return points, status, two_view


def _withhold(
    points: FloatArray, status: NDArray[np.int8], seen: BoolArray, jumps: BoolArray
) -> BoolArray:
    """Withhold the jumps and the emptied points, in place; return the withheld mask (n,)."""
    points[jumps] = np.nan
    reconstructed = np.isfinite(points[:, 0])
    n_seen = seen.sum(axis=0)
    withheld = (n_seen >= 2) & ~reconstructed
    status[:, withheld] = np.where(seen[:, withheld], REJECTED, NOT_SEEN)
    status[:, n_seen == 1] = np.where(seen[:, n_seen == 1], ALONE, NOT_SEEN)
    return np.asarray(withheld)


def fit_robust_model(
    xy: FloatArray,
    confidence: FloatArray | None,
    camera: str,
    frames: NDArray[np.intp],
    calibration: NDArray[np.intp],
    n_frames: int,
    pairs: tuple[tuple[int, int], ...] = (),
) -> tuple[RobustModel, FloatArray, NDArray[np.int8], BoolArray]:
    """Fit the cameras, the robust scales and the jump limit on some frames of a recording.

    Parameters
    ----------
    xy : (F, m, n_points, 2) array
        The frames ``frames`` of the recording (pixels, NaN where not seen): at least
        :func:`model_frames`'s, or every frame.
    confidence : (F, m, n_points) array or None
    camera : {"orthographic", "weak-perspective"}
    frames : (m,) int array
        Their indices in the recording, sorted.
    calibration : (k,) int array
        :func:`calibration_frames` of the recording, all among ``frames``.
    n_frames : int
        Frames of the recording.
    pairs : tuple of (int, int)
        Left/right points of the body (:func:`mvfactor.skeletons.mirror_pairs`), for the
        start where one camera alone ties two groups (:mod:`mvfactor.affine.overlap.start`).

    Returns
    -------
    model : RobustModel
    points : (m * n_points, 3) array
        The given frames' points, before the gauge is fixed (:func:`robust_points`).
    status : (F, m * n_points) int8 array
    withheld : (m * n_points,) bool array

    """
    n_views, _, n_points, _ = xy.shape
    at = np.searchsorted(frames, calibration)
    observed_cal, base_weight_cal = _weights(
        xy[:, at], None if confidence is None else confidence[:, at]
    )

    # 1. Start: Algorithm S on the complete columns of the calibration frames, after
    # trimming the columns that lie off their rank-3 subspace (robust PCA by trimming),
    # so that gross errors bend neither the subspace nor the metric upgrade; where too
    # few points are seen by every camera, from the blocks of cameras that share some
    # (mvfactor.affine.overlap.start).
    begun = start_cameras(xy[:, at], camera, pairs)
    start, outlying_columns = begun.fit, begun.outlying
    start_xy = np.where(outlying_columns[None, :, :, None], np.nan, xy[:, at])
    rotations, scales, offsets = begun.rotations, begun.scales, begun.offsets
    sigma = _robust_sigma(
        _distances(rotations, scales, offsets, start.points3d.reshape(-1, 3), start_xy)
    )
    xy_cal = xy[:, at].reshape(n_views, -1, 2)
    seen_cal = observed_cal.reshape(n_views, -1)
    weight_cal = base_weight_cal.reshape(n_views, -1)
    set_aside = outlying_columns.reshape(1, -1) & seen_cal
    bundle_weight = weight_cal
    if len(begun.blocks) > 1 or begun.resected:
        # Assembled from blocks: a camera tied in by resection may have many gross errors
        # (the start tolerated them); the refinement sees what the start's cameras accept.
        robust_weight, _, _ = _reweight(
            (rotations, scales, offsets), xy_cal, seen_cal, weight_cal * ~set_aside
        )
        bundle_weight = weight_cal * (robust_weight > 0)
    points = _triangulate(rotations, scales, offsets, xy_cal, seen_cal, bundle_weight * ~set_aside)

    # 2. Refine the cameras (and the points of the calibration frames) jointly.
    rotations, scales, offsets, _ = _bundle_adjust(
        rotations, scales, offsets, points, xy_cal, seen_cal, bundle_weight, sigma, camera
    )
    cameras = (rotations, scales, offsets)

    # 3. The scales of the reweighting rounds decided on the calibration frames'
    # observations; with them, the given frames' points with the cameras fixed (a block
    # at a time: each column's weights depend on its own data only); then the jump limit
    # from the calibration frames.
    _, sigmas, last_applied = _reweight(cameras, xy_cal, seen_cal, weight_cal)
    points, status, two_view = _classified(cameras, (sigmas, last_applied), xy, confidence)
    seen = ~np.isnan(xy[..., 0]).reshape(n_views, -1)
    points3d = points.reshape(len(frames), n_points, 3)
    two_view_2d = two_view.reshape(len(frames), n_points)
    limit = _jump_limit(points3d, two_view_2d, frames, calibration, n_frames)
    jumps = np.zeros(two_view_2d.shape, dtype=bool)
    if limit is not None:
        rows = np.arange(len(frames))  # _off_trajectory looks for the neighbours given
        jumps = two_view_2d & (_off_trajectory(points3d, rows, frames, two_view_2d) > limit)
    withheld = _withhold(points, status, seen, jumps.ravel())
    model = RobustModel(
        rotations=rotations,
        scales=scales,
        offsets=offsets,
        sigmas=sigmas,
        last_applied=last_applied,
        jump_limit=limit,
        start=start,
        n_frames=n_frames,
        bridges=begun.bridges,
    )
    return model, points, status, withheld


def robust_points(
    model: RobustModel, xy: FloatArray, confidence: FloatArray | None, first_frame: int = 0
) -> tuple[FloatArray, NDArray[np.int8], BoolArray]:
    """Triangulate consecutive frames of a recording robustly, with a model's cameras fixed.

    Parameters
    ----------
    model : RobustModel
    xy : (F, m, n_points, 2) array
        Frames ``first_frame .. first_frame + m - 1`` of the recording, pixels, NaN where
        not seen. The temporal jump test of a frame needs ``JUMP_WINDOW`` frames either
        side: the first and last ``JUMP_WINDOW`` of these (unless they are the
        recording's own first and last) get no test, so pass them with that many extra
        frames each side and keep the inner ones.
    confidence : (F, m, n_points) array or None
    first_frame : int
        The recording's index of the first frame given.

    Returns
    -------
    points : (m * n_points, 3) array
        Before the gauge is fixed: :func:`algorithm_s_robust` then moves the origin to
        the centroid of every reconstructed point.
    status : (F, m * n_points) int8 array
    withheld : (m * n_points,) bool array

    """
    n_views, n_local, n_points, _ = xy.shape
    cameras = (model.rotations, model.scales, model.offsets)
    schedule = (model.sigmas, model.last_applied)
    points, status, two_view = _classified(cameras, schedule, xy, confidence)
    seen = ~np.isnan(xy[..., 0]).reshape(n_views, -1)
    jumps = np.zeros((n_local, n_points), dtype=bool)
    if model.jump_limit is not None and n_local >= 5:
        frames = first_frame + np.arange(n_local)
        # the frames whose whole window (within the recording) these frames hold, so that a
        # recording in blocks with JUMP_WINDOW frames of overlap is tested as a whole one
        low = np.maximum(frames - JUMP_WINDOW, 0) >= first_frame
        high = np.minimum(frames + JUMP_WINDOW, model.n_frames - 1) <= frames[-1]
        inner = np.flatnonzero(low & high)
        two_view_2d = two_view.reshape(n_local, n_points)
        off = _off_trajectory(
            points.reshape(n_local, n_points, 3), inner, frames, two_view_2d[inner]
        )
        jumps[inner] = two_view_2d[inner] & (off > model.jump_limit)
    withheld = _withhold(points, status, seen, jumps.ravel())
    return points, status, withheld


def _classified(
    cameras: tuple[FloatArray, FloatArray, FloatArray],
    schedule: tuple[tuple[float, ...], bool],
    xy: FloatArray,
    confidence: FloatArray | None,
) -> tuple[FloatArray, NDArray[np.int8], BoolArray]:
    """Run the reweighting rounds of ``schedule`` and :func:`_classify`, block by block.

    ``xy`` (F, m, n_points, 2); returns the points (m * n_points, 3), the status (F, m *
    n_points) and the two-view mask (m * n_points,), as one call on every column would:
    each column's weights depend on its own observations only, so the rounds need hold
    arrays of the size of a block of ``BLOCK_COLUMNS`` columns, not of the recording.
    """
    n_views, n_local, n_points, _ = xy.shape
    block = max(BLOCK_COLUMNS // max(n_points, 1), 1)
    points = np.empty((n_local * n_points, 3))
    status = np.empty((n_views, n_local * n_points), dtype=np.int8)
    two_view = np.empty(n_local * n_points, dtype=bool)
    for first in range(0, n_local, block):
        part = xy[:, first : first + block]
        observed, base_weight = _weights(
            part, None if confidence is None else confidence[:, first : first + block]
        )
        weight = base_weight.reshape(n_views, -1)
        robust_weight, _, _ = _reweight(
            cameras,
            part.reshape(n_views, -1, 2),
            observed.reshape(n_views, -1),
            weight,
            schedule=schedule,
        )
        mine = slice(first * n_points, first * n_points + weight.shape[1])
        points[mine], status[:, mine], two_view[mine] = _classify(
            cameras, part, weight, robust_weight, schedule[0][-1]
        )
    return points, status, two_view


def normalise_cameras(
    model: RobustModel, camera: str, centre: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, float]:
    """Fix the gauge of a model's cameras: mean s_f^2 = 1, camera 1's axes, origin ``centre``.

    Parameters
    ----------
    model : RobustModel
    camera : {"orthographic", "weak-perspective"}
    centre : (3,) array
        The centroid of the reconstructed points of :func:`robust_points`.

    Returns
    -------
    rotations, scales, offsets : (F, 3, 3), (F,), (F, 2) arrays
    transform : (3, 3) array, and k : float
        A point X of :func:`robust_points` becomes ``k * (X - centre) @ transform.T``.

    """
    rotations, scales, offsets = model.rotations, model.scales, model.offsets
    k = 1.0
    if camera != "orthographic":
        k = float(np.sqrt(np.mean(scales**2)))
        scales = scales / k
    gauge = rotations[0]
    rotations = rotations @ gauge.T
    # the centroid of the normalised points is k * gauge @ centre
    offsets = offsets + np.einsum("fck,k->fc", _projection(rotations, scales), k * gauge @ centre)
    return rotations, scales, offsets, gauge, k


def algorithm_s_robust(
    xy: FloatArray,
    camera: str = "weak-perspective",
    confidence: FloatArray | None = None,
    pairs: tuple[tuple[int, int], ...] = (),
) -> RobustFit:
    """Algorithm S fitted to every observation, weighted by confidence, outliers rejected.

    Parameters
    ----------
    xy : (F, n_frames, n_points, 2) array
        Pixels, NaN where not seen.
    camera : {"orthographic", "weak-perspective"}
    confidence : (F, n_frames, n_points) array, optional
        Detection confidence in [0, 1], the weight of each observation (NaN counts as 1).
    pairs : tuple of (int, int)
        Left/right points of the body (:func:`mvfactor.skeletons.mirror_pairs`): where a
        single camera alone ties two groups of cameras, the start places one group as the
        mirror image of the other across the body (:class:`mvfactor.affine.overlap.Bridge`).

    Returns
    -------
    RobustFit
        The cameras and points in the usual world frame (camera 1's axes; origin at the
        centroid of the reconstructed points), the status of every observation and the
        withheld points.

    Raises
    ------
    InputError, FactorizationError
        As :func:`~mvfactor.affine.factorization.algorithm_s` (the start needs 4 points seen by
        every view), and when a camera has no usable observation.

    Notes
    -----
    The cameras, the robust scale of every reweighting round and the jump limit come
    from the calibration frames (:func:`calibration_frames`, all frames of a recording
    of up to ``MAX_REFINE_COLUMNS`` columns); every point is then triangulated from
    its own observations with them (:func:`robust_points`), which is what lets
    :mod:`mvfactor.chunked` process a recording in blocks with the same result.

    """
    n_views, n_frames, n_points, _ = xy.shape
    gathered, calibration = model_frames(n_frames, n_points)
    with progress.task("robust Algorithm S", total=2, unit="steps") as bar:
        if gathered.size == n_frames:
            model, points, status, withheld = fit_robust_model(
                xy, confidence, camera, gathered, calibration, n_frames, pairs
            )
            bar.advance(2)
        else:
            model, _, _, _ = fit_robust_model(
                xy[:, gathered],
                None if confidence is None else confidence[:, gathered],
                camera,
                gathered,
                calibration,
                n_frames,
                pairs,
            )
            bar.advance()
            points, status, withheld = _robust_points_in_blocks(model, xy, confidence)
            bar.advance()
        return finish_robust(model, camera, xy, points, status, withheld)


def _robust_points_in_blocks(
    model: RobustModel, xy: FloatArray, confidence: FloatArray | None
) -> tuple[FloatArray, NDArray[np.int8], BoolArray]:
    """:func:`robust_points` of every frame, a block of frames at a time.

    Each column is decided from its own observations (and its neighbours in time, for the
    jump test, which each block reads ``JUMP_WINDOW`` frames beyond its ends), so the
    result is that of one call on every frame, in a fraction of the memory: the rounds
    of reweighting hold a few arrays of the size of the block, not of the recording.
    """
    n_views, n_frames, n_points, _ = xy.shape
    block = max(BLOCK_COLUMNS // max(n_points, 1), 4 * JUMP_WINDOW)
    points = np.empty((n_frames * n_points, 3))
    status = np.empty((n_views, n_frames * n_points), dtype=np.int8)
    withheld = np.empty(n_frames * n_points, dtype=bool)
    for first in range(0, n_frames, block):
        last = min(first + block, n_frames)
        low, high = max(first - JUMP_WINDOW, 0), min(last + JUMP_WINDOW, n_frames)
        part = robust_points(
            model,
            xy[:, low:high],
            None if confidence is None else confidence[:, low:high],
            first_frame=low,
        )
        inner = slice((first - low) * n_points, (last - low) * n_points)
        mine = slice(first * n_points, last * n_points)
        points[mine], status[:, mine], withheld[mine] = (
            part[0][inner],
            part[1][:, inner],
            part[2][inner],
        )
    return points, status, withheld


def robust_sums(
    model: RobustModel,
    xy: FloatArray,
    points: FloatArray,
    status: NDArray[np.int8],
) -> tuple[FloatArray, int, FloatArray, FloatArray]:
    """Return the sums over some frames that :func:`finish_robust` needs (they add up).

    Returns the sum of the reconstructed points (3,), their number, and per camera the
    sum of squared reprojection distances (px^2, cameras before the gauge is fixed:
    distances do not depend on it) and the count of the used and down-weighted
    observations.
    """
    n_views = xy.shape[0]
    finite = np.isfinite(points[:, 0])
    distance = _distances(model.rotations, model.scales, model.offsets, points, xy)
    counted = ((status == USED) | (status == DOWN_WEIGHTED)).reshape(n_views, -1)
    distance2 = np.where(counted, distance, 0.0) ** 2
    return (
        points[finite].sum(axis=0),
        int(np.count_nonzero(finite)),
        distance2.reshape(n_views, -1).sum(axis=1),
        counted.reshape(n_views, -1).sum(axis=1).astype(np.float64),
    )


def check_views(count: FloatArray) -> None:
    """Raise when a view has no usable observation (``count`` of :func:`robust_sums`)."""
    for view, n_used in enumerate(count):
        if n_used == 0:
            raise InputError(
                f"View {view + 1} has no usable observation after outlier rejection; expected "
                "detections consistent with the other views."
            )


def finish_robust(
    model: RobustModel,
    camera: str,
    xy: FloatArray,
    points: FloatArray,
    status: NDArray[np.int8],
    withheld: BoolArray,
) -> RobustFit:
    """Fix the gauge and gather the result of :func:`robust_points` over every frame."""
    n_views, n_frames, n_points, _ = xy.shape
    block = max(BLOCK_COLUMNS // max(n_points, 1), 1)
    sums = [
        robust_sums(
            model,
            xy[:, first : first + block],
            points[first * n_points : (first + block) * n_points],
            status[:, first * n_points : (first + block) * n_points],
        )
        for first in range(0, n_frames, block)
    ]
    total = np.sum([part[0] for part in sums], axis=0)
    n_finite = sum(part[1] for part in sums)
    sq_sum = np.sum([part[2] for part in sums], axis=0)
    count = np.sum([part[3] for part in sums], axis=0)
    check_views(count)
    centre = total / n_finite if n_finite else np.zeros(3)
    rotations, scales, offsets, gauge, k = normalise_cameras(model, camera, centre)
    points = k * (points - centre) @ gauge.T
    motion = _motion(rotations, scales)
    warn_if_model_misfits(motion, camera, "Algorithm S (robust)")
    start = model.start
    fit = AffineFit(
        motion=motion,
        offset=offsets,
        points3d=points.reshape(n_frames, n_points, 3),
        singular_values=start.singular_values,
        residual_rms=start.residual_rms,
        n_complete_columns=start.n_complete_columns,
        reprojection_sq_sum=sq_sum,
        reprojection_count=count,
        metric_forced=start.metric_forced,
    )
    return RobustFit(
        fit=fit,
        status=status.reshape(n_views, n_frames, n_points),
        withheld=withheld.reshape(n_frames, n_points),
        sigma=model.sigmas[-1],
        bridges=model.bridges,
    )


def _off_cubic(
    points3d: FloatArray, rows: NDArray[np.intp], frames: NDArray[np.intp], at: NDArray[np.intp]
) -> FloatArray:
    """(len(at), n_points) distances of points off the cubic through their neighbours.

    ``points3d`` holds the frames ``frames`` (sorted); ``rows`` are the positions of the
    frames ``at``, whose neighbours at -2, -1, +1, +2 must be among ``frames``.
    """
    x = points3d

    def near(d: int) -> FloatArray:
        return x[np.searchsorted(frames, at + d)]

    predicted = (-near(-2) + 4.0 * near(-1) + 4.0 * near(1) - near(2)) / 6.0
    return np.asarray(np.linalg.norm(x[rows] - predicted, axis=-1))


def _off_trajectory(
    points3d: FloatArray,
    rows: NDArray[np.intp],
    frames: NDArray[np.intp],
    suspects: BoolArray,
) -> FloatArray:
    """(len(rows), n_points) distances of the ``suspects`` off their trajectories; NaN elsewhere.

    ``points3d`` holds the frames ``frames`` (sorted); ``rows`` index the frames tested and
    ``suspects`` (len(rows), n_points) the points tested there. With the point at all
    four neighbours -2, -1, +1, +2, the distance off the cubic through them
    (:func:`_off_cubic`). Otherwise -- gaps are common where detections go missing in
    blocks -- off the quadratic through the three nearest neighbours within
    ``JUMP_WINDOW`` frames (extrapolated when they are all on one side, just after or
    before a gap), divided by ``JUMP_GAP_SLACK``; with fewer than three, NaN (the point
    is not tested).
    """
    at = frames[rows]
    off = np.full(suspects.shape, np.nan)
    if not suspects.any():
        return off
    full = np.ones(rows.shape, dtype=bool)
    for d in (-2, -1, 1, 2):
        full &= np.isin(at + d, frames)
    if full.any():
        off[full] = _off_cubic(points3d, rows[full], frames, at[full])
    r, p = np.nonzero(suspects & ~np.isfinite(off) & np.isfinite(points3d[rows, :, 0]))
    if r.size == 0:
        return off
    steps = np.r_[-np.arange(JUMP_WINDOW, 0, -1), np.arange(1, JUMP_WINDOW + 1)]
    neighbours = np.full((r.size, steps.size, 3), np.nan)
    for k, d in enumerate(steps):
        position = np.minimum(np.searchsorted(frames, at[r] + d), frames.size - 1)
        there = frames[position] == at[r] + d
        neighbours[there, k] = points3d[position[there], p[there]]
    known = np.isfinite(neighbours[..., 0])
    # the three nearest in time: the quadratic through them (a wider fit strays from fast
    # motion, the feet of a walk at 10 Hz, by more than the limit)
    nearest = np.argsort(np.where(known, np.abs(steps)[None, :], np.inf), axis=1, kind="stable")
    known[np.arange(r.size)[:, None], nearest[:, 3:]] = False
    enough = known.sum(axis=1) >= 3
    basis = np.stack([np.ones(steps.size), steps, steps.astype(float) ** 2], axis=1)  # (k, 3)
    w = (known & enough[:, None]).astype(float)
    normal = np.einsum("nk,ki,kj->nij", w, basis, basis)
    normal[~enough] = np.eye(3)
    right = np.einsum("nk,ki,nkc->nic", w, basis, np.nan_to_num(neighbours))
    predicted = np.linalg.solve(normal, right)[:, 0]  # the fit at the tested frame
    distance = np.linalg.norm(points3d[rows[r], p] - predicted, axis=-1) / JUMP_GAP_SLACK
    off[r[enough], p[enough]] = distance[enough]
    return off


def _jump_limit(
    points3d: FloatArray,
    two_view: BoolArray,
    frames: NDArray[np.intp],
    calibration: NDArray[np.intp],
    n_frames: int,
) -> float | None:
    """Return the distance off the local cubic beyond which a two-view point jumps.

    Two views check a point only across their epipolar direction: a gross error along it
    passes. Such a point shows as a jump off its trajectory: its distance from the cubic
    through its neighbours at t - 2, t - 1, t + 1, t + 2,
    ``(-X[t-2] + 4 X[t-1] + 4 X[t+1] - X[t+2]) / 6`` (exact for cubic motion, so smooth
    movement leaves little), beyond both ``JUMP_LIMIT`` times the median of that distance
    over the points three or more views confirm and ``JUMP_FLOOR`` of the body's size (the
    RMS distance of the points from their centroid in a frame, median over the frames):
    both medians over the calibration frames. None when there is nothing to measure.
    """
    if n_frames < 5:
        return None
    centres = calibration[(calibration >= 2) & (calibration < n_frames - 2)]
    if centres.size == 0:
        return None
    rows = np.searchsorted(frames, centres)
    off = _off_cubic(points3d, rows, frames, centres)  # NaN where a neighbour is missing
    confirmed = ~two_view[rows] & np.isfinite(off)
    if not confirmed.any():
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # frames with no point
        at = points3d[np.searchsorted(frames, calibration)]
        centre = np.nanmean(at, axis=1, keepdims=True)
        spread = np.sqrt(np.nanmean(np.sum((at - centre) ** 2, axis=-1), axis=1))
    size = float(np.nanmedian(spread)) if np.isfinite(spread).any() else 0.0
    return max(JUMP_LIMIT * float(np.median(off[confirmed])), JUMP_FLOOR * size)


def _rescue_by_leaving_one_out(
    rotations: FloatArray,
    scales: FloatArray,
    offsets: FloatArray,
    xy: FloatArray,
    seen: BoolArray,
    weight: FloatArray,
    robust_weight: FloatArray,
    sigma: float,
) -> FloatArray:
    """For points of 3+ views that rejection emptied, keep all views but one if they agree.

    An outlier among three views can pull the least-squares point so far that every view
    looks wrong; leaving each view out in turn finds the subset that agrees. When more
    than one subset agrees the wrong view cannot be told (two views only check the error
    across their epipolar direction), so the point stays withheld rather than guessed.
    """
    n_views = seen.shape[0]
    xy_flat = xy.reshape(n_views, -1, 2)
    accepted = (robust_weight > 0) & seen
    candidates = (seen.sum(axis=0) >= 3) & (accepted.sum(axis=0) < 2)
    if not candidates.any():
        return robust_weight
    index = np.flatnonzero(candidates)
    n_agreeing, best_view = _leave_one_out(
        (rotations, scales, offsets), xy_flat[:, index], seen[:, index], weight[:, index], sigma
    )
    rescued = n_agreeing == 1
    updated = robust_weight.copy()
    columns = index[rescued]
    updated[:, columns] = np.where(seen[:, columns], 1.0, updated[:, columns])
    updated[best_view[rescued], columns] = 0.0
    return updated


def _leave_one_out(
    cameras: tuple[FloatArray, FloatArray, FloatArray],
    xy: FloatArray,
    seen: BoolArray,
    weight: FloatArray,
    sigma: float,
) -> tuple[NDArray[np.int_], NDArray[np.int_]]:
    """For (F, n) observations: how many single views, left out, leave views that agree.

    Returns, per column, the number of such views and the last one found (-1 for none).
    The views left agree when every one reprojects within ``REJECT * sigma`` (standardised)
    of the point they triangulate.
    """
    n_views, n_columns = seen.shape
    best_view = np.full(n_columns, -1)
    n_agreeing = np.zeros(n_columns, dtype=int)
    for left_out in range(n_views):
        trial = seen.copy()
        trial[left_out] = False
        _, worst = _worst_residual(cameras, xy, seen, weight * trial, trial)
        agrees = (worst <= REJECT * sigma) & seen[left_out]
        n_agreeing += agrees
        best_view[agrees] = left_out
    return n_agreeing, best_view


def _worst_residual(
    cameras: tuple[FloatArray, FloatArray, FloatArray],
    xy: FloatArray,
    seen: BoolArray,
    weight: FloatArray,
    counted: BoolArray,
) -> tuple[FloatArray, FloatArray]:
    """Triangulate (F, n) observations with ``weight``; their standardised distances.

    Returns the distances (F, n) and, per column, the largest among the ``counted``
    views (inf where the point cannot be triangulated).
    """
    points = _triangulate(*cameras, xy, seen, weight)
    distance = _standardised(np.linalg.norm(_project(*cameras, points) - xy, axis=-1), weight)
    worst = np.nanmax(np.where(counted, distance, 0.0), axis=0)
    return distance, np.where(np.isfinite(points[:, 0]), worst, np.inf)


def _drop_ambiguous_pairs(
    rotations: FloatArray,
    scales: FloatArray,
    offsets: FloatArray,
    xy: FloatArray,
    seen: BoolArray,
    weight: FloatArray,
    robust_weight: FloatArray,
    sigma: float,
) -> FloatArray:
    """Empty the three-view points whose rejected view could as well be another one.

    Three views see a point, one is rejected and the other two agree. But an error along
    a pair's epipolar direction is invisible to that pair: when leaving out another of the
    three views leaves a pair that agrees too, the data cannot tell which view was wrong,
    and the point kept could be the wrong one (measured: 233 mm off, the good view
    rejected, with uninformative confidences). Such points are emptied, to be withheld,
    unless the rejected view's confidence is below ``TRUSTED_REJECTION`` times that of
    the views kept: then the confidence decides, as the reweighting did. When the three
    views, triangulated together, all lie within the threshold, the rejection was the
    noise's (a clean view measured against the point of the other two alone): the views
    are taken back, with their Huber weights in that fit.
    """
    n_views = seen.shape[0]
    xy_flat = xy.reshape(n_views, -1, 2)
    accepted = (robust_weight > 0) & seen
    rejected = seen & ~accepted
    # a rejected view far less confident than those kept is taken to be the wrong one
    kept_weight = np.min(np.where(accepted, weight, np.inf), axis=0)
    rejected_weight = np.max(np.where(rejected, weight, 0.0), axis=0)
    candidates = (
        (seen.sum(axis=0) == 3)
        & (accepted.sum(axis=0) == 2)
        & (rejected_weight >= TRUSTED_REJECTION * kept_weight)
    )
    if not candidates.any():
        return robust_weight
    index = np.flatnonzero(candidates)
    cameras = (rotations, scales, offsets)
    sub_xy, sub_seen, sub_weight = xy_flat[:, index], seen[:, index], weight[:, index]
    n_agreeing, _ = _leave_one_out(cameras, sub_xy, sub_seen, sub_weight, sigma)
    # the three together within the threshold: the rejection was the noise's, undo it
    distance, worst = _worst_residual(cameras, sub_xy, sub_seen, sub_weight, sub_seen)
    agree = worst <= REJECT * sigma
    updated = robust_weight.copy()
    restored = index[agree]
    huber = _huber_weights(distance[:, agree], sigma, reject=False)
    updated[:, restored] = np.where(seen[:, restored], huber, 0.0)
    updated[:, index[~agree & (n_agreeing > 1)]] = 0.0
    return updated


def _standardised(distance: FloatArray, weights: FloatArray) -> FloatArray:
    """Residual distances divided by their expected share of the noise.

    A point seen by k views is fitted to 2k numbers with 3 unknowns, so its residuals
    hold only (2k - 3) / 2k of the noise variance: a point seen by two views reprojects
    twice as close as the noise. Dividing by the square root of that share puts the
    residuals on the noise's own scale (on average over the views) before they are
    compared with one threshold.
    """
    k = (weights > 0).sum(axis=0)
    share = np.sqrt(np.maximum(2 * k - 3, 1) / np.maximum(2 * k, 1))
    return distance / share[None, :]


def _distances(
    rotations: FloatArray,
    scales: FloatArray,
    offsets: FloatArray,
    points: FloatArray,
    xy: FloatArray,
) -> FloatArray:
    """(F, n) distances between observations and reprojections; NaN where either is NaN."""
    n_views = xy.shape[0]
    predicted = _project(rotations, scales, offsets, points)
    return np.linalg.norm(predicted - xy.reshape(n_views, -1, 2), axis=-1)
