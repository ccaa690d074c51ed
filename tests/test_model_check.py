"""The affine model's misfit, said (issue 22, item 6): perspective measured in its residuals.

Labs (the Pose2Sim demo at 3.3-3.7 m, the DANNCE mouse's exact labels) must be told to use
the perspective model; a near-telecentric rig (the DeepFly3D fly, f ~ 16,000 px) and
cameras simulated affine must not.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from mvfactor import reconstruct, simulate
from mvfactor.io import read_tracks
from mvfactor.model_check import MIN_TERM_PX

BALANCING = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
WRONG_MODEL = "affine camera model is the wrong one"


def run(tracks, **options):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = reconstruct(tracks, **options)
    said = [str(w.message) for w in caught if WRONG_MODEL in str(w.message)]
    return result, said


@pytest.mark.parametrize("camera", ["weak-perspective", "orthographic"])
@pytest.mark.parametrize("motion", ["walk", "sit-stand"])
def test_affine_cameras_are_not_told_to_use_perspective(camera, motion):
    sim = simulate(motion, n_views=3, camera=camera, noise_px=1.0, seed=0)
    result, said = run(sim.tracks, camera="weak-perspective")
    assert not said
    effects = result.perspective_effects
    assert not effects["affine_misfits"] and effects["term_rms_px"] < 0.1  # 0.00-0.03 px
    assert result.summary()["perspective_effects"]["affine_misfits"] is False


def test_close_perspective_cameras_are():
    sim = simulate("walk", n_views=3, camera="perspective", noise_px=1.0, seed=0)
    result, said = run(sim.tracks)
    assert len(said) == 1 and "--camera perspective" in said[0]
    effects = result.perspective_effects
    assert effects["affine_misfits"] and effects["term_rms_px"] > MIN_TERM_PX  # 2.7 px
    # removing the term fits better than the affine model alone
    for camera in effects["cameras"]:
        assert camera["after_px"] < camera["residual_px"]


def test_the_demo_is_told(shared_data):
    tracks = read_tracks(shared_data / BALANCING / "pose-associated")
    result, said = run(tracks, min_confidence=0.3)
    assert len(said) == 1 and "--camera perspective" in said[0]
    effects = result.perspective_effects
    assert effects["affine_misfits"] and effects["sign_agreement"] == 1.0
    assert effects["term_rms_px"] > 5.0  # 7.4 px measured; residuals 17-20 px


def test_the_dannce_mouse_is_told(shared_data):
    tracks = read_tracks(shared_data / "dannce-mouse" / "mouse1_label3d_dannce.mat")
    result, said = run(tracks)
    assert len(said) == 1
    effects = result.perspective_effects
    assert effects["term_rms_px"] > 10.0  # 16 px measured, residuals 22-27 px
    # the focal lengths it implies are the right order (the calibration's: 1640-1670 px)
    focal = np.array([c["focal_px"] for c in effects["cameras"]])
    assert np.all(np.abs(focal) > 1000) and np.all(np.abs(focal) < 5000)


def test_the_telecentric_fly_is_not(shared_data):
    tracks = read_tracks(shared_data / "deepfly3d-fly" / "df3d_result.pkl")
    result, said = run(tracks)
    assert not said
    effects = result.perspective_effects
    assert not effects["affine_misfits"] and effects["term_rms_px"] < 1.0  # 0.3 px measured


def test_the_command_line_warns_and_the_summary_says(shared_data, tmp_path):
    from click.testing import CliRunner

    from mvfactor.cli import cli

    out = tmp_path / "out"
    args = ["reconstruct", str(shared_data / BALANCING / "pose-associated"), "-o", str(out)]
    outcome = CliRunner().invoke(cli, [*args, "--min-confidence", "0.3"])
    assert outcome.exit_code == 0, outcome.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["perspective_effects"]["affine_misfits"] is True
    # the depth order the residuals show agrees with the body's handedness, once reflected
    assert summary["perspective_effects"]["depth_order"] == "as the reconstruction's"
    assert summary["world"]["handedness"]["perspective_agrees"] is True


def test_too_few_observations_give_no_verdict():
    from mvfactor.model_check import perspective_effects

    sim = simulate("walk", n_views=3, seed=0)
    result = reconstruct(sim.tracks)
    xy = sim.tracks.xy[:, :1, :4]  # 4 observations per camera: below the 10 it needs
    effects = perspective_effects(xy, result.cameras, result.points3d[:1, :4])
    assert all(c["term_px"] is None for c in effects["cameras"])
    assert effects["affine_misfits"] is False
