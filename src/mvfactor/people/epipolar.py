"""The calibration-free seed: the person most consistent across cameras.

Without cameras nothing says which detection in one camera is which in another, but
the images of one person in two cameras obey an epipolar geometry, and those of two
different people do not. :func:`epipolar_residual` fits a fundamental matrix to the
shared keypoints of two tracklets over the frames they share, by RANSAC
(OpenCV's ``findFundamentalMat``, robust to outliers), and returns a high quantile over
frames of the median Sampson distance, relative to the person's size in the images.
A true match fits to the noise level (about 1 px, 0.25 %
of the size, on the simulated lab); two different people do not (1-5 % of the size,
measured on the same). The affine fundamental matrix (a linear total least squares fit)
was tried first and rejected: people walking over a few metres at 4-8 m from the
cameras depart from the affine model by as much as two different people do.

:func:`choose_seed` takes, per camera, the tracklet (:mod:`mvfactor.people.tracklets`)
that together form the most consistent person: it starts from each of the best
matching pairs of tracklets, on the frames they share, and adds, camera by camera, the
tracklet that matches both of the pair best on those frames, within
:data:`RELATIVE_LIMIT` times the best pair's residual (at least :data:`INLIER`,
RANSAC's own inlier distance, and at most the absolute tolerance), and keeps the
choice that covers the most cameras, then the most frames every one of them sees (what
the factorization starts from), then the most frames. A camera that person is not seen
by does not stop the calibration: the best fitting pair of tracklets that links it to a
camera already covered starts a further seed person (``Seed.extra``), grown the same
way and kept when it holds with two cameras already covered (a three-camera cycle: two
cameras alone agree on a wrong match too), until every camera is covered; only a camera
no person links is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.people.tracklets import detection_sizes

__all__ = ["EPIPOLAR_TOLERANCE", "Seed", "choose_seed", "epipolar_residual"]

FloatArray = NDArray[np.float64]

#: Largest median epipolar residual (a fraction of the person's size in the images) of
#: the best matching two tracklets: beyond it no person is consistent across cameras.
EPIPOLAR_TOLERANCE = 0.05

#: Tracklets join the seed when their residual is within this many times the best
#: pair's (and within the tolerance), and never less than :data:`INLIER`: a pair that
#: fits to a hundredth of a pixel (the Pose2Sim two-person trial's composed person 1)
#: must not make the limit zero.
RELATIVE_LIMIT = 3.0

#: Two tracklets are compared over at least this many shared frames and keypoints.
MIN_SHARED_FRAMES = 15
MIN_CORRESPONDENCES = 60

#: Correspondences the fundamental matrix is fitted to, at most (every k-th).
FIT_SAMPLE = 600

#: RANSAC's inlier distance, a fraction of the person's size in the images.
INLIER = 0.01

#: The quantile over frames of the per-frame median residual that scores a pair.
FRAME_QUANTILE = 0.95

#: Tracklets compared per camera: the longest ones.
MAX_TRACKLETS = 10

#: Pairs of tracklets the seed search starts from, the best ones.
STARTS = 8


def epipolar_residual(a: FloatArray, b: FloatArray, threshold: float = 3.0) -> float:
    """How far two cameras' tracks are from one epipolar geometry: pixels.

    Parameters
    ----------
    a, b : (n_frames, n_points, 2) arrays
        The same keypoints at the same frames in two cameras, pixels, NaN where not
        seen; the correspondences are those seen in both (at least 8).
    threshold : float
        RANSAC's inlier distance, pixels.

    Returns
    -------
    float
        The :data:`FRAME_QUANTILE` quantile over frames (those with 4 or more
        correspondences) of the median Sampson distance in each frame to the
        fundamental matrix fitted by RANSAC (OpenCV's ``findFundamentalMat``,
        ``FM_RANSAC``, 200 iterations, on at most :data:`FIT_SAMPLE` correspondences
        spread over the frames; least median of squares was as good and ten times
        slower); infinite when none fits. A high
        quantile over frames, not a median over all correspondences: a track that holds
        another person in some of its frames (a switch) must not pass.
    """
    import cv2

    both = ~np.isnan(a[..., 0]) & ~np.isnan(b[..., 0])
    pa, pb = a[both], b[both]
    step = max(1, len(pa) // FIT_SAMPLE)
    fundamental, _ = cv2.findFundamentalMat(
        pa[::step], pb[::step], cv2.FM_RANSAC, float(threshold), 0.99, 200
    )
    if fundamental is None or fundamental.shape[0] < 3:
        return float("inf")
    fundamental = fundamental[:3]
    ah = np.concatenate([a, np.ones((*a.shape[:2], 1))], axis=-1)
    bh = np.concatenate([b, np.ones((*b.shape[:2], 1))], axis=-1)
    fa = ah @ fundamental.T
    fb = bh @ fundamental
    numerator = np.einsum("tki,tki->tk", bh, fa) ** 2
    denominator = fa[..., 0] ** 2 + fa[..., 1] ** 2 + fb[..., 0] ** 2 + fb[..., 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        distance = np.sqrt(numerator / denominator)
    enough = both.sum(axis=-1) >= 4
    if not enough.any():
        return float("inf")
    distance = np.where(both, distance, np.nan)[enough]
    per_frame = np.nanmedian(distance, axis=-1)
    return float(np.quantile(per_frame, FRAME_QUANTILE))


@dataclass(frozen=True)
class Seed:
    """The person the calibration starts from.

    Attributes
    ----------
    slots : (n_views, n_frames) int array
        The slot of the seed person in each camera and frame, -1 where none.
    tracklets : tuple of int
        The tracklet chosen in each camera (:func:`mvfactor.people.tracklets.tracklets`).
    residuals : dict
        ``"viewA-viewB"`` -> the relative median epipolar residual of the chosen pair.
    n_frames : int
        Frames where two or more cameras see the seed.
    extra : tuple of (n_views, n_frames) int arrays
        Further people the calibration uses, each as ``slots``, when the first is not
        seen by every camera: each links the cameras it alone sees to the others.
    """

    slots: NDArray[np.int64]
    tracklets: tuple[int, ...]
    residuals: dict[str, float]
    n_frames: int
    extra: tuple[NDArray[np.int64], ...] = ()

    def to_dict(self, views: tuple[str, ...]) -> dict[str, Any]:
        """JSON-ready description (``summary.json`` -> ``people.seed``)."""
        return {
            "tracklets": dict(zip(views, self.tracklets, strict=True)),
            "epipolar_residual_relative": self.residuals,
            "frames_seen_by_2_views": self.n_frames,
            "further_people": len(self.extra),
            "method": "per camera the 2-D track that, with the others, best fits "
            "fundamental matrices (RANSAC)",
        }


def _dense(
    xy: FloatArray, labels: NDArray[np.int64], view: int, number: int
) -> tuple[FloatArray, NDArray[np.int64]]:
    """(n_frames, n_points, 2) keypoints of one tracklet (NaN elsewhere), and its slots."""
    hit = labels[view] == number
    slot = np.where(hit.any(axis=-1), hit.argmax(axis=-1), -1)
    t = np.arange(slot.size)
    dense = xy[view, t, np.maximum(slot, 0)].copy()
    dense[slot < 0] = np.nan
    return dense, slot.astype(np.int64)


def _grow(
    candidates: list[list[tuple[int, FloatArray, NDArray[np.int64], FloatArray]]],
    views: tuple[str, ...],
    start: tuple[float, int, int, int, int],
    limit: float,
) -> tuple[tuple[int, int, int], dict[int, int], dict[str, float], NDArray[np.bool_]]:
    """Grow a person from tracklets i of camera a and j of camera b (``start``).

    ``start`` is ``(residual, a, i, b, j)``; per other camera, the tracklet fitting both
    within ``limit`` joins.

    Returns the quality (cameras, frames every one sees, frames), the tracklet per
    camera, the residuals and the frames the starting pair shares.
    """
    residual, a, i, b, j = start
    n_views = len(candidates)
    # the frames the starting pair shares: every other camera is judged on them, so
    # that a track switching person elsewhere cannot chain two people together
    window = (candidates[a][i][2] >= 0) & (candidates[b][j][2] >= 0)
    chosen = {a: i, b: j}
    residuals = {f"{views[a]}-{views[b]}": residual}
    for c in sorted(set(range(n_views)) - {a, b}, key=lambda c: -len(candidates[c])):
        options = []
        for k, (_, dense, slot, sizes) in enumerate(candidates[c]):
            inside = window & (slot >= 0)
            if inside.sum() < MIN_SHARED_FRAMES:
                continue
            size = float(np.nanmedian(sizes[inside]))
            worst = max(
                epipolar_residual(
                    dense[inside], candidates[v][chosen[v]][1][inside], INLIER * size
                )
                for v in (a, b)
            ) / max(size, 1e-9)
            if worst <= limit:
                options.append((worst, k))
        if options:
            r, k = min(options)
            chosen[c] = k
            residuals[f"{views[c]}-seed"] = r
    seen = np.stack([(candidates[v][k][2] >= 0) & window for v, k in chosen.items()])
    # the most cameras, then the most frames every one of them sees (the complete
    # columns the factorization starts from), then the most frames
    quality = (len(chosen), int(seen.all(axis=0).sum()), int(window.sum()))
    return quality, chosen, residuals, window


def choose_seed(
    xy: FloatArray, labels: NDArray[np.int64], views: tuple[str, ...], tolerance: float
) -> Seed:
    """Choose per camera the tracklet of the person most consistent across cameras.

    Parameters
    ----------
    xy : (n_views, n_frames, n_slots, n_points, 2) array
        Detections, pixels, NaN where not detected.
    labels : (n_views, n_frames, n_slots) int array
        Each camera's tracklets, -1 for empty slots.
    views : tuple of str
        Camera labels, for the messages.
    tolerance : float
        Largest relative median epipolar residual of one person (see the module).

    Raises
    ------
    InputError
        When no pair of tracklets of two cameras shares enough frames, or none fits an
        epipolar geometry within ``tolerance``, or some camera has no tracklet
        consistent with the others (it cannot be calibrated).
    """
    n_views = xy.shape[0]
    candidates: list[list[tuple[int, FloatArray, NDArray[np.int64], FloatArray]]] = []
    for v in range(n_views):
        numbers, counts = np.unique(labels[v][labels[v] >= 0], return_counts=True)
        longest = numbers[np.argsort(-counts, kind="stable")][:MAX_TRACKLETS]
        listed = []
        for number in longest:
            dense, slot = _dense(xy, labels, v, int(number))
            listed.append((int(number), dense, slot, detection_sizes(dense)))
        candidates.append(listed)
    # relative residual of every pair of tracklets of two cameras
    score: dict[tuple[int, int, int, int], tuple[float, int]] = {}
    best_overlap = 0
    for a in range(n_views):
        for b in range(a + 1, n_views):
            for i, (_, da, _, sa) in enumerate(candidates[a]):
                for j, (_, db, _, sb) in enumerate(candidates[b]):
                    both = ~np.isnan(da[..., 0]) & ~np.isnan(db[..., 0])
                    frames = int(both.any(axis=-1).sum())
                    best_overlap = max(best_overlap, frames)
                    if frames < MIN_SHARED_FRAMES or both.sum() < MIN_CORRESPONDENCES:
                        continue
                    size = float(np.nanmedian(np.concatenate([sa, sb])))
                    residual = epipolar_residual(da, db, INLIER * size) / max(size, 1e-9)
                    score[(a, i, b, j)] = score[(b, j, a, i)] = (residual, frames)
    if not score:
        raise InputError(
            "No person is consistent across cameras: no two cameras have 2-D tracks that "
            f"share {MIN_SHARED_FRAMES} frames (the most shared: {best_overlap}); expected "
            "people seen by two or more cameras at the same time (are the cameras "
            "synchronised?)."
        )
    pairs = sorted({(r, k) for k, (r, _) in score.items() if k[0] < k[2]})
    best = pairs[0][0]
    if best > tolerance:
        raise InputError(
            "No person is consistent across cameras: the best matching 2-D tracks of two "
            f"cameras fit an epipolar geometry to {100 * best:.1f} % of their size, "
            f"expected at most {100 * tolerance:.1f} % (different people in every camera "
            "pair, or unsynchronised cameras?)."
        )
    limit = min(tolerance, max(RELATIVE_LIMIT * best, INLIER))

    residual, (a, i, b, j) = pairs[0]
    empty = np.zeros(xy.shape[1], dtype=bool)
    chosen_best = ((0, 0, 0), {a: i, b: j}, {f"{views[a]}-{views[b]}": residual}, empty)
    for residual, (a, i, b, j) in pairs[:STARTS]:
        if residual > limit:
            break
        grown = _grow(candidates, views, (residual, a, i, b, j), limit)
        if grown[0] > chosen_best[0]:
            chosen_best = grown
    (_, _, frames), chosen, residuals, window = chosen_best
    # cameras that do not see that person: calibrated on another person who links them
    # to the cameras already covered (a person seen by 3 of 4 cameras is fine)
    further: list[tuple[dict[int, int], NDArray[np.bool_]]] = []
    used = set(chosen.items())
    tried: set[tuple[int, int, int, int]] = set()
    while len(set(chosen).union(*(set(c) for c, _ in further))) < n_views:
        covered = set(chosen).union(*(set(c) for c, _ in further))
        links = [
            (r, key)
            for r, key in pairs
            if r <= limit
            and key not in tried
            and ((key[0] in covered) != (key[2] in covered))
            and (key[0], key[1]) not in used
            and (key[2], key[3]) not in used
        ]
        if not links:
            break
        r, key = links[0]
        tried.add(key)
        _, linked, more, linked_window = _grow(candidates, views, (r, *key), limit)
        linked = {v: k for v, k in linked.items() if (v, k) not in used}
        # two cameras alone agree on a wrong match too (a camera filming another time
        # fitted at 0.9 %): the link must hold with two cameras already covered
        if len(set(linked) & covered) < 2 or set(linked) <= covered:
            continue
        further.append((linked, linked_window))
        used |= set(linked.items())
        residuals.update({f"{name} (person {len(further) + 1})": x for name, x in more.items()})
    covered = set(chosen).union(*(set(c) for c, _ in further))
    missing = [views[v] for v in range(n_views) if v not in covered]
    if missing:
        one = len(missing) == 1
        has, it, its, films = (
            ("has", "it", "its", "films") if one else ("have", "they", "their", "film")
        )
        raise InputError(
            f"No person seen by {', '.join(missing)} is consistent with the cameras that "
            f"see the seed people: {', '.join(missing)} {has} no 2-D track that fits their "
            f"epipolar geometry within {100 * limit:.1f} % of {its} size, so {it} cannot be "
            f"calibrated (leave {'it' if one else 'them'} out, or check that {it} {films} "
            "the same scene at the same time)."
        )
    extra = []
    for linked, linked_window in further:
        extra_slots = np.full(xy.shape[:2], -1, dtype=np.int64)
        for v, k in linked.items():
            extra_slots[v] = np.where(linked_window, candidates[v][k][2], -1)
        extra.append(extra_slots)
    slots = np.full(xy.shape[:2], -1, dtype=np.int64)
    for v, k in chosen.items():
        slots[v] = np.where(window, candidates[v][k][2], -1)
    return Seed(
        slots=slots,
        tracklets=tuple(
            candidates[v][chosen[v]][0] if v in chosen else -1 for v in range(n_views)
        ),
        residuals=residuals,
        n_frames=frames,
        extra=tuple(extra),
    )
