"""Comparing an estimated calibration and 3-D points with a reference, up to a similarity."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mvfactor.alignment import SimilarityTransform, align_similarity
from mvfactor.errors import InputError
from mvfactor.evaluate import CalibrationComparison, compare_calibrations, compare_points
from mvfactor.io.calibration import CalibratedCamera

# The estimated world is the reference world moved by X_est = S0 R0 X_ref + T0, so the
# comparison must recover the inverse: scale 1 / S0, rotation R0^T, translation
# -R0^T T0 / S0.
S0 = 0.37
R0 = Rotation.from_rotvec([0.4, -1.1, 0.7]).as_matrix()
T0 = np.array([2.0, -5.0, 0.8])
FLIP_Z = np.diag([1.0, 1.0, -1.0])
DELTA = 0.05  # 5 cm
ANGLE = 0.5  # degrees
# Exact data: errors are rounding only (a few 1e-16 relative; centres of ~3.5 m).
EXACT = 1e-9


def look_at(
    name: str, centre: list[float], focal: float = 1700.0, distortions: object = None
) -> CalibratedCamera:
    """A 1920 x 1080 camera at ``centre`` looking at (0, 0, 1) with the world's z up."""
    c = np.asarray(centre, dtype=np.float64)
    z = np.array([0.0, 0.0, 1.0]) - c
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)  # down in the image
    rotation = np.stack([x, y, z])
    matrix = np.array([[focal, 0.0, 955.0], [0.0, focal * 1.002, 541.0], [0.0, 0.0, 1.0]])
    k = [-0.11, 0.023, 1.2e-3, -4e-4] if distortions is None else distortions
    return CalibratedCamera(
        name, (1920, 1080), matrix, k, Rotation.from_matrix(rotation).as_rotvec(), -rotation @ c
    )


def reference_cameras() -> list[CalibratedCamera]:
    """Five cameras around the origin at about 3.5 m and different heights."""
    angles = np.radians([0.0, 70.0, 150.0, 215.0, 290.0])
    radii = [3.5, 3.3, 3.7, 3.4, 3.6]
    heights = [1.2, 2.4, 1.0, 1.8, 2.9]
    focals = [1700.0, 1690.0, 1712.0, 1705.0, 1698.0]
    return [
        look_at(
            f"cam_{i + 1:02d}",
            [r * np.cos(a), r * np.sin(a), h],
            focal=f,
            distortions=[-0.11, 0.023, 1.2e-3, -4e-4, 0.004] if i == 3 else None,
        )
        for i, (a, r, h, f) in enumerate(zip(angles, radii, heights, focals, strict=True))
    ]


def express(
    camera: CalibratedCamera,
    scale: float = S0,
    rotation: np.ndarray = R0,
    translation: np.ndarray = T0,
    *,
    flip: bool = False,
    name: str | None = None,
) -> CalibratedCamera:
    """The same physical camera in the world X' = scale rotation X + translation.

    ``flip`` reverses the viewing direction too (for an improper ``rotation``: the mirror
    image an affine reconstruction cannot tell apart).
    """
    centre = scale * rotation @ camera.centre + translation
    r = camera.rotation_matrix @ rotation.T
    if flip:
        r = FLIP_Z @ r
    return CalibratedCamera(
        camera.name if name is None else name,
        camera.size,
        camera.matrix,
        camera.distortions,
        Rotation.from_matrix(r).as_rotvec(),
        -r @ centre,
    )


def to_estimated(points: np.ndarray) -> np.ndarray:
    return S0 * points @ R0.T + T0


