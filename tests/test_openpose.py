"""Tests of mvfactor.io.openpose (OpenPose JSON folders) and mvfactor.io.keypoints.

Hand-made JSON folders in tmp_path cover the layouts, file names, schema errors, keypoint-set
detection and the following of one subject among several people; the Pose2Sim demonstration
session in ../shared/data is the real-data check (skipped when the folder is absent).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from helpers import run
from mvfactor.errors import InputError, InputWarning
from mvfactor.io.keypoints import KEYPOINT_SETS, keypoint_set
from mvfactor.io.openpose import read_openpose

NAN = np.nan
K = 25  # keypoints per person in most hand-made files
HEIGHT = 800.0  # pixels: the subject's size in the hand-made images

# A fixed layout of up to 26 keypoints in a box of width 0.4 and height 1 (centred), scaled
# and moved by `body`. Seeded, so that every run writes the same files.
TEMPLATE = np.random.default_rng(42).uniform(-0.5, 0.5, size=(26, 2)) * [0.4, 1.0]
TEMPLATE[0] = [0.0, -0.5]  # top and bottom keypoints make the height exactly 1
TEMPLATE[1] = [0.0, 0.5]


def body(cx: float, cy: float, height: float = HEIGHT, n: int = K) -> np.ndarray:
    """(n, 2) keypoints of a person centred at (cx, cy), ``height`` pixels tall."""
    return np.array([cx, cy]) + height * TEMPLATE[:n]


def entry(
    xy: np.ndarray, confidence: float | Sequence[float] = 0.8, undetected: Sequence[int] = ()
) -> dict[str, Any]:
    """An OpenPose person; keypoints in ``undetected`` are written 0, 0, 0."""
    c = np.broadcast_to(np.asarray(confidence, dtype=float), (len(xy),))
    values = np.column_stack([xy, c])
    values[list(undetected)] = 0.0
    return {
        "person_id": [-1],
        "pose_keypoints_2d": values.ravel().tolist(),
        "face_keypoints_2d": [],
        "hand_left_keypoints_2d": [],
        "hand_right_keypoints_2d": [],
    }


def write_json(path: Path, document: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document), encoding="utf-8")
    return path


def write_camera(
    folder: Path,
    frames: Sequence[Sequence[dict[str, Any]] | None],
    name: str = "cam.{:04d}.json",
    first: int = 0,
) -> Path:
    """One file per frame, frame numbers from ``first``; None writes no file for a frame."""
    folder.mkdir(parents=True, exist_ok=True)
    for i, people in enumerate(frames):
        if people is not None:
            write_json(folder / name.format(first + i), {"version": 1.3, "people": list(people)})
    return folder


def read(*args: Any, **kwargs: Any):
    """read_openpose, turning every warning into an error unless the test expects one."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # who was followed among several people: checked in test_the_subject_followed_is_named
        warnings.filterwarnings("ignore", "(?s).*several people are detected", InputWarning)
        return read_openpose(*args, **kwargs)


# ---------------------------------------------------------------------------------------------
# Keypoint sets.

# The order given in ../shared/data/README.md.
README_BODY_25B = (
    "Nose",
    "LEye",
    "REye",
    "LEar",
    "REar",
    "LShoulder",
    "RShoulder",
    "LElbow",
    "RElbow",
    "LWrist",
    "RWrist",
    "LHip",
    "RHip",
    "LKnee",
    "RKnee",
    "LAnkle",
    "RAnkle",
    "Neck",
    "Head",
    "LBigToe",
    "LSmallToe",
    "LHeel",
    "RBigToe",
    "RSmallToe",
    "RHeel",
)


def test_keypoint_sets_have_the_models_order():
    assert KEYPOINT_SETS["BODY_25B"] == README_BODY_25B
    body_25 = KEYPOINT_SETS["BODY_25"]
    assert len(body_25) == 25
    assert body_25[:2] == ("Nose", "Neck") and body_25[8] == "MidHip"
    assert body_25[15:19] == ("REye", "LEye", "REar", "LEar")
    assert body_25[19:] == ("LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel")
    coco = KEYPOINT_SETS["COCO_17"]
    assert coco == README_BODY_25B[:17]
    halpe = KEYPOINT_SETS["HALPE_26"]
    assert halpe[:17] == coco
    assert halpe[17:] == (
        "Head",
        "Neck",
        "Hip",
        "LBigToe",
        "RBigToe",
        "LSmallToe",
        "RSmallToe",
        "LHeel",
        "RHeel",
    )
    for names in KEYPOINT_SETS.values():
        assert len(set(names)) == len(names)


@pytest.mark.parametrize(
    ("alias", "canonical"),
    [
        ("BODY_25B", "BODY_25B"),
        ("body25b", "BODY_25B"),
        ("Body-25B", "BODY_25B"),
        ("body_25", "BODY_25"),
        ("coco-17", "COCO_17"),
        ("COCO17", "COCO_17"),
        ("halpe26", "HALPE_26"),
        (" Halpe 26 ", "HALPE_26"),
    ],
)
def test_keypoint_set_accepts_aliases(alias, canonical):
    assert keypoint_set(alias) == KEYPOINT_SETS[canonical]


