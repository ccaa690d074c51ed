"""The camera model chosen by the data (distortion="auto"), against simulated labs' truth."""

import numpy as np
import pytest

from mvfactor import reconstruct
from mvfactor.calibration import Intrinsics
from mvfactor.errors import InputError
from mvfactor.evaluate import compare_calibrations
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


def test_auto_keeps_what_the_lenses_have_and_nothing_else():
    lab = small_lab(n_frames=40)  # k1 only, principal points at the centres
    result = reconstruct(
        lab.tracks, camera="perspective", image_size=lab.cameras[0].size, distortion="auto"
    )
    assert chosen(result) == ("k1", False, False, False)
    comparison = compare_calibrations(result.cameras, lab.cameras)
    assert comparison.max_focal_error < 0.3  # percent; 0.66 % without k1
    steps = {step["step"]: step for step in result.calibration["model"]["steps"]}
    assert not steps["principal point"]["accepted"]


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
