"""Triangulation with calibrated cameras, checked against CalibratedCamera.project."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera, read_calibration
from mvfactor.io.load import read_tracks
from mvfactor.tracks import Tracks
from mvfactor.triangulation import (
    projection_matrices,
    reprojection_errors,
    triangulate,
    triangulate_normalised,
    undistort_pixels,
)

CALIBRATION = "pose2sim-demo/S00_Calibration/Calib_qualisys.toml"
TRIAL = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose-associated"
DISTORTION = {
    "none": [0.0, 0.0, 0.0, 0.0],
    "radial-tangential": [-0.12, 0.05, 0.0012, -0.0008],
    "with k3": [0.08, -0.04, -0.0005, 0.001, 0.01],
}


def look_at(centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rodrigues vector and translation of a camera at ``centre`` looking at the origin."""
    forward = -centre / np.linalg.norm(centre)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rotation = np.stack([right, down, forward])  # rows: camera x, y, z in the world
    return Rotation.from_matrix(rotation).as_rotvec(), -rotation @ centre


def rig(distortions: list[float], n_views: int = 4) -> list[CalibratedCamera]:
    """Cameras 3-4 m from the origin, around it, at different heights, looking at it."""
    cameras = []
    for view in range(n_views):
        angle = 2 * np.pi * view / n_views + 0.3
        distance = 3.0 + 0.3 * view
        centre = np.array([distance * np.cos(angle), distance * np.sin(angle), 0.4 + 0.3 * view])
        rotvec, translation = look_at(centre)
        focal = 1500.0 + 20.0 * view
        cameras.append(
            CalibratedCamera(
                name=f"cam_{view}",
                size=(1920, 1080),
                matrix=[[focal, 0.0, 955.0 + view], [0.0, focal + 3.0, 545.0 - view], [0, 0, 1]],
                distortions=distortions,
                rotation=rotvec,
                translation=translation,
            )
        )
    return cameras


def body(n_frames: int, n_points: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.5, 0.5, size=(n_frames, n_points, 3))


def project(cameras: list[CalibratedCamera], points: np.ndarray) -> np.ndarray:
    return np.stack([camera.project(points) for camera in cameras])


def normalised(camera: CalibratedCamera, points: np.ndarray) -> np.ndarray:
    """(x / z, y / z) of world points in a camera, from R X + t."""
    local = points @ Rotation.from_rotvec(camera.rotation).as_matrix().T + camera.translation
    return local[..., :2] / local[..., 2:]


# ---------------------------------------------------------------------------------------------
# Undistortion


@pytest.mark.parametrize("name", DISTORTION)
def test_undistort_inverts_projection(name: str) -> None:
    camera = rig(DISTORTION[name])[1]
    points = body(40, 25)
    pixels = camera.project(points)
    assert np.isfinite(pixels).all()
    np.testing.assert_allclose(
        undistort_pixels(camera, pixels), normalised(camera, points), rtol=0, atol=1e-9
    )


def test_undistort_fisheye_inverts_projection() -> None:
    k = [0.05, -0.01, 0.002, -0.0005]
    camera = CalibratedCamera("fish", (1000, 800), [[400, 0.3, 500], [0, 402, 400], [0, 0, 1]],
                              k, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], fisheye=True)  # fmt: skip
    rng = np.random.default_rng(3)
    # directions up to 70 degrees off the optical axis, and the axis itself
    theta = rng.uniform(0, np.radians(70), 500)
    phi = rng.uniform(0, 2 * np.pi, 500)
    points = np.stack([np.tan(theta) * np.cos(phi), np.tan(theta) * np.sin(phi), np.ones(500)], -1)
    points = np.concatenate([points, [[0.0, 0.0, 1.0]]]) * rng.uniform(1, 5, (501, 1))
    result = undistort_pixels(camera, camera.project(points))
    np.testing.assert_allclose(result, points[:, :2] / points[:, 2:], rtol=0, atol=1e-9)


