r"""Perspective cameras from the subject alone: self-calibration by bundle adjustment.

Lab cameras a few metres from a person are not affine; the weak-perspective
factorization leaves errors of centimetres. It is, however, the ideal start for the full
pinhole model, which this package fits to every observation:

    (x, y, z) = R_f X + t_f,   x' = x / z,  y' = y / z,  r^2 = x'^2 + y'^2
    u = f_f x' (1 + k1 r^2 + k2 r^4) + c_x,   v = f_f y' (1 + k1 r^2 + k2 r^4) + c_y

(OpenCV's model, shown here with its radial terms only; :mod:`~mvfactor.calibration.pinhole`
has all of it: tangential p1 p2, k3, aspect ratio and skew. The cameras are returned as
:class:`~mvfactor.io.calibration.CalibratedCamera`.) The steps:

1. **Starts**: several hypotheses. (a) :func:`pinhole_from_affine`: each weak-perspective
   camera ``s_f R_f[:2]`` with image offset ``o_f`` becomes a pinhole camera with the same
   rotation, focal length ``f0`` (a guess: the larger image side), distance
   ``Z_f = f0 / s_f`` to the world origin, and translation ``t_f = ((o_f - c) Z_f / f0,
   Z_f)``; the points are the factorization's. (b) The same, mirrored (below). (c)
   :func:`pinhole_from_epipolar` at each focal guess ``f0 x`` :data:`EPIPOLAR_FOCAL_FACTORS`:
   pairwise essential matrices, cameras registered one by one from the best-connected
   pair, points triangulated. It needs no affine approximation and no good camera 1.
2. **Choice of start**: every hypothesis is adjusted for :data:`PROBE_ITERATIONS`
   iterations on the same observations (at most :data:`PROBE_FRAMES` frames) and scored
   by the bundle adjustment's robust cost; the lowest wins (refined on those frames, then
   on all), unless its refinement ends beyond the affine limit and the next one's does not
   (a few gross errors can make the affine limit cheaper). The affine start cannot tell
   the motion from its mirror image (depth reversed); perspective can: the ratio of the
   two affine hypotheses' costs says how clearly. From the wrong one the adjustment
   drifts towards the affine limit (focal lengths of tens of thousands of pixels) and
   stalls (see ``NOTES.md``).
3. **Bundle adjustment** (:func:`bundle_adjust`) of the rotations, translations, focal
   lengths (per camera, or one shared), optionally principal points, distortion, aspect
   and skew (``"auto"``: chosen by the data, :mod:`~mvfactor.calibration.selection`), and
   the 3-D points of a well-spread subset of frames (:func:`calibration_frames`), by
   Levenberg-Marquardt with the points eliminated (the Schur complement), a Huber loss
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

from mvfactor.calibration.bundle import HUBER_PX, PRINCIPAL_PRIOR_PX, BundleResult, bundle_adjust
from mvfactor.calibration.pinhole import AUTO, Intrinsics, PinholeParameters
from mvfactor.calibration.selection import (
    TRIAL_ITERATIONS,
    ModelStep,
    automatic_base,
    choose_model,
    choose_sharing,
    residual_scale,
    unshared_step,
)
from mvfactor.calibration.start import pinhole_from_affine, pinhole_from_epipolar
from mvfactor.calibration.uncertainty import CameraUncertainty, camera_uncertainty
from mvfactor.cameras import nearest_rotation
from mvfactor.errors import (
    DegenerateDataWarning,
    FactorizationError,
    NoStartError,
    option_text,
)
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.tracks import detection_weights

__all__ = [
    "AFFINE_LIMIT",
    "EPIPOLAR_FOCAL_FACTORS",
    "MAX_CALIBRATION_FRAMES",
    "PROBE_FRAMES",
    "PROBE_ITERATIONS",
    "SelfCalibration",
    "calibration_frames",
    "self_calibrate",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

#: At most this many frames calibrate the cameras; the others are triangulated after.
MAX_CALIBRATION_FRAMES = 150
#: A focal length beyond this many times the image size is the affine limit: the
#: perspective effects are too weak to measure (or the mirror start was wrong).
AFFINE_LIMIT = 20.0
#: Iterations of each start hypothesis before the best one is chosen.
PROBE_ITERATIONS = 5
#: At most this many re-adjustments with the principal points' prior weakened to the
#: residual scale (each while it still halves): exact data need two or three.
PRIOR_ROUNDS = 3
#: The hypotheses are scored on at most this many of the calibration frames (time).
PROBE_FRAMES = 50
#: Focal guesses of the epipolar starts, in units of the larger image side: a wrong
#: guess biases the epipolar rotations by degrees and can leave the adjustment in
#: another minimum, so three guesses a factor of two apart are tried.
EPIPOLAR_FOCAL_FACTORS = (0.5, 1.0, 2.0)
#: At most this many starts are refined, in the order of their probe costs: the next
#: only when the refinement ends beyond the affine limit.
REFINED_STARTS = 2
#: A start is scored only if it triangulates this fraction of the observed points that
#: the best start does.
MIN_COVERAGE = 0.9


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
        affine start as it is, and from its mirror image (NaN: no affine start).
    mirrored : bool
        True when the mirror image of the affine start was kept, or, when an epipolar
        start was kept, had the lower cost of the two.
    bundle : BundleResult
        The final bundle adjustment.
    principal_point_estimated : bool
        True when the principal points were estimated (no image size, or asked for).
    uncertainty : CameraUncertainty or None
        The cameras' standard deviations at the solution
        (:func:`~mvfactor.calibration.uncertainty.camera_uncertainty`).
    model : Intrinsics
        The intrinsics estimated (with ``"auto"``: those the data chose).
    model_steps : tuple of ModelStep
        With ``"auto"``: each step tried, what it gave and whether it was kept
        (:mod:`mvfactor.calibration.selection`).
    start_costs : tuple of (str, float)
        Each start hypothesis tried and its cost after :data:`PROBE_ITERATIONS`
        iterations (inf: it could not be adjusted).
    start_kept : str
        The hypothesis the final adjustment started from: the lowest probe cost, unless
        its refinement ended beyond the affine limit and the next one's did not.
    advice : tuple of str
        What the calibration itself found to try before anything else, each a sentence
        without its full stop: a focal length beyond :data:`AFFINE_LIMIT` times the image
        size (:func:`affine_limit_advice`). A refusal by the quality gate leads with it
        (:meth:`~mvfactor.errors.PoorCalibrationError.led_by`).

    """

    cameras: tuple[CalibratedCamera, ...]
    frames: IntArray
    mirror_costs: FloatArray
    mirrored: bool
    bundle: BundleResult
    principal_point_estimated: bool
    uncertainty: CameraUncertainty | None = None
    model: Intrinsics = Intrinsics()
    model_steps: tuple[ModelStep, ...] = ()
    start_costs: tuple[tuple[str, float], ...] = ()
    start_kept: str = ""
    advice: tuple[str, ...] = ()

    @property
    def mirror_cost_ratio(self) -> float:
        """The higher of the two mirror hypotheses' costs over the lower (>= 1; large: clear).

        NaN without an affine start (no mirror test).
        """
        low, high = float(np.min(self.mirror_costs)), float(np.max(self.mirror_costs))
        if not np.isfinite(low):
            return float("nan")
        return high / low if low > 0 else float("inf")

    def to_dict(self) -> dict[str, object]:
        """Return a JSON-ready description for ``summary.json``."""
        bundle = self.bundle
        extra: dict[str, object] = {}
        if self.uncertainty is not None:
            extra["uncertainty"] = self.uncertainty.to_list()
        return {
            "calibration_frames": len(self.frames),
            "mirror": {
                "cost_as_factorized": _finite(self.mirror_costs[0]),
                "cost_mirrored": _finite(self.mirror_costs[1]),
                "kept": "mirrored" if self.mirrored else "as factorized",
                "cost_ratio": _finite(self.mirror_cost_ratio),
                "note": "both depth orders of the affine start were adjusted for "
                f"{PROBE_ITERATIONS} iterations (see start); the ratio is the higher cost "
                "over the lower. A ratio near 1 means the data barely tell the motion from "
                "its mirror image.",
            },
            "start": {
                "hypotheses": [
                    {"name": name, "cost": _finite(cost)} for name, cost in self.start_costs
                ],
                "kept": self.start_kept,
                "note": f"each start was adjusted for {PROBE_ITERATIONS} iterations on the "
                "same observations and scored by the bundle adjustment's robust cost; the "
                "lowest was refined (the next, if the lowest ended beyond the affine limit "
                "and the next did not).",
            },
            "bundle_adjustment": {
                "iterations": bundle.n_iterations,
                "max_iterations": bundle.max_iterations,
                "converged": bundle.converged,
                "stop": bundle.stop,
                "rms_px": bundle.rms_px,
            },
            "principal_point_estimated": self.principal_point_estimated,
            "model": {
                "distortion": self.model.distortion,
                "shared_intrinsics": bool(self.model.shared),
                "principal_point": bool(self.model.principal_point),
                "aspect": self.model.aspect,
                "skew": self.model.skew,
                "steps": [step.to_dict() for step in self.model_steps],
            },
            "intrinsics": [
                {
                    "name": camera.name,
                    "focal_px": float(camera.matrix[0, 0]),
                    "principal_point_px": camera.matrix[:2, 2].tolist(),
                    "k1": float(camera.distortions[0]),
                    "k2": float(camera.distortions[1]),
                    "distortions": camera.distortions.tolist(),
                    "aspect": float(camera.matrix[1, 1] / camera.matrix[0, 0]),
                    "skew_px": float(camera.matrix[0, 1]),
                }
                for camera in self.cameras
            ],
            **extra,
        }


