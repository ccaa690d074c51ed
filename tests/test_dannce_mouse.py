"""The DANNCE mouse (6 cameras, Label3D labels exact for a checkerboard calibration).

Reads ../shared/data in place; skips when it is absent (a user's clone). The labels are
exact reprojections of their 3-D through the file's MATLAB calibration (skew, fx != fy,
principal points off centre, k1 k2 k3 p1 p2), so a self-calibration with that camera
model must recover it; the target is focal within 0.5 %, orientation within 0.5 deg.
"""

from dataclasses import replace

import numpy as np
import pytest
from scipy.io import loadmat

from mvfactor import reconstruct
from mvfactor.evaluate import compare_calibrations
from mvfactor.io import read_tracks
from mvfactor.io.label3d import read_label3d_calibration

SIZE = (1152, 1024)


@pytest.fixture(scope="module")
def mouse(shared_data):
    path = shared_data / "dannce-mouse" / "mouse1_label3d_dannce.mat"
    return path, read_tracks(path), read_label3d_calibration(path, SIZE)


def test_the_reference_reprojects_the_labels_exactly(mouse):
    path, tracks, cameras = mouse
    labels = loadmat(path, simplify_cells=True)["labelData"]
    assert tracks.xy.shape == (6, 81, 22, 2)
    for camera, xy, label in zip(cameras, tracks.xy, labels, strict=True):
        world = label["data_3d"].reshape(-1, 22, 3)
        error = np.linalg.norm(camera.project(world) - xy, axis=-1)
        assert np.nanmax(error) < 1e-6  # pixels: the 1-based pixels converted right
        assert np.isfinite(error).sum() > 1500


def test_both_sessions_share_the_calibration(mouse, shared_data):
    other = read_label3d_calibration(
        shared_data / "dannce-mouse" / "mouse2_label3d_dannce.mat", SIZE
    )
    for a, b in zip(mouse[2], other, strict=True):
        np.testing.assert_array_equal(a.matrix, b.matrix)
        np.testing.assert_array_equal(a.distortions, b.distortions)
        np.testing.assert_array_equal(a.translation, b.translation)


@pytest.fixture(scope="module")
def self_calibrated(mouse):
    _, tracks, cameras = mouse
    # every third labelled frame (27), to keep the test fast: all 81 give the same
    subset = replace(tracks, xy=tracks.xy[:, ::3], frames=tracks.frames[::3])
    result = reconstruct(
        subset,
        camera="perspective",
        image_size=SIZE,
        distortion="k1k2p1p2k3",
        refine_principal_point=True,
        refine_aspect=True,
        refine_skew=True,
    )
    return result, compare_calibrations(result.cameras, cameras), cameras


def test_the_calibration_model_recovers_the_calibration(self_calibrated):
    result, comparison, reference = self_calibrated
    assert comparison.max_focal_error < 0.5  # percent
    assert max(c.orientation_error for c in comparison.cameras) < 0.5  # degrees
    assert comparison.max_principal_point_error < 2.0  # pixels; they are 30-90 px off centre
    assert result.calibration["bundle_adjustment"]["rms_px"] < 0.05
    for ours, truth in zip(result.cameras, reference, strict=True):
        assert ours.matrix[0, 1] == pytest.approx(truth.matrix[0, 1], abs=0.5)  # skew, px
        assert ours.matrix[1, 1] / ours.matrix[0, 0] == pytest.approx(
            truth.matrix[1, 1] / truth.matrix[0, 0], abs=1e-4
        )
