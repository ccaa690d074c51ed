"""Are the self-calibration's standard deviations honest? Coverage over simulated labs.

Run:  python benchmarks/bench_uncertainty.py [--labs 40] [--write BENCHMARKS.md]

Each lab is :func:`mvfactor.simulate_lab.simulate_lab` at a smaller size than its default
(so that 40 run in minutes): 3 to 5 cameras, 20 or 25 points, 120 to 200 frames, noise
1 to 3 px, the seed varying, with principal points at the image centres and no lens
distortion (``principal_offset=0``, ``k1_max=0``: the camera model the self-calibration
fits with the default options, so that what is measured is the covariance, not a model
error). Each is self-calibrated with ``reconstruct(camera="perspective")`` (default
options, the image size given) and compared with the true cameras by
:func:`mvfactor.evaluate.compare_calibrations` (one similarity fitted on the centres and
orientations, the alignment :mod:`mvfactor.calibration.uncertainty` expresses its
standard deviations in). Per camera and quantity, a case is covered when the true error
lies within 2 sigma: ``|focal error| <= 2 sigma_f``, ``centre error <= 2 sigma_c`` (the
centre's sigma, in the normalised world's unit, times the comparison's scale: metres),
``orientation error <= 2 sigma_o``. Target: >= 85 % for each quantity. Also the median
ratio error / sigma (about 0.67 for a Gaussian scalar, about 1 for the length of a 3-D
Gaussian vector against its RMS).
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
from mvfactor import reconstruct  # noqa: E402
from mvfactor.evaluate import compare_calibrations  # noqa: E402
from mvfactor.simulate_lab import simulate_lab  # noqa: E402

VIEWS = (3, 4, 5)
POINTS = (20, 25)
FRAMES = (120, 160, 200)
NOISE = (1.0, 2.0, 3.0)
QUANTITIES = ("focal", "centre", "orientation")


def lab_case(index: int) -> dict[str, float | int]:
    """The size and noise of lab ``index`` (cycling through the choices), seed = index."""
    return {
        "n_views": VIEWS[index % len(VIEWS)],
        "n_points": POINTS[index % len(POINTS)],
        "n_frames": FRAMES[(index // 2) % len(FRAMES)],
        "noise_px": NOISE[(index // 3) % len(NOISE)],
        "seed": 1000 + index,
    }


def run_lab(index: int) -> tuple[list[dict[str, float]], float, dict[str, float | int], str]:
    """Self-calibrate one lab; per camera the errors and the sigmas, the time, the gate."""
    case = lab_case(index)
    lab = simulate_lab(
        n_views=int(case["n_views"]),
        n_points=int(case["n_points"]),
        n_frames=int(case["n_frames"]),
        noise_px=float(case["noise_px"]),
        principal_offset=0.0,
        k1_max=0.0,
        seed=int(case["seed"]),
    )
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = reconstruct(
            lab.tracks,
            camera="perspective",
            image_size=(1088, 1920),
            accept_poor_calibration=True,
        )
    elapsed = time.perf_counter() - start
    assert result.calibration is not None
    comparison = compare_calibrations(result.cameras, lab.cameras)
    rows = []
    for camera, sigma in zip(comparison.cameras, result.calibration["uncertainty"], strict=True):
        rows.append(
            {
                "focal_error": abs(camera.focal_error),
                "focal_sigma": float(sigma["focal_percent"]),
                "centre_error": camera.centre_error,
                "centre_sigma": float(sigma["centre"]) * comparison.scale,
                "orientation_error": camera.orientation_error,
                "orientation_sigma": float(sigma["orientation_deg"]),
            }
        )
    return rows, elapsed, case, str(result.calibration["quality"]["status"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--labs", type=int, default=40)
    parser.add_argument("--write", type=Path, default=None)
    args = parser.parse_args()
    rows: list[dict[str, float]] = []
    times = []
    verdicts = []
    for index in range(args.labs):
        lab_rows, elapsed, case, verdict = run_lab(index)
        rows.extend(lab_rows)
        times.append(elapsed)
        verdicts.append(verdict)
        print(
            f"lab {index:2d} {case}: {elapsed:5.1f} s, {verdict}; "
            + "; ".join(
                f"f {r['focal_error']:.2f}/{r['focal_sigma']:.2f} % "
                f"c {100 * r['centre_error']:.1f}/{100 * r['centre_sigma']:.1f} cm "
                f"o {r['orientation_error']:.2f}/{r['orientation_sigma']:.2f} deg"
                for r in lab_rows
            ),
            flush=True,
        )
    lines = [
        "## Uncertainty of the self-calibration (`benchmarks/bench_uncertainty.py`)",
        "",
        f"Machine: {machine_description()}.",
        "",
        f"{args.labs} simulated labs (`simulate_lab`, seeds 1000-{999 + args.labs}; "
        f"{'/'.join(map(str, VIEWS))} cameras, {'/'.join(map(str, POINTS))} points, "
        f"{'/'.join(map(str, FRAMES))} frames, noise {'/'.join(f'{n:g}' for n in NOISE)} px "
        "in turn; 10% missing in blocks, 2% outliers; principal points centred, no "
        "distortion, so the model is the one fitted), self-calibrated with the default "
        "options and the image size, compared with the true cameras by "
        "`compare_calibrations` (similarity on centres and orientations). A camera is "
        "covered when its true error lies within 2 sigma. Target: >= 85% each.",
        "",
        "| quantity | cameras | within 2 sigma | median error / sigma | median sigma |",
        "|---|---|---|---|---|",
    ]
    units = {"focal": "%", "centre": "m", "orientation": "deg"}
    for quantity in QUANTITIES:
        error = np.array([r[f"{quantity}_error"] for r in rows])
        sigma = np.array([r[f"{quantity}_sigma"] for r in rows])
        covered = float(np.mean(error <= 2.0 * sigma))
        lines.append(
            f"| {quantity} | {len(rows)} | {100 * covered:.1f}% | "
            f"{np.median(error / sigma):.2f} | {np.median(sigma):.3g} {units[quantity]} |"
        )
    lines += [
        "",
        f'Quality gate: {verdicts.count("good")} of {len(verdicts)} labs "good".',
        "",
        f"Self-calibration time per lab: median {np.median(times):.1f} s, "
        f"max {np.max(times):.1f} s (in process, the machine shared with other jobs).",
    ]
    text = "\n".join(lines)
    print(text)
    if args.write is not None:
        replace_section(args.write, "bench_uncertainty", text)


if __name__ == "__main__":
    main()
