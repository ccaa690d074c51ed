"""Every person under real detectors' faults: split detections, left/right swaps, merged
limbs, a person missed by one camera for many frames (mvfactor.people.faults).

Expectations: the simulator's truth (who is in each slot, which detections were swapped,
the true cameras and 3-D), and the names of the keypoints for the left/right pairs.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from mvfactor.alignment import align_similarity
from mvfactor.people import associate_people
from mvfactor.people.faults import detector_faults
from mvfactor.people.tracklets import left_right_flips, mirror_index, tracklets
from mvfactor.reconstruct import reconstruct
from mvfactor.simulate import POINT_NAMES
from mvfactor.simulate_lab import simulate_people

SIZE = (1920, 1088)
OPTIONS = {"accept_poor_calibration": True}


def test_mirror_index_pairs_left_and_right_by_name() -> None:
    body_25b = ("Nose", "LEye", "REye", "LShoulder", "RShoulder", "Neck", "LBigToe", "RBigToe")
    assert mirror_index(body_25b).tolist() == [0, 2, 1, 4, 3, 5, 7, 6]
    mirror = mirror_index(POINT_NAMES)
    assert mirror is not None
    for i, name in enumerate(POINT_NAMES):
        expected = name.replace("left", "@").replace("right", "left").replace("@", "right")
        assert POINT_NAMES[mirror[i]] == expected
    assert mirror_index(("a", "b", "Lever")) is None  # "Lever" has no "Rever"


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_swaps_are_undone_and_nothing_else(seed: int) -> None:
    sim = simulate_people(3, n_frames=200, seed=seed)
    mirror = mirror_index(sim.detections.points)
    assert mirror is not None
    clean = tracklets(sim.detections.xy, sim.detections.identity, mirror)
    # people turning round, crossing, hidden: no swap made, none found
    assert not left_right_flips(sim.detections.xy, clean, mirror).any()
    faulty = detector_faults(sim.detections, sim.slot_person, swap=0.02, seed=seed)
    xy = faulty.detections.xy
    flips = left_right_flips(xy, tracklets(xy, faulty.detections.identity, mirror), mirror)
    assert not (flips & ~faulty.swapped).any()  # measured: 0 wrong
    # measured 73-78 %: the rest are seen from the side (left and right near each other)
    assert flips.sum() >= 0.6 * faulty.swapped.sum()


def test_tracklets_are_not_split_by_a_swap() -> None:
    sim = simulate_people(2, n_frames=150, seed=2)
    faulty = detector_faults(sim.detections, sim.slot_person, swap=0.05, split=0, merge=0, seed=2)
    mirror = mirror_index(sim.detections.points)
    detections = faulty.detections

    def counts(xy, identity, mirror):  # type: ignore[no-untyped-def]
        labels = tracklets(xy, identity, mirror)
        return [len(np.unique(labels[v][labels[v] >= 0])) for v in range(labels.shape[0])]

    plain = counts(sim.detections.xy, sim.detections.identity, mirror)
    # as many tracklets as without the swaps
    assert counts(detections.xy, detections.identity, mirror) == plain
    # without the mirror a swap is a jump: measured 4, 15, 9, 9 against 4, 8, 9, 4
    assert sum(counts(detections.xy, detections.identity, None)) >= sum(plain) + 5


def _person_errors(sim, slot_person, association, result):  # type: ignore[no-untyped-def]
    """Each true person's mean 3-D error, one similarity for all people (an assignment by
    the detections each output person holds)."""
    n_frames = sim.points3d.shape[1]
    estimate = result.points3d.reshape(n_frames, len(association.people), -1, 3)
    owners = []
    for person in association.people:
        truth = slot_person[association.assignment == person]
        values, counts = np.unique(truth, return_counts=True)
        owners.append(int(values[np.argmax(counts)]))
    assert sorted(owners) == list(range(sim.points3d.shape[0]))  # one each, none twice
    truth = np.moveaxis(sim.points3d[owners], 0, 1)
    placed = align_similarity(estimate.reshape(n_frames, -1, 3), truth.reshape(n_frames, -1, 3))
    placed_points = placed(estimate.reshape(n_frames, -1, 3)).reshape(estimate.shape)
    return np.nanmean(np.linalg.norm(placed_points - truth, axis=-1), axis=(0, 2))


def test_calibration_free_through_every_fault() -> None:
    """Two people, all four faults: the seed survives them (before, swaps split its
    tracklets, the seed kept 57 of 150 frames and the calibration on everyone went to
    the affine limit: a focal length of 1.4 million px)."""
    sim = simulate_people(2, n_frames=150, seed=2)
    faulty = detector_faults(
        sim.detections, sim.slot_person, split=0.02, swap=0.02, merge=0.02, miss_frames=60, seed=2
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        association = associate_people(
            faulty.detections, camera="perspective", image_size=SIZE, reconstruct_options=OPTIONS
        )
        result = reconstruct(association.tracks, camera="perspective", image_size=SIZE, **OPTIONS)
    assert len(association.people) == 2  # no ghost from the split-off legs
    assert association.seed is not None and association.seed.n_frames >= 60  # 72 measured
    wrong = 0
    for person in association.people:
        truth = faulty.slot_person[association.assignment == person]
        values, counts = np.unique(truth, return_counts=True)
        wrong += int(truth.size - counts.max())
    # 1 of about 1,200 measured (a split-off part or a merged limb given to the other)
    assert wrong <= 0.005 * np.count_nonzero(association.assignment)
    for camera, true in zip(result.cameras, sim.cameras, strict=True):
        assert abs(camera.matrix[0, 0] / true.matrix[0, 0] - 1) < 0.05
    errors = _person_errors(sim, faulty.slot_person, association, result)
    assert (errors < 0.012).all(), errors  # measured 8.4 and 7.0 mm


def test_the_affine_model_leaves_out_what_it_cannot_separate() -> None:
    """Three people walking +-1.5 m at 8 m: the weak-perspective model misfits them by
    as much as they differ. Detections that fit two people almost equally are given to
    nobody and counted (measured: 110 left out; 138 given to the wrong person, 158
    before: the rest, stretches where the misfit makes another's detection the nearer
    one, is the model's limit; --camera perspective gives none)."""
    sim = simulate_people(3, n_frames=300, seed=3, distance=8.0, focal=1400.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        association = associate_people(sim.detections, camera="weak-perspective")
    assert len(association.people) == 3
    wrong = 0
    for person in association.people:
        truth = sim.slot_person[association.assignment == person]
        values, counts = np.unique(truth, return_counts=True)
        wrong += int(truth.size - counts.max())
    assert wrong <= 145
    assert 50 <= association.ambiguous <= 300
    assert association.summary()["ambiguous_detections_left_out"] == association.ambiguous


def test_a_seed_person_seen_by_three_of_four_cameras_is_enough() -> None:
    """cam4 never sees person 0 and cam3 never sees person 1: no person is in all four
    cameras. The seed is the person that fits best, and a second person links the
    camera it does not reach (before: refused, "No person is consistent across all
    cameras")."""
    from mvfactor.people import Detections

    sim = simulate_people(2, n_frames=150, seed=4)
    xy = sim.detections.xy.copy()
    xy[3][sim.slot_person[3] == 0] = np.nan
    xy[2][sim.slot_person[2] == 1] = np.nan
    detections = Detections(
        xy,
        sim.detections.confidence,
        identity=sim.detections.identity,
        views=sim.detections.views,
        points=sim.detections.points,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        association = associate_people(
            detections, camera="perspective", image_size=SIZE, reconstruct_options=OPTIONS
        )
        result = reconstruct(association.tracks, camera="perspective", image_size=SIZE, **OPTIONS)
    assert association.seed is not None and len(association.seed.extra) == 1
    assert association.seed.to_dict(detections.views)["further_people"] == 1
    assert len(association.people) == 2
    for person in association.people:
        truth = sim.slot_person[association.assignment == person]
        assert np.unique(truth).size == 1  # measured: no detection to the wrong person
    for camera, true in zip(result.cameras, sim.cameras, strict=True):
        assert abs(camera.matrix[0, 0] / true.matrix[0, 0] - 1) < 0.05  # measured <= 1.7 %
    errors = _person_errors(sim, sim.slot_person, association, result)
    assert (errors < 0.015).all(), errors  # measured 9.4 and 10.9 mm


def test_a_camera_no_person_links_is_named_in_one_sentence() -> None:
    """cam4's detections are keypoints wandering at random (smoothly: its own tracks
    hold): no person links it. The message names it once, with the limit (it said
    "cam01, cam02 has ... within 0.0 %")."""
    from mvfactor.errors import InputError
    from mvfactor.people import Detections

    sim = simulate_people(2, n_frames=150, seed=5)
    xy = sim.detections.xy.copy()
    rng = np.random.default_rng(0)
    start = rng.uniform(200, 800, size=(1, 2, xy.shape[3], 2))
    xy[3] = start + np.cumsum(rng.normal(0, 2.0, size=xy[3].shape), axis=0)
    identity = sim.detections.identity.copy()
    identity[3] = np.arange(2)[None]
    detections = Detections(
        xy, identity=identity, views=sim.detections.views, points=sim.detections.points
    )
    with pytest.raises(InputError) as raised:
        associate_people(detections, camera="perspective", image_size=SIZE)
    message = str(raised.value)
    assert "cam4 has no 2-D track that fits their epipolar geometry within" in message
    within = float(message.split("within ")[1].split(" %")[0])
    assert 1.0 <= within <= 5.0  # never below RANSAC's inlier distance, 1 % of the size
    assert "cam1" not in message and "cam2" not in message and "cam3" not in message


def _known_cameras_scene(n_people: int, **faults):  # type: ignore[no-untyped-def]
    sim = simulate_people(n_people, n_frames=300, seed=n_people)
    faulty = detector_faults(sim.detections, sim.slot_person, seed=n_people, **faults)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        association = associate_people(faulty.detections, cameras=sim.cameras)
    return sim, faulty, association


def test_both_halves_of_a_split_detection_go_to_its_person() -> None:
    """A detector's split (the legs in a slot of their own): the per-camera assignment
    gives each person one detection, so before, the other half was nobody's (0 of the
    190 split detections had both halves given to their person); now both (measured 160
    of 190, the rest with a half too small or hidden to place). A half given to another
    person: 8, before and after (the per-camera assignment's, not the parts')."""
    sim, faulty, association = _known_cameras_scene(3, split=0.05, swap=0.0, merge=0.0)
    split_slot = faulty.detections.xy.shape[2] - 1
    whole, wrong = 0, 0
    for v, t in zip(*np.nonzero(faulty.slot_person[:, :, split_slot] >= 0), strict=True):
        person = faulty.slot_person[v, t, split_slot]
        upper = np.flatnonzero(faulty.slot_person[v, t, :split_slot] == person)
        legs = association.assignment[v, t, split_slot]
        body = association.assignment[v, t, upper[0]] if upper.size else 0
        whole += int(legs > 0 and legs == body)
        wrong += int(legs > 0 and body > 0 and legs != body)
    n_split = int((faulty.slot_person[:, :, split_slot] >= 0).sum())
    assert n_split >= 30
    assert whole >= 0.75 * n_split
    assert wrong <= 10


def test_every_person_reaches_what_the_detections_allow() -> None:
    """Five people, every fault, the true cameras: each person's PCP is within half a
    point of its bound, the limbs whose two ends two or more cameras see within 10 px of
    their true image (what a triangulation can get right). Before: 1.4 points below it
    for two of them (good keypoints of raised arms left out as off the body, the halves
    of split detections left out)."""
    sim, faulty, association = _known_cameras_scene(
        5, split=0.02, swap=0.02, merge=0.02, miss_frames=60
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = reconstruct(association.tracks, calibration=sim.cameras)
    detections = faulty.detections
    n_frames, n_points = detections.n_frames, detections.n_points
    estimate = result.points3d.reshape(n_frames, -1, n_points, 3)
    bones = np.array([(1, 0), (1, 2), (2, 3), (3, 4), (1, 5), (5, 6), (6, 7), (8, 1),
                      (8, 9), (9, 10), (10, 11), (8, 12), (12, 13), (13, 14)])  # fmt: skip
    assert detections.points[4] == "right_wrist" and detections.points[14] == "left_ankle"
    true_px = np.stack([camera.project(sim.points3d) for camera in sim.cameras])
    assert len(association.people) == 5
    for person in range(5):
        # the output person holding most of this person's detections (an assignment)
        given = association.assignment[faulty.slot_person == person]
        ours = int(np.bincount(given[given > 0]).argmax()) - 1
        good = np.zeros((detections.n_views, n_frames, n_points), dtype=bool)
        for v, t, s in zip(*np.nonzero(faulty.slot_person == person), strict=True):
            off = np.linalg.norm(detections.xy[v, t, s] - true_px[v, person, t], axis=-1)
            good[v, t] |= off < 10.0
        well = good.sum(axis=0) >= 2
        truth = sim.points3d[person]
        error = np.linalg.norm(estimate[:, ours] - truth, axis=-1)
        length = np.linalg.norm(truth[:, bones[:, 0]] - truth[:, bones[:, 1]], axis=-1)
        limb = 0.5 * (error[:, bones[:, 0]] + error[:, bones[:, 1]])
        pcp = 100 * np.mean(np.nan_to_num(limb, nan=np.inf) < 0.5 * length)
        bound = 100 * np.mean(well[:, bones[:, 0]] & well[:, bones[:, 1]])
        assert pcp >= bound - 0.5, (person, pcp, bound)
