"""Property-based fuzzing: random and mutated files to every reader, random arrays to reconstruct.

The property: whatever the input, mvfactor either returns a valid result or raises one of
its documented errors (:class:`mvfactor.MvfactorError`: ``InputError`` for the input's
fault, ``FactorizationError`` for data that cannot determine the motion). Anything else
-- an IndexError, a ZeroDivisionError, a NumPy warning turned error, a hang -- is a bug.
"""

from __future__ import annotations

import contextlib
import json
import tempfile
import warnings
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mvfactor import (
    MvfactorError,
    point_error,
    read_calibration,
    reconstruct,
    simulate,
    write_calibration,
)
from mvfactor.io import read_points3d, read_tracks, write_tracks
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.io.trc import write_trc

FUZZ = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

_SIM = simulate("sit-stand", n_views=3, noise_px=0.5, seed=9, duration=0.5)


def _valid_csv() -> str:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "t.csv"
        write_tracks(path, _SIM.tracks)
        return path.read_text()


def _valid_trc() -> str:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "p.trc"
        write_trc(path, _SIM.points3d, _SIM.tracks.frames, _SIM.tracks.points, fps=10.0)
        return path.read_text()


def _valid_toml() -> str:
    camera = CalibratedCamera(
        name="cam_1",
        size=(640, 480),
        matrix=np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]]),
        distortions=np.zeros(4),
        rotation=np.zeros(3),
        translation=np.array([0.0, 0.0, 4.0]),
    )
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "c.toml"
        write_calibration(path, [camera])
        return path.read_text()


VALID = {"csv": _valid_csv(), "trc": _valid_trc(), "toml": _valid_toml()}


@st.composite
def mutated(draw, text: str) -> str:
    """A valid file with a few random edits: deletions, insertions, cuts, swapped lines."""
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["delete", "insert", "truncate", "swap", "replace"]))
        if not text:
            break
        at = draw(st.integers(0, len(text) - 1))
        if kind == "delete":
            text = text[:at] + text[at + draw(st.integers(1, 20)) :]
        elif kind == "insert":
            text = text[:at] + draw(st.text(max_size=8)) + text[at:]
        elif kind == "truncate":
            text = text[:at]
        elif kind == "replace":
            token = draw(st.sampled_from(["nan", "inf", "-1e308", "", ",", "\t", "x", "1e999"]))
            text = text[:at] + token + text[at + 1 :]
        else:
            lines = text.split("\n")
            i, j = (draw(st.integers(0, len(lines) - 1)) for _ in range(2))
            lines[i], lines[j] = lines[j], lines[i]
            text = "\n".join(lines)
    return text


