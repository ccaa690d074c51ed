"""mvfactor plot: the demo's figures and an animated stick figure for any result."""

import json
import math
import os
import shutil
import sys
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


def test_the_error_map_tells_missing_from_zero():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from mvfactor.plots import plot_error_map

    errors = np.array([[0.0, np.nan], [5.0, 10.0]])  # (frames, points)
    fig = Figure(figsize=(3, 2), dpi=100)
    canvas = FigureCanvasAgg(fig)
    _, ax = plot_error_map(errors, ["p", "q"], [0, 1], vmax=10.0, ax=fig.add_subplot())
    canvas.draw()
    rgb = np.asarray(canvas.buffer_rgba())[..., :3].astype(float)

    def colour(frame, point):
        x, y = ax.transData.transform((frame, point))
        return rgb[int(round(rgb.shape[0] - y)), int(round(x))]

    zero, missing, largest = colour(0, 0), colour(0, 1), colour(1, 1)
    assert np.linalg.norm(zero - missing) > 70  # grey, not the near-white of 0 px
    assert np.linalg.norm(zero - largest) > 100  # and the scale still runs from 0


def test_the_motion_sequence_fills_its_figure_and_labels_sit_below_the_feet(result, tmp_path):
    from matplotlib.figure import Figure

    from mvfactor.plots import plot_stick_figures
    from mvfactor.simulate import SKELETON_EDGES

    _, simulation = result
    frames = [0, 10, 20, 30]
    _, ax = plot_stick_figures(simulation.points3d, SKELETON_EDGES, frames, axes=(0, 2),
                               flip_vertical=False, ax=Figure().add_subplot())  # fmt: skip
    lowest = np.nanmin(simulation.points3d[frames][..., 2])
    labels = [text for text in ax.texts if text.get_text().startswith("t=")]
    assert [t.get_text() for t in labels] == [f"t={t}" for t in frames]
    assert all(t.get_position()[1] < lowest and t.get_va() == "top" for t in labels)
    assert ax.get_ylim()[0] < min(t.get_position()[1] for t in labels)  # inside the axes
    # the written figure: mostly drawing, not empty bands above and below it
    out, _ = result
    assert run(tmp_path, "plot", out, "-o", tmp_path, "--animation", "none").returncode == 0
    image = np.asarray(Image.open(tmp_path / "fig2_sequence.png").convert("L"))
    inked = (image < 250).any(axis=1)
    rows = np.flatnonzero(inked)
    assert (rows[-1] - rows[0]) > 0.9 * image.shape[0]


def test_the_demo_labels_its_panels_and_makes_every_figure_it_promises(tmp_path, monkeypatch):
    from mvfactor import demo

    titles = {}

    def record(fig, path):
        titles[path.name] = [ax.get_title() for ax in fig.axes if ax.get_title()]

    monkeypatch.setattr(demo, "_save", record)
    demo.run_demo(tmp_path, repeats=1, echo=lambda *_: None)
    # the paper's figures: 2 and 3 for standing up, 5 and 6 for walking
    assert sorted(titles) == [
        "fig2_sit-stand_recovered.png",
        "fig3_sit-stand_errors.png",
        "fig5_walk_recovered.png",
        "fig6_walk_errors.png",
    ]
    panels = [title.split(")")[0] + ")" for title in titles["fig5_walk_recovered.png"]]
    assert panels == ["(a)", "(b)", "(c)", "(d)"]  # three cameras, then the sequence
    assert [t[:3] for t in titles["fig6_walk_errors.png"]] == ["(a)", "(b)"]


def fake_ffmpeg(folder):
    """An ``ffmpeg`` that records its arguments and writes the raw frames it is sent."""
    script = folder / "ffmpeg"
    script.write_text(
        f"#!{sys.executable}\n"
        "import json, sys\n"
        "args = sys.argv[1:]\n"
        "data = sys.stdin.buffer.read()\n"
        "open(args[-1], 'wb').write(data)\n"
        "open(args[-1] + '.args.json', 'w').write(json.dumps(args))\n"
    )
    script.chmod(0o755)
    return script


def test_mp4_sends_every_frame_to_ffmpeg_at_the_recordings_rate(result, tmp_path, monkeypatch):
    out, simulation = result
    real = shutil.which("ffmpeg") is not None
    if not real:  # the contract with ffmpeg, without ffmpeg: a stand-in that records it
        (tmp_path / "bin").mkdir()
        fake_ffmpeg(tmp_path / "bin")
        monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}{os.pathsep}{os.environ['PATH']}")
    process = run(tmp_path, "plot", out, "-o", tmp_path / "fig", "--animation", "mp4",
                  "--format", "png")  # fmt: skip
    assert process.returncode == 0, process.stderr
    movie = tmp_path / "fig" / "motion.mp4"
    assert movie.is_file() and "motion.mp4" in process.stdout
    if real:
        assert movie.read_bytes()[4:8] == b"ftyp"  # an MP4 container
        return
    (recorded,) = (tmp_path / "fig").glob("*.args.json")
    args = json.loads(recorded.read_text())
    width, height = map(int, args[args.index("-s") + 1].split("x"))
    assert args[args.index("-pix_fmt") + 1] == "rgb24" and "libx264" in args
    assert args[args.index("-r") + 1] == "10"  # the recording's 10 Hz
    # every frame (40, under --max-frames), whole
    assert movie.stat().st_size == simulation.tracks.n_frames * width * height * 3
