"""mvfactor plot: the demo's figures and an animated stick figure for any result."""

import math
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from PIL import Image

from helpers import assert_user_error, run, tree
from mvfactor import simulate
from mvfactor.io import write_csv

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FIGURES = (
    "fig2_cameras",
    "fig2_sequence",
    "fig3_recovery_error",
    "reprojection_error",
    "singular_values",
)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """A simulated walk (40 frames at 10 Hz, 15 points) reconstructed by the CLI."""
    folder = tmp_path_factory.mktemp("plot")
    simulation = simulate("walk", n_views=3, noise_px=0.5, dropout=0.02, seed=1)
    write_csv(folder / "tracks.csv", simulation.tracks)
    process = run(folder, "reconstruct", "tracks.csv", "-o", "out", "--fps", "10")
    assert process.returncode == 0, process.stderr
    return folder / "out", simulation


def test_plot_writes_every_figure_as_png_and_svg_and_a_gif(result, tmp_path):
    out, simulation = result
    process = run(
        tmp_path, "plot", out, "-o", tmp_path / "fig", "--format", "png", "--format", "svg"
    )
    assert process.returncode == 0, process.stderr
    expected = {f"{name}.{ext}" for name in FIGURES for ext in ("png", "svg")} | {"motion.gif"}
    assert set(tree(tmp_path / "fig")) == expected
    for name in FIGURES:
        assert (tmp_path / "fig" / f"{name}.png").read_bytes().startswith(PNG_SIGNATURE)
        root = ET.parse(tmp_path / "fig" / f"{name}.svg").getroot()
        assert root.tag.endswith("svg")
    gif = Image.open(tmp_path / "fig" / "motion.gif")
    assert gif.n_frames == simulation.tracks.n_frames  # 40 frames, under --max-frames
    assert gif.info["duration"] == 100  # ms: the recording's 10 Hz


def test_the_animation_moves_and_draws_the_skeleton(result, tmp_path):
    out, _ = result
    process = run(tmp_path, "plot", out, "-o", tmp_path, "--max-frames", "10")
    assert process.returncode == 0, process.stderr
    gif = Image.open(tmp_path / "motion.gif")
    step = math.ceil(40 / 10)
    assert gif.n_frames == math.ceil(40 / step)
    assert gif.info["duration"] == 1000 * step // 10  # the same speed, fewer frames
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        rgb = np.asarray(gif.convert("RGB"), dtype=float)
        # matplotlib's C0 blue (31, 119, 180): the bones
        blue = np.linalg.norm(rgb - [31, 119, 180], axis=-1) < 40
        assert blue.sum() > 200, k
        frames.append(blue)
    assert (frames[0] != frames[len(frames) // 2]).sum() > 100  # the figure moved


def test_figures_are_the_same_bytes_for_the_same_result(result, tmp_path):
    out, _ = result
    for name in ("a", "b"):
        process = run(tmp_path, "plot", out, "-o", tmp_path / name, "--animation", "none")
        assert process.returncode == 0, process.stderr
    for path in sorted((tmp_path / "a").iterdir()):
        assert path.read_bytes() == (tmp_path / "b" / path.name).read_bytes(), path.name


def test_without_the_detections_the_panels_that_need_them_are_left_out(result, tmp_path):
    out, _ = result
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    summary = (copy / "summary.json").read_text().replace("tracks.csv", "moved.csv")
    (copy / "summary.json").write_text(summary)
    process = run(tmp_path, "plot", copy, "--animation", "none")
    assert process.returncode == 0, process.stderr
    assert "could not be re-read" in process.stdout
    names = set(tree(copy / "figures"))
    assert "reprojection_error.png" not in names and "fig3_recovery_error.png" not in names
    assert {"fig2_cameras.png", "fig2_sequence.png", "singular_values.png"} <= names


def test_a_folder_that_is_not_a_result_is_one_line_and_writes_nothing(tmp_path):
    (tmp_path / "empty").mkdir()
    process = run(tmp_path, "plot", tmp_path / "empty")
    assert_user_error(process, "summary.json", "mvfactor reconstruct")
    assert tree(tmp_path / "empty") == []


@pytest.mark.skipif(shutil.which("ffmpeg") is not None, reason="ffmpeg is installed here")
def test_mp4_without_ffmpeg_says_so_before_writing_anything(result, tmp_path):
    out, _ = result
    process = run(tmp_path, "plot", out, "-o", tmp_path / "fig", "--animation", "mp4")
    assert_user_error(process, "ffmpeg", "--animation gif")
    assert not (tmp_path / "fig").exists()
