"""Tests of mvfactor.io: the tracks CSV and NPZ formats, 3-D CSV, atomic writing, dispatch."""

from __future__ import annotations

import json
import os
import pathlib
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mvfactor.errors import InputError
from mvfactor.io import (
    TRACK_FORMATS,
    atomic_write,
    read_csv,
    read_npz,
    read_points3d_csv,
    read_tracks,
    save_npz_atomic,
    to_jsonable,
    write_csv,
    write_json_atomic,
    write_npz,
    write_points3d_csv,
    write_text_atomic,
    write_tracks,
)
from mvfactor.tracks import Tracks

NAN = np.nan


def put(folder: Path, name: str, text: str) -> Path:
    """Write ``text`` byte for byte (no newline translation) and return the path."""
    path = folder / name
    path.write_bytes(text.encode("utf-8"))
    return path


def random_tracks(seed: int = 42) -> Tracks:
    rng = np.random.default_rng(seed)
    n_views, n_frames, n_points = 3, 7, 5
    xy = rng.uniform(-50.0, 2000.0, size=(n_views, n_frames, n_points, 2))
    xy[0, 0, 0] = [1e-300, 5e-324]  # values whose shortest text is long or odd
    xy[0, 0, 1] = [1e308, -0.0]
    xy[rng.random((n_views, n_frames, n_points)) < 0.35] = NAN
    xy[0, 0, 2] = NAN  # the first frame of the first view is incomplete
    xy[:, 4] = NAN  # a frame no view sees
    confidence = rng.uniform(0.0, 1.0, size=(n_views, n_frames, n_points))
    confidence[np.isnan(xy[..., 0])] = NAN
    confidence[1, 1, :] = NAN  # observed detections without a score
    confidence[2, 2, 0] = 1.0
    confidence[2, 3, 0] = 0.0
    return Tracks(
        xy=xy,
        confidence=confidence,
        views=("cam 1", 'cam "2"', "cam,3"),
        points=("left, knee", "ankle", "épaule", "007", "a\nb"),
        frames=np.array([-3, 0, 2, 10, 11, 12, 10**12]),
        fps=59.94,
    )


def assert_same_tracks(a: Tracks, b: Tracks, *, fps: bool = True) -> None:
    assert a.xy.shape == b.xy.shape
    assert np.array_equal(a.xy, b.xy, equal_nan=True)
    if a.confidence is None or b.confidence is None:
        assert a.confidence is None and b.confidence is None
    else:
        assert np.array_equal(a.confidence, b.confidence, equal_nan=True)
    assert a.views == b.views
    assert a.points == b.points
    assert np.array_equal(a.frames, b.frames)
    assert a.frames.dtype == np.int64 and b.frames.dtype == np.int64
    if fps:
        assert a.fps == b.fps


# ---------------------------------------------------------------------------------------------
# read_csv: layout


def test_read_csv_columns_in_any_order_with_extra_columns(tmp_path: Path) -> None:
    path = put(
        tmp_path,
        "tracks.csv",
        " Y ,Point,comment,X,frame,VIEW,Confidence\n"
        "20.5,knee,ok,10.25,0,cam1,0.5\n"
        "40,ankle,,30,0,cam1,1\n"
        "60,knee,x,50,1,cam2,0\n",
    )
    tracks = read_csv(path)
    assert tracks.views == ("cam1", "cam2")
    assert tracks.points == ("knee", "ankle")
    assert tracks.frames.tolist() == [0, 1]
    assert tracks.xy.shape == (2, 2, 2, 2)
    assert tracks.xy[0, 0, 0].tolist() == [10.25, 20.5]
    assert tracks.xy[0, 0, 1].tolist() == [30.0, 40.0]
    assert tracks.xy[1, 1, 0].tolist() == [50.0, 60.0]
    assert tracks.confidence is not None
    assert tracks.confidence[0, 0].tolist() == [0.5, 1.0]
    assert tracks.confidence[1, 1, 0] == 0.0
    assert tracks.fps is None


