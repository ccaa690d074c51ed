"""The real Pose2Sim demo (4 lab cameras, OpenPose BODY_25B) through the whole pipeline.

Reads ../shared/data in place; skips when it is absent (a user's clone).
"""

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

from mvfactor import point_error, reconstruct
from mvfactor.io import read_points3d, read_tracks

TRIAL = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
MIN_CONFIDENCE = 0.3


def seen_by_two_views(folder):
    """(frame, keypoint) pairs seen by >= 2 cameras at confidence >= 0.3, from the JSON."""
    counts = np.zeros((100, 25), dtype=int)
    for camera in sorted(folder.iterdir()):
        for t, path in enumerate(sorted(camera.glob("*.json"))):
            people = json.loads(path.read_text())["people"]
            if not people or "pose_keypoints_2d" not in people[0]:
                continue
            values = np.array(people[0]["pose_keypoints_2d"]).reshape(-1, 3)
            counts[t] += (values[:, 2] >= MIN_CONFIDENCE) & (values[:, 2] > 0)
    return counts >= 2


@pytest.fixture(scope="module")
def trial(shared_data):
    return shared_data / TRIAL


@pytest.mark.parametrize("folder", ["pose-associated", "pose"])
def test_every_keypoint_seen_by_two_cameras_is_reconstructed(trial, folder):
    expected = seen_by_two_views(trial / "pose-associated")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tracks = read_tracks(trial / folder, format="openpose")
        result = reconstruct(tracks, camera="weak-perspective", min_confidence=MIN_CONFIDENCE)
    reconstructed = ~np.isnan(result.points3d[..., 0])
    coverage = (reconstructed & expected).sum() / expected.sum()
    assert coverage >= 0.95  # the bar
    assert not (reconstructed & ~expected).any()  # nothing from fewer than two views
    # none silently dropped: each is reconstructed, or withheld (views that disagree)
    assert result.withheld is not None
    np.testing.assert_array_equal(expected, reconstructed | result.withheld)
    robust = result.summary()["robust"]
    assert robust["points_withheld"] == int(result.withheld.sum())
    # every observation of a point seen by 2+ views is counted in one of the classes
    seen = ~np.isnan(tracks.with_min_confidence(MIN_CONFIDENCE).xy[..., 0])
    counted = sum(robust[f"observations_{k}"] for k in ("used", "down_weighted", "rejected"))
    assert counted == int((seen & expected[None]).sum())
    # the reprojection error is that of the used (and down-weighted) observations
    status = result.observation_status
    distance = np.linalg.norm(result.reproject() - tracks.xy, axis=-1)
    used = (status == 1) | (status == 2)
    rms = np.sqrt([np.mean(distance[v][used[v]] ** 2) for v in range(4)])
    np.testing.assert_allclose(result.reprojection_rms, rms, rtol=1e-9)


