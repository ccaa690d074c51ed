"""Memory limits: refuse work that cannot fit, and say what to do instead.

An in-memory reconstruction needs a multiple of its input's size (measured with
``tracemalloc``: about 0.2 times the tracks for complete tracks through the Gram route;
for tracks with gaps or confidence through the robust path, a bounded part -- its bundle
adjustment sees at most 20,000 columns, and the points are triangulated 20,000 columns
at a time -- plus the output, 2.9 times 6 x 20,000 x 25 tracks of 46 MiB;
``benchmarks/bench_missing.py`` measures it). Rather than let the operating
system kill the process halfway, :func:`require_memory` compares that estimate with the
memory available now and raises an :class:`~mvfactor.errors.InputError` that points to
the Dask backend (``--backend dask`` with tracks in zarr), which works block by block.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from mvfactor.errors import InputError
from mvfactor.vocabulary import AFFINE_MODELS

if TYPE_CHECKING:
    from mvfactor.tracks import Tracks

__all__ = [
    "PEAK_FACTOR_COMPLETE",
    "PEAK_FACTOR_OTHER",
    "PEAK_FACTOR_ROBUST",
    "ROBUST_FIXED_BYTES",
    "MAX_PIXEL",
    "available_memory",
    "require_memory",
    "require_pixels",
    "require_reconstruction_memory",
]

#: Peak memory of a reconstruction over the size of its tracks (see the module docstring):
#: the plain Algorithm S on complete tracks; the robust Algorithm S, beyond its bounded
#: part (ROBUST_FIXED_BYTES); the other paths (Algorithm R, pinhole cameras), not
#: re-measured since the robust path was bounded.
PEAK_FACTOR_COMPLETE = 1.0
PEAK_FACTOR_ROBUST = 3.0
ROBUST_FIXED_BYTES = 160 * 2**20
PEAK_FACTOR_OTHER = 12.0
#: Keep this much of the available memory for everything else.
HEADROOM = 0.8
DASK_HINT = (
    "use the Dask backend, which works block by block: `mvfactor reconstruct TRACKS.zarr "
    "--backend dask` (see docs/dask.md, 'Recordings larger than memory')"
)


def available_memory() -> int | None:
    """Return the bytes of memory available now (Linux ``MemAvailable``), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def require_memory(needed: float, what: str) -> None:
    """Raise InputError when ``needed`` bytes exceed the memory available (with headroom).

    Parameters
    ----------
    needed : float
        Estimated peak bytes of the work.
    what : str
        What needs them, for the message (e.g. "reconstructing 8 x 4,000,000 x 25 tracks").

    """
    available = available_memory()
    if available is None or needed <= HEADROOM * available:
        return
    raise InputError(
        f"{what} needs about {needed / 2**30:.1f} GiB of memory and {available / 2**30:.1f} "
        f"GiB are available; {DASK_HINT}."
    )


#: Coordinates beyond this many pixels are no image's (and would overflow when squared).
MAX_PIXEL = 1e9


def require_pixels(tracks: Tracks) -> None:
    """Refuse coordinates no image has (they would overflow the Gram matrix)."""
    xy = tracks.xy
    if xy.size == 0 or not tracks.is_complete and np.isnan(xy).all():
        return
    largest = max(abs(float(np.nanmax(xy))), abs(float(np.nanmin(xy))))
    if largest > MAX_PIXEL:
        raise InputError(
            f"Expected pixel coordinates within +-{MAX_PIXEL:.0e}, got {largest:.3g}: these "
            "are not image coordinates."
        )


def require_reconstruction_memory(
    tracks: Tracks, algorithm: str, camera: str, robust: bool | None, calibrated: bool
) -> bool:
    """Refuse, pointing to the Dask backend, work that would not fit in memory.

    Returns True for the plain Algorithm S (complete tracks, affine cameras).
    """
    plain = (
        tracks.is_complete
        and algorithm == "S"
        and camera in AFFINE_MODELS
        and not calibrated
        and robust is not True
        and (tracks.confidence is None or bool(np.nanmin(tracks.confidence, initial=1.0) >= 1))
    )
    affine_s = algorithm == "S" and camera in AFFINE_MODELS and not calibrated
    if plain:
        needed = PEAK_FACTOR_COMPLETE * tracks.xy.nbytes
    elif affine_s:  # the robust Algorithm S
        needed = ROBUST_FIXED_BYTES + PEAK_FACTOR_ROBUST * tracks.xy.nbytes
    else:
        needed = PEAK_FACTOR_OTHER * tracks.xy.nbytes
    n_views, n_frames, n_points, _ = tracks.xy.shape
    require_memory(
        needed,
        f"Reconstructing {n_views} views x {n_frames:,} frames x {n_points} points in memory",
    )
    return plain
