"""Algorithms S and R against the simulator's ground truth."""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mvfactor import (
    DegenerateDataWarning,
    FactorizationError,
    InputError,
    MetricUpgradeWarning,
    Tracks,
    point_error,
    reconstruct,
    simulate,
)
from mvfactor.measurement import measurement_matrix
from mvfactor.simulate import place_cameras

MODELS = ["orthographic", "weak-perspective"]


def max_relative_error(points3d, truth):
    """Largest 3-D error after similarity alignment (mirror allowed), over the truth's spread."""
    error = point_error(points3d, truth, allow_reflection=True)
    spread = np.sqrt(np.mean(np.sum((truth - truth.reshape(-1, 3).mean(axis=0)) ** 2, axis=-1)))
    return float(np.nanmax(error.per_point)) / spread


@pytest.mark.parametrize("algorithm", ["S", "R"])
@pytest.mark.parametrize("camera", MODELS)
@pytest.mark.parametrize("motion", ["sit-stand", "walk"])
def test_noise_free_recovery_is_exact(motion, camera, algorithm):
    sim = simulate(motion, n_views=3, camera=camera)
    result = reconstruct(sim.tracks, algorithm=algorithm, camera=camera)
    assert result.points3d.shape == sim.points3d.shape
    assert not np.isnan(result.points3d).any()
    # 1e-9: exact data leave only rounding (about 1e-14 here); the Gram route of S
    # loses at most the square root of machine precision on trailing singular values only.
    assert max_relative_error(result.points3d, sim.points3d) < 1e-9
    # Algorithm S takes the residual of complete columns from the Gram matrix, exact
    # to ~1e-8 of the image spread (~100 px here): 1e-5 px bounds that rounding.
    assert np.all(result.reprojection_rms < 1e-5)
    assert result.residual_rms < 1e-5


@pytest.mark.parametrize("camera", MODELS)
def test_recovered_cameras_match_the_truth(camera):
    sim = simulate("walk", n_views=4, camera=camera)
    result = reconstruct(sim.tracks, camera=camera)
    align = point_error(result.points3d, sim.points3d, allow_reflection=True).transform
    true_scales = np.array([c.scale for c in sim.cameras])
    scales = np.array([c.scale for c in result.cameras])
    # scales are only known up to one global factor (the unit of the reconstruction)
    np.testing.assert_allclose(scales / scales[0], true_scales / true_scales[0], rtol=1e-9)
    for recovered, true in zip(result.cameras, sim.cameras, strict=True):
        # a world direction d maps to align.rotation @ d; the camera axes must agree
        axes = recovered.rotation[:2] @ align.rotation.T
        np.testing.assert_allclose(axes, true.rotation[:2], atol=1e-9)
        np.testing.assert_allclose(recovered.skew_degrees, 0.0, atol=1e-7)
        np.testing.assert_allclose(recovered.aspect, 1.0, rtol=1e-9)
        # the offset is the image of the world origin: the centroid of the points
        np.testing.assert_allclose(
            recovered.offset, true.project(sim.points3d.reshape(-1, 3)).mean(axis=0), rtol=1e-9
        )


def test_orthographic_unit_is_the_pixel():
    sim = simulate("sit-stand", n_views=3, camera="orthographic")
    result = reconstruct(sim.tracks, camera="orthographic")
    error = point_error(result.points3d, sim.points3d, allow_reflection=True)
    # metres -> pixels: the truth is `scale` pixels per metre
    np.testing.assert_allclose(1.0 / error.transform.scale, sim.cameras[0].scale, rtol=1e-9)
    for camera in result.cameras:
        np.testing.assert_allclose(camera.scale, 1.0, rtol=1e-9)


def test_weak_perspective_mean_squared_scale_is_one():
    sim = simulate("sit-stand", n_views=5)
    result = reconstruct(sim.tracks)
    squares = [(np.sum(c.i**2) + np.sum(c.j**2)) / 2 for c in result.cameras]
    np.testing.assert_allclose(np.mean(squares), 1.0, rtol=1e-12)


