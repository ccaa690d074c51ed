"""The ``mvfactor`` command line: a thin layer over the library.

Every user error (a missing file, a bad header, an unknown option value, data
that cannot determine the motion) is one line on stderr and exit code 2, with
no traceback and no output files; a self-calibration the quality gate judges poor
is exit code 3, likewise (unless --accept-poor-calibration). Warnings are one line
each on stderr.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import warnings
from pathlib import Path
from typing import Any, NoReturn, TextIO

import click

from mvfactor.errors import (
    MvfactorError,
    PoorCalibrationError,
    PoorSyncError,
    command_line_spelling,
)
from mvfactor.io.atomic import check_output_folder, staged_folder
from mvfactor.io.load import TRACK_FORMATS
from mvfactor.io.results import EXPORT_FORMATS
from mvfactor.tracks import Tracks
from mvfactor.world import UP_AXES, UP_MODES

EXIT_USER_ERROR = 2
#: A self-calibration judged poor by the quality gate (nothing written).
EXIT_POOR_CALIBRATION = 3

_CAMERA_CHOICES = ("weak-perspective", "orthographic", "perspective")
_DISTORTION_CHOICES = ("none", "k1", "k1k2", "k1k2p1p2", "k1k2p1p2k3", "auto")

_overwrite_option = click.option(
    "--overwrite",
    is_flag=True,
    help="Replace the output folder if it exists (atomically: the old one stays until the "
    "new one is complete).",
)

_seed_option = click.option(
    "--seed", type=int, default=0, show_default=True, help="Random seed of the simulation."
)


def _noise_option(default: float) -> Any:
    return click.option(
        "--noise",
        type=click.FloatRange(min=0.0),
        default=default,
        show_default=True,
        help="Pixel noise (standard deviation) added to the simulated tracks.",
    )


def _versions() -> str:
    import numpy
    import scipy

    from mvfactor import __version__

    return f"mvfactor {__version__} (numpy {numpy.__version__}, scipy {scipy.__version__})"


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    click.echo(f"mvfactor: warning: {message}", err=True)


def _print_version(ctx: click.Context, _param: click.Parameter, value: bool) -> None:
    if value and not ctx.resilient_parsing:
        click.echo(_versions())
        ctx.exit(0)


def _set_verbosity(ctx: click.Context, param: click.Parameter, value: bool) -> None:
    """``--quiet``: no progress bar, nothing on stdout; ``--verbose``: the steps' timings."""
    if not value or ctx.resilient_parsing:
        return
    from mvfactor import progress

    root = ctx.find_root()
    chosen = str(param.name)
    if root.meta.setdefault("mvfactor.verbosity", chosen) != chosen:
        raise click.UsageError("Give --quiet or --verbose, not both.")
    progress.configure(chosen)
    if chosen == "quiet" and not root.meta.get("mvfactor.silenced"):
        root.meta["mvfactor.silenced"] = True
        # both closed with the command's context
        devnull = root.with_resource(open(os.devnull, "w", encoding="utf-8"))  # noqa: SIM115
        root.with_resource(contextlib.redirect_stdout(devnull))


def _verbosity_options(command: click.Command) -> click.Command:
    """Give a command (or the group) the -q/--quiet and -v/--verbose flags."""
    for flags, text in (
        (("-q", "--quiet"), "Print nothing but warnings and errors; no progress bar."),
        (("-v", "--verbose"), "Print each long step's duration (stderr) instead of a bar."),
    ):
        command.params.append(
            click.Option(
                flags, is_flag=True, expose_value=False, callback=_set_verbosity, help=text
            )
        )
    return command


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.option(
    "--version",
    is_flag=True,
    expose_value=False,
    is_eager=True,
    callback=_print_version,
    help="Show the versions of mvfactor, numpy and scipy.",
)
def cli() -> None:
    """Recover the 3-D motion of a moving body from 2-D points in several uncalibrated views.

    Factorization after Tan, Kawabata & Ishikawa: the tracks of F synchronised
    cameras, P points and T frames form a 2F x PT measurement matrix of rank 3
    under affine cameras, which factors into cameras times 3-D points.
    """


@cli.command()
@click.option(
    "-o",
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("mvfactor-demo"),
    show_default=True,
    help="Folder for the figures and summary.json.",
)
@click.option(
    "--repeats",
    type=click.IntRange(min=1),
    default=25,
    show_default=True,
    help="Timing runs per algorithm (the median is reported).",
)
@_noise_option(1.0)
@_seed_option
def demo(out: Path, repeats: int, noise: float, seed: int) -> None:
    """Run the paper's experiment on the built-in motions (F = 3 cameras, P = 15 points).

    Simulates a person standing up from and sitting down on a chair (6.5 s at
    10 Hz) and walking (4.0 s at 10 Hz), recovers both motions with Algorithm S
    and Algorithm R, prints the computation times next to the paper's Tables 1-2
    and the errors, and writes figures in the spirit of the paper's Fig. 2 and 3
    (standing up) and 5 and 6 (walking) with a summary.json into OUT.
    """
    from mvfactor.demo import run_demo

    run_demo(out, repeats=repeats, noise_px=noise, seed=seed, echo=click.echo)


def _parse_fps(ctx: click.Context, _param: click.Parameter, values: tuple[str, ...]) -> Any:
    """--fps HZ (every camera) and/or VIEW=HZ (one camera): the plain rate, or None.

    The per-camera rates go to ``ctx.meta["mvfactor.fps_views"]`` (read by
    :func:`_read_synchronised`).
    """
    plain: float | None = None
    per_view: dict[str, float] = {}
    for item in values:
        view, sep, number = item.rpartition("=")
        try:
            rate = float(number if sep else item)
        except ValueError:
            rate = float("nan")
        if not (rate > 0 and rate < float("inf")) or (sep and not view):
            raise click.BadParameter(
                f"{item!r}: expected a positive frame rate HZ or VIEW=HZ, e.g. 60 or cam2=30."
            )
        if not sep:
            if plain is not None:
                raise click.BadParameter("a plain rate HZ is given twice.")
            plain = rate
        elif view in per_view:
            raise click.BadParameter(f"view {view!r} is given twice.")
        else:
            per_view[view] = rate
    ctx.meta["mvfactor.fps_views"] = per_view
    if per_view and plain is None and len(set(per_view.values())) == 1:
        return None
    return plain


