"""Tests of mvfactor.simulation's lab: the subject, the cameras, the damage and the arguments.

Expectations are computed here from first principles (distances, the Rodrigues and
OpenCV formulas written out, counts, sample statistics), never by comparing the
simulator with its own earlier output.
"""

from __future__ import annotations

import inspect
import itertools
import math
from typing import Any

import numpy as np
import pytest

from mvfactor.errors import InputError
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.simulation import (
    POINT_NAMES,
    SEGMENTS,
    SKELETON_EDGES,
    LabSimulation,
    body_sides,
    hidden_by_own_body,
    lab_motion,
    lab_points,
    ring_cameras,
    simulate_lab,
    simulate_people,
)

P = {name: index for index, name in enumerate(POINT_NAMES)}
SMALL = {"n_frames": 240}  # 4 s at 60 Hz: most of the squats


@pytest.fixture(scope="module")
def default() -> LabSimulation:
    return simulate_lab()


def _rotation(rotvec: np.ndarray) -> np.ndarray:
    """Rodrigues' formula, written out."""
    theta = float(np.linalg.norm(rotvec))
    if theta == 0.0:
        return np.eye(3)
    k = rotvec / theta
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.cos(theta) * np.eye(3) + np.sin(theta) * cross + (1 - np.cos(theta)) * np.outer(k, k)


def _opencv(camera: CalibratedCamera, points: np.ndarray) -> np.ndarray:
    """cv2.projectPoints with k1 only, written out."""
    local = points @ _rotation(camera.rotation).T + camera.translation
    x, y = local[..., 0] / local[..., 2], local[..., 1] / local[..., 2]
    radial = 1.0 + camera.distortions[0] * (x * x + y * y)
    k = camera.matrix
    return np.stack([k[0, 0] * x * radial + k[0, 2], k[1, 1] * y * radial + k[1, 2]], axis=-1)


def _centre(camera: CalibratedCamera) -> np.ndarray:
    return -_rotation(camera.rotation).T @ camera.translation


# ------------------------------------------------------------------ determinism


