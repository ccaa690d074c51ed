"""An interactive HTML report of a reconstruction: one self-contained file, opened offline.

:func:`write_report` reads an output folder of ``mvfactor reconstruct`` (see
:mod:`mvfactor.io.result_folder`) and writes ``report.html`` into it: a summary table to
read in ten seconds, a 3-D player of the recovered motion (the skeleton of the keypoint set
when it is known, the cameras where they were recovered; play, pause, frame slider, speed,
orbit and zoom), for every camera the observed 2-D points against the reprojected ones
(image view at the player's frame, x and y over time per keypoint, a heat map of the
reprojection error per keypoint and frame), the error per frame and per keypoint, the
paper's relative recovery error e_p(t) for affine cameras, the singular values of W, the
counts of observations used, down-weighted, rejected and withheld, the intrinsics and,
after ``mvfactor evaluate``, the errors against the reference. A result of several people
(``--people all``) shows everyone, each person's keypoints and skeleton in a colour of
their own, and lists the people in the summary table.

The charts are drawn by **plotly.js**, inlined whole: the page loads nothing from anywhere
(a Content-Security-Policy in the page forbids it), so it can be mailed, archived or opened
on a machine without a network. Why plotly.js:

- one library draws everything the report needs -- a WebGL 3-D scene with orbit and zoom,
  line charts, bar charts and heat maps with hover read-outs, zoom, pan and PNG export --
  so the report's own script is a few hundred lines of glue, not a charting library;
- its single-file UMD build ships inside the ``plotly`` Python package
  (``plotly/package_data/plotly.min.js``, MIT licence), so it is installed and updated by
  pip like any dependency (``pip install 'mvfactor[report]'``) and nothing is committed
  here; mvfactor does not import the Python package, it only reads that file;
- it is well kept (monthly releases) and renders alike in every current browser.

The price is size: plotly.js is about 4.8 MB, so a report is about 5 MB. three.js would be
smaller (about 0.7 MB) but ships as ES modules only (no inline-able single file since r160)
and draws no charts; the 2-D charts would then have to be written here. On the Pose2Sim demo
(4 cameras, 25 keypoints, 100 frames) the data and the page's own code add about 0.35 MB:
its report is 5.2 MB. The data are rounded (0.1 px; 0.1 mm for metric results, 1e-5 of
the body's extent otherwise) and stored once as flat JSON arrays; the reprojection errors
are computed in the page. Recordings longer than ``max_frames`` frames are shown at every
k-th frame (the page says so), which keeps a report of a long recording to a few MB too.
"""

from __future__ import annotations

import html
import importlib.util
import json
import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mvfactor import __version__
from mvfactor.cameras import AffineCamera
from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike, final_folder, to_jsonable, write_text_atomic
from mvfactor.io.calibration import CalibratedCamera
from mvfactor.io.result_folder import ResultFolder, read_result_folder
from mvfactor.skeletons import skeleton_of_people

__all__ = [
    "MAX_FRAMES",
    "REPORT_FILE",
    "build_report",
    "plotly_js",
    "recovery_error",
    "write_report",
]

FloatArray = NDArray[np.float64]

#: The name of the report in the output folder.
REPORT_FILE = "report.html"
#: Recordings longer than this are shown at every k-th frame.
MAX_FRAMES = 2000
#: The colours of the people of a result of several people, person 1's first.
PERSON_COLOURS = (
    "#d0342c",
    "#2e8b57",
    "#8a2be2",
    "#ff8c00",
    "#008b8b",
    "#c71585",
    "#556b2f",
    "#4169e1",
)