def self_calibrate(
    xy: FloatArray,
    confidence: FloatArray | None,
    affine_rotations: FloatArray | None,
    affine_scales: FloatArray | None,
    affine_offsets: FloatArray | None,
    affine_points: FloatArray | None,
    *,
    views: tuple[str, ...],
    image_sizes: list[tuple[int, int]] | None = None,
    intrinsics: Intrinsics | None = None,
    bones: tuple[tuple[int, int], ...] = (),
    bone_weight: float = 1.0,
    max_frames: int = MAX_CALIBRATION_FRAMES,
    max_iterations: int = 200,
    huber_px: float = HUBER_PX,
    known_intrinsics: tuple[FloatArray, FloatArray] | None = None,
) -> SelfCalibration:
    """Calibrate pinhole cameras from a weak-perspective factorization of the same tracks.

    Parameters
    ----------
    xy : (F, n_frames, n_points, 2) array
        The detections, pixels, NaN where not seen.
    confidence : (F, n_frames, n_points) array or None
        Their weights (NaN or None count as 1).
    affine_rotations, affine_scales, affine_offsets : arrays (F, 3, 3), (F,), (F, 2)
        The metric weak-perspective cameras of the factorization; all None when it
        failed (then only the epipolar starts are tried).
    affine_points : (n_frames, n_points, 3) array or None
        The factorization's points (NaN where none).
    views : tuple of str
        Camera names.
    image_sizes : list of (width, height), optional
        Per camera. Without them the principal points are estimated (starting from the
        centre of each camera's detections), and a warning says so.
    intrinsics : Intrinsics, optional
        Which intrinsics to estimate; default :class:`Intrinsics` ().
    bones : tuple of (int, int)
        Point pairs of constant distance (see :func:`bundle_adjust`); default none.
    bone_weight : float
    max_frames : int
        At most this many frames calibrate the cameras (:func:`calibration_frames`).
    max_iterations : int
    huber_px : float
        Huber threshold of the reprojection error, pixels.
    known_intrinsics : ((F,) array, (F, 2) array), optional
        Focal lengths and principal points (pixels) of cameras whose intrinsics are known
        (``xy`` then ideal, undistorted pixels): the start uses them instead of a guess,
        and with ``intrinsics.fixed`` they stay.

    Returns
    -------
    SelfCalibration

    Raises
    ------
    FactorizationError
        When no frame has points seen by two views, or no start hypothesis could be
        adjusted.

    """
    intrinsics = Intrinsics() if intrinsics is None else intrinsics
    weights = detection_weights(xy, confidence)
    frames = calibration_frames(weights > 0, max_frames)
    if frames.size == 0:
        raise FactorizationError("No frame has a point seen by two views: nothing to calibrate.")
    if image_sizes is None:
        warnings.warn(
            "No image size given: the principal points are estimated from the detections, "
            "which determine them poorly; give the image size (--image-size W H) to fix them "
            "at the image centre.",
            DegenerateDataWarning,
            stacklevel=3,
        )
    images = _images(xy, image_sizes, known_intrinsics)
    model, steps, share_auto = _first_model(intrinsics, image_sizes, len(views))
    adjust = _Adjuster(
        xy[:, frames], weights[:, frames], model, images, bones, bone_weight, huber_px,
        max_iterations,
    )  # fmt: skip
    # 1. the starts; 2. their choice: the hypotheses are scored on the same observations
    # of a few frames, so that their costs compare and the probing stays cheap
    probe_frames = calibration_frames(adjust.weights > 0, PROBE_FRAMES)
    hypotheses = _start_hypotheses(
        (affine_rotations, affine_scales, affine_offsets, affine_points),
        frames, probe_frames, adjust, images, known_intrinsics is not None,
    )  # fmt: skip
    probe = _probe_starts(adjust, hypotheses, probe_frames)
    n_affine = sum(name.startswith("affine") for name, _, _ in hypotheses)
    costs = probe.costs[:2] if n_affine else np.full(2, np.nan)
    ranked = [
        int(i) for i in np.argsort(probe.costs, kind="stable") if np.isfinite(probe.costs[i])
    ]
    if not ranked:
        raise FactorizationError("No start hypothesis could be adjusted.")
    limit = AFFINE_LIMIT * float(np.max(images.sizes))
    bundle, kept = _refine_best(adjust, hypotheses, probe, ranked, views, limit)
    if kept != ranked[0]:
        warnings.warn(
            f"The start that fitted best after {PROBE_ITERATIONS} iterations "
            f"({hypotheses[ranked[0]][0]}) ended beyond the affine limit; the next one "
            f"({hypotheses[kept][0]}) was kept. The detections may hold gross errors (a "
            "camera following another person); check the calibration.",
            DegenerateDataWarning,
            stacklevel=3,
        )
    # 3. the bundle adjustment of the model the data determine
    bundle, model, chosen = _choose_intrinsics(adjust, bundle, model, steps, share_auto)
    advice: tuple[str, ...] = ()
    if np.any(bundle.cameras.focal > limit):
        advice = (affine_limit_advice(),)
        sentence = advice[0][0].upper() + advice[0][1:] + "."
        warnings.warn(sentence, DegenerateDataWarning, stacklevel=3)
    size_list = [(int(w), int(h)) for w, h in np.round(images.sizes)]
    uncertainty = adjust.uncertainty(bundle, model, views)
    return SelfCalibration(
        cameras=bundle.cameras.to_cameras(views, size_list),
        frames=frames,
        mirror_costs=costs,
        mirrored=kept == 1 if kept < n_affine else bool(costs[1] < costs[0]),
        bundle=bundle,
        principal_point_estimated=bool(model.principal_point),
        uncertainty=uncertainty,
        model=model,
        model_steps=tuple(chosen),
        start_costs=tuple(
            (name, float(cost)) for (name, _, _), cost in zip(hypotheses, probe.costs, strict=True)
        ),
        start_kept=hypotheses[kept][0],
        advice=advice,
    )


