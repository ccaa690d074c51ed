"""``mvfactor convert``: tracks or 3-D points from one format to another."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import click

from mvfactor.cli.options import input_options
from mvfactor.cli.reading import read_inputs


@click.command()
@click.argument(
    "inputs", metavar="IN...", nargs=-1, required=True, type=click.Path(path_type=Path)
)
@click.argument("output", metavar="OUT", type=click.Path(dir_okay=False, path_type=Path))
@input_options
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
    tracks = read_inputs(inputs, input_format, keypoints, person, individual, frame_offsets, fps)
    write_tracks(output, tracks)
    click.echo(
        f"Wrote {output}: {tracks.n_views} views x {tracks.n_frames} frames x "
        f"{tracks.n_points} points."
    )