def test_same_arguments_give_identical_output_and_other_seeds_differ() -> None:
    a, b = simulate_lab(**SMALL), simulate_lab(**SMALL)
    c = simulate_lab(**SMALL, seed=1)
    for name in ("points3d", "clean_xy", "missing", "outlier"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert np.array_equal(a.tracks.xy, b.tracks.xy, equal_nan=True)
    assert np.array_equal(a.tracks.confidence, b.tracks.confidence, equal_nan=True)
    for one, two in zip(a.cameras, b.cameras, strict=True):
        for name in ("matrix", "distortions", "rotation", "translation"):
            assert np.array_equal(getattr(one, name), getattr(two, name))
    # The subject does not depend on the seed; everything random does.
    assert np.array_equal(a.points3d, c.points3d)
    assert not np.array_equal(a.cameras[0].matrix, c.cameras[0].matrix)
    assert not np.array_equal(a.missing, c.missing)
    assert not np.array_equal(a.outlier, c.outlier)
    assert not np.array_equal(a.tracks.xy, c.tracks.xy, equal_nan=True)


def test_noise_missing_and_outliers_are_independent_streams() -> None:
    quiet = simulate_lab(**SMALL, noise_px=0.0)
    noisy = simulate_lab(**SMALL, noise_px=5.0)
    assert np.array_equal(quiet.missing, noisy.missing)
    assert np.array_equal(quiet.outlier, noisy.outlier)
    none_missing = simulate_lab(**SMALL, missing=0.0)
    # The cameras and the noise do not change with the missing fraction.
    assert np.array_equal(none_missing.cameras[2].matrix, quiet.cameras[2].matrix)
    seen = ~(none_missing.outlier | quiet.outlier | quiet.missing)
    assert np.array_equal(none_missing.tracks.xy[seen], simulate_lab(**SMALL).tracks.xy[seen])


# ------------------------------------------------------------------------ shapes


def test_shapes_labels_and_types() -> None:
    sim = simulate_lab(n_views=4, n_points=30, n_frames=50, fps=30.0)
    tracks = sim.tracks
    assert tracks.xy.shape == (4, 50, 30, 2)
    assert tracks.confidence is not None and tracks.confidence.shape == (4, 50, 30)
    assert tracks.views == ("cam1", "cam2", "cam3", "cam4")
    assert tracks.points[:15] == POINT_NAMES
    assert len(set(tracks.points)) == 30
    assert np.array_equal(tracks.frames, np.arange(50))
    assert tracks.fps == 30.0
    assert sim.points3d.shape == (50, 30, 3)
    assert sim.clean_xy.shape == (4, 50, 30, 2)
    assert sim.missing.shape == sim.outlier.shape == (4, 50, 30)
    assert sim.missing.dtype == sim.outlier.dtype == np.bool_
    assert all(isinstance(camera, CalibratedCamera) for camera in sim.cameras)
    assert [camera.name for camera in sim.cameras] == list(tracks.views)
    assert all(camera.size == (1088, 1920) for camera in sim.cameras)
    assert sim.skeleton_edges[:14] == SKELETON_EDGES
    assert len(sim.skeleton_edges) == 14 + 15  # one link per marker
    assert all(0 <= i < 30 and 0 <= j < 30 and i != j for i, j in sim.skeleton_edges)
    assert set(sim.segments) == set(SEGMENTS)


def test_point_names_depend_only_on_their_number_and_nest() -> None:
    names, segments = lab_points(47)
    assert names[:15] == POINT_NAMES and segments[:15] == ("",) * 15
    assert len(names) == 47 and len(set(names)) == 47
    assert lab_points(20)[0] == names[:20]
    assert lab_points(100)[0][:47] == names
    counts = {segment: segments.count(segment) for segment in SEGMENTS}
    limbs = [s for s in SEGMENTS if s not in ("head", "trunk", "pelvis")]
    assert counts["head"] == 2 and counts["trunk"] == 4 and counts["pelvis"] == 2
    assert all(counts[limb] == 3 for limb in limbs)
    for name, segment in zip(names[15:], segments[15:], strict=True):
        assert name.startswith(segment + "_")
    # A marker of a smaller set is at the same place in a larger one.
    small = lab_motion(60, n_points=20)
    large = lab_motion(60, n_points=100)
    assert np.array_equal(small, large[:, :20])


# ---------------------------------------------------------------------- subject


def test_bones_and_links_keep_their_lengths() -> None:
    sim = simulate_lab(n_points=100, n_frames=1170, missing=0.0, outliers=0.0)  # the script
    p = sim.points3d
    for i, j in sim.skeleton_edges:
        length = np.linalg.norm(p[:, i] - p[:, j], axis=-1)
        assert np.ptp(length) < 1e-9, (sim.tracks.points[i], sim.tracks.points[j])
    # The bones have the simulator's proportions: the thigh is 0.245 of the height.
    thigh = np.linalg.norm(p[0, P["right_hip"]] - p[0, P["right_knee"]])
    assert thigh == pytest.approx(0.245 * 1.7)


def test_markers_move_rigidly_with_their_segment() -> None:
    sim = simulate_lab(n_points=100, n_frames=1170, missing=0.0, outliers=0.0)
    p = sim.points3d
    names, segments = lab_points(100)
    members = sorted(i for indices in sim.segments.values() for i in indices if i >= 15)
    assert members == list(range(15, 100))  # every marker is on exactly one segment
    for segment, indices in sim.segments.items():
        assert [names[i] for i in indices[: len(SEGMENTS[segment])]] == list(SEGMENTS[segment])
        assert all(segments[i] == segment for i in indices[len(SEGMENTS[segment]) :])
        # Constant distances between all of them: a rigid body (the markers are off
        # the axis of the two end joints, so three points fix the frame).
        for i, j in itertools.combinations(indices, 2):
            distance = np.linalg.norm(p[:, i] - p[:, j], axis=-1)
            assert np.ptp(distance) < 1e-9, (segment, names[i], names[j])
        a, b = p[0, indices[0]], p[0, indices[1]]
        axis = (b - a) / np.linalg.norm(b - a)
        for i in indices[len(SEGMENTS[segment]) :]:
            off = p[0, i] - a
            assert np.linalg.norm(off - (off @ axis) * axis) > 0.02  # centimetres off axis


def test_subject_moves_in_place_on_the_floor_and_turns() -> None:
    p = lab_motion(1400, fps=60.0)
    pelvis = p[:, P["pelvis"]]
    assert np.array_equal(pelvis[0, :2], [0.0, 0.0])  # origin below the pelvis at frame 0
    assert np.linalg.norm(pelvis[:, :2], axis=-1).max() < 0.3
    ankles = p[:, [P["right_ankle"], P["left_ankle"]], 2]
    assert np.allclose(ankles.min(axis=1), 0.039 * 1.7, atol=0.005)  # a foot on the floor
    assert p[..., 2].min() > 0.0
    assert 1.75 < p[..., 2].max() < 2.2  # hands raised above the head
    assert p[0, P["head"], 2] == pytest.approx(1.7, abs=0.02)  # standing upright at first
    hips = p[:, P["left_hip"], :2] - p[:, P["right_hip"], :2]
    turn = np.unwrap(np.arctan2(hips[:, 1], hips[:, 0]))
    assert turn[-1] - turn[0] > 2.0 * np.pi  # more than one full turn in 23 s
    # Smooth and human: no point faster than 2.7 m/s (4.5 cm between frames at 60 Hz).
    assert np.linalg.norm(np.diff(p, axis=0), axis=-1).max() < 0.045
    # All the activities: deep knee flexion, hands above the head, a foot lifted.
    thigh = p[:, P["right_knee"]] - p[:, P["right_hip"]]
    shank = p[:, P["right_ankle"]] - p[:, P["right_knee"]]
    cosine = np.sum(thigh * shank, axis=-1) / np.linalg.norm(thigh, axis=-1)
    cosine /= np.linalg.norm(shank, axis=-1)
    assert np.degrees(np.arccos(cosine.min())) > 90.0
    assert (p[:, P["right_wrist"], 2] > p[:, P["head"], 2]).any()
    assert np.abs(ankles[:, 0] - ankles[:, 1]).max() > 0.15


# ---------------------------------------------------------------------- cameras


def test_clean_pixels_are_the_opencv_projection_of_the_truth(default: LabSimulation) -> None:
    for camera, clean in zip(default.cameras, default.clean_xy, strict=True):
        assert np.array_equal(camera.project(default.points3d), clean)
        assert np.allclose(_opencv(camera, default.points3d), clean, rtol=0, atol=1e-7)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_every_point_is_inside_every_image_and_fills_it(seed: int) -> None:
    sim = simulate_lab(seed=seed, n_points=100, missing=0.0, outliers=0.0)
    for camera, clean in zip(sim.cameras, sim.clean_xy, strict=True):
        width, height = camera.size
        xy = clean.reshape(-1, 2)
        assert np.isfinite(xy).all()
        assert (xy >= 0).all() and (xy[:, 0] < width).all() and (xy[:, 1] < height).all()
        extent = xy.max(axis=0) - xy.min(axis=0)
        assert extent[0] > 0.35 * width and extent[1] > 0.35 * height


def test_intrinsics_are_within_the_requested_spread() -> None:
    sim = simulate_lab(
        n_views=12, n_frames=20, focal=1500.0, focal_spread=0.1, principal_offset=20.0,
        k1_max=0.08, image_size=(1200, 1920),
    )  # fmt: skip
    focals = []
    for camera in sim.cameras:
        k = camera.matrix
        assert k[0, 0] == k[1, 1] and k[0, 1] == 0.0 and np.array_equal(k[2], [0, 0, 1])
        focals.append(k[0, 0])
        assert abs(k[0, 2] - (1200 - 1) / 2) <= 20.0 and abs(k[1, 2] - (1920 - 1) / 2) <= 20.0
        k1, k2, p1, p2 = camera.distortions
        assert abs(k1) <= 0.08 and k2 == p1 == p2 == 0.0
        assert not camera.fisheye
    assert all(1350.0 <= f <= 1650.0 for f in focals)
    assert np.ptp(focals) > 50.0  # twelve draws spread over +-150 px
    assert np.ptp([c.distortions[0] for c in sim.cameras]) > 0.02
    assert np.ptp([c.matrix[0, 2] for c in sim.cameras]) > 5.0


def test_cameras_stand_around_the_subject_level_and_looking_at_it() -> None:
    n = 8
    sim = simulate_lab(n_views=n, n_frames=20, distance=4.0, focal=1500.0)
    centre = sim.centre
    p = lab_motion(1170)
    assert np.allclose(centre[:2], 0.0)
    assert abs(centre[2] - (p[..., 2].min() + p[..., 2].max()) / 2) < 0.1
    azimuths = []
    for camera in sim.cameras:
        rotation = _rotation(camera.rotation)
        position = _centre(camera)
        assert np.allclose(position, camera.centre)
        distance = np.linalg.norm(position - centre)
        assert 0.9 * 4.0 <= distance <= 1.1 * 4.0
        assert 1.0 <= position[2] <= 2.5
        view = (centre - position) / distance
        assert rotation[2] @ view == pytest.approx(1.0, abs=1e-12)  # looks at the centre
        assert abs(math.degrees(math.asin(rotation[0, 2]))) <= 1.0 + 1e-9  # roll
        assert rotation[1, 2] < 0  # image y points down the world
        azimuths.append(math.atan2(position[1], position[0]))
    gaps = np.diff(np.unwrap(azimuths + azimuths[:1]))
    assert (gaps > 0).all()  # numbered counter-clockwise
    assert gaps.sum() == pytest.approx(2.0 * np.pi)  # all around
    assert gaps.max() < 1.3 * 2.0 * np.pi / n
    heights = sorted(_centre(camera)[2] for camera in sim.cameras)
    assert heights[-1] - heights[0] > 0.9  # spread over 1-2.5 m


# ----------------------------------------------------------------------- damage


def _runs(flags: np.ndarray) -> list[int]:
    """Lengths of the runs of True in a 1-D boolean array."""
    padded = np.concatenate([[False], flags, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return list(edges[1::2] - edges[::2])


def test_missing_detections_come_in_blocks_of_the_requested_fraction() -> None:
    sim = simulate_lab(n_frames=600, missing=0.2, block_frames=12)
    size = sim.missing.size
    assert sim.missing.sum() == round(0.2 * size)
    assert np.array_equal(np.isnan(sim.tracks.xy[..., 0]), sim.missing)
    assert np.array_equal(np.isnan(sim.tracks.xy[..., 1]), sim.missing)
    assert sim.tracks.confidence is not None
    assert np.array_equal(np.isnan(sim.tracks.confidence), sim.missing)
    runs = [
        length
        for view in sim.missing
        for column in view.T  # one point's frames
        for length in _runs(column)
    ]
    in_long_runs = sum(length for length in runs if length >= 12)
    assert in_long_runs >= 0.9 * sum(runs)
    # Occlusions fall evenly over the recording, its ends included.
    per_frame = sim.missing.mean(axis=(0, 2))
    assert abs(per_frame[:100].mean() - 0.2) < 0.05 and abs(per_frame[-100:].mean() - 0.2) < 0.05


def test_one_frame_blocks_are_independent_dropouts() -> None:
    sim = simulate_lab(n_frames=300, missing=0.3, block_frames=1)
    assert sim.missing.sum() == round(0.3 * sim.missing.size)
    both = sim.missing[:, 1:] & sim.missing[:, :-1]
    assert both.mean() == pytest.approx(0.09, abs=0.01)  # independent: 0.3 squared


def test_outliers_have_the_requested_fraction_distance_and_confidence() -> None:
    sim = simulate_lab(n_frames=600, noise_px=0.0, outliers=0.05, outlier_px=(50.0, 150.0))
    remaining = ~sim.missing
    assert sim.outlier.sum() == round(0.05 * remaining.sum())
    assert not (sim.outlier & sim.missing).any()
    error = np.linalg.norm(sim.tracks.xy - sim.clean_xy, axis=-1)
    assert (error[sim.outlier] >= 50.0 - 1e-9).all() and (error[sim.outlier] <= 150.0 + 1e-9).all()
    assert error[sim.outlier].mean() == pytest.approx(100.0, abs=3.0)  # uniform distances
    clean = remaining & ~sim.outlier
    assert (error[clean] == 0.0).all()
    xy = sim.tracks.xy[sim.outlier]
    assert (xy >= 0).all() and (xy[:, 0] < 1088).all() and (xy[:, 1] < 1920).all()
    confidence = sim.tracks.confidence
    assert confidence is not None
    assert ((confidence[sim.outlier] >= 0.2) & (confidence[sim.outlier] <= 0.6)).all()
    assert ((confidence[clean] >= 0.7) & (confidence[clean] <= 1.0)).all()
    assert confidence[clean].mean() == pytest.approx(0.85, abs=0.005)
    # Directions are uniform: the errors average out.
    shift = (sim.tracks.xy - sim.clean_xy)[sim.outlier]
    assert np.abs(shift.mean(axis=0)).max() < 5.0


def test_noise_has_the_requested_standard_deviation() -> None:
    sim = simulate_lab(n_frames=300, noise_px=3.0)
    clean = ~sim.missing & ~sim.outlier
    residual = (sim.tracks.xy - sim.clean_xy)[clean]  # (n, 2)
    n = residual.size
    assert residual.std() == pytest.approx(3.0, rel=6.0 / math.sqrt(2.0 * n) + 1e-3)
    assert np.abs(residual.mean(axis=0)).max() < 5 * 3.0 / math.sqrt(residual.shape[0])
    assert abs(np.corrcoef(residual.T)[0, 1]) < 0.02  # x and y independent


def test_no_damage_gives_the_clean_projections() -> None:
    sim = simulate_lab(n_frames=30, noise_px=0.0, missing=0.0, outliers=0.0)
    assert np.array_equal(sim.tracks.xy, sim.clean_xy)
    assert not sim.missing.any() and not sim.outlier.any()


# -------------------------------------------------------------------- arguments


@pytest.mark.parametrize(
    "kwargs",
    [
        {"n_views": 1},
        {"n_views": 2.5},
        {"n_points": 14},
        {"n_points": 101},
        {"n_frames": 0},
        {"fps": 0.0},
        {"fps": math.nan},
        {"distance": -1.0},
        {"focal": 0.0},
        {"focal_spread": 1.0},
        {"focal_spread": -0.1},
        {"principal_offset": -1.0},
        {"k1_max": -0.01},
        {"k1_max": 0.6},
        {"image_size": (1088,)},
        {"image_size": (0, 1920)},
        {"noise_px": -1.0},
        {"noise_px": True},
        {"missing": 1.0},
        {"missing": -0.1},
        {"block_frames": 0},
        {"outliers": 1.5},
        {"outlier_px": (200.0, 40.0)},
        {"outlier_px": (-1.0, 40.0)},
        {"outlier_px": 40.0},
        {"height": 0.0},
        {"seed": -1},
        {"seed": 1.5},
        {"focal": 4000.0},  # the subject leaves the image
        {"distance": 1.5},
    ],
)
def test_bad_arguments_raise_input_error(kwargs: dict[str, Any]) -> None:
    with pytest.raises(InputError, match="Expected"):
        simulate_lab(**{"n_frames": 20, **kwargs})


def test_bad_arguments_of_the_helpers_raise_input_error() -> None:
    with pytest.raises(InputError, match="n_points"):
        lab_points(200)
    with pytest.raises(InputError, match="height"):
        lab_motion(10, height=-1.0)


# ------------------------------------------------------------ ring, self-occlusion

TRC = (
    "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial/pose-3d/"
    "S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc"
)


@pytest.mark.parametrize("n_views", [4, 6, 8])
@pytest.mark.parametrize("model", ["weak-perspective", "perspective", "orthographic"])
def test_ring_cameras_stand_evenly_around_and_look_at_the_centre(n_views: int, model: str) -> None:
    points = lab_motion(240)
    cameras = ring_cameras(n_views, points, model, seed=3)
    centre = points.reshape(-1, 3).mean(axis=0)
    spread = np.linalg.norm(points.reshape(-1, 3) - centre, axis=1).max()
    radius = max(3.0, 3.0 * spread)
    assert [c.name for c in cameras] == [f"cam{v + 1}" for v in range(n_views)]
    azimuths = []
    for camera in cameras:
        assert camera.model == model
        assert camera.image_size == (1920, 1080)
        assert np.allclose(camera.reference_point, centre)
        offset = camera.position - centre
        distance = np.linalg.norm(offset)
        assert 0.95 * radius - 1e-9 <= distance <= 1.05 * radius + 1e-9
        # looks at the centre, level (image x horizontal), image y down the world
        assert camera.rotation[2] @ (-offset / distance) == pytest.approx(1.0, abs=1e-12)
        assert abs(camera.rotation[0, 2]) < 1e-12
        assert camera.rotation[1, 2] < 0
        assert np.allclose(camera.rotation @ camera.rotation.T, np.eye(3), atol=1e-12)
        # 10 deg above the centre, within the height jitter of 0.1 m
        assert abs(offset[2] - distance * math.sin(math.radians(10.0))) <= 0.1 + 1e-9
        azimuths.append(math.degrees(math.atan2(offset[1], offset[0])))
    # azimuths 360 / n apart from 0 deg, each within the 5 deg jitter
    nominal = 360.0 * np.arange(n_views) / n_views
    deviation = (np.array(azimuths) - nominal + 180.0) % 360.0 - 180.0
    assert np.abs(deviation).max() <= 5.0 + 1e-9
    assert np.abs(deviation).max() > 0.5  # jittered
    # every point inside every image, and the subject fills a sensible part of it
    for camera in cameras:
        uv = camera.project(points)
        assert ((uv >= 0) & (uv < camera.image_size)).all()
    spans = [np.ptp(c.project(points)[..., 1]) for c in cameras]
    assert 0.6 * 1080 < max(spans) <= 0.9 * 1080 + 1e-6  # the limiting (vertical) extent


def test_ring_cameras_are_seeded_and_the_model_only_changes_the_projection() -> None:
    points = lab_motion(60)
    a, b = ring_cameras(6, points, seed=1), ring_cameras(6, points, seed=1)
    c = ring_cameras(6, points, seed=2)
    pinhole = ring_cameras(6, points, "perspective", seed=1)
    for one, two, other, pin in zip(a, b, c, pinhole, strict=True):
        assert np.array_equal(one.position, two.position)
        assert not np.array_equal(one.position, other.position)
        assert np.array_equal(one.position, pin.position) and one.focal == pin.focal
    # weak perspective is the first-order perspective about the centre: close on the body
    error = max(
        np.abs(w.project(points) - p.project(points)).max()
        for w, p in zip(a, pinhole, strict=True)
    )
    assert 0.5 < error < 0.1 * 1080


def _body(angle_deg: float = 0.0) -> tuple[np.ndarray, list[str]]:
    """One frame of a hand-built standing body facing +X, turned by ``angle_deg`` about Z."""
    names = ["LHip", "RHip", "LShoulder", "RShoulder", "LWrist", "RWrist", "Nose", "Neck"]
    points = np.array(
        [
            [0.0, 0.1, 1.0],
            [0.0, -0.1, 1.0],
            [0.0, 0.2, 1.5],
            [0.0, -0.2, 1.5],
            [0.0, 0.3, 1.0],  # the left hand, hanging at the side
            [0.0, -0.3, 1.0],
            [0.1, 0.0, 1.65],
            [0.0, 0.0, 1.55],
        ]
    )
    a = math.radians(angle_deg)
    turn = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0, 0, 1]])
    return (points @ turn.T)[None], names


