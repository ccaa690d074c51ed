"""The starts of the self-calibration: epipolar registration, and the choice among starts.

Checked against the simulator's true cameras (:func:`mvfactor.simulate_lab.simulate_lab`),
after the similarity that the self-calibration cannot know
(:func:`mvfactor.evaluate.compare_calibrations`).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mvfactor import reconstruct
from mvfactor.alignment import align_similarity
from mvfactor.calibration import Intrinsics, calibration_frames, self_calibrate
from mvfactor.calibration.start import pinhole_from_epipolar
from mvfactor.cameras import AffineCamera
from mvfactor.errors import DegenerateDataWarning, FactorizationError
from mvfactor.evaluate import compare_calibrations
from mvfactor.simulate_lab import simulate_lab

SIZE = (1088, 1920)
PRINCIPAL = (np.array(SIZE, dtype=np.float64) - 1.0) / 2.0


#: Frames the self-calibration tests calibrate on (the pipeline's default is 150): time.
FRAMES = 60


@pytest.fixture(scope="module")
def lab():
    return simulate_lab(n_frames=600, n_points=20, seed=2)


def affine_start(lab):
    """The weak-perspective factorization of a few frames, as ``_perspective`` computes it."""
    frames = calibration_frames(lab.tracks.observed, FRAMES)
    tracks = lab.tracks
    subset = type(tracks)(
        xy=tracks.xy[:, frames],
        confidence=tracks.confidence[:, frames],
        views=tracks.views,
        points=tracks.points,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = reconstruct(subset, camera="weak-perspective", robust=False)  # time
    cameras = [c for c in result.cameras if isinstance(c, AffineCamera)]
    return subset, cameras, result.points3d


@pytest.fixture(scope="module")
def affine(lab):
    return affine_start(lab)


def epipolar(xy, observed, focal, n_frames=50):
    frames = calibration_frames(observed, n_frames)
    principal = np.tile(PRINCIPAL, (len(xy), 1))
    return pinhole_from_epipolar(xy[:, frames], observed[:, frames], principal, focal)


def errors(cameras, truth):
    comparison = compare_calibrations(cameras, truth)
    return (
        np.array([c.orientation_error for c in comparison.cameras]),
        np.array([c.focal_error for c in comparison.cameras]),
    )


def test_epipolar_start_recovers_the_cameras_before_any_adjustment(lab):
    xy = lab.tracks.xy
    start = epipolar(xy, np.isfinite(xy[..., 0]), focal=1700.0)  # the nominal focal length
    cameras = start.cameras.to_cameras(lab.tracks.views, [SIZE] * len(xy))
    orientation, _ = errors(cameras, lab.cameras)
    assert orientation.max() < 3.0  # degrees; 2 px noise, 2% outliers, 10% missing
    assert sorted(start.order) == list(range(len(xy)))
    assert np.all(start.cameras.focal == 1700.0)  # the guess: a start, not an estimate
    seen_twice = np.count_nonzero(np.isfinite(xy[..., 0]), axis=0) >= 2
    frames = calibration_frames(np.isfinite(xy[..., 0]), 50)
    # nearly every observation seen twice is triangulated (NaN: behind a camera)
    assert np.isfinite(start.points[..., 0]).sum() >= 0.97 * seen_twice[frames].sum()


def test_a_bad_first_camera_does_not_trap_the_epipolar_start(lab):
    rng = np.random.default_rng(0)
    xy = lab.tracks.xy.copy()
    hidden = rng.random(xy.shape[1:3]) < 0.85  # camera 1 sees 15% of the points ...
    xy[0][hidden] = np.nan
    xy[0] += rng.normal(0.0, 10.0, xy[0].shape)  # ... and those with 10 px of noise
    start = epipolar(xy, np.isfinite(xy[..., 0]), focal=1700.0)
    assert 0 not in start.order[:2]  # the seed is a well-connected pair, not camera 1
    cameras = start.cameras.to_cameras(lab.tracks.views, [SIZE] * len(xy))
    orientation, _ = errors(cameras, lab.cameras)
    assert orientation[1:].max() < 3.0
    assert orientation[0] < 6.0  # registered on what it sees, by PnP


def test_epipolar_start_needs_two_cameras_that_share_points(lab):
    xy = lab.tracks.xy[:2].copy()
    xy[0, :, :12] = np.nan
    xy[1, :, 12:] = np.nan  # no point seen by both
    with pytest.raises(FactorizationError, match="epipolar"):
        epipolar(xy, np.isfinite(xy[..., 0]), focal=1700.0)


def calibrate(subset, cameras, points, rotations=None, **options):
    if rotations is None:
        rotations = np.stack([c.rotation for c in cameras])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return self_calibrate(
            subset.xy,
            subset.confidence,
            rotations,
            np.array([c.scale for c in cameras]),
            np.stack([c.offset for c in cameras]),
            points,
            views=subset.views,
            image_sizes=[SIZE] * len(cameras),
            max_frames=FRAMES,
            **options,
        )


def test_a_wrong_affine_start_loses_to_the_epipolar_one(lab, affine):
    subset, cameras, points = affine
    # every affine camera turned by a random 40-90 deg: a start far from the truth
    rng = np.random.default_rng(1)
    axes = Rotation.random(len(cameras), random_state=3).as_rotvec()
    angles = np.radians(rng.uniform(40.0, 90.0, len(cameras)))
    turn = Rotation.from_rotvec(axes / np.linalg.norm(axes, axis=1)[:, None] * angles[:, None])
    rotations = turn.as_matrix() @ np.stack([c.rotation for c in cameras])
    result = calibrate(subset, cameras, points, rotations)
    names = [name for name, _ in result.start_costs]
    assert names[:2] == ["affine as factorized", "affine mirrored"]
    assert any(name.startswith("epipolar") for name in names)
    assert result.start_kept.startswith("epipolar")
    assert result.start_kept == min(result.start_costs, key=lambda item: item[1])[0]
    orientation, focal = errors(result.cameras, lab.cameras)
    assert orientation.max() < 2.0
    assert np.abs(focal).max() < 4.0  # percent; the model has no k1, the lab has


def follows_another_person(lab, fraction):
    """The lab's tracks, camera 1 following someone else in the first ``fraction`` of frames.

    The other person is the motion of another seed, 1.2 m away: what a detector's person
    association does when two people are in view.
    """
    n_frames = lab.tracks.n_frames
    other = simulate_lab(n_frames=n_frames, n_points=lab.tracks.n_points, seed=50)
    xy = lab.tracks.xy.copy()
    wrong = lab.cameras[0].project((other.points3d + [1.0, 0.6, 0.0]).reshape(-1, 3))
    swapped = np.arange(n_frames) < fraction * n_frames
    seen = np.isfinite(xy[0, swapped, :, :1])
    xy[0, swapped] = np.where(seen, wrong.reshape(xy.shape[1:])[swapped], np.nan)
    return type(lab.tracks)(xy=xy, confidence=lab.tracks.confidence, views=lab.tracks.views)


def test_camera_1_following_another_person_does_not_trap_the_calibration():
    # 2.5 s of motion, camera 1 on someone else for the first second: the cheapest start
    # after the probe (focal guess 2 f0) drifts to the affine limit, 50,000 px, 60 deg
    # off; the next (f0) is refined then, and kept
    lab = simulate_lab(n_frames=150, n_points=20, seed=0)
    tracks = follows_another_person(lab, 0.4)
    # the weak-perspective factorization fails on these tracks (no metric upgrade), so
    # reconstruct gives self_calibrate no affine start: the epipolar starts alone
    with pytest.raises(FactorizationError, match="metric upgrade"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        frames = calibration_frames(tracks.observed, FRAMES)
        reconstruct(type(tracks)(xy=tracks.xy[:, frames]), camera="weak-perspective")
    with pytest.warns(DegenerateDataWarning, match="ended beyond the affine limit"):
        result = self_calibrate(
            tracks.xy,
            tracks.confidence,
            None,
            None,
            None,
            None,
            views=tracks.views,
            image_sizes=[SIZE] * tracks.n_views,
            max_frames=FRAMES,
            max_iterations=40,  # time: far enough for the drift to show
        )
    orientation, focal = errors(result.cameras, lab.cameras)
    assert orientation.max() < 2.0
    assert np.abs(focal).max() < 10.0  # percent; 60 frames, one camera 40% wrong
    summary = result.to_dict()
    assert [h["name"] for h in summary["start"]["hypotheses"]] == [
        f"epipolar f0 x {factor:g}" for factor in (0.5, 1, 2)
    ]
    assert summary["start"]["kept"] == result.start_kept
    assert summary["mirror"]["cost_ratio"] is None  # no affine start, no mirror test


@pytest.fixture(scope="module")
def close():
    # cameras 1.6 m from the subject with wide lenses (700 px)
    return simulate_lab(
        n_frames=600, n_points=20, distance=1.6, focal=700.0, principal_offset=0.0, seed=1
    )


@pytest.mark.parametrize("mirror_the_start", [False, True])
def test_strong_perspective_is_calibrated_and_the_start_reported(close, mirror_the_start):
    subset, cameras, points = affine_start(close)
    rotations = np.stack([c.rotation for c in cameras])
    if mirror_the_start:  # the affine start's mirror image: the other hypothesis is true
        reflect = np.array([1.0, 1.0, -1.0])
        rotations = rotations * reflect
        rotations[:, 2] = np.cross(rotations[:, 0], rotations[:, 1])
        points = points * reflect
    result = calibrate(subset, cameras, points, rotations, intrinsics=Intrinsics(distortion="k1"))
    summary = result.to_dict()
    start = summary["start"]
    costs = {h["name"]: h["cost"] for h in start["hypotheses"]}
    assert len(costs) == 5
    assert costs[start["kept"]] == min(c for c in costs.values() if c is not None)
    # the mirror test is the two affine hypotheses' costs
    pair = [costs["affine as factorized"], costs["affine mirrored"]]
    assert summary["mirror"]["cost_ratio"] == pytest.approx(max(pair) / min(pair))
    # the mirror kept is the cheaper of the two ...
    assert summary["mirror"]["kept"] == ("mirrored" if pair[1] < pair[0] else "as factorized")
    # ... and the true one: the start's points are the truth's mirror image exactly when a
    # reflection aligns them (on the truth's frames that affine_start took)
    truth = close.points3d[calibration_frames(close.tracks.observed, FRAMES)]
    reflected = align_similarity(points, truth, allow_reflection=True).is_reflection
    assert reflected == mirror_the_start  # the reconstruction's handedness is the body's
    assert summary["mirror"]["kept"] == ("mirrored" if reflected else "as factorized")
    assert summary["mirror"]["cost_ratio"] > 3.0  # strong perspective: a clear choice
    orientation, focal = errors(result.cameras, close.cameras)
    assert orientation.max() < 2.0
    assert np.abs(focal).max() < 3.0  # percent


def test_reconstruct_goes_on_from_the_epipolar_starts_when_the_factorization_fails(monkeypatch):
    from mvfactor.calibration import perspective

    small = simulate_lab(n_frames=50, n_points=20, seed=3)

    def failing(*args, **options):
        raise FactorizationError("Algorithm S: no metric upgrade exists (simulated).")

    monkeypatch.setattr(perspective, "reconstruct_affine", failing)
    with pytest.warns(DegenerateDataWarning, match="weak-perspective start failed"):
        setup = perspective.PerspectiveSetup([SIZE] * 6, Intrinsics(), ())
        result = perspective.self_calibrated_reconstruction(small.tracks, setup)
    start = result.calibration["start"]
    assert all(h["name"].startswith("epipolar") for h in start["hypotheses"])
    orientation, focal = errors(result.cameras, small.cameras)
    assert orientation.max() < 2.0
    assert np.abs(focal).max() < 5.0


def test_an_opencv_assertion_in_pnp_drops_the_start_not_the_program(lab, affine, monkeypatch):
    """Issue 22: SQPnP asserts on degenerate points (the DeepFly3D fly): that start is out."""
    cv2 = pytest.importorskip("cv2")

    def asserting(*args, **kwargs):
        # what OpenCV 5 raises there: "(-215:Assertion failed) ++num_null_vectors_ <= 6"
        raise cv2.error("sqpnp.cpp:274: error: (-215:Assertion failed) ++num_null_vectors_ <= 6")

    monkeypatch.setattr(cv2, "solvePnPRansac", asserting)
    xy = lab.tracks.xy
    with pytest.raises(FactorizationError, match="could not be registered"):
        epipolar(xy, np.isfinite(xy[..., 0]), focal=1700.0)
    subset, cameras, points = affine
    result = calibrate(subset, cameras, points)  # the affine starts remain in the race
    assert result.start_kept.startswith("affine")
    assert not any(name.startswith("epipolar") for name, _ in result.start_costs)
    orientation, _ = errors(result.cameras, lab.cameras)
    assert orientation.max() < 3.0
