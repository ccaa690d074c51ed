"""Simulated lab recordings whose cameras started at other instants, or run at other rates.

For testing and measuring :mod:`mvfactor.sync`: the same lab of
:func:`~mvfactor.simulation.simulate_lab`, once with synchronised cameras and once
with each camera's frames taken at its own instants (moved here from
``mvfactor.sync._lab``, which still re-exports it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from mvfactor.simulation.body import POINT_INDEX
from mvfactor.simulation.lab import LabSimulation, simulate_lab
from mvfactor.simulation.script import lab_trajectories

__all__ = ["unsynchronised_lab"]


def unsynchronised_lab(
    delays_frames: Sequence[float],
    *,
    n_frames: int = 300,
    fps: float = 50.0,
    seed: int = 0,
    start_time: float = 0.0,
    n_points: int = 47,
    rates: Sequence[float] | None = None,
    **options: object,
) -> tuple[LabSimulation, LabSimulation]:
    """Simulate the same lab recorded by synchronised cameras and by cameras started late.

    Camera ``v``'s frame ``k`` is taken at ``(k + delays_frames[v]) / fps`` seconds (its
    ``--frame-offset`` is ``delays_frames[v]``); noise, gaps and outliers are the same in
    both recordings. With ``rates`` (Hz, one per camera), camera ``v``'s frame ``k`` is
    taken at ``start_time + delays_frames[v] / fps + k / rates[v]`` instead: a clock
    that drifts against the others (``fps`` stays the nominal rate of all).

    Returns
    -------
    (synchronised, delayed) : the :func:`~mvfactor.simulation.simulate_lab` result and
        a copy whose tracks (and clean pixels) are those of the delayed cameras.
    """
    n_views = len(delays_frames)
    lab = simulate_lab(
        n_views=n_views,
        n_frames=n_frames,
        fps=fps,
        seed=seed,
        n_points=n_points,
        start_time=start_time,
        **options,  # type: ignore[arg-type]
    )
    height = float(options.get("height", 1.7))  # type: ignore[arg-type]
    xy = lab.tracks.xy.copy()
    clean = lab.clean_xy.copy()
    damage = lab.tracks.xy - lab.clean_xy
    for v, delay in enumerate(delays_frames):
        rate = fps if rates is None else float(rates[v])
        if delay == 0 and rate == fps:
            continue
        start = start_time + float(delay) / fps
        points = lab_trajectories(n_frames, rate, n_points, height, start)
        if delay != 0:
            # lab_trajectories puts its first pelvis above the origin: undo that, relative to
            # the synchronised recording's first frame, with a two-sample call (t0, start).
            pair = lab_trajectories(2, 1.0 / (start - start_time), n_points, height, start_time)
            points[..., :2] += pair[1, POINT_INDEX["pelvis"], :2]
        clean[v] = lab.cameras[v].project(points)
        xy[v] = clean[v] + damage[v]
    delayed = replace(lab, tracks=replace(lab.tracks, xy=xy), clean_xy=clean)
    return lab, delayed