def test_undistort_without_distortion_inverts_k() -> None:
    camera = rig(DISTORTION["none"])[0]
    pixels = np.array([[0.0, 0.0], [955.0, 545.0], [1919.0, 1079.0]])
    k = camera.matrix
    expected = np.linalg.solve(k, np.c_[pixels, np.ones(3)].T).T[:, :2]
    np.testing.assert_allclose(undistort_pixels(camera, pixels), expected, rtol=1e-15)


@pytest.mark.parametrize("name", ["none", "radial-tangential"])
def test_undistort_keeps_nan_and_shape(name: str) -> None:
    camera = rig(DISTORTION[name])[0]
    pixels = np.full((3, 2, 2), 500.0)
    pixels[1, 0] = np.nan
    pixels[2, 1, 0] = np.nan  # half missing is missing
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = undistort_pixels(camera, pixels)
    assert result.shape == (3, 2, 2)
    assert np.isnan(result[1, 0]).all() and np.isnan(result[2, 1]).all()
    assert np.isfinite(np.delete(result.reshape(6, 2), [2, 5], axis=0)).all()
    assert undistort_pixels(camera, [500.0, 400.0]).shape == (2,)
    with pytest.raises(InputError, match="shape"):
        undistort_pixels(camera, np.zeros((4, 3)))


# ---------------------------------------------------------------------------------------------
# Triangulation


@pytest.mark.parametrize("name", DISTORTION)
@pytest.mark.parametrize("robust", [True, False])
def test_exact_recovery_without_noise(name: str, robust: bool) -> None:
    cameras = rig(DISTORTION[name])
    points = body(50, 25)
    xy = project(cameras, points)
    result = triangulate(xy, cameras, robust=robust)
    assert result.shape == (50, 25, 3)
    assert result.dtype == np.float64
    np.testing.assert_allclose(result, points, rtol=0, atol=1e-8)
    # the linear solution alone is exact too without noise
    linear = triangulate(xy, cameras, refine_steps=0)
    np.testing.assert_allclose(linear, points, rtol=0, atol=1e-8)


def test_one_pixel_noise_gives_the_expected_error() -> None:
    """The error matches the Cramer-Rao bound from the Jacobian of project (by differences)."""
    cameras = rig(DISTORTION["radial-tangential"])
    points = body(20, 25, seed=1).reshape(-1, 3)
    rng = np.random.default_rng(7)
    xy = project(cameras, points) + rng.normal(scale=1.0, size=(4, len(points), 2))
    result = triangulate(xy[:, None], cameras)[0]
    error2 = np.sum((result - points) ** 2, axis=-1)
    # Fisher information sum_v J_v' J_v (sigma = 1 px), J_v by central differences
    h = 1e-6
    jacobian = np.stack(
        [
            (project(cameras, points + h * e) - project(cameras, points - h * e)) / (2 * h)
            for e in np.eye(3)
        ],
        axis=-1,
    )  # (views, points, 2, 3)
    information = np.einsum("vpai,vpaj->pij", jacobian, jacobian)
    predicted = np.trace(np.linalg.inv(information), axis1=1, axis2=2)
    ratio = error2.mean() / predicted.mean()
    assert 0.8 < ratio < 1.25, ratio
    assert 1e-3 < np.sqrt(error2.mean()) < 5e-3  # about 2 mm at 3-4 m with f = 1500 px
    # residuals: 8 measurements, 3 unknowns, E|r|^2 = 2 (1 - 3 / 8) px^2 per detection
    residual = reprojection_errors(cameras, result[None], xy[:, None])
    assert abs(np.sqrt(np.mean(residual**2)) / np.sqrt(2 * (1 - 3 / 8)) - 1) < 0.1


