"""``mvfactor plot``: figures of a reconstruction, for papers and slides."""

from __future__ import annotations

from pathlib import Path

import click


@click.command()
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
    from mvfactor.report.figures import write_figures

    written, notes = write_figures(
        outdir, out, formats=formats or ("png",), animation=animation, max_frames=max_frames
    )
    for note in notes:
        click.echo(f"Note: {note}.")
    folder = written[0].parent if written else out
    click.echo(f"Wrote {', '.join(p.name for p in written)} to {folder}/.")