_NEEDS_PLOTLY = (
    "the HTML report needs plotly.js, shipped with the plotly package: "
    "pip install 'mvfactor[report]'"
)
_CSP = (
    "default-src 'none'; script-src 'unsafe-inline' 'unsafe-eval'; style-src 'unsafe-inline'; "
    "img-src data: blob:; font-src data:; worker-src blob:; connect-src 'none'; "
    "form-action 'none'; base-uri 'none'"
)
_EARLY_SCRIPT = """window.__mvf = {errors: [], violations: [], drawn: {}, rects: {},
  advanced: 0, frame: null, shown: null, ready: false};
(function () {
  function save() {
    var el = document.getElementById("mvf-state");
    if (el) el.textContent = JSON.stringify(window.__mvf);
  }
  window.addEventListener("error", function (e) {
    window.__mvf.errors.push(String(e.message || e.type)); save();
  });
  window.addEventListener("unhandledrejection", function (e) {
    window.__mvf.errors.push("unhandled rejection: " + String(e.reason)); save();
  });
  document.addEventListener("securitypolicyviolation", function (e) {
    window.__mvf.violations.push(e.violatedDirective + " " + e.blockedURI); save();
  });
})();"""


def plotly_js_path() -> Path:
    """Return the path of plotly.js as the installed ``plotly`` package ships it.

    Raises
    ------
    InputError
        When the plotly package is not installed (``pip install 'mvfactor[report]'``).

    """
    spec = importlib.util.find_spec("plotly")  # finds the package without importing it
    locations = list(spec.submodule_search_locations or []) if spec else []
    for location in locations:
        path = Path(location) / "package_data" / "plotly.min.js"
        if path.is_file():
            return path
    raise InputError(_NEEDS_PLOTLY)


def plotly_js() -> str:
    """Return the text of plotly.js (see :func:`plotly_js_path`)."""
    return plotly_js_path().read_text(encoding="utf-8")


def _asset(name: str) -> str:
    return resources.files("mvfactor").joinpath("report_assets", name).read_text("utf-8")


def _inline_script(code: str) -> str:
    """Make JavaScript safe inside <script>: no `</script` or `<!--` can end it early."""
    for needle, safe in (
        ("</script", "<\\/script"),
        ("</SCRIPT", "<\\/SCRIPT"),
        ("<!--", "<\\!--"),
    ):
        code = code.replace(needle, safe)
    return code


def _rounded(values: FloatArray, decimals: int) -> list[Any]:
    """Flat list of ``values`` rounded to ``decimals``, NaN as None (JSON null)."""
    flat = np.round(np.asarray(values, dtype=np.float64).ravel(), decimals)
    out: list[Any] = to_jsonable(flat)
    return out


def _is_metric(result: ResultFolder) -> bool:
    units = str(result.summary.get("units", ""))
    return units.startswith("m (") or result.summary.get("camera_model") == "calibrated"


def _range(points: FloatArray) -> list[list[float]]:
    """Per axis [low, high] of finite points, padded by 5 % (never empty)."""
    finite = points[np.isfinite(points).all(axis=1)]
    if finite.size == 0:
        return [[-1.0, 1.0]] * 3
    low, high = finite.min(axis=0), finite.max(axis=0)
    pad = 0.05 * max(float(np.max(high - low)), 1e-9)
    return [[float(a - pad), float(b + pad)] for a, b in zip(low, high, strict=True)]