def test_read_csv_missing_rows_and_empty_xy_are_nan(tmp_path: Path) -> None:
    path = put(
        tmp_path,
        "tracks.csv",
        "view,frame,point,x,y,confidence\n"
        "cam1,0,knee,1,2,0.9\n"
        "cam1,0,ankle,,,\n"  # both empty
        "cam1,1,knee,3,,0.8\n"  # y empty: not seen, its confidence dropped
        "cam1,1,ankle,nan,NaN,\n"  # the text nan is missing too
        "cam2,1,ankle,5,6,\n",  # seen, without a score
    )
    tracks = read_csv(path)
    assert tracks.xy.shape == (2, 2, 2, 2)
    expected_seen = np.array([[[True, False], [False, False]], [[False, False], [False, True]]])
    assert np.array_equal(tracks.observed, expected_seen)
    assert np.isnan(tracks.xy[~expected_seen]).all()
    assert tracks.xy[1, 1, 1].tolist() == [5.0, 6.0]
    assert tracks.confidence is not None
    assert tracks.confidence[0, 0, 0] == 0.9
    assert np.isnan(tracks.confidence[0, 1, 0])  # 0.8 belonged to an unseen point
    assert np.isnan(tracks.confidence[1, 1, 1])  # empty score of a seen point


@pytest.mark.parametrize(
    ("header", "refused"),
    [
        ("view,frame,point,x,y,confidance", "confidance"),  # misspelled: would be dropped
        ("view,frame,point,x,y,Confidenc", "confidenc"),
        ("view,frame,point,x,y,likelihood", None),  # another name: ignored
        ("view,frame,point,x,y,conf", None),
        ("view,frame,frames,point,x,y", None),  # close to `frame`, which is there
    ],
)
def test_read_csv_refuses_a_near_miss_of_an_absent_column(tmp_path, header, refused):
    path = put(tmp_path, "t.csv", f"{header}\n" + "cam1,0,a,1,2,0.5\n".replace("0.5", "0"))
    if refused is None:
        assert read_csv(path).confidence is None
        return
    with pytest.raises(InputError, match=f"unknown column `{refused}`.*did you mean `confidence`"):
        read_csv(path)


def test_read_csv_without_confidence_column_or_values_has_no_confidence(tmp_path: Path) -> None:
    plain = put(tmp_path, "plain.csv", "view,frame,point,x,y\nc,0,p,1,2\n")
    empty = put(tmp_path, "empty.csv", "view,frame,point,x,y,confidence\nc,0,p,1,2,\n")
    assert read_csv(plain).confidence is None
    assert read_csv(empty).confidence is None


def test_read_csv_labels_in_order_of_first_appearance_and_frames_sorted(tmp_path: Path) -> None:
    path = put(
        tmp_path,
        "tracks.csv",
        "view,frame,point,x,y\n"
        "zcam,5,wrist,1,1\n"
        "acam,2,knee,2,2\n"
        "zcam,2, 007 ,3,3\n"
        "acam,5,wrist,4,4\n",
    )
    tracks = read_csv(path)
    assert tracks.views == ("zcam", "acam")
    assert tracks.points == ("wrist", "knee", "007")  # kept as text, stripped
    assert tracks.frames.tolist() == [2, 5]
    assert tracks.xy[0, 1, 0, 0] == 1.0  # zcam, frame 5, wrist
    assert tracks.xy[1, 0, 1, 0] == 2.0  # acam, frame 2, knee
    assert tracks.xy[0, 0, 2, 0] == 3.0  # zcam, frame 2, 007
    assert tracks.xy[1, 1, 0, 0] == 4.0  # acam, frame 5, wrist


def test_read_csv_accepts_bom_crlf_blank_lines_integral_frames(tmp_path: Path) -> None:
    path = tmp_path / "tracks.csv"
    path.write_bytes(
        b"\xef\xbb\xbfview,frame,point,x,y\r\n"
        b"\r\n"
        b"cam,3.0,p,1.5,2.5\r\n"
        b"cam,1e1,p,3.5,4.5,\r\n"  # a trailing empty field is tolerated
        b"\r\n"
    )
    tracks = read_csv(path)
    assert tracks.views == ("cam",)
    assert tracks.frames.tolist() == [3, 10]
    assert tracks.xy[0, :, 0].tolist() == [[1.5, 2.5], [3.5, 4.5]]


def test_read_csv_identical_duplicates_are_accepted(tmp_path: Path) -> None:
    path = put(
        tmp_path,
        "tracks.csv",
        "view,frame,point,x,y\ncam1,3,knee,1,2\ncam1,3,knee,1.0,2.00\ncam1,4,knee,,\n"
        "cam1,4,knee,nan,\n",
    )
    tracks = read_csv(path)
    assert tracks.xy.shape == (1, 2, 1, 2)
    assert tracks.xy[0, 0, 0].tolist() == [1.0, 2.0]
    assert np.isnan(tracks.xy[0, 1, 0]).all()


