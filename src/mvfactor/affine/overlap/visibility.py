"""Which cameras see which (frame, point) columns: camera sets, blocks and groups.

Each column of the measurement matrix W (a point in a frame) is seen by a set of cameras,
held here as a bit mask (bit f for camera f). A *block* is a set of cameras together with
the columns every one of them sees: a complete sub-matrix of W, of rank 3 under an affine
camera, that the paper's factorization can factor on its own. A *group* is a set of
cameras tied by seeing common columns, directly or through one another; cameras of
different groups share nothing, and no data can place one group relative to another.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError

__all__ = [
    "MIN_BLOCK_CAMERAS",
    "Block",
    "camera_groups",
    "camera_sets",
    "candidate_blocks",
    "require_connected",
]

BoolArray = NDArray[np.bool_]

#: A block needs this many cameras: the metric upgrade of weak-perspective cameras has
#: 2 constraints per camera and one for the scale against 6 unknowns (Eq. 3's L).
MIN_BLOCK_CAMERAS = 3
#: Enumerating every subset of cameras is cheap up to this many; beyond, the candidate
#: blocks are the camera sets seen and their intersections.
_MAX_EXHAUSTIVE_VIEWS = 12


@dataclass(frozen=True)
class Block:
    """A set of cameras and the number of columns every one of them sees."""

    cameras: tuple[int, ...]
    n_columns: int


def camera_sets(observed: BoolArray) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Return the distinct camera sets seeing a column, as bit masks, and their counts.

    Parameters
    ----------
    observed : (n_views, ...) bool array
        Where each camera sees each column (any trailing shape: frames, points).

    Returns
    -------
    masks, counts : (k,) int64 arrays
        Bit f of a mask is camera f; columns seen by no camera are left out.
    """
    flat = observed.reshape(observed.shape[0], -1)
    weights = np.left_shift(np.int64(1), np.arange(flat.shape[0], dtype=np.int64))
    masks = weights @ flat.astype(np.int64)
    masks, counts = np.unique(masks[masks > 0], return_counts=True)
    return masks.astype(np.int64), counts.astype(np.int64)


def _cameras_of(mask: int, n_views: int) -> tuple[int, ...]:
    return tuple(f for f in range(n_views) if mask >> f & 1)


def camera_groups(observed: BoolArray, min_shared: int = 1) -> list[tuple[int, ...]]:
    """Return the groups of cameras tied by common columns, largest first.

    Two cameras are tied when at least ``min_shared`` columns are seen by both; a group
    is a connected set of ties. A camera that sees nothing forms a group of its own.
    """
    n_views = observed.shape[0]
    flat = observed.reshape(n_views, -1).astype(np.int64)
    shared = flat @ flat.T
    parent = list(range(n_views))

    def root(f: int) -> int:
        while parent[f] != f:
            parent[f] = parent[parent[f]]
            f = parent[f]
        return f

    for f in range(n_views):
        for g in range(f + 1, n_views):
            if shared[f, g] >= min_shared:
                parent[root(f)] = root(g)
    members: dict[int, list[int]] = {}
    for f in range(n_views):
        members.setdefault(root(f), []).append(f)
    return sorted((tuple(m) for m in members.values()), key=lambda m: (-len(m), m))


def require_connected(observed: BoolArray, views: Sequence[str]) -> None:
    """Raise InputError naming the groups when some cameras share no column with the others.

    Two groups that see no common point in any frame cannot be placed relative to each
    other by any data (each has its own rotation, translation, scale and mirror): they are
    two separate reconstructions, to be run on their own.
    """
    groups = [g for g in camera_groups(observed) if observed[list(g)].any()]
    if len(groups) > 1:
        named = "; ".join("{" + ", ".join(views[f] for f in g) + "}" for g in groups)
        raise InputError(
            f"The cameras form {len(groups)} groups that see no point in common: {named}. "
            "Nothing ties one group's 3-D to another's; expected every camera to share "
            "points with the others, directly or through other cameras (reconstruct each "
            "group on its own)."
        )


def _containing_counts(
    candidates: list[int], masks: NDArray[np.int64], counts: NDArray[np.int64]
) -> NDArray[np.int64]:
    """For each candidate camera set, the number of columns seen by (at least) all of it."""
    cand = np.asarray(candidates, dtype=np.int64)
    inside = (masks[None, :] & cand[:, None]) == cand[:, None]
    return inside.astype(np.int64) @ counts


def candidate_blocks(
    observed: BoolArray, min_columns: int, min_cameras: int = MIN_BLOCK_CAMERAS
) -> list[Block]:
    """Return the blocks of at least ``min_cameras`` cameras seeing ``min_columns`` columns.

    Sorted by the number of cameras, then of columns, most first: the subsets of a block
    are blocks too (a camera whose detections disagree with the others' can be left out).
    """
    n_views = observed.shape[0]
    masks, counts = camera_sets(observed)
    if n_views <= _MAX_EXHAUSTIVE_VIEWS:
        candidates = [m for m in range(1, 1 << n_views) if bin(m).count("1") >= min_cameras]
    else:  # the sets seen and their pairwise intersections
        seen = {int(m) for m in masks}
        candidates = sorted(
            {a & b for a in seen for b in seen} | seen,
        )
        candidates = [m for m in candidates if bin(m).count("1") >= min_cameras]
    if not candidates:
        return []
    n_columns = _containing_counts(candidates, masks, counts)
    blocks = [
        Block(_cameras_of(m, n_views), int(n))
        for m, n in zip(candidates, n_columns, strict=True)
        if n >= min_columns
    ]
    return sorted(blocks, key=lambda b: (-len(b.cameras), -b.n_columns, b.cameras))