@contextlib.contextmanager
def numpy_warnings_are_errors():
    """mvfactor's own warnings (about the data) pass; a NumPy RuntimeWarning is a bug."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        warnings.simplefilter("error", RuntimeWarning)
        with np.errstate(divide="raise", over="raise", invalid="raise"):  # (underflow is fine)
            yield


def _only_documented_errors(read, content: str | bytes, name: str) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8", errors="surrogatepass")
        with numpy_warnings_are_errors(), contextlib.suppress(MvfactorError):
            read(path)


@FUZZ
@given(mutated(VALID["csv"]))
def test_mutated_csv_tracks(text):
    _only_documented_errors(lambda p: read_tracks(p, format="csv"), text, "t.csv")


@FUZZ
@given(st.one_of(st.text(max_size=300), st.binary(max_size=300)))
def test_random_csv_tracks(content):
    _only_documented_errors(lambda p: read_tracks(p, format="csv"), content, "t.csv")


@FUZZ
@given(mutated(VALID["trc"]))
def test_mutated_trc(text):
    _only_documented_errors(read_points3d, text, "p.trc")


@FUZZ
@given(mutated(VALID["toml"]))
def test_mutated_calibration(text):
    _only_documented_errors(read_calibration, text, "c.toml")


JSON = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | st.text(max_size=5),
    lambda children: (
        st.lists(children, max_size=6)
        | st.dictionaries(st.sampled_from(["people", "pose_keypoints_2d", "x"]), children)
    ),
    max_leaves=30,
)


@FUZZ
@given(JSON, st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=80))
def test_random_openpose_json(document, keypoints):
    """Two cameras of two frames; one frame of the first is random JSON or random values."""
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder) / "pose"
        good = {"people": [{"pose_keypoints_2d": [100.0, 200.0, 0.9] * 25}]}
        for camera in ("cam1_json", "cam2_json"):
            (root / camera).mkdir(parents=True)
            for frame in range(2):
                (root / camera / f"f_{frame:012d}_keypoints.json").write_text(json.dumps(good))
        weird = {"people": [{"pose_keypoints_2d": keypoints}]}
        (root / "cam1_json" / "f_000000000000_keypoints.json").write_text(json.dumps(document))
        (root / "cam2_json" / "f_000000000001_keypoints.json").write_text(json.dumps(weird))
        with numpy_warnings_are_errors(), contextlib.suppress(MvfactorError):
            read_tracks(root, format="openpose")


@FUZZ
@given(
    arrays(
        np.float64,
        st.tuples(st.integers(1, 4), st.integers(1, 6), st.integers(1, 7), st.just(2)),
        elements=st.one_of(
            st.floats(-1e3, 1e3),
            st.just(np.nan),
            st.floats(allow_nan=True, allow_infinity=True),
        ),
    ),
    st.sampled_from(["S", "R"]),
    st.sampled_from(["weak-perspective", "orthographic"]),
)
def test_random_arrays_to_reconstruct(xy, algorithm, camera):
    """Arbitrary arrays: nearly always refused, never a crash, a NumPy warning or inf."""
    with numpy_warnings_are_errors():
        try:
            result = reconstruct(xy, algorithm=algorithm, camera=camera)
        except MvfactorError:
            event("refused")
            return
    event("reconstructed")
    assert not np.isinf(result.points3d).any()
    assert result.points3d.shape == (xy.shape[1], xy.shape[2], 3)


@st.composite
def projected(draw):
    """Random 3-D points seen by random affine cameras: tracks that are valid by design."""
    n_views, n_frames, n_points = (
        draw(st.integers(3, 5)),
        draw(st.integers(1, 6)),
        draw(st.integers(5, 9)),
    )
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    camera = draw(st.sampled_from(["weak-perspective", "orthographic"]))
    points = rng.normal(size=(n_frames, n_points, 3))
    xy = np.empty((n_views, n_frames, n_points, 2))
    for v in range(n_views):
        rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        scale = 100.0 if camera == "orthographic" else rng.uniform(50, 200)
        xy[v] = points @ (scale * rotation[:2]).T + rng.uniform(0, 1000, size=2)
    missing = draw(st.floats(0.0, 0.3))
    gaps = rng.random(xy.shape[:3]) < missing
    gaps[:, 0, :4] = False  # at least four complete columns to start from
    xy[gaps] = np.nan
    return xy, points, camera, not gaps.any()


@FUZZ
@given(projected(), st.sampled_from(["S", "R"]))
def test_projected_arrays_reconstruct_or_are_refused_cleanly(data, algorithm):
    """Valid tracks: exact ones always give the truth; with gaps, a result or a clear error."""
    xy, truth, camera, complete = data
    with numpy_warnings_are_errors():
        try:
            result = reconstruct(xy, algorithm=algorithm, camera=camera)
        except MvfactorError:
            assert not (complete and algorithm == "S")  # exact and complete: no excuse
            event("refused")
            return
    event("reconstructed" + (", exact" if complete and algorithm == "S" else ""))
    assert result.points3d.shape == truth.shape and not np.isinf(result.points3d).any()
    seen_twice = (~np.isnan(xy[..., 0])).sum(axis=0) >= 2
    reconstructed = ~np.isnan(result.points3d[..., 0])
    assert not (reconstructed & ~seen_twice).any()  # never from fewer than two views
    if complete and algorithm == "S":
        assert reconstructed.all()
        error = point_error(result.points3d, truth, allow_reflection=True)
        assert error.relative < 1e-6
