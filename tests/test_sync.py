"""Synchronisation from the keypoints (mvfactor.sync, --sync auto, --fps VIEW=HZ).

Expectations are independent of the code: hand-computed shifts and interpolations, and
the simulator's true delays (each camera simulated at its own start time).
"""

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

from mvfactor import Tracks
from mvfactor.errors import InputError, InputWarning
from mvfactor.io.multiview import ViewTracks, keep_every_frame, stack_views
from mvfactor.sync import (
    apply_offsets,
    estimate_offsets,
    motion_signals,
    resample_rates,
    whole_frame_offsets,
)
from mvfactor.sync._lab import unsynchronised_lab


def ramp_tracks(n_frames=10, gap=None):
    """Two views, one point moving x = frame number (view 0) and 10 * frame (view 1)."""
    t = np.arange(n_frames, dtype=float)
    xy = np.zeros((2, n_frames, 1, 2))
    xy[0, :, 0, 0] = t
    xy[1, :, 0, 0] = 10 * t
    if gap is not None:
        xy[1, gap, 0] = np.nan
    return Tracks(xy, views=("a", "b"), points=("p",))


def test_whole_frame_shift_copies_samples_and_trims_to_the_common_span():
    tracks = ramp_tracks()
    with pytest.warns(InputWarning, match="share 7 of the 10 frames"):
        out = apply_offsets(tracks, {"b": 3})
    # b started 3 frames late: its frame n is the reference's n + 3
    assert out.frames.tolist() == list(range(3, 10))  # the first camera's numbering
    np.testing.assert_array_equal(out.xy[0, :, 0, 0], np.arange(3, 10))
    np.testing.assert_array_equal(out.xy[1, :, 0, 0], 10 * np.arange(0, 7))


def test_fractional_shift_interpolates_and_never_bridges_a_gap():
    tracks = ramp_tracks(gap=4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        out = apply_offsets(tracks, {"b": 0.25})
    # frame F reads b at F - 0.25: x = 10 * (F - 0.25), except next to the gap at 4
    assert out.frames.tolist() == list(range(1, 10))
    expected = 10 * (np.arange(1, 10) - 0.25)
    expected[[3, 4]] = np.nan  # F = 4 and 5 need b's frame 4
    np.testing.assert_allclose(out.xy[1, :, 0, 0], expected)


def test_offsets_for_unknown_views_or_not_finite_are_refused():
    with pytest.raises(InputError, match="unknown view"):
        apply_offsets(ramp_tracks(), {"c": 1})
    with pytest.raises(InputError, match="finite"):
        apply_offsets(ramp_tracks(), {"b": float("nan")})


def test_a_camera_at_half_the_rate_is_resampled_onto_the_first_cameras_clock():
    # a at 60 Hz sees x = 60 t; b at 30 Hz sees x = 30 t (frame n at n / 30 s)
    n = np.arange(20, dtype=float)
    xy = np.full((2, 20, 1, 2), np.nan)
    xy[0, :, 0] = np.stack([n, n], axis=1)  # x = frame number of a = 60 t
    xy[1, :10, 0] = np.stack([n[:10], n[:10]], axis=1)  # x = frame number of b = 30 t
    tracks = Tracks(xy, views=("a", "b"), points=("p",))
    out = resample_rates(tracks, {"a": 60.0, "b": 30.0})
    assert out.fps == 60.0
    assert out.frames.tolist() == list(range(0, 19))  # b's last frame 9 is at a's 18
    np.testing.assert_allclose(out.xy[1, :, 0, 0], np.arange(19) / 2)
    with pytest.raises(InputError, match="unknown view"):
        resample_rates(tracks, {"z": 30.0})


def test_keep_every_frame_stacks_without_trimming():
    def view(name, frames):
        frames = np.asarray(frames)
        xy = np.ones((frames.size, 1, 2))
        return ViewTracks(name, xy, None, frames, ("p",), name)

    views = [view("a", range(0, 10)), view("b", range(0, 6))]
    with pytest.warns(InputWarning):
        assert stack_views(views).n_frames == 6
    with keep_every_frame():
        every = stack_views(views)
    assert every.frames.tolist() == list(range(10))
    assert np.isnan(every.xy[1, 6:]).all()


def test_motion_signals_peak_together_in_all_cameras():
    lab, _ = unsynchronised_lab([0, 0, 0], n_frames=120, fps=50.0, seed=4)
    signals = motion_signals(lab.tracks)
    assert signals.shape == (3, 120)
    corr = np.corrcoef(signals[:, 3:-3])
    assert corr[0, 1] > 0.5 and corr[0, 2] > 0.5


@pytest.mark.parametrize("seed", [1, 2])
def test_whole_frame_offsets_are_recovered_exactly_in_the_simulated_lab(seed):
    delays = [0, 7, 2, 12] if seed == 1 else [0, -5, 9, 3]
    _, late = unsynchronised_lab(delays, n_frames=200, fps=50.0, seed=seed, start_time=1.0)
    found = whole_frame_offsets(late.tracks, max_lag=15)
    assert list(found.values()) == delays


def test_offsets_given_by_hand_are_kept():
    _, late = unsynchronised_lab([0, 7, 2, 12], n_frames=200, fps=50.0, seed=1, start_time=1.0)
    estimate = estimate_offsets(late.tracks, fixed={"cam3": 2.0}, subframe=False, max_lag=15)
    assert estimate.offsets_frames["cam2"] == 7.0 and estimate.offsets_frames["cam4"] == 12.0
    assert estimate.fixed == ("cam3",) and estimate.uncertainty_frames["cam3"] == 0.0
    # a value given by hand is kept even where the keypoints say otherwise
    wrong = estimate_offsets(late.tracks, fixed={"cam3": 4.0}, subframe=False, max_lag=15)
    assert wrong.offsets_frames["cam3"] == 4.0
    summary = estimate.summary()
    assert set(summary) >= {"offsets_frames", "uncertainty_frames", "method"}
    json.dumps(summary)


@pytest.mark.slow
def test_subframe_offsets_within_a_tenth_of_a_frame_in_the_simulated_lab():
    delays = [0.0, 0.35, 0.8, 0.15]
    _, late = unsynchronised_lab(delays, n_frames=150, fps=50.0, seed=1)
    estimate = estimate_offsets(
        late.tracks, max_lag=3, camera="perspective", image_size=(1088, 1920)
    )
    found = [estimate.offsets_frames[view] for view in late.tracks.views]
    np.testing.assert_allclose(found, delays, atol=0.1)


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "mvfactor", *args], capture_output=True, text=True, check=False
    )


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--fps", "cam2=fast", "expected a positive frame rate"),
        ("--fps", "-3", "expected a positive frame rate"),
        ("--sync", "sometimes", "sometimes"),
    ],
)
def test_bad_fps_or_sync_values_give_one_line_errors(tmp_path, option, value, message):
    process = _cli("reconstruct", str(tmp_path), option, value, "-o", str(tmp_path / "out"))
    assert process.returncode == 2
    lines = [line for line in process.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0], process.stderr


