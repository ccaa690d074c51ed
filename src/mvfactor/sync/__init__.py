"""Synchronising cameras from their keypoints, without a calibration (``--sync auto``).

- :mod:`mvfactor.sync.signals`: each camera's motion signal and their cross-correlation;
- :mod:`mvfactor.sync.consistency`: the rank-3 affine consistency of the cameras at trial
  whole-frame offsets;
- :mod:`mvfactor.sync.subframe`: sub-frame delays, refined jointly with the cameras;
- :mod:`mvfactor.sync.resample`: shifting and interpolating tracks in time, frame rates;
- :mod:`mvfactor.sync.estimate`: :func:`estimate_offsets`, all of it together.

Offsets follow ``--frame-offset``'s sign: the frames to add to a camera's frame numbers
(positive: it started late), on the first camera's clock.
"""

from mvfactor.sync.estimate import SyncEstimate, estimate_offsets, whole_frame_offsets
from mvfactor.sync.resample import apply_offsets, resample_rates
from mvfactor.sync.signals import motion_signals

__all__ = [
    "SyncEstimate",
    "apply_offsets",
    "estimate_offsets",
    "motion_signals",
    "resample_rates",
    "whole_frame_offsets",
]