def scene(n: int = 200, seed: int = 0) -> np.ndarray:
    """Reference-world points in the middle of the rig, seen by every camera."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(n, 3)) * [1.0, 1.0, 0.9] + [0.0, 0.0, 1.0]


def moved(camera: CalibratedCamera, offset: np.ndarray) -> CalibratedCamera:
    """``camera`` with its centre moved by ``offset``, its orientation kept."""
    centre = camera.centre + offset
    return CalibratedCamera(
        camera.name,
        camera.size,
        camera.matrix,
        camera.distortions,
        camera.rotation,
        -camera.rotation_matrix @ centre,
    )


def turned(camera: CalibratedCamera, degrees: float, axis: list[float]) -> CalibratedCamera:
    """``camera`` turned by ``degrees`` about ``axis`` (its own frame), its centre kept."""
    unit = np.asarray(axis) / np.linalg.norm(axis)
    r = Rotation.from_rotvec(np.radians(degrees) * unit).as_matrix() @ camera.rotation_matrix
    return CalibratedCamera(
        camera.name,
        camera.size,
        camera.matrix,
        camera.distortions,
        Rotation.from_matrix(r).as_rotvec(),
        -r @ camera.centre,
    )


def with_focal(camera: CalibratedCamera, factor: float) -> CalibratedCamera:
    matrix = camera.matrix.copy()
    matrix[0, 0] *= factor
    matrix[1, 1] *= factor
    return CalibratedCamera(
        camera.name,
        camera.size,
        matrix,
        camera.distortions,
        camera.rotation,
        camera.translation,
    )


def errors(comparison: CalibrationComparison) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    cameras = comparison.cameras
    return (
        np.array([c.centre_error for c in cameras]),
        np.array([c.orientation_error for c in cameras]),
        np.array([c.focal_error for c in cameras]),
    )


# ---------------------------------------------------------------------------------------------
# The fixture itself, checked with the independent forward model


def test_expressed_cameras_see_the_same_pixels():
    # express() must give the same physical cameras: same pixels for the same physical point.
    points = scene()
    for camera in reference_cameras():
        np.testing.assert_allclose(
            express(camera).project(to_estimated(points)), camera.project(points), atol=1e-6
        )
        assert np.isfinite(camera.project(points)).all()  # every point in front


# ---------------------------------------------------------------------------------------------
# compare_calibrations


def test_same_cameras_in_another_world_give_zero_errors_and_the_inverse_transform():
    reference = reference_cameras()
    estimated = [express(c, name=f"estimated {i}") for i, c in enumerate(reference)]
    comparison = compare_calibrations(estimated, reference)

    assert not comparison.mirrored
    np.testing.assert_allclose(comparison.scale, 1 / S0, rtol=EXACT)
    np.testing.assert_allclose(comparison.rotation, R0.T, atol=EXACT)
    np.testing.assert_allclose(comparison.translation, -R0.T @ T0 / S0, atol=EXACT)
    centre, orientation, focal = errors(comparison)
    np.testing.assert_allclose(centre, 0, atol=EXACT)
    np.testing.assert_allclose(orientation, 0, atol=EXACT)
    np.testing.assert_allclose(focal, 0, atol=EXACT)
    assert comparison.max_centre_error < EXACT
    assert comparison.max_orientation_error < EXACT
    assert comparison.max_principal_point_error == 0.0
    first = comparison.cameras[0]
    assert (first.name, first.reference_name) == ("estimated 0", "cam_01")
    assert first.focal == pytest.approx((1700.0 + 1700.0 * 1.002) / 2, rel=1e-15)
    assert first.distortions == (-0.11, 0.023, 1.2e-3, -4e-4)
    assert comparison.cameras[3].reference_distortions == (-0.11, 0.023, 1.2e-3, -4e-4, 0.004)
    np.testing.assert_allclose(first.centre, reference[0].centre, atol=EXACT)
    # The aligned cameras are the reference cameras (names and intrinsics kept).
    for aligned, ref in zip(comparison.aligned_cameras(), reference, strict=True):
        np.testing.assert_allclose(aligned.translation, ref.translation, atol=EXACT)
        np.testing.assert_allclose(aligned.rotation_matrix, ref.rotation_matrix, atol=EXACT)
        np.testing.assert_array_equal(aligned.matrix, ref.matrix)
    assert comparison.aligned_cameras()[2].name == "estimated 2"


def test_projections_are_invariant_under_the_alignment():
    # The independent check that the camera transform is right: an estimated camera sees
    # an estimated-world point where the reference camera sees the transformed point.
    reference = reference_cameras()
    estimated = [express(c) for c in reference]
    comparison = compare_calibrations(estimated, reference)
    points = to_estimated(scene(seed=3))
    mapped = comparison.transform_points(points)
    np.testing.assert_allclose(mapped, scene(seed=3), atol=EXACT)
    for est, ref, aligned in zip(estimated, reference, comparison.aligned_cameras(), strict=True):
        pixels = est.project(points)
        np.testing.assert_allclose(ref.project(mapped), pixels, atol=1e-6)
        np.testing.assert_allclose(aligned.project(mapped), pixels, atol=1e-6)


def test_aligned_cameras_keep_their_pixels_whatever_the_fit():
    # Moving a camera with its world never changes what it sees, even when the estimate
    # disagrees with the reference (here: a perturbed camera, an imperfect fit).
    reference = reference_cameras()
    estimated = [express(c) for c in reference]
    estimated[1] = express(moved(turned(reference[1], 2.0, [1, 0, 0]), np.array([0.2, 0, 0])))
    comparison = compare_calibrations(estimated, reference)
    assert comparison.max_centre_error > 0.01
    points = to_estimated(scene(seed=4))
    mapped = comparison.transform_points(points)
    for est, aligned in zip(estimated, comparison.aligned_cameras(), strict=True):
        np.testing.assert_allclose(aligned.project(mapped), est.project(points), atol=1e-6)
        np.testing.assert_allclose(aligned.centre, comparison.transform_points(est.centre))


def test_focal_error_is_reported_exactly():
    # Intrinsics do not enter the fit, so the alignment stays exact.
    reference = reference_cameras()
    estimated = [express(c) for c in reference]
    estimated[2] = with_focal(estimated[2], 1.02)
    comparison = compare_calibrations(estimated, reference)
    centre, orientation, focal = errors(comparison)
    np.testing.assert_allclose(focal, [0, 0, 2.0, 0, 0], atol=EXACT)
    np.testing.assert_allclose(centre, 0, atol=EXACT)
    np.testing.assert_allclose(orientation, 0, atol=EXACT)
    assert comparison.max_focal_error == pytest.approx(2.0, abs=EXACT)
    assert comparison.mean_focal_error == pytest.approx(0.4, abs=EXACT)
    # Signed: a focal length too short is negative.
    estimated[2] = with_focal(express(reference[2]), 0.97)
    assert compare_calibrations(estimated, reference).cameras[2].focal_error == pytest.approx(
        -3.0, abs=EXACT
    )


def test_principal_point_difference():
    reference = reference_cameras()
    estimated = [express(c) for c in reference]
    matrix = estimated[0].matrix.copy()
    matrix[:2, 2] += [3.0, -4.0]
    c = estimated[0]
    estimated[0] = CalibratedCamera(
        c.name, c.size, matrix, c.distortions, c.rotation, c.translation
    )
    comparison = compare_calibrations(estimated, reference)
    assert comparison.cameras[0].principal_point_error == pytest.approx(5.0, abs=1e-12)
    assert comparison.max_principal_point_error == pytest.approx(5.0, abs=1e-12)
    assert comparison.mean_principal_point_error == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("k", [0, 2, 4])
def test_centre_perturbation_fitted_without_that_camera_is_exact(k):
    # Fitted on the four exact cameras, the transform is exact, so the perturbed camera
    # reports exactly its 5 cm (and its orientation, untouched, 0).
    reference = reference_cameras()
    offset = DELTA * np.array([0.6, -0.48, 0.64]) / np.linalg.norm([0.6, -0.48, 0.64])
    estimated = [express(c) for c in reference]
    estimated[k] = express(moved(reference[k], offset))
    others = [i for i in range(5) if i != k]
    comparison = compare_calibrations(estimated, reference, fit_cameras=others)
    centre, orientation, _ = errors(comparison)
    expected = np.zeros(5)
    expected[k] = DELTA
    np.testing.assert_allclose(centre, expected, atol=EXACT)
    np.testing.assert_allclose(orientation, 0, atol=EXACT)
    np.testing.assert_allclose(comparison.cameras[k].centre - reference[k].centre, offset)
    assert comparison.fit_cameras == tuple(others)


@pytest.mark.parametrize("k", [1, 3])
def test_orientation_perturbation_fitted_without_that_camera_is_exact(k):
    reference = reference_cameras()
    estimated = [express(c) for c in reference]
    estimated[k] = express(turned(reference[k], ANGLE, [0.3, 0.9, -0.3]))
    comparison = compare_calibrations(
        estimated, reference, fit_cameras=[i for i in range(5) if i != k]
    )
    centre, orientation, _ = errors(comparison)
    expected = np.zeros(5)
    expected[k] = ANGLE
    np.testing.assert_allclose(orientation, expected, atol=EXACT)
    np.testing.assert_allclose(centre, 0, atol=EXACT)


def pattern_residual(comparison, estimated, reference) -> float:
    """Sum of squared distances of the fit's points under the comparison's transform.

    Recomputed here from the definition in ``compare_calibrations``' docstring: per camera,
    its centre and the points at distance d along its three axes.
    """

    def points(cameras):
        centres = np.stack([c.centre for c in cameras])
        d = np.linalg.norm(centres - centres.mean(axis=0), axis=1).mean()
        out = []
        for camera, centre in zip(cameras, centres, strict=True):
            axes = camera.rotation_matrix
            out += [centre, *(centre + d * axis for axis in axes)]
        return np.array(out)

    mapped = comparison.transform_points(points(estimated))
    return float(np.sum((mapped - points(reference)) ** 2))


@pytest.mark.parametrize("k", range(5))
def test_centre_perturbation_with_the_least_squares_fit(k):
    # Fitted on all cameras, the least squares spread the 5 cm: the translation alone
    # moves every camera by about delta / n (n = 5 cameras: 1 cm) towards the perturbed
    # one, and the rotation and scale absorb a little more (its 5 cm are a lever on the
    # rig). Bounds: the perturbed camera keeps more than half of delta and no more than
    # delta (the fit cannot do worse there than the true transform), each other camera
    # gets less than half, every camera turns by less than 0.25 deg (the rig's rotation:
    # 5 cm at 3.5 m is 0.8 deg, shared). The fit's residual is at most the true
    # transform's, which is the optimality of least squares.
    reference = reference_cameras()
    offset = DELTA * np.array([0.6, -0.48, 0.64]) / np.linalg.norm([0.6, -0.48, 0.64])
    estimated = [express(c) for c in reference]
    estimated[k] = express(moved(reference[k], offset))
    comparison = compare_calibrations(estimated, reference)
    centre, orientation, _ = errors(comparison)
    assert DELTA / 2 < centre[k] <= DELTA
    assert np.argmax(centre) == k
    assert np.delete(centre, k).max() < DELTA / 2
    assert orientation.max() < 0.25
    exact = compare_calibrations(estimated, reference, fit_cameras=np.delete(range(5), k))
    assert pattern_residual(comparison, estimated, reference) <= pattern_residual(
        exact, estimated, reference
    )


@pytest.mark.parametrize("k", range(5))
def test_orientation_perturbation_with_the_least_squares_fit(k):
    # A 0.5 deg turn moves two axis points of the 20 by d * 0.5 deg; the fit's rotation
    # takes about 1 / n of it (n = 5), so every other camera turns by well under 0.1 deg,
    # the perturbed camera keeps more than 0.4 deg, and the centres move by less than
    # d * 0.1 deg (6 mm at d = 3.5 m).
    reference = reference_cameras()
    estimated = [express(c) for c in reference]
    estimated[k] = express(turned(reference[k], ANGLE, [0.3, 0.9, -0.3]))
    comparison = compare_calibrations(estimated, reference)
    centre, orientation, _ = errors(comparison)
    assert 0.4 < orientation[k] <= ANGLE
    assert np.delete(orientation, k).max() < 0.1
    assert centre.max() < 0.006


def test_two_cameras_and_coplanar_rings_suffice():
    # Centres alone cannot fix a similarity for two cameras (or three on a line); with
    # their orientations the fit is exact.
    angles = np.radians([0.0, 120.0, 240.0])
    ring = [
        look_at(f"c{i}", [3.5 * np.cos(a), 3.5 * np.sin(a), 1.0]) for i, a in enumerate(angles)
    ]
    for reference in (reference_cameras()[:2], ring, ring[:2]):
        comparison = compare_calibrations([express(c) for c in reference], reference)
        np.testing.assert_allclose(comparison.scale, 1 / S0, rtol=EXACT)
        np.testing.assert_allclose(comparison.rotation, R0.T, atol=EXACT)
        assert comparison.max_centre_error < EXACT
        assert comparison.max_orientation_error < EXACT


def test_mirrored_estimate():
    # The estimate is the mirror image (an improper world transform, the cameras' viewing
    # directions reversed, as an affine reconstruction's mirror ambiguity gives).
    reference = reference_cameras()
    mirror = R0 @ np.diag([1.0, -1.0, 1.0])
    estimated = [express(c, rotation=mirror, flip=True) for c in reference]

    comparison = compare_calibrations(estimated, reference, allow_mirror=True)
    assert comparison.mirrored
    assert comparison.transform.is_reflection
    np.testing.assert_allclose(comparison.scale, 1 / S0, rtol=EXACT)
    np.testing.assert_allclose(comparison.rotation, mirror.T, atol=EXACT)
    assert comparison.max_centre_error < EXACT
    assert comparison.max_orientation_error < EXACT
    for aligned, ref in zip(comparison.aligned_cameras(), reference, strict=True):
        np.testing.assert_allclose(aligned.rotation_matrix, ref.rotation_matrix, atol=EXACT)
        np.testing.assert_allclose(aligned.translation, ref.translation, atol=EXACT)
    mapped = comparison.transform_points(S0 * scene() @ mirror.T + T0)
    np.testing.assert_allclose(mapped, scene(), atol=EXACT)
    assert "reflection" in comparison.format_table()

    # Rotations only (the default): no reflection, and large errors.
    proper = compare_calibrations(estimated, reference)
    assert not proper.mirrored
    assert proper.max_orientation_error > 10.0

    # Allowing a mirror does not invent one.
    plain = compare_calibrations([express(c) for c in reference], reference, allow_mirror=True)
    assert not plain.mirrored
    assert plain.max_centre_error < EXACT


def test_calibration_input_errors():
    reference = reference_cameras()
    estimated = [express(c) for c in reference]
    with pytest.raises(InputError, match="as many estimated as reference cameras, got 4 and 5"):
        compare_calibrations(estimated[:4], reference)
    with pytest.raises(InputError, match="at least two cameras"):
        compare_calibrations(estimated[:1], reference[:1])
    with pytest.raises(InputError, match="at least two cameras"):
        compare_calibrations(estimated, reference, fit_cameras=[3])
    with pytest.raises(InputError, match="distinct camera indices from 0 to 4"):
        compare_calibrations(estimated, reference, fit_cameras=[0, 5])
    with pytest.raises(InputError, match="distinct camera indices"):
        compare_calibrations(estimated, reference, fit_cameras=[1, 1])
    with pytest.raises(InputError, match="CalibratedCamera"):
        compare_calibrations([*estimated[:4], "cam"], reference)  # type: ignore[list-item]
    same = [look_at("a", [3.5, 0.0, 1.0]), look_at("b", [3.5, 0.0, 1.0])]
    with pytest.raises(InputError, match="distinct centres"):
        compare_calibrations(same, same)
    comparison = compare_calibrations(estimated, reference)
    with pytest.raises(InputError, match=r"shape \(\.\.\., 3\)"):
        comparison.transform_points(np.zeros((4, 2)))


def test_calibration_to_dict_and_table():
    reference = reference_cameras()
    estimated = [express(c) for c in reference]
    estimated[2] = with_focal(estimated[2], 1.02)
    estimated[4] = express(moved(reference[4], np.array([0.0, 0.0, DELTA])))
    comparison = compare_calibrations(estimated, reference, fit_cameras=[0, 1, 2, 3])
    data = comparison.to_dict()
    text = json.dumps(data, allow_nan=False)  # plain values only
    assert json.loads(text) == data
    assert data["transform"]["mirrored"] is False
    assert data["transform"]["scale"] == pytest.approx(1 / S0)
    assert np.shape(data["transform"]["rotation"]) == (3, 3)
    assert data["fit_cameras"] == ["cam_01", "cam_02", "cam_03", "cam_04"]
    assert data["summary"]["max_abs_focal_error_percent"] == pytest.approx(2.0)
    assert data["summary"]["max_centre_error"] == pytest.approx(DELTA)
    assert data["summary"]["mean_centre_error"] == pytest.approx(DELTA / 5)
    cam = data["cameras"][2]
    assert cam["focal_error_percent"] == pytest.approx(2.0)
    assert cam["reference_focal_px"] == pytest.approx((1712.0 + 1712.0 * 1.002) / 2)
    assert len(cam["distortions"]) == 4 and isinstance(cam["distortions"][0], float)
    assert len(data["cameras"][3]["reference_distortions"]) == 5

    table = comparison.format_table()
    assert table == str(comparison)
    lines = table.splitlines()
    assert lines[0] == "camera  focal est  focal ref  focal err  pp err  centre err  orient err"
    assert len(lines) == 1 + 5 + 2 + 1
    assert lines[3].startswith("cam_03") and "+2.00 %" in lines[3]
    assert "0.050 m" in lines[5]
    assert lines[6].startswith("max") and lines[7].startswith("mean")
    assert lines[8].startswith("transform (estimated -> reference): scale 2.7027")
    assert "0.050 mm" in comparison.format_table(unit="mm")


# ---------------------------------------------------------------------------------------------
# compare_points


def offset_scene(seed: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """6 frames x 4 points in the reference world, and the estimate with point 2 off by 1 cm."""
    truth = scene(24, seed=seed).reshape(6, 4, 3)
    off = truth.copy()
    off[:, 2] += [0.0, 0.006, 0.008]  # 1 cm
    return truth, to_estimated(off)


def test_points_with_the_cameras_transform_hand_computed():
    reference = reference_cameras()
    comparison = compare_calibrations([express(c) for c in reference], reference)
    truth, estimate = offset_scene()
    estimate[0, 1] = np.nan  # missing in the estimate
    truth[2, 3, 0] = np.nan  # missing in the reference
    result = compare_points(estimate, truth, transform=comparison, names=["a", "b", "c", "d"])
    # 22 pairs: six of 1 cm (point c), sixteen of 0.
    assert result.n_pairs == 22
    assert not result.fitted
    assert result.transform is comparison.transform
    assert result.mean == pytest.approx(0.06 / 22, abs=EXACT)
    assert result.median == pytest.approx(0.0, abs=EXACT)
    assert result.rms == pytest.approx(np.sqrt(6e-4 / 22), abs=EXACT)
    # 95th percentile, linear: position 0.95 * 21 = 19.95 of the sorted 22, both 1 cm
    assert result.p95 == pytest.approx(0.01, abs=EXACT)
    np.testing.assert_allclose(result.per_point, [0, 0, 0.01, 0], atol=EXACT)
    np.testing.assert_array_equal(result.per_point_pairs, [6, 5, 6, 5])
    assert np.isnan(result.distances[0, 1]) and np.isnan(result.distances[2, 3])
    # A SimilarityTransform does the same.
    same = compare_points(estimate, truth, transform=comparison.transform)
    np.testing.assert_array_equal(same.distances, result.distances)


def test_points_with_their_own_alignment():
    truth, estimate = offset_scene()
    exact = compare_points(to_estimated(truth), truth)
    assert exact.fitted
    assert exact.n_pairs == 24
    assert exact.mean < EXACT and exact.p95 < EXACT
    np.testing.assert_allclose(exact.transform.scale, 1 / S0, rtol=EXACT)
    np.testing.assert_allclose(exact.transform.rotation, R0.T, atol=EXACT)

    # With the offset point, the best alignment is Umeyama's on these pairs.
    result = compare_points(estimate, truth)
    best = align_similarity(estimate, truth)
    np.testing.assert_allclose(
        result.distances, np.linalg.norm(best(estimate) - truth, axis=-1), atol=EXACT
    )
    # The best alignment cannot do worse (in RMS) than the true transform.
    assert result.rms <= np.sqrt(6e-4 / 24) + EXACT
    assert result.per_point.argmax() == 2

    # A mirrored estimate needs allow_mirror.
    mirrored = to_estimated(truth) * [1.0, 1.0, -1.0]
    assert compare_points(mirrored, truth).mean > 0.05
    flipped = compare_points(mirrored, truth, allow_mirror=True)
    assert flipped.transform.is_reflection and flipped.mean < EXACT


def test_points_to_dict_and_table():
    reference = reference_cameras()
    comparison = compare_calibrations([express(c) for c in reference], reference)
    truth, estimate = offset_scene()
    truth[:, 3] = np.nan  # point d never in the reference
    result = compare_points(estimate, truth, transform=comparison, names=["a", "b", "c", "d"])
    data = result.to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    assert data["n_pairs"] == 18
    assert data["aligned_on"] == "given"
    assert data["mean"] == pytest.approx(0.06 / 18)
    assert data["per_point"][2] == {"name": "c", "n_pairs": 6, "mean": pytest.approx(0.01)}
    assert data["per_point"][3] == {"name": "d", "n_pairs": 0, "mean": None}
    assert (
        compare_points(estimate, truth, transform=comparison).to_dict()["per_point"][0]["name"]
        == "0"
    )

    lines = result.format_table().splitlines()
    assert lines[0] == "aligned by the given transform"  # the caption above its table
    assert lines[1].split() == ["points", "pairs", "mean", "median", "rms", "p95"]
    assert lines[2].split()[:3] == ["all", "18", f"{0.06 / 18:.4f}"]
    assert [line.split()[0] for line in lines[3:7]] == ["a", "b", "c", "d"]
    assert lines[5].split()[1:3] == ["6", "0.0100"]
    assert str(result) == result.format_table()
    assert len(compare_points(estimate, truth).format_table().splitlines()) == 3


def test_point_input_errors():
    truth, estimate = offset_scene()
    with pytest.raises(InputError, match="same shape"):
        compare_points(estimate[:, :3], truth)
    with pytest.raises(InputError, match="same shape"):
        compare_points(estimate.reshape(-1, 3), truth.reshape(-1, 3))
    with pytest.raises(InputError, match="4 strings"):
        compare_points(estimate, truth, names=["a", "b"])
    with pytest.raises(InputError, match="at least one point finite in both"):
        compare_points(estimate, np.full_like(truth, np.nan))
    with pytest.raises(InputError, match="at least 3 corresponding points"):
        compare_points(estimate[:1, :2], truth[:1, :2])
    with pytest.raises(InputError, match="CalibrationComparison or a SimilarityTransform"):
        compare_points(estimate, truth, transform="best")  # type: ignore[arg-type]
    identity = SimilarityTransform(1.0, np.eye(3), np.zeros(3))
    assert compare_points(truth, truth, transform=identity).mean == 0.0


# --- the command line: every length in the reference's unit (issue 22) ------------------


def _evaluate(cwd, *args):
    from helpers import run

    process = run(cwd, "evaluate", *args)
    assert process.returncode == 0, process.stderr
    return process.stdout


def _length_cells(text):
    """Every '<number> <unit>' of the tables (not px, %, deg)."""
    import re

    units = re.findall(r"-?\d+\.\d+ ([a-z-]+)\b", text)
    return [unit for unit in units if unit not in ("px", "deg")]


def test_evaluate_in_millimetres_for_a_millimetre_reference(tmp_path, shared_data):
    """The anipose mouse's calibration is in mm: evaluate printed '186.777 m' before."""
    from helpers import run
    from mvfactor.io.calibration import read_calibration, write_calibration

    mouse = shared_data / "sleap-anipose-mouse"
    reference = mouse / "calibration.toml"
    process = run(tmp_path, "reconstruct", mouse, "--calibration", reference, "-o", "out")
    assert process.returncode == 0, process.stderr
    # our result in metres, saying so: the transform into the reference world is x1000
    metres = [
        CalibratedCamera(c.name, c.size, c.matrix, c.distortions, c.rotation, c.translation / 1e3)
        for c in read_calibration(reference)
    ]
    write_calibration(tmp_path / "out" / "calibration.toml", metres, {"units": "m"})
    out = _evaluate(tmp_path, "out", "--reference-calibration", reference)
    assert "Units: mm (" in out and "guessed from its cameras' spacing" in out
    assert "scale 1000" in out and "0.000 mm" in out
    cells = _length_cells(out.split("Cameras against", 1)[1])
    assert cells and set(cells) == {"mm"}, out
    saved = json.loads((tmp_path / "out" / "evaluation.json").read_text())
    assert saved["units"] == "mm"
    # a unit the file states wins over the guess; --reference-units over both
    stated = tmp_path / "stated.toml"
    write_calibration(stated, read_calibration(reference), {"units": "m"})
    assert "Units: m (stated in stated.toml)" in _evaluate(
        tmp_path, "out", "--reference-calibration", "stated.toml"
    )
    given = _evaluate(
        tmp_path, "out", "--reference-calibration", reference, "--reference-units", "cm"
    )
    assert "Units: cm (given" in given and set(_length_cells(given.split("Cameras", 1)[1])) == {
        "cm"
    }