def _camera_geometry(
    cameras: tuple[AffineCamera, ...] | tuple[CalibratedCamera, ...],
    points: FloatArray,
    unit: str,
) -> list[dict[str, Any]]:
    """Line drawings of the cameras in the world: pinhole frustums, affine directions."""
    finite = points[np.isfinite(points).all(axis=1)]
    centre = finite.mean(axis=0) if finite.size else np.zeros(3)
    radius = float(np.max(np.linalg.norm(finite - centre, axis=1))) if finite.size else 1.0
    radius = radius or 1.0
    pinhole = [c for c in cameras if isinstance(c, CalibratedCamera)]
    distance = (
        float(np.mean([np.linalg.norm(c.centre - centre) for c in pinhole])) if pinhole else 0.0
    )
    drawings = []
    for camera in cameras:
        if isinstance(camera, CalibratedCamera):
            apex = camera.centre
            width, height = camera.size
            corners_px = np.array([[0, 0, 1], [width, 0, 1], [width, height, 1], [0, height, 1]])
            rays = np.linalg.solve(camera.matrix, corners_px.T.astype(np.float64)).T
            corners = apex + 0.15 * distance * rays @ camera.rotation_matrix
            label = apex
            focal = 0.5 * (camera.matrix[0, 0] + camera.matrix[1, 1])
            note = (
                f"{camera.name}: centre ({', '.join(f'{v:.3g}' for v in apex)}) {unit}, "
                f"focal length {focal:.0f} px"
            )
        else:
            axes = camera.rotation
            apex = centre - 2.2 * radius * axes[2]
            half = 0.3 * radius
            corners = np.array(
                [apex + half * (sx * axes[0] + sy * axes[1]) for sx, sy in _SQUARE],
                dtype=np.float64,
            )
            label = apex
            note = (
                f"{camera.name}: an affine camera has a viewing direction but no position; "
                "drawn at an arbitrary distance"
            )
        lines: list[list[float | None]] = [[], [], []]
        segments = [(apex, corner) for corner in corners]
        segments += [(corners[k], corners[(k + 1) % 4]) for k in range(4)]
        if isinstance(camera, AffineCamera):
            segments.append((apex, apex + 1.2 * radius * camera.rotation[2]))
        for a, b in segments:
            for axis in range(3):
                lines[axis].extend([float(a[axis]), float(b[axis]), None])
        drawings.append(
            {"name": camera.name, "lines": lines, "label": label.tolist(), "note": note}
        )
    return drawings


_SQUARE = ((-1, -1), (1, -1), (1, 1), (-1, 1))


def _up_and_eye(result: ResultFolder) -> tuple[dict[str, float], dict[str, float]]:
    """Return the 3-D view's up direction (the world's) and a first view from camera 1."""
    world = result.summary.get("world") or {}
    axis = world.get("up_axis") if world.get("up", "none") != "none" else None
    up = np.array([0.0, 1.0, 0.0]) if axis == "y" else np.array([0.0, 0.0, 1.0])
    if axis is None:  # camera 1's axes: image y points down
        up = np.array([0.0, -1.0, 0.0])
    first = result.cameras[0]
    looking = first.rotation[2] if isinstance(first, AffineCamera) else first.rotation_matrix[2]
    eye = -looking + 0.35 * up
    eye = 1.3 * eye / np.linalg.norm(eye)
    return dict(zip("xyz", up.tolist(), strict=True)), dict(zip("xyz", eye.tolist(), strict=True))


def recovery_error(result: ResultFolder, reprojected: FloatArray) -> tuple[FloatArray | None, str]:
    """Return the paper's e_p(t) in camera 1 (Eq. 6-7) for affine cameras, or None and why."""
    from mvfactor.metrics import relative_recovery_error

    if not result.is_affine:
        return None, (
            "e_p(t) (Eq. 6-7) measures affine reconstructions; for pinhole cameras the "
            "reprojection errors above are the measure"
        )
    if result.tracks is None:
        return None, "e_p(t) needs the input detections, which could not be re-read"
    xy = result.tracks.xy
    columns = np.all(np.isfinite(xy[..., 0]), axis=0) & np.isfinite(reprojected[0, ..., 0])
    if not columns.any():
        return None, "no point is seen by every camera and reconstructed: e_p(t) is undefined"
    # Eq. 2: centred by the centroid of the points seen by every view; the recovered points
    # by the centroid of their own reprojections over the same points (an affine camera
    # maps the 3-D centroid to the centroid of the images).
    measured = xy[0] - xy[0][columns].mean(axis=0)
    recovered = reprojected[0] - reprojected[0][columns].mean(axis=0)
    measured[~columns] = np.nan
    t, p = (int(i) for i in np.argwhere(columns)[0])
    return relative_recovery_error(measured, recovered, reference=(t, p)), ""


def _skeleton(result: ResultFolder) -> tuple[str | None, tuple[tuple[int, int], ...]]:
    """Return the keypoint set and the bones of the result's points (each person's)."""
    keypoints = (result.summary.get("input") or {}).get("keypoints")
    return skeleton_of_people(result.points, result.people, keypoints)


def _person_of(result: ResultFolder) -> list[int]:
    """Return, for each point of a result of several people, the index of its person."""
    from mvfactor.people.layout import split_person_point

    people = list(result.people or ())
    return [people.index(split_person_point(label)[0]) for label in result.points]


