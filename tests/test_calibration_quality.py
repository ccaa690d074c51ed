"""The quality gate, truthful convergence and impossible image sizes.

(tests/test_quality.py is the lint and type check.) The gate's verdicts on real
recordings are in tests/test_pose2sim_demo.py (good) and below (the sleap mouse: poor).
"""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mvfactor import reconstruct
from mvfactor.calibration import Intrinsics, PinholeParameters, SelfCalibration, bundle_adjust
from mvfactor.calibration.quality import assess
from mvfactor.calibration.uncertainty import camera_uncertainty
from mvfactor.errors import InputError, PoorCalibrationError
from mvfactor.simulate_lab import simulate_lab

TRIAL = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose-associated"
SLEAP = "sleap-anipose-mouse"


def true_start(lab):
    truth = lab.cameras
    return PinholeParameters(
        rotations=Rotation.from_rotvec([c.rotation for c in truth]).as_matrix(),
        translations=np.array([c.translation for c in truth]),
        focal=np.array([c.matrix[0, 0] for c in truth]),
        principal=np.array([c.matrix[:2, 2] for c in truth]),
        distortion=np.zeros((len(truth), 5)),
    )


@pytest.fixture(scope="module")
def lab():
    return simulate_lab(
        n_views=4, n_points=20, n_frames=60, principal_offset=0.0, k1_max=0.0, seed=3
    )


@pytest.fixture(scope="module")
def calibration(lab):
    """A SelfCalibration adjusted from the truth (fast), with a clear mirror test."""
    weights = np.nan_to_num(lab.tracks.confidence, nan=0.0)
    model = Intrinsics()
    bundle = bundle_adjust(
        true_start(lab), lab.points3d, lab.tracks.xy, weights, model, max_iterations=30
    )
    names = lab.tracks.views
    cameras = bundle.cameras.to_cameras(names, [c.size for c in lab.cameras])
    return SelfCalibration(
        cameras=cameras,
        frames=np.arange(lab.tracks.n_frames),
        mirror_costs=np.array([bundle.cost, 5.0 * bundle.cost]),
        mirrored=False,
        bundle=bundle,
        principal_point_estimated=False,
        uncertainty=camera_uncertainty(bundle, lab.tracks.xy, weights, model, names),
    )


@pytest.fixture(scope="module")
def distances(lab, calibration):
    xy = np.stack([c.project(lab.points3d) for c in calibration.cameras])
    return np.linalg.norm(xy - lab.tracks.xy, axis=-1)


def test_a_sound_calibration_is_good(calibration, distances):
    quality = assess(calibration, calibration.cameras, distances)
    assert quality.status == "good", quality.reasons
    assert [c.status for c in quality.cameras] == ["good"] * 4
    summary = quality.to_dict()
    assert set(summary) >= {"status", "cameras", "reasons"}
    for camera, values in zip(summary["cameras"], distances, strict=True):
        assert set(camera) >= {"name", "status", "median_px", "p90_px", "median_mrad"}
        finite = values[np.isfinite(values)]
        assert camera["median_px"] == pytest.approx(np.median(finite))
        assert camera["p90_px"] == pytest.approx(np.percentile(finite, 90))
    focal = calibration.cameras[0].matrix[0, 0]
    assert summary["cameras"][0]["median_mrad"] == pytest.approx(
        1000 * summary["cameras"][0]["median_px"] / focal
    )


def test_a_camera_fitting_far_worse_is_named(calibration, distances):
    worse = distances.copy()
    worse[2] *= 6.0  # about 12 px against 2
    with pytest.raises(PoorCalibrationError, match="cam3 fits far worse") as caught:
        assess(calibration, calibration.cameras, worse)
    lines = str(caught.value).splitlines()
    assert "cam3 fits far worse" in lines[0]
    assert "accept_poor_calibration=True" in lines[-1]  # a Python caller's spelling
    quality = caught.value.quality
    assert quality.status == "poor"
    assert [c.status for c in quality.cameras] == ["good", "good", "poor", "good"]


