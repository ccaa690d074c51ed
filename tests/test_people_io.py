"""Reading every person (read_detections) and writing the results of several people.

Expectations are hand-built (the fixtures' own numbers), or independent files: the
Pose2Sim demo's raw JSON and Pose2Sim's own association of it (pose-associated/).
"""

from __future__ import annotations

import csv
import json
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mvfactor.errors import InputError, InputWarning
from mvfactor.io import (
    ViewDetections,
    by_person,
    read_detections,
    read_points3d,
    read_points3d_csv,
    read_points3d_npz,
    read_tracks,
    stack_view_detections,
    write_points3d_csv,
    write_points3d_npz,
)
from mvfactor.people import Detections, person_points

TRIAL = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
COCO = 17


# ---------------------------------------------------------------------------------------------
# OpenPose: hand-written JSON.


def person(cx: float, cy: float, keypoints=range(COCO), confidence: float = 0.9) -> list[float]:
    """A COCO_17 person centred near (cx, cy): keypoint k at (cx + 3k, cy + 4k)."""
    values = []
    for k in range(COCO):
        if k in keypoints:
            values += [cx + 3.0 * k, cy + 4.0 * k, confidence]
        else:
            values += [0.0, 0.0, 0.0]
    return values


def expected_xy(cx: float, cy: float, keypoints=range(COCO)) -> np.ndarray:
    xy = np.full((COCO, 2), np.nan)
    for k in keypoints:
        xy[k] = (cx + 3.0 * k, cy + 4.0 * k)
    return xy


def write_frames(folder: Path, frames: list[list[list[float] | None]]) -> None:
    folder.mkdir(parents=True)
    for t, people in enumerate(frames):
        entries = [{} if p is None else {"pose_keypoints_2d": p} for p in people]
        (folder / f"cam.{t:04d}.json").write_text(json.dumps({"version": 1.3, "people": entries}))


UPPER, LOWER = range(0, 11), range(11, COCO)


@pytest.fixture
def openpose_folder(tmp_path):
    """Two cameras, 4 frames, people A (left) and B (right), in varying order."""
    root = tmp_path / "pose"
    # cam1: A,B | B,A,{} | A split in two parts, B | A
    write_frames(
        root / "cam1_json",
        [
            [person(100, 100), person(400, 100)],
            [person(402, 101), person(101, 101), None],
            [person(102, 102, UPPER), person(402, 102), person(102, 102, LOWER)],
            [person(103, 103)],
        ],
    )
    # cam2: nobody | B | B,A | B,A
    write_frames(
        root / "cam2_json",
        [
            [None],
            [person(600, 300)],
            [person(601, 301), person(200, 300)],
            [person(602, 302), person(201, 301)],
        ],
    )
    return root


def test_openpose_every_person_with_its_track(openpose_folder):
    d = read_detections(openpose_folder, keypoints="COCO_17")
    assert isinstance(d, Detections)
    assert d.views == ("cam1", "cam2") and d.n_slots == 2 and d.n_points == COCO
    np.testing.assert_array_equal(d.frames, [0, 1, 2, 3])
    np.testing.assert_array_equal(d.present.sum(axis=-1), [[2, 2, 2, 1], [0, 1, 2, 2]])
    # cam1: the slots are the file's people in order, the split person merged at its place
    xy = d.xy[0]
    np.testing.assert_array_equal(xy[0, 0], expected_xy(100, 100))
    np.testing.assert_array_equal(xy[0, 1], expected_xy(400, 100))
    np.testing.assert_array_equal(xy[1, 0], expected_xy(402, 101))
    np.testing.assert_array_equal(xy[1, 1], expected_xy(101, 101))
    np.testing.assert_array_equal(xy[2, 0], expected_xy(102, 102))  # upper + lower
    np.testing.assert_array_equal(xy[2, 1], expected_xy(402, 102))
    np.testing.assert_array_equal(xy[3, 0], expected_xy(103, 103))
    assert np.isnan(xy[3, 1]).all()
    np.testing.assert_array_equal(d.confidence[0, 0, 0], np.full(COCO, 0.9))
    # identities: A and B keep theirs over time, and differ
    a, b = d.identity[0, 0]
    assert a != b and a >= 0 and b >= 0
    np.testing.assert_array_equal(d.identity[0], [[a, b], [b, a], [a, b], [a, -1]])
    b2 = d.identity[1, 1, 0]
    a2 = d.identity[1, 2, 1]
    assert a2 != b2
    np.testing.assert_array_equal(d.identity[1], [[-1, -1], [b2, -1], [b2, a2], [b2, a2]])


