"""Bundle adjustment of pinhole cameras and 3-D points: robust, weighted Levenberg-Marquardt.

:func:`bundle_adjust` refines the rotations, translations, focal lengths (per camera, or
one shared; or none, with known intrinsics held fixed), optionally principal points and
distortion, and the 3-D points, with
a Huber loss on the reprojection error in pixels and residuals weighted by the detection
confidence. Optionally the body itself adds a constraint: the distance between the two
ends of each bone stays the same over the recording (one unknown length per bone).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor import progress
from mvfactor.calibration.pinhole import (
    AUTO,
    Intrinsics,
    PinholeParameters,
    observation_jacobian,
    rotate,
)
from mvfactor.errors import FactorizationError

__all__ = [
    "HUBER_PX",
    "PRINCIPAL_PRIOR_PX",
    "BundleResult",
    "bundle_adjust",
    "huber_weights",
    "scatter",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

#: Huber threshold of the reprojection error, pixels.
HUBER_PX = 4.0
#: Estimated principal points have a Gaussian prior of this standard deviation (pixels)
#: about their start, the image centre: lenses put them within a few dozen pixels of it,
#: and the detections of one subject determine them poorly (they trade off against the
#: camera's rotation).
PRINCIPAL_PRIOR_PX = 20.0


@dataclass(frozen=True, eq=False)
class BundleResult:
    """What :func:`bundle_adjust` returns.

    Attributes
    ----------
    cameras : PinholeParameters
    points : (n, 3) array
        The refined points (NaN where not adjusted).
    bone_lengths : (n_bones,) array or None
    cost : float
        Final value of the robust cost (half the sum of the robust squared residuals).
    rms_px : float
        RMS reprojection error of the observations, pixels.
    n_iterations : int
        Accepted Levenberg-Marquardt steps.
    converged : bool
        True only when the adjustment stopped at a minimum (a step lowered the cost by
        less than the tolerance, or no step lowered it) before ``max_iterations``; the cap
        reached, or normal equations too singular to solve, are never "converged".
    max_iterations : int
        The cap on the accepted steps.
    stop : str
        Why it stopped: ``"tolerance"`` (the last step lowered the cost by less than the
        tolerance), ``"no descent"`` (no step lowers the cost: a minimum to numerical
        precision), ``"singular"`` (the damped normal equations could not be solved) or
        ``"max_iterations"``.
    last_decrease : float
        The relative decrease of the cost by the last accepted step (NaN if none): how
        far from a minimum an adjustment stopped by its cap still was.

    """

    cameras: PinholeParameters
    points: FloatArray
    bone_lengths: FloatArray | None
    cost: float
    rms_px: float
    n_iterations: int
    converged: bool
    max_iterations: int = 0
    stop: str = "max_iterations"
    last_decrease: float = float("nan")


def bundle_adjust(
    start: PinholeParameters,
    points: FloatArray,
    xy: FloatArray,
    weights: FloatArray,
    intrinsics: Intrinsics,
    *,
    bones: tuple[tuple[int, int], ...] = (),
    bone_weight: float = 1.0,
    huber_px: float = HUBER_PX,
    bias_px: float | None = None,
    principal_prior_px: float = PRINCIPAL_PRIOR_PX,
    principal_centre: FloatArray | None = None,
    max_iterations: int = 100,
    tolerance: float = 1e-9,
    description: str = "bundle adjustment",
) -> BundleResult:
    r"""Refine pinhole cameras and points jointly: robust, weighted Levenberg-Marquardt.

    Minimises ``sum c * rho(|e|)`` over the observations, ``e`` the reprojection error in
    pixels, ``c`` the observation's weight and ``rho`` Huber's function with threshold
    ``huber_px`` (by iteratively reweighted Gauss-Newton steps), plus, with ``bones``,
    ``sum (bone_weight * f / Z * (|X_a(t) - X_b(t)| - L_ab))^2`` over the frames: a bone's
    length error in pixels at the body's distance. Each step solves the normal equations
    by the Schur complement on the cameras (and bone lengths), the points eliminated
    frame by frame -- the classical sparse bundle adjustment (Triggs et al., "Bundle
    adjustment -- a modern synthesis", 2000) -- so a step costs time linear in the
    number of frames. Rotations are updated multiplicatively, ``R <- exp([w]x) R``.

    Parameters
    ----------
    start : PinholeParameters
        The starting cameras.
    points : (n_frames, n_points, 3) array
        The starting points, NaN where unknown (those are not adjusted).
    xy : (F, n_frames, n_points, 2) array
        The observations, pixels, NaN where not seen.
    weights : (F, n_frames, n_points) array
        Weight of each observation (its confidence); 0 leaves it out.
    intrinsics : Intrinsics
        Which intrinsics to estimate.
    bones : tuple of (int, int)
        Pairs of point indices whose distance stays constant over the frames.
    bone_weight : float
        Weight of a bone-length residual relative to a reprojection residual.
    huber_px : float
        Huber threshold of the reprojection error, pixels.
    principal_prior_px : float
        Standard deviation of the prior of estimated principal points about
        ``principal_centre``, pixels; the prior weighs like one observation per camera at
        the Huber scale.
    principal_centre : (F, 2) array, optional
        The prior's centre; default the start's principal points.
    bias_px : float, optional
        Estimate a constant offset per camera and point (see
        :attr:`Intrinsics.keypoint_offsets_px`) with a Gaussian prior of this standard
        deviation, pixels.
    max_iterations : int
        Cap on the accepted steps.
    tolerance : float
        Stop when a step lowers the cost by less than this fraction.
    description : str
        What the progress bar (:mod:`mvfactor.progress`) calls this step.

    Returns
    -------
    BundleResult
        Points seen by fewer than two views (with weight > 0) are NaN.

    """
    observations = _observations(points, xy, weights)
    layout = _layout(intrinsics, observations, bones, bias_px, huber_px, principal_prior_px)
    problem = _problem(start, points, observations, layout, bone_weight, huber_px,
                       principal_centre)  # fmt: skip
    state = problem.state(
        start.rotations.copy(), start.translations.copy(), problem.intr_start,
        problem.lengths_start, problem.points_start, np.zeros(layout.n_bias),
    )  # fmt: skip
    if not np.isfinite(state.cost):
        raise FactorizationError("The starting cameras do not see every point in front of them.")
    state, iterations, stop, decrease = _levenberg_marquardt(
        problem, state, max_iterations, tolerance, description
    )
    refined = np.where(observations.active[..., None], state.pts, np.nan)
    rms = float(np.sqrt(np.mean(np.sum(state.image**2, axis=1))))
    return BundleResult(
        cameras=state.cams,
        points=refined,
        bone_lengths=state.lengths if layout.n_bones else None,
        cost=state.cost,
        rms_px=rms,
        n_iterations=iterations,
        converged=stop in ("tolerance", "no descent"),
        max_iterations=max_iterations,
        stop=stop,
        last_decrease=decrease,
    )


@dataclass(frozen=True, eq=False)
class _Observations:
    """The observations the adjustment fits: m of them, each seen and its point active.

    ``view``, ``frame``, ``point`` (m,) index them; ``target`` (m, 2) their pixels,
    ``confidence`` (m,) their weights; ``active`` (n_frames, n_points): the points adjusted
    (seen by two views with weight > 0 and with a finite start).
    """

    view: IntArray
    frame: IntArray
    point: IntArray
    target: FloatArray
    confidence: FloatArray
    active: BoolArray
    n_views: int
    n_frames: int
    n_points: int


def _observations(points: FloatArray, xy: FloatArray, weights: FloatArray) -> _Observations:
    """Select the observations of the points two views see (see :func:`bundle_adjust`)."""
    n_views, n_frames, n_points = weights.shape
    observed = (weights > 0) & np.isfinite(xy[..., 0])
    active = (np.count_nonzero(observed, axis=0) >= 2) & np.isfinite(points[..., 0])
    observed &= active[None]
    view, frame, point = np.nonzero(observed)
    if view.size == 0:
        raise FactorizationError("No point is seen by two views: nothing to calibrate on.")
    return _Observations(
        view, frame, point, xy[view, frame, point], weights[view, frame, point], active,
        n_views, n_frames, n_points,
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class _Layout:
    """The camera-side parameter vector: its blocks, and the columns of each observation.

    In order: 6 per camera (rotation increment ``w``, translation ``t``); ``n_intr`` per
    group of cameras (one group when the intrinsics are shared): log f, the principal
    point (``n_pp`` = 2 or 0), the distortion ``terms``, aspect and skew (as asked; none
    with known intrinsics); one length per bone of ``bone_pairs``; with keypoint offsets,
    2 per camera and point (``n_bias``). ``cam_cols`` (m, k): each observation's columns.
    The priors, in the data term's units (pixels squared at the Huber scale): ``bias_weight``
    of the keypoint offsets, ``pp_weight`` of the principal points (columns ``pp_columns``).
    """

    terms: list[int]
    aspect: bool
    skew: bool
    n_pp: int
    n_dist: int
    n_intr: int
    aspect_col: int | None
    skew_col: int | None
    n_groups: int
    group: IntArray
    offset_intr: int
    offset_bones: int
    offset_bias: int
    n_c: int
    bone_pairs: list[tuple[int, int]]
    n_bones: int
    n_bias: int
    bias_weight: float
    pp_weight: float
    pp_columns: IntArray
    cam_cols: IntArray


def _layout(
    intrinsics: Intrinsics,
    obs: _Observations,
    bones: tuple[tuple[int, int], ...],
    bias_px: float | None,
    huber_px: float,
    principal_prior_px: float,
) -> _Layout:
    """Lay out the camera-side parameters of :func:`bundle_adjust` (see :class:`_Layout`)."""
    n_views, n_points, active = obs.n_views, obs.n_points, obs.active
    view, point = obs.view, obs.point
    terms = list(intrinsics.terms)  # "auto" is the self-calibration's, not ours
    if intrinsics.principal_point == AUTO:
        raise ValueError("principal_point='auto' is chosen by self_calibrate, not here")
    n_pp = 2 if intrinsics.principal_point else 0
    n_dist = len(terms)
    n_intr = (
        0
        if intrinsics.fixed
        else 1 + n_pp + n_dist + int(intrinsics.aspect) + int(intrinsics.skew)
    )
    aspect_col = 1 + n_pp + n_dist if intrinsics.aspect else None
    skew_col = 1 + n_pp + n_dist + int(intrinsics.aspect) if intrinsics.skew else None
    n_groups = 1 if intrinsics.shared else n_views
    group = np.zeros(n_views, dtype=np.intp) if intrinsics.shared else np.arange(n_views)
    offset_intr = 6 * n_views
    offset_bones = offset_intr + n_intr * n_groups
    bone_pairs = [
        (a, b) for a, b in bones if np.count_nonzero(active[:, a] & active[:, b]) >= 2 and a != b
    ]
    n_bones = len(bone_pairs)
    offset_bias = offset_bones + n_bones
    n_bias = 2 * n_views * n_points if bias_px else 0
    # camera-side columns of each observation: its extrinsics, then its intrinsics
    cam_cols = np.concatenate(
        [
            view[:, None] * 6 + np.arange(6),
            offset_intr + group[view][:, None] * n_intr + np.arange(n_intr),
        ]
        + (
            [offset_bias + 2 * (view * n_points + point)[:, None] + np.arange(2)] if n_bias else []
        ),
        axis=1,
    )
    return _Layout(
        terms=terms,
        aspect=intrinsics.aspect,
        skew=intrinsics.skew,
        n_pp=n_pp,
        n_dist=n_dist,
        n_intr=n_intr,
        aspect_col=aspect_col,
        skew_col=skew_col,
        n_groups=n_groups,
        group=group,
        offset_intr=offset_intr,
        offset_bones=offset_bones,
        offset_bias=offset_bias,
        n_c=offset_bias + n_bias,
        bone_pairs=bone_pairs,
        n_bones=n_bones,
        n_bias=n_bias,
        bias_weight=(huber_px / bias_px) ** 2 if bias_px else 0.0,
        pp_weight=(huber_px / principal_prior_px) ** 2 if n_pp else 0.0,
        pp_columns=(
            offset_intr + np.arange(n_groups)[:, None] * n_intr + 1 + np.arange(n_pp)
        ).ravel(),
        cam_cols=cam_cols,
    )


@dataclass(frozen=True, eq=False)
class _State:
    """One point of the Levenberg-Marquardt iteration and its residuals.

    The parameters: ``rotations`` (F, 3, 3), ``translations`` (F, 3), ``intr``
    (n_groups, n_intr), bone ``lengths`` (n_bones,), points ``pts`` (n_frames, n_points, 3;
    0 where not adjusted) and keypoint offsets ``bias`` (n_bias,); ``cams`` the cameras
    they make, ``image`` (m, 2) the reprojection errors, pixels, ``bone`` (n_frames,
    n_bones) the bone residuals, ``cost`` the robust cost.
    """

    rotations: FloatArray
    translations: FloatArray
    intr: FloatArray
    lengths: FloatArray
    pts: FloatArray
    bias: FloatArray
    cams: PinholeParameters
    image: FloatArray
    bone: FloatArray
    cost: float


@dataclass(frozen=True, eq=False)
class _Problem:
    """What stays fixed during :func:`bundle_adjust`: the data, the layout, the start.

    ``pair_active`` (n_frames, n_bones): the frames where both ends of a bone are adjusted;
    ``bone_scale`` (n_bones,): a bone's relative length error in pixels of its length at
    the body's distance (``bone_weight * f / Z * L``); ``principal_start`` (n_groups, n_pp):
    the centre of the principal points' prior; ``fixed_principal`` and ``fixed_distortion``:
    the start's, for what is not estimated. ``intr_start``, ``lengths_start`` and
    ``points_start`` are the first iterate's.
    """

    obs: _Observations
    layout: _Layout
    start: PinholeParameters
    fixed_principal: FloatArray
    fixed_distortion: FloatArray
    huber_px: float
    pair_active: BoolArray
    bone_scale: FloatArray
    principal_start: FloatArray
    intr_start: FloatArray
    lengths_start: FloatArray
    points_start: FloatArray

    def cameras_of(
        self, rot: FloatArray, trans: FloatArray, values: FloatArray
    ) -> PinholeParameters:
        """Return the cameras of poses ``rot``, ``trans`` and intrinsics ``values``."""
        start, lay = self.start, self.layout
        if not lay.n_intr:  # known intrinsics: the start's
            return PinholeParameters(
                rot,
                trans,
                start.focal,
                start.principal,
                start.distortion,
                start.aspect,
                start.skew,
            )
        per_view = values[lay.group]
        principal = per_view[:, 1:3] if lay.n_pp else self.fixed_principal
        distortion = self.fixed_distortion.copy()  # the coefficients not estimated stay
        distortion[:, lay.terms] = per_view[:, 1 + lay.n_pp : 1 + lay.n_pp + lay.n_dist]
        aspect = start.aspect if lay.aspect_col is None else per_view[:, lay.aspect_col]
        skew = start.skew if lay.skew_col is None else per_view[:, lay.skew_col]
        return PinholeParameters(
            rot, trans, np.exp(per_view[:, 0]), principal, distortion, aspect, skew
        )

    def errors(
        self, cams: PinholeParameters, x: FloatArray, bone_length: FloatArray, bias: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Return the reprojection errors (m, 2), pixels, and the bone residuals."""
        obs, lay = self.obs, self.layout
        image = cams.project(x[obs.frame, obs.point], obs.view) - obs.target
        if lay.n_bias:
            image = image + bias.reshape(obs.n_views, obs.n_points, 2)[obs.view, obs.point]
        if not lay.n_bones:
            return image, np.zeros((obs.n_frames, 0))
        a_idx = [a for a, _ in lay.bone_pairs]
        b_idx = [b for _, b in lay.bone_pairs]
        span = np.linalg.norm(x[:, a_idx] - x[:, b_idx], axis=-1)
        return image, np.where(self.pair_active, self.bone_scale * (span / bone_length - 1.0), 0.0)

    def robust_cost(
        self, image: FloatArray, bone: FloatArray, bias: FloatArray, values: FloatArray
    ) -> float:
        """Half the sum of Huber's rho of the errors, the bone residuals and the priors."""
        lay, huber_px = self.layout, self.huber_px
        distance = np.sqrt(np.sum(image**2, axis=1))
        rho = np.where(
            distance <= huber_px, 0.5 * distance**2, huber_px * (distance - 0.5 * huber_px)
        )
        value = float(np.sum(self.obs.confidence * rho)) + 0.5 * float(np.sum(bone**2))
        if lay.n_bias:
            value += 0.5 * lay.bias_weight * float(np.sum(bias**2))
        if lay.n_pp:
            drift = values[:, 1 : 1 + lay.n_pp] - self.principal_start
            value += 0.5 * lay.pp_weight * float(np.sum(drift**2))
        return value if np.isfinite(value) else np.inf

    def state(
        self,
        rotations: FloatArray,
        translations: FloatArray,
        intr: FloatArray,
        lengths: FloatArray,
        pts: FloatArray,
        bias: FloatArray,
    ) -> _State:
        """Return the iterate of these parameters, with its cameras, residuals and cost."""
        cams = self.cameras_of(rotations, translations, intr)
        image, bone = self.errors(cams, pts, lengths, bias)
        cost = self.robust_cost(image, bone, bias, intr)
        return _State(rotations, translations, intr, lengths, pts, bias, cams, image, bone, cost)


def _problem(
    start: PinholeParameters,
    points: FloatArray,
    obs: _Observations,
    lay: _Layout,
    bone_weight: float,
    huber_px: float,
    principal_centre: FloatArray | None,
) -> _Problem:
    """Return the fixed part of the adjustment, with its first iterate's parameters."""
    n_pp, n_dist, n_groups = lay.n_pp, lay.n_dist, lay.n_groups
    intr = np.zeros((n_groups, lay.n_intr))
    firsts = _first_of_group(lay.group, n_groups)
    if lay.n_intr:
        intr[:, 0] = np.log(start.focal[firsts])
    if n_pp:
        intr[:, 1:3] = start.principal[firsts]
    intr[:, 1 + n_pp : 1 + n_pp + n_dist] = start.distortion[firsts][:, lay.terms]
    if lay.aspect_col is not None:
        intr[:, lay.aspect_col] = start.aspect[firsts]
    if lay.skew_col is not None:
        intr[:, lay.skew_col] = start.skew[firsts]
    active = obs.active
    pts = np.where(active[..., None], points, 0.0)
    pair_active = (
        np.stack([active[:, a] & active[:, b] for a, b in lay.bone_pairs], axis=1)
        if lay.n_bones
        else np.zeros((obs.n_frames, 0), dtype=bool)
    )
    lengths = np.array(
        [
            np.median(np.linalg.norm(pts[m, a] - pts[m, b], axis=-1))
            for (a, b), m in zip(lay.bone_pairs, pair_active.T, strict=True)
        ]
    )
    # a bone's relative length error, in pixels of its length at the body's distance
    pixels_per_unit = float(np.median(start.focal / start.translations[:, 2]))
    principal_start = (
        intr[:, 1 : 1 + n_pp].copy()
        if principal_centre is None
        else np.asarray(principal_centre, dtype=np.float64)[firsts]
    )
    return _Problem(
        obs, lay, start, start.principal.copy(), start.distortion.copy(), huber_px,
        pair_active, bone_weight * pixels_per_unit * lengths, principal_start, intr, lengths,
        pts,
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class _NormalEquations:
    """The weighted Gauss-Newton normal equations at one iterate, blocked for the Schur step.

    ``u`` (n_c, n_c) and ``g_c`` (n_c,): the camera-side matrix and gradient; per frame,
    ``w_full`` (n_frames, n_c, 3 n_points), ``v_full`` (n_frames, 3 n_points, 3 n_points)
    and ``g_p`` (n_frames, 3 n_points): the camera-point and point blocks and the points'
    gradient; ``u_diag``, ``v_diag`` the diagonals the damping scales; ``inactive``
    (n_frames, 3 n_points): the coordinates of points not adjusted.
    """

    u: FloatArray
    g_c: FloatArray
    w_full: FloatArray
    v_full: FloatArray
    g_p: FloatArray
    u_diag: FloatArray
    v_diag: FloatArray
    inactive: BoolArray


def _normal_equations(problem: _Problem, state: _State) -> _NormalEquations:
    """Build the normal equations of the IRLS step at ``state`` (Huber weights, priors, bones)."""
    obs, lay = problem.obs, problem.layout
    view, frame, slot = obs.view, obs.frame, obs.point  # slot: the point within its frame
    n_frames, n_c, cam_cols = obs.n_frames, lay.n_c, lay.cam_cols
    block = 3 * obs.n_points
    image = state.image
    # IRLS weight of each observation's squared error
    w = obs.confidence * huber_weights(image, problem.huber_px)
    jc, jp = observation_jacobian(
        state.cams,
        state.pts[frame, slot],
        view,
        lay.n_pp,
        tuple(lay.terms),
        lay.aspect,
        lay.skew,
    )
    jc = jc[:, :, : 6 + lay.n_intr]  # known intrinsics: the poses' columns only
    if lay.n_bias:
        jc = np.concatenate([jc, np.broadcast_to(np.eye(2), (len(view), 2, 2))], axis=2)
    # normal equations, weighted
    wjc = jc * w[:, None, None]
    wjp = jp * w[:, None, None]
    u_values = np.einsum("mki,mkj->mij", wjc, jc)
    pair = (cam_cols[:, :, None] * n_c + cam_cols[:, None, :]).ravel()
    u = scatter(pair, u_values.ravel(), size=n_c * n_c).reshape(n_c, n_c)
    g_c = scatter(cam_cols.ravel(), np.einsum("mki,mk->mi", wjc, image).ravel(), size=n_c)
    point_cols = 3 * slot[:, None] + np.arange(3)  # within the frame's block
    w_values = np.einsum("mki,mkj->mij", wjc, jp)  # (m, n_local, 3)
    w_index = (frame[:, None, None] * n_c + cam_cols[:, :, None]) * block + point_cols[:, None, :]
    w_full = scatter(w_index.ravel(), w_values.ravel(), size=n_frames * n_c * block).reshape(
        n_frames, n_c, block
    )
    v_values = np.einsum("mki,mkj->mij", wjp, jp)
    v_index = (frame[:, None, None] * block + point_cols[:, :, None]) * block + point_cols[
        :, None, :
    ]
    v_full = scatter(v_index.ravel(), v_values.ravel(), size=n_frames * block * block).reshape(
        n_frames, block, block
    )
    g_p = scatter(
        (frame[:, None] * block + point_cols).ravel(),
        np.einsum("mki,mk->mi", wjp, image).ravel(),
        size=n_frames * block,
    ).reshape(n_frames, block)
    if lay.n_bones:
        _add_bones(
            u,
            g_c,
            w_full,
            v_full,
            g_p,
            state.pts,
            state.bone,
            problem.pair_active,
            lay.bone_pairs,
            problem.bone_scale,
            state.lengths,
            lay.offset_bones,
        )
    if lay.n_bias:  # the prior b ~ N(0, bias_px^2) of the per-camera keypoint offsets
        index = np.arange(lay.offset_bias, n_c)
        u[index, index] += lay.bias_weight
        g_c[lay.offset_bias :] += lay.bias_weight * state.bias
    if lay.n_pp:  # the prior c ~ N(c_start, principal_prior_px^2) of the principal points
        u[lay.pp_columns, lay.pp_columns] += lay.pp_weight
        drift = (state.intr[:, 1 : 1 + lay.n_pp] - problem.principal_start).ravel()
        g_c[lay.pp_columns] += lay.pp_weight * drift
    inactive = np.repeat(~obs.active, 3, axis=1)  # (n_frames, block)
    v_diag = np.diagonal(v_full, axis1=1, axis2=2).copy()
    u_diag = np.diagonal(u).copy()
    return _NormalEquations(u, g_c, w_full, v_full, g_p, u_diag, v_diag, inactive)


def _levenberg_marquardt(
    problem: _Problem, state: _State, max_iterations: int, tolerance: float, description: str
) -> tuple[_State, int, str, float]:
    """Iterate damped Gauss-Newton steps from ``state``.

    Each iteration tries the step of the current damping and raises the damping tenfold
    until a step lowers the cost (or the damping passes 1e12); an accepted step lowers it
    tenfold for the next. Returns the last iterate, the accepted steps, why it stopped
    (see :attr:`BundleResult.stop`) and the last relative decrease of the cost.
    """
    damping = 1e-4
    stop = "max_iterations"
    iterations = 0
    decrease = float("nan")
    with progress.task(description, total=max_iterations, unit="iterations") as bar:
        while iterations < max_iterations:
            normal = _normal_equations(problem, state)
            new, damping, solved = _descent_step(problem, state, normal, damping)
            if new is None:
                # solvable steps that all raise the cost: a minimum to numerical precision;
                # never a solvable system: the data do not determine the parameters
                stop = "no descent" if solved else "singular"
                break
            iterations += 1
            bar.advance()
            decrease = (state.cost - new.cost) / max(state.cost, 1e-300)
            state = new
            damping = max(damping / 10.0, 1e-9)
            if decrease < tolerance:
                stop = "tolerance"
                break
    if iterations >= max_iterations:
        stop = "max_iterations"  # even if the last step happened to be small
    return state, iterations, stop, decrease


def _descent_step(
    problem: _Problem, state: _State, normal: _NormalEquations, damping: float
) -> tuple[_State | None, float, bool]:
    """Return the first damped step that lowers the cost, its damping, and whether solved.

    The damping rises tenfold from ``damping`` until a step lowers the cost; the step is
    None when none does before 1e12. ``solved``: whether any damping gave a solvable
    system (if not, the data do not determine the parameters).
    """
    lay, obs = problem.layout, problem.obs
    n_views = obs.n_views
    solved = False
    while True:
        step = _schur_step(
            normal.u, normal.g_c, normal.w_full, normal.v_full, normal.g_p, normal.u_diag,
            normal.v_diag, normal.inactive, damping, not lay.n_bones,
        )  # fmt: skip
        if step is None:
            damping *= 10.0
            if damping > 1e12:
                return None, damping, solved
            continue
        solved = True
        d_c, d_p = step
        new = problem.state(
            rotate(state.rotations, d_c[: 6 * n_views].reshape(n_views, 6)[:, :3]),
            state.translations + d_c[: 6 * n_views].reshape(n_views, 6)[:, 3:],
            state.intr + d_c[lay.offset_intr : lay.offset_bones].reshape(lay.n_groups, lay.n_intr),
            state.lengths + d_c[lay.offset_bones : lay.offset_bias],
            state.pts + d_p.reshape(obs.n_frames, obs.n_points, 3),
            state.bias + d_c[lay.offset_bias :],
        )
        if new.cost < state.cost:
            return new, damping, solved
        damping *= 10.0
        if damping > 1e12:
            return None, damping, solved


def huber_weights(error: FloatArray, huber_px: float) -> FloatArray:
    """Return each 2-D error's (m, 2) IRLS weight under a Huber loss of ``huber_px``.

    1 within the threshold, ``huber_px / |error|`` beyond it.
    """
    distance = np.sqrt(np.sum(error**2, axis=1))
    with np.errstate(divide="ignore"):
        return np.where(distance <= huber_px, 1.0, huber_px / np.maximum(distance, 1e-300))


def scatter(index: IntArray, values: FloatArray, size: int) -> FloatArray:
    """Sum ``values`` into a vector of length ``size`` at ``index`` (np.bincount)."""
    return np.bincount(index, values, minlength=size).astype(np.float64, copy=False)


def _first_of_group(group: IntArray, n_groups: int) -> IntArray:
    """Return the first camera of each intrinsics group."""
    return np.array([int(np.flatnonzero(group == g)[0]) for g in range(n_groups)])


def _add_bones(
    u: FloatArray,
    g_c: FloatArray,
    w_full: FloatArray,
    v_full: FloatArray,
    g_p: FloatArray,
    pts: FloatArray,
    bone: FloatArray,
    pair_active: BoolArray,
    bone_pairs: list[tuple[int, int]],
    bone_scale: FloatArray,
    lengths: FloatArray,
    offset_bones: int,
) -> None:
    """Add the terms of the bone residuals ``s_b (|X_a - X_b| / L_b - 1)``, in place."""
    for index, (a, b) in enumerate(bone_pairs):
        on = pair_active[:, index]
        delta = pts[:, a] - pts[:, b]
        span = np.maximum(np.linalg.norm(delta, axis=1), 1e-300)
        gain = np.where(on, bone_scale[index] / lengths[index], 0.0)
        grad = gain[:, None] * delta / span[:, None]  # d residual / d X_a; minus for X_b
        d_length = -gain * span / lengths[index]  # d residual / d L_b
        outer = np.einsum("ti,tj->tij", grad, grad)
        sa, sb = slice(3 * a, 3 * a + 3), slice(3 * b, 3 * b + 3)
        v_full[:, sa, sa] += outer
        v_full[:, sb, sb] += outer
        v_full[:, sa, sb] -= outer
        v_full[:, sb, sa] -= outer
        col = offset_bones + index
        u[col, col] += float(np.sum(d_length**2))
        w_full[:, col, sa] += d_length[:, None] * grad
        w_full[:, col, sb] -= d_length[:, None] * grad
        residual = bone[:, index]
        g_c[col] += float(np.sum(d_length * residual))
        g_p[:, sa] += grad * residual[:, None]
        g_p[:, sb] -= grad * residual[:, None]


def _schur_step(
    u: FloatArray,
    g_c: FloatArray,
    w_full: FloatArray,
    v_full: FloatArray,
    g_p: FloatArray,
    u_diag: FloatArray,
    v_diag: FloatArray,
    inactive: BoolArray,
    damping: float,
    point_blocks: bool = False,
) -> tuple[FloatArray, FloatArray] | None:
    """Solve the damped normal equations for (d_cameras, d_points); None if singular.

    ``point_blocks``: V is block diagonal point by point (no bone couples two points), so
    it is inverted by 3 x 3 blocks rather than frame by frame.
    """
    n_frames, block = g_p.shape
    u_damped = u + np.diag(damping * u_diag + 1e-12 * (1.0 + u_diag))
    v_damped = v_full.copy()
    index = np.arange(block)
    v_damped[:, index, index] += damping * v_diag + 1e-12 * (1.0 + v_diag)
    v_damped[:, index, index] += inactive  # frozen points: identity, zero gradient
    g_frozen = np.where(inactive, 0.0, g_p)
    w_frozen = np.where(inactive[:, None, :], 0.0, w_full)
    try:
        # V^-1 [W^T | g_p] frame by frame
        rhs = np.concatenate([np.swapaxes(w_frozen, 1, 2), g_frozen[..., None]], axis=2)
        if point_blocks:
            n_points = block // 3
            index = np.arange(n_points)
            blocks = v_damped.reshape(n_frames, n_points, 3, n_points, 3)[:, index, :, index, :]
            blocks = np.swapaxes(blocks, 0, 1)  # (n_frames, n_points, 3, 3)
            per_point = rhs.reshape(n_frames, n_points, 3, -1)
            solved = np.linalg.solve(blocks, per_point).reshape(rhs.shape)
        else:
            solved = np.linalg.solve(v_damped, rhs)
        v_inv_wt, v_inv_g = solved[..., :-1], solved[..., -1]
        schur = u_damped - np.einsum("tcp,tpd->cd", w_frozen, v_inv_wt)
        rhs_c = g_c - np.einsum("tcp,tp->c", w_frozen, v_inv_g)
        d_c = -np.linalg.solve(schur, rhs_c)
    except np.linalg.LinAlgError:
        return None
    d_p = -(v_inv_g + np.einsum("tpc,c->tp", v_inv_wt, d_c))
    d_p[inactive] = 0.0
    if not (np.isfinite(d_c).all() and np.isfinite(d_p).all()):
        return None
    return d_c, d_p.reshape(-1)
