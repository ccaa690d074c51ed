"""The mirror of affine cameras, resolved from the body's handedness (issue 22, item 1).

The simulator's truth is right-handed (Z up, X forward, Y to the subject's left); each
real recording's reference is established right-handed independently of the cue: its own
calibration (proper rotations, positive focal lengths, pixels x right and y down) projects
it onto the detections. The handedness chosen is then judged by the best alignment with
the reference: without a reflection it must fit far better than with one.
"""

from __future__ import annotations

import pickle
import warnings
from dataclasses import replace

import numpy as np
import pytest

from mvfactor import reconstruct, simulate, to_world
from mvfactor.alignment import SimilarityTransform, align_similarity
from mvfactor.errors import DegenerateDataWarning
from mvfactor.handedness import body_handedness
from mvfactor.io import read_tracks
from mvfactor.io.calibration import read_calibration
from mvfactor.io.trc import read_trc
from mvfactor.skeletons import mirror_pairs
from mvfactor.world import transform_camera

REFLECT = np.diag([1.0, 1.0, -1.0])


def mirrored(result):
    """The other affine solution: points and cameras reflected (the same images)."""
    mirror = SimilarityTransform(1.0, REFLECT, np.zeros(3))
    return replace(
        result,
        points3d=result.points3d @ REFLECT,
        cameras=tuple(transform_camera(c, mirror) for c in result.cameras),
    )


def alignment_errors(estimate, reference):
    """Mean distance after the best similarity: (rotation only, forced reflection)."""
    proper = align_similarity(estimate, reference)
    reflected = align_similarity(estimate @ REFLECT, reference)
    return (
        float(np.nanmean(np.linalg.norm(proper(estimate) - reference, axis=-1))),
        float(np.nanmean(np.linalg.norm(reflected(estimate @ REFLECT) - reference, axis=-1))),
    )


@pytest.mark.parametrize("up_axis", ["y", "z"])  # both world frames right-handed
@pytest.mark.parametrize("motion", ["walk", "sit-stand"])
@pytest.mark.parametrize("flip", [False, True])
def test_the_simulated_body_comes_out_right_handed_from_either_mirror_image(motion, flip, up_axis):
    sim = simulate(motion, n_views=3, noise_px=1.0, seed=0)
    result = reconstruct(sim.tracks)
    if flip:
        result = mirrored(result)
        np.testing.assert_allclose(result.reproject(), reconstruct(sim.tracks).reproject())
    world = to_world(result, up_axis=up_axis)
    proper, reflected = alignment_errors(world.points3d, sim.points3d)
    assert proper < 0.05 * reflected  # the truth's handedness, whichever image came in
    handedness = world.world["handedness"]
    assert handedness["determined"] and handedness["reflected"] == flip
    assert handedness["result"] == "the subject's handedness"
    assert any("resolved from the body's handedness" in a for a in world.ambiguities)
    # the world is right-handed: the cameras' axes still make rotations
    assert np.linalg.det(np.asarray(world.world["transform"]["rotation"])) == pytest.approx(
        -1.0 if flip else 1.0
    )


def test_the_truth_scores_right_handed_and_its_mirror_left_handed():
    sim = simulate("walk", n_views=3, seed=0)
    truth = body_handedness(sim.points3d, sim.tracks.points)
    mirror = body_handedness(sim.points3d * [1.0, -1.0, 1.0], sim.tracks.points)
    assert truth.sign == 1 and mirror.sign == -1
    assert truth.score > 0.8 and mirror.score < -0.8
    assert "bent knees" in " ".join(truth.cues)  # the simulator's joints have no face


def test_a_body_without_named_sides_is_not_resolved_and_says_so():
    sim = simulate("walk", n_views=3, noise_px=1.0, seed=0)
    tracks = replace(sim.tracks, points=tuple(f"p{k:02d}" for k in range(15)))
    with pytest.warns(DegenerateDataWarning, match="mirror image .left and right swapped"):
        world = to_world(reconstruct(tracks))
    handedness = world.world["handedness"]
    assert not handedness["resolved"] and not handedness["reflected"]
    assert handedness["reason"] == "no points are named left and right"
    assert any(a.startswith("mirror: NOT resolved") for a in world.ambiguities)


def test_resolve_false_keeps_the_factorization():
    sim = simulate("walk", n_views=3, noise_px=1.0, seed=0)
    result = mirrored(reconstruct(sim.tracks))
    world = to_world(result, resolve=False)
    assert "handedness" not in world.world
    proper, reflected = alignment_errors(world.points3d, sim.points3d)
    assert reflected < proper


def test_dannce_style_side_suffixes_pair():
    names = ["EarL", "EarR", "Snout", "HindpawL", "HindpawR", "Tail(base)"]
    assert mirror_pairs(names) == ((0, 1), (3, 4))


# ---------------------------------------------------------------- real recordings

DEMO = "pose2sim-demo"
BALANCING = f"{DEMO}/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
STATIC = f"{DEMO}/S00_P00_SingleParticipant/S00_P00_T00_StaticTrial"
TWO = f"{DEMO}/S00_P01_MultiParticipants/S00_P01_T02_Participants1-2"