def _first_model(
    intrinsics: Intrinsics, image_sizes: list[tuple[int, int]] | None, n_views: int
) -> tuple[Intrinsics, tuple[tuple[str, dict[str, object]], ...], bool]:
    """Return the intrinsics to start from, the ``"auto"`` steps to try, and ``share_auto``.

    Without the image size the principal points are estimated. ``"auto"`` sharing starts
    from one focal length for cameras of one image size (``share_auto``: tested later);
    ``"auto"`` distortion etc. start simple and grow (:func:`automatic_base`).
    """
    share_auto = intrinsics.shared == AUTO and not intrinsics.fixed and n_views > 1
    same_size = image_sizes is not None and len({tuple(size) for size in image_sizes}) == 1
    model = replace(
        intrinsics,
        principal_point=True if image_sizes is None else intrinsics.principal_point,
        shared=same_size if intrinsics.shared == AUTO else bool(intrinsics.shared),
    )
    model, steps = automatic_base(model)
    return model, steps, share_auto


@dataclass(frozen=True, eq=False)
class _Images:
    """What the self-calibration knows of the images, per camera.

    ``sizes`` (F, 2): width and height, pixels (without them: twice the detections' largest
    coordinates); ``principal`` (F, 2): the principal points' start (the image centre, or
    the centre of the detections, or the known ones); ``focal_guess``: f0, the larger image
    side (or each camera's known focal length, (F,)); ``principal_prior``: the standard
    deviation of the principal points' prior, pixels (weak, the image size, when the start
    is the detections' centre).
    """

    sizes: FloatArray
    principal: FloatArray
    focal_guess: float | FloatArray
    principal_prior: float