def test_read_csv_conflicting_duplicate_names_both_lines(tmp_path: Path) -> None:
    path = put(
        tmp_path,
        "tracks.csv",
        "view,frame,point,x,y\n"
        "cam1,3,knee,1,2\n"
        "cam1,3,ankle,5,6\n"
        "cam1,3,knee,1.0,2.0\n"
        "cam1,3,knee,1,2.5\n",
    )
    with pytest.raises(InputError) as info:
        read_csv(path)
    message = str(info.value)
    assert f"{path}, line 5: conflicting duplicate of line 2" in message
    assert "view 'cam1', frame 3, point 'knee'" in message


# ---------------------------------------------------------------------------------------------
# read_csv: errors name the file, the line and what was expected

HEADER = "view,frame,point,x,y,confidence\n"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (HEADER + "c,0,p,1,2,0.5\nc,1,p,abc,2,0.5\n", ["line 3", "number", "`x`", "'abc'"]),
        (HEADER + "c,0,p,1,inf,0.5\n", ["line 2", "finite", "`y`", "'inf'"]),
        (HEADER + "c,0,p,-Infinity,1,0.5\n", ["line 2", "finite", "`x`"]),
        (HEADER + "c,3.5,p,1,2,0.5\n", ["line 2", "integer", "`frame`", "'3.5'"]),
        (HEADER + "c,three,p,1,2,0.5\n", ["line 2", "integer", "`frame`", "'three'"]),
        (HEADER + "c,,p,1,2,0.5\n", ["line 2", "`frame`", "empty"]),
        (HEADER + "c,nan,p,1,2,0.5\n", ["line 2", "`frame`", "'nan'"]),
        (HEADER + "c,0,p,1,2,1.5\n", ["line 2", "[0, 1]", "`confidence`", "'1.5'"]),
        (HEADER + "c,0,p,1,2,-0.1\n", ["line 2", "[0, 1]", "'-0.1'"]),
        (HEADER + "c,0,p,1,2,high\n", ["line 2", "number", "`confidence`"]),
        (HEADER + "c,0,p,1,2,0.5\nc,1,p,1,2\n", ["line 3", "6 comma-separated fields", "got 5"]),
        (HEADER + "c,0,p,1,2,0.5,7\n", ["line 2", "6 comma-separated fields", "got 7"]),
        (HEADER + "\n\nc,0,,1,2,0.5\n", ["line 4", "label", "`point`", "empty"]),
        (HEADER + " ,0,p,1,2,0.5\n", ["line 2", "label", "`view`"]),
        ("view,frame,point,x\nc,0,p,1\n", ["missing column(s) `y`", "view, frame, point, x, y"]),
        ("frame,x,y\n0,1,2\n", ["missing column(s) `view`, `point`"]),
        ("view;frame;point;x;y\nc;0;p;1;2\n", ["missing column(s)", "semicolons"]),
        ("view,frame,point,x,y,X\nc,0,p,1,2,3\n", ["`x` appears 2 times"]),
        (HEADER, ["no data rows"]),
        (HEADER + "\n ,, \n", ["no data rows"]),
        ("", ["empty"]),
        ("\n  \n", ["empty"]),
    ],
)
def test_read_csv_errors_name_file_line_and_expectation(
    tmp_path: Path, text: str, expected: list[str]
) -> None:
    path = put(tmp_path, "bad.csv", text)
    with pytest.raises(InputError) as info:
        read_csv(path)
    message = str(info.value)
    assert message.startswith(str(path))
    for part in expected:
        assert part in message


def test_read_csv_undecodable_bytes_name_the_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "latin1.csv"
    path.write_bytes("view,frame,point,x,y\ncam,0,épaule,1,2\n".encode("latin-1"))
    with pytest.raises(InputError, match="UTF-8") as info:
        read_csv(path)
    assert str(info.value).startswith(f"{path}, line 2:")


def test_read_csv_binary_garbage_and_utf16_are_refused(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.csv"
    garbage.write_bytes(bytes(range(256)) * 4)
    utf16 = tmp_path / "utf16.csv"
    utf16.write_bytes("view,frame,point,x,y\nc,0,p,1,2\n".encode("utf-16"))
    with pytest.raises(InputError, match="binary") as info:
        read_csv(garbage)
    assert str(garbage) in str(info.value)
    with pytest.raises(InputError, match="UTF-16") as info:
        read_csv(utf16)
    assert str(utf16) in str(info.value)


def test_read_csv_file_not_found_or_folder(tmp_path: Path) -> None:
    missing = tmp_path / "missing.csv"
    with pytest.raises(InputError, match="no such file") as info:
        read_csv(missing)
    assert str(missing) in str(info.value)
    with pytest.raises(InputError, match="is a folder") as info:
        read_csv(tmp_path)
    assert str(tmp_path) in str(info.value)


@pytest.mark.parametrize(
    ("error", "expected"),
    [
        (PermissionError(13, "Permission denied"), "permission denied"),
        (OSError(5, "Input/output error"), "Input/output error"),
    ],
)
def test_read_csv_unreadable_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, error: OSError, expected: str
) -> None:
    # Simulated: tests may run as root, for whom file permissions do not apply.
    path = put(tmp_path, "locked.csv", "view,frame,point,x,y\nc,0,p,1,2\n")

    def refuse(*args: object, **kwargs: object) -> None:
        raise error

    monkeypatch.setattr(pathlib.Path, "open", refuse)
    with pytest.raises(InputError, match=expected) as info:
        read_csv(path)
    assert str(path) in str(info.value)


