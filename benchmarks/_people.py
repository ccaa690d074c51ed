"""The people part of ``bench_people_sync.py``: every person, associated without a calibration.

Simulated lab (:func:`mvfactor.simulate_lab.simulate_people`, 4 cameras, 15 keypoints,
30 Hz, people walking through each other's lines of sight, each camera's own 2-D tracks
with one identity switch): per number of people, the identity errors (detections given
to a person whose majority is someone else), the coverage (of each person's (frame,
keypoint) pairs seen by 2+ cameras, those associated to them; the worst person), and
each person's 3-D error (perspective self-calibration of everyone at once, one
similarity to the truth) against that person reconstructed alone from the same
detections; then the association's time against people and frames.

    python benchmarks/bench_people_sync.py --part people [--quick] [--write BENCHMARKS.md]
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import machine_description  # noqa: E402
from mvfactor.alignment import align_similarity  # noqa: E402
from mvfactor.people import associate_people  # noqa: E402
from mvfactor.reconstruct import reconstruct  # noqa: E402
from mvfactor.simulation import simulate_people  # noqa: E402

SIZE = (1920, 1088)
OPTIONS = {"accept_poor_calibration": True}


def _associate(sim, camera: str = "perspective"):  # type: ignore[no-untyped-def]
    if camera != "perspective":
        return associate_people(sim.detections, camera=camera)
    return associate_people(
        sim.detections, camera="perspective", image_size=SIZE, reconstruct_options=OPTIONS
    )


def _reconstruct(tracks, camera: str = "perspective"):  # type: ignore[no-untyped-def]
    if camera != "perspective":
        return reconstruct(tracks, camera=camera)
    return reconstruct(tracks, camera="perspective", image_size=SIZE, **OPTIONS)


def quality(
    n_people: int, n_frames: int, seed: int, camera: str = "perspective", distance: float = 8.0
) -> dict[str, float]:
    sim = simulate_people(
        n_people, n_frames=n_frames, seed=seed, distance=distance, focal=1400 * distance / 8
    )
    start = time.perf_counter()
    association = _associate(sim, camera)
    seconds = time.perf_counter() - start
    mapping = {}
    wrong = 0
    for person in association.people:
        truth = sim.slot_person[association.assignment == person]
        values, counts = np.unique(truth, return_counts=True)
        mapping[person] = int(values[np.argmax(counts)])
        wrong += int(np.count_nonzero(truth != mapping[person]))
    n_points = sim.detections.n_points
    coverage = []
    for truth in range(n_people):
        expected = sim.person_tracks(truth).observed.sum(axis=0) >= 2
        best = 0.0
        for person, who in mapping.items():
            if who == truth:
                cols = slice((person - 1) * n_points, person * n_points)
                got = association.tracks.observed[:, :, cols].sum(axis=0) >= 2
                best = max(best, float((got & expected).sum() / expected.sum()))
        coverage.append(best)
    together = _reconstruct(association.tracks, camera).points3d
    together = together.reshape(n_frames, -1, n_points, 3)
    truth_all = np.stack([sim.points3d[mapping[p]] for p in association.people], axis=1)
    mirror = camera != "perspective"  # an affine reconstruction's mirror is undetermined
    aligned = align_similarity(together, truth_all, allow_reflection=mirror)(together)
    ratios, errors = [], []
    for index, person in enumerate(association.people):
        truth = sim.points3d[mapping[person]]
        error = float(np.nanmean(np.linalg.norm(aligned[:, index] - truth, axis=-1)))
        alone = _reconstruct(sim.person_tracks(mapping[person]), camera).points3d
        transform = align_similarity(alone, truth, allow_reflection=mirror)
        alone_error = float(np.nanmean(np.linalg.norm(transform(alone) - truth, axis=-1)))
        errors.append(1000 * error)
        ratios.append(error / alone_error)
    return {
        "people_found": len(association.people),
        "wrong": wrong,
        "coverage": min(coverage),
        "error_mm": float(np.mean(errors)),
        "worst_ratio": max(ratios),
        "seconds": seconds,
    }


def timing(n_people: int, n_frames: int) -> float:
    sim = simulate_people(n_people, n_frames=n_frames, seed=7)
    start = time.perf_counter()
    _associate(sim)
    return time.perf_counter() - start


def people_section(quick: bool) -> str:
    """The BENCHMARKS.md section ``people``, measured."""
    warnings.simplefilter("ignore")
    lines = [
        "## Every person, associated without a calibration "
        "(`benchmarks/bench_people_sync.py --part people`)",
        "",
        f"Machine: {machine_description()}.",
        "",
        "Simulated lab, 4 cameras, 15 keypoints, 30 Hz, per-camera 2-D tracks with one "
        "switch each, perspective self-calibration (seed person, then everyone at once).",
        "",
        "| people | frames | found | wrong detections | worst coverage | mean 3-D error "
        "(mm) | worst error / alone | association (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    frames = 200 if quick else 300
    for n_people in (2, 3) if quick else (2, 3, 4, 5):
        r = quality(n_people, frames, seed=n_people)
        line = (
            f"| {n_people} | {frames} | {r['people_found']} | {r['wrong']} | "
            f"{100 * r['coverage']:.1f} % | {r['error_mm']:.1f} | {r['worst_ratio']:.2f} | "
            f"{r['seconds']:.1f} |"
        )
        print(line, flush=True)
        lines.append(line)
    lines += [
        "",
        "The default camera model, weak perspective (affine), on the same scene: people "
        "walking +-1.5 m at 8 m from the cameras misfit it, and it mixes people up; at "
        '16 m (focal lengths doubled) less so. Use `camera="perspective"` for people '
        "walking about a room.",
        "",
        "| people | frames | cameras at | found | wrong detections | worst coverage | "
        "mean 3-D error (mm) | worst error / alone |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for distance in (8.0, 16.0):
        r = quality(3, frames, seed=3, camera="weak-perspective", distance=distance)
        line = (
            f"| 3 | {frames} | {distance:.0f} m | {r['people_found']} | {r['wrong']} | "
            f"{100 * r['coverage']:.1f} % | {r['error_mm']:.1f} | {r['worst_ratio']:.2f} |"
        )
        print(line, flush=True)
        lines.append(line)
    lines += ["", "| people | frames | association (s) |", "|---|---|---|"]
    sizes = [(5, 250), (5, 500)] if quick else [(2, 1000), (5, 250), (5, 500), (5, 1000)]
    for n_people, n_frames in sizes:
        seconds = timing(n_people, n_frames)
        line = f"| {n_people} | {n_frames} | {seconds:.1f} |"
        print(line, flush=True)
        lines.append(line)
    return "\n".join(lines)
