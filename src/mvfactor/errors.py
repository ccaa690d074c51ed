"""The exceptions and warnings mvfactor raises.

Two families, so that callers can tell a problem with their data from a problem
the numerics ran into:

- :class:`InputError` (a :class:`ValueError`): the input is malformed or cannot
  support what was asked (a missing file, a bad header, fewer than two views).
  The message names the file, line or argument and what was expected.
- :class:`FactorizationError` (an :class:`ArithmeticError`): the input is well
  formed but the geometry cannot determine the motion (a planar scene, a metric
  upgrade with no solution). The message says why and what would help.
- :class:`PoorCalibrationError`: a self-calibration came out, but the data say
  it cannot be trusted (:mod:`mvfactor.calibration.quality`); it carries the verdict.
- :class:`PoorSyncError`: ``--sync auto`` could not determine a camera's time offset
  from the motion (:mod:`mvfactor.sync`).

The command line turns every :class:`MvfactorError` into one line on stderr and
exit code 2 (3 for a :class:`PoorCalibrationError` or :class:`PoorSyncError`).
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "DegenerateDataWarning",
    "FactorizationError",
    "InputError",
    "InputWarning",
    "MetricUpgradeWarning",
    "MvfactorError",
    "PoorCalibrationError",
    "PoorSyncError",
]


class MvfactorError(Exception):
    """Base class of every error mvfactor raises on purpose."""


class InputError(MvfactorError, ValueError):
    """The input is malformed, or too small for what was asked."""


class FactorizationError(MvfactorError, ArithmeticError):
    """The data are well formed but cannot determine the motion asked for."""


class PoorCalibrationError(MvfactorError):
    """The self-calibration is poor (see :mod:`mvfactor.calibration.quality`).

    ``quality`` is the :class:`~mvfactor.calibration.quality.CalibrationQuality` verdict
    (None when the error was re-raised with a new message only).
    """

    def __init__(self, message: str, quality: Any = None) -> None:
        super().__init__(message)
        self.quality = quality


class PoorSyncError(MvfactorError):
    """The motion does not determine some camera's time offset (``--sync auto``)."""


class MetricUpgradeWarning(UserWarning):
    """The metric upgrade had to be forced (e.g. to the nearest positive definite L)."""


class DegenerateDataWarning(UserWarning):
    """The data only weakly support the model: the result may be unreliable."""


class InputWarning(UserWarning):
    """The input was adjusted on reading (e.g. trimmed to the frames all views share)."""
