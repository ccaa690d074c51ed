r"""The camera model chosen by the data: how well the bundle adjustment determines it.

``distortion="auto"`` (and ``principal_point="auto"``) grow the camera model one step at
a time (:data:`STEPS`: principal points, k1, k2, p1 and p2, k3, then aspect ratio and
skew), each step adjusted from the solution of the last kept (a distortion step after a
rejected one adds the rejected coefficients too: k2 rejected, the next step tries k2, p1
and p2 together), and keep a step only when

1. it lowers the robust cost significantly: by more than :data:`MIN_CHI2` times its
   parameters in units of the noise variance (a likelihood-ratio test; the noise from
   the residuals of the richest model, whose misfit is the smallest), and
2. its new parameters stay well determined: the standard deviation of each, from the
   Gauss-Newton covariance at the solution (:func:`intrinsic_std`), moves the corner of
   the detections' extent by less than :data:`MAX_STD_PX` pixels, and the focal
   length's stays below
   :data:`MAX_FOCAL_STD` (a parameter that trades off against the focal length -- the
   principal point against the rotation, on a small subject -- is not determined even
   when it lowers the cost).

What it cannot know: a detector's systematic bias (a hip seen from the front and from
the side) is fitted by distortion as well as by anything else, so the test guards against
parameters the geometry cannot determine, not against a model fitting the detector.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from mvfactor.calibration.bundle import BundleResult
from mvfactor.calibration.pinhole import (
    AUTO,
    COEFFICIENT_NAMES,
    DISTORTION_TERMS,
    Intrinsics,
    PinholeParameters,
)

__all__ = [
    "MAX_FOCAL_STD",
    "MAX_STD_PX",
    "MIN_CHI2",
    "STEPS",
    "IntrinsicStd",
    "ModelStep",
    "choose_model",
    "choose_sharing",
    "unshared_step",
    "corner_effect",
    "intrinsic_std",
    "residual_scale",
]

FloatArray = NDArray[np.float64]

#: The steps of the automatic model, in order: name -> the Intrinsics it changes.
STEPS: tuple[tuple[str, dict[str, object]], ...] = (
    ("principal point", {"principal_point": True}),
    ("k1", {"distortion": "k1"}),
    ("k2", {"distortion": "k1k2"}),
    ("p1 p2", {"distortion": "k1k2p1p2"}),
    ("k3", {"distortion": "k1k2p1p2k3"}),
    ("aspect and skew", {"aspect": True, "skew": True}),
)
#: A step must lower the robust cost by more than this many noise variances per new
#: parameter (5 sigma).
MIN_CHI2 = 25.0
#: A new parameter's standard deviation may move an image corner by at most this, pixels.
MAX_STD_PX = 1.0
#: The focal length's relative standard deviation after the step may be at most this.
MAX_FOCAL_STD = 0.01
#: Iterations of each step's trial adjustment (the chosen model is then adjusted fully).
TRIAL_ITERATIONS = 20


@dataclass(frozen=True)
class IntrinsicStd:
    """Standard deviations of the estimated intrinsics, from the Gauss-Newton covariance.

    Attributes
    ----------
    names : tuple of str
        The parameters of one group (camera, or all with shared intrinsics):
        ``"log focal"``, ``"cx"``, ``"cy"``, ``"k1"``..., ``"aspect"``, ``"skew"``.
    std : (n_groups, n_intr) array
        Their standard deviations (``log focal``: relative).
    corner_px : (n_groups, n_intr) array
        How far one standard deviation moves the corner of the detections' extent (their
        largest offsets from the principal point, per axis), pixels: beyond it the data
        say nothing, and the model need not be right there.
    sigma_px : float
        The residual scale the covariance is scaled by, pixels per axis.

    """

    names: tuple[str, ...]
    std: FloatArray
    corner_px: FloatArray
    sigma_px: float


@dataclass(frozen=True)
class ModelStep:
    """One step of the automatic model: what was tried, what it gave, whether it stayed."""

    name: str
    cost_before: float
    cost_after: float
    chi2_per_parameter: float
    worst_std_px: float
    focal_std: float
    accepted: bool

    def to_dict(self) -> dict[str, object]:
        """JSON-ready."""
        return {
            "step": self.name,
            "cost_before": self.cost_before,
            "cost_after": self.cost_after,
            "chi2_per_parameter": self.chi2_per_parameter,
            "worst_std_corner_px": self.worst_std_px,
            "focal_std_percent": 100.0 * self.focal_std,
            "accepted": self.accepted,
        }


def parameter_names(intrinsics: Intrinsics) -> tuple[str, ...]:
    """Return the names of the bundle adjustment's intrinsic parameters, in its order."""
    names = ["log focal"]
    if intrinsics.principal_point:
        names += ["cx", "cy"]
    names += [COEFFICIENT_NAMES[t] for t in DISTORTION_TERMS[intrinsics.distortion]]
    if intrinsics.aspect:
        names.append("aspect")
    if intrinsics.skew:
        names.append("skew")
    return tuple(names)


