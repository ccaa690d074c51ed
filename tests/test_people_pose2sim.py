"""`--people all` on a real two-person recording: Pose2Sim's S00_P01_T02 trial.

Four Qualisys video cameras, 100 frames, raw OpenPose (cam01 and cam02 hold a third
detection in most frames; 477 keypoints of person 2 lie at x < 0 in cam01). The
expectations are independent of the code: Pose2Sim's own triangulation of each person
with the wand calibration (``pose-3d/*_P1_*.trc``, ``*_P2_*.trc``, metres, Y up), and
the wand calibration itself (``S00_Calibration/Calib_qualisys.toml``).

Each output person is matched to a different true person (an assignment on the
per-pair error, not an argmin per person), then one similarity common to all people
places everyone: their relative placement counts.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from helpers import run
from mvfactor.alignment import align_similarity
from mvfactor.io import read_points3d

TRIAL = "pose2sim-demo/S00_P01_MultiParticipants/S00_P01_T02_Participants1-2"
CALIBRATION = "pose2sim-demo/S00_Calibration/Calib_qualisys.toml"
COMMON = ("--format", "openpose", "--keypoints", "BODY_25B", "--people", "all")
COMMON += ("--min-confidence", "0.3", "--fps", "60")
MODELS = {
    "perspective": ("--camera", "perspective", "--image-size", "1088", "1920"),
    "default": (),
    "calibration": ("--calibration",),
}


def _reference(shared_data):  # type: ignore[no-untyped-def]
    """Pose2Sim's two people: (n_frames, 2, 21, 3) metres, and the marker names."""
    folder = shared_data / TRIAL / "pose-3d"
    people = [read_points3d(next(folder.glob(f"*_P{p}_0-100.trc"))) for p in (1, 2)]
    return np.stack([p.xyz for p in people], axis=1), people[0].points


def match_people(points, truth, names, mirror):  # type: ignore[no-untyped-def]
    """Assign output people to true people, one similarity for all; per-person figures.

    ``points`` a Points3D with "N:keypoint" labels; ``truth`` (T, P, M, 3). Returns
    ``(n_people, {true person: figures})``; figures: ``person`` (ours), ``returned``
    (of the truth's (frame, marker) pairs, those we give), ``mean`` (metres) and
    ``switched`` (frames whose centroid is nearer another true person's).
    """
    numbers = sorted({int(label.split(":")[0]) for label in points.points})
    ours = np.stack(
        [points.xyz[:, [points.points.index(f"{n}:{m}") for m in names]] for n in numbers],
        axis=1,
    )
    cost = np.full((len(numbers), truth.shape[1]), 1e9)
    for i in range(len(numbers)):
        for j in range(truth.shape[1]):
            if np.isfinite(ours[:, i, :, 0]).sum() >= 10:
                transform = align_similarity(ours[:, i], truth[:, j], allow_reflection=mirror)
                cost[i, j] = np.nanmean(
                    np.linalg.norm(transform(ours[:, i]) - truth[:, j], axis=-1)
                )
    rows, cols = linear_sum_assignment(cost)
    n_frames = truth.shape[0]
    transform = align_similarity(
        ours[:, rows].reshape(n_frames, -1, 3),
        truth[:, cols].reshape(n_frames, -1, 3),
        allow_reflection=mirror,
    )
    placed = transform(ours.reshape(n_frames, -1, 3)).reshape(ours.shape)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        centres = np.nanmean(truth, axis=2)  # (T, P, 3)
        figures = {}
        for i, j in zip(rows, cols, strict=True):
            distance = np.linalg.norm(placed[:, i] - truth[:, j], axis=-1)
            have = np.isfinite(truth[:, j, :, 0])
            centre = np.nanmean(placed[:, i], axis=1)
            nearest = np.argmin(np.linalg.norm(centre[:, None] - centres, axis=-1), axis=1)
            seen = np.isfinite(centre[:, 0])
            figures[int(j)] = {
                "person": numbers[i],
                "returned": float((np.isfinite(distance) & have).sum() / have.sum()),
                "mean": float(np.nanmean(distance)),
                "switched": int((nearest[seen] != j).sum()),
            }
    return len(numbers), figures


@pytest.fixture(scope="module")
def outputs(shared_data, tmp_path_factory):  # type: ignore[no-untyped-def]
    """Each camera model's run, made when a test first asks for it."""
    done = {}

    def get(model: str):  # type: ignore[no-untyped-def]
        if model not in done:
            folder = tmp_path_factory.mktemp(model)
            extra = MODELS[model]
            if model == "calibration":
                extra = (*extra, str(shared_data / CALIBRATION))
            process = run(folder, "reconstruct", shared_data / TRIAL / "pose", *COMMON,
                          *extra, "-o", "out")  # fmt: skip
            assert process.returncode == 0, process.stderr
            done[model] = (folder / "out", process)
        return done[model]

    return get


@pytest.mark.parametrize(
    ("model", "mean_mm"),
    # measured: 6.1 and 27.9 mm (perspective), 8.2 and 17.7 mm (the wand calibration)
    [("perspective", 30.0), ("calibration", 25.0)],
)
def test_both_people_are_pose2sims_two(shared_data, outputs, model, mean_mm) -> None:  # type: ignore[no-untyped-def]
    out, process = outputs(model)
    assert "People: 2 found (1 in 100 frames, 2 in 100 frames)" in process.stdout
    truth, names = _reference(shared_data)
    n_people, figures = match_people(read_points3d(out / "points3d.csv"), truth, names, False)
    assert n_people == 2  # no ghost; cam01's and cam02's third detection is no person
    assert sorted(figures) == [0, 1]
    for figure in figures.values():
        assert figure["returned"] >= 0.9
        assert figure["mean"] <= mean_mm / 1000
        assert figure["switched"] == 0


