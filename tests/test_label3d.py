"""Label3D / DANNCE .mat files: a small one written by hand, MATLAB's conventions applied."""

import numpy as np
import pytest
from scipy.io import savemat
from scipy.spatial.transform import Rotation

from mvfactor.errors import InputError
from mvfactor.io import read_tracks
from mvfactor.io.label3d import read_label3d_calibration


def matlab_pixels(world, k, r, t, radial, tangential):
    """MATLAB's projection, 1-based pixels: row vectors, x_cam = X r + t, [u v 1] = [x y 1] K."""
    local = world @ r + t
    x, y = local[..., 0] / local[..., 2], local[..., 1] / local[..., 2]
    r2 = x * x + y * y
    gain = 1 + radial[0] * r2 + radial[1] * r2**2 + radial[2] * r2**3
    p1, p2 = tangential
    xd = x * gain + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * gain + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    ones = np.ones_like(xd)
    return (np.stack([xd, yd, ones], axis=-1) @ k)[..., :2]


@pytest.fixture
def label3d_file(tmp_path):
    rng = np.random.default_rng(0)
    world = rng.normal(0, 20, (5, 3, 3))  # 5 frames, 3 keypoints, mm
    names = ["CamA", "CamB"]
    params, labels = [], []
    for c in range(2):
        k = np.array([[1600.0 + c, 0, 0], [-5.0, 1610.0, 0], [600.0, 500.0, 1]])
        r = Rotation.from_rotvec([0.1 * c, 0.2, -0.1]).as_matrix().T
        t = np.array([5.0, -3.0, 300.0])
        radial, tangential = np.array([-0.15, 0.9, -2.7]), np.array([-0.001, 0.003])
        xy = matlab_pixels(world, k, r, t, radial, tangential)
        if c == 1:
            xy[2, 1] = np.nan  # not labelled
        params.append({"K": k, "r": r, "t": t, "RDistort": radial, "TDistort": tangential})
        labels.append(
            {
                "data_2d": xy.reshape(5, 6),
                "data_3d": world.reshape(5, 9),
                "data_frame": np.array([3, 10, 11, 40, 41]),
            }
        )
    path = tmp_path / "session_label3d_dannce.mat"
    savemat(
        path,
        {"camnames": np.array(names, dtype=object), "params": params, "labelData": labels},
    )
    return path, world


def test_labels_and_cameras_come_out_in_opencv_conventions(label3d_file):
    path, world = label3d_file
    tracks = read_tracks(path)
    assert tracks.views == ("CamA", "CamB")
    assert tracks.frames.tolist() == [3, 10, 11, 40, 41]
    assert tracks.xy.shape == (2, 5, 3, 2)
    assert np.isnan(tracks.xy[1, 2, 1]).all()
    cameras = read_label3d_calibration(path, (1152, 1024))
    assert cameras[0].matrix[0, 1] == -5.0  # the skew, kept
    assert cameras[0].matrix[0, 2] == 599.0  # 1-based -> 0-based
    assert cameras[0].distortions.tolist() == [-0.15, 0.9, -0.001, 0.003, -2.7]
    for camera, xy in zip(cameras, tracks.xy, strict=True):
        seen = np.isfinite(xy[..., 0])
        np.testing.assert_allclose(camera.project(world)[seen], xy[seen], atol=1e-9)


def test_a_label3d_file_without_labels_is_refused(tmp_path):
    path = tmp_path / "empty.mat"
    savemat(path, {"camnames": np.array(["a"], dtype=object)})
    with pytest.raises(InputError, match="empty.mat: has no `labelData`"):
        read_tracks(path)
    with pytest.raises(InputError, match="one input|every view"):
        read_tracks([path, path], format="label3d")


def test_a_skeleton_in_the_file_names_the_keypoints(label3d_file, tmp_path):
    from scipy.io import loadmat

    path, _ = label3d_file
    assert read_tracks(path).points == ("point0", "point1", "point2")  # no skeleton
    document = {k: v for k, v in loadmat(path).items() if not k.startswith("__")}
    names = np.array(["EarL", "EarR", "Snout"], dtype=object)
    document["skeleton"] = {"joint_names": names, "joints_idx": np.array([[1, 3], [2, 3]])}
    named = tmp_path / "named_label3d_dannce.mat"
    savemat(named, document)
    assert read_tracks(named).points == ("EarL", "EarR", "Snout")
    document["skeleton"] = {"joint_names": names[:2]}  # not one name per keypoint: ignored
    savemat(named, document)
    assert read_tracks(named).points == ("point0", "point1", "point2")
