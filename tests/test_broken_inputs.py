"""A corpus of broken inputs: every one refused with one clear line, exit 2, nothing written.

Each case builds its own broken file(s) in a fresh folder beside a valid set of inputs
(a generic CSV, an OpenPose folder, an NPZ, a calibration), runs the command line in this
process (``mvfactor.cli.main``; the subprocess route is tested in test_cli*.py), and
checks: exit code 2; stderr one or two lines starting ``mvfactor: error:``, naming the
file or option and saying what was expected (the phrases of the case); no traceback; and
the folder exactly as it was (no output file or folder left behind).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from helpers import tree
from mvfactor import simulate, write_calibration
from mvfactor.cli import main
from mvfactor.io import write_tracks
from mvfactor.io.calibration import CalibratedCamera

N_VIEWS = 3


@pytest.fixture(scope="module")
def sit():
    return simulate("sit-stand", n_views=N_VIEWS, noise_px=0.5, seed=5)


def openpose(folder: Path, sim, views: int = N_VIEWS, values=None, frames: int = 5) -> None:
    """OpenPose JSON, one sub-folder per view; ``values`` overrides every keypoint list."""
    tracks = sim.tracks
    for v in range(views):
        camera = folder / f"cam{v + 1}_json"
        camera.mkdir(parents=True, exist_ok=True)
        for t in range(frames):
            points = []
            for p in range(25):
                if p < tracks.n_points:
                    x, y = tracks.xy[v, t, p]
                    points += [float(x), float(y), 0.9]
                else:
                    points += [0.0, 0.0, 0.0]
            document = {"people": [{"pose_keypoints_2d": points if values is None else values}]}
            (camera / f"cam{v + 1}_{t:012d}_keypoints.json").write_text(json.dumps(document))


def calibration(path: Path, n: int = N_VIEWS) -> None:
    cameras = [
        CalibratedCamera(
            name=f"cam_{i + 1}",
            size=(640, 480),
            matrix=np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]]),
            distortions=np.zeros(4),
            rotation=np.array([0.0, 0.3 * i, 0.0]),
            translation=np.array([0.0, 0.0, 4.0]),
        )
        for i in range(n)
    ]
    write_calibration(path, cameras)


def csv_text(sim, frames: int = 4) -> str:
    rows = ["view,frame,point,x,y,confidence"]
    tracks = sim.tracks
    for v, view in enumerate(tracks.views):
        for t in range(frames):
            for p, point in enumerate(tracks.points):
                x, y = tracks.xy[v, t, p]
                rows.append(f"{view},{t},{point},{x:.3f},{y:.3f},0.9")
    return "\n".join(rows) + "\n"


Setup = Callable[[Path, object], None]


def text(name: str, content: str | bytes) -> Setup:
    def setup(folder: Path, sim) -> None:
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)

    return setup


def edited_csv(edit: Callable[[list[str]], list[str]]) -> Setup:
    def setup(folder: Path, sim) -> None:
        lines = csv_text(sim).splitlines()
        (folder / "bad.csv").write_text("\n".join(edit(lines)) + "\n")

    return setup


def nothing(folder: Path, sim) -> None:
    return None


def with_openpose(**kwargs) -> Setup:
    def setup(folder: Path, sim) -> None:
        openpose(folder / "op", sim, **kwargs)

    return setup


def npz(**arrays) -> Setup:
    def setup(folder: Path, sim) -> None:
        np.savez(folder / "bad.npz", **arrays)

    return setup


def empty_cameras(folder: Path, sim) -> None:
    for v in range(N_VIEWS):
        (folder / "op" / f"cam{v + 1}_json").mkdir(parents=True)


def no_detections_in_one_camera(folder: Path, sim) -> None:
    openpose(folder / "op", sim)
    for path in (folder / "op" / "cam2_json").iterdir():
        path.write_text(json.dumps({"people": []}))


def truncated_json(folder: Path, sim) -> None:
    openpose(folder / "op", sim)
    path = sorted((folder / "op" / "cam1_json").iterdir())[2]
    path.write_text(path.read_text()[:40])


def low_confidence(folder: Path, sim) -> None:
    lines = csv_text(sim).splitlines()
    (folder / "bad.csv").write_text(
        "\n".join([lines[0]] + [line.rsplit(",", 1)[0] + ",0.2" for line in lines[1:]]) + "\n"
    )


def few_points(folder: Path, sim) -> None:
    """One point over three frames: three columns cannot have rank 3 after centring."""
    tracks = sim.tracks
    keep = replace(
        tracks,
        xy=tracks.xy[:, :3, :1],
        confidence=None,
        points=tracks.points[:1],
        frames=tracks.frames[:3],
    )
    write_tracks(folder / "bad.csv", keep)


def directory_as_file(name: str) -> Setup:
    def setup(folder: Path, sim) -> None:
        (folder / name).mkdir()

    return setup


def bad_calibration(content: str) -> Setup:
    return text("calib.toml", content)


def unreadable(folder: Path, sim) -> None:
    path = folder / "bad.csv"
    path.write_text(csv_text(sim))
    path.chmod(0)


def valid_output_folder(folder: Path, sim) -> None:
    (folder / "result").mkdir()
    (folder / "result" / "points3d.csv").write_text("frame,point,x,y,z\n")


def calibrated_output_folder(folder: Path, sim) -> None:
    valid_output_folder(folder, sim)
    calibration(folder / "result" / "calibration.toml")


GOOD = ["reconstruct", "good.csv", "-o", "out"]

#: case -> (setup, arguments, phrases the one-line message must contain)
CASES: dict[str, tuple[Setup, list[str], list[str]]] = {
    # generic CSV
    "csv-empty": (
        text("bad.csv", ""),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "empty"],
    ),
    "csv-header-only": (
        text("bad.csv", "view,frame,point,x,y\n"),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "no data rows"],
    ),
    "csv-missing-column": (
        text("bad.csv", "view,frame,point,x\ncam1,0,a,1.0\n"),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "y", "missing column"],
    ),
    "csv-non-numeric": (
        edited_csv(lambda ls: ls[:3] + [ls[3].replace(ls[3].split(",")[3], "abc")] + ls[4:]),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "line 4", "column `x`", "'abc'"],
    ),
    "csv-non-finite": (
        edited_csv(lambda ls: ls[:5] + [ls[5].replace(ls[5].split(",")[4], "inf")] + ls[6:]),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "line 6", "finite", "'inf'"],
    ),
    "csv-ragged-row": (
        edited_csv(lambda ls: ls[:7] + [ls[7].rsplit(",", 2)[0]] + ls[8:]),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "line 8", "expected 6", "got 4"],
    ),
    "csv-conflicting-duplicate": (
        edited_csv(lambda ls: ls + [ls[1].replace(ls[1].split(",")[3], "999.0")]),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "conflicting duplicate", "line 2"],
    ),
    "csv-binary-garbage": (
        text("bad.csv", bytes(range(256)) * 4),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "binary"],
    ),
    "csv-frame-not-integer": (
        edited_csv(lambda ls: ls[:2] + [ls[2].replace(",0,", ",0.5,", 1)] + ls[3:]),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "line 3", "integer frame"],
    ),
    "csv-confidence-out-of-range": (
        edited_csv(lambda ls: ls[:2] + [ls[2].rsplit(",", 1)[0] + ",1.7"] + ls[3:]),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "[0, 1]", "1.7"],
    ),
    "csv-does-not-exist": (
        nothing,
        ["reconstruct", "missing.csv", "-o", "out"],
        ["missing.csv", "no such file"],
    ),
    "csv-is-a-directory": (
        directory_as_file("folder.csv"),
        ["reconstruct", "folder.csv", "-o", "out"],
        ["folder.csv", "folder"],
    ),
    "csv-unreadable": (
        unreadable,
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "permission denied"],
    ),
    "csv-single-view": (
        edited_csv(lambda ls: [line for line in ls if not line.startswith(("cam2", "cam3"))]),
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "2 views"],
    ),
    "csv-too-few-points": (
        few_points,
        ["reconstruct", "bad.csv", "-o", "out"],
        ["bad.csv", "at least 4 points"],
    ),
    "csv-all-below-min-confidence": (
        low_confidence,
        ["reconstruct", "bad.csv", "--min-confidence", "0.5", "-o", "out"],
        ["bad.csv", "--min-confidence", "0.5"],
    ),
    "csv-misspelled-confidence": (
        edited_csv(lambda ls: [ls[0].replace("confidence", "Confidance")] + ls[1:]),
        ["reconstruct", "bad.csv", "--min-confidence", "0.3", "-o", "out"],
        ["bad.csv", "`confidance`", "did you mean `confidence`"],
    ),
    # OpenPose
    "openpose-truncated-json": (
        truncated_json,
        ["reconstruct", "op", "-o", "out"],
        ["cam1_000000000002_keypoints.json", "not valid JSON"],
    ),
    "openpose-wrong-schema": (
        text("op/cam1_json/cam1_000000000000_keypoints.json", '{"persons": 3}'),
        ["reconstruct", "op", "-o", "out"],
        ["cam1_000000000000_keypoints.json", "`people`"],
    ),
    "openpose-values-not-triples": (
        with_openpose(values=[1.0, 2.0, 0.5, 3.0]),
        ["reconstruct", "op", "-o", "out"],
        ["keypoints.json", "multiple of 3"],
    ),
    "openpose-unknown-keypoint-count": (
        with_openpose(values=[1.0, 2.0, 0.5] * 7),
        ["reconstruct", "op", "-o", "out"],
        ["7", "keypoints per person"],
    ),
    "openpose-folders-with-no-frames": (
        empty_cameras,
        ["reconstruct", "op", "-o", "out"],
        ["op", "no .json file"],
    ),
    "openpose-camera-without-detections": (
        no_detections_in_one_camera,
        ["reconstruct", "op", "-o", "out"],
        ["cam2", "no detections"],
    ),
    "openpose-single-view": (
        with_openpose(views=1),
        ["reconstruct", "op", "-o", "out"],
        ["op", "at least 2 views"],
    ),
    "openpose-unknown-keypoint-set": (
        with_openpose(),
        ["reconstruct", "op", "--keypoints", "BODY_99", "-o", "out"],
        ["BODY_99", "BODY_25"],
    ),
    # NPZ
    "npz-without-tracks": (
        npz(points=np.zeros((3, 4))),
        ["reconstruct", "bad.npz", "-o", "out"],
        ["bad.npz", "tracks"],
    ),
    "npz-wrong-shape": (
        npz(tracks=np.zeros((3, 4, 2))),
        ["reconstruct", "bad.npz", "-o", "out"],
        ["bad.npz", "shape", "(3, 4, 2)"],
    ),
    "npz-corrupt": (
        text("bad.npz", b"PK\x03\x04 not really a zip"),
        ["reconstruct", "bad.npz", "-o", "out"],
        ["bad.npz", "cannot read the archive"],
    ),
    # other tools' files
    "deeplabcut-header-only": (
        text("cam1.csv", "scorer,s,s,s\nbodyparts,a,a,a\ncoords,x,y,likelihood\n"),
        ["reconstruct", "cam1.csv", "-o", "out"],
        ["cam1.csv", "no data rows"],
    ),
    "sleap-not-hdf5": (
        text("cam1.h5", "not hdf5"),
        ["reconstruct", "cam1.h5", "-o", "out"],
        ["cam1.h5", "not an HDF5 file"],
    ),
    "label3d-not-matlab": (
        text("labels.mat", "not a MATLAB file"),
        ["reconstruct", "labels.mat", "-o", "out"],
        ["labels.mat", "Label3D"],
    ),
    "deepfly3d-not-pickle": (
        text("df3d_result.pkl", "not a pickle"),
        ["reconstruct", "df3d_result.pkl", "-o", "out"],
        ["df3d_result.pkl", "cannot be read as a pickle", "DeepFly3D"],
    ),
    "trc-truncated": (
        text("p.trc", "PathFileType\t4\t(X/Y/Z)\tp.trc\nDataRate\n"),
        ["convert", "p.trc", "q.csv"],
        ["p.trc", "cut short"],
    ),
    "c3d-garbage": (
        text("p.c3d", b"\x00" * 600),
        ["convert", "p.c3d", "q.csv"],
        ["p.c3d", "not a C3D file"],
    ),
    "convert-unknown-suffix": (
        nothing,
        ["convert", "good.csv", "out.xyz"],
        ["out.xyz", "csv or npz"],
    ),
    # calibration files
    "calibration-not-toml": (
        bad_calibration("[cam_1\nname = 1"),
        ["reconstruct", "good.csv", "--calibration", "calib.toml", "-o", "out"],
        ["calib.toml", "TOML"],
    ),
    "calibration-missing-key": (
        bad_calibration('[cam_1]\nname = "a"\nsize = [640.0, 480.0]\n'),
        ["reconstruct", "good.csv", "--calibration", "calib.toml", "-o", "out"],
        ["calib.toml", "matrix"],
    ),
    "calibration-wrong-camera-count": (
        lambda folder, sim: calibration(folder / "calib.toml", n=2),
        ["reconstruct", "good.csv", "--calibration", "calib.toml", "-o", "out"],
        ["good.csv", "one calibrated camera per view"],
    ),
    "calibration-is-a-directory": (
        directory_as_file("calib.toml"),
        ["reconstruct", "good.csv", "--calibration", "calib.toml", "-o", "out"],
        ["calib.toml", "directory"],
    ),
    # options
    "unknown-camera-model": (
        nothing,
        ["reconstruct", "good.csv", "--camera", "fisheye", "-o", "out"],
        ["--camera", "fisheye", "weak-perspective"],
    ),
    "unknown-format": (
        nothing,
        ["reconstruct", "good.csv", "--format", "xls", "-o", "out"],
        ["--format", "xls", "openpose"],
    ),
    "min-confidence-above-one": (
        nothing,
        ["reconstruct", "good.csv", "--min-confidence", "1.5", "-o", "out"],
        ["--min-confidence", "1.5", "range"],
    ),
    "negative-fps": (
        nothing,
        ["reconstruct", "good.csv", "--fps", "-3", "-o", "out"],
        ["--fps", "-3", "positive frame rate"],
    ),
    "zero-image-size": (
        nothing,
        [
            "reconstruct",
            "good.csv",
            "--camera",
            "perspective",
            "--image-size",
            "0",
            "480",
            "-o",
            "out",
        ],
        ["--image-size", "range"],
    ),
    "negative-known-length": (
        nothing,
        ["reconstruct", "good.csv", "--known-length", "head", "neck", "-0.3", "-o", "out"],
        ["--known-length", "above 0"],
    ),
    "zero-subject-height": (
        nothing,
        ["reconstruct", "good.csv", "--subject-height", "0", "-o", "out"],
        ["--subject-height", "above 0"],
    ),
    "unknown-point-in-known-length": (
        nothing,
        ["reconstruct", "good.csv", "--known-length", "head", "tail", "0.3", "-o", "out"],
        ["'tail'", "head"],
    ),
    "cutoff-without-filter": (
        nothing,
        ["reconstruct", "good.csv", "--cutoff", "6", "-o", "out"],
        ["--cutoff", "butterworth"],
    ),
    "butterworth-without-cutoff": (
        nothing,
        ["reconstruct", "good.csv", "--filter", "butterworth", "-o", "out"],
        ["--cutoff", "needs --cutoff"],
    ),
    "output-is-a-file": (
        text("out", "a file"),
        ["reconstruct", "good.csv", "-o", "out"],
        ["out", "is a file"],
    ),
    "evaluate-without-calibration": (
        valid_output_folder,
        ["evaluate", "result", "--reference-calibration", "good.toml"],
        ["calibration.toml", "not found"],
    ),
    "evaluate-missing-reference": (
        calibrated_output_folder,
        ["evaluate", "result", "--reference-calibration", "missing.toml"],
        ["missing.toml", "no such file"],
    ),
}


def test_the_corpus_is_large_enough():
    assert len(CASES) >= 40


@pytest.mark.parametrize("case", sorted(CASES))
def test_broken_input_is_refused_cleanly(case, sit, tmp_path, monkeypatch, capsys):
    setup, arguments, phrases = CASES[case]
    if case == "csv-unreadable" and hasattr(os, "geteuid") and os.geteuid() == 0:
        pytest.skip("running as root: every file is readable")
    (tmp_path / "good.csv").write_text(csv_text(sim=sit, frames=10))
    calibration(tmp_path / "good.toml")
    setup(tmp_path, sit)
    before = tree(tmp_path)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        main(arguments)
    captured = capsys.readouterr()
    assert exit_info.value.code == 2, captured.err
    assert "Traceback" not in captured.err
    lines = captured.err.strip().splitlines()
    assert 1 <= len(lines) <= 2, captured.err  # the error, perhaps after one warning
    assert lines[-1].startswith("mvfactor: error:"), captured.err
    for phrase in phrases:
        assert phrase in captured.err, (phrase, captured.err)
    assert tree(tmp_path) == before  # nothing written, nothing left half-written
