"""Known intrinsics (``--intrinsics``): the poses only, K and distortion from a file.

The truth is the simulator's (its cameras and motion) and, on the Pose2Sim demo, the
Qualisys wand calibration.
"""

import json
import tomllib
import warnings
from dataclasses import replace

import numpy as np
import pytest

from helpers import assert_user_error, run
from mvfactor import point_error, read_calibration, reconstruct, write_calibration
from mvfactor.errors import InputError
from mvfactor.evaluate import compare_calibrations
from mvfactor.io import write_tracks
from mvfactor.simulate_lab import simulate_lab


@pytest.fixture(scope="module")
def lab():
    # strong distortion (k1 up to 0.2) and principal points off centre: a model the
    # self-calibration with default options could not fit, but known intrinsics can
    return simulate_lab(
        n_views=4, n_points=20, n_frames=80, noise_px=1.0, k1_max=0.2, principal_offset=40.0
    )


def scrambled_poses(cameras):
    """The cameras with poses that must not matter (all at the origin, unrotated)."""
    return tuple(replace(c, rotation=np.zeros(3), translation=np.zeros(3)) for c in cameras)


def image_gap(ours, reference, points):
    """Per camera, the pixels between where our camera and the reference's see ``points``.

    ``points`` (..., 3) in the reference's world; our cameras are placed in it by the
    similarity compare_calibrations fits. Every part of the camera counts: K, the
    distortion and the pose.
    """
    transform = compare_calibrations(ours, reference).transform
    local = (np.asarray(points) - transform.translation) @ transform.rotation / transform.scale
    return np.array(
        [
            np.linalg.norm(o.project(local) - r.project(points), axis=-1)
            for o, r in zip(ours, reference, strict=True)
        ]
    )


def file_intrinsics(path):
    """Each camera's ``(matrix, distortions, size)`` read from the TOML text itself."""
    with open(path, "rb") as handle:
        sections = tomllib.load(handle)
    return [
        (np.array(c["matrix"]), np.array(c["distortions"]), tuple(c["size"]))
        for c in sections.values()
        if isinstance(c, dict) and "matrix" in c
    ]


def assert_same_intrinsics(path, reference):
    ours, theirs = file_intrinsics(path), file_intrinsics(reference)
    assert len(ours) == len(theirs) > 0
    for (matrix, distortions, size), (k, d, s) in zip(ours, theirs, strict=True):
        np.testing.assert_allclose(matrix, k, rtol=1e-12)
        np.testing.assert_allclose(distortions, d, rtol=1e-12, atol=1e-15)
        assert size == s


@pytest.fixture(scope="module")
def known_result(lab):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return reconstruct(
            lab.tracks, camera="perspective", intrinsics=scrambled_poses(lab.cameras)
        )


def test_known_intrinsics_recover_the_extrinsics(lab, known_result):
    comparison = compare_calibrations(known_result.cameras, lab.cameras)
    cameras = comparison.to_dict()["cameras"]
    assert max(c["orientation_error_deg"] for c in cameras) < 0.1
    # centres in metres after the similarity (the simulated cameras are 3.5 m away)
    assert max(c["centre_error"] for c in cameras) < 0.01
    error = point_error(known_result.points3d, lab.points3d)
    assert error.mean < 0.004  # metres, after the points' similarity
    # the intrinsics are exactly the file's, whatever the adjustment did
    for ours, truth in zip(known_result.cameras, lab.cameras, strict=True):
        np.testing.assert_array_equal(ours.matrix, truth.matrix)
        np.testing.assert_array_equal(ours.distortions, truth.distortions)
        assert ours.size == truth.size
    info = known_result.calibration["known_intrinsics"]
    assert info["matched_by"] == "name"
    # and the whole cameras, distortion included, see the true points where the true
    # cameras do (measured: 0.27-0.69 px median, 0.74 px at most; the same poses without
    # their distortion: up to 1.27 px)
    gap = image_gap(known_result.cameras, lab.cameras, lab.points3d)
    assert np.nanmax(gap) < 1.0


def test_cameras_are_matched_by_name_in_any_order_else_by_order(lab):
    cameras = scrambled_poses(lab.cameras)
    from mvfactor.calibration.known import match_cameras

    matched, how = match_cameras(cameras[::-1], lab.tracks.views)
    assert how == "name" and [c.name for c in matched] == list(lab.tracks.views)
    renamed = tuple(replace(c, name=f"other{k}") for k, c in enumerate(cameras))
    matched, how = match_cameras(renamed, lab.tracks.views)
    assert how == "order" and matched == renamed
    with pytest.raises(InputError, match="per view"):
        match_cameras(renamed[:3], lab.tracks.views)


def test_known_intrinsics_refuse_what_they_fix(lab):
    cameras = scrambled_poses(lab.cameras)
    with pytest.raises(InputError, match="refine_principal_point"):
        reconstruct(
            lab.tracks, camera="perspective", intrinsics=cameras, refine_principal_point=True
        )
    with pytest.raises(InputError, match="image size"):
        reconstruct(lab.tracks, camera="perspective", intrinsics=cameras, image_size=(640, 480))
    with pytest.raises(InputError, match="perspective"):
        reconstruct(lab.tracks, camera="weak-perspective", intrinsics=cameras)


