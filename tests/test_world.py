import numpy as np
import pytest

from mvfactor import InputError, point_error, reconstruct, simulate
from mvfactor.world import down_from_cameras, level_rotation


@pytest.mark.parametrize("motion", ["sit-stand", "walk"])
def test_up_from_level_cameras_is_the_true_vertical(motion):
    sim = simulate(motion, n_views=4)
    result = reconstruct(sim.tracks)
    align = point_error(result.points3d, sim.points3d, allow_reflection=True).transform
    # the simulator's world is Z up: its down, seen in the reconstruction's frame
    true_down = align.rotation.T @ np.array([0.0, 0.0, -1.0])
    np.testing.assert_allclose(down_from_cameras(result.cameras), true_down, atol=1e-9)


@pytest.mark.parametrize("up", ["y", "z"])
def test_level_rotation_puts_the_head_above_the_ankles(up):
    sim = simulate("sit-stand", n_views=3, noise_px=0.5)
    result = reconstruct(sim.tracks)
    rotation = level_rotation(result.cameras, up=up)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    levelled = result.points3d @ rotation.T
    axis = {"y": 1, "z": 2}[up]
    head, ankle = sim.tracks.points.index("head"), sim.tracks.points.index("left_ankle")
    # standing frames: the head is well above the ankle along the chosen up axis
    height = levelled[30, head, axis] - levelled[30, ankle, axis]
    scale = np.ptp(levelled[30], axis=0).max()
    assert height > 0.8 * scale


def test_unknown_up_axis():
    result = reconstruct(simulate().tracks)
    with pytest.raises(InputError, match="`up`"):
        level_rotation(result.cameras, up="x")


@pytest.mark.parametrize("camera", ["weak-perspective", "calibrated"])
def test_the_ambiguities_say_what_the_world_frame_is(camera):
    """summary.json and the report's "what the result cannot know" describe the world given."""
    from helpers import true_cameras
    from mvfactor import to_world

    model = "perspective" if camera == "calibrated" else "weak-perspective"
    sim = simulate("walk", n_views=3, camera=model)
    calibration = true_cameras(sim) if camera == "calibrated" else None
    result = reconstruct(sim.tracks, calibration=calibration)
    levelled = to_world(result, up="auto", up_axis="z", known_length=("head", "neck", 0.25))
    text = " ".join(levelled.ambiguities)
    assert "levelled, Z up" in text and "on the floor" in text
    assert "world axes are those of camera" not in text and "the file's" not in text
    assert "from the mean distance head-neck set to 0.25 m" in text
    assert "arbitrary" not in text
    kept = " ".join(to_world(result, up="none").ambiguities)  # nothing done, nothing claimed
    if camera == "calibrated":
        assert "the calibration file's world" in kept and "file's unit" in kept
    else:
        assert "world axes are those of camera 'cam1'" in kept and "arbitrary" in kept


def body_25_walk(**kwargs):
    """The simulated walk with its 15 points named as the first 15 BODY_25 keypoints."""
    from dataclasses import replace

    from mvfactor.io.keypoints import KEYPOINT_SETS

    sim = simulate("walk", n_views=4, **kwargs)
    return sim, replace(sim.tracks, points=KEYPOINT_SETS["BODY_25"][:15])


@pytest.mark.parametrize("camera", ["weak-perspective", "perspective"])
def test_a_known_human_body_is_scaled_to_average_adult_proportions(camera):
    from mvfactor import to_world

    sim, tracks = body_25_walk(
        camera="perspective" if camera == "perspective" else "weak-perspective"
    )
    size = (640, 480) if camera == "perspective" else None
    world = to_world(reconstruct(tracks, camera=camera, image_size=size))
    # the simulator's body is a 1.70 m adult of the table's proportions, in metres
    scale = point_error(world.points3d, sim.points3d, allow_reflection=True).transform.scale
    assert scale == pytest.approx(1.0, rel=1e-6)
    assert world.units == "m (assumed from average adult proportions, about ±10%)"
    assert world.world["scale"].startswith("assumed from average adult proportions, about ±10%")
    assert "scale: metres, assumed" in " ".join(world.ambiguities)
    # a known length wins; without one, and without a known body, the scale stays arbitrary
    exact = to_world(reconstruct(tracks, camera=camera, image_size=size),
                     known_length=("RHip", "RKnee", 0.5))  # fmt: skip
    assert exact.world["scale"]["known_length"] == ["RHip", "RKnee", 0.5]
    plain = to_world(reconstruct(sim.tracks, camera=camera, image_size=size))
    assert plain.world["scale"].startswith("arbitrary") and not plain.units.startswith("m (")
    off = to_world(reconstruct(tracks, camera=camera, image_size=size), assume_proportions=False)
    assert off.world["scale"].startswith("arbitrary")


def test_proportion_scale_needs_four_limbs():
    from mvfactor.world import proportion_scale

    sim, tracks = body_25_walk()
    names = list(tracks.points)
    assert proportion_scale(sim.points3d, names) == pytest.approx(1.0, rel=1e-9)
    for name in ("RElbow", "LElbow", "RKnee"):  # 8 limbs -> 5 -> 3
        names[names.index(name)] = name.lower()
    assert proportion_scale(sim.points3d, names) is None


def test_lengths_and_heights_are_measured_per_person():
    """Two people on one point axis: a known length and a height pool the people, each
    measured on its own body (a person absent from a frame counts for nothing there)."""
    from dataclasses import replace

    from mvfactor import to_world
    from mvfactor.people import person_points

    sim = simulate("walk", n_views=3)
    one = reconstruct(sim.tracks)
    two_points = np.concatenate([one.points3d, one.points3d + [5.0, 0.0, 0.0]], axis=1)
    two_points[:10, one.points3d.shape[1] :] = np.nan  # person 2 arrives at frame 10
    two = replace(
        one,
        points3d=two_points,
        points=person_points((1, 2), one.points),
        people=(1, 2),
        point_uncertainty=None,
    )
    for kwargs in ({"known_length": ("head", "neck", 0.25)}, {"subject_height": 1.8}):
        alone = to_world(one, **kwargs)
        both = to_world(two, **kwargs)
        assert both.world["scale"]["factor"] == pytest.approx(
            alone.world["scale"]["factor"], rel=0.02
        )
    with pytest.raises(InputError, match="Unknown point '1:head'"):
        to_world(two, known_length=("1:head", "neck", 0.25))


def test_the_summary_gives_each_person_its_frames_and_counts():
    from dataclasses import replace

    from mvfactor.people import person_points

    sim = simulate("walk", n_views=3)
    one = reconstruct(sim.tracks)
    n_frames = len(one.frames)
    n_points = one.points3d.shape[1]
    points = np.concatenate([one.points3d, one.points3d], axis=1)
    points[5:8, n_points:] = np.nan  # person 2 away in frames 5-7
    points[12, n_points] = np.nan  # and one of its points not reconstructed in frame 12
    two = replace(
        one,
        points3d=points,
        points=person_points((1, 2), one.points),
        people=(1, 2),
        point_uncertainty=None,
    )
    people = two.summary()["people"]
    first, last = int(one.frames[0]), int(one.frames[-1])
    whole = {"frames": [[first, last]], "n_frames": n_frames}
    assert people["1"] == {**whole, "points_reconstructed": n_frames * n_points}
    assert people["2"]["frames"] == [[first, first + 4], [first + 8, last]]
    assert people["2"]["n_frames"] == n_frames - 3
    assert people["2"]["points_reconstructed"] == (n_frames - 3) * n_points - 1
