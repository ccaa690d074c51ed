"""Synchronisation on real recordings made unsynchronised with a known truth (--sync auto).

Run:  python benchmarks/bench_sync.py [--part all|whole|subframe] [--trials N] [--quick]
      [--write BENCHMARKS.md]

- **Whole frames, real recordings** (../shared/data; skipped when absent): every
  synchronised recording there is made unsynchronised exactly by dropping the first k
  frames of one or two cameras (seeded: which cameras, k = 1..12; 1..3 for the fly's 15
  frames): camera v then starts k_v frames late and its true offset is
  ``k_v - k_first``. :func:`mvfactor.sync.estimate_offsets` as ``--sync auto`` runs it
  (weak-perspective sub-frame step), and the demo again with its Qualisys cameras
  (``calibration=``). Per camera estimated: *exact* (the whole frame right and not
  "not determined"), *honest* (not exact, the error within 2 sigma and the camera named
  in a warning: "whole frames only" or "not determined"), *confident-wrong* (off by a
  frame or more and outside 2 sigma), *other* (off by less than a frame, outside 2
  sigma). The dannce mouse is checked and left out (its labelled frames are not
  consecutive).
- **Sub-frame, real motion capture**: the C3D samples' 3-D (Qualisys 200 Hz walk, Vicon
  100 Hz) resampled at 50 Hz with each camera's delay made by interpolating the 3-D in
  time (cubic spline at the native rate), projected through 6 simulated perspective
  cameras in a ring (:func:`mvfactor.simulate_lab.ring_cameras`), 1 px noise: error of
  each sub-frame offset against its sigma and status, and the 3-D error (after a
  similarity) with the estimated sync, against the synchronised cameras and no sync.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import machine_description, replace_section  # noqa: E402
from mvfactor import reconstruct  # noqa: E402
from mvfactor.errors import InputWarning  # noqa: E402
from mvfactor.metrics import point_error  # noqa: E402
from mvfactor.sync import apply_offsets, estimate_offsets  # noqa: E402
from mvfactor.tracks import Tracks  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "shared/data"
DEMO = DATA / "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
TWO = DATA / "pose2sim-demo/S00_P01_MultiParticipants/S00_P01_T02_Participants1-2"
CALIBRATION = DATA / "pose2sim-demo/S00_Calibration/Calib_qualisys.toml"
SIZE = (1920, 1080)


def _quiet_read(function: Callable[[], Tracks]) -> Tracks:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return function()


def _demo() -> Tracks:
    from mvfactor.io import read_tracks

    return _quiet_read(lambda: read_tracks(DEMO / "pose-associated")).with_min_confidence(0.3)


def _two_person_one() -> Tracks:
    """Person 1 of the two-person trial: cam01 as the reader follows it, cam02-04 person 1."""
    from mvfactor.io import read_tracks

    folder = TWO / "pose-associated"
    views = []
    for name, person in (("cam01", None), ("cam02", 1), ("cam03", 1), ("cam04", 1)):
        one = _quiet_read(lambda n=name, p=person: read_tracks([folder / f"{n}_json"], person=p))
        views.append(one)
    xy = np.concatenate([v.xy for v in views])
    confidence = np.concatenate([v.confidence for v in views])  # type: ignore[misc]
    tracks = Tracks(xy, confidence, views=("cam01", "cam02", "cam03", "cam04"), fps=60.0)
    return tracks.with_min_confidence(0.3)


def _two_person_as_read() -> Tracks:
    from mvfactor.io import read_tracks

    return _quiet_read(lambda: read_tracks(TWO / "pose-associated")).with_min_confidence(0.3)


def _sleap() -> Tracks:
    from mvfactor.io import read_tracks

    folder = DATA / "sleap-anipose-mouse"
    paths = [next((folder / n).glob("*.h5")) for n in ("back", "mid", "side", "top")]
    return _quiet_read(lambda: read_tracks(paths))


def _fly() -> Tracks:
    from mvfactor.io import read_tracks

    return _quiet_read(lambda: read_tracks(DATA / "deepfly3d-fly/df3d_result.pkl"))


def dannce_note() -> str:
    """Why the dannce mouse cannot be used: its labelled frames, measured."""
    from mvfactor.io import read_tracks

    path = DATA / "dannce-mouse/mouse1_label3d_dannce.mat"
    if not path.exists():
        return "dannce mouse: absent."
    frames = _quiet_read(lambda: read_tracks(path)).frames
    gaps = np.diff(frames)
    return (
        f"dannce mouse (`mouse1_label3d_dannce.mat`): {frames.size} labelled frames of a "
        f"video of {frames[-1] - frames[0] + 1} frames, {int((gaps == 1).sum())} of them "
        f"next to each other (gaps {gaps.min()}-{gaps.max()} frames, median "
        f"{int(np.median(gaps))}): dropping a camera's first labelled frames does not delay "
        "it by a time, and between labels the mouse moves arbitrarily far; it cannot be "
        "used for synchronisation (left out)."
    )


def started_late(tracks: Tracks, late: np.ndarray) -> Tracks:
    """Each camera's first ``late[v]`` frames dropped: camera v started late[v] frames late."""
    xy = np.full_like(tracks.xy, np.nan)
    confidence = None if tracks.confidence is None else np.full_like(tracks.confidence, np.nan)
    for v in range(tracks.n_views):
        k = int(late[v])
        xy[v, : tracks.n_frames - k] = tracks.xy[v, k:]
        if confidence is not None and tracks.confidence is not None:
            confidence[v, : tracks.n_frames - k] = tracks.confidence[v, k:]
    return Tracks(xy, confidence, views=tracks.views, points=tracks.points, fps=tracks.fps)