def test_world_frame_is_camera_1():
    sim = simulate("walk", n_views=3)
    result = reconstruct(sim.tracks)
    np.testing.assert_allclose(result.cameras[0].rotation, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.nanmean(result.points3d.reshape(-1, 3), axis=0), 0.0, atol=1e-9)


def test_singular_values_match_a_direct_svd():
    sim = simulate("walk", n_views=4, noise_px=2.0, seed=3)
    result = reconstruct(sim.tracks)
    direct = np.linalg.svd(measurement_matrix(sim.tracks.xy), compute_uv=False)
    np.testing.assert_allclose(result.singular_values, direct, rtol=1e-8)
    # the rank-3 residual is the RMS of the discarded singular values
    expected = np.sqrt(np.sum(direct[3:] ** 2) / measurement_matrix(sim.tracks.xy).size)
    np.testing.assert_allclose(result.residual_rms, expected, rtol=1e-8)


def test_reprojection_error_is_that_of_the_returned_cameras_and_points():
    sim = simulate("sit-stand", n_views=4, noise_px=1.5, dropout=0.1, seed=1)
    for algorithm in ("S", "R"):
        result = reconstruct(sim.tracks, algorithm=algorithm)
        distance = np.linalg.norm(result.reproject() - sim.tracks.xy, axis=-1)
        if result.observation_status is not None:  # robust S: rejected ones do not count
            counted = np.isin(result.observation_status, (1, 2))
            distance = np.where(counted, distance, np.nan)
        np.testing.assert_allclose(
            result.reprojection_rms, np.sqrt(np.nanmean(distance**2, axis=(1, 2))), rtol=1e-9
        )


def test_noise_gives_reprojection_error_of_the_noise_level():
    sim = simulate("sit-stand", n_views=6, noise_px=2.0, seed=5)
    result = reconstruct(sim.tracks)
    # rank-3 fit of 2F = 12 rows: 3 of 12 dimensions absorb noise, RMS ~ 2 sqrt(9/12) px per axis
    rms_per_axis = result.reprojection_rms / np.sqrt(2)
    assert np.all((rms_per_axis > 1.4) & (rms_per_axis < 2.0))


def test_order_of_points_and_frames_does_not_matter():
    sim = simulate("walk", n_views=4, noise_px=1.0, seed=2)
    rng = np.random.default_rng(0)
    frames, points = rng.permutation(sim.tracks.n_frames), rng.permutation(sim.tracks.n_points)
    base = reconstruct(sim.tracks)
    shuffled = reconstruct(sim.tracks.xy[:, frames][:, :, points])
    back = np.empty_like(shuffled.points3d)
    back[np.ix_(frames, points)] = shuffled.points3d
    # S's Gram matrix is invariant to column order: the same result up to rounding
    # (and up to the eigenvector signs, which the mirror alignment absorbs)
    error = point_error(back, base.points3d, allow_reflection=True)
    assert np.nanmax(error.per_point) < 1e-9 * np.abs(base.points3d).max()


def test_rigid_motion_of_the_world_changes_nothing_but_the_pose():
    motion_truth = simulate("sit-stand").points3d
    rotation = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    moved = motion_truth @ rotation.T + np.array([0.3, -0.2, 0.0])
    errors = []
    for truth in (motion_truth, moved):
        cameras = place_cameras(4, "weak-perspective", points=motion_truth)
        xy = np.stack([c.project(truth) for c in cameras])
        rng = np.random.default_rng(7)
        xy = xy + rng.normal(scale=1.0, size=xy.shape)
        result = reconstruct(xy)
        errors.append(point_error(result.points3d, truth, allow_reflection=True).mean)
    # the same noise on a moved body: errors agree to within a few percent
    assert errors[0] == pytest.approx(errors[1], rel=0.1)


