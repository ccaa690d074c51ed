"""DeepFly3D result pickles: the shared sample, a pickle written from the simulator, bad files."""

import os
import pickle

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from helpers import run
from mvfactor import simulate
from mvfactor.errors import InputError
from mvfactor.io import read_tracks
from mvfactor.io.deepfly3d import DEEPFLY3D_POINTS, read_deepfly3d, read_deepfly3d_calibration


@pytest.fixture(scope="module")
def sample(shared_data):
    return shared_data / "deepfly3d-fly" / "df3d_result.pkl"


def plain_pickle(path):
    """The sample as Python's own unpickler reads it (trusted: it is the shared sample)."""
    with open(path, "rb") as file:
        return pickle.load(file, encoding="latin1")


def test_the_sample_reads_with_its_cameras_keypoints_and_visibility(sample):
    tracks = read_tracks(sample)  # .pkl -> deepfly3d
    assert tracks.xy.shape == (7, 15, 38, 2)
    assert tracks.views == tuple(f"camera_{c}" for c in range(7))
    # the left side first: DeepFly3D's skeleton_fly.py makes 0-18 "visible_left", seen by
    # its config.py's left_cameras 0-2 (test_handedness checks the side on the 3-D)
    assert tracks.points[:5] == ("LFCoxa", "LFFemur", "LFTibia", "LFTarsus", "LFClaw")
    assert tracks.points[15:19] == ("LAntenna", "LStripe1", "LStripe2", "LStripe3")
    assert tracks.points[19] == "RFCoxa" and tracks.points[-1] == "RStripe3"
    assert tracks.frames.tolist() == list(range(15))
    assert tracks.confidence is None
    seen = ~np.isnan(tracks.xy).any(axis=-1)
    # 3 cameras x 19 keypoints unseen on each side, of 7 x 38: 3/7 exactly
    assert (~seen).sum() * 7 == 3 * seen.size
    left, right = np.arange(38) < 19, np.arange(38) >= 19
    for camera, block in [(0, left), (1, left), (2, left), (3, right | left)]:
        assert seen[camera][:, block].all() and not seen[camera][:, ~block].any()
    for camera in (4, 5, 6):
        assert seen[camera][:, right].all() and not seen[camera][:, ~right].any()
    # x along the 960 px width, y along the 480 px height, as points2d[..., 0] and [..., 1]
    raw = plain_pickle(sample)["points2d"]
    np.testing.assert_array_equal(tracks.xy[seen], raw[seen])
    assert np.nanmax(tracks.xy[..., 0]) == 960.0 and np.nanmax(tracks.xy[..., 1]) == 465.0


def test_the_sample_cameras_project_deepfly3d_own_3d_onto_its_keypoints(sample, shared_data):
    tracks = read_deepfly3d(sample)
    points3d = plain_pickle(sample)["points3d"]  # DeepFly3D's triangulation, (15, 38, 3)
    cameras = read_deepfly3d_calibration(sample)
    assert [c.name for c in cameras] == list(tracks.views)
    assert all(c.size == (960, 480) for c in cameras)
    # the calibration alone (calib.pkl) is the same cameras
    alone = read_deepfly3d_calibration(shared_data / "deepfly3d-fly" / "calib.pkl")
    for camera, other in zip(cameras, alone, strict=True):
        np.testing.assert_array_equal(camera.rotation, other.rotation)
        np.testing.assert_array_equal(camera.translation, other.translation)
    # the keypoints DeepFly3D triangulates in the front camera (skeleton_fly.camera_see_joint)
    front = [2, 3, 4, 7, 8, 9, 15, 21, 22, 23, 26, 27, 28, 34]
    for v, camera in enumerate(cameras):
        pixels = camera.project(points3d.reshape(-1, 3)).reshape(15, 38, 2)
        error = np.linalg.norm(pixels - tracks.xy[v], axis=-1)
        swapped = np.linalg.norm(pixels[..., ::-1] - tracks.xy[v], axis=-1)
        if v == 3:
            assert np.nanmedian(error[:, front]) < 5.0
        else:
            assert np.nanmedian(error) < 5.0  # measured 2.7-3.8 px
        assert np.nanmedian(swapped) > 100.0  # (row, column) is not the file's order


