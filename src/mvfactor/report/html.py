"""The report's page: one self-contained HTML file, every script and style inlined.

:func:`build_report` assembles the page (a Content-Security-Policy that forbids loading
anything, plotly.js, the data of :mod:`mvfactor.report.data`, the static parts of
:mod:`mvfactor.report.summary`, the page's own script and style from ``report_assets/``);
:func:`write_report` writes it into the output folder, atomically.
"""

from __future__ import annotations

import importlib.util
import json
from importlib import resources
from pathlib import Path
from typing import Any

from mvfactor import __version__
from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike, final_folder, to_jsonable, write_text_atomic
from mvfactor.io.result_folder import ResultFolder, read_result_folder
from mvfactor.report.data import MAX_FRAMES, recovery_error, report_data
from mvfactor.report.summary import (
    calibration_html,
    escape,
    number_text,
    overview,
    points_uncertainty_html,
)

#: The name of the report in the output folder.
REPORT_FILE = "report.html"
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
    cards, table = overview(result, data)
    inputs = result.summary.get("inputs") or [str(result.folder)]
    title = f"mvfactor report: {Path(str(inputs[0])).name or final_folder(result.folder).name}"
    notes = list(result.notes)
    _, why_not_ep = recovery_error(result, result.reproject())
    sections = [
        '<section id="overview"><h2>Summary</h2>',
        cards,
        table,
        "</section>",
        *_motion_section(data),
        *_cameras_section(data, notes),
        *_quality_section(result, data, why_not_ep),
        *_closing_sections(result, notes),
    ]
    return _page(result, title, sections, data, plotly)


def _motion_section(data: dict[str, Any]) -> list[str]:
    """Return the 3-D player: its help, the controls (play, frame, speed, view) and its plot."""
    return [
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
    ]


def _cameras_section(data: dict[str, Any], notes: list[str]) -> list[str]:
    """Return each camera's observed against reprojected points: images, series, heat maps."""
    detections = data["obs"] is not None
    sections = [
        '<section id="cameras2d"><h2>Each camera: observed against reprojected</h2>',
        '<p class="help">The image of every camera at the player\'s frame: the detections '
        "(grey crosses) and the 3-D points projected back (blue).</p>"
        if detections
        else '<p class="note warn">The detections could not be re-read, so only the '
        f"reprojected points are shown: {escape('; '.join(notes) or 'unknown reason')}.</p>",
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
    return sections


def _quality_section(result: ResultFolder, data: dict[str, Any], why_not_ep: str) -> list[str]:
    """Return the quality panels: uncertainty, errors, e_p(t), singular values, counts, sync."""
    sections = ['<section id="quality"><h2>Quality</h2>']
    sections.append(points_uncertainty_html(result.summary))
    if data["obs"] is not None:
        sections += [
            "<h3>Reprojection error per frame</h3>",
            '<div id="perframe" class="plot"></div>',
            "<h3>Reprojection error per keypoint</h3>",
            '<div id="perpoint" class="plot"></div>',
        ]
    if data["ep"] is not None:
        sections += [
            f"<h3>Relative recovery error e_p(t) in {escape(result.views[0])} (the paper's "
            "Eq. 6-7, cf. its Fig. 3)</h3>",
            '<p class="help">The distance of each recovered point from the centroid, relative '
            "to that of the first point, against the same ratio for the detections; 0 is "
            "exact.</p>",
            '<div id="recovery" class="plot"></div>',
        ]
    else:
        sections.append(f'<p class="note">{escape(why_not_ep)}.</p>')
    if data["sv"]:
        sections += _singular_values_panel(result, data["sv"])
    if data["counts"]:
        sections += ["<h3>Observations</h3>", '<div id="counts" class="plot"></div>']
    if data["sync"]:
        sections += _sync_panel(data["sync"])
    sections.append("</section>")
    return sections


def _singular_values_panel(result: ResultFolder, sv: list[float]) -> list[str]:
    """Return the panel of the singular values of W, with sigma4/sigma3 and the residual."""
    residual = number_text(result.summary.get("rank3_residual_rms_px"))
    return [
        "<h3>Singular values of the measurement matrix W</h3>",
        '<p class="help">Affine cameras make W rank 3: three large values (blue), the '
        "rest noise. "
        + (f"σ4/σ3 = {sv[3] / sv[2]:.3f}; " if len(sv) > 3 and sv[2] else "")
        + f"rank-3 residual {residual} px RMS.</p>",
        '<div id="singular" class="plot"></div>',
    ]


def _sync_panel(sync: dict[str, Any]) -> list[str]:
    """Return the panel of the motion signals before and after --sync auto."""
    offsets = ", ".join(
        f"{escape(view)} {float(value):+.2f}"
        for view, value in zip(sync["views"], sync["offsets"], strict=True)
    )
    return [
        "<h3>Synchronisation (--sync auto)</h3>",
        "<p class=\"help\">Each camera's motion signal (its keypoints' image speeds, "
        "normalised per keypoint) as read (top) and after the estimated time offsets "
        f"(bottom; frames added to each camera's numbers: {offsets}): synchronised "
        "cameras peak together.</p>",
        '<div id="sync" class="plot"></div>',
    ]


def _closing_sections(result: ResultFolder, notes: list[str]) -> list[str]:
    """Return the cameras' tables and what the result cannot know (ambiguities, notes)."""
    return [
        '<section id="calibration"><h2>Cameras</h2>',
        calibration_html(result),
        "</section>",
        '<section id="notes"><h2>What the result cannot know</h2><ul class="plain">',
        "".join(f"<li>{escape(a)}</li>" for a in result.summary.get("ambiguities") or []),
        "".join(f"<li>{escape(n)}.</li>" for n in notes),
        "</ul></section>",
    ]


def _page(
    result: ResultFolder, title: str, sections: list[str], data: dict[str, Any], plotly: str
) -> str:
    """Return the whole page: the head (policy, style, scripts), the sections, the data."""
    payload = json.dumps(to_jsonable(data), separators=(",", ":"), allow_nan=False)
    payload = payload.replace("</", "<\\/")  # JSON reads the escape back as "/"
    page = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f'<meta http-equiv="Content-Security-Policy" content="{_CSP}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(title)}</title>",
        f"<style>{_asset('report.css')}</style>",
        f"<script>{_EARLY_SCRIPT}</script>",
        f"<script>{_inline_script(plotly)}</script>",
        "</head><body>",
        f"<header><h1>{escape(title)}</h1><div class='sub'>{escape(final_folder(result.folder))} "
        "· mvfactor "
        f"{escape(__version__)}</div></header>",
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
