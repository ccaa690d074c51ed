"""Algorithm S and Algorithm R of Tan, Kawabata & Ishikawa, with the affine triangulation.

Both algorithms factor centred measurement matrices (see
:mod:`mvfactor.affine.measurement`) into a rank-3 motion matrix M and shape S:

- **Algorithm S** (Eq. 4-5) factors the stacked 2F x PT matrix W once: one
  motion matrix for the whole recording, so every frame shares one frame.
- **Algorithm R** (Eq. 1-3) factors each frame's 2F x P matrix W(t) on its own.
  Each frame gets its own rotation (and mirror); :func:`algorithm_r` also
  returns the frames aligned onto a common reference by orthogonal Procrustes.

Missing points: the factorization uses the complete columns (points seen by
every view). A point seen by at least two views but not all is then
triangulated with the recovered affine cameras (:func:`triangulate_affine`).
A point seen by fewer than two views is NaN.

World frame of the results: the world origin is the centroid of the complete
columns (Eq. 2) and the axes are camera 1's (x right, y down, z along its
viewing direction). What remains undetermined is the mirror image (a
reflection through camera 1's image plane) and, for weak perspective, the
global scale.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.affine.alignment import orthogonal_procrustes
from mvfactor.affine.measurement import (
    CHUNK_COLUMNS,
    complete_columns,
    complex_rows,
    image_centroids,
    iter_measurement_chunks,
    measurement_matrices,
)
from mvfactor.affine.metric import metric_upgrade
from mvfactor.cameras import nearest_rotation
from mvfactor.errors import (
    DegenerateDataWarning,
    FactorizationError,
    InputError,
    MetricUpgradeWarning,
)

__all__ = [
    "AffineFit",
    "GramFit",
    "GramSums",
    "algorithm_r",
    "algorithm_s",
    "fit_from_gram",
    "gram_sums",
    "project_points",
    "rough_centre",
    "triangulate_affine",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: A singular value below this fraction of the largest counts as zero when the
#: rank of W is judged (noise-free rank-3 data reach about 1e-8 via the Gram route).
RANK_TOLERANCE = 1e-6
#: The fewest complete columns (points seen by every view) a factorization uses.
MIN_COMPLETE_COLUMNS = 4
#: Triangulation gives up where the 3 x 3 normal matrix is this badly conditioned
#: (views along nearly the same axis see the point's depth poorly).
MAX_TRIANGULATION_CONDITION = 1e8


@dataclass(frozen=True)
class AffineFit:
    """What an algorithm recovered, before labels are attached.

    Attributes
    ----------
    motion : (2F, 3) array
        Metric motion matrix M in the result's world frame (Algorithm R: the
        consensus of the aligned frames).
    offset : (F, 2) array
        Image of the world origin in each camera (the Eq. 2 centroids).
    points3d : (n_frames, n_points, 3) array
        NaN where not recoverable.
    singular_values : (k,) or (n_frames, k) array
        Of W (Algorithm S) or of each W(t) (Algorithm R).
    residual_rms : float
        RMS over the entries of the centred matrices of the rank-3 residual, px.
    n_complete_columns : int
        Points seen by every view, the ones the factorization used.
    reprojection_sq_sum, reprojection_count : (F,) arrays
        Per camera over the observations of reconstructed points: the sum of
        squared distances (px^2) between observed and reprojected points, and
        their count.
    raw_points3d, raw_motion : arrays or None
        Algorithm R only: every frame in its own frame, as the paper has it,
        (n_frames, n_points, 3) and (n_frames, 2F, 3).
    frame_transforms : (n_frames, 3, 3) array or None
        Algorithm R only: orthogonal R(t) taking raw frame t to the common one,
        ``points3d[t] = raw_points3d[t] @ frame_transforms[t].T``.
    metric_forced : int
        Problems (1 for S, frames for R) where L had to be forced positive definite.

    """

    motion: FloatArray
    offset: FloatArray
    points3d: FloatArray
    singular_values: FloatArray
    residual_rms: float
    n_complete_columns: int
    reprojection_sq_sum: FloatArray
    reprojection_count: FloatArray
    raw_points3d: FloatArray | None = None
    raw_motion: FloatArray | None = None
    frame_transforms: FloatArray | None = None
    metric_forced: int = 0


def triangulate_affine(
    motion: FloatArray, rows: FloatArray, observed: BoolArray, weights: FloatArray | None = None
) -> FloatArray:
    """Least-squares 3-D points from the views that see them, affine cameras.

    Parameters
    ----------
    motion : (2F, 3) or (n, 2F, 3) array
        Metric motion matrix, shared or one per column.
    rows : (2F, n) array
        Centred image coordinates (columns of W), NaN where not seen.
    observed : (F, n) bool array
        Where each column is seen.
    weights : (F, n) array, optional
        Non-negative weight of each observation (e.g. confidence); 0 leaves it out.

    Returns
    -------
    (n, 3) array
        The point s minimising sum over observing views of w_f |W_f - M_f s|^2; NaN
        where fewer than two views (of non-zero weight) see the point or they see its
        depth poorly.

    """
    n_views = observed.shape[0]
    weight = observed.astype(np.float64)  # (F, n)
    if weights is not None:
        weight = weight * np.where(observed, weights, 0.0)
    values = np.where(np.isnan(rows), 0.0, rows)
    wx, wy = weight * values[:n_views], weight * values[n_views:]
    mi, mj = motion[..., :n_views, :], motion[..., n_views:, :]
    if motion.ndim == 2:
        outer = np.einsum("fi,fj->fij", mi, mi) + np.einsum("fi,fj->fij", mj, mj)
        normal = np.einsum("fn,fij->nij", weight, outer)
        rhs = wx.T @ mi + wy.T @ mj
    else:
        outer = np.einsum("nfi,nfj->nfij", mi, mi) + np.einsum("nfi,nfj->nfij", mj, mj)
        normal = np.einsum("fn,nfij->nij", weight, outer)
        rhs = np.einsum("fn,nfi->ni", wx, mi) + np.einsum("fn,nfi->ni", wy, mj)
    points = np.full((observed.shape[1], 3), np.nan)
    enough = (weight > 0).sum(axis=0) >= 2
    if not enough.any():
        return points
    smallest, largest = symmetric_eigenvalue_range(normal[enough])
    well = smallest * MAX_TRIANGULATION_CONDITION > largest
    index = np.flatnonzero(enough)[well]
    points[index] = np.linalg.solve(normal[index], rhs[index][..., None])[..., 0]
    return points


def symmetric_eigenvalue_range(matrices: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Return the smallest and largest eigenvalues of a stack of symmetric 3 x 3 matrices.

    In closed form (the trigonometric solution of the characteristic cubic, Smith 1961),
    elementwise over the stack: LAPACK's ``eigvalsh`` called matrix by matrix costs about
    a microsecond each, which dominated the robust triangulation. The eigenvalues come
    with an absolute error of about 1e-15 of the largest, ample for the condition test
    (1e-8).

    Parameters
    ----------
    matrices : (n, 3, 3) array
        Symmetric.

    Returns
    -------
    smallest, largest : (n,) arrays
    """
    a = matrices
    q = (a[:, 0, 0] + a[:, 1, 1] + a[:, 2, 2]) / 3.0
    off = a[:, 0, 1] ** 2 + a[:, 0, 2] ** 2 + a[:, 1, 2] ** 2
    d0, d1, d2 = a[:, 0, 0] - q, a[:, 1, 1] - q, a[:, 2, 2] - q
    p = np.sqrt((d0**2 + d1**2 + d2**2 + 2.0 * off) / 6.0)
    safe = np.where(p > 0, p, 1.0)
    # det((A - q I) / p) / 2, in [-1, 1]
    det = (
        d0 * (d1 * d2 - a[:, 1, 2] ** 2)
        - a[:, 0, 1] * (a[:, 0, 1] * d2 - a[:, 1, 2] * a[:, 0, 2])
        + a[:, 0, 2] * (a[:, 0, 1] * a[:, 1, 2] - d1 * a[:, 0, 2])
    )
    r = np.clip(det / (2.0 * safe**3), -1.0, 1.0)
    phi = np.arccos(r) / 3.0
    largest = q + 2.0 * p * np.cos(phi)
    smallest = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    return smallest, largest