#: Cameras 5 m from the origin at 1 m high: on the body's left, right, front and back.
SIDES = {"left": (0.0, 5.0, 1.0), "right": (0.0, -5.0, 1.0), "front": (5.0, 0, 1.0)}
SIDES["back"] = (-5.0, 0.0, 1.0)


def test_a_left_hand_is_seen_from_the_left_not_from_the_right() -> None:
    points, names = _body()
    centres = np.array(list(SIDES.values()))
    hidden = hidden_by_own_body(points, names, centres, margin_deg=0.0)
    assert hidden.shape == (4, 1, len(names))
    seen = {side: dict(zip(names, ~hidden[v, 0], strict=True)) for v, side in enumerate(SIDES)}
    assert seen["left"]["LWrist"] and not seen["right"]["LWrist"]
    assert seen["right"]["RWrist"] and not seen["left"]["RWrist"]
    assert seen["front"]["Nose"] and not seen["back"]["Nose"]
    # From the front, the hand 0.3 m to the left is seen at 90 + 3.4 deg from its normal
    # (atan(0.3 / 5)): hidden without a margin, seen with 10 deg, hidden again with 3.
    assert not seen["front"]["LWrist"]
    front = centres[2:3]
    assert not hidden_by_own_body(points, names, front, margin_deg=10.0)[
        0, 0, names.index("LWrist")
    ]
    assert hidden_by_own_body(points, names, front, margin_deg=3.0)[0, 0, names.index("LWrist")]
    assert not hidden_by_own_body(points, names, front, margin_deg=3.6)[
        0, 0, names.index("LWrist")
    ]


