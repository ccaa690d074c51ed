"""Rigs where no point is seen by every camera: blocks of cameras, and a start assembled from them.

- :mod:`~mvfactor.affine.overlap.visibility` -- which cameras see which columns of W: camera
  sets, the blocks of cameras that share complete columns, the groups tied by common
  points (and the refusal of groups that share nothing).
- :mod:`~mvfactor.affine.overlap.start` -- metric affine cameras to start from: the paper's
  factorization of the complete columns when there are enough, else blocks factored on
  their own and tied by resection and by their shared cameras.
"""

from mvfactor.affine.overlap.start import (
    Bridge,
    Start,
    overlap_start,
    placement_notes,
    start_cameras,
)
from mvfactor.affine.overlap.visibility import (
    Block,
    camera_groups,
    candidate_blocks,
    require_connected,
)

__all__ = [
    "Block",
    "Bridge",
    "Start",
    "camera_groups",
    "candidate_blocks",
    "overlap_start",
    "placement_notes",
    "require_connected",
    "start_cameras",
]