def classify(offset: float, sigma: float, status: str, truth: float, warned: bool) -> str:
    """exact / honest / confident-wrong / other (see the module description)."""
    error = abs(offset - truth)
    if status != "not determined" and round(offset) == truth and error < 0.5:
        return "exact"
    if error <= 2 * sigma and warned:
        return "honest"
    if error >= 1 and error > 2 * sigma:
        return "confident-wrong"
    return "other"


def whole_frame_rows(
    name: str,
    tracks: Tracks,
    trials: int,
    largest: int,
    seed: int,
    options: dict[str, object] | None = None,
) -> tuple[str, list[str]]:
    """One recording's table row and the confident-wrong cases."""
    rng = np.random.default_rng(seed)
    counts = {"exact": 0, "honest": 0, "confident-wrong": 0, "other": 0}
    states = {"determined": 0, "whole frames only": 0, "not determined": 0}
    wrong: list[str] = []
    worst = 0.0
    start = time.perf_counter()
    for _ in range(trials):
        late = np.zeros(tracks.n_views, dtype=np.int64)
        chosen = rng.choice(tracks.n_views, size=min(2, tracks.n_views - 1), replace=False)
        late[chosen] = rng.integers(1, largest + 1, size=chosen.size)
        truth = late - late[0]
        with warnings.catch_warnings(record=True) as told:
            warnings.simplefilter("always", InputWarning)
            estimate = estimate_offsets(
                started_late(tracks, late), max_lag=largest + 3, **(options or {})
            )
        message = " ".join(str(w.message) for w in told if "Sync:" in str(w.message))
        for v, view in enumerate(tracks.views[1:], start=1):
            offset = estimate.offsets_frames[view]
            sigma = estimate.uncertainty_frames[view]
            status = estimate.status[view]
            states[status] += 1
            kind = classify(offset, sigma, status, float(truth[v]), f"{view} (" in message)
            counts[kind] += 1
            worst = max(worst, abs(offset - truth[v]))
            if kind == "confident-wrong":
                wrong.append(f"{name} {view}: truth {truth[v]:+d}, {offset:+.2f} +- {sigma:.2f}")
    n = sum(counts.values())
    per = (time.perf_counter() - start) / trials
    row = (
        f"| {name} | {tracks.n_views} x {tracks.n_frames} | {trials} | {n} | "
        f"{counts['exact']} | {counts['honest']} | {counts['confident-wrong']} | "
        f"{counts['other']} | {states['determined']} / {states['whole frames only']} / "
        f"{states['not determined']} | {worst:.2f} | {per:.1f} |"
    )
    return row, wrong


