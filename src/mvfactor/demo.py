"""``mvfactor demo``: the paper's experiment on the built-in motions.

Three cameras (F = 3) see fifteen points (P = 15) of a simulated person
standing up from and sitting down on a chair (T = 65) and walking (T = 40).
Both motions are recovered by Algorithm S and Algorithm R; the computation
times are set beside the paper's (Tables 1-2, a SparcStation 20), and the
errors are measured three ways: the paper's e_p(t) (Eq. 6-7), the reprojection
error, and the 3-D error against the simulator's truth.
"""

from __future__ import annotations

import functools
import platform
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from mvfactor.affine.measurement import image_centroids
from mvfactor.cameras import AffineCamera, project
from mvfactor.io.atomic import to_jsonable, write_json_atomic
from mvfactor.metrics import point_error, relative_recovery_error
from mvfactor.pipeline import reconstruct
from mvfactor.result import Reconstruction
from mvfactor.simulation import MOTIONS, SKELETON_EDGES, Simulation, simulate

__all__ = ["PAPER_SECONDS", "run_demo"]

#: The paper's computation times on a SparcStation 20 (Tables 1 and 2), seconds.
PAPER_SECONDS = {
    ("sit-stand", "R"): 0.799968,
    ("walk", "R"): 0.400048,
    ("sit-stand", "S"): 6.149754,
    ("walk", "S"): 2.349906,
}

DEMO_VIEWS = 3
DEMO_CAMERA = "weak-perspective"

#: Why S/R is not the paper's: printed under the timing table.
TIMING_NOTE = (
    "The paper's times are its own implementation on a SparcStation 20 (1990s), where",
    "the SVD of the 2F x PT matrix W~ (Eq. 4) made Algorithm S 6-8 times slower than",
    "Algorithm R's T small factorizations. Here numpy's BLAS/LAPACK factorizes W~ in a",
    "few vectorised calls, while Algorithm R loops over the T frames in Python: S/R",
    "measures the two implementations and the machine, not the algorithms.",
)


def _e_p_note(rows: list[tuple[str, Any, dict[str, Any]]]) -> tuple[str, ...]:
    """Return the lines saying what e_p measures, and why its maxima far exceed its means."""
    peaks = [entry[a]["e_p_max_at"] for _, _, entry in rows for a in ("S", "R")]
    near = [peak["distance_px"] for peak in peaks]
    median = float(np.median([peak["median_distance_px"] for peak in peaks]))
    where = "; ".join(
        f"{motion} {a}: {entry[a]['e_p_max_at']['point']}, frame {entry[a]['e_p_max_at']['frame']}"
        for motion, _, entry in rows
        for a in ("S", "R")
    )
    return (
        "e_p(t) (the paper's Eq. 6-7): in camera 1, the relative difference between a",
        "point's measured and recovered distance from the image centroid, each over point",
        "1's at frame 1 (free of the scale). It divides by the measured distance: the",
        f"maxima are at points {min(near):.1f}-{max(near):.1f} px from the centroid (the "
        f"median point is {median:.0f} px away),",
        "where the pixel of noise is most of the distance. The means and the 3-D errors",
        f"are the typical accuracy. The maxima: {where}.",
    )


