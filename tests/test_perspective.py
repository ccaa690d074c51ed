"""Perspective self-calibration, known calibrations and the world frame, on simulated labs.

The truth is the simulator's: its pinhole cameras (converted to OpenCV's conventions
here, independently of the code under test) and its 3-D motion in metres, Z up.
"""

import json
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from helpers import run, true_cameras
from mvfactor import (
    point_error,
    read_calibration,
    reconstruct,
    simulate,
    to_world,
    write_calibration,
)
from mvfactor.calibration import (
    PinholeParameters,
    calibration_frames,
    pinhole_from_affine,
)
from mvfactor.calibration.pinhole import observation_jacobian
from mvfactor.errors import DegenerateDataWarning, InputError
from mvfactor.evaluate import compare_calibrations
from mvfactor.io import read_points3d, write_tracks


@pytest.fixture(scope="module")
def lab():
    return simulate("sit-stand", n_views=5, camera="perspective", seed=1)


@pytest.fixture(scope="module")
def noisy_lab():
    return simulate("sit-stand", n_views=5, camera="perspective", noise_px=1.0, seed=2)


def test_the_truth_as_opencv_cameras_makes_the_tracks(lab):
    for camera, xy in zip(true_cameras(lab), lab.tracks.xy, strict=True):
        np.testing.assert_allclose(camera.project(lab.points3d), xy, atol=1e-9)


def test_exact_perspective_data_give_the_true_cameras_and_motion(lab):
    result = reconstruct(lab.tracks, camera="perspective", image_size=(640, 480))
    error = point_error(result.points3d, lab.points3d)  # no mirror allowed
    assert error.relative < 1e-9
    comparison = compare_calibrations(result.cameras, true_cameras(lab))
    assert comparison.max_focal_error < 1e-6  # percent
    assert comparison.max_centre_error < 1e-9
    assert comparison.max_orientation_error < 1e-6
    assert result.calibration["mirror"]["cost_ratio"] > 1e6
    assert max(result.reprojection_rms) < 1e-6


def test_the_mirror_is_resolved_under_noise(noisy_lab):
    result = reconstruct(noisy_lab.tracks, camera="perspective", image_size=(640, 480))
    proper = point_error(result.points3d, noisy_lab.points3d)
    mirrored = point_error(result.points3d, noisy_lab.points3d, allow_reflection=True)
    assert not mirrored.transform.is_reflection
    assert proper.relative == pytest.approx(mirrored.relative)
    assert proper.relative < 0.02
    assert result.calibration["mirror"]["cost_ratio"] > 2.0
    comparison = compare_calibrations(result.cameras, true_cameras(noisy_lab))
    assert comparison.max_focal_error < 5.0  # percent: 1 px of noise in 640 x 480 images
    assert comparison.max_orientation_error < 0.5


def test_weak_perspective_is_worse_than_perspective_on_near_cameras(noisy_lab):
    affine = reconstruct(noisy_lab.tracks, camera="weak-perspective")
    pinhole = reconstruct(noisy_lab.tracks, camera="perspective", image_size=(640, 480))
    affine_error = point_error(affine.points3d, noisy_lab.points3d, allow_reflection=True)
    pinhole_error = point_error(pinhole.points3d, noisy_lab.points3d)
    assert pinhole_error.relative < 0.5 * affine_error.relative


def test_without_the_image_size_a_warning_says_the_principal_point_is_estimated(lab):
    with pytest.warns(DegenerateDataWarning, match="principal points are estimated"):
        result = reconstruct(lab.tracks, camera="perspective")
    assert result.calibration["principal_point_estimated"] is True


def test_a_known_calibration_triangulates_exactly(lab):
    result = reconstruct(lab.tracks, calibration=true_cameras(lab))
    np.testing.assert_allclose(result.points3d, lab.points3d, atol=1e-9)
    assert result.camera_model == "calibrated"
    with pytest.raises(InputError, match="one calibrated camera per view"):
        reconstruct(lab.tracks, calibration=true_cameras(lab)[:3])


