"""Figures of a reconstruction, after the paper's Fig. 2, 3 and 6 (matplotlib, lazily).

Every function takes ``ax=None`` (a new figure is made) and returns ``(fig, ax)``.
They use matplotlib's object-oriented API without pyplot, so they work on a
machine with no display and never change the user's pyplot state.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["plot_recovered_points", "plot_relative_error", "plot_stick_figures"]

#: The colour of a cell with no value in the error maps (not seen, not reconstructed).
MISSING_GREY = "0.75"


def _axes(ax: Any, **subplot: Any) -> tuple[Any, Any]:
    if ax is not None:
        return ax.figure, ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5, 4), layout="constrained")
    return fig, fig.add_subplot(**subplot)


def plot_recovered_points(
    reprojected: ArrayLike,
    measured: ArrayLike | None = None,
    *,
    title: str = "",
    image_size: tuple[int, int] | None = None,
    ax: Any = None,
    **kwargs: Any,
) -> tuple[Any, Any]:
    """Plot every recovered point of every frame as one camera sees it (Fig. 2a).

    Parameters
    ----------
    reprojected : (n_frames, n_points, 2) array_like
        Recovered 3-D points projected into the camera, pixels.
    measured : (n_frames, n_points, 2) array_like, optional
        The observed points, drawn as small grey crosses underneath.
    title : str
    image_size : (width, height), optional
        Sets the axes to the image (y down).
    ax : matplotlib Axes, optional
    **kwargs
        Passed to ``ax.scatter`` for the recovered points.

    """
    fig, ax = _axes(ax)
    points = np.asarray(reprojected, dtype=np.float64).reshape(-1, 2)
    if measured is not None:
        seen = np.asarray(measured, dtype=np.float64).reshape(-1, 2)
        ax.scatter(
            seen[:, 0], seen[:, 1], s=6, marker="x", color="0.7", linewidths=0.6, label="observed"
        )
    ax.scatter(points[:, 0], points[:, 1], s=kwargs.pop("s", 4), label="recovered", **kwargs)
    if image_size is not None:
        ax.set_xlim(0, image_size[0])
        ax.set_ylim(image_size[1], 0)
    else:
        ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("x (px)")
    ax.set_ylabel("y (px)")
    ax.set_title(title)
    return fig, ax


def plot_stick_figures(
    points3d: ArrayLike,
    edges: Sequence[tuple[int, int]],
    frames: Sequence[int],
    *,
    axes: tuple[int, int] = (0, 1),
    flip_vertical: bool = True,
    spacing: float | None = None,
    title: str = "",
    ax: Any = None,
    **kwargs: Any,
) -> tuple[Any, Any]:
    """Draw the body as stick figures at a few frames, side by side (Fig. 2b).

    Parameters
    ----------
    points3d : (n_frames, n_points, 3) array_like
    edges : sequence of (int, int)
        Point index pairs joined by a line.
    frames : sequence of int
        Frame indices to draw, left to right.
    axes : (int, int)
        The two world coordinates drawn horizontally and vertically (default x
        and y, camera 1's image plane in a reconstruction's world frame).
    flip_vertical : bool
        Draw the vertical coordinate downwards (image y is down).
    spacing : float, optional
        Horizontal offset between figures; default the body's width times 1.2.
    title : str
    ax : matplotlib Axes, optional
    **kwargs
        Passed to ``ax.plot``.

    """
    fig, ax = _axes(ax)
    xyz = np.asarray(points3d, dtype=np.float64)
    h, v = axes
    if spacing is None:
        widths = np.nanmax(xyz[..., h], axis=1) - np.nanmin(xyz[..., h], axis=1)
        spacing = 1.2 * float(np.nanmax(widths)) if np.isfinite(widths).any() else 1.0
    sign = -1.0 if flip_vertical else 1.0
    drawn = np.asarray([sign * xyz[t][:, v] for t in frames], dtype=np.float64).ravel()
    drawn = drawn[np.isfinite(drawn)]
    low, high = (float(drawn.min()), float(drawn.max())) if drawn.size else (0.0, 1.0)
    height = (high - low) or 1.0
    for slot, t in enumerate(frames):
        pose = xyz[t]
        dx = slot * spacing - np.nanmean(pose[:, h])
        for a, b in edges:
            ax.plot(
                [pose[a, h] + dx, pose[b, h] + dx],
                [sign * pose[a, v], sign * pose[b, v]],
                color=kwargs.get("color", "C0"),
                lw=kwargs.get("lw", 1.5),
            )
        ax.plot(pose[:, h] + dx, sign * pose[:, v], "o", ms=2.5, color="C3")
        # below every figure's feet, not on them
        ax.text(slot * spacing, low - 0.04 * height, f"t={t}", ha="center", va="top", fontsize=7)
    ax.set_ylim(low - 0.16 * height, high + 0.04 * height)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title)
    return fig, ax


def plot_relative_error(
    errors: ArrayLike,
    *,
    title: str = "",
    ylim: float | None = None,
    ax: Any = None,
    **kwargs: Any,
) -> tuple[Any, Any]:
    """Plot the paper's e_p(t) of all PT points against their index (Fig. 3, 6).

    Parameters
    ----------
    errors : (n_frames, n_points) array_like
        e_p(t); the x axis is the column of the stacked measurement matrix,
        ``t * n_points + p``.
    title : str
    ylim : float, optional
        Upper limit of the y axis (to share one scale between panels).
    ax : matplotlib Axes, optional
    **kwargs
        Passed to ``ax.plot``.

    """
    fig, ax = _axes(ax)
    values = np.asarray(errors, dtype=np.float64).reshape(-1)
    ax.plot(np.arange(values.size), values, lw=kwargs.pop("lw", 0.6), **kwargs)
    ax.set_xlabel("feature point t·P + p")
    ax.set_ylabel("relative recovery error e_p(t)")
    if ylim is not None:
        ax.set_ylim(0, ylim)
    ax.set_title(title)
    return fig, ax


def plot_error_map(
    errors: ArrayLike,
    points: Sequence[str],
    frames: ArrayLike,
    *,
    vmax: float | None = None,
    title: str = "",
    ax: Any = None,
) -> tuple[Any, Any]:
    """Draw one camera's reprojection error per keypoint (rows) and frame (columns).

    Parameters
    ----------
    errors : (n_frames, n_points) array_like
        Pixels; NaN (drawn grey, :data:`MISSING_GREY`, unlike any error) where not
        observed or not reconstructed.
    points : sequence of str
        The keypoint names, for the rows.
    frames : (n_frames,) array_like
        Frame numbers, for the columns.
    vmax : float, optional
        The error drawn darkest; default the 99th percentile.
    title : str
    ax : matplotlib Axes, optional

    """
    fig, ax = _axes(ax)
    values = np.asarray(errors, dtype=np.float64).T
    numbers = np.asarray(frames)
    if vmax is None:
        finite = values[np.isfinite(values)]
        vmax = float(np.percentile(finite, 99)) if finite.size else 1.0
    # missing cells show the grey background: the colour map's 0 px is a pale yellow
    ax.set_facecolor(MISSING_GREY)
    image = ax.imshow(
        np.ma.masked_invalid(values),
        aspect="auto",
        interpolation="nearest",
        cmap="YlOrRd",
        vmin=0.0,
        vmax=vmax or 1.0,
        extent=(numbers[0] - 0.5, numbers[-1] + 0.5, len(points) - 0.5, -0.5),
    )
    ax.set_yticks(range(len(points)), labels=list(points), fontsize=6)
    ax.set_xlabel("frame")
    ax.set_title(title)
    fig.colorbar(image, ax=ax, label="reprojection error (px); grey: no error (not seen)")
    return fig, ax


def plot_singular_values(
    singular_values: ArrayLike, *, title: str = "", ax: Any = None
) -> tuple[Any, Any]:
    """Draw the singular values of the measurement matrix W (log scale), the first 3 dark.

    Under affine cameras W has rank 3: three large values, the others noise.

    Parameters
    ----------
    singular_values : (n,) array_like
    title : str
    ax : matplotlib Axes, optional

    """
    fig, ax = _axes(ax)
    values = np.asarray(singular_values, dtype=np.float64).ravel()
    index = np.arange(1, values.size + 1)
    ax.bar(index, values, color=["C0" if k < 3 else "0.65" for k in range(values.size)])
    ax.set_yscale("log")
    ax.set_xticks(index)
    ax.set_xlabel("k")
    ax.set_ylabel("singular value σ_k of W")
    ax.set_title(title)
    return fig, ax
