"""Calibrated triangulation: mvfactor against aniposelib, on Pose2Sim's real demo.

Run (aniposelib is not a dependency of mvfactor; it needs OpenCV, JAX, numba..., so the
benchmark runs in an environment of its own)::

    python -m venv /tmp/bench-anipose
    /tmp/bench-anipose/bin/pip install aniposelib==0.8.0 -e /path/to/mvfactor
    /tmp/bench-anipose/bin/python benchmarks/bench_triangulate.py [--write BENCHMARKS.md]

Data: the Pose2Sim demo of ``../shared/data/pose2sim-demo`` (see its README): the Qualisys
calibration ``S00_Calibration/Calib_qualisys.toml`` (4 cameras, read by
``mvfactor.io.calibration.read_calibration`` and by ``aniposelib``'s
``CameraGroup.load``), and the OpenPose BODY_25B detections of the balancing trial after
Pose2Sim's person association (``pose-associated``, 100 frames x 25 keypoints),
detections of confidence < 0.3 treated as missing, tiled along the frames to 10,000
frames (250,000 points, 4 views).

Both are called as their users call them, side by side in the same run (interleaved
repeats, medians): ``mvfactor.triangulation.triangulate(tracks, cameras)`` (the tracks
with their confidence, which weights the detections; linear triangulation, then three
Huber-weighted Gauss-Newton steps) and ``CameraGroup.triangulate(points_2d,
undistort=True)`` (OpenCV's ``undistortPoints``, then the linear DLT by SVD under JAX),
``points_2d`` of shape (n_cams, n_points, 2) with NaN for the missing detections. Each
result's reprojection error is measured by the same function
(``mvfactor.triangulation.reprojection_errors``: OpenCV's camera model) over the same
observations: the detections used, of the points both triangulate.

Targets: mvfactor at least 5x faster, with a median reprojection error no worse.
"""

from __future__ import annotations

import argparse
import sys
from functools import partial
from importlib.metadata import version
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import interleaved_medians, machine_description, replace_section  # noqa: E402
from mvfactor.io.calibration import read_calibration  # noqa: E402
from mvfactor.io.load import read_tracks  # noqa: E402
from mvfactor.tracks import Tracks  # noqa: E402
from mvfactor.triangulation import HUBER_PX, reprojection_errors, triangulate  # noqa: E402

DEMO = Path(__file__).resolve().parents[2] / "shared" / "data" / "pose2sim-demo"
CALIBRATION = DEMO / "S00_Calibration" / "Calib_qualisys.toml"
TRIAL = DEMO / "S00_P00_SingleParticipant" / "S00_P00_T01_BalancingTrial" / "pose-associated"
MIN_CONFIDENCE = 0.3


def demo_tracks(n_frames: int) -> Tracks:
    """The demo's detections, confidence < 0.3 removed, tiled to ``n_frames`` frames."""
    tracks = read_tracks(TRIAL, format="openpose").with_min_confidence(MIN_CONFIDENCE)
    assert tracks.confidence is not None
    repeats = -(-n_frames // tracks.n_frames)
    xy = np.tile(tracks.xy, (1, repeats, 1, 1))[:, :n_frames]
    confidence = np.tile(tracks.confidence, (1, repeats, 1))[:, :n_frames]
    return Tracks(xy=xy, confidence=confidence, views=tracks.views, points=tracks.points)


def median_error(cameras: object, points: np.ndarray, tracks: Tracks, used: np.ndarray) -> float:
    errors = reprojection_errors(cameras, points, tracks)  # type: ignore[arg-type]
    return float(np.median(errors[used]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, help="Put the results into this markdown file.")
    parser.add_argument("--frames", type=int, default=10_000, help="Frames after tiling.")
    parser.add_argument("--repeats", type=int, default=7, help="Interleaved repeats.")
    args = parser.parse_args()

    from aniposelib.cameras import CameraGroup

    cameras = read_calibration(CALIBRATION)
    group = CameraGroup.load(str(CALIBRATION))
    names = [camera.name for camera in cameras]
    assert [camera.get_name() for camera in group.cameras] == names, "camera order differs"
    tracks = demo_tracks(args.frames)
    n_views, n_frames, n_points = tracks.n_views, tracks.n_frames, tracks.n_points
    points_2d = np.ascontiguousarray(tracks.xy.reshape(n_views, n_frames * n_points, 2))

    def anipose() -> np.ndarray:
        flat = group.triangulate(points_2d, undistort=True)
        return np.asarray(flat, dtype=np.float64).reshape(n_frames, n_points, 3)

    ours = partial(triangulate, tracks, cameras)
    linear = partial(triangulate, tracks, cameras, refine_steps=0)
    plain = partial(triangulate, tracks, cameras, robust=False)
    t_anipose, t_ours, t_linear, t_plain = interleaved_medians(
        [anipose, ours, linear, plain], args.repeats
    )

    results = {"anipose": anipose(), "ours": ours(), "linear": linear(), "plain": plain()}
    both = np.isfinite(results["anipose"][..., 0]) & np.isfinite(results["ours"][..., 0])
    used = tracks.observed & both[None]
    errors = {key: median_error(cameras, value, tracks, used) for key, value in results.items()}
    coverage = {key: float(np.isfinite(v[..., 0]).mean()) for key, v in results.items()}
    seen = np.count_nonzero(tracks.observed, axis=0) >= 2

    def row(label: str, key: str, seconds: float) -> str:
        return (
            f"| {label} | {seconds:.3f} s | {t_anipose / seconds:.2f} | {errors[key]:.2f} px "
            f"| {100 * coverage[key]:.1f} % |"
        )

    text = "\n".join(
        [
            "## Calibrated triangulation against aniposelib (`benchmarks/bench_triangulate.py`)",
            "",
            f"Machine: {machine_description()}. aniposelib {version('aniposelib')} "
            f"(OpenCV {version('opencv-contrib-python')}, JAX {version('jax')}), in a "
            "separate environment. Medians of "
            f"{args.repeats} interleaved repeats.",
            "",
            f"Data: Pose2Sim's demo (balancing trial, Qualisys calibration), {n_views} cameras, "
            f"{n_points} BODY_25B keypoints, OpenPose detections of confidence < "
            f"{MIN_CONFIDENCE} removed, the 100 frames tiled to {n_frames:,} frames "
            f"({n_frames * n_points:,} points, {int(seen.sum()):,} seen by >= 2 views). "
            "Reprojection error: the same function (OpenCV's camera model) for every "
            f"result, over the {int(used.sum()):,} detections used of the points both "
            "aniposelib and mvfactor triangulate.",
            "",
            "| method | time | speed-up vs aniposelib | median reprojection error | points |",
            "|---|---:|---:|---:|---:|",
            row(
                "aniposelib `CameraGroup.triangulate(points, undistort=True)`",
                "anipose",
                t_anipose,
            ),
            row(
                f"mvfactor `triangulate` (default: Huber {HUBER_PX:g} px, 3 steps)", "ours", t_ours
            ),
            row(
                "mvfactor `triangulate(..., robust=False)` (least squares, 3 steps)",
                "plain",
                t_plain,
            ),
            row("mvfactor `triangulate(..., refine_steps=0)` (linear only)", "linear", t_linear),
            "",
            "Targets: mvfactor's default at least 5x faster than aniposelib "
            f"(here {t_anipose / t_ours:.1f}x), with a median reprojection error no worse "
            f"(here {errors['ours']:.2f} px against {errors['anipose']:.2f} px).",
        ]
    )
    print(text)
    if args.write:
        replace_section(args.write, "bench_triangulate", text)


if __name__ == "__main__":
    main()