def test_the_observation_jacobian_matches_finite_differences():
    rng = np.random.default_rng(0)
    rotations = Rotation.from_rotvec(rng.normal(0, 0.3, (2, 3))).as_matrix()
    cams = PinholeParameters(
        rotations=rotations,
        translations=np.array([[0.1, -0.2, 4.0], [0.3, 0.1, 3.0]]),
        focal=np.array([1500.0, 1700.0]),
        principal=np.array([[500.0, 400.0], [520.0, 390.0]]),
        distortion=np.array(
            [[-0.05, 0.01, 0.002, -0.003, 0.02], [0.03, -0.02, -0.001, 0.004, -0.01]]
        ),
        aspect=np.array([1.004, 0.997]),
        skew=np.array([-0.0035, 0.001]),
    )
    points = rng.normal(0, 0.5, (6, 3))
    view = np.array([0, 1, 0, 1, 0, 1])
    jc, jp = observation_jacobian(
        cams, points, view, n_pp=2, terms=(0, 1, 2, 3, 4), aspect=True, skew=True
    )
    # w (3), t (3), log f, c (2), k1, k2, p1, p2, k3, aspect, skew
    assert jc.shape == (6, 2, 16)

    def pixels(parameters, pts):
        rot_inc, trans, log_f, pp, distortion, aspect, skew = parameters
        moved = PinholeParameters(
            Rotation.from_rotvec(rot_inc).as_matrix() @ cams.rotations,
            trans,
            np.exp(log_f),
            pp,
            distortion,
            aspect,
            skew,
        )
        return moved.project(pts, view)

    base = [
        np.zeros((2, 3)),
        cams.translations,
        np.log(cams.focal)[:, None],
        cams.principal,
        cams.distortion,
        cams.aspect[:, None],
        cams.skew[:, None],
    ]
    columns = [(block, k) for block, part in enumerate(base) for k in range(part.shape[1])]
    h = 1e-6
    for column, (block, k) in enumerate(columns):
        plus, minus = [a.copy() for a in base], [a.copy() for a in base]
        plus[block][:, k] += h
        minus[block][:, k] -= h
        plus[2], minus[2] = plus[2][:, 0], minus[2][:, 0]
        plus[5], minus[5] = plus[5][:, 0], minus[5][:, 0]
        plus[6], minus[6] = plus[6][:, 0], minus[6][:, 0]
        numeric = (pixels(plus, points) - pixels(minus, points)) / (2 * h)
        np.testing.assert_allclose(jc[:, :, column], numeric, rtol=1e-5, atol=1e-4)
    flat = [a[:, 0] if a.shape[1] == 1 else a for a in base]
    for axis in range(3):
        step = np.zeros(3)
        step[axis] = h
        numeric = (pixels(flat, points + step) - pixels(flat, points - step)) / (2 * h)
        np.testing.assert_allclose(jp[:, :, axis], numeric, rtol=1e-5, atol=1e-4)
    # a subset of the terms gives the same columns
    some, _ = observation_jacobian(cams, points, view, n_pp=0, terms=(2, 3))
    np.testing.assert_allclose(some[:, :, 7:9], jc[:, :, 11:13])


def test_the_pinhole_model_projects_as_opencv():
    import cv2

    rng = np.random.default_rng(1)
    cams = PinholeParameters(
        rotations=Rotation.from_rotvec(rng.normal(0, 0.3, (2, 3))).as_matrix(),
        translations=np.array([[0.1, -0.2, 4.0], [0.3, 0.1, 3.0]]),
        focal=np.array([1500.0, 1700.0]),
        principal=np.array([[500.0, 400.0], [520.0, 390.0]]),
        distortion=np.array([[-0.2, 0.1, 0.002, -0.003, -0.05], [0.03, -0.02, 0.0, 0.0, 0.0]]),
        aspect=np.array([1.004, 1.0]),
    )
    points = rng.normal(0, 0.8, (20, 3))
    ours = cams.project(points)
    for f, camera in enumerate(cams.to_cameras(("a", "b"), [(1000, 800)] * 2)):
        expected, _ = cv2.projectPoints(
            points, camera.rotation, camera.translation, camera.matrix, camera.distortions
        )
        np.testing.assert_allclose(ours[f], expected[:, 0], atol=1e-8)
    assert len(cams.to_cameras(("a", "b"), [(1000, 800)] * 2)[1].distortions) == 4


def test_pinhole_from_affine_sees_the_origin_where_the_affine_camera_did():
    rotation = Rotation.from_rotvec([0.1, 0.2, 0.3]).as_matrix()[None]
    start = pinhole_from_affine(
        rotation, np.array([0.5]), np.array([[300.0, 200.0]]), np.array([[320.0, 240.0]]), 800.0
    )
    np.testing.assert_allclose(start.project(np.zeros((1, 3)))[0, 0], [300.0, 200.0])
    assert start.translations[0, 2] == pytest.approx(800.0 / 0.5)  # Z = f0 / s