def _sync_option(function: Any) -> Any:
    """Add --sync and --accept-poor-sync (the latter read from ``ctx.meta``)."""

    def remember(ctx: click.Context, _param: click.Parameter, value: bool) -> bool:
        ctx.meta["mvfactor.accept_poor_sync"] = value
        return value

    function = click.option(
        "--accept-poor-sync",
        is_flag=True,
        expose_value=False,
        callback=remember,
        help="With --sync auto: go on when the motion does not determine a camera's time "
        "offset (the search's offset is used; exit 3 otherwise).",
    )(function)
    return click.option(
        "--sync",
        "sync",
        type=click.Choice(["none", "auto"]),
        default="none",
        show_default=True,
        help="auto: estimate each camera's time offset from the keypoints (whole frames by "
        "motion-signal cross-correlation and rank-3 consistency, then sub-frame jointly with "
        "the cameras: the known ones with --calibration / --intrinsics), before anything "
        "else; a fraction is applied only where measured. --frame-offset VIEW=N keeps "
        "VIEW's by hand. summary.json: sync (offsets, uncertainty, status per camera).",
    )(function)


def _read_synchronised(
    inputs: tuple[Path, ...],
    read: tuple[Any, ...],
    sync: str,
    *,
    camera: str,
    image_size: Any,
    min_confidence: float,
    calibration: Any = None,
    intrinsics: Any = None,
) -> tuple[Tracks, dict[str, Any] | None]:
    """Read the tracks; resample per-camera frame rates; with --sync auto, synchronise.

    Returns the tracks on the first camera's clock and the ``sync`` entry of
    summary.json (None without --sync auto). Raises PoorSyncError (exit 3) when the
    motion does not determine a camera's offset, unless --accept-poor-sync.
    """
    from mvfactor.io.multiview import keep_every_frame, parse_frame_offsets

    rates = click.get_current_context().meta.get("mvfactor.fps_views", {})
    if sync == "none" and not rates:
        return _read_inputs(inputs, *read), None
    import numpy as np

    from mvfactor.sync import apply_offsets, estimate_offsets, resample_rates

    with keep_every_frame():
        tracks = _read_inputs(inputs, *read)
    if rates:
        tracks = resample_rates(tracks, rates)
    if sync == "none":
        return apply_offsets(tracks, {}), None
    by_hand = parse_frame_offsets(read[4])
    estimate = estimate_offsets(
        tracks,
        fixed={view: 0.0 for view in by_hand},  # applied already, when read
        camera=camera,
        image_size=image_size,
        min_confidence=min_confidence,
        calibration=calibration,
        intrinsics=intrinsics,
    )
    if estimate.undetermined():
        if not click.get_current_context().meta.get("mvfactor.accept_poor_sync"):
            raise PoorSyncError(estimate.refusal())
        click.echo(f"mvfactor: warning: kept (--accept-poor-sync): {estimate.refusal()}", err=True)
    summary = estimate.summary()
    summary["offsets_frames"].update({view: float(n) for view, n in by_hand.items()})
    summary["by_hand"] = sorted(by_hand)
    for name, signals in (
        ("signals_before", estimate.signals_before),
        ("signals_after", estimate.signals_after),
    ):  # for the report's plot; null where undefined (strict JSON has no NaN)
        summary[name] = [
            [None if not np.isfinite(x) else round(float(x), 3) for x in row] for row in signals
        ]
    status = summary.get("status", {})
    offsets = ", ".join(
        f"{view} {value:+.2f} (+-{summary['uncertainty_frames'][view]:.2f}"
        + (
            f", {status[view]}"
            if status.get(view) in ("whole frames only", "not determined")
            else ""
        )
        + ")"
        for view, value in summary["offsets_frames"].items()
    )
    click.echo(f"Sync: time offsets in frames (add to each camera's frame numbers): {offsets}.")
    return apply_offsets(tracks, estimate.offsets_frames), summary


def _input_options(function: Any) -> Any:
    """Add the options that say how to read 2-D tracks (reconstruct and convert)."""
    options = [
        click.option(
            "--format",
            "input_format",
            type=click.Choice(["auto", *TRACK_FORMATS]),
            default="auto",
            show_default=True,
            help="Input format; auto tells it from the suffix and layout.",
        ),
        click.option(
            "--keypoints",
            help="OpenPose keypoint set (BODY_25, BODY_25B, COCO_17, HALPE_26); default detected.",
        ),
        click.option(
            "--person",
            type=click.IntRange(min=0),
            help="OpenPose: index of the subject among the people of the first frame "
            "(default: chosen automatically, then followed over time).",
        ),
        click.option(
            "--individual",
            help="DeepLabCut individual, SLEAP track or movement individual to read "
            "(default the first).",
        ),
        click.option(
            "--frame-offset",
            "frame_offsets",
            multiple=True,
            metavar="VIEW=N",
            help="Add N to VIEW's frame numbers (N > 0: it started N frames late). Repeatable.",
        ),
        click.option(
            "--fps",
            multiple=True,
            metavar="HZ|VIEW=HZ",
            callback=_parse_fps,
            help="Frame rate, Hz: HZ for every camera, or VIEW=HZ per camera (repeatable; "
            "cameras at other rates are resampled onto the first camera's clock).",
        ),
    ]
    for option in reversed(options):
        function = option(function)
    return function