def _distance2(block: FloatArray, motion: FloatArray, points: FloatArray) -> FloatArray:
    """(F, n) squared image distances between the columns of W and their reprojection."""
    n_views = motion.shape[0] // 2
    residual = block - motion @ points.T
    return np.asarray(residual[:n_views] ** 2 + residual[n_views:] ** 2)


#: :func:`rough_centre` averages about this many frames spread over the recording.
ROUGH_CENTRE_FRAMES = 64


def rough_centre_frames(n_frames: int) -> slice:
    """Return the frames :func:`rough_centre` averages: every ``n_frames // 64``-th."""
    return slice(None, None, max(1, n_frames // ROUGH_CENTRE_FRAMES))


def rough_centre(xy: FloatArray) -> FloatArray:
    """(F, 2) a point near each camera's centroid, from a subsample of frames.

    The shift of Algorithm S's sums of squares; any point near the centroid keeps
    them free of cancellation (0 for a view no frame sees).
    """
    # coordinates too large to add up overflow here as in gram_sums: fit_from_gram says so
    with warnings.catch_warnings(), np.errstate(over="ignore", invalid="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        centre = np.nanmean(xy[:, rough_centre_frames(xy.shape[1])], axis=(1, 2))
        if np.isnan(centre).any():
            centre = np.nanmean(xy, axis=(1, 2))
    return np.where(np.isnan(centre), 0.0, centre)


#: Two views whose row spaces' principal angles all have cosines above this (within
#: about 0.8 degrees) look along the same axis.
SAME_DIRECTION_COSINE = 0.9999


def _check_rank(singular_values: FloatArray, context: str) -> None:
    """Raise when W has rank < 3; warn when its rank-3 structure is weak."""
    s = singular_values
    rank = int(np.count_nonzero(s > RANK_TOLERANCE * s[0])) if s[0] > 0 else 0
    if rank < 3:
        what, helps = {
            0: ("all the points coincide in every view", "more points"),
            1: ("the points lie on a line", "points off that line"),
            2: ("the points span a plane", "motion out of that plane"),
        }[rank]
        raise FactorizationError(
            f"{context} has rank {rank}, not 3: {what}, so the views cannot determine "
            f"the motion in 3-D. {helps.capitalize()}, more points or a camera from another "
            "direction would help."
        )
    if len(s) > 3 and s[2] < 2.0 * s[3]:
        warnings.warn(
            f"{context}: the third singular value ({s[2]:.4g}) is not clearly above the "
            f"fourth ({s[3]:.4g}); the data barely support a rank-3 (affine) model and "
            "the result may be unreliable.",
            DegenerateDataWarning,
            stacklevel=3,
        )


def _same_direction_views(motion_hat: FloatArray) -> list[tuple[int, int]]:
    """Pairs of views whose image axes span the same plane (they look along one axis)."""
    n_views = motion_hat.shape[0] // 2
    bases = []
    for f in range(n_views):
        rows = np.stack([motion_hat[f], motion_hat[n_views + f]])
        q, _ = np.linalg.qr(rows.T)  # (3, 2) orthonormal basis of the camera's row space
        bases.append(q)
    pairs = []
    for f in range(n_views):
        for g in range(f + 1, n_views):
            cosines = np.linalg.svd(bases[f].T @ bases[g], compute_uv=False)
            if cosines.min() > SAME_DIRECTION_COSINE:
                pairs.append((f, g))
    return pairs


def _upgrade(motion_hat: FloatArray, camera: str, context: str) -> tuple[FloatArray, bool]:
    upgrade = metric_upgrade(motion_hat, camera)
    if not bool(upgrade.ok):
        pairs = _same_direction_views(motion_hat)
        if pairs:
            listed = ", ".join(f"{f + 1} and {g + 1}" for f, g in pairs)
            raise FactorizationError(
                f"{context}: views {listed} (in input order) look along the same axis (their "
                "image axes span the same plane), so together they add no depth, and the "
                "remaining directions are too few for a metric upgrade. Cameras from at "
                "least three different directions would help."
            )
        raise FactorizationError(
            f"{context}: no metric upgrade exists for the {camera} model (the constraints "
            "on the camera axes have no positive definite solution). The cameras may be "
            "too few or look from too similar directions, or the model may not fit"
            + (
                " (try camera='weak-perspective' for cameras at different distances)."
                if camera == "orthographic"
                else " (gross errors in the tracks, or cameras too close for an affine model)."
            )
        )
    if bool(upgrade.forced):
        warnings.warn(
            f"{context}: the least-squares metric upgrade was not positive definite; the "
            "nearest positive definite one was used (constraint residual "
            f"{float(upgrade.constraint_residual):.2g}). The camera axes are poorly "
            "determined: more views from different directions would help.",
            MetricUpgradeWarning,
            stacklevel=3,
        )
    return upgrade.q, bool(upgrade.forced)


#: The cameras' recovered axes are compared with what the model asks for; beyond
#: these the model does not describe the cameras and a warning says so.
MODEL_SCALE_TOLERANCE = 0.10  # orthographic: |i_f|, |j_f| within 10% of 1
MODEL_ASPECT_TOLERANCE = 0.10  # weak perspective: |j_f| / |i_f| within 10% of 1
MODEL_SKEW_TOLERANCE_DEGREES = 5.0  # i_f, j_f within 5 degrees of perpendicular


def warn_if_model_misfits(motion: FloatArray, camera: str, context: str) -> None:
    """Warn when the recovered cameras are far from the metric model asked for."""
    n_views = motion.shape[0] // 2
    i_norm = np.linalg.norm(motion[:n_views], axis=1)
    j_norm = np.linalg.norm(motion[n_views:], axis=1)
    cosine = np.einsum("fk,fk->f", motion[:n_views], motion[n_views:]) / (i_norm * j_norm)
    skew = float(np.degrees(np.arcsin(np.clip(np.abs(cosine), 0.0, 1.0))).max())
    if camera == "orthographic":
        spread = float(np.abs(np.concatenate([i_norm, j_norm]) - 1.0).max())
        if spread > MODEL_SCALE_TOLERANCE:
            warnings.warn(
                f"{context}: the orthographic model does not fit these cameras (their axes "
                f"come out up to {100 * spread:.0f}% off unit length, skew up to {skew:.1f} "
                "degrees): they seem to be at different distances. Use "
                "camera='weak-perspective'.",
                DegenerateDataWarning,
                stacklevel=3,
            )
        return
    aspect = float(np.abs(j_norm / i_norm - 1.0).max())
    if aspect > MODEL_ASPECT_TOLERANCE or skew > MODEL_SKEW_TOLERANCE_DEGREES:
        warnings.warn(
            f"{context}: the weak-perspective model fits these cameras poorly (aspect ratio "
            f"up to {100 * aspect:.0f}% off 1, skew up to {skew:.1f} degrees): they are "
            "probably close to the subject, where perspective matters; the 3-D is "
            "approximate.",
            DegenerateDataWarning,
            stacklevel=3,
        )


def _world_from_camera1(motion: FloatArray) -> FloatArray:
    """Return the rotation G making camera 1's axes the world's: use M G^T, G S."""
    n_views = motion.shape[-2] // 2
    i, j = motion[..., 0, :], motion[..., n_views, :]
    i = i / np.linalg.norm(i, axis=-1, keepdims=True)
    j = j / np.linalg.norm(j, axis=-1, keepdims=True)
    return nearest_rotation(np.stack([i, j, np.cross(i, j)], axis=-2))


def check_columns(n_complete: int) -> None:
    """Refuse fewer than :data:`MIN_COMPLETE_COLUMNS` columns of W seen by every view."""
    if n_complete < MIN_COMPLETE_COLUMNS:
        raise InputError(
            f"Expected at least {MIN_COMPLETE_COLUMNS} points seen by every view, got "
            f"{n_complete}: the factorization needs complete columns to start from (the robust "
            "Algorithm S, the default when points are missing, starts from cameras that see "
            "some points together)."
        )


@dataclass(frozen=True)
class GramSums:
    """Pass 1 of Algorithm S over some frames: what the factorization needs of W.

    Sums over blocks of frames add up (``a + b``), so the pass can run over any
    partition of the frames (in turn, or in parallel as :mod:`mvfactor.chunked` does).

    Attributes
    ----------
    gram : (2F, 2F) array
        ``sum w w^T`` over the complete columns w of W, each shifted by ``shift``.
    sums : (2F,) array
        ``sum w`` over the same columns.
    n_complete : int
        Their number.
    gaps : frozenset of int
        The first frames of the blocks of ``chunk_columns`` that hold an incomplete
        column (frame numbers relative to the frames passed).

    """

    gram: FloatArray
    sums: FloatArray
    n_complete: int
    gaps: frozenset[int] = frozenset()

    def __add__(self, other: GramSums) -> GramSums:
        return GramSums(
            self.gram + other.gram, self.sums + other.sums, self.n_complete + other.n_complete
        )


def gram_sums(xy: FloatArray, shift: FloatArray, chunk_columns: int = CHUNK_COLUMNS) -> GramSums:
    """Pass 1 of Algorithm S: the shifted Gram matrix of the complete columns of W.

    Parameters
    ----------
    xy : (F, n_frames, n_points, 2) array
        Pixels, NaN where not seen (any frames of a recording).
    shift : (F, 2) array
        Subtracted from every camera's coordinates (a point near the centroid, the
        same for every part of a recording).
    chunk_columns : int
        Columns of W handled at a time (memory, not results).

    Returns
    -------
    GramSums

    """
    n_rows = 2 * xy.shape[0]
    gram = np.zeros((n_rows, n_rows))
    sums = np.zeros(n_rows)
    n_complete = 0
    gaps: set[int] = set()
    # coordinates too large to square overflow here; fit_from_gram says so, once
    with np.errstate(over="ignore", invalid="ignore"):
        for t0, _, block in iter_measurement_chunks(xy, shift, chunk_columns):
            block_sums = block.sum(axis=1)
            if np.isnan(block_sums).any():
                gaps.add(t0)
                block = block[:, ~np.isnan(block).any(axis=0)]
                block_sums = block.sum(axis=1)
            gram += block @ block.T
            sums += block_sums
            n_complete += block.shape[1]
    return GramSums(gram, sums, n_complete, frozenset(gaps))


@dataclass(frozen=True)
class GramFit:
    """Algorithm S's cameras, from the Gram matrix alone (see :func:`fit_from_gram`).

    Attributes
    ----------
    motion : (2F, 3) array
        Metric motion matrix in camera 1's frame.
    offset : (F, 2) array
        The Eq. 2 centroids (image of the world origin).
    pinv : (3, 2F) array
        Pseudo-inverse of ``motion``: a complete column w gives ``pinv (w - offset)``.
    singular_values : (2F,) array
    residual_rms : float
    sq_sum, count : (F,) arrays
        Reprojection sums of squares and counts over the complete columns.
    n_complete : int
    forced : bool

    """

    motion: FloatArray
    offset: FloatArray
    pinv: FloatArray
    singular_values: FloatArray
    residual_rms: float
    sq_sum: FloatArray
    count: FloatArray
    n_complete: int
    forced: bool


def fit_from_gram(sums: GramSums, shift: FloatArray, camera: str = "weak-perspective") -> GramFit:
    """Algorithm S from pass 1: eigenvectors of the Gram matrix, metric upgrade, gauge.

    Parameters
    ----------
    sums : GramSums
        Of every frame of the recording.
    shift : (F, 2) array
        The shift ``sums`` was taken with.
    camera : {"orthographic", "weak-perspective"}

    Returns
    -------
    GramFit

    Raises
    ------
    InputError
        Fewer than 4 complete columns, or coordinates whose squares overflow.
    FactorizationError
        Rank below 3, or no metric upgrade.

    """
    n_views = shift.shape[0]
    n_rows = 2 * n_views
    n_complete = sums.n_complete
    check_columns(n_complete)
    mean_shifted = sums.sums / n_complete
    with np.errstate(over="ignore", invalid="ignore"):
        gram = sums.gram - n_complete * np.outer(mean_shifted, mean_shifted)
    if not np.isfinite(gram).all():  # costs nothing here, unlike a pass over the tracks
        raise InputError(
            "The tracks hold coordinates so large that their squares overflow (beyond about "
            "1e150 px): these are not image coordinates."
        )
    centroid_rows = shift.T.reshape(-1) + mean_shifted
    offset = centroid_rows.reshape(2, n_views).T

    eigenvalues, eigenvectors = np.linalg.eigh(gram)
    order = np.argsort(eigenvalues)[::-1]
    singular_values = np.sqrt(np.clip(eigenvalues[order], 0.0, None))
    _check_rank(singular_values, "The measurement matrix W")
    u3 = eigenvectors[:, order[:3]]
    # Deterministic signs: the largest entry of each singular vector is positive.
    u3 = u3 * np.sign(u3[np.argmax(np.abs(u3), axis=0), np.arange(3)])
    motion_hat = u3 * np.sqrt(singular_values[:3])
    q, forced = _upgrade(motion_hat, camera, "Algorithm S")
    motion = motion_hat @ q
    motion = motion @ _world_from_camera1(motion).T
    warn_if_model_misfits(motion, camera, "Algorithm S")
    pinv = np.linalg.pinv(motion)  # (3, 2F)
    # Residual of the complete columns without touching W again: it is (I - Pi) W
    # with Pi = M M^+, so its row sums of squares are diag((I - Pi) G (I - Pi)^T).
    # Exact algebra; rounding leaves about 1e-8 of the image spread (1e-6 px).
    residual_map = np.eye(n_rows) - motion @ pinv
    row_sq = np.clip(np.einsum("ij,jk,ik->i", residual_map, gram, residual_map), 0.0, None)
    complete_sq = row_sq[:n_views] + row_sq[n_views:]
    residual_rms = float(np.sqrt(complete_sq.sum() / (n_rows * n_complete)))
    return GramFit(
        motion=motion,
        offset=offset,
        pinv=pinv,
        singular_values=singular_values,
        residual_rms=residual_rms,
        sq_sum=complete_sq.copy(),
        count=np.full(n_views, float(n_complete)),
        n_complete=n_complete,
        forced=forced,
    )


def project_points(
    xy: FloatArray,
    fit: GramFit,
    chunk_columns: int = CHUNK_COLUMNS,
    gaps: frozenset[int] | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Pass 2 of Algorithm S: every point of some frames, with the cameras of ``fit``.

    Complete columns are projected by the pseudo-inverse; a point seen by two or more
    views but not all is triangulated (:func:`triangulate_affine`).

    Parameters
    ----------
    xy : (F, n_frames, n_points, 2) array
        Pixels, NaN where not seen (any frames of the recording).
    fit : GramFit
    chunk_columns : int
        Columns of W handled at a time; the same as pass 1's when ``gaps`` is given.
    gaps : frozenset of int, optional
        Pass 1's ``GramSums.gaps`` for these frames; by default each block is checked.

    Returns
    -------
    points3d : (n_frames, n_points, 3) array
        NaN where fewer than two views see a point.
    sq_sum, count : (F,) arrays
        Reprojection sums of squares (px^2) and counts over the partly seen points.

    """
    n_views, n_frames, n_points, _ = xy.shape
    motion, pinv, offset = fit.motion, fit.pinv, fit.offset
    sq_sum = np.zeros(n_views)
    count = np.zeros(n_views)
    # Every chunk is written below; only the gaps of incomplete chunks stay NaN.
    points3d = np.empty((n_frames, n_points, 3))
    # Complete chunks are projected straight from the tracks' memory, read as F
    # complex rows z = x + iy: s = pinv (w - mu) = Re(z^T c) - pinv mu with
    # c = pinv_x - i pinv_y. This skips the transposing copy into W's layout
    # (0.1 s of 0.45 s at 8 views x 25 points x 200,000 frames).
    if not xy.flags.c_contiguous:
        xy = np.ascontiguousarray(xy)
    pinv_complex = (pinv[:, :n_views] - 1j * pinv[:, n_views:]).T  # (F, 3)
    pinv_offset = pinv @ offset.T.reshape(-1)
    frames_per_chunk = max(1, chunk_columns // max(n_points, 1))
    with_gaps: set[int] = set()
    for t0 in range(0, n_frames, frames_per_chunk):
        if gaps is not None and t0 in gaps:
            continue
        t1 = min(t0 + frames_per_chunk, n_frames)
        out = points3d[t0:t1].reshape(-1, 3)
        np.subtract((complex_rows(xy, t0, t1).T @ pinv_complex).real, pinv_offset, out=out)
        if gaps is None and np.isnan(out[:, 0].sum()):
            with_gaps.add(t0)
    for t0, t1, block in iter_measurement_chunks(
        xy, offset, chunk_columns, with_gaps if gaps is None else gaps
    ):
        out = points3d[t0:t1].reshape(-1, 3)
        out[:] = np.nan
        observed: BoolArray = ~np.isnan(block[:n_views])
        complete: BoolArray = np.all(observed, axis=0)
        out[complete] = block[:, complete].T @ pinv.T
        partial = block[:, ~complete]
        out[~complete] = partial_points = triangulate_affine(
            motion, partial, observed[:, ~complete]
        )
        used = observed[:, ~complete] & ~np.isnan(partial_points[:, 0])
        distance2 = np.where(used, _distance2(partial, motion, partial_points), 0.0)
        sq_sum += distance2.sum(axis=1)
        count += used.sum(axis=1)
    return points3d, sq_sum, count


def algorithm_s(
    xy: FloatArray, camera: str = "weak-perspective", chunk_columns: int = CHUNK_COLUMNS
) -> AffineFit:
    """Algorithm S: one rank-3 factorization of the stacked W (Eq. 4-5).

    Parameters
    ----------
    xy : (F, n_frames, n_points, 2) array
        Pixel coordinates, NaN where not seen.
    camera : {"orthographic", "weak-perspective"}
    chunk_columns : int
        Columns of W handled at a time (memory, not results).

    Returns
    -------
    AffineFit

    Notes
    -----
    Two passes over W: :func:`gram_sums`, then :func:`fit_from_gram` (the small
    problem) and :func:`project_points`. :mod:`mvfactor.chunked` runs the same three
    on recordings larger than memory.

    """
    # Route: the 2F x 2F Gram matrix W W^T, accumulated over blocks of frames, and
    # its eigenvectors. 2F is small and PT large, so the Gram costs one pass over W
    # and the eigenproblem is tiny. Measured side by side on this 2-core machine
    # (benchmarks/bench_core.py, 8 views x 25 points x 200,000 frames, W 16 x 5e6):
    # the whole Gram-route fit 0.50 s, an economy SVD of W alone 6.8 s, one bare
    # pass W @ W.T 0.11 s; the two routes' top-3 singular values agree to 1.4e-14
    # and their column spaces to 2.5e-12 degrees. Squaring the condition number
    # only costs precision in singular values far below the third, which rank 3
    # discards (and the residual is taken from G directly, see fit_from_gram).
    shift = rough_centre(xy)
    sums = gram_sums(xy, shift, chunk_columns)
    fit = fit_from_gram(sums, shift, camera)
    points3d, sq_sum, count = project_points(xy, fit, chunk_columns, sums.gaps)
    return AffineFit(
        motion=fit.motion,
        offset=fit.offset,
        points3d=points3d,
        singular_values=fit.singular_values,
        residual_rms=fit.residual_rms,
        n_complete_columns=fit.n_complete,
        reprojection_sq_sum=fit.sq_sum + sq_sum,
        reprojection_count=fit.count + count,
        metric_forced=int(fit.forced),
    )


def algorithm_r(
    xy: FloatArray, camera: str = "weak-perspective", reference_iterations: int = 3
) -> AffineFit:
    """Algorithm R: a rank-3 factorization of every frame's W(t) (Eq. 1-3).

    All frames are factored at once by a batched SVD of the stack of W(t)
    (each 2F x P, centred by the Eq. 2 centroids of the whole recording), and
    upgraded to metric frame by frame. Each frame's result has its own arbitrary
    rotation and mirror (``raw_points3d``, ``raw_motion``). The aligned result
    brings every frame's motion matrix M(t) onto a common reference by an
    orthogonal Procrustes transform R(t), reflections allowed, iterated a few
    times against the mean of the aligned M(t) (generalised Procrustes).

    Parameters
    ----------
    xy : (F, n_frames, n_points, 2) array
    camera : {"orthographic", "weak-perspective"}
    reference_iterations : int
        Rounds of generalised Procrustes.

    Returns
    -------
    AffineFit
        A frame with fewer than 4 points seen by every view, or whose W(t) is
        not of rank 3, or with no metric upgrade, is NaN throughout.

    """
    n_views, n_frames, n_points, _ = xy.shape
    columns = complete_columns(xy)
    n_complete = int(np.count_nonzero(columns))
    if n_complete < MIN_COMPLETE_COLUMNS:
        # Each W(t) would have to be assembled from blocks of cameras on its own, with a
        # mirror and depth per frame that a single tying camera leaves free: refused.
        raise InputError(
            f"Algorithm R factors each frame's W(t) from the points every view sees in that "
            f"frame; expected at least {MIN_COMPLETE_COLUMNS} such points in some frame, got "
            f"{n_complete} in all frames together (the views see different points). Use "
            "Algorithm S (the default), which ties partial overlaps across all frames."
        )
    offset = image_centroids(xy, columns)
    w_t = measurement_matrices(xy, offset)  # (T, 2F, P)
    observed = ~np.isnan(w_t[:, :n_views, :])  # (T, F, P)
    filled = np.where(columns[:, None, :], w_t, 0.0)
    # Columns not seen by every view are zero in W(t): they add nothing to its
    # column space, so the SVD factors the complete columns only.
    u, s, _ = np.linalg.svd(filled, full_matrices=False)
    frame_ok = columns.sum(axis=1) >= MIN_COMPLETE_COLUMNS
    frame_ok &= s[:, min(2, s.shape[1] - 1)] > RANK_TOLERANCE * s[:, 0]
    if s.shape[1] < 3:
        frame_ok[:] = False
    motion_hat = u[:, :, :3] * np.sqrt(s[:, None, :3])

    raw_motion = np.full((n_frames, 2 * n_views, 3), np.nan)
    n_forced = 0
    if frame_ok.any():
        upgrade = metric_upgrade(motion_hat[frame_ok], camera)
        index = np.flatnonzero(frame_ok)
        raw_motion[index[upgrade.ok]] = motion_hat[index[upgrade.ok]] @ upgrade.q[upgrade.ok]
        frame_ok[index[~upgrade.ok]] = False
        n_forced = int(np.count_nonzero(upgrade.forced & upgrade.ok))
    if not frame_ok.any():
        raise FactorizationError(
            "Algorithm R: no frame could be factored (each needs at least "
            f"{MIN_COMPLETE_COLUMNS} points seen by every view, spanning 3-D). "
            "Use Algorithm S, which factors all frames together."
        )
    n_failed = n_frames - int(np.count_nonzero(frame_ok))
    if n_failed:
        warnings.warn(
            f"Algorithm R could not factor {n_failed} of {n_frames} frames (too few points "
            "seen by every view, rank below 3, or no metric upgrade); they are NaN.",
            DegenerateDataWarning,
            stacklevel=2,
        )
    if n_forced:
        warnings.warn(
            f"Algorithm R: in {n_forced} of {n_frames} frames the metric upgrade had to be "
            "forced positive definite; those frames' cameras are poorly determined.",
            MetricUpgradeWarning,
            stacklevel=2,
        )

    raw_points = np.full((n_frames, n_points, 3), np.nan)
    good = np.flatnonzero(frame_ok)
    pinv = np.linalg.pinv(raw_motion[good])  # (n_good, 3, 2F)
    raw_points[good] = np.swapaxes(pinv @ filled[good], -1, -2)
    partial = ~columns & frame_ok[:, None]
    if partial.any():
        frame_index, point_index = np.nonzero(partial)
        raw_points[frame_index, point_index] = triangulate_affine(
            raw_motion[frame_index],
            w_t[frame_index, :, point_index].T,
            observed[frame_index, :, point_index].T,
        )
    raw_points[~columns & ~frame_ok[:, None]] = np.nan
    raw_points[~frame_ok] = np.nan

    # Generalised Procrustes: R(t) = argmin ||M(t) R - M_ref||, reference = mean.
    reference = raw_motion[good[np.argmax(columns[good].sum(axis=1))]]
    transforms = np.full((n_frames, 3, 3), np.nan)
    for _ in range(max(1, reference_iterations)):
        transforms[good] = orthogonal_procrustes(raw_motion[good], reference)
        reference = (raw_motion[good] @ transforms[good]).mean(axis=0)
    gauge = _world_from_camera1(reference)
    motion = reference @ gauge.T
    warn_if_model_misfits(motion, camera, "Algorithm R")
    # s_aligned(t) = G R(t)^T s_raw(t); as row vectors: s_raw @ R(t) @ G^T.
    frame_transforms = np.full((n_frames, 3, 3), np.nan)
    frame_transforms[good] = gauge @ np.swapaxes(transforms[good], -1, -2)
    points3d = np.full_like(raw_points, np.nan)
    points3d[good] = raw_points[good] @ np.swapaxes(frame_transforms[good], -1, -2)

    residual_sq = float(np.sum(s[good, 3:] ** 2)) if s.shape[1] > 3 else 0.0
    n_used_columns = int(np.count_nonzero(columns[good]))
    residual_rms = float(np.sqrt(residual_sq / max(2 * n_views * n_used_columns, 1)))
    sq_sum, count = _reprojection_sums(motion, offset, points3d, xy)
    return AffineFit(
        motion=motion,
        offset=offset,
        points3d=points3d,
        singular_values=s,
        residual_rms=residual_rms,
        n_complete_columns=n_complete,
        reprojection_sq_sum=sq_sum,
        reprojection_count=count,
        raw_points3d=raw_points,
        raw_motion=raw_motion,
        frame_transforms=frame_transforms,
        metric_forced=n_forced,
    )


def _reprojection_sums(
    motion: FloatArray, offset: FloatArray, points3d: FloatArray, xy: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Per camera: the sum of squared reprojection distances, and their count."""
    n_views = offset.shape[0]
    projection = np.stack([motion[:n_views], motion[n_views:]], axis=1)  # (F, 2, 3)
    reprojected = np.einsum("tpk,fck->ftpc", points3d, projection) + offset[:, None, None, :]
    distance2 = ((reprojected - xy) ** 2).sum(axis=-1)  # (F, T, P)
    used = ~np.isnan(distance2)
    distance2 = np.where(used, distance2, 0.0)
    return distance2.sum(axis=(1, 2)), used.sum(axis=(1, 2)).astype(np.float64)