@pytest.mark.parametrize("name", ["COCO", "BODY_135", "", "auto"])
def test_keypoint_set_refuses_unknown_names_and_lists_the_choices(name):
    with pytest.raises(InputError, match="BODY_25, BODY_25B, COCO_17, HALPE_26"):
        keypoint_set(name)


# ---------------------------------------------------------------------------------------------
# Layouts, frame numbers and values.


def two_cameras(root: Path, n_frames: int = 4) -> None:
    for c, dx in ((1, 0.0), (2, 100.0)):
        write_camera(
            root / f"cam0{c}_json",
            [[entry(body(500 + dx + t, 900))] for t in range(n_frames)],
            name=f"cam0{c}.{{:04d}}.json",
        )


def test_reads_one_subfolder_per_camera(tmp_path):
    two_cameras(tmp_path / "pose")
    tracks = read(tmp_path / "pose", keypoints="BODY_25B")
    assert tracks.views == ("cam01", "cam02")
    assert tracks.points == KEYPOINT_SETS["BODY_25B"]
    assert tracks.frames.tolist() == [0, 1, 2, 3]
    assert tracks.xy.shape == (2, 4, K, 2)
    np.testing.assert_allclose(tracks.xy[1, 3], body(603, 900))
    assert tracks.confidence is not None
    np.testing.assert_allclose(tracks.confidence, 0.8)
    assert tracks.fps is None


def test_camera_subfolders_sort_by_number_and_other_folders_are_ignored(tmp_path):
    for name in ("cam10_json", "cam2_json", "cam1_json"):
        write_camera(tmp_path / name, [[entry(body(500, 900))]])
    (tmp_path / "cam1_img").mkdir()  # Pose2Sim's images, and a video beside the folders
    (tmp_path / "cam1_img" / "frame.png").write_bytes(b"\x89PNG")
    (tmp_path / "cam1_pose.mp4").write_bytes(b"")
    assert read(tmp_path, keypoints="BODY_25").views == ("cam1", "cam2", "cam10")


def test_subfolders_without_json_suffix_are_cameras_when_they_hold_json(tmp_path):
    write_camera(tmp_path / "left", [[entry(body(500, 900))]])
    write_camera(tmp_path / "right", [[entry(body(500, 900))]])
    (tmp_path / "notes").mkdir()
    assert read(tmp_path, keypoints="BODY_25").views == ("left", "right")


def test_reads_a_list_of_folders_in_the_order_given(tmp_path):
    two_cameras(tmp_path)
    tracks = read([tmp_path / "cam02_json", str(tmp_path / "cam01_json")], keypoints="BODY_25")
    assert tracks.views == ("cam02", "cam01")
    np.testing.assert_allclose(tracks.xy[0, 0], body(600, 900))


def test_reads_a_single_camera_folder(tmp_path):
    two_cameras(tmp_path)
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    assert tracks.views == ("cam01",)
    assert tracks.n_frames == 4


def test_other_and_hidden_files_are_ignored(tmp_path):
    folder = write_camera(tmp_path / "cam01_json", [[entry(body(500, 900))]] * 2)
    (folder / "cam.0007.txt").write_text("not json")
    (folder / "._cam.0000.json").write_bytes(b"\x00\x05\x16\x07")  # a macOS resource fork
    (folder / "CAM.0002.JSON").write_text(json.dumps({"people": [entry(body(510, 900))]}))
    tracks = read(folder, keypoints="BODY_25")
    assert tracks.frames.tolist() == [0, 1, 2]
    np.testing.assert_allclose(tracks.xy[0, 2], body(510, 900))


@pytest.mark.parametrize(
    ("pattern", "numbers"),
    [
        ("video_{:012d}_keypoints.json", [0, 1, 2]),  # OpenPose
        ("cam01.{:05d}.json", [0, 1, 2]),  # Pose2Sim's demonstration
        ("Static_cam_01.{:05d}.json", [10, 11, 12]),
        ("run3_{}_keypoints.json", [8, 9, 10]),  # not zero-padded: sorted as numbers
    ],
)
def test_frame_numbers_are_the_last_digits_of_the_file_name(tmp_path, pattern, numbers):
    folder = tmp_path / "cam01_json"
    for i, number in enumerate(numbers):
        write_json(folder / pattern.format(number), {"people": [entry(body(500 + i, 900))]})
    tracks = read(folder, keypoints="BODY_25")
    assert tracks.frames.tolist() == numbers
    np.testing.assert_allclose(tracks.xy[0, :, 0, 0], [500, 501, 502])


def test_a_missing_frame_file_is_a_missing_frame(tmp_path):
    write_camera(tmp_path / "cam01_json", [[entry(body(500, 900))]] * 3)
    write_camera(tmp_path / "cam02_json", [[entry(body(500, 900))], None, [entry(body(500, 900))]])
    tracks = read(tmp_path, keypoints="BODY_25")
    assert tracks.observed.sum(axis=2).tolist() == [[K, K, K], [K, 0, K]]


