"""The command line, run in a subprocess so that exit codes and stderr are the real ones."""

import json
import os
import shutil
from concurrent.futures import ThreadPoolExecutor
from importlib.metadata import version

import numpy as np
import pytest

from helpers import assert_user_error, run, tree
from mvfactor import point_error, read_tracks, simulate
from mvfactor.io import read_points3d_csv, write_csv
from mvfactor.simulate import POINT_NAMES
from mvfactor.tracks import Tracks

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def csv_text(rows, header="view,frame,point,x,y"):
    return "\n".join([header, *(",".join(map(str, row)) for row in rows)]) + "\n"


def project_rows(points3d, cameras):
    """Rows (view, frame, point, x, y) of 3-D points through affine cameras (A, b)."""
    rows = []
    for view, (a, b) in cameras.items():
        for frame, points in enumerate(points3d):
            for name, point in points.items():
                x, y = np.asarray(a) @ point + np.asarray(b)
                rows.append((view, frame, name, repr(float(x)), repr(float(y))))
    return rows


# Hand-made data: six points in general position over two frames (integers), seen by
# three affine cameras looking along z, x and y. Their rows are orthogonal and of equal
# length within each camera (scales 10, 10 and 10 sqrt 2), so a weak-perspective
# reconstruction is exact.
POINTS = ("a", "b", "c", "d", "e", "f")
SOLID = [
    [(0, 0, 0), (2, 0, 0), (0, 2, 0), (0, 0, 2), (2, 2, 2), (1, 3, 2)],
    [(1, 0, 0), (3, 1, 0), (1, 2, 1), (0, 1, 2), (3, 2, 2), (2, 3, 3)],
]
SOLID = [dict(zip(POINTS, np.array(frame, dtype=float), strict=True)) for frame in SOLID]
CAMERAS = {
    "front": ([[10, 0, 0], [0, 10, 0]], [100, 100]),
    "side": ([[0, 0, 10], [0, 10, 0]], [300, 100]),
    "top": ([[10, 0, 10], [10, 0, -10]], [500, 100]),
}
# The same points squashed onto the plane z = 0.
PLANAR = [{k: v * [1.0, 1.0, 0.0] for k, v in frame.items()} for frame in SOLID]

GOOD = {"good.csv": csv_text(project_rows(SOLID, CAMERAS))}


def write_files(folder, files):
    for name, text in files.items():
        if name.endswith("/"):
            (folder / name).mkdir()
        else:
            (folder / name).write_text(text)


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """``mvfactor simulate`` output of the walk in 4 views, noise 0, per camera model."""
    made = {}

    def make(camera):
        if camera not in made:
            folder = tmp_path_factory.mktemp(f"simulate-{camera}")
            options = ["--motion", "walk", "--views", 4, "--noise", 0, "--camera", camera]
            process = run(folder, "simulate", "-o", "sim", *options)
            assert process.returncode == 0, process.stderr
            assert process.stderr == ""
            made[camera] = folder / "sim"
        return made[camera]

    return make


# ------------------------------------------------------------------------ end to end


@pytest.mark.parametrize("camera", ["weak-perspective", "orthographic"])
def test_simulate_writes_tracks_and_truth(simulated, camera):
    folder = simulated(camera)
    assert sorted(p.name for p in folder.iterdir()) == [
        "tracks.csv",
        "truth.csv",
        "truth_cameras.json",
    ]
    truth = simulate("walk", n_views=4, camera=camera)  # same arguments, same output
    assert (folder / "tracks.csv").read_text().splitlines()[0].startswith("view,frame,point,x,y")
    tracks = read_tracks(folder / "tracks.csv")
    assert tracks.views == ("cam1", "cam2", "cam3", "cam4") and tracks.points == POINT_NAMES
    np.testing.assert_array_equal(tracks.xy, truth.tracks.xy)  # full precision in the CSV
    points3d_file = read_points3d_csv(folder / "truth.csv")
    points3d, frames, points = points3d_file.xyz, points3d_file.frames, points3d_file.points
    assert points == POINT_NAMES
    np.testing.assert_array_equal(frames, np.arange(40))  # 4.0 s at 10 Hz
    np.testing.assert_array_equal(points3d, truth.points3d)  # full precision in the CSV
    cameras = json.loads((folder / "truth_cameras.json").read_text())
    assert [c["name"] for c in cameras["cameras"]] == ["cam1", "cam2", "cam3", "cam4"]
    assert {c["model"] for c in cameras["cameras"]} == {camera}


