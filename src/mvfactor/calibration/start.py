"""Starting cameras for the bundle adjustment.

:func:`pinhole_from_affine`: each weak-perspective camera ``s_f R_f[:2]`` with image offset
``o_f`` becomes a pinhole camera with the same rotation, focal length ``f0`` (a guess: the
larger image side), distance ``Z_f = f0 / s_f`` to the world origin, and translation
``t_f = ((o_f - c) Z_f / f0, Z_f)``; the points are the factorization's.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mvfactor.calibration.pinhole import PinholeParameters

__all__ = ["pinhole_from_affine"]

FloatArray = NDArray[np.float64]


def pinhole_from_affine(
    rotations: FloatArray,
    scales: FloatArray,
    offsets: FloatArray,
    principal: FloatArray,
    focal: float | FloatArray,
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
    focal : float or (F,) array
        The focal length guess f0 (or each camera's known focal length), pixels.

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
        focal=np.broadcast_to(np.asarray(focal, dtype=np.float64), (n_views,)).copy(),
        principal=principal.astype(np.float64).copy(),
        distortion=np.zeros((n_views, 5)),
    )