def test_calibration_frames_spread_over_the_recording():
    observed = np.ones((3, 1000, 5), dtype=bool)
    observed[:, 500:600] = False  # the subject hidden for a while
    frames = calibration_frames(observed, limit=50)
    assert len(frames) <= 50
    assert frames.min() < 30 and frames.max() > 970
    assert not np.any((frames >= 500) & (frames < 600))


def test_to_world_levels_floors_and_scales(lab):
    result = reconstruct(lab.tracks, camera="perspective", image_size=(640, 480))
    names = lab.tracks.points
    a, b = names.index("right_hip"), names.index("right_knee")
    thigh = float(np.linalg.norm(lab.points3d[:, a] - lab.points3d[:, b], axis=-1).mean())
    world = to_world(result, "auto", "z", known_length=("right_hip", "right_knee", thigh))
    # metric, Z up, origin on the floor: the truth up to a rotation about Z and a shift
    error = point_error(world.points3d, lab.points3d)
    assert error.transform.scale == pytest.approx(1.0, rel=1e-6)
    np.testing.assert_allclose(error.transform.rotation[2], [0, 0, 1], atol=1e-6)
    heights = world.points3d[..., 2]
    truth_heights = lab.points3d[..., 2]
    lowest = np.percentile(truth_heights, 0.5)
    np.testing.assert_allclose(heights, truth_heights - lowest, atol=1e-6)
    assert world.units.startswith("m (")
    # the images are unchanged: the cameras moved with the points
    np.testing.assert_allclose(world.reproject(), lab.tracks.xy, atol=1e-6)
    with pytest.raises(InputError, match="Unknown point"):
        to_world(result, known_length=("nose", "right_knee", 0.4))
    with pytest.raises(InputError, match="above 0"):
        to_world(result, known_length=("right_hip", "right_knee", -1.0))


def test_subject_height_gives_roughly_metric_units(lab):
    result = reconstruct(lab.tracks, camera="perspective", image_size=(640, 480))
    world = to_world(result, subject_height=1.7)
    error = point_error(world.points3d, lab.points3d)
    # standing, the points span head top to ankle joints, about 4% short of the stature
    assert error.transform.scale == pytest.approx(1.0, rel=0.06)
    assert error.transform.scale < 1.0


def test_affine_reconstructions_move_to_the_world_too(lab):
    affine = simulate("sit-stand", n_views=4, camera="weak-perspective", seed=3)
    result = reconstruct(affine.tracks, camera="weak-perspective")
    world = to_world(result, up_axis="z")
    np.testing.assert_allclose(world.reproject(), result.reproject(), atol=1e-6)
    error = point_error(world.points3d, affine.points3d, allow_reflection=True)
    # Z up, not down (a mirror in depth would keep the vertical: +1 either way)
    np.testing.assert_allclose(error.transform.rotation[2, 2], 1.0, atol=1e-3)
    head, ankle = affine.tracks.points.index("head"), affine.tracks.points.index("left_ankle")
    assert (world.points3d[:, head, 2] > world.points3d[:, ankle, 2]).all()


