"""Self-calibration on every real recording we have, against each one's own reference.

Run:  python benchmarks/bench_wild.py [--write BENCHMARKS.md] [--only NAME ...]

Each recording goes through the command line, as a user runs it (``mvfactor reconstruct
INPUT --camera perspective ... --accept-poor-calibration``, timed end to end: reading,
calibration, triangulation, writing), then its ``calibration.toml`` is compared with the
recording's reference calibration:

- **focal**: signed error of each camera's focal length, percent;
- **orientation, centre**: after the similarity of :func:`mvfactor.evaluate.compare_calibrations`
  (fitted on the camera centres and axes), degrees and the reference's length unit;
- **centre (3-D)**: the camera centres after the similarity that aligns our triangulated
  points onto the reference's triangulation of the same detections -- what a user who
  compares 3-D output would see;
- **median px**: median reprojection error of the detections triangulated with our cameras,
  and with the reference cameras (the same detections, the same triangulation);
- **sigma**: the calibration's own standard deviations (``summary.json``,
  ``calibration.uncertainty``) of focal (percent), orientation (degrees) and centre;
- **gate**: ``calibration.quality.status`` and the first reason;
- **3-D %**: the median distance of our triangulated points from the reference's
  triangulation of the same detections (after one similarity), as a percentage of the
  subject's size (:func:`mvfactor.point_uncertainty.subject_size` of the reference's
  points), beside the **claimed sigma %** (``summary.json`` ->
  ``points3d.uncertainty.median_percent_of_size``): a sigma is honest within a factor 3.
  An accepted ("good") result more than 3% off is the bug the gate exists to prevent.
  Where the truth is known (the simulated lab) the ratio is against it: the reference's
  triangulation shares the detections' own noise, which the sigma includes.

The recordings (``../shared/data``, read in place; see its README):

- *Pose2Sim demo*: balancing trial, OpenPose BODY_25B after Pose2Sim's association, 4 lab
  cameras 1088 x 1920 px, confidence >= 0.3; reference the Qualisys wand calibration.
  Also with ``--intrinsics`` (the Qualisys intrinsics, extrinsics estimated).
- *sleap mouse*: SLEAP predictions, 4 close wide-angle cameras 1280 x 1024 px (k1 about
  -0.3); reference the anipose ChArUco calibration (millimetres).
- *dannce mouse*: Label3D labels of mouse 1, exact reprojections through a 6-camera
  checkerboard calibration (1152 x 1024 px, aspect, skew, k1-k3, p1, p2): the default
  model, the calibration's own model, and ``--distortion auto``.
- *simulated lab*: :func:`mvfactor.simulate_lab.simulate_lab` (1,400 frames x 47 points x
  6 cameras, 2 px noise, 10% missing, 2% outliers) written as a generic CSV; its truth is
  the reference. This is also the issue's time case.

A calibration counts as *wrong* when a camera's focal is more than 10% or its orientation
more than 5 degrees off; "good and wrong" must never happen.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import machine_description, replace_section  # noqa: E402
from mvfactor import CalibratedCamera, align_similarity, triangulate  # noqa: E402
from mvfactor.evaluate import compare_calibrations  # noqa: E402
from mvfactor.io import read_tracks  # noqa: E402
from mvfactor.io.calibration import read_calibration  # noqa: E402
from mvfactor.io.load import write_tracks  # noqa: E402
from mvfactor.point_uncertainty import subject_size  # noqa: E402
from mvfactor.triangulation import reprojection_errors  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
DEMO = DATA / "pose2sim-demo"
DEMO_CALIBRATION = DEMO / "S00_Calibration" / "Calib_qualisys.toml"
DEMO_TRIAL = DEMO / "S00_P00_SingleParticipant" / "S00_P00_T01_BalancingTrial" / "pose-associated"
SLEAP = DATA / "sleap-anipose-mouse"
DANNCE = DATA / "dannce-mouse"
#: Limits of a calibration that is not wrong (issue 12).
WRONG_FOCAL_PERCENT = 10.0
WRONG_ORIENTATION_DEG = 5.0


@dataclass
class Recording:
    """One row group of the table: how to run it and what to compare it with."""

    name: str
    inputs: list[Path]
    options: list[str]
    reference: tuple[CalibratedCamera, ...]
    unit: str  # the reference's length unit
    min_confidence: float = 0.0
    read_options: dict[str, object] = field(default_factory=dict)
    #: The true 3-D where there is one (simulations): the sigma is judged against it too,
    #: as the reference's triangulation shares the detections' own noise.
    truth: np.ndarray | None = None


@dataclass
class Row:
    camera: str
    focal_error: float
    orientation_error: float
    centre_error: float
    centre_error_by_points: float
    median_px: float
    reference_median_px: float
    sigma_focal: float | None
    sigma_orientation: float | None
    sigma_centre: float | None
    status: str = ""


def recordings(tmp: Path, only: set[str]) -> list[Recording]:
    out: list[Recording] = []

    def wanted(name: str) -> bool:
        return not only or any(word in name for word in only)

    if DEMO.is_dir():
        qualisys = read_calibration(DEMO_CALIBRATION)
        base = ["--format", "openpose", "--min-confidence", "0.3"]
        demo_read = {"format": "openpose"}
        if wanted("Pose2Sim demo"):
            out.append(
                Recording(
                    "Pose2Sim demo",
                    [DEMO_TRIAL],
                    [*base, "--image-size", "1088", "1920"],
                    qualisys,
                    "m",
                    0.3,
                    demo_read,
                )
            )
        if wanted("Pose2Sim demo, --no-shared-intrinsics"):
            out.append(
                Recording(
                    "Pose2Sim demo, --no-shared-intrinsics",
                    [DEMO_TRIAL],
                    [*base, "--image-size", "1088", "1920", "--no-shared-intrinsics"],
                    qualisys,
                    "m",
                    0.3,
                    demo_read,
                )
            )
        if wanted("Pose2Sim demo, --intrinsics"):
            out.append(
                Recording(
                    "Pose2Sim demo, --intrinsics",
                    [DEMO_TRIAL],
                    [*base, "--intrinsics", str(DEMO_CALIBRATION)],
                    qualisys,
                    "m",
                    0.3,
                    demo_read,
                )
            )
    if SLEAP.is_dir():
        reference = read_calibration(SLEAP / "calibration.toml")
        inputs = [next((SLEAP / c.name).glob("*.analysis.h5")) for c in reference]
        for distortion in ("none", "k1"):
            name = f"sleap mouse, --distortion {distortion}"
            if wanted(name):
                out.append(
                    Recording(
                        name,
                        inputs,
                        ["--image-size", "1280", "1024", "--distortion", distortion],
                        reference,
                        "mm",
                    )
                )
    if DANNCE.is_dir():
        from mvfactor.io.label3d import read_label3d_calibration

        mouse = DANNCE / "mouse1_label3d_dannce.mat"
        reference = read_label3d_calibration(mouse, (1152, 1024))
        for name, options in (
            ("dannce mouse 1, default", []),
            (
                "dannce mouse 1, its calibration's model",
                [
                    "--distortion", "k1k2p1p2k3", "--refine-principal-point",
                    "--refine-aspect", "--refine-skew",
                ],
            ),
            ("dannce mouse 1, --distortion auto", ["--distortion", "auto"]),
        ):  # fmt: skip
            if wanted(name):
                out.append(
                    Recording(
                        name,
                        [mouse],
                        ["--image-size", "1152", "1024", *options],
                        reference,
                        "mm",
                    )
                )
    if wanted("simulated lab"):
        from mvfactor.simulation import simulate_lab

        lab = simulate_lab(seed=0)
        path = tmp / "lab.csv"
        write_tracks(path, lab.tracks)
        out.append(
            Recording(
                "simulated lab (1,400 x 47 x 6)",
                [path],
                ["--image-size", "1088", "1920", "--distortion", "k1"],
                lab.cameras,
                "m",
                truth=lab.points3d,
            )
        )
    return out


def _accepts(option: str) -> bool:
    text = subprocess.run(
        [sys.executable, "-m", "mvfactor", "reconstruct", "--help"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return option in text


def run(recording: Recording, out: Path) -> tuple[float, dict[str, object], list[Row], str]:
    command = [
        sys.executable,
        "-m",
        "mvfactor",
        "-q",
        "reconstruct",
        *map(str, recording.inputs),
        "--camera",
        "perspective",
        *recording.options,
        "-o",
        str(out),
    ]
    if _accepts("--accept-poor-calibration"):
        command.append("--accept-poor-calibration")
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        return seconds, {}, [], f"exit {done.returncode}: {done.stderr.strip()[-300:]}"
    summary = json.loads((out / "summary.json").read_text())
    ours = read_calibration(out / "calibration.toml")
    tracks = read_tracks(recording.inputs, **recording.read_options)  # type: ignore[arg-type]
    tracks = tracks.with_min_confidence(recording.min_confidence)
    comparison = compare_calibrations(ours, recording.reference)
    our_points = triangulate(tracks, ours)
    reference_points = triangulate(tracks, recording.reference)
    by_points = align_similarity(our_points, reference_points)
    centres = np.array([by_points(c.centre) for c in ours])
    our_px = reprojection_errors(ours, our_points, tracks)
    reference_px = reprojection_errors(recording.reference, reference_points, tracks)
    calibration = summary.get("calibration", {})
    sigmas = {u["name"]: u for u in calibration.get("uncertainty", [])}
    camera_status = {
        c["name"]: c["status"] for c in calibration.get("quality", {}).get("cameras", [])
    }
    rows = []
    for f, (camera, reference) in enumerate(
        zip(comparison.cameras, recording.reference, strict=True)
    ):
        sigma = sigmas.get(ours[f].name, {})
        rows.append(
            Row(
                camera=ours[f].name,
                focal_error=camera.focal_error,
                orientation_error=camera.orientation_error,
                centre_error=camera.centre_error,
                centre_error_by_points=float(np.linalg.norm(centres[f] - reference.centre)),
                median_px=float(np.nanmedian(our_px[f])),
                reference_median_px=float(np.nanmedian(reference_px[f])),
                sigma_focal=sigma.get("focal_percent"),
                sigma_orientation=sigma.get("orientation_deg"),
                sigma_centre=sigma.get("centre"),
                status=str(camera_status.get(ours[f].name, "")),
            )
        )
    distance = np.linalg.norm(by_points(our_points) - reference_points, axis=-1)
    quality = calibration.get("quality", {})
    status = str(quality.get("status", "n/a"))
    size = subject_size(reference_points)
    error_percent = 100.0 * float(np.nanmedian(distance)) / size
    claimed = (summary.get("points3d") or {}).get("uncertainty", {})
    sigma_percent = claimed.get("median_percent_of_size")
    reasons = quality.get("reasons") or []
    note = (
        f"3-D {np.nanmean(distance):.4g} {recording.unit} mean from the reference's triangulation"
    )
    if reasons:
        note += f"; gate: {reasons[0]}"
    info = {"status": status, "error_percent": error_percent, "sigma_percent": sigma_percent}
    if recording.truth is not None:
        to_truth = align_similarity(our_points, recording.truth)
        true_distance = np.linalg.norm(to_truth(our_points) - recording.truth, axis=-1)
        info["truth_percent"] = 100.0 * float(np.nanmedian(true_distance)) / size
    return seconds, info, rows, note


def _fmt(value: float | None, digits: str = ".2f") -> str:
    return "-" if value is None else format(value, digits)


def table(results: list[tuple[Recording, float, dict[str, object], list[Row], str]]) -> str:
    lines = [
        f"Measured on {machine_description()}, by `python benchmarks/bench_wild.py --write "
        "BENCHMARKS.md` (every recording through the command line, timed end to end).",
        "",
        "| recording | camera | focal % | orient. deg | centre | centre (3-D) | median px "
        "(ref) | sigma focal % / deg / centre | gate | time s |",
        "|---|---|---:|---:|---:|---:|---:|---|---|---:|",
    ]
    wrong_good = 0
    off_accepted = 0
    notes = []
    verdicts = [
        "",
        "| recording | 3-D error, % of size | against the truth | claimed sigma, % of size "
        "| ratio | verdict |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for recording, seconds, info, rows, note in results:
        status = str(info.get("status", "failed"))
        if not rows:
            lines.append(f"| {recording.name} | - | | | | | | | {note} | {seconds:.1f} |")
            continue
        # a camera the gate names "not determined" is said to be loose, not claimed right
        wrong = any(
            (
                abs(r.focal_error) > WRONG_FOCAL_PERCENT
                or r.orientation_error > WRONG_ORIENTATION_DEG
            )
            and r.status != "not determined"
            for r in rows
        )
        wrong_good += int(wrong and status == "good")
        error, sigma = info.get("error_percent"), info.get("sigma_percent")
        truth = info.get("truth_percent")
        off_accepted += int(status == "good" and isinstance(error, float) and error > 3.0)
        judged = truth if isinstance(truth, float) else error
        ratio = sigma / judged if isinstance(judged, float) and sigma and judged else None
        verdicts.append(
            f"| {recording.name} | {_fmt(error if isinstance(error, float) else None)} | "
            f"{_fmt(truth if isinstance(truth, float) else None)} | "
            f"{_fmt(sigma if isinstance(sigma, float) else None)} | {_fmt(ratio)} | {status} |"
        )
        for k, r in enumerate(rows):
            lines.append(
                f"| {recording.name if k == 0 else ''} | {r.camera} | {r.focal_error:+.1f} | "
                f"{r.orientation_error:.2f} | {r.centre_error:.3g} {recording.unit} | "
                f"{r.centre_error_by_points:.3g} {recording.unit} | {r.median_px:.2f} "
                f"({r.reference_median_px:.2f}) | {_fmt(r.sigma_focal, '.1f')} / "
                f"{_fmt(r.sigma_orientation)} / {_fmt(r.sigma_centre, '.3g')} | "
                f"{status if k == 0 else ''} | {f'{seconds:.1f}' if k == 0 else ''} |"
            )
        notes.append(f"- {recording.name}: {note}{'; WRONG' if wrong else ''}.")
    lines += ["", *notes, "", f"Calibrations that are good and wrong: **{wrong_good}**."]
    lines += [
        *verdicts,
        "",
        "Accepted results whose 3-D is more than 3% of the subject's size off: "
        f"**{off_accepted}**.",
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--write", type=Path, help="BENCHMARKS.md to update")
    parser.add_argument("--only", nargs="*", default=[], help="recordings whose name has one")
    args = parser.parse_args()
    results = []
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        for n, recording in enumerate(recordings(tmp, set(args.only))):
            seconds, info, rows, note = run(recording, tmp / f"out{n}")
            results.append((recording, seconds, info, rows, note))
            print(f"{recording.name}: {seconds:.1f} s, {info.get('status')}, {note}", flush=True)
    text = table(results)
    print(text)
    if args.write:
        replace_section(
            args.write,
            "wild",
            "## Self-calibration on every real recording (`benchmarks/bench_wild.py`)\n\n" + text,
        )


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    main()