def test_the_rule_turns_with_the_body_and_follows_the_up_axis() -> None:
    # turned by 90 deg to the left the body faces +Y: its left is -X, the front camera
    # now sees its right side
    points, names = _body(90.0)
    centres = np.array(list(SIDES.values()))
    hidden = hidden_by_own_body(points, names, centres, margin_deg=0.0)
    wrist, other, nose = names.index("LWrist"), names.index("RWrist"), names.index("Nose")
    assert hidden[:, 0, wrist].tolist() == [True, True, True, False]  # seen from the back (-X)
    assert hidden[:, 0, other].tolist() == [True, True, False, True]
    assert hidden[:, 0, nose].tolist() == [False, True, True, True]  # from +Y
    # the same world with Y up (OpenSim's, as the TRC): the same answer
    yup = points[..., [1, 2, 0]]
    again = hidden_by_own_body(yup, names, centres[:, [1, 2, 0]], 0.0, up=(0.0, 1.0, 0.0))
    assert np.array_equal(again, hidden)


def test_hidden_matches_the_angle_computed_by_hand_on_the_lab_body() -> None:
    n_points = 47
    points = lab_motion(30, n_points=n_points)[::10]
    names, _ = lab_points(n_points)
    cameras = ring_cameras(6, points, seed=0)
    centres = np.stack([c.position for c in cameras])
    hidden = hidden_by_own_body(points, names, centres, margin_deg=15.0)
    p = {name: i for i, name in enumerate(names)}
    for t in range(points.shape[0]):
        left = (
            points[t, p["left_hip"]]
            - points[t, p["right_hip"]]
            + points[t, p["left_shoulder"]]
            - points[t, p["right_shoulder"]]
        )
        left[2] = 0.0
        left /= np.linalg.norm(left)
        forward = np.array([left[1], -left[0], 0.0])  # left turned 90 deg clockwise
        for k, name in enumerate(names):
            side = name.split("_")[0]
            normal = {"left": left, "right": -left}.get(side, forward)
            for v, centre in enumerate(centres):
                towards = centre - points[t, k]
                cosine = normal @ towards / np.linalg.norm(towards)
                angle = math.degrees(math.acos(np.clip(cosine, -1.0, 1.0)))
                assert hidden[v, t, k] == (angle >= 105.0), (t, name, v, angle)


