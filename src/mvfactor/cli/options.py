"""The option groups several commands share, and the checks of their values.

One definition of each option: ``reconstruct`` and ``calibrate`` take the same
``--overwrite``, ``--report``, ``--min-confidence``, the input options, the
self-calibration options, ``--intrinsics`` and the world options from here, so an
option means the same in both. The decorators go in a command's decorator stack, in
the place its ``--help`` lists them.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from mvfactor.io.load import TRACK_FORMATS
from mvfactor.world import UP_AXES, UP_MODES

#: The camera models of ``--camera``.
CAMERA_CHOICES = ("weak-perspective", "orthographic", "perspective")
#: The distortion models of ``--distortion`` (OpenCV's coefficients), and auto.
DISTORTION_CHOICES = ("none", "k1", "k1k2", "k1k2p1p2", "k1k2p1p2k3", "auto")


def stacked(*options: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """Return one decorator applying ``options`` so that ``--help`` lists them in order."""

    def decorate(function: Any) -> Any:
        for option in reversed(options):
            function = option(function)
        return function

    return decorate


overwrite_option = click.option(
    "--overwrite",
    is_flag=True,
    help="Replace the output folder if it exists (atomically: the old one stays until the "
    "new one is complete).",
)

seed_option = click.option(
    "--seed", type=int, default=0, show_default=True, help="Random seed of the simulation."
)


def noise_option(default: float) -> Any:
    """Return the --noise option of the simulations, with its default in pixels."""
    return click.option(
        "--noise",
        type=click.FloatRange(min=0.0),
        default=default,
        show_default=True,
        help="Pixel noise (standard deviation) added to the simulated tracks.",
    )


report_option = click.option(
    "--report",
    is_flag=True,
    help="Also write OUT/report.html, the interactive report (see `mvfactor report`).",
)

min_confidence_option = click.option(
    "--min-confidence",
    type=click.FloatRange(0.0, 1.0),
    default=0.0,
    show_default=True,
    help="Detections below this confidence count as not seen.",
)


def set_verbosity(ctx: click.Context, param: click.Parameter, value: bool) -> None:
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


def verbosity_options(command: click.Command) -> click.Command:
    """Give a command (or the group) the -q/--quiet and -v/--verbose flags."""
    for flags, text in (
        (("-q", "--quiet"), "Print nothing but warnings and errors; no progress bar."),
        (("-v", "--verbose"), "Print each long step's duration (stderr) instead of a bar."),
    ):
        command.params.append(
            click.Option(
                flags, is_flag=True, expose_value=False, callback=set_verbosity, help=text
            )
        )
    return command


def parse_fps(ctx: click.Context, _param: click.Parameter, values: tuple[str, ...]) -> Any:
    """--fps HZ (every camera) and/or VIEW=HZ (one camera): the plain rate, or None.

    The per-camera rates go to ``ctx.meta["mvfactor.fps_views"]`` (read by
    :func:`mvfactor.cli.reading.read_synchronised`).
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


def per_view_rates() -> dict[str, float]:
    """Return the --fps VIEW=HZ rates of the current command (empty without them)."""
    rates: dict[str, float] = click.get_current_context().meta.get("mvfactor.fps_views", {})
    return rates


def sync_option(function: Any) -> Any:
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


#: The options that say how to read 2-D tracks (reconstruct, calibrate and convert).
input_options = stacked(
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
        callback=parse_fps,
        help="Frame rate, Hz: HZ for every camera, or VIEW=HZ per camera (repeatable; "
        "cameras at other rates are resampled onto the first camera's clock).",
    ),
)