def test_frame_offsets_and_fps_are_passed_on(tmp_path):
    two_cameras(tmp_path, n_frames=4)
    with pytest.warns(InputWarning, match="cover different frames"):
        tracks = read_openpose(tmp_path, keypoints="BODY_25", frame_offsets={"cam02": 1}, fps=30)
    assert tracks.frames.tolist() == [1, 2, 3]
    assert tracks.fps == 30.0
    np.testing.assert_allclose(tracks.xy[1, 0], body(600, 900))  # cam02's own frame 0


def test_undetected_keypoints_are_nan(tmp_path):
    xy = body(500, 900)
    xy[5] = 0.0  # at the image corner but detected: kept
    confidence = np.full(K, 0.7)
    confidence[3] = 0.0  # zero confidence at a real position: kept, with confidence 0
    write_camera(tmp_path / "cam01_json", [[entry(xy, confidence, undetected=[2, 7, 24])]])
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    missing = np.flatnonzero(~tracks.observed[0, 0])
    assert missing.tolist() == [2, 7, 24]
    assert np.isnan(tracks.confidence[0, 0, missing]).all()
    np.testing.assert_array_equal(tracks.xy[0, 0, 5], [0.0, 0.0])
    assert tracks.confidence[0, 0, 3] == 0.0
    np.testing.assert_allclose(tracks.xy[0, 0, 3], xy[3])


@pytest.mark.parametrize("nobody", [[{}], [], [{}, {}]])
def test_a_frame_with_nobody_is_missing(tmp_path, nobody):
    write_camera(
        tmp_path / "cam01_json", [[entry(body(500, 900))], nobody, [entry(body(501, 900))]]
    )
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    assert tracks.observed[0].sum(axis=1).tolist() == [K, 0, K]
    assert np.isnan(tracks.confidence[0, 1]).all()


def test_integer_and_nan_values_are_read(tmp_path):
    values = np.column_stack([np.round(body(500, 900)), np.ones(K)]).astype(int).ravel().tolist()
    document = {"people": [{"pose_keypoints_2d": values}]}
    text = json.dumps(document).replace(f"[{values[0]}, ", "[NaN, ", 1)  # Python's JSON NaN
    folder = tmp_path / "cam01_json"
    folder.mkdir()
    (folder / "f_0.json").write_text(text)
    tracks = read(folder, keypoints="BODY_25")
    assert not tracks.observed[0, 0, 0] and tracks.observed[0, 0, 1:].all()
    np.testing.assert_array_equal(tracks.xy[0, 0, 1:], np.round(body(500, 900))[1:])


def test_confidences_above_1_are_set_to_1_with_a_warning(tmp_path):
    confidence = np.full(K, 0.9)
    confidence[4] = 1.40701  # as OpenPose sometimes writes
    write_camera(tmp_path / "cam01_json", [[entry(body(500, 900), confidence)]])
    with pytest.warns(InputWarning, match=r"1 keypoint confidence\(s\) above 1.*1\.40701"):
        tracks = read_openpose(tmp_path / "cam01_json", keypoints="BODY_25")
    assert tracks.confidence[0, 0, 4] == 1.0


# ---------------------------------------------------------------------------------------------
# Errors: each names the file (or folder) and what was expected.


def one_file(tmp_path: Path, text: str) -> Path:
    folder = tmp_path / "cam01_json"
    folder.mkdir()
    (folder / "x.000012.json").write_bytes(text.encode("utf-8"))
    return folder


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"people": [', r"x\.000012\.json, line 1, column 13: not valid JSON"),
        ('{"people": []}\n{', r"x\.000012\.json, line 2, column 1: not valid JSON"),
        ("", r"x\.000012\.json, line 1, column 1: not valid JSON"),
        (
            "[1, 2]",
            r"x\.000012\.json: expected a JSON object with a list `people`, got a list\.",
        ),
        ('{"version": 1.3}', r"x\.000012\.json: .*list `people`, got no `people`\."),
        ('{"people": {"a": 1}}', r"x\.000012\.json: .*got `people` as an object\."),
        ('{"people": [[1, 2, 3]]}', r"x\.000012\.json: person 0 of `people` is a list"),
        ('{"people": [{"person_id": [-1]}]}', r"person 0 of `people` has no `pose_keypoints_2d`"),
        ('{"people": [{"pose_keypoints_2d": "1, 2, 3"}]}', r"person 0 .* has a string"),
        ('{"people": [{"pose_keypoints_2d": [1, "2", 0.5]}]}', r"x\.000012\.json: .*not numbers"),
        ('{"people": [{"pose_keypoints_2d": [1, null, 0.5]}]}', r"x\.000012\.json: .*not numbers"),
        ('{"people": [{"pose_keypoints_2d": [1, [2], 0.5]}]}', r"x\.000012\.json: .*not numbers"),
        ('{"people": [{"pose_keypoints_2d": [true, false, true]}]}', r"not numbers"),
        (
            '{"people": [{"pose_keypoints_2d": [1, 2, 0.5, 4]}]}',
            r"x\.000012\.json, person 0: `pose_keypoints_2d` has 4 values; expected 3 per "
            r"keypoint",
        ),
        ('{"people": [{"pose_keypoints_2d": [1, Infinity, 0.5]}]}', r"infinite values"),
        ('{"people": [{"pose_keypoints_2d": [1, 2, -0.5]}]}', r"negative confidence \(-0\.5\)"),
    ],
)
def test_malformed_files_raise_input_errors_naming_the_file(tmp_path, text, message):
    folder = one_file(tmp_path, text)
    with pytest.raises(InputError, match=message):
        read_openpose(folder, keypoints=["a"])


