"""The camera model chosen by the data (distortion="auto"), against simulated labs' truth."""

import json

import numpy as np
import pytest

from mvfactor import read_calibration, reconstruct
from mvfactor.calibration import Intrinsics
from mvfactor.cli import main
from mvfactor.errors import InputError
from mvfactor.evaluate import compare_calibrations
from mvfactor.io import write_tracks
from mvfactor.simulate_lab import simulate_lab


def small_lab(**options):
    return simulate_lab(
        n_views=4,
        n_points=20,
        missing=0.0,
        outliers=0.0,
        noise_px=0.2,
        principal_offset=0.0,
        seed=3,
        **options,
    )


def chosen(result):
    model = result.calibration["model"]
    return model["distortion"], model["principal_point"], model["aspect"], model["skew"]


def test_auto_keeps_what_the_lenses_have_and_nothing_else(tmp_path):
    lab = small_lab(n_frames=40)  # k1 only, principal points at the centres
    write_tracks(tmp_path / "lab.csv", lab.tracks)
    width, height = lab.cameras[0].size
    with pytest.raises(SystemExit) as done:
        main(
            [
                "reconstruct",
                str(tmp_path / "lab.csv"),
                "--camera",
                "perspective",
                "--image-size",
                str(width),
                str(height),
                "--distortion",
                "auto",
                "-o",
                str(tmp_path / "out"),
            ]
        )
    assert done.value.code in (0, None)
    model = json.loads((tmp_path / "out" / "summary.json").read_text())["calibration"]["model"]
    assert (model["distortion"], model["principal_point"], model["aspect"], model["skew"]) == (
        "k1",
        False,
        False,
        False,
    )
    steps = {step["step"]: step for step in model["steps"]}
    assert not steps["principal point"]["accepted"]
    cameras = read_calibration(tmp_path / "out" / "calibration.toml")
    comparison = compare_calibrations(cameras, lab.cameras)
    assert comparison.max_focal_error < 0.3  # percent; 0.66 % without k1


def test_auto_finds_tangential_distortion():
    lab = small_lab(n_frames=80, k2_max=0.3, tangential_max=0.005)
    assert np.abs(lab.cameras[0].distortions[2:]).max() > 0.001  # the truth has some
    result = reconstruct(
        lab.tracks, camera="perspective", image_size=lab.cameras[0].size, distortion="auto"
    )
    assert chosen(result) == ("k1k2p1p2", False, False, False)
    comparison = compare_calibrations(result.cameras, lab.cameras)
    assert comparison.max_focal_error < 0.5  # percent; 4 % without distortion
    assert max(c.orientation_error for c in comparison.cameras) < 0.1  # degrees


def test_bad_intrinsics_are_refused():
    with pytest.raises(InputError, match="distortion"):
        Intrinsics(distortion="k1k3")
    with pytest.raises(InputError, match="principal_point"):
        Intrinsics(principal_point="maybe")
