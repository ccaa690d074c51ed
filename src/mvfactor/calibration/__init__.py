"""Pinhole cameras calibrated from the subject alone (self-calibration).

The modules, in the order the pipeline uses them:

- :mod:`~mvfactor.calibration.pinhole` -- the camera model as arrays, and which
  intrinsics are estimated (:class:`Intrinsics`).
- :mod:`~mvfactor.calibration.start` -- starting cameras (from the weak-perspective
  factorization, or from pairwise epipolar geometry).
- :mod:`~mvfactor.calibration.bundle` -- the bundle adjustment.
- :mod:`~mvfactor.calibration.selfcal` -- the whole self-calibration
  (:func:`self_calibrate`): the starts, the choice among them (with the mirror test),
  the adjustment.
- :mod:`~mvfactor.calibration.uncertainty` -- the cameras' standard deviations
  (:func:`camera_uncertainty`).
- :mod:`~mvfactor.calibration.quality` -- the quality gate (:func:`assess`), imported on
  its own: ``from mvfactor.calibration.quality import assess``.
"""

from mvfactor.calibration.bundle import BundleResult, bundle_adjust
from mvfactor.calibration.pinhole import DISTORTION_MODELS, Intrinsics, PinholeParameters
from mvfactor.calibration.selfcal import SelfCalibration, calibration_frames, self_calibrate
from mvfactor.calibration.start import EpipolarStart, pinhole_from_affine, pinhole_from_epipolar
from mvfactor.calibration.uncertainty import CameraUncertainty, camera_uncertainty

__all__ = [
    "DISTORTION_MODELS",
    "BundleResult",
    "CameraUncertainty",
    "EpipolarStart",
    "Intrinsics",
    "PinholeParameters",
    "SelfCalibration",
    "bundle_adjust",
    "calibration_frames",
    "camera_uncertainty",
    "pinhole_from_affine",
    "pinhole_from_epipolar",
    "self_calibrate",
]
