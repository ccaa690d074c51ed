"""One calibration from several trials of the same cameras (``mvfactor calibrate``).

The truth is the simulator's: several short trials of one simulated lab (the same
cameras, ``camera_seed``), each a different part of the motion script (``start_time``).
"""

import json
import os
import warnings

import numpy as np
import pytest

from helpers import assert_user_error, run
from mvfactor import point_error, read_calibration, reconstruct
from mvfactor.calibration.trials import (
    FRAMES_PER_TRIAL,
    TRIAL_GAP,
    calibrate,
    separate_trials,
    stack_trials,
    trial_calibration_frames,
)
from mvfactor.errors import InputError
from mvfactor.evaluate import compare_calibrations
from mvfactor.io import read_points3d, write_tracks
from mvfactor.simulate_lab import simulate_lab
from mvfactor.tracks import Tracks

SIZE = (1088, 1920)
#: the start of each trial in the script: squats, arm raises, stepping, bend and twist
STARTS = (0.0, 5.5, 10.5)


@pytest.fixture(scope="module")
def trials():
    # the camera model the self-calibration fits (no distortion, centred principal
    # points), so what is measured is what more motion brings
    return [
        simulate_lab(
            n_views=4,
            n_points=20,
            n_frames=50,
            noise_px=1.0,
            k1_max=0.0,
            principal_offset=0.0,
            seed=k + 1,
            camera_seed=7,
            start_time=start,
        )
        for k, start in enumerate(STARTS)
    ]


def focal_errors(cameras, truth):
    """Per camera, |focal error| in percent."""
    table = compare_calibrations(cameras, truth).to_dict()["cameras"]
    return np.array([abs(c["focal_error_percent"]) for c in table])


@pytest.fixture(scope="module")
def results(trials):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        single = [reconstruct(t.tracks, camera="perspective", image_size=SIZE) for t in trials]
        joint = calibrate([t.tracks for t in trials], image_size=SIZE)
    return single, joint


def test_the_trials_share_the_cameras_and_differ_in_motion(trials):
    first = trials[0]
    for other in trials[1:]:
        for a, b in zip(first.cameras, other.cameras, strict=True):
            np.testing.assert_array_equal(a.matrix, b.matrix)
            np.testing.assert_array_equal(a.translation, b.translation)
        assert np.abs(other.points3d - first.points3d).max() > 0.1  # metres


def test_more_motion_gives_better_cameras(trials, results):
    single, joint = results
    truth = trials[0].cameras
    alone = [focal_errors(r.cameras, truth).max() for r in single]
    together = focal_errors(joint.cameras, truth).max()
    assert together < 1.0  # percent, the target
    assert together <= min(alone)


def test_each_trial_is_reconstructed_with_the_joint_calibration(trials, results):
    _, joint = results
    for trial in trials:
        result = reconstruct(trial.tracks, calibration=joint.cameras)
        error = point_error(result.points3d, trial.points3d).mean
        assert error < 0.005  # metres, the target
        # what is left is the detections' noise: the true cameras do no better
        truth = reconstruct(trial.tracks, calibration=trial.cameras)
        assert error < 1.05 * point_error(truth.points3d, trial.points3d).mean


def test_the_summary_has_each_trials_residuals(trials, results):
    _, joint = results
    summary = joint.summary()
    assert [t["n_frames"] for t in summary["trials"]] == [50, 50, 50]
    assert [t["frames"] for t in summary["trials"]] == [[0, 49], [50, 99], [100, 149]]
    for entry in summary["trials"]:
        for view, values in entry["reprojection_error"].items():
            # 1 px noise per axis: a median distance of 1.18 px for the true points
            # (2% of detections are gross outliers, which the median ignores)
            assert 0.5 < values["median_px"] < 2.0, (entry["name"], view)
            assert values["rms_px"] >= values["median_px"]
    assert summary["camera_model"] == "perspective"