def test_cli_sync_auto_writes_the_offsets_to_summary_json(tmp_path):
    _, late = unsynchronised_lab([0, 4, 9], n_frames=120, fps=50.0, seed=5, start_time=1.0)
    path = tmp_path / "tracks.npz"
    np.savez(path, tracks=late.tracks.xy)
    process = _cli(
        "reconstruct",
        str(path),
        "--sync",
        "auto",
        "--fps",
        "50",
        "--report",
        "-o",
        str(tmp_path / "out"),
    )
    assert process.returncode == 0, process.stderr
    assert "Sync: time offsets" in process.stdout
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    offsets = summary["sync"]["offsets_frames"]
    np.testing.assert_allclose(list(offsets.values()), [0, 4, 9], atol=0.5)
    # the output keeps the first camera's numbering: frames 9.. of it
    assert summary["n_frames"] in (120 - 10, 120 - 9)
    assert len(summary["sync"]["signals_before"]) == 3  # the report's plot of them
    assert 'id="sync"' in (tmp_path / "out" / "report.html").read_text(encoding="utf-8")


DEMO_TRIAL = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
DEMO_CALIBRATION = "pose2sim-demo/S00_Calibration/Calib_qualisys.toml"


def _demo(shared_data):
    from mvfactor.io import read_tracks

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        tracks = read_tracks(shared_data / DEMO_TRIAL / "pose-associated")
    return tracks.with_min_confidence(0.3)


def _started_late(tracks, late):
    """Each camera's first ``late[v]`` frames dropped (it started late): known offsets."""
    xy = np.full_like(tracks.xy, np.nan)
    for v in range(tracks.n_views):
        k = int(late[v])
        xy[v, : tracks.n_frames - k] = tracks.xy[v, k:]
    return Tracks(xy, views=tracks.views, points=tracks.points, fps=tracks.fps)


def _assert_honest(estimate, truth):
    """Every offset off by a frame or more lies within 2 sigma; the undetermined are named."""
    for v, view in enumerate(estimate.offsets_frames):
        error = abs(estimate.offsets_frames[view] - truth[v])
        sigma = estimate.uncertainty_frames[view]
        assert error < 1 or error <= 2 * sigma, (view, error, sigma)
        if estimate.status[view] in ("determined", "whole frames only"):
            assert error < 1, (view, error, estimate.status[view])


