"""The console lines that reconstruct and calibrate both print about a calibration."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click


def echo_intrinsics(calibration: dict[str, Any] | None, intrinsics: Path | None) -> None:
    """Print the focal lengths, and how known intrinsics were matched to the views."""
    if calibration is None or "intrinsics" not in calibration:
        return
    items = calibration["intrinsics"]
    focal = ", ".join(f"{item['name']} {item['focal_px']:.0f}" for item in items)
    known = calibration.get("known_intrinsics")
    if known is None:
        click.echo(f"Focal lengths px: {focal}.")
        return
    cameras = ", ".join(known["cameras"])
    click.echo(
        f"Known intrinsics from {intrinsics} (cameras {cameras}, matched to the views by "
        f"{known['matched_by']}), held fixed; focal lengths px: {focal}."
    )


def echo_calibration_verdict(calibration: dict[str, Any], units: str) -> None:
    """Print the uncertainty and the quality gate's verdict; warn when not converged/poor.

    ``units``: the result's (``Reconstruction.units``), whose unit the centres are in.
    """
    from mvfactor.vocabulary import length_unit

    if "uncertainty" in calibration:

        def number(value: float | None, digits: str) -> str:
            return "undetermined" if value is None else format(value, digits)

        unit = length_unit(units)
        parts = [
            f"{item['name']} focal {number(item['focal_percent'], '.2g')}%, centre "
            f"{number(item['centre'], '.2g')} {unit}, orientation "
            f"{number(item['orientation_deg'], '.2g')} deg"
            for item in calibration["uncertainty"]
        ]
        click.echo(f"Uncertainty (1 sigma): {'; '.join(parts)}.")
    bundle = calibration.get("bundle_adjustment", {})
    if bundle and not bundle.get("converged", True):
        click.echo(
            "mvfactor: warning: the bundle adjustment did not converge (stopped: "
            f"{bundle.get('stop')}, {bundle.get('iterations')} of at most "
            f"{bundle.get('max_iterations')} iterations).",
            err=True,
        )
    quality = calibration.get("quality")
    if quality is None:
        return
    fits = ", ".join(
        f"{c['name']} {c['median_px']:.1f} px ({c['median_mrad']:.1f} mrad)"
        for c in quality["cameras"]
        if c["median_px"] is not None
    )
    click.echo(f"Calibration quality: {quality['status']}; median reprojection {fits}.")
    if quality["status"] != "good":
        click.echo(
            "mvfactor: warning: poor self-calibration kept (--accept-poor-calibration): "
            + "; ".join(quality["reasons"])
            + ".",
            err=True,
        )