def test_the_unit_of_a_calibration_that_does_not_state_it(shared_data):
    from mvfactor.io.calibration import guess_calibration_units, read_calibration

    pose2sim = shared_data / "pose2sim-demo" / "S00_Calibration" / "Calib_qualisys.toml"
    mouse = shared_data / "sleap-anipose-mouse" / "calibration.toml"
    assert guess_calibration_units(read_calibration(pose2sim))[0] == "m"  # Qualisys: metres
    unit, spacing = guess_calibration_units(read_calibration(mouse))
    assert unit == "mm" and 200 < spacing < 500  # a mouse arena's cameras, ~0.3 m apart


def test_evaluate_a_simulation_against_its_truth(tmp_path):
    """`mvfactor simulate`, `reconstruct`, then `evaluate --reference-points truth.csv`."""
    from helpers import run

    assert run(tmp_path, "simulate", "-o", "sim").returncode == 0
    assert run(tmp_path, "reconstruct", "sim/tracks.csv", "-o", "res").returncode == 0
    out = _evaluate(tmp_path, "res", "--reference-points", "sim/truth.csv")
    assert "Units: m (stated in sim/truth_cameras.json)" in out
    saved = json.loads((tmp_path / "res" / "evaluation.json").read_text())
    own = saved["points_after_own_similarity"]
    # noise-free weak-perspective tracks: the shape is exact up to a similarity
    assert own["n_pairs"] > 0 and own["mean"] < 1e-6
    assert "points_after_camera_transform" not in saved
    process = run(tmp_path, "evaluate", "res")
    assert process.returncode == 2 and "--reference-points" in process.stderr
    # a reference that does not state its unit is not given one
    (tmp_path / "other.csv").write_bytes((tmp_path / "sim" / "truth.csv").read_bytes())
    out = _evaluate(tmp_path, "res", "--reference-points", "other.csv")
    assert "does not state its unit" in out and " m " not in out


