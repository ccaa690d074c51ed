"""The start of the perspective self-calibration: which start is kept, and what it gives.

Run:  python benchmarks/bench_start.py [CASE ...] [--write BENCHMARKS.md]

Each case is reconstructed with ``camera="perspective"`` (the default intrinsics: one
focal length per camera, principal points at the image centre, no distortion unless the
case says so) and its cameras are compared with the reference calibration by
:func:`mvfactor.evaluate.compare_calibrations` (one similarity on the camera centres and
orientations, no mirror). Per case: the largest focal error (%), orientation error (deg)
and centre error (reference units) over the cameras, the start kept among those tried
(``summary.json`` -> ``calibration.start``) and the CPU time of ``reconstruct``.

Cases (the real ones read ``../shared/data`` in place, see its README):

- ``demo``: the Pose2Sim demo's balancing trial (OpenPose, confidence >= 0.3) against the
  Qualisys wand calibration (metres).
- ``sleap``, ``sleap-k1``: the sleap-anipose mouse (cameras back, mid, side, top;
  1280 x 1024) against its ChArUco calibration (millimetres), without and with k1.
- ``dannce``: the DANNCE mouse 1 labels (6 cameras, 1152 x 1024; pixels made 0-based,
  ``K`` transposed, ``R = r.T``) against its checkerboard calibration (millimetres).
- ``lab0``, ``lab1``, ``lab2``: :func:`mvfactor.simulate_lab.simulate_lab` at seeds 0-2
  (1,400 frames x 47 points x 6 cameras at 3.5 m), against its true cameras (metres).
- ``lab-close``: the lab at 1.6 m with 700 px lenses (strong perspective).
- ``lab-near1``: camera 1 alone moved to 1.2 m (its focal length scaled to match).
- ``lab-swap1``: camera 1 follows another person (another seed's motion, 1.2 m away) in
  40% of the frames, in 60-frame blocks: the weak-perspective factorization finds no
  metric upgrade, so only the epipolar starts are there.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import machine_description, replace_section  # noqa: E402
from mvfactor import reconstruct  # noqa: E402
from mvfactor.evaluate import compare_calibrations  # noqa: E402
from mvfactor.io import read_tracks  # noqa: E402
from mvfactor.io.calibration import CalibratedCamera, read_calibration  # noqa: E402
from mvfactor.simulation import simulate_lab  # noqa: E402
from mvfactor.tracks import Tracks  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
LAB_SIZE = (1088, 1920)

Case = tuple[Tracks, tuple[CalibratedCamera, ...], dict[str, Any]]


def demo() -> Case:
    trial = DATA / "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
    tracks = read_tracks(trial / "pose-associated", format="openpose")
    reference = read_calibration(DATA / "pose2sim-demo/S00_Calibration/Calib_qualisys.toml")
    return tracks, reference, {"image_size": (1088, 1920), "min_confidence": 0.3}


def sleap(distortion: str = "none") -> Case:
    folder = DATA / "sleap-anipose-mouse"
    paths = [next((folder / c).glob("*.analysis.h5")) for c in ("back", "mid", "side", "top")]
    reference = read_calibration(folder / "calibration.toml")
    options = {"image_size": (1280, 1024), "distortion": distortion}
    return read_tracks(paths, format="sleap"), reference, options


def dannce() -> Case:
    import scipy.io
    from scipy.spatial.transform import Rotation

    path = DATA / "dannce-mouse/mouse1_label3d_dannce.mat"
    mat = scipy.io.loadmat(path, simplify_cells=True)
    reference, xy = [], []
    for name, p, labels in zip(mat["camnames"], mat["params"], mat["labelData"], strict=True):
        matrix = np.asarray(p["K"], dtype=np.float64).T.copy()
        matrix[:2, 2] -= 1.0  # MATLAB's pixels are 1-based
        distortions = [p["RDistort"][0], p["RDistort"][1], p["TDistort"][0], p["TDistort"][1]]
        reference.append(
            CalibratedCamera(
                name=str(name),
                size=(1152, 1024),
                matrix=matrix,
                distortions=np.array(distortions, dtype=np.float64),
                rotation=Rotation.from_matrix(np.asarray(p["r"]).T).as_rotvec(),
                translation=np.asarray(p["t"], dtype=np.float64),
            )
        )
        xy.append(np.asarray(labels["data_2d"], dtype=np.float64).reshape(-1, 22, 2) - 1.0)
    tracks = Tracks(xy=np.stack(xy), views=tuple(str(n) for n in mat["camnames"]))
    return tracks, tuple(reference), {"image_size": (1152, 1024)}


def lab(seed: int, **options: float) -> Case:
    simulation = simulate_lab(seed=seed, **options)  # type: ignore[arg-type]
    return simulation.tracks, simulation.cameras, {"image_size": LAB_SIZE}


def lab_near1(seed: int = 0, near: float = 1.2) -> Case:
    simulation = simulate_lab(seed=seed)
    cameras = list(simulation.cameras)
    first = cameras[0]
    centre = np.asarray(simulation.centre, dtype=np.float64)
    ratio = near / float(np.linalg.norm(first.centre - centre))
    matrix = first.matrix.copy()
    matrix[:2, :2] *= ratio
    position = centre + (first.centre - centre) * ratio
    cameras[0] = replace(first, matrix=matrix, translation=-first.rotation_matrix @ position)
    xy = simulation.tracks.xy.copy()
    clean = cameras[0].project(simulation.points3d.reshape(-1, 3)).reshape(xy.shape[1:])
    noise = np.random.default_rng(seed + 100).normal(0.0, 2.0, clean.shape)
    xy[0] = np.where(np.isfinite(xy[0, ..., :1]), clean + noise, np.nan)
    return replace(simulation.tracks, xy=xy), tuple(cameras), {"image_size": LAB_SIZE}


def lab_swap1(seed: int = 0, fraction: float = 0.4) -> Case:
    simulation = simulate_lab(seed=seed)
    other = simulate_lab(seed=seed + 50)
    xy = simulation.tracks.xy.copy()
    rng = np.random.default_rng(seed + 7)
    swapped = np.zeros(xy.shape[1], dtype=bool)
    while swapped.mean() < fraction:
        begin = int(rng.integers(0, xy.shape[1] - 60))
        swapped[begin : begin + 60] = True
    wrong = simulation.cameras[0].project((other.points3d + [1.0, 0.6, 0.0]).reshape(-1, 3))
    wrong = wrong.reshape(xy.shape[1:]) + rng.normal(0.0, 2.0, xy.shape[1:])
    seen = np.isfinite(xy[0, swapped, :, :1])
    xy[0, swapped] = np.where(seen, wrong[swapped], np.nan)
    return replace(simulation.tracks, xy=xy), simulation.cameras, {"image_size": LAB_SIZE}


CASES = {
    "demo": demo,
    "sleap": sleap,
    "sleap-k1": lambda: sleap("k1"),
    "dannce": dannce,
    "lab0": lambda: lab(0),
    "lab1": lambda: lab(1),
    "lab2": lambda: lab(2),
    "lab-close": lambda: lab(4, distance=1.6, focal=700.0),
    "lab-near1": lab_near1,
    "lab-swap1": lab_swap1,
}


def run(name: str) -> dict[str, Any]:
    tracks, reference, options = CASES[name]()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        start = time.process_time()
        result = reconstruct(tracks, camera="perspective", **options)
        cpu = time.process_time() - start
    comparison = compare_calibrations(result.cameras, reference)
    calibration = result.calibration or {}
    return {
        "case": name,
        "cpu_s": cpu,
        "focal_pct": [c.focal_error for c in comparison.cameras],
        "orientation_deg": [c.orientation_error for c in comparison.cameras],
        "centre": [c.centre_error for c in comparison.cameras],
        "start": calibration.get("start", {}),
        "mirror_ratio": calibration.get("mirror", {}).get("cost_ratio"),
    }


def table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| case | focal max | orientation max | centre max | start kept (of tried) | CPU |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        start = row["start"]
        lines.append(
            f"| {row['case']} | {np.max(np.abs(row['focal_pct'])):.1f} % "
            f"| {np.max(row['orientation_deg']):.2f} deg | {np.max(row['centre']):.3f} "
            f"| {start.get('kept')} ({len(start.get('hypotheses', []))}) "
            f"| {row['cpu_s']:.1f} s |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("cases", nargs="*", help=f"default all: {', '.join(CASES)}")
    parser.add_argument("--write", type=Path, help="put the table into this Markdown file")
    parser.add_argument("--json", action="store_true", help="also print each row as JSON")
    args = parser.parse_args()
    unknown = [name for name in args.cases if name not in CASES]
    if unknown:
        parser.error(f"unknown case {unknown[0]!r}; expected one of {', '.join(CASES)}")
    rows = []
    for name in args.cases or list(CASES):
        row = run(name)
        rows.append(row)
        if args.json:
            print(json.dumps(row, default=float), flush=True)
    text = table(rows)
    print(text)
    if args.write:
        section = (
            "## The start of the self-calibration (`benchmarks/bench_start.py`)\n\n"
            f"{machine_description()}\n\n{text}\n"
        )
        replace_section(args.write, "bench_start", section)


if __name__ == "__main__":
    main()
