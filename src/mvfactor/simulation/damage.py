"""What a detector does to clean pixels: noise, occlusions in blocks of frames, gross errors.

The lab simulators (:func:`mvfactor.simulation.simulate_lab`,
:func:`mvfactor.simulation.simulate_people`) damage their clean projections with the
same steps, each from its own random stream: Gaussian pixel noise, detections
missing in occlusion-like blocks of frames (:func:`occlusion_mask`), gross outliers
(:func:`gross_errors`), and confidences that are lower for the outliers
(:func:`confidences`). :class:`DetectorDamage` holds the checked amounts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.simulation.checks import (
    check_count,
    check_fraction,
    check_non_negative,
    check_outlier_px,
)

__all__ = [
    "INLIER_CONFIDENCE",
    "OUTLIER_CONFIDENCE",
    "DetectorDamage",
    "confidences",
    "gross_errors",
    "occlusion_mask",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: Confidence ranges of the clean detections and of the outliers.
INLIER_CONFIDENCE = (0.7, 1.0)
OUTLIER_CONFIDENCE = (0.2, 0.6)


@dataclass(frozen=True)
class DetectorDamage:
    """How much a simulated detector damages the clean pixels (checked by :meth:`checked`).

    Attributes
    ----------
    noise_px : float
        Standard deviation of the Gaussian noise on each coordinate, pixels, >= 0.
    missing : float
        Fraction in [0, 1) of the detections removed (:func:`occlusion_mask`).
    block_frames : int
        Frames per occlusion block, at least 1 (1: independent dropouts).
    outliers : float
        Fraction in [0, 1) of the remaining detections made gross errors.
    outlier_px : (float, float)
        Smallest and largest distance of a gross error, pixels.
    """

    noise_px: float
    missing: float
    block_frames: int
    outliers: float
    outlier_px: tuple[float, float]

    @classmethod
    def checked(
        cls,
        noise_px: float,
        missing: float,
        block_frames: int,
        outliers: float,
        outlier_px: tuple[float, float],
    ) -> DetectorDamage:
        """Check the arguments in this order; raise ``InputError`` naming the first bad one."""
        return cls(
            noise_px=check_non_negative(noise_px, "noise_px"),
            missing=check_fraction(missing, "missing"),
            block_frames=check_count(block_frames, "block_frames", 1, 10**7),
            outliers=check_fraction(outliers, "outliers"),
            outlier_px=check_outlier_px(outlier_px),
        )


def occlusion_mask(
    rng: np.random.Generator, shape: tuple[int, int, int], fraction: float, block: int
) -> BoolArray:
    """Return which detections go missing: ``round(fraction * size)``, in blocks of frames.

    ``shape`` is (n_views, n_frames, n_points); the bool mask of that shape is True
    where a detection is removed (an occlusion), ``block`` frames at a time.

    A block is one point in one view over ``block`` consecutive frames, starting
    uniformly in ``[1 - block, n_frames - 1]`` (cut at the ends of the recording, so
    every frame is as likely to be hit); blocks may overlap, and the last one is cut
    to hit the count exactly.
    """
    n_views, n_frames, n_points = shape
    removed = np.zeros(shape, dtype=bool)
    n_remove = round(fraction * removed.size)
    length = min(block, n_frames)
    if length == 1:  # independent dropouts: the same law, without a loop
        removed.flat[rng.choice(removed.size, size=n_remove, replace=False)] = True
        return removed
    batch = n_remove // length + 16
    n_done = 0
    while n_done < n_remove:
        views = rng.integers(n_views, size=batch).tolist()
        points = rng.integers(n_points, size=batch).tolist()
        starts = rng.integers(1 - length, n_frames, size=batch).tolist()
        for view, point, start in zip(views, points, starts, strict=True):
            cells = removed[view, max(start, 0) : start + length, point]  # a view
            free = np.flatnonzero(~cells)[: n_remove - n_done]
            cells[free] = True
            n_done += free.size
            if n_done == n_remove:
                break
    return removed


def gross_errors(
    rng: np.random.Generator,
    candidates: IntArray,
    fraction: float,
    outlier_px: tuple[float, float],
) -> tuple[IntArray, FloatArray]:
    """Draw the gross errors: which detections, and by how much each moves.

    ``round(fraction * len(candidates))`` of the flat indices ``candidates`` are chosen
    without replacement; each gets a step of length U(``outlier_px``) pixels in a
    uniformly random direction. Returns the chosen flat indices (in the order drawn)
    and their (n, 2) steps, pixels. The steps are drawn after the choice and do not
    depend on it, so a caller may sort the indices and keep the steps' order.
    """
    low, high = outlier_px
    n_outliers = round(fraction * candidates.size)
    chosen = rng.choice(candidates, size=n_outliers, replace=False)
    size = rng.uniform(low, high, n_outliers)
    angle = rng.uniform(0.0, 2.0 * np.pi, n_outliers)
    step = size[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    return np.asarray(chosen, dtype=np.int64), step


def confidences(rng: np.random.Generator, outlier: BoolArray) -> FloatArray:
    """Return detector confidences of the shape of ``outlier``.

    U(:data:`OUTLIER_CONFIDENCE`) where ``outlier`` is True, U(:data:`INLIER_CONFIDENCE`)
    elsewhere (both arrays are drawn in full, outliers' first, so that the draws do not
    depend on which detections are outliers).
    """
    return np.where(
        outlier,
        rng.uniform(*OUTLIER_CONFIDENCE, size=outlier.shape),
        rng.uniform(*INLIER_CONFIDENCE, size=outlier.shape),
    )
