"""``mvfactor evaluate``: a reconstruction against reference cameras and/or 3-D points."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from mvfactor.cli.reading import read_inputs
from mvfactor.cli.simulate import SIMULATED_CAMERAS, SIMULATED_TRUTH
from mvfactor.tracks import Tracks


@click.command()
@click.argument("outdir", type=click.Path(file_okay=False, path_type=Path))
@click.option(
    "--reference-calibration",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="The reference cameras (anipose/Pose2Sim TOML, e.g. a wand calibration), in the "
    "order of the reconstruction's views. Needed unless --reference-points is given.",
)
@click.option(
    "--reference-points",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Reference 3-D points (TRC, C3D, 3-D CSV or NPZ, e.g. simulate's truth.csv), "
    "matched by point name and frame; default: the same detections triangulated with the "
    "reference cameras.",
)
@click.option(
    "--reference-units",
    type=click.Choice(["m", "cm", "mm"]),
    default=None,
    help="The length unit of the reference world. Default: the one the reference files "
    "state (a TOML's [metadata] units, a TRC's or C3D's units), else guessed from the "
    "reference cameras' spacing (said so), else unnamed.",
)
def evaluate(
    outdir: Path,
    reference_calibration: Path | None,
    reference_points: Path | None,
    reference_units: str | None,
) -> None:
    """Compare a reconstruction in OUTDIR with a reference calibration and/or 3-D points.

    Our cameras are moved into the reference's world by one similarity transform fitted
    to the camera centres and orientations; printed per camera: focal length, principal
    point, centre and orientation errors. Then the 3-D error of points3d.csv against the
    reference points, after that transform and after the points' own best similarity
    (only the latter without --reference-calibration: any reconstruction, e.g. of
    `mvfactor simulate`'s tracks against its truth.csv). Every length is in the reference
    world's unit. Writes OUTDIR/evaluation.json.
    """
    from mvfactor.io.atomic import to_jsonable, write_json_atomic
    from mvfactor.io.calibration import read_calibration
    from mvfactor.io.load import read_points3d

    if reference_calibration is None and reference_points is None:
        raise click.UsageError("Give --reference-calibration, --reference-points, or both.")
    reference = cameras = None
    if reference_calibration is not None:
        reference = read_calibration(reference_calibration)
        cameras = _compare_cameras(outdir, reference)
    points_path = outdir / "points3d.csv"
    if not points_path.is_file():
        raise click.UsageError(
            f"{points_path}: not found; evaluate needs the output folder of `mvfactor "
            "reconstruct`."
        )
    ours = read_points3d(points_path)
    theirs = read_points3d(reference_points) if reference_points is not None else None
    unit, unit_source = _reference_units(
        reference_units, reference_calibration, reference, reference_points, theirs
    )
    document: dict[str, Any] = {
        "reference_calibration": None
        if reference_calibration is None
        else str(reference_calibration),
        "units": unit,
        "units_source": unit_source,
    }
    if cameras is not None:
        click.echo(
            f"Cameras against {reference_calibration}, after one similarity of the world "
            "fitted to their centres and orientations:"
        )
        click.echo(cameras.format_table(unit))
        document["cameras"] = cameras.to_dict()
    click.echo(f"Units: {unit} ({unit_source}).")
    if theirs is None and _has_people(outdir):
        # which detection is whose is the association's and is not in the folder: there
        # are no "same detections" to triangulate with the reference
        click.echo(
            "3-D: not compared (a result of several people; give --reference-points, a "
            "points3d CSV with a person column, to compare it)."
        )
        document["reference_points"] = None
    else:
        if theirs is None:
            assert reference is not None and reference_calibration is not None
            theirs = _triangulated_reference(outdir, reference)
            source = f"the same detections triangulated with {reference_calibration}"
        else:
            source = str(reference_points)
        document["reference_points"] = source
        document.update(_compare_3d(ours, theirs, cameras, source, points_path, unit))
    write_json_atomic(outdir / "evaluation.json", to_jsonable(document))


def _compare_cameras(outdir: Path, reference: Any) -> Any:
    """Our calibration.toml against the reference cameras (evaluate)."""
    from mvfactor.evaluate import compare_calibrations
    from mvfactor.io.calibration import read_calibration
    from mvfactor.io.results import CALIBRATION_FILE

    calibration_path = outdir / CALIBRATION_FILE
    if not calibration_path.is_file():
        raise click.UsageError(
            f"{calibration_path}: not found; --reference-calibration compares the cameras "
            "of `mvfactor reconstruct --camera perspective` (or --calibration); for other "
            "results give --reference-points alone."
        )
    return compare_calibrations(read_calibration(calibration_path), reference)


def _reference_units(
    given: str | None,
    calibration_path: Path | None,
    reference: Any,
    points_path: Path | None,
    points: Any,
) -> tuple[str, str]:
    """Return the reference world's length unit, and how it is known (evaluate)."""
    from mvfactor.io.calibration import guess_calibration_units, read_calibration_units

    if given is not None:
        return given, "given, --reference-units"
    if calibration_path is not None:
        stated = read_calibration_units(calibration_path)
        if stated is not None:
            return stated, f"stated in {calibration_path}"
    if points is not None and points.units:
        return str(points.units), f"stated in {points_path}"
    if points_path is not None:  # `mvfactor simulate`'s truth.csv: its cameras say
        simulated = _simulated_units(points_path)
        if simulated is not None:
            return simulated
    if reference is not None and len(reference) > 1:
        unit, spacing = guess_calibration_units(reference)
        return unit, (
            f"{calibration_path} does not state its unit; guessed from its cameras' spacing, "
            f"a median {spacing:.3g} apart; give --reference-units if wrong"
        )
    return "ref-units", (
        f"{points_path} does not state its unit; give --reference-units to name it"
    )


def _simulated_units(points_path: Path) -> tuple[str, str] | None:
    """Return the unit of `mvfactor simulate`'s truth.csv, which truth_cameras.json states."""
    import json

    beside = points_path.with_name(SIMULATED_CAMERAS)
    if points_path.name != SIMULATED_TRUTH or not beside.is_file():
        return None
    try:
        stated = str(json.loads(beside.read_text(encoding="utf-8"))["units"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return ("m", f"stated in {beside}") if stated.startswith("metres") else None


def _triangulated_reference(outdir: Path, reference: Any) -> Any:
    """Return the result's detections triangulated with the reference cameras (evaluate)."""
    from mvfactor.io.points3d import Points3D
    from mvfactor.triangulation import triangulate

    tracks, min_confidence = _recorded_detections(outdir / "summary.json")
    return Points3D(
        triangulate(tracks, reference, min_confidence=min_confidence),
        tracks.frames,
        tracks.points,
        tracks.fps,
        None,
    )


def _compare_3d(
    ours: Any, theirs: Any, cameras: Any, source: str, points_path: Path, unit: str
) -> dict[str, Any]:
    """Print and return the 3-D comparisons (evaluate).

    After the cameras' transform (when there are reference cameras), and after the
    points' own similarity.
    """
    import numpy as np

    from mvfactor.evaluate import compare_points

    names = [name for name in ours.points if name in theirs.points]
    frames = np.intersect1d(ours.frames, theirs.frames)
    if not names or frames.size == 0:
        raise click.UsageError(f"{source}: no point name and frame in common with {points_path}.")

    def pick(points: Any) -> Any:
        order = np.argsort(points.frames)
        rows = order[np.searchsorted(points.frames[order], frames)]
        columns = [points.points.index(name) for name in names]
        return points.xyz[rows][:, columns]

    own = compare_points(pick(ours), pick(theirs), names=names)
    comparisons = [own]
    document: dict[str, Any] = {"points_after_own_similarity": own.to_dict()}
    if cameras is not None:
        with_cameras = compare_points(pick(ours), pick(theirs), transform=cameras, names=names)
        comparisons.insert(0, with_cameras)
        document = {"points_after_camera_transform": with_cameras.to_dict(), **document}
    click.echo(f"3-D against {source} ({len(names)} points, per point in evaluation.json):")
    for comparison in comparisons:
        overall = compare_points(pick(ours), pick(theirs), transform=comparison.transform)
        _, table = overall.format_table(unit).split("\n", 1)  # our own caption instead
        click.echo(f"Aligned by {_aligned_by(comparison)}:\n{table}")
    return document


def _recorded_detections(summary_path: Path) -> tuple[Tracks, float]:
    """Re-read the detections a result was computed from, as its summary.json records them.

    A ``reconstruct`` folder records one input (``input``); a ``calibrate`` folder one
    input per trial (``inputs``, read with ``input_options``), stacked along the frames
    as ``calibrate`` stacked them (frames numbered over all trials, as its points3d.csv).
    """
    import json

    from mvfactor.calibration.stacking import stack_trials

    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
        min_confidence = float(summary.get("min_confidence", 0.0))
        if "input" in summary:
            recorded = summary["input"]
            groups, options = [recorded["paths"]], recorded
        else:  # calibrate: one group of paths per trial
            groups, options = summary["inputs"], summary["input_options"]
        reading = [
            options[key]
            for key in ("format", "keypoints", "person", "individual", "frame_offsets", "fps")
        ]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise click.UsageError(
            f"{summary_path}: cannot tell which detections were used ({exc}); give "
            "--reference-points."
        ) from None
    reading[4] = tuple(reading[4])
    trials = [read_inputs(tuple(Path(p) for p in group), *reading) for group in groups]
    if len(trials) == 1:
        return trials[0], min_confidence
    return stack_trials(trials)[0], min_confidence


def _has_people(outdir: Path) -> bool:
    """Whether the result in ``outdir`` is of several people (``--people all``)."""
    import json

    try:
        summary = json.loads((outdir / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(summary, dict) and bool(summary.get("people"))


def _aligned_by(comparison: Any) -> str:
    return "the cameras' transform" if not comparison.fitted else "the points' own similarity"