def test_an_implausible_focal_length_is_poor(calibration, distances):
    cameras = list(calibration.cameras)
    matrix = cameras[1].matrix.copy()
    matrix[:2, :2] *= 0.1  # 170 px for a 1920 px image
    cameras[1] = replace(cameras[1], matrix=matrix)
    quality = assess(calibration, cameras, distances, accept_poor=True)
    assert quality.status == "poor"
    assert "cam2's focal length" in quality.reasons[0]
    assert "--intrinsics" in quality.reasons[0]


def test_a_loose_camera_is_reported_not_refused(calibration, distances):
    sigma = calibration.uncertainty
    vague = replace(sigma, orientation_deg=np.where(np.arange(4) == 0, 12.0, 0.1))
    quality = assess(replace(calibration, uncertainty=vague), calibration.cameras, distances)
    assert quality.status == "good"
    assert [c.status for c in quality.cameras] == ["not determined", "good", "good", "good"]
    assert quality.cameras[0].not_determined == ("orientation +-12 deg",)
    said = quality.not_determined()
    assert said is not None and "cam1 (orientation +-12 deg)" in said
    assert "mvfactor calibrate" in said
    assert quality.to_dict()["cameras"][0]["status"] == "not determined"


def _points(median_percent):
    from mvfactor.point_uncertainty import WITH_CAMERAS, PointUncertainty

    sigma = np.full((10, 5), median_percent / 100.0)  # a subject of size 1
    return PointUncertainty(sigma, WITH_CAMERAS, 1.0, 1.0)


def test_undetermined_3d_is_refused_naming_the_loose_camera(calibration, distances):
    sigma = calibration.uncertainty
    vague = replace(sigma, focal_percent=np.where(np.arange(4) == 1, 9.0, 0.5))
    loose = replace(calibration, uncertainty=vague)
    quality = assess(loose, calibration.cameras, distances, points=_points(1.9))
    assert quality.status == "good"  # 1.9 % of the subject's size: determined
    assert quality.to_dict()["points3d_sigma_median_percent_of_size"] == pytest.approx(1.9)
    with pytest.raises(PoorCalibrationError) as caught:
        assess(loose, calibration.cameras, distances, points=_points(2.1))
    first = str(caught.value).splitlines()[0]
    assert "the 3-D is not determined" in first and "2.1%" in first
    assert "cam2: focal length +-9%" in first
    # the strongest remedy first
    assert first.index("mvfactor calibrate") < first.index("--intrinsics")


def test_the_advice_leaves_out_what_was_given(calibration, distances):
    known = replace(calibration, model=Intrinsics(fixed=True))
    with pytest.raises(PoorCalibrationError) as caught:
        assess(known, calibration.cameras, distances, points=_points(5.0))
    assert "--intrinsics" not in str(caught.value)
    assert "--shared-intrinsics" not in str(caught.value)
    shared = replace(calibration, model=Intrinsics(shared=True))
    with pytest.raises(PoorCalibrationError) as caught:
        assess(shared, calibration.cameras, distances, points=_points(5.0))
    assert "--shared-intrinsics" not in str(caught.value)
    assert "--intrinsics" in str(caught.value)


def test_an_unclear_mirror_and_a_running_adjustment_are_poor(calibration, distances):
    unclear = replace(calibration, mirror_costs=np.array([1.0, 1.05]))
    quality = assess(unclear, calibration.cameras, distances, accept_poor=True)
    assert any("mirror" in reason for reason in quality.reasons)
    running = replace(
        calibration.bundle, converged=False, stop="max_iterations", last_decrease=1e-3
    )
    quality = assess(
        replace(calibration, bundle=running), calibration.cameras, distances, accept_poor=True
    )
    assert any("did not converge" in reason for reason in quality.reasons)


def test_the_iteration_cap_is_never_converged(lab):
    weights = np.nan_to_num(lab.tracks.confidence, nan=0.0)
    start = true_start(lab)
    start = replace(start, focal=start.focal * 1.05)
    # a tolerance any step meets: the first step stops it, the cap of one or not
    capped = bundle_adjust(
        start, lab.points3d, lab.tracks.xy, weights, Intrinsics(), max_iterations=1, tolerance=1.0
    )
    assert capped.n_iterations == 1
    assert not capped.converged
    assert capped.stop == "max_iterations"
    free = bundle_adjust(
        start, lab.points3d, lab.tracks.xy, weights, Intrinsics(), max_iterations=5, tolerance=1.0
    )
    assert free.n_iterations == 1 and free.converged and free.stop == "tolerance"