def test_body_sides_reads_simulator_openpose_and_other_names() -> None:
    names, _ = lab_points(47)
    sides = body_sides(names)
    for name, side in zip(names, sides, strict=True):
        expected = 1 if name.startswith("left_") else -1 if name.startswith("right_") else 0
        assert side == expected, name
    assert body_sides(
        ["RHip", "LBigToe", "Nose", "Neck", "Head", "REye", "LSmallToe", "MidHip", "Hip"]
    ) == (-1, 1, 0, 0, 0, -1, 1, 0, 0)
    assert body_sides(["l_knee", "hip_R", "LeftShoulder", "leftear", "R.Wrist", "spine"]) == (
        1,
        -1,
        1,
        1,
        -1,
        0,
    )
    with pytest.raises(InputError, match="at most one side"):
        body_sides(["left_right_knee"])


def test_nan_points_are_hidden_and_frames_without_an_axis_hide_nothing_else() -> None:
    points, names = _body()
    points = np.concatenate([points, points])
    points[0, names.index("Nose")] = np.nan
    points[1, [names.index(n) for n in ("LHip", "RHip", "LShoulder", "RShoulder")]] = np.nan
    hidden = hidden_by_own_body(points, names, np.array(list(SIDES.values())))
    assert hidden[:, 0, names.index("Nose")].all()
    assert hidden[:, 1].sum() == 4 * 4  # the four NaN reference points, nothing else


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda p, n, c: hidden_by_own_body(p[0], n, c), "points3d"),
        (lambda p, n, c: hidden_by_own_body(p, n[:-1], c), "point_names"),
        (lambda p, n, c: hidden_by_own_body(p, n, c[:, :2]), "camera_centres"),
        (lambda p, n, c: hidden_by_own_body(p, n, c, 90.0), "margin_deg"),
        (lambda p, n, c: hidden_by_own_body(p, n, c, up=(0.0, 0.0, 0.0)), "up"),
        (lambda p, n, c: hidden_by_own_body(p, ["a"] * len(n), c), "hip or shoulder"),
        (lambda p, n, c: ring_cameras(2, p), "n_views"),
        (lambda p, n, c: ring_cameras(4, p, "fisheye"), "model"),
        (lambda p, n, c: ring_cameras(4, p, radius=0.0), "radius"),
        (lambda p, n, c: ring_cameras(4, p, radius_jitter=0.5), "radius_jitter"),
        (lambda p, n, c: ring_cameras(4, p, elevation_deg=60.0), "elevation_deg"),
        (lambda p, n, c: ring_cameras(4, p, height_jitter=-1.0), "height_jitter"),
        (lambda p, n, c: ring_cameras(4, p, azimuth_jitter_deg=45.0), "azimuth_jitter_deg"),
        (lambda p, n, c: ring_cameras(4, p, seed=-1), "seed"),
        (lambda p, n, c: ring_cameras(4, np.full((2, 3), np.nan)), "finite point"),
        (lambda p, n, c: ring_cameras(4, np.ones((2, 3))), "spread out"),
    ],
)
def test_bad_arguments_of_the_ring_raise_input_error(call: Any, match: str) -> None:
    points, names = _body()
    with pytest.raises(InputError, match=match):
        call(points, names, np.array(list(SIDES.values())))