def _pose2sim(data, trial, reference):
    tracks = read_tracks(data / trial / "pose-associated", person=0)
    trc = read_trc(data / trial / "pose-3d" / reference)
    return tracks, trc.xyz, trc.points, 0.3


def _sleap(data):
    import h5py

    folder = data / "sleap-anipose-mouse"
    cameras = ("back", "mid", "side", "top")
    tracks = read_tracks([folder / c / f"minimal_{c}_proofread.analysis.h5" for c in cameras])
    with h5py.File(folder / "points3d.h5") as file:
        reference = np.asarray(file["tracks"][:, 0], dtype=np.float64)
    return tracks, reference, tracks.points, 0.0


def _dannce(data, mouse):
    from scipy.io import loadmat

    folder = data / "dannce-mouse"
    names = loadmat(folder / "mouse22_skeleton.mat", simplify_cells=True)["joint_names"]
    names = tuple(str(n) for n in names)
    path = folder / f"{mouse}_label3d_dannce.mat"
    tracks = replace(read_tracks(path), points=names)
    labels = loadmat(path, simplify_cells=True)["labelData"][0]["data_3d"]
    return tracks, labels.reshape(-1, 22, 3), names, 0.0


def _fly(data):
    path = data / "deepfly3d-fly" / "df3d_result.pkl"
    tracks = read_tracks(path)
    with open(path, "rb") as file:
        reference = np.asarray(pickle.load(file, encoding="latin1")["points3d"], float)
    return tracks, reference, tracks.points, 0.0


RECORDINGS = {
    "pose2sim balancing": lambda d: _pose2sim(
        d, BALANCING, "S00_P00_T01_BalancingTrial_0-100.trc"
    ),
    "pose2sim static": lambda d: _pose2sim(d, STATIC, "S00_P00_T00_StaticTrial_0-12.trc"),
    "pose2sim two-person P1": lambda d: _pose2sim(
        d, TWO, "S00_P01_T02_Participants1-2_P1_0-100.trc"
    ),
    "sleap-anipose mouse": _sleap,
    "dannce mouse1": lambda d: _dannce(d, "mouse1"),
    "dannce mouse2": lambda d: _dannce(d, "mouse2"),
    "deepfly3d fly": _fly,
}


