"""Detector-like faults added to detections of several people, to test an association.

Real 2-D detectors (OpenPose and its kin) make four mistakes that simulated Gaussian
noise and outliers do not: they **split** one person into two detections (the upper
body and the legs, cam01 frame 37 of the Pose2Sim demo), **swap** left and right,
**merge** two people's limbs (a wrist of the one given to the other where they are
close), and **miss** a person in one camera for many frames. :func:`detector_faults`
adds each to a copy of :class:`~mvfactor.people.Detections`, with the simulator's truth
of who is in each slot carried along, so that an association can be scored against it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.errors import InputError
from mvfactor.people.detections import Detections
from mvfactor.people.tracklets import mirror_index

__all__ = ["Faulty", "detector_faults"]


@dataclass(frozen=True, eq=False)
class Faulty:
    """Detections with faults, and the truth of each slot.

    Attributes
    ----------
    detections : Detections
        ``(n_views, n_frames, n_slots, n_points, 2)``: the input's slots, then one more
        for the split-off parts.
    slot_person : (n_views, n_frames, n_slots) int array
        The true person (0-based) whose keypoints a slot mostly holds, -1 for none.
    counts : dict
        How many detections got each fault: ``"split"``, ``"swapped"``, ``"merged"``,
        ``"missed"``.
    swapped : (n_views, n_frames, n_slots) bool array
        The detections whose left and right were exchanged.
    """

    detections: Detections
    slot_person: NDArray[np.int64]
    counts: dict[str, int]
    swapped: NDArray[np.bool_]


def detector_faults(
    detections: Detections,
    slot_person: NDArray[np.int64],
    *,
    split: float = 0.02,
    swap: float = 0.02,
    merge: float = 0.02,
    miss_frames: int = 0,
    seed: int = 0,
) -> Faulty:
    """Return the detections with detector-like faults.

    Parameters
    ----------
    detections : Detections
        Several people per camera (e.g. :func:`~mvfactor.simulate_lab.simulate_people`'s).
    slot_person : (n_views, n_frames, n_slots) int array
        Their truth (``PeopleSimulation.slot_person``), -1 for an empty slot.
    split : float
        Fraction of the detections split in two: the keypoints below the person's
        median height in the image (y down: the legs) move to a new slot.
    swap : float
        Fraction whose left and right keypoints are exchanged (names ``left_*`` /
        ``right_*`` or ``L*`` / ``R*``).
    merge : float
        Fraction that take one limb's end (a wrist or an ankle, its two neighbours with
        it) from another person detected in the same camera and frame.
    miss_frames : int
        Each person is missed by one camera (person p by camera ``p % n_views``) for
        this many consecutive frames from a random start.
    seed : int
        Random seed.
    """
    xy = detections.xy
    if slot_person.shape != xy.shape[:3]:
        raise InputError(
            f"Expected `slot_person` of shape {xy.shape[:3]}, got {slot_person.shape}."
        )
    rng = np.random.default_rng(seed)
    n_views, n_frames, n_slots, n_points = xy.shape[:4]
    out = np.concatenate([xy, np.full((n_views, n_frames, 1, n_points, 2), np.nan)], axis=2)
    conf = detections.confidence
    if conf is not None:
        conf = np.concatenate([conf, np.full((n_views, n_frames, 1, n_points), np.nan)], axis=2)
    truth = np.concatenate([slot_person, np.full((n_views, n_frames, 1), -1)], axis=2)
    identity = np.concatenate(
        [detections.identity, np.full((n_views, n_frames, 1), -1)], axis=2
    ).astype(np.int64)
    counts = {"split": 0, "swapped": 0, "merged": 0, "missed": 0}
    swapped = np.zeros(truth.shape, dtype=bool)
    present = ~np.isnan(out[..., 0]).all(axis=-1)
    mirror = mirror_index(detections.points)
    if mirror is None:
        mirror = np.arange(n_points)
    ends = [i for i, name in enumerate(detections.points) if "wrist" in name.lower()]
    ends += [i for i, name in enumerate(detections.points) if "ankle" in name.lower()]
    for v, t, s in zip(*np.nonzero(present[:, :, :n_slots]), strict=True):
        draw = rng.random(3)
        if draw[0] < swap:
            out[v, t, s] = out[v, t, s, mirror]
            if conf is not None:
                conf[v, t, s] = conf[v, t, s, mirror]
            counts["swapped"] += 1
            swapped[v, t, s] = True
        if draw[1] < merge and ends:
            others = [o for o in np.flatnonzero(present[v, t, :n_slots]) if o != s]
            if others:
                o = int(rng.choice(others))
                end = int(rng.choice(ends))
                limb = [end, max(end - 1, 0)]
                out[v, t, s, limb] = out[v, t, o, limb]
                counts["merged"] += 1
        if draw[2] < split and not present[v, t, n_slots]:
            y = out[v, t, s, :, 1]
            legs = np.nan_to_num(y, nan=-np.inf) > np.nanmedian(y)
            if 3 <= legs.sum() <= n_points - 3:
                out[v, t, n_slots, legs] = out[v, t, s, legs]
                out[v, t, s, legs] = np.nan
                if conf is not None:
                    conf[v, t, n_slots, legs] = conf[v, t, s, legs]
                    conf[v, t, s, legs] = np.nan
                truth[v, t, n_slots] = truth[v, t, s]
                present[v, t, n_slots] = True
                counts["split"] += 1
    if miss_frames > 0:
        for person in np.unique(slot_person[slot_person >= 0]):
            v = int(person) % n_views
            start = int(rng.integers(0, max(n_frames - miss_frames, 1)))
            window = slice(start, start + miss_frames)
            hit = truth[v, window] == person
            counts["missed"] += int(hit.sum())
            block = out[v, window]
            block[hit] = np.nan
            if conf is not None:
                conf[v, window][hit] = np.nan
            truth[v, window][hit] = -1
            identity[v, window][hit] = -1
    faulty = Detections(
        out,
        conf,
        identity=identity,
        views=detections.views,
        points=detections.points,
        frames=detections.frames,
        fps=detections.fps,
    )
    return Faulty(detections=faulty, slot_person=truth, counts=counts, swapped=swapped)