def test_openpose_frame_offsets_trim_and_shift(openpose_folder):
    with pytest.warns(InputWarning, match="cover different frames"):
        d = read_detections(openpose_folder, keypoints="COCO_17", frame_offsets={"cam2": 1})
    # cam2's frame k is the others' frame k + 1: common frames 1..3
    np.testing.assert_array_equal(d.frames, [1, 2, 3])
    assert np.isnan(d.xy[1, 0]).all() and (d.identity[1, 0] == -1).all()  # cam2 file 0000
    np.testing.assert_array_equal(d.xy[1, 1, 0], expected_xy(600, 300))  # cam2 file 0001
    np.testing.assert_array_equal(d.xy[1, 2, 1], expected_xy(200, 300))  # cam2 file 0002
    np.testing.assert_array_equal(d.xy[0, 0, 0], expected_xy(402, 101))  # cam1 file 0001


def test_openpose_a_person_with_too_few_keypoints_is_kept_untracked(tmp_path):
    write_frames(tmp_path / "c1_json", [[person(100, 100), person(300, 300, range(2))]])
    write_frames(tmp_path / "c2_json", [[person(100, 100)]])
    d = read_detections(tmp_path, keypoints="COCO_17")
    np.testing.assert_array_equal(d.present[0, 0], [True, True])
    np.testing.assert_array_equal(d.xy[0, 0, 1], expected_xy(300, 300, range(2)))
    assert d.identity[0, 0, 0] >= 0 and d.identity[0, 0, 1] == -1


# ---------------------------------------------------------------------------------------------
# OpenPose: the real Pose2Sim demo, raw detections of 1-3 people per frame.


def json_people(path: Path) -> list[np.ndarray]:
    """The people of one JSON file with at least one detected keypoint, as (K, 3) arrays."""
    out = []
    for entry in json.loads(path.read_text())["people"]:
        values = np.array(entry.get("pose_keypoints_2d") or [], dtype=float).reshape(-1, 3)
        if values.size and (values != 0).any():
            out.append(values)
    return out


def test_demo_raw_counts_and_values_match_the_json(shared_data):
    pose = shared_data / TRIAL / "pose"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = read_detections(pose)
    assert d.views == ("cam01", "cam02", "cam03", "cam04") and d.n_frames == 100
    assert d.fps == 60.0 and d.points[0] == "Nose" and d.n_points == 25
    counts_seen = set()
    for v, view in enumerate(d.views):
        files = sorted((pose / f"{view}_json").glob("*.json"))
        assert len(files) == 100
        for t, path in enumerate(files):
            people = json_people(path)
            counts_seen.add(len(people))
            merged = 1 if (view, t) == ("cam01", 37) else 0  # see below
            assert d.present[v, t].sum() == len(people) - merged, (view, t)
            if merged:
                continue
            for s, values in enumerate(people):  # each slot is the file's person, in order
                detected = values[:, 2] > 0
                np.testing.assert_array_equal(d.xy[v, t, s][detected], values[detected, :2])
                assert np.isnan(d.xy[v, t, s][~detected]).all()
                np.testing.assert_array_equal(d.confidence[v, t, s][detected], values[detected, 2])
    assert counts_seen == {1, 2, 3}
    # cam01 frame 37: OpenPose split the subject in two "people" (upper body, legs) that
    # share one keypoint; they are one slot holding the keypoints of both.
    upper, legs, bystander = json_people(pose / "cam01_json" / "cam01.0037.json")
    assert np.count_nonzero((upper[:, 2] > 0) & (legs[:, 2] > 0)) == 1
    union = (upper[:, 2] > 0) | (legs[:, 2] > 0)
    np.testing.assert_array_equal(~np.isnan(d.xy[0, 37, 0, :, 0]), union)
    detected = bystander[:, 2] > 0
    np.testing.assert_array_equal(d.xy[0, 37, 1][detected], bystander[detected, :2])