@pytest.mark.parametrize(
    ("camera", "algorithm"), [("weak-perspective", "S"), ("orthographic", "R")]
)
def test_reconstruct_end_to_end(simulated, tmp_path, camera, algorithm):
    shutil.copytree(simulated(camera), tmp_path / "sim")
    process = run(
        tmp_path,
        "reconstruct",
        "sim/tracks.csv",
        "-o",
        "out",
        "--algorithm",
        algorithm,
        "--camera",
        camera,
    )
    assert process.returncode == 0, process.stderr
    assert process.stderr == ""  # exact data: no warning
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == [
        "cameras.json",
        "points3d.csv",
        "summary.json",
    ]

    # Algorithm R's frames each have their own cameras: no sigma column for it
    sigma = ",sigma" if algorithm == "S" else ""
    assert (out / "points3d.csv").read_text().splitlines()[0] == "frame,point,x,y,z" + sigma
    estimate_file = read_points3d_csv(out / "points3d.csv")
    estimate, frames, points = estimate_file.xyz, estimate_file.frames, estimate_file.points
    truth_file = read_points3d_csv(tmp_path / "sim" / "truth.csv")
    truth, truth_frames, truth_points = truth_file.xyz, truth_file.frames, truth_file.points
    assert points == POINT_NAMES == truth_points
    np.testing.assert_array_equal(frames, truth_frames)
    error = point_error(estimate, truth, allow_reflection=True)
    # 1e-6: the data are exact and the CSV keeps full precision, so this is rounding only
    # (about 1e-13 here); the mirror is allowed because affine cameras cannot tell it
    assert error.relative < 1e-6
    assert np.isfinite(error.per_point).all()

    cameras = json.loads((out / "cameras.json").read_text())
    assert cameras["camera_model"] == camera
    assert [c["name"] for c in cameras["cameras"]] == ["cam1", "cam2", "cam3", "cam4"]
    assert all(len(c["projection"]) == 2 and len(c["offset"]) == 2 for c in cameras["cameras"])

    summary = json.loads((out / "summary.json").read_text())
    assert summary["algorithm"] == algorithm
    assert summary["camera_model"] == camera
    assert summary["views"] == ["cam1", "cam2", "cam3", "cam4"]
    assert summary["points"] == list(POINT_NAMES)
    assert (summary["n_views"], summary["n_frames"], summary["n_points"]) == (4, 40, 15)
    if algorithm == "S":
        sv = summary["singular_values"]
        assert len(sv) == 8  # min(2F, PT) = min(8, 600)
    else:
        sv = summary["singular_values_median_over_frames"]
        assert len(sv) == 8  # min(2F, P) = min(8, 15)
    assert sv == sorted(sv, reverse=True)
    # rank 3: 1e-6 is the package's rank tolerance; exact data leave the fourth singular
    # value at rounding level (about 1e-8 relative through S's Gram matrix), while the
    # third, the depth of a 3-D body, is far above it
    assert sv[3] < 1e-6 * sv[0] and sv[2] > 1e-3 * sv[0]
    errors = summary["reprojection_error_px"]
    assert list(errors) == ["cam1", "cam2", "cam3", "cam4"]
    for entry in errors.values():
        assert entry["n_observations"] == 40 * 15
        # 1e-4 px: exact data; S computes the residual of the complete points from its
        # Gram matrix, accurate to ~1e-8 of the image spread (hundreds of px): ~1e-6 px.
        # Any modelling error (0.1 px noise, a wrong camera) would be 1000 times larger.
        assert entry["rms"] < 1e-4
    assert summary["inputs"] == ["sim/tracks.csv"]


