"""Starting cameras for the bundle adjustment.

Two kinds of start, both returning :class:`PinholeParameters` and points
``(n_frames, n_points, 3)`` (NaN where none) for :func:`~mvfactor.calibration.bundle_adjust`:

- :func:`pinhole_from_affine`: each weak-perspective camera ``s_f R_f[:2]`` with image
  offset ``o_f`` becomes a pinhole camera with the same rotation, focal length ``f0`` (a
  guess: the larger image side), distance ``Z_f = f0 / s_f`` to the world origin, and
  translation ``t_f = ((o_f - c) Z_f / f0, Z_f)``; the points are the factorization's. Good
  when the cameras are nearly affine (far from a small subject), poor when perspective is
  strong.
- :func:`pinhole_from_epipolar`: from pairwise epipolar geometry under a focal guess, which
  needs perspective rather than suffering from it. Every (frame, point) seen by two cameras
  is a correspondence; OpenCV's essential matrices (MAGSAC) and ``recoverPose`` give the
  relative pose of each pair; the cameras are then registered one by one, starting from
  the pair with the most inliers (not from camera 1) and adding next the camera that sees
  most of the points triangulated so far (``cv2.solvePnPRansac``, which also fixes the
  unknown scale of each pair's translation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mvfactor.calibration.pinhole import PinholeParameters
from mvfactor.errors import FactorizationError

__all__ = ["EpipolarStart", "pinhole_from_affine", "pinhole_from_epipolar"]

#: A camera pair needs this many common observations to estimate its essential matrix.
MIN_PAIR_CORRESPONDENCES = 30
#: A camera is registered on at least this many triangulated points it sees.
MIN_REGISTRATION_POINTS = 12
#: At most this many correspondences per pair go into its essential matrix.
MAX_PAIR_CORRESPONDENCES = 1000
#: Sweeps of re-registering every camera on all the triangulated points.
POLISH_SWEEPS = 1

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def pinhole_from_affine(
    rotations: FloatArray,
    scales: FloatArray,
    offsets: FloatArray,
    principal: FloatArray,
    focal: float | FloatArray,
) -> PinholeParameters:
    """Turn metric affine cameras into pinhole cameras with the same first-order image.

    Parameters
    ----------
    rotations : (F, 3, 3) array
        The affine cameras' rotations (rows i, j, k).
    scales : (F,) array
        Their weak-perspective scales s_f, pixels per world unit.
    offsets : (F, 2) array
        The image of the world origin in each camera, pixels.
    principal : (F, 2) array
        Principal points, pixels.
    focal : float or (F,) array
        The focal length guess f0 (or each camera's known focal length), pixels.

    Returns
    -------
    PinholeParameters
        Distance ``Z_f = f0 / s_f`` of the origin along the viewing direction,
        ``t_f = ((o_f - c_f) Z_f / f0, Z_f)``: a pinhole camera that sees the origin where
        the affine one did and has the same magnification there.

    """
    depth = focal / scales
    translations = np.column_stack([(offsets - principal) * (depth / focal)[:, None], depth])
    n_views = len(scales)
    return PinholeParameters(
        rotations=rotations.copy(),
        translations=translations,
        focal=np.broadcast_to(np.asarray(focal, dtype=np.float64), (n_views,)).copy(),
        principal=principal.astype(np.float64).copy(),
        distortion=np.zeros((n_views, 5)),
    )


@dataclass(frozen=True, eq=False)
class EpipolarStart:
    """What :func:`pinhole_from_epipolar` returns.

    Attributes
    ----------
    cameras : PinholeParameters
        World-to-camera poses (the world is the first camera of the seed pair, the seed
        baseline has length 1), the focal guess, the given principal points, no distortion.
    points : (n_frames, n_points, 3) array
        The observations triangulated with these cameras; NaN where seen by fewer than two
        of them, or not in front of every camera that sees it.
    order : tuple of int
        The cameras in the order they were registered (the first two: the seed pair).
    pair_inliers : (F, F) int array
        Inliers of each pair's essential matrix (0: pair not estimated; at most
        :data:`MAX_PAIR_CORRESPONDENCES` were tried), the weights of the camera graph.

    """

    cameras: PinholeParameters
    points: FloatArray
    order: tuple[int, ...]
    pair_inliers: NDArray[np.int64]


def pinhole_from_epipolar(
    xy: FloatArray,
    observed: BoolArray,
    principal: FloatArray,
    focal: float | FloatArray,
    *,
    distortions: FloatArray | None = None,
    threshold_px: float = 8.0,
    seed: int = 0,
) -> EpipolarStart:
    """Pinhole cameras from pairwise epipolar geometry, registered camera by camera.

    Every (frame, point) that two cameras see is a correspondence of that pair. The
    pixels are normalised with the focal guess and principal point (and undistorted with
    ``cv2.undistortPoints`` where the distortion is known), each pair's essential matrix
    is estimated by ``cv2.findEssentialMat`` (USAC MAGSAC++) and decomposed by
    ``cv2.recoverPose`` (cheirality check). The pair with the most inliers seeds the
    reconstruction: its inlier correspondences are triangulated. Then, repeatedly, the
    unregistered camera that sees the most triangulated points is registered on them by
    ``cv2.solvePnPRansac`` (which fixes the scale the pairwise translations lack), and all
    points seen by two registered cameras are triangulated again (Huber-weighted,
    :func:`~mvfactor.triangulation.triangulate_normalised`). Last, every camera is
    refined once on all the points it sees within the threshold (``cv2.solvePnPRefineLM``)
    and the points are triangulated again. So no camera, camera 1 included, has to be
    good for the others to be found.

    Parameters
    ----------
    xy : (F, n_frames, n_points, 2) array
        Detections, pixels; NaN where not seen.
    observed : (F, n_frames, n_points) bool array
        Which detections to use (e.g. weight > 0).
    principal : (F, 2) array
        Principal points, pixels (the image centres).
    focal : float or (F,) array
        Focal length guess, pixels. A wrong guess biases the rotations (by degrees for a
        factor of two), which the bundle adjustment then corrects.
    distortions : (F, 4) or (F, 5) array, optional
        OpenCV distortion coefficients when known; default none.
    threshold_px : float
        Inlier threshold of the essential matrices and of the registrations, pixels.
    seed : int
        Seed of OpenCV's random sampling, for repeatable results.

    Returns
    -------
    EpipolarStart

    Raises
    ------
    FactorizationError
        When no pair of cameras has :data:`MIN_PAIR_CORRESPONDENCES` common
        observations, or a camera cannot be registered (too few points it sees are
        triangulated, or PnP fails): then this start is not available.

    What it cannot know: the world's position, orientation and scale; the focal lengths
    (they stay at the guess).

    """
    import cv2

    cv2.setRNGSeed(seed)
    rng = np.random.default_rng(seed)
    n_views, n_frames, n_points = observed.shape
    focals = np.broadcast_to(np.asarray(focal, dtype=np.float64), (n_views,)).copy()
    seen = (observed & np.isfinite(xy[..., 0])).reshape(n_views, -1)
    normalised = _normalised(xy.reshape(n_views, -1, 2), seen, principal, focals, distortions)
    threshold = threshold_px / float(np.median(focals))
    inliers, relative = _relative_poses(normalised, seen, threshold, rng)
    if not relative:
        raise FactorizationError(
            "No pair of cameras shares enough observations for its epipolar geometry."
        )
    rig = _Rig(
        normalised, seen, focals, threshold_px, threshold,
        np.tile(np.eye(3), (n_views, 1, 1)), np.zeros((n_views, 3)),
    )  # fmt: skip
    # the seed: the pair with the most inliers, its inlier correspondences triangulated
    a, b = max(relative, key=lambda pair: inliers[pair])
    rig.rotations[b], rig.translations[b], seed_inliers = relative[a, b]
    registered = [a, b]
    points = np.full((n_frames * n_points, 3), np.nan)
    points[seed_inliers] = rig.triangulate(registered, seed_inliers)
    while len(registered) < n_views:
        best = _register_next(rig, registered, points)
        registered.append(best)
        # every point two registered cameras see; the seed's outliers are down-weighted now
        everything = np.flatnonzero(np.count_nonzero(seen[registered], axis=0) >= 2)
        points[:] = np.nan
        points[everything] = rig.triangulate(registered, everything)
    everything = np.flatnonzero(np.count_nonzero(seen, axis=0) >= 2)
    # each camera again on all the points (the early ones were placed on few): one sweep
    for _ in range(POLISH_SWEEPS):
        points[:] = np.nan
        points[everything] = rig.triangulate(registered, everything)
        _polish(rig, points)
    points[:] = np.nan
    points[everything] = rig.triangulate(registered, everything)
    cameras = PinholeParameters(
        rotations=rig.rotations,
        translations=rig.translations,
        focal=focals,
        principal=np.asarray(principal, dtype=np.float64).copy(),
        distortion=np.zeros((n_views, 5)),
    )
    return EpipolarStart(
        cameras=cameras,
        points=points.reshape(n_frames, n_points, 3),
        order=tuple(registered),
        pair_inliers=inliers,
    )


def _normalised(
    flat: FloatArray,
    seen: BoolArray,
    principal: FloatArray,
    focals: FloatArray,
    distortions: FloatArray | None,
) -> FloatArray:
    """Return the detections (F, m, 2) in normalised image coordinates, NaN where not seen.

    ``(u - c) / f`` under the focal guess, undistorted by ``cv2.undistortPoints`` where the
    distortion is known.
    """
    import cv2

    normalised = np.full(flat.shape, np.nan)
    for v in range(len(focals)):
        matrix = np.array(
            [[focals[v], 0.0, principal[v, 0]], [0.0, focals[v], principal[v, 1]], [0, 0, 1]]
        )
        pixels = flat[v, seen[v]].reshape(-1, 1, 2)
        if not len(pixels):
            continue
        coefficients = None if distortions is None else np.asarray(distortions[v], np.float64)
        normalised[v, seen[v]] = cv2.undistortPoints(pixels, matrix, coefficients).reshape(-1, 2)
    return normalised


#: A pair's relative pose: rotation (3, 3), unit translation (3,), its inliers' indices.
_RelativePose = tuple[FloatArray, FloatArray, NDArray[np.intp]]


def _relative_poses(
    normalised: FloatArray, seen: BoolArray, threshold: float, rng: np.random.Generator
) -> tuple[NDArray[np.int64], dict[tuple[int, int], _RelativePose]]:
    """Estimate each camera pair's essential matrix and relative pose.

    Per pair ``a < b`` with :data:`MIN_PAIR_CORRESPONDENCES` common observations (at most
    :data:`MAX_PAIR_CORRESPONDENCES` drawn): ``cv2.findEssentialMat`` (USAC MAGSAC++,
    ``threshold`` in normalised units), then ``cv2.recoverPose``; a pair whose inliers lie
    mostly behind a camera has no consistent pose and is left out. Returns the inlier
    counts (F, F) and the poses ``(R, t, inliers)`` of camera b relative to camera a.
    """
    import cv2

    n_views = len(normalised)
    eye = np.eye(3)
    inliers = np.zeros((n_views, n_views), dtype=np.int64)
    relative: dict[tuple[int, int], _RelativePose] = {}
    for a in range(n_views):
        for b in range(a + 1, n_views):
            common = np.flatnonzero(seen[a] & seen[b])
            if common.size < MIN_PAIR_CORRESPONDENCES:
                continue
            if common.size > MAX_PAIR_CORRESPONDENCES:  # plenty for 5 unknowns; time
                common = np.sort(rng.choice(common, MAX_PAIR_CORRESPONDENCES, replace=False))
            pa, pb = normalised[a, common], normalised[b, common]
            essential, mask = cv2.findEssentialMat(
                pa, pb, eye, method=cv2.USAC_MAGSAC, prob=0.999, threshold=threshold
            )
            if essential is None or essential.shape != (3, 3):
                continue
            kept = np.flatnonzero(mask.ravel())
            # the cheirality check picks one of four decompositions: a few hundred inliers
            # decide it as well as all of them
            vote = kept if kept.size <= 400 else rng.choice(kept, 400, replace=False)
            count, rotation, translation, _ = cv2.recoverPose(essential, pa[vote], pb[vote], eye)
            if count < 0.5 * vote.size or kept.size < MIN_PAIR_CORRESPONDENCES:
                continue  # most inliers behind a camera: no consistent relative pose
            inliers[a, b] = inliers[b, a] = kept.size
            relative[a, b] = (
                np.asarray(rotation, dtype=np.float64),
                np.asarray(translation, dtype=np.float64).ravel(),
                common[kept],
            )
    return inliers, relative


@dataclass(eq=False)
class _Rig:
    """The cameras being registered, in normalised coordinates (their poses change in place).

    ``normalised`` (F, m, 2) and ``seen`` (F, m): the observations, the m (frame, point)
    pairs flattened; ``focals`` (F,): the focal guess (the triangulation's pixel scale);
    ``threshold_px`` and ``threshold``: the inlier threshold in pixels and in normalised
    units; ``rotations`` (F, 3, 3), ``translations`` (F, 3): the world-to-camera poses.
    """

    normalised: FloatArray
    seen: BoolArray
    focals: FloatArray
    threshold_px: float
    threshold: float
    rotations: FloatArray
    translations: FloatArray

    def triangulate(self, cameras: list[int], subset: NDArray[np.intp]) -> FloatArray:
        """Triangulate the pairs ``subset`` (Huber-weighted) through the ``cameras``."""
        from mvfactor.triangulation import triangulate_normalised

        projections = np.concatenate(
            [self.rotations[cameras], self.translations[cameras, :, None]], axis=2
        )
        return triangulate_normalised(
            self.normalised[cameras][:, subset],
            projections,
            self.seen[cameras][:, subset].astype(np.float64),
            scales=self.focals[cameras],
            huber=self.threshold_px,
        )


def _register_next(rig: _Rig, registered: list[int], points: FloatArray) -> int:
    """Register the unregistered camera that sees most triangulated points; return it.

    ``cv2.solvePnPRansac`` (SQPnP) on the points (m, 3) it sees, then
    ``cv2.solvePnPRefineLM`` on its inliers; the pose is set in ``rig``.
    """
    import cv2

    n_views = len(rig.focals)
    eye = np.eye(3)
    known = np.isfinite(points[:, 0])
    candidates = [v for v in range(n_views) if v not in registered]
    counts = [int(np.count_nonzero(known & rig.seen[v])) for v in candidates]
    best = candidates[int(np.argmax(counts))]
    usable = np.flatnonzero(known & rig.seen[best])
    if usable.size < MIN_REGISTRATION_POINTS:
        raise FactorizationError(
            f"Camera {best + 1} sees only {usable.size} of the points triangulated by the "
            "others: it cannot be registered."
        )
    try:
        found, rvec, tvec, pnp_inliers = cv2.solvePnPRansac(
            points[usable],
            rig.normalised[best, usable],
            eye,
            None,
            iterationsCount=200,
            reprojectionError=rig.threshold,
            confidence=0.999,
            flags=cv2.SOLVEPNP_SQPNP,
        )
    except cv2.error as exc:
        # OpenCV asserts on degenerate samples (SQPnP: "num_null_vectors_ <= 6" when
        # the points are nearly collinear or coplanar): this start is not available
        raise FactorizationError(
            f"Camera {best + 1} could not be registered (PnP failed on degenerate points)."
        ) from exc
    if not found or pnp_inliers is None or len(pnp_inliers) < MIN_REGISTRATION_POINTS:
        raise FactorizationError(f"Camera {best + 1} could not be registered (PnP failed).")
    chosen = usable[np.asarray(pnp_inliers).ravel().astype(np.intp)]
    rvec, tvec = cv2.solvePnPRefineLM(
        points[chosen], rig.normalised[best, chosen], eye, None, rvec, tvec
    )
    rig.rotations[best] = cv2.Rodrigues(rvec)[0]
    rig.translations[best] = tvec.ravel()
    return best


def _polish(rig: _Rig, points: FloatArray) -> None:
    """Refine every camera's pose on all the points (m, 3) it sees within the threshold.

    ``cv2.solvePnPRefineLM`` from the current pose; a camera with fewer than
    :data:`MIN_REGISTRATION_POINTS` such points keeps its pose.
    """
    import cv2

    eye = np.eye(3)
    for v in range(len(rig.focals)):
        usable = np.flatnonzero(np.isfinite(points[:, 0]) & rig.seen[v])
        residual = _pnp_residual(
            points[usable], rig.normalised[v, usable], rig.rotations[v], rig.translations[v]
        )
        near = usable[residual < rig.threshold]
        if near.size < MIN_REGISTRATION_POINTS:
            continue
        rvec, tvec = cv2.solvePnPRefineLM(
            points[near],
            rig.normalised[v, near],
            eye,
            None,
            cv2.Rodrigues(rig.rotations[v])[0],
            rig.translations[v].reshape(3, 1).copy(),
        )
        rig.rotations[v] = cv2.Rodrigues(rvec)[0]
        rig.translations[v] = tvec.ravel()


def _pnp_residual(
    points: FloatArray, normalised: FloatArray, rotation: FloatArray, translation: FloatArray
) -> FloatArray:
    """Distance between observed and projected normalised coordinates (inf behind)."""
    local = points @ rotation.T + translation
    with np.errstate(divide="ignore", invalid="ignore"):
        projected = local[:, :2] / local[:, 2:]
    distance = np.linalg.norm(projected - normalised, axis=1)
    return np.where(local[:, 2] > 0, distance, np.inf)
