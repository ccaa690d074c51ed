"""Metric affine cameras to start from, with or without points every camera sees.

The paper's factorization (Eq. 4-5) needs complete columns: (frame, point) pairs that
every camera sees. When there are enough of them, :func:`complete_start` factors those
(after trimming the columns that lie far off their own rank-3 subspace). Rigs around a
body often have none: cameras see the side facing them. Then :func:`overlap_start`
assembles the cameras from the parts of W that are complete:

1. **Seed**: the block (:mod:`mvfactor.affine.overlap.visibility`) of the most cameras that see
   at least ``MIN_BLOCK_COLUMNS`` columns together is factored on its own: a complete
   sub-matrix of W, rank 3, metric cameras up to a similarity and a mirror.
2. **Grow**, repeatedly:

   - *resection*: a camera that sees at least ``MIN_RESECTION_POINTS`` points the placed
     cameras triangulate is fitted to them (an affine camera by least squares with the
     worst residuals trimmed, then the nearest scaled rotation). This ties cameras in a
     ring, each seeing points its neighbours see.
   - *merge*: otherwise a block sharing cameras with the placed ones is factored and
     brought into their frame by the similarity its shared cameras fix. Two shared
     cameras fix it; one fixes all but the mirror through that camera's image plane and
     the depth along its axis (the block's cameras are then chosen among the two mirror
     images by the columns, if any, that other cameras of both sides see; otherwise
     this is stated as an ambiguity of the result, see :class:`Bridge`).

The result is only a start: :mod:`mvfactor.affine.robust` refines every camera and point by a
bundle adjustment over every observation.

Why blocks and not a completion of W on the rank-3 model: the start must hold for the
block patterns of real rigs, where the unseen entries are not scattered but whole
sub-matrices (the fly's left cameras never see the right legs). Rank-3 completion by
alternation or damped Newton from a generic start has to find those sub-matrices' relative
placement from nothing and, where one camera is the only tie, has a continuum of
equally good completions; the blocks solve each complete part exactly (the paper's own
factorization) and tie them in closed form, and say where the tie is not unique.
Measured on the simulated rings and the DeepFly3D sample (see BENCHMARKS.md, self-occlusion).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.affine.factorization import (
    MIN_COMPLETE_COLUMNS,
    AffineFit,
    algorithm_s,
    triangulate_affine,
)
from mvfactor.affine.measurement import complete_columns, image_centroids
from mvfactor.affine.overlap.visibility import MIN_BLOCK_CAMERAS, Block, candidate_blocks
from mvfactor.cameras import nearest_rotation
from mvfactor.errors import FactorizationError, InputError

__all__ = [
    "MIN_BLOCK_COLUMNS",
    "MIN_RESECTION_POINTS",
    "MIN_START_COLUMNS",
    "Bridge",
    "Start",
    "complete_start",
    "metric_cameras",
    "metric_motion",
    "metric_projection",
    "outlying_columns",
    "overlap_start",
    "placement_notes",
    "robust_sigma",
    "start_cameras",
    "triangulate_metric",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: With at least this many columns seen by every camera, the start is the paper's
#: factorization of those (:func:`complete_start`); with fewer, :func:`overlap_start`.
MIN_START_COLUMNS = 20
#: A block is factored on its own when its cameras see this many columns together.
MIN_BLOCK_COLUMNS = 20
#: A camera is resected from at least this many triangulated points it sees.
MIN_RESECTION_POINTS = 8
#: Resection by least quantile of squares: this many minimal samples, and the quantile
#: of the residuals minimised (up to 70 % of a camera's points may be gross errors).
RESECTION_SAMPLES = 300
#: ... each scored on at most this many of the points.
RESECTION_SCORED = 400
RESECTION_QUANTILE = 0.3
#: A block is sound when its worst camera's median reprojection is within this factor of
#: the best block's; at most this many blocks are assessed.
SOUND_RATIO = 2.0
MAX_ASSESSED_BLOCKS = 64
#: The median of the length of a 2-D error of unit standard deviation per axis: a
#: median pixel distance over it is a robust per-axis sigma.
RAYLEIGH_MEDIAN = float(np.sqrt(2.0 * np.log(2.0)))
#: Columns that cameras of both sides of a one-camera bridge see (besides the bridge)
#: needed to choose the mirror between them.
MIN_LINK_COLUMNS = 4
#: The mirror across a bridge is taken as determined when the other image explains the
#: linking columns this many times worse (in squared residual).
MIRROR_RATIO = 2.0
#: Start: complete columns whose rank-3 residual exceeds this many times the median are
#: trimmed (inliers, chi-distributed with 2F - 3 >= 3 degrees of freedom, stay within 3x).
COLUMN_TRIM = 3.0
#: No detector is better than this (pixels): residual scales are never taken below it.
MIN_SIGMA_PX = 1e-3


@dataclass(frozen=True)
class Bridge:
    """Cameras placed through one shared camera only.

    Attributes
    ----------
    camera : int
        The shared camera (index).
    cameras : tuple of int
        The cameras placed through it.
    determined : bool
        False: no other camera sees what these see, so nothing fixes their mirror image
        through ``camera``'s image plane, nor their depth along its axis, relative to
        the cameras placed before; the start keeps the block's own mirror and puts both
        sides' points at the same mean depth along that axis (right for a body symmetric
        about a plane containing it, as a camera that sees both sides usually is).
    symmetric_pairs : int
        When not ``determined`` and the points include left/right pairs named alike
        (:func:`mvfactor.skeletons.mirror_pairs`) on the two sides: how many (frame, pair)
        observations chose the mirror and the depth instead, by making the two sides
        mirror images of each other (a prior of a bilaterally symmetric body, not a
        measurement).
    """

    camera: int
    cameras: tuple[int, ...]
    determined: bool
    symmetric_pairs: int = 0


@dataclass(frozen=True)
class Start:
    """Metric affine cameras to start the robust refinement from.

    Attributes
    ----------
    rotations, scales, offsets : (F, 3, 3), (F,), (F, 2) arrays
        Camera f projects X to ``scales[f] * rotations[f, :2] @ X + offsets[f]``.
    fit : AffineFit
        The seed's factorization (singular values, rank-3 residual, forced upgrade),
        with the motion, offsets and points (every column two cameras see, triangulated)
        of all the cameras; ``n_complete_columns`` counts the columns every camera sees.
    outlying : (n_frames, n_points) bool array
        Columns set aside by the trimming of a factorization.
    blocks : tuple of tuple of int
        The camera sets factored, the seed first (one: every camera, the complete start).
    resected : tuple of int
        Cameras placed by resection, in order.
    bridges : tuple of Bridge
        Blocks placed through a single shared camera.
    """

    rotations: FloatArray
    scales: FloatArray
    offsets: FloatArray
    fit: AffineFit
    outlying: BoolArray
    blocks: tuple[tuple[int, ...], ...]
    resected: tuple[int, ...] = ()
    bridges: tuple[Bridge, ...] = ()


def placement_notes(bridges: tuple[Bridge, ...], views: tuple[str, ...]) -> tuple[str, ...]:
    """One ambiguity note per bridge the data do not determine, naming the cameras."""
    notes = []
    for bridge in bridges:
        if bridge.determined:
            continue
        group = ", ".join(repr(views[g]) for g in bridge.cameras)
        tie = repr(views[bridge.camera])
        head = (
            f"placement: cameras {group} are tied to the others by camera {tie} alone (no "
            "point is seen by both groups but through it), so the data do not determine "
            f"their mirror image through {tie}'s image plane nor their depth along its axis "
            "relative to the others; the points only they triangulate share it"
        )
        if bridge.symmetric_pairs:
            notes.append(
                f"{head}. Both were chosen to make the body's two sides mirror images of each "
                f"other ({bridge.symmetric_pairs} observations of left/right points named "
                "alike): a prior of a bilaterally symmetric body, not a measurement"
            )
        else:
            notes.append(
                f"{head}. By convention the two groups' points are at the same mean depth "
                f"along {tie}'s axis and the mirror is arbitrary: one side of the result may "
                "be the mirror image of the truth (name left/right points alike, e.g. LHip/"
                "RHip, to let the body's symmetry choose)"
            )
    return tuple(notes)


def robust_sigma(distances: FloatArray) -> float:
    """Robust standard deviation (pixels per axis) of residual distances, NaN ignored.

    For 2-D Gaussian noise of standard deviation sigma per axis the distance follows a
    Rayleigh law whose median is sigma sqrt(2 ln 2); never below ``MIN_SIGMA_PX``.
    """
    values = distances[np.isfinite(distances)]
    if values.size == 0:
        return MIN_SIGMA_PX
    return max(float(np.median(values)) / RAYLEIGH_MEDIAN, MIN_SIGMA_PX)


def _off_subspace(w: FloatArray) -> FloatArray:
    """Return the part of each column of ``w``, mean-centred, off its best rank-3 subspace."""
    residual = w - w.mean(axis=1, keepdims=True)
    u, _, _ = np.linalg.svd(residual, full_matrices=False)
    return residual - u[:, :3] @ (u[:, :3].T @ residual)


def metric_projection(rotations: FloatArray, scales: FloatArray) -> FloatArray:
    """(F, 2, 3) affine projections s_f R_f[:2] of metric cameras."""
    return rotations[:, :2] * scales[:, None, None]


def metric_motion(rotations: FloatArray, scales: FloatArray) -> FloatArray:
    """(2F, 3) motion matrix M of metric cameras: the x rows, then the y rows."""
    projection = metric_projection(rotations, scales)
    return np.concatenate([projection[:, 0], projection[:, 1]])


def triangulate_metric(
    rotations: FloatArray,
    scales: FloatArray,
    offsets: FloatArray,
    xy: FloatArray,
    observed: BoolArray,
    weights: FloatArray | None = None,
) -> FloatArray:
    """Weighted triangulation of (F, n, 2) observations: (n, 3), NaN where < 2 views."""
    motion = metric_motion(rotations, scales)
    centred = xy - offsets[:, None, :]
    rows = np.concatenate([centred[..., 0], centred[..., 1]])  # (2F, n)
    return triangulate_affine(motion, rows, observed, weights)


def metric_cameras(fit: AffineFit, camera: str) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Rotations (F, 3, 3), scales (F,) and offsets (F, 2) of an AffineFit's cameras."""
    n_views = fit.offset.shape[0]
    i, j = fit.motion[:n_views], fit.motion[n_views:]
    scales = 0.5 * (np.linalg.norm(i, axis=1) + np.linalg.norm(j, axis=1))
    if camera == "orthographic":
        scales = np.ones(n_views)
    iu = i / np.linalg.norm(i, axis=1, keepdims=True)
    ju = j / np.linalg.norm(j, axis=1, keepdims=True)
    rotations = nearest_rotation(np.stack([iu, ju, np.cross(iu, ju)], axis=1))
    return rotations, scales, fit.offset.copy()


