"""Missing and unreliable detections: the robust Algorithm S against two baselines.

Run:  python benchmarks/bench_missing.py [--write BENCHMARKS.md] [--quick]
                                          [--part self-occlusion] [--seeds N]

On the simulator (sit-stand and walk, 4 weak-perspective cameras at different
distances, 1 px noise, several seeds), the tracks are damaged by
:func:`damage_tracks` -- detections removed at random and in occlusion blocks of
15 frames, gross errors of 40-200 px added at lower confidence -- and three
reconstructions of the same damaged tracks are measured in the same run:

- **robust**: ``reconstruct(tracks, robust=True)``, the robust Algorithm S of
  :mod:`mvfactor.robust` (every observation, confidence-weighted, outliers rejected);
- **complete columns**: the paper's plain Algorithm S (``robust=False``) keeping only
  the points every view sees (the others set to NaN);
- **mean fill**: every missing entry filled with the mean of its (view, point) over
  the frames where it is seen, then the plain Algorithm S on the filled, complete
  tracks; every point is returned.

Measured: the mean 3-D error (mm, after the best similarity alignment to the truth,
mirror allowed) over the returned points among the (frame, point) pairs that at
least two views see, and the coverage: the fraction of those pairs that get a 3-D
point. Then the issue's "must show" line (30% missing, half at random and half in
15-frame blocks, plus 5% outliers) against the same reconstruction of the undamaged
tracks, and the time per reconstruction.

**Self-occlusion** (``--part self-occlusion`` runs it alone; its own section of the
report): rings of 4, 6 and 8 weak-perspective cameras around the replayed Pose2Sim
motion and the simulator's walk (:func:`mvfactor.simulate_lab.ring_cameras`), each
keypoint hidden from the cameras on the far side of the body
(:func:`mvfactor.simulate_lab.hidden_by_own_body`), so that almost no point is seen by
every camera. Coverage, error and time of the robust path against the same cameras
seeing everything; a refusal is reported with its message.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import interleaved_medians, machine_description, replace_section  # noqa: E402
from mvfactor import reconstruct, simulate  # noqa: E402
from mvfactor.errors import FactorizationError, InputError  # noqa: E402
from mvfactor.io import read_points3d  # noqa: E402
from mvfactor.metrics import point_error  # noqa: E402
from mvfactor.robust import DOWN_WEIGHTED, REJECTED, USED  # noqa: E402
from mvfactor.simulation import MOTIONS as SIMULATED_MOTIONS  # noqa: E402
from mvfactor.simulation import (  # noqa: E402
    POINT_NAMES,
    SIDE_MARGIN_DEG,
    SimulatedCamera,
    hidden_by_own_body,
    human_motion,
    place_cameras,
    ring_cameras,
)
from mvfactor.tracks import Tracks  # noqa: E402

MOTIONS = ("sit-stand", "walk")
N_VIEWS = 4
NOISE_PX = 1.0
BLOCK_FRAMES = 15
OUTLIER_PX = (40.0, 200.0)
INLIER_CONFIDENCE = (0.7, 1.0)
OUTLIER_CONFIDENCE = (0.2, 0.6)
#: How confidence relates to the damage: (clean, outlier) uniform ranges, or None for
#: every confidence 1. "separating" is the benchmark's first model (confidence alone
#: nearly tells the outliers); "overlapping" is a detector's left/right swap or another
#: person's wrist, at high confidence; "uninformative" gives confidence no say at all.
CONFIDENCE_MODELS: dict[str, tuple[tuple[float, float], tuple[float, float]] | None] = {
    "separating": (INLIER_CONFIDENCE, OUTLIER_CONFIDENCE),
    "overlapping": ((0.6, 1.0), (0.3, 0.7)),
    "uninformative": None,
}
#: The issue's ratio targets per confidence model.
TARGET_RATIOS = {"separating": 1.5, "overlapping": 1.5, "uninformative": 1.7}
#: A returned point farther from the truth than this many robust sigmas of the undamaged
#: reconstruction's 3-D error is a gross error that got through.
GROSS_SIGMAS = 10.0
#: The median of the length of a 3-D Gaussian vector with unit sigma per axis.
_MAXWELL_MEDIAN = 1.5382
#: A recorded motion that is not in the simulator's library: Pose2Sim's own 3-D of its
#: demo (balancing, 21 keypoints, 100 frames at 60 Hz), played back through simulated
#: cameras. Read in place; left out when ../shared is absent.
REPLAYED = "pose2sim-demo"
REPLAYED_TRC = (
    Path(__file__).resolve().parents[1].parent
    / "shared/data/pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
    / "pose-3d/S00_P00_T01_BalancingTrial_0-100_filt_butterworth.trc"
)
BLOCKS = ("random", "blocks", "mixed")
BLOCK_LABELS = (("random", "at random"), ("blocks", f"in {BLOCK_FRAMES}-frame blocks"))
#: The issue's "must show" targets.
TARGET_RATIO, TARGET_MM, TARGET_COVERAGE = 1.5, 10.0, 0.95
#: A returned point this far from the truth is a gross failure, not noise.
GROSS_MM = 100.0

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


# ---------------------------------------------------------------------- damage


@dataclass(frozen=True)
class Damage:
    """Damaged tracks and what was done to them.

    Attributes
    ----------
    tracks : Tracks
        The damaged tracks: NaN where removed; gross errors added; confidence
        U(0.7, 1.0) for the clean detections, U(0.2, 0.6) for the outliers.
    removed : (n_views, n_frames, n_points) bool array
        Detections removed (they were seen in the input).
    outlier : (n_views, n_frames, n_points) bool array
        Detections moved by a gross error.
    """

    tracks: Tracks
    removed: BoolArray
    outlier: BoolArray


def damage_tracks(
    tracks: Tracks,
    missing: float = 0.0,
    outliers: float = 0.0,
    *,
    block: str = "mixed",
    block_frames: int = BLOCK_FRAMES,
    outlier_px: tuple[float, float] = OUTLIER_PX,
    seed: int = 0,
    confidence: str = "separating",
) -> Damage:
    """Remove and corrupt detections of ``tracks``, seeded.

    Parameters
    ----------
    tracks : Tracks
        The input, usually from :func:`mvfactor.simulate`.
    missing : float
        Fraction of the seen detections to remove (exactly, after rounding).
    outliers : float
        Fraction of the remaining detections to move by a gross error: a distance
        uniform in ``outlier_px`` in a uniformly random direction.
    block : {"random", "blocks", "mixed"}
        How detections are removed: each independently at random; in occlusion
        blocks of ``block_frames`` consecutive frames of one point in one view (blocks
        start uniformly within the recording and may overlap; the last one is cut to
        hit the fraction); or half in blocks and half at random (the issue's case).
    seed : int
        Seed of ``np.random.default_rng``: same arguments, same damage.
    confidence : {"separating", "overlapping", "uninformative"}
        How the confidence of a detection relates to its damage
        (:data:`CONFIDENCE_MODELS`).

    Returns
    -------
    Damage
    """
    if block not in BLOCKS:
        raise ValueError(f"Expected `block` to be one of {BLOCKS}, got {block!r}.")
    if not (0.0 <= missing < 1.0 and 0.0 <= outliers < 1.0):
        raise ValueError(f"Expected fractions in [0, 1), got {missing} and {outliers}.")
    rng = np.random.default_rng(seed)
    xy = tracks.xy.copy()
    n_views, n_frames, n_points, _ = xy.shape
    observed = ~np.isnan(xy[..., 0])
    removed = np.zeros(observed.shape, dtype=bool)
    n_remove = round(missing * np.count_nonzero(observed))
    n_in_blocks = {"random": 0, "blocks": n_remove, "mixed": n_remove // 2}[block]
    length = min(block_frames, n_frames)
    n_done = 0
    while n_done < n_in_blocks:
        view, point = rng.integers(n_views), rng.integers(n_points)
        frames = np.arange(length) + rng.integers(n_frames - length + 1)
        new = frames[observed[view, frames, point] & ~removed[view, frames, point]]
        new = new[: n_in_blocks - n_done]
        removed[view, new, point] = True
        n_done += new.size
    candidates = np.flatnonzero(observed & ~removed)
    at_random = rng.choice(candidates, size=n_remove - n_done, replace=False)
    removed.flat[at_random] = True
    xy[removed] = np.nan

    remaining = np.flatnonzero(observed & ~removed)
    outlier = np.zeros(observed.shape, dtype=bool)
    n_outliers = round(outliers * remaining.size)
    outlier.flat[rng.choice(remaining, size=n_outliers, replace=False)] = True
    distance = rng.uniform(*outlier_px, size=n_outliers)
    angle = rng.uniform(0.0, 2.0 * np.pi, size=n_outliers)
    xy[outlier] += distance[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    ranges = CONFIDENCE_MODELS[confidence]
    if ranges is None:
        scores = np.ones(observed.shape)
    else:
        clean_range, outlier_range = ranges
        scores = np.where(
            outlier,
            rng.uniform(*outlier_range, size=observed.shape),
            rng.uniform(*clean_range, size=observed.shape),
        )
    scores[np.isnan(xy[..., 0])] = np.nan
    return Damage(
        tracks=replace(tracks, xy=xy, confidence=scores), removed=removed, outlier=outlier
    )


@dataclass(frozen=True)
class Recording:
    """Tracks with their 3-D truth and the cameras that made them."""

    tracks: Tracks
    points3d: FloatArray
    cameras: tuple[SimulatedCamera, ...]


def recording(motion: str, seed: int, noise_px: float = NOISE_PX) -> Recording:
    """The simulator's motion, or :data:`REPLAYED`'s 3-D through simulated cameras."""
    if motion != REPLAYED:
        sim = simulate(motion, n_views=N_VIEWS, noise_px=noise_px, seed=seed)
        return Recording(sim.tracks, sim.points3d, sim.cameras)
    points3d, names, fps = replayed_motion()
    cameras = place_cameras(N_VIEWS, "weak-perspective", points=points3d, seed=seed)
    return filmed(points3d, names, fps, cameras, noise_px, seed)


def replayed_motion() -> tuple[FloatArray, tuple[str, ...], float | None]:
    """:data:`REPLAYED`'s 3-D (n_frames, n_points, 3) metres, Z up; its point names and rate."""
    trc = read_points3d(REPLAYED_TRC)
    return trc.xyz[..., [2, 0, 1]], trc.points, trc.fps  # Y up (OpenSim) -> Z up


def filmed(
    points3d: FloatArray,
    names: tuple[str, ...],
    fps: float | None,
    cameras: tuple[SimulatedCamera, ...],
    noise_px: float,
    seed: int,
) -> Recording:
    """The cameras' images of ``points3d`` with Gaussian noise of ``noise_px``, confidence 1."""
    xy = np.stack([camera.project(points3d) for camera in cameras])
    xy = xy + noise_px * np.random.default_rng(seed).standard_normal(xy.shape)
    tracks = Tracks(
        xy,
        np.ones(xy.shape[:3]),
        views=tuple(c.name for c in cameras),
        points=names,
        fps=fps,
    )
    return Recording(tracks, points3d, cameras)


def motions() -> tuple[str, ...]:
    """The simulator's motions, and the replayed one when its file is here."""
    return MOTIONS + ((REPLAYED,) if REPLAYED_TRC.is_file() else ())


# ---------------------------------------------------------------------- methods


@dataclass(frozen=True)
class Output:
    """What a method returns: 3-D points, and for the robust one the observation status."""

    points3d: FloatArray
    status: NDArray[np.int8] | None = None
    withheld: BoolArray | None = None


def robust_method(tracks: Tracks) -> Output:
    result = reconstruct(tracks, robust=True)
    return Output(result.points3d, result.observation_status, result.withheld)


def complete_columns_method(tracks: Tracks) -> Output:
    """Plain Algorithm S; only the points every view sees are kept."""
    points = reconstruct(tracks, robust=False).points3d
    complete = np.all(tracks.observed, axis=0)
    return Output(np.where(complete[..., None], points, np.nan))


def mean_filled(tracks: Tracks) -> Tracks:
    """Each missing entry set to its (view, point)'s mean over the frames where it is seen.

    A (view, point) never seen takes the mean of its view over every point and frame.
    """
    xy = tracks.xy
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # mean of an empty slice
        track_mean = np.nanmean(xy, axis=1, keepdims=True)  # (F, 1, P, 2)
    view_mean = np.nanmean(xy, axis=(1, 2), keepdims=True)  # (F, 1, 1, 2)
    fill = np.where(np.isnan(track_mean), view_mean, track_mean)
    return replace(tracks, xy=np.where(np.isnan(xy), fill, xy), confidence=None)


def mean_fill_method(tracks: Tracks) -> Output:
    """Plain Algorithm S on the mean-filled, complete tracks; every point returned."""
    return Output(reconstruct(mean_filled(tracks), robust=False).points3d)


METHODS: dict[str, Callable[[Tracks], Output]] = {
    "robust": robust_method,
    "complete columns": complete_columns_method,
    "mean fill": mean_fill_method,
}


# ---------------------------------------------------------------------- scores


@dataclass(frozen=True)
class Score:
    """One reconstruction against the truth (NaN everywhere when it failed).

    ``error_mm`` and ``n_gross`` are over the returned points among the (frame, point)
    pairs seen by 2+ views; ``coverage`` is the fraction of those pairs returned. The
    rejection rates and ``n_withheld`` are NaN for the baselines.
    """

    error_mm: float
    coverage: float
    n_gross: float = np.nan
    error_without_gross_mm: float = np.nan
    outliers_rejected: float = np.nan
    clean_rejected: float = np.nan
    n_withheld: float = np.nan
    failed: bool = False
    #: the refusal's type and message, when it failed
    refusal: str = ""
    #: the largest error among the returned points, mm
    max_error_mm: float = np.nan
    #: every returned point's error, mm (after the same alignment as ``error_mm``)
    errors_mm: FloatArray | None = None
    #: returned points farther from the truth than GROSS_SIGMAS of their own noise: the
    #: noise the true cameras would leave with the views used (robust path only)
    n_beyond_own: float = np.nan


def own_sigma_mm(cameras: tuple[SimulatedCamera, ...], used: BoolArray) -> FloatArray:
    """(n_frames, n_points) largest 3-D noise sigma (mm) of each point, from its used views.

    The points are triangulated from their used views' ``NOISE_PX`` pixel noise through
    the true cameras (``s R[:2]``, pixels per metre): covariance ``NOISE_PX^2 (sum_f
    P_f^T P_f)^-1``, of which the largest axis; inf where fewer than two views are used.
    """
    projection = np.stack([c.scale * c.rotation[:2] for c in cameras])  # (F, 2, 3)
    information = np.einsum("ftp,fki,fkj->tpij", used.astype(float), projection, projection)
    sigma = np.full(used.shape[1:], np.inf)
    enough = used.sum(axis=0) >= 2
    largest = np.linalg.eigvalsh(np.linalg.inv(information[enough]))[:, -1]
    sigma[enough] = 1e3 * NOISE_PX * np.sqrt(largest)
    return sigma


def score(
    output: Output,
    truth: FloatArray,
    damage: Damage,
    cameras: tuple[SimulatedCamera, ...] | None = None,
) -> Score:
    tracks = damage.tracks
    wanted = np.count_nonzero(tracks.observed, axis=0) >= 2
    points = np.where(wanted[..., None], output.points3d, np.nan)
    error = point_error(points, truth, allow_reflection=True)
    gross = error.per_point > GROSS_MM / 1e3
    kept = np.where(gross[..., None], np.nan, points)
    rates = {}
    if output.status is not None and output.withheld is not None:
        clean = tracks.observed & ~damage.outlier
        rejected = output.status == REJECTED
        rates = {
            "outliers_rejected": float(np.mean(rejected[damage.outlier]))
            if damage.outlier.any()
            else np.nan,
            "clean_rejected": float(np.mean(rejected[clean])),
            "n_withheld": float(np.count_nonzero(output.withheld)),
        }
    returned = error.per_point[np.isfinite(error.per_point)]
    if cameras is not None and output.status is not None:
        used = np.isin(output.status, (USED, DOWN_WEIGHTED))
        own = own_sigma_mm(cameras, used)
        rates["n_beyond_own"] = float(np.count_nonzero(1e3 * error.per_point > GROSS_SIGMAS * own))
    return Score(
        max_error_mm=1e3 * float(returned.max()) if returned.size else np.nan,
        errors_mm=1e3 * returned,
        error_mm=1e3 * error.mean,
        coverage=np.count_nonzero(~np.isnan(points[..., 0])) / max(np.count_nonzero(wanted), 1),
        n_gross=float(np.count_nonzero(gross)),
        error_without_gross_mm=1e3 * point_error(kept, truth, allow_reflection=True).mean
        if np.count_nonzero(~np.isnan(kept[..., 0])) >= 3
        else np.nan,
        **rates,
    )


#: (method, error) -> how many runs failed so, for the report.
FAILURES: Counter[tuple[str, str]] = Counter()


def run(
    name: str,
    damage: Damage,
    truth: FloatArray,
    cameras: tuple[SimulatedCamera, ...] | None = None,
) -> Score:
    """Method ``name`` on the damaged tracks; a refusal (InputError, FactorizationError)
    is counted in FAILURES and scored as failed."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the baselines' model-misfit warnings
            output = METHODS[name](damage.tracks)
    except (InputError, FactorizationError) as error:
        FAILURES[name, f"{type(error).__name__}: {str(error).split(' (')[0]}"] += 1
        return Score(
            error_mm=np.nan,
            coverage=np.nan,
            failed=True,
            refusal=f"{type(error).__name__}: {error}",
        )
    return score(output, truth, damage, cameras)


def undamaged(tracks: Tracks) -> Damage:
    no = np.zeros(tracks.xy.shape[:3], dtype=bool)
    return Damage(tracks=tracks, removed=no, outlier=no)


@dataclass(frozen=True)
class Summary:
    """Scores of one method in one condition, over the seeds."""

    scores: tuple[Score, ...]

    def mean(self, name: str) -> float:
        values = [getattr(s, name) for s in self.scores if not s.failed]
        return float(np.mean(values)) if values else np.nan

    def values(self, name: str) -> FloatArray:
        return np.array([getattr(s, name) for s in self.scores if not s.failed])

    @property
    def n_failed(self) -> int:
        return sum(s.failed for s in self.scores)

    def cells(self) -> list[str]:
        """Error and coverage cells, with the failures counted."""
        if self.n_failed == len(self.scores):
            return ["fails", "-"]
        note = f" ({self.n_failed}/{len(self.scores)} failed)" if self.n_failed else ""
        return [f"{self.mean('error_mm'):.1f}{note}", f"{100 * self.mean('coverage'):.1f}%"]


def percent(value: float, digits: int = 1) -> str:
    return "-" if np.isnan(value) else f"{100 * value:.{digits}f}%"


def measure(motion: str, seeds: list[int], **damage: object) -> dict[str, Summary]:
    """Every method on the same damaged tracks of each seed."""
    scores: dict[str, list[Score]] = {name: [] for name in METHODS}
    for seed in seeds:
        sim = recording(motion, seed)
        damaged = damage_tracks(sim.tracks, seed=seed, **damage)  # type: ignore[arg-type]
        for name in METHODS:
            scores[name].append(run(name, damaged, sim.points3d))
    return {name: Summary(tuple(s)) for name, s in scores.items()}


# ---------------------------------------------------------------------- sweeps


def sweep_missing(motion: str, seeds: list[int], fractions: list[float], block: str) -> list[str]:
    lines = [
        "| missing | robust mm | robust coverage | clean rejected | complete columns mm "
        "| coverage | mean fill mm | coverage |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for fraction in fractions:
        summaries = measure(motion, seeds, missing=fraction, block=block)
        robust, columns, filled = (summaries[name] for name in METHODS)
        cells = [
            *robust.cells(),
            percent(robust.mean("clean_rejected"), 2),
            *columns.cells(),
            *filled.cells(),
        ]
        lines.append(f"| {100 * fraction:.0f}% | " + " | ".join(cells) + " |")
    return lines


def sweep_outliers(
    motion: str, seeds: list[int], fractions: list[float], missing: float
) -> list[str]:
    lines = [
        "| outliers | robust mm | robust coverage | outliers rejected | clean rejected "
        "| complete columns mm | coverage | mean fill mm | coverage |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for fraction in fractions:
        summaries = measure(motion, seeds, missing=missing, outliers=fraction, block="mixed")
        robust, columns, filled = (summaries[name] for name in METHODS)
        rejected = f"{100 * robust.mean('outliers_rejected'):.1f}%" if fraction > 0 else "-"
        cells = [
            *robust.cells(),
            rejected,
            percent(robust.mean("clean_rejected"), 2),
            *columns.cells(),
            *filled.cells(),
        ]
        lines.append(f"| {100 * fraction:.0f}% | " + " | ".join(cells) + " |")
    return lines


# ---------------------------------------------------------------------- must show


def must_show_case(motion: str, seed: int, confidence: str = "separating") -> dict[str, Score]:
    """The issue's line for one motion, seed and confidence model, with its references."""
    sim = recording(motion, seed)
    damage = damage_tracks(sim.tracks, 0.3, 0.05, block="mixed", seed=seed, confidence=confidence)
    # the same damaged tracks with the injected outliers removed instead of kept
    outlier = damage.outlier
    oracle = Damage(
        tracks=replace(
            damage.tracks,
            xy=np.where(outlier[..., None], np.nan, damage.tracks.xy),
            confidence=np.where(outlier, np.nan, damage.tracks.confidence),
        ),
        removed=damage.removed | outlier,
        outlier=np.zeros_like(outlier),
    )
    return {
        "undamaged": run("robust", undamaged(sim.tracks), sim.points3d),
        "undamaged plain": run("complete columns", undamaged(sim.tracks), sim.points3d),
        "damaged": run("robust", damage, sim.points3d, sim.cameras),
        "oracle": run("robust", oracle, sim.points3d),
        "complete columns": run("complete columns", damage, sim.points3d),
        "mean fill": run("mean fill", damage, sim.points3d),
    }


def gross_sigma_mm(undamaged: Score) -> float:
    """The robust sigma per axis of the undamaged reconstruction's 3-D error, mm."""
    if undamaged.errors_mm is None:
        raise RuntimeError("the undamaged reconstruction returned no point")
    return float(np.median(undamaged.errors_mm)) / _MAXWELL_MEDIAN


def must_show(seeds: list[int]) -> tuple[list[str], list[str], list[str], list[str]]:
    table = [
        "| motion | confidence | undamaged mm | damaged mm | ratio (range) | coverage (lowest) "
        "| outliers rejected | clean rejected | withheld | largest error mm (sigmas) "
        f"| points > {GROSS_SIGMAS:.0f} sigma | points > {GROSS_SIGMAS:.0f} own sigma "
        f"| points > {GROSS_MM:.0f} mm | outliers removed instead: mm, ratio |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    baselines = [
        "| motion | undamaged, plain S mm | robust mm | coverage | complete columns mm "
        "| coverage | mean fill mm | coverage |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    verdicts, scales = [], []
    for motion in motions():
        cameras = recording(motion, seeds[0]).cameras
        mm_per_px = sorted(1e3 / c.scale for c in cameras)
        depths = sorted(c.depth for c in cameras)
        for confidence in CONFIDENCE_MODELS:
            cases = [must_show_case(motion, seed, confidence) for seed in seeds]
            s = {name: Summary(tuple(c[name] for c in cases)) for name in cases[0]}
            damaged = s["damaged"]
            if damaged.n_failed or s["undamaged"].n_failed:
                raise RuntimeError(f"{motion}: the robust Algorithm S failed on a seed")
            reference = s["undamaged"].values("error_mm")
            ratios = damaged.values("error_mm") / reference
            oracle_ratios = s["oracle"].values("error_mm") / reference
            errors, coverage = damaged.values("error_mm"), damaged.values("coverage")
            sigmas = [gross_sigma_mm(c["undamaged"]) for c in cases]
            beyond = [
                int(np.count_nonzero(c["damaged"].errors_mm > GROSS_SIGMAS * sigma))
                for c, sigma in zip(cases, sigmas, strict=True)
            ]
            worst = [
                c["damaged"].max_error_mm / sigma for c, sigma in zip(cases, sigmas, strict=True)
            ]
            table.append(
                f"| {motion} | {confidence} | {s['undamaged'].mean('error_mm'):.2f} | "
                f"{errors.mean():.2f} | "
                f"{ratios.mean():.2f} ({ratios.min():.2f}-{ratios.max():.2f}) | "
                f"{100 * coverage.mean():.1f}% ({100 * coverage.min():.1f}%) | "
                f"{100 * damaged.mean('outliers_rejected'):.1f}% | "
                f"{100 * damaged.mean('clean_rejected'):.2f}% | "
                f"{damaged.mean('n_withheld'):.1f} | "
                f"{damaged.values('max_error_mm').max():.0f} ({max(worst):.0f}) | "
                f"{sum(beyond)} in {np.count_nonzero(beyond)} of {len(seeds)} runs | "
                f"{damaged.values('n_beyond_own').sum():.0f} | "
                f"{damaged.values('n_gross').sum():.0f} | "
                f"{s['oracle'].mean('error_mm'):.2f}, {oracle_ratios.mean():.2f} |"
            )
            if confidence == "separating":
                baselines.append(
                    f"| {motion} | {s['undamaged plain'].mean('error_mm'):.1f} | "
                    + " | ".join(
                        [*damaged.cells(), *s["complete columns"].cells(), *s["mean fill"].cells()]
                    )
                    + " |"
                )
            target = TARGET_RATIOS[confidence]
            checks = [
                (f"ratio {ratios.mean():.2f} <= {target}", ratios.mean() <= target),
                (
                    f"coverage {100 * coverage.mean():.1f}% >= {100 * TARGET_COVERAGE:.0f}%",
                    coverage.mean() >= TARGET_COVERAGE,
                ),
                (
                    f"{sum(beyond)} returned points > {GROSS_SIGMAS:.0f} sigma (target 0)",
                    sum(beyond) == 0,
                ),
                (
                    f"{damaged.values('n_beyond_own').sum():.0f} returned points > "
                    f"{GROSS_SIGMAS:.0f} of their own sigmas",
                    damaged.values("n_beyond_own").sum() == 0,
                ),
            ]
            if confidence == "separating":
                checks.insert(
                    1,
                    (
                        f"error {errors.mean():.1f} mm < {TARGET_MM:.0f} mm",
                        errors.mean() < TARGET_MM,
                    ),
                )
            met = [text for text, ok in checks if ok]
            missed = [text for text, ok in checks if not ok]
            missed_text = f"**missed: {', '.join(missed)}**" if missed else "missed: none"
            verdicts.append(
                f"- **{motion}, {confidence}**: met: {', '.join(met) or 'none'}; {missed_text} "
                f"(ratio within {target} in {np.count_nonzero(ratios <= target)} of "
                f"{len(ratios)} seeds; coverage at least {100 * TARGET_COVERAGE:.0f}% in "
                f"{np.count_nonzero(coverage >= TARGET_COVERAGE)})."
            )
        scales.append(
            f"{motion}: cameras {depths[0]:.1f}-{depths[-1]:.1f} m away, "
            f"{mm_per_px[0]:.1f}-{mm_per_px[-1]:.1f} mm per px"
        )
    return table, baselines, verdicts, scales


# ---------------------------------------------------------------------- timing


def timings(repeats: int) -> list[str]:
    lines = [
        "| motion | F x T x P | plain S, undamaged | robust S, undamaged | ratio "
        "| plain S, 30% missing | robust S, 30% missing | ratio "
        "| robust S, 30% missing + 5% outliers |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for motion in motions():
        sim = recording(motion, 0)
        gaps = damage_tracks(sim.tracks, 0.3, block="mixed", seed=0).tracks
        damaged = damage_tracks(sim.tracks, 0.3, 0.05, block="mixed", seed=0).tracks
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            plain, robust, gaps_plain, gaps_robust, damaged_robust = interleaved_medians(
                [
                    partial(reconstruct, sim.tracks, robust=False),
                    partial(reconstruct, sim.tracks, robust=True),
                    partial(reconstruct, gaps, robust=False),
                    partial(reconstruct, gaps, robust=True),
                    partial(reconstruct, damaged, robust=True),
                ],
                repeats,
            )
        f, t, p = sim.tracks.xy.shape[:3]
        lines.append(
            f"| {motion} | {f} x {t} x {p} | {1e3 * plain:.2f} ms | {1e3 * robust:.0f} ms | "
            f"{robust / plain:.0f} | {1e3 * gaps_plain:.2f} ms | {1e3 * gaps_robust:.0f} ms | "
            f"{gaps_robust / gaps_plain:.0f} | {1e3 * damaged_robust:.0f} ms |"
        )
    return lines


DEMO_DETECTIONS = REPLAYED_TRC.parents[1] / "pose-associated"


def demo_timing(repeats: int) -> list[str]:
    """The Pose2Sim demo's own detections (4 x 100 x 25, --min-confidence 0.3)."""
    if not DEMO_DETECTIONS.is_dir():
        return ["(the Pose2Sim demo is not here: ../shared is absent)"]
    from mvfactor.io import read_tracks

    tracks = read_tracks(DEMO_DETECTIONS).with_min_confidence(0.3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain, robust = interleaved_medians(
            [
                partial(reconstruct, tracks, robust=False),
                partial(reconstruct, tracks, robust=True),
            ],
            repeats,
        )
    f, t, p = tracks.xy.shape[:3]
    return [
        "| recording | F x T x P | plain S | robust S | ratio |",
        "|---|---|---:|---:|---:|",
        f"| Pose2Sim demo, its OpenPose detections | {f} x {t} x {p} | {1e3 * plain:.1f} ms | "
        f"{1e3 * robust:.0f} ms | {robust / plain:.0f} |",
    ]


def memory(n_frames: int) -> list[str]:
    """Peak memory (tracemalloc) of the robust path over the size of its tracks."""
    import tracemalloc

    from mvfactor.simulation import simulate_lab

    lines = [
        "| tracks | size | robust S peak | peak / tracks |",
        "|---|---:|---:|---:|",
    ]
    for frames in (n_frames // 5, n_frames):
        tracks = simulate_lab(
            n_views=6, n_points=25, n_frames=frames, missing=0.1, outliers=0.02, seed=0
        ).tracks
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tracemalloc.start()
            reconstruct(tracks, robust=True)
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
        size = tracks.xy.nbytes
        lines.append(
            f"| 6 x {frames} x 25, 10% missing, 2% outliers | {size / 2**20:.1f} MiB | "
            f"{peak / 2**20:.1f} MiB | {peak / size:.2f} |"
        )
    return lines


# ---------------------------------------------------------------------- self-occlusion

#: Rings of cameras around the subject, and the motions they film.
RING_VIEWS = (4, 6, 8)
RING_MOTIONS = (REPLAYED, "walk")
#: The issue's targets for a ring of 6 on the recorded motion: coverage, error ratio to
#: the same cameras seeing everything, time ratio.
RING_TARGET = (6, REPLAYED)
RING_TARGET_COVERAGE, RING_TARGET_RATIO, RING_TARGET_TIME = 0.95, 1.5, 2.0


def ring_motions() -> tuple[str, ...]:
    """The self-occlusion section's motions: the replayed one only when its file is here."""
    return tuple(m for m in RING_MOTIONS if m != REPLAYED or REPLAYED_TRC.is_file())


def ring_recording(motion: str, n_views: int, seed: int) -> tuple[Recording, Damage]:
    """A ring of ``n_views`` weak-perspective cameras seeing everything, and the same tracks
    with each keypoint hidden from the cameras on the far side of the body."""
    if motion == REPLAYED:
        points3d, names, fps = replayed_motion()
    else:
        points3d, names, fps = human_motion(motion), POINT_NAMES, SIMULATED_MOTIONS[motion][1]
    cameras = ring_cameras(n_views, points3d, "weak-perspective", seed=seed)
    full = filmed(points3d, names, fps, cameras, NOISE_PX, seed)
    hidden = hidden_by_own_body(points3d, names, np.stack([c.position for c in cameras]))
    tracks = replace(
        full.tracks,
        xy=np.where(hidden[..., None], np.nan, full.tracks.xy),
        confidence=np.where(hidden, np.nan, 1.0),
    )
    return full, Damage(tracks=tracks, removed=hidden, outlier=np.zeros_like(hidden))


def _refused(scores: Summary) -> str:
    """``refused: <message>`` of the first refusal, with how many seeds refused when not all."""
    refusals = [s.refusal for s in scores.scores if s.failed]
    some = "" if len(refusals) == len(scores.scores) else f" ({len(refusals)} of "
    some += f"{len(scores.scores)} seeds)" if some else ""
    return f"refused{some}: {refusals[0]}"


def self_occlusion(seeds: list[int], repeats: int) -> list[str]:
    """The self-occlusion section: a table per (motion, ring) and the issue's verdicts."""
    table = [
        "| motion | cameras | F x T x P | cameras per (frame, point) | complete columns "
        "| pairs seen by >= 2 | all seen mm | occluded mm | ratio (range) | coverage (lowest) "
        "| time all seen | time occluded | time ratio |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    verdicts = []
    for motion in ring_motions():
        for n_views in RING_VIEWS:
            full_scores, occluded_scores, views = [], [], []
            for seed in seeds:
                full, damage = ring_recording(motion, n_views, seed)
                views.append(np.count_nonzero(damage.tracks.observed, axis=0))
                full_scores.append(run("robust", undamaged(full.tracks), full.points3d))
                occluded_scores.append(run("robust", damage, full.points3d))
            everything, occluded = Summary(tuple(full_scores)), Summary(tuple(occluded_scores))
            seen = np.stack(views)  # (seeds, frames, points): cameras seeing each pair
            f, t, p = full.tracks.xy.shape[:3]
            cells = [
                motion,
                str(n_views),
                f"{f} x {t} x {p}",
                f"{seen.mean():.2f}",
                f"{np.count_nonzero(seen == n_views) / len(seeds):.1f}",
                f"{100 * np.mean(seen >= 2):.1f}%",
                f"{everything.mean('error_mm'):.2f}",
            ]
            # timed on the first seed, occluded and all seen in turn, when it is not refused
            full, damage = ring_recording(motion, n_views, seeds[0])
            if occluded_scores[0].failed:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    (time_full,) = interleaved_medians(
                        [partial(reconstruct, full.tracks, robust=True)], repeats
                    )
                time_occluded = np.nan
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    time_occluded, time_full = interleaved_medians(
                        [
                            partial(reconstruct, damage.tracks, robust=True),
                            partial(reconstruct, full.tracks, robust=True),
                        ],
                        repeats,
                    )
            time_ratio = time_occluded / time_full
            ratios = coverage = np.array([])
            if occluded.n_failed == len(seeds):
                cells += [_refused(occluded), "-", "-"]
            else:
                paired = [
                    (o.error_mm / a.error_mm, o.coverage)
                    for o, a in zip(occluded.scores, everything.scores, strict=True)
                    if not (o.failed or a.failed)
                ]
                ratios, coverage = (np.array(v) for v in zip(*paired, strict=True))
                note = f" ({_refused(occluded)})" if occluded.n_failed else ""
                cells += [
                    f"{occluded.mean('error_mm'):.2f}{note}",
                    f"{ratios.mean():.2f} ({ratios.min():.2f}-{ratios.max():.2f})",
                    f"{100 * coverage.mean():.1f}% ({100 * coverage.min():.1f}%)",
                ]
            cells += [
                f"{1e3 * time_full:.0f} ms",
                "-" if np.isnan(time_occluded) else f"{1e3 * time_occluded:.0f} ms",
                "-" if np.isnan(time_ratio) else f"{time_ratio:.2f}",
            ]
            table.append("| " + " | ".join(cells) + " |")
            label = f"{motion}, ring of {n_views}"
            if (n_views, motion) == RING_TARGET:
                label = f"**{label} (the issue's target)**"
            if occluded.n_failed == len(seeds):
                verdicts.append(f"- {label}: not measured, {_refused(occluded)}")
                continue
            checks = [
                (
                    f"coverage {100 * coverage.mean():.1f}% >= {100 * RING_TARGET_COVERAGE:.0f}%",
                    coverage.mean() >= RING_TARGET_COVERAGE,
                ),
                (
                    f"ratio {ratios.mean():.2f} <= {RING_TARGET_RATIO}",
                    ratios.mean() <= RING_TARGET_RATIO,
                ),
                (
                    f"time ratio {time_ratio:.2f} <= {RING_TARGET_TIME:g}",
                    bool(time_ratio <= RING_TARGET_TIME),
                ),
            ]
            met = [text for text, ok in checks if ok]
            missed = [text for text, ok in checks if not ok]
            missed_text = f"**missed: {', '.join(missed)}**" if missed else "missed: none"
            refusals = f" ({_refused(occluded)})" if occluded.n_failed else ""
            verdicts.append(f"- {label}: met: {', '.join(met) or 'none'}; {missed_text}{refusals}")
    threads = os.environ.get("OPENBLAS_NUM_THREADS")
    seed_text = f"seeds {seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else f"seed {seeds[0]}"
    return [
        "## Self-occlusion: cameras in a ring (`benchmarks/bench_missing.py --part "
        "self-occlusion`)",
        "",
        f"Machine: {machine_description()}."
        + (
            ""
            if threads == "1"
            else " **Not run with OPENBLAS_NUM_THREADS=1**: the times "
            "share the BLAS threads with whatever else runs."
        ),
        "",
        f"Rings of {', '.join(map(str, RING_VIEWS))} weak-perspective cameras "
        "(`mvfactor.simulate_lab.ring_cameras`: evenly around the subject, azimuths "
        "jittered by up to 5 deg, 10 deg above its centre and aimed at it, 1920 x 1080 "
        f"images the subject fills), {NOISE_PX:g} px noise, {seed_text} (cameras and "
        f"noise). Motions: *{REPLAYED}*, Pose2Sim's own 3-D of its demo (balancing, 21 "
        "OpenPose keypoints, 100 frames at 60 Hz), and the simulator's *walk* (15 joints, "
        "T = 40). Each keypoint is hidden from the cameras on the far side of the body "
        "(`mvfactor.simulate_lab.hidden_by_own_body`: the outward normal is the body's "
        "lateral axis, from its hips and shoulders, for the points of a side, its forward "
        f"axis for the midline ones; a camera sees the point within 90 + {SIDE_MARGIN_DEG:g} "
        "deg of that "
        "normal), so that almost no (frame, point) is seen by every camera. Every "
        "reconstruction is `reconstruct(tracks, robust=True)`, of the occluded tracks and of "
        "the same noisy tracks with every camera seeing everything. Error: mean 3-D distance "
        "to the truth after the best similarity alignment (mirror allowed), over the "
        "returned points among the (frame, point) pairs at least two cameras see; coverage: "
        "the fraction of those pairs returned; ratio: occluded over all-seen error per seed, "
        "then the mean (and range). *Cameras per (frame, point)* and *complete columns* "
        "(pairs every camera sees) are means over the seeds. Times: seed 0, medians of "
        f"{repeats} interleaved repeats, the occluded and the all-seen tracks of the same "
        "size in turn.",
        "",
        *table,
        "",
        f"Targets (issue 16: a ring of {RING_TARGET[0]} on the recorded motion, coverage >= "
        f"{100 * RING_TARGET_COVERAGE:.0f}%, error within {RING_TARGET_RATIO}x of the same "
        f"cameras seeing everything, time within {RING_TARGET_TIME:g}x; the other rings "
        "against the same numbers):",
        "",
        *verdicts,
    ]


# ---------------------------------------------------------------------- report


def everything_but_the_ring(
    seeds: list[int],
    must_seeds: list[int],
    repeats: int,
    memory_frames: int,
    missing_fractions: list[float],
    outlier_fractions: list[float],
) -> str:
    """The report's main section: the issue's line, the sweeps, time and memory."""
    table, baselines, verdicts, scales = must_show(must_seeds)
    sections = [
        "## Missing and unreliable detections (`benchmarks/bench_missing.py`)",
        "",
        f"Machine: {machine_description()}.",
        "",
        f"Simulated sit-stand (T = 65) and walk (T = 40), {N_VIEWS} weak-perspective cameras "
        f"at different distances, 15 points, {NOISE_PX:g} px noise. Damage "
        "(`damage_tracks`): detections removed at random and/or in occlusion blocks of "
        f"{BLOCK_FRAMES} consecutive frames of one point in one view; gross errors of "
        f"{OUTLIER_PX[0]:.0f}-{OUTLIER_PX[1]:.0f} px in a random direction on a fraction of "
        "the remaining detections. Confidence, three models: *separating* "
        f"U{INLIER_CONFIDENCE} for clean detections and U{OUTLIER_CONFIDENCE} for outliers "
        "(the sweeps below use it); *overlapping* U(0.6, 1.0) and U(0.3, 0.7), a detector "
        "whose swaps come with high confidence; *uninformative*, every confidence 1. "
        f"*{REPLAYED}*: Pose2Sim's own 3-D of its demo (21 keypoints, 100 frames at "
        "60 Hz, Butterworth-filtered), a recorded motion not in the simulator's library, "
        f"played back through {N_VIEWS} simulated weak-perspective cameras "
        "(`place_cameras`) with the same noise. Error: mean 3-D distance to the truth after the "
        "best similarity alignment (mirror allowed), over the returned points among the "
        "(frame, point) pairs that at least two views see; coverage: the fraction of those "
        "pairs that get a 3-D point. Every method is run on the same damaged tracks. "
        "*complete columns*: the plain Algorithm S (`robust=False`) keeping only the points "
        "every view sees, so its error is over an easier subset; *mean fill*: gaps filled "
        "by the (view, point) mean, then the plain Algorithm S, every point returned.",
        "",
        f"### The issue's line: 30% missing (half at random, half in {BLOCK_FRAMES}-frame "
        f"blocks) and 5% outliers ({len(must_seeds)} seeds, means)",
        "",
        *table,
        "",
        f"*Largest error*: the largest error among the returned points over the seeds, and "
        "in robust sigmas of the undamaged reconstruction's 3-D error (its median error over "
        f"{_MAXWELL_MEDIAN}, the median of a 3-D Gaussian's length); *points > "
        f"{GROSS_SIGMAS:.0f} sigma*: returned points beyond {GROSS_SIGMAS:.0f} such sigmas, "
        "in all and in how many runs (the issue's target is none); *own sigma*: beyond "
        f"{GROSS_SIGMAS:.0f} times the point's own noise, what {NOISE_PX:g} px of noise "
        "leaves through the true cameras with the views the point was triangulated from "
        "(a point two views see is less certain than the typical one, so a clean two-view "
        "point can pass the first count with no error of the method: measured, the same "
        "observations triangulated with the true cameras land as far off). "
        "Ratio: damaged over undamaged error of the robust Algorithm S, per seed, then the "
        "mean (and range) over seeds. *Clean rejected* includes the clean view of each "
        "withheld two-view point (both views of a withheld point are marked rejected). "
        f"*Points > {GROSS_MM:.0f} mm off*: returned points with a gross error (an outlier "
        "accepted, sometimes with a good view rejected), per run; *ratio without them*: the "
        "ratio over the other returned points, aligned again without them. The last column "
        "is the robust reconstruction of the same damaged tracks with the injected outliers "
        "removed instead: what the missing detections alone cost.",
        "",
        f"Targets (ratio <= 1.5, 1.7 for uninformative confidence; error < {TARGET_MM:.0f} mm "
        f"with separating confidence; coverage >= {100 * TARGET_COVERAGE:.0f}%; no returned "
        f"point beyond {GROSS_SIGMAS:.0f} sigma; means over the seeds):",
        "",
        *verdicts,
        "",
        "The baselines on the same damaged tracks (complete columns: error over the points "
        "every view sees, an easier subset than the others'):",
        "",
        *baselines,
        "",
        f"Scale of the pixel at the body ({'; '.join(scales)}). The simulator films the walk "
        "from far enough for the whole walkway to fit in 640 x 480, so there 1 px of noise is "
        "about a centimetre and even the undamaged walk is above the 10 mm target before any "
        "damage: for the walk the 10 mm target is out of reach at this resolution, and the "
        "ratio is the measure that says something.",
    ]
    for motion in MOTIONS:
        for block, label in BLOCK_LABELS:
            sections += [
                "",
                f"### {motion}: missing {label}, no outliers ({len(seeds)} seeds, means)",
                "",
                *sweep_missing(motion, seeds, missing_fractions, block),
            ]
    for motion in MOTIONS:
        for missing in (0.0, 0.3):
            gaps = "no gaps" if missing == 0 else f"{100 * missing:.0f}% missing (mixed)"
            sections += [
                "",
                f"### {motion}: outliers, {gaps} ({len(seeds)} seeds, means)",
                "",
                *sweep_outliers(motion, seeds, outlier_fractions, missing),
            ]
    sections += [
        "",
        "*Outliers rejected*, *clean rejected*: of the injected outliers, and of the clean "
        "detections, the fraction the robust Algorithm S marks rejected. Without gaps the two "
        "baselines are the same plain Algorithm S on the same complete tracks. Under pure "
        "Gaussian noise the 5-sigma rejection threshold would reject about 4e-6 of the clean "
        "detections; the *clean rejected* column at 0% outliers is the measured rate.",
        "",
        "Refusals (*fails*: every seed refused; *k/n failed*: the mean is over the others), "
        "over the whole run:",
        "",
        *(
            [
                f"- {name}: {count} runs, {message}"
                for (name, message), count in sorted(FAILURES.items())
            ]
            or ["- none"]
        ),
        "",
        "### Time per reconstruction (seed 0; missing: half at random, half in blocks)",
        "",
        *timings(repeats),
        "",
        *demo_timing(repeats),
        "",
        f"Medians of {repeats} interleaved repeats.",
        "",
        "### Memory of the robust path (tracemalloc, the tracks themselves not counted)",
        "",
        *memory(memory_frames),
        "",
        "The cameras are fitted on at most 20,000 columns (frames x points) and every "
        "frame is then triangulated 20,000 columns at a time: what the robust path holds "
        "beyond its output is bounded, and the ratio falls as the recording grows.",
    ]
    return "\n".join(sections)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, help="Put the results into this markdown file.")
    parser.add_argument("--quick", action="store_true", help="Few seeds and fractions.")
    parser.add_argument(
        "--part",
        choices=("all", "self-occlusion"),
        default="all",
        help="Run everything (default), or only the self-occlusion section (cameras in a "
        "ring, its own section of --write's file).",
    )
    parser.add_argument(
        "--seeds",
        type=int,
        metavar="N",
        help="Seeds 0..N-1 of the self-occlusion section (default 5, 1 with --quick).",
    )
    args = parser.parse_args()
    if args.seeds is not None and args.seeds < 1:
        parser.error(f"--seeds: expected a positive number of seeds, got {args.seeds}")
    if args.quick:
        seeds, must_seeds, repeats, memory_frames = [0], [0], 3, 2000
        missing_fractions, outlier_fractions = [0.0, 0.3, 0.6], [0.0, 0.05, 0.2]
    else:
        seeds, must_seeds, repeats, memory_frames = list(range(5)), list(range(10)), 15, 20000
        missing_fractions = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
        outlier_fractions = [0.0, 0.05, 0.1, 0.15, 0.2]
    ring_seeds = list(range(args.seeds if args.seeds is not None else len(seeds)))
    start = time.perf_counter()
    if args.part == "all":
        text = everything_but_the_ring(
            seeds, must_seeds, repeats, memory_frames, missing_fractions, outlier_fractions
        )
        print(text)
        if args.write:
            replace_section(args.write, "bench_missing", text)
    ring = "\n".join(self_occlusion(ring_seeds, repeats))
    print(("\n" if args.part == "all" else "") + ring)
    print(f"\n(ran in {time.perf_counter() - start:.0f} s)", file=sys.stderr)
    if args.write:
        replace_section(args.write, "bench_missing_self_occlusion", ring)


if __name__ == "__main__":
    main()
