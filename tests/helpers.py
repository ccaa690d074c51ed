"""Helpers shared by the tests: running the command line, the simulator's true cameras."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mvfactor import CalibratedCamera


def run(cwd, *args):
    """Run ``python -m mvfactor *args`` in ``cwd``; return the completed process."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    return subprocess.run(
        [sys.executable, "-m", "mvfactor", *map(str, args)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,  # a hang guard only; each run takes well under a few seconds
        check=False,
    )


def tree(folder):
    """Every file and folder under ``folder``, relative to it."""
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*"))


def assert_user_error(process, *phrases):
    """Exit code 2, and stderr is exactly one line 'mvfactor: error: ...' with the phrases."""
    assert "Traceback" not in process.stderr, process.stderr
    assert process.returncode == 2, process.stderr
    lines = process.stderr.splitlines()
    assert len(lines) == 1, process.stderr
    line = lines[0]
    assert line.startswith("mvfactor: error:"), line
    assert line[len("mvfactor: error:") :].strip(), line  # says something
    for phrase in phrases:
        assert phrase in line, (phrase, line)
    return line


def true_cameras(simulation):
    """The simulator's cameras as OpenCV cameras: x_cam = R (X - C) = R X - R C."""
    cameras = []
    for camera in simulation.cameras:
        matrix = np.array(
            [
                [camera.focal, 0.0, camera.principal_point[0]],
                [0.0, camera.focal, camera.principal_point[1]],
                [0.0, 0.0, 1.0],
            ]
        )
        cameras.append(
            CalibratedCamera(
                name=camera.name,
                size=camera.image_size,
                matrix=matrix,
                distortions=np.zeros(4),
                rotation=Rotation.from_matrix(camera.rotation).as_rotvec(),
                translation=-camera.rotation @ camera.position,
            )
        )
    return tuple(cameras)