def outlying_columns(xy: FloatArray, rounds: int = 5) -> BoolArray:
    """(n_frames, n_points) mask of complete columns far off the rank-3 subspace of W.

    The residual of a column after projection onto the best rank-3 subspace follows a
    chi law with 2F - 3 degrees of freedom for inliers, tightly spread: columns beyond
    ``COLUMN_TRIM`` times the median are trimmed and the subspace found again (robust
    PCA by trimming), so that gross errors bend neither the subspace nor the upgrade.
    """
    complete = complete_columns(xy)
    w = (xy[:, complete] - image_centroids(xy)[:, None, :]).transpose(0, 2, 1)
    w = w.reshape(2 * xy.shape[0], -1) if w.size else np.zeros((2 * xy.shape[0], 0))
    keep = np.ones(w.shape[1], dtype=bool)
    for _ in range(rounds):
        if keep.sum() < 4:
            break
        centre = w[:, keep].mean(axis=1, keepdims=True)
        u, _, _ = np.linalg.svd(w[:, keep] - centre, full_matrices=False)
        residual = w - centre
        residual -= u[:, :3] @ (u[:, :3].T @ residual)
        norms = np.linalg.norm(residual, axis=0)
        limit = COLUMN_TRIM * max(float(np.median(norms[keep])), MIN_SIGMA_PX)
        updated = norms <= limit
        if np.array_equal(updated, keep):
            break
        keep = updated
    outlying = np.zeros(complete.shape, dtype=bool)
    outlying[complete] = ~keep
    return outlying