def test_reconstruct_hand_made_csv(tmp_path):
    write_files(tmp_path, GOOD)
    process = run(tmp_path, "reconstruct", "good.csv", "-o", "out")
    assert process.returncode == 0, process.stderr
    estimate_file = read_points3d_csv(tmp_path / "out" / "points3d.csv")
    estimate, frames, points = estimate_file.xyz, estimate_file.frames, estimate_file.points
    assert points == POINTS
    np.testing.assert_array_equal(frames, [0, 1])
    truth = np.array([[frame[p] for p in points] for frame in SOLID])
    # 1e-9: exact integer data, the reconstruction is exact up to rounding
    assert point_error(estimate, truth, allow_reflection=True).relative < 1e-9
    cameras = json.loads((tmp_path / "out" / "cameras.json").read_text())
    assert [c["name"] for c in cameras["cameras"]] == ["front", "side", "top"]
    scales = [c["scale"] for c in cameras["cameras"]]
    # the true scales are 10, 10, 10 sqrt 2: only their ratios are recoverable
    np.testing.assert_allclose(np.array(scales) / scales[0], [1, 1, np.sqrt(2)], rtol=1e-9)


def test_min_confidence_without_confidence_in_the_input_warns(tmp_path):
    write_files(tmp_path, GOOD)  # no confidence column
    process = run(tmp_path, "reconstruct", "good.csv", "--min-confidence", "0.3", "-o", "out")
    assert process.returncode == 0, process.stderr
    warning = [line for line in process.stderr.splitlines() if "min_confidence" in line]
    assert len(warning) == 1 and warning[0].startswith("mvfactor: warning:"), process.stderr
    assert "no confidence values" in warning[0]


def test_no_trc_or_c3d_in_arbitrary_units(tmp_path):
    """Points of no known body and no known length: no file a tool would read as metres."""
    write_files(tmp_path, GOOD)  # six points a-f: no known keypoint set
    process = run(tmp_path, "reconstruct", "good.csv", "--fps", "10", "-o", "out")
    assert process.returncode == 0, process.stderr
    assert not (tmp_path / "out" / "points3d.trc").exists()
    assert "Note: no points3d.trc: the scale is arbitrary: give --known-length" in process.stdout
    process = run(tmp_path, "reconstruct", "good.csv", "--fps", "10", "--output-format", "c3d",
                  "--output-format", "npz", "-o", "asked")  # fmt: skip
    assert process.returncode == 0, process.stderr
    assert "points3d.trc, points3d.c3d not written" in process.stderr  # asked for: a warning
    assert sorted(p.name for p in (tmp_path / "asked").iterdir()) == [
        "cameras.json", "points3d.csv", "points3d.npz", "summary.json"
    ]  # fmt: skip
    process = run(tmp_path, "reconstruct", "good.csv", "--fps", "10", "--known-length", "a",
                  "b", "0.3", "--output-format", "c3d", "-o", "metric")  # fmt: skip
    assert process.returncode == 0, process.stderr
    assert {"points3d.trc", "points3d.c3d"} <= {p.name for p in (tmp_path / "metric").iterdir()}


def test_reconstruct_npz_input(tmp_path):
    sim = simulate("sit-stand", n_views=3)
    np.savez(
        tmp_path / "recording.npz",
        tracks=sim.tracks.xy,
        views=np.array(["left", "centre", "right"]),
        points=np.array(POINT_NAMES),
    )
    process = run(tmp_path, "reconstruct", "recording.npz", "-o", "out")
    assert process.returncode == 0, process.stderr
    estimate_file = read_points3d_csv(tmp_path / "out" / "points3d.csv")
    estimate, frames, points = estimate_file.xyz, estimate_file.frames, estimate_file.points
    assert points == POINT_NAMES
    np.testing.assert_array_equal(frames, np.arange(65))  # 6.5 s at 10 Hz
    # 1e-6: exact data, full precision in the CSV: rounding only
    assert point_error(estimate, sim.points3d, allow_reflection=True).relative < 1e-6
    cameras = json.loads((tmp_path / "out" / "cameras.json").read_text())
    assert [c["name"] for c in cameras["cameras"]] == ["left", "centre", "right"]


# ---------------------------------------------------------------- version and help