def test_algorithm_r_raw_frames_differ_and_aligned_frames_agree():
    sim = simulate("walk", n_views=3, camera="weak-perspective")
    result = reconstruct(sim.tracks, algorithm="R")
    raw, transforms = result.raw_points3d, result.frame_transforms
    assert raw is not None and transforms is not None
    np.testing.assert_allclose(
        np.einsum("tpk,tjk->tpj", raw, transforms), result.points3d, atol=1e-9
    )
    # each transform is orthogonal (reflections allowed)
    np.testing.assert_allclose(
        transforms @ np.swapaxes(transforms, 1, 2),
        np.broadcast_to(np.eye(3), transforms.shape),
        atol=1e-12,
    )
    # every raw frame on its own is exact up to a similarity
    for t in (0, 17, 39):
        assert max_relative_error(raw[t : t + 1], sim.points3d[t : t + 1]) < 1e-9


def test_s_is_more_precise_than_r_under_noise():
    # The paper's claim (Fig. 3, 6), as a sign test over independent seeds.
    wins = 0
    seeds = range(20)
    for seed in seeds:
        sim = simulate("sit-stand", n_views=3, noise_px=2.0, seed=seed)
        s = point_error(
            reconstruct(sim.tracks, algorithm="S").points3d, sim.points3d, allow_reflection=True
        )
        r = point_error(
            reconstruct(sim.tracks, algorithm="R").points3d, sim.points3d, allow_reflection=True
        )
        wins += s.mean < r.mean
    # under H0 (no difference) P(wins >= 16 of 20) = 0.006
    assert wins >= 16


def test_points_seen_by_two_views_are_triangulated_and_one_view_is_nan():
    sim = simulate("sit-stand", n_views=3, camera="orthographic")
    xy = sim.tracks.xy.copy()
    xy[0, 5, 3] = np.nan  # seen by 2 views
    xy[0, 8, 4] = xy[1, 8, 4] = np.nan  # seen by 1 view
    for algorithm in ("S", "R"):
        result = reconstruct(xy, algorithm=algorithm, camera="orthographic")
        assert np.isnan(result.points3d[8, 4]).all()
        assert np.isnan(result.points3d).sum() == 3
        assert max_relative_error(result.points3d, sim.points3d) < 1e-9
        assert result.n_left_out == 1 and result.n_reconstructed == xy[0, ..., 0].size - 1


def test_dropouts_are_handled():
    sim = simulate("walk", n_views=4, noise_px=1.0, dropout=0.2, seed=4)
    result = reconstruct(sim.tracks)
    seen = (~np.isnan(sim.tracks.xy[..., 0])).sum(axis=0)
    reconstructed = ~np.isnan(result.points3d[..., 0])
    assert result.withheld is not None  # gaps: the robust Algorithm S
    np.testing.assert_array_equal(reconstructed | result.withheld, seen >= 2)
    assert not (reconstructed & result.withheld).any()
    assert result.withheld.sum() <= 0.01 * (seen >= 2).sum()  # no outliers here
    assert point_error(result.points3d, sim.points3d, allow_reflection=True).relative < 0.05


def test_min_confidence_removes_detections():
    sim = simulate("sit-stand", n_views=3)
    confidence = np.ones(sim.tracks.xy.shape[:3])
    confidence[0, :, 0] = 0.1
    result = reconstruct(sim.tracks, confidence=confidence, min_confidence=0.5)
    assert result.n_observations == confidence.size - sim.tracks.n_frames


def test_planar_motion_is_refused():
    sim = simulate("walk", n_views=3, camera="orthographic")
    flat = sim.points3d.copy()
    flat[..., 1] = 0.0  # squash the body into the sagittal plane
    xy = np.stack([c.project(flat) for c in sim.cameras])
    with pytest.raises(FactorizationError, match="rank 2.*plane"):
        reconstruct(xy, camera="orthographic")


@pytest.mark.parametrize("camera", MODELS)
def test_two_views_are_refused_with_advice(camera):
    sim = simulate("walk", n_views=2, camera=camera)
    with pytest.raises(FactorizationError, match="at least 3 views.*one-parameter family"):
        reconstruct(sim.tracks, camera=camera)