def _person_colour(k: int) -> str:
    return PERSON_COLOURS[k % len(PERSON_COLOURS)]


def report_data(result: ResultFolder, max_frames: int = MAX_FRAMES) -> dict[str, Any]:
    """Return the JSON-ready data the page draws (see ``report_assets/report.js``).

    Parameters
    ----------
    result : ResultFolder
    max_frames : int
        Longer recordings are shown at every k-th frame, k = ceil(n_frames / max_frames).

    """
    summary = result.summary
    n_frames = len(result.frames)
    stride = max(1, math.ceil(n_frames / max_frames))
    keep = np.arange(0, n_frames, stride)
    xyz = result.points3d[keep]
    metric = _is_metric(result)
    extent = np.nanmax(np.abs(xyz)) if np.isfinite(xyz).any() else 1.0
    decimals = 4 if metric else max(0, math.ceil(-math.log10(max(float(extent), 1e-12) * 1e-5)))
    reprojected = result.reproject()
    observed = result.tracks.xy if result.tracks is not None else None
    unit = "m" if metric else "units"
    _, bones = _skeleton(result)
    cameras3d = _camera_geometry(result.cameras, result.points3d.reshape(-1, 3), unit)
    camera_points = np.array(
        [
            [x, y, z]
            for c in cameras3d
            for x, y, z in zip(*c["lines"], strict=True)
            if x is not None and y is not None and z is not None
        ]
    ).reshape(-1, 3)
    body = result.points3d.reshape(-1, 3)
    up, eye = _up_and_eye(result)
    data: dict[str, Any] = {
        "views": list(result.views),
        "points": list(result.points),
        "frames": result.frames[keep].tolist(),
        "fps": result.fps,
        "stride": stride,
        "bones": [list(b) for b in bones],
        "xyz": _rounded(xyz, decimals),
        "up": up,
        "eye": eye,
        "ranges": {"body": _range(body), "all": _range(np.vstack([body, camera_points]))},
        "cameras3d": cameras3d,
        "rep": [_rounded(reprojected[v, keep], 1) for v in range(len(result.views))],
        "obs": None,
        "image": [],
    }
    for v, camera in enumerate(result.cameras):
        if isinstance(camera, CalibratedCamera):
            width, height = camera.size
            data["image"].append([0.0, float(width), 0.0, float(height)])
        else:
            both = [reprojected[v]] + ([observed[v]] if observed is not None else [])
            pixels = np.concatenate([b.reshape(-1, 2) for b in both])
            pixels = pixels[np.isfinite(pixels).all(axis=1)]
            if not pixels.size:
                pixels = np.array([[0.0, 0.0], [1.0, 1.0]])
            low, high = pixels.min(axis=0), pixels.max(axis=0)
            pad = 0.05 * float(np.max(high - low) or 1.0)
            data["image"].append([low[0] - pad, high[0] + pad, low[1] - pad, high[1] + pad])
    data["image"] = to_jsonable(np.round(np.asarray(data["image"]), 1))
    if observed is not None:
        data["obs"] = [_rounded(observed[v, keep], 1) for v in range(len(result.views))]
        error = np.linalg.norm(observed - reprojected, axis=-1)
        finite = error[np.isfinite(error)]
        data["heat_max"] = float(np.ceil(np.percentile(finite, 99))) if finite.size else 1.0
        with np.errstate(invalid="ignore"):
            per_point = np.sqrt(np.nanmean(error**2, axis=(0, 1)))
        data["worst_point"] = int(np.nanargmax(per_point)) if np.isfinite(per_point).any() else 0
    ep, _ = recovery_error(result, reprojected)
    data["ep"] = _rounded(ep[keep], 4) if ep is not None else None
    data["ep_view"] = result.views[0]
    singular = summary.get("singular_values") or summary.get("singular_values_median_over_frames")
    data["sv"] = [float(s) for s in singular[:30]] if singular else None
    data["sv_label"] = (
        "singular value of W" if summary.get("singular_values") else "median over frames"
    )
    data["counts"] = _observation_counts(summary)
    if result.people is not None:
        data["people"] = [f"person {p}" for p in result.people]
        data["person_of"] = _person_of(result)
        data["person_colours"] = [_person_colour(k) for k in range(len(result.people))]
    data["sync"] = _sync_signals(summary.get("sync"))
    return data