def test_cli_perspective_writes_a_calibration_other_tools_read(tmp_path, lab):
    write_tracks(tmp_path / "tracks.csv", lab.tracks)
    process = run(
        tmp_path,
        "reconstruct",
        "tracks.csv",
        "--camera",
        "perspective",
        "--image-size",
        "640",
        "480",
        "--known-length",
        "right_hip",
        "right_knee",
        "0.43",
        "-o",
        "out",
    )
    assert process.returncode == 0, process.stderr
    cameras = read_calibration(tmp_path / "out" / "calibration.toml")
    assert [c.name for c in cameras] == list(lab.tracks.views)
    assert all(c.size == (640, 480) for c in cameras)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["camera_model"] == "perspective"
    # which of the two affine mirror images was kept is the code's to find; that it was the
    # right one shows in the orientations against the truth below; here: clearly
    assert summary["calibration"]["mirror"]["cost_ratio"] > 1.5
    assert len(summary["calibration"]["intrinsics"]) == 5
    assert summary["world"]["scale"]["known_length"] == ["right_hip", "right_knee", 0.43]
    # evaluate against the truth written as a reference calibration
    write_calibration(tmp_path / "truth.toml", true_cameras(lab))
    process = run(tmp_path, "evaluate", "out", "--reference-calibration", "truth.toml")
    assert process.returncode == 0, process.stderr
    evaluation = json.loads((tmp_path / "out" / "evaluation.json").read_text())
    assert evaluation["cameras"]["summary"]["max_abs_focal_error_percent"] < 1e-4
    assert evaluation["cameras"]["summary"]["max_orientation_error_deg"] < 1e-4
    assert evaluation["cameras"]["transform"]["mirrored"] is False
    assert evaluation["points_after_own_similarity"]["mean"] < 1e-6
    # each table's caption above it
    lines = process.stdout.splitlines()
    for caption in ("Aligned by the cameras' transform:", "Aligned by the points' own simil"):
        at = next(n for n, line in enumerate(lines) if line.startswith(caption))
        assert lines[at + 1].split()[:2] == ["points", "pairs"], process.stdout
    assert lines[0].startswith("Cameras against truth.toml") and "focal" in lines[1]
    # --reference-points: the true motion itself, in the truth's world (a TRC)
    from mvfactor.io.trc import write_trc

    write_trc(tmp_path / "truth.trc", lab.points3d, lab.tracks.frames, lab.tracks.points, fps=10.0)
    process = run(tmp_path, "evaluate", "out", "--reference-calibration", "truth.toml",
                  "--reference-points", "truth.trc")  # fmt: skip
    assert process.returncode == 0, process.stderr
    evaluation = json.loads((tmp_path / "out" / "evaluation.json").read_text())
    assert evaluation["reference_points"] == "truth.trc"
    placed = evaluation["points_after_camera_transform"]
    assert placed["n_pairs"] == lab.points3d[..., 0].size and placed["mean"] < 1e-6  # metres
    assert "3-D against truth.trc" in process.stdout
    # and the calibration it wrote triangulates the same tracks again: the same points,
    # in the same world (the file's), which is the truth's shape at 0.43 m hip-knee
    process = run(
        tmp_path, "reconstruct", "tracks.csv", "--calibration", "out/calibration.toml", "-o", "k"
    )
    assert process.returncode == 0, process.stderr
    again = read_points3d(tmp_path / "k" / "points3d.csv")
    first = read_points3d(tmp_path / "out" / "points3d.csv")
    assert again.points == first.points and again.xyz.shape == lab.points3d.shape
    np.testing.assert_allclose(again.xyz, first.xyz, atol=1e-6)  # metres, exact data
    assert point_error(again.xyz, lab.points3d).relative < 1e-6


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--image-size", "640", "480"], "--camera perspective only"),
        (["--camera", "perspective", "--image-size", "1", "2", "--image-size", "3", "4"], "once"),
        (["--known-length", "right_hip", "nose", "0.4"], "Unknown point 'nose'"),
        (["--known-length", "right_hip", "right_knee", "0"], "above 0"),
        (["--subject-height", "-1.7"], "above 0"),
        (["--calibration", "missing.toml"], "missing.toml"),
    ],
)
def test_cli_refuses_bad_perspective_options(tmp_path, lab, options, message):
    write_tracks(tmp_path / "tracks.csv", lab.tracks)
    process = run(tmp_path, "reconstruct", "tracks.csv", "-o", "out", *options)
    assert process.returncode == 2
    assert message in process.stderr
    assert "Traceback" not in process.stderr
    assert not (tmp_path / "out").exists()


def test_evaluate_needs_a_calibration(tmp_path, lab):
    write_tracks(tmp_path / "tracks.csv", lab.tracks)
    assert run(tmp_path, "reconstruct", "tracks.csv", "-o", "out").returncode == 0
    write_calibration(tmp_path / "truth.toml", true_cameras(lab))
    process = run(tmp_path, "evaluate", "out", "--reference-calibration", "truth.toml")
    assert process.returncode == 2
    assert "calibration.toml" in process.stderr


def test_far_cameras_warn_that_perspective_cannot_be_measured():
    far = simulate("walk", n_views=4, camera="weak-perspective", seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DegenerateDataWarning)
        with pytest.raises(DegenerateDataWarning, match="affine limit"):
            # the gate refuses it too (test_calibration_quality); accepted, it warns
            reconstruct(
                far.tracks,
                camera="perspective",
                image_size=(640, 480),
                accept_poor_calibration=True,
            )


