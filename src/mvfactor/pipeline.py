"""The pipeline: :func:`reconstruct`, 2-D tracks in, a :class:`Reconstruction` out.

read -> synchronise -> people -> factorize / calibrate -> triangulate -> world -> write.
The command line reads, synchronises and sorts out the people (:mod:`mvfactor.io`,
:mod:`mvfactor.sync`, :mod:`mvfactor.people`); :func:`reconstruct` is the middle, a short
sequence of calls into each stage's public function; :func:`mvfactor.to_world` and the
writers follow. The Dask backend (:mod:`mvfactor.chunked`) and :func:`mvfactor.calibrate`
call the same stages.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from numpy.typing import ArrayLike

from mvfactor.affine.stage import reconstruct_affine
from mvfactor.calibration.perspective import perspective_setup, self_calibrated_reconstruction
from mvfactor.chunked import is_chunked, reconstruct_chunked
from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.limits import require_pixels, require_reconstruction_memory
from mvfactor.result import Reconstruction
from mvfactor.tracks import Tracks, as_tracks
from mvfactor.triangulation import reconstruct_with_cameras
from mvfactor.vocabulary import ALGORITHMS, CAMERA_MODELS, check_choice

__all__ = ["reconstruct"]


def reconstruct(
    tracks: Tracks | ArrayLike,
    algorithm: str = "S",
    camera: str = "weak-perspective",
    confidence: ArrayLike | None = None,
    *,
    min_confidence: float = 0.0,
    robust: bool | None = None,
    image_size: tuple[int, int] | Sequence[tuple[int, int]] | None = None,
    distortion: str = "none",
    shared_intrinsics: bool | str = "auto",
    refine_principal_point: bool | str = False,
    bones: Sequence[tuple[str, str]] | None = None,
    calibration: Sequence[CalibratedCamera] | None = None,
    accept_poor_calibration: bool = False,
    intrinsics: Sequence[CalibratedCamera] | None = None,
    refine_aspect: bool = False,
    refine_skew: bool = False,
) -> Reconstruction:
    """Recover 3-D motion and cameras from 2-D tracks, by factorization.

    The affine models are the paper's factorization. ``camera="perspective"`` starts
    from the weak-perspective factorization and calibrates pinhole cameras by bundle
    adjustment (:mod:`mvfactor.calibration`), then triangulates every frame with them
    (:func:`mvfactor.triangulation.triangulate`). With ``calibration`` the cameras are
    given and every frame is triangulated with them.

    Parameters
    ----------
    tracks : Tracks or (n_views, n_frames, n_points, 2) array_like
        Pixel coordinates of every point in every view and frame (x right,
        y down), NaN where not seen. The views must be synchronised.
        A Dask array (or :class:`mvfactor.chunked.ChunkedTracks`), chunked along the
        frames, is processed block by block and ``points3d`` comes back as a Dask array
        (:mod:`mvfactor.chunked`).
    algorithm : {"S", "R"}
        ``"S"`` (default): one factorization of all frames together (the paper's
        Algorithm S, Eq. 4-5), one common frame for the whole motion.
        ``"R"``: one factorization per frame (Algorithm R, Eq. 1-3), the frames
        then aligned onto a common reference by orthogonal Procrustes.
    camera : {"weak-perspective", "orthographic", "perspective"}
        The camera model. ``"weak-perspective"`` (scaled orthography) allows each
        camera its own scale, as cameras at different distances have;
        ``"orthographic"`` (the paper) assumes one scale for all; ``"perspective"`` the
        pinhole model with focal lengths, principal points and radial distortion,
        calibrated from the tracks (best for cameras within a few metres).
    confidence : (n_views, n_frames, n_points) array_like, optional
        Detection confidence in [0, 1]; replaces that of ``tracks``.
    min_confidence : float, default 0
        Detections with a lower confidence count as not seen. The default keeps every
        detection, however unsure; OpenPose-like detectors usually want about 0.3 (the
        command line's ``--min-confidence`` is the same and has the same default).
    robust : bool, optional
        Algorithm S only: fit the model to every observation (not only the points every
        view sees), weighted by confidence, with gross errors rejected
        (:mod:`mvfactor.affine.robust`). Default: when some points are missing or a confidence
        below 1 is given. ``False`` runs the paper's plain Algorithm S on the complete
        columns, with the partly seen points triangulated afterwards.
    image_size, distortion, shared_intrinsics, refine_principal_point, bones, \
intrinsics, refine_aspect, refine_skew
        Perspective only, each described at
        :func:`mvfactor.calibration.perspective.perspective_setup`: the image size
        ((width, height) pixels, for all cameras or one per camera; without it the
        principal points are estimated, poorly), the distortion model (OpenCV's names,
        ``"none"`` by default, ``"auto"`` to let the data choose), one focal length for
        cameras of one size (``"auto"``), the principal points refined, pairs of point
        names of constant distance, cameras of known intrinsics (their poses are then
        estimated only), the aspect ratio and skew refined.
    calibration : sequence of CalibratedCamera, optional
        Known cameras, one per view in order (e.g. :func:`mvfactor.read_calibration`):
        no factorization, every frame triangulated with them.
    accept_poor_calibration : bool
        Perspective: return a self-calibration the quality gate
        (:func:`mvfactor.calibration.quality.assess`) judges poor, instead of raising
        PoorCalibrationError; its verdict is in ``calibration["quality"]`` either way.

    Returns
    -------
    Reconstruction
        The 3-D points ``(n_frames, n_points, 3)``, the cameras, the singular
        values and the residuals. The world frame, unit and mirror are fixed by
        convention: see ``Reconstruction.ambiguities``.

    Raises
    ------
    InputError
        Malformed tracks, fewer than 2 views, a view with no detections, fewer
        than 4 points seen by every view, detections beyond the image size given (or
        the calibration's) by more than :data:`mvfactor.tracks.IMAGE_MARGIN` of it.
    FactorizationError
        The data cannot determine the motion (rank below 3, no metric upgrade).
    PoorCalibrationError
        Perspective: the self-calibration is poor (the error names the camera and the
        reason), unless ``accept_poor_calibration``.

    """
    options: dict[str, Any] = {  # the perspective options, as the stage takes them
        "image_size": image_size,
        "distortion": distortion,
        "shared_intrinsics": shared_intrinsics,
        "refine_principal_point": refine_principal_point,
        "bones": bones,
        "refine_aspect": refine_aspect,
        "refine_skew": refine_skew,
    }
    if is_chunked(tracks) or is_chunked(confidence):  # larger than memory: Dask
        if intrinsics is not None:
            raise InputError("`intrinsics`: not with the Dask backend (chunked tracks).")
        return reconstruct_chunked(
            tracks,
            algorithm,
            camera,
            confidence,
            min_confidence=min_confidence,
            robust=robust,
            calibration=calibration,
            accept_poor_calibration=accept_poor_calibration,
            **options,
        )
    tracks = as_tracks(tracks, confidence).with_min_confidence(min_confidence)
    algorithm = check_choice(str(algorithm).upper(), ALGORITHMS, "algorithm")
    camera = check_choice(camera, CAMERA_MODELS, "camera")
    if not require_reconstruction_memory(
        tracks, algorithm, camera, robust, calibration is not None
    ):
        require_pixels(tracks)  # the plain Algorithm S checks its Gram matrix instead
    if tracks.n_views < 2:
        raise InputError(
            f"Expected at least 2 views, got {tracks.n_views}: one camera cannot see depth."
        )
    if calibration is not None:
        if intrinsics is not None:
            raise InputError("Give `calibration` (known cameras) or `intrinsics`, not both.")
        return reconstruct_with_cameras(tracks, tuple(calibration))
    if camera == "perspective":
        setup = perspective_setup(tracks, intrinsics=intrinsics, **options)
        return self_calibrated_reconstruction(tracks, setup, robust, accept_poor_calibration)
    if intrinsics is not None:
        raise InputError(f"`intrinsics` applies to camera='perspective' only, got {camera!r}.")
    return reconstruct_affine(tracks, algorithm, camera, robust, min_confidence)
