"""Reading and writing mvfactor's inputs and outputs.

- 2-D tracks: :func:`read_tracks` picks the format by suffix and layout
  (:data:`TRACK_FORMATS`: the generic CSV and NPZ, OpenPose, DeepLabCut, SLEAP, movement,
  Label3D, DeepFly3D); :func:`write_tracks` writes the generic CSV or NPZ.
- Several people: :func:`read_detections` reads every person of every camera
  (:data:`DETECTION_FORMATS`) as :class:`mvfactor.people.Detections`, joined by
  :func:`stack_view_detections`; 3-D points of several people (labels ``"N:keypoint"``) are
  written with a ``person`` column (CSV) or a person axis (NPZ, NetCDF), see
  :func:`by_person`.
- 3-D points: :func:`read_points3d` / :func:`write_points3d` (:data:`POINTS3D_FORMATS`: the
  3-D CSV, TRC, C3D, NPZ), as :class:`Points3D`.
- Writing files safely: :func:`atomic_write` and the helpers :func:`write_text_atomic`,
  :func:`write_json_atomic` (with :func:`to_jsonable`) and :func:`save_npz_atomic`. Every
  writer replaces its file atomically and gives the same bytes for the same input.

Every problem with a file raises :class:`mvfactor.errors.InputError`, whose message names the
file (and the line, for text files) and what was expected.
"""

from mvfactor.io.atomic import (
    atomic_write,
    save_npz_atomic,
    to_jsonable,
    write_json_atomic,
    write_text_atomic,
)
from mvfactor.io.generic_csv import read_csv, write_csv
from mvfactor.io.load import (
    DETECTION_FORMATS,
    POINTS3D_FORMATS,
    TRACK_FORMATS,
    read_detections,
    read_points3d,
    read_tracks,
    write_points3d,
    write_tracks,
)
from mvfactor.io.multiview import (
    ViewDetections,
    ViewTracks,
    stack_view_detections,
    stack_views,
)
from mvfactor.io.npz import read_npz, write_npz
from mvfactor.io.points3d import (
    PeoplePoints3D,
    Points3D,
    by_person,
    read_points3d_csv,
    read_points3d_npz,
    write_points3d_csv,
    write_points3d_npz,
)

__all__ = [
    "DETECTION_FORMATS",
    "POINTS3D_FORMATS",
    "TRACK_FORMATS",
    "PeoplePoints3D",
    "Points3D",
    "ViewDetections",
    "ViewTracks",
    "atomic_write",
    "by_person",
    "read_csv",
    "read_detections",
    "read_npz",
    "read_points3d",
    "read_points3d_csv",
    "read_points3d_npz",
    "read_tracks",
    "save_npz_atomic",
    "stack_view_detections",
    "stack_views",
    "to_jsonable",
    "write_csv",
    "write_json_atomic",
    "write_npz",
    "write_points3d",
    "write_points3d_csv",
    "write_points3d_npz",
    "write_text_atomic",
    "write_tracks",
]
