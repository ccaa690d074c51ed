"""The report's static parts: the cards, the summary table, the uncertainty and camera tables.

Written in the HTML itself (not drawn by the page's script), so that they show even without
JavaScript. Every value comes from the output folder (``summary.json``, ``cameras.json``,
``evaluation.json``); the texts say what was done and what could not be known.
"""

from __future__ import annotations

import html
import math
from typing import Any

import numpy as np

from mvfactor.cameras import AffineCamera
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.io.result_folder import ResultFolder
from mvfactor.report.data import MAX_FRAMES, is_metric, person_colour, result_skeleton
from mvfactor.vocabulary import length_unit


def escape(value: Any) -> str:
    """Return ``str(value)`` safe as HTML text or attribute (``&``, ``<``, ``>``, quotes)."""
    return html.escape(str(value), quote=True)


def number_text(value: Any, digits: int = 3) -> str:
    """Return a number as the tables show it: ``digits`` significant, a dash for none or NaN.

    Floats of 10,000 or more are written whole with thousands separators; other values
    as ``str``.
    """
    if value is None:
        return "–"
    if isinstance(value, float):
        if not math.isfinite(value):
            return "–"
        return f"{value:.{digits}g}" if abs(value) < 1e4 else f"{value:,.0f}"
    return str(value)


def _rows(rows: list[tuple[str, str]], css: str = "summary") -> str:
    body = "".join(f"<tr><th>{escape(k)}</th><td>{v}</td></tr>" for k, v in rows)
    return f'<table class="{css}">{body}</table>'


def _grid(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>"
        + "".join(f'<td class="num">{c}</td>' if k else f"<td>{c}</td>" for k, c in enumerate(row))
        + "</tr>"
        for row in rows
    )
    return f'<table class="grid"><tr>{head}</tr>{body}</table>'


def _card(value: str, label: str, level: str = "") -> str:
    return (
        f'<div class="card {level}"><div class="value">{escape(value)}</div>'
        f'<div class="label">{escape(label)}</div></div>'
    )