_intrinsics_option = click.option(
    "--intrinsics",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Perspective: known intrinsics (anipose/Pose2Sim calibration TOML; cameras "
    "matched to the views by name, else by order): its K, distortion and image size are "
    "used, its poses ignored; only the extrinsics are estimated.",
)


def _image_size(image_sizes: tuple[tuple[int, int], ...], n_views: int | None = None) -> Any:
    """--image-size as reconstruct takes it: None, one (w, h) for all, or one per camera."""
    if not image_sizes:
        return None
    if n_views is not None and len(image_sizes) not in (1, n_views):
        raise click.UsageError(
            f"--image-size: give it once for all cameras or once per camera ({n_views}), "
            f"got {len(image_sizes)}."
        )
    return image_sizes[0] if len(image_sizes) == 1 else list(image_sizes)


def _reading(
    input_format: str,
    keypoints: str | None,
    person: int | None,
    individual: str | None,
    frame_offsets: tuple[str, ...],
    fps: float | None,
) -> dict[str, Any]:
    """How the tracks were read, for summary.json."""
    return {
        "format": input_format,
        "keypoints": keypoints,
        "person": person,
        "individual": individual,
        "frame_offsets": list(frame_offsets),
        "fps": fps,
    }


def _read_inputs(
    inputs: tuple[Path, ...],
    input_format: str,
    keypoints: str | None,
    person: int | None,
    individual: str | None,
    frame_offsets: tuple[str, ...],
    fps: float | None,
) -> Tracks:
    from mvfactor.io import read_tracks
    from mvfactor.io.multiview import parse_frame_offsets

    return read_tracks(
        list(inputs),
        input_format,
        keypoints=keypoints,
        person=person,
        individual=individual,
        frame_offsets=parse_frame_offsets(frame_offsets),
        fps=fps,
    )


@cli.command()
@click.argument(
    "inputs", metavar="INPUT...", nargs=-1, required=True, type=click.Path(path_type=Path)
)
@click.option(
    "-o",
    "--out",
    "out",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Output folder (created; an existing one is replaced only with --overwrite).",
)
@_overwrite_option
@click.option(
    "--algorithm",
    type=click.Choice(["S", "R"], case_sensitive=False),
    default="S",
    show_default=True,
    metavar="S|R",  # click would show the choices lower-case; either case is accepted
    help="S: one factorization of all frames; R: one per frame, then aligned (either case).",
)
@click.option(
    "--camera",
    type=click.Choice(_CAMERA_CHOICES),
    default="weak-perspective",
    show_default=True,
    help="Camera model.",
)
@click.option(
    "--min-confidence",
    type=click.FloatRange(0.0, 1.0),
    default=0.0,
    show_default=True,
    help="Detections below this confidence count as not seen.",
)
@_input_options
@click.option(
    "--people",
    type=click.Choice(["one", "all"]),
    default="one",
    show_default=True,
    help="one: follow one subject (--person, --individual); all: every person or animal, "
    "associated across cameras and over time without a calibration (points3d.csv gains a "
    "`person` column; TRC/C3D one file per person). Works best with --camera perspective.",
)
@click.option(
    "--output-format",
    "output_formats",
    type=click.Choice(EXPORT_FORMATS),
    multiple=True,
    help="Also write points3d in this format (repeatable); TRC is written whenever the "
    "frame rate is known.",
)
@click.option(
    "--report",
    is_flag=True,
    help="Also write OUT/report.html, the interactive report (see `mvfactor report`).",
)
@click.option(
    "--image-size",
    "image_sizes",
    type=(click.IntRange(min=1), click.IntRange(min=1)),
    multiple=True,
    metavar="W H",
    help="Perspective: image width and height in pixels; once for all cameras, or repeated "
    "once per camera in order (--image-size 1088 1920 --image-size 1920 1080 ...). Without "
    "it the principal points are estimated (poorly).",
)
@click.option(
    "--distortion",
    type=click.Choice(_DISTORTION_CHOICES),
    default="none",
    show_default=True,
    help="Perspective: the distortion coefficients to estimate, named as OpenCV's (k1, k2 "
    "radial, p1, p2 tangential, k3 radial). auto: the data choose the principal points, "
    "distortion, aspect ratio and skew, keeping each only when it lowers the cost "
    "significantly and stays well determined (summary.json: calibration.model).",
)
@click.option(
    "--shared-intrinsics/--no-shared-intrinsics",
    default=None,
    callback=lambda _context, _parameter, value: "auto" if value is None else value,
    help="Perspective: one focal length and distortion for all cameras (identical cameras), "
    "or one per camera. Default: shared by cameras of one image size unless one per camera "
    "lowers the cost significantly (summary.json: calibration.model).",
)
@click.option(
    "--refine-principal-point",
    is_flag=True,
    help="Perspective: estimate the principal points (default: the image centres).",
)
@click.option(
    "--accept-poor-calibration",
    is_flag=True,
    help="Perspective: write a self-calibration the quality gate judges poor (default: exit "
    "3, writing nothing).",
)
@click.option(
    "--refine-aspect",
    is_flag=True,
    help="Perspective: estimate the pixel aspect ratio fy/fx (default: square pixels).",
)
@click.option(
    "--refine-skew",
    is_flag=True,
    help="Perspective: estimate the skew K[0, 1] (default: 0, as OpenCV's model; MATLAB's "
    "calibrations have it). calibration.toml keeps it in the matrix, but OpenCV-based tools "
    "(anipose, Pose2Sim) ignore K[0, 1].",
)
@click.option(
    "--calibration",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Known cameras (anipose/Pose2Sim calibration TOML, cameras in view order): no "
    "self-calibration, every frame triangulated with them.",
)
@_intrinsics_option
@click.option(
    "--up",
    type=click.Choice(UP_MODES),
    default="auto",
    show_default=True,
    help="auto: level the world from the cameras (assumed level), origin on the floor below "
    "the subject at the first frame; none: keep the reconstruction's frame (camera 1's axes, "
    "or with --calibration the file's world, which is kept unless --up is given).",
)
@click.option(
    "--up-axis",
    type=click.Choice(UP_AXES),
    default="y",
    show_default=True,
    help="The world axis that points up (y: OpenSim; z: most mocap systems).",
)
@click.option(
    "--known-length",
    type=(str, str, float),
    default=None,
    metavar="A B METRES",
    help="Metric scale: the mean distance between points A and B over the recording.",
)
@click.option(
    "--subject-height",
    type=float,
    default=None,
    metavar="METRES",
    help="Metric scale from the subject's height (rougher than --known-length).",
)
@click.option(
    "--fill-gaps",
    type=click.IntRange(min=0),
    default=None,
    metavar="N",
    help="Fill gaps of at most N frames in each 3-D trajectory by a cubic spline (off by "
    "default; never across longer gaps).",
)
@click.option(
    "--filter",
    "filter_name",
    type=click.Choice(["none", "butterworth"]),
    default="none",
    show_default=True,
    help="Low-pass the 3-D trajectories: zero-phase Butterworth (needs --cutoff and the "
    "frame rate).",
)
@click.option(
    "--cutoff",
    type=click.FloatRange(min=0.0, min_open=True),
    default=None,
    metavar="HZ",
    help="Cut-off frequency of --filter butterworth, Hz.",
)
@click.option(
    "--units",
    type=click.Choice(["m", "mm"]),
    default="m",
    show_default=True,
    help="Unit of the TRC/C3D/NetCDF exports, which need a metric scale (a known length, "
    "the subject's height, a known human keypoint set's average proportions, or "
    "--calibration, whose unit its [metadata] units states or its cameras' spacing "
    "suggests); the points are converted to it.",
)
@click.option(
    "--backend",
    type=click.Choice(["numpy", "dask"]),
    default="numpy",
    show_default=True,
    help="dask: block by block, for recordings larger than memory (Algorithm S); writes "
    "points3d.zarr. A .zarr INPUT implies it.",
)
@click.option(
    "--scheduler",
    metavar="ADDRESS",
    default=None,
    help="Dask backend: the address of a running dask.distributed scheduler "
    "(default: a local cluster of worker processes).",
)
@click.option(
    "--chunk-frames",
    type=click.IntRange(min=1),
    default=None,
    metavar="N",
    help="Dask backend: frames per block (default: the zarr store's chunks, or 10000).",
)
@_sync_option
def reconstruct(
    inputs: tuple[Path, ...],
    out: Path,
    overwrite: bool,
    algorithm: str,
    camera: str,
    min_confidence: float,
    input_format: str,
    keypoints: str | None,
    person: int | None,
    individual: str | None,
    frame_offsets: tuple[str, ...],
    fps: float | None,
    people: str,
    output_formats: tuple[str, ...],
    report: bool,
    image_sizes: tuple[tuple[int, int], ...],
    distortion: str,
    shared_intrinsics: bool | str,
    refine_principal_point: bool,
    accept_poor_calibration: bool,
    refine_aspect: bool,
    refine_skew: bool,
    calibration: Path | None,
    intrinsics: Path | None,
    up: str,
    up_axis: str,
    known_length: tuple[str, str, float] | None,
    subject_height: float | None,
    fill_gaps: int | None,
    filter_name: str,
    cutoff: float | None,
    units: str,
    backend: str,
    scheduler: str | None,
    chunk_frames: int | None,
    sync: str,
) -> None:
    """Reconstruct 3-D points and cameras from the 2-D tracks in INPUT.

    INPUT is a generic CSV (columns view, frame, point, x, y and optionally
    confidence), an NPZ with an array `tracks`, an OpenPose folder (one sub-folder of
    JSON files per camera, as Pose2Sim lays them out), or one file or folder per
    camera in camera order (OpenPose folders, DeepLabCut CSV/H5, SLEAP analysis HDF5,
    movement NetCDF). Writes OUT/points3d.csv, OUT/cameras.json, OUT/summary.json,
    OUT/points3d.trc when the frame rate is known, OUT/calibration.toml for the
    perspective model (anipose/Pose2Sim layout), and the --output-format exports.
    """
    from mvfactor.io.calibration import read_calibration
    from mvfactor.io.results import write_reconstruction
    from mvfactor.reconstruct import reconstruct as run
    from mvfactor.world import to_world

    if report:  # before the work: the report needs plotly
        from mvfactor.report import plotly_js_path

        plotly_js_path()
    check_output_folder(out, overwrite)  # before the work, not after it
    if filter_name == "butterworth" and cutoff is None:
        raise click.UsageError("--filter butterworth needs --cutoff HZ.")
    if filter_name == "none" and cutoff is not None:
        raise click.UsageError("--cutoff applies to --filter butterworth only.")
    _refuse_stray_numbers(inputs, bool(image_sizes))
    label = inputs[0] if len(inputs) == 1 else Path(os.path.commonpath(inputs))
    if image_sizes and camera != "perspective":
        raise click.UsageError("--image-size applies to --camera perspective only.")
    if subject_height is not None and known_length is not None:
        raise click.UsageError("Give --known-length or --subject-height, not both.")
    for value, name in (
        (subject_height, "--subject-height"),
        (known_length[2] if known_length else None, "--known-length"),
    ):
        if value is not None and not value > 0:
            raise click.UsageError(f"{name} must be a length above 0 metres, got {value}.")
    cameras = read_calibration(calibration) if calibration is not None else None
    if cameras is not None and not _given("up"):
        up = "none"  # known cameras: their world is the lab's (e.g. Pose2Sim's TRC's)
    dask = backend == "dask" or any(p.suffix.lower() == ".zarr" for p in inputs)
    known = _read_intrinsics(intrinsics, camera, calibration, dask)
    if dask:
        from mvfactor.io.zarr_store import reconstruct_to_zarr

        numpy_only = {
            "--output-format": output_formats,
            "--fill-gaps": fill_gaps,
            "--filter": filter_name != "none",
            "--known-length": known_length,
            "--subject-height": subject_height,
        }
        numpy_only["--sync auto"] = sync != "none"
        numpy_only["--fps VIEW=HZ"] = bool(
            click.get_current_context().meta.get("mvfactor.fps_views")
        )
        given = [name for name, value in numpy_only.items() if value]
        if given:
            raise click.UsageError(f"{', '.join(given)}: not with --backend dask.")
        options = dict(
            algorithm=algorithm.upper(),
            camera=camera,
            min_confidence=min_confidence,
            calibration=cameras,
            image_size=_image_size(image_sizes),
            distortion=distortion,
            shared_intrinsics=shared_intrinsics,
            refine_principal_point=refine_principal_point,
            accept_poor_calibration=accept_poor_calibration,
            intrinsics=known,
            refine_aspect=refine_aspect,
            refine_skew=refine_skew,
        )
        read = (input_format, keypoints, person, individual, frame_offsets, fps)
        with staged_folder(out, overwrite) as staging:
            reconstruct_to_zarr(
                inputs, staging, options, _read_inputs, read, scheduler, chunk_frames, click.echo
            )
        return
    if scheduler is not None or chunk_frames is not None:
        raise click.UsageError("--scheduler and --chunk-frames apply to --backend dask only.")
    association = None
    synced = None
    if people == "all":
        if person is not None or individual is not None:
            raise click.UsageError(
                "--person and --individual choose one subject; not with --people all."
            )
        if sync != "none" or click.get_current_context().meta.get("mvfactor.fps_views"):
            raise click.UsageError(
                "--sync auto and --fps VIEW=HZ: not with --people all yet; give the offsets "
                "by hand (--frame-offset VIEW=N)."
            )
        calibration_options = dict(
            distortion=distortion,
            shared_intrinsics=shared_intrinsics,
            refine_principal_point=refine_principal_point,
            intrinsics=known,
            refine_aspect=refine_aspect,
            refine_skew=refine_skew,
        )
        association, tracks = _associate(
            inputs,
            (input_format, keypoints, frame_offsets, fps),
            camera,
            image_sizes,
            min_confidence,
            cameras,
            calibration_options if camera == "perspective" else {},
            label,
        )
    else:
        read = (input_format, keypoints, person, individual, frame_offsets, fps)
        try:
            tracks, synced = _read_synchronised(
                inputs,
                read,
                sync,
                camera=camera,
                image_size=_image_size(image_sizes),
                min_confidence=min_confidence,
                calibration=cameras,
                intrinsics=known,
            )
        except MvfactorError as exc:
            raise _about(exc, label) from None
    size = _image_size(image_sizes, tracks.n_views)
    try:
        result = run(
            tracks,
            algorithm=algorithm.upper(),
            camera=camera,
            min_confidence=min_confidence,
            image_size=size,
            distortion=distortion,
            shared_intrinsics=shared_intrinsics,
            refine_principal_point=refine_principal_point,
            calibration=cameras,
            accept_poor_calibration=accept_poor_calibration,
            intrinsics=known,
            refine_aspect=refine_aspect,
            refine_skew=refine_skew,
        )
        if association is not None:
            result = dataclasses.replace(result, people=association.people)
        if calibration is not None and cameras is not None:  # the world is the file's
            result = dataclasses.replace(result, units=_calibration_units(calibration, cameras))
        result = to_world(
            result, up, up_axis, known_length=known_length, subject_height=subject_height
        )
    except MvfactorError as exc:  # the data's fault: say which input
        raise _about(exc, label) from None
    result, postprocessing = _postprocess(result, fill_gaps, filter_name, cutoff)
    exports = _exports(result, output_formats)
    with staged_folder(out, overwrite) as staging:
        written = write_reconstruction(
            staging,
            result,
            {
                "inputs": [str(p) for p in inputs],
                "input": {
                    "paths": [str(p.resolve()) for p in inputs],
                    **_reading(input_format, keypoints, person, individual, frame_offsets, fps),
                    "people": people,
                },
                "min_confidence": min_confidence,
                "postprocessing": postprocessing,
                **({} if association is None else {"association": association.summary()}),
                **({"sync": synced} if synced is not None else {}),
            },
            exports=exports,
            units=units,
        )
        if report:
            from mvfactor.report import write_report

            report_path = write_report(staging)
            written.append(report_path)
    written = [out / path.name for path in written]
    rms = ", ".join(
        f"{view} {value:.2f}"
        for view, value in zip(result.views, result.reprojection_rms, strict=True)
    )
    click.echo(
        f"{result.camera_model} ({result.algorithm}): {result.n_reconstructed} of "
        f"{result.points3d[..., 0].size} points reconstructed; reprojection RMS px: {rms}."
    )
    _echo_intrinsics(result.calibration, intrinsics)
    if result.calibration is not None:
        _echo_calibration_verdict(result.calibration, result.units)
    _echo_handedness(result.world)
    _echo_points_uncertainty(result)
    click.echo(f"Wrote {', '.join(p.name for p in written)} to {out}/.")


def _echo_handedness(world: dict[str, Any] | None) -> None:
    """Say, on one line, how the mirror was chosen (summary.json's world.handedness)."""
    handedness = (world or {}).get("handedness")
    if not handedness or not handedness["determined"]:
        return  # undetermined: resolve_mirror warned
    frames = f"{handedness['agreement']:.0%} of {handedness['n_frames']} frames"
    if handedness["mirror"].startswith("fixed"):
        if handedness.get("agrees"):
            click.echo(f"Mirror: {handedness['mirror']}; the body's handedness agrees ({frames}).")
        return  # disagreeing: resolve_mirror warned
    done = "reflected" if handedness["reflected"] else "kept as factorized"
    click.echo(
        f"Mirror: from the body's handedness, {done} so that its left side is on its left "
        f"({frames} agree; summary.json's ambiguities say which points)."
    )


def _associate(
    inputs: tuple[Path, ...],
    reading: tuple[str, str | None, tuple[str, ...], float | None],
    camera: str,
    image_sizes: tuple[tuple[int, int], ...],
    min_confidence: float,
    cameras: Any,
    calibration_options: dict[str, Any],
    label: Path,
) -> tuple[Any, Tracks]:
    """--people all: every person read, associated across cameras and over time.

    With the given cameras (--calibration) the association uses them; otherwise it
    calibrates on the most consistent person first. With an affine model it then
    associates again with the cameras of everyone reconstructed together (a second pass:
    the worst person's coverage 88 -> 96 % for 3 people walking at 8 m, where the affine
    model misfits the seed); pinhole cameras need no second pass.
    """
    from mvfactor.io import read_detections
    from mvfactor.io.multiview import parse_frame_offsets
    from mvfactor.people import associate_people
    from mvfactor.reconstruct import reconstruct as run

    input_format, keypoints, frame_offsets, fps = reading
    detections = read_detections(
        list(inputs),
        input_format,
        keypoints=keypoints,
        frame_offsets=parse_frame_offsets(frame_offsets),
        fps=fps,
    )
    size = _image_size(image_sizes, detections.n_views)
    # the cameras of the association only place people: the final reconstruction's
    # quality gate judges the calibration
    options = {**calibration_options, "accept_poor_calibration": True}
    try:
        if cameras is not None:
            association = associate_people(
                detections, cameras=cameras, min_confidence=min_confidence
            )
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the final reconstruction warns, once
                first = associate_people(
                    detections,
                    camera=camera,
                    image_size=size,
                    min_confidence=min_confidence,
                    reconstruct_options=options,
                )
                if camera == "perspective":
                    # the seed's pinhole cameras place people well already (a second pass
                    # raised the worst coverage 99.4 -> 99.8 % for 5 people), and a
                    # self-calibration on everyone costs 30 s at 5 x 1,000 x 4
                    association = first
                else:
                    everyone = run(first.tracks, camera=camera, image_size=size, **options)
                    association = associate_people(
                        detections, cameras=everyone.cameras, min_confidence=min_confidence
                    )
    except MvfactorError as exc:
        raise _about(exc, label) from None
    people = ", ".join(
        f"{item['person']} in {item['frames_present']} frames"
        for item in association.summary()["people"]
    )
    click.echo(f"People: {len(association.people)} found ({people}).")
    if association.ambiguous:
        click.echo(
            f"Ambiguous: {association.ambiguous} detections fit two people under the "
            f"{camera} model and were given to nobody (not mixed); --camera perspective "
            "separates people the affine models cannot."
        )
    return association, association.tracks


def _echo_points_uncertainty(result: Any) -> None:
    """Print the 3-D points' median and 90th-percentile sigma, in the result's unit."""
    import numpy as np

    uncertainty = result.point_uncertainty
    if uncertainty is None:
        return
    finite = uncertainty.sigma[np.isfinite(uncertainty.sigma)]
    if not finite.size:
        return
    from mvfactor.reconstruct import length_unit

    unit = length_unit(result.units)
    factor, unit = (1000.0, "mm") if unit == "m" else (1.0, unit)
    click.echo(
        f"3-D uncertainty (1 sigma): median {factor * uncertainty.median:.3g} {unit}, 90th "
        f"percentile {factor * float(np.percentile(finite, 90)):.3g} {unit} "
        f"({uncertainty.median_percent_of_size:.2g}% of the subject's size; "
        f"{uncertainty.source})."
    )


def _echo_calibration_verdict(calibration: dict[str, Any], units: str) -> None:
    """Print the uncertainty and the quality gate's verdict; warn when not converged/poor.

    ``units``: the result's (``Reconstruction.units``), whose unit the centres are in.
    """
    from mvfactor.reconstruct import length_unit

    if "uncertainty" in calibration:

        def number(value: float | None, digits: str) -> str:
            return "undetermined" if value is None else format(value, digits)

        unit = length_unit(units)
        parts = [
            f"{item['name']} focal {number(item['focal_percent'], '.2g')}%, centre "
            f"{number(item['centre'], '.2g')} {unit}, orientation "
            f"{number(item['orientation_deg'], '.2g')} deg"
            for item in calibration["uncertainty"]
        ]
        click.echo(f"Uncertainty (1 sigma): {'; '.join(parts)}.")
    bundle = calibration.get("bundle_adjustment", {})
    if bundle and not bundle.get("converged", True):
        click.echo(
            "mvfactor: warning: the bundle adjustment did not converge (stopped: "
            f"{bundle.get('stop')}, {bundle.get('iterations')} of at most "
            f"{bundle.get('max_iterations')} iterations).",
            err=True,
        )
    quality = calibration.get("quality")
    if quality is None:
        return
    fits = ", ".join(
        f"{c['name']} {c['median_px']:.1f} px ({c['median_mrad']:.1f} mrad)"
        for c in quality["cameras"]
        if c["median_px"] is not None
    )
    click.echo(f"Calibration quality: {quality['status']}; median reprojection {fits}.")
    if quality["status"] != "good":
        click.echo(
            "mvfactor: warning: poor self-calibration kept (--accept-poor-calibration): "
            + "; ".join(quality["reasons"])
            + ".",
            err=True,
        )


@cli.command()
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
@_sync_option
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

    if report:  # before the work: the report needs plotly
        from mvfactor.report import plotly_js_path

        plotly_js_path()
    check_output_folder(out, overwrite)
    groups = [(path,) for path in inputs] + [
        tuple(Path(p) for p in group.split(os.pathsep) if p) for group in trial_groups
    ]
    if not groups or any(not group for group in groups):
        raise click.UsageError("Give at least one trial: INPUT... or --trial PATHS.")
    if subject_height is not None and known_length is not None:
        raise click.UsageError("Give --known-length or --subject-height, not both.")
    known = _read_intrinsics(intrinsics, "perspective", None)
    labels = [str(g[0]) if len(g) == 1 else os.pathsep.join(map(str, g)) for g in groups]
    trials = []
    synced: dict[str, Any] = {}
    read = (input_format, keypoints, person, individual, frame_offsets, fps)
    for label, group in zip(labels, groups, strict=True):
        try:
            tracks, entry = _read_synchronised(
                group,
                read,
                sync,
                camera="perspective",
                image_size=_image_size(image_sizes),
                min_confidence=min_confidence,
                intrinsics=known,
            )
        except MvfactorError as exc:
            raise _about(exc, label) from None
        trials.append(tracks)
        if entry is not None:
            synced[label] = entry
    size = _image_size(image_sizes, trials[0].n_views)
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
                "input_options": _reading(
                    input_format, keypoints, person, individual, frame_offsets, fps
                ),
                "min_confidence": min_confidence,
                **({"sync": synced} if synced else {}),
            },
        )
        if report:
            from mvfactor.report import write_report

            written.append(write_report(staging))
    for entry in calibration.trial_residuals():
        medians = ", ".join(
            f"{view} {values['median_px']:.2f}" if values["median_px"] is not None else view
            for view, values in entry["reprojection_error"].items()
        )
        click.echo(f"{entry['name']} ({entry['n_frames']} frames): median px {medians}.")
    _echo_intrinsics(world.calibration, intrinsics)
    if world.calibration is not None:
        _echo_calibration_verdict(world.calibration, world.units)
    click.echo(f"Wrote {', '.join(p.name for p in written)} to {out}/.")


