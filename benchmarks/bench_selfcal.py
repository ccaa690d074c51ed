"""Perspective self-calibration: the real Pose2Sim demo against its wand calibration, and a
simulated lab against its truth.

Run:  python benchmarks/bench_selfcal.py [--write BENCHMARKS.md]

1. **Real data** (``../shared/data/pose2sim-demo``, balancing trial, OpenPose BODY_25B
   after Pose2Sim's association, 4 cameras 1088 x 1920, confidence >= 0.3): the cameras
   self-calibrated from the subject, compared with the Qualisys wand calibration
   ``Calib_qualisys.toml`` by :func:`mvfactor.evaluate.compare_calibrations` (one
   similarity transform on the camera centres and orientations), and the 3-D points
   against the triangulation of the same detections with the Qualisys cameras (mean
   distance after the best similarity). One row per variant of the model, to measure
   what each brings: per-camera focal lengths (the default), one shared focal length,
   constant bone lengths (an extra residual per bone and frame), per-camera keypoint
   offsets (a constant 2-D offset of each keypoint in each camera, prior 5 px), and
   combinations. Targets: focal 3%, centres 10 cm, orientation 1 degree, 3-D 10 mm.
2. **Simulated lab** (:func:`mvfactor.simulate_lab.simulate_lab`: 6 cameras about 3.5 m
   away, focal 1700 px +-15%, principal points up to 30 px off centre, |k1| <= 0.05,
   2 px noise, 10% of detections missing in 15-frame blocks, 2% gross outliers, 1,400
   frames x 47 points) with ``distortion="k1"``: 3-D error after similarity (mirror not
   allowed), focal errors, the scale error with a known length, and the wall time.
   Targets: <= 5 mm, not mirrored, focal within 2%, scale within 1%, < 60 s.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import machine_description, replace_section  # noqa: E402
from mvfactor import point_error, reconstruct, to_world  # noqa: E402
from mvfactor.calibration import Intrinsics  # noqa: E402
from mvfactor.calibration.perspective import (  # noqa: E402
    PerspectiveSetup,
    self_calibrated_reconstruction,
)
from mvfactor.evaluate import compare_calibrations, compare_points  # noqa: E402
from mvfactor.io.calibration import read_calibration  # noqa: E402
from mvfactor.io.load import read_tracks  # noqa: E402
from mvfactor.simulation import simulate_lab  # noqa: E402
from mvfactor.skeletons import bone_indices  # noqa: E402
from mvfactor.triangulation import triangulate  # noqa: E402

DEMO = Path(__file__).resolve().parents[2] / "shared" / "data" / "pose2sim-demo"
CALIBRATION = DEMO / "S00_Calibration" / "Calib_qualisys.toml"
TRIAL = DEMO / "S00_P00_SingleParticipant" / "S00_P00_T01_BalancingTrial" / "pose-associated"
MIN_CONFIDENCE = 0.3
IMAGE_SIZE = (1088, 1920)
#: BODY_25B segments whose length a body keeps (the rigid ones).
BONES = (
    ("LShoulder", "LElbow"),
    ("RShoulder", "RElbow"),
    ("LElbow", "LWrist"),
    ("RElbow", "RWrist"),
    ("LHip", "LKnee"),
    ("RHip", "RKnee"),
    ("LKnee", "LAnkle"),
    ("RKnee", "RAnkle"),
    ("LAnkle", "LHeel"),
    ("RAnkle", "RHeel"),
    ("LAnkle", "LBigToe"),
    ("RAnkle", "RBigToe"),
    ("LHip", "RHip"),
    ("LEye", "REye"),
    ("LEar", "REar"),
)
VARIANTS = (
    ("per-camera focal (default)", Intrinsics(), False),
    ("shared focal", Intrinsics(shared=True), False),
    ("per-camera focal + bone lengths", Intrinsics(), True),
    ("shared focal + bone lengths", Intrinsics(shared=True), True),
    ("per-camera focal + keypoint offsets", Intrinsics(keypoint_offsets_px=5.0), False),
    ("shared focal + keypoint offsets", Intrinsics(shared=True, keypoint_offsets_px=5.0), False),
    ("principal points refined", Intrinsics(principal_point=True), False),
    ("k1 estimated", Intrinsics(distortion="k1"), False),
)


def real_data() -> list[str]:
    """One table row per variant on the Pose2Sim demo."""
    reference = read_calibration(CALIBRATION)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tracks = read_tracks(TRIAL, format="openpose").with_min_confidence(MIN_CONFIDENCE)
    truth3d = triangulate(tracks, reference)
    rows = [
        "| variant | focal err max (per camera) | centre err max | orientation err max | "
        "3-D vs wand triangulation, mean | mirror cost ratio | time |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for label, intrinsics, with_bones in VARIANTS:
        bones = bone_indices(BONES, tracks.points) if with_bones else ()
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = self_calibrated_reconstruction(
                tracks, PerspectiveSetup([IMAGE_SIZE] * 4, intrinsics, bones)
            )
        elapsed = time.perf_counter() - start
        cameras = compare_calibrations(result.cameras, reference)  # type: ignore[arg-type]
        points = compare_points(result.points3d, truth3d)
        per_camera = ", ".join(f"{c.focal_error:+.1f}" for c in cameras.cameras)
        assert result.calibration is not None
        rows.append(
            f"| {label} | {cameras.max_focal_error:.1f}% ({per_camera}) | "
            f"{100 * cameras.max_centre_error:.1f} cm | "
            f"{cameras.max_orientation_error:.2f} deg | {1000 * points.mean:.1f} mm | "
            f"{result.calibration['mirror']['cost_ratio']:.2f} | {elapsed:.1f} s |"
        )
        print(rows[-1], flush=True)
    return rows


def simulated_lab(n_frames: int, seed: int) -> list[str]:
    """The issue's simulated-lab run; one row."""
    lab = simulate_lab(n_frames=n_frames, seed=seed)
    start = time.perf_counter()
    result = reconstruct(
        lab.tracks, camera="perspective", image_size=lab.cameras[0].size, distortion="k1"
    )
    elapsed = time.perf_counter() - start
    error = point_error(result.points3d, lab.points3d)
    mirrored = point_error(result.points3d, lab.points3d, allow_reflection=True)
    cameras = compare_calibrations(result.cameras, lab.cameras)  # type: ignore[arg-type]
    a, b = lab.tracks.points.index("right_hip"), lab.tracks.points.index("right_knee")
    thigh = float(np.nanmean(np.linalg.norm(lab.points3d[:, a] - lab.points3d[:, b], axis=-1)))
    world = to_world(result, known_length=("right_hip", "right_knee", thigh))
    scale = point_error(world.points3d, lab.points3d).transform.scale
    row = (
        f"| {n_frames} x {lab.tracks.n_points} | {seed} | {1000 * error.mean:.2f} mm | "
        f"{'yes' if mirrored.transform.is_reflection else 'no'} | "
        f"{cameras.max_focal_error:.2f}% | {100 * abs(scale - 1):.2f}% | {elapsed:.1f} s |"
    )
    print(row, flush=True)
    return [row]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, help="Write the results into this file.")
    args = parser.parse_args()
    lab_rows = [
        "| frames x points | seed | 3-D mean error | mirrored | focal err max | "
        "scale err (known length) | time |",
        "|---|---:|---:|---|---:|---:|---:|",
    ]
    lab_rows += simulated_lab(1400, 0)
    for seed in (1, 2):
        lab_rows += simulated_lab(400, seed)
    real_rows = real_data() if TRIAL.is_dir() else ["(../shared/data absent: not run)"]
    text = "\n".join(
        [
            f"Machine: {machine_description()}",
            "",
            "Simulated lab (6 cameras at ~3.5 m, 1700 px +-15%, principal points <= 30 px "
            "off, |k1| <= 0.05, 2 px noise, 10% missing in blocks, 2% outliers), "
            "`reconstruct(camera='perspective', distortion='k1')`; targets <= 5 mm, not "
            "mirrored, focal <= 2%, scale <= 1%, < 60 s:",
            "",
            *lab_rows,
            "",
            "Pose2Sim demo (balancing trial, `--image-size 1088 1920 --min-confidence 0.3`) "
            "against the Qualisys wand calibration; targets: focal 3%, centres 10 cm, "
            "orientation 1 deg, 3-D 10 mm:",
            "",
            *real_rows,
        ]
    )
    print(text)
    if args.write:
        replace_section(args.write, "bench_selfcal", text)


if __name__ == "__main__":
    main()
