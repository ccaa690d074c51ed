"""Are the self-calibration's standard deviations honest? Coverage over simulated labs.

Run:  python benchmarks/bench_uncertainty.py [--labs 40] [--real] [--write BENCHMARKS.md]

``--real`` instead measures the quality gate and the uncertainty on the real recordings of
``../shared/data`` against their reference calibrations (section ``quality_gate``): the
Pose2Sim demo (default options, ``--shared-intrinsics``, ``--distortion k1``), the
sleap-anipose mouse (default, ``--distortion k1``) and the dannce mouse 1 (default).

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
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import machine_description, replace_section  # noqa: E402
from mvfactor import reconstruct  # noqa: E402
from mvfactor.evaluate import compare_calibrations  # noqa: E402
from mvfactor.simulation import simulate_lab  # noqa: E402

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


DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def _demo() -> tuple[Any, Any, dict[str, Any]]:
    from mvfactor.io.calibration import read_calibration
    from mvfactor.io.load import read_tracks

    trial = DATA / "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
    tracks = read_tracks(trial / "pose-associated", format="openpose")
    reference = read_calibration(DATA / "pose2sim-demo/S00_Calibration/Calib_qualisys.toml")
    return tracks, reference, {"image_size": (1088, 1920), "min_confidence": 0.3}


def _sleap() -> tuple[Any, Any, dict[str, Any]]:
    from mvfactor.io.calibration import read_calibration
    from mvfactor.io.load import read_tracks

    folder = DATA / "sleap-anipose-mouse"
    paths = [sorted((folder / c).glob("*.h5"))[0] for c in ("back", "mid", "side", "top")]
    reference = read_calibration(folder / "calibration.toml")
    return read_tracks(paths, format="sleap"), reference, {"image_size": (1280, 1024)}


def _dannce() -> tuple[Any, Any, dict[str, Any]]:
    import scipy.io
    from scipy.spatial.transform import Rotation

    from mvfactor.io.calibration import CalibratedCamera
    from mvfactor.tracks import Tracks

    data = scipy.io.loadmat(DATA / "dannce-mouse/mouse1_label3d_dannce.mat", simplify_cells=True)
    names = tuple(str(n) for n in data["camnames"])
    xy, cameras = [], []
    for i, name in enumerate(names):
        labels = data["labelData"][i]["data_2d"]
        xy.append(labels.reshape(len(labels), -1, 2) - 1.0)  # MATLAB pixels are 1-based
        p = data["params"][i]
        radial, tangential = np.ravel(p["RDistort"]), np.ravel(p["TDistort"])
        cameras.append(
            CalibratedCamera(
                name=name,
                size=(1152, 1024),
                matrix=np.asarray(p["K"]).T,
                distortions=np.array([radial[0], radial[1], tangential[0], tangential[1]]),
                rotation=Rotation.from_matrix(np.asarray(p["r"]).T).as_rotvec(),
                translation=np.ravel(p["t"]),
            )
        )
    stacked = np.stack(xy)
    tracks = Tracks(
        xy=stacked,
        confidence=None,
        views=names,
        points=tuple(f"k{j}" for j in range(stacked.shape[2])),
        frames=np.arange(stacked.shape[1]),
        fps=None,
    )
    return tracks, tuple(cameras), {"image_size": (1152, 1024)}


def real_recordings() -> str:
    """The gate and the uncertainty on every real recording, against its reference."""
    runs = [
        ("Pose2Sim demo", _demo, {}),
        ("Pose2Sim demo", _demo, {"shared_intrinsics": True}),
        ("Pose2Sim demo", _demo, {"distortion": "k1"}),
        ("sleap mouse", _sleap, {}),
        ("sleap mouse", _sleap, {"distortion": "k1"}),
        ("dannce mouse 1", _dannce, {}),
    ]
    lines = [
        "## The quality gate on real recordings (`benchmarks/bench_uncertainty.py --real`)",
        "",
        f"Machine: {machine_description()}.",
        "",
        "Self-calibrated with `reconstruct(camera='perspective', accept_poor_calibration=True)`"
        " and the options shown, compared with each recording's reference calibration by "
        "`compare_calibrations`. Per recording: the gate's status, the largest errors "
        "(focal %, orientation deg), the largest 1-sigma uncertainty, and the first reason. "
        '"Good and wrong" = good with a focal error above 10% or an orientation error '
        "above 5 deg.",
        "",
        "| recording | options | status | max focal err | max orient err | max sigma focal "
        "| max sigma orient | converged | time | first reason |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    good_and_wrong: list[str] = []
    for label, load, options in runs:
        tracks, reference, base = load()
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = reconstruct(
                tracks,
                camera="perspective",
                accept_poor_calibration=True,
                **base,
                **options,
            )
        elapsed = time.perf_counter() - start
        assert result.calibration is not None
        comparison = compare_calibrations(result.cameras, reference)
        sigma = result.calibration["uncertainty"]
        quality = result.calibration["quality"]
        reason = quality["reasons"][0] if quality["reasons"] else ""
        flags = ", ".join(f"{k}={v}" for k, v in options.items()) or "default"
        lines.append(
            f"| {label} | {flags} | {quality['status']} | {comparison.max_focal_error:.1f}% | "
            f"{comparison.max_orientation_error:.2f} | "
            f"{max(s['focal_percent'] for s in sigma):.3g}% | "
            f"{max(s['orientation_deg'] for s in sigma):.3g} | "
            f"{result.calibration['bundle_adjustment']['converged']} | {elapsed:.0f} s | "
            f"{reason[:110]}{'...' if len(reason) > 110 else ''} |"
        )
        print(lines[-1], flush=True)
        wrong = comparison.max_focal_error > 10.0 or comparison.max_orientation_error > 5.0
        if quality["status"] == "good" and wrong:
            good_and_wrong.append(f"{label} ({flags})")
    from mvfactor.calibration import quality as gate

    lines += [
        "",
        f"Good and wrong: {len(good_and_wrong)} of {len(runs)} "
        f"({'; '.join(good_and_wrong) or 'none'}). Thresholds "
        f"(`calibration/quality.py`): focal sigma <= {gate.MAX_FOCAL_SIGMA_PERCENT:g}%, "
        f"orientation sigma <= {gate.MAX_ORIENTATION_SIGMA_DEG:g} deg, centre sigma <= "
        f"{100 * gate.MAX_CENTRE_SIGMA:g}% of the camera's distance, focal "
        f"{gate.FOCAL_RANGE[0]:g}-{gate.FOCAL_RANGE[1]:g} x the larger image side, mirror "
        f"ratio >= {gate.MIN_MIRROR_RATIO:g}, a camera's median <= {gate.WORSE_FACTOR:g} x "
        f"the others' (or <= {gate.WORSE_FLOOR_PX:g} px), convergence.",
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--labs", type=int, default=40)
    parser.add_argument("--real", action="store_true")
    parser.add_argument("--write", type=Path, default=None)
    args = parser.parse_args()
    if args.real:
        text = real_recordings()
        print(text)
        if args.write is not None:
            replace_section(args.write, "quality_gate", text)
        return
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
