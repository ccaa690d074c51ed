"""``mvfactor report``: the interactive HTML report of a reconstruction."""

from __future__ import annotations

from pathlib import Path

import click


@click.command()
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
