"""Each camera's own 2-D tracks of the people it sees (within one camera, over time).

A detector gives, per camera and frame, detections in any order (:class:`Detections`
slots). Before anything is associated across cameras, the detections of each camera are
linked over time into *tracklets*: the camera's own identity of a detection when the
reader gave one (``Detections.identity``), otherwise by 2-D continuity: each frame's
detections are matched to the tracklets of the frames just before by
:func:`scipy.optimize.linear_sum_assignment` on the median distance between their
keypoints, a detection farther than :data:`LINK_GATE` of its own size from every
tracklet starting a new one. A tracklet means "the same person" only as far as the
camera's tracker (or the continuity) can tell: it may switch at a crossing; the
association across cameras (:mod:`mvfactor.people.association`) does not rely on it
beyond choosing the calibration's seed.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

__all__ = ["LINK_GATE", "detection_sizes", "left_right_flips", "mirror_index", "tracklets"]

FloatArray = NDArray[np.float64]

#: Largest median keypoint displacement between consecutive frames for a detection to
#: continue a tracklet, as a fraction of the detection's size (its bounding-box diagonal).
LINK_GATE = 0.2

#: A tracklet not continued for more than this many frames ends.
LINK_FRAMES = 2


def detection_sizes(xy: FloatArray) -> FloatArray:
    """Bounding-box diagonal of each detection, pixels (NaN for an empty slot).

    Parameters
    ----------
    xy : (..., n_points, 2) array
        Keypoints, pixels, NaN where not detected.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        extent = np.nanmax(xy, axis=-2) - np.nanmin(xy, axis=-2)
    return np.asarray(np.hypot(extent[..., 0], extent[..., 1]), dtype=np.float64)


def mirror_index(points: tuple[str, ...]) -> NDArray[np.intp] | None:
    """Index of each keypoint's left/right counterpart, itself when it has none.

    Left and right are told by the names: ``left_*`` / ``right_*`` (any case) or ``L*`` /
    ``R*`` followed by a capital (BODY_25B's ``LShoulder``). None when no keypoint has a
    counterpart.
    """
    out = np.arange(len(points))
    lowered = [name.lower() for name in points]
    for i, name in enumerate(points):
        low = lowered[i]
        for a, b in (("left", "right"), ("right", "left")):
            if low.startswith(a) and b + low[len(a) :] in lowered:
                out[i] = lowered.index(b + low[len(a) :])
        for a, b in (("L", "R"), ("R", "L")):
            if name.startswith(a) and name[1:2].isupper() and b + name[1:] in points:
                out[i] = points.index(b + name[1:])
    return out if (out != np.arange(len(points))).any() else None


def _median_distance(
    a: FloatArray, b: FloatArray, mirror: NDArray[np.intp] | None = None
) -> FloatArray:
    """(n, 2-D...) median over keypoints of |a - b| where both are seen: (na, nb).

    With ``mirror``, the smaller of that and the distance to ``b`` with left and right
    exchanged: a detector's left/right swap is no jump.
    """
    d = np.hypot(*(a[:, None] - b[None]).transpose(3, 0, 1, 2))  # (na, nb, K)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        out = np.asarray(np.nanmedian(d, axis=-1), dtype=np.float64)
        if mirror is not None:
            out = np.fmin(out, _median_distance(a, b[:, mirror]))
        return out


def tracklets(
    xy: FloatArray, identity: NDArray[np.int64], mirror: NDArray[np.intp] | None = None
) -> NDArray[np.int64]:
    """Return each camera's tracklet of every detection.

    Parameters
    ----------
    xy : (n_views, n_frames, n_slots, n_points, 2) array
        Detections, pixels, NaN where not detected (after any confidence threshold).
    identity : (n_views, n_frames, n_slots) int array
        The camera's own track of each detection, -1 when unknown.
    mirror : (n_points,) int array, optional
        :func:`mirror_index`: a detection with left and right swapped then continues
        its tracklet (without it, a swap is a jump that splits the tracklet).

    Returns
    -------
    (n_views, n_frames, n_slots) int64 array
        Tracklet numbers, from 0 within each camera, -1 for an empty slot. A known
        identity is kept as its own tracklet; detections of unknown identity are linked
        by 2-D continuity (see the module description) into further tracklets.
    """
    n_views, n_frames, n_slots = xy.shape[:3]
    present = np.asarray(~np.isnan(xy[..., 0]).all(axis=-1), dtype=bool)
    out = np.full((n_views, n_frames, n_slots), -1, dtype=np.int64)
    sizes = detection_sizes(xy)
    for v in range(n_views):
        known = present[v] & (identity[v] >= 0)
        _, numbered = np.unique(identity[v][known], return_inverse=True)
        out[v][known] = numbered
        counter = int(numbered.max()) + 1 if numbered.size else 0
        counter = _split_jumps(xy[v], out[v], sizes[v], counter, mirror)
        unknown = present[v] & ~known
        if not unknown.any():
            continue
        # open tracklets: number, last keypoints, last frame
        numbers: list[int] = []
        last: list[FloatArray] = []
        when: list[int] = []
        for t in np.flatnonzero(unknown.any(axis=-1)):
            slots = np.flatnonzero(unknown[t])
            alive = [i for i, f in enumerate(when) if t - f <= LINK_FRAMES]
            matched: dict[int, int] = {}
            if alive:
                cost = _median_distance(
                    np.stack([last[i] for i in alive]), xy[v, t, slots], mirror
                )
                gate = LINK_GATE * sizes[v, t, slots]
                big = np.where(np.isfinite(cost) & (cost <= gate[None]), cost, 1e12)
                rows, cols = linear_sum_assignment(big)
                for r, c in zip(rows, cols, strict=True):
                    if big[r, c] < 1e12:
                        matched[int(c)] = alive[int(r)]
            for c, slot in enumerate(slots):
                if c in matched:
                    i = matched[c]
                else:
                    numbers.append(counter)
                    last.append(xy[v, t, slot])
                    when.append(int(t))
                    counter += 1
                    i = len(numbers) - 1
                seen = ~np.isnan(xy[v, t, slot, :, 0])
                last[i] = np.where(seen[:, None], xy[v, t, slot], last[i])
                when[i] = int(t)
                out[v, t, slot] = numbers[i]
    return out


