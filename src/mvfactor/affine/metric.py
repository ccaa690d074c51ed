"""Metric upgrade: from the affine factorization to cameras with orthonormal axes.

The rank-3 factorization gives W = M_hat S_hat only up to an invertible 3 x 3
matrix Q: W = (M_hat Q)(Q^-1 S_hat). The metric constraints on the camera axes
fix Q up to a rotation (Tomasi & Kanade 1992, Sec. 3.3; Poelman & Kanade 1997
for scaled orthography). Writing L = Q Q^T (symmetric, 6 unknowns) and i_f, j_f
for rows f and F + f of M_hat, the constraints are linear in L:

- ``orthographic`` (the paper): i_f^T L i_f = 1, j_f^T L j_f = 1, i_f^T L j_f = 0.
  3F equations; the 3-D unit is the image pixel.
- ``weak-perspective`` (scaled orthography, a scale s_f per camera):
  i_f^T L i_f - j_f^T L j_f = 0 and i_f^T L j_f = 0, 2F homogeneous equations,
  and one scale fixed: the mean of s_f^2 over the cameras is 1, so the 3-D unit
  is the pixel at the cameras' mean scale.

Both need at least 3 views: with 2 affine views the constraints leave a
one-parameter family of solutions (a rotation about an axis in the image plane
that no pair of affine views can fix).

What no metric constraint can fix: a global rotation of the world, the global
scale (weak perspective), and the mirror image -- for affine cameras the scene
and its reflection (with the cameras reflected alike) give the same images,
so L determines Q only up to an orthogonal matrix, reflections included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import FactorizationError
from mvfactor.vocabulary import AFFINE_MODELS

__all__ = ["CAMERA_MODELS", "MetricUpgrade", "metric_upgrade", "solve_metric_constraints"]

FloatArray = NDArray[np.float64]

CAMERA_MODELS = AFFINE_MODELS

# L's eigenvalues are the squared lengths of Q's axes. Below this fraction of the
# largest, L counts as not positive definite and is forced.
_MIN_EIGENVALUE_RATIO = 1e-8
# Forced eigenvalues are raised to this fraction of the largest: an axis of Q at
# least 3% of the longest, so that S = Q^-1 S_hat stays bounded.
_FORCED_EIGENVALUE_FLOOR = 1e-3
# A forced L whose RMS constraint residual exceeds this (relative to the mean
# squared scale) no longer describes metric cameras: the upgrade is refused.
_MAX_FORCED_RESIDUAL = 0.1


def _pair_rows(a: FloatArray, b: FloatArray) -> FloatArray:
    """Coefficients g with a^T L b = g . l, l = (L11, L12, L13, L22, L23, L33)."""
    return np.stack(
        [
            a[..., 0] * b[..., 0],
            a[..., 0] * b[..., 1] + a[..., 1] * b[..., 0],
            a[..., 0] * b[..., 2] + a[..., 2] * b[..., 0],
            a[..., 1] * b[..., 1],
            a[..., 1] * b[..., 2] + a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 2],
        ],
        axis=-1,
    )


def _to_symmetric(l_vec: FloatArray) -> FloatArray:
    l11, l12, l13, l22, l23, l33 = np.moveaxis(l_vec, -1, 0)
    return np.stack(
        [
            np.stack([l11, l12, l13], axis=-1),
            np.stack([l12, l22, l23], axis=-1),
            np.stack([l13, l23, l33], axis=-1),
        ],
        axis=-2,
    )


def _check_camera(camera: str, n_views: int) -> None:
    if camera not in CAMERA_MODELS:
        raise ValueError(f"Expected `camera` to be one of {CAMERA_MODELS}, got {camera!r}.")
    if n_views < 3:
        raise FactorizationError(
            f"The metric upgrade needs at least 3 views, got {n_views}: two affine views "
            "leave a one-parameter family of solutions (the relative rotation of the cameras "
            "about an axis in the image plane, and for weak perspective the scales). Add a "
            "camera."
        )


def _constraints(motion_hat: FloatArray, camera: str) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Build the linear system A l = rhs on l = (L11, L12, L13, L22, L23, L33).

    Also returns ``scale_row``, the coefficients of the mean squared camera scale.
    """
    n_views = motion_hat.shape[-2] // 2
    i_rows, j_rows = motion_hat[..., :n_views, :], motion_hat[..., n_views:, :]
    g_ii, g_jj, g_ij = (
        _pair_rows(i_rows, i_rows),
        _pair_rows(j_rows, j_rows),
        _pair_rows(i_rows, j_rows),
    )
    scale_row = 0.5 * (g_ii + g_jj).mean(axis=-2)
    if camera == "orthographic":
        a = np.concatenate([g_ii, g_jj, g_ij], axis=-2)  # (..., 3F, 6)
        ones = np.ones(g_ii.shape[:-1])
        rhs = np.concatenate([ones, ones, np.zeros_like(ones)], axis=-1)
    else:
        a = np.concatenate([g_ii - g_jj, g_ij], axis=-2)  # (..., 2F, 6)
        rhs = np.zeros(a.shape[:-1])
    return a, rhs, scale_row