def test_cli_writes_a_trc_with_every_frame_and_keypoint(trial, tmp_path):
    out = tmp_path / "out"
    process = subprocess.run(
        [
            sys.executable,
            "-m",
            "mvfactor",
            "reconstruct",
            str(trial / "pose-associated"),
            "--format",
            "openpose",
            "--camera",
            "weak-perspective",
            "--min-confidence",
            "0.3",
            "--fps",
            "60",
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert process.returncode == 0, process.stderr
    trc = read_points3d(out / "points3d.trc")
    assert trc.fps == 60.0
    assert trc.xyz.shape == (100, 25, 3)
    assert trc.frames.tolist() == list(range(100))
    assert trc.points[:3] == ("Nose", "LEye", "REye") and "RHeel" in trc.points
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"]["points_reconstructed"] == int(np.isfinite(trc.xyz[..., 0]).sum())
    # metres from average adult proportions (no known length given): against Pose2Sim's
    # triangulation with the wand calibration (a 1.72 m subject) within the stated +-10 %
    # (measured: 5 % too large; the same rule on Pose2Sim's own TRC: 0.2 %)
    assert summary["world"]["scale"].startswith("assumed from average adult proportions")
    reference = read_points3d(trial / "pose-3d" / "S00_P00_T01_BalancingTrial_0-100.trc")
    index = [trc.points.index(name) for name in reference.points]
    alignment = point_error(trc.xyz[:, index], reference.xyz, allow_reflection=True)
    assert 1 / alignment.transform.scale == pytest.approx(1.0, abs=0.10)
    from mvfactor.world import proportion_scale

    assert proportion_scale(reference.xyz, reference.points) == pytest.approx(1.0, abs=0.02)


def test_shape_agrees_with_pose2sims_calibrated_triangulation(trial):
    # Pose2Sim's own 3-D (Qualisys wand calibration) is a reference, not ground truth.
    # The affine model at 3.3-3.7 m is approximate: ../shared/NOTES.md measured ~42 mm.
    reference = read_points3d(trial / "pose-3d" / "S00_P00_T01_BalancingTrial_0-100.trc")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tracks = read_tracks(trial / "pose-associated", format="openpose")
        result = reconstruct(tracks, min_confidence=MIN_CONFIDENCE)
    index = [result.points.index(name) for name in reference.points]
    error = point_error(result.points3d[:, index], reference.xyz, allow_reflection=True)
    assert error.mean < 0.06  # metres (the alignment carries the unknown scale)
    # a wrong correspondence (markers shuffled) is far worse
    shuffled = point_error(result.points3d[:, index[::-1]], reference.xyz, allow_reflection=True)
    assert shuffled.mean > 3 * error.mean


CALIBRATION = "pose2sim-demo/S00_Calibration/Calib_qualisys.toml"


def _self_calibrate(shared_data, out, *options):
    """--camera perspective --image-size 1088 1920 --min-confidence 0.3 [options], evaluated."""
    command = [sys.executable, "-m", "mvfactor", "reconstruct"]
    arguments = [
        *command,
        str(shared_data / TRIAL / "pose-associated"),
        "--format", "openpose", "--camera", "perspective", "--image-size", "1088", "1920",
        "--min-confidence", str(MIN_CONFIDENCE), "--fps", "60", "-o", str(out), *options,
    ]  # fmt: skip
    process = subprocess.run(arguments, capture_output=True, text=True)
    if process.returncode != 0:
        return process
    evaluated = subprocess.run(
        [
            sys.executable,
            "-m",
            "mvfactor",
            "evaluate",
            str(out),
            "--reference-calibration",
            str(shared_data / CALIBRATION),
        ],  # fmt: skip
        capture_output=True,
        text=True,
    )
    assert evaluated.returncode == 0, evaluated.stderr
    return process


@pytest.fixture(scope="module")
def per_camera(shared_data, tmp_path_factory):
    """A focal length per camera (--no-shared-intrinsics): loose focal lengths, a 3-D not."""
    out = tmp_path_factory.mktemp("perspective") / "out"
    return out, _self_calibrate(shared_data, out, "--no-shared-intrinsics")


@pytest.fixture(scope="module")
def self_calibrated(per_camera):
    """The same run, evaluated against the wand calibration, for its numbers."""
    out, process = per_camera
    assert process.returncode == 0, process.stderr
    return out


@pytest.fixture(scope="module")
def default_run(shared_data, tmp_path_factory):
    """The README's lab recipe as a user first types it: no sharing option."""
    out = tmp_path_factory.mktemp("perspective") / "out"
    process = _self_calibrate(shared_data, out)
    assert process.returncode == 0, process.stderr
    return out, process


@pytest.fixture(scope="module")
def shared_focal(shared_data, tmp_path_factory):
    """The four identical Qualisys cameras as such: --shared-intrinsics."""
    out = tmp_path_factory.mktemp("perspective") / "out"
    process = _self_calibrate(shared_data, out, "--shared-intrinsics")
    assert process.returncode == 0, process.stderr
    return out


def test_per_camera_focal_lengths_are_reported_not_determined_not_refused(per_camera):
    """A subject balancing in place: one focal comes out 12% off while fitting well.

    The focal lengths' uncertainty (2.3-4.4% one sigma) says so, but the 3-D is determined:
    exit 0, the loose cameras named on the console and in calibration.toml, the 3-D within
    25 mm of the same detections triangulated with the wand cameras.
    """
    out, process = per_camera
    assert process.returncode == 0, process.stderr
    assert "do not determine every camera parameter" in process.stderr
    assert "focal length" in process.stderr and "mvfactor calibrate" in process.stderr
    summary = json.loads((out / "summary.json").read_text())
    quality = summary["calibration"]["quality"]
    assert quality["status"] == "good"
    loose = [c["name"] for c in quality["cameras"] if c["status"] == "not determined"]
    assert loose and all(c["not_determined"] for c in quality["cameras"] if c["name"] in loose)
    header = (out / "calibration.toml").read_text().splitlines()
    assert any(line.startswith(f"# mvfactor: not determined: {loose[0]}:") for line in header)
    evaluation = json.loads((out / "evaluation.json").read_text())
    assert evaluation["points_after_own_similarity"]["mean"] < 0.025  # metres (20.9 measured)


def test_the_readme_command_is_good_within_its_targets(default_run):
    """Issue 21's target: exit 0, 3-D within 25 mm, every focal within 6%, sigma given."""
    out, _ = default_run
    evaluation = json.loads((out / "evaluation.json").read_text())
    assert evaluation["points_after_own_similarity"]["mean"] < 0.025  # 20.6 mm measured
    # one shared focal length, 1759 px against the wand's 1674-1682 (+4.6 to +5.1%)
    assert evaluation["cameras"]["summary"]["max_abs_focal_error_percent"] < 6.0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["calibration"]["model"]["shared_intrinsics"] is True
    uncertainty = summary["points3d"]["uncertainty"]
    # claimed 16 mm against 17 mm measured (median): within the factor 3 the issue allows
    assert 0.006 < uncertainty["median"] < 0.05
    assert 0.3 < uncertainty["median_percent_of_size"] < 2.0


def test_shared_focal_is_good_and_not_wrong(shared_focal):
    """One focal length for the identical cameras: good, and within the 'wrong' limits."""
    evaluation = json.loads((shared_focal / "evaluation.json").read_text())
    summary = evaluation["cameras"]["summary"]
    assert evaluation["cameras"]["transform"]["mirrored"] is False
    # measured: focal +4.8 to +5.3%, orientation 1.28 deg, centres 3.3 cm
    assert summary["max_abs_focal_error_percent"] < 8.0
    assert summary["max_orientation_error_deg"] < 2.0
    assert summary["max_centre_error"] < 0.10  # metres
    quality = json.loads((shared_focal / "summary.json").read_text())["calibration"]["quality"]
    assert quality["status"] == "good" and quality["reasons"] == []
    assert [c["name"] for c in quality["cameras"]] == ["cam01", "cam02", "cam03", "cam04"]


def test_self_calibration_against_the_qualisys_wand_calibration(self_calibrated):
    """Independent reference: the wand calibration, and the triangulation with it.

    The bounds are what this version reaches (BENCHMARKS.md), with a margin; the issue's
    targets (3%, 10 cm, 1 degree, 10 mm) are not all met yet.
    """
    evaluation = json.loads((self_calibrated / "evaluation.json").read_text())
    summary = evaluation["cameras"]["summary"]
    assert evaluation["cameras"]["transform"]["mirrored"] is False
    assert summary["max_abs_focal_error_percent"] < 15.0
    assert summary["max_centre_error"] < 0.25  # metres
    assert summary["max_orientation_error_deg"] < 2.0
    assert evaluation["points_after_own_similarity"]["mean"] < 0.03  # metres
    run_summary = json.loads((self_calibrated / "summary.json").read_text())
    assert run_summary["calibration"]["mirror"]["cost_ratio"] > 1.5
    focal = [item["focal_px"] for item in run_summary["calibration"]["intrinsics"]]
    assert all(1400 < f < 2100 for f in focal)  # the wand gives 1674-1682 px
    quality = run_summary["calibration"]["quality"]
    assert quality["status"] == "good"  # the 3-D is determined; the cameras are loose
    assert any(c["status"] == "not determined" for c in quality["cameras"])


def test_the_uncertainty_is_of_the_size_of_the_errors_against_the_wand(self_calibrated):
    """Real detections: sigma within a factor of a few of the wand calibration's errors."""
    evaluation = json.loads((self_calibrated / "evaluation.json").read_text())
    run_summary = json.loads((self_calibrated / "summary.json").read_text())
    sigma = run_summary["calibration"]["uncertainty"]
    errors = evaluation["cameras"]["cameras"]
    scale = evaluation["cameras"]["transform"]["scale"]  # result units -> metres
    for item, error in zip(sigma, errors, strict=True):
        assert set(item) == {"name", "focal_px", "focal_percent", "centre", "orientation_deg"}
        assert item["focal_px"] == pytest.approx(item["focal_percent"] / 100 * error["focal_px"])
        # measured: focal 2.3-4.4 %, orientation 0.57-0.67 deg, centre 7-9 cm, against
        # errors of 1.4-11.7 %, 0.3-1.4 deg, 4-16 cm
        assert abs(error["focal_error_percent"]) < 4 * item["focal_percent"]
        assert error["orientation_error_deg"] < 4 * item["orientation_deg"]
        assert error["centre_error"] < 4 * item["centre"] * scale
        assert item["orientation_deg"] < 2.0 and item["focal_percent"] < 10.0


def test_known_calibration_reproduces_pose2sims_triangulation(trial, shared_data, tmp_path):
    """--calibration: our triangulation with the Qualisys cameras against Pose2Sim's TRC."""
    out = tmp_path / "out"
    process = subprocess.run(
        [
            sys.executable,
            "-m",
            "mvfactor",
            "reconstruct",
            str(trial / "pose-associated"),
            "--format",
            "openpose",
            "--calibration",
            str(shared_data / CALIBRATION),
            "--min-confidence",
            str(MIN_CONFIDENCE),
            "--up",
            "none",
            "-o",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert process.returncode == 0, process.stderr
    ours = read_points3d(out / "points3d.csv")
    theirs = read_points3d(next((trial / "pose-3d").glob("*.trc")))
    names = [name for name in theirs.points if name in ours.points]
    assert len(names) >= 20
    a = ours.xyz[:, [ours.points.index(n) for n in names]]
    b = theirs.xyz[: len(a), [theirs.points.index(n) for n in names]]
    # Pose2Sim turns the calibration's Z-up world to OpenSim's Y up: compare up to a
    # rotation and shift, the scale must come out metric (1) by itself
    error = point_error(a, b, allow_reflection=True)
    assert error.transform.scale == pytest.approx(1.0, abs=0.04)  # measured 0.976
    assert error.mean < 0.04  # metres (measured 0.031); Pose2Sim filters and weights its own way