def test_six_ring_cameras_see_real_motion_by_sides_and_almost_nothing_by_all(
    shared_data: Any,
) -> None:
    from mvfactor.io import read_points3d

    trc = read_points3d(shared_data / TRC)
    points = trc.xyz[..., [2, 0, 1]]  # Y up (OpenSim) -> Z up
    sides = np.array(body_sides(trc.points))
    assert np.count_nonzero(sides == 1) == np.count_nonzero(sides == -1) == 9
    for seed in range(3):
        cameras = ring_cameras(6, points, seed=seed)
        hidden = hidden_by_own_body(points, trc.points, np.stack([c.position for c in cameras]))
        views = np.count_nonzero(~hidden, axis=0)  # (frames, points)
        # each lateral marker by about three cameras (180 + 2 * 10 deg of 360: 3.3)
        assert 2.8 <= views[:, sides != 0].mean() <= 4.0
        # the start of the factorization needs 4 complete columns: there are fewer
        assert np.count_nonzero(views == 6) < 4
        assert np.count_nonzero(views >= 2) >= 0.99 * views.size
        # the left markers are seen by the cameras on the subject's left, not the right
        left = ~hidden[:, :, sides == 1]
        right = ~hidden[:, :, sides == -1]
        facing = np.array([c.position[1] - c.reference_point[1] for c in cameras])
        assert left[facing > 1.0].mean() > 0.9 and left[facing < -1.0].mean() < 0.1
        assert right[facing < -1.0].mean() > 0.9 and right[facing > 1.0].mean() < 0.1


def test_the_lab_simulators_are_short_named_steps() -> None:
    """Issue 25: no function over 150 lines (they were 227 and 221)."""
    for function in (simulate_lab, simulate_people):
        assert len(inspect.getsourcelines(function)[0]) <= 150, function.__name__
