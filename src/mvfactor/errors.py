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

A message that names an option says it the way the caller gives it: ``person=N`` to a
Python caller, ``--person N`` on the command line (:func:`option_text`, which the
command line switches with :func:`command_line_spelling`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from typing import Any

__all__ = [
    "DegenerateDataWarning",
    "FactorizationError",
    "InputError",
    "InputWarning",
    "MetricUpgradeWarning",
    "MvfactorError",
    "NoStartError",
    "PoorCalibrationError",
    "PoorSyncError",
    "command_line_spelling",
    "option_text",
]

#: "api" (a Python caller) or "cli" (mvfactor's command line): how messages name options.
_SPELLING = ["api"]


def option_text(api: str, cli: str) -> str:
    """Return how a message names an option: ``cli`` under the command line, else ``api``.

    ``option_text("person=N", "--person N")`` is ``"--person N"`` while
    :func:`command_line_spelling` is in effect (``mvfactor ...``), ``"person=N"`` in a
    Python session. A message is then in one language, never both.
    """
    return cli if _SPELLING[-1] == "cli" else api


@contextlib.contextmanager
def command_line_spelling() -> Iterator[None]:
    """Within the block, messages name options as the command line spells them."""
    _SPELLING.append("cli")
    try:
        yield
    finally:
        _SPELLING.pop()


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

    def led_by(self, advice: Sequence[str]) -> PoorCalibrationError:
        """Return the refusal with ``advice`` put before the quality gate's reasons.

        ``advice``: what the calibration itself found to try first, each a sentence
        without its full stop (e.g. ``SelfCalibration.advice``: perspective too weak to
        measure, use the weak-perspective model); none: this very error.
        """
        if not advice:
            return self
        first = "; ".join(advice)
        error = PoorCalibrationError(f"{first}. Besides, {self}", quality=self.quality)
        return error


class NoStartError(PoorCalibrationError, FactorizationError):
    """No start for a self-calibration: the data are too poor to calibrate (exit 3).

    The data's poverty (too few observations shared by cameras), not a user's mistake, so
    the command line exits 3 as for a poor calibration; it is a FactorizationError too.
    """


class PoorSyncError(MvfactorError):
    """The motion does not determine some camera's time offset (``--sync auto``)."""


class MetricUpgradeWarning(UserWarning):
    """The metric upgrade had to be forced (e.g. to the nearest positive definite L)."""


class DegenerateDataWarning(UserWarning):
    """The data only weakly support the model: the result may be unreliable."""


class InputWarning(UserWarning):
    """The input was adjusted on reading (e.g. trimmed to the frames all views share)."""