def _read_intrinsics(
    intrinsics: Path | None, camera: str, calibration: Path | None, dask: bool = False
) -> Any:
    """Read --intrinsics, refusing the options it cannot go with."""
    if intrinsics is None:
        return None
    from mvfactor.io.calibration import read_calibration

    if camera != "perspective":
        raise click.UsageError("--intrinsics applies to --camera perspective only.")
    if calibration is not None:
        raise click.UsageError("Give --calibration (known cameras) or --intrinsics, not both.")
    if dask:
        raise click.UsageError("--intrinsics: not with the Dask backend (--backend dask, .zarr).")
    return read_calibration(intrinsics)


def _echo_intrinsics(calibration: dict[str, Any] | None, intrinsics: Path | None) -> None:
    """Print the focal lengths, and how known intrinsics were matched to the views."""
    if calibration is None or "intrinsics" not in calibration:
        return
    items = calibration["intrinsics"]
    focal = ", ".join(f"{item['name']} {item['focal_px']:.0f}" for item in items)
    known = calibration.get("known_intrinsics")
    if known is None:
        click.echo(f"Focal lengths px: {focal}.")
        return
    cameras = ", ".join(known["cameras"])
    click.echo(
        f"Known intrinsics from {intrinsics} (cameras {cameras}, matched to the views by "
        f"{known['matched_by']}), held fixed; focal lengths px: {focal}."
    )


