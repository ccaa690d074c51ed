"""Does the affine model fit? Perspective effects measured in the weak-perspective residuals.

An affine camera is the first-order (Taylor) approximation of a pinhole camera about the
subject's centre: ``u = f X / Z`` with ``Z = Z0 + d`` (d the depth from the centre along
the viewing direction) gives ``u ~ (f / Z0) X (1 - d / Z0)``. The factorization absorbs
the constant and linear parts; what is left is the second-order perspective term
``-(u - u0) d / Z0``: a point's offset in the image from the centre's image ``u0``, times
its depth, over the camera's distance. :func:`perspective_effects` fits that term to each
camera's reprojection residuals, ``r ~ -kappa (u - u0) d``, by least squares:

- ``term_px``: the RMS of the fitted term, pixels: how much perspective the affine model
  leaves unmodelled in this camera;
- ``focal_px``: ``s / kappa``, the focal length this implies (s the camera's scale,
  pixels per 3-D unit), roughly: the affine fit absorbs part of the perspective, so it
  comes out too long (the demo 4,000-6,400 px for 1,680; the DANNCE mice 2,000-3,100 px
  for 1,640-1,670). It is positive when perspective agrees with the reconstruction's
  depth order (its mirror); a camera whose sign disagrees with the others' measures noise;
- ``after_px``: the RMS of the residuals once the term is removed, about what a
  first-order perspective model would leave (a full one leaves less: on the DANNCE mouse's
  exact labels, 18-21 px, 10-12 px after the term, 0.6-0.8 px self-calibrated).

The affine model is judged the wrong one (:func:`affine_misfits`) when the term is at
least :data:`MIN_TERM_PX` pixels (RMS over the cameras) and its sign agrees in at least
:data:`MIN_SIGN_AGREEMENT` of the cameras. Measured (``tests/test_model_check.py``): the
Pose2Sim demo's balancing trial 7.3 px, 4 of 4 (weak-perspective residuals 17-20 px,
perspective 9-18 px); the DANNCE mice 15-16 px, 6 of 6; a camera rig simulated with
perspective at close range (the simulator's walk) 2.8 px, 3 of 3: they misfit. The
DeepFly3D fly (focal lengths about 16,000 px) 0.3 px, 4 of 7; simulated weak-perspective
cameras 0.0 px: they fit. What it cannot know: perspective the affine fit absorbed into
the shape (a subject that barely moves in depth: the demo's static trial, 2.1 px, where
the detections themselves are synthetic) goes unmeasured.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.cameras import AffineCamera

__all__ = [
    "MIN_SIGN_AGREEMENT",
    "MIN_TERM_PX",
    "WRONG_MODEL",
    "affine_misfits",
    "perspective_effects",
]

FloatArray = NDArray[np.float64]

#: How the warning of :func:`mvfactor.reconstruct` begins (to filter it where an affine
#: fit is only a step, such as the perspective model's start).
WRONG_MODEL = "the affine camera model is the wrong one"
#: The perspective term (RMS over the cameras, pixels) from which the affine model misfits.
MIN_TERM_PX = 2.0
#: ... when at least this fraction of the cameras agree on the sign of the depth term.
MIN_SIGN_AGREEMENT = 0.75


def perspective_effects(
    xy: FloatArray,
    cameras: Sequence[AffineCamera],
    points3d: FloatArray,
    used: NDArray[np.bool_] | None = None,
) -> dict[str, Any]:
    """Fit the second-order perspective term to each affine camera's residuals.

    Parameters
    ----------
    xy : (n_views, n_frames, n_points, 2) array
        The detections, pixels, NaN where not seen.
    cameras : sequence of AffineCamera
        The factorization's cameras (their ``i x j`` the viewing direction).
    points3d : (n_frames, n_points, 3) array
        The factorization's points, NaN where not reconstructed.
    used : (n_views, n_frames, n_points) bool array, optional
        The observations to fit (the robust fit's inliers); default every one seen.

    Returns
    -------
    dict
        JSON-ready (``summary.json``'s ``perspective_effects``): per camera ``term_px``,
        ``residual_px``, ``after_px``, ``focal_px`` (None where it cannot be fitted);
        ``term_rms_px`` over the cameras, ``sign_agreement``, ``affine_misfits`` and
        the rule.
    """
    per_camera: list[dict[str, Any]] = []
    for view, camera in enumerate(cameras):
        per_camera.append(
            _one_camera(xy[view], camera, points3d, None if used is None else used[view])
        )
    terms = np.array([c["term_px"] for c in per_camera if c["term_px"] is not None])
    kappas = np.array([c["_kappa"] for c in per_camera if c["term_px"] is not None])
    for item in per_camera:
        item.pop("_kappa")
    term_rms = float(np.sqrt(np.mean(terms**2))) if terms.size else 0.0
    agreement = 0.0
    if kappas.size:
        positive = float(np.mean(kappas > 0))
        agreement = max(positive, 1.0 - positive)
    summary = {
        "cameras": [{"name": c.name, **item} for c, item in zip(cameras, per_camera, strict=True)],
        "term_rms_px": term_rms,
        "sign_agreement": agreement,
        "depth_order": "as the reconstruction's"
        if kappas.size and np.mean(kappas > 0) >= 0.5
        else "the reverse of the reconstruction's",
        "rule": f"the affine model misfits when the perspective term is at least "
        f"{MIN_TERM_PX:g} px RMS over the cameras and its sign agrees in at least "
        f"{MIN_SIGN_AGREEMENT:.0%} of them",
    }
    summary["affine_misfits"] = affine_misfits(summary)
    return summary


def affine_misfits(effects: dict[str, Any]) -> bool:
    """Return whether :func:`perspective_effects` found the affine model the wrong one."""
    n = sum(c["term_px"] is not None for c in effects["cameras"])
    return bool(
        n >= 2
        and effects["term_rms_px"] >= MIN_TERM_PX
        and effects["sign_agreement"] >= MIN_SIGN_AGREEMENT
    )


def _one_camera(
    xy: FloatArray, camera: AffineCamera, points3d: FloatArray, used: NDArray[np.bool_] | None
) -> dict[str, Any]:
    """Fit one camera's perspective term (module docstring); ``_kappa`` its coefficient."""
    projection = np.stack([camera.i, camera.j])
    image = points3d @ projection.T + camera.offset
    seen = np.isfinite(xy[..., 0]) & np.isfinite(image[..., 0])
    if used is not None:
        seen &= used
    empty = {"term_px": None, "residual_px": None, "after_px": None, "focal_px": None}
    if np.count_nonzero(seen) < 10:
        return {**empty, "_kappa": 0.0}
    axis = np.cross(camera.i, camera.j)
    axis /= np.linalg.norm(axis)
    points = points3d[seen]
    centre = points.mean(axis=0)
    depth = (points - centre) @ axis
    term = (image[seen] - (centre @ projection.T + camera.offset)) * depth[:, None]
    residual = xy[seen] - image[seen]
    power = float(np.sum(term * term))
    if not power > 0:
        return {**empty, "_kappa": 0.0}
    kappa = -float(np.sum(residual * term)) / power
    scale = float(np.sqrt((camera.i @ camera.i + camera.j @ camera.j) / 2.0))

    def rms(values: FloatArray) -> float:
        return float(np.sqrt(np.mean(np.sum(values**2, axis=-1))))

    return {
        "term_px": abs(kappa) * rms(term),
        "residual_px": rms(residual),
        "after_px": rms(residual + kappa * term),
        "focal_px": scale / kappa if kappa != 0 else None,
        "_kappa": kappa,
    }
