"""The command line with the other tools' formats: inputs, exports, convert, bad files."""

import json

import numpy as np
import pytest

from helpers import assert_user_error, run, tree
from mvfactor import point_error, simulate
from mvfactor.io import read_points3d, read_tracks, write_csv
from mvfactor.io.keypoints import KEYPOINT_SETS


def write_openpose(folder, tracks, names):
    """One sub-folder of OpenPose JSON per view, as OpenPose writes them (0, 0, 0 = missing)."""
    for v, view in enumerate(tracks.views):
        camera = folder / f"{view}_json"
        camera.mkdir(parents=True)
        for t, frame in enumerate(tracks.frames):
            values = []
            for p in range(len(names)):
                x, y = tracks.xy[v, t, p] if p < tracks.n_points else (np.nan, np.nan)
                values += [0.0, 0.0, 0.0] if np.isnan(x) else [float(x), float(y), 0.9]
            document = {
                "version": 1.3,
                "people": [{"person_id": [-1], "pose_keypoints_2d": values}],
            }
            (camera / f"{view}_{frame:012d}_keypoints.json").write_text(json.dumps(document))


@pytest.fixture(scope="module")
def walk():
    return simulate("walk", n_views=4, noise_px=0.0)


def test_openpose_folder_to_trc_and_exports(tmp_path, walk):
    # the simulator's 15 points stand in for the first 15 BODY_25 keypoints
    names = KEYPOINT_SETS["BODY_25"]
    write_openpose(tmp_path / "pose", walk.tracks, names)
    process = run(
        tmp_path,
        "reconstruct",
        "pose",
        "--keypoints",
        "BODY_25",
        "--fps",
        "10",
        "-o",
        "out",
        "--output-format",
        "c3d",
        "--output-format",
        "nc",
        "--output-format",
        "npz",
        "--up-axis",
        "z",
    )
    assert process.returncode == 0, process.stderr
    assert tree(tmp_path / "out") == sorted(
        [
            "cameras.json",
            "points3d.c3d",
            "points3d.csv",
            "points3d.nc",
            "points3d.npz",
            "points3d.trc",
            "summary.json",
        ]
    )
    trc = read_points3d(tmp_path / "out" / "points3d.trc")
    c3d = read_points3d(tmp_path / "out" / "points3d.c3d")
    csv = read_points3d(tmp_path / "out" / "points3d.csv")
    assert trc.points == names  # every keypoint, the 10 never seen as NaN
    assert csv.points == names[:15]  # the CSV has rows for reconstructed points only
    assert trc.fps == 10.0 and trc.xyz.shape == (40, 25, 3)
    assert np.isnan(trc.xyz[:, 15:]).all()
    npz = read_points3d(tmp_path / "out" / "points3d.npz")
    assert npz.points == names and npz.fps == 10.0
    np.testing.assert_array_equal(npz.xyz, trc.xyz)  # TRC and NPZ: full precision, same frame
    xr = pytest.importorskip("xarray")
    with xr.open_dataset(tmp_path / "out" / "points3d.nc") as nc:
        assert list(nc["keypoint"].values) == list(names)
        assert nc.attrs["fps"] == 10.0
        np.testing.assert_allclose(nc["time"].values, np.arange(40) / 10.0)
        position = nc["position"].transpose("time", "keypoint", "space", "individual").values
    np.testing.assert_array_equal(position[..., 0], trc.xyz)
    # the exports are the CSV turned level: the same shape as the truth (exact data)
    for exported in (trc, c3d, csv):
        error = point_error(exported.xyz[:, :15], walk.points3d, allow_reflection=True)
        assert error.relative < 1e-5  # C3D stores float32
    # --up-axis z: the simulator's world is Z up, so the exported vertical is its vertical
    # (up, not down: +1, not -1; a mirror in depth keeps the vertical)
    transform = point_error(trc.xyz[:, :15], walk.points3d, allow_reflection=True).transform
    np.testing.assert_allclose(transform.rotation[2, 2], 1.0, atol=1e-6)
    head, ankle = names.index("Nose"), names.index("LAnkle")  # the head, a foot
    assert (trc.xyz[:, head, 2] > trc.xyz[:, ankle, 2]).all()  # the head above the feet
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["world"]["up_axis"] == "z"
    # BODY_25 without a known length: metres from average adult proportions, said so; the
    # simulator's body is a 1.70 m adult of those proportions, in metres
    assert summary["world"]["scale"].startswith("assumed from average adult proportions")
    assert "Scale: assumed from average adult proportions, about ±10%" in process.stdout
    assert summary["exports"]["metric"] is True
    assert transform.scale == pytest.approx(1.0, rel=1e-5)