def test_the_summary_says_converged_and_the_cap(tmp_path):
    """An easy recording (4 cameras, 0.5 px noise) converges well before the cap, and
    "converged" is true of the result: its cameras and points reproject the detections
    as the least-squares minimum does, sigma * sqrt(2 (n - p) / n) for n coordinates and
    p parameters, not the truth's sigma * sqrt(2), nor anything more. Measured: 3 of 200
    iterations, 0.549 px against 0.557 expected (the truth's cameras and points: 0.705);
    focal -0.17%, orientations 0.04-0.05 deg."""
    from helpers import true_cameras
    from mvfactor.evaluate import compare_calibrations
    from mvfactor.simulate import simulate

    noise = 0.5
    sim = simulate("sit-stand", n_views=4, camera="perspective", noise_px=noise, seed=1)
    result = reconstruct(sim.tracks, camera="perspective", image_size=(640, 480))
    bundle = result.summary()["calibration"]["bundle_adjustment"]
    assert bundle["max_iterations"] == 200
    assert bundle["converged"] is True and bundle["stop"] in ("tolerance", "no descent")
    assert bundle["iterations"] < 50  # far from the cap
    assert result.calibration["model"]["shared_intrinsics"] is True  # one focal length
    # the fit, recomputed from what was written: the output cameras and points
    xy = np.stack([c.project(result.points3d) for c in result.cameras])
    rms = float(np.sqrt(np.nanmean(np.sum((xy - sim.tracks.xy) ** 2, axis=-1))))
    assert rms == pytest.approx(bundle["rms_px"], rel=1e-3)
    seen = np.isfinite(sim.tracks.xy[..., 0])
    n = 2 * np.count_nonzero(seen)  # coordinates
    p = 3 * np.count_nonzero(seen.sum(axis=0) >= 2) + 6 * 4 + 1 - 7  # points, poses, focal
    minimum = noise * np.sqrt(2 * (n - p) / n)
    assert rms == pytest.approx(minimum, rel=0.05)  # a stop short of it fits worse
    # and the minimum is the truth's cameras
    comparison = compare_calibrations(result.cameras, true_cameras(sim))
    assert max(abs(c.focal_error) for c in comparison.cameras) < 1.0  # percent
    assert max(c.orientation_error for c in comparison.cameras) < 0.2  # degrees
    assert result.calibration["quality"]["status"] == "good"
    assert len(result.calibration["uncertainty"]) == 4


def test_detections_beyond_the_image_are_refused():
    from mvfactor.simulate import simulate

    sim = simulate("sit-stand", n_views=3, camera="perspective", seed=1)
    width, height = sim.cameras[0].image_size
    with pytest.raises(InputError, match=r"cam1: detections reach x .* beyond the image size"):
        reconstruct(sim.tracks, camera="perspective", image_size=(width // 2, height))


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "mvfactor", "reconstruct", *map(str, args)],
        capture_output=True,
        text=True,
    )


def test_swapped_image_size_on_the_demo_exits_2(shared_data, tmp_path):
    out = tmp_path / "out"
    process = run_cli(
        shared_data / TRIAL,
        "--format",
        "openpose",
        "--camera",
        "perspective",
        "--image-size",
        "1920",
        "1088",
        "--min-confidence",
        "0.3",
        "-o",
        out,
    )
    assert process.returncode == 2
    lines = process.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "cam01: detections reach" in lines[0]
    assert "1920 x 1088 (width x height)" in lines[0]
    assert "swapped" in lines[0]
    assert not out.exists()


