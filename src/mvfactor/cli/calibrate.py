"""``mvfactor calibrate``: the cameras once, from several trials of the same cameras."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import click

from mvfactor.cli.messages import echo_calibration_verdict, echo_intrinsics
from mvfactor.cli.options import (
    check_scale,
    image_size,
    input_options,
    intrinsics_option,
    min_confidence_option,
    need_report_library,
    overwrite_option,
    read_intrinsics,
    report_option,
    self_calibration_options,
    sync_option,
    world_options,
)
from mvfactor.cli.reading import about, read_synchronised, reading
from mvfactor.errors import MvfactorError
from mvfactor.io.atomic import check_output_folder, staged_folder


@click.command()
@click.argument("inputs", metavar="INPUT...", nargs=-1, type=click.Path(path_type=Path))
@click.option(
    "--trial",
    "trial_groups",
    multiple=True,
    metavar="PATHS",
    help="A trial given as one file or folder per camera, in camera order, the paths "
    f"joined by {os.pathsep!r} (e.g. back.h5{os.pathsep}mid.h5{os.pathsep}top.h5). "
    "Repeatable; after the INPUT trials.",
)
@click.option(
    "-o",
    "--out",
    "out",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Output folder: calibration.toml, summary.json, cameras.json, points3d.csv "
    "(created; an existing one is replaced only with --overwrite).",
)
@sync_option
# reconstruct's options of the same meaning (one definition of each, in options.py)
@overwrite_option
@report_option
@min_confidence_option
@input_options
@self_calibration_options
@intrinsics_option
@world_options
def calibrate(
    inputs: tuple[Path, ...],
    trial_groups: tuple[str, ...],
    out: Path,
    overwrite: bool,
    report: bool,
    min_confidence: float,
    input_format: str,
    keypoints: str | None,
    person: int | None,
    individual: str | None,
    frame_offsets: tuple[str, ...],
    fps: float | None,
    image_sizes: tuple[tuple[int, int], ...],
    distortion: str,
    shared_intrinsics: bool | str,
    refine_principal_point: bool,
    accept_poor_calibration: bool,
    refine_aspect: bool,
    refine_skew: bool,
    intrinsics: Path | None,
    up: str,
    up_axis: str,
    known_length: tuple[str, str, float] | None,
    subject_height: float | None,
    sync: str,
) -> None:
    """Calibrate the cameras once from several trials (recordings) of the same cameras.

    Each INPUT is one trial, a file or folder as `reconstruct` reads it (a Pose2Sim trial's
    pose/ folder, a generic CSV, an NPZ); a trial of one file per camera (DeepLabCut,
    SLEAP, anipose's pose-2d files) is given with --trial. Every trial must have the same
    views in the same order; their points are matched by name. The trials are stacked
    along the frames and self-calibrated together (perspective model): more motion
    than any one trial. Writes OUT/calibration.toml (anipose/Pose2Sim layout; then
    `mvfactor reconstruct TRIAL --calibration OUT/calibration.toml`), OUT/summary.json
    with each trial's reprojection errors per camera, OUT/cameras.json and
    OUT/points3d.csv (the stacked trials' points, frames numbered over all trials).
    """
    from mvfactor.calibration.trials import calibrate as run
    from mvfactor.io.results import write_reconstruction
    from mvfactor.world import to_world

    need_report_library(report)  # before the work
    check_output_folder(out, overwrite)
    groups = [(path,) for path in inputs] + [
        tuple(Path(p) for p in group.split(os.pathsep) if p) for group in trial_groups
    ]
    if not groups or any(not group for group in groups):
        raise click.UsageError("Give at least one trial: INPUT... or --trial PATHS.")
    check_scale(known_length, subject_height)
    known = read_intrinsics(intrinsics, "perspective", None)
    labels = [str(g[0]) if len(g) == 1 else os.pathsep.join(map(str, g)) for g in groups]
    read = (input_format, keypoints, person, individual, frame_offsets, fps)
    trials, synced = _read_trials(groups, labels, read, sync, image_sizes, min_confidence, known)
    size = image_size(image_sizes, trials[0].n_views)
    calibration = run(
        trials,
        names=labels,
        min_confidence=min_confidence,
        image_size=size,
        distortion=distortion,
        shared_intrinsics=shared_intrinsics,
        refine_principal_point=refine_principal_point,
        intrinsics=known,
        accept_poor_calibration=accept_poor_calibration,
        refine_aspect=refine_aspect,
        refine_skew=refine_skew,
    )
    world = to_world(
        calibration.reconstruction,
        up,
        up_axis,
        known_length=known_length,
        subject_height=subject_height,
    )
    calibration = dataclasses.replace(calibration, reconstruction=world)
    with staged_folder(out, overwrite) as staging:
        written = write_reconstruction(
            staging,
            world,
            {
                **calibration.trial_summary(),
                "inputs": [[str(p.resolve()) for p in group] for group in groups],
                "input_options": reading(
                    input_format, keypoints, person, individual, frame_offsets, fps
                ),
                "min_confidence": min_confidence,
                **({"sync": synced} if synced else {}),
            },
        )
        if report:
            from mvfactor.report import write_report

            written.append(write_report(staging))
    _echo_trials(calibration)
    echo_intrinsics(world.calibration, intrinsics)
    if world.calibration is not None:
        echo_calibration_verdict(world.calibration, world.units)
    click.echo(f"Wrote {', '.join(p.name for p in written)} to {out}/.")


def _read_trials(
    groups: list[tuple[Path, ...]],
    labels: list[str],
    read: tuple[Any, ...],
    sync: str,
    image_sizes: tuple[tuple[int, int], ...],
    min_confidence: float,
    known: Any,
) -> tuple[list[Any], dict[str, Any]]:
    """Read (and with --sync auto, synchronise) each trial: the tracks, the sync entries."""
    trials = []
    synced: dict[str, Any] = {}
    for label, group in zip(labels, groups, strict=True):
        try:
            tracks, entry = read_synchronised(
                group,
                read,
                sync,
                camera="perspective",
                image_size=image_size(image_sizes),
                min_confidence=min_confidence,
                intrinsics=known,
            )
        except MvfactorError as exc:
            raise about(exc, label) from None
        trials.append(tracks)
        if entry is not None:
            synced[label] = entry
    return trials, synced


def _echo_trials(calibration: Any) -> None:
    """Print each trial's median reprojection error per camera."""
    for entry in calibration.trial_residuals():
        medians = ", ".join(
            f"{view} {values['median_px']:.2f}" if values["median_px"] is not None else view
            for view, values in entry["reprojection_error"].items()
        )
        click.echo(f"{entry['name']} ({entry['n_frames']} frames): median px {medians}.")
