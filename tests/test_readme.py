"""The README's own examples, run in order as a new user would type them.

Every ``mvfactor ...`` command of its ``bash`` blocks runs in one fresh folder, in the
README's order (installing and the test suite itself are not rerun). The inputs the
README assumes are laid out there first: the Pose2Sim demo's trial folders and its
Qualisys calibration from ``../shared/data`` (linked, not copied), and a ``tracks.zarr``
written from a simulation. Without the shared data the commands that need them are
skipped, and said so. Then the Python block runs in the same folder, and its numbers
must be those the command line gave for the same data and options.
"""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import SHARED_DATA

README = Path(__file__).resolve().parents[1] / "README.md"
TRIAL = SHARED_DATA / "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
CALIBRATION = SHARED_DATA / "pose2sim-demo/S00_Calibration/Calib_qualisys.toml"
#: Not run: installing, the tests themselves, the benchmarks, and placeholder addresses.
NOT_RUN = ("pip ", "python ", "tcp://host")


def blocks(language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", README.read_text(), re.M | re.S)


def commands() -> list[str]:
    """The README's shell commands in order: continuations joined, comments dropped."""
    found = []
    for block in blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            for part in line.split("#")[0].split("&&"):
                if part.strip():
                    found.append(" ".join(part.split()))
    return found


def inputs_of(arguments: list[str]) -> list[str]:
    """The paths a command reads: the arguments that look like files or folders."""
    paths = []
    skip_next = False
    for argument in arguments:
        if skip_next:
            skip_next = False
            continue
        if argument in ("-o", "--out", "--output"):
            skip_next = True  # written, not read
            continue
        if argument.endswith("/") or re.search(r"\.(csv|toml|zarr|npz)$", argument):
            paths.append(argument)
    return paths


def lay_out_inputs(folder: Path) -> bool:
    """Put the files the README assumes into ``folder``; True when the real data are here."""
    from mvfactor.io.zarr_store import write_tracks_zarr
    from mvfactor.simulate import simulate

    sim = simulate("walk", n_views=3, noise_px=0.5, seed=1)
    n_views, n_frames, n_points = sim.tracks.xy.shape[:3]
    write_tracks_zarr(
        folder / "tracks.zarr",
        (n_views, n_frames, n_points),
        sim.tracks.xy,
        chunk_frames=20,
        views=sim.tracks.views,
        points=sim.tracks.points,
        fps=10.0,
    )
    if not TRIAL.is_dir():
        return False
    for name in ("pose", "pose-associated"):
        (folder / name).symlink_to(TRIAL / name, target_is_directory=True)
    for trial in TRIAL.parent.iterdir():  # the calibrate example's trials
        if trial.is_dir():
            (folder / trial.name).symlink_to(trial, target_is_directory=True)
    (folder / "Calib_qualisys.toml").symlink_to(CALIBRATION)
    return True


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    pytest.importorskip("zarr")
    folder = tmp_path_factory.mktemp("readme")
    real = lay_out_inputs(folder)
    done, skipped = [], []
    for command in commands():
        words = shlex.split(command)
        if command.startswith(NOT_RUN) or " tcp://host" in command:
            continue
        assert words[0] == "mvfactor", command
        missing = [p for p in inputs_of(words[1:]) if not (folder / p).exists()]
        if missing:
            skipped.append((command, missing))
            continue
        process = subprocess.run(
            [sys.executable, "-m", "mvfactor", *words[1:]],
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=600,  # a hang guard only
            check=False,
        )
        assert process.returncode == 0, (command, process.stderr)
        done.append(command)
    return folder, real, done, skipped


def test_the_readme_has_its_examples():
    found = commands()
    assert any(c.startswith("mvfactor demo") for c in found)
    assert sum(c.startswith("mvfactor reconstruct") for c in found) >= 4


def test_every_readme_command_runs_in_order(ran):
    folder, real, done, skipped = ran
    assert "mvfactor demo" in done
    assert any(c.startswith("mvfactor simulate") for c in done)
    if real:
        assert not skipped, skipped  # with the data, every command ran
    else:
        assert skipped  # the Pose2Sim examples, and what reads their results
        assert all("pose" in c or "result" in c for c, _ in skipped)


def test_the_readme_examples_write_distinct_folders():
    """Two examples writing one folder: the second would stop at 'exists and is not empty'."""
    outputs = []
    for command in commands():
        words = shlex.split(command)
        for flag in ("-o", "--out"):
            if flag in words and words[0] == "mvfactor" and words[1] != "plot":
                outputs.append(words[words.index(flag) + 1].rstrip("/"))
    assert len(outputs) == len(set(outputs)), outputs


def test_the_readme_python_gives_the_command_line_numbers(ran, monkeypatch):
    folder, real, _, _ = ran
    if not real:
        pytest.skip(f"the Pose2Sim demo is not here ({TRIAL}); it is in CI")
    (code,) = blocks("python")
    monkeypatch.chdir(folder)
    namespace: dict[str, object] = {}
    exec(compile(code, str(README), "exec"), namespace)  # the README's own text
    summary = json.loads((folder / "result" / "summary.json").read_text())
    cli_rms = [summary["reprojection_error_px"][v]["rms"] for v in summary["views"]]
    result = namespace["result"]
    # the same detections and options give the same fit, to rounding
    np.testing.assert_allclose(result.reprojection_rms, cli_rms, rtol=1e-6)