@cli.command()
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

    beside = points_path.with_name(_SIMULATED_CAMERAS)
    if points_path.name != _SIMULATED_TRUTH or not beside.is_file():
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


def _calibration_units(path: Path, cameras: Any) -> str:
    """Return a calibrated result's ``units``: the calibration file's, stated or guessed.

    Guessed (from the cameras' spacing) with a warning when the file does not state it;
    anipose writes the unit of its board's squares (millimetres for the sleap-anipose
    mouse), Pose2Sim metres, and neither says.
    """
    from mvfactor.io.calibration import guess_calibration_units, read_calibration_units

    stated = read_calibration_units(path)
    if stated is not None:
        return f"{stated} (the calibration file's unit, stated in its [metadata])"
    if len(cameras) < 2:
        return "those of the calibration file's translations (it does not state them)"
    unit, spacing = guess_calibration_units(cameras)
    warnings.warn(
        f"{path}: does not state its unit; taken as {unit} from its cameras' spacing (a "
        f'median {spacing:.3g} apart). If wrong, add units = "m" (or "mm") to its '
        "[metadata].",
        stacklevel=2,
    )
    return f"{unit} (the calibration file's unit, guessed from its cameras' spacing)"


def _recorded_detections(summary_path: Path) -> tuple[Tracks, float]:
    """Re-read the detections a result was computed from, as its summary.json records them.

    A ``reconstruct`` folder records one input (``input``); a ``calibrate`` folder one
    input per trial (``inputs``, read with ``input_options``), stacked along the frames
    as ``calibrate`` stacked them (frames numbered over all trials, as its points3d.csv).
    """
    import json

    from mvfactor.calibration.trials import stack_trials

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
    trials = [_read_inputs(tuple(Path(p) for p in group), *reading) for group in groups]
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


