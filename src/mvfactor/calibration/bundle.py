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
    n_views, n_frames, n_points = weights.shape
    observed = (weights > 0) & np.isfinite(xy[..., 0])
    active = (np.count_nonzero(observed, axis=0) >= 2) & np.isfinite(points[..., 0])
    observed &= active[None]
    view, frame, point = np.nonzero(observed)
    if view.size == 0:
        raise FactorizationError("No point is seen by two views: nothing to calibrate on.")
    target = xy[view, frame, point]
    confidence = weights[view, frame, point]
    slot = point  # index of the point within its frame block

    terms = list(intrinsics.terms)  # "auto" is the self-calibration's, not ours
    if intrinsics.principal_point == AUTO:
        raise ValueError("principal_point='auto' is chosen by self_calibrate, not here")
    n_pp = 2 if intrinsics.principal_point else 0
    n_dist = len(terms)
    # per group: log f, principal point, distortion terms, aspect, skew (as asked); none
    # with known intrinsics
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
    bias_weight = (huber_px / bias_px) ** 2 if bias_px else 0.0  # data-term units
    n_c = offset_bias + n_bias
    block = 3 * n_points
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

    rotations = start.rotations.copy()
    translations = start.translations.copy()
    intr = np.zeros((n_groups, n_intr))
    if n_intr:
        intr[:, 0] = np.log(start.focal[_first_of_group(group, n_groups)])
    if n_pp:
        intr[:, 1:3] = start.principal[_first_of_group(group, n_groups)]
    firsts = _first_of_group(group, n_groups)
    intr[:, 1 + n_pp : 1 + n_pp + n_dist] = start.distortion[firsts][:, terms]
    if aspect_col is not None:
        intr[:, aspect_col] = start.aspect[firsts]
    if skew_col is not None:
        intr[:, skew_col] = start.skew[firsts]
    fixed_principal = start.principal.copy()
    fixed_distortion = start.distortion.copy()  # the coefficients not estimated stay
    pts = np.where(active[..., None], points, 0.0)
    pair_active = (
        np.stack([active[:, a] & active[:, b] for a, b in bone_pairs], axis=1)
        if (n_bones)
        else np.zeros((n_frames, 0), dtype=bool)
    )
    lengths = np.array(
        [
            np.median(np.linalg.norm(pts[m, a] - pts[m, b], axis=-1))
            for (a, b), m in zip(bone_pairs, pair_active.T, strict=True)
        ]
    )
    # a bone's relative length error, in pixels of its length at the body's distance
    pixels_per_unit = float(np.median(start.focal / start.translations[:, 2]))
    bone_scale = bone_weight * pixels_per_unit * lengths

    def cameras_of(rot: FloatArray, trans: FloatArray, values: FloatArray) -> PinholeParameters:
        if not n_intr:  # known intrinsics: the start's
            return PinholeParameters(
                rot,
                trans,
                start.focal,
                start.principal,
                start.distortion,
                start.aspect,
                start.skew,
            )
        per_view = values[group]
        principal = per_view[:, 1:3] if n_pp else fixed_principal
        distortion = fixed_distortion.copy()
        distortion[:, terms] = per_view[:, 1 + n_pp : 1 + n_pp + n_dist]
        aspect = start.aspect if aspect_col is None else per_view[:, aspect_col]
        skew = start.skew if skew_col is None else per_view[:, skew_col]
        return PinholeParameters(
            rot, trans, np.exp(per_view[:, 0]), principal, distortion, aspect, skew
        )

    def errors(
        cams: PinholeParameters, x: FloatArray, bone_length: FloatArray, bias: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        image = cams.project(x[frame, slot], view) - target
        if n_bias:
            image = image + bias.reshape(n_views, n_points, 2)[view, point]
        if not n_bones:
            return image, np.zeros((n_frames, 0))
        a_idx = [a for a, _ in bone_pairs]
        b_idx = [b for _, b in bone_pairs]
        span = np.linalg.norm(x[:, a_idx] - x[:, b_idx], axis=-1)
        return image, np.where(pair_active, bone_scale * (span / bone_length - 1.0), 0.0)

    principal_start = (
        intr[:, 1 : 1 + n_pp].copy()
        if principal_centre is None
        else np.asarray(principal_centre, dtype=np.float64)[_first_of_group(group, n_groups)]
    )
    # priors in the units of the data term: pixels squared at the Huber scale
    pp_weight = (huber_px / principal_prior_px) ** 2 if n_pp else 0.0
    pp_columns = (
        offset_intr + np.arange(n_groups)[:, None] * n_intr + 1 + np.arange(n_pp)
    ).ravel()

    def robust_cost(
        image: FloatArray, bone: FloatArray, bias: FloatArray, values: FloatArray
    ) -> float:
        distance = np.sqrt(np.sum(image**2, axis=1))
        rho = np.where(
            distance <= huber_px, 0.5 * distance**2, huber_px * (distance - 0.5 * huber_px)
        )
        value = float(np.sum(confidence * rho)) + 0.5 * float(np.sum(bone**2))
        if n_bias:
            value += 0.5 * bias_weight * float(np.sum(bias**2))
        if n_pp:
            drift = values[:, 1 : 1 + n_pp] - principal_start
            value += 0.5 * pp_weight * float(np.sum(drift**2))
        return value if np.isfinite(value) else np.inf

    cams = cameras_of(rotations, translations, intr)
    bias = np.zeros(n_bias)
    image, bone = errors(cams, pts, lengths, bias)
    cost = robust_cost(image, bone, bias, intr)
    if not np.isfinite(cost):
        raise FactorizationError("The starting cameras do not see every point in front of them.")
    damping = 1e-4
    stop = "max_iterations"
    iterations = 0
    decrease = float("nan")
    with progress.task(description, total=max_iterations, unit="iterations") as bar:
        while iterations < max_iterations:
            # IRLS weight of each observation's squared error
            w = confidence * huber_weights(image, huber_px)
            jc, jp = observation_jacobian(
                cams,
                pts[frame, slot],
                view,
                n_pp,
                tuple(terms),
                intrinsics.aspect,
                intrinsics.skew,
            )
            jc = jc[:, :, : 6 + n_intr]  # known intrinsics: the poses' columns only
            if n_bias:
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
            w_index = (frame[:, None, None] * n_c + cam_cols[:, :, None]) * block + point_cols[
                :, None, :
            ]
            w_full = scatter(
                w_index.ravel(), w_values.ravel(), size=n_frames * n_c * block
            ).reshape(n_frames, n_c, block)
            v_values = np.einsum("mki,mkj->mij", wjp, jp)
            v_index = (frame[:, None, None] * block + point_cols[:, :, None]) * block + point_cols[
                :, None, :
            ]
            v_full = scatter(
                v_index.ravel(), v_values.ravel(), size=n_frames * block * block
            ).reshape(n_frames, block, block)
            g_p = scatter(
                (frame[:, None] * block + point_cols).ravel(),
                np.einsum("mki,mk->mi", wjp, image).ravel(),
                size=n_frames * block,
            ).reshape(n_frames, block)
            if n_bones:
                _add_bones(
                    u,
                    g_c,
                    w_full,
                    v_full,
                    g_p,
                    pts,
                    bone,
                    pair_active,
                    bone_pairs,
                    bone_scale,
                    lengths,
                    offset_bones,
                )
            if n_bias:  # the prior b ~ N(0, bias_px^2) of the per-camera keypoint offsets
                index = np.arange(offset_bias, n_c)
                u[index, index] += bias_weight
                g_c[offset_bias:] += bias_weight * bias
            if n_pp:  # the prior c ~ N(c_start, principal_prior_px^2) of the principal points
                u[pp_columns, pp_columns] += pp_weight
                drift = (intr[:, 1 : 1 + n_pp] - principal_start).ravel()
                g_c[pp_columns] += pp_weight * drift
            inactive = np.repeat(~active, 3, axis=1)  # (n_frames, block)
            v_diag = np.diagonal(v_full, axis1=1, axis2=2).copy()
            u_diag = np.diagonal(u).copy()
            solved = False  # whether any damping gave a solvable system
            while True:
                step = _schur_step(
                    u, g_c, w_full, v_full, g_p, u_diag, v_diag, inactive, damping, not n_bones
                )
                if step is None:
                    damping *= 10.0
                    if damping > 1e12:
                        break
                    continue
                solved = True
                d_c, d_p = step
                new_rot = rotate(rotations, d_c[: 6 * n_views].reshape(n_views, 6)[:, :3])
                new_trans = translations + d_c[: 6 * n_views].reshape(n_views, 6)[:, 3:]
                new_intr = intr + d_c[offset_intr:offset_bones].reshape(n_groups, n_intr)
                new_lengths = lengths + d_c[offset_bones:offset_bias]
                new_bias = bias + d_c[offset_bias:]
                new_pts = pts + d_p.reshape(n_frames, n_points, 3)
                new_cams = cameras_of(new_rot, new_trans, new_intr)
                new_image, new_bone = errors(new_cams, new_pts, new_lengths, new_bias)
                new_cost = robust_cost(new_image, new_bone, new_bias, new_intr)
                if new_cost < cost:
                    break
                damping *= 10.0
                if damping > 1e12:
                    step = None
                    break
            if step is None:
                # solvable steps that all raise the cost: a minimum to numerical precision;
                # never a solvable system: the data do not determine the parameters
                stop = "no descent" if solved else "singular"
                break
            iterations += 1
            bar.advance()
            decrease = (cost - new_cost) / max(cost, 1e-300)
            rotations, translations, intr, lengths, pts, bias = (
                new_rot,
                new_trans,
                new_intr,
                new_lengths,
                new_pts,
                new_bias,
            )
            cams, image, bone, cost = new_cams, new_image, new_bone, new_cost
            damping = max(damping / 10.0, 1e-9)
            if decrease < tolerance:
                stop = "tolerance"
                break
    if iterations >= max_iterations:
        stop = "max_iterations"  # even if the last step happened to be small
    refined = np.where(active[..., None], pts, np.nan)
    rms = float(np.sqrt(np.mean(np.sum(image**2, axis=1))))
    return BundleResult(
        cameras=cams,
        points=refined,
        bone_lengths=lengths if n_bones else None,
        cost=cost,
        rms_px=rms,
        n_iterations=iterations,
        converged=stop in ("tolerance", "no descent"),
        max_iterations=max_iterations,
        stop=stop,
        last_decrease=decrease,
    )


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
