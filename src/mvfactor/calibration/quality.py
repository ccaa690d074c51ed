"""Is a self-calibration good? A verdict from the data alone, no reference needed.

A calibration can fit the detections to a few pixels and be wrong in space (a mouse
filmed at close range, cameras 30-115 degrees off while reprojecting at 2-3 px): a low
reprojection error alone proves nothing. :func:`assess` therefore looks at what the
data say about themselves, per camera:

- **the fit**: median and 90th percentile reprojection error, pixels and milliradians
  (pixels over the focal length: comparable across lenses); a camera whose median is
  :data:`WORSE_FACTOR` times the other cameras' (and above :data:`WORSE_FLOOR_PX`) fits
  far worse than they do -- a wrong camera or wrong detections;
- **the focal length against the image**: below :data:`FOCAL_RANGE` [0] or above
  :data:`FOCAL_RANGE` [1] times the larger image side no lens is plausible (a fisheye
  is about 0.3, a telephoto at 20 is the affine limit where perspective is unmeasurable);
- **the conditioning**: the standard deviations of
  :mod:`~mvfactor.calibration.uncertainty` -- a focal length, orientation or centre the
  data determine worse than :data:`MAX_FOCAL_SIGMA_PERCENT`,
  :data:`MAX_ORIENTATION_SIGMA_DEG`, :data:`MAX_CENTRE_SIGMA` of the camera's distance
  is not determined by these data (reported, see below);
- **the mirror test**: a cost ratio below :data:`MIN_MIRROR_RATIO` means the data barely
  tell the motion from its mirror image;
- **convergence**: an adjustment stopped by its iteration cap while the cost still
  decreased by more than :data:`STALLED_DECREASE` per step (and fitting worse than
  :data:`EXACT_FIT_PX`) has not found its minimum; nor has one whose normal equations
  could not be solved.

The verdict is on what the user gets, the 3-D: the calibration is "poor" (refused,
exit 3) when the 3-D is not determined -- the median standard deviation of its points
(:mod:`mvfactor.point_uncertainty`, after the similarity a comparison removes) above
:data:`MAX_POINT_SIGMA_PERCENT` of the subject's size -- or when the fit is gross (a
camera far worse than the others), implausible (a focal length no lens has), not
converged, or the mirror test undecided. A camera whose focal length, orientation or
centre the data leave loose (beyond the conditioning limits above) is reported as "not
determined", naming the parameters, and a warning says so, but that alone refuses
nothing: in the focal-depth valley a loose focal length leaves the 3-D almost unchanged
up to a similarity. The reasons name the camera and say what to try, the strongest
remedy first and none that was already given.

The thresholds were set on recordings with a reference calibration (see
BENCHMARKS.md and the tests): the Pose2Sim demo and simulated labs are "good", the
sleap-anipose mouse (close wide-angle cameras, tens of degrees wrong) is "poor".
What it cannot know: a calibration wrong in a way the data cannot reveal (every
camera equally biased, a consistent but wrong lens model) passes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.calibration.selfcal import SelfCalibration
from mvfactor.errors import PoorCalibrationError, option_text
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.point_uncertainty import PointUncertainty

__all__ = [
    "FOCAL_RANGE",
    "MAX_CENTRE_SIGMA",
    "MAX_FOCAL_SIGMA_PERCENT",
    "MAX_ORIENTATION_SIGMA_DEG",
    "MAX_POINT_SIGMA_PERCENT",
    "MIN_MIRROR_RATIO",
    "STALLED_DECREASE",
    "WORSE_FACTOR",
    "WORSE_FLOOR_PX",
    "EXACT_FIT_PX",
    "CalibrationQuality",
    "CameraQuality",
    "assess",
]

FloatArray = NDArray[np.float64]

#: A camera fits far worse than the others when its median reprojection error is this
#: many times the median of the others' medians ...
WORSE_FACTOR = 3.0
#: ... and above this many pixels (sub-pixel fits may differ by any factor).
WORSE_FLOOR_PX = 4.0
#: Plausible focal lengths, as multiples of the larger image side.
FOCAL_RANGE = (0.3, 20.0)
#: Largest standard deviations a determined camera has. The focal one is set by the
#: Pose2Sim demo (per-camera focal lengths, a subject balancing in place): its cameras'
#: focal sigmas are 2.3-4.4%, and one of them comes out 12% off (2.7 sigma) while
#: reprojecting well; at 3% such a calibration is "poor" (one focal length for identical
#: cameras, --shared-intrinsics, gives 1.5% and 5% errors there).
MAX_FOCAL_SIGMA_PERCENT = 3.0
MAX_ORIENTATION_SIGMA_DEG = 2.5
#: Of the centre, as a fraction of the camera's distance from the points' centroid.
MAX_CENTRE_SIGMA = 0.10
#: The 3-D is not determined when the median standard deviation of its points
#: (:mod:`mvfactor.point_uncertainty`) is above this percentage of the subject's size.
#: Set on the recordings with a reference (BENCHMARKS.md, bench_wild): the Pose2Sim demo
#: claims 0.9-1.0% (measured 1.0% off), the dannce mouse 0.1% (0.1%), the sleap mouse
#: with k1 1.7% (2.0%), without its lens's distortion 4.0% (15.5%, refused).
MAX_POINT_SIGMA_PERCENT = 2.0
#: Below this cost ratio the mirror test did not tell the mirror images apart.
MIN_MIRROR_RATIO = 1.2
#: An adjustment stopped by its cap with a last relative decrease above this had not
#: converged in any useful sense ...
STALLED_DECREASE = 1e-6
#: ... unless it fits to a small fraction of a pixel (exact data, where relative
#: decreases of a vanishing cost are rounding).
EXACT_FIT_PX = 0.05


@dataclass(frozen=True)
class CameraQuality:
    """One camera's verdict.

    Attributes
    ----------
    name : str
    status : {"good", "poor"}
    median_px, p90_px : float
        Median and 90th percentile of the reprojection errors, pixels (NaN if none).
    median_mrad, p90_mrad : float
        The same as angles, milliradians (pixels / focal length * 1000).
    focal_over_size : float
        Focal length over the larger image side.
    reasons : tuple of str
        Why it is poor (empty when good).

    """

    name: str
    status: str
    median_px: float
    p90_px: float
    median_mrad: float
    p90_mrad: float
    focal_over_size: float
    reasons: tuple[str, ...]
    not_determined: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, object]:
        """Return a JSON-ready dict."""
        return {
            "name": self.name,
            "status": self.status,
            "median_px": _finite(self.median_px),
            "p90_px": _finite(self.p90_px),
            "median_mrad": _finite(self.median_mrad),
            "p90_mrad": _finite(self.p90_mrad),
            "focal_over_image_size": _finite(self.focal_over_size),
            "reasons": list(self.reasons),
            "not_determined": list(self.not_determined),
        }


@dataclass(frozen=True)
class CalibrationQuality:
    """The verdict on a whole calibration (:func:`assess`).

    Attributes
    ----------
    status : {"good", "poor"}
    cameras : tuple of CameraQuality
    reasons : tuple of str
        Every reason, each naming its camera (or the whole calibration) and what to try.
    mirror_cost_ratio : float
    converged : bool

    """

    status: str
    cameras: tuple[CameraQuality, ...]
    reasons: tuple[str, ...]
    mirror_cost_ratio: float
    converged: bool
    points_sigma_percent: float | None = None

    def to_dict(self) -> dict[str, object]:
        """Return ``summary.json``'s ``calibration.quality``."""
        return {
            "status": self.status,
            "points3d_sigma_median_percent_of_size": (
                None if self.points_sigma_percent is None else _finite(self.points_sigma_percent)
            ),
            "cameras": [camera.to_dict() for camera in self.cameras],
            "reasons": list(self.reasons),
            "mirror_cost_ratio": _finite(self.mirror_cost_ratio),
            "converged": self.converged,
            "thresholds": {
                "worse_than_others_factor": WORSE_FACTOR,
                "worse_than_others_floor_px": WORSE_FLOOR_PX,
                "focal_over_image_size": list(FOCAL_RANGE),
                "max_focal_sigma_percent": MAX_FOCAL_SIGMA_PERCENT,
                "max_orientation_sigma_deg": MAX_ORIENTATION_SIGMA_DEG,
                "max_centre_sigma_over_distance": MAX_CENTRE_SIGMA,
                "min_mirror_cost_ratio": MIN_MIRROR_RATIO,
                "max_points3d_sigma_percent_of_size": MAX_POINT_SIGMA_PERCENT,
            },
        }

    def message(self) -> str:
        """Return the refusal: the first reason on the first line, then every other one."""
        if not self.reasons:
            return "the calibration is good."
        lines = [f"poor self-calibration: {self.reasons[0]}"]
        lines += [f"  also: {reason}" for reason in self.reasons[1:]]
        keep = option_text("accept_poor_calibration=True", "--accept-poor-calibration")
        lines.append(f"  {keep} keeps it, with every reason in summary.json.")
        return "\n".join(lines)

    def not_determined(self) -> str | None:
        """One sentence naming the cameras whose parameters the data leave loose, or None."""
        named = [
            f"{camera.name} ({', '.join(camera.not_determined)})"
            for camera in self.cameras
            if camera.not_determined
        ]
        if not named:
            return None
        return (
            "the data do not determine every camera parameter: "
            + "; ".join(named)
            + " (one standard deviation). The 3-D is determined (see points3d.uncertainty), "
            "but triangulating another recording with these cameras may be off: calibrate "
            "over several trials of the rig (mvfactor calibrate) for that"
        )


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def assess(
    calibration: SelfCalibration,
    cameras: Sequence[CalibratedCamera],
    distances: FloatArray,
    *,
    accept_poor: bool = False,
    points: PointUncertainty | None = None,
) -> CalibrationQuality:
    """Judge a self-calibration, and refuse a poor one unless it is accepted.

    Parameters
    ----------
    calibration : SelfCalibration
        What :func:`~mvfactor.calibration.self_calibrate` returned (its mirror test,
        bundle adjustment and uncertainty).
    cameras : sequence of CalibratedCamera
        The cameras as returned (any world: only their intrinsics and image sizes are
        read here).
    distances : (F, n_frames, n_points) array
        Reprojection errors of the observations through these cameras, pixels (NaN where
        none).
    accept_poor : bool
        Return a poor verdict instead of raising.

    Returns
    -------
    CalibrationQuality

    Raises
    ------
    PoorCalibrationError
        When the calibration is poor and ``accept_poor`` is False; it carries the
        verdict (``.quality``) and its message is one line naming the camera and reason.

    """
    names = [camera.name for camera in cameras]
    n_views = len(names)
    medians = np.full(n_views, np.nan)
    p90 = np.full(n_views, np.nan)
    for f in range(n_views):
        values = distances[f][np.isfinite(distances[f])]
        if values.size:
            medians[f] = float(np.median(values))
            p90[f] = float(np.percentile(values, 90))
    focal = np.array([float(np.mean(np.diag(camera.matrix)[:2])) for camera in cameras])
    side = np.array([float(max(camera.size)) for camera in cameras])
    ratio = focal / side
    per_camera: list[list[str]] = [[] for _ in range(n_views)]
    for f, name in enumerate(names):
        others = np.delete(medians, f)
        reference = float(np.nanmedian(others)) if np.isfinite(others).any() else np.nan
        if (
            np.isfinite(medians[f])
            and medians[f] > WORSE_FLOOR_PX
            and medians[f] > WORSE_FACTOR * reference
        ):
            per_camera[f].append(
                f"{name} fits far worse than the other cameras (median reprojection "
                f"{medians[f]:.1f} px against {reference:.1f} px): check its detections and "
                "synchronisation, or try --distortion k1 if its lens distorts"
            )
        if not FOCAL_RANGE[0] <= ratio[f] <= FOCAL_RANGE[1]:
            per_camera[f].append(
                f"{name}'s focal length ({focal[f]:.0f} px) is {ratio[f]:.2f} times the larger "
                f"image side, outside the plausible {FOCAL_RANGE[0]:g}-{FOCAL_RANGE[1]:g}: "
                "check --image-size, give --intrinsics if the lens is known, or record more "
                "motion towards and away from the cameras"
            )
    loose = _loose_parameters(calibration, names)
    remedies = _remedies(calibration, len(names))
    reasons = [reason for camera_reasons in per_camera for reason in camera_reasons]
    ratio_mirror = calibration.mirror_cost_ratio
    # NaN: no affine start, so no mirror pair to tell apart (the epipolar starts' depth
    # order comes from the points being in front of the cameras)
    if np.isfinite(ratio_mirror) and ratio_mirror < MIN_MIRROR_RATIO:
        reasons.append(
            f"the mirror test barely told the motion from its mirror image (cost ratio "
            f"{ratio_mirror:.2f}, below {MIN_MIRROR_RATIO:g}): every camera may be mirrored; "
            f"{remedies}"
        )
    if points is not None and not points.median_percent_of_size <= MAX_POINT_SIGMA_PERCENT:
        named = "; ".join(
            f"{names[f]}: {', '.join(loose[f])}" for f in range(len(names)) if loose[f]
        )
        reasons.insert(
            0,
            f"the 3-D is not determined: its median uncertainty is "
            f"{points.median_percent_of_size:.2g}% of the subject's size (above "
            f"{MAX_POINT_SIGMA_PERCENT:g}%)"
            + (f"; the data leave loose {named}" if named else "")
            + f": {remedies}",
        )
    bundle = calibration.bundle
    stalled = not bundle.converged and not (
        bundle.stop == "max_iterations"
        and (bundle.last_decrease <= STALLED_DECREASE or bundle.rms_px <= EXACT_FIT_PX)
    )
    if stalled:
        reasons.append(
            f"the bundle adjustment did not converge ({bundle.stop} after "
            f"{bundle.n_iterations} iterations, the cost still falling by "
            f"{bundle.last_decrease:.1e} per step): {remedies}"
        )
    camera_quality = tuple(
        CameraQuality(
            name=name,
            status="poor" if per_camera[f] else ("not determined" if loose[f] else "good"),
            median_px=float(medians[f]),
            p90_px=float(p90[f]),
            median_mrad=float(1000.0 * medians[f] / focal[f]),
            p90_mrad=float(1000.0 * p90[f] / focal[f]),
            focal_over_size=float(ratio[f]),
            reasons=tuple(per_camera[f]),
            not_determined=tuple(loose[f]),
        )
        for f, name in enumerate(names)
    )
    quality = CalibrationQuality(
        status="poor" if reasons else "good",
        cameras=camera_quality,
        reasons=tuple(reasons),
        mirror_cost_ratio=ratio_mirror,
        converged=bundle.converged,
        points_sigma_percent=None if points is None else points.median_percent_of_size,
    )
    if quality.status == "poor" and not accept_poor:
        raise PoorCalibrationError(quality.message(), quality=quality)
    return quality