def fly_file(tmp_path, simulation, protocol=pickle.HIGHEST_PROTOCOL):
    """A DeepFly3D-like result written from the simulator: 0, 0 where dropped."""
    points2d = np.nan_to_num(simulation.tracks.xy, nan=0.0)
    document = {"points2d": points2d, "points3d": simulation.points3d, "meta": None}
    for c, camera in enumerate(simulation.cameras):
        document[c] = {
            "R": camera.rotation,
            "tvec": -camera.rotation @ camera.position,
            "intr": np.array(
                [
                    [camera.focal, 0.0, camera.principal_point[0]],
                    [0.0, camera.focal, camera.principal_point[1]],
                    [0.0, 0.0, 1.0],
                ]
            ),
            "distort": np.zeros(5),
        }
    path = tmp_path / "df3d_result_sim.pkl"
    with open(path, "wb") as file:
        pickle.dump(document, file, protocol=protocol)
    return path


@pytest.mark.parametrize("protocol", [2, pickle.HIGHEST_PROTOCOL])
def test_a_pickle_of_simulated_keypoints_reads_back_with_its_gaps(tmp_path, protocol):
    simulation = simulate("walk", n_views=3, camera="perspective", dropout=0.2, seed=3)
    dropped = np.isnan(simulation.tracks.xy).any(axis=-1)
    assert 0 < dropped.sum() < dropped.size
    path = fly_file(tmp_path, simulation, protocol)
    tracks = read_deepfly3d(path, fps=100.0)
    assert tracks.views == ("camera_0", "camera_1", "camera_2")
    assert tracks.points == tuple(f"point{p:02d}" for p in range(15))  # not 38: no names
    assert tracks.fps == 100.0
    np.testing.assert_array_equal(np.isnan(tracks.xy).any(axis=-1), dropped)
    np.testing.assert_array_equal(tracks.xy[~dropped], simulation.tracks.xy[~dropped])
    # its cameras project the true 3-D onto the simulator's (noise-free) pixels
    cameras = read_deepfly3d_calibration(path, image_size=(640, 480))
    for v, camera in enumerate(cameras):
        pixels = camera.project(simulation.points3d.reshape(-1, 3)).reshape(-1, 15, 2)
        np.testing.assert_allclose(pixels[~dropped[v]], tracks.xy[v][~dropped[v]], atol=1e-6)
        np.testing.assert_allclose(
            Rotation.from_rotvec(camera.rotation).as_matrix(),
            simulation.cameras[v].rotation,
            atol=1e-12,
        )


def write(tmp_path, document, name="df3d_result.pkl"):
    path = tmp_path / name
    path.write_bytes(document if isinstance(document, bytes) else pickle.dumps(document))
    return path


@pytest.mark.parametrize(
    ("document", "phrase"),
    [
        (b"not a pickle at all", "cannot be read as a pickle"),
        (b"", "cannot be read as a pickle"),
        ([1, 2, 3], "holds a list, not a dict"),
        ({"points3d": np.zeros((2, 38, 3))}, "has no `points2d`"),
        ({"points2d": np.zeros((7, 15, 38))}, "has shape (7, 15, 38)"),
        ({"points2d": "text"}, "not an array of numbers"),
        ({"points2d": np.full((2, 3, 4, 2), 0.5)}, "within [0, 1]"),
    ],
)
def test_malformed_files_say_which_file_and_what_was_expected(tmp_path, document, phrase):
    path = write(tmp_path, document)
    with pytest.raises(InputError) as caught:
        read_tracks(path)
    message = str(caught.value)
    assert "\n" not in message
    assert str(path) in message and phrase in message


def test_calibration_errors(tmp_path):
    with pytest.raises(InputError, match="no camera entries"):
        read_deepfly3d_calibration(write(tmp_path, {"points2d": np.ones((1, 1, 1, 2))}))
    camera = {"R": np.eye(3), "tvec": np.zeros(3), "intr": np.eye(3)}
    with pytest.raises(InputError, match="camera 0: lacks R, tvec or intr"):
        read_deepfly3d_calibration(write(tmp_path, {0: {"R": np.eye(3)}}))
    with pytest.raises(InputError, match="camera 1: expected R 3 x 3"):
        read_deepfly3d_calibration(write(tmp_path, {0: camera, 1: {**camera, "tvec": [1, 2]}}))
    with pytest.raises(InputError, match="not a rotation"):
        read_deepfly3d_calibration(write(tmp_path, {0: {**camera, "R": 2 * np.eye(3)}}))