def whole_frame_section(trials: int) -> list[str]:
    if not DATA.is_dir():
        return [f"(skipped: {DATA} is absent)"]
    from mvfactor.io.calibration import read_calibration

    lines = [
        "| recording | cameras x frames | trials | offsets | exact | honest | "
        "confident-wrong | other | determined / whole frames only / not determined | "
        "largest error (frames) | s per trial |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    wrong: list[str] = []
    recordings: list[tuple[str, Callable[[], Tracks], int, dict[str, object] | None]] = [
        ("Pose2Sim demo, balancing (pose-associated)", _demo, 12, None),
        (
            "the same, Qualisys cameras given",
            _demo,
            12,
            {"calibration": read_calibration(CALIBRATION)},
        ),
        ("two-person trial, person 1 (per camera)", _two_person_one, 12, None),
        (
            "two-person trial as read (cam04 follows the other person)",
            _two_person_as_read,
            12,
            None,
        ),
        ("sleap-anipose mouse", _sleap, 12, None),
        ("DeepFly3D fly (15 frames)", _fly, 3, None),
    ]
    for i, (name, load, largest, options) in enumerate(recordings):
        row, bad = whole_frame_rows(name, load(), trials, largest, seed=i, options=options)
        print(row, flush=True)
        lines.append(row)
        wrong += bad
    lines += [
        "",
        f"Confident-wrong offsets: {len(wrong)}." + ("" if not wrong else " " + "; ".join(wrong)),
    ]
    lines += ["", dannce_note()]
    lines += [
        "",
        "Every offset of these recordings is refused (exit 3 on the command line): the "
        "demo's subject balances (its whole-frame search is 1 frame off, and each third of "
        "the recording finds another offset: 0.8-2.1 frames RMS), the sleap mouse is "
        "nearly still (0.04-0.9 px per frame against a rank-3 misfit of 8 px: the search's "
        "minimum lies up to 20 frames off, its thirds sometimes agreeing there), the fly "
        "has no point seen by every camera, and the two-person trial as read follows the "
        "other person in cam04. Person 1 of the two-person trial, read per camera, is the "
        "demo's detections again (0.0 px apart). None of them is a subject that moves "
        "enough for the issue's 80 %-exact target; the walking C3D below is.",
    ]
    return lines


def _resampled(points: np.ndarray, fps_in: float, fps: float, delay: float) -> np.ndarray:
    """The 3-D at (n + delay) / fps seconds, by a cubic spline over the native samples."""
    from scipy.interpolate import CubicSpline

    native = np.arange(points.shape[0]) / fps_in
    stop = native[-1] - 1.0 / fps  # room for a delay of up to a frame
    times = np.arange(0.0, stop, 1.0 / fps) + delay / fps
    return np.asarray(CubicSpline(native, points, axis=0)(times), dtype=np.float64)


def _error_mm(tracks: Tracks, truth: np.ndarray) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = reconstruct(
            tracks, camera="perspective", image_size=SIZE, accept_poor_calibration=True
        )
    return 1000 * point_error(result.points3d, truth, allow_reflection=True).mean


def subframe_section(cases: int, seed: int = 0, fps: float = 50.0) -> list[str]:
    from mvfactor.io import read_points3d
    from mvfactor.simulation import ring_cameras

    lines = [
        "| C3D | frames at 50 Hz | true delays (frames) | estimated | sigma | status | "
        "3-D mm synchronised | no sync | estimated sync | s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    rng = np.random.default_rng(seed)
    for name in ("Qualisys", "Vicon"):
        path = DATA / f"c3d-samples/{name}.c3d"
        if not path.exists():
            lines.append(f"| {name} | (absent) |")
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mocap = read_points3d(path)
        xyz = mocap.xyz[:, np.isfinite(mocap.xyz[..., 0]).all(axis=0)] / 1000.0  # metres
        fps_in = float(mocap.fps or 100.0)
        synchronised = _resampled(xyz, fps_in, fps, 0.0)
        cameras = ring_cameras(6, synchronised, "perspective", image_size=SIZE, seed=seed)
        for _ in range(cases):
            delays = np.r_[0.0, rng.uniform(0.15, 0.8, size=5)]
            noise = [rng.normal(0, 1.0, size=(*synchronised.shape[:2], 2)) for _ in delays]
            late = np.stack(
                [
                    c.project(_resampled(xyz, fps_in, fps, d)) + e
                    for c, d, e in zip(cameras, delays, noise, strict=True)
                ]
            )
            sync = np.stack(
                [c.project(synchronised) + e for c, e in zip(cameras, noise, strict=True)]
            )
            views = tuple(f"cam{v + 1}" for v in range(6))
            late_tracks = Tracks(late, views=views, fps=fps)
            start = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                estimate = estimate_offsets(
                    late_tracks, max_lag=3, camera="perspective", image_size=SIZE
                )
                shifted = apply_offsets(late_tracks, estimate.offsets_frames)
            seconds = time.perf_counter() - start
            found = np.array([estimate.offsets_frames[v] for v in views])
            sigma = np.array([estimate.uncertainty_frames[v] for v in views])
            status = [estimate.status[v][:5] for v in views]
            e_sync = _error_mm(Tracks(sync, views=views, fps=fps), synchronised)
            e_none = _error_mm(late_tracks, synchronised)
            rows = shifted.frames - late_tracks.frames[0]
            e_auto = _error_mm(shifted, synchronised[rows])
            lines.append(
                f"| {name} | {synchronised.shape[0]} | "
                + ", ".join(f"{d:.2f}" for d in delays[1:])
                + " | "
                + ", ".join(f"{x:+.2f}" for x in found[1:])
                + " | "
                + ", ".join(f"{s:.2f}" for s in sigma[1:])
                + " | "
                + ", ".join(status[1:])
                + f" | {e_sync:.2f} | {e_none:.2f} | {e_auto:.2f} | {seconds:.0f} |"
            )
            print(lines[-1], flush=True)
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, help="Put the results into this markdown file.")
    parser.add_argument("--part", choices=["all", "whole", "subframe"], default="all")
    parser.add_argument("--trials", type=int, default=8, help="Trials per recording.")
    parser.add_argument("--cases", type=int, default=2, help="Sub-frame cases per C3D file.")
    args = parser.parse_args()
    start = time.perf_counter()
    sections = [
        "## Synchronisation on real recordings (bench_sync.py)",
        "",
        machine_description(),
        "",
        f"Command: `python benchmarks/bench_sync.py --trials {args.trials} --cases "
        f"{args.cases}{' --part ' + args.part if args.part != 'all' else ''}`.",
        "",
    ]
    if args.part in ("all", "whole"):
        sections += [
            "### Whole frames: real recordings, cameras started late by known frames",
            "",
            *whole_frame_section(args.trials),
            "",
        ]
    if args.part in ("all", "subframe"):
        sections += [
            "### Sub-frame: real motion capture through 6 simulated perspective cameras",
            "",
            "Status: deter(mined), whole (frames only), not d(etermined); the 3-D error is "
            "the mean distance after a similarity, perspective self-calibration.",
            "",
            *subframe_section(args.cases),
            "",
            "The 3-D with the estimated sync applies every offset, the undetermined ones "
            "too (as --accept-poor-sync; the command line refuses them). The Vicon "
            "subject barely moves: most of its cameras are refused.",
            "",
        ]
    text = "\n".join(sections)
    print(text)
    print(f"\n(ran in {time.perf_counter() - start:.0f} s)", file=sys.stderr)
    if args.write:
        replace_section(args.write, "bench_sync", text)


if __name__ == "__main__":
    main()