def test_offsets_the_motion_does_not_determine_say_so(shared_data):
    """The Pose2Sim demo's balancing trial: hardware-synchronised cameras (every offset 0),
    a subject nearly still. Every camera's offset is either right to the frame or covered
    by its uncertainty, that uncertainty is no wider than the range searched, and those
    whose whole frame the motion does not determine are named, with it, in the warning and
    in ``status`` (the old code reported cam02 +9 at +-2). Measured: cam02 +1, cam03 0,
    cam04 +1, all three "not determined" at +-33 frames (the whole search)."""
    tracks = _demo(shared_data)
    search = tracks.n_frames // 3  # the range the offsets are searched over by default
    with pytest.warns(InputWarning, match="does not determine the time offset") as told:
        estimate = estimate_offsets(tracks, subframe=False)
    _assert_honest(estimate, [0, 0, 0, 0])
    reference, *others = tracks.views
    assert estimate.offsets_frames[reference] == 0 and estimate.uncertainty_frames[reference] == 0
    for view in others:  # every camera, whatever its offset came out as
        error = abs(estimate.offsets_frames[view])  # the truth: 0
        sigma = estimate.uncertainty_frames[view]
        assert error <= search, (view, error)  # within the search
        # no better than the rounding (no sub-frame step), no wider than the search
        assert 0.5 <= sigma <= search, (view, sigma)
        assert error <= 2 * sigma, (view, error, sigma)
        if estimate.status[view] == "not determined":  # the search's minimum says nothing
            assert sigma == pytest.approx(search), (view, sigma)
        else:
            assert estimate.status[view] == "whole frames only" and error < 1, view
    undetermined = estimate.undetermined()
    assert undetermined  # measured: the thirds disagree by 0.8-1.5 frames RMS
    said = [str(w.message) for w in told if "does not determine" in str(w.message)]
    assert len(said) == 1, said  # one warning names them all ...
    for view in undetermined:  # ... each with its uncertainty
        assert f"{view} (+-{estimate.uncertainty_frames[view]:.2f} frames)" in said[0]
    for view in set(tracks.views) - set(undetermined):
        assert view not in said[0], (view, said[0])  # and no other camera
    assert estimate.summary()["status"][reference] == "reference"


def test_the_demo_started_late_with_known_cameras_is_exact_or_undetermined(shared_data):
    """cam02 started 7 frames late and cam04 3 (first frames dropped: known truth), the
    Qualisys cameras given: exact or said to be undetermined, never +8.49 +- 0.03."""
    from mvfactor.io.calibration import read_calibration

    cameras = read_calibration(shared_data / DEMO_CALIBRATION)
    late = _started_late(_demo(shared_data), [0, 7, 0, 3])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        estimate = estimate_offsets(late, calibration=cameras)
    _assert_honest(estimate, [0, 7, 0, 3])
    for view in ("cam02", "cam04"):
        assert estimate.status[view] == "not determined" or (
            abs(estimate.offsets_frames[view] - {"cam02": 7, "cam04": 3}[view]) < 0.5
        )
    if estimate.undetermined():
        line = estimate.refusal()
        assert "\n" not in line and all(view in line for view in estimate.undetermined())


def test_a_nearly_still_mouse_started_late_is_refused_not_guessed(shared_data):
    """The sleap-anipose mouse barely moves (0.04-0.9 px per frame against a rank-3 misfit
    of 8 px): the old search put the cameras 5-28 frames off at a bootstrap spread near
    one frame. Now every camera is honest (within 2 sigma) and the far ones undetermined."""
    from mvfactor.io import read_tracks

    folder = shared_data / "sleap-anipose-mouse"
    paths = [next((folder / name).glob("*.h5")) for name in ("back", "mid", "side", "top")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        tracks = read_tracks(paths)
    for late in ([0, 12, 10, 0], [0, 0, 5, 11]):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InputWarning)
            estimate = estimate_offsets(_started_late(tracks, late), subframe=False, max_lag=15)
        _assert_honest(estimate, late)


def test_cli_refuses_undetermined_offsets_with_exit_3_unless_accepted(shared_data, tmp_path):
    from mvfactor.io.load import write_tracks

    late = _started_late(_demo(shared_data), [0, 7, 0, 3])
    path = tmp_path / "late.csv"
    write_tracks(path, late)
    common = ["reconstruct", str(path), "--sync", "auto", "--fps", "60"]
    common += ["--calibration", str(shared_data / DEMO_CALIBRATION)]
    refused = _cli(*common, "-o", str(tmp_path / "refused"))
    assert refused.returncode == 3, refused.stderr
    lines = [line for line in refused.stderr.splitlines() if line.strip()]
    assert "does not determine the time offset" in lines[-1]
    assert "cam02" in lines[-1] and "--accept-poor-sync" in lines[-1]
    assert not (tmp_path / "refused").exists()
    kept = _cli(*common, "--accept-poor-sync", "-o", str(tmp_path / "kept"))
    assert kept.returncode == 0, kept.stderr
    summary = json.loads((tmp_path / "kept" / "summary.json").read_text())
    assert set(summary["sync"]["status"].values()) <= {
        "reference",
        "determined",
        "whole frames only",
        "not determined",
    }
    assert (
        "known cameras" in summary["sync"]["method"]
        or summary["sync"]["status"]["cam02"] == "not determined"
    )