def _images(
    xy: FloatArray,
    image_sizes: list[tuple[int, int]] | None,
    known_intrinsics: tuple[FloatArray, FloatArray] | None,
) -> _Images:
    """Return the image sizes, principal points and focal guess (see :class:`_Images`)."""
    if image_sizes is None:
        low = np.nanmin(xy, axis=(1, 2))
        high = np.nanmax(xy, axis=(1, 2))
        principal = 0.5 * (low + high)
        sizes = np.maximum(2.0 * high, 1.0)
    else:
        sizes = np.array(image_sizes, dtype=np.float64)
        principal = (sizes - 1.0) / 2.0  # OpenCV: pixel centres at integers
    focal_guess: float | FloatArray = float(np.max(sizes))
    if known_intrinsics is not None:
        focal_guess = np.asarray(known_intrinsics[0], dtype=np.float64)
        principal = np.asarray(known_intrinsics[1], dtype=np.float64)
    # without the image size the start (the detections' centre) is a guess: a weak prior
    prior = PRINCIPAL_PRIOR_PX if image_sizes is not None else float(np.max(sizes))
    return _Images(sizes, principal, focal_guess, prior)


@dataclass(frozen=True, eq=False)
class _Adjuster:
    """The bundle adjustments of one self-calibration, on its calibration frames.

    ``xy`` (F, k, n_points, 2) and ``weights`` (F, k, n_points): the observations of the k
    calibration frames; ``model``: the intrinsics adjusted unless another is asked for.
    """

    xy: FloatArray
    weights: FloatArray
    model: Intrinsics
    images: _Images
    bones: tuple[tuple[int, int], ...]
    bone_weight: float
    huber_px: float
    max_iterations: int

    def __call__(
        self,
        start: PinholeParameters,
        points: FloatArray,
        observations: tuple[FloatArray, FloatArray] | None = None,
        model: Intrinsics | None = None,
        sigma_px: float | None = None,
        **options: Any,
    ) -> BundleResult:
        """Adjust from ``start`` on the calibration frames, or on ``observations``.

        On the probe frames (``observations`` given): no keypoint offsets, a costly
        refinement. The principal points' prior is against data of scale ``sigma_px``
        (default the Huber threshold): it weakens as they fit better.
        """
        model = self.model if model is None else model
        sigma_px = self.huber_px if sigma_px is None else sigma_px
        huber_px = self.huber_px
        return bundle_adjust(
            start,
            points,
            *((self.xy, self.weights) if observations is None else observations),
            model,
            bones=self.bones,
            bone_weight=self.bone_weight,
            bias_px=model.keypoint_offsets_px if observations is None else None,
            principal_prior_px=self.images.principal_prior
            * huber_px
            / min(max(sigma_px, 1e-6), huber_px),
            principal_centre=self.images.principal,
            huber_px=huber_px,
            **options,
        )

    def uncertainty(
        self, bundle: BundleResult, model: Intrinsics, views: tuple[str, ...]
    ) -> CameraUncertainty:
        """Return the cameras' standard deviations at an adjustment's solution."""
        return camera_uncertainty(
            bundle,
            self.xy,
            self.weights,
            model,
            views,
            huber_px=self.huber_px,
            principal_prior_px=self.images.principal_prior if model.principal_point else None,
        )

    def readjust(
        self, result: BundleResult, candidate: Intrinsics, iterations: int = 0
    ) -> BundleResult:
        """Adjust ``candidate`` from an adjustment's solution, the prior at its residual scale."""
        return self(
            result.cameras,
            result.points,
            model=candidate,
            sigma_px=_residual_scale(result, self.xy, self.weights),
            max_iterations=iterations or self.max_iterations,
        )


