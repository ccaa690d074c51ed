"""Writing a reconstruction to a folder: points3d.csv, cameras.json, summary.json, exports.

A reconstruction of several people (``result.people`` set; points labelled ``"N:keypoint"``,
person-major, see :mod:`mvfactor.people.layout`) is written per person: ``points3d.csv``
gains a leading ``person`` column (``person,frame,point,x,y,z``, ``point`` the keypoint),
TRC and C3D exports are one file per person (``points3d_person1.trc``, ... with the
keypoints as markers), and the NPZ and NetCDF exports have a person axis (movement's
``individual``: ``person1``, ``person2``, ...).

Every file is in the same world frame: the reconstruction's own, or the levelled, floored
and scaled one of :func:`mvfactor.world.to_world` when it was applied (``summary.json``
says which, under ``world``). Pinhole cameras (the perspective model or a given
calibration) are also written as ``calibration.toml`` in the anipose / Pose2Sim layout.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mvfactor.errors import InputError
from mvfactor.io.atomic import to_jsonable, write_json_atomic
from mvfactor.io.calibration import LENGTH_UNITS, CalibratedCamera, write_calibration
from mvfactor.io.load import write_points3d
from mvfactor.io.points3d import Points3D, by_person, write_points3d_csv, write_points3d_npz
from mvfactor.result import Reconstruction
from mvfactor.vocabulary import ARBITRARY_UNIT, is_metric, length_unit

__all__ = ["CALIBRATION_FILE", "EXPORT_FORMATS", "RESULT_FILES", "write_reconstruction"]

#: The extra formats points3d can be exported to (``--output-format``).
EXPORT_FORMATS = ("trc", "c3d", "npz", "nc")

#: The files :func:`write_reconstruction` writes into its folder.
RESULT_FILES = ("points3d.csv", "cameras.json", "summary.json")
#: Written too when the cameras are pinhole cameras.
CALIBRATION_FILE = "calibration.toml"


def cameras_document(result: Reconstruction) -> dict[str, Any]:
    """Return what ``cameras.json`` holds: every camera's model and parameters."""
    pinhole = all(isinstance(camera, CalibratedCamera) for camera in result.cameras)
    projection = (
        "OpenCV: x_cam = R X + t (R from the Rodrigues vector `rotation`), then K and the "
        "distortion (k1, k2, p1, p2); pixels x right, y down; X in the world frame of "
        "points3d.csv"
        if pinhole
        else "x = projection @ X + offset (pixels, x right, y down; X in the world frame of "
        "points3d.csv)"
    )
    return {
        "camera_model": result.camera_model,
        "projection_model": projection,
        "units": result.units,
        "ambiguities": list(result.ambiguities),
        "cameras": [camera.to_dict() for camera in result.cameras],
    }


#: How to get metric points, for the messages that need them.
METRIC_HINT = (
    "the scale is arbitrary: give --known-length A B METRES or --subject-height METRES "
    "(known_length= or subject_height= of mvfactor.to_world)"
)