def solve_metric_constraints(
    motion_hat: FloatArray, camera: str = "orthographic"
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Solve the linear metric constraints for L = Q Q^T (least squares).

    Parameters
    ----------
    motion_hat : (..., 2F, 3) array
        The affine motion matrix M_hat of the factorization (rows x_1..x_F, then
        y_1..y_F). Leading dimensions are independent problems (the frames of
        Algorithm R).
    camera : {"orthographic", "weak-perspective"}

    Returns
    -------
    L : (..., 3, 3) array
        Symmetric; not necessarily positive definite when the data are noisy.
    determined : (...,) bool array
        False where the constraints do not determine L (NaN there).

    """
    n_views = motion_hat.shape[-2] // 2
    _check_camera(camera, n_views)
    a, rhs, scale_row = _constraints(motion_hat, camera)
    u, s, vt = np.linalg.svd(a, full_matrices=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        if camera == "orthographic":
            determined = s[..., -1] > 1e-12 * s[..., 0]
            coefficients = np.einsum("...ji,...j->...i", u, rhs) / s
            l_vec = np.einsum("...i,...ik->...k", coefficients, vt)
        else:
            # The null vector is unique when the second smallest singular value is
            # clearly non-zero; its sign and size are fixed by mean(s_f^2) = 1.
            l_vec = vt[..., -1, :]
            mean_scale2 = np.einsum("...k,...k->...", scale_row, l_vec)
            determined = (s[..., -2] > 1e-10 * s[..., 0]) & (
                np.abs(mean_scale2) > 1e-12 * np.abs(l_vec).max(axis=-1)
            )
            l_vec = l_vec / mean_scale2[..., None]
    l_vec = np.where(determined[..., None], l_vec, np.nan)
    return _to_symmetric(l_vec), determined


@dataclass(frozen=True)
class MetricUpgrade:
    """The result of :func:`metric_upgrade`.

    Attributes
    ----------
    q : (..., 3, 3) array
        The upgrade: M = M_hat Q, S = Q^-1 S_hat. NaN where ``ok`` is False.
    ok : (...,) bool array
        False where no metric upgrade exists (see ``reason``).
    forced : (...,) bool array
        True where the linear solution was not positive definite and the nearest
        positive definite L fitting the constraints was used instead.
    constraint_residual : (...,) array
        RMS residual of the metric constraints, relative (0 for exact data).

    """

    q: FloatArray
    ok: NDArray[np.bool_]
    forced: NDArray[np.bool_]
    constraint_residual: FloatArray


def _to_vector(l_mat: FloatArray) -> FloatArray:
    return l_mat[..., [0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2]]


def _nearest_positive_definite(l_mat: FloatArray) -> FloatArray:
    """Clip L's eigenvalues from below at a fraction of the largest (Higham 1988)."""
    w, v = np.linalg.eigh(l_mat)
    floor = _FORCED_EIGENVALUE_FLOOR * w[..., -1:]
    return np.einsum("...ij,...j,...kj->...ik", v, np.maximum(w, floor), v)


def metric_upgrade(motion_hat: FloatArray, camera: str = "orthographic") -> MetricUpgrade:
    """Find Q making the camera axes metric (orthographic or weak-perspective).

    Parameters
    ----------
    motion_hat : (..., 2F, 3) array
        Affine motion matrix (or a stack of them, one per frame for Algorithm R).
    camera : {"orthographic", "weak-perspective"}

    Returns
    -------
    MetricUpgrade
        ``q`` with M = M_hat Q. Q is the symmetric square root of L, which fixes
        the free rotation arbitrarily; callers choose the world frame afterwards.

    Notes
    -----
    When the least-squares L is not positive definite (noise, too few or too
    similar views) its eigenvalues are clipped from below at 1e-3 of the largest
    (the nearest such matrix in the Frobenius norm, Higham 1988) and ``forced``
    is set; the caller warns. Where that forced L violates the metric
    constraints by more than 10% (RMS, relative), forcing is meaningless and
    ``ok`` is False.

    """
    l_mat, determined = solve_metric_constraints(motion_hat, camera)
    a, rhs, scale_row = _constraints(motion_hat, camera)
    ok = determined.copy()
    w = np.where(
        ok[..., None], np.linalg.eigvalsh(np.where(ok[..., None, None], l_mat, 0.0)), np.nan
    )
    ok &= w[..., -1] > 0
    forced = ok & ~(w[..., 0] > _MIN_EIGENVALUE_RATIO * w[..., -1])
    l_mat = np.where(
        forced[..., None, None],
        _nearest_positive_definite(np.where(ok[..., None, None], l_mat, np.eye(3))),
        l_mat,
    )
    l_vec = _to_vector(l_mat)
    misfit = np.einsum("...mk,...k->...m", a, l_vec) - rhs
    mean_scale2 = np.abs(np.einsum("...k,...k->...", scale_row, l_vec))
    with np.errstate(divide="ignore", invalid="ignore"):
        residual = np.sqrt(np.mean(misfit**2, axis=-1)) / mean_scale2
    # Forcing is meaningless when the forced L no longer fits the constraints.
    ok &= ~(forced & ~(residual <= _MAX_FORCED_RESIDUAL))
    w, v = np.linalg.eigh(np.where(ok[..., None, None], l_mat, np.eye(3)))
    q = np.einsum("...ij,...j,...kj->...ik", v, np.sqrt(np.clip(w, 0.0, None)), v)
    q = np.where(ok[..., None, None], q, np.nan)
    return MetricUpgrade(
        q=q, ok=ok, forced=forced, constraint_residual=np.where(ok, residual, np.nan)
    )