def test_stack_trials_unites_the_points_by_name():
    a = Tracks(xy=np.ones((2, 3, 2, 2)), views=("L", "R"), points=("p", "q"), fps=30.0)
    b = Tracks(xy=2 * np.ones((2, 4, 2, 2)), views=("L", "R"), points=("q", "r"), fps=30.0)
    stacked, trial = stack_trials([a, b])
    assert stacked.points == ("p", "q", "r")
    assert stacked.n_frames == 7 and stacked.fps == 30.0
    assert trial.tolist() == [0, 0, 0, 1, 1, 1, 1]
    assert np.isnan(stacked.xy[:, 3:, 0]).all() and np.isnan(stacked.xy[:, :3, 2]).all()
    assert (stacked.xy[:, 3:, 1] == 2).all() and (stacked.xy[:, :3, 1] == 1).all()
    other = Tracks(xy=np.ones((2, 3, 2, 2)), views=("R", "L"), points=("p", "q"))
    with pytest.raises(InputError, match=r"^second: views R, L differ from first's L, R"):
        stack_trials([a, other], ["first", "second"])


def test_calibration_frames_are_spread_over_every_trial():
    observed = np.ones((2, 1050, 3), dtype=bool)
    trial = np.repeat([0, 1], [1000, 50])
    frames = trial_calibration_frames(observed, trial, limit=200)
    assert np.count_nonzero(trial[frames] == 1) == 50  # all of the short trial
    assert np.count_nonzero(trial[frames] == 0) == 150
    assert frames[trial[frames] == 0].max() > 900  # spread over the long one
    frames = trial_calibration_frames(observed, trial)
    assert np.count_nonzero(trial[frames] == 0) == FRAMES_PER_TRIAL


def test_junctions_get_empty_frames():
    subset = Tracks(xy=np.ones((2, 5, 1, 2)), views=("L", "R"), points=("p",))
    gapped, kept = separate_trials(subset, np.array([0, 0, 1, 1, 2]))
    assert kept.tolist() == [0, 1, 2 + TRIAL_GAP, 3 + TRIAL_GAP, 4 + 2 * TRIAL_GAP]
    empty = np.setdiff1d(np.arange(gapped.n_frames), kept)
    assert np.isnan(gapped.xy[:, empty]).all()
    np.testing.assert_array_equal(gapped.xy[:, kept], subset.xy)


def test_cli_calibrate_then_reconstruct_a_trial(trials, tmp_path):
    paths = []
    for k, trial in enumerate(trials[:2]):
        paths.append(tmp_path / f"trial{k + 1}.csv")
        write_tracks(paths[-1], trial.tracks)
    out = tmp_path / "calib"
    process = run(tmp_path, "calibrate", *paths, "--image-size", *SIZE, "-o", out)
    assert process.returncode == 0, process.stderr
    assert "trial1.csv (50 frames): median px" in process.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["trials"]) == 2
    cameras = read_calibration(out / "calibration.toml")
    assert focal_errors(cameras, trials[0].cameras).max() < 2.0
    again = run(tmp_path, "reconstruct", paths[0], "--calibration", out / "calibration.toml",
                "-o", tmp_path / "again")  # fmt: skip
    assert again.returncode == 0, again.stderr
    # the trial's 3-D with the new calibration, against the simulator's (measured: 3.66 mm,
    # as with the true cameras)
    points = read_points3d(tmp_path / "again" / "points3d.csv")
    assert points.points == trials[0].tracks.points
    error = point_error(points.xyz, trials[0].points3d).mean
    assert error < 0.005  # metres, after the points' similarity
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        truth = reconstruct(trials[0].tracks, calibration=trials[0].cameras)
    assert error < 1.1 * point_error(truth.points3d, trials[0].points3d).mean