def write_reconstruction(
    folder: str | Path,
    result: Reconstruction,
    extra_summary: dict[str, Any] | None = None,
    *,
    exports: Sequence[str] = (),
    units: str = "m",
) -> list[Path]:
    """Write a reconstruction into ``folder`` (created if needed).

    Parameters
    ----------
    folder : path
        The output folder.
    result : Reconstruction
    extra_summary : dict, optional
        Added to ``summary.json`` (e.g. the input file and options).
    exports : sequence of str
        Also write ``points3d.<format>`` for these of :data:`EXPORT_FORMATS`. TRC and
        C3D need the frame rate and metric points (a known length, the subject's height,
        the proportions of a known keypoint set, or a calibration: see
        :func:`mvfactor.to_world`).
    units : {"m", "mm"}
        The unit the TRC / C3D / NetCDF exports are labelled with, and their coordinates
        converted to when the reconstruction is metric (see ``result.units``); nominal
        otherwise.

    Returns
    -------
    list of Path
        The files written: ``points3d.csv`` (columns frame, point, x, y, z with the
        input's labels; points not reconstructed are left out; for several people
        person, frame, point, x, y, z, see the module description), ``cameras.json``
        and ``summary.json``, and the exports (``points3d.<format>``, or for TRC and C3D
        of several people ``points3d_person<N>.<format>``). Each is written to a temporary
        name and renamed into place.

    """
    unknown = [name for name in exports if name not in EXPORT_FORMATS]
    if unknown:
        raise InputError(
            f"Expected export formats among {', '.join(EXPORT_FORMATS)}, got {unknown}."
        )
    if result.fps is None and any(name in ("trc", "c3d") for name in exports):
        raise InputError("TRC and C3D exports need the frame rate: give --fps.")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    summary = result.summary()
    if extra_summary:
        summary.update(extra_summary)
    metric = is_metric(result.units, result.camera_model)
    if not metric and any(name in ("trc", "c3d") for name in exports):
        # OpenSim and C3D readers take the numbers as real lengths
        raise InputError(f"TRC and C3D exports need metric points; {METRIC_HINT}")
    factor = 1.0
    if metric:  # from the result's unit to the one asked for
        have = length_unit(result.units)
        if have in LENGTH_UNITS and units in LENGTH_UNITS:
            factor = LENGTH_UNITS[have] / LENGTH_UNITS[units]
    exported = Points3D(
        xyz=result.points3d * factor,
        frames=result.frames,
        points=result.points,
        fps=result.fps,
        units=units,
    )
    if exports:
        summary["exports"] = {
            "formats": list(exports),
            "units_label": units,
            "metric": metric,
            "note": "the exports hold the points of points3d.csv"
            + (f" converted to {units} (x {factor:g})" if factor != 1.0 else "")
            + ("" if metric else "; the scale is arbitrary, so the unit label is nominal"),
        }
    paths = [folder / name for name in RESULT_FILES]
    people = result.people is not None
    sigma = None if result.point_uncertainty is None else result.point_uncertainty.sigma
    write_points3d_csv(
        paths[0], result.points3d, result.frames, result.points, people=people, sigma=sigma
    )
    for name in exports:
        path = folder / f"points3d.{name}"
        if name == "nc":
            from mvfactor.io.movement import write_movement_points3d

            write_movement_points3d(
                path, exported, people=people, sigma=None if sigma is None else sigma * factor
            )
        elif name == "npz":
            write_points3d_npz(
                path, result.points3d, result.frames, result.points, fps=result.fps, people=people
            )
        elif people:
            paths.extend(_write_per_person(folder, exported, name))
            continue
        else:
            write_points3d(path, exported, format=name)
        paths.append(path)
    if all(isinstance(camera, CalibratedCamera) for camera in result.cameras):
        calibration_path = folder / CALIBRATION_FILE
        quality = (result.calibration or {}).get("quality") or {}
        loose = [
            f"{camera['name']}: {', '.join(camera['not_determined'])}"
            for camera in quality.get("cameras", [])
            if camera.get("not_determined")
        ]
        write_calibration(
            calibration_path,
            result.cameras,  # type: ignore[arg-type]
            {
                "adjusted": result.camera_model == "perspective",
                "error": _mean_rms(result),
                # the translations' unit, when known (evaluate reads it)
                **_units_metadata(result.units),
            },
            not_determined=loose,
        )
        paths.append(calibration_path)
    write_json_atomic(paths[1], to_jsonable(cameras_document(result)))
    write_json_atomic(paths[2], to_jsonable(summary))
    return paths


def _write_per_person(folder: Path, points: Points3D, name: str) -> list[Path]:
    """Write one ``points3d_person<N>.<name>`` per person, its keypoints as the markers."""
    split = by_person(points.xyz, points.points)
    paths = []
    for k, person in enumerate(split.people):
        path = folder / f"points3d_person{person}.{name}"
        one = Points3D(split.xyz[:, k], points.frames, split.keypoints, points.fps, points.units)
        write_points3d(path, one, format=name)
        paths.append(path)
    return paths


def _mean_rms(result: Reconstruction) -> float:
    """Return the mean over cameras of the reprojection RMS, pixels (Pose2Sim's ``error``)."""
    import numpy as np

    values = np.asarray(result.reprojection_rms, dtype=np.float64)
    values = values[np.isfinite(values)]
    return float(values.mean()) if values.size else 0.0


def _units_metadata(units: str) -> dict[str, str]:
    """Return calibration.toml's ``{"units": ...}`` entry.

    m, cm or mm when the world's unit is known, "arbitrary" when the world has none (no
    known length); nothing for a given calibration's unit, which its file may not state.
    """
    unit = length_unit(units)
    if unit in LENGTH_UNITS:
        return {"units": unit}
    return {"units": ARBITRARY_UNIT} if units.startswith(ARBITRARY_UNIT) else {}
