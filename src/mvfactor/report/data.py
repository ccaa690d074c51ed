"""The data the report's page draws, from an output folder (:class:`ResultFolder`).

:func:`report_data` turns a result into the JSON-ready dictionary that
``report_assets/report.js`` draws: the 3-D points (rounded: 0.1 mm for metric results, 1e-5
of the body's extent otherwise), the reprojections and the detections (0.1 px), the cameras
as line drawings, the skeleton's bones, the paper's e_p(t) (:func:`recovery_error`), the
singular values of W, the observation counts, the people's colours and the sync signals.
Recordings longer than ``max_frames`` frames are kept at every k-th frame.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.cameras import AffineCamera
from mvfactor.io.atomic import to_jsonable
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.io.result_folder import ResultFolder
from mvfactor.skeletons import skeleton_of_people
from mvfactor.vocabulary import is_metric as metric_units

FloatArray = NDArray[np.float64]

#: Recordings longer than this are shown at every k-th frame.
MAX_FRAMES = 2000
#: The colours of the people of a result of several people, person 1's first.
PERSON_COLOURS = (
    "#d0342c",
    "#2e8b57",
    "#8a2be2",
    "#ff8c00",
    "#008b8b",
    "#c71585",
    "#556b2f",
    "#4169e1",
)


def _rounded(values: FloatArray, decimals: int) -> list[Any]:
    """Flat list of ``values`` rounded to ``decimals``, NaN as None (JSON null)."""
    flat = np.round(np.asarray(values, dtype=np.float64).ravel(), decimals)
    out: list[Any] = to_jsonable(flat)
    return out


def is_metric(result: ResultFolder) -> bool:
    """Return whether the result is in metres (levelled and scaled, or a calibration's)."""
    units = str(result.summary.get("units", ""))
    return metric_units(units, str(result.summary.get("camera_model")))


def _range(points: FloatArray) -> list[list[float]]:
    """Per axis [low, high] of finite points, padded by 5 % (never empty)."""
    finite = points[np.isfinite(points).all(axis=1)]
    if finite.size == 0:
        return [[-1.0, 1.0]] * 3
    low, high = finite.min(axis=0), finite.max(axis=0)
    pad = 0.05 * max(float(np.max(high - low)), 1e-9)
    return [[float(a - pad), float(b + pad)] for a, b in zip(low, high, strict=True)]


def _camera_geometry(
    cameras: tuple[AffineCamera, ...] | tuple[CalibratedCamera, ...],
    points: FloatArray,
    unit: str,
) -> list[dict[str, Any]]:
    """Line drawings of the cameras in the world: pinhole frustums, affine directions."""
    finite = points[np.isfinite(points).all(axis=1)]
    centre = finite.mean(axis=0) if finite.size else np.zeros(3)
    radius = float(np.max(np.linalg.norm(finite - centre, axis=1))) if finite.size else 1.0
    radius = radius or 1.0
    pinhole = [c for c in cameras if isinstance(c, CalibratedCamera)]
    distance = (
        float(np.mean([np.linalg.norm(c.centre - centre) for c in pinhole])) if pinhole else 0.0
    )
    drawings = []
    for camera in cameras:
        if isinstance(camera, CalibratedCamera):
            apex = camera.centre
            width, height = camera.size
            corners_px = np.array([[0, 0, 1], [width, 0, 1], [width, height, 1], [0, height, 1]])
            rays = np.linalg.solve(camera.matrix, corners_px.T.astype(np.float64)).T
            corners = apex + 0.15 * distance * rays @ camera.rotation_matrix
            label = apex
            focal = 0.5 * (camera.matrix[0, 0] + camera.matrix[1, 1])
            note = (
                f"{camera.name}: centre ({', '.join(f'{v:.3g}' for v in apex)}) {unit}, "
                f"focal length {focal:.0f} px"
            )
        else:
            axes = camera.rotation
            apex = centre - 2.2 * radius * axes[2]
            half = 0.3 * radius
            corners = np.array(
                [apex + half * (sx * axes[0] + sy * axes[1]) for sx, sy in _SQUARE],
                dtype=np.float64,
            )
            label = apex
            note = (
                f"{camera.name}: an affine camera has a viewing direction but no position; "
                "drawn at an arbitrary distance"
            )
        lines: list[list[float | None]] = [[], [], []]
        segments = [(apex, corner) for corner in corners]
        segments += [(corners[k], corners[(k + 1) % 4]) for k in range(4)]
        if isinstance(camera, AffineCamera):
            segments.append((apex, apex + 1.2 * radius * camera.rotation[2]))
        for a, b in segments:
            for axis in range(3):
                lines[axis].extend([float(a[axis]), float(b[axis]), None])
        drawings.append(
            {"name": camera.name, "lines": lines, "label": label.tolist(), "note": note}
        )
    return drawings


_SQUARE = ((-1, -1), (1, -1), (1, 1), (-1, 1))


def _up_and_eye(result: ResultFolder) -> tuple[dict[str, float], dict[str, float]]:
    """Return the 3-D view's up direction (the world's) and a first view from camera 1."""
    world = result.summary.get("world") or {}
    axis = world.get("up_axis") if world.get("up", "none") != "none" else None
    up = np.array([0.0, 1.0, 0.0]) if axis == "y" else np.array([0.0, 0.0, 1.0])
    if axis is None:  # camera 1's axes: image y points down
        up = np.array([0.0, -1.0, 0.0])
    first = result.cameras[0]
    looking = first.rotation[2] if isinstance(first, AffineCamera) else first.rotation_matrix[2]
    eye = -looking + 0.35 * up
    eye = 1.3 * eye / np.linalg.norm(eye)
    return dict(zip("xyz", up.tolist(), strict=True)), dict(zip("xyz", eye.tolist(), strict=True))


def recovery_error(result: ResultFolder, reprojected: FloatArray) -> tuple[FloatArray | None, str]:
    """Return the paper's e_p(t) in camera 1 (Eq. 6-7) for affine cameras, or None and why."""
    from mvfactor.metrics import relative_recovery_error

    if not result.is_affine:
        return None, (
            "e_p(t) (Eq. 6-7) measures affine reconstructions; for pinhole cameras the "
            "reprojection errors above are the measure"
        )
    if result.tracks is None:
        return None, "e_p(t) needs the input detections, which could not be re-read"
    xy = result.tracks.xy
    columns = np.all(np.isfinite(xy[..., 0]), axis=0) & np.isfinite(reprojected[0, ..., 0])
    if not columns.any():
        return None, "no point is seen by every camera and reconstructed: e_p(t) is undefined"
    # Eq. 2: centred by the centroid of the points seen by every view; the recovered points
    # by the centroid of their own reprojections over the same points (an affine camera
    # maps the 3-D centroid to the centroid of the images).
    measured = xy[0] - xy[0][columns].mean(axis=0)
    recovered = reprojected[0] - reprojected[0][columns].mean(axis=0)
    measured[~columns] = np.nan
    t, p = (int(i) for i in np.argwhere(columns)[0])
    return relative_recovery_error(measured, recovered, reference=(t, p)), ""


def result_skeleton(result: ResultFolder) -> tuple[str | None, tuple[tuple[int, int], ...]]:
    """Return the keypoint set and the bones of the result's points (each person's)."""
    keypoints = (result.summary.get("input") or {}).get("keypoints")
    return skeleton_of_people(result.points, result.people, keypoints)


def _person_of(result: ResultFolder) -> list[int]:
    """Return, for each point of a result of several people, the index of its person.

    The index into ``result.people`` (0, 1, ...), for the page's colours; not
    :func:`mvfactor.reconstruct.people_of_points`, which gives the person's number (1, 2,
    ...) and None when the labels name one person only.
    """
    from mvfactor.people.layout import split_person_point

    people = list(result.people or ())
    return [people.index(split_person_point(label)[0]) for label in result.points]


def person_colour(k: int) -> str:
    """Return the colour of the ``k``-th person (from 0), :data:`PERSON_COLOURS` in turn."""
    return PERSON_COLOURS[k % len(PERSON_COLOURS)]


def report_data(result: ResultFolder, max_frames: int = MAX_FRAMES) -> dict[str, Any]:
    """Return the JSON-ready data the page draws (see ``report_assets/report.js``).

    Parameters
    ----------
    result : ResultFolder
    max_frames : int
        Longer recordings are shown at every k-th frame, k = ceil(n_frames / max_frames).

    """
    summary = result.summary
    n_frames = len(result.frames)
    stride = max(1, math.ceil(n_frames / max_frames))
    keep = np.arange(0, n_frames, stride)
    xyz = result.points3d[keep]
    metric = is_metric(result)
    extent = np.nanmax(np.abs(xyz)) if np.isfinite(xyz).any() else 1.0
    decimals = 4 if metric else max(0, math.ceil(-math.log10(max(float(extent), 1e-12) * 1e-5)))
    reprojected = result.reproject()
    observed = result.tracks.xy if result.tracks is not None else None
    unit = "m" if metric else "units"
    _, bones = result_skeleton(result)
    cameras3d = _camera_geometry(result.cameras, result.points3d.reshape(-1, 3), unit)
    camera_points = np.array(
        [
            [x, y, z]
            for c in cameras3d
            for x, y, z in zip(*c["lines"], strict=True)
            if x is not None and y is not None and z is not None
        ]
    ).reshape(-1, 3)
    body = result.points3d.reshape(-1, 3)
    up, eye = _up_and_eye(result)
    data: dict[str, Any] = {
        "views": list(result.views),
        "points": list(result.points),
        "frames": result.frames[keep].tolist(),
        "fps": result.fps,
        "stride": stride,
        "bones": [list(b) for b in bones],
        "xyz": _rounded(xyz, decimals),
        "up": up,
        "eye": eye,
        "ranges": {"body": _range(body), "all": _range(np.vstack([body, camera_points]))},
        "cameras3d": cameras3d,
        "rep": [_rounded(reprojected[v, keep], 1) for v in range(len(result.views))],
        "obs": None,
        "image": [],
    }
    for v, camera in enumerate(result.cameras):
        if isinstance(camera, CalibratedCamera):
            width, height = camera.size
            data["image"].append([0.0, float(width), 0.0, float(height)])
        else:
            both = [reprojected[v]] + ([observed[v]] if observed is not None else [])
            pixels = np.concatenate([b.reshape(-1, 2) for b in both])
            pixels = pixels[np.isfinite(pixels).all(axis=1)]
            if not pixels.size:
                pixels = np.array([[0.0, 0.0], [1.0, 1.0]])
            low, high = pixels.min(axis=0), pixels.max(axis=0)
            pad = 0.05 * float(np.max(high - low) or 1.0)
            data["image"].append([low[0] - pad, high[0] + pad, low[1] - pad, high[1] + pad])
    data["image"] = to_jsonable(np.round(np.asarray(data["image"]), 1))
    if observed is not None:
        data["obs"] = [_rounded(observed[v, keep], 1) for v in range(len(result.views))]
        error = np.linalg.norm(observed - reprojected, axis=-1)
        finite = error[np.isfinite(error)]
        data["heat_max"] = float(np.ceil(np.percentile(finite, 99))) if finite.size else 1.0
        with np.errstate(invalid="ignore"):
            per_point = np.sqrt(np.nanmean(error**2, axis=(0, 1)))
        data["worst_point"] = int(np.nanargmax(per_point)) if np.isfinite(per_point).any() else 0
    ep, _ = recovery_error(result, reprojected)
    data["ep"] = _rounded(ep[keep], 4) if ep is not None else None
    data["ep_view"] = result.views[0]
    singular = summary.get("singular_values") or summary.get("singular_values_median_over_frames")
    data["sv"] = [float(s) for s in singular[:30]] if singular else None
    data["sv_label"] = (
        "singular value of W" if summary.get("singular_values") else "median over frames"
    )
    data["counts"] = _observation_counts(summary)
    if result.people is not None:
        data["people"] = [f"person {p}" for p in result.people]
        data["person_of"] = _person_of(result)
        data["person_colours"] = [person_colour(k) for k in range(len(result.people))]
    data["sync"] = _sync_signals(summary.get("sync"))
    return data


def _sync_signals(sync: Any) -> dict[str, Any] | None:
    """Return the motion signals before and after --sync auto for the report, or None."""
    if not isinstance(sync, dict) or "signals_before" not in sync:
        return None
    return {
        "views": list(sync.get("offsets_frames", {})),
        "offsets": list(sync.get("offsets_frames", {}).values()),
        "before": sync["signals_before"],
        "after": sync.get("signals_after"),
    }


def _observation_counts(summary: dict[str, Any]) -> dict[str, int] | None:
    counts = summary.get("counts") or {}
    robust = summary.get("robust")
    if robust:
        return {
            "used": int(robust.get("observations_used", 0)),
            "down-weighted": int(robust.get("observations_down_weighted", 0)),
            "rejected": int(robust.get("observations_rejected", 0)),
            "alone (one view)": int(robust.get("observations_alone", 0)),
        }
    if "observations" in counts:
        used = int(counts.get("observations_used", 0))
        return {"used": used, "not used": max(0, int(counts["observations"]) - used)}
    return None