def test_a_calibration_files_size_is_checked_too(shared_data, tmp_path):
    calibration = (shared_data / "pose2sim-demo/S00_Calibration/Calib_qualisys.toml").read_text()
    swapped = tmp_path / "swapped.toml"
    swapped.write_text(calibration.replace("size = [ 1088.0, 1920.0]", "size = [ 1920.0, 1088.0]"))
    assert swapped.read_text() != calibration
    process = run_cli(
        shared_data / TRIAL,
        "--format",
        "openpose",
        "--calibration",
        swapped,
        "--min-confidence",
        "0.3",
        "-o",
        tmp_path / "out",
    )
    assert process.returncode == 2
    assert "of the calibration" in process.stderr


@pytest.fixture(scope="module")
def sleap_inputs(shared_data):
    pytest.importorskip("h5py")
    return [
        sorted((shared_data / SLEAP / camera).glob("*.h5"))[0]
        for camera in ("back", "mid", "side", "top")
    ]


def aligned_scale(source, target):
    from mvfactor import align_similarity

    return align_similarity(source, target).scale


def test_the_gate_is_right_about_the_sleap_mouse(shared_data, sleap_inputs, tmp_path):
    """4 close wide-angle cameras: the fit is 2-3 px, the cameras off by tens of percent.

    Whatever the verdict, it must be right against the ChArUco board's calibration: an
    accepted result has its 3-D within 3% of the mouse's size; a refused one (measured:
    refused, its adjustment still moving at its cap) says so on lines of their own and
    really is off in its cameras.
    """
    from mvfactor import align_similarity, triangulate
    from mvfactor.evaluate import compare_calibrations
    from mvfactor.io import read_tracks
    from mvfactor.io.calibration import read_calibration
    from mvfactor.point_uncertainty import subject_size

    out = tmp_path / "out"
    options = ["--camera", "perspective", "--image-size", "1280", "1024", "-o", out]
    process = run_cli(*sleap_inputs, *options)
    assert process.returncode in (0, 3), process.stderr
    refused = process.returncode == 3
    if refused:
        lines = process.stderr.strip().splitlines()
        assert lines[0].startswith("mvfactor: error:")
        assert "poor self-calibration" in lines[0] and "sleap-anipose-mouse" in lines[0]
        # every further reason on a line of its own, then how to keep it anyway
        assert all(line.startswith("  also: ") for line in lines[1:-1]), lines
        assert "--accept-poor-calibration" in lines[-1]
        assert not out.exists()
        process = run_cli(*sleap_inputs, *options, "--accept-poor-calibration")
        assert process.returncode == 0, process.stderr
        assert "poor self-calibration kept" in process.stderr
    summary = json.loads((out / "summary.json").read_text())
    quality = summary["calibration"]["quality"]
    assert quality["status"] == ("poor" if refused else "good")
    bundle = summary["calibration"]["bundle_adjustment"]
    # the cap reached is never converged, and a run that did not converge says so
    if bundle["iterations"] == bundle["max_iterations"]:
        assert bundle["converged"] is False
    if bundle["converged"] is False:
        assert "the bundle adjustment did not converge" in process.stderr
    board = read_calibration(shared_data / SLEAP / "calibration.toml")
    ours = read_calibration(out / "calibration.toml")
    tracks = read_tracks(sleap_inputs)
    reference = triangulate(tracks, board)
    points = triangulate(tracks, ours)
    error = np.linalg.norm(align_similarity(points, reference)(points) - reference, axis=-1)
    percent = 100 * np.nanmedian(error) / subject_size(reference)
    errors = {c.name: c for c in compare_calibrations(ours, board).cameras}
    sigmas = {u["name"]: u for u in summary["calibration"]["uncertainty"]}
    if refused:
        # the cameras the gate names are really off against the board's, and their
        # sigmas say so (measured: all four "not determined", refused on convergence;
        # orientations 29-43 deg off at sigmas of 39-43 deg, focal lengths +0.1% to
        # +3,100% at sigmas of 23% to 1,900%; centres 85-243 mm)
        named = [c["name"] for c in quality["cameras"] if c["status"] != "good"]
        assert named, quality["cameras"]
        for name in named:
            error, sigma = errors[name], sigmas[name]
            assert error.orientation_error > 10.0, (name, error.orientation_error)
            assert error.orientation_error <= 2.5 * sigma["orientation_deg"], name
            assert abs(error.focal_error) <= 2.5 * sigma["focal_percent"], name
            assert sigma["orientation_deg"] > 2.5 or sigma["focal_percent"] > 3.0, name
        # the ones it calls good are the board's (none measured)
        for camera in quality["cameras"]:
            if camera["status"] == "good":
                name = camera["name"]
                assert errors[name].orientation_error < 5.0, name
                assert abs(errors[name].focal_error) < 10.0, name
    else:
        assert percent < 3.0