def test_per_camera_files_with_a_frame_offset(tmp_path, walk):
    # cam2 started two frames late: its own frame k is everybody else's frame k + 2
    files = []
    for v, view in enumerate(walk.tracks.views):
        rows = [
            "scorer," + ",".join(["s"] * 45),
            "bodyparts," + ",".join(p for name in walk.tracks.points for p in [name] * 3),
            "coords," + ",".join(["x", "y", "likelihood"] * 15),
        ]
        shift = 2 if view == "cam2" else 0
        for t in range(shift, walk.tracks.n_frames):
            xy = walk.tracks.xy[v, t]
            rows.append(
                f"{t - shift}," + ",".join(f"{float(x)!r},{float(y)!r},0.95" for x, y in xy)
            )
        path = tmp_path / f"{view}.csv"
        path.write_text("\n".join(rows) + "\n")
        files.append(path.name)
    process = run(tmp_path, "reconstruct", *files, "--frame-offset", "cam2=2", "-o", "out")
    assert process.returncode == 0, process.stderr
    csv = read_points3d(tmp_path / "out" / "points3d.csv")
    assert csv.frames.tolist() == list(range(2, 40))  # trimmed to the frames all views cover
    assert "mvfactor: warning:" in process.stderr and "trimmed" in process.stderr
    error = point_error(csv.xyz, walk.points3d[2:], allow_reflection=True)
    assert error.relative < 1e-9


def test_convert_tracks_and_points(tmp_path, walk):
    write_csv(tmp_path / "tracks.csv", walk.tracks)
    assert run(tmp_path, "convert", "tracks.csv", "tracks.npz").returncode == 0
    back = read_tracks(tmp_path / "tracks.npz")
    np.testing.assert_array_equal(back.xy, walk.tracks.xy)
    assert back.views == walk.tracks.views
    assert run(tmp_path, "reconstruct", "tracks.csv", "-o", "out").returncode == 0
    for target in ("p.trc", "p.c3d", "p.npz", "p.csv"):
        process = run(tmp_path, "convert", "out/points3d.csv", target, "--fps", "10")
        assert process.returncode == 0, process.stderr
    original = read_points3d(tmp_path / "out" / "points3d.csv")
    for name, tolerance in (("p.trc", 0.0), ("p.npz", 0.0), ("p.csv", 0.0), ("p.c3d", 1e-6)):
        converted = read_points3d(tmp_path / name)
        assert converted.points == original.points
        np.testing.assert_allclose(
            converted.xyz,
            original.xyz,
            rtol=tolerance,
            atol=tolerance * np.nanmax(np.abs(original.xyz)),
        )
    # a TRC back to CSV keeps the frame rate out (CSV has none) but every number
    assert run(tmp_path, "convert", "p.trc", "q.csv").returncode == 0
    np.testing.assert_array_equal(read_points3d(tmp_path / "q.csv").xyz, original.xyz)