def _exports(result: Any, asked: tuple[str, ...]) -> list[str]:
    """Return the export formats to write; say how the scale was set, or why no TRC/C3D.

    TRC and C3D hold real lengths for OpenSim and mocap tools: they are written only for
    metric points, TRC by default whenever the frame rate is known.
    """
    from mvfactor.io.results import METRIC_HINT

    exports = list(dict.fromkeys(asked))
    if result.fps is not None and "trc" not in exports:
        exports.insert(0, "trc")
    scale = (result.world or {}).get("scale")
    if isinstance(scale, str) and scale.startswith("assumed"):
        click.echo(f"Scale: {scale}.")
    metric = result.units.startswith("m (") or result.camera_model == "calibrated"
    if metric or result.fps is None:  # without the frame rate: that error first
        return exports
    dropped = [name for name in exports if name in ("trc", "c3d")]
    if dropped:
        files = ", ".join(f"points3d.{name}" for name in dropped)
        if any(name in asked for name in dropped):
            warnings.warn(f"{files} not written: {METRIC_HINT}.", stacklevel=2)
        else:
            click.echo(f"Note: no {files}: {METRIC_HINT}.")
    return [name for name in exports if name not in dropped]


def _refuse_stray_numbers(inputs: tuple[Path, ...], image_size: bool) -> None:
    """Refuse an INPUT that is a number and no file: an option given one value too many."""
    for path in inputs:
        if not path.exists() and path.name.replace(".", "", 1).isdigit():
            if image_size:
                raise click.UsageError(
                    f"{path}: a number where an INPUT file or folder was expected: "
                    "--image-size takes two numbers, W H; for several cameras repeat it, "
                    "--image-size W1 H1 --image-size W2 H2 ..."
                )
            raise click.UsageError(
                f"{path}: a number where an INPUT file or folder was expected (an option "
                "given one value too many?)."
            )


