"""Every person and synchronisation from the keypoints: association, offsets, time.

Run:  python benchmarks/bench_people_sync.py [--part all|people|sync] [--write BENCHMARKS.md]
      [--quick]

- People (``_people.py``, BENCHMARKS.md section ``people``): simulated 2-5 people walking
  through each other's lines of sight: identity errors, coverage, 3-D error against each
  person alone, time against people and frames.

- Whole frames, the Pose2Sim demo (../shared/data; skipped when absent): one camera's
  first k frames dropped and the rest renumbered, k = 0..30, each of the 4 cameras:
  how many of the 124 cases come out exact (:func:`mvfactor.sync.whole_frame_offsets`).
- Sub-frame, the simulated lab (each camera simulated at its own start time, 4 cameras,
  perspective): motions x frame rates x offsets: the error of each offset, and the
  3-D error (after a similarity) of the synchronised recording, of the delayed one
  without sync and with ``estimate_offsets`` + ``apply_offsets``.
- Time of ``estimate_offsets`` against the number of frames.

The sync part goes to the section ``bench_people_sync``.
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
from mvfactor.metrics import point_error  # noqa: E402
from mvfactor.simulation import unsynchronised_lab  # noqa: E402
from mvfactor.sync import apply_offsets, estimate_offsets, whole_frame_offsets  # noqa: E402
from mvfactor.tracks import Tracks  # noqa: E402

DEMO = (
    Path(__file__).resolve().parents[2]
    / "shared/data/pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
    / "pose-associated"
)
SIZE = (1088, 1920)


def whole_frame_table(ks: range) -> list[str]:
    if not DEMO.is_dir():
        return [f"(skipped: {DEMO} is absent)"]
    from mvfactor.io import read_tracks

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tracks = read_tracks(DEMO, format="openpose").with_min_confidence(0.3)
    rows = ["| camera dropped | cases | exact | largest error (frames) |", "|---|---|---|---|"]
    total = exact_total = 0
    for c, view in enumerate(tracks.views):
        exact, worst = 0, 0
        for k in ks:
            xy = np.full_like(tracks.xy, np.nan)
            xy[:] = tracks.xy
            xy[c] = np.nan
            xy[c, : tracks.n_frames - k] = tracks.xy[c, k:]
            shifted = Tracks(xy, views=tracks.views, points=tracks.points)
            truth = np.zeros(tracks.n_views, dtype=int)
            truth[c] = k
            truth -= truth[0]
            found = np.array(list(whole_frame_offsets(shifted, max_lag=max(ks) + 2).values()))
            exact += int(np.array_equal(found, truth))
            worst = max(worst, int(np.abs(found - truth).max()))
        rows.append(f"| {view} | {len(ks)} | {exact} | {worst} |")
        total += len(ks)
        exact_total += exact
    rows.append(f"| all | {total} | {exact_total} | |")
    return rows


def _error(tracks: Tracks, truth: np.ndarray) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = reconstruct(tracks, camera="perspective", image_size=SIZE)
    return 1000 * point_error(result.points3d, truth, allow_reflection=True).mean


def subframe_table(cases: list[tuple[float, float, list[float]]], n_frames: int) -> list[str]:
    rows = [
        "| start (s) | fps | true offsets | error of each offset (frames) | "
        "3-D mm synchronised | without sync | with sync |",
        "|---|---|---|---|---|---|---|",
    ]
    for start, fps, delays in cases:
        lab, late = unsynchronised_lab(
            delays, n_frames=n_frames, fps=fps, seed=1, start_time=start
        )
        estimate = estimate_offsets(late.tracks, max_lag=3, camera="perspective", image_size=SIZE)
        found = np.array([estimate.offsets_frames[v] for v in late.tracks.views])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            synced = apply_offsets(late.tracks, estimate.offsets_frames)
        e_sync = _error(lab.tracks, lab.points3d)
        e_none = _error(late.tracks, lab.points3d)
        e_auto = _error(synced, lab.points3d[synced.frames - lab.tracks.frames[0]])
        errors = ", ".join(f"{x:+.3f}" for x in (found - np.array(delays))[1:])
        rows.append(
            f"| {start:g} | {fps:g} | {', '.join(f'{d:g}' for d in delays[1:])} | {errors} | "
            f"{e_sync:.2f} | {e_none:.2f} | {e_auto:.2f} |"
        )
    return rows


def timing_table(frame_counts: list[int]) -> list[str]:
    rows = ["| frames | whole frames (s) | whole + sub-frame (s) |", "|---|---|---|"]
    for n in frame_counts:
        _, late = unsynchronised_lab([0, 2, 5, 1], n_frames=n, fps=50.0, seed=0, start_time=1.0)
        t0 = time.perf_counter()
        whole_frame_offsets(late.tracks, max_lag=8)
        t1 = time.perf_counter()
        estimate_offsets(late.tracks, max_lag=8, camera="perspective", image_size=SIZE)
        t2 = time.perf_counter()
        rows.append(f"| {n} | {t1 - t0:.1f} | {t2 - t1:.1f} |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, help="Put the results into this markdown file.")
    parser.add_argument("--quick", action="store_true", help="Fewer cases.")
    parser.add_argument(
        "--part", choices=["all", "people", "sync"], default="all", help="What to measure."
    )
    args = parser.parse_args()
    start = time.perf_counter()
    if args.part in ("all", "people"):
        from _people import people_section

        people = people_section(args.quick)
        print(people)
        if args.write:
            replace_section(args.write, "people", people)
    if args.part == "people":
        return
    ks = range(0, 31, 10) if args.quick else range(0, 31)
    cases = [(0.0, 50.0, [0.0, 0.35, 0.8, 0.15])]
    if not args.quick:
        cases += [
            (5.0, 30.0, [0.0, 0.5, 0.2, 0.9]),
            (10.0, 100.0, [0.0, 0.1, 0.6, 0.4]),
        ]
    sections = [
        "## Synchronisation from the keypoints (bench_people_sync.py, sync part)",
        "",
        machine_description(),
        "",
        "### Whole frames: the Pose2Sim demo, one camera's first k frames dropped",
        "",
        f"k = {ks.start}..{ks.stop - 1} (step {ks.step}), each camera; exact: every offset.",
        "",
        *whole_frame_table(ks),
        "",
        "### Sub-frame: the simulated lab (4 cameras, 150 frames, perspective)",
        "",
        *subframe_table(cases, 150),
        "",
        "### Time of estimate_offsets (simulated lab, 4 cameras)",
        "",
        *timing_table([100, 200] if args.quick else [100, 200, 400]),
    ]
    text = "\n".join(sections)
    print(text)
    print(f"\n(ran in {time.perf_counter() - start:.0f} s)", file=sys.stderr)
    if args.write:
        replace_section(args.write, "bench_people_sync", text)


if __name__ == "__main__":
    main()