def test_demo_subject_is_one_track_per_camera_as_pose2sim_associated_it(shared_data):
    """Pose2Sim's own association (pose-associated/) picks, in every frame, a detection
    that the reader linked into one and the same 2-D track of its camera."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = read_detections(shared_data / TRIAL / "pose")
        subject = read_tracks(shared_data / TRIAL / "pose-associated", keypoints="BODY_25B")
    for v in range(d.n_views):
        identities = set()
        for t in range(d.n_frames):
            if np.isnan(subject.xy[v, t]).all():
                continue  # cam03 frame 52: nobody associated
            # the associated person's keypoints, exactly (cam01 frame 37: Pose2Sim kept the
            # upper part of the split subject, the reader both parts)
            seen = ~np.isnan(subject.xy[v, t, :, 0])
            same = [
                s
                for s in range(d.n_slots)
                if np.array_equal(d.xy[v, t, s][seen], subject.xy[v, t][seen])
            ]
            assert len(same) == 1, (v, t)
            identities.add(int(d.identity[v, t, same[0]]))
        assert len(identities) == 1 and identities.pop() >= 0


# ---------------------------------------------------------------------------------------------
# DeepLabCut multi-animal.


def write_dlc(path: Path, lines: list[str]) -> Path:
    header = [
        ["scorer"] + ["DLC"] * 15,
        ["individuals"] + ["m1"] * 6 + ["m2"] * 6 + ["single"] * 3,
        ["bodyparts"] + ["snout"] * 3 + ["tail"] * 3 + ["snout"] * 3 + ["tail"] * 3 + ["led"] * 3,
        ["coords"] + ["x", "y", "likelihood"] * 5,
    ]
    with path.open("w", newline="") as file:
        csv.writer(file).writerows(header)
        file.write("\n".join(lines) + "\n")
    return path


def test_deeplabcut_individuals_are_slots_and_single_is_left_out(tmp_path):
    rows = [
        "0,1,2,0.9,3,4,0.8,10,20,0.7,30,40,0.6,5,5,1",
        "1,1.5,2.5,0.9,,,,,,,,,,5,5,1",
    ]
    a = write_dlc(tmp_path / "camA.csv", rows)
    b = write_dlc(tmp_path / "camB.csv", rows[::-1])  # frames 1, 0: sorted on reading
    d = read_detections([a, b])
    assert d.views == ("camA", "camB") and d.points == ("snout", "tail") and d.n_slots == 2
    np.testing.assert_array_equal(d.xy[0, 0], [[[1, 2], [3, 4]], [[10, 20], [30, 40]]])
    np.testing.assert_array_equal(d.confidence[0, 0], [[0.9, 0.8], [0.7, 0.6]])
    np.testing.assert_array_equal(d.xy[0, 1, 0], [[1.5, 2.5], [np.nan, np.nan]])
    np.testing.assert_array_equal(d.identity[0], [[0, 1], [0, -1]])
    np.testing.assert_array_equal(d.xy[1], d.xy[0])
    np.testing.assert_array_equal(d.identity[1], d.identity[0])


def test_deeplabcut_h5_multi_animal_and_a_single_animal_csv(tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("tables")
    columns = [("S", ind, "snout", c) for ind in ("m1", "m2", "single") for c in ("x", "y")]
    frame = pd.DataFrame(
        np.array([[1.0, 2.0, 3.0, 4.0, 9.0, 9.0], [np.nan, np.nan, 7.0, 8.0, 9.0, 9.0]]),
        columns=pd.MultiIndex.from_tuples(
            columns, names=["scorer", "individuals", "bodyparts", "coords"]
        ),
        index=[0, 1],
    )
    h5 = tmp_path / "top.h5"
    frame.to_hdf(h5, key="df_with_missing", format="table", mode="w")
    single = tmp_path / "side.csv"
    single.write_text("scorer,S,S\nbodyparts,snout,snout\ncoords,x,y\n0,10,20\n1,11,21\n")
    d = read_detections([h5, single])
    assert d.views == ("top", "side") and d.points == ("snout",) and d.n_slots == 2
    assert d.confidence is None
    np.testing.assert_array_equal(d.xy[0, :, :, 0], [[[1, 2], [3, 4]], [[np.nan, np.nan], [7, 8]]])
    np.testing.assert_array_equal(d.identity[0], [[0, 1], [-1, 1]])
    np.testing.assert_array_equal(d.xy[1, :, 0, 0], [[10, 20], [11, 21]])  # one animal
    np.testing.assert_array_equal(d.identity[1], [[0, -1], [0, -1]])


# ---------------------------------------------------------------------------------------------
# SLEAP


def test_sleap_tracks_are_slots_and_occupancy_is_honoured(tmp_path):
    h5py = pytest.importorskip("h5py")
    # (n_tracks, 2, n_nodes, n_frames): track k, node j, frame t at x = 100k + 10j + t, y = -x
    k, j, t = np.meshgrid(np.arange(2), np.arange(3), np.arange(4), indexing="ij")
    x = 100.0 * k + 10.0 * j + t
    tracks = np.stack([x, -x], axis=1)
    occupancy = np.ones((4, 2), dtype=np.uint8)  # (n_frames, n_tracks)
    occupancy[2, 1] = 0
    paths = []
    for name in ("left", "right"):
        path = tmp_path / f"{name}.analysis.h5"
        with h5py.File(path, "w") as file:
            file["tracks"] = tracks
            file["node_names"] = np.array([b"a", b"b", b"c"])
            file["track_names"] = np.array([b"mouse1", b"mouse2"])
            file["track_occupancy"] = occupancy
            file["point_scores"] = np.full((2, 3, 4), 0.5)
        paths.append(path)
    d = read_detections(paths)
    assert d.views == ("left", "right") and d.points == ("a", "b", "c") and d.n_slots == 2
    np.testing.assert_array_equal(d.xy[0, 3, 1, 2], [100 + 20 + 3, -(100 + 20 + 3)])
    assert np.isnan(d.xy[0, 2, 1]).all()  # track 2 absent in frame 2
    np.testing.assert_array_equal(d.identity[0], [[0, 1], [0, 1], [0, -1], [0, 1]])
    np.testing.assert_array_equal(d.confidence[1, 0, 0], [0.5, 0.5, 0.5])


# ---------------------------------------------------------------------------------------------
# movement: writing the detections of several people, and reading them back.


def hand_detections(fps=None) -> Detections:
    """2 views, 3 frames, up to 2 slots, 2 keypoints; identities within each camera."""
    xy = np.full((2, 3, 2, 2, 2), np.nan)
    identity = np.full((2, 3, 2), -1)
    # view 0: track 0 at x = 10 + t, track 1 at x = 50 + t; slots in varying order
    xy[0, 0, 0], identity[0, 0, 0] = [[10, 1], [10, 2]], 0
    xy[0, 0, 1], identity[0, 0, 1] = [[50, 1], [50, 2]], 1
    xy[0, 1, 0], identity[0, 1, 0] = [[51, 1], [51, 2]], 1
    xy[0, 1, 1], identity[0, 1, 1] = [[11, 1], [np.nan, np.nan]], 0
    xy[0, 2, 0], identity[0, 2, 0] = [[12, 1], [12, 2]], 0
    # view 1: only track 2 (track numbers are per camera)
    for t in range(3):
        xy[1, t, 1], identity[1, t, 1] = [[70 + t, 5], [70 + t, 6]], 2
    confidence = np.where(np.isnan(xy[..., 0]), np.nan, 0.25)
    return Detections(xy, confidence, identity, views=("c0", "c1"), points=("p", "q"), fps=fps)


@pytest.mark.parametrize("fps", [None, 30.0])
def test_movement_detections_round_trip(tmp_path, fps):
    pytest.importorskip("xarray")
    from mvfactor.io.movement import write_movement

    path = tmp_path / "people.nc"
    write_movement(path, hand_detections(fps))
    d = read_detections(path)
    assert d.views == ("c0", "c1") and d.points == ("p", "q") and d.fps == fps
    np.testing.assert_array_equal(d.frames, [0, 1, 2])
    # slots are now the individuals id_0, id_1, id_2: the identities
    assert d.n_slots == 3
    np.testing.assert_array_equal(d.identity[0], [[0, 1, -1], [0, 1, -1], [0, -1, -1]])
    np.testing.assert_array_equal(d.identity[1], [[-1, -1, 2]] * 3)
    np.testing.assert_array_equal(d.xy[0, 1, 0], [[11, 1], [np.nan, np.nan]])
    np.testing.assert_array_equal(d.xy[0, 1, 1], [[51, 1], [51, 2]])
    np.testing.assert_array_equal(d.xy[1, 2, 2], [[72, 5], [72, 6]])
    np.testing.assert_array_equal(d.confidence[0, 0, :2], np.full((2, 2), 0.25))
    assert np.isnan(d.confidence[0, 0, 2]).all()


def test_movement_one_dataset_per_camera(tmp_path):
    xarray = pytest.importorskip("xarray")
    paths = []
    for k, name in enumerate(("left", "right")):
        position = np.full((3, 2, 1, 2), np.nan)  # time, space, keypoint, individual
        position[:, :, 0, 0] = [[1 + k, 2], [3 + k, 4], [5 + k, 6]]
        position[1:, :, 0, 1] = [[30, 40], [50, 60]]
        dataset = xarray.Dataset(
            {"position": (("time", "space", "keypoint", "individual"), position)},
            coords={
                "time": [10 + k, 11 + k, 12 + k],  # right started one frame late
                "space": ["x", "y"],
                "keypoint": ["nose"],
                "individual": ["a", "b"],
            },
        )
        paths.append(tmp_path / f"{name}.nc")
        dataset.to_netcdf(paths[-1], engine="scipy")
    d = read_detections(paths, frame_offsets={"right": -1})  # right's 11..13 are 10..12
    assert d.views == ("left", "right") and d.points == ("nose",) and d.confidence is None
    np.testing.assert_array_equal(d.frames, [10, 11, 12])
    np.testing.assert_array_equal(d.xy[0, :, 0, 0], [[1, 2], [3, 4], [5, 6]])
    np.testing.assert_array_equal(d.xy[1, :, 0, 0], [[2, 2], [4, 4], [6, 6]])
    np.testing.assert_array_equal(d.identity[0], [[0, -1], [0, 1], [0, 1]])


def test_movement_detections_need_identities(tmp_path):
    pytest.importorskip("xarray")
    from mvfactor.io.movement import write_movement

    detections = hand_detections()
    identity = detections.identity.copy()
    identity[0, 2, 0] = -1
    with pytest.raises(InputError, match="no identity"):
        write_movement(tmp_path / "x.nc", replace(detections, identity=identity))
    identity[0, 2, 0] = 0
    identity[0, 0, 1] = 0
    with pytest.raises(InputError, match="share identity 0"):
        write_movement(tmp_path / "x.nc", replace(detections, identity=identity))
    assert not (tmp_path / "x.nc").exists()


def test_one_subject_formats_are_refused(tmp_path):
    path = tmp_path / "tracks.csv"
    path.write_text("view,frame,point,x,y\nc0,0,p,1,2\n")
    with pytest.raises(InputError, match="holds one subject"):
        read_detections(path)


# ---------------------------------------------------------------------------------------------
# stack_view_detections


def test_stack_view_detections_aligns_frames_slots_and_points():
    nan = np.nan
    a = ViewDetections(
        name="a",
        xy=np.arange(3 * 1 * 2 * 2, dtype=float).reshape(3, 1, 2, 2),  # frames 0..2, 1 slot
        confidence=None,
        identity=np.array([[5], [5], [6]]),
        frames=np.array([0, 1, 2]),
        points=("p", "q"),
        source="a",
    )
    bxy = np.full((2, 2, 2, 2), nan)
    bxy[0, 1] = [[1, 1], [2, 2]]  # point order q, p
    bxy[1, 0] = [[3, 3], [4, 4]]
    b = ViewDetections(
        name="b",
        xy=bxy,
        confidence=np.where(np.isnan(bxy[..., 0]), nan, 0.5),
        identity=np.array([[-1, 0], [1, -1]]),
        frames=np.array([10, 11]),
        points=("q", "p"),
        source="b",
    )
    with pytest.warns(InputWarning, match="cover different frames"):
        d = stack_view_detections([a, b], {"b": -9}, fps=25.0)  # b's 10, 11 are 1, 2
    np.testing.assert_array_equal(d.frames, [1, 2])
    assert d.points == ("p", "q") and d.n_slots == 2 and d.fps == 25.0
    np.testing.assert_array_equal(d.xy[0, :, 0], a.xy[1:, 0])
    assert np.isnan(d.xy[0, :, 1]).all()
    np.testing.assert_array_equal(d.xy[1, 0, 1], [[2, 2], [1, 1]])  # reordered to p, q
    np.testing.assert_array_equal(d.xy[1, 1, 0], [[4, 4], [3, 3]])
    np.testing.assert_array_equal(d.identity, [[[5, -1], [6, -1]], [[-1, 0], [1, -1]]])
    # a has no confidence: 1 where detected, as stack_views does; NaN where not
    np.testing.assert_array_equal(d.confidence[0, :, 0], np.ones((2, 2)))
    assert np.isnan(d.confidence[0, :, 1]).all()
    np.testing.assert_array_equal(d.confidence[1, 0, 1], [0.5, 0.5])


# ---------------------------------------------------------------------------------------------
# 3-D points of several people: CSV, NPZ, NetCDF, TRC, C3D and the result folder.

KEYPOINTS = ("hip", "knee")
PEOPLE = (1, 2)
LABELS = person_points(PEOPLE, KEYPOINTS)  # 1:hip, 1:knee, 2:hip, 2:knee


def people_xyz() -> np.ndarray:
    """(3 frames, 4 points, 3): point j of frame t at (t, j, 0.5); 2:knee missing in frame 1."""
    t, j = np.meshgrid(np.arange(3.0), np.arange(4.0), indexing="ij")
    xyz = np.stack([t, j, np.full_like(t, 0.5)], axis=-1)
    xyz[1, 3] = np.nan
    return xyz


def test_points3d_csv_with_a_person_column(tmp_path):
    path = tmp_path / "points3d.csv"
    write_points3d_csv(path, people_xyz(), [4, 5, 6], LABELS, people=True)
    lines = path.read_text().splitlines()
    assert lines[0] == "person,frame,point,x,y,z"
    assert lines[1:4] == ["1,4,hip,0.0,0.0,0.5", "1,4,knee,0.0,1.0,0.5", "1,5,hip,1.0,0.0,0.5"]
    assert lines[7] == "2,4,hip,0.0,2.0,0.5"
    assert "2,5,knee" not in path.read_text() and len(lines) == 1 + 11
    back = read_points3d_csv(path)
    assert back.points == LABELS
    np.testing.assert_array_equal(back.frames, [4, 5, 6])
    np.testing.assert_array_equal(back.xyz, people_xyz())
    assert read_points3d(path).points == LABELS


def test_points3d_csv_person_must_be_a_number(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("person,frame,point,x,y,z\nbob,0,hip,1,2,3\n")
    with pytest.raises(InputError, match="line 2: expected a person number"):
        read_points3d_csv(path)


def test_points3d_npz_with_an_individual_axis(tmp_path):
    path = tmp_path / "p.npz"
    write_points3d_npz(path, people_xyz(), [0, 1, 2], LABELS, fps=50.0, people=True)
    with np.load(path) as archive:
        assert archive["points3d"].shape == (3, 2, 2, 3)  # frames, individuals, keypoints
        assert archive["individuals"].tolist() == ["person1", "person2"]
        assert archive["points"].tolist() == list(KEYPOINTS)
        np.testing.assert_array_equal(archive["points3d"][:, 1, 0], people_xyz()[:, 2])
    back = read_points3d_npz(path)
    assert back.points == LABELS and back.fps == 50.0
    np.testing.assert_array_equal(back.xyz, people_xyz())


def test_by_person():
    split = by_person(people_xyz(), LABELS)
    assert split.people == PEOPLE and split.keypoints == KEYPOINTS
    np.testing.assert_array_equal(split.xyz[:, 1, 1], people_xyz()[:, 3])
    assert split.labels() == LABELS
    np.testing.assert_array_equal(split.flat(), people_xyz())
    with pytest.raises(InputError, match="N:keypoint"):
        by_person(people_xyz(), ("a", "b", "c", "d"))


@pytest.fixture(scope="module")
def people_result():
    """A real reconstruction whose points are relabelled as two people (the writers only
    see labels and numbers)."""
    from mvfactor import reconstruct
    from mvfactor.simulate import simulate

    sim = simulate(n_views=3, duration=0.2, fps=30.0, seed=1)
    result = reconstruct(sim.tracks)
    n = len(result.points) // 2
    keypoints = tuple(result.points[:n])
    labels = person_points(PEOPLE, keypoints)
    keep = len(labels)
    xyz = result.points3d[:, :keep]
    return replace(
        result,
        points3d=xyz,
        points=labels,
        people=PEOPLE,
        units="m (test: taken as metres)",
        observation_status=None,
        withheld=None,
        point_uncertainty=None,
    ), keypoints


def test_result_folder_of_several_people(tmp_path, people_result):
    pytest.importorskip("xarray")
    pytest.importorskip("ezc3d")
    from mvfactor.io.c3d import read_c3d
    from mvfactor.io.movement import read_movement_points3d
    from mvfactor.io.result_folder import read_result_folder
    from mvfactor.io.results import write_reconstruction
    from mvfactor.io.trc import read_trc

    result, keypoints = people_result
    n = len(keypoints)
    paths = write_reconstruction(tmp_path, result, exports=("trc", "c3d", "npz", "nc"))
    names = {p.name for p in paths}
    assert {"points3d_person1.trc", "points3d_person2.trc", "points3d_person1.c3d"} <= names
    assert "points3d.trc" not in names and {"points3d.npz", "points3d.nc"} <= names
    header = (tmp_path / "points3d.csv").read_text().splitlines()[0]
    assert header == "person,frame,point,x,y,z"
    back = read_points3d_csv(tmp_path / "points3d.csv")
    order = [back.points.index(label) for label in result.points if label in back.points]
    assert len(order) == len(result.points)
    np.testing.assert_array_equal(back.xyz[:, order], result.points3d)
    for k, person_number in enumerate(PEOPLE):
        block = result.points3d[:, k * n : (k + 1) * n]
        trc = read_trc(tmp_path / f"points3d_person{person_number}.trc")
        assert trc.points == keypoints
        np.testing.assert_allclose(trc.xyz, block, atol=1e-5)
        c3d = read_c3d(tmp_path / f"points3d_person{person_number}.c3d")
        assert c3d.points == keypoints
        np.testing.assert_allclose(c3d.xyz, block, atol=1e-5)  # float32 in the file
    npz = read_points3d_npz(tmp_path / "points3d.npz")
    assert npz.points == result.points
    np.testing.assert_array_equal(npz.xyz, result.points3d)
    nc = read_movement_points3d(tmp_path / "points3d.nc")
    assert nc.points == result.points
    np.testing.assert_array_equal(nc.xyz, result.points3d)
    import xarray

    with xarray.open_dataset(tmp_path / "points3d.nc") as dataset:
        assert dataset["position"].dims == ("time", "space", "keypoint", "individual")
        assert list(dataset["individual"].values) == ["person1", "person2"]
    folder = read_result_folder(tmp_path)
    assert folder.people == PEOPLE and folder.points == result.points
    assert folder.tracks is None and any("several people" in note for note in folder.notes)
    np.testing.assert_array_equal(folder.points3d, result.points3d)


def test_single_person_result_folder_unchanged(tmp_path, people_result):
    from mvfactor.io.result_folder import read_result_folder
    from mvfactor.io.results import write_reconstruction

    result, _ = people_result
    single = replace(result, people=None, points=tuple(f"k{j}" for j in range(len(result.points))))
    write_reconstruction(tmp_path, single, exports=("npz",))
    assert (tmp_path / "points3d.csv").read_text().startswith("frame,point,x,y,z\n")
    with np.load(tmp_path / "points3d.npz") as archive:
        assert "individuals" not in archive.files and archive["points3d"].ndim == 3
    assert read_result_folder(tmp_path, detections=False).people is None


# ---------------------------------------------------------------------------------------------
# The report of several people.


@pytest.fixture(scope="module")
def people_folder(people_result, tmp_path_factory):
    pytest.importorskip("plotly")
    from mvfactor.io.results import write_reconstruction
    from mvfactor.report import write_report

    folder = tmp_path_factory.mktemp("people_report")
    result, _ = people_result
    write_reconstruction(folder, result)
    write_report(folder)
    return folder


def report_page_data(folder: Path) -> tuple[dict, str]:
    import re

    text = (folder / "report.html").read_text(encoding="utf-8")
    match = re.search(r'<script type="application/json" id="mvf-data">(.*?)</script>', text, re.S)
    assert match
    return json.loads(match.group(1)), text


def test_the_report_colours_every_person(people_folder, people_result):
    from mvfactor.report import PERSON_COLOURS
    from mvfactor.simulate import SKELETON_EDGES

    result, keypoints = people_result
    data, text = report_page_data(people_folder)
    n = len(keypoints)
    assert data["people"] == ["person 1", "person 2"]
    assert data["person_of"] == [0] * n + [1] * n
    assert data["person_colours"] == list(PERSON_COLOURS[:2])
    # each person's skeleton: the simulator's edges among its keypoints, never across people
    from mvfactor.simulate import POINT_NAMES

    edges = {frozenset((POINT_NAMES[a], POINT_NAMES[b])) for a, b in SKELETON_EDGES}
    expected = {
        (k * n + keypoints.index(a), k * n + keypoints.index(b))
        for k in range(2)
        for a, b in (tuple(e) for e in edges)
        if a in keypoints and b in keypoints
    }
    shown = {tuple(b) for b in data["bones"]}
    assert {frozenset(b) for b in shown} == {frozenset(b) for b in expected} and shown
    assert "<th>People</th>" in text and PERSON_COLOURS[1] in text
    assert data["points"] == list(result.points)


def test_the_single_person_report_has_no_people(tmp_path, people_result):
    pytest.importorskip("plotly")
    from mvfactor.io.results import write_reconstruction
    from mvfactor.report import write_report

    result, _ = people_result
    single = replace(result, people=None, points=tuple(f"k{j}" for j in range(len(result.points))))
    write_reconstruction(tmp_path, single)
    write_report(tmp_path)
    data, text = report_page_data(tmp_path)
    assert "people" not in data and "person_of" not in data and "<th>People</th>" not in text


@pytest.mark.slow
def test_the_people_report_runs_in_chromium(people_folder, tmp_path):
    """The page runs without an error (also without detections to show) and plays."""
    import shutil
    import subprocess

    browser = next((b for b in ("chromium", "chromium-browser") if shutil.which(b)), None)
    if browser is None:
        pytest.skip("no Chromium here")
    command = [
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--no-first-run",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--window-size=1300,800",
        "--virtual-time-budget=1200",
        "--dump-dom",
        (people_folder / "report.html").as_uri() + "#play",
    ]
    process = subprocess.run(command, capture_output=True, text=True, timeout=240, check=False)
    import html as html_module
    import re

    match = re.search(r'<pre id="mvf-state">(.*?)</pre>', process.stdout, re.S)
    assert match, process.stderr[-2000:]
    state = json.loads(html_module.unescape(match.group(1)))
    assert state["errors"] == [] and state["violations"] == []
    assert {"player3d", "images2d"} <= set(state["drawn"]) and state["advanced"] >= 5


def test_write_points3d_dispatcher_with_people(tmp_path):
    from mvfactor.io import Points3D, write_points3d

    points = Points3D(people_xyz(), np.arange(3), LABELS, fps=10.0)
    for suffix in ("csv", "npz"):
        write_points3d(tmp_path / f"p.{suffix}", points, people=True)
        back = read_points3d(tmp_path / f"p.{suffix}")
        assert back.points == LABELS
        np.testing.assert_array_equal(back.xyz, people_xyz())
    assert (tmp_path / "p.csv").read_text().startswith("person,frame,point,x,y,z\n")
    with pytest.raises(InputError, match="holds one person"):
        write_points3d(tmp_path / "p.trc", points, people=True)


def test_a_person_file_reads_person_major_whatever_the_row_order(tmp_path):
    # a CSV has rows only for reconstructed points: person 2's "b" first shows at frame 1,
    # person 1 never has "c"; every person still gets every keypoint, in one order
    path = tmp_path / "p.csv"
    path.write_text(
        "person,frame,point,x,y,z\n"
        "1,0,a,1,1,1\n1,0,b,2,2,2\n2,0,a,3,3,3\n2,0,c,4,4,4\n2,1,b,5,5,5\n1,1,a,6,6,6\n"
    )
    points = read_points3d_csv(path)
    assert points.points == ("1:a", "1:b", "1:c", "2:a", "2:b", "2:c")
    expected = np.full((2, 6, 3), np.nan)
    expected[0, 0], expected[0, 1], expected[0, 3], expected[0, 5] = 1, 2, 3, 4
    expected[1, 4], expected[1, 0] = 5, 6
    np.testing.assert_array_equal(points.xyz, expected)


def test_movement_individuals_seen_in_few_frames_line_up(tmp_path):
    # a movement file where individuals are seen only now and then (a track that starts
    # late, another seen once and without a score): every one comes back in its frames
    pytest.importorskip("xarray")
    from mvfactor.io.movement import write_movement

    xy = np.full((2, 6, 3, 1, 2), np.nan)
    identity = np.full((2, 6, 3), -1)
    for t in range(6):
        xy[:, t, 0, 0], identity[:, t, 0] = [t, 0], 0
    xy[0, 4:, 1, 0], identity[0, 4:, 1] = [40, 1], 7  # from frame 4 on, view 0 only
    xy[1, 2, 2, 0], identity[1, 2, 2] = [20, 2], 9  # frame 2 of view 1 only
    confidence = np.where(np.isnan(xy[..., 0]), np.nan, 0.5)
    confidence[1, 2, 2] = np.nan  # a detection without a score
    path = tmp_path / "sparse.nc"
    write_movement(path, Detections(xy, confidence, identity, views=("a", "b"), points=("k",)))
    d = read_detections(path)
    np.testing.assert_array_equal(d.frames, np.arange(6))
    got = {
        (v, t, int(d.xy[v, t, s, 0, 0]))
        for v, t, s in zip(*np.nonzero(d.present), strict=True)
        if d.xy[v, t, s, 0, 0] >= 20
    }
    assert got == {(0, 4, 40), (0, 5, 40), (1, 2, 20)}
    assert d.present.sum() == 12 + 3


def test_each_person_has_its_own_skeleton():
    from mvfactor.people import person_points
    from mvfactor.simulate import POINT_NAMES
    from mvfactor.skeletons import skeleton_for, skeleton_of_people

    _, one = skeleton_for(POINT_NAMES)
    labels = person_points((1, 2), POINT_NAMES)
    _, both = skeleton_of_people(labels, (1, 2))
    n = len(POINT_NAMES)
    # person 1's bones, then the same bones among person 2's points: none across people
    assert both == one + tuple((a + n, b + n) for a, b in one)
    assert skeleton_of_people(POINT_NAMES, None) == skeleton_for(POINT_NAMES)
