"""How good a reconstruction is: the paper's e_p(t), reprojection and 3-D errors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.affine.alignment import SimilarityTransform, align_similarity
from mvfactor.errors import InputError
from mvfactor.result import Reconstruction
from mvfactor.tracks import Tracks, as_tracks

__all__ = [
    "PointError",
    "point_error",
    "relative_recovery_error",
    "reprojection_error",
]

FloatArray = NDArray[np.float64]


def relative_recovery_error(
    measured: ArrayLike, recovered: ArrayLike, reference: tuple[int, int] = (0, 0)
) -> FloatArray:
    """Return the paper's relative recovery error e_p(t) (Eq. 6-7) in one camera.

    With m~_p(t) the centred measured image point (Eq. 2) and m^_p(t) the
    recovered 3-D point projected into the same camera, l~ and l^ their
    distances from the origin (Eq. 6),

        e_p(t) = | l^_p(t) / l^_11(1) - l~_p(t) / l~_11(1) | / (l~_p(t) / l~_11(1))   (Eq. 7)

    so both are normalised by point 1 at time 1 and the error is free of the
    reconstruction's scale.

    Parameters
    ----------
    measured : (n_frames, n_points, 2) array_like
        Centred measured image coordinates of one camera (the paper uses camera 1).
    recovered : (n_frames, n_points, 2) array_like
        Centred reprojection of the recovered points into that camera.
    reference : (int, int)
        The (frame, point) index normalising both, the paper's (1, 1).

    Returns
    -------
    (n_frames, n_points) array
        NaN where either point is missing; every value NaN when the reference
        point is missing or at the origin.

    """
    m_tilde = np.asarray(measured, dtype=np.float64)
    m_hat = np.asarray(recovered, dtype=np.float64)
    if m_tilde.shape != m_hat.shape or m_tilde.ndim != 3 or m_tilde.shape[-1] != 2:
        raise InputError(
            "Expected `measured` and `recovered` to have the same shape "
            f"(n_frames, n_points, 2), got {m_tilde.shape} and {m_hat.shape}."
        )
    l_tilde = np.linalg.norm(m_tilde, axis=-1)  # Eq. 6
    l_hat = np.linalg.norm(m_hat, axis=-1)
    t, p = reference
    if not (0 <= t < l_tilde.shape[0] and 0 <= p < l_tilde.shape[1]):
        raise InputError(
            f"Expected `reference` to index a (frame, point) of the {l_tilde.shape} arrays, "
            f"got {reference}."
        )
    if not (l_tilde[t, p] > 0 and l_hat[t, p] > 0):  # missing (NaN) or at the origin
        return np.full(l_tilde.shape, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_tilde = l_tilde / l_tilde[t, p]
        ratio_hat = l_hat / l_hat[t, p]
        return np.abs(ratio_hat - ratio_tilde) / ratio_tilde  # Eq. 7


def reprojection_error(result: Reconstruction, tracks: Tracks | ArrayLike) -> FloatArray:
    """Distance in pixels between every observation and its reprojection.

    Parameters
    ----------
    result : Reconstruction
    tracks : Tracks or (n_views, n_frames, n_points, 2) array_like
        The tracks the result was computed from.

    Returns
    -------
    (n_views, n_frames, n_points) array
        NaN where the point is not observed or not reconstructed.

    """
    xy = as_tracks(tracks).xy
    reprojected = result.reproject()
    if reprojected.shape != xy.shape:
        raise InputError(
            f"Expected tracks of shape {reprojected.shape} (those of the result), got {xy.shape}."
        )
    return np.linalg.norm(reprojected - xy, axis=-1)


@dataclass(frozen=True)
class PointError:
    """3-D error against ground truth after the best similarity alignment.

    Attributes
    ----------
    per_point : (n_frames, n_points) array
        Distance between aligned estimate and truth, in the truth's unit; NaN
        where the estimate is missing.
    mean : float
        Mean of ``per_point`` over the reconstructed points.
    relative : float
        ``mean`` over the RMS distance of the true points from their centroid.
    transform : SimilarityTransform
        Maps the estimate onto the truth.

    """

    per_point: FloatArray
    mean: float
    relative: float
    transform: SimilarityTransform


def point_error(
    estimate: ArrayLike, truth: ArrayLike, *, allow_reflection: bool = False
) -> PointError:
    """3-D error of a reconstruction after the best similarity alignment to the truth.

    Parameters
    ----------
    estimate, truth : (n_frames, n_points, 3) array_like
        Reconstructed and true points; NaN entries of ``estimate`` are skipped.
    allow_reflection : bool
        Also try the mirror image. Affine cameras cannot tell a scene from its
        mirror image, so pass True to compare an affine reconstruction.

    Returns
    -------
    PointError

    """
    x = np.asarray(estimate, dtype=np.float64)
    y = np.asarray(truth, dtype=np.float64)
    transform = align_similarity(x, y, allow_reflection=allow_reflection)
    per_point = np.linalg.norm(transform(x) - y, axis=-1)
    spread = np.sqrt(np.nanmean(np.sum((y - np.nanmean(y.reshape(-1, 3), axis=0)) ** 2, axis=-1)))
    mean = float(np.nanmean(per_point))
    return PointError(per_point=per_point, mean=mean, relative=mean / spread, transform=transform)