@pytest.mark.parametrize("name", list(RECORDINGS))
def test_the_handedness_chosen_is_the_references(shared_data, name):
    tracks, reference, reference_names, min_confidence = RECORDINGS[name](shared_data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the model's own warnings are not this test's
        world = to_world(reconstruct(tracks, min_confidence=min_confidence))
    index = {n: k for k, n in enumerate(world.points)}
    common = [n for n in reference_names if n in index]
    ours = world.points3d[:, [index[n] for n in common]]
    theirs = reference[:, [list(reference_names).index(n) for n in common]]
    n = min(len(ours), len(theirs))
    proper, reflected = alignment_errors(ours[:n], theirs[:n])
    assert world.world["handedness"]["determined"]
    # measured: rotation-only / reflected 0.045/0.408 m, 0.036/0.128 m, 0.009/0.111 m,
    # 4.1/16.7 mm, 2.4/38 mm, 2.5/33 mm, 0.074/0.91 (DeepFly3D units)
    assert proper < 0.5 * reflected, (proper, reflected)


def _median_reprojection(cameras, points3d, tracks):
    errors = [
        np.linalg.norm(camera.project(points3d) - xy, axis=-1)
        for camera, xy in zip(cameras, tracks.xy, strict=True)
    ]
    return float(np.nanmedian(np.concatenate([e.ravel() for e in errors])))


def _proper(cameras):
    for camera in cameras:
        assert np.linalg.det(camera.rotation_matrix) == pytest.approx(1.0)
        assert camera.matrix[0, 0] > 0 and camera.matrix[1, 1] > 0


def test_each_reference_is_in_a_right_handed_world(shared_data):
    """Proper cameras with positive focal lengths image the reference: not a mirror image."""
    from mvfactor.io.deepfly3d import read_deepfly3d_calibration
    from mvfactor.io.label3d import read_label3d_calibration

    qualisys = read_calibration(shared_data / DEMO / "S00_Calibration" / "Calib_qualisys.toml")
    _proper(qualisys)
    for trial, trc in (
        (BALANCING, "S00_P00_T01_BalancingTrial_0-100.trc"),
        (TWO, "S00_P01_T02_Participants1-2_P1_0-100.trc"),
    ):
        tracks, xyz, names, _ = _pose2sim(shared_data, trial, trc)
        tracks = tracks.with_min_confidence(0.3)
        keep = [tracks.points.index(n) for n in names]
        tracks = replace(tracks, xy=tracks.xy[:, :, keep], points=names, confidence=None)
        calib_frame = xyz[..., [2, 0, 1]]  # TRC Y-up -> the calibration's Z-up: cyclic
        assert _median_reprojection(qualisys, calib_frame, tracks) < 20.0  # px; 8-18 measured
        assert _median_reprojection(qualisys, calib_frame * [1, -1, 1], tracks) > 100.0
    tracks, reference, _, _ = _sleap(shared_data)
    cameras = read_calibration(shared_data / "sleap-anipose-mouse" / "calibration.toml")
    _proper(cameras)
    assert _median_reprojection(cameras, reference, tracks) < 10.0  # 6.2 px measured
    path = shared_data / "dannce-mouse" / "mouse1_label3d_dannce.mat"
    tracks, reference, _, _ = _dannce(shared_data, "mouse1")
    cameras = read_label3d_calibration(path, (1152, 1024))
    _proper(cameras)
    assert _median_reprojection(cameras, reference, tracks) < 1e-3  # exact labels
    tracks, reference, _, _ = _fly(shared_data)
    cameras = read_deepfly3d_calibration(shared_data / "deepfly3d-fly" / "df3d_result.pkl")
    _proper(cameras)
    assert _median_reprojection(cameras, reference, tracks) < 5.0  # 2.7-3.8 px, cam 3 48


def test_every_reference_has_its_own_handedness_by_its_names(shared_data):
    """The body cue on the references themselves (right-handed, above): all +1.

    The fly's says its keypoints 0-18 are its left side, as DeepFly3D's own skeleton
    ("visible_left", seen by its left_cameras 0-2) does.
    """
    for name, load in RECORDINGS.items():
        tracks, reference, names, _ = load(shared_data)
        up = None
        if name == "sleap-anipose mouse":  # no feet named: the cameras' up
            from mvfactor.world import down_from_cameras

            cameras = read_calibration(shared_data / "sleap-anipose-mouse" / "calibration.toml")
            up = -down_from_cameras(cameras)
        handedness = body_handedness(reference, names, up)
        assert handedness.sign == 1 and handedness.agreement == 1.0, name


def test_the_demo_trc_is_the_subject_not_its_mirror(shared_data, tmp_path):
    """The issue's command: the TRC matches Pose2Sim's without a reflection."""
    from mvfactor.cli import main

    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_info:
        main([
            "reconstruct", str(shared_data / BALANCING / "pose"), "--min-confidence", "0.3",
            "--fps", "60", "-o", str(out),
        ])  # fmt: skip
    assert exit_info.value.code == 0
    ours = read_trc(out / "points3d.trc")
    theirs = read_trc(shared_data / BALANCING / "pose-3d" / "S00_P00_T01_BalancingTrial_0-100.trc")
    index = {n: k for k, n in enumerate(ours.points)}
    a = ours.xyz[:, [index[n] for n in theirs.points]]
    proper, reflected = alignment_errors(a, theirs.xyz)
    assert proper < 0.06 and reflected > 0.3  # metres: 0.045 and 0.41 measured


def test_a_calibration_and_swapped_names_warn_that_the_body_disagrees(shared_data):
    tracks, _, _, _ = _pose2sim(shared_data, BALANCING, "S00_P00_T01_BalancingTrial_0-100.trc")
    swapped = tuple(
        {"L": "R", "R": "L"}.get(n[0], n[0]) + n[1:] if n[:1] in "LR" and n[1:2].isupper() else n
        for n in tracks.points
    )
    cameras = read_calibration(shared_data / DEMO / "S00_Calibration" / "Calib_qualisys.toml")
    honest = to_world(reconstruct(tracks, min_confidence=0.3, calibration=cameras), up="none")
    assert honest.world["handedness"]["agrees"] is True
    with pytest.warns(DegenerateDataWarning, match="comes out as its mirror image"):
        world = to_world(
            reconstruct(replace(tracks, points=swapped), min_confidence=0.3, calibration=cameras),
            up="none",
        )
    assert world.world["handedness"]["agrees"] is False
    assert any("DISAGREES" in a for a in world.ambiguities)


# ---------------------------------------------------------------- the report's words


def test_the_report_no_longer_says_kept_mirrored_of_a_right_handed_result():
    from mvfactor.report import mirror_rows

    calibration = {"mirror": {"kept": "mirrored", "cost_ratio": 4.37}}
    world = {"handedness": {"mirror": "fixed by perspective", "agrees": True}}
    ((name, text),) = mirror_rows(calibration, world)
    assert name == "Mirror test" and "kept mirrored" not in text
    assert "mirror image of the affine start" in text and "handedness agrees" in text
    world["handedness"]["agrees"] = False
    assert "DISAGREES" in mirror_rows(calibration, world)[0][1]


def test_the_report_says_how_an_affine_mirror_was_resolved(shared_data, tmp_path):
    from mvfactor.cli import main

    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_info:
        main([
            "reconstruct", str(shared_data / BALANCING / "pose-associated"), "--min-confidence",
            "0.3", "--report", "-o", str(out),
        ])  # fmt: skip
    assert exit_info.value.code == 0
    html = (out / "report.html").read_text()
    assert "reflected so that its left side is on its left" in html
    assert "the affine model misfits" in html and "--camera perspective" in html