def overview(result: ResultFolder, data: dict[str, Any]) -> tuple[str, str]:
    """Return the cards and the summary table: what a reader needs in ten seconds."""
    s = result.summary
    counts = s.get("counts") or {}
    robust = s.get("robust") or {}
    n_total = len(result.frames) * len(result.points)
    n_done = int(
        counts.get("points_reconstructed", np.count_nonzero(np.isfinite(result.points3d[..., 0])))
    )
    share = n_done / n_total if n_total else 0.0
    rms = {v: (s.get("reprojection_error_px") or {}).get(v, {}).get("rms") for v in result.views}
    finite = [r for r in rms.values() if isinstance(r, int | float)]
    worst = max(finite) if finite else None
    cards = [
        _card(
            f"{100 * share:.1f} %",
            f"points reconstructed ({n_done} of {n_total})",
            "good" if share >= 0.95 else "warn" if share >= 0.8 else "bad",
        ),
        _card(
            f"{worst:.1f} px" if worst is not None else "–",
            "worst camera's reprojection RMS (used observations)",
        ),
        _card(
            f"{len(result.views)} × {len(result.frames)}",
            f"cameras × frames{f' at {result.fps:g} Hz' if result.fps else ''}",
        ),
    ]
    if robust:
        total = max(1, int(counts.get("observations", 1)))
        rejected = int(robust.get("observations_rejected", 0))
        cards.append(
            _card(
                f"{100 * rejected / total:.1f} %",
                f"observations rejected ({rejected}); {robust.get('points_withheld', 0)}"
                " points withheld",
                "warn" if rejected / total > 0.05 else "",
            )
        )
    evaluation = result.evaluation or {}
    for key, how in _ALIGNMENTS:
        error = (evaluation.get(key) or {}).get("mean")
        if isinstance(error, int | float):
            cards.append(
                _card(
                    f"{1000 * error:.1f} mm" if is_metric(result) else number_text(error),
                    f"3-D error against the reference (mean), {how}",
                )
            )
    set_name, bones = result_skeleton(result)
    n_keypoints = (
        f"{len(result.points)}"
        if not result.people
        else f"{len(result.points) // len(result.people)} per person"
    )
    inputs = s.get("inputs") or (s.get("input") or {}).get("paths") or []
    world = s.get("world") or {}
    calibration = s.get("calibration") or {}
    method = f"Algorithm {s.get('algorithm')}, {s.get('camera_model')} cameras"
    if robust:
        method += "; robust (every observation, outliers rejected)"
    if calibration.get("source") == "given":
        method = "triangulation with the given calibration"
    rows: list[tuple[str, str]] = [
        ("Input", escape(", ".join(map(str, inputs))) or "–"),
        (
            "Keypoints",
            escape(
                f"{n_keypoints}, {set_name}"
                if set_name
                else f"{n_keypoints} (no known skeleton: points only)"
            ),
        ),
        *_people_rows(result),
        ("Cameras", escape(", ".join(result.views))),
        (
            "Frames",
            escape(
                f"{len(result.frames)} ({result.frames[0]}–{result.frames[-1]})"
                + (
                    f", {result.fps:g} Hz, {len(result.frames) / result.fps:.2f} s"
                    if result.fps
                    else ", frame rate unknown"
                )
            ),
        ),
        ("Method", escape(method)),
        (
            "Reconstructed",
            escape(
                f"{n_done} of {n_total} (frame, keypoint) pairs; "
                f"{counts.get('points_left_out', n_total - n_done)} left out"
                + (
                    f", {robust.get('points_withheld')} of them withheld (their views disagree)"
                    if robust
                    else ""
                )
            ),
        ),
        ("Observations", escape(_observation_text(s))),
        (
            "Reprojection RMS",
            escape(", ".join(f"{v} {number_text(r, 3)} px" for v, r in rms.items())),
        ),
        ("World frame", escape(world_text(world, s.get("camera_model")))),
        ("Units", escape(s.get("units", "–"))),
    ]
    if "intrinsics" in calibration:
        rows.append(
            (
                "Focal lengths",
                escape(
                    ", ".join(
                        f"{item['name']} {item['focal_px']:.0f} px"
                        for item in calibration["intrinsics"]
                    )
                ),
            )
        )
    if calibration.get("uncertainty"):
        rows.append(
            ("Uncertainty (1 sigma)", escape(_uncertainty_text(calibration["uncertainty"])))
        )
    quality = calibration.get("quality")
    if quality:
        verdict = quality.get("status", "?")
        if quality.get("reasons"):
            verdict += ": " + "; ".join(quality["reasons"])
        rows.append(("Calibration quality", escape(verdict)))
    rows.extend((name, escape(text)) for name, text in mirror_rows(calibration, world, s))
    start = calibration.get("start") or {}
    if start.get("kept"):
        rows.append(("Start", escape(f"kept {start['kept']} of {len(start['hypotheses'])} tried")))
    if evaluation:
        rows.append(("Against reference", escape(_evaluation_text(evaluation, is_metric(result)))))
    if data.get("stride", 1) > 1:
        rows.append(
            (
                "Shown",
                escape(
                    f"every {data['stride']}th frame of the recording (longer "
                    f"than {MAX_FRAMES} frames)"
                ),
            )
        )
    return '<div class="cards">' + "".join(cards) + "</div>", _rows(rows)


def _people_rows(result: ResultFolder) -> list[tuple[str, str]]:
    """Return the summary row of the people, each in its colour (none for one subject)."""
    if result.people is None:
        return []
    swatches = ", ".join(
        f'<span style="color:{person_colour(k)}">&#9632;</span> person {p}'
        for k, p in enumerate(result.people)
    )
    return [("People", f"{len(result.people)}: {swatches}")]


def _uncertainty_text(items: list[dict[str, Any]]) -> str:
    def number(value: Any, digits: str) -> str:
        return "undetermined" if value is None else format(value, digits)

    return "; ".join(
        f"{item['name']} focal {number(item.get('focal_percent'), '.2g')}%, centre "
        f"{number(item.get('centre'), '.2g')}, orientation "
        f"{number(item.get('orientation_deg'), '.2g')} deg"
        for item in items
    )


def _observation_text(s: dict[str, Any]) -> str:
    counts = s.get("counts") or {}
    robust = s.get("robust")
    text = f"{counts.get('observations', '–')} detections"
    if robust:
        text += (
            f": {robust.get('observations_used')} used, {robust.get('observations_down_weighted')}"
            f" down-weighted, {robust.get('observations_rejected')} rejected, "
            f"{robust.get('observations_alone')} alone (the only view of their point)"
        )
    elif "observations_used" in counts:
        text += f": {counts['observations_used']} used"
    if s.get("min_confidence"):
        text += f" (confidence at least {s['min_confidence']})"
    return text