def test_not_utf8_text_is_refused(tmp_path):
    folder = tmp_path / "cam01_json"
    folder.mkdir()
    (folder / "x.000012.json").write_bytes(b'{"people": ["\xff"]}')
    with pytest.raises(InputError, match=r"x\.000012\.json: is not UTF-8 text"):
        read_openpose(folder)


def test_keypoint_count_must_match_the_set_asked_for(tmp_path):
    write_camera(tmp_path / "cam01_json", [[entry(body(500, 900, n=17))]])
    with pytest.raises(
        InputError,
        match=r"cam\.0000\.json, person 0: `pose_keypoints_2d` has 17 keypoints \(51 values\); "
        r"expected 25 keypoints \(75 values\) of BODY_25B\.",
    ):
        read_openpose(tmp_path / "cam01_json", keypoints="body25b")


def test_keypoint_count_must_be_the_same_in_every_file(tmp_path):
    write_camera(tmp_path / "cam01_json", [[entry(body(500, 900))]] * 2)
    write_camera(tmp_path / "cam02_json", [[entry(body(500, 900))], [entry(body(500, 900, n=26))]])
    with pytest.raises(
        InputError,
        match=r"cam02_json/cam\.0001\.json, person 0: .* has 26 keypoints \(78 values\); "
        r"expected 25 keypoints \(75 values\) as in .*cam01_json/cam\.0000\.json\.",
    ):
        read_openpose(tmp_path)


def test_keypoint_count_of_no_known_set_is_refused(tmp_path):
    write_camera(tmp_path / "cam01_json", [[entry(body(500, 900, n=18))]])
    with pytest.raises(InputError, match=r"cam\.0000\.json: 18 keypoints per person.*COCO_17 17"):
        read_openpose(tmp_path / "cam01_json")


def test_no_person_anywhere_needs_the_keypoint_set(tmp_path):
    write_camera(tmp_path / "cam01_json", [[{}], []])
    with pytest.raises(InputError, match=r"cam01_json: no person is detected in any file"):
        read_openpose(tmp_path / "cam01_json")
    tracks = read(tmp_path / "cam01_json", keypoints="COCO_17")
    assert tracks.xy.shape == (1, 2, 17, 2) and not tracks.observed.any()


def test_duplicate_frame_numbers_are_refused(tmp_path):
    folder = write_camera(tmp_path / "cam01_json", [[entry(body(500, 900))]] * 2)
    write_json(folder / "other_0001_keypoints.json", {"people": []})
    with pytest.raises(
        InputError, match=r"cam\.0001\.json and other_0001_keypoints\.json: both are frame 1"
    ):
        read_openpose(folder, keypoints="BODY_25")


def test_a_file_name_without_a_frame_number_is_refused(tmp_path):
    folder = write_camera(tmp_path / "cam01_json", [[entry(body(500, 900))]])
    write_json(folder / "keypoints.json", {"people": []})
    with pytest.raises(InputError, match=r"keypoints\.json: no frame number in the file name"):
        read_openpose(folder, keypoints="BODY_25")


def test_folders_without_json_files_are_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match=r"empty: holds no \.json file and no sub-folder"):
        read_openpose(tmp_path / "empty")
    (tmp_path / "pose" / "cam01_json").mkdir(parents=True)
    write_camera(tmp_path / "pose" / "cam02_json", [[entry(body(500, 900))]])
    with pytest.raises(InputError, match=r"cam01_json: holds no \.json file; expected one"):
        read_openpose(tmp_path / "pose")
    with pytest.raises(InputError, match=r"pose: holds no \.json file.*pass the folder itself"):
        read_openpose([tmp_path / "pose"])
    # a Pose2Sim trial folder given instead of its pose/ or pose-associated/
    trial = tmp_path / "trial"
    for name in ("pose", "pose-associated"):
        write_camera(trial / name / "cam01_json", [[entry(body(500, 900))]])
    with pytest.raises(InputError, match=r"trial: holds no \.json.*It holds pose/ and pose-asso"):
        read_openpose(trial)
    with pytest.raises(InputError, match=r"trial: holds no \.json file; .*It holds pose/ and "):
        read_openpose([trial])


def test_missing_paths_files_and_empty_lists_are_refused(tmp_path):
    with pytest.raises(InputError, match=r"nowhere: no such folder"):
        read_openpose(tmp_path / "nowhere")
    file = write_json(tmp_path / "f.0001.json", {"people": []})
    with pytest.raises(InputError, match=r"f\.0001\.json: is a file; expected a folder"):
        read_openpose(file)
    with pytest.raises(InputError, match=r"at least one folder"):
        read_openpose([])


