"""The self-calibration's standard deviations against the simulator's truth.

Each case adjusts the true cameras and points of a small simulated lab to its noisy
detections (a few iterations: the start is the truth, so the test is fast and measures
the covariance, not the start), then checks that the true errors, after the similarity
alignment compare_calibrations makes, lie within 2 sigma often enough, and that sigma
shrinks with less noise and more frames. The full benchmark (40 labs through
reconstruct) is benchmarks/bench_uncertainty.py.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mvfactor.calibration import Intrinsics, PinholeParameters, bundle_adjust
from mvfactor.calibration.uncertainty import (
    _alignment_map,
    camera_uncertainty,
    gauge_directions,
)
from mvfactor.evaluate import compare_calibrations
from mvfactor.simulate_lab import simulate_lab


def adjusted(seed, noise_px=2.0, n_frames=60):
    """Adjust a lab's truth to its detections; return (cameras, uncertainty, truth)."""
    lab = simulate_lab(
        n_views=4,
        n_points=20,
        n_frames=n_frames,
        noise_px=noise_px,
        principal_offset=0.0,
        k1_max=0.0,
        seed=seed,
    )
    truth = lab.cameras
    start = PinholeParameters(
        rotations=Rotation.from_rotvec([c.rotation for c in truth]).as_matrix(),
        translations=np.array([c.translation for c in truth]),
        focal=np.array([c.matrix[0, 0] for c in truth]),
        principal=np.array([c.matrix[:2, 2] for c in truth]),
        distortion=np.zeros((len(truth), 5)),
    )
    weights = np.nan_to_num(lab.tracks.confidence, nan=0.0)
    model = Intrinsics()
    bundle = bundle_adjust(start, lab.points3d, lab.tracks.xy, weights, model, max_iterations=30)
    names = lab.tracks.views
    uncertainty = camera_uncertainty(bundle, lab.tracks.xy, weights, model, names)
    cameras = bundle.cameras.to_cameras(names, [c.size for c in truth])
    centroid = np.nanmean(bundle.points.reshape(-1, 3), axis=0)
    distance = np.mean([np.linalg.norm(c.centre - centroid) for c in cameras])
    return cameras, uncertainty, truth, distance


@pytest.fixture(scope="module")
def cases():
    return [adjusted(seed) for seed in range(6)]


def test_the_true_errors_lie_within_two_sigma(cases):
    covered = {"focal": [], "centre": [], "orientation": []}
    for cameras, sigma, truth, distance in cases:
        comparison = compare_calibrations(cameras, truth)
        # the centres' sigma is in units of the cameras' mean distance from the points
        unit = comparison.scale * distance
        for f, camera in enumerate(comparison.cameras):
            covered["focal"].append(abs(camera.focal_error) <= 2 * sigma.focal_percent[f])
            covered["centre"].append(camera.centre_error <= 2 * sigma.centre[f] * unit)
            covered["orientation"].append(camera.orientation_error <= 2 * sigma.orientation_deg[f])
    for quantity, hits in covered.items():
        assert np.mean(hits) >= 0.7, quantity
    # and the sigmas are not so large that anything passes: the errors are comparable
    errors = [
        abs(c.focal_error) / s
        for cameras, sigma, truth, _ in cases
        for c, s in zip(
            compare_calibrations(cameras, truth).cameras, sigma.focal_percent, strict=True
        )
    ]
    assert 0.2 < np.median(errors) < 1.5


def test_sigma_shrinks_with_less_noise_and_more_frames():
    _, noisy, _, _ = adjusted(11, noise_px=3.0)
    _, clean, _, _ = adjusted(11, noise_px=1.0)
    _, longer, _, _ = adjusted(11, noise_px=3.0, n_frames=180)
    # independent noise: sigma ~ noise (3x) and ~ 1 / sqrt(frames) (sqrt 3)
    ratio = noisy.focal_percent / clean.focal_percent
    assert np.all((ratio > 2.0) & (ratio < 4.5))
    assert np.all(noisy.orientation_deg > 2.0 * clean.orientation_deg)
    assert np.all(longer.focal_percent < noisy.focal_percent / 1.3)
    assert np.all(longer.centre < noisy.centre / 1.3)


def test_thegauge_directions_leave_the_comparison_points_a_similarity():
    rng = np.random.default_rng(0)
    rotations = Rotation.random(3, random_state=1).as_matrix()
    translations = rng.normal(size=(3, 3)) + [0, 0, 5]
    n_c = 6 * 3 + 3
    gauge = gauge_directions(rotations, translations, n_c)
    moved = _alignment_map(rotations, translations, n_c) @ gauge  # (36, 7)
    centres = -np.einsum("fji,fj->fi", rotations, translations)
    spread = np.mean(np.linalg.norm(centres - centres.mean(axis=0), axis=1))
    points = np.concatenate(
        [[c, *(c + spread * r)] for c, r in zip(centres, rotations, strict=True)]
    )
    blocks = moved.reshape(12, 3, 7)
    # a rotation omega moves p by omega x p = -[p]x omega
    skew = np.array([[[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]] for p in points])
    np.testing.assert_allclose(blocks[:, :, 0:3], -skew, atol=1e-12)
    # a translation moves every point alike; a scale moves each by itself
    np.testing.assert_allclose(
        blocks[:, :, 3:6], np.broadcast_to(np.eye(3), (12, 3, 3)), atol=1e-12
    )
    np.testing.assert_allclose(blocks[:, :, 6], points, atol=1e-12)