def mirror_rows(
    calibration: dict[str, Any], world: dict[str, Any], summary: dict[str, Any] | None = None
) -> list[tuple[str, str]]:
    """Say how the mirror was chosen (perspective's mirror test, the body's handedness).

    ``calibration["mirror"]["kept"]`` names which of the two affine starts perspective
    adjusted ("mirrored": the start's mirror image), not the result's handedness, which
    ``world["handedness"]`` judges from the body's named points. With ``summary``, also
    whether the affine model misfits (``perspective_effects``).
    """
    mirror = calibration.get("mirror") or {}
    handedness = world.get("handedness") or {}
    rows = []
    body = ""
    if handedness.get("agrees") is True:
        body = "; the body's handedness agrees (its left side on its left)"
    elif handedness.get("agrees") is False:
        body = "; the body's handedness DISAGREES (its left side comes out on its right)"
    if mirror.get("cost_ratio") is not None:  # None: no affine start, no mirror test
        start = (
            "the mirror image of the affine start"
            if mirror.get("kept") == "mirrored"
            else "the affine start as factorized"
        )
        rows.append(
            (
                "Mirror test",
                f"perspective chose the depth order of {start}, cost ratio "
                f"{mirror['cost_ratio']:.2f} (near 1: unclear){body}",
            )
        )
    elif handedness and handedness.get("mirror", "").startswith("fixed"):
        rows.append(("Mirror", f"{handedness['mirror']}{body}"))
    elif handedness:
        frames = f"{handedness['agreement']:.0%} of {handedness['n_frames']} frames"
        if not handedness.get("determined"):
            text = f"NOT resolved, may be the mirror image ({handedness.get('reason')})"
        elif handedness.get("reflected"):
            text = (
                "from the body's handedness: reflected so that its left side is on its "
                f"left ({frames})"
            )
        else:
            text = (
                f"from the body's handedness: as factorized, its left side on its left ({frames})"
            )
        rows.append(("Mirror", text))
    effects = (summary or {}).get("perspective_effects") or {}
    if effects.get("affine_misfits"):
        rows.append(
            (
                "Camera model",
                f"the affine model misfits: {effects['term_rms_px']:.1f} px of perspective "
                "in its residuals; use --camera perspective",
            )
        )
    return rows


def world_text(world: dict[str, Any], camera_model: Any = None) -> str:
    """Say what was done about the world frame and scale (as summary.json's ``world``)."""
    scale = world.get("scale") if world else None
    if camera_model == "calibrated" and (not world or world.get("up") == "none"):
        return "the calibration file's world and unit"
    if not world or world.get("up") == "none":
        text = "camera 1's axes (x right, y down, z along its view); up is not known"
    else:
        text = f"levelled, {str(world.get('up_axis', '?')).upper()} up"
    if isinstance(scale, str) and scale.startswith("assumed"):
        text += "; metres " + scale.split(":")[0]
    elif isinstance(scale, str) and scale.startswith("the calibration"):
        text += f"; {scale}"
    elif not isinstance(scale, dict):
        text += "; scale arbitrary"
    elif scale.get("known_length"):
        a, b, length = scale["known_length"]
        text += f"; scale from {a}-{b} = {length} m"
    elif scale.get("subject_height"):
        text += f"; scale from the subject's height {scale['subject_height']} m"
    return text


#: The two 3-D errors of ``mvfactor evaluate``: the cameras' transform says how well the
#: calibration places the points; the points' own similarity only how well their shape fits.
_ALIGNMENTS = (
    ("points_after_camera_transform", "after the cameras' transform"),
    ("points_after_own_similarity", "after the points' own similarity"),
)


def _evaluation_text(evaluation: dict[str, Any], metric: bool) -> str:
    summary = (evaluation.get("cameras") or {}).get("summary") or {}
    parts = []
    if summary:
        parts.append(
            f"focal length within {number_text(summary.get('max_abs_focal_error_percent'))} %, "
            f"centres within {number_text(summary.get('max_centre_error'))}"
            f"{' m' if metric else ''}, orientation within "
            f"{number_text(summary.get('max_orientation_error_deg'))}°"
        )
    for key, how in _ALIGNMENTS:
        points = evaluation.get(key) or {}
        if points:
            parts.append(
                f"3-D mean error {number_text(points.get('mean'))}{' m' if metric else ''} {how}"
            )
    return "; ".join(parts) + f" ({evaluation.get('reference_calibration', 'reference')})"


