"""Known intrinsics: calibrate the cameras' poses only, with K and distortion from a file.

When each camera's intrinsic matrix K and lens distortion are known (an anipose or
Pose2Sim calibration file, a lab's checkerboard calibration), only the extrinsics
(rotations, translations) and the 3-D points are left to estimate. The detections are
first undistorted with the file's model (the inverse of OpenCV's projection, as
``cv2.undistortPoints``) and re-projected through an ideal pinhole camera with the same
focal length (the mean of f_x and f_y) and principal point, without distortion or skew:
the bundle adjustment then sees exactly the rays the file's cameras see, and holds these
ideal intrinsics fixed (:attr:`~mvfactor.calibration.pinhole.Intrinsics.fixed`). The
cameras returned carry the file's K and distortion with the estimated poses.

What the file's poses say is ignored: the world frame and scale stay those of the
self-calibration (the cameras' relative poses are what the detections determine).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera, as_cameras

__all__ = ["ideal_pixels", "match_cameras", "with_poses_of"]

FloatArray = NDArray[np.float64]


def match_cameras(
    cameras: Sequence[CalibratedCamera], views: Sequence[str]
) -> tuple[tuple[CalibratedCamera, ...], str]:
    """Return one camera per view, matched by name when every view has one, else by order.

    Parameters
    ----------
    cameras : sequence of CalibratedCamera
        E.g. :func:`mvfactor.read_calibration` of a calibration file.
    views : sequence of str
        The views' names, in the tracks' order.

    Returns
    -------
    cameras : tuple of CalibratedCamera
        In the views' order.
    matched_by : {"name", "order"}
        How: by name when every view's name is a camera's, else by order (the names of
        an OpenPose folder, ``cam01_json``, rarely equal a calibration's ``cam_01``).

    Raises
    ------
    InputError
        When matching by order and the numbers differ.

    """
    cameras = as_cameras(cameras, "intrinsics")
    by_name = {camera.name: camera for camera in cameras}
    if all(view in by_name for view in views):
        return tuple(by_name[view] for view in views), "name"
    if len(cameras) != len(views):
        raise InputError(
            f"Expected one camera of known intrinsics per view ({len(views)}: "
            f"{', '.join(views)}), got {len(cameras)} ({', '.join(by_name)}); the names "
            "differ too, so they cannot be matched."
        )
    return cameras, "order"


def ideal_pixels(
    cameras: Sequence[CalibratedCamera], xy: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Undistort detections and re-project them through ideal pinhole cameras.

    Parameters
    ----------
    cameras : sequence of CalibratedCamera
        One per view (pinhole or fisheye; K may have skew and unequal f_x, f_y).
    xy : (F, n_frames, n_points, 2) array
        Detections, pixels, NaN where not seen.

    Returns
    -------
    ideal : (F, n_frames, n_points, 2) array
        ``f (x, y) + c`` with ``(x, y)`` the undistorted normalised coordinates; NaN where
        the detection is NaN or the distortion cannot be inverted there.
    focal : (F,) array
        The ideal cameras' focal lengths, ``(f_x + f_y) / 2`` of each K, pixels.
    principal : (F, 2) array
        Their principal points, K's.

    """
    from mvfactor.triangulation import undistort_pixels

    focal = np.array([0.5 * (c.matrix[0, 0] + c.matrix[1, 1]) for c in cameras])
    principal = np.array([c.matrix[:2, 2] for c in cameras], dtype=np.float64)
    ideal = np.empty_like(xy, dtype=np.float64)
    for f, camera in enumerate(cameras):
        normalised = undistort_pixels(camera, xy[f])
        ideal[f] = focal[f] * normalised + principal[f]
    return ideal, focal, principal


def with_poses_of(
    known: Sequence[CalibratedCamera], posed: Sequence[CalibratedCamera]
) -> tuple[CalibratedCamera, ...]:
    """Return the known cameras (name, size, K, distortion) with the poses of ``posed``."""
    return tuple(
        replace(k, name=p.name, rotation=p.rotation, translation=p.translation)
        for k, p in zip(known, posed, strict=True)
    )
