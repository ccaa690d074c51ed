r"""Compare an estimated camera calibration and 3-D points with a reference.

Self-calibrated cameras, and the points reconstructed with them, are known only up to a
similarity transform of the world: a rotation, a translation and a scale, chosen
differently from the reference's world (e.g. a Qualisys wand calibration, whose origin,
axes and metre are those of its wand and L-frame). Before comparing, the estimated world
is therefore brought into the reference world by one similarity

    X  ->  s R X + t      (estimated world point X to reference world),

fitted on the cameras (:func:`compare_calibrations`) or on the points
(:func:`compare_points`). A camera moves with its world: its centre becomes
``c' = s R c + t``, its world-to-camera rotation ``R_cam' = R_cam R^T`` and its translation
``t' = -R_cam' c'``; it then sees every moved point exactly where it saw the point before
(the projection is invariant, pixel for pixel), so the comparison measures only what the
world's ambiguity cannot explain.

- :func:`compare_calibrations` matches the cameras by order and reports, per camera, the
  focal length (estimated, reference, signed relative error), the principal point
  difference, the camera centre error and the orientation error after the alignment, and
  the distortion coefficients of both; their maxima and means; and the transform.
- :func:`compare_points` reports the mean, median, RMS and 95th percentile of the 3-D
  distance between estimated and reference points, after the cameras' transform or after
  the points' own best similarity alignment.

Both results have ``to_dict()`` (JSON-ready) and ``format_table()`` (what a command line
prints, also their ``str``). Distances are in the reference's world units (metres for a
Qualisys or anipose calibration), angles in degrees, image quantities in pixels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvfactor.affine.alignment import SimilarityTransform, align_similarity
from mvfactor.errors import InputError
from mvfactor.io.atomic import to_jsonable
from mvfactor.io.calibration import CalibratedCamera, as_cameras

__all__ = [
    "CalibrationComparison",
    "CameraComparison",
    "PointComparison",
    "compare_calibrations",
    "compare_points",
]

FloatArray = NDArray[np.float64]

#: Reverses a camera's viewing direction (z) and keeps its image axes (x, y): the depth
#: reversal that makes a mirrored camera a rotation again (see `compare_calibrations`).
_DEPTH_REVERSAL = np.diag([1.0, 1.0, -1.0])


@dataclass(frozen=True, eq=False)
class CameraComparison:
    """One estimated camera against its reference camera.

    Attributes
    ----------
    name, reference_name : str
        The cameras' names (matched by order, so they may differ).
    size, reference_size : (int, int)
        Image width and height in pixels. Focal lengths and principal points are
        compared as they are, so they are comparable only for the same image size.
    focal, reference_focal : float
        Focal length in pixels, the mean of ``fx`` and ``fy``.
    focal_error : float
        Signed relative error of ``focal``, in percent: ``100 (focal / reference_focal - 1)``.
    principal_point, reference_principal_point : (2,) ndarray
        ``(cx, cy)`` in pixels.
    principal_point_error : float
        Distance between the principal points, in pixels.
    centre, reference_centre : (3,) ndarray
        The camera centres in the reference world, the estimated one after the alignment.
    centre_error : float
        Distance between them, in reference world units.
    orientation_error : float
        Angle of the rotation ``R_ref_cam R_cam'^T`` between the reference camera and the
        aligned estimated camera, in degrees.
    distortions, reference_distortions : tuple of float
        The distortion coefficients as given (OpenCV k1, k2, p1, p2 (, k3), or the fisheye
        k1..k4); not compared, the models may differ.

    """

    name: str
    reference_name: str
    size: tuple[int, int]
    reference_size: tuple[int, int]
    focal: float
    reference_focal: float
    focal_error: float
    principal_point: FloatArray
    reference_principal_point: FloatArray
    principal_point_error: float
    centre: FloatArray
    reference_centre: FloatArray
    centre_error: float
    orientation_error: float
    distortions: tuple[float, ...]
    reference_distortions: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready description (plain floats, lists and strings)."""
        return to_jsonable(
            {
                "name": self.name,
                "reference_name": self.reference_name,
                "size": list(self.size),
                "reference_size": list(self.reference_size),
                "focal_px": self.focal,
                "reference_focal_px": self.reference_focal,
                "focal_error_percent": self.focal_error,
                "principal_point_px": self.principal_point,
                "reference_principal_point_px": self.reference_principal_point,
                "principal_point_error_px": self.principal_point_error,
                "centre": self.centre,
                "reference_centre": self.reference_centre,
                "centre_error": self.centre_error,
                "orientation_error_deg": self.orientation_error,
                "distortions": self.distortions,
                "reference_distortions": self.reference_distortions,
            }
        )