def test_gross_outlier_is_down_weighted_when_robust() -> None:
    cameras = rig(DISTORTION["radial-tangential"])
    points = body(10, 25, seed=2)
    rng = np.random.default_rng(4)
    xy = project(cameras, points) + rng.normal(scale=0.5, size=(4, 10, 25, 2))
    xy[2] += [60.0, -45.0]  # 75 px off in one of four views

    def error(**options: object) -> float:
        result = triangulate(xy, cameras, **options)  # type: ignore[arg-type]
        return float(np.median(np.linalg.norm(result - points, axis=-1)))

    plain = error(robust=False)
    assert plain > 0.05  # centimetres off: least squares shares the 75 px among the views
    assert error(robust=False, refine_steps=10) == pytest.approx(plain, rel=1e-3)
    # Huber IRLS converges linearly from the linear solution: the default three steps take
    # most of the outlier's pull away, more steps converge (its pull is bounded, not zero)
    assert error() < 0.4 * plain
    assert error(refine_steps=10) < 0.15 * plain
    assert error(refine_steps=10) < 0.01


def test_fewer_than_two_views_is_nan() -> None:
    cameras = rig(DISTORTION["radial-tangential"])
    points = body(3, 4)
    xy = project(cameras, points)
    xy[1:, 0, 0] = np.nan  # seen by one view
    xy[:, 0, 1] = np.nan  # seen by none
    xy[2:, 0, 2] = np.nan  # seen by two: still triangulated
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = triangulate(xy, cameras)
    assert np.isnan(result[0, :2]).all()
    np.testing.assert_allclose(result[0, 2:], points[0, 2:], atol=1e-8)
    np.testing.assert_allclose(result[1:], points[1:], atol=1e-8)
    everything_missing = np.full_like(xy, np.nan)
    assert np.isnan(triangulate(everything_missing, cameras)).all()


def test_point_behind_the_cameras_is_nan() -> None:
    """Pixels consistent with a point behind both cameras give NaN, never that point."""
    k = np.array([[1000.0, 0.0, 500.0], [0.0, 1000.0, 400.0], [0.0, 0.0, 1.0]])
    cameras = [
        CalibratedCamera(f"c{i}", (1000, 800), k, [0.0] * 4, [0.0, 0.0, 0.0], [-0.5 * i, 0, 0])
        for i in range(2)
    ]
    points = np.array([[[0.3, 0.2, 2.0], [0.3, 0.2, -2.0]]])  # in front, behind
    # the pinhole formula K (R X + t) / z, which does not care about the sign of z
    local = np.stack([points + [-0.5 * i, 0, 0] for i in range(2)])
    homogeneous = local @ k.T
    xy = homogeneous[..., :2] / homogeneous[..., 2:]
    result = triangulate(xy, cameras)
    np.testing.assert_allclose(result[0, 0], points[0, 0], atol=1e-9)
    assert np.isnan(result[0, 1]).all()


def test_confidence_weights_pull_towards_the_trusted_views() -> None:
    cameras = rig(DISTORTION["radial-tangential"])
    points = body(5, 25, seed=5)
    xy = project(cameras, points)
    xy[0] += [8.0, 6.0]  # view 0 is 10 px off
    confidence = np.ones(xy.shape[:3])

    def error(weight: float) -> float:
        confidence[0] = weight
        result = triangulate(xy, cameras, confidence, robust=False)
        return float(np.median(np.linalg.norm(result - points, axis=-1)))

    trusted, doubted, ignored = error(1.0), error(0.1), error(0.0)
    assert doubted < 0.5 * trusted
    assert ignored < 1e-8  # confidence 0: the detection is not used
    # weights only matter relative to each other
    confidence[:] = 0.5
    np.testing.assert_allclose(
        triangulate(xy, cameras, confidence), triangulate(xy, cameras), atol=1e-12
    )


def test_tracks_with_confidence_and_min_confidence() -> None:
    cameras = rig(DISTORTION["with k3"])
    points = body(6, 25, seed=6)
    xy = project(cameras, points)
    confidence = np.full(xy.shape[:3], 0.9)
    xy[1, :3] += 40.0  # wrong detections, of low confidence
    confidence[1, :3] = 0.2
    tracks = Tracks(xy=xy, confidence=confidence, views=[c.name for c in cameras])
    kept = triangulate(tracks, cameras, min_confidence=0.0, robust=False)
    assert np.linalg.norm(kept[:3] - points[:3], axis=-1).min() > 1e-4
    np.testing.assert_allclose(kept[3:], points[3:], atol=1e-8)
    removed = triangulate(tracks, cameras, min_confidence=0.3)
    np.testing.assert_allclose(removed, points, atol=1e-8)
    # the same as the array and its confidence given separately
    np.testing.assert_array_equal(
        triangulate(xy, cameras, confidence, min_confidence=0.3), removed
    )