def _split_jumps(
    xy: FloatArray,
    labels: NDArray[np.int64],
    sizes: FloatArray,
    counter: int,
    mirror: NDArray[np.intp] | None = None,
) -> int:
    """Split a camera's known tracks where they jump (an identity switch); in place.

    ``xy`` (n_frames, n_slots, n_points, 2), ``labels`` (n_frames, n_slots) of one camera.
    Where a track's median keypoint displacement from its previous detection exceeds
    :data:`LINK_GATE` of the detection's size, the rest of it becomes a new track.
    Returns the next free track number.
    """
    for number in np.unique(labels[labels >= 0]):
        frames, slots = np.nonzero(labels == number)
        if frames.size < 2:
            continue
        order = np.argsort(frames, kind="stable")
        frames, slots = frames[order], slots[order]
        points = xy[frames, slots]  # (n, K, 2)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            step = np.nanmedian(np.hypot(*(points[1:] - points[:-1]).transpose(2, 0, 1)), axis=1)
            if mirror is not None:
                swapped = points[1:][:, mirror] - points[:-1]
                step = np.fmin(step, np.nanmedian(np.hypot(*swapped.transpose(2, 0, 1)), axis=1))
        gap = frames[1:] - frames[:-1]
        jump = step > LINK_GATE * sizes[frames[1:], slots[1:]] * np.maximum(gap, 1)
        for k in np.flatnonzero(jump):
            rest = slice(k + 1, None)
            labels[frames[rest], slots[rest]] = counter
            counter += 1
    return counter


#: A neighbour says a detection is left/right swapped when, exchanged, it continues
#: the neighbour within this fraction of :data:`LINK_GATE` ...
FLIP_MARGIN = 0.25

#: ... and when the unexchanged keypoints are this many times farther, with at least
#: :data:`FLIP_KEYPOINTS` keypoints of a side seen in both.
FLIP_RATIO = 3.0
FLIP_KEYPOINTS = 6

#: Neighbours either side in the tracklet a detection is compared with.
FLIP_NEIGHBOURS = 2


def left_right_flips(
    xy: FloatArray, labels: NDArray[np.int64], mirror: NDArray[np.intp]
) -> NDArray[np.bool_]:
    """Find the detections whose left and right a detector swapped, by their tracklets.

    Parameters
    ----------
    xy : (n_views, n_frames, n_slots, n_points, 2) array
        Detections, pixels, NaN where not detected.
    labels : (n_views, n_frames, n_slots) int array
        :func:`tracklets` (linked with ``mirror``).
    mirror : (n_points,) int array
        :func:`mirror_index`.

    Returns
    -------
    (n_views, n_frames, n_slots) bool array
        True where most of the detection's neighbours in its tracklet (up to
        :data:`FLIP_NEIGHBOURS` detections either side, within as many frames) say it is
        exchanged. A neighbour says so when, exchanged, the median keypoint distance
        between the two is at most :data:`FLIP_MARGIN` of :data:`LINK_GATE` of the
        detection's size per frame between them and :data:`FLIP_RATIO` times smaller
        than unexchanged, with :data:`FLIP_KEYPOINTS` keypoints of a side seen in both;
        it says not when the same holds the other way round; otherwise it abstains (a
        person seen from the side, or turning round, has left and right near each
        other). Each detection is judged against its neighbours as detected, so one
        wrong judgement does not carry on along the tracklet.
    """
    flips = np.zeros(labels.shape, dtype=bool)
    sided = np.flatnonzero(mirror != np.arange(mirror.size))
    for v in range(labels.shape[0]):
        for number in np.unique(labels[v][labels[v] >= 0]):
            frames, slots = np.nonzero(labels[v] == number)
            order = np.argsort(frames, kind="stable")
            frames, slots = frames[order], slots[order]
            points = xy[v, frames, slots]  # (n, K, 2)
            size = detection_sizes(points)
            votes = np.zeros(frames.size)
            for offset in range(1, FLIP_NEIGHBOURS + 1):
                if frames.size <= offset:
                    break
                a, b = points[:-offset], points[offset:]
                gap = frames[offset:] - frames[:-offset]
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    direct = np.nanmedian(np.linalg.norm(a - b, axis=-1), axis=-1)
                    other = np.nanmedian(np.linalg.norm(a - b[:, mirror], axis=-1), axis=-1)
                lateral = (~np.isnan(a[:, sided, 0]) & ~np.isnan(b[:, sided, 0])).sum(axis=1)
                gate = FLIP_MARGIN * LINK_GATE * size[offset:] * gap
                usable = (lateral >= FLIP_KEYPOINTS) & (gap <= FLIP_NEIGHBOURS)
                swapped = usable & (other <= gate) & (direct >= FLIP_RATIO * other)
                kept = usable & (direct <= gate) & (other >= FLIP_RATIO * direct)
                vote = swapped.astype(float) - kept.astype(float)
                votes[:-offset] += vote
                votes[offset:] += vote
            # a swapped detection disagrees with its neighbours; the neighbours of a
            # swapped one disagree with it alone: only the clear majority is exchanged
            flips[v, frames, slots] = votes >= 2
    return flips