def test_version(tmp_path):
    process = run(tmp_path, "--version")
    assert process.returncode == 0
    assert process.stdout.startswith(f"mvfactor {version('mvfactor')}")
    assert process.stderr == ""


@pytest.mark.parametrize("args", [["--help"], []], ids=["--help", "no-arguments"])
def test_help(tmp_path, args):
    process = run(tmp_path, *args)
    assert process.returncode == 0, process.stderr
    assert process.stdout.startswith("Usage: mvfactor")
    for command in ("demo", "reconstruct", "simulate"):
        assert command in process.stdout
    assert "Traceback" not in process.stderr
    assert tree(tmp_path) == []


# ------------------------------------------------------------------- user errors

ONE_VIEW = csv_text(project_rows(SOLID, {"front": CAMERAS["front"]}))
THREE_POINTS = csv_text(project_rows([{k: SOLID[0][k] for k in "abc"}], CAMERAS))  # 1 frame
TWO_VIEWS = csv_text(project_rows(SOLID, {k: CAMERAS[k] for k in ("front", "side")}))
PLANE = csv_text(project_rows(PLANAR, CAMERAS))

# name -> (files to write, arguments, phrases the one-line message must hold)
USER_ERRORS = {
    "missing-file": ({}, ["reconstruct", "missing.csv"], ["missing.csv", "no such file"]),
    "folder-with-csv-suffix": (
        {"tracks.csv/": None},
        ["reconstruct", "tracks.csv"],
        ["tracks.csv", "is a folder"],
    ),
    "folder": ({"recording/": None}, ["reconstruct", "recording"], ["recording", "OpenPose"]),
    "bad-header": (
        {"bad_header.csv": "view,frame,point,x\ncam1,0,a,1.5\n"},
        ["reconstruct", "bad_header.csv"],
        ["bad_header.csv", "missing column(s) `y`"],
    ),
    "non-numeric-x": (
        {"bad_x.csv": "view,frame,point,x,y\ncam1,0,a,1.5,2\ncam1,0,b,abc,2\n"},
        ["reconstruct", "bad_x.csv"],
        ["bad_x.csv", "line 3", "column `x`", "'abc'"],
    ),
    "one-view": (
        {"one_view.csv": ONE_VIEW},
        ["reconstruct", "one_view.csv"],
        ["at least 2 views, got 1"],
    ),
    "three-points": (
        {"three_points.csv": THREE_POINTS},
        ["reconstruct", "three_points.csv"],
        ["at least 4 points seen by every view, got 3"],
    ),
    "conflicting-duplicate": (
        {"dup.csv": "view,frame,point,x,y\ncam1,0,a,1,2\ncam2,0,a,5,6\ncam1,0,a,1,3\n"},
        ["reconstruct", "dup.csv"],
        ["dup.csv", "line 4", "conflicting duplicate of line 2"],
    ),
    "planar-points": ({"plane.csv": PLANE}, ["reconstruct", "plane.csv"], ["rank 2", "plane"]),
    "two-views": (
        {"two_views.csv": TWO_VIEWS},
        ["reconstruct", "two_views.csv"],
        ["at least 3 views, got 2"],
    ),
    # unknown option values, on a good input
    "image-size-three-numbers": (
        GOOD,
        [
            "reconstruct",
            "good.csv",
            "--camera",
            "perspective",
            "--image-size",
            "1088",
            "1920",
            "1088",
        ],
        ["1088", "--image-size takes two numbers", "repeat it"],
    ),  # fmt: skip
    "algorithm-Q": (
        GOOD,
        ["reconstruct", "good.csv", "--algorithm", "Q"],
        ["'--algorithm'", "'Q'"],
    ),
    "camera-fisheye": (
        GOOD,
        ["reconstruct", "good.csv", "--camera", "fisheye"],
        ["'--camera'", "'fisheye'", "weak-perspective"],
    ),
    "format-xml": (
        GOOD,
        ["reconstruct", "good.csv", "--format", "xml"],
        ["'--format'", "'xml'", "npz"],
    ),
    "min-confidence-2": (
        GOOD,
        ["reconstruct", "good.csv", "--min-confidence", "2"],
        ["'--min-confidence'", "not in the range"],
    ),
    "unknown-command": ({}, ["rebuild"], ["rebuild"]),
}
DATA_ERRORS = ["one-view", "three-points", "planar-points", "two-views"]


