"""Rigs where no point is seen by every camera (issue 16): blocks, the start, bridges, refusals.

Expectations come from hand-built masks (counts worked out below), the simulator's truth
(3-D after one similarity, mirror allowed) and the same cameras seeing everything.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from helpers import run
from mvfactor import reconstruct
from mvfactor.alignment import align_similarity
from mvfactor.errors import DegenerateDataWarning, InputError
from mvfactor.io import write_tracks
from mvfactor.io.deepfly3d import DEEPFLY3D_POINTS
from mvfactor.overlap import camera_groups, candidate_blocks, require_connected
from mvfactor.overlap.start import _resect, start_cameras
from mvfactor.overlap.visibility import camera_sets
from mvfactor.simulate import POINT_NAMES, human_motion, place_cameras
from mvfactor.simulate_lab import body_sides, hidden_by_own_body, ring_cameras
from mvfactor.skeletons import mirror_pairs
from mvfactor.tracks import Tracks

NOISE_PX = 1.0
SIDES = np.array(body_sides(POINT_NAMES))  # +1 left, -1 right, 0 midline
LEFT, RIGHT, MIDLINE = SIDES == 1, SIDES == -1, SIDES == 0


# ---------------------------------------------------------------------- visibility

#: 4 cameras x 10 columns (2 frames x 5 points); the camera set of each column.
COLUMN_SETS = [
    {0, 1, 2},
    {0, 1, 2},
    {0, 1, 2, 3},
    {1, 2, 3},
    {3},
    set(),
    {0, 1},
    {0, 1, 2, 3},
    {2, 3},
    {1, 2, 3},
]


def hand_mask() -> np.ndarray:
    observed = np.zeros((4, 10), dtype=bool)
    for column, cameras in enumerate(COLUMN_SETS):
        observed[sorted(cameras), column] = True
    return observed.reshape(4, 2, 5)


def test_camera_sets_are_the_distinct_sets_with_their_counts():
    masks, counts = camera_sets(hand_mask())
    # {0,1}=3 x1, {0,1,2}=7 x2, {3}=8 x1, {2,3}=12 x1, {1,2,3}=14 x2, all=15 x2; the
    # column no camera sees is left out
    assert masks.tolist() == [3, 7, 8, 12, 14, 15]
    assert counts.tolist() == [1, 2, 1, 1, 2, 2]
    assert counts.sum() == 9


def test_candidate_blocks_count_the_columns_every_camera_of_a_block_sees():
    blocks = candidate_blocks(hand_mask(), min_columns=2)
    # (0,1,2,3): columns 2, 7; (0,1,2): 0, 1, 2, 7; (1,2,3): 2, 3, 7, 9; (0,1,3) and
    # (0,2,3): 2, 7. Most cameras first, then most columns.
    assert [(b.cameras, b.n_columns) for b in blocks] == [
        ((0, 1, 2, 3), 2),
        ((0, 1, 2), 4),
        ((1, 2, 3), 4),
        ((0, 1, 3), 2),
        ((0, 2, 3), 2),
    ]
    assert [b.cameras for b in candidate_blocks(hand_mask(), min_columns=3)] == [
        (0, 1, 2),
        (1, 2, 3),
    ]
    assert candidate_blocks(hand_mask(), min_columns=3, min_cameras=4) == []
    pairs = candidate_blocks(hand_mask(), min_columns=5, min_cameras=2)
    # pairs: (0,1) 0,1,2,6,7; (1,2) 0,1,2,3,7,9; (2,3) 2,3,7,8,9
    assert [(b.cameras, b.n_columns) for b in pairs] == [((1, 2), 6), ((0, 1), 5), ((2, 3), 5)]


def test_camera_groups_and_require_connected_name_both_groups():
    observed = np.zeros((5, 3, 5), dtype=bool)
    observed[[0, 1], :, :2] = True  # cameras 0, 1 share points 0-1
    observed[[2, 3], :, 2:4] = True  # cameras 2, 3 share points 2-3
    observed[0, 0, 4] = True  # a column camera 0 sees alone: no tie
    # camera 4 sees nothing
    assert camera_groups(observed) == [(0, 1), (2, 3), (4,)]
    with pytest.raises(InputError) as refused:
        require_connected(observed, ["a", "b", "c", "d", "e"])
    message = str(refused.value)
    assert "2 groups" in message  # the camera that sees nothing is not a group here
    assert "{a, b}" in message and "{c, d}" in message and "{e}" not in message
    observed[2, 0, 1] = True  # camera 2 now sees a column cameras 0 and 1 see
    assert camera_groups(observed) == [(0, 1, 2, 3), (4,)]
    assert camera_groups(observed, min_shared=2) == [(0, 1), (2, 3), (4,)]
    require_connected(observed[:4], ["a", "b", "c", "d"])  # no error


# ---------------------------------------------------------------------- simulated rigs


def filmed(points3d, cameras, names, seen=None, seed=0):
    """Tracks of ``cameras`` filming ``points3d`` with 1 px noise; NaN where not ``seen``."""
    xy = np.stack([camera.project(points3d) for camera in cameras])
    xy = xy + NOISE_PX * np.random.default_rng(seed).standard_normal(xy.shape)
    if seen is not None:
        xy = np.where(seen[..., None], xy, np.nan)
    return Tracks(xy, None, views=tuple(c.name for c in cameras), points=tuple(names), fps=10.0)


def errors(points3d, truth, wanted):
    """Distances (m) to the truth of the ``wanted`` points after one similarity, mirror allowed."""
    points = np.where(wanted[..., None], points3d, np.nan)
    similarity = align_similarity(points, truth, allow_reflection=True)
    return np.linalg.norm(similarity(points) - truth, axis=-1)


def quiet_reconstruct(tracks, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return reconstruct(tracks, **options)


@pytest.fixture(scope="module")
def walk():
    return human_motion("walk")


@pytest.mark.parametrize("n_views", [4, 6, 8])
def test_a_ring_with_self_occlusion_is_reconstructed_as_well_as_seeing_everything(walk, n_views):
    cameras = ring_cameras(n_views, walk, "weak-perspective", seed=n_views)
    hidden = hidden_by_own_body(walk, POINT_NAMES, np.stack([c.position for c in cameras]))
    seen = ~hidden
    assert np.count_nonzero(seen.all(axis=0)) < 20  # the complete start cannot be used
    occluded = filmed(walk, cameras, POINT_NAMES, seen, seed=n_views)
    everything = filmed(walk, cameras, POINT_NAMES, seed=n_views)

    start = start_cameras(occluded.xy, "weak-perspective", mirror_pairs(POINT_NAMES))
    assert len(start.blocks[0]) >= 3 and len(start.blocks[0]) < n_views  # a block, not all
    assert start.resected  # the ring's far cameras placed by resection
    placed = {c for block in start.blocks for c in block} | set(start.resected)
    assert placed == set(range(n_views))

    wanted = seen.sum(axis=0) >= 2
    result = quiet_reconstruct(occluded, robust=True)
    returned = np.isfinite(result.points3d[..., 0]) & wanted
    assert returned.sum() >= 0.95 * wanted.sum()
    occluded_error = np.nanmean(errors(result.points3d, walk, wanted))
    full_error = np.nanmean(
        errors(quiet_reconstruct(everything, robust=True).points3d, walk, wanted)
    )
    assert occluded_error <= 1.5 * full_error, (occluded_error, full_error)


def bridge_visibility(points3d, linked=(), frames=slice(None)):
    """7 cameras: 0-2 see the left points, 4-6 the right, 3 everything; midline only camera 3.

    ``linked``: cameras that also see the midline points in ``frames`` (ties besides
    camera 3).
    """
    seen = np.zeros((7, *points3d.shape[:2]), dtype=bool)
    seen[0:3][:, :, LEFT] = True
    seen[4:7][:, :, RIGHT] = True
    seen[3] = True
    for camera in linked:
        seen[camera, frames, MIDLINE] = True
    return seen


@pytest.fixture(scope="module")
def sit_stand():
    return human_motion("sit-stand")


@pytest.fixture(scope="module")
def bridge_rig(sit_stand):
    # 7 cameras from the subject's right to its left; camera 3 in front of it (as the
    # fly's camera 3 is), seeing both sides
    cameras = place_cameras(7, "weak-perspective", points=sit_stand, seed=1)
    return cameras, bridge_visibility(sit_stand)


def test_one_camera_bridging_two_groups_is_placed_by_the_body_symmetry(sit_stand, bridge_rig):
    cameras, seen = bridge_rig
    assert camera_groups(np.delete(seen, 3, axis=0)) == [(0, 1, 2), (3, 4, 5)]  # without it
    tracks = filmed(sit_stand, cameras, POINT_NAMES, seen, seed=1)
    with pytest.warns(DegenerateDataWarning, match="alone"):
        result = reconstruct(tracks, robust=True)
    assert len(result.cameras) == 7
    assert all(np.isfinite(c.projection).all() for c in result.cameras)
    (note,) = [a for a in result.ambiguities if a.startswith("placement:")]
    bridge = repr(tracks.views[3])
    assert f"by camera {bridge} alone" in note
    left_group = {repr(tracks.views[c]) for c in (0, 1, 2)}
    right_group = {repr(tracks.views[c]) for c in (4, 5, 6)}
    assert all(name in note for name in left_group) or all(name in note for name in right_group)
    assert "mirror images of each other" in note and "arbitrary" not in note

    wanted = seen.sum(axis=0) >= 2
    returned = np.isfinite(result.points3d[..., 0]) & wanted
    assert returned.sum() >= 0.95 * wanted.sum()
    full = quiet_reconstruct(filmed(sit_stand, cameras, POINT_NAMES, seed=1), robust=True)
    bridged_error = np.nanmean(errors(result.points3d, sit_stand, wanted))
    full_error = np.nanmean(errors(full.points3d, sit_stand, wanted))
    # measured 1.6x (7.5 mm against 4.6 mm); the other mirror image is tens of cm off
    assert bridged_error <= 3.0 * full_error, (bridged_error, full_error)


def test_without_left_right_names_the_bridge_mirror_is_said_to_be_arbitrary(sit_stand, bridge_rig):
    cameras, seen = bridge_rig
    generic = [f"p{k}" for k in range(len(POINT_NAMES))]
    assert mirror_pairs(generic) == ()
    tracks = filmed(sit_stand, cameras, generic, seen, seed=1)
    with pytest.warns(DegenerateDataWarning, match="arbitrary"):
        result = reconstruct(tracks, robust=True)
    assert len(result.cameras) == 7
    (note,) = [a for a in result.ambiguities if a.startswith("placement:")]
    assert repr(tracks.views[3]) in note
    assert "the mirror is arbitrary" in note and "mirror images of each other" not in note


def test_points_seen_by_both_groups_determine_the_bridge(sit_stand, bridge_rig):
    cameras, _ = bridge_rig
    # the head in 7 frames seen by cameras 1 and 5 too: too few points to resect camera
    # 5 from (8), enough to choose the mirror and the depth across camera 3 (4)
    frames = slice(0, 70, 10)
    seen = bridge_visibility(sit_stand, linked=(1, 5), frames=frames)
    seen[1, :, 1:] &= ~MIDLINE[1:]
    seen[5, :, 1:] &= ~MIDLINE[1:]
    assert np.count_nonzero(seen[[1, 3, 5]].all(axis=0)) == 7
    tracks = filmed(sit_stand, cameras, POINT_NAMES, seen, seed=1)
    start = start_cameras(tracks.xy, "weak-perspective", mirror_pairs(POINT_NAMES))
    assert len(start.bridges) == 1 and start.bridges[0].camera == 3
    assert start.bridges[0].determined
    with warnings.catch_warnings():
        warnings.simplefilter("error", DegenerateDataWarning)
        result = reconstruct(tracks, robust=True)
    assert not any(a.startswith("placement:") for a in result.ambiguities)
    wanted = seen.sum(axis=0) >= 2
    full = quiet_reconstruct(filmed(sit_stand, cameras, POINT_NAMES, seed=1), robust=True)
    linked_error = np.nanmean(errors(result.points3d, sit_stand, wanted))
    full_error = np.nanmean(errors(full.points3d, sit_stand, wanted))
    assert linked_error <= 2.0 * full_error, (linked_error, full_error)


def test_a_walking_body_across_a_one_camera_bridge(walk):
    # a walk swings the legs of the two sides in turn along the way of travel: the plane
    # of symmetry must come from each pair's mean over time (it came out along the travel
    # and chose the wrong mirror, 1.4 m mean error against 9 mm)
    cameras = place_cameras(7, "weak-perspective", points=walk, seed=1)
    seen = bridge_visibility(walk)
    result = quiet_reconstruct(filmed(walk, cameras, POINT_NAMES, seen, seed=1), robust=True)
    full = quiet_reconstruct(filmed(walk, cameras, POINT_NAMES, seed=1), robust=True)
    wanted = seen.sum(axis=0) >= 2
    bridged_error = np.nanmean(errors(result.points3d, walk, wanted))
    full_error = np.nanmean(errors(full.points3d, walk, wanted))
    assert bridged_error <= 3.0 * full_error, (bridged_error, full_error)


def test_a_sound_block_that_cannot_be_factored_gives_way_to_the_next(walk):
    # cameras 0 and 1 see exactly the same images: the block {0, 1, 2} fits rank 3
    # perfectly (the soundest) but has two viewing directions only, no metric upgrade
    cameras = place_cameras(4, "weak-perspective", points=walk, seed=0)
    xy = np.stack([c.project(walk) for c in cameras])
    xy += NOISE_PX * np.random.default_rng(0).standard_normal(xy.shape)
    xy[1] = xy[0]
    seen = np.zeros(xy.shape[:3], dtype=bool)
    seen[0:3, :, :8] = True
    seen[1:4, :, 8:] = True
    start = start_cameras(np.where(seen[..., None], xy, np.nan), "weak-perspective")
    assert start.blocks == ((1, 2, 3),)
    assert start.resected == (0,)
    # camera 0 placed where camera 1 is: the same projection
    np.testing.assert_allclose(start.rotations[0][:2], start.rotations[1][:2], atol=0.01)


# ---------------------------------------------------------------------- refusals


@pytest.fixture(scope="module")
def two_groups(sit_stand):
    """Cameras 0-2 see the left points, 3-5 the right, nothing shared."""
    cameras = place_cameras(6, "weak-perspective", points=sit_stand, seed=2)
    seen = np.zeros((6, *sit_stand.shape[:2]), dtype=bool)
    seen[0:3][:, :, LEFT] = True
    seen[3:6][:, :, RIGHT] = True
    return filmed(sit_stand, cameras, POINT_NAMES, seen, seed=2)


def test_two_groups_that_share_nothing_are_refused_naming_both(two_groups):
    views = two_groups.views
    left = "{" + ", ".join(views[:3]) + "}"
    right = "{" + ", ".join(views[3:]) + "}"
    with pytest.raises(InputError) as refused:
        reconstruct(two_groups, robust=True)
    message = str(refused.value)
    assert "2 groups" in message and left in message and right in message


def test_the_command_line_refuses_two_groups_with_one_line_and_no_output(two_groups, tmp_path):
    write_tracks(tmp_path / "tracks.csv", two_groups)
    process = run(tmp_path, "reconstruct", "tracks.csv", "-o", "out")
    assert "Traceback" not in process.stderr, process.stderr
    assert process.returncode == 2, process.stderr
    lines = process.stderr.strip().splitlines()
    assert len(lines) == 1, process.stderr
    views = two_groups.views
    assert ", ".join(views[:3]) in lines[0] and ", ".join(views[3:]) in lines[0]
    assert not (tmp_path / "out").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tracks.csv"]


def test_algorithm_r_without_complete_columns_says_to_use_algorithm_s(sit_stand, bridge_rig):
    cameras, seen = bridge_rig
    tracks = filmed(sit_stand, cameras, POINT_NAMES, seen, seed=1)
    assert not seen.all(axis=0).any()  # no column every camera sees
    with pytest.raises(InputError, match="Use Algorithm S"):
        reconstruct(tracks, algorithm="R")


# ---------------------------------------------------------------------- resection


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_resection_recovers_the_rotation_despite_half_the_points_grossly_wrong(seed):
    rng = np.random.default_rng(seed)
    n = 120
    points = rng.normal(0.0, 0.4, (n, 3))  # metres
    rotation = Rotation.random(random_state=seed).as_matrix()
    scale, offset = 800.0, np.array([960.0, 540.0])  # px per metre, px
    xy = scale * points @ rotation[:2].T + offset + rng.normal(0.0, 1.0, (n, 2))
    wrong = rng.permutation(n)[: n // 2]
    distance = rng.uniform(100.0, 300.0, wrong.size)
    angle = rng.uniform(0.0, 2.0 * np.pi, wrong.size)
    xy[wrong] += distance[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    resected = _resect(points, xy, "weak-perspective")
    assert resected is not None
    found, found_scale, found_offset = resected
    turn = Rotation.from_matrix(found @ rotation.T).magnitude()
    assert np.degrees(turn) < 1.0
    assert abs(found_scale / scale - 1.0) < 0.01
    assert np.linalg.norm(found_offset - offset) < 2.0


# ---------------------------------------------------------------------- mirror pairs


def test_mirror_pairs_of_the_usual_naming_styles():
    assert mirror_pairs(["LHip", "RHip", "Nose"]) == ((0, 1),)
    assert mirror_pairs(["RHip", "Neck", "LHip"]) == ((2, 0),)  # the left index first
    assert mirror_pairs(["right_wrist", "left_wrist", "left_ankle", "right_ankle"]) == (
        (1, 0),
        (2, 3),
    )
    assert mirror_pairs(["hip_L", "hip_R", "knee_R"]) == ((0, 1),)  # knee_L is absent
    assert mirror_pairs(["Nose", "Neck", "LEar", "Leg", "Rump", "Lateral"]) == ()
    assert mirror_pairs([]) == ()


def test_mirror_pairs_of_deepfly3d_keypoints():
    pairs = mirror_pairs(DEEPFLY3D_POINTS)
    # keypoints 0-18 are the left side's (LFCoxa ...), 19-37 the same on the right
    assert pairs == tuple((k, 19 + k) for k in range(19))
    for left, right in pairs:
        assert DEEPFLY3D_POINTS[left] == "L" + DEEPFLY3D_POINTS[right][1:]