def test_a_camera_whose_clock_drifts_is_refused_and_its_drift_named():
    """A camera at 59.94 Hz among 60 Hz ones, 1500 frames: its offset moves by 1.5 frames
    over the recording. It is refused (not a whole frame averaged over the drift), and
    the line says that its clock runs about 0.1 % slow; at 60 Hz it is not."""
    _, drifting = unsynchronised_lab(
        [0, 3, 0], n_frames=1500, fps=60.0, seed=2, start_time=1.0, rates=[60.0, 60.0, 59.94]
    )
    with pytest.warns(InputWarning, match="cam3"):
        estimate = estimate_offsets(drifting.tracks, subframe=False, max_lag=8)
    assert estimate.status["cam3"] == "not determined"
    assert estimate.evidence["cam3"].drifting
    assert 0.0005 < estimate.evidence["cam3"].drift < 0.002  # truth 60 / 59.94 - 1 = 0.001
    line = estimate.refusal()
    assert "cam3" in line and "slower" in line and "--fps" in line
    _, steady = unsynchronised_lab([0, 3, 0], n_frames=1500, fps=60.0, seed=2, start_time=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        estimate = estimate_offsets(steady.tracks, subframe=False, max_lag=8)
    assert [estimate.offsets_frames[v] for v in ("cam2", "cam3")] == [3.0, 0.0]
    assert estimate.status["cam3"] == "whole frames only"


def test_the_subframe_step_uses_the_known_cameras():
    """With the true cameras given, the sub-frame step reprojects through them (the method
    says so; it said "weak-perspective reprojection" whatever was given) and finds the
    simulator's delays; every error lies within 2 sigma (or 0.02 frame)."""
    delays = [0.0, 0.35, 0.8, 0.15]
    lab, late = unsynchronised_lab(delays, n_frames=150, fps=50.0, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        estimate = estimate_offsets(late.tracks, max_lag=3, calibration=lab.cameras)
    assert "known cameras" in estimate.method and "weak-perspective" not in estimate.method
    for view, truth in zip(late.tracks.views[1:], delays[1:], strict=True):
        error = abs(estimate.offsets_frames[view] - truth)
        assert estimate.status[view] == "determined"
        assert error < 0.05, (view, error)
        assert error <= max(2 * estimate.uncertainty_frames[view], 0.02), view


def test_the_fly_whose_points_no_camera_set_sees_whole_is_refused(shared_data):
    """DeepFly3D's fly: every point is seen by 4 of the 7 cameras, none by all, and 15
    frames: nothing to compare; every offset is "not determined" and the line says why."""
    from mvfactor.io import read_tracks

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        fly = read_tracks(shared_data / "deepfly3d-fly/df3d_result.pkl")
        estimate = estimate_offsets(_started_late(fly, [0, 2, 0, 0, 1, 0, 3]), max_lag=4)
    _assert_honest(estimate, [0, 2, 0, 0, 1, 0, 3])
    assert estimate.undetermined() == list(fly.views[1:])
    assert "seen by every camera" in estimate.refusal()


def test_real_walking_mocap_started_late_is_exact_where_determined(shared_data):
    """The Qualisys C3D sample's walk (200 Hz, every 4th sample: 50 Hz) through 6
    simulated perspective cameras, cameras started late by known whole frames: every
    offset not refused is exact, and at least 3 of the 5 are determined (measured 4)."""
    pytest.importorskip("ezc3d")
    from mvfactor.io import read_points3d
    from mvfactor.simulate_lab import ring_cameras

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        walk = read_points3d(shared_data / "c3d-samples/Qualisys.c3d").xyz[::4] / 1000.0
    cameras = ring_cameras(6, walk, "perspective", image_size=(1920, 1080), seed=0)
    rng = np.random.default_rng(5)
    xy = np.stack([c.project(walk) + rng.normal(0, 1, (*walk.shape[:2], 2)) for c in cameras])
    tracks = Tracks(xy, views=tuple(f"cam{v + 1}" for v in range(6)), fps=50.0)
    late = [0, 5, 0, 6, 3, 4]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InputWarning)
        estimate = estimate_offsets(_started_late(tracks, late), max_lag=10, subframe=False)
    _assert_honest(estimate, late)
    kept = [view for view in tracks.views[1:] if estimate.status[view] != "not determined"]
    assert len(kept) >= 3, estimate.status
    for view in kept:
        assert estimate.offsets_frames[view] == late[tracks.views.index(view)]