def test_reconstruct_raises_with_the_verdict_unless_accepted():
    from mvfactor.simulate import simulate

    far = simulate("walk", n_views=4, camera="weak-perspective", seed=0)  # affine cameras
    with pytest.raises(PoorCalibrationError, match="focal length") as caught:
        reconstruct(far.tracks, camera="perspective", image_size=(640, 480))
    assert caught.value.quality.status == "poor"
    with pytest.warns(UserWarning):  # the affine limit, still said when accepted
        result = reconstruct(
            far.tracks, camera="perspective", image_size=(640, 480), accept_poor_calibration=True
        )
    assert result.calibration["quality"]["status"] == "poor"


AFFINE_LIMIT_REMEDY = "the focal lengths came out beyond 20 times the image size"


def test_a_refusal_at_the_affine_limit_leads_with_the_weak_perspective_remedy(tmp_path):
    """Issue 22: "perspective too weak, use weak perspective" comes before the gate's reasons."""
    from helpers import run
    from mvfactor.io import write_tracks
    from mvfactor.simulate import simulate

    far = simulate("walk", n_views=4, camera="weak-perspective", seed=0)  # affine cameras
    with pytest.raises(PoorCalibrationError) as caught:
        reconstruct(far.tracks, camera="perspective", image_size=(640, 480))
    message = str(caught.value)
    assert message.startswith(AFFINE_LIMIT_REMEDY), message
    assert 'camera="weak-perspective"' in message and "--camera" not in message
    assert "poor self-calibration: " in message  # the gate's reasons follow
    assert caught.value.quality.status == "poor"
    write_tracks(tmp_path / "far.csv", far.tracks)
    process = run(
        tmp_path,
        "reconstruct",
        "far.csv",
        "--camera",
        "perspective",
        "--image-size",
        640,
        480,
        "-o",
        "out",
    )
    assert process.returncode == 3, process.stderr
    assert process.stderr.startswith(f"mvfactor: error: far.csv: {AFFINE_LIMIT_REMEDY}")
    assert "--camera weak-perspective" in process.stderr.splitlines()[0]
    assert "camera=" not in process.stderr


def test_the_centres_uncertainty_scales_with_the_world():
    from mvfactor import to_world
    from mvfactor.simulate import simulate

    sim = simulate("sit-stand", n_views=4, camera="perspective", noise_px=0.5, seed=1)
    result = reconstruct(sim.tracks, camera="perspective", image_size=(640, 480))
    metric = to_world(result, known_length=("right_hip", "left_hip", 0.3))
    factor = metric.world["scale"]["factor"]
    assert factor != pytest.approx(1.0)
    for before, after in zip(
        result.calibration["uncertainty"], metric.calibration["uncertainty"], strict=True
    ):
        assert after["centre"] == pytest.approx(factor * before["centre"])
        assert after["orientation_deg"] == before["orientation_deg"]


def test_no_start_is_the_datas_poverty_exit_3():
    """Too few shared observations for any start: refused as undetermined, not as misuse."""
    from mvfactor.calibration import self_calibrate
    from mvfactor.errors import FactorizationError, NoStartError

    rng = np.random.default_rng(0)
    xy = rng.uniform(100, 500, size=(2, 1, 6, 2))  # 6 points in one frame: no geometry
    with pytest.raises(NoStartError, match="do not determine the cameras") as caught:
        self_calibrate(xy, None, None, None, None, None, views=("a", "b"),
                       image_sizes=[(640, 480)] * 2)  # fmt: skip
    assert isinstance(caught.value, PoorCalibrationError)  # the command line's exit 3
    assert isinstance(caught.value, FactorizationError)
    assert "mvfactor calibrate" in str(caught.value)