@dataclass(frozen=True, eq=False)
class CalibrationComparison:
    """An estimated calibration against a reference, after one similarity alignment.

    Attributes
    ----------
    cameras : tuple of CameraComparison
        One per camera, in the order given.
    transform : SimilarityTransform
        Maps estimated world points into the reference world, ``X -> s R X + t``;
        ``transform.rotation`` has determinant -1 when ``mirrored``.
    mirrored : bool
        True when the best fit needed a reflection (only possible with ``allow_mirror``).
    fit_cameras : tuple of int
        Indices of the cameras the transform was fitted on.
    estimated, reference : tuple of CalibratedCamera
        The cameras compared, as given.

    """

    cameras: tuple[CameraComparison, ...]
    transform: SimilarityTransform
    mirrored: bool
    fit_cameras: tuple[int, ...]
    estimated: tuple[CalibratedCamera, ...]
    reference: tuple[CalibratedCamera, ...]

    @property
    def scale(self) -> float:
        """The transform's scale s (reference units per estimated unit)."""
        return float(self.transform.scale)

    @property
    def rotation(self) -> FloatArray:
        """(3, 3) the transform's rotation R (a reflection when ``mirrored``)."""
        return np.asarray(self.transform.rotation, dtype=np.float64)

    @property
    def translation(self) -> FloatArray:
        """(3,) the transform's translation t, in reference units."""
        return np.asarray(self.transform.translation, dtype=np.float64)

    @property
    def max_focal_error(self) -> float:
        """Largest absolute focal length error over the cameras, in percent."""
        return _max(abs(c.focal_error) for c in self.cameras)

    @property
    def mean_focal_error(self) -> float:
        """Mean absolute focal length error over the cameras, in percent."""
        return _mean(abs(c.focal_error) for c in self.cameras)

    @property
    def max_principal_point_error(self) -> float:
        """Largest principal point difference over the cameras, in pixels."""
        return _max(c.principal_point_error for c in self.cameras)

    @property
    def mean_principal_point_error(self) -> float:
        """Mean principal point difference over the cameras, in pixels."""
        return _mean(c.principal_point_error for c in self.cameras)

    @property
    def max_centre_error(self) -> float:
        """Largest camera centre error over the cameras, in reference units."""
        return _max(c.centre_error for c in self.cameras)

    @property
    def mean_centre_error(self) -> float:
        """Mean camera centre error over the cameras, in reference units."""
        return _mean(c.centre_error for c in self.cameras)

    @property
    def max_orientation_error(self) -> float:
        """Largest camera orientation error over the cameras, in degrees."""
        return _max(c.orientation_error for c in self.cameras)

    @property
    def mean_orientation_error(self) -> float:
        """Mean camera orientation error over the cameras, in degrees."""
        return _mean(c.orientation_error for c in self.cameras)

    def transform_points(self, points: ArrayLike) -> FloatArray:
        """Map estimated world points into the reference world.

        Parameters
        ----------
        points : (..., 3) array_like
            Points in the estimated world (e.g. a reconstruction made with the estimated
            cameras); NaN stays NaN.

        Returns
        -------
        (..., 3) ndarray of float64
            ``s R X + t`` for every point X.

        Raises
        ------
        InputError
            If ``points`` is not an array of shape (..., 3).

        """
        return self.transform(_as_points(points, "points"))

    def aligned_cameras(self) -> tuple[CalibratedCamera, ...]:
        """Return the estimated cameras moved into the reference world.

        Each camera keeps its name, size, intrinsics and distortion; its centre becomes
        ``s R c + t`` (so the scale applies to the translation), its rotation
        ``R_cam R^T`` and its translation ``-R_cam' c'``. A moved camera projects a
        point moved by :meth:`transform_points` to the same pixel as the estimated camera
        the original point. When ``mirrored``, ``R_cam R^T`` is not a rotation and the
        camera's viewing direction is reversed as well (``diag(1, 1, -1) R_cam R^T``; see
        :func:`compare_calibrations`); such a camera keeps its image axes but no longer
        reproduces the estimated camera's perspective pixels.

        Returns
        -------
        tuple of CalibratedCamera
            In the order of ``estimated``.

        """
        return tuple(_move_camera(camera, self.transform) for camera in self.estimated)

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready summary: the transform, the error statistics, the cameras.

        Returns
        -------
        dict
            Plain floats, booleans, strings and lists (NaN as None): ``transform``
            (``scale``, ``rotation``, ``translation``, ``mirrored``), ``fit_cameras``
            (names), ``summary`` (the maxima and means) and ``cameras`` (each
            :meth:`CameraComparison.to_dict`).

        """
        return to_jsonable(
            {
                "transform": {
                    "maps": "estimated world to reference world: X -> scale * rotation @ X "
                    "+ translation",
                    "scale": self.scale,
                    "rotation": self.rotation,
                    "translation": self.translation,
                    "mirrored": self.mirrored,
                },
                "fit_cameras": [self.cameras[i].name for i in self.fit_cameras],
                "summary": {
                    "max_abs_focal_error_percent": self.max_focal_error,
                    "mean_abs_focal_error_percent": self.mean_focal_error,
                    "max_principal_point_error_px": self.max_principal_point_error,
                    "mean_principal_point_error_px": self.mean_principal_point_error,
                    "max_centre_error": self.max_centre_error,
                    "mean_centre_error": self.mean_centre_error,
                    "max_orientation_error_deg": self.max_orientation_error,
                    "mean_orientation_error_deg": self.mean_orientation_error,
                },
                "cameras": [camera.to_dict() for camera in self.cameras],
            }
        )

    def format_table(self, unit: str = "m") -> str:
        r"""Return a short table of the per-camera errors, their maxima and means.

        Parameters
        ----------
        unit : str, default "m"
            The reference world's unit, written after the centre errors and translation.

        Returns
        -------
        str
            One line per camera, then ``max`` and ``mean`` lines (of the absolute focal
            errors), then the transform; lines end with ``\n`` except the last.

        """
        header = (
            "camera",
            "focal est",
            "focal ref",
            "focal err",
            "pp err",
            "centre err",
            "orient err",
        )
        rows = [
            (
                c.name if c.name == c.reference_name else f"{c.name} / {c.reference_name}",
                f"{c.focal:.1f} px",
                f"{c.reference_focal:.1f} px",
                f"{c.focal_error:+.2f} %",
                f"{c.principal_point_error:.1f} px",
                f"{c.centre_error:.3f} {unit}",
                f"{c.orientation_error:.2f} deg",
            )
            for c in self.cameras
        ]
        summaries = {
            "max": (
                self.max_focal_error,
                self.max_principal_point_error,
                self.max_centre_error,
                self.max_orientation_error,
            ),
            "mean": (
                self.mean_focal_error,
                self.mean_principal_point_error,
                self.mean_centre_error,
                self.mean_orientation_error,
            ),
        }
        for label, (focal, pp, centre, orient) in summaries.items():
            cells = (f"{focal:.2f} %", f"{pp:.1f} px", f"{centre:.3f} {unit}", f"{orient:.2f} deg")
            rows.append((label, "", "", *cells))
        lines = _table(header, rows)
        if self.mirrored:
            angle = math.degrees(_rotation_angle(self.rotation @ _DEPTH_REVERSAL))
            how = f"reflection z -> -z, then rotation {angle:.2f} deg"
        else:
            how = f"rotation {math.degrees(_rotation_angle(self.rotation)):.2f} deg"
        t = self.translation
        lines.append(
            f"transform (estimated -> reference): scale {self.scale:.6g}, {how}, "
            f"translation ({t[0]:.3f}, {t[1]:.3f}, {t[2]:.3f}) {unit}"
        )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.format_table()


@dataclass(frozen=True, eq=False)
class PointComparison:
    """Estimated 3-D points against reference points, in the reference world.

    Attributes
    ----------
    distances : (n_frames, n_points) ndarray
        Distance between each transformed estimated point and its reference point, in
        reference units; NaN where either is missing.
    n_pairs : int
        The number of point pairs finite in both, over which the statistics are taken.
    mean, median, rms, p95 : float
        Mean, median, root mean square and 95th percentile (linear interpolation) of the
        distances.
    per_point : (n_points,) ndarray
        Mean distance of each point over the frames (NaN for a point with no pair).
    per_point_pairs : (n_points,) ndarray of int
        The number of pairs of each point.
    names : tuple of str or None
        The point names, when given.
    transform : SimilarityTransform
        The transform applied to the estimated points.
    fitted : bool
        True when ``transform`` is the best similarity alignment of these points, False
        when it was given (e.g. the cameras' alignment).

    """

    distances: FloatArray
    n_pairs: int
    mean: float
    median: float
    rms: float
    p95: float
    per_point: FloatArray
    per_point_pairs: NDArray[np.int64]
    names: tuple[str, ...] | None
    transform: SimilarityTransform
    fitted: bool

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready summary (plain floats, lists and strings, NaN as None).

        Returns
        -------
        dict
            ``n_pairs``, ``mean``, ``median``, ``rms``, ``p95``, ``aligned_on`` (``points``
            or ``given``), the ``transform`` and ``per_point`` (a list of ``name``,
            ``n_pairs`` and ``mean``; names are the point indices when none were given).

        """
        labels = self.names or tuple(str(i) for i in range(len(self.per_point)))
        return to_jsonable(
            {
                "n_pairs": self.n_pairs,
                "mean": self.mean,
                "median": self.median,
                "rms": self.rms,
                "p95": self.p95,
                "aligned_on": "points" if self.fitted else "given",
                "transform": {
                    "scale": float(self.transform.scale),
                    "rotation": self.transform.rotation,
                    "translation": self.transform.translation,
                    "mirrored": self.transform.is_reflection,
                },
                "per_point": [
                    {"name": name, "n_pairs": int(count), "mean": float(mean)}
                    for name, count, mean in zip(
                        labels, self.per_point_pairs, self.per_point, strict=True
                    )
                ],
            }
        )

    def format_table(self, unit: str = "m") -> str:
        r"""Return a short table: all pairs, then one line per point when names were given.

        Parameters
        ----------
        unit : str, default "m"
            The reference world's unit, written after every distance.

        Returns
        -------
        str
            The caption (how the points were aligned), then the lines, joined with ``\n``.

        """
        header = ("points", "pairs", "mean", "median", "rms", "p95")
        stats = (self.mean, self.median, self.rms, self.p95)
        rows = [("all", str(self.n_pairs), *(f"{v:.4f} {unit}" for v in stats))]
        if self.names is not None:
            for name, count, mean in zip(
                self.names, self.per_point_pairs, self.per_point, strict=True
            ):
                rows.append((name, str(int(count)), f"{mean:.4f} {unit}", "", "", ""))
        how = "best similarity of the points" if self.fitted else "the given transform"
        return "\n".join([f"aligned by {how}", *_table(header, rows)])  # caption above

    def __str__(self) -> str:
        return self.format_table()


def compare_calibrations(
    estimated: Sequence[CalibratedCamera],
    reference: Sequence[CalibratedCamera],
    *,
    allow_mirror: bool = False,
    fit_cameras: Sequence[int] | None = None,
) -> CalibrationComparison:
    r"""Compare estimated cameras with reference cameras, up to a similarity of the world.

    The cameras are matched by order. One similarity ``X -> s R X + t`` from the estimated
    world into the reference world is fitted on the camera centres *and* orientations, in
    closed form: Umeyama's least squares (:func:`~mvfactor.affine.alignment.align_similarity`) on
    four points per camera, its centre ``c`` and the points ``c + d a`` at distance ``d``
    along each of its three axes ``a`` (the rows of its world-to-camera rotation), with
    ``d`` the mean distance of the centres from their centroid (in each world's own units,
    so the two patterns differ only by the similarity when the cameras agree).

    Why these points: the centres alone fix the similarity only for three or more cameras
    that are not collinear, and even then poorly for few or nearly coplanar ones (a ring
    of cameras at one height); the axis points add the orientations, so two cameras
    suffice. An orientation error of ``theta`` radians moves two of a camera's axis points
    by ``d theta``, so it weighs like a centre error of that size at the rig's scale
    (about 6 cm per degree at 3.5 m), and no weight needs choosing. The fit needs no
    starting point or iterations and is exact for consistent cameras. Being least squares,
    it spreads one camera's error a little over the others (a centre moved by ``delta``
    shifts the fit by about ``delta / n`` for ``n`` cameras); ``fit_cameras`` fits on a
    subset instead, e.g. without a camera known to be off.

    Mirror: with ``allow_mirror``, a reflection is fitted too and kept when its residual
    is smaller. A mirrored estimate is taken to be what an affine reconstruction's mirror
    ambiguity gives (see :mod:`mvfactor.reconstruct`): each camera's image axes x, y are
    reflected with the world and its viewing direction z reversed, so the reflection is
    fitted with the points ``c - d z``, and an aligned camera's rotation is
    ``diag(1, 1, -1) R_cam R^T``.

    Parameters
    ----------
    estimated : sequence of CalibratedCamera
        The cameras to evaluate (e.g. self-calibrated), in their own world.
    reference : sequence of CalibratedCamera
        The reference cameras, as many, in the same order; their names may differ.
    allow_mirror : bool, default False
        Also allow a reflection of the world (default: rotations only).
    fit_cameras : sequence of int, optional
        Indices of the cameras to fit the transform on, at least two (default: all). The
        errors are still reported for every camera.

    Returns
    -------
    CalibrationComparison
        Per camera: focal length (mean of fx and fy) estimated and reference and the
        signed relative error in percent, principal point difference in pixels, centre
        error in reference units and orientation error in degrees (the angle of
        ``R_ref_cam R_cam'^T``) after the alignment, and both sets of distortion
        coefficients; the maxima and means; the transform and ``mirrored``.

    Raises
    ------
    InputError
        If the two lists differ in length, hold something other than CalibratedCamera,
        ``fit_cameras`` is not at least two distinct camera indices, or the fitted
        cameras' centres coincide (nothing fixes the scale).

    """
    est = as_cameras(estimated, "estimated")
    ref = as_cameras(reference, "reference")
    if len(est) != len(ref):
        raise InputError(
            f"Expected as many estimated as reference cameras, got {len(est)} and {len(ref)}."
        )
    fit = _as_fit_cameras(fit_cameras, len(est))
    transform = _fit_transform([est[i] for i in fit], [ref[i] for i in fit], allow_mirror)
    cameras = tuple(
        _compare_camera(_move_camera(e, transform), r) for e, r in zip(est, ref, strict=True)
    )
    return CalibrationComparison(
        cameras=cameras,
        transform=transform,
        mirrored=transform.is_reflection,
        fit_cameras=fit,
        estimated=est,
        reference=ref,
    )


def compare_points(
    points: ArrayLike,
    reference_points: ArrayLike,
    *,
    transform: CalibrationComparison | SimilarityTransform | None = None,
    names: Sequence[str] | None = None,
    allow_mirror: bool = False,
) -> PointComparison:
    """Compare estimated 3-D points with reference points, in the reference world.

    Parameters
    ----------
    points : (n_frames, n_points, 3) array_like
        Estimated points, in the estimated world; NaN where missing.
    reference_points : (n_frames, n_points, 3) array_like
        Reference points (e.g. markers), the same shape, in the reference world; NaN where
        missing.
    transform : CalibrationComparison or SimilarityTransform, optional
        Map the estimated points with this transform (a calibration comparison's, so the
        points are judged in the world the cameras were aligned to). Default: the best
        similarity alignment of the points themselves
        (:func:`~mvfactor.affine.alignment.align_similarity`), which gives the smallest
        distances any choice of world can.
    names : sequence of str, optional
        The ``n_points`` point names, for the per-point lines of the table.
    allow_mirror : bool, default False
        Let the points' own alignment be a reflection (ignored with ``transform``).

    Returns
    -------
    PointComparison
        Distances in reference units over the pairs finite in both: mean, median, RMS,
        95th percentile, the number of pairs, and the mean of each point.

    Raises
    ------
    InputError
        If the arrays are not of the same shape (n_frames, n_points, 3), ``names`` is not
        ``n_points`` strings, no pair is finite in both, or, without ``transform``, fewer
        than three pairs are.

    """
    x = _as_points(points, "points")
    y = _as_points(reference_points, "reference_points")
    if x.ndim != 3 or x.shape != y.shape:
        raise InputError(
            "Expected `points` and `reference_points` of the same shape "
            f"(n_frames, n_points, 3), got {x.shape} and {y.shape}."
        )
    labels: tuple[str, ...] | None = None
    if names is not None:
        labels = tuple(names)
        if len(labels) != x.shape[1] or not all(isinstance(n, str) for n in labels):
            raise InputError(
                f"Expected `names` to be {x.shape[1]} strings (one per point), got "
                f"{len(labels)} names."
            )
    pair = np.isfinite(x).all(axis=-1) & np.isfinite(y).all(axis=-1)
    n_pairs = int(pair.sum())
    if n_pairs == 0:
        raise InputError("Expected at least one point finite in both arrays, got none.")
    if transform is None:
        fitted = True
        similarity = align_similarity(x[pair], y[pair], allow_reflection=allow_mirror)
    elif isinstance(transform, CalibrationComparison):
        fitted, similarity = False, transform.transform
    elif isinstance(transform, SimilarityTransform):
        fitted, similarity = False, transform
    else:
        raise InputError(
            "Expected `transform` to be a CalibrationComparison or a SimilarityTransform, "
            f"got {type(transform).__name__}."
        )
    distances = np.full(pair.shape, np.nan)
    distances[pair] = np.linalg.norm(similarity(x[pair]) - y[pair], axis=-1)
    values = distances[pair]
    counts = pair.sum(axis=0).astype(np.int64)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_point = np.where(counts > 0, np.nansum(distances, axis=0) / counts, np.nan)
    return PointComparison(
        distances=distances,
        n_pairs=n_pairs,
        mean=float(values.mean()),
        median=float(np.median(values)),
        rms=float(np.sqrt(np.mean(values**2))),
        p95=float(np.percentile(values, 95)),
        per_point=per_point,
        per_point_pairs=counts,
        names=labels,
        transform=similarity,
        fitted=fitted,
    )


# ---------------------------------------------------------------------------------------------
# Helpers


def _as_fit_cameras(fit_cameras: Sequence[int] | None, n: int) -> tuple[int, ...]:
    if fit_cameras is None:
        indices = tuple(range(n))
    else:
        indices = tuple(fit_cameras)
        if not all(isinstance(i, int | np.integer) and 0 <= i < n for i in indices) or len(
            set(indices)
        ) != len(indices):
            raise InputError(
                f"Expected `fit_cameras` to be distinct camera indices from 0 to {n - 1}, "
                f"got {list(indices)}."
            )
        indices = tuple(int(i) for i in indices)
    if len(indices) < 2:
        raise InputError(
            f"Expected at least two cameras to fit the alignment on, got {len(indices)}."
        )
    return indices


def _as_points(points: ArrayLike, name: str) -> FloatArray:
    try:
        array = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Expected `{name}` to be an array of numbers: {exc}.") from None
    if array.ndim == 0 or array.shape[-1] != 3:
        raise InputError(f"Expected `{name}` to have shape (..., 3), got {array.shape}.")
    return array


def _pattern(cameras: Sequence[CalibratedCamera], z_sign: float) -> FloatArray:
    """(4 n, 3): each camera's centre and the points at distance d along its axes."""
    centres = np.stack([camera.centre for camera in cameras])
    d = float(np.linalg.norm(centres - centres.mean(axis=0), axis=1).mean())
    if not d > 0:
        raise InputError(
            "Expected the fitted cameras to have distinct centres, got all at one point."
        )
    axes = np.stack([camera.rotation_matrix for camera in cameras])  # rows: x, y, z
    axes[:, 2] *= z_sign
    return np.concatenate([centres[:, None, :], centres[:, None, :] + d * axes], axis=1).reshape(
        -1, 3
    )


def _fit_transform(
    estimated: Sequence[CalibratedCamera],
    reference: Sequence[CalibratedCamera],
    allow_mirror: bool,
) -> SimilarityTransform:
    target = _pattern(reference, 1.0)
    source = _pattern(estimated, 1.0)
    best = align_similarity(source, target)
    if not allow_mirror:
        return best
    # The reflection is forced: reflect the source (world z -> -z), fit a rotation to it.
    flip = _DEPTH_REVERSAL
    source_mirrored = _pattern(estimated, -1.0)
    fit = align_similarity(source_mirrored @ flip, target)
    mirror = SimilarityTransform(fit.scale, fit.rotation @ flip, fit.translation)
    if np.sum((mirror(source_mirrored) - target) ** 2) < np.sum((best(source) - target) ** 2):
        return mirror
    return best


def _move_camera(camera: CalibratedCamera, transform: SimilarityTransform) -> CalibratedCamera:
    from scipy.spatial.transform import Rotation

    rotation = camera.rotation_matrix @ transform.rotation.T
    if transform.is_reflection:
        rotation = _DEPTH_REVERSAL @ rotation
    centre = transform(camera.centre)
    return CalibratedCamera(
        name=camera.name,
        size=camera.size,
        matrix=camera.matrix,
        distortions=camera.distortions,
        rotation=Rotation.from_matrix(rotation).as_rotvec(),
        translation=-rotation @ centre,
        fisheye=camera.fisheye,
    )


def _compare_camera(aligned: CalibratedCamera, reference: CalibratedCamera) -> CameraComparison:
    focal = float(aligned.matrix[0, 0] + aligned.matrix[1, 1]) / 2
    reference_focal = float(reference.matrix[0, 0] + reference.matrix[1, 1]) / 2
    pp = aligned.matrix[:2, 2].copy()
    reference_pp = reference.matrix[:2, 2].copy()
    centre, reference_centre = aligned.centre, reference.centre
    relative = reference.rotation_matrix @ aligned.rotation_matrix.T
    return CameraComparison(
        name=aligned.name,
        reference_name=reference.name,
        size=aligned.size,
        reference_size=reference.size,
        focal=focal,
        reference_focal=reference_focal,
        focal_error=100.0 * (focal / reference_focal - 1.0),
        principal_point=pp,
        reference_principal_point=reference_pp,
        principal_point_error=float(np.linalg.norm(pp - reference_pp)),
        centre=centre,
        reference_centre=reference_centre,
        centre_error=float(np.linalg.norm(centre - reference_centre)),
        orientation_error=math.degrees(_rotation_angle(relative)),
        distortions=tuple(float(k) for k in aligned.distortions),
        reference_distortions=tuple(float(k) for k in reference.distortions),
    )


def _rotation_angle(rotation: FloatArray) -> float:
    """Return the angle of a rotation matrix in radians, accurate near 0 (unlike arccos)."""
    from scipy.spatial.transform import Rotation

    return float(Rotation.from_matrix(rotation).magnitude())


def _max(values: Any) -> float:
    return float(np.max(list(values)))


def _mean(values: Any) -> float:
    return float(np.mean(list(values)))


def _table(header: tuple[str, ...], rows: Sequence[tuple[str, ...]]) -> list[str]:
    """Lines of a table: the first column left-aligned, the others right-aligned."""
    widths = [max(len(row[i]) for row in (header, *rows)) for i in range(len(header))]

    def line(row: tuple[str, ...]) -> str:
        cells = [row[0].ljust(widths[0])]
        cells += [cell.rjust(width) for cell, width in zip(row[1:], widths[1:], strict=True)]
        return "  ".join(cells).rstrip()

    return [line(header), *(line(row) for row in rows)]