@pytest.mark.parametrize("keypoints", [[], ["a", ""], ["a", "a"], [1, 2]])
def test_bad_keypoint_names_are_refused(tmp_path, keypoints):
    write_camera(tmp_path / "cam01_json", [[entry(body(500, 900))]])
    with pytest.raises(InputError, match="keypoints"):
        read_openpose(tmp_path / "cam01_json", keypoints=keypoints)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"person": -1}, "`person`"),
        ({"person": 1.0}, "`person`"),
        ({"person": True}, "`person`"),
        ({"max_displacement": 0}, "`max_displacement`"),
        ({"max_displacement": math.inf}, "`max_displacement`"),
        ({"max_displacement": "big"}, "`max_displacement`"),
        ({"keypoints": "BODY_135"}, "Unknown keypoint set 'BODY_135'"),
    ],
)
def test_bad_arguments_are_refused(tmp_path, kwargs, message):
    write_camera(tmp_path / "cam01_json", [[entry(body(500, 900))]])
    with pytest.raises(InputError, match=message):
        read_openpose(tmp_path / "cam01_json", **kwargs)


# ---------------------------------------------------------------------------------------------
# Telling the keypoint set, and Pose2Sim's Config.toml.


def write_config(folder: Path, text: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "Config.toml").write_text(text, encoding="utf-8")


def session(tmp_path: Path) -> Path:
    """A Pose2Sim-like session/participant/trial/pose-associated/camNN_json tree."""
    pose = tmp_path / "session" / "participant" / "trial" / "pose-associated"
    two_cameras(pose, n_frames=2)
    return pose


def test_25_keypoints_without_a_configuration_are_body_25_with_a_warning(tmp_path):
    pose = session(tmp_path)
    with pytest.warns(InputWarning, match=r"taken to be OpenPose's BODY_25; pass keypoints="):
        tracks = read_openpose(pose)
    assert tracks.points == KEYPOINT_SETS["BODY_25"]


def test_pose2sim_configuration_says_body_25b(tmp_path):
    pose = session(tmp_path)
    write_config(
        tmp_path / "session",
        "[project]\nframe_rate = 60 # fps\n\n[pose]\npose_model = 'BODY_25B' #With openpose\n",
    )
    # As in the demonstration, the trial's file has the keys commented out.
    write_config(tmp_path / "session" / "participant" / "trial", "# [pose]\n# pose_model = 'X'\n")
    tracks = read(pose)
    assert tracks.points == KEYPOINT_SETS["BODY_25B"]
    assert tracks.fps == 60.0
    assert read(pose, fps=50).fps == 50.0


def test_the_nearest_configuration_wins(tmp_path):
    pose = session(tmp_path)
    write_config(tmp_path / "session", "[pose]\npose_model = 'BODY_25B'\n")
    write_config(tmp_path / "session" / "participant", "[pose]\npose_model = 'BODY_25'\n")
    assert read(pose).points == KEYPOINT_SETS["BODY_25"]


def test_a_configuration_more_than_4_levels_up_is_not_read(tmp_path):
    pose = session(tmp_path)  # camNN_json is 4 levels below session/, 5 below tmp_path
    write_config(tmp_path, "[pose]\npose_model = 'BODY_25B'\n")
    with pytest.warns(InputWarning, match="BODY_25"):
        assert read_openpose(pose).points == KEYPOINT_SETS["BODY_25"]


def test_another_model_in_the_configuration_is_mentioned_in_the_warning(tmp_path):
    pose = session(tmp_path)
    write_config(tmp_path / "session", "[pose]\npose_model = 'HALPE_26'\n")
    with pytest.warns(InputWarning, match=r"says pose_model = 'HALPE_26'"):
        read_openpose(pose)