def residual_scale(residuals: FloatArray, weights: FloatArray | None = None) -> float:
    """Robust scale (pixels per axis) of 2-D residuals (m, 2): the median distance / 1.177.

    The distance of a 2-D Gaussian error of standard deviation sigma per axis follows a
    Rayleigh law whose median is sigma sqrt(2 ln 2).
    """
    distance = np.linalg.norm(residuals, axis=-1)
    if weights is not None:
        distance = distance[weights > 0]
    distance = distance[np.isfinite(distance)]
    if distance.size == 0:
        return float("nan")
    return max(float(np.median(distance)) / float(np.sqrt(2.0 * np.log(2.0))), 1e-12)


def corner_effect(cams: PinholeParameters, names: tuple[str, ...], far: FloatArray) -> FloatArray:
    """Return how far each parameter moves a point at offset ``far`` from the principal point.

    ``far`` (F, 2) pixels; the result (F, n_intr), pixels per unit of each parameter (first
    order, at zero distortion).
    """
    x, y = (far / cams.focal[:, None]).T
    r2 = x * x + y * y
    r = np.sqrt(r2)
    f = cams.focal
    per_name = {
        "log focal": f * r,
        "cx": np.ones_like(f),
        "cy": np.ones_like(f),
        "k1": f * r * r2,
        "k2": f * r * r2**2,
        "p1": f * np.hypot(2 * x * y, r2 + 2 * y * y),
        "p2": f * np.hypot(r2 + 2 * x * x, 2 * x * y),
        "k3": f * r * r2**3,
        "aspect": f * y,
        "skew": f * y,
    }
    return np.stack([per_name[name] for name in names], axis=1)