def test_cli_intrinsics_writes_the_files_k_and_says_how_it_matched(lab, tmp_path):
    tracks = tmp_path / "tracks.csv"
    write_tracks(tracks, lab.tracks)
    renamed = tuple(
        replace(c, name=f"cam_{k + 1:02d}") for k, c in enumerate(scrambled_poses(lab.cameras))
    )
    write_calibration(tmp_path / "intrinsics.toml", renamed)
    process = run(
        tmp_path,
        "reconstruct",
        tracks,
        "--camera",
        "perspective",
        "--intrinsics",
        tmp_path / "intrinsics.toml",
        "-o",
        tmp_path / "out",
    )
    assert process.returncode == 0, process.stderr
    assert "matched to the views by order" in process.stdout
    # the file's text, not mvfactor's reading of it: K, distortion and size as given
    assert_same_intrinsics(tmp_path / "out" / "calibration.toml", tmp_path / "intrinsics.toml")
    written = read_calibration(tmp_path / "out" / "calibration.toml")
    for ours, truth in zip(written, lab.cameras, strict=True):
        assert ours.name == truth.name  # the views' names
        np.testing.assert_array_equal(ours.matrix, truth.matrix)
        np.testing.assert_array_equal(ours.distortions, truth.distortions)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["calibration"]["known_intrinsics"]["matched_by"] == "order"
    bad = run(
        tmp_path,
        "reconstruct",
        tracks,
        "--camera",
        "perspective",
        "--intrinsics",
        tmp_path / "intrinsics.toml",
        "--image-size",
        "1920",
        "1088",
        "-o",
        tmp_path / "bad",
    )
    assert_user_error(bad, "1920 x 1088", "1088 x 1920")
    assert not (tmp_path / "bad").exists()


# ------------------------------------------------------------------ the Pose2Sim demo

TRIAL = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
CALIBRATION = "pose2sim-demo/S00_Calibration/Calib_qualisys.toml"


@pytest.fixture(scope="module")
def demo_out(shared_data, tmp_path_factory):
    """The brief's run: the balancing trial with the Qualisys intrinsics, then evaluate."""
    out = tmp_path_factory.mktemp("known") / "out"
    calibration = shared_data / CALIBRATION
    process = run(
        out.parent,
        "reconstruct",
        shared_data / TRIAL / "pose-associated",
        "--format",
        "openpose",
        "--min-confidence",
        "0.3",
        "--camera",
        "perspective",
        "--intrinsics",
        calibration,
        "-o",
        out,
    )
    assert process.returncode == 0, process.stderr
    process = run(out.parent, "evaluate", out, "--reference-calibration", calibration)
    assert process.returncode == 0, process.stderr
    return out


@pytest.fixture(scope="module")
def demo_evaluation(demo_out):
    return json.loads((demo_out / "evaluation.json").read_text())


def test_demo_known_intrinsics_are_the_wands_and_the_poses_near_its(shared_data, demo_out):
    """The K and distortion written are the wand calibration's (its text, not our reading
    of it), and the poses, estimated from the subject, are near the wand's without being
    its: measured orientations 0.37-0.80 deg, centres 2.4-4.7 cm after the similarity."""
    wand = shared_data / CALIBRATION
    assert_same_intrinsics(demo_out / "calibration.toml", wand)
    comparison = compare_calibrations(read_calibration(demo_out / "calibration.toml"),
                                      read_calibration(wand))  # fmt: skip
    for camera in comparison.cameras:
        assert 0.05 < camera.orientation_error < 1.0, camera.name  # degrees
        assert 0.005 < camera.centre_error < 0.05, camera.name  # metres


def test_demo_known_intrinsics_beat_humancalib_on_the_cameras(demo_evaluation):
    cameras = demo_evaluation["cameras"]["cameras"]
    assert all(abs(c["focal_error_percent"]) < 1e-9 for c in cameras)  # the file's
    # HumanCalib: 0.60-1.32 deg and 5.0-6.0 cm; the targets 1 deg and 5 cm
    assert max(c["orientation_error_deg"] for c in cameras) < 1.0
    assert max(c["centre_error"] for c in cameras) < 0.05


def test_demo_known_intrinsics_3d_within_25_mm(demo_evaluation):
    # measured 20.9 mm mean (points' own similarity); HumanCalib 16.1 mm
    assert demo_evaluation["points_after_own_similarity"]["mean"] < 0.025


@pytest.mark.xfail(
    strict=True,
    reason="not reached: 20.9 mm; the detections' own bias pulls the cameras (a bundle "
    "adjustment started from the wand cameras ends at the same place)",
)
def test_demo_known_intrinsics_3d_within_12_mm(demo_evaluation):
    assert demo_evaluation["points_after_own_similarity"]["mean"] < 0.012


def test_cli_intrinsics_needs_the_perspective_model(lab, tmp_path):
    tracks = tmp_path / "tracks.csv"
    write_tracks(tracks, lab.tracks)
    write_calibration(tmp_path / "intrinsics.toml", lab.cameras)
    process = run(
        tmp_path, "reconstruct", tracks, "--intrinsics", tmp_path / "intrinsics.toml",
        "-o", tmp_path / "out",
    )  # fmt: skip
    assert_user_error(process, "--intrinsics", "--camera perspective")
    process = run(
        tmp_path, "reconstruct", tracks, "--camera", "perspective", "--backend", "dask",
        "--intrinsics", tmp_path / "intrinsics.toml", "-o", tmp_path / "out",
    )  # fmt: skip
    assert_user_error(process, "intrinsics", "Dask")
    assert not (tmp_path / "out").exists()
