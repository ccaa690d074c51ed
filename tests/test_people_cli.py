"""`mvfactor reconstruct --people all`: every person, from the files to the outputs.

Expectations: the simulator's truth of who is who, each person reconstructed alone from
its own true detections (the issue's "within 1.2x of that person alone"), and on the
Pose2Sim demo Pose2Sim's own association (its ``pose-associated`` folders) of the raw
``pose`` folders.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from helpers import assert_user_error, run
from mvfactor import reconstruct
from mvfactor.alignment import align_similarity
from mvfactor.io import read_points3d
from mvfactor.metrics import point_error

TRIAL = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"


@pytest.fixture(scope="module")
def two_people(tmp_path_factory):
    """Two people walking through each other's sight lines, as a movement NetCDF."""
    from mvfactor.io.movement import write_movement
    from mvfactor.simulate_lab import simulate_people

    # 16 m away (focal doubled): the default weak-perspective model fits people walking
    # +-1.5 m there (bench_people measured it mixing them up at 8 m; perspective for that)
    sim = simulate_people(2, n_frames=120, distance=16.0, focal=2800.0, seed=1)
    folder = tmp_path_factory.mktemp("two")
    write_movement(folder / "two.nc", sim.detections)
    out = folder / "out"
    done = run(
        folder, "reconstruct", "two.nc", "-o", str(out), "--people", "all",
        "--output-format", "npz", "--output-format", "nc",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return sim, out, done


def test_every_person_comes_out_with_a_person_column(two_people):
    sim, out, done = two_people
    assert "People: 2 found" in done.stdout
    header = (out / "points3d.csv").read_text().splitlines()[0]
    assert header == "person,frame,point,x,y,z,sigma"
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(summary["people"]) == ["1", "2"]
    assert summary["input"]["people"] == "all"
    assert summary["association"]["n_people"] == 2
    for person in ("1", "2"):
        assert summary["people"][person]["n_frames"] == 120  # both stay the whole time


def placed_people(estimate, truth, order):
    """One similarity for all people: ``estimate`` (T, P, K, 3) onto ``truth[:, order]``.

    No reflection: the result's handedness is the body's (``world.handedness``), which a
    reflection would hide. Returns the (P, P) mean distance of every output person to
    every true person after that one similarity.
    """
    n_frames, n_people = estimate.shape[:2]
    transform = align_similarity(
        estimate.reshape(n_frames, -1, 3), truth[:, list(order)].reshape(n_frames, -1, 3)
    )
    moved = transform(estimate.reshape(n_frames, -1, 3)).reshape(estimate.shape)
    return np.array(
        [
            [
                np.nanmean(np.linalg.norm(moved[:, i] - truth[:, p], axis=-1))
                for p in range(n_people)
            ]
            for i in range(n_people)
        ]
    )


def test_each_person_is_one_true_person_as_the_true_association_gives(two_people):
    """Each output person is a different true person (an assignment), placed by one
    similarity for both people (no reflection: the body's handedness decides the mirror)
    and as close as the same reconstruction of the simulator's own association.
    Measured: 39 and 44 mm (the true association: 40 and 46 mm), the other pairing
    0.76-1.26 m off. (The default affine model fits two people metres apart less well
    than one: each person alone, 15-17 mm; bench_people measures the perspective model.)
    """
    sim, out, _ = two_people
    summary = json.loads((out / "summary.json").read_text())
    assert summary["world"]["handedness"]["determined"] is True
    points = read_points3d(out / "points3d.csv")
    n_frames, n_people, n_keypoints = sim.points3d.shape[1], 2, sim.points3d.shape[2]
    ours = points.xyz.reshape(n_frames, n_people, n_keypoints, 3)
    truth = np.moveaxis(sim.points3d, 0, 1)  # (T, P, K, 3)
    # the similarity of the pairing that fits best, then who is whom under it
    orders = list(itertools.permutations(range(n_people)))
    fits = [placed_people(ours, truth, order) for order in orders]
    best = int(
        np.argmin([np.mean(c[np.arange(n_people), o]) for c, o in zip(fits, orders, strict=True)])
    )
    cost = fits[best]
    rows, cols = linear_sum_assignment(cost)
    assert tuple(cols) == orders[best]  # one true person each, the pairing fitted
    mine = cost[rows, cols]
    # the other pairings are metres off: no doubt who is who
    other = np.ones(cost.shape, dtype=bool)
    other[rows, cols] = False
    assert cost[other].min() > 5 * mine.max()
    true_association = np.concatenate([sim.person_tracks(p).xy for p in range(2)], axis=2)
    together = reconstruct(true_association).points3d.reshape(ours.shape)
    reference = np.diag(placed_people(together, truth, range(n_people)))
    # 0.97x measured; 5% for the detections a gate leaves out
    for k, who in enumerate(cols):
        assert mine[k] <= 1.05 * reference[who]
    assert mine.max() < 0.06  # metres (44 mm measured; the people 16 m away)


def test_the_exports_have_a_person_axis(two_people):
    sim, out, _ = two_people
    archive = np.load(out / "points3d.npz")
    assert archive["points3d"].shape == (120, 2, sim.points3d.shape[2], 3)
    assert list(archive["individuals"]) == ["person1", "person2"]
    xarray = pytest.importorskip("xarray")
    with xarray.open_dataset(out / "points3d.nc") as dataset:
        assert list(dataset["individual"].values) == ["person1", "person2"]


def test_one_subject_options_are_refused_with_people_all(two_people, tmp_path):
    _, out, _ = two_people
    nc = out.parent / "two.nc"
    done = run(tmp_path, "reconstruct", str(nc), "-o", "x", "--people", "all", "--person", "1")
    assert_user_error(done, "--person and --individual choose one subject")
    assert not (tmp_path / "x").exists()


def test_the_raw_pose2sim_folders_give_pose2sims_association(shared_data, tmp_path):
    """Raw OpenPose output (a bystander in cam01 and cam02, 1-3 people per frame) with
    --people all against Pose2Sim's own association of it, reconstructed as one subject."""
    trial = shared_data / TRIAL
    both = {}
    for name, extra in (("pose", ["--people", "all"]), ("pose-associated", [])):
        done = run(
            tmp_path, "reconstruct", str(trial / name), "-o", name, "--min-confidence", "0.3",
            *extra,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        both[name] = read_points3d(tmp_path / name / "points3d.csv")
    people, associated = both["pose"], both["pose-associated"]
    # the bystander is seen by two cameras only: not a person by the default rule (3 views)
    assert all(label.startswith("1:") for label in people.points)
    assert [label[2:] for label in people.points] == list(associated.points)
    distance = np.linalg.norm(people.xyz - associated.xyz, axis=-1)
    # the same person: the gross outlier views --people all leaves out (and cam01 frame
    # 37, where OpenPose split the subject in two and ours keeps both parts) move the
    # points by a few millimetres (3.6 mm median measured), never by a person's width
    assert np.nanmedian(distance) < 0.006
    assert np.nanpercentile(distance, 99) < 0.1
    # and the people path is as close to Pose2Sim's own triangulation (44.9 against
    # 45.0 mm measured, the default affine model)
    reference = read_points3d(trial / "pose-3d" / "S00_P00_T01_BalancingTrial_0-100.trc")
    index = [associated.points.index(name) for name in reference.points]
    ours = point_error(people.xyz[:, index], reference.xyz, allow_reflection=True).mean
    theirs = point_error(associated.xyz[:, index], reference.xyz, allow_reflection=True).mean
    assert ours <= 1.02 * theirs
    assert (
        np.isfinite(people.xyz[:, index, 0]).sum()
        >= 0.99 * np.isfinite(associated.xyz[:, index, 0]).sum()
    )


def test_evaluate_compares_the_cameras_of_several_people(two_people, tmp_path):
    """With the true cameras given, --people all associates with them, and evaluate
    compares cameras only: whose detection is whose is not in the folder. A round trip
    (the cameras are the reference's own), then what evaluate must see: a reference whose
    focal lengths are 2% longer (every camera -1.96% = 1/1.02 - 1), and the poses that
    the two people determine with the intrinsics known (--intrinsics), against the
    simulator's cameras (measured: 0.03 deg, 8-9 mm, the people 16 m away; K exactly the
    file's). The accuracy of self-calibrated cameras of several people against a wand
    calibration is test_people_pose2sim's."""
    from mvfactor.io.calibration import write_calibration

    sim, out, _ = two_people
    truth = tmp_path / "truth.toml"
    write_calibration(truth, sim.cameras)
    result = tmp_path / "given"
    done = run(
        tmp_path, "reconstruct", str(out.parent / "two.nc"), "-o", str(result),
        "--people", "all", "--calibration", str(truth),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "People: 2 found" in done.stdout
    evaluated = run(tmp_path, "evaluate", str(result), "--reference-calibration", str(truth))
    assert evaluated.returncode == 0, evaluated.stderr
    assert "3-D: not compared (a result of several people" in evaluated.stdout
    report = json.loads((result / "evaluation.json").read_text())
    assert report["reference_points"] is None
    # the cameras are the reference's own: nothing off but rounding
    assert report["cameras"]["summary"]["max_orientation_error_deg"] < 1e-6
    # a reference that differs by a known amount is seen to differ by it
    longer = tmp_path / "longer.toml"
    write_calibration(
        longer, [replace(c, matrix=c.matrix * [[1.02], [1.02], [1]]) for c in sim.cameras]
    )
    evaluated = run(tmp_path, "evaluate", str(result), "--reference-calibration", str(longer))
    assert evaluated.returncode == 0, evaluated.stderr
    cameras = json.loads((result / "evaluation.json").read_text())["cameras"]["cameras"]
    for camera in cameras:
        assert camera["focal_error_percent"] == pytest.approx(100 * (1 / 1.02 - 1), abs=1e-6)
        assert camera["orientation_error_deg"] < 1e-6
    # the poses the people determine, the intrinsics known: against the truth
    posed = tmp_path / "posed"
    done = run(
        tmp_path, "reconstruct", str(out.parent / "two.nc"), "-o", str(posed),
        "--people", "all", "--camera", "perspective", "--intrinsics", str(truth),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    evaluated = run(tmp_path, "evaluate", str(posed), "--reference-calibration", str(truth))
    assert evaluated.returncode == 0, evaluated.stderr
    cameras = json.loads((posed / "evaluation.json").read_text())["cameras"]["cameras"]
    assert len(cameras) == 4
    for camera in cameras:
        assert camera["focal_error_percent"] == 0.0  # the file's (round trip)
        assert camera["orientation_error_deg"] < 0.15  # degrees; 0.03 measured
        assert camera["centre_error"] < 0.03  # metres; 8-9 mm measured, 16 m away
        assert camera["orientation_error_deg"] > 0.0  # estimated, not the reference's


@pytest.mark.parametrize("option", [("--sync", "auto"), ("--fps", "cam1=30")])
def test_sync_auto_is_refused_with_people_all(two_people, tmp_path, option):
    """--sync auto (and per-camera frame rates) with --people all: refused, one line, exit
    2, no output folder."""
    _, out, _ = two_people
    nc = out.parent / "two.nc"
    done = run(tmp_path, "reconstruct", str(nc), "-o", "x", "--people", "all", *option)
    assert_user_error(
        done,
        "--sync auto and --fps VIEW=HZ: not with --people all yet",
        "give the offsets by hand (--frame-offset VIEW=N)",
    )
    assert not (tmp_path / "x").exists()