def test_heavy_noise_gives_a_warning_or_a_clear_error_never_nan():
    # 60 px noise on a body about 300 px tall: the rank-3 model hardly fits; the result
    # must say so (a warning from mvfactor) or be refused, and never hold NaN silently
    sim = simulate("sit-stand", n_views=3, noise_px=60.0, seed=11)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = reconstruct(sim.tracks)
        except FactorizationError as exc:
            assert "rank" in str(exc) or "metric" in str(exc)
            return
    ours = (DegenerateDataWarning, MetricUpgradeWarning)
    assert any(issubclass(w.category, ours) for w in caught), [str(w.message) for w in caught]
    assert np.isfinite(result.points3d).all()
    assert np.isfinite(result.reprojection_rms).all()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"algorithm": "Q"}, "`algorithm`.*'S', 'R'"),
        ({"camera": "fisheye"}, "`camera`.*'orthographic'"),
    ],
)
def test_bad_options(kwargs, message):
    with pytest.raises(InputError, match=message):
        reconstruct(simulate().tracks, **kwargs)


def test_bad_shapes_and_sizes():
    with pytest.raises(
        InputError,
        match=r"Expected `tracks` to have shape \(n_views, n_frames, n_points, 2\), "
        r"got \(3, 65, 15\)",
    ):
        reconstruct(np.zeros((3, 65, 15)))
    with pytest.raises(InputError, match="at least 2 views"):
        reconstruct(simulate().tracks.xy[:1])
    with pytest.raises(InputError, match="at least 4 points seen by every view"):
        reconstruct(simulate().tracks.xy[:, :1, :3])
    xy = simulate().tracks.xy.copy()
    xy[1] = np.nan
    with pytest.raises(InputError, match="'view1' has no detections"):
        reconstruct(xy)


def test_tracks_container_accepted_with_labels():
    sim = simulate("walk", n_views=3)
    tracks = Tracks(
        sim.tracks.xy, views=["a", "b", "c"], points=[f"p{i}" for i in range(15)], fps=10
    )
    result = reconstruct(tracks)
    assert result.views == ("a", "b", "c") and result.fps == 10.0
    assert result.summary()["reprojection_error_px"].keys() == {"a", "b", "c"}


def test_forced_metric_upgrade_warns():
    # Three cameras at nearly the same direction (1 degree apart) with 3 px noise: the
    # metric constraints admit no positive definite L, so it has to be forced; that is
    # said (MetricUpgradeWarning) and counted, and the points stay finite.
    points = simulate("sit-stand").points3d
    cams = place_cameras(3, "weak-perspective", points=points)
    rot = [Rotation.from_euler("z", a, degrees=True).as_matrix() for a in (0, 1, 2)]
    xy = np.stack([cams[0].project(points @ r.T) for r in rot])
    xy += np.random.default_rng(2).normal(scale=3.0, size=xy.shape)
    with pytest.warns(MetricUpgradeWarning, match="not positive definite"):
        result = reconstruct(xy)
    assert result.metric_forced == 1
    assert result.summary()["metric_upgrade_forced"] == 1
    assert np.isfinite(result.points3d).all()
    # well-spread cameras on the same motion: no forcing, no such warning
    sim = simulate("sit-stand", n_views=3, noise_px=3.0, seed=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MetricUpgradeWarning)
        assert reconstruct(sim.tracks).metric_forced == 0


def test_algorithm_r_says_which_frames_it_could_not_factor():
    sim = simulate("sit-stand", n_views=3, noise_px=0.5, seed=1)
    xy = sim.tracks.xy.copy()
    xy[1, 10, 3:] = np.nan  # frame 10: 3 points seen by every view, too few for rank 3
    with pytest.warns(DegenerateDataWarning, match="could not factor 1 of 65 frames"):
        result = reconstruct(xy, algorithm="R")
    assert np.isnan(result.points3d[10]).all()
    assert np.isfinite(np.delete(result.points3d, 10, axis=0)).all()


def test_orthographic_model_on_cameras_at_different_distances_warns():
    sim = simulate("sit-stand", n_views=4, camera="weak-perspective", noise_px=0.5)
    with pytest.warns(DegenerateDataWarning, match="weak-perspective"):
        reconstruct(sim.tracks, camera="orthographic")


def test_matching_models_do_not_warn():
    for camera in MODELS:
        sim = simulate("walk", n_views=4, camera=camera, noise_px=0.5)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            reconstruct(sim.tracks, camera=camera)