def _median_seconds(run: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def recovery_error_camera1(result: Reconstruction, simulation: Simulation) -> np.ndarray:
    """e_p(t) in camera 1 (Eq. 6-7) for a reconstruction of ``simulation``."""
    xy = simulation.tracks.xy
    centroid = image_centroids(xy)
    measured = xy[0] - centroid[0]  # m~_1p(t), Eq. 2
    camera = result.cameras[0]
    assert isinstance(camera, AffineCamera)  # the demo runs the factorization only
    recovered = project([camera], result.points3d)[0] - camera.offset
    return relative_recovery_error(measured, recovered)


def _evaluate(result: Reconstruction, simulation: Simulation) -> dict[str, Any]:
    ep = recovery_error_camera1(result, simulation)
    error = point_error(result.points3d, simulation.points3d, allow_reflection=True)
    xy = simulation.tracks.xy
    distance = np.linalg.norm(xy[0] - image_centroids(xy)[0], axis=-1)  # l~_1p(t), Eq. 6
    frame, point = np.unravel_index(int(np.nanargmax(ep)), ep.shape)
    return {
        "e_p_mean": float(np.nanmean(ep)),
        "e_p_max": float(np.nanmax(ep)),
        # where e_p peaks: the point's measured distance from the centroid (Eq. 7 divides
        # by it), against the median distance
        "e_p_max_at": {
            "point": simulation.tracks.points[point],
            "frame": int(simulation.tracks.frames[frame]),
            "distance_px": float(distance[frame, point]),
            "median_distance_px": float(np.nanmedian(distance)),
        },
        "reprojection_rms_px": float(
            np.sqrt(
                np.sum(result.reprojection_rms**2 * result.n_reprojected)
                / np.sum(result.n_reprojected)
            )
        ),
        "error_3d_mean_mm": 1000.0 * error.mean,
        "error_3d_relative": error.relative,
        "mirror_image": error.transform.is_reflection,
        "e_p": ep,
    }


#: The paper's figure numbers per motion: (recovered motion, recovery errors).
_PAPER_FIGURES = {"sit-stand": (2, 3), "walk": (5, 6)}


def _figures(
    out: Path,
    motion: str,
    simulation: Simulation,
    results: dict[str, Reconstruction],
    evaluations: dict[str, dict[str, Any]],
) -> list[Path]:
    from matplotlib.figure import Figure

    from mvfactor.report.plots import (
        plot_recovered_points,
        plot_relative_error,
        plot_stick_figures,
    )

    written = []
    s_result = results["S"]
    recovered, errors = _PAPER_FIGURES[motion]
    # Fig. 2 (5 for walking): all recovered points at each camera, one panel each, and
    # part of the motion sequence below them.
    fig = Figure(figsize=(4 * DEMO_VIEWS, 7), layout="constrained")
    grid = fig.add_gridspec(2, DEMO_VIEWS)
    reprojected = s_result.reproject()
    for f in range(DEMO_VIEWS):
        plot_recovered_points(
            reprojected[f],
            simulation.tracks.xy[f],
            ax=fig.add_subplot(grid[0, f]),
            image_size=simulation.cameras[f].image_size,
            title=f"({'abcdefgh'[f]}) {s_result.views[f]}: all recovered points",
        )
    n_frames = s_result.points3d.shape[0]
    frames = np.linspace(0, n_frames - 1, 8).round().astype(int).tolist()
    plot_stick_figures(
        s_result.points3d,
        SKELETON_EDGES,
        frames,
        ax=fig.add_subplot(grid[1, :]),
        title=f"({'abcdefgh'[DEMO_VIEWS]}) part of the motion sequence (Algorithm S, "
        "camera 1's view)",
    )
    fig.suptitle(f"{motion}: motion recovered by Algorithm S (cf. the paper's Fig. {recovered})")
    written.append(out / f"fig{recovered}_{motion}_recovered.png")
    _save(fig, written[-1])
    # Fig. 3 (6 for walking): e_p(t) of all PT points, S beside R on one scale.
    fig = Figure(figsize=(10, 3.6), layout="constrained")
    top = max(float(np.nanmax(evaluations[a]["e_p"])) for a in ("S", "R"))
    for slot, algorithm in enumerate(("S", "R")):
        plot_relative_error(
            evaluations[algorithm]["e_p"],
            ax=fig.add_subplot(1, 2, slot + 1),
            ylim=1.05 * top,
            title=f"({'ab'[slot]}) Algorithm {algorithm}",
        )
    fig.suptitle(
        f"{motion}: errors of all PT = {n_frames * 15} recovered points (cf. the paper's "
        f"Fig. {errors})"
    )
    written.append(out / f"fig{errors}_{motion}_errors.png")
    _save(fig, written[-1])
    return written


def _save(fig: Any, path: Path) -> None:
    from mvfactor.io.atomic import atomic_write

    # A fixed creation date keeps the same input's PNG byte-identical.
    with atomic_write(path, "wb") as file:
        fig.savefig(file, format="png", dpi=100, metadata={"Software": None})


def run_demo(
    out: Path | None,
    *,
    repeats: int = 25,
    noise_px: float = 1.0,
    seed: int = 0,
    echo: Callable[[str], Any] = print,
) -> dict[str, Any]:
    """Run the paper's experiment; print the tables; write figures and summary.json.

    Parameters
    ----------
    out : path or None
        Folder for the figures and ``summary.json``; None writes nothing.
    repeats : int
        Timing runs per algorithm and motion; the median is reported.
    noise_px : float
        Standard deviation of the pixel noise added to the simulated tracks.
    seed : int
        Seed of the simulation.
    echo : callable
        Where the tables are printed.

    Returns
    -------
    dict
        What ``summary.json`` holds.

    """
    summary: dict[str, Any] = {
        "experiment": "Tan, Kawabata & Ishikawa: Algorithms S and R on simulated motions",
        "n_views": DEMO_VIEWS,
        "camera_model": DEMO_CAMERA,
        "noise_px": noise_px,
        "seed": seed,
        "repeats": repeats,
        "machine": f"{platform.machine()} {platform.system()}, Python {platform.python_version()}",
        "motions": {},
    }
    rows = []
    for motion in MOTIONS:
        simulation = simulate(
            motion, n_views=DEMO_VIEWS, camera=DEMO_CAMERA, noise_px=noise_px, seed=seed
        )
        tracks = simulation.tracks
        results: dict[str, Reconstruction] = {}
        evaluations: dict[str, dict[str, Any]] = {}
        entry: dict[str, Any] = {"n_frames": tracks.n_frames, "n_points": tracks.n_points}
        for algorithm in ("S", "R"):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                results[algorithm] = reconstruct(tracks, algorithm=algorithm, camera=DEMO_CAMERA)
                seconds = _median_seconds(
                    functools.partial(
                        reconstruct, tracks, algorithm=algorithm, camera=DEMO_CAMERA
                    ),
                    repeats,
                )
            evaluations[algorithm] = _evaluate(results[algorithm], simulation)
            entry[algorithm] = {
                "seconds_median": seconds,
                "paper_seconds_sparcstation20": PAPER_SECONDS[(motion, algorithm)],
                **{k: v for k, v in evaluations[algorithm].items() if k != "e_p"},
                "warnings": sorted({str(w.message) for w in caught}),
            }
        entry["time_ratio_S_over_R"] = entry["S"]["seconds_median"] / entry["R"]["seconds_median"]
        entry["paper_time_ratio_S_over_R"] = (
            PAPER_SECONDS[(motion, "S")] / PAPER_SECONDS[(motion, "R")]
        )
        summary["motions"][motion] = entry
        rows.append((motion, tracks, entry))
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            entry["figures"] = [
                p.name for p in _figures(out, motion, simulation, results, evaluations)
            ]

    echo(
        f"Computation time, median of {repeats} runs, next to the paper's SparcStation 20 "
        "(Tables 1-2)"
    )
    echo(
        f"{'motion':<10} {'T':>3} {'PT':>4}   {'Algorithm R':>11} {'(paper)':>9}   "
        f"{'Algorithm S':>11} {'(paper)':>9}   {'S/R':>5} {'(paper)':>7}"
    )
    for motion, tracks, entry in rows:
        echo(
            f"{motion:<10} {tracks.n_frames:>3} {tracks.n_frames * tracks.n_points:>4}   "
            f"{1e3 * entry['R']['seconds_median']:>8.3f} ms {entry['R']['paper_seconds_sparcstation20']:>7.3f} s   "  # noqa: E501
            f"{1e3 * entry['S']['seconds_median']:>8.3f} ms {entry['S']['paper_seconds_sparcstation20']:>7.3f} s   "  # noqa: E501
            f"{entry['time_ratio_S_over_R']:>5.2f} {entry['paper_time_ratio_S_over_R']:>7.2f}"
        )
    for line in TIMING_NOTE:
        echo(line)
    echo("")
    echo(
        f"Errors (F = {DEMO_VIEWS}, P = 15, {DEMO_CAMERA} cameras, {noise_px:g} px noise; "
        "3-D error after the best similarity alignment, mirror allowed)"
    )
    echo(
        f"{'motion':<10} {'algorithm':<9} {'e_p mean':>9} {'e_p max':>9} "
        f"{'reproj RMS px':>13} {'3-D mean mm':>11} {'3-D relative':>12}"
    )
    for motion, _, entry in rows:
        for algorithm in ("S", "R"):
            e = entry[algorithm]
            echo(
                f"{motion:<10} {algorithm:<9} {e['e_p_mean']:>9.4f} {e['e_p_max']:>9.4f} "
                f"{e['reprojection_rms_px']:>13.3f} {e['error_3d_mean_mm']:>11.2f} "
                f"{e['error_3d_relative']:>12.4f}"
            )
    for line in _e_p_note(rows):
        echo(line)
    summary["notes"] = {"timing": " ".join(TIMING_NOTE), "e_p": " ".join(_e_p_note(rows))}
    if out is not None:
        write_json_atomic(out / "summary.json", to_jsonable(summary))
        echo("")
        echo(f"Wrote figures and summary.json to {out}/")
    return summary