def points_uncertainty_html(summary: dict[str, Any]) -> str:
    """Return the 3-D uncertainty panel: overall figures, then each keypoint's median as a bar."""
    uncertainty = (summary.get("points3d") or {}).get("uncertainty")
    if not uncertainty:
        return '<p class="note">No 3-D uncertainty was computed for this result.</p>'
    unit = length_unit(str(uncertainty.get("units") or ""))
    per = uncertainty.get("per_keypoint") or {}
    values = [v.get("median") for v in per.values()]
    largest = max((v for v in values if v is not None), default=0.0) or 1.0
    rows = []
    for name, item in per.items():
        value = item.get("median")
        width = 0 if value is None else round(100 * value / largest)
        bar = (
            '<span class="bar" style="display:inline-block;height:0.8em;'
            f'width:{width}%;background:#4c78a8"></span>'
        )
        rows.append([escape(name), number_text(value), f'<div style="width:12em">{bar}</div>'])
    return "".join(
        [
            '<h3 id="uncertainty">3-D uncertainty of the points</h3>',
            f'<p class="help">Each point\'s standard deviation (the RMS length of its '
            f"position error after one similarity aligns the whole result): median "
            f"{number_text(uncertainty.get('median'))} {escape(unit)}, 90th percentile "
            f"{number_text(uncertainty.get('p90'))} {escape(unit)}, "
            f"{number_text(uncertainty.get('median_percent_of_size'))}% of the subject's size. "
            f"It includes {escape(uncertainty.get('source'))}; errors the camera model does not "
            "describe are not in it.</p>",
            _grid(["keypoint", f"median sigma ({escape(unit)})", ""], rows),
        ]
    )


def calibration_html(result: ResultFolder) -> str:
    """Return the camera tables: intrinsics (pinhole) or scale and skew (affine); evaluation."""
    pinhole = [c for c in result.cameras if isinstance(c, CalibratedCamera)]
    parts = []
    if pinhole:
        rows = [
            [
                escape(c.name),
                f"{c.size[0]} × {c.size[1]}",
                number_text(float(c.matrix[0, 0]), 5),
                number_text(float(c.matrix[1, 1]), 5),
                f"{c.matrix[0, 2]:.1f}, {c.matrix[1, 2]:.1f}",
                ", ".join(f"{k:.3g}" for k in c.distortions),
                ", ".join(f"{v:.3f}" for v in c.centre),
            ]
            for c in pinhole
        ]
        parts.append(
            _grid(
                [
                    "camera",
                    "image px",
                    "fx px",
                    "fy px",
                    "principal point px",
                    "distortion k1 k2 p1 p2 (k3)",
                    "centre (world)",
                ],
                rows,
            )
        )
    else:
        rows = [
            [
                escape(c.name),
                number_text(c.scale, 4),
                f"{c.skew_degrees:.2f}",
                f"{c.aspect:.4f}",
                ", ".join(f"{v:.3f}" for v in c.k),
            ]
            for c in result.cameras
            if isinstance(c, AffineCamera)
        ]
        parts.append(
            '<p class="help">Affine cameras have no focal length or centre: a scale '
            "(pixels per world unit), and how far their image axes are from "
            "perpendicular and equal length (0° and 1 for exact data).</p>"
        )
        parts.append(
            _grid(["camera", "scale px/unit", "skew °", "aspect", "viewing direction"], rows)
        )
    evaluation = result.evaluation
    if evaluation:
        cameras = (evaluation.get("cameras") or {}).get("cameras") or []
        unit = " m" if is_metric(result) else ""
        rows = [
            [
                escape(c.get("name")),
                number_text(c.get("focal_px"), 5),
                number_text(c.get("reference_focal_px"), 5),
                number_text(c.get("focal_error_percent")),
                number_text(c.get("principal_point_error_px")),
                number_text(c.get("centre_error")),
                number_text(c.get("orientation_error_deg")),
            ]
            for c in cameras
        ]
        parts.append(
            f"<h3>Against the reference {escape(evaluation.get('reference_calibration'))}</h3>"
        )
        parts.append(
            _grid(
                [
                    "camera",
                    "focal px",
                    "reference px",
                    "error %",
                    "principal point error px",
                    f"centre error{unit}",
                    "orientation error °",
                ],
                rows,
            )
        )
        point_rows = []
        for key, label in _ALIGNMENTS:
            item = evaluation.get(key) or {}
            if item:
                point_rows.append(
                    [
                        label,
                        *(
                            number_text(item.get(k))
                            for k in ("n_pairs", "mean", "median", "rms", "p95")
                        ),
                    ]
                )
        if point_rows:
            parts.append(
                "<p class='help'>3-D points against "
                f"{escape(evaluation.get('reference_points'))}</p>"
            )
            parts.append(
                _grid(
                    [
                        "aligned",
                        "pairs",
                        f"mean{unit}",
                        f"median{unit}",
                        f"rms{unit}",
                        f"p95{unit}",
                    ],
                    point_rows,
                )
            )
    return "".join(parts)