@pytest.fixture(scope="module")
def error_runs(tmp_path_factory):
    """Every case of USER_ERRORS in its own folder, run concurrently (they are independent).

    Returns case -> (folder, its files before the run, the completed process).
    """
    jobs = {}
    for case, (files, args, _) in USER_ERRORS.items():
        folder = tmp_path_factory.mktemp(case)
        write_files(folder, files)
        jobs[case] = (folder, tree(folder), args)
    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 1)) as pool:
        futures = {
            case: pool.submit(run, folder, *args, "-o", "out")
            for case, (folder, _, args) in jobs.items()
        }
        return {case: (*jobs[case][:2], future.result()) for case, future in futures.items()}


@pytest.mark.parametrize("case", list(USER_ERRORS))
def test_user_errors(error_runs, case):
    folder, before, process = error_runs[case]
    assert_user_error(process, *USER_ERRORS[case][2])
    assert process.stdout == ""
    assert tree(folder) == before  # no output folder, no stray (temporary) file


@pytest.mark.parametrize("case", DATA_ERRORS)
def test_data_errors_name_the_input_file(error_runs, case):
    input_name = USER_ERRORS[case][1][1]
    assert_user_error(error_runs[case][2], input_name)


def test_folder_input_is_read_as_openpose_and_its_lack_of_json_reported(error_runs):
    assert_user_error(error_runs["folder"][2], "no .json file", "folder")


# ------------------------------------------------------------------------- warnings


def test_warnings_are_one_line_each_on_stderr(tmp_path):
    # A body squashed into a plane, plus 0.2 px noise: rank 3 only through the noise,
    # so the third singular value is not clearly above the fourth.
    sim = simulate("walk", n_views=3, camera="orthographic")
    flat = sim.points3d.copy()
    flat[..., 1] = 0.0
    xy = np.stack([c.project(flat) for c in sim.cameras])
    xy += np.random.default_rng(0).normal(scale=0.2, size=xy.shape)
    write_csv(tmp_path / "flat.csv", Tracks(xy, views=sim.tracks.views, points=POINT_NAMES))
    process = run(tmp_path, "reconstruct", "flat.csv", "-o", "out")
    assert "Traceback" not in process.stderr
    assert process.returncode == 0, process.stderr
    lines = process.stderr.splitlines()
    assert lines and all(line.startswith("mvfactor: warning: ") for line in lines), lines
    assert any("third singular value" in line for line in lines), lines
    assert (tmp_path / "out" / "points3d.csv").is_file()


# ----------------------------------------------------------------------------- demo


def test_every_command_names_its_output_the_same_way(tmp_path):
    """-o, --out FOLDER wherever a folder is written; report writes one file: -o, --output."""
    for command in ("demo", "reconstruct", "simulate", "plot"):
        process = run(tmp_path, command, "--help")
        assert "-o, --out DIRECTORY" in process.stdout, (command, process.stdout)
    assert "-o, --output FILE" in run(tmp_path, "report", "--help").stdout
    # the algorithms as the paper and the docs name them, in either case on input
    assert "--algorithm S|R" in run(tmp_path, "reconstruct", "--help").stdout
    write_files(tmp_path, GOOD)
    process = run(tmp_path, "reconstruct", "good.csv", "--algorithm", "r", "-o", "out")
    assert process.returncode == 0, process.stderr
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["algorithm"] == "R"


def test_demo(tmp_path):
    process = run(tmp_path, "demo", "-o", "d", "--repeats", 1)
    assert process.returncode == 0, process.stderr
    for text in ("Algorithm S", "Algorithm R", "6.150", "0.800"):  # the paper's Table 1
        assert text in process.stdout
    assert "Traceback" not in process.stderr
    pngs = sorted((tmp_path / "d").glob("*.png"))
    assert len(pngs) == 4
    for png in pngs:
        assert png.read_bytes()[:8] == PNG_SIGNATURE
    summary = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert set(summary["motions"]) == {"sit-stand", "walk"}
    for motion, entry in summary["motions"].items():
        s, r = entry["S"]["error_3d_mean_mm"], entry["R"]["error_3d_mean_mm"]
        assert s < r, motion  # the paper's claim: Algorithm S is more precise
        # 30 mm: with 1 px noise the errors are about 5-20 mm on a 1.7 m body
        assert s < 30 and r < 30, motion
        assert sorted(entry["figures"]) == sorted(p.name for p in pngs if motion in p.name)


