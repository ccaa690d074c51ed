"""The `Tracks` container and `as_tracks`: validation at the boundary, defaults, confidence."""

import re
import warnings

import numpy as np
import pytest

from mvfactor import InputError, Tracks, as_tracks
from mvfactor.errors import InputWarning


def xy_of(n_views=3, n_frames=4, n_points=5):
    """Distinct, known coordinates: x = 100 v + 10 t + p, y = -x."""
    v, t, p = np.meshgrid(
        np.arange(n_views), np.arange(n_frames), np.arange(n_points), indexing="ij"
    )
    x = 100.0 * v + 10.0 * t + p
    return np.stack([x, -x], axis=-1)


# --------------------------------------------------------------------------- shapes


def test_wrong_shape_message_is_exact():
    expected = "Expected `tracks` to have shape (n_views, n_frames, n_points, 2), got (3, 65, 15)."
    with pytest.raises(InputError, match=f"^{re.escape(expected)}$"):
        Tracks(np.zeros((3, 65, 15)))


@pytest.mark.parametrize("shape", [(3, 65, 15, 3), (65, 15, 2), (2, 3, 65, 15, 2), ()])
def test_other_wrong_shapes_are_refused(shape):
    with pytest.raises(InputError, match=re.escape(f"got {shape}")):
        Tracks(np.zeros(shape))


def test_shape_properties():
    tracks = Tracks(xy_of(3, 4, 5))
    assert (tracks.n_views, tracks.n_frames, tracks.n_points) == (3, 4, 5)
    assert tracks.xy.dtype == np.float64
    np.testing.assert_array_equal(tracks.xy, xy_of(3, 4, 5))


# ----------------------------------------------------------------------- confidence


def test_confidence_with_the_wrong_shape_is_refused():
    with pytest.raises(
        InputError,
        match=re.escape("(n_views, n_frames, n_points) = (3, 4, 5), got (3, 4)."),
    ):
        Tracks(xy_of(), confidence=np.ones((3, 4)))


@pytest.mark.parametrize("bad", [1.5, -0.1, np.inf, -np.inf])
def test_confidence_outside_0_1_is_refused(bad):
    confidence = np.full((3, 4, 5), 0.5)
    confidence[1, 2, 3] = bad
    with pytest.raises(InputError, match=re.escape("`confidence` to lie in [0, 1]")):
        Tracks(xy_of(), confidence=confidence)


def test_confidence_bounds_and_nan_are_accepted():
    confidence = np.full((3, 4, 5), 0.5)
    confidence[0, 0, 0], confidence[0, 0, 1], confidence[0, 0, 2] = 0.0, 1.0, np.nan
    tracks = Tracks(xy_of(), confidence=confidence)
    np.testing.assert_array_equal(tracks.confidence, confidence)


def test_non_numeric_confidence_is_an_input_error():
    with pytest.raises(InputError, match="`confidence` to be an array of numbers"):
        Tracks(xy_of(), confidence=np.full((3, 4, 5), "high"))


# ------------------------------------------------------------------ values, missing


@pytest.mark.parametrize("bad", [np.inf, -np.inf])
def test_infinite_coordinates_are_refused(bad):
    xy = xy_of()
    xy[2, 3, 4, 1] = bad
    with pytest.raises(InputError, match="finite or NaN, got infinite values"):
        Tracks(xy)


def test_point_with_only_x_or_only_y_missing_becomes_fully_missing():
    xy = xy_of()
    xy[0, 1, 2, 0] = np.nan  # x only
    xy[2, 3, 4, 1] = np.nan  # y only
    given = xy.copy()
    tracks = Tracks(xy)
    assert np.isnan(tracks.xy[0, 1, 2]).all()
    assert np.isnan(tracks.xy[2, 3, 4]).all()
    assert not tracks.observed[0, 1, 2] and not tracks.observed[2, 3, 4]
    # every other entry is untouched, and so is the caller's array
    expected = xy_of()
    expected[0, 1, 2] = expected[2, 3, 4] = np.nan
    np.testing.assert_array_equal(tracks.xy, expected)
    np.testing.assert_array_equal(xy, given)
    assert tracks.observed.sum() == 3 * 4 * 5 - 2


