"""Identities over time: joining the pieces of one person's 3-D track.

The per-frame association (:mod:`mvfactor.people.association`) follows every person in
3-D from frame to frame, and starts a new person when a group of detections matches
nobody followed. A person who was hidden for a while, or left and came back, is then a
second piece. :func:`join_pieces` joins pieces, earliest first, to an earlier piece that
ended before they began:

- by **3-D continuity** when the gap is at most :data:`CONTINUITY_FRAMES`: the new
  piece's first centroid within ``0.5 + 0.05 * gap`` body sizes of the old piece's last;
- by **body proportions** otherwise (the person came back): the median lengths of the
  skeleton's segments (:func:`mvfactor.skeletons.skeleton_for`) agree within
  :data:`PROPORTION_TOLERANCE` (relative, median over segments), and the best
  candidate is clearly better (by 1.5 times) than the next. Without a known skeleton,
  or without a clear match, the returning person gets a new number.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["CONTINUITY_FRAMES", "PROPORTION_TOLERANCE", "Piece", "join_pieces"]

FloatArray = NDArray[np.float64]

#: Gaps of at most this many frames are bridged by 3-D continuity.
CONTINUITY_FRAMES = 30

#: Largest median relative difference of segment lengths of one person.
PROPORTION_TOLERANCE = 0.04


@dataclass
class Piece:
    """One person followed without a break (in the per-frame association's sense)."""

    first: int
    last: int
    first_centroid: FloatArray
    last_centroid: FloatArray
    size: float
    lengths: list[FloatArray] = field(default_factory=list)

    def proportions(self) -> FloatArray | None:
        """Median segment lengths over the frames, or None without any."""
        if not self.lengths:
            return None
        stacked = np.stack(self.lengths)
        if np.isnan(stacked).all():
            return None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a bone never seen: NaN
            return np.asarray(np.nanmedian(stacked, axis=0), dtype=np.float64)


def _difference(a: FloatArray | None, b: FloatArray | None) -> float:
    if a is None or b is None:
        return float("inf")
    both = np.isfinite(a) & np.isfinite(b) & (a > 0)
    if both.sum() < 3:
        return float("inf")
    return float(np.median(np.abs(a[both] - b[both]) / a[both]))


def join_pieces(pieces: list[Piece]) -> list[int]:
    """Return, for each piece, the index of the person it belongs to (the earliest piece).

    Parameters
    ----------
    pieces : list of Piece
        In order of their first frame.
    """
    owner = list(range(len(pieces)))
    ends: dict[int, Piece] = {}  # person -> their latest piece
    for index, piece in enumerate(pieces):
        free = [(p, last) for p, last in ends.items() if last.last < piece.first]
        chosen = None
        near = []
        for person, last in free:
            gap = piece.first - last.last
            if gap <= CONTINUITY_FRAMES:
                distance = float(np.linalg.norm(piece.first_centroid - last.last_centroid))
                if distance <= (0.5 + 0.05 * gap) * max(last.size, piece.size):
                    near.append((distance, person))
        if near:
            chosen = min(near)[1]
        else:
            mine = piece.proportions()
            scores = sorted(
                (_difference(_proportions_of(pieces, owner, p), mine), p) for p, _ in free
            )
            clear = len(scores) == 1 or (len(scores) > 1 and scores[1][0] > 1.5 * scores[0][0])
            if scores and scores[0][0] <= PROPORTION_TOLERANCE and clear:
                chosen = scores[0][1]
        person = index if chosen is None else chosen
        owner[index] = person
        ends[person] = piece
    return owner


def _proportions_of(pieces: list[Piece], owner: list[int], person: int) -> FloatArray | None:
    lengths = [
        length
        for piece, who in zip(pieces, owner, strict=False)
        if who == person
        for length in piece.lengths
    ]
    return Piece(0, 0, np.zeros(3), np.zeros(3), 0.0, lengths).proportions()
