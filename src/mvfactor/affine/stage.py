"""The affine stage of :func:`mvfactor.reconstruct`: tracks in, affine cameras and 3-D out.

The paper's Algorithm S (Eq. 4-5) or R (Eq. 1-3) on the points every view sees, or the
robust Algorithm S (:mod:`mvfactor.affine.robust`) on every observation, weighted by
confidence; then the points' uncertainty and the check of the affine model against the
residuals (:mod:`mvfactor.model_check`).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.affine.factorization import AffineFit, algorithm_r, algorithm_s
from mvfactor.cameras import AffineCamera
from mvfactor.errors import DegenerateDataWarning
from mvfactor.model_check import WRONG_MODEL, perspective_effects
from mvfactor.people.layout import people_of_points
from mvfactor.point_uncertainty import PointUncertainty, affine_uncertainty
from mvfactor.result import Reconstruction
from mvfactor.tracks import Tracks, observation_weights, require_detections
from mvfactor.vocabulary import DOWN_WEIGHTED, UNITS, USED, ambiguities

__all__ = ["affine_cameras", "placement", "reconstruct_affine", "robust_by_default"]


def robust_by_default(tracks: Tracks) -> bool:
    """Return whether Algorithm S runs robust when not told.

    It does when points are missing or a confidence below 1 is given: the plain
    Algorithm S would ignore both.
    """
    informative = tracks.confidence is not None and bool(
        np.nanmin(tracks.confidence, initial=1.0) < 1.0
    )
    return not tracks.is_complete or informative


def affine_cameras(
    views: tuple[str, ...], camera: str, motion: NDArray[np.float64], offset: NDArray[np.float64]
) -> tuple[AffineCamera, ...]:
    """Return one AffineCamera per view from the motion matrix and the image offsets.

    ``motion``: M, 2F x 3, every view's i rows then every view's j rows (Eq. 5);
    ``offset``: F x 2, the image centroids (Eq. 2).
    """
    n_views = len(views)
    return tuple(
        AffineCamera(
            name=view,
            model=camera,
            i=motion[f].copy(),
            j=motion[n_views + f].copy(),
            offset=offset[f].copy(),
        )
        for f, view in enumerate(views)
    )


def reconstruct_affine(
    tracks: Tracks,
    algorithm: str = "S",
    camera: str = "weak-perspective",
    robust: bool | None = None,
    min_confidence: float = 0.0,
) -> Reconstruction:
    """Factor synchronised tracks under affine cameras.

    Parameters
    ----------
    tracks : Tracks
        (n_views, n_frames, n_points, 2) pixels, already cut at ``min_confidence``; the
        views must share points (directly or through others).
    algorithm : {"S", "R"}
    camera : {"orthographic", "weak-perspective"}
    robust : bool, optional
        Algorithm S on every observation (:mod:`mvfactor.affine.robust`); default
        :func:`robust_by_default`.
    min_confidence : float
        Only for the message when a view has no detections.

    Returns
    -------
    Reconstruction
        Affine cameras; ``points3d`` in the first camera's axes (see its ``ambiguities``).

    """
    if not tracks.is_complete:
        from mvfactor.affine.overlap import require_connected

        require_connected(tracks.observed, tracks.views)
    n_observations = require_detections(tracks, min_confidence)
    if robust is None:
        robust = robust_by_default(tracks)
    status = withheld = None
    sigma = None
    notes: tuple[str, ...] = ()
    if algorithm == "R":
        fit: AffineFit = algorithm_r(tracks.xy, camera)
    elif robust:
        from mvfactor.affine.robust import algorithm_s_robust
        from mvfactor.skeletons import mirror_pairs

        robust_fit = algorithm_s_robust(
            tracks.xy, camera, tracks.confidence, mirror_pairs(tracks.points)
        )
        fit, status, withheld, sigma = (
            robust_fit.fit,
            robust_fit.status,
            robust_fit.withheld,
            robust_fit.sigma,
        )
        notes = placement(robust_fit.bridges, tracks.views)
    else:
        fit = algorithm_s(tracks.xy, camera)
    cameras = affine_cameras(tracks.views, camera, fit.motion, fit.offset)
    count = fit.reprojection_count
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt(fit.reprojection_sq_sum / count)
    uncertainty = None if algorithm == "R" else _uncertainty(tracks, cameras, fit, status)
    return Reconstruction(
        points3d=fit.points3d,
        cameras=cameras,
        singular_values=fit.singular_values,
        residual_rms=fit.residual_rms,
        reprojection_rms=rms,
        n_reprojected=count.astype(np.int64),
        algorithm=algorithm,
        camera_model=camera,
        views=tracks.views,
        points=tracks.points,
        frames=tracks.frames,
        fps=tracks.fps,
        n_observations=n_observations,
        n_complete_columns=fit.n_complete_columns,
        raw_points3d=fit.raw_points3d,
        frame_transforms=fit.frame_transforms,
        metric_forced=fit.metric_forced,
        units=UNITS[camera],
        ambiguities=ambiguities(
            camera, tracks.views[0], robust=status is not None, placement=notes
        ),
        observation_status=status,
        withheld=withheld,
        robust_sigma=sigma,
        point_uncertainty=uncertainty,
        perspective_effects=_perspective_effects(tracks, cameras, fit, algorithm, status),
    )


def _uncertainty(
    tracks: Tracks, cameras: tuple[AffineCamera, ...], fit: AffineFit, status: Any
) -> PointUncertainty | None:
    """Return the factorization's points' sigmas, from the observations it used."""
    weights = observation_weights(tracks)
    if status is not None:
        weights = np.where((status == USED) | (status == DOWN_WEIGHTED), weights, 0.0)
    return affine_uncertainty(
        cameras, fit.points3d, tracks.xy, weights, people_of_points(tracks.points)
    )


def _perspective_effects(
    tracks: Tracks,
    cameras: tuple[AffineCamera, ...],
    fit: AffineFit,
    algorithm: str,
    status: NDArray[np.int8] | None,
) -> dict[str, Any] | None:
    """Algorithm S: the perspective left in the affine residuals; warn when it is large."""
    if algorithm != "S":
        return None
    used = None if status is None else status == USED
    effects = perspective_effects(tracks.xy, cameras, fit.points3d, used)
    if effects["affine_misfits"]:
        rms = ", ".join(f"{c['residual_px']:.0f}" for c in effects["cameras"])
        warnings.warn(
            f"{WRONG_MODEL} for these cameras: perspective is measurable in its residuals "
            f"({effects['term_rms_px']:.1f} px RMS of perspective, the same depth order in "
            f"{effects['sign_agreement']:.0%} of the cameras; residuals {rms} px): the "
            "subject is too deep for its distance from the cameras. Use the perspective "
            "model: --camera perspective, with --image-size W H or --intrinsics "
            "(camera='perspective' in Python).",
            DegenerateDataWarning,
            stacklevel=4,
        )
    return effects


def placement(bridges: tuple[Any, ...], views: tuple[str, ...]) -> tuple[str, ...]:
    """Return the ambiguity notes of a start tied by single cameras, also said as a warning."""
    from mvfactor.affine.overlap import placement_notes

    notes = placement_notes(bridges, views)
    for note in notes:
        text = note.removeprefix("placement: ")
        warnings.warn(text[0].upper() + text[1:], DegenerateDataWarning, stacklevel=4)
    return notes
