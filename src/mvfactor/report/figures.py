"""Static figures and an animation of any result, for papers and slides (``mvfactor plot``).

:func:`write_figures` reads an output folder of ``mvfactor reconstruct`` and draws, with
matplotlib's Agg backend (no display needed), the demo's figures for that result:

- ``fig2_cameras``: every recovered point as each camera sees it, over the detections
  (the paper's Fig. 2a);
- ``fig2_sequence``: the stick figure at eight frames spread over the recording, seen from
  the front of the world frame (Fig. 2b);
- ``fig3_recovery_error``: the paper's relative recovery error e_p(t) of all PT points in
  camera 1 (as the paper's Fig. 3 and 6), for affine cameras;
- ``reprojection_error``: the reprojection error per keypoint and frame, one panel per
  camera;
- ``singular_values``: the singular values of W;

each as PNG and/or SVG, and ``motion.gif`` (or ``.mp4``, which needs ffmpeg): the stick
figure moving, seen from the front and from the side. Panels that need the detections
are left out (with a note) when the detections cannot be re-read. The files are written
atomically and are the same bytes for the same result (fixed metadata).
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor import progress
from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike, atomic_write
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.io.result_folder import ResultFolder, read_result_folder
from mvfactor.skeletons import skeleton_of_people

__all__ = ["ANIMATIONS", "FIGURE_FORMATS", "write_figures"]

#: ``formats``: the still figures' file types.
FIGURE_FORMATS = ("png", "svg")
#: ``animation``: the animation's file type, or none.
ANIMATIONS = ("gif", "mp4", "none")

FloatArray = NDArray[np.float64]


def _view_axes(result: ResultFolder) -> tuple[int, int, int, bool]:
    """Return (horizontal, vertical, depth, flip) world axes for a front view."""
    world = result.summary.get("world") or {}
    if world.get("up", "none") == "none":  # camera 1's axes, y down
        return 0, 1, 2, True
    if world.get("up_axis") == "z":
        return 0, 2, 1, False
    return 0, 1, 2, False


def _save(fig: Any, path: Path, fmt: str) -> None:
    from matplotlib import rc_context

    metadata: dict[str, Any] = {"Software": None} if fmt == "png" else {"Date": None}
    with rc_context({"svg.hashsalt": "mvfactor"}), atomic_write(path, "wb") as file:
        fig.savefig(file, format=fmt, dpi=150, metadata=metadata)


def _figures(result: ResultFolder) -> tuple[list[tuple[str, Any]], list[str]]:
    from matplotlib.figure import Figure

    from mvfactor.report.data import recovery_error
    from mvfactor.report.plots import (
        plot_error_map,
        plot_recovered_points,
        plot_relative_error,
        plot_singular_values,
        plot_stick_figures,
    )

    figures: list[tuple[str, Any]] = []
    notes: list[str] = []
    n_views = len(result.views)
    reprojected = result.reproject()
    observed = result.tracks.xy if result.tracks is not None else None
    keypoints = (result.summary.get("input") or {}).get("keypoints")
    _, bones = skeleton_of_people(result.points, result.people, keypoints)
    columns = min(n_views, 4)
    rows = math.ceil(n_views / columns)
    fig = Figure(figsize=(3.6 * columns, 4.2 * rows), layout="constrained")
    for v, camera in enumerate(result.cameras):
        size = camera.size if isinstance(camera, CalibratedCamera) else None
        plot_recovered_points(
            reprojected[v],
            observed[v] if observed is not None else None,
            image_size=size,
            ax=fig.add_subplot(rows, columns, v + 1),
            title=f"{result.views[v]}: all recovered points",
        )
    fig.suptitle("Recovered points in each camera (cf. the paper's Fig. 2a)")
    figures.append(("fig2_cameras", fig))

    h, vertical, _, flip = _view_axes(result)
    n_frames = len(result.frames)
    picks = np.linspace(0, n_frames - 1, min(8, n_frames)).round().astype(int).tolist()
    fig = Figure(figsize=(10, 3.8), layout="constrained")
    _, ax = plot_stick_figures(
        result.points3d,
        bones,
        picks,
        axes=(h, vertical),
        flip_vertical=flip,
        ax=fig.add_subplot(),
        title="Part of the motion sequence (cf. the paper's Fig. 2b)"
        + ("" if bones else ": no known skeleton, points only"),
    )
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    # as tall as the figures drawn at equal scale (plus the title), not a fixed height
    fig.set_size_inches(10, min(8.0, 10 * abs(y1 - y0) / max(abs(x1 - x0), 1e-12) + 0.5))
    figures.append(("fig2_sequence", fig))

    ep, why = recovery_error(result, reprojected)
    if ep is not None:
        fig = Figure(figsize=(8, 3.4), layout="constrained")
        plot_relative_error(
            ep,
            ax=fig.add_subplot(),
            title=f"Relative recovery error in {result.views[0]} (cf. the paper's Fig. 3)",
        )
        figures.append(("fig3_recovery_error", fig))
    else:
        notes.append(f"fig3_recovery_error left out: {why}")

    if observed is not None:
        error = np.linalg.norm(observed - reprojected, axis=-1)
        finite = error[np.isfinite(error)]
        top = float(np.percentile(finite, 99)) if finite.size else 1.0
        height = max(2.2, 0.13 * len(result.points) + 0.8)
        fig = Figure(figsize=(9, height * n_views), layout="constrained")
        for v in range(n_views):
            plot_error_map(
                error[v],
                result.points,
                result.frames,
                vmax=top,
                ax=fig.add_subplot(n_views, 1, v + 1),
                title=result.views[v],
            )
        figures.append(("reprojection_error", fig))
    else:
        notes.append(
            "fig2_cameras without detections and reprojection_error left out: "
            + "; ".join(result.notes)
        )

    singular = result.summary.get("singular_values") or result.summary.get(
        "singular_values_median_over_frames"
    )
    if singular:
        fig = Figure(figsize=(5, 3.4), layout="constrained")
        plot_singular_values(singular[:30], ax=fig.add_subplot(), title="Singular values of W")
        figures.append(("singular_values", fig))
    return figures, notes


def _animation_frames(result: ResultFolder, max_frames: int) -> NDArray[np.intp]:
    n_frames = len(result.frames)
    stride = max(1, math.ceil(n_frames / max_frames))
    return np.arange(0, n_frames, stride)


def _draw_animation(result: ResultFolder, frames: NDArray[np.intp], sink: Any, dpi: int) -> None:
    """Draw the stick figure at each of ``frames`` (front and side views) into ``sink``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    h, vertical, depth, flip = _view_axes(result)
    keypoints = (result.summary.get("input") or {}).get("keypoints")
    _, bones = skeleton_of_people(result.points, result.people, keypoints)
    xyz = result.points3d
    sign = -1.0 if flip else 1.0
    fig = Figure(figsize=(7.2, 4.2), dpi=dpi, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    panels = []
    for slot, (across, label) in enumerate(((h, "front"), (depth, "side"))):
        ax = fig.add_subplot(1, 2, slot + 1)
        values = xyz[..., [across, vertical]].reshape(-1, 2)
        values = values[np.isfinite(values).all(axis=1)]
        low, high = values.min(axis=0), values.max(axis=0)
        pad = 0.08 * float(np.max(high - low) or 1.0)
        ax.set_xlim(low[0] - pad, high[0] + pad)
        vertical_limits = sorted((sign * (low[1] - pad), sign * (high[1] + pad)))
        ax.set_ylim(*vertical_limits)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(label, fontsize=9)
        lines = [ax.plot([], [], color="C0", lw=2)[0] for _ in bones]
        (dots,) = ax.plot([], [], "o", color="C3", ms=3)
        panels.append((across, ax, lines, dots))
    caption = fig.suptitle("")
    with progress.task("drawing the animation", total=len(frames), unit="frames") as bar:
        for t in frames.tolist():
            pose = xyz[t]
            for across, _, lines, dots in panels:
                for line, (a, b) in zip(lines, bones, strict=True):
                    line.set_data(
                        [pose[a, across], pose[b, across]],
                        [sign * pose[a, vertical], sign * pose[b, vertical]],
                    )
                dots.set_data(pose[:, across], sign * pose[:, vertical])
            frame = int(result.frames[t])
            when = f"  t = {frame / result.fps:.2f} s" if result.fps else ""
            caption.set_text(f"frame {frame}{when}")
            canvas.draw()
            # the layout of the first frame holds for all: laying out each costs most
            fig.set_layout_engine("none")
            sink(np.asarray(canvas.buffer_rgba())[..., :3].copy())
            bar.advance()


def _write_gif(result: ResultFolder, path: Path, max_frames: int) -> None:
    from PIL import Image

    frames = _animation_frames(result, max_frames)
    images: list[Any] = []
    _draw_animation(result, frames, lambda rgb: images.append(Image.fromarray(rgb)), dpi=80)
    step = max(1, math.ceil(len(result.frames) / len(frames)))
    rate = (result.fps or 30.0) / step
    duration = max(20, round(1000.0 / rate / 10.0) * 10)  # GIF delays are in 10 ms
    palette = [image.convert("P", palette=Image.Palette.ADAPTIVE, colors=64) for image in images]
    with atomic_write(path, "wb") as file:
        palette[0].save(
            file,
            format="GIF",
            save_all=True,
            append_images=palette[1:],
            duration=duration,
            loop=0,
            optimize=False,
        )


def _check_ffmpeg(path: Path) -> str:
    """Return the ffmpeg program, or raise InputError naming the MP4 that needs it."""
    program = shutil.which("ffmpeg")
    if program is None:
        raise InputError(
            f"{path}: an MP4 needs ffmpeg on the PATH (e.g. apt-get install ffmpeg); "
            "use --animation gif instead."
        )
    return program


def _write_mp4(result: ResultFolder, path: Path, max_frames: int) -> None:
    import subprocess

    program = _check_ffmpeg(path)

    frames = _animation_frames(result, max_frames)
    collected: list[Any] = []
    _draw_animation(result, frames, collected.append, dpi=100)
    step = max(1, math.ceil(len(result.frames) / len(frames)))
    rate = (result.fps or 30.0) / step
    height, width, _ = collected[0].shape
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp.mp4")
    command = [
        program,
        "-y",
        "-loglevel",
        "error",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-s",
        f"{width}x{height}",
        "-r",
        f"{rate:g}",
        "-i",
        "-",
        "-vf",
        "pad=ceil(iw/2)*2:ceil(ih/2)*2",
        "-pix_fmt",
        "yuv420p",
        "-c:v",
        "libx264",
        str(temporary),
    ]
    try:
        subprocess.run(command, input=b"".join(f.tobytes() for f in collected), check=True)
        os.replace(temporary, path)
    except (OSError, subprocess.CalledProcessError) as exc:
        raise InputError(f"{path}: ffmpeg could not write the MP4 ({exc}).") from None
    finally:
        if temporary.exists():
            temporary.unlink()


def write_figures(
    folder: PathLike,
    out: PathLike | None = None,
    *,
    formats: Sequence[str] = ("png",),
    animation: str = "gif",
    max_frames: int = 300,
    result: ResultFolder | None = None,
) -> tuple[list[Path], list[str]]:
    """Draw the figures (and an animation) of a result folder.

    Parameters
    ----------
    folder : path
        An output folder of ``mvfactor reconstruct``.
    out : path, optional
        Where to write them; default ``folder / "figures"`` (created if needed).
    formats : sequence of {"png", "svg"}
        The still figures' file types.
    animation : {"gif", "mp4", "none"}
        The animation of the stick figure: ``motion.gif``, ``motion.mp4`` (needs ffmpeg)
        or none.
    max_frames : int
        The animation shows at most this many frames (every k-th of a longer recording),
        at the recording's speed.
    result : ResultFolder, optional
        The folder already read.

    Returns
    -------
    paths : list of Path
        The files written.
    notes : list of str
        The figures left out, and why.

    Raises
    ------
    InputError
        An incomplete output folder, an unknown format, or MP4 without ffmpeg.

    """
    unknown = [f for f in formats if f not in FIGURE_FORMATS]
    if unknown or animation not in ANIMATIONS:
        raise InputError(
            f"Expected formats among {', '.join(FIGURE_FORMATS)} and an animation among "
            f"{', '.join(ANIMATIONS)}, got {list(formats)} and {animation!r}."
        )
    result = result if result is not None else read_result_folder(folder)
    if not np.isfinite(result.points3d).any():
        raise InputError(f"{result.folder / 'points3d.csv'}: no 3-D point to draw.")
    target = Path(out) if out is not None else result.folder / "figures"
    if animation == "mp4":  # before anything is written
        _check_ffmpeg(target / "motion.mp4")
    target.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    with progress.task("drawing the figures"):
        figures, notes = _figures(result)
        for name, fig in figures:
            for fmt in dict.fromkeys(formats):
                path = target / f"{name}.{fmt}"
                _save(fig, path, fmt)
                written.append(path)
    if animation != "none":
        path = target / f"motion.{animation}"
        if animation == "gif":
            _write_gif(result, path, max_frames)
        else:
            _write_mp4(result, path, max_frames)
        written.append(path)
    return written, notes