def intrinsic_std(
    cams: PinholeParameters,
    points: FloatArray,
    xy: FloatArray,
    weights: FloatArray,
    intrinsics: Intrinsics,
    sizes: FloatArray,
    huber_px: float,
    sigma_px: float | None = None,
) -> IntrinsicStd:
    """Return the standard deviations of the intrinsics from the data alone, at a solution.

    The Gauss-Newton normal matrix of the robust, weighted reprojection cost (the
    observations' Huber and confidence weights at the solution), the points eliminated
    point by point (Schur complement), the gauge fixed by holding camera 0's pose and
    the scale; inverted and scaled by the robust residual variance. The intrinsics do not
    depend on the gauge, so neither do their standard deviations. Priors (the principal
    point's) are left out: this says what the data determine.

    Parameters
    ----------
    cams : PinholeParameters
    points : (n_frames, n_points, 3) array
        The solution's points, NaN where not adjusted.
    xy : (F, n_frames, n_points, 2) array
    weights : (F, n_frames, n_points) array
    intrinsics : Intrinsics
        The estimated intrinsics (not ``"auto"``).
    sizes : (F, 2) array
        Image width and height per camera, pixels.
    huber_px : float
    sigma_px : float, optional
        The noise of the detections, pixels per axis, if known better than from this
        solution's residuals (which hold the model's own misfit too).

    Returns
    -------
    IntrinsicStd
        ``std`` is inf for a parameter the data do not determine at all. Bone-length and
        keypoint-offset terms of the adjustment are left out (bones would add
        information, offsets take some away).

    """
    from mvfactor.calibration.uncertainty import reduced_camera_system

    names = parameter_names(intrinsics)
    n_views = weights.shape[0]
    system = reduced_camera_system(cams, points, xy, weights, intrinsics, huber_px)
    view, frame, point, image, w = (
        system.view, system.frame, system.point, system.error, system.w,
    )  # fmt: skip
    n_c, n_intr, group, n_pid, schur = (
        system.n_c, system.n_intr, system.group, system.n_blocks, system.schur,
    )  # fmt: skip
    n_groups = 1 if intrinsics.shared else n_views
    # gauge: camera 0's pose, and the scale about its centre (camera 1's largest shift)
    centre0 = -cams.rotations[0].T @ cams.translations[0]
    shift = cams.translations[1] + cams.rotations[1] @ centre0  # d t_1 / d scale
    keep = np.ones(n_c, dtype=bool)
    keep[:6] = False
    keep[6 + 3 + int(np.argmax(np.abs(shift)))] = False
    reduced = schur[np.ix_(keep, keep)]
    scale = 1.0 / np.sqrt(np.maximum(np.diag(reduced), 1e-300))
    n_residuals = 2 * len(view)
    n_parameters = int(np.count_nonzero(keep)) + 3 * n_pid
    sigma2 = float(np.sum(w * np.sum(image**2, axis=1))) / max(n_residuals - n_parameters, 1)
    if sigma_px is not None:
        sigma2 = min(sigma2, sigma_px**2)
    try:
        inverse = np.linalg.inv(reduced * scale[:, None] * scale[None, :])
        variance = np.diag(inverse) * scale**2 * sigma2
    except np.linalg.LinAlgError:
        variance = np.full(len(reduced), np.inf)
    variance = np.where(variance >= 0, variance, np.inf)  # numerically singular
    intr_variance = variance[np.count_nonzero(keep[: 6 * n_views]) :].reshape(n_groups, n_intr)
    std = np.sqrt(intr_variance)
    first = np.array([int(np.flatnonzero(group == g)[0]) for g in range(n_groups)])
    offsets = np.abs(xy[view, frame, point] - cams.principal[view])
    far = np.stack(
        [
            np.max(offsets[view == f], axis=0) if np.any(view == f) else sizes[f] / 2
            for f in range(n_views)
        ]
    )
    effect = corner_effect(cams, names, far)[first]
    return IntrinsicStd(names, std, std * effect, float(np.sqrt(sigma2)))


def step_intrinsics(current: Intrinsics, changes: dict[str, object]) -> Intrinsics | None:
    """Return the Intrinsics of one step from ``current``; None when it adds nothing."""
    candidate = replace(current, **changes)  # type: ignore[arg-type]
    if parameter_names(candidate) == parameter_names(current):
        return None
    if len(DISTORTION_TERMS[candidate.distortion]) < len(DISTORTION_TERMS[current.distortion]):
        return None
    return candidate


def new_parameters(before: Intrinsics, after: Intrinsics) -> list[int]:
    """Return the indices (in ``after``'s order) of the parameters ``after`` adds."""
    old = set(parameter_names(before))
    return [i for i, name in enumerate(parameter_names(after)) if name not in old]


def automatic_base(
    intrinsics: Intrinsics,
) -> tuple[Intrinsics, tuple[tuple[str, dict[str, object]], ...]]:
    """Return the model to start from and the steps to try (``"auto"`` resolved)."""
    base = intrinsics
    steps: list[tuple[str, dict[str, object]]] = []
    if intrinsics.principal_point == AUTO:
        base = replace(base, principal_point=False)
        steps.append(STEPS[0])
    if intrinsics.distortion == AUTO:
        base = replace(base, distortion="none")
        steps += [
            step
            for step in STEPS[1:]
            if not all(getattr(base, key) == value for key, value in step[1].items())
        ]
    return base, tuple(steps)