def _given(name: str) -> bool:
    """Whether the option ``name`` was given on the command line (not its default)."""
    source = click.get_current_context().get_parameter_source(name)
    return source is click.core.ParameterSource.COMMANDLINE


def _aligned_by(comparison: Any) -> str:
    return "the cameras' transform" if not comparison.fitted else "the points' own similarity"


def _postprocess(
    result: Any, fill_gaps: int | None, filter_name: str, cutoff: float | None
) -> tuple[Any, dict[str, Any]]:
    """Apply the optional temporal post-processing to a reconstruction's trajectories."""
    from mvfactor.temporal import butterworth
    from mvfactor.temporal import fill_gaps as fill

    done: dict[str, Any] = {}
    points3d = result.points3d
    if fill_gaps:
        points3d, filled = fill(points3d, fill_gaps, frames=result.frames)
        done["fill_gaps_max_frames"] = fill_gaps
        done["points_filled"] = int(filled.sum())
    if filter_name == "butterworth" and cutoff is not None:
        if result.fps is None:
            raise click.UsageError("--filter butterworth needs the frame rate: give --fps.")
        points3d = butterworth(points3d, result.fps, cutoff)
        done["filter"] = {"type": "butterworth", "cutoff_hz": cutoff, "zero_phase": True}
    if not done:
        return result, done
    return dataclasses.replace(result, points3d=points3d), done


@cli.command()
@click.argument(
    "inputs", metavar="IN...", nargs=-1, required=True, type=click.Path(path_type=Path)
)
@click.argument("output", metavar="OUT", type=click.Path(dir_okay=False, path_type=Path))
@_input_options
def convert(
    inputs: tuple[Path, ...],
    output: Path,
    input_format: str,
    keypoints: str | None,
    person: int | None,
    individual: str | None,
    frame_offsets: tuple[str, ...],
    fps: float | None,
) -> None:
    """Convert tracks or 3-D points between formats (the format of OUT from its suffix).

    2-D tracks in any readable format (IN may be several per-camera files or
    folders) become the generic CSV or NPZ; 3-D points (CSV with frame, point, x, y,
    z; TRC; C3D; NPZ with points3d) become CSV, TRC, C3D or NPZ.
    """
    from mvfactor.io import read_points3d, write_points3d, write_tracks
    from mvfactor.io.load import is_points3d_input

    if len(inputs) == 1 and input_format == "auto" and is_points3d_input(inputs[0]):
        points = read_points3d(inputs[0])
        if fps is not None:
            points = dataclasses.replace(points, fps=fps)
        write_points3d(output, points)
        click.echo(f"Wrote {output}: {points.xyz.shape[0]} frames x {len(points.points)} points.")
        return
    tracks = _read_inputs(inputs, input_format, keypoints, person, individual, frame_offsets, fps)
    write_tracks(output, tracks)
    click.echo(
        f"Wrote {output}: {tracks.n_views} views x {tracks.n_frames} frames x "
        f"{tracks.n_points} points."
    )


@cli.command()
@click.option(
    "-o",
    "--out",
    "out",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Output folder: tracks.csv, truth.csv and truth_cameras.json.",
)
@_overwrite_option
@click.option(
    "--motion",
    type=click.Choice(["sit-stand", "walk"]),
    default="sit-stand",
    show_default=True,
    help="The built-in motion.",
)
@click.option(
    "--views",
    "n_views",
    type=click.IntRange(min=2, max=64),
    default=3,
    show_default=True,
    help="Number of cameras.",
)
@click.option(
    "--camera",
    type=click.Choice(["weak-perspective", "orthographic", "perspective"]),
    default="weak-perspective",
    show_default=True,
    help="Camera model of the simulation.",
)
@_noise_option(0.0)
@click.option(
    "--dropout",
    type=click.FloatRange(0.0, 1.0, max_open=True),
    default=0.0,
    show_default=True,
    help="Fraction of detections removed at random.",
)
@_seed_option
def simulate(
    out: Path,
    overwrite: bool,
    motion: str,
    n_views: int,
    camera: str,
    noise: float,
    dropout: float,
    seed: int,
) -> None:
    """Write simulated tracks of a built-in motion, with the ground truth beside them.

    OUT/tracks.csv holds the 2-D tracks (generic CSV, pixels); OUT/truth.csv the
    true 3-D points (frame, point, x, y, z in metres, Z up); OUT/truth_cameras.json
    the true cameras.
    """
    from mvfactor.simulate import simulate as run

    check_output_folder(out, overwrite)
    simulation = run(
        motion, n_views=n_views, camera=camera, noise_px=noise, dropout=dropout, seed=seed
    )
    with staged_folder(out, overwrite) as staging:
        _write_simulation(staging, simulation, motion)
    click.echo(f"Wrote {out / 'tracks.csv'}, truth.csv, truth_cameras.json.")


#: What `mvfactor simulate` writes: the true points, and the cameras (with the units).
_SIMULATED_TRUTH, _SIMULATED_CAMERAS = "truth.csv", "truth_cameras.json"


