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
    """As often as BENCHMARKS.md claims (93-98% within 2 sigma over 159 cameras), and
    the sigmas are not inflated: the errors fill them as a normal error does (within
    1 sigma about 2/3 of the time, median error about 0.7 sigma).

    Measured on these 24 cameras: within 2 sigma 95.8% (focal), 91.7% (centre), 100%
    (orientation); within 1 sigma 67%, 71%, 46%; median error / sigma 0.64, 0.80, 1.09.
    Tenfold sigmas would put every error within 1 sigma at a median of 0.1.
    """
    ratios = {"focal": [], "centre": [], "orientation": []}  # true error / sigma
    for cameras, sigma, truth, distance in cases:
        comparison = compare_calibrations(cameras, truth)
        # the centres' sigma is in units of the cameras' mean distance from the points
        unit = comparison.scale * distance
        for f, camera in enumerate(comparison.cameras):
            ratios["focal"].append(abs(camera.focal_error) / sigma.focal_percent[f])
            ratios["centre"].append(camera.centre_error / (sigma.centre[f] * unit))
            ratios["orientation"].append(camera.orientation_error / sigma.orientation_deg[f])
    for quantity, values in ratios.items():
        values = np.array(values)
        assert len(values) == 24
        # the claim: at most 3 of 24 cameras outside 2 sigma (93-98% over 159 measured)
        assert np.mean(values <= 2.0) >= 0.875, (quantity, np.sort(values))
        # not inflated: errors beyond 1 sigma are common, the median error is a fair
        # part of sigma (a normal |error| has its median at 0.67 sigma)
        assert np.mean(values <= 1.0) <= 0.85, (quantity, np.sort(values))
        assert 0.35 < np.median(values) < 1.6, (quantity, np.median(values))
    pooled = np.concatenate([np.array(v) for v in ratios.values()])
    assert np.mean(pooled <= 2.0) >= 0.92  # 95.8% measured (72 camera quantities)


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