#: The perspective self-calibration's options (reconstruct and calibrate).
self_calibration_options = stacked(
    click.option(
        "--image-size",
        "image_sizes",
        type=(click.IntRange(min=1), click.IntRange(min=1)),
        multiple=True,
        metavar="W H",
        help="Perspective: image width and height in pixels; once for all cameras, or repeated "
        "once per camera in order (--image-size 1088 1920 --image-size 1920 1080 ...). Without "
        "it the principal points are estimated (poorly).",
    ),
    click.option(
        "--distortion",
        type=click.Choice(DISTORTION_CHOICES),
        default="none",
        show_default=True,
        help="Perspective: the distortion coefficients to estimate, named as OpenCV's (k1, k2 "
        "radial, p1, p2 tangential, k3 radial). auto: the data choose the principal points, "
        "distortion, aspect ratio and skew, keeping each only when it lowers the cost "
        "significantly and stays well determined (summary.json: calibration.model).",
    ),
    click.option(
        "--shared-intrinsics/--no-shared-intrinsics",
        default=None,
        callback=lambda _context, _parameter, value: "auto" if value is None else value,
        help="Perspective: one focal length and distortion for all cameras (identical cameras), "
        "or one per camera. Default: shared by cameras of one image size unless one per camera "
        "lowers the cost significantly (summary.json: calibration.model).",
    ),
    click.option(
        "--refine-principal-point",
        is_flag=True,
        help="Perspective: estimate the principal points (default: the image centres).",
    ),
    click.option(
        "--accept-poor-calibration",
        is_flag=True,
        help="Perspective: write a self-calibration the quality gate judges poor (default: exit "
        "3, writing nothing).",
    ),
    click.option(
        "--refine-aspect",
        is_flag=True,
        help="Perspective: estimate the pixel aspect ratio fy/fx (default: square pixels).",
    ),
    click.option(
        "--refine-skew",
        is_flag=True,
        help="Perspective: estimate the skew K[0, 1] (default: 0, as OpenCV's model; MATLAB's "
        "calibrations have it). calibration.toml keeps it in the matrix, but OpenCV-based tools "
        "(anipose, Pose2Sim) ignore K[0, 1].",
    ),
)

intrinsics_option = click.option(
    "--intrinsics",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Perspective: known intrinsics (anipose/Pose2Sim calibration TOML; cameras "
    "matched to the views by name, else by order): its K, distortion and image size are "
    "used, its poses ignored; only the extrinsics are estimated.",
)

#: The world's frame and scale (reconstruct and calibrate).
world_options = stacked(
    click.option(
        "--up",
        type=click.Choice(UP_MODES),
        default="auto",
        show_default=True,
        help="auto: level the world from the cameras (assumed level), origin on the floor "
        "below the subject at the first frame; none: keep the reconstruction's frame (camera "
        "1's axes, or with --calibration the file's world, which is kept unless --up is "
        "given).",
    ),
    click.option(
        "--up-axis",
        type=click.Choice(UP_AXES),
        default="y",
        show_default=True,
        help="The world axis that points up (y: OpenSim; z: most mocap systems).",
    ),
    click.option(
        "--known-length",
        type=(str, str, float),
        default=None,
        metavar="A B METRES",
        help="Metric scale: the mean distance between points A and B over the recording.",
    ),
    click.option(
        "--subject-height",
        type=float,
        default=None,
        metavar="METRES",
        help="Metric scale from the subject's height (rougher than --known-length).",
    ),
)


def image_size(image_sizes: tuple[tuple[int, int], ...], n_views: int | None = None) -> Any:
    """--image-size as reconstruct takes it: None, one (w, h) for all, or one per camera."""
    if not image_sizes:
        return None
    if n_views is not None and len(image_sizes) not in (1, n_views):
        raise click.UsageError(
            f"--image-size: give it once for all cameras or once per camera ({n_views}), "
            f"got {len(image_sizes)}."
        )
    return image_sizes[0] if len(image_sizes) == 1 else list(image_sizes)


def check_scale(known_length: tuple[str, str, float] | None, subject_height: float | None) -> None:
    """Refuse --known-length together with --subject-height."""
    if subject_height is not None and known_length is not None:
        raise click.UsageError("Give --known-length or --subject-height, not both.")


def read_intrinsics(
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


def need_report_library(report: bool) -> None:
    """With --report, check before the work that the report's library (plotly) is there."""
    if report:
        from mvfactor.report import plotly_js_path

        plotly_js_path()


def given(name: str) -> bool:
    """Whether the option ``name`` was given on the command line (not its default)."""
    source = click.get_current_context().get_parameter_source(name)
    return source is click.core.ParameterSource.COMMANDLINE
