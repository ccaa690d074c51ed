"""Tests of mvfactor.simulation's paper experiment: the body, the cameras, noise, arguments.

Every expectation is computed here from first principles (distances, angles,
the pinhole formula, counts), not read back from the simulator's own constants.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import mvfactor
import mvfactor.simulation
from mvfactor.errors import InputError
from mvfactor.simulation import (
    CAMERA_MODELS,
    MOTIONS,
    POINT_NAMES,
    SKELETON_EDGES,
    SimulatedCamera,
    human_motion,
    place_cameras,
    simulate,
)
from mvfactor.tracks import Tracks

P = {name: index for index, name in enumerate(POINT_NAMES)}
WIDTH, HEIGHT = 640, 480


def _fan_centre(motion: str) -> float:
    return 90.0 if motion == "walk" else 0.0


def _cameras(motion: str, n_views: int, model: str, seed: int = 0) -> tuple[SimulatedCamera, ...]:
    points = human_motion(motion)
    return place_cameras(
        n_views, model, points=points, seed=seed, center_azimuth=_fan_centre(motion)
    )


def _perspective(camera: SimulatedCamera, points: np.ndarray) -> np.ndarray:
    """Pinhole projection written out independently of the module."""
    local = (points - camera.position) @ camera.rotation.T
    return camera.focal * local[..., :2] / local[..., 2:] + camera.principal_point


# ------------------------------------------------------------------------- body


def test_point_names_and_skeleton_form_one_tree() -> None:
    assert POINT_NAMES == (
        "head", "neck", "right_shoulder", "right_elbow", "right_wrist",
        "left_shoulder", "left_elbow", "left_wrist", "pelvis",
        "right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle",
    )  # fmt: skip
    # A tree on 15 nodes has 14 edges and connects every node.
    assert len(SKELETON_EDGES) == 14
    reached = {P["pelvis"]}
    for _ in range(15):
        reached |= {b for a, b in SKELETON_EDGES if a in reached}
        reached |= {a for a, b in SKELETON_EDGES if b in reached}
    assert reached == set(range(15))


def test_motions_give_the_papers_frame_counts() -> None:
    assert MOTIONS == {"sit-stand": (6.5, 10.0), "walk": (4.0, 10.0)}
    assert human_motion("sit-stand").shape == (65, 15, 3)
    assert human_motion("walk").shape == (40, 15, 3)
    assert human_motion("walk", fps=25.0, duration=2.0).shape == (50, 15, 3)


@pytest.mark.parametrize("motion", list(MOTIONS))
@pytest.mark.parametrize("height", [1.5, 1.7, 1.95])
def test_bone_lengths_are_constant(motion: str, height: float) -> None:
    points = human_motion(motion, fps=30.0, height=height)
    for a, b in SKELETON_EDGES:
        length = np.linalg.norm(points[:, a] - points[:, b], axis=-1)
        # Rigid bones: only round-off may change a length.
        assert np.ptp(length) < 1e-9, (POINT_NAMES[a], POINT_NAMES[b])
        assert length.min() > 0.03 * height


@pytest.mark.parametrize("height", [1.5, 1.7, 1.95])
def test_standing_height_is_the_stature(height: float) -> None:
    points = human_motion("sit-stand", height=height)
    # Standing upright: the hips at their highest and the neck above the pelvis.
    hips = points[:, P["right_hip"], 2]
    trunk = points[:, P["neck"]] - points[:, P["pelvis"]]
    standing = (hips > hips.max() - 1e-3) & (np.hypot(trunk[:, 0], trunk[:, 1]) < 0.01)
    assert standing.sum() >= 3  # stays up briefly
    head = points[standing, P["head"], 2]
    # The head point is the top of the head: within a few cm of the stature.
    assert np.abs(head - height).max() < 0.03


def test_sit_stand_starts_and_ends_seated_on_a_chair() -> None:
    points = human_motion("sit-stand")
    for frame in (0, -1):
        for side in ("right", "left"):
            hip, knee, ankle = (points[frame, P[f"{side}_{j}"]] for j in ("hip", "knee", "ankle"))
            assert 0.45 <= hip[2] <= 0.5
            thigh, shank = knee - hip, ankle - knee
            # Thighs roughly horizontal, shanks roughly vertical (within 10 deg).
            assert abs(thigh[2]) < np.sin(np.radians(10)) * np.linalg.norm(thigh)
            assert np.hypot(*shank[:2]) < np.sin(np.radians(10)) * np.linalg.norm(shank)
    # The trunk leans forward before the hips leave the seat: the neck moves
    # ahead of the pelvis by more than 0.2 m at some frame.
    lean = points[:, P["neck"], 0] - points[:, P["pelvis"], 0]
    assert lean.max() > 0.2
    # The feet stay put on the floor.
    ankles = points[:, [P["right_ankle"], P["left_ankle"]]]
    assert np.ptp(ankles, axis=0).max() < 1e-9


def test_walk_speed_and_alternating_feet() -> None:
    points = human_motion("walk")
    fps = MOTIONS["walk"][1]
    pelvis = points[:, P["pelvis"]]
    speed = (pelvis[-1, 0] - pelvis[0, 0]) / ((len(points) - 1) / fps)
    assert 1.1 <= speed <= 1.5
    assert np.abs(pelvis[:, 1]).max() < 0.1  # straight along +X
    z = points[:, [P["right_ankle"], P["left_ankle"]], 2]
    raised = z > z.min(axis=0) + 0.05  # a foot in swing clears the floor by 5 cm
    assert not (raised[:, 0] & raised[:, 1]).any()  # never both feet in the air
    swings = [int(np.argmax(r)) for r in raised if r.any()]
    runs = [side for i, side in enumerate(swings) if i == 0 or side != swings[i - 1]]
    # 4 s at about one stride per second: at least 6 swings, left and right in turn.
    assert len(runs) >= 6
    assert all(a != b for a, b in zip(runs, runs[1:], strict=False))
    # The lower foot stays near the floor (ankle joint a few cm up).
    assert 0.03 < z.min(axis=1).max() < 0.12
    # The pelvis bobs by a few cm.
    assert 0.01 < np.ptp(pelvis[:, 2]) < 0.1


def test_walk_joint_angles() -> None:
    points = human_motion("walk", fps=100.0)
    hip, knee, ankle = (points[:, P[f"right_{j}"]] for j in ("hip", "knee", "ankle"))
    thigh, shank = knee - hip, ankle - knee
    cosine = (
        np.sum(thigh * shank, -1) / np.linalg.norm(thigh, axis=-1) / np.linalg.norm(shank, axis=-1)
    )
    knee_flexion = np.degrees(np.arccos(cosine))
    assert 50 < knee_flexion.max() < 70
    thigh_angle = np.degrees(np.arctan2(thigh[:, 0], -thigh[:, 2]))  # forward of vertical
    assert 15 < thigh_angle.max() < 35
    assert -30 < thigh_angle.min() < -8
    # Opposite arm swing: the right wrist is ahead when the left knee is ahead.
    wrist_ahead = points[:, P["right_wrist"], 0] - points[:, P["pelvis"], 0]
    knee_ahead = points[:, P["left_knee"], 0] - points[:, P["pelvis"], 0]
    assert np.corrcoef(wrist_ahead, knee_ahead)[0, 1] > 0.5


@pytest.mark.parametrize("motion", list(MOTIONS))
def test_points_span_three_dimensions(motion: str) -> None:
    points = human_motion(motion).reshape(-1, 3)
    centred = points - points.mean(axis=0)
    rms = np.linalg.svd(centred, compute_uv=False) / np.sqrt(len(points))
    # Along the thinnest direction the body is still shoulders wide: > 5 cm rms.
    assert rms[2] > 0.05


# ---------------------------------------------------------------------- cameras


@pytest.mark.parametrize("motion", list(MOTIONS))
@pytest.mark.parametrize("model", CAMERA_MODELS)
@pytest.mark.parametrize("n_views", [2, 3, 8, 64])
def test_every_point_is_inside_every_image(motion: str, model: str, n_views: int) -> None:
    simulation = simulate(motion, n_views=n_views, camera=model)
    xy = simulation.tracks.xy
    assert np.isfinite(xy).all()
    margin = 0.04 * np.array([WIDTH, HEIGHT])
    assert (xy >= margin).all()
    assert (xy <= np.array([WIDTH, HEIGHT]) - margin).all()
    # ... and the subject is not a speck: the nearest camera spans over half the image.
    extent = np.ptp(xy.reshape(n_views, -1, 2), axis=1).max(axis=0)
    assert extent.max() > 0.5 * HEIGHT


def test_perspective_follows_the_pinhole_formula() -> None:
    (camera, *_) = _cameras("sit-stand", 3, "perspective")
    x0 = camera.reference_point
    depth = np.linalg.norm(x0 - camera.position)
    i, j, k = camera.rotation
    assert np.allclose(camera.project(x0), camera.principal_point)
    assert np.allclose(camera.project(x0 + 0.7 * k), camera.principal_point)
    assert np.allclose(
        camera.project(x0 + 0.1 * i), camera.principal_point + [camera.focal * 0.1 / depth, 0]
    )
    assert np.allclose(
        camera.project(x0 + 0.1 * j), camera.principal_point + [0, camera.focal * 0.1 / depth]
    )
    points = human_motion("sit-stand")
    assert np.allclose(camera.project(points), _perspective(camera, points))
    assert np.isnan(camera.project(camera.position - k)).all()  # behind the camera


@pytest.mark.parametrize("motion", list(MOTIONS))
def test_weak_perspective_is_the_first_order_approximation(motion: str) -> None:
    points = human_motion(motion)
    for weak in _cameras(motion, 3, "weak-perspective"):
        x0 = weak.reference_point
        # Same value and same derivative as the pinhole camera at the reference point.
        assert np.allclose(weak.project(x0), _perspective(weak, x0))
        step = 1e-6
        jacobian = np.stack(
            [(_perspective(weak, x0 + step * e) - _perspective(weak, x0 - step * e)) / (2 * step)
             for e in np.eye(3)], axis=1,
        )  # fmt: skip
        assert np.allclose(weak.project(x0 + np.eye(3)) - weak.project(x0), jacobian.T, rtol=1e-6)
        # Small error over the whole motion, shrinking like 1 / distance.
        errors = []
        for factor in (1.0, 10.0, 100.0):
            far = dataclasses.replace(
                weak, position=x0 + factor * (weak.position - x0), focal=factor * weak.focal
            )
            assert far.scale == weak.scale
            assert np.allclose(far.project(points), weak.project(points))
            errors.append(np.abs(_perspective(far, points) - far.project(points)).max())
        assert errors[0] < 0.12 * WIDTH
        assert 0.05 < errors[1] / errors[0] < 0.2
        assert 0.05 < errors[2] / errors[1] < 0.2


def test_orthographic_shares_one_scale_and_weak_perspective_does_not() -> None:
    orthographic = _cameras("sit-stand", 3, "orthographic")
    weak = _cameras("sit-stand", 3, "weak-perspective")
    assert len({c.scale for c in orthographic}) == 1
    scales = np.array([c.scale for c in weak])
    assert scales.max() / scales.min() > 1.2  # cameras at different distances
    for camera in weak:
        distance = np.linalg.norm(camera.reference_point - camera.position)
        assert np.isclose(camera.scale, camera.focal / distance)
    # Same cameras whatever the model; orthographic is u = s R[:2] (X - X0) + pp.
    points = human_motion("sit-stand")
    for o, w in zip(orthographic, weak, strict=True):
        assert np.array_equal(o.rotation, w.rotation) and np.array_equal(o.position, w.position)
        expected = o.scale * (points - o.reference_point) @ o.rotation[:2].T + o.principal_point
        assert np.allclose(o.project(points), expected)


@pytest.mark.parametrize("motion", list(MOTIONS))
@pytest.mark.parametrize("n_views", [2, 3, 8, 64])
def test_cameras_are_level_rotations_looking_at_the_motion(motion: str, n_views: int) -> None:
    cameras = _cameras(motion, n_views, "perspective")
    points = human_motion(motion)
    centroid = points.reshape(-1, 3).mean(axis=0)
    for camera in cameras:
        r = camera.rotation
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.isclose(np.linalg.det(r), 1.0)
        assert abs(r[0, 2]) < 1e-12  # image x horizontal: no roll
        assert r[1, 2] < 0  # image y points down the world
        assert np.allclose(camera.reference_point, centroid)
        towards = centroid - camera.position
        assert np.allclose(r[2], towards / np.linalg.norm(towards))
        assert 1.0 <= camera.position[2] <= 2.5
        # the image centre in OpenCV's convention (pixel centres at integers)
        assert np.allclose(camera.principal_point, [(WIDTH - 1) / 2, (HEIGHT - 1) / 2])
        assert camera.image_size == (WIDTH, HEIGHT)
    assert [c.name for c in cameras] == [f"cam{f}" for f in range(1, n_views + 1)]
    distances = np.array([np.linalg.norm(c.position - centroid) for c in cameras])
    if motion == "sit-stand":
        assert distances.min() > 2.9 and distances.max() < 6.3  # a lab
    else:
        # Far enough that the whole 5 m path is at least 5 m from every camera.
        assert all(np.linalg.norm(points - c.position, axis=-1).min() > 5.0 for c in cameras)


@pytest.mark.parametrize("n_views", [2, 3, 4, 8, 16, 64])
def test_no_two_cameras_look_along_the_same_axis(n_views: int) -> None:
    cameras = _cameras("sit-stand", n_views, "weak-perspective")
    k = np.array([c.rotation[2] for c in cameras])
    angle = np.degrees(np.arccos(np.clip(k @ k.T, -1, 1)))
    np.fill_diagonal(angle, 180.0)
    assert angle.min() > (25.0 if n_views <= 8 else 2.0)
    # The motion matrix of the affine cameras is well conditioned (rank 3).
    m = np.vstack([c.affine_matrix[:, :3] for c in cameras])
    singular = np.linalg.svd(m, compute_uv=False)
    assert singular[2] / singular[0] > 0.3


def test_three_views_are_left_centre_right() -> None:
    cameras = _cameras("sit-stand", 3, "weak-perspective")
    centroid = cameras[0].reference_point
    azimuth = [np.degrees(np.arctan2(*(c.position - centroid)[[1, 0]])) for c in cameras]
    # From the subject's right, through its front, to its left.
    assert -80 < azimuth[0] < -40 and -15 < azimuth[1] < 15 and 40 < azimuth[2] < 80


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_views=st.integers(2, 64))
def test_any_seed_keeps_the_motion_in_view(seed: int, n_views: int) -> None:
    points = human_motion("sit-stand")
    for camera in place_cameras(n_views, "perspective", points=points, seed=seed):
        uv = camera.project(points)
        assert (uv > 0).all() and (uv < [WIDTH, HEIGHT]).all()
        assert abs(camera.rotation[0, 2]) < 1e-12


# ------------------------------------------------------------------- simulation


def test_simulation_holds_tracks_truth_and_cameras() -> None:
    simulation = simulate("walk", n_views=4)
    tracks = simulation.tracks
    assert isinstance(tracks, Tracks)
    assert tracks.xy.shape == (4, 40, 15, 2)
    assert tracks.views == ("cam1", "cam2", "cam3", "cam4")
    assert tracks.points == POINT_NAMES
    assert np.array_equal(tracks.frames, np.arange(40))
    assert tracks.fps == 10.0
    assert simulation.motion == "walk"
    assert np.array_equal(simulation.points3d, human_motion("walk"))
    assert tracks.confidence is not None and (tracks.confidence == 1.0).all()
    expected = np.stack([c.project(simulation.points3d) for c in simulation.cameras])
    assert np.array_equal(tracks.xy, expected)


def test_same_seed_same_output_other_seed_other_noise() -> None:
    kwargs = {"n_views": 5, "noise_px": 1.0, "dropout": 0.1, "camera": "perspective"}
    a, b = simulate(seed=7, **kwargs), simulate(seed=7, **kwargs)
    assert np.array_equal(a.tracks.xy, b.tracks.xy, equal_nan=True)
    assert np.array_equal(a.tracks.confidence, b.tracks.confidence, equal_nan=True)
    for ca, cb in zip(a.cameras, b.cameras, strict=True):
        assert np.array_equal(ca.position, cb.position) and ca.focal == cb.focal
    c = simulate(seed=8, **kwargs)
    assert not np.array_equal(a.tracks.xy, c.tracks.xy, equal_nan=True)
    assert not np.array_equal(np.isnan(a.tracks.xy), np.isnan(c.tracks.xy))


def test_dropout_fraction_and_confidence() -> None:
    simulation = simulate(n_views=8, dropout=0.2, seed=3)
    missing = ~simulation.tracks.observed
    # 7800 Bernoulli(0.2) draws: standard deviation 0.0045, so 0.02 is over 4 sigma.
    assert abs(missing.mean() - 0.2) < 0.02
    confidence = simulation.tracks.confidence
    assert confidence is not None
    assert np.array_equal(np.isnan(confidence), missing)
    assert (confidence[~missing] == 1.0).all()
    assert np.isnan(simulation.tracks.xy[missing]).all()
    # The dropped detections do not depend on the noise level.
    noisy = simulate(n_views=8, dropout=0.2, seed=3, noise_px=2.0)
    assert np.array_equal(~noisy.tracks.observed, missing)


def test_noise_has_the_asked_standard_deviation() -> None:
    clean = simulate(n_views=8, seed=5).tracks.xy
    noisy = simulate(n_views=8, seed=5, noise_px=1.5).tracks.xy
    residual = (noisy - clean).ravel()
    # 15600 draws: the sample standard deviation is within 0.6 % (1 sigma) of 1.5.
    assert abs(residual.std() / 1.5 - 1) < 0.03
    assert abs(residual.mean()) < 0.05
    # Independent in x and y.
    pairs = (noisy - clean).reshape(-1, 2)
    assert abs(np.corrcoef(pairs.T)[0, 1]) < 0.05


def test_timing_arguments() -> None:
    # The sit-stand script is stretched over the duration: half the rate over twice
    # the time samples the same poses.
    assert np.allclose(
        human_motion("sit-stand", fps=5.0, duration=13.0), human_motion("sit-stand")
    )
    # Walking is steady: 20 Hz holds the 10 Hz frames at every other sample.
    assert np.allclose(human_motion("walk", fps=20.0)[::2], human_motion("walk"))
    simulation = simulate("walk", fps=25.0, duration=2.0)
    assert simulation.tracks.n_frames == 50 and simulation.tracks.fps == 25.0
    # A taller subject is a scaled copy in the seated and standing poses.
    assert np.allclose(
        human_motion("sit-stand", height=2.0), human_motion("sit-stand") * 2.0 / 1.7
    )


# -------------------------------------------------------------------- arguments


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"motion": "run"}, "`motion`"),
        ({"camera": "fisheye"}, "`camera`"),
        ({"n_views": 1}, "`n_views` to be at least 2, got 1"),
        ({"n_views": 65}, "`n_views` to be at most 64"),
        ({"n_views": 2.5}, "`n_views` to be an integer"),
        ({"noise_px": -0.1}, "`noise_px`"),
        ({"noise_px": float("nan")}, "`noise_px`"),
        ({"dropout": 1.0}, r"`dropout` to lie in \[0, 1\)"),
        ({"dropout": -0.01}, "`dropout`"),
        ({"fps": 0.0}, "`fps` to be a positive number"),
        ({"duration": -1.0}, "`duration` to be a positive number"),
        ({"height": 0.0}, "`height` to be a positive number"),
        ({"fps": 1.0, "duration": 0.2}, "at least one frame"),
        ({"seed": -1}, "`seed`"),
        ({"image_size": (640,)}, "`image_size`"),
        ({"image_size": (640, 0)}, "`image_size`"),
    ],
)
def test_simulate_rejects_bad_arguments(kwargs: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        simulate(**kwargs)


def test_other_functions_reject_bad_arguments() -> None:
    points = human_motion()
    with pytest.raises(InputError, match="`motion`"):
        human_motion("jump")
    with pytest.raises(InputError, match="`height`"):
        human_motion(height=-1.7)
    with pytest.raises(InputError, match="`model`"):
        place_cameras(3, "affine", points=points)
    with pytest.raises(InputError, match="`points`"):
        place_cameras(3, points=np.zeros((4, 2)))
    with pytest.raises(InputError, match="`points`"):
        place_cameras(3, points=np.ones((4, 3)))
    with pytest.raises(InputError, match="`n_views`"):
        place_cameras(0, points=points)
    camera = place_cameras(2, points=points)[0]
    with pytest.raises(InputError, match="`points`"):
        camera.project(np.zeros((5, 2)))
    with pytest.raises(InputError, match="`model`"):
        dataclasses.replace(camera, model="fisheye")
    with pytest.raises(InputError, match="`rotation`"):
        dataclasses.replace(camera, rotation=np.eye(2))


# ------------------------------------------------------------ the package and old paths


def test_the_old_import_paths_give_the_same_objects() -> None:
    """``mvfactor.simulate``, ``mvfactor.simulate_lab`` and ``mvfactor.sync._lab`` re-export."""
    old_paths = ("mvfactor.simulate", "mvfactor.simulate_lab", "mvfactor.sync._lab")
    for path in old_paths:
        old = importlib.import_module(path)
        assert old.__doc__ is not None and "mvfactor.simulation" in old.__doc__
        for name in old.__all__:
            value = getattr(old, name)
            if callable(value):  # defined in the new package, not a copy
                assert value.__module__.startswith("mvfactor.simulation."), (path, name)
            if name in mvfactor.simulation.__all__:
                assert value is getattr(mvfactor.simulation, name), (path, name)
    lab = importlib.import_module("mvfactor.simulate_lab")
    assert set(lab.__all__) >= {"simulate_lab", "simulate_people", "ring_cameras", "SEGMENTS"}
    # The package's function, not the module of the same name, after the module's import.
    assert callable(mvfactor.simulate)
    assert mvfactor.simulate is mvfactor.simulation.simulate
    sim = mvfactor.simulate("walk", n_views=2, seed=0)
    assert sim.tracks.xy.shape == (2, 40, 15, 2)


def test_the_simulators_import_no_private_name_of_another_module() -> None:
    package = Path(mvfactor.simulation.__file__).parent
    files = [*package.glob("*.py"), package.parent / "simulate.py"]
    files += [package.parent / "simulate_lab.py", package.parent / "sync" / "_lab.py"]
    assert len(files) >= 10
    private = [
        (file.name, node.module, alias.name)
        for file in files
        for node in ast.walk(ast.parse(file.read_text()))
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("mvfactor")
        for alias in node.names
        if alias.name.startswith("_")
    ]
    assert private == []