# ---------------------------------------------------------------------------------------------
# write_csv


def test_write_csv_writes_the_documented_layout(tmp_path: Path) -> None:
    xy = np.full((2, 2, 2, 2), NAN)
    xy[0, 0, 0] = [1.5, 2.25]
    xy[0, 1, 1] = [3.0, 4.0]
    xy[1, 0, 0] = [0.1, 1e-05]
    xy[1, 0, 1] = [-7.0, 8.5]
    confidence = np.full((2, 2, 2), NAN)
    confidence[0, 0, 0] = 0.5
    confidence[0, 1, 1] = 1.0
    confidence[1, 0, 1] = 0.25  # [1, 0, 0] is seen without a score
    tracks = Tracks(
        xy=xy,
        confidence=confidence,
        views=("cam1", "cam2"),
        points=("knee", "left, ankle"),
        frames=np.array([10, 11]),
    )
    path = tmp_path / "out.csv"
    write_csv(path, tracks)
    assert path.read_bytes().decode("utf-8") == (
        "view,frame,point,x,y,confidence\n"
        "cam1,10,knee,1.5,2.25,0.5\n"
        'cam1,10,"left, ankle",,,\n'  # the first frame of a view is written in full
        'cam1,11,"left, ankle",3.0,4.0,1.0\n'
        "cam2,10,knee,0.1,1e-05,\n"
        'cam2,10,"left, ankle",-7.0,8.5,0.25\n'
    )


def test_write_csv_without_confidence_and_with_an_unseen_frame(tmp_path: Path) -> None:
    xy = np.full((1, 3, 1, 2), NAN)
    xy[0, 0, 0] = [1.0, 2.0]
    xy[0, 2, 0] = [5.0, 6.0]
    path = tmp_path / "out.csv"
    write_csv(path, Tracks(xy=xy, views=("v",), points=("p",), frames=np.array([0, 1, 2])))
    assert path.read_text(encoding="utf-8") == (
        "view,frame,point,x,y\nv,0,p,1.0,2.0\nv,1,p,,\nv,2,p,5.0,6.0\n"
    )


def test_write_csv_read_csv_round_trip_is_exact(tmp_path: Path) -> None:
    tracks = random_tracks()
    path = tmp_path / "tracks.csv"
    write_csv(path, tracks)
    back = read_csv(path)
    assert_same_tracks(back, tracks, fps=False)
    assert back.fps is None  # the CSV has no frame rate


@settings(max_examples=25, deadline=None, database=None)
@given(
    shape=st.tuples(st.integers(1, 3), st.integers(1, 4), st.integers(1, 4)),
    seed=st.integers(0, 2**32 - 1),
    missing=st.floats(0.0, 1.0),
    with_confidence=st.booleans(),
)
def test_write_csv_read_csv_round_trip_property(
    shape: tuple[int, int, int], seed: int, missing: float, with_confidence: bool
) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.normal(scale=10.0 ** rng.integers(-5, 6), size=(*shape, 2))
    xy[rng.random(shape) < missing] = NAN
    confidence = None
    if with_confidence:
        confidence = rng.random(shape)
        confidence[np.isnan(xy[..., 0])] = NAN
        if np.isnan(confidence).all():
            confidence = None  # a score that is NaN everywhere reads back as None
    frames = np.sort(rng.choice(1000, size=shape[1], replace=False)).astype(np.int64)
    tracks = Tracks(xy=xy, confidence=confidence, frames=frames)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "t.csv"
        write_csv(path, tracks)
        assert_same_tracks(read_csv(path), tracks, fps=False)


@pytest.mark.parametrize("label", ["", " knee", "knee ", "a\x00b"])
def test_write_csv_refuses_labels_that_would_not_read_back(tmp_path: Path, label: str) -> None:
    tracks = Tracks(xy=np.zeros((1, 1, 2, 2)), points=("ok", label))
    path = tmp_path / "out.csv"
    with pytest.raises(InputError, match="`points`"):
        write_csv(path, tracks)
    assert not path.exists()