def _sync_signals(sync: Any) -> dict[str, Any] | None:
    """Return the motion signals before and after --sync auto for the report, or None."""
    if not isinstance(sync, dict) or "signals_before" not in sync:
        return None
    return {
        "views": list(sync.get("offsets_frames", {})),
        "offsets": list(sync.get("offsets_frames", {}).values()),
        "before": sync["signals_before"],
        "after": sync.get("signals_after"),
    }


def _observation_counts(summary: dict[str, Any]) -> dict[str, int] | None:
    counts = summary.get("counts") or {}
    robust = summary.get("robust")
    if robust:
        return {
            "used": int(robust.get("observations_used", 0)),
            "down-weighted": int(robust.get("observations_down_weighted", 0)),
            "rejected": int(robust.get("observations_rejected", 0)),
            "alone (one view)": int(robust.get("observations_alone", 0)),
        }
    if "observations" in counts:
        used = int(counts.get("observations_used", 0))
        return {"used": used, "not used": max(0, int(counts["observations"]) - used)}
    return None


# -------------------------------------------------------------------------------------------
# The page's static parts, written here so that they show even without JavaScript.


def _e(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        if not math.isfinite(value):
            return "–"
        return f"{value:.{digits}g}" if abs(value) < 1e4 else f"{value:,.0f}"
    return str(value)


def _rows(rows: list[tuple[str, str]], css: str = "summary") -> str:
    body = "".join(f"<tr><th>{_e(k)}</th><td>{v}</td></tr>" for k, v in rows)
    return f'<table class="{css}">{body}</table>'


def _grid(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join(
        "<tr>"
        + "".join(f'<td class="num">{c}</td>' if k else f"<td>{c}</td>" for k, c in enumerate(row))
        + "</tr>"
        for row in rows
    )
    return f'<table class="grid"><tr>{head}</tr>{body}</table>'


def _card(value: str, label: str, level: str = "") -> str:
    return (
        f'<div class="card {level}"><div class="value">{_e(value)}</div>'
        f'<div class="label">{_e(label)}</div></div>'
    )


def _overview(result: ResultFolder, data: dict[str, Any]) -> tuple[str, str]:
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
                    f"{1000 * error:.1f} mm" if _is_metric(result) else _fmt(error),
                    f"3-D error against the reference (mean), {how}",
                )
            )
    set_name, bones = _skeleton(result)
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
        ("Input", _e(", ".join(map(str, inputs))) or "–"),
        (
            "Keypoints",
            _e(
                f"{n_keypoints}, {set_name}"
                if set_name
                else f"{n_keypoints} (no known skeleton: points only)"
            ),
        ),
        *_people_rows(result),
        ("Cameras", _e(", ".join(result.views))),
        (
            "Frames",
            _e(
                f"{len(result.frames)} ({result.frames[0]}–{result.frames[-1]})"
                + (
                    f", {result.fps:g} Hz, {len(result.frames) / result.fps:.2f} s"
                    if result.fps
                    else ", frame rate unknown"
                )
            ),
        ),
        ("Method", _e(method)),
        (
            "Reconstructed",
            _e(
                f"{n_done} of {n_total} (frame, keypoint) pairs; "
                f"{counts.get('points_left_out', n_total - n_done)} left out"
                + (
                    f", {robust.get('points_withheld')} of them withheld (their views disagree)"
                    if robust
                    else ""
                )
            ),
        ),
        ("Observations", _e(_observation_text(s))),
        ("Reprojection RMS", _e(", ".join(f"{v} {_fmt(r, 3)} px" for v, r in rms.items()))),
        ("World frame", _e(_world_text(world, s.get("camera_model")))),
        ("Units", _e(s.get("units", "–"))),
    ]
    if "intrinsics" in calibration:
        rows.append(
            (
                "Focal lengths",
                _e(
                    ", ".join(
                        f"{item['name']} {item['focal_px']:.0f} px"
                        for item in calibration["intrinsics"]
                    )
                ),
            )
        )
    if calibration.get("uncertainty"):
        rows.append(("Uncertainty (1 sigma)", _e(_uncertainty_text(calibration["uncertainty"]))))
    quality = calibration.get("quality")
    if quality:
        verdict = quality.get("status", "?")
        if quality.get("reasons"):
            verdict += ": " + "; ".join(quality["reasons"])
        rows.append(("Calibration quality", _e(verdict)))
    rows.extend((name, _e(text)) for name, text in mirror_rows(calibration, world, s))
    start = calibration.get("start") or {}
    if start.get("kept"):
        rows.append(("Start", _e(f"kept {start['kept']} of {len(start['hypotheses'])} tried")))
    if evaluation:
        rows.append(("Against reference", _e(_evaluation_text(evaluation, _is_metric(result)))))
    if data.get("stride", 1) > 1:
        rows.append(
            (
                "Shown",
                _e(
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
        f'<span style="color:{_person_colour(k)}">&#9632;</span> person {p}'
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


def _world_text(world: dict[str, Any], camera_model: Any = None) -> str:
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
            f"focal length within {_fmt(summary.get('max_abs_focal_error_percent'))} %, "
            f"centres within {_fmt(summary.get('max_centre_error'))}"
            f"{' m' if metric else ''}, orientation within "
            f"{_fmt(summary.get('max_orientation_error_deg'))}°"
        )
    for key, how in _ALIGNMENTS:
        points = evaluation.get(key) or {}
        if points:
            parts.append(
                f"3-D mean error {_fmt(points.get('mean'))}{' m' if metric else ''} {how}"
            )
    return "; ".join(parts) + f" ({evaluation.get('reference_calibration', 'reference')})"


def _points_uncertainty_html(summary: dict[str, Any]) -> str:
    """Return the 3-D uncertainty panel: overall figures, then each keypoint's median as a bar."""
    uncertainty = (summary.get("points3d") or {}).get("uncertainty")
    if not uncertainty:
        return '<p class="note">No 3-D uncertainty was computed for this result.</p>'
    from mvfactor.reconstruct import length_unit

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
        rows.append([_e(name), _fmt(value), f'<div style="width:12em">{bar}</div>'])
    return "".join(
        [
            '<h3 id="uncertainty">3-D uncertainty of the points</h3>',
            f'<p class="help">Each point\'s standard deviation (the RMS length of its '
            f"position error after one similarity aligns the whole result): median "
            f"{_fmt(uncertainty.get('median'))} {_e(unit)}, 90th percentile "
            f"{_fmt(uncertainty.get('p90'))} {_e(unit)}, "
            f"{_fmt(uncertainty.get('median_percent_of_size'))}% of the subject's size. "
            f"It includes {_e(uncertainty.get('source'))}; errors the camera model does not "
            "describe are not in it.</p>",
            _grid(["keypoint", f"median sigma ({_e(unit)})", ""], rows),
        ]
    )


def _calibration_html(result: ResultFolder) -> str:
    pinhole = [c for c in result.cameras if isinstance(c, CalibratedCamera)]
    parts = []
    if pinhole:
        rows = [
            [
                _e(c.name),
                f"{c.size[0]} × {c.size[1]}",
                _fmt(float(c.matrix[0, 0]), 5),
                _fmt(float(c.matrix[1, 1]), 5),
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
                _e(c.name),
                _fmt(c.scale, 4),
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
        unit = " m" if _is_metric(result) else ""
        rows = [
            [
                _e(c.get("name")),
                _fmt(c.get("focal_px"), 5),
                _fmt(c.get("reference_focal_px"), 5),
                _fmt(c.get("focal_error_percent")),
                _fmt(c.get("principal_point_error_px")),
                _fmt(c.get("centre_error")),
                _fmt(c.get("orientation_error_deg")),
            ]
            for c in cameras
        ]
        parts.append(
            f"<h3>Against the reference {_e(evaluation.get('reference_calibration'))}</h3>"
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
                        *(_fmt(item.get(k)) for k in ("n_pairs", "mean", "median", "rms", "p95")),
                    ]
                )
        if point_rows:
            parts.append(
                f"<p class='help'>3-D points against {_e(evaluation.get('reference_points'))}</p>"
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


def build_report(
    folder: PathLike, *, max_frames: int = MAX_FRAMES, result: ResultFolder | None = None
) -> str:
    """Return the text of the HTML report of an output folder.

    Parameters
    ----------
    folder : path
        An output folder of ``mvfactor reconstruct``.
    max_frames : int
        Longer recordings are shown at every k-th frame.
    result : ResultFolder, optional
        The folder already read (:func:`mvfactor.io.result_folder.read_result_folder`).

    Returns
    -------
    str
        One self-contained HTML page (UTF-8): every script and style inlined.

    Raises
    ------
    InputError
        The folder is not a complete output folder, or plotly is not installed.

    """
    plotly = plotly_js()  # fail before the work when it is missing
    result = result if result is not None else read_result_folder(folder)
    data = report_data(result, max_frames)
    cards, table = _overview(result, data)
    inputs = result.summary.get("inputs") or [str(result.folder)]
    title = f"mvfactor report: {Path(str(inputs[0])).name or final_folder(result.folder).name}"
    notes = list(result.notes)
    _, why_not_ep = recovery_error(result, result.reproject())
    detections = data["obs"] is not None
    sections = [
        '<section id="overview"><h2>Summary</h2>',
        cards,
        table,
        "</section>",
        '<section id="motion"><h2>The recovered motion</h2>',
        '<p class="help">Drag to orbit, scroll to zoom, click a legend entry to hide it. '
        "Space plays and pauses, the arrow keys step. "
        + (
            "The skeleton is that of the keypoint set. "
            if data["bones"]
            else "No known keypoint set: the points are drawn without a skeleton. "
        )
        + "</p>",
        '<div class="controls"><button id="play" type="button">▶ play</button>'
        '<input id="frame-slider" type="range" min="0" max="0" value="0" step="1" '
        'aria-label="frame">'
        '<span id="frame-label"></span><label>speed <select id="speed">'
        + "".join(
            f'<option value="{v}"{" selected" if v == "1" else ""}>{v}×</option>'
            for v in ("0.1", "0.25", "0.5", "1", "2", "4")
        )
        + '</select></label><button id="view-body" type="button">fit body</button>'
        '<button id="view-all" type="button">show cameras</button></div>',
        '<div id="player3d" class="plot"></div>',
        "</section>",
        '<section id="cameras2d"><h2>Each camera: observed against reprojected</h2>',
        '<p class="help">The image of every camera at the player\'s frame: the detections '
        "(grey crosses) and the 3-D points projected back (blue).</p>"
        if detections
        else '<p class="note warn">The detections could not be re-read, so only the '
        f"reprojected points are shown: {_e('; '.join(notes) or 'unknown reason')}.</p>",
        '<div id="images2d" class="plot"></div>',
    ]
    if detections:
        sections += [
            "<h3>Over time</h3>",
            '<div class="controls"><label>keypoint <select id="keypoint"></select></label>'
            '<span class="note">(the one with the largest error first)</span></div>',
            '<div id="series2d" class="plot"></div>',
            "<h3>Reprojection error per keypoint and frame</h3>",
            '<p class="help">Distance between each detection and its reprojection, pixels; '
            "grey: not detected or not reconstructed. Every detection counts here, also "
            "those the fit rejected (the summary's RMS counts the used ones only). Click a "
            "cell to see that keypoint and frame.</p>",
            '<div id="heatmaps" class="plot"></div>',
        ]
    sections.append("</section>")
    sections.append('<section id="quality"><h2>Quality</h2>')
    sections.append(_points_uncertainty_html(result.summary))
    if detections:
        sections += [
            "<h3>Reprojection error per frame</h3>",
            '<div id="perframe" class="plot"></div>',
            "<h3>Reprojection error per keypoint</h3>",
            '<div id="perpoint" class="plot"></div>',
        ]
    if data["ep"] is not None:
        sections += [
            f"<h3>Relative recovery error e_p(t) in {_e(result.views[0])} (the paper's "
            "Eq. 6-7, cf. its Fig. 3)</h3>",
            '<p class="help">The distance of each recovered point from the centroid, relative '
            "to that of the first point, against the same ratio for the detections; 0 is "
            "exact.</p>",
            '<div id="recovery" class="plot"></div>',
        ]
    else:
        sections.append(f'<p class="note">{_e(why_not_ep)}.</p>')
    if data["sv"]:
        sections += [
            "<h3>Singular values of the measurement matrix W</h3>",
            '<p class="help">Affine cameras make W rank 3: three large values (blue), the '
            "rest noise. "
            + (
                f"σ4/σ3 = {data['sv'][3] / data['sv'][2]:.3f}; "
                if len(data["sv"]) > 3 and data["sv"][2]
                else ""
            )
            + f"rank-3 residual {_fmt(result.summary.get('rank3_residual_rms_px'))} px RMS.</p>",
            '<div id="singular" class="plot"></div>',
        ]
    if data["counts"]:
        sections += ["<h3>Observations</h3>", '<div id="counts" class="plot"></div>']
    if data["sync"]:
        offsets = ", ".join(
            f"{_e(view)} {float(value):+.2f}"
            for view, value in zip(data["sync"]["views"], data["sync"]["offsets"], strict=True)
        )
        sections += [
            "<h3>Synchronisation (--sync auto)</h3>",
            "<p class=\"help\">Each camera's motion signal (its keypoints' image speeds, "
            "normalised per keypoint) as read (top) and after the estimated time offsets "
            f"(bottom; frames added to each camera's numbers: {offsets}): synchronised "
            "cameras peak together.</p>",
            '<div id="sync" class="plot"></div>',
        ]
    sections.append("</section>")
    sections += [
        '<section id="calibration"><h2>Cameras</h2>',
        _calibration_html(result),
        "</section>",
        '<section id="notes"><h2>What the result cannot know</h2><ul class="plain">',
        "".join(f"<li>{_e(a)}</li>" for a in result.summary.get("ambiguities") or []),
        "".join(f"<li>{_e(n)}.</li>" for n in notes),
        "</ul></section>",
    ]
    payload = json.dumps(to_jsonable(data), separators=(",", ":"), allow_nan=False)
    payload = payload.replace("</", "<\\/")  # JSON reads the escape back as "/"
    page = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f'<meta http-equiv="Content-Security-Policy" content="{_CSP}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title>",
        f"<style>{_asset('report.css')}</style>",
        f"<script>{_EARLY_SCRIPT}</script>",
        f"<script>{_inline_script(plotly)}</script>",
        "</head><body>",
        f"<header><h1>{_e(title)}</h1><div class='sub'>{_e(final_folder(result.folder))} "
        "· mvfactor "
        f"{_e(__version__)}</div></header>",
        "<main>",
        *sections,
        "</main>",
        '<pre id="mvf-state"></pre>',
        f'<script type="application/json" id="mvf-data">{payload}</script>',
        f"<script>{_inline_script(_asset('report.js'))}</script>",
        "</body></html>",
        "",
    ]
    return "\n".join(page)


def write_report(
    folder: PathLike, output: PathLike | None = None, *, max_frames: int = MAX_FRAMES
) -> Path:
    """Write the HTML report of an output folder (atomically) and return its path.

    Parameters
    ----------
    folder : path
        An output folder of ``mvfactor reconstruct``.
    output : path, optional
        The file to write; default ``folder / "report.html"``.
    max_frames : int
        Longer recordings are shown at every k-th frame.

    Returns
    -------
    Path

    """
    from mvfactor import progress

    with progress.task("writing the HTML report"):
        text = build_report(folder, max_frames=max_frames)
        path = Path(output) if output is not None else Path(folder) / REPORT_FILE
        write_text_atomic(path, text)
    return path