def test_the_demo_says_why_its_times_and_e_p_maxima_differ_from_the_paper(tmp_path):
    """Issue 22: S/R 0.16 beside the paper's 7.69, and e_p maxima of 0.5-1.1, unexplained."""
    from mvfactor.measurement import image_centroids

    process = run(tmp_path, "demo", "-o", "d", "--repeats", 1)
    assert process.returncode == 0, process.stderr
    out = " ".join(process.stdout.split())
    assert "SparcStation 20" in out and "numpy's BLAS/LAPACK" in out and "Python" in out
    assert "the paper's Eq. 6-7" in out and "divides by the measured distance" in out
    summary = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert "not the algorithms" in summary["notes"]["timing"]
    for motion, entry in summary["motions"].items():
        sim = simulate(motion, n_views=3, noise_px=1.0, seed=0)  # the demo's simulation
        xy = sim.tracks.xy
        distance = np.linalg.norm(xy[0] - image_centroids(xy)[0], axis=-1)
        for algorithm in ("S", "R"):
            peak = entry[algorithm]["e_p_max_at"]
            frame = list(sim.tracks.frames).index(peak["frame"])
            at = distance[frame, sim.tracks.points.index(peak["point"])]
            # what the note claims: the maximum is at a point near the centroid
            assert peak["distance_px"] == pytest.approx(at)
            assert at < 0.1 * np.median(distance), (motion, algorithm, at)
            assert f"{peak['point']}, frame {peak['frame']}" in out


# ---------------------------------------------------------------------- determinism


def test_reconstruct_is_deterministic(tmp_path):
    sim = simulate("sit-stand", n_views=3, noise_px=1.0, dropout=0.05, seed=3)
    write_csv(tmp_path / "tracks.csv", sim.tracks)
    runs = {(algorithm, k): f"out-{algorithm}-{k}" for algorithm in ("S", "R") for k in (0, 1)}
    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 1)) as pool:
        futures = {
            key: pool.submit(
                run, tmp_path, "reconstruct", "tracks.csv", "-o", out, "--algorithm", key[0]
            )
            for key, out in runs.items()
        }
        for future in futures.values():
            assert future.result().returncode == 0, future.result().stderr
    for algorithm in ("S", "R"):
        first, second = (tmp_path / runs[(algorithm, k)] for k in (0, 1))
        for name in ("points3d.csv", "cameras.json", "summary.json"):
            content = (first / name).read_bytes()
            assert content == (second / name).read_bytes(), (algorithm, name)
            assert len(content) > 1000  # real content, not two empty files


def test_relative_and_absolute_inputs_together(shared_data, tmp_path):
    # os.path.commonpath refuses to compare them: it was a traceback, not a run
    mouse = shared_data / "sleap-anipose-mouse"
    files = [next((mouse / name).glob("*.analysis.h5")) for name in ("back", "mid", "side")]
    inputs = [os.path.relpath(files[0], tmp_path), *files[1:]]
    assert not os.path.isabs(inputs[0]) and os.path.isabs(inputs[1])
    process = run(tmp_path, "reconstruct", *inputs, "-o", tmp_path / "out")
    assert process.returncode == 0, process.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["views"] == [f"minimal_{n}_proofread" for n in ("back", "mid", "side")]


def test_input_label_is_the_common_folder():
    from pathlib import Path

    from mvfactor.io.multiview import input_label

    assert input_label(["a/b/x.csv", "a/b/y.csv"]) == Path("a/b")
    assert input_label(["a/x.csv"]) == Path("a/x.csv")
    mixed = input_label(["x.csv", os.path.abspath("y.csv")])
    assert mixed == Path(os.getcwd())  # both are in the working folder