BAD_FILES = {
    "openpose-bad-json": (
        {"pose/cam1_json/f_000000000000_keypoints.json": "{people: ["},
        ["reconstruct", "pose"],
        ["f_000000000000_keypoints.json"],
    ),
    "openpose-odd-values": (
        {
            "pose/cam1_json/f_000000000000_keypoints.json": json.dumps(
                {"people": [{"pose_keypoints_2d": [1.0, 2.0, 0.5, 4.0]}]}
            )
        },
        ["reconstruct", "pose"],
        ["f_000000000000_keypoints.json", "multiple of 3"],
    ),
    "openpose-wrong-schema": (
        {"pose/cam1_json/f_000000000000_keypoints.json": "[1, 2]"},
        ["reconstruct", "pose"],
        ["f_000000000000_keypoints.json"],
    ),
    "deeplabcut-missing-coords": (
        {"cam1.csv": "scorer,s,s\nbodyparts,a,a\n0,1,2\n"},
        ["reconstruct", "cam1.csv"],
        ["cam1.csv"],
    ),
    "sleap-not-hdf5": ({"cam1.h5": "not an hdf5 file"}, ["reconstruct", "cam1.h5"], ["cam1.h5"]),
    "movement-not-netcdf": ({"cam1.nc": "not netcdf"}, ["reconstruct", "cam1.nc"], ["cam1.nc"]),
    "trc-bad-header": ({"p.trc": "PathFileType\t4\n"}, ["convert", "p.trc", "q.csv"], ["p.trc"]),
    "c3d-garbage": ({"p.c3d": "garbage"}, ["convert", "p.c3d", "q.csv"], ["p.c3d"]),
    "unknown-frame-offset-view": (
        {},
        ["reconstruct", "tracks.csv", "--frame-offset", "nocam=1"],
        ["'nocam'", "cam1"],
    ),
    "frame-offset-syntax": (
        {},
        ["reconstruct", "tracks.csv", "--frame-offset", "cam1"],
        ["VIEW=N"],
    ),
    "person-on-csv": (
        {},
        ["reconstruct", "tracks.csv", "--person", "0"],
        ["--person", "openpose"],
    ),
    "trc-export-without-fps": (
        {},
        ["reconstruct", "tracks.csv", "--output-format", "c3d"],
        ["--fps"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_files_are_refused_cleanly(tmp_path, case, walk):
    files, args, phrases = BAD_FILES[case]
    tracks = walk.tracks
    from dataclasses import replace

    write_csv(tmp_path / "tracks.csv", replace(tracks, fps=None))
    for name, text in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    before = tree(tmp_path)
    process = (
        run(tmp_path, *args, "-o", "out") if args[0] == "reconstruct" else run(tmp_path, *args)
    )
    assert_user_error(process, *phrases)
    assert tree(tmp_path) == before  # nothing written


def test_fill_gaps_and_filter_on_the_command_line(tmp_path):
    sim = simulate("sit-stand", n_views=4, noise_px=1.0, seed=3)
    xy = sim.tracks.xy.copy()
    xy[:, 20:23, 5] = np.nan  # a 3-frame gap of one point in every view
    from dataclasses import replace

    write_csv(tmp_path / "tracks.csv", replace(sim.tracks, xy=xy, fps=None))
    process = run(
        tmp_path,
        "reconstruct",
        "tracks.csv",
        "-o",
        "out",
        "--fps",
        "10",
        "--fill-gaps",
        "3",
        "--filter",
        "butterworth",
        "--cutoff",
        "2",
    )
    assert process.returncode == 0, process.stderr
    csv = read_points3d(tmp_path / "out" / "points3d.csv")
    assert np.isfinite(csv.xyz[20:23, csv.points.index(sim.tracks.points[5])]).all()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["postprocessing"]["points_filled"] == 3
    assert summary["postprocessing"]["filter"]["cutoff_hz"] == 2.0
    # filled and smoothed, the trajectory is still the body's (within a few cm)
    error = point_error(csv.xyz, sim.points3d, allow_reflection=True)
    assert error.mean < 0.03
    process = run(tmp_path, "reconstruct", "tracks.csv", "-o", "out2", "--filter", "butterworth")
    assert_user_error(process, "--cutoff")


def test_units_mm_exports_millimetres(tmp_path, walk):
    from dataclasses import replace

    named = replace(walk.tracks, points=KEYPOINT_SETS["BODY_25"][:15])
    write_csv(tmp_path / "tracks.csv", named)
    for name, units in (("m", []), ("mm", ["--units", "mm"])):
        options = ["--fps", "10", "--known-length", "RHip", "RKnee", "0.43", *units]
        process = run(tmp_path, "reconstruct", "tracks.csv", *options, "--output-format", "c3d",
                      "-o", name)  # fmt: skip
        assert process.returncode == 0, process.stderr
    metres = read_points3d(tmp_path / "m" / "points3d.trc")
    millimetres = read_points3d(tmp_path / "mm" / "points3d.trc")
    assert (metres.units, millimetres.units) == ("m", "mm")
    np.testing.assert_allclose(millimetres.xyz, 1000.0 * metres.xyz, rtol=1e-12)
    c3d = read_points3d(tmp_path / "mm" / "points3d.c3d")
    assert c3d.units == "mm"
    np.testing.assert_allclose(c3d.xyz, millimetres.xyz, rtol=1e-6, atol=1e-3)  # float32
    # the CSV stays in metres: the unit of the reconstruction, whatever the exports
    csv = read_points3d(tmp_path / "mm" / "points3d.csv")
    np.testing.assert_allclose(csv.xyz, metres.xyz[:, : len(csv.points)], rtol=1e-12)
    hip_knee = np.linalg.norm(millimetres.xyz[:, 9] - millimetres.xyz[:, 10], axis=-1)
    assert hip_knee.mean() == pytest.approx(430.0, rel=1e-9)