#: A start hypothesis: its name, its cameras, its points on the probe frames.
_Hypothesis = tuple[str, PinholeParameters, FloatArray]


def _start_hypotheses(
    affine: tuple[FloatArray | None, FloatArray | None, FloatArray | None, FloatArray | None],
    frames: IntArray,
    probe_frames: IntArray,
    adjust: _Adjuster,
    images: _Images,
    known_focal: bool,
) -> list[_Hypothesis]:
    """Return the start hypotheses (step 1 of the module's notes), on the probe frames.

    The affine start as factorized and mirrored (depth reversed: ``R -> R diag(1, 1, -1)``
    on its first two rows, the points' z negated), when the factorization gave one; then
    :func:`pinhole_from_epipolar` at each focal guess ``f0 x``
    :data:`EPIPOLAR_FOCAL_FACTORS` (only ``f0`` when the focal lengths are known).
    """
    affine_rotations, affine_scales, affine_offsets, affine_points = affine
    reflect = np.array([1.0, 1.0, -1.0])
    probe_xy = adjust.xy[:, probe_frames]
    hypotheses: list[_Hypothesis] = []
    if (
        affine_rotations is not None
        and affine_scales is not None
        and affine_offsets is not None
        and affine_points is not None
    ):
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
                rotations, affine_scales, affine_offsets, images.principal, images.focal_guess
            )
            name = "affine mirrored" if mirrored else "affine as factorized"
            hypotheses.append((name, start, affine_points[frames][probe_frames] * flip))
    # known focal lengths need no guesses
    for factor in (1.0,) if known_focal else EPIPOLAR_FOCAL_FACTORS:
        try:
            epipolar = pinhole_from_epipolar(
                probe_xy,
                adjust.weights[:, probe_frames] > 0,
                images.principal,
                factor * images.focal_guess,
            )
        except FactorizationError:
            continue  # not enough common observations: the affine hypotheses remain
        hypotheses.append((f"epipolar f0 x {factor:g}", epipolar.cameras, epipolar.points))
    if not hypotheses:
        raise NoStartError(
            "the data do not determine the cameras: no start for the self-calibration (the "
            "weak-perspective factorization failed and no two cameras share enough "
            "observations for their epipolar geometry); calibrate over other trials of the "
            "same rig (mvfactor calibrate), give --intrinsics if the lenses are known, or "
            "record more motion that several cameras see at once."
        )
    return hypotheses


