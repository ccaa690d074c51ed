"""Inputs given as one folder per camera (anipose's layout), and inputs that are not tracks.

Issue 22: anipose's ``session/back/ mid/ side/ top/``, each holding that camera's SLEAP
analysis file, was refused as "holds no .json file"; the cameras must be named after the
folders. A 3-D file given as input must say so, and a missing path be named once.
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import assert_user_error, run
from mvfactor.errors import InputError
from mvfactor.io import read_detections, read_tracks
from mvfactor.io.deeplabcut import read_deeplabcut
from mvfactor.io.sleap import read_sleap

h5py = pytest.importorskip("h5py")

CAMERAS = ("back", "mid", "side", "top")

# one camera's DeepLabCut analysis, as DeepLabCut writes it (see test_deeplabcut.py)
DLC = """\
scorer,DLC_resnet50_x,DLC_resnet50_x,DLC_resnet50_x,DLC_resnet50_x,DLC_resnet50_x,DLC_resnet50_x
bodyparts,snout,snout,snout,tail,tail,tail
coords,x,y,likelihood,x,y,likelihood
0,{a},55.0,0.9,88.0,40.0,0.5
1,102.0,56.0,0.8,87.0,41.0,1.0
2,103.0,57.0,0.7,86.0,42.0,0.6
"""


@pytest.fixture(scope="module")
def mouse(shared_data):
    return shared_data / "sleap-anipose-mouse"


def sleap_file(path, x0=0.0):
    """One camera's SLEAP analysis file: one track, two nodes, three frames (x = x0 + f)."""
    tracks = np.zeros((1, 2, 2, 3))
    tracks[0, 0] = x0 + np.arange(3)
    tracks[0, 1] = 50.0 + np.arange(3)
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as file:
        file["tracks"] = tracks
        file["node_names"] = [b"head", b"tail"]
        file["track_names"] = [b"mouse"]
    return path


def test_the_anipose_session_folder_is_read_camera_by_camera(mouse):
    files = [next((mouse / camera).glob("*.analysis.h5")) for camera in CAMERAS]
    expected = read_sleap(files)  # the files themselves, named after themselves
    assert expected.views[0] == "minimal_back_proofread"
    for given in ([mouse], [mouse / camera for camera in CAMERAS]):
        tracks = read_tracks(given)
        assert tracks.views == CAMERAS
        assert tracks.points == expected.points
        np.testing.assert_array_equal(tracks.xy, expected.xy)
        np.testing.assert_array_equal(tracks.frames, expected.frames)


def test_the_anipose_session_on_the_command_line(tmp_path, mouse):
    process = run(tmp_path, "reconstruct", mouse, "-o", "out")
    assert process.returncode == 0, process.stderr
    assert "back " in process.stdout and "top " in process.stdout, process.stdout
    process = run(mouse, "reconstruct", *CAMERAS, "-o", tmp_path / "four")
    assert process.returncode == 0, process.stderr
    assert (tmp_path / "four" / "points3d.csv").is_file()


def test_camera_folders_in_natural_order_named_after_the_folders(tmp_path):
    session = tmp_path / "session"
    sleap_file(session / "cam10" / "video10.analysis.h5", x0=10.0)
    sleap_file(session / "cam2" / "video2.analysis.h5", x0=2.0)
    (session / "videos").mkdir()  # no tracks file: not a camera
    (session / "calibration.toml").write_text("# anipose's\n")
    sleap_file(session / "points3d.h5")  # the session's own file: not a camera
    tracks = read_tracks(session)
    assert tracks.views == ("cam2", "cam10")
    np.testing.assert_array_equal(tracks.xy[:, 0, 0, 0], [2.0, 10.0])
    # the folder names are the cameras' names for every option that names a camera
    with pytest.warns(UserWarning, match="kept the 2 frames"):
        shifted = read_tracks(session, frame_offsets={"cam10": 1})
    np.testing.assert_array_equal(shifted.xy[:, 0, 0, 0], [3.0, 10.0])
    detections = read_detections([session / "cam2", session / "cam10"])
    assert detections.views == ("cam2", "cam10")


