"""Nothing lost: an existing output folder is kept unless --overwrite, and a killed run
leaves either the old folder or none, never half of a new one."""

import os
import signal
import subprocess
import sys
import time

import pytest

from helpers import run, tree
from mvfactor import simulate
from mvfactor.io import write_tracks
from mvfactor.simulate_lab import simulate_lab


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    folder = tmp_path_factory.mktemp("small")
    write_tracks(folder / "tracks.csv", simulate("sit-stand", n_views=3, noise_px=0.5).tracks)
    return folder / "tracks.csv"


def snapshot(folder):
    return {
        name: (folder / name).read_bytes() for name in tree(folder) if (folder / name).is_file()
    }


def test_an_existing_output_folder_is_kept_without_overwrite(tmp_path, small):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("my notes")
    process = run(tmp_path, "reconstruct", small, "-o", "out")
    assert process.returncode == 2
    assert "--overwrite" in process.stderr and "out" in process.stderr
    assert snapshot(out) == {"notes.txt": b"my notes"}
    process = run(tmp_path, "simulate", "-o", "out")
    assert process.returncode == 2 and "--overwrite" in process.stderr
    assert snapshot(out) == {"notes.txt": b"my notes"}


def test_overwrite_replaces_the_whole_folder(tmp_path, small):
    out = tmp_path / "out"
    out.mkdir()
    (out / "stale.txt").write_text("from an older run")
    process = run(tmp_path, "reconstruct", small, "-o", "out", "--overwrite")
    assert process.returncode == 0, process.stderr
    names = tree(out)
    assert "stale.txt" not in names and "points3d.csv" in names
    assert [p for p in os.listdir(tmp_path) if p.startswith(".out.")] == []  # no leftovers


def test_an_empty_folder_may_be_used(tmp_path, small):
    (tmp_path / "out").mkdir()
    assert run(tmp_path, "reconstruct", small, "-o", "out").returncode == 0


@pytest.mark.slow
def test_a_killed_reconstruction_leaves_no_partial_output(tmp_path):
    lab = simulate_lab(n_frames=1400, n_points=47, seed=1)
    write_tracks(tmp_path / "lab.csv", lab.tracks)
    out = tmp_path / "out"
    out.mkdir()
    (out / "points3d.csv").write_text("the previous result\n")
    before = snapshot(out)
    command = [sys.executable, "-m", "mvfactor", "reconstruct", "lab.csv", "-o", "out"]
    process = subprocess.Popen(
        [*command, "--overwrite", "--fps", "60", "--output-format", "c3d"],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    staging = None
    deadline = time.monotonic() + 240
    while process.poll() is None and time.monotonic() < deadline:
        partial = [p for p in tmp_path.iterdir() if p.name.startswith(".out.partial-")]
        if partial and any(partial[0].iterdir()):
            staging = partial[0]  # caught while writing: kill it now
            break
        time.sleep(0.005)
    if process.poll() is None:
        process.send_signal(signal.SIGKILL)
    process.wait()
    # the old result is intact, or (if the run finished first) entirely the new one
    if process.returncode == -signal.SIGKILL:
        assert snapshot(out) == before
        assert staging is None or not (out / staging.name).exists()
    else:
        assert "summary.json" in tree(out)
    # the next run clears what the killed one left and writes a complete folder
    finished = subprocess.run(
        [*command, "--overwrite", "--fps", "60"], cwd=tmp_path, capture_output=True, text=True
    )
    assert finished.returncode == 0, finished.stderr
    assert {"points3d.csv", "summary.json", "cameras.json"} <= set(tree(out))
    assert [p for p in os.listdir(tmp_path) if p.startswith(".out.")] == []