def test_triangulate_normalised_with_rt_matrices() -> None:
    cameras = rig(DISTORTION["radial-tangential"])
    points = body(4, 7, seed=8)
    rays = np.stack([normalised(camera, points) for camera in cameras])
    rays[3, 0] = np.nan
    projections = projection_matrices(cameras)
    assert projections.shape == (4, 3, 4)
    np.testing.assert_allclose(
        projections[1, :, :3], Rotation.from_rotvec(cameras[1].rotation).as_matrix()
    )
    result = triangulate_normalised(rays, projections, np.ones(rays.shape[:-1]))
    assert result.shape == (4, 7, 3)
    np.testing.assert_allclose(result, points, atol=1e-10)
    noisy = rays + np.random.default_rng(9).normal(scale=1e-3, size=rays.shape)
    focal = np.array([c.matrix[0, 0] for c in cameras])
    robust = triangulate_normalised(noisy, projections, scales=focal, huber=5.0)
    assert np.nanmax(np.abs(robust - points)) < 0.05


def test_reprojection_errors_are_pixel_distances() -> None:
    cameras = rig(DISTORTION["radial-tangential"])
    points = body(3, 5, seed=10)
    xy = project(cameras, points)
    xy[2, 1, 4] += [3.0, -4.0]
    xy[0, 0, 0] = np.nan
    errors = reprojection_errors(cameras, points, xy)
    assert errors.shape == (4, 3, 5)
    assert np.isnan(errors[0, 0, 0])
    assert errors[2, 1, 4] == pytest.approx(5.0, abs=1e-9)
    errors[2, 1, 4] = 0.0
    assert np.nanmax(errors) < 1e-9
    missing = points.copy()
    missing[1, 1] = np.nan
    assert np.isnan(reprojection_errors(cameras, missing, xy)[:, 1, 1]).all()


def test_invalid_input_raises_input_error() -> None:
    cameras = rig(DISTORTION["none"])
    xy = project(cameras, body(2, 3))
    with pytest.raises(InputError, match=r"4 views but 3 cameras"):
        triangulate(xy, cameras[:3])
    with pytest.raises(InputError, match="CalibratedCamera"):
        triangulate(xy, [*cameras[:3], "camera"])  # type: ignore[list-item]
    with pytest.raises(InputError, match="refine_steps"):
        triangulate(xy, cameras, refine_steps=-1)
    with pytest.raises(InputError, match="min_confidence"):
        triangulate(xy, cameras, np.ones(xy.shape[:3]), min_confidence=2.0)
    with pytest.raises(InputError, match="shape"):
        triangulate(xy[..., 0], cameras)
    with pytest.raises(InputError, match="projections"):
        triangulate_normalised(np.zeros((2, 5, 2)), np.zeros((3, 3, 4)))
    with pytest.raises(InputError, match="points3d"):
        reprojection_errors(cameras, np.zeros((2, 4, 3)), xy)


def test_pose2sim_demo_fits_the_detections_better_than_linear(shared_data: Path) -> None:
    """Real OpenPose detections and Qualisys calibration: the data README finds ~13 px (DLT)."""
    cameras = read_calibration(shared_data / CALIBRATION)
    tracks = read_tracks(shared_data / TRIAL, format="openpose").with_min_confidence(0.3)
    result = triangulate(tracks, cameras)
    linear = triangulate(tracks, cameras, refine_steps=0)
    seen = np.count_nonzero(tracks.observed, axis=0) >= 2
    assert np.isfinite(result[seen]).all()
    assert np.isnan(result[~seen]).all()
    robust_error = np.nanmedian(reprojection_errors(cameras, result, tracks))
    linear_error = np.nanmedian(reprojection_errors(cameras, linear, tracks))
    assert 10 < linear_error < 14
    assert robust_error < linear_error - 1.5