def test_a_broken_configuration_is_ignored_with_a_warning(tmp_path):
    pose = session(tmp_path)
    write_config(tmp_path / "session", "[pose\npose_model = 'BODY_25B'\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tracks = read_openpose(pose, keypoints="BODY_25B")
    assert tracks.points == KEYPOINT_SETS["BODY_25B"]
    messages = [str(w.message) for w in caught if issubclass(w.category, InputWarning)]
    assert len(messages) == 1 and "Config.toml: cannot be read as TOML" in messages[0]


@pytest.mark.parametrize(("n", "name"), [(17, "COCO_17"), (26, "HALPE_26")])
def test_17_and_26_keypoints_are_coco_and_halpe(tmp_path, n, name):
    write_camera(tmp_path / "cam01_json", [[entry(body(500, 900, n=n))]])
    assert read(tmp_path / "cam01_json").points == KEYPOINT_SETS[name]


def test_explicit_keypoints_override_detection(tmp_path):
    write_camera(tmp_path / "cam01_json", [[entry(body(500, 900))]])
    assert read(tmp_path / "cam01_json", keypoints="BODY_25B").points == README_BODY_25B
    names = tuple(f"k{i}" for i in range(K))
    assert read(tmp_path / "cam01_json", keypoints=names).points == names


# ---------------------------------------------------------------------------------------------
# Following one subject among several people.


def subject_at(t: int) -> np.ndarray:
    """The subject sways slowly around x = 500."""
    return body(500 + 20 * math.sin(t / 5), 1000)


def test_a_bystander_moving_next_to_the_subject_is_never_taken(tmp_path):
    frames = []
    for t in range(60):
        # The bystander walks in from the right and stops 0.35 heights beside the subject,
        # listed first in every other frame, and more confident (but smaller: it scores
        # less, see the next test) than the subject.
        bystander = entry(body(max(500 + 0.35 * HEIGHT, 1000 - 15 * t), 1000, 500), 0.9)
        subject = entry(subject_at(t), 0.6)
        frames.append([bystander, subject] if t % 2 else [subject, bystander])
    write_camera(tmp_path / "cam01_json", frames)
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    expected = np.stack([subject_at(t) for t in range(60)])
    np.testing.assert_allclose(tracks.xy[0], expected)


def test_the_subject_is_the_person_seen_longest_largest_and_most_clearly(tmp_path):
    # In the first frames a more confident and larger person stands in front, then leaves;
    # the subject is there throughout. A small background person is there throughout too.
    frames = []
    for t in range(40):
        people = [entry(body(150, 500, 300), 0.9), entry(subject_at(t), 0.6)]
        if t < 4:
            people.insert(0, entry(body(1000, 1000, 1000), 0.95))
        frames.append(people)
    write_camera(tmp_path / "cam01_json", frames)
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    np.testing.assert_allclose(tracks.xy[0], np.stack([subject_at(t) for t in range(40)]))


def test_an_absent_subject_is_missing_not_replaced_by_the_bystander(tmp_path):
    frames = []
    for t in range(100):
        people = [entry(body(500 + 0.4 * HEIGHT, 1000, 600), 0.4)]  # a bystander, standing
        absent = 10 <= t < 60  # 50 frames: longer than a track bridges, re-acquired after
        if not absent:
            people.append(entry(subject_at(t), 0.8))
        frames.append(people)
    write_camera(tmp_path / "cam01_json", frames)
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    seen = tracks.observed[0].any(axis=1)
    assert seen.tolist() == [not 10 <= t < 60 for t in range(100)]
    present = np.flatnonzero(seen)
    np.testing.assert_allclose(tracks.xy[0, present], np.stack([subject_at(t) for t in present]))


def test_a_bystander_appearing_while_the_subject_is_away_is_not_taken(tmp_path):
    # The bystander is only there while the subject is not, 0.4 heights from where the
    # subject was last seen: as far as the bystander of the demonstration's cam02 (0.35).
    frames = []
    for t in range(60):
        if 20 <= t < 40:
            frames.append([entry(body(subject_at(19)[0, 0] + 0.4 * HEIGHT, 1000), 0.9)])
        else:
            frames.append([entry(subject_at(t))])
    write_camera(tmp_path / "cam01_json", frames)
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    assert tracks.observed[0].any(axis=1).tolist() == [not 20 <= t < 40 for t in range(60)]
    seen = np.flatnonzero(tracks.observed[0].any(axis=1))
    np.testing.assert_allclose(tracks.xy[0, seen], np.stack([subject_at(t) for t in seen]))
    # A looser limit would take it: the default matters.
    loose = read(tmp_path / "cam01_json", keypoints="BODY_25", max_displacement=0.5)
    assert loose.observed[0].any(axis=1).all()


def test_a_subject_coming_back_far_away_is_not_reacquired(tmp_path):
    frames = [[entry(subject_at(t))] for t in range(30)] + [[entry(body(1500, 1000))]] * 20
    write_camera(tmp_path / "cam01_json", frames)
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    assert tracks.observed[0].any(axis=1).tolist() == [True] * 30 + [False] * 20


def test_undetected_and_partly_detected_frames_keep_the_track(tmp_path):
    frames = []
    for t in range(30):
        undetected = range(K - 3) if t == 10 else [3, 4] if t % 3 else []  # frame 10: 3 left
        frames.append([entry(subject_at(t), undetected=undetected)])
    write_camera(tmp_path / "cam01_json", frames)
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    assert tracks.observed[0].sum(axis=1).tolist() == [
        3 if t == 10 else K - 2 if t % 3 else K for t in range(30)
    ]


def test_a_person_split_in_two_by_the_detector_is_merged(tmp_path):
    upper, lower = list(range(0, 12)), list(range(11, K))  # they share keypoint 11
    confidence = np.full(K, 0.7)
    frames = [[entry(subject_at(t))] for t in range(10)]
    top = entry(subject_at(10), confidence, undetected=lower[1:])
    legs_xy = subject_at(10).copy()
    legs_xy[11] += 300.0  # a wrong, less confident, keypoint 11 in the legs' part
    legs_confidence = confidence.copy()
    legs_confidence[11] = 0.1
    legs = entry(legs_xy, legs_confidence, undetected=upper[:-1])
    frames.append([legs, entry(body(150, 500, 300)), top])
    frames += [[entry(subject_at(t))] for t in range(11, 20)]
    write_camera(tmp_path / "cam01_json", frames)
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    np.testing.assert_allclose(tracks.xy[0, 10], subject_at(10))
    np.testing.assert_allclose(tracks.confidence[0, 10], 0.7)


def test_two_people_overlapping_are_not_merged(tmp_path):
    frames = [[entry(subject_at(t))] for t in range(10)]
    frames.append([entry(subject_at(10), 0.9), entry(subject_at(10) + [30.0, 0.0], 0.95)])
    write_camera(tmp_path / "cam01_json", frames)
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25")
    np.testing.assert_allclose(tracks.xy[0, 10], subject_at(10))  # one person, not a mix


def test_person_index_chooses_the_subject_in_the_first_frame(tmp_path):
    frames = []
    for t in range(20):
        people = [entry(subject_at(t)), entry(body(150 + t, 500, 300))]
        frames.append(people if t % 2 else people[::-1])
    write_camera(tmp_path / "cam01_json", frames)
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25", person=0)  # the small one
    np.testing.assert_allclose(
        tracks.xy[0], np.stack([body(150 + t, 500, 300) for t in range(20)])
    )
    tracks = read(tmp_path / "cam01_json", keypoints="BODY_25", person=1)
    np.testing.assert_allclose(tracks.xy[0], np.stack([subject_at(t) for t in range(20)]))
    with pytest.raises(InputError, match=r"cam\.0000\.json: has 2 people; expected at least 3"):
        read_openpose(tmp_path / "cam01_json", keypoints="BODY_25", person=2)


def test_the_subject_followed_is_named(tmp_path):
    frames = []
    for t in range(20):
        people = [entry(body(150 + t, 500, 300)), entry(subject_at(t))]  # subject second
        frames.append([] if t == 7 else people)  # nobody detected in frame 7
    write_camera(tmp_path / "pose" / "cam01_json", frames)
    write_camera(tmp_path / "pose" / "cam02_json", [[entry(subject_at(t))] for t in range(20)])
    with pytest.warns(InputWarning, match="several people") as caught:
        read_openpose(tmp_path / "pose", keypoints="BODY_25")
    (note,) = [str(w.message) for w in caught if "several people" in str(w.message)]
    assert "cam01: person 1 of 2 in its first file, found in 19 of 20 frames" in note
    assert "cam02" not in note  # one person there: nothing to choose
    # issue 22: a Python caller is told in Python's terms, the command line in its own
    assert "Give person=N to follow" in note and "--person" not in note
    process = run(tmp_path, "convert", "pose", "tracks.csv", "--format", "openpose")
    assert process.returncode == 0, process.stderr
    assert "Give --person N to follow" in process.stderr and "person=N" not in process.stderr
    with pytest.warns(InputWarning, match=r"\(asked for\): cam01: person 0 of 2"):
        read_openpose(tmp_path / "pose", keypoints="BODY_25", person=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # one person everywhere: no word
        read_openpose(tmp_path / "pose" / "cam02_json", keypoints="BODY_25")


def test_person_index_must_be_a_detected_person(tmp_path):
    write_camera(tmp_path / "cam01_json", [[{}, entry(subject_at(0))]])
    with pytest.raises(InputError, match=r"cam\.0000\.json: person 0 has fewer than 3 detected"):
        read_openpose(tmp_path / "cam01_json", keypoints="BODY_25", person=0)


def test_every_camera_follows_its_own_subject(tmp_path):
    for c, (x, bystander_first) in enumerate(((400, True), (700, False)), start=1):
        frames = []
        for t in range(15):
            people = [entry(body(x + t, 1000)), entry(body(100, 400, 350), 0.95)]
            frames.append(people[::-1] if bystander_first else people)
        write_camera(tmp_path / f"cam0{c}_json", frames)
    tracks = read(tmp_path, keypoints="BODY_25")
    for v, x in enumerate((400, 700)):
        np.testing.assert_allclose(tracks.xy[v], np.stack([body(x + t, 1000) for t in range(15)]))


# ---------------------------------------------------------------------------------------------
# The Pose2Sim demonstration session (real OpenPose BODY_25B output, 4 cameras).

TRIAL = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
STATIC = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T00_StaticTrial"
WIDTH, IMAGE_HEIGHT = 1088, 1920  # portrait images


def raw_people(folder: Path) -> list[list[np.ndarray]]:
    """Each file's people as (25, 3) arrays, read with nothing but the json module."""
    frames = []
    for file in sorted(folder.glob("*.json")):
        people = json.loads(file.read_text())["people"]
        frames.append(
            [
                np.reshape(p["pose_keypoints_2d"], (-1, 3))
                for p in people
                if p.get("pose_keypoints_2d")
            ]
        )
    return frames


def test_real_associated_trial(shared_data):
    pose = shared_data / TRIAL / "pose-associated"
    tracks = read(pose)  # no warning: the session's Config.toml says BODY_25B
    assert tracks.views == ("cam01", "cam02", "cam03", "cam04")
    assert tracks.points == README_BODY_25B
    assert tracks.frames.tolist() == list(range(100))
    assert tracks.fps == 60.0
    assert not tracks.observed[2, 52].any()  # cam03 frame 52: {"people": [{}]}
    assert tracks.observed[:, 52].any(axis=1).tolist() == [True, True, False, True]
    undetected, low = [], []
    for v, view in enumerate(tracks.views):
        frames = raw_people(pose / f"{view}_json")
        assert len(frames) == 100
        n_undetected = n_low = 0
        for f, people in enumerate(frames):
            assert len(people) <= 1
            if not people:
                n_undetected += 25
                n_low += 25
                assert not tracks.observed[v, f].any()
                continue
            values = people[0]
            detected = ~(values == 0).all(axis=1)
            n_undetected += int((~detected).sum())
            n_low += int((values[:, 2] < 0.3).sum())
            assert tracks.observed[v, f].tolist() == detected.tolist()
            np.testing.assert_array_equal(tracks.xy[v, f][detected], values[detected, :2])
            np.testing.assert_array_equal(tracks.confidence[v, f][detected], values[detected, 2])
        undetected.append(n_undetected)
        low.append(n_low)
    assert (~tracks.observed).sum(axis=(1, 2)).tolist() == undetected
    # The README's per-camera counts of undetected keypoints (0, 0, 0), of 2500.
    assert undetected == [90, 6, 147, 190]
    kept = tracks.with_min_confidence(0.3)
    assert (~kept.observed).sum(axis=(1, 2)).tolist() == low


def agreement(picked, associated) -> tuple[list[float], list[float]]:
    """Per camera: the fraction of the frames with an associated person in which the picked
    person is identical to it, and in which it agrees on the associated keypoints."""
    identical, agrees = [], []
    for v in range(associated.n_views):
        frames = np.flatnonzero(associated.observed[v].any(axis=1))
        same = sub = 0
        for f in frames:
            seen = associated.observed[v, f]
            same += np.array_equal(picked.xy[v, f], associated.xy[v, f], equal_nan=True)
            sub += np.array_equal(picked.xy[v, f][seen], associated.xy[v, f][seen])
        identical.append(same / frames.size)
        agrees.append(sub / frames.size)
    return identical, agrees


@pytest.mark.parametrize("trial", [TRIAL, STATIC])
def test_real_raw_detections_follow_the_associated_person(shared_data, trial):
    associated = read(shared_data / trial / "pose-associated")
    picked = read(shared_data / trial / "pose")
    assert picked.views == associated.views and picked.n_frames == associated.n_frames
    identical, agrees = agreement(picked, associated)
    # Measured: every frame agrees on the associated keypoints; in one frame of cam01 the
    # detector split the subject in two and the reader keeps both parts (Pose2Sim one).
    assert min(identical) >= 0.98, identical
    assert min(agrees) >= 0.98, agrees


def test_real_raw_detections_in_another_order(shared_data, tmp_path):
    """The subject is found wherever it is listed: the people of every file reversed."""
    raw = shared_data / TRIAL / "pose"
    for camera in sorted(raw.iterdir()):
        for file in sorted(camera.glob("*.json")):
            document = json.loads(file.read_text())
            document["people"].reverse()
            write_json(tmp_path / camera.name / file.name, document)
    associated = read(shared_data / TRIAL / "pose-associated")
    picked = read(tmp_path, keypoints="BODY_25B")
    identical, agrees = agreement(picked, associated)
    assert min(identical) >= 0.98 and min(agrees) >= 0.98, (identical, agrees)


def test_real_static_trial(shared_data):
    tracks = read(shared_data / STATIC / "pose-associated")
    assert tracks.views == ("cam01", "cam02", "cam03", "cam04")
    assert tracks.frames.tolist() == list(range(12))  # Static_cam_01.00000.json ...
    assert tracks.points == README_BODY_25B
    assert tracks.observed.any(axis=2).all()


@pytest.mark.parametrize("trial", [TRIAL, STATIC])
@pytest.mark.parametrize("kind", ["pose", "pose-associated"])
def test_real_keypoints_lie_inside_the_image(shared_data, trial, kind):
    tracks = read(shared_data / trial / kind)
    observed = tracks.observed
    assert observed.sum() > 0.75 * observed.size  # measured: 84 % (static) to 96 % detected
    x, y = tracks.xy[..., 0], tracks.xy[..., 1]
    outside = observed & ~((x >= 0) & (x <= WIDTH) & (y >= 0) & (y <= IMAGE_HEIGHT))
    if trial == STATIC:
        # The one exception in the data: in the static trial (the same pose in all 12
        # frames, confidence 1), cam01's right wrist is 8 px right of the image.
        wrist = tracks.points.index("RWrist")
        assert np.argwhere(outside).tolist() == [[0, f, wrist] for f in range(12)]
        np.testing.assert_allclose(x[0, :, wrist], 1095.9258869156356)
    else:
        assert not outside.any()
    confidence = tracks.confidence[observed]
    assert ((confidence > 0) & (confidence <= 1)).all()