def test_cli_evaluate_compares_a_calibrate_folder_over_every_trial(trials, tmp_path):
    """`evaluate` of a calibrate folder re-reads every trial (it said "cannot tell which
    detections were used"): the 3-D of both trials is compared, frames numbered over the
    trials as in its points3d.csv, against the detections triangulated with the true
    cameras."""
    from mvfactor.io.calibration import write_calibration

    paths = []
    for k, trial in enumerate(trials[:2]):
        paths.append(tmp_path / f"trial{k + 1}.csv")
        write_tracks(paths[-1], trial.tracks)
    truth = tmp_path / "truth.toml"
    write_calibration(truth, trials[0].cameras)
    out = tmp_path / "calib"
    process = run(tmp_path, "calibrate", *paths, "--image-size", *SIZE, "-o", out)
    assert process.returncode == 0, process.stderr
    process = run(tmp_path, "evaluate", out, "--reference-calibration", truth)
    assert process.returncode == 0, process.stderr
    evaluation = json.loads((out / "evaluation.json").read_text())
    own = evaluation["points_after_own_similarity"]
    # every point of both trials (2 x 50 frames x 20 points, all seen here) is compared
    assert own["n_pairs"] == 2 * 50 * 20
    assert own["mean"] < 0.005  # metres: the joint calibration is close to the truth
    focal = [abs(c["focal_error_percent"]) for c in evaluation["cameras"]["cameras"]]
    assert max(focal) < 2.0


def test_cli_calibrate_refuses_trials_of_other_cameras(trials, tmp_path):
    first = tmp_path / "first.csv"
    write_tracks(first, trials[0].tracks)
    tracks = trials[1].tracks
    swapped = Tracks(
        xy=tracks.xy[[1, 0, 2, 3]],
        confidence=tracks.confidence[[1, 0, 2, 3]],
        views=tuple(tracks.views[i] for i in (1, 0, 2, 3)),
        points=tracks.points,
    )
    second = tmp_path / "second.csv"
    write_tracks(second, swapped)
    out = tmp_path / "c"
    process = run(tmp_path, "calibrate", first, second, "--image-size", *SIZE, "-o", out)
    line = assert_user_error(process, "second.csv", "cam2, cam1, cam3, cam4", "cam1, cam2")
    assert "same cameras" in line
    assert not out.exists()


def test_the_junction_of_two_trials_is_not_taken_for_motion(trials):
    # the robust start withholds two-view points that jump off their trajectory; the
    # jump from the last frame of one trial to the first of the next is no such jump
    stacked, trial = stack_trials([t.tracks for t in trials])
    near = np.zeros(len(trial), dtype=bool)
    for junction in np.flatnonzero(np.diff(trial)) + 1:
        near[junction - 2 : junction + 2] = True
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        joined = reconstruct(stacked, robust=True).withheld
        gapped, kept = separate_trials(stacked, trial)
        separated = reconstruct(gapped, robust=True).withheld[kept]
    rate = separated[~near].mean()  # withheld per (frame, point) away from the junctions
    # what a junction adds to that rate: without the gap it looks like jumps (measured
    # +4.4 points in 100), with the gap next to nothing (+0.6)
    joined_excess = joined[near].mean() - rate
    separated_excess = separated[near].mean() - rate
    assert joined_excess > 3 * max(separated_excess, 0.005)


