"""``mvfactor demo``: the paper's experiment on the built-in motions."""

from __future__ import annotations

from pathlib import Path

import click

from mvfactor.cli.options import noise_option, seed_option


@click.command()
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
@noise_option(1.0)
@seed_option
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