def test_the_console_gives_the_centres_uncertainty_in_the_results_unit(tmp_path):
    """'centre 0.02 units' was printed for a result in metres."""
    from helpers import run

    sim = run(tmp_path, "simulate", "--camera", "perspective", "--views", 4, "-o", "sim")
    assert sim.returncode == 0, sim.stderr
    common = ("reconstruct", "sim/tracks.csv", "--camera", "perspective")
    metric = run(tmp_path, *common, "--image-size", 640, 480, "--subject-height", 1.75, "-o", "a")
    assert metric.returncode == 0, metric.stderr
    line = next(x for x in metric.stdout.splitlines() if x.startswith("Uncertainty"))
    assert " units" not in line and line.count(" m, orientation") == 4, line
    arbitrary = run(tmp_path, *common, "--image-size", 640, 480, "-o", "b")
    line = next(x for x in arbitrary.stdout.splitlines() if x.startswith("Uncertainty"))
    assert line.count(" x the cameras' mean distance, orientation") == 4, line


def test_a_millimetre_calibration_gives_a_trc_in_metres(tmp_path, shared_data):
    """The mouse triangulated with anipose's calibration (mm) was written to TRC as metres."""
    from helpers import run
    from mvfactor.io import read_points3d
    from mvfactor.io.calibration import read_calibration, write_calibration

    mouse = shared_data / "sleap-anipose-mouse"
    reference = mouse / "calibration.toml"
    process = run(
        tmp_path, "reconstruct", mouse, "--calibration", reference, "--fps", 30, "-o", "a"
    )
    assert process.returncode == 0, process.stderr
    assert "does not state its unit; taken as mm" in process.stderr
    csv = read_points3d(tmp_path / "a" / "points3d.csv")  # the calibration's own unit
    trc = read_points3d(tmp_path / "a" / "points3d.trc")
    assert trc.units == "m"
    np.testing.assert_allclose(trc.xyz, csv.xyz / 1000.0, rtol=1e-6, atol=1e-9)
    # a mouse is about 0.1 m from nose to tail base, not 100 m
    nose, tail = csv.points.index("Nose"), csv.points.index("Tail_0")
    length = np.nanmedian(np.linalg.norm(trc.xyz[:, nose] - trc.xyz[:, tail], axis=-1))
    assert 0.03 < length < 0.2, length
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["units"].startswith("mm (the calibration file's unit, guessed")
    # a file that states its unit is taken at its word, without a warning
    stated = tmp_path / "stated.toml"
    write_calibration(stated, read_calibration(reference), {"units": "mm"})
    process = run(
        tmp_path, "reconstruct", mouse, "--calibration", stated, "--fps", 30, "--units", "mm",
        "-o", "b",
    )  # fmt: skip
    assert process.returncode == 0 and "unit" not in process.stderr, process.stderr
    np.testing.assert_allclose(read_points3d(tmp_path / "b" / "points3d.trc").xyz, csv.xyz)