def _loose_parameters(calibration: SelfCalibration, names: list[str]) -> list[list[str]]:
    """Per camera, the parameters the data do not determine, each with its sigma."""
    loose: list[list[str]] = [[] for _ in names]
    uncertainty = calibration.uncertainty
    if uncertainty is None:
        return loose
    centres = np.stack([camera.centre for camera in calibration.cameras])
    points = calibration.bundle.points.reshape(-1, 3)
    centroid = np.nanmean(points, axis=0)
    distance = np.linalg.norm(centres - centroid, axis=1)
    relative_distance = distance / float(np.mean(distance))
    for f in range(len(names)):
        if not uncertainty.focal_percent[f] <= MAX_FOCAL_SIGMA_PERCENT:
            loose[f].append(f"focal length +-{uncertainty.focal_percent[f]:.3g}%")
        if not uncertainty.orientation_deg[f] <= MAX_ORIENTATION_SIGMA_DEG:
            loose[f].append(f"orientation +-{uncertainty.orientation_deg[f]:.3g} deg")
        centre = uncertainty.centre[f] / relative_distance[f]
        if not centre <= MAX_CENTRE_SIGMA:
            loose[f].append(f"centre +-{100 * centre:.3g}% of its distance")
    return loose


def _remedies(calibration: SelfCalibration, n_views: int) -> str:
    """Return what to try, the strongest first, leaving out what was already given."""
    remedies = ["calibrate the cameras over other trials of the same rig (mvfactor calibrate)"]
    if not calibration.model.fixed:
        remedies.append("give --intrinsics if the lenses are known")
        if calibration.model.shared is False and n_views > 1:
            remedies.append("--shared-intrinsics if the cameras are identical")
    remedies.append("record more motion over more of the images")
    return ", or ".join([", ".join(remedies[:-1]), remedies[-1]])
