"""Orthogonal Procrustes and similarity alignment.

Used to bring Algorithm R's per-frame motion matrices onto a common frame (the
paper's "transformation of camera coordinate systems") and to compare a
reconstruction with ground truth, which is only defined up to a rotation,
translation and scale (and, for affine cameras, a mirror).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.errors import InputError

__all__ = ["SimilarityTransform", "align_similarity", "orthogonal_procrustes"]

FloatArray = NDArray[np.float64]


def orthogonal_procrustes(
    a: FloatArray, b: FloatArray, allow_reflection: bool = True
) -> FloatArray:
    """Return the orthogonal R minimising ||a R - b|| (Schoenemann 1966), batched.

    Parameters
    ----------
    a, b : (..., n, 3) arrays
    allow_reflection : bool
        If False, R is restricted to rotations (det +1).

    Returns
    -------
    (..., 3, 3) array

    """
    u, _, vt = np.linalg.svd(np.swapaxes(a, -1, -2) @ b)
    if allow_reflection:
        return u @ vt
    d = np.sign(np.linalg.det(u @ vt))
    d = np.where(d == 0, 1.0, d)
    u = u * np.stack([np.ones_like(d), np.ones_like(d), d], axis=-1)[..., None, :]
    return u @ vt


@dataclass(frozen=True)
class SimilarityTransform:
    """y = scale * x @ rotation.T + translation.

    Attributes
    ----------
    scale : float
    rotation : (3, 3) array
        Orthogonal; det -1 when a reflection was allowed and chosen.
    translation : (3,) array

    """

    scale: float
    rotation: FloatArray
    translation: FloatArray

    def __call__(self, points: ArrayLike) -> FloatArray:
        """Apply to (..., 3) points."""
        points = np.asarray(points, dtype=np.float64)
        return self.scale * points @ self.rotation.T + self.translation

    @property
    def is_reflection(self) -> bool:
        """True when the transform mirrors (det(rotation) < 0)."""
        return bool(np.linalg.det(self.rotation) < 0)


def align_similarity(
    source: ArrayLike,
    target: ArrayLike,
    *,
    allow_reflection: bool = False,
    with_scale: bool = True,
) -> SimilarityTransform:
    """Find the similarity that best maps ``source`` onto ``target`` (Umeyama 1991).

    Parameters
    ----------
    source, target : (..., 3) array_like
        Corresponding points (any leading shape, the same for both). Pairs where
        either has a NaN are ignored.
    allow_reflection : bool
        Allow a mirror image (needed to compare affine reconstructions, whose
        mirror is undetermined).
    with_scale : bool
        Estimate the scale (else 1).

    Returns
    -------
    SimilarityTransform
        Minimising the sum of squared distances ``|T(source) - target|^2``.

    References
    ----------
    S. Umeyama, "Least-squares estimation of transformation parameters between
    two point patterns", IEEE TPAMI 13(4), 1991.

    """
    x = np.asarray(source, dtype=np.float64).reshape(-1, 3)
    y = np.asarray(target, dtype=np.float64).reshape(-1, 3)
    if x.shape != y.shape:
        raise InputError(
            f"Expected `source` and `target` of the same shape, got {x.shape} and {y.shape}."
        )
    keep = np.isfinite(x).all(axis=1) & np.isfinite(y).all(axis=1)
    x, y = x[keep], y[keep]
    if len(x) < 3:
        raise InputError(f"Expected at least 3 corresponding points to align, got {len(x)}.")
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mx, y - my
    u, sv, vt = np.linalg.svd(yc.T @ xc)
    d = np.ones(3)
    if not allow_reflection and np.linalg.det(u @ vt) < 0:
        d[2] = -1.0
    rotation = (u * d) @ vt
    scale = float((sv * d).sum() / (xc**2).sum()) if with_scale else 1.0
    return SimilarityTransform(scale, rotation, my - scale * mx @ rotation.T)