def test_plain_nested_lists_are_accepted():
    tracks = Tracks([[[[1, 2], [3, 4]]], [[[5, 6], [7, 8]]]])
    assert (tracks.n_views, tracks.n_frames, tracks.n_points) == (2, 1, 2)
    assert tracks.xy.dtype == np.float64
    assert tracks.xy[1, 0, 1].tolist() == [7.0, 8.0]
    assert as_tracks([[[[1, 2]]]]).xy.tolist() == [[[[1.0, 2.0]]]]


@pytest.mark.parametrize(
    "values",
    [
        [[[["a", "b"]]]],  # text
        [[[[1.0, 2.0], [3.0]]]],  # ragged
        {"x": 1.0},  # not an array at all
    ],
    ids=["text", "ragged", "dict"],
)
def test_non_numeric_tracks_are_an_input_error(values):
    # InputError, not the raw ValueError / TypeError of numpy
    with pytest.raises(InputError, match="`tracks` to be an array of numbers"):
        as_tracks(values)


# --------------------------------------------------------------- labels, frames, fps


def test_default_labels_and_frames():
    tracks = Tracks(np.zeros((3, 65, 15, 2)))  # the paper's F, T and P
    assert tracks.views == ("view0", "view1", "view2")
    assert tracks.points == tuple(f"point{i:02d}" for i in range(15))
    assert tracks.points[0] == "point00" and tracks.points[-1] == "point14"
    np.testing.assert_array_equal(tracks.frames, np.arange(65))
    assert tracks.frames.dtype == np.int64
    assert tracks.fps is None and tracks.confidence is None


def test_default_labels_sort_in_index_order():
    # 12 views, 120 points: zero padding keeps the textual order the index order
    tracks = Tracks(np.zeros((12, 1, 120, 2)))
    assert list(tracks.views) == sorted(tracks.views) and len(set(tracks.views)) == 12
    assert list(tracks.points) == sorted(tracks.points) and len(set(tracks.points)) == 120


def test_given_labels_frames_and_fps_are_kept():
    tracks = Tracks(
        xy_of(3, 4, 5),
        views=["left", "centre", "right"],
        points=["a", "b", "c", "d", "e"],
        frames=[10, 11, 13, 20],
        fps=25,
    )
    assert tracks.views == ("left", "centre", "right")
    assert tracks.points == ("a", "b", "c", "d", "e")
    np.testing.assert_array_equal(tracks.frames, [10, 11, 13, 20])
    assert tracks.fps == 25.0 and isinstance(tracks.fps, float)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"views": ["a", "b", "a"]}, "`views` to be unique, got 'a' twice"),
        ({"points": ["p", "q", "r", "q", "s"]}, "`points` to be unique, got 'q' twice"),
    ],
)
def test_duplicate_labels_are_refused(kwargs, message):
    with pytest.raises(InputError, match=re.escape(message)):
        Tracks(xy_of(3, 4, 5), **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"views": ["a", "b"]}, "`views` to have 3 labels, got 2"),
        ({"views": ["a", "b", "c", "d"]}, "`views` to have 3 labels, got 4"),
        ({"points": ["a"]}, "`points` to have 5 labels, got 1"),
    ],
)
def test_wrong_label_counts_are_refused(kwargs, message):
    with pytest.raises(InputError, match=re.escape(message)):
        Tracks(xy_of(3, 4, 5), **kwargs)


def test_labels_as_numpy_arrays_are_accepted():
    tracks = Tracks(
        xy_of(3, 4, 5), views=np.array(["l", "c", "r"]), points=np.array(list("abcde"))
    )
    assert tracks.views == ("l", "c", "r")
    assert tracks.points == ("a", "b", "c", "d", "e")


@pytest.mark.parametrize(
    "frames", [[0, 1, 2], [0, 1, 2, 3, 4], [0.0, 1.0, 2.0, 3.0]], ids=["short", "long", "float"]
)
def test_bad_frames_are_refused(frames):
    with pytest.raises(InputError, match="`frames` to be 4 integer frame numbers"):
        Tracks(xy_of(3, 4, 5), frames=frames)


@pytest.mark.parametrize("fps", [0, -10.0, np.nan, np.inf])
def test_bad_fps_is_refused(fps):
    with pytest.raises(InputError, match="`fps` to be a positive number"):
        Tracks(xy_of(), fps=fps)


def test_non_numeric_fps_is_an_input_error():
    with pytest.raises(InputError, match="`fps`"):
        Tracks(xy_of(), fps="fast")