def test_deeplabcut_files_in_camera_folders(tmp_path):
    for camera, a in (("left", 101.0), ("right", 201.0)):
        folder = tmp_path / camera
        folder.mkdir()
        (folder / "videoDLC_resnet50_x.csv").write_text(DLC.format(a=a))
        (folder / "video.mp4").write_bytes(b"")  # not a tracks file
    tracks = read_tracks([tmp_path / "left", tmp_path / "right"])
    expected = read_deeplabcut(sorted(tmp_path.glob("*/*.csv")))
    assert tracks.views == ("left", "right")
    np.testing.assert_array_equal(tracks.xy, expected.xy)
    np.testing.assert_array_equal(tracks.xy[:, 0, 0, 0], [101.0, 201.0])


def test_a_camera_folder_of_several_tracks_files_is_refused_by_name(tmp_path):
    for camera in ("left", "right"):
        (tmp_path / camera).mkdir()
        (tmp_path / camera / "a.csv").write_text(DLC.format(a=1.0))
    (tmp_path / "right" / "b_filtered.csv").write_text(DLC.format(a=2.0))
    with pytest.raises(InputError, match=r"right: holds several tracks files \(a.csv, b_filt"):
        read_tracks([tmp_path / "left", tmp_path / "right"])
    (tmp_path / "right" / "b_filtered.csv").unlink()
    (tmp_path / "right" / "a.csv").unlink()
    with pytest.raises(InputError, match="right: holds no tracks file"):
        read_tracks([tmp_path / "left", tmp_path / "right"])


def test_a_folder_of_nothing_names_every_layout(tmp_path):
    (tmp_path / "empty").mkdir()
    process = run(tmp_path, "reconstruct", "empty", "-o", "out")
    assert_user_error(process, "empty: holds no .json file", "anipose's layout")
    assert process.stderr.count("empty:") == 1


@pytest.mark.parametrize("name", ["Vicon.c3d", "walk.trc"])
def test_a_3d_file_given_as_input_says_so(tmp_path, shared_data, name):
    if name.endswith(".c3d"):
        path = shared_data / "c3d-samples" / name
    else:
        from mvfactor import simulate
        from mvfactor.io import write_points3d
        from mvfactor.io.points3d import Points3D

        sim = simulate("walk", n_views=3, seed=0)
        path = tmp_path / name
        write_points3d(path, Points3D(sim.points3d, sim.tracks.frames, sim.tracks.points, 30.0))
    process = run(tmp_path, "reconstruct", path, "-o", "out")
    assert_user_error(process, f"{name}: is a 3-D file", "2-D tracks", "--reference-points")
    assert process.stderr.count(f"{name}:") == 1
    with pytest.raises(InputError, match="is a 3-D file") as caught:
        read_tracks(path)
    assert "--" not in str(caught.value)  # the Python caller is told in Python's terms


@pytest.mark.parametrize("given", [["T/poses"], ["T/poses", "T/other"]])
def test_a_missing_input_is_named_once(tmp_path, given):
    process = run(tmp_path, "reconstruct", *given, "-o", "out")
    assert process.returncode == 2
    assert process.stderr == "mvfactor: error: T/poses: no such file or folder.\n"
    process = run(tmp_path, "calibrate", *given, "-o", "out")
    assert process.stderr == "mvfactor: error: T/poses: no such file or folder.\n"


def test_an_option_of_another_format_is_named_as_the_caller_gives_it(tmp_path, mouse):
    """Issue 22: a Python caller is told `person`, the command line --person."""
    with pytest.raises(InputError, match=r"^`person` applies to openpose input, not to sleap"):
        read_tracks(mouse, person=0)
    process = run(tmp_path, "reconstruct", mouse, "--person", 0, "-o", "out")
    assert_user_error(process, "--person applies to openpose input, not to sleap")
    assert "`person`" not in process.stderr
