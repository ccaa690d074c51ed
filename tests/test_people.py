"""Tests of mvfactor.people: every person associated across cameras and over time.

Every expectation is the simulator's ground truth (which slot holds whom, the true 3-D
of each person), or that person reconstructed alone from the same detections.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from mvfactor.alignment import align_similarity
from mvfactor.errors import InputError
from mvfactor.people import Association, Detections, associate_people, split_person_point
from mvfactor.reconstruct import reconstruct
from mvfactor.simulate import POINT_NAMES
from mvfactor.simulate_lab import PeopleSimulation, simulate_people
from mvfactor.triangulation import triangulate

SIZE = (1920, 1088)
PERSPECTIVE = {"accept_poor_calibration": True}


def _associate(sim: PeopleSimulation) -> Association:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return associate_people(
            sim.detections,
            camera="perspective",
            image_size=SIZE,
            reconstruct_options=PERSPECTIVE,
        )


def _reconstruct(tracks):  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return reconstruct(tracks, camera="perspective", image_size=SIZE, **PERSPECTIVE)


def _mapping(sim: PeopleSimulation, association: Association) -> dict[int, int]:
    """Estimated person -> the true person (0-based) holding most of its detections."""
    out = {}
    for person in association.people:
        truth = sim.slot_person[association.assignment == person]
        values, counts = np.unique(truth, return_counts=True)
        out[person] = int(values[np.argmax(counts)])
    return out


def _switches(sim: PeopleSimulation, association: Association) -> int:
    """Detections given to a person whose majority is someone else (0 if none)."""
    mapping = _mapping(sim, association)
    wrong = 0
    for person, truth in mapping.items():
        wrong += int(np.count_nonzero(sim.slot_person[association.assignment == person] != truth))
    return wrong


def _coverage(sim: PeopleSimulation, association: Association, truth: int) -> float:
    """Of the (frame, keypoint) pairs the truth has in 2+ cameras, those associated."""
    n_points = sim.detections.n_points
    expected = sim.person_tracks(truth).observed.sum(axis=0) >= 2
    best = 0.0
    for person, who in _mapping(sim, association).items():
        if who != truth:
            continue
        columns = slice((person - 1) * n_points, person * n_points)
        got = association.tracks.observed[:, :, columns].sum(axis=0) >= 2
        best = max(best, float((got & expected).sum() / expected.sum()))
    return best


@pytest.fixture(scope="module")
def three() -> tuple[PeopleSimulation, Association]:
    sim = simulate_people(3, n_frames=200, seed=1)
    return sim, _associate(sim)


def test_three_people_no_switch_full_coverage(three) -> None:  # type: ignore[no-untyped-def]
    sim, association = three
    assert len(association.people) == 3
    assert sorted(_mapping(sim, association).values()) == [0, 1, 2]
    assert _switches(sim, association) == 0
    for truth in range(3):
        assert _coverage(sim, association, truth) >= 0.95
    labels = association.tracks.points
    assert {split_person_point(label)[0] for label in labels} == {1, 2, 3}
    summary = association.summary()
    assert [p["person"] for p in summary["people"]] == [1, 2, 3]
    assert all(p["frames_present"] >= 190 for p in summary["people"])


def test_three_people_error_within_alone_true_cameras(three) -> None:  # type: ignore[no-untyped-def]
    """With the true cameras: the association loses nothing against the person alone."""
    sim, association = three
    n_points = sim.detections.n_points
    together = triangulate(association.tracks, sim.cameras)
    together = together.reshape(sim.detections.n_frames, -1, n_points, 3)
    for index, (person, who) in enumerate(_mapping(sim, association).items()):
        truth = sim.points3d[who]
        error = np.nanmean(np.linalg.norm(together[:, index] - truth, axis=-1))
        alone = triangulate(sim.person_tracks(who), sim.cameras)
        alone_error = np.nanmean(np.linalg.norm(alone - truth, axis=-1))
        assert error <= 1.2 * alone_error, (person, error, alone_error)


def test_self_calibrated_on_everyone_within_alone() -> None:
    """Self-calibrated on everyone at once: each within 1.2x of that person alone."""
    sim = simulate_people(2, n_frames=120, seed=6)
    association = _associate(sim)
    together = _reconstruct(association.tracks)
    n_points = sim.detections.n_points
    mapping = _mapping(sim, association)
    assert sorted(mapping.values()) == [0, 1]
    estimated = together.points3d.reshape(sim.detections.n_frames, -1, n_points, 3)
    truth_all = np.stack([sim.points3d[mapping[p]] for p in association.people], axis=1)
    aligned = align_similarity(estimated, truth_all)(estimated)
    for index, person in enumerate(association.people):
        truth = sim.points3d[mapping[person]]
        error = np.nanmean(np.linalg.norm(aligned[:, index] - truth, axis=-1))
        alone = _reconstruct(sim.person_tracks(mapping[person])).points3d
        alone_aligned = align_similarity(alone, truth)(alone)
        alone_error = np.nanmean(np.linalg.norm(alone_aligned - truth, axis=-1))
        assert error <= 1.2 * alone_error, (person, error, alone_error)


def test_leaving_and_coming_back() -> None:
    sim = simulate_people(2, n_frames=200, away=((1, 70, 130),), switches=0, seed=2)
    association = _associate(sim)
    assert _switches(sim, association) == 0
    mapping = _mapping(sim, association)
    # the returning person is re-identified by body proportions: the same number
    assert sorted(mapping.values()) == [0, 1]
    back = [p for p, who in mapping.items() if who == 1][0]
    present = association.present[association.people.index(back)]
    assert not present[75:125].any()
    assert present[:65].mean() > 0.9 and present[135:].mean() > 0.9


def test_one_person_is_the_single_subject_path() -> None:
    sim = simulate_people(1, n_frames=150, seed=3)
    association = _associate(sim)
    assert association.people == (1,)
    alone = sim.person_tracks(0)
    kept = association.tracks.observed
    # every detection kept is that person's own, at the same place
    np.testing.assert_array_equal(association.tracks.xy[kept], alone.xy[kept])
    assert association.tracks.points == tuple(f"1:{name}" for name in alone.points)
    # the ones left out are the gross outliers (the simulator moves 1 % by 40-200 px)
    left_out = alone.observed & ~kept
    assert int(left_out.sum()) == association.outlier_views_dropped
    truth = np.stack([camera.project(sim.points3d[0]) for camera in sim.cameras])
    error = np.linalg.norm(alone.xy - truth, axis=-1)
    outliers = error > 20.0
    assert (outliers & kept).sum() <= 0.05 * outliers.sum()  # nearly all left out
    # and few others: a keypoint seen by two views that disagree goes with its outlier
    assert (left_out & ~outliers).sum() <= outliers.sum()


def test_no_person_consistent_across_cameras() -> None:
    sim = simulate_people(2, n_frames=150, n_views=2, switches=0, seed=4)
    # camera 2 keeps only person 1, camera 1 only person 0: nobody is in both
    xy = sim.detections.xy.copy()
    xy[0][sim.slot_person[0] == 1] = np.nan
    xy[1][sim.slot_person[1] == 0] = np.nan
    detections = Detections(xy, views=sim.detections.views, points=sim.detections.points)
    with pytest.raises(InputError, match="No person is consistent across cameras"):
        associate_people(detections)


@pytest.mark.parametrize("others", [(3,), (2, 3)])
def test_cameras_with_nobody_consistent_are_named_in_good_grammar(others) -> None:
    """Issue 22: "cam01, cam02 has"."""
    sim = simulate_people(1, n_frames=150, n_views=4, switches=0, seed=4)
    xy = sim.detections.xy.copy()
    rng = np.random.default_rng(0)
    for v in others:  # each frame's points shuffled: not the scene the others film
        xy[v] = xy[v][:, :, rng.permutation(xy.shape[3])]
    detections = Detections(xy, views=sim.detections.views, points=sim.detections.points)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(InputError) as caught:
            associate_people(detections)
    if others == (3,):
        expected = "cam4 has no 2-D track", "of its size, so it cannot", "leave it out"
    else:
        expected = "cam3, cam4 have no 2-D track", "of their size, so they cannot"
        expected += ("leave them out, or check that they film",)
    for phrase in expected:
        assert phrase in str(caught.value)


def test_bad_inputs() -> None:
    with pytest.raises(InputError, match="Detections"):
        associate_people(np.zeros((2, 3, 1, 15, 2)))  # type: ignore[arg-type]
    sim = simulate_people(2, n_frames=30, seed=5)
    with pytest.raises(InputError, match="min_confidence"):
        associate_people(sim.detections, min_confidence=2.0)


# ------------------------------------------------------------------ the simulator


def test_simulator_truth_matches_the_detections() -> None:
    sim = simulate_people(3, n_frames=60, noise_px=0.0, outliers=0.0, missing=0.0, seed=8)
    d = sim.detections
    for v, camera in enumerate(sim.cameras):
        for t in (0, 30, 59):
            for slot in range(d.n_slots):
                who = sim.slot_person[v, t, slot]
                if who < 0:
                    assert np.isnan(d.xy[v, t, slot]).all()
                    continue
                seen = ~np.isnan(d.xy[v, t, slot, :, 0])
                expected = camera.project(sim.points3d[who, t])
                np.testing.assert_allclose(d.xy[v, t, slot][seen], expected[seen], atol=1e-9)
                # a keypoint missing without noise or gaps is hidden (or off the image)
                hidden = sim.hidden[v, who, t]
                assert not (seen & hidden).any()


def test_simulator_hidden_keypoints_are_behind_someone() -> None:
    sim = simulate_people(3, n_frames=60, seed=9)
    for v, camera in enumerate(sim.cameras):
        rotation, translation = camera.rotation_matrix, camera.translation
        depth = sim.points3d @ rotation[2] + translation[2]  # (P, T, K)
        pelvis = depth[:, :, POINT_NAMES.index("pelvis")]
        who, t, k = np.nonzero(sim.hidden[v])
        # some other person's pelvis is nearer the camera by 0.1 m or more
        nearer = (pelvis[:, t] < depth[who, t, k] - 0.1) & (np.arange(3)[:, None] != who)
        assert nearer.any(axis=0).all()
    assert sim.hidden.any()


def test_simulator_away_and_identities() -> None:
    sim = simulate_people(2, n_frames=80, away=((0, 20, 40),), identities="none", seed=10)
    assert not (sim.slot_person[:, 20:40] == 0).any()
    assert (sim.slot_person[:, :20] == 0).any() and (sim.slot_person[:, 40:] == 0).any()
    assert np.isnan(sim.points3d[0, 20:40]).all()
    assert (sim.detections.identity == -1).all()
    with pytest.raises(InputError, match="away"):
        simulate_people(2, n_frames=10, away=((5, 0, 3),))
    with pytest.raises(InputError, match="identities"):
        simulate_people(2, n_frames=10, identities="some")


TRIAL = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"


def _demo_detections(folder):  # type: ignore[no-untyped-def]
    """The demo's OpenPose folders as Detections (the reader's internals; no public
    multi-person reader yet)."""
    from mvfactor.io.keypoints import KEYPOINT_SETS
    from mvfactor.io.openpose import _read_camera, _ValueCount

    cameras = [
        _read_camera(folder / f"cam0{i}_json", _ValueCount(None, "BODY_25B"), [])
        for i in range(1, 5)
    ]
    n_frames = min(len(c.people) for c in cameras)
    n_slots = max(p.shape[0] for c in cameras for p in c.people[:n_frames])
    xy = np.full((4, n_frames, n_slots, 25, 2), np.nan)
    confidence = np.full((4, n_frames, n_slots, 25), np.nan)
    for v, camera in enumerate(cameras):
        for t, people in enumerate(camera.people[:n_frames]):
            if people.size:
                xy[v, t, : people.shape[0]] = people[..., :2]
                confidence[v, t, : people.shape[0]] = people[..., 2]
    return Detections(
        xy,
        np.clip(confidence, 0.0, 1.0),
        views=tuple(c.name for c in cameras),
        points=KEYPOINT_SETS["BODY_25B"],
    )


def test_pose2sim_demo_subject_and_bystander(shared_data) -> None:  # type: ignore[no-untyped-def]
    """The raw demo (subject + a bystander seen by cam01 and cam02 only): both come out."""
    raw = _demo_detections(shared_data / TRIAL / "pose")
    subject = _demo_detections(shared_data / TRIAL / "pose-associated").xy[:, :, 0]
    association = associate_people(raw, min_confidence=0.3, new_person_views=2)
    assert association.people == (1, 2)
    n_points = raw.n_points
    ours = association.tracks.xy[:, :, :n_points]
    seen = ~np.isnan(ours[..., 0])
    same = seen & np.isclose(ours, subject, atol=1e-9).all(axis=-1)
    # person 1 is Pose2Sim's associated subject, detection for detection
    assert same.sum() >= 0.99 * seen.sum()
    # person 2 is someone else, seen by two cameras in most frames
    other = association.tracks.xy[:, :, n_points:]
    assert not (np.isclose(other, subject, atol=1e-9).all(axis=-1)).any()
    assert association.present[1].sum() >= 90


def test_given_cameras_a_second_pass() -> None:
    """With cameras given (here the true ones) no seed is calibrated: every person still."""
    sim = simulate_people(4, n_frames=120, seed=11)
    association = associate_people(sim.detections, cameras=sim.cameras)
    assert association.seed is None and association.summary()["seed"] is None
    assert sorted(_mapping(sim, association).values()) == [0, 1, 2, 3]
    assert _switches(sim, association) == 0
    for truth in range(4):
        assert _coverage(sim, association, truth) >= 0.95
    with pytest.raises(InputError, match="cameras"):
        associate_people(sim.detections, cameras=sim.cameras[:2])


def test_min_confidence_without_confidences_warns() -> None:
    from mvfactor.errors import InputWarning

    sim = simulate_people(2, n_frames=60, seed=12)
    bare = Detections(sim.detections.xy, views=sim.detections.views)
    with pytest.warns(InputWarning, match="no confidence"):
        associate_people(bare, min_confidence=0.5, cameras=sim.cameras)


def test_without_camera_tracks() -> None:
    """No 2-D tracks from the cameras (identity -1): the seed links detections itself."""
    sim = simulate_people(3, n_frames=150, identities="none", seed=13)
    association = _associate(sim)
    assert sorted(_mapping(sim, association).values()) == [0, 1, 2]
    assert _switches(sim, association) == 0
    for truth in range(3):
        assert _coverage(sim, association, truth) >= 0.95
