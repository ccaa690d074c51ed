"""Same input, same output: two runs in separate processes write byte-identical files."""

import pytest

from helpers import run, tree
from mvfactor import simulate
from mvfactor.io import write_tracks


@pytest.mark.parametrize(
    "options",
    [
        ["--fps", "10", "--output-format", "c3d", "--output-format", "npz"],
        ["--camera", "perspective", "--image-size", "640", "480", "--fps", "10"],
    ],
    ids=["robust-affine", "perspective"],
)
def test_two_runs_write_the_same_bytes(tmp_path, options):
    sim = simulate("sit-stand", n_views=4, camera="perspective", noise_px=1.0, dropout=0.1)
    write_tracks(tmp_path / "tracks.csv", sim.tracks)
    for out in ("first", "second"):
        process = run(tmp_path, "reconstruct", "tracks.csv", "-o", out, *options)
        assert process.returncode == 0, process.stderr
    files = tree(tmp_path / "first")
    assert files == tree(tmp_path / "second")
    assert "summary.json" in files
    for name in files:
        first = (tmp_path / "first" / name).read_bytes()
        assert first == (tmp_path / "second" / name).read_bytes(), name