def test_write_csv_refuses_repeated_frame_numbers(tmp_path: Path) -> None:
    tracks = Tracks(xy=np.zeros((1, 3, 1, 2)), frames=np.array([4, 5, 4]))
    with pytest.raises(InputError, match="frame 4 2 times"):
        write_csv(tmp_path / "out.csv", tracks)


def test_write_csv_is_deterministic(tmp_path: Path) -> None:
    tracks = random_tracks()
    write_csv(tmp_path / "a.csv", tracks)
    write_csv(tmp_path / "b.csv", tracks)
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


# ---------------------------------------------------------------------------------------------
# NPZ


def test_read_npz_with_only_tracks_uses_defaults(tmp_path: Path) -> None:
    path = tmp_path / "plain.npz"
    xy = np.arange(2 * 3 * 4 * 2, dtype=np.float64).reshape(2, 3, 4, 2)
    xy[1, 2, 3] = NAN
    np.savez(path, tracks=xy)
    tracks = read_npz(path)
    assert np.array_equal(tracks.xy, xy, equal_nan=True)
    assert tracks.confidence is None
    assert tracks.views == ("view0", "view1")
    assert tracks.points == ("point0", "point1", "point2", "point3")
    assert tracks.frames.tolist() == [0, 1, 2]
    assert tracks.fps is None


def test_read_npz_reads_every_key(tmp_path: Path) -> None:
    path = tmp_path / "full.npz"
    xy = np.ones((2, 1, 1, 2))
    np.savez(
        path,
        tracks=xy,
        confidence=np.array([[[0.5]], [[NAN]]]),
        views=np.array([b"left", b"right"]),
        points=np.array(["nose"]),
        frames=np.array([7.0]),
        fps=np.array(25),
        comment=np.array("ignored"),
    )
    tracks = read_npz(path)
    assert tracks.views == ("left", "right")
    assert tracks.points == ("nose",)
    assert tracks.frames.tolist() == [7]
    assert tracks.fps == 25.0
    assert tracks.confidence is not None
    assert tracks.confidence[0, 0, 0] == 0.5


def test_write_npz_read_npz_round_trip_is_exact(tmp_path: Path) -> None:
    tracks = random_tracks()
    path = tmp_path / "tracks.npz"
    write_npz(path, tracks)
    assert_same_tracks(read_npz(path), tracks)
    with np.load(path, allow_pickle=False) as archive:
        assert archive.files == ["tracks", "confidence", "views", "points", "frames", "fps"]
        assert archive["views"].dtype.kind == "U"