def test_exact_lab_data_give_the_true_focal_lengths_and_distortion():
    from mvfactor.simulate_lab import simulate_lab

    lab = simulate_lab(
        n_frames=60, noise_px=0.0, missing=0.0, outliers=0.0, principal_offset=0.0, seed=4
    )
    result = reconstruct(
        lab.tracks, camera="perspective", image_size=lab.cameras[0].size, distortion="k1"
    )
    comparison = compare_calibrations(result.cameras, lab.cameras)
    assert comparison.max_focal_error < 1e-4  # percent
    for ours, truth in zip(result.cameras, lab.cameras, strict=True):
        assert ours.distortions[0] == pytest.approx(truth.distortions[0], abs=1e-6)
    assert point_error(result.points3d, lab.points3d).relative < 1e-7


def test_bone_lengths_and_keypoint_offsets_keep_exact_data_exact(lab):
    from mvfactor.calibration import Intrinsics
    from mvfactor.calibration.perspective import PerspectiveSetup, self_calibrated_reconstruction

    bones = (("right_hip", "right_knee"), ("right_knee", "right_ankle"), ("neck", "head"))
    result = reconstruct(lab.tracks, camera="perspective", image_size=(640, 480), bones=bones)
    assert point_error(result.points3d, lab.points3d).relative < 1e-8
    setup = PerspectiveSetup([(640, 480)] * 5, Intrinsics(keypoint_offsets_px=5.0), ())
    offsets = self_calibrated_reconstruction(lab.tracks, setup)
    assert point_error(offsets.points3d, lab.points3d).relative < 1e-6
    with pytest.raises(InputError, match="Unknown point 'tail'"):
        reconstruct(lab.tracks, camera="perspective", bones=[("tail", "head")])


def test_a_given_calibration_keeps_its_world_unless_up_is_asked_for(tmp_path, lab):
    """--calibration: the points in the file's (the lab's) world, as other tools give them."""
    write_tracks(tmp_path / "tracks.csv", lab.tracks)
    write_calibration(tmp_path / "lab.toml", true_cameras(lab))
    process = run(tmp_path, "reconstruct", "tracks.csv", "--calibration", "lab.toml", "-o", "a")
    assert process.returncode == 0, process.stderr
    kept = read_points3d(tmp_path / "a" / "points3d.csv")
    np.testing.assert_allclose(kept.xyz, lab.points3d, atol=1e-6)  # the truth, as it is
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["world"]["up"] == "none"
    process = run(
        tmp_path, "reconstruct", "tracks.csv", "--calibration", "lab.toml", "--up", "auto",
        "--up-axis", "z", "-o", "b",
    )  # fmt: skip
    assert process.returncode == 0, process.stderr
    levelled = read_points3d(tmp_path / "b" / "points3d.csv").xyz
    # asked for: levelled, the origin on the floor, no longer the lab's origin
    heights = levelled[..., 2]
    assert np.nanpercentile(heights, 0.5) == pytest.approx(0.0, abs=1e-9)
    assert np.abs(levelled - lab.points3d).max() > 0.1
    assert point_error(levelled, lab.points3d).relative < 1e-6  # the same shape


def test_cli_shared_intrinsics_distortion_and_principal_points(tmp_path, lab):
    """--shared-intrinsics --distortion k1k2 --refine-principal-point on exact data: the
    simulator's identical, undistorted cameras come back (one focal, k1 = k2 = 0, their
    principal points)."""
    write_tracks(tmp_path / "tracks.csv", lab.tracks)
    process = run(tmp_path, "reconstruct", "tracks.csv", "--camera", "perspective",
                  "--image-size", "640", "480", "--shared-intrinsics", "--distortion", "k1k2",
                  "--refine-principal-point", "-o", "out")  # fmt: skip
    assert process.returncode == 0, process.stderr
    truth = true_cameras(lab)
    assert len({c.matrix[0, 0] for c in truth}) == 1  # the simulator's cameras are identical
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["calibration"]["principal_point_estimated"] is True
    intrinsics = summary["calibration"]["intrinsics"]
    focal = [item["focal_px"] for item in intrinsics]
    assert max(focal) == min(focal)  # one focal length for all
    assert focal[0] == pytest.approx(truth[0].matrix[0, 0], rel=1e-4)
    for item, camera in zip(intrinsics, truth, strict=True):
        assert abs(item["k1"]) < 1e-4 and abs(item["k2"]) < 1e-4
        np.testing.assert_allclose(item["principal_point_px"], camera.matrix[:2, 2], atol=0.05)
    written = read_calibration(tmp_path / "out" / "calibration.toml")
    assert all(
        c.distortions.shape == (4,) and abs(c.distortions[:2]).max() < 1e-4 for c in written
    )