# ------------------------------------------------------------- with_min_confidence


def test_with_min_confidence_removes_low_detections():
    confidence = np.full((3, 4, 5), 0.9)
    confidence[0, 0, 0] = 0.2  # below: removed
    confidence[1, 2, 3] = 0.5  # at the threshold: kept (only *below* is removed)
    confidence[2, 3, 4] = np.nan  # unknown: kept
    tracks = Tracks(xy_of(), confidence=confidence)
    kept = tracks.with_min_confidence(0.5)
    assert np.isnan(kept.xy[0, 0, 0]).all() and np.isnan(kept.confidence[0, 0, 0])
    expected_xy = xy_of()
    expected_xy[0, 0, 0] = np.nan
    np.testing.assert_array_equal(kept.xy, expected_xy)
    expected_confidence = confidence.copy()
    expected_confidence[0, 0, 0] = np.nan
    np.testing.assert_array_equal(kept.confidence, expected_confidence)
    assert kept.observed.sum() == 3 * 4 * 5 - 1
    # the original is not modified
    np.testing.assert_array_equal(tracks.xy, xy_of())
    np.testing.assert_array_equal(tracks.confidence, confidence)


def test_with_min_confidence_keeps_labels_frames_and_fps():
    tracks = Tracks(
        xy_of(2, 4, 3),
        confidence=np.full((2, 4, 3), 0.1),
        views=["a", "b"],
        points=["p", "q", "r"],
        frames=[3, 4, 5, 6],
        fps=10.0,
    )
    kept = tracks.with_min_confidence(0.5)
    assert not kept.observed.any()
    assert kept.views == ("a", "b") and kept.points == ("p", "q", "r")
    np.testing.assert_array_equal(kept.frames, [3, 4, 5, 6])
    assert kept.fps == 10.0


def test_with_min_confidence_without_confidence_removes_nothing_and_says_so():
    tracks = Tracks(xy_of())
    with pytest.warns(InputWarning, match="no confidence values"):
        kept = tracks.with_min_confidence(1.0)
    np.testing.assert_array_equal(kept.xy, xy_of())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a threshold of 0 asks for nothing: no word
        tracks.with_min_confidence(0.0)


@pytest.mark.parametrize("threshold", [-0.01, 1.01, np.nan])
def test_with_min_confidence_outside_0_1_is_refused(threshold):
    tracks = Tracks(xy_of(), confidence=np.full((3, 4, 5), 0.5))
    with pytest.raises(InputError, match=re.escape("`min_confidence` in [0, 1]")):
        tracks.with_min_confidence(threshold)


# ----------------------------------------------------------------------- as_tracks


def test_as_tracks_of_tracks_returns_it():
    tracks = Tracks(xy_of())
    assert as_tracks(tracks) is tracks


def test_as_tracks_with_confidence_replaces_it():
    tracks = Tracks(xy_of(), confidence=np.full((3, 4, 5), 0.25), views=["a", "b", "c"], fps=5.0)
    replaced = as_tracks(tracks, confidence=np.full((3, 4, 5), 0.75))
    np.testing.assert_array_equal(replaced.confidence, np.full((3, 4, 5), 0.75))
    np.testing.assert_array_equal(replaced.xy, xy_of())
    assert replaced.views == ("a", "b", "c") and replaced.fps == 5.0
    np.testing.assert_array_equal(tracks.confidence, np.full((3, 4, 5), 0.25))  # untouched


def test_as_tracks_validates_the_replacing_confidence():
    with pytest.raises(InputError, match=re.escape("`confidence` to lie in [0, 1]")):
        as_tracks(Tracks(xy_of()), confidence=np.full((3, 4, 5), 2.0))
    with pytest.raises(InputError, match="`confidence` to have shape"):
        as_tracks(xy_of(), confidence=np.ones((3, 4, 6)))


def test_as_tracks_of_an_array_gives_tracks_with_defaults():
    tracks = as_tracks(xy_of(2, 3, 4), confidence=np.full((2, 3, 4), 0.5))
    assert isinstance(tracks, Tracks)
    np.testing.assert_array_equal(tracks.xy, xy_of(2, 3, 4))
    np.testing.assert_array_equal(tracks.confidence, np.full((2, 3, 4), 0.5))
    assert tracks.views == ("view0", "view1")
    np.testing.assert_array_equal(tracks.frames, [0, 1, 2])