def test_write_npz_is_deterministic_whatever_the_clock(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    tracks = random_tracks()
    write_npz(tmp_path / "a.npz", tracks)
    later = time.time() + 3 * 86400.0
    monkeypatch.setattr(time, "time", lambda: later)
    write_npz(tmp_path / "b.npz", tracks)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()


def test_read_npz_missing_tracks(tmp_path: Path) -> None:
    path = tmp_path / "tracks.npz"
    np.savez(path, xy=np.zeros((1, 1, 1, 2)))
    with pytest.raises(InputError) as info:
        read_npz(path)
    message = str(info.value)
    assert message.startswith(f"{path}: missing array `tracks`")
    assert "(n_views, n_frames, n_points, 2)" in message
    assert "`xy`" in message  # says what the archive does hold


@pytest.mark.parametrize(
    ("arrays", "expected"),
    [
        ({"tracks": np.zeros((2, 3, 2))}, "`tracks` to have shape"),
        ({"tracks": np.array([["a", "b"]])}, "`tracks` to hold real numbers"),
        ({"tracks": np.zeros((1, 1, 1, 2)), "confidence": np.zeros((1, 2))}, "`confidence`"),
        ({"tracks": np.zeros((1, 1, 1, 2)), "confidence": np.full((1, 1, 1), 2.0)}, "[0, 1]"),
        ({"tracks": np.zeros((2, 1, 1, 2)), "views": np.array(["a"])}, "`views` to hold 2"),
        ({"tracks": np.zeros((2, 1, 1, 2)), "views": np.array(["a", "a"])}, "unique"),
        ({"tracks": np.zeros((1, 2, 1, 2)), "frames": np.array([0.0, 0.5])}, "integer frame"),
        ({"tracks": np.zeros((1, 1, 1, 2)), "fps": np.array(-30.0)}, "`fps`"),
        ({"tracks": np.zeros((1, 1, 1, 2)), "fps": np.array([25.0, 30.0])}, "`fps`"),
        ({"tracks": np.full((1, 1, 1, 2), np.inf)}, "finite"),
    ],
)
def test_read_npz_bad_arrays_name_file_and_key(
    tmp_path: Path, arrays: dict[str, np.ndarray], expected: str
) -> None:
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(InputError) as info:
        read_npz(path)
    assert str(info.value).startswith(f"{path}: ")
    assert expected in str(info.value)


def test_read_npz_refuses_pickled_objects(tmp_path: Path) -> None:
    path = tmp_path / "objects.npz"
    np.savez(path, tracks=np.zeros((2, 1, 1, 2)), views=np.array(["a", None], dtype=object))
    with pytest.raises(InputError, match="`views`.*pickle") as info:
        read_npz(path)
    assert str(path) in str(info.value)


def test_read_npz_refuses_other_files(tmp_path: Path) -> None:
    text = put(tmp_path, "text.npz", "view,frame,point,x,y\n")
    single = tmp_path / "single.npz"
    with single.open("wb") as file:
        np.save(file, np.zeros((1, 1, 1, 2)))
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK\x03\x04" + b"\x00" * 40)
    for path, expected in [(text, "not an .npz"), (single, ".npy"), (broken, "cannot read")]:
        with pytest.raises(InputError, match=expected) as info:
            read_npz(path)
        assert str(info.value).startswith(f"{path}: ")
    with pytest.raises(InputError, match="no such file"):
        read_npz(tmp_path / "missing.npz")


# ---------------------------------------------------------------------------------------------
# 3-D points


def test_write_points3d_csv_omits_unreconstructed_points(tmp_path: Path) -> None:
    points3d = np.full((3, 2, 3), NAN)
    points3d[0, 0] = [0.5, -1.0, 2.0]
    points3d[1, 0] = [1.0, 2.0, 3.0]
    points3d[1, 1] = [NAN, 1.0, 1.0]  # one coordinate missing: not reconstructed
    path = tmp_path / "points.csv"
    write_points3d_csv(path, points3d, np.array([0, 1, 2]), ("knee", "ankle"))
    assert path.read_text(encoding="utf-8") == (
        "frame,point,x,y,z\n0,knee,0.5,-1.0,2.0\n1,knee,1.0,2.0,3.0\n"
    )


def test_read_points3d_csv_reads_a_hand_written_file(tmp_path: Path) -> None:
    path = put(
        tmp_path,
        "points.csv",
        "Z,x,point,y,frame,residual\n"
        "3,1,hip,2,20,0.1\n"
        "6,4,knee,5,10,0.1\n"
        ",1,hip,1,10,\n"
        "6.0,4,knee,5,10,\n",  # identical duplicate
    )
    points3d_file = read_points3d_csv(path)
    points3d, frames, points = points3d_file.xyz, points3d_file.frames, points3d_file.points
    assert points == ("hip", "knee")
    assert frames.tolist() == [10, 20]
    assert frames.dtype == np.int64
    assert points3d.shape == (2, 2, 3)
    assert points3d[1, 0].tolist() == [1.0, 2.0, 3.0]
    assert points3d[0, 1].tolist() == [4.0, 5.0, 6.0]
    assert np.isnan(points3d[0, 0]).all()  # the empty z
    assert np.isnan(points3d[1, 1]).all()  # no row


def test_points3d_csv_round_trip_is_exact(tmp_path: Path) -> None:
    rng = np.random.default_rng(42)
    points3d = rng.normal(scale=500.0, size=(6, 4, 3))
    points3d[rng.random((6, 4)) < 0.4] = NAN
    points3d[0, 1] = NAN
    points3d[:, 3] = [1.0, 2.0, 3.0]  # every frame has a point: all frames survive
    points3d[2, :] = [4.0, 5.0, 6.0]  # every label is reconstructed once, in order
    frames = np.array([5, 6, 7, 9, 100, 101])
    labels = ("head", "left, hand", "z", "a")
    path = tmp_path / "points.csv"
    write_points3d_csv(path, points3d, frames, labels)
    back_file = read_points3d_csv(path)
    back, back_frames, back_labels = back_file.xyz, back_file.frames, back_file.points
    assert back_frames.tolist() == frames.tolist()
    assert set(back_labels) == set(labels)
    order = [back_labels.index(label) for label in labels]
    assert np.array_equal(back[:, order], points3d, equal_nan=True)
    n_rows = len(path.read_text(encoding="utf-8").splitlines()) - 1
    assert n_rows == (~np.isnan(points3d).any(axis=-1)).sum()  # one row per point, no more


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("frame,point,x,y\n0,p,1,2\n", "missing column(s) `z`"),
        ("frame,point,x,y,z\n0,p,1,2,3\n1,p,1,two,3\n", "line 3: expected a number in column `y`"),
        ("frame,point,x,y,z\n0,p,1,2,3\n0,p,1,2,4\n", "line 3: conflicting duplicate of line 2"),
        ("frame,point,x,y,z\n0.5,p,1,2,3\n", "line 2: expected an integer frame number"),
        ("frame,point,x,y,z\n0,p,1,2,inf\n", "line 2: expected a finite number"),
        ("frame,point,x,y,z\n", "no data rows"),
    ],
)
def test_read_points3d_csv_errors(tmp_path: Path, text: str, expected: str) -> None:
    path = put(tmp_path, "points.csv", text)
    with pytest.raises(InputError) as info:
        read_points3d_csv(path)
    assert str(info.value).startswith(str(path))
    assert expected in str(info.value)