class _RunsACommand:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_a_pickle_that_would_run_code_is_refused_without_running_it(tmp_path):
    marker = tmp_path / "ran"
    document = {"points2d": np.ones((1, 1, 1, 2)), "meta": _RunsACommand(marker)}
    path = write(tmp_path, document)
    for reader in (read_deepfly3d, read_deepfly3d_calibration):
        with pytest.raises(InputError) as caught:
            reader(path)
        message = str(caught.value)
        assert str(path) in message and "system" in message and "refused" in message
    assert not marker.exists()


def test_the_sample_through_the_command_line(tmp_path, sample):
    process = run(tmp_path, "convert", sample, "tracks.csv")
    assert process.returncode == 0, process.stderr
    assert "7 views x 15 frames x 38 points" in process.stdout
    written = read_tracks(tmp_path / "tracks.csv")
    original = read_deepfly3d(sample)
    assert written.views == original.views and set(written.points) == set(DEEPFLY3D_POINTS)
    seen = ~np.isnan(written.xy).any(axis=-1)
    # the CSV lists points in the order it meets them; compare keypoint by keypoint
    order = [written.points.index(p) for p in original.points]
    np.testing.assert_array_equal(seen[:, :, order], ~np.isnan(original.xy).any(axis=-1))
    np.testing.assert_allclose(written.xy[:, :, order], original.xy, equal_nan=True)


def test_the_sample_is_reconstructed_in_one_frame_for_both_sides(sample):
    """Issue 16: cameras 0-2 see one side, 4-6 the other, camera 3 both (nothing else ties)."""
    from mvfactor import reconstruct
    from mvfactor.alignment import align_similarity
    from mvfactor.errors import DegenerateDataWarning
    from mvfactor.robust import DOWN_WEIGHTED, USED

    tracks = read_deepfly3d(sample)
    with pytest.warns(DegenerateDataWarning, match="camera_3"):
        result = reconstruct(tracks, camera="weak-perspective")
    returned = np.isfinite(result.points3d[..., 0])
    assert returned.sum() >= 0.90 * returned.size
    used = np.isin(result.observation_status, (USED, DOWN_WEIGHTED))
    for v, camera in enumerate(result.cameras):
        pixels = result.points3d @ camera.projection.T + camera.offset
        distance = np.linalg.norm(pixels - tracks.xy[v], axis=-1)[used[v]]
        assert used[v].any() and np.median(distance) <= 5.0, (camera.name, np.median(distance))
    # against DeepFly3D's own 3-D: one similarity, mirror allowed; 3.6 % measured, the
    # other mirror image across camera 3 gives 51 %
    truth = plain_pickle(sample)["points3d"]
    similarity = align_similarity(result.points3d, truth, allow_reflection=True)
    error = np.linalg.norm(similarity(result.points3d) - truth, axis=-1)
    size = np.sqrt(np.mean(np.sum((truth - truth.mean(axis=1, keepdims=True)) ** 2, axis=-1)))
    assert np.nanmedian(error) < 0.10 * size, np.nanmedian(error) / size
    (note,) = [a for a in result.ambiguities if a.startswith("placement:")]
    assert "'camera_3'" in note


@pytest.mark.slow
def test_perspective_on_the_sample_is_refused_in_one_line_not_a_traceback(tmp_path, sample):
    """Issue 22: cv2.solvePnPRansac asserted on this sample's start and the program died."""
    process = run(tmp_path, "reconstruct", sample, "--camera", "perspective", "-o", "f1")
    assert "Traceback" not in process.stderr and "cv2.error" not in process.stderr
    # 7 cameras over 15 frames do not determine the pinhole cameras: the gate refuses
    assert process.returncode == 3, process.stderr
    lines = process.stderr.splitlines()
    assert lines[0].startswith("mvfactor: error: ") and "poor self-calibration" in lines[0]
    # the remedy that fits comes first, every further reason on a line of its own
    assert "use the weak-perspective camera model" in lines[0]
    assert all(line.startswith("  also: ") for line in lines[1:-1]), lines
    assert "--accept-poor-calibration" in lines[-1]
    assert not (tmp_path / "f1").exists()
