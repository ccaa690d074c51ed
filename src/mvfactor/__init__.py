"""mvfactor: 3-D motion of a deforming body from several uncalibrated cameras.

The factorization method of Tan, Kawabata & Ishikawa ("An efficient technique
for motion recovery based on multiple views"): F fixed cameras see P points
over T frames; under affine cameras the centred 2F x PT measurement matrix has
rank 3 and factors into camera rows times 3-D points.

Main entry points:

- :func:`reconstruct` -- 2-D tracks in, 3-D points and cameras out (affine cameras by
  the paper's factorization, or pinhole cameras self-calibrated from it with
  ``camera="perspective"``).
- :func:`calibrate` -- one perspective calibration from several trials of the same
  cameras.
- :func:`read_calibration`, :func:`triangulate` -- known (anipose / Pose2Sim) cameras,
  and 3-D points from them.
- :func:`to_world` -- a levelled, floored, optionally metric world frame.
- :class:`Tracks` -- the validated container for 2-D tracks.
- :func:`read_tracks` -- tracks from a file (generic CSV, NPZ).
- :func:`simulate` -- the paper's experiment: a walking or sitting human in
  virtual cameras, with ground truth.
- :func:`fill_gaps`, :func:`butterworth` -- optional temporal post-processing of
  3-D trajectories.

Array conventions, everywhere: tracks ``(n_views, n_frames, n_points, 2)`` in
pixels (x right, y down), NaN where not seen; confidence
``(n_views, n_frames, n_points)`` in [0, 1]; 3-D points ``(n_frames, n_points, 3)``.
"""

import mvfactor.reconstruct  # noqa: F401  (the old path, loaded before the function is bound)
import mvfactor.simulate  # noqa: F401  (the old path, loaded before the function is bound)
from mvfactor.affine.alignment import SimilarityTransform, align_similarity
from mvfactor.calibration.trials import Calibration, calibrate
from mvfactor.cameras import AffineCamera
from mvfactor.errors import (
    DegenerateDataWarning,
    FactorizationError,
    InputError,
    MetricUpgradeWarning,
    MvfactorError,
    PoorCalibrationError,
)
from mvfactor.io import read_tracks
from mvfactor.io.calibration import CalibratedCamera, read_calibration, write_calibration
from mvfactor.metrics import point_error, relative_recovery_error, reprojection_error
from mvfactor.pipeline import reconstruct
from mvfactor.result import Reconstruction
from mvfactor.simulation import Simulation, simulate
from mvfactor.temporal import butterworth, fill_gaps
from mvfactor.tracks import Tracks, as_tracks
from mvfactor.triangulation import triangulate
from mvfactor.world import to_world

__version__ = "0.1.0"

__all__ = [
    "AffineCamera",
    "CalibratedCamera",
    "Calibration",
    "DegenerateDataWarning",
    "FactorizationError",
    "InputError",
    "MetricUpgradeWarning",
    "MvfactorError",
    "PoorCalibrationError",
    "Reconstruction",
    "SimilarityTransform",
    "Simulation",
    "Tracks",
    "__version__",
    "align_similarity",
    "as_tracks",
    "butterworth",
    "calibrate",
    "fill_gaps",
    "point_error",
    "read_calibration",
    "read_tracks",
    "reconstruct",
    "relative_recovery_error",
    "reprojection_error",
    "simulate",
    "to_world",
    "triangulate",
    "write_calibration",
]