@pytest.mark.parametrize(
    ("points3d", "frames", "points", "expected"),
    [
        (np.zeros((2, 1, 2)), [0, 1], ["p"], "(n_frames, n_points, 3)"),
        (np.zeros((2, 1, 3)), [0], ["p"], "`frames`"),
        (np.zeros((2, 1, 3)), [0, 0], ["p"], "distinct"),
        (np.zeros((1, 2, 3)), [0], ["p"], "`points`"),
        (np.zeros((1, 2, 3)), [0], ["p", "p"], "distinct"),
        (np.full((1, 1, 3), np.inf), [0], ["p"], "finite"),
    ],
)
def test_write_points3d_csv_checks_its_input(
    tmp_path: Path, points3d: np.ndarray, frames: list[int], points: list[str], expected: str
) -> None:
    path = tmp_path / "points.csv"
    with pytest.raises(InputError) as info:
        write_points3d_csv(path, points3d, frames, points)
    assert expected in str(info.value)
    assert not path.exists()


# ---------------------------------------------------------------------------------------------
# Atomic writing


def temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


@pytest.mark.parametrize("error", [ValueError("boom"), KeyboardInterrupt()])
def test_atomic_write_keeps_old_file_when_body_raises(
    tmp_path: Path, error: BaseException
) -> None:
    path = put(tmp_path, "out.txt", "old content\n")
    with pytest.raises(type(error)), atomic_write(path) as file:
        file.write("new, half written")
        raise error
    assert path.read_text(encoding="utf-8") == "old content\n"
    assert temporaries(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_atomic_write_uses_a_hidden_temporary_file_in_the_same_folder(tmp_path: Path) -> None:
    path = put(tmp_path, "out.txt", "old\n")
    with atomic_write(path, "w", newline="") as file:
        file.write("new\r\n")
        during = temporaries(tmp_path)
        assert path.read_text(encoding="utf-8") == "old\n"  # not replaced yet
    assert len(during) == 1
    assert during[0].startswith(".out.txt.")
    assert path.read_bytes() == b"new\r\n"
    assert temporaries(tmp_path) == []


def test_atomic_write_failing_replace_keeps_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = put(tmp_path, "out.txt", "old\n")

    def fail(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(InputError, match="No space left") as info:
        write_text_atomic(path, "new\n")
    assert str(path) in str(info.value)
    assert path.read_text(encoding="utf-8") == "old\n"
    assert temporaries(tmp_path) == []


def test_atomic_write_binary_and_keeps_permissions(tmp_path: Path) -> None:
    path = put(tmp_path, "out.bin", "old")
    path.chmod(0o640)
    with atomic_write(path, "wb") as file:
        file.write(b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    assert path.stat().st_mode & 0o777 == 0o640


def test_atomic_write_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="does not exist") as info:
        write_text_atomic(tmp_path / "no" / "such" / "out.txt", "x")
    assert "out.txt" in str(info.value)
    with pytest.raises(InputError, match="is a folder"):
        write_text_atomic(tmp_path, "x")
    with pytest.raises(InputError, match="`mode`"), atomic_write(tmp_path / "a.txt", "a"):
        pass
    assert list(tmp_path.iterdir()) == []


def test_write_text_atomic_writes_exact_bytes(tmp_path: Path) -> None:
    path = tmp_path / "a.txt"
    write_text_atomic(path, "é\nline\r\n")
    assert path.read_bytes() == "é\nline\r\n".encode()


def test_to_jsonable_converts_numpy_and_non_finite_values() -> None:
    value = {
        np.int64(3): np.float32(0.5),
        "a": (np.int32(1), np.bool_(True), float("nan"), -np.inf),
        "b": np.array([[1.0, np.nan], [np.inf, 2.0]]),
        "c": Path("x") / "y.csv",
        "d": None,
    }
    assert to_jsonable(value) == {
        3: 0.5,
        "a": [1, True, None, None],
        "b": [[1.0, None], [None, 2.0]],
        "c": os.path.join("x", "y.csv"),
        "d": None,
    }
    assert type(to_jsonable(np.int64(2))) is int
    assert type(to_jsonable(np.float64(2.5))) is float


def test_write_json_atomic_writes_null_for_nan_and_keeps_key_order(tmp_path: Path) -> None:
    path = tmp_path / "out.json"
    write_json_atomic(path, {"b": np.float64(1.5), "a": [np.nan, np.int64(2)], "name": "épaule"})
    assert path.read_text(encoding="utf-8") == (
        '{\n  "b": 1.5,\n  "a": [\n    null,\n    2\n  ],\n  "name": "épaule"\n}\n'
    )
    assert json.loads(path.read_text(encoding="utf-8"))["a"] == [None, 2]


def test_save_npz_atomic_is_readable_and_deterministic(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    arrays = {"b": np.arange(6.0).reshape(2, 3), "a": np.array(["x", "yz"]), "c": np.int64(4)}
    save_npz_atomic(tmp_path / "one.npz", **arrays)
    later = time.time() + 86400.0
    monkeypatch.setattr(time, "time", lambda: later)
    save_npz_atomic(tmp_path / "two.npz", **arrays)
    assert (tmp_path / "one.npz").read_bytes() == (tmp_path / "two.npz").read_bytes()
    assert zipfile.is_zipfile(tmp_path / "one.npz")
    with np.load(tmp_path / "one.npz", allow_pickle=False) as archive:
        assert archive.files == ["b", "a", "c"]
        assert np.array_equal(archive["b"], arrays["b"])
        assert archive["a"].tolist() == ["x", "yz"]
        assert archive["c"] == 4


# ---------------------------------------------------------------------------------------------
# The dispatcher


def test_track_formats() -> None:
    assert TRACK_FORMATS == (
        "csv",
        "npz",
        "openpose",
        "deeplabcut",
        "sleap",
        "movement",
        "label3d",
        "deepfly3d",
    )


def test_read_tracks_picks_the_format_by_suffix(tmp_path: Path) -> None:
    csv_path = put(tmp_path, "t.CSV", "view,frame,point,x,y\nc,0,p,1,2\n")
    npz_path = tmp_path / "t.npz"
    np.savez(npz_path, tracks=np.full((1, 1, 1, 2), 3.0))
    assert read_tracks(csv_path).xy.tolist() == [[[[1.0, 2.0]]]]
    assert read_tracks(str(npz_path)).xy.tolist() == [[[[3.0, 3.0]]]]


def test_read_tracks_explicit_format_overrides_the_suffix(tmp_path: Path) -> None:
    text = put(tmp_path, "t.txt", "view,frame,point,x,y\nc,0,p,1,2\n")
    assert read_tracks(text, format="csv").xy.tolist() == [[[[1.0, 2.0]]]]
    disguised = tmp_path / "disguised.csv"
    write_tracks(disguised, Tracks(xy=np.full((1, 1, 1, 2), 4.0)), format="npz")
    assert read_tracks(disguised, format="NPZ").xy.tolist() == [[[[4.0, 4.0]]]]
    with pytest.raises(InputError, match="binary"):
        read_tracks(disguised)  # read as CSV, by its suffix


def test_read_tracks_unknown_suffix_or_format(tmp_path: Path) -> None:
    text = put(tmp_path, "t.txt", "view,frame,point,x,y\nc,0,p,1,2\n")
    with pytest.raises(InputError) as info:
        read_tracks(text)
    message = str(info.value)
    assert message.startswith(str(text))
    assert "'.txt'" in message and ".csv" in message and ".npz" in message
    with pytest.raises(InputError, match="no such file or folder"):
        read_tracks(tmp_path / "tracks")
    with pytest.raises(InputError) as info:
        read_tracks(text, format="c3d")
    assert "'c3d'" in str(info.value) and "csv, npz, openpose" in str(info.value)


def test_write_tracks_by_suffix(tmp_path: Path) -> None:
    tracks = random_tracks()
    write_tracks(tmp_path / "t.csv", tracks)
    write_tracks(tmp_path / "t.npz", tracks)
    assert (tmp_path / "t.csv").read_text(encoding="utf-8").startswith("view,frame,point,")
    assert_same_tracks(read_tracks(tmp_path / "t.npz"), tracks)
    with pytest.raises(InputError, match="written as csv or npz; got 'json'"):
        write_tracks(tmp_path / "t.json", tracks)