def _factor(xy: FloatArray, camera: str) -> tuple[AffineFit, BoolArray]:
    """Algorithm S of the complete columns of ``xy`` after trimming; the trimmed mask."""
    outlying = outlying_columns(xy)
    trimmed = np.where(outlying[None, :, :, None], np.nan, xy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a start: the refinement judges the model
        fit = algorithm_s(trimmed, camera)
    return fit, outlying


def complete_start(xy: FloatArray, camera: str) -> Start:
    """Start from the paper's factorization of the columns every camera sees.

    ``xy`` (F, n_frames, n_points, 2), NaN where not seen; ``camera`` "orthographic" or
    "weak-perspective". Raises InputError with fewer than 4 complete columns.
    """
    fit, outlying = _factor(xy, camera)
    rotations, scales, offsets = metric_cameras(fit, camera)
    return Start(
        rotations=rotations,
        scales=scales,
        offsets=offsets,
        fit=fit,
        outlying=outlying,
        blocks=(tuple(range(xy.shape[0])),),
    )


def start_cameras(xy: FloatArray, camera: str, pairs: tuple[tuple[int, int], ...] = ()) -> Start:
    """Start by :func:`complete_start` with enough complete columns, else :func:`overlap_start`."""
    n_complete = int(np.count_nonzero(complete_columns(xy)))
    if n_complete >= MIN_START_COLUMNS or xy.shape[0] < MIN_BLOCK_CAMERAS:
        return complete_start(xy, camera)
    try:
        return overlap_start(xy, camera, pairs)
    except InputError:
        if n_complete >= MIN_COMPLETE_COLUMNS:  # few, but the paper's start can use them
            return complete_start(xy, camera)
        raise


def _resect(
    points: FloatArray, xy: FloatArray, camera: str
) -> tuple[FloatArray, float, FloatArray] | None:
    """Resect a metric affine camera seeing (n, 3) points at (n, 2) pixels; None if ill-posed.

    A camera's detections can be wrong for many of its points at once (a detector that
    swaps the legs of two sides in a view that sees both), so the affine camera is first
    found by least quantile of squares: among ``RESECTION_SAMPLES`` seeded minimal
    samples of 4 points, the one whose ``RESECTION_QUANTILE`` quantile of residuals is
    least (it tolerates 1 - that quantile of gross errors). It is then refitted by least
    squares on the points within ``COLUMN_TRIM`` robust sigmas, and made the nearest
    scaled rotation.
    """
    n = points.shape[0]
    if n < MIN_RESECTION_POINTS:
        return None
    spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if spread[2] < 1e-3 * spread[0]:  # the points lie in a plane or a line
        return None
    design = np.column_stack([points, np.ones(n)])
    rng = np.random.default_rng(0)
    samples = np.stack([rng.choice(n, size=4, replace=False) for _ in range(RESECTION_SAMPLES)])
    scored = rng.choice(n, size=min(n, RESECTION_SCORED), replace=False)
    systems = design[samples]  # (S, 4, 4)
    solvable = np.abs(np.linalg.det(systems)) > 1e-12 * np.abs(systems).max() ** 4
    if not solvable.any():
        return None
    solutions = np.linalg.solve(systems[solvable], xy[samples[solvable]])  # (S, 4, 2)
    residual = np.linalg.norm(design[scored] @ solutions - xy[scored], axis=-1)  # (S, m)
    scores = np.quantile(residual, RESECTION_QUANTILE, axis=1)
    best, best_score = solutions[int(np.argmin(scores))], float(scores.min())
    residual = np.linalg.norm(design @ best - xy, axis=1)
    keep = residual <= COLUMN_TRIM * max(best_score, MIN_SIGMA_PX)
    for _ in range(3):
        if keep.sum() < MIN_RESECTION_POINTS:
            return None
        solution, *_ = np.linalg.lstsq(design[keep], xy[keep], rcond=None)
        residual = np.linalg.norm(design @ solution - xy, axis=1)
        updated = residual <= COLUMN_TRIM * robust_sigma(residual[keep])
        if np.array_equal(updated, keep):
            break
        keep = updated
    u, s, vt = np.linalg.svd(solution[:3].T, full_matrices=False)  # (2, 3) = u s vt
    rows = u @ vt
    scale = 1.0 if camera == "orthographic" else float(s.mean())
    rotation = nearest_rotation(np.stack([rows[0], rows[1], np.cross(rows[0], rows[1])]))
    offset = np.mean(xy[keep] - scale * points[keep] @ rotation[:2].T, axis=0)
    return rotation, scale, offset


def _similarity_from_cameras(
    world: tuple[FloatArray, ...],
    block: tuple[FloatArray, ...],
    camera: str,
) -> tuple[float, FloatArray, FloatArray]:
    """(s, Q, b) with X_world = s Q X_block + b, from two or more cameras in both frames.

    Camera f reads ``P_f X + t_f`` in the world and ``P'_f X + t'_f`` in the block, so
    ``s P_f Q = P'_f`` and ``P_f b = t'_f - t_f``; solved by least squares, then Q made
    the nearest orthogonal matrix (reflections allowed: each block's mirror is its own).
    """
    p_world = metric_projection(world[0], world[1]).reshape(-1, 3)
    p_block = metric_projection(block[0], block[1]).reshape(-1, 3)
    linear, *_ = np.linalg.lstsq(p_world, p_block, rcond=None)
    u, singular, vt = np.linalg.svd(linear)
    q = u @ vt
    s = 1.0 if camera == "orthographic" else float(singular.mean())
    shift = (block[2] - world[2]).reshape(-1)
    b, *_ = np.linalg.lstsq(p_world, shift, rcond=None)
    return s, q, np.asarray(b, dtype=np.float64)


def _place_block(
    s: float, q: FloatArray, b: FloatArray, block: tuple[FloatArray, ...]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Return the block's cameras in the world, for X_world = s Q X_block + b."""
    rotations, scales, offsets = block
    rows = rotations[:, :2] @ q.T  # (k, 2, 3)
    third = np.cross(rows[:, 0], rows[:, 1])
    placed = nearest_rotation(np.concatenate([rows, third[:, None]], axis=1))
    new_scales = scales / s
    new_offsets = offsets - np.einsum("kij,j->ki", metric_projection(placed, new_scales), b)
    return placed, new_scales, new_offsets


class _Growth:
    """The cameras placed so far, in one world frame, and the observations they use."""

    def __init__(
        self, xy: FloatArray, camera: str, pairs: tuple[tuple[int, int], ...] = ()
    ) -> None:
        self.xy = xy
        self.camera = camera
        self.pairs = pairs
        n_views, n_frames, n_points, _ = xy.shape
        self.flat = xy.reshape(n_views, -1, 2)
        self.seen = ~np.isnan(self.flat[..., 0])
        self.rotations = np.tile(np.eye(3), (n_views, 1, 1))
        self.scales = np.ones(n_views)
        self.offsets = np.zeros((n_views, 2))
        self.placed = np.zeros(n_views, dtype=bool)
        self.outlying = np.zeros(n_frames * n_points, dtype=bool)
        self._factored: dict[tuple[int, ...], Any] = {}
        self._misfits: dict[tuple[int, ...], float] = {}

    def factor(
        self, cameras: tuple[int, ...]
    ) -> tuple[AffineFit, tuple[FloatArray, FloatArray, FloatArray]] | None:
        """Return a block's factorization and metric cameras (its frame); None if it fails.

        The columns its trimming set aside are set aside from now on.
        """
        if cameras not in self._factored:
            try:
                fit, outlying = _factor(self.xy[list(cameras)], self.camera)
            except (InputError, FactorizationError):
                self._factored[cameras] = None
            else:
                self._factored[cameras] = (fit, metric_cameras(fit, self.camera), outlying)
        factored = self._factored[cameras]
        if factored is None:
            return None
        fit, values, outlying = factored
        self.outlying |= outlying.ravel()
        return fit, values

    def misfit(self, cameras: tuple[int, ...]) -> float:
        """Return a block's worst camera: the largest per-camera median rank-3 residual (px).

        A camera whose detections disagree with the others' takes the most of the
        residual of a block it is in: this is how such a block is told from a sound one.
        One SVD of the block's complete columns (the upgrade is not needed to tell).
        """
        if cameras not in self._misfits:
            index = list(cameras)
            together = self.seen[index].all(axis=0)
            block = self.flat[index][:, together]  # (k, n, 2)
            misfit = np.inf
            if block.shape[1] >= MIN_BLOCK_COLUMNS:
                residual = _off_subspace(np.concatenate([block[..., 0], block[..., 1]]))
                k = len(index)
                distance = np.sqrt(residual[:k] ** 2 + residual[k:] ** 2)  # (k, n)
                misfit = float(np.median(distance, axis=1).max())
            self._misfits[cameras] = misfit
        return self._misfits[cameras]

    def resect_one(self) -> int | None:
        """Place the camera that sees the most triangulated points by resection, if any."""
        points = self.triangulate()
        finite = np.isfinite(points[:, 0]) & ~self.outlying
        waiting = np.flatnonzero(~self.placed)
        counts = (self.seen[waiting] & finite[None]).sum(axis=1)
        for g in waiting[np.argsort(-counts, kind="stable")]:
            mine = self.seen[g] & finite
            if mine.sum() < MIN_RESECTION_POINTS:
                return None
            resected = _resect(points[mine], self.flat[g, mine], self.camera)
            if resected is not None:
                self.set([int(g)], tuple(np.asarray(v)[None] for v in resected))
                return int(g)
        return None

    def set(self, cameras: list[int], values: tuple[FloatArray, ...]) -> None:
        self.rotations[cameras], self.scales[cameras], self.offsets[cameras] = values
        self.placed[cameras] = True

    def triangulate(self, cameras: NDArray[np.intp] | None = None) -> FloatArray:
        use = np.flatnonzero(self.placed) if cameras is None else cameras
        return triangulate_metric(
            self.rotations[use],
            self.scales[use],
            self.offsets[use],
            self.flat[use],
            self.seen[use] & ~self.outlying[None],
        )

    def residual(self, cameras: NDArray[np.intp], columns: NDArray[np.intp]) -> FloatArray:
        """Reprojection residuals (pixels) of ``columns`` triangulated with ``cameras``."""
        flat = self.flat[cameras][:, columns]
        seen = self.seen[cameras][:, columns]
        rotations, scales, offsets = (
            self.rotations[cameras],
            self.scales[cameras],
            self.offsets[cameras],
        )
        points = triangulate_metric(rotations, scales, offsets, flat, seen)
        projected = points @ metric_projection(rotations, scales).transpose(0, 2, 1)
        residual = np.where(seen[..., None], projected + offsets[:, None] - flat, 0.0)
        return np.where(np.isfinite(residual), residual, 0.0).ravel()


def overlap_start(xy: FloatArray, camera: str, pairs: tuple[tuple[int, int], ...] = ()) -> Start:
    """Metric affine cameras from the blocks of cameras that share complete columns.

    Parameters
    ----------
    xy : (F, n_frames, n_points, 2) array
        Pixels, NaN where not seen.
    camera : {"orthographic", "weak-perspective"}
    pairs : tuple of (int, int)
        Points that are the same part of the body on its two sides (indices into the
        points, :func:`mvfactor.skeletons.mirror_pairs`): the prior used where a single
        camera ties two groups and nothing else does (see :class:`Bridge`).

    Returns
    -------
    Start

    Raises
    ------
    InputError
        No ``MIN_BLOCK_CAMERAS`` cameras see ``MIN_BLOCK_COLUMNS`` columns together, or
        some cameras cannot be tied to the others (named, with what they lack).
    """
    n_views, n_frames, n_points, _ = xy.shape
    blocks = candidate_blocks(~np.isnan(xy[..., 0]), MIN_BLOCK_COLUMNS)
    if not blocks:
        raise InputError(
            f"Expected at least {MIN_BLOCK_CAMERAS} cameras that see {MIN_BLOCK_COLUMNS} "
            "points together (frames x points), got none: no part of the measurement matrix "
            "is complete enough to factor."
        )
    growth = _Growth(xy, camera, pairs)
    seed = _seed(growth, blocks)
    factored, resected, bridges = [seed[0]], [], []
    metric_forced = seed[1].metric_forced
    tried = set(factored)
    while not growth.placed.all():
        resectioned = growth.resect_one()
        if resectioned is not None:
            resected.append(resectioned)
            continue
        merged = None
        for block in _next_blocks(growth, blocks, tried):
            tried.add(block.cameras)
            factor = growth.factor(block.cameras)
            if factor is None:
                continue
            fit, cameras = factor
            merged = _merge(growth, block.cameras, cameras)
            if merged is not None:
                metric_forced += fit.metric_forced
                factored.append(block.cameras)
                break
        if merged is None:
            _stuck(growth.placed)
        elif isinstance(merged, Bridge):
            bridges.append(merged)
    points = growth.triangulate()
    motion = metric_motion(growth.rotations, growth.scales)
    fit = AffineFit(
        motion=motion,
        offset=growth.offsets.copy(),
        points3d=points.reshape(n_frames, n_points, 3),
        singular_values=seed[1].singular_values,
        residual_rms=seed[1].residual_rms,
        n_complete_columns=int(np.count_nonzero(complete_columns(xy))),
        reprojection_sq_sum=np.zeros(n_views),
        reprojection_count=np.zeros(n_views),
        metric_forced=metric_forced,
    )
    return Start(
        rotations=growth.rotations,
        scales=growth.scales,
        offsets=growth.offsets,
        fit=fit,
        outlying=growth.outlying.reshape(n_frames, n_points),
        blocks=tuple(factored),
        resected=tuple(resected),
        bridges=tuple(bridges),
    )


def _sound(growth: _Growth, blocks: list[Block]) -> list[Block]:
    """Return the blocks whose worst camera fits within ``SOUND_RATIO`` of the best block's."""
    misfits = [growth.misfit(block.cameras) for block in blocks[:MAX_ASSESSED_BLOCKS]]
    best = min(misfits, default=np.inf)
    if not np.isfinite(best):
        return []
    limit = SOUND_RATIO * max(best, MIN_SIGMA_PX)
    return [block for block, misfit in zip(blocks, misfits, strict=False) if misfit <= limit]


def _seed(growth: _Growth, blocks: list[Block]) -> tuple[tuple[int, ...], AffineFit]:
    """Factor the seed: the block of the most cameras among the sound ones (:func:`_sound`).

    A block of many cameras is the better seed, unless one of its cameras' detections
    disagree with the others' (a detector confusing the two sides in a view that sees
    both): a smaller block without it is then the seed, and that camera is placed later
    by resection, which tolerates its gross errors.
    """
    for block in _sound(growth, blocks):
        factored = growth.factor(block.cameras)
        if factored is not None:
            growth.set(list(block.cameras), factored[1])
            return block.cameras, factored[0]
    raise InputError(
        "No block of cameras sharing complete columns could be factored (rank below 3 "
        "or no metric upgrade in each): expected cameras that see the points from "
        "different directions."
    )


def _next_blocks(growth: _Growth, blocks: list[Block], tried: set[tuple[int, ...]]) -> list[Block]:
    """Blocks with unplaced cameras that placed cameras can tie, the best first.

    A placed camera ties a block when it belongs to it, or when it sees enough of the
    points the block's cameras see together to be resected into the block's frame. Two
    ties fix the block's place; the order is: sound (:func:`_sound`), ties (up to 2), new
    cameras, columns.
    """
    usable = growth.seen & ~growth.outlying[None]
    options = []
    for block in blocks:
        if block.cameras in tried:
            continue
        index = np.asarray(block.cameras)
        new = int((~growth.placed[index]).sum())
        if new == 0:
            continue
        inside = int(growth.placed[index].sum())
        together = usable[index].all(axis=0)
        outside = [
            f
            for f in np.flatnonzero(growth.placed)
            if f not in block.cameras and (usable[f] & together).sum() >= MIN_RESECTION_POINTS
        ]
        ties = inside + len(outside)
        if ties:
            options.append((min(ties, 2), new, block.n_columns, block))
    sound = {block.cameras for block in _sound(growth, [o[3] for o in options])}
    options.sort(key=lambda o: (o[3].cameras in sound, *o[:3]), reverse=True)
    return [o[3] for o in options]


def _stuck(placed: BoolArray) -> None:
    def named(mask: BoolArray) -> str:
        return ", ".join(f"view {f + 1}" for f in np.flatnonzero(mask))

    raise InputError(
        f"Could not tie {named(~placed)} to {named(placed)}: expected them to see "
        f"{MIN_RESECTION_POINTS} points that two of the others see, or to share a camera "
        f"with them in a block of {MIN_BLOCK_CAMERAS} cameras seeing {MIN_BLOCK_COLUMNS} "
        "points together."
    )


def _merge(
    growth: _Growth, cameras: tuple[int, ...], block: tuple[FloatArray, ...]
) -> Bridge | bool | None:
    """Place a factored block's new cameras in the world.

    The placed cameras that tie the block are those in it and those resected into its
    frame from its points. Returns a Bridge when one camera ties it, True when two or more
    do, None when the ties could not be made.
    """
    index = np.asarray(cameras)
    in_block = growth.placed[index]
    new = index[~in_block]
    block_new = tuple(v[~in_block] for v in block)
    tie_cameras = list(index[in_block])
    tie_values = [tuple(v[k] for v in block) for k in np.flatnonzero(in_block)]
    points = _block_points(growth, index, block)
    finite = np.isfinite(points[:, 0])
    for placed in np.flatnonzero(growth.placed):
        if placed in cameras:
            continue
        mine = growth.seen[placed] & finite & ~growth.outlying
        if mine.sum() >= MIN_RESECTION_POINTS:
            resected = _resect(points[mine], growth.flat[placed, mine], growth.camera)
            if resected is not None:
                tie_cameras.append(int(placed))
                tie_values.append(resected)
    if not tie_cameras:
        return None
    ties_at = np.asarray(tie_cameras)
    block_ties = tuple(np.stack([np.asarray(v[k]) for v in tie_values]) for k in range(3))
    world_ties = (growth.rotations[ties_at], growth.scales[ties_at], growth.offsets[ties_at])
    if ties_at.size >= 2:
        s, q, b = _similarity_from_cameras(world_ties, block_ties, growth.camera)
        growth.set(list(new), _place_block(s, q, b, block_new))
        return True
    # One tie f: s P_f Q = P'_f fixes Q up to the mirror through f's image plane, and
    # P_f b = t'_f - t_f fixes b up to a shift along f's axis.
    f = int(ties_at[0])
    r_world, r_block = growth.rotations[f], block_ties[0][0]
    s = 1.0 if growth.camera == "orthographic" else float(block_ties[1][0] / growth.scales[f])
    p_world = metric_projection(growth.rotations[[f]], growth.scales[[f]])[0]
    b0 = np.linalg.pinv(p_world) @ (block_ties[2][0] - growth.offsets[f])
    axis = r_world[2]
    old_points = growth.triangulate()
    old_depth = float(np.nanmean(old_points @ axis))
    link = _linking_columns(growth, f, new)
    options = []
    symmetric = 0
    for mirror in (1.0, -1.0):
        q = r_world.T @ np.diag([1.0, 1.0, mirror]) @ r_block
        new_depth = float(np.nanmean((s * points @ q.T + b0) @ axis))
        b = b0 + (old_depth - new_depth) * axis
        cost = np.inf
        if link.size >= MIN_LINK_COLUMNS:
            b, cost = _best_depth(growth, new, s, q, b0, axis, block_new, link)
        else:
            prior = _symmetric_depth(growth, old_points, s * points @ q.T + b0, axis)
            if prior is not None:
                shift, cost, symmetric = prior
                b = b0 + shift * axis
        options.append((cost, _place_block(s, q, b, block_new)))
    chosen = 0 if options[0][0] <= options[1][0] else 1
    costs = sorted(option[0] for option in options)
    determined = bool(
        link.size >= MIN_LINK_COLUMNS
        and np.isfinite(costs[0])
        and costs[1] > MIRROR_RATIO * costs[0]
    )
    growth.set(list(new), options[chosen][1])
    return Bridge(
        camera=f,
        cameras=tuple(int(g) for g in new),
        determined=determined,
        symmetric_pairs=0 if determined else symmetric,
    )


def _symmetric_depth(
    growth: _Growth, old_points: FloatArray, new_points: FloatArray, axis: FloatArray
) -> tuple[float, float, int] | None:
    """Find the shift along ``axis`` that makes the new side the mirror image of the old one.

    ``old_points`` are what the placed cameras triangulate, ``new_points`` what the new
    block's do, in the world (both (n_frames * n_points, 3), NaN elsewhere).

    The pairs (l, r) of :attr:`_Growth.pairs` seen on opposite sides give differences
    v = X_r - X_l, which a bilateral symmetry makes parallel to the normal n of the body's
    plane of symmetry. n is the top principal direction of each pair's mean difference over
    the frames (a gait swings the limbs of the two sides in turn, along the way of travel;
    averaged over time the swings cancel, the width of the body stays). The shift
    minimises what of v is not along n, in closed form; the cost of this mirror image is
    the mean square of that part over every frame, so that a side moving against the
    other (the wrong mirror of a body that travels along ``axis``) costs its whole travel.
    Returns the shift, the cost and the number of (frame, pair) observations; None
    without ``MIN_LINK_COLUMNS`` of them.
    """
    n_frames, n_points = growth.xy.shape[1:3]
    old = old_points.reshape(n_frames, n_points, 3)
    new = new_points.reshape(n_frames, n_points, 3)
    left, right, pair_of = [], [], []
    for k, (a, c) in enumerate(growth.pairs):
        for u, v in ((a, c), (c, a)):
            ok = np.isfinite(old[:, u, 0]) & np.isfinite(new[:, v, 0]) & ~np.isfinite(old[:, v, 0])
            left.append(old[ok, u])
            right.append(new[ok, v])
            pair_of.append(np.full(int(ok.sum()), 2 * k + (u != a)))
    if not left:
        return None
    x_left, x_right, pair = np.concatenate(left), np.concatenate(right), np.concatenate(pair_of)
    if x_left.shape[0] < MIN_LINK_COLUMNS:
        return None
    difference = x_right - x_left
    labels, at = np.unique(pair, return_inverse=True)
    means = np.zeros((labels.size, 3))
    np.add.at(means, at, difference)
    means /= np.bincount(at)[:, None]
    _, _, vt = np.linalg.svd(means, full_matrices=False)
    perpendicular = np.eye(3) - np.outer(vt[0], vt[0])
    off_axis, off = perpendicular @ axis, difference @ perpendicular
    shift = -float((off @ off_axis).mean()) / max(float(off_axis @ off_axis), 1e-12)
    distance = np.linalg.norm((difference + shift * axis) @ perpendicular, axis=1)
    return shift, float(np.mean(distance**2)), int(x_left.shape[0])


def _block_points(
    growth: _Growth, index: NDArray[np.intp], block: tuple[FloatArray, ...]
) -> FloatArray:
    """Return the points a block's cameras triangulate, in its frame (NaN elsewhere)."""
    rotations, scales, offsets = block
    return triangulate_metric(
        rotations,
        scales,
        offsets,
        growth.flat[index],
        growth.seen[index] & ~growth.outlying[None],
    )


def _linking_columns(growth: _Growth, bridge: int, new: NDArray[np.intp]) -> NDArray[np.intp]:
    """Columns seen by a new camera and by a placed camera other than the bridge."""
    others = np.flatnonzero(growth.placed)
    others = others[others != bridge]
    usable = growth.seen & ~growth.outlying[None]
    return np.flatnonzero(usable[new].any(axis=0) & usable[others].any(axis=0))


def _best_depth(
    growth: _Growth,
    new: NDArray[np.intp],
    s: float,
    q: FloatArray,
    b0: FloatArray,
    axis: FloatArray,
    block_new: tuple[FloatArray, ...],
    link: NDArray[np.intp],
) -> tuple[FloatArray, float]:
    """Return the shift along the bridge's axis best explaining the linking columns, and its cost.

    The residuals of a least-squares triangulation are linear in the shift (it moves the
    new cameras' offsets linearly), so two evaluations give the minimum in closed form.
    """
    cameras = np.concatenate([np.flatnonzero(growth.placed), new])

    def residual(shift: float) -> FloatArray:
        growth.set(list(new), _place_block(s, q, b0 + shift * axis, block_new))
        value = growth.residual(cameras, link)
        growth.placed[new] = False
        return value

    r0 = residual(0.0)
    r1 = residual(1.0) - r0
    shift = -float(r0 @ r1) / max(float(r1 @ r1), 1e-300)
    best = r0 + shift * r1
    return b0 + shift * axis, float(best @ best)