def choose_sharing(
    trial: Callable[[BundleResult, Intrinsics], BundleResult],
    full: Callable[[BundleResult, Intrinsics], BundleResult],
    bundle: BundleResult,
    current: Intrinsics,
    xy: FloatArray,
    weights: FloatArray,
) -> tuple[BundleResult, Intrinsics, ModelStep]:
    """Keep one focal length for all cameras unless one each lowers the cost significantly.

    ``bundle`` was adjusted with ``current`` (shared). One focal length per camera is
    tried from it (``trial``, a short adjustment); it is kept, and fully adjusted
    (``full``), when its robust cost is lower by more than :data:`MIN_CHI2` noise
    variances per added parameter -- the significance test of the automatic model, the
    noise from the per-camera fit's residuals. Returns the result, its model and the
    step as recorded in ``summary.json``.
    """
    candidate = replace(current, shared=False)
    per_camera = trial(bundle, candidate)
    seen = (weights > 0) & np.isfinite(xy[..., 0]) & np.isfinite(per_camera.points[None, ..., 0])
    view, frame, point = np.nonzero(seen)
    image = per_camera.cameras.project(per_camera.points[frame, point], view)
    sigma2 = residual_scale(image - xy[view, frame, point], weights[view, frame, point]) ** 2
    n_views = len(bundle.cameras.focal)
    n_intr = len(parameter_names(current))
    added = max(n_intr * (n_views - 1), 1)
    chi2 = 2.0 * (bundle.cost - per_camera.cost) / max(sigma2, 1e-300) / added
    accepted = bool(chi2 >= MIN_CHI2)
    step = ModelStep(
        "one focal length per camera", bundle.cost, per_camera.cost, chi2, 0.0, 0.0, accepted
    )
    if accepted:
        return full(per_camera, candidate), candidate, step
    return bundle, current, step


def unshared_step(bundle: BundleResult, why: str) -> ModelStep:
    """Record "auto" sharing decided without a test (``why``): one per camera."""
    return ModelStep(f"one focal length per camera ({why})", bundle.cost, bundle.cost,
                     float("nan"), 0.0, 0.0, True)  # fmt: skip


def choose_model(
    adjust: Callable[[BundleResult, Intrinsics, int], BundleResult],
    bundle: BundleResult,
    current: Intrinsics,
    steps: tuple[tuple[str, dict[str, object]], ...],
    xy: FloatArray,
    weights: FloatArray,
    sizes: FloatArray,
    huber_px: float,
) -> tuple[BundleResult, Intrinsics, list[ModelStep]]:
    """Grow the model by ``steps`` from ``bundle`` (adjusted with ``current``).

    A step is kept only when it lowers the cost significantly and stays well determined
    (see the module description).

    ``adjust(result, model, iterations)`` adjusts from a previous result with another
    model, for at most ``iterations`` (0: the full number). Returns the final adjustment,
    its model and what each step gave.
    """
    record: list[ModelStep] = []
    if not steps:
        return bundle, current, record
    # the noise, from the richest model: the simpler ones' residuals hold their misfit
    richest = current
    for _, changes in steps:
        richest = step_intrinsics(richest, changes) or richest
    rich = adjust(bundle, richest, TRIAL_ITERATIONS)
    noise = intrinsic_std(
        rich.cameras, rich.points, xy, weights, richest, sizes, huber_px
    ).sigma_px
    base_focal_std = float(
        np.max(
            intrinsic_std(
                bundle.cameras, bundle.points, xy, weights, current, sizes, huber_px, noise
            ).std[:, 0]
        )
    )
    start = ModelStep("start", bundle.cost, bundle.cost, 0.0, 0.0, base_focal_std, True)
    record.append(start)
    for name, changes in steps:
        candidate = step_intrinsics(current, changes)
        if candidate is None:
            continue
        trial = adjust(bundle, candidate, TRIAL_ITERATIONS)
        added = new_parameters(current, candidate)
        spread = intrinsic_std(
            trial.cameras, trial.points, xy, weights, candidate, sizes, huber_px, noise
        )
        sigma2 = spread.sigma_px**2
        gain = bundle.cost - trial.cost
        chi2 = 2.0 * gain / max(sigma2, 1e-300) / len(added)
        worst = float(np.max(spread.corner_px[:, added]))
        focal_std = float(np.max(spread.std[:, 0]))
        accepted = bool(chi2 >= MIN_CHI2 and worst <= MAX_STD_PX and focal_std <= MAX_FOCAL_STD)
        record.append(ModelStep(name, bundle.cost, trial.cost, chi2, worst, focal_std, accepted))
        if accepted:
            bundle, current = trial, candidate
    if any(step.accepted for step in record[1:]):
        bundle = adjust(bundle, current, 0)
    return bundle, current, record