def test_cli_trial_of_one_file_per_camera(shared_data, tmp_path):
    # the sleap-anipose mouse: one SLEAP analysis file per camera, joined by os.pathsep
    mouse = shared_data / "sleap-anipose-mouse"
    files = [
        mouse / name / f"minimal_{name}_proofread.analysis.h5"
        for name in ("back", "mid", "side", "top")
    ]
    out = tmp_path / "calib"
    arguments = (
        "calibrate", "--trial", os.pathsep.join(map(str, files)),
        "--intrinsics", mouse / "calibration.toml", "-o", out,
    )  # fmt: skip
    # this rig's poses are not determined by the mouse (orientation sigmas 3.6-6.2 deg; 10-26
    # deg off the board's after a similarity on the cameras), but its 3-D is: the gate
    # names the loose cameras and keeps the result
    process = run(tmp_path, *arguments)
    assert process.returncode == 0, process.stderr
    assert "do not determine every camera parameter" in process.stderr
    summary = json.loads((out / "summary.json").read_text())
    quality = summary["calibration"]["quality"]
    assert quality["status"] == "good"
    assert all(c["status"] == "not determined" for c in quality["cameras"])
    # the 3-D against the same detections triangulated with the ChArUco board's cameras:
    # 0.69% of the mouse's size measured, 1.3% claimed
    from mvfactor import align_similarity, triangulate
    from mvfactor.io import read_tracks
    from mvfactor.point_uncertainty import subject_size

    tracks = read_tracks(files)
    board = triangulate(tracks, read_calibration(mouse / "calibration.toml"))
    ours = triangulate(tracks, read_calibration(out / "calibration.toml"))
    error = np.linalg.norm(align_similarity(ours, board)(ours) - board, axis=-1)
    percent = 100 * np.nanmedian(error) / subject_size(board)
    assert percent < 2.0
    claimed = summary["points3d"]["uncertainty"]["median_percent_of_size"]
    assert percent / 3 < claimed < 3 * percent
    assert [t["n_frames"] for t in summary["trials"]] == [120]
    assert summary["views"] == [f"minimal_{n}_proofread" for n in ("back", "mid", "side", "top")]
    reference = read_calibration(mouse / "calibration.toml")
    for ours, theirs in zip(read_calibration(out / "calibration.toml"), reference, strict=True):
        np.testing.assert_array_equal(ours.matrix, theirs.matrix)
    # the poses against the board's: as loose as the gate says (measured 10.2-26.4 deg
    # off, at 2.5-4.3 of their sigmas of 3.6-6.2 deg: see the xfail below)
    poses = compare_calibrations(read_calibration(out / "calibration.toml"), reference)
    sigmas = {u["name"]: u["orientation_deg"] for u in summary["calibration"]["uncertainty"]}
    for camera in poses.cameras:
        assert camera.orientation_error > 5.0, camera.name  # really not determined
        assert camera.orientation_error < 5.0 * sigmas[camera.name], camera.name
    # the command line's reconstruction with the new calibration: the same 3-D
    again = tmp_path / "again"
    process = run(tmp_path, "reconstruct", *files, "--calibration", out / "calibration.toml",
                  "-o", again)  # fmt: skip
    assert process.returncode == 0, process.stderr
    written = read_points3d(again / "points3d.csv")
    assert written.points == tracks.points and written.xyz.shape == board.shape
    error = np.linalg.norm(align_similarity(written.xyz, board)(written.xyz) - board, axis=-1)
    assert 100 * np.nanmedian(error) / subject_size(board) < 1.5  # 0.69% measured
    assert np.isfinite(written.xyz[..., 0]).sum() >= 0.99 * np.isfinite(board[..., 0]).sum()
    # no known length: the calibration says its unit is arbitrary (one unit was 398 mm
    # here), and the reconstruction with it claims no metres and writes no TRC
    assert 'units = "arbitrary"' in (out / "calibration.toml").read_text()
    units = json.loads((again / "summary.json").read_text())["units"]
    assert units.startswith("arbitrary") and "m (" not in units
    assert not list(again.glob("*.trc"))


@pytest.mark.xfail(
    strict=True,
    reason="not reached: the mouse trial's orientations are 10.2-26.4 deg off the board's "
    "at sigmas of 3.6-6.2 deg (2.5-4.3 sigma): the pose sigmas of a calibration the data "
    "do not determine understate its error",
)
def test_cli_trial_of_one_file_per_camera_orientations_within_2_sigma(shared_data, tmp_path):
    mouse = shared_data / "sleap-anipose-mouse"
    files = [
        mouse / name / f"minimal_{name}_proofread.analysis.h5"
        for name in ("back", "mid", "side", "top")
    ]
    out = tmp_path / "calib"
    process = run(tmp_path, "calibrate", "--trial", os.pathsep.join(map(str, files)),
                  "--intrinsics", mouse / "calibration.toml", "-o", out)  # fmt: skip
    assert process.returncode == 0, process.stderr
    summary = json.loads((out / "summary.json").read_text())
    sigmas = {u["name"]: u["orientation_deg"] for u in summary["calibration"]["uncertainty"]}
    reference = read_calibration(mouse / "calibration.toml")
    poses = compare_calibrations(read_calibration(out / "calibration.toml"), reference)
    for camera in poses.cameras:
        assert camera.orientation_error <= 2.0 * sigmas[camera.name], camera.name