@dataclass(frozen=True, eq=False)
class _Probe:
    """Each start hypothesis after :data:`PROBE_ITERATIONS` iterations on the probe frames.

    ``frames``: the probe frames, indices into the calibration frames; ``results``: the
    adjustments (None: not scored, or could not be adjusted); ``costs``
    their robust costs (inf for None); ``xy``, ``weights``: the common observations they
    were scored on (the points every scored start triangulates).
    """

    results: list[BundleResult | None]
    costs: FloatArray
    frames: IntArray
    xy: FloatArray
    weights: FloatArray


def _probe_starts(
    adjust: _Adjuster, hypotheses: list[_Hypothesis], probe_frames: IntArray
) -> _Probe:
    """Adjust every start briefly on the same observations (step 2 of the module's notes)."""
    probe_xy = adjust.xy[:, probe_frames]
    # a start that leaves many points behind its cameras (NaN) is not scored: it would
    # shrink the observations every start is scored on
    finite = [np.isfinite(points[..., 0]) for _, _, points in hypotheses]
    coverage = np.array([np.count_nonzero(f) for f in finite])
    scored = coverage >= MIN_COVERAGE * coverage.max()
    common = np.all([f for f, ok in zip(finite, scored, strict=True) if ok], axis=0)
    probe_weights = np.where(common[None], adjust.weights[:, probe_frames], 0.0)
    probes: list[BundleResult | None] = []
    for (name, start, points), ok in zip(hypotheses, scored, strict=True):
        if not ok:
            probes.append(None)
            continue
        try:
            probes.append(
                adjust(
                    start,
                    np.where(common[..., None], points, np.nan),
                    (probe_xy, probe_weights),
                    max_iterations=PROBE_ITERATIONS,
                    description=f"start: {name}",
                )
            )
        except FactorizationError:  # a start with points behind a camera
            probes.append(None)
    costs = np.array([np.inf if p is None else p.cost for p in probes])
    return _Probe(probes, costs, probe_frames, probe_xy, probe_weights)


def _refine_best(
    adjust: _Adjuster,
    hypotheses: list[_Hypothesis],
    probe: _Probe,
    ranked: list[int],
    views: tuple[str, ...],
    limit: float,
) -> tuple[BundleResult, int]:
    """Refine the best-probed start on all the calibration frames; return it and its index.

    The best start is refined on the probe frames, its points triangulated on the others,
    and refined on all. A refinement that ends at the affine limit (a focal length beyond
    ``limit``) is the sign of a wrong start when the next start ends within it (a few gross
    errors can make the affine limit cheaper), so the next of :data:`REFINED_STARTS` is then
    tried; when every start ends there, perspective is too weak to measure and the first
    is kept.
    """
    for attempt, best in enumerate(ranked[:REFINED_STARTS]):
        winner = probe.results[best]
        assert winner is not None
        if probe.frames.size < adjust.xy.shape[1]:  # on the few frames first: a third of the time
            winner = adjust(
                winner.cameras,
                winner.points,
                (probe.xy, probe.weights),
                max_iterations=adjust.max_iterations,
                description=f"start: {hypotheses[best][0]}, refined",
            )
        # the frames and points the probe left out, seen through its cameras
        points = _triangulate(
            winner.cameras, adjust.xy, adjust.weights, views, adjust.images.sizes
        )
        probed = points[probe.frames]
        points[probe.frames] = np.where(np.isfinite(winner.points), winner.points, probed)
        refined = adjust(winner.cameras, points, max_iterations=adjust.max_iterations)
        if attempt == 0:
            bundle, kept = refined, best
        if np.all(refined.cameras.focal <= limit):
            bundle, kept = refined, best
            break
    return bundle, kept