def test_the_default_affine_model_does_not_mix_them(shared_data, outputs) -> None:  # type: ignore[no-untyped-def]
    """The affine model separates the two (no switch), but it misfits people at 3.3-3.7 m
    and person 2, the nearer: its 3-D is worse (measured 25.8 and 64.2 mm) than with the
    perspective model (the model's limit, as for one subject: 42 mm on the demo)."""
    out, _ = outputs("default")
    truth, names = _reference(shared_data)
    n_people, figures = match_people(read_points3d(out / "points3d.csv"), truth, names, True)
    assert n_people == 2
    for figure in figures.values():
        assert figure["returned"] >= 0.9
        assert figure["switched"] == 0
        assert figure["mean"] <= 0.08


def test_the_default_affine_model_says_it_misfits_and_names_the_remedy(
    shared_data, outputs
) -> None:  # type: ignore[no-untyped-def]
    """Where the affine model cannot fit the two people (person 2, nearer the cameras,
    64 mm from Pose2Sim's 3-D against 28 mm with the perspective model) it says so: one
    warning naming ``--camera perspective``, and a claimed 3-D uncertainty of the same
    order as that error (median sigma 56 mm measured), not the perspective model's."""
    out, process = outputs("default")
    said = process.stdout + process.stderr
    assert "the affine camera model is the wrong one" in said
    assert "--camera perspective" in said
    truth, names = _reference(shared_data)
    _, figures = match_people(read_points3d(out / "points3d.csv"), truth, names, True)
    worst = max(figure["mean"] for figure in figures.values())
    assert worst > 0.03  # the 30 mm is not met by this model: say so
    summary = json.loads((out / "summary.json").read_text())
    assert summary["perspective_effects"]["term_rms_px"] >= 2.0  # the rule's threshold
    sigma = summary["points3d"]["uncertainty"]["median"]
    assert 0.5 * worst <= sigma <= 2.0 * worst


def test_keypoints_beyond_the_image_are_dropped_and_counted(outputs) -> None:  # type: ignore[no-untyped-def]
    out, _ = outputs("perspective")
    association = json.loads((out / "summary.json").read_text())["association"]
    # the data's README: 477 of person 2's keypoints lie at x < 0 in cam01, no others
    beyond = association["keypoints_beyond_image_dropped"]
    assert beyond == {"cam01": 477, "cam02": 0, "cam03": 0, "cam04": 0}
    detections = sum(person["observations"] for person in association["people"])
    # the gross outliers left out: some, and few (272 of about 17,000 measured)
    assert 50 <= association["outlier_views_dropped"] <= 0.05 * detections


def test_the_cameras_against_the_wand_calibration(shared_data, outputs, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Calibration-free on both people at once, against the Qualisys wand calibration
    (measured: focal lengths within 4.7 %, orientations within 1.44 deg, centres within
    0.10 m after a similarity)."""
    out, _ = outputs("perspective")
    done = run(tmp_path, "evaluate", out, "--reference-calibration", shared_data / CALIBRATION)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / "evaluation.json").read_text())["cameras"]["summary"]
    assert summary["max_abs_focal_error_percent"] <= 6.0
    assert summary["max_orientation_error_deg"] <= 2.0
    assert summary["max_centre_error"] <= 0.15


def test_the_third_detection_is_nobodys(shared_data) -> None:
    """cam01's and cam02's third detection (a bystander seen by those two cameras only)
    is given to nobody: each detection's true person from the TRC projected with the wand
    calibration."""
    from mvfactor.io import read_detections
    from mvfactor.io.calibration import read_calibration
    from mvfactor.people import associate_people

    folders = sorted((shared_data / TRIAL / "pose").glob("cam*"))
    detections = read_detections(folders, "openpose", keypoints="BODY_25B")
    cameras = read_calibration(shared_data / CALIBRATION)
    truth, names = _reference(shared_data)
    index = [detections.points.index(name) for name in names]
    xy = np.where((detections.confidence >= 0.3)[..., None], detections.xy, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        association = associate_people(
            detections,
            camera="perspective",
            image_size=(1088, 1920),
            min_confidence=0.3,
            reconstruct_options={"accept_poor_calibration": True},
        )
        owners = np.zeros(detections.xy.shape[:3], dtype=np.int64)  # 0: nobody's
        for v, camera in enumerate(cameras):
            for p in range(2):
                image = camera.project(truth[:, p][..., [2, 0, 1]])  # TRC (Y up) -> Z up
                distance = np.nanmedian(
                    np.linalg.norm(xy[v][:, :, index] - image[:, None], axis=-1), axis=-1
                )
                extent = np.nanmax(image, axis=1) - np.nanmin(image, axis=1)
                size = np.hypot(extent[:, 0], extent[:, 1])  # the person's, per frame
                owners[v][distance < 0.1 * size[:, None]] = p + 1
    third = detections.present & (owners == 0)
    assert third[0].sum() >= 90 and third[1].sum() >= 90  # in most frames
    assert (association.assignment[third] == 0).all()
    # each true person is one output person in every camera and frame
    for p in (1, 2):
        given = association.assignment[owners == p]
        values, counts = np.unique(given, return_counts=True)
        assert counts.max() >= 0.99 * given.size and values[np.argmax(counts)] != 0
    assert len(association.people) == 2
