"""Reading the tracks as the input options say, and naming the input an error concerns."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import click

from mvfactor.cli.options import per_view_rates
from mvfactor.errors import MvfactorError, PoorCalibrationError, PoorSyncError
from mvfactor.tracks import Tracks


def reading(
    input_format: str,
    keypoints: str | None,
    person: int | None,
    individual: str | None,
    frame_offsets: tuple[str, ...],
    fps: float | None,
) -> dict[str, Any]:
    """How the tracks were read, for summary.json."""
    return {
        "format": input_format,
        "keypoints": keypoints,
        "person": person,
        "individual": individual,
        "frame_offsets": list(frame_offsets),
        "fps": fps,
    }


def read_inputs(
    inputs: tuple[Path, ...],
    input_format: str,
    keypoints: str | None,
    person: int | None,
    individual: str | None,
    frame_offsets: tuple[str, ...],
    fps: float | None,
) -> Tracks:
    """Read the tracks of INPUT... with the input options (--format ... --fps)."""
    from mvfactor.io import read_tracks
    from mvfactor.io.multiview import parse_frame_offsets

    return read_tracks(
        list(inputs),
        input_format,
        keypoints=keypoints,
        person=person,
        individual=individual,
        frame_offsets=parse_frame_offsets(frame_offsets),
        fps=fps,
    )


def read_synchronised(
    inputs: tuple[Path, ...],
    read: tuple[Any, ...],
    sync: str,
    *,
    camera: str,
    image_size: Any,
    min_confidence: float,
    calibration: Any = None,
    intrinsics: Any = None,
) -> tuple[Tracks, dict[str, Any] | None]:
    """Read the tracks; resample per-camera frame rates; with --sync auto, synchronise.

    ``read``: the arguments of :func:`read_inputs` after ``inputs``. Returns the tracks
    on the first camera's clock and the ``sync`` entry of summary.json (None without
    --sync auto). Raises PoorSyncError (exit 3) when the motion does not determine a
    camera's offset, unless --accept-poor-sync.
    """
    from mvfactor.io.multiview import keep_every_frame, parse_frame_offsets

    rates = per_view_rates()
    if sync == "none" and not rates:
        return read_inputs(inputs, *read), None
    import numpy as np

    from mvfactor.sync import apply_offsets, estimate_offsets, resample_rates

    with keep_every_frame():
        tracks = read_inputs(inputs, *read)
    if rates:
        tracks = resample_rates(tracks, rates)
    if sync == "none":
        return apply_offsets(tracks, {}), None
    by_hand = parse_frame_offsets(read[4])
    estimate = estimate_offsets(
        tracks,
        fixed={view: 0.0 for view in by_hand},  # applied already, when read
        camera=camera,
        image_size=image_size,
        min_confidence=min_confidence,
        calibration=calibration,
        intrinsics=intrinsics,
    )
    if estimate.undetermined():
        if not click.get_current_context().meta.get("mvfactor.accept_poor_sync"):
            raise PoorSyncError(estimate.refusal())
        click.echo(f"mvfactor: warning: kept (--accept-poor-sync): {estimate.refusal()}", err=True)
    summary = estimate.summary()
    summary["offsets_frames"].update({view: float(n) for view, n in by_hand.items()})
    summary["by_hand"] = sorted(by_hand)
    for name, signals in (
        ("signals_before", estimate.signals_before),
        ("signals_after", estimate.signals_after),
    ):  # for the report's plot; null where undefined (strict JSON has no NaN)
        summary[name] = [
            [None if not np.isfinite(x) else round(float(x), 3) for x in row] for row in signals
        ]
    status = summary.get("status", {})
    offsets = ", ".join(
        f"{view} {value:+.2f} (+-{summary['uncertainty_frames'][view]:.2f}"
        + (
            f", {status[view]}"
            if status.get(view) in ("whole frames only", "not determined")
            else ""
        )
        + ")"
        for view, value in summary["offsets_frames"].items()
    )
    click.echo(f"Sync: time offsets in frames (add to each camera's frame numbers): {offsets}.")
    return apply_offsets(tracks, estimate.offsets_frames), summary


def about(exc: MvfactorError, label: str | os.PathLike[str]) -> MvfactorError:
    """Return the error with the input it concerns before it, unless it names it already.

    A message that starts with ``label`` or a path inside it (``T/poses: no such file or
    folder`` for the label ``T/poses`` or ``T``) keeps its own name: it is not said twice.
    """
    message = str(exc)
    head = message.split(": ", 1)[0] if ": " in message else ""
    where = Path(label)
    if (
        head
        and (Path(head) == where or where in Path(head).parents)
        and (Path(head).exists() or head in {str(where), *map(str, current_inputs())})
    ):
        return exc
    if isinstance(exc, PoorCalibrationError):  # the verdict goes with the message
        return PoorCalibrationError(f"{label}: {message}", quality=exc.quality)
    return type(exc)(f"{label}: {message}")


def current_inputs() -> tuple[Path, ...]:
    """Return the command's INPUT paths (none outside a command)."""
    context = click.get_current_context(silent=True)
    inputs = context.params.get("inputs", ()) if context is not None else ()
    return tuple(Path(p) for p in inputs or ())