def _write_simulation(out: Path, simulation: Any, motion: str) -> None:
    from mvfactor.io import write_csv, write_json_atomic, write_points3d_csv

    write_csv(out / "tracks.csv", simulation.tracks)
    write_points3d_csv(
        out / "truth.csv", simulation.points3d, simulation.tracks.frames, simulation.tracks.points
    )
    write_json_atomic(
        out / "truth_cameras.json",
        {
            "motion": motion,
            "units": "metres, world Z up",
            "cameras": [_simulated_camera_dict(c) for c in simulation.cameras],
        },
    )


def _simulated_camera_dict(camera: Any) -> dict[str, Any]:
    return {
        "name": camera.name,
        "model": camera.model,
        "rotation": camera.rotation.tolist(),
        "position": camera.position.tolist(),
        "focal": camera.focal,
        "principal_point": camera.principal_point.tolist(),
        "image_size": list(camera.image_size),
        "scale": camera.scale,
    }


@cli.command()
@click.argument("outdir", type=click.Path(file_okay=False, path_type=Path))
@click.option(
    "-o",
    "--output",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="The HTML file to write (default OUTDIR/report.html).",
)
@click.option(
    "--max-frames",
    type=click.IntRange(min=2),
    default=2000,
    show_default=True,
    help="Longer recordings are shown at every k-th frame.",
)
def report(outdir: Path, output: Path | None, max_frames: int) -> None:
    """Write an interactive HTML report of the reconstruction in OUTDIR.

    One self-contained file (opens offline, nothing loaded from the network): a summary,
    a 3-D player of the motion with the cameras, each camera's detections against the
    reprojected points, the reprojection errors per keypoint and frame, the paper's
    e_p(t), the singular values, the counts, the intrinsics and, after `mvfactor
    evaluate`, the errors against the reference. Needs plotly (pip install
    'mvfactor[report]').
    """
    from mvfactor.report import write_report

    click.echo(f"Wrote {write_report(outdir, output, max_frames=max_frames)}.")


@cli.command()
@click.argument("outdir", type=click.Path(file_okay=False, path_type=Path))
@click.option(
    "-o",
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Folder for the figures (default OUTDIR/figures).",
)
@click.option(
    "--format",
    "formats",
    type=click.Choice(["png", "svg"]),
    multiple=True,
    help="Figure file type (repeatable; default png).",
)
@click.option(
    "--animation",
    type=click.Choice(["gif", "mp4", "none"]),
    default="gif",
    show_default=True,
    help="The animated stick figure (mp4 needs ffmpeg).",
)
@click.option(
    "--max-frames",
    type=click.IntRange(min=2),
    default=300,
    show_default=True,
    help="The animation shows at most this many frames (every k-th of a longer recording).",
)
def plot(
    outdir: Path, out: Path | None, formats: tuple[str, ...], animation: str, max_frames: int
) -> None:
    """Draw figures of the reconstruction in OUTDIR, for papers and slides.

    The demo's figures for any result (each camera's recovered points over its
    detections, the motion sequence, the paper's e_p(t) for affine cameras), the
    reprojection error per keypoint and frame, the singular values, as PNG and/or SVG;
    and motion.gif (or .mp4), the stick figure moving, seen from the front and the side.
    """
    from mvfactor.figures import write_figures

    written, notes = write_figures(
        outdir, out, formats=formats or ("png",), animation=animation, max_frames=max_frames
    )
    for note in notes:
        click.echo(f"Note: {note}.")
    folder = written[0].parent if written else out
    click.echo(f"Wrote {', '.join(p.name for p in written)} to {folder}/.")


# calibrate takes reconstruct's options of the same meaning (one definition of each)
_SHARED_WITH_CALIBRATE = (
    "overwrite",
    "report",
    "min_confidence",
    "input_format",
    "keypoints",
    "person",
    "individual",
    "frame_offsets",
    "fps",
    "image_sizes",
    "distortion",
    "shared_intrinsics",
    "refine_principal_point",
    "accept_poor_calibration",
    "refine_aspect",
    "refine_skew",
    "intrinsics",
    "up",
    "up_axis",
    "known_length",
    "subject_height",
)
calibrate.params.extend(
    next(p for p in reconstruct.params if p.name == name) for name in _SHARED_WITH_CALIBRATE
)

# Every command, and the group itself (`mvfactor --quiet reconstruct ...`), takes
# -q/--quiet and -v/--verbose.
for _command in (cli, *cli.commands.values()):
    _verbosity_options(_command)


def _about(exc: MvfactorError, label: str | os.PathLike[str]) -> MvfactorError:
    """Return the error with the input it concerns before it, unless it names it already.

    A message that starts with ``label`` or a path inside it (``T/poses: no such file or
    folder`` for the label ``T/poses`` or ``T``) keeps its own name: it is not said twice.
    """
    message = str(exc)
    head = message.split(": ", 1)[0] if ": " in message else ""
    where = Path(label)
    if (
        head
        and (Path(head) == where or where in Path(head).parents)
        and (Path(head).exists() or head in {str(where), *map(str, _current_inputs())})
    ):
        return exc
    if isinstance(exc, PoorCalibrationError):  # the verdict goes with the message
        return PoorCalibrationError(f"{label}: {message}", quality=exc.quality)
    return type(exc)(f"{label}: {message}")


def _current_inputs() -> tuple[Path, ...]:
    """Return the command's INPUT paths (none outside a command)."""
    context = click.get_current_context(silent=True)
    inputs = context.params.get("inputs", ()) if context is not None else ()
    return tuple(Path(p) for p in inputs or ())


def _fail(message: str, code: int = EXIT_USER_ERROR) -> NoReturn:
    click.echo(f"mvfactor: error: {message}", err=True)
    sys.exit(code)


def main(argv: list[str] | None = None) -> None:
    """Run the command line; user errors exit with code 2 and one line on stderr."""
    from mvfactor import progress

    warnings.showwarning = _show_warning
    previous = progress.mode()
    progress.configure("auto")  # a bar on a terminal, silence in pipes and logs
    try:
        with command_line_spelling():  # messages name options as --person N, not person=N
            code = cli.main(args=argv, prog_name="mvfactor", standalone_mode=False)
    except click.UsageError as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # `mvfactor` alone: the help
            click.echo(exc.format_message())
            sys.exit(0)
        context = f" (see `{exc.ctx.command_path} --help`)" if exc.ctx is not None else ""
        _fail(f"{exc.format_message()}{context}")
    except click.ClickException as exc:
        _fail(exc.format_message())
    except click.exceptions.Abort:
        _fail("interrupted.")
    except (PoorCalibrationError, PoorSyncError) as exc:
        _fail(str(exc), EXIT_POOR_CALIBRATION)
    except MvfactorError as exc:
        _fail(str(exc))
    except KeyboardInterrupt:
        _fail("interrupted.")
    finally:
        progress.configure(previous)
    sys.exit(code if isinstance(code, int) else 0)
