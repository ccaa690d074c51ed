"""``mvfactor simulate``: simulated tracks of a built-in motion, with the truth beside them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from mvfactor.cli.options import noise_option, overwrite_option, seed_option
from mvfactor.io.atomic import check_output_folder, staged_folder

#: What `mvfactor simulate` writes: the true points, and the cameras (with the units).
SIMULATED_TRUTH, SIMULATED_CAMERAS = "truth.csv", "truth_cameras.json"


@click.command()
@click.option(
    "-o",
    "--out",
    "out",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Output folder: tracks.csv, truth.csv and truth_cameras.json.",
)
@overwrite_option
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
@noise_option(0.0)
@click.option(
    "--dropout",
    type=click.FloatRange(0.0, 1.0, max_open=True),
    default=0.0,
    show_default=True,
    help="Fraction of detections removed at random.",
)
@seed_option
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
    from mvfactor.simulation import simulate as run

    check_output_folder(out, overwrite)
    simulation = run(
        motion, n_views=n_views, camera=camera, noise_px=noise, dropout=dropout, seed=seed
    )
    with staged_folder(out, overwrite) as staging:
        _write_simulation(staging, simulation, motion)
    click.echo(f"Wrote {out / 'tracks.csv'}, truth.csv, truth_cameras.json.")


def _write_simulation(out: Path, simulation: Any, motion: str) -> None:
    from mvfactor.io import write_csv, write_json_atomic, write_points3d_csv

    write_csv(out / "tracks.csv", simulation.tracks)
    write_points3d_csv(
        out / SIMULATED_TRUTH,
        simulation.points3d,
        simulation.tracks.frames,
        simulation.tracks.points,
    )
    write_json_atomic(
        out / SIMULATED_CAMERAS,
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