def _choose_intrinsics(
    adjust: _Adjuster,
    bundle: BundleResult,
    model: Intrinsics,
    steps: tuple[tuple[str, dict[str, object]], ...],
    share_auto: bool,
) -> tuple[BundleResult, Intrinsics, list[ModelStep]]:
    """Choose the intrinsics the data determine (step 3, ``"auto"``) and re-adjust.

    One focal length or one each, decided before the distortion: a shared focal length
    that misfits cameras of different lenses would be taken up by distortion terms. Then
    the distortion, principal point, aspect and skew (:func:`choose_model`). Last, the
    principal points' prior weakens as the data fit better: again while they do (at most
    :data:`PRIOR_ROUNDS` times, each while the residual scale still halves).
    """
    xy, weights, huber_px = adjust.xy, adjust.weights, adjust.huber_px
    sharing: list[ModelStep] = []
    if share_auto and model.shared:
        bundle, model, step = choose_sharing(
            lambda result, candidate: adjust.readjust(result, candidate, TRIAL_ITERATIONS),
            adjust.readjust,
            bundle, model, xy, weights,
        )  # fmt: skip
        sharing.append(step)
    elif share_auto:
        sharing.append(unshared_step(bundle, "the image sizes differ or are not given"))
    bundle, model, chosen = choose_model(
        adjust.readjust, bundle, model, steps, xy, weights, adjust.images.sizes, huber_px
    )
    scale = _residual_scale(bundle, xy, weights)
    for _ in range(PRIOR_ROUNDS if model.principal_point else 0):
        if not scale < huber_px:
            break
        bundle = adjust.readjust(bundle, model)
        scale, previous = _residual_scale(bundle, xy, weights), scale
        if not scale < 0.5 * previous:
            break
    return bundle, model, [*sharing, *chosen]


def affine_limit_advice() -> str:
    """Return the remedy when focal lengths end beyond :data:`AFFINE_LIMIT` x the image size.

    One sentence, without its full stop: the perspective effects are too weak to measure
    (a subject far or small against the cameras' distance), and the weak-perspective
    camera model fits such data.
    """
    model = option_text('camera="weak-perspective"', "--camera weak-perspective")
    return (
        f"the focal lengths came out beyond {AFFINE_LIMIT:.0f} times the image size (the "
        "affine limit): the perspective effects in these detections are too weak to "
        "calibrate the cameras (subject far or small); use the weak-perspective camera "
        f"model ({model}, the default)"
    )


def _residual_scale(result: BundleResult, xy: FloatArray, weights: FloatArray) -> float:
    """Robust scale (pixels per axis) of an adjustment's reprojection errors."""
    seen = (weights > 0) & np.isfinite(xy[..., 0]) & np.isfinite(result.points[None, ..., 0])
    view, frame, point = np.nonzero(seen)
    image = result.cameras.project(result.points[frame, point], view) - xy[view, frame, point]
    return residual_scale(image)


def _finite(value: float) -> float | None:
    """Return the value for JSON: None for NaN or infinity (not tried, or failed)."""
    return float(value) if np.isfinite(value) else None


def _triangulate(
    cameras: PinholeParameters,
    xy: FloatArray,
    weights: FloatArray,
    views: tuple[str, ...],
    sizes: FloatArray,
) -> FloatArray:
    """Triangulate every observation through the given cameras: (n_frames, n_points, 3)."""
    from mvfactor.triangulation import triangulate

    size_list = [(int(w), int(h)) for w, h in np.round(sizes)]
    return triangulate(xy, cameras.to_cameras(views, size_list), confidence=weights)
