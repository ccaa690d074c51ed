"""mvfactor report: one self-contained HTML page, checked as text and in a real browser."""

import html
import json
import math
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser

import numpy as np
import pytest
from PIL import Image

from helpers import assert_user_error, run, tree
from mvfactor import simulate
from mvfactor.io import read_points3d_csv, write_csv
from mvfactor.simulate import POINT_NAMES, SKELETON_EDGES

TRIAL = "pose2sim-demo/S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"


class Page(HTMLParser):
    """Every tag's attributes, the text of every script, and the text of one element."""

    def __init__(self, text):
        super().__init__()
        self.attributes, self.scripts, self.elements = [], [], {}
        self._script, self._id = None, None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        self.attributes.append((tag, dict(attrs)))
        if tag == "script":
            self._script = []
        self._id = dict(attrs).get("id")

    def handle_data(self, data):
        if self._script is not None:
            self._script.append(data)
        if self._id:
            self.elements[self._id] = self.elements.get(self._id, "") + data

    def handle_endtag(self, tag):
        if tag == "script" and self._script is not None:
            self.scripts.append("".join(self._script))
            self._script = None
        self._id = None


def assert_self_contained(text):
    """Nothing the page could load from outside itself."""
    page = Page(text)
    for tag, attrs in page.attributes:
        for name in ("src", "href", "action", "srcset", "poster", "data"):
            value = attrs.get(name)
            assert value is None or value.startswith(("#", "data:")), (tag, name, value)
        assert not (tag == "link" and "stylesheet" in attrs.get("rel", "")), attrs
    assert not re.search(r"@import|url\(\s*['\"]?(https?:|file:|//)", text)
    assert not re.search(r"(fetch|import)\(\s*[\"'`](https?:|file:|//|\.\.?/)", text)
    csp = [a for t, a in page.attributes if a.get("http-equiv") == "Content-Security-Policy"]
    assert csp and "default-src 'none'" in csp[0]["content"]
    assert "connect-src 'none'" in csp[0]["content"]
    return page


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """A simulated walk reconstructed by the CLI with --report (affine cameras)."""
    folder = tmp_path_factory.mktemp("report")
    simulation = simulate("walk", n_views=3, noise_px=0.5, dropout=0.02, seed=4)
    write_csv(folder / "tracks.csv", simulation.tracks)
    process = run(folder, "reconstruct", "tracks.csv", "-o", "out", "--fps", "10", "--report")
    assert process.returncode == 0, process.stderr
    return folder / "out", simulation


def page_data(text):
    return json.loads(Page(text).elements["mvf-data"])


def test_reconstruct_report_writes_a_self_contained_page(simulated):
    out, _ = simulated
    text = (out / "report.html").read_text(encoding="utf-8")
    page = assert_self_contained(text)
    assert "Plotly" in page.scripts[1]  # plotly.js inlined, not linked
    assert text.count("<script") == len(page.scripts) == 4  # state, plotly, data, report


def test_the_header_names_the_output_folder_not_its_temporary_name(simulated):
    out, _ = simulated
    header = re.search(r"<div class='sub'>(.*?)</div>", (out / "report.html").read_text())
    assert header is not None
    assert header.group(1).startswith("out ·"), header.group(1)
    assert "partial" not in header.group(1)


def test_the_data_are_the_result_rounded(simulated):
    out, simulation = simulated
    data = page_data((out / "report.html").read_text(encoding="utf-8"))
    stored = read_points3d_csv(out / "points3d.csv")
    assert data["points"] == list(POINT_NAMES) and data["frames"] == list(range(40))
    xyz = np.array([np.nan if v is None else v for v in data["xyz"]]).reshape(40, 15, 3)
    columns = [data["points"].index(name) for name in stored.points]
    expected = np.full((40, 15, 3), np.nan)
    expected[np.ix_(stored.frames, columns)] = stored.xyz
    np.testing.assert_array_equal(np.isnan(xyz), np.isnan(expected))
    extent = np.nanmax(np.abs(expected))
    np.testing.assert_allclose(xyz, expected, atol=1e-5 * extent, equal_nan=True)
    # the simulator's own bones, and its detections as they were read
    assert sorted(map(tuple, data["bones"])) == sorted(SKELETON_EDGES)
    obs = np.array([[np.nan if v is None else v for v in view] for view in data["obs"]])
    np.testing.assert_allclose(
        obs.reshape(3, 40, 15, 2), simulation.tracks.xy, atol=0.05 + 1e-9, equal_nan=True
    )
    # the paper's e_p(t) for these affine cameras is small but not zero (0.5 px noise)
    ep = np.array([np.nan if v is None else v for v in data["ep"]])
    assert 0 < np.nanmean(ep) < 0.05


def test_the_summary_table_says_what_summary_json_says(simulated):
    out, _ = simulated
    summary = json.loads((out / "summary.json").read_text())
    page = Page((out / "report.html").read_text(encoding="utf-8"))
    text = "".join(page.elements.values())
    html = (out / "report.html").read_text(encoding="utf-8")
    done = summary["counts"]["points_reconstructed"]
    assert f"{done} of {40 * 15} (frame, keypoint) pairs" in html
    assert f"{100 * done / 600:.1f} %" in html
    for view, item in summary["reprojection_error_px"].items():
        assert f"{view} {item['rms']:.3g} px" in html
    assert "Algorithm S, weak-perspective cameras" in html
    assert "40 (0–39), 10 Hz, 4.00 s" in html
    assert text  # the data element is read


def test_a_long_recording_is_shown_at_every_kth_frame(simulated, tmp_path):
    out, _ = simulated
    process = run(tmp_path, "report", out, "-o", tmp_path / "r.html", "--max-frames", "15")
    assert process.returncode == 0, process.stderr
    text = (tmp_path / "r.html").read_text(encoding="utf-8")
    data = page_data(text)
    step = math.ceil(40 / 15)
    assert data["stride"] == step and data["frames"] == list(range(0, 40, step))
    assert len(data["xyz"]) == len(data["frames"]) * 15 * 3
    assert f"every {step}th frame" in text


def test_without_the_detections_the_report_says_so(simulated, tmp_path):
    out, _ = simulated
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    summary = (copy / "summary.json").read_text().replace("tracks.csv", "moved.csv")
    (copy / "summary.json").write_text(summary)
    process = run(tmp_path, "report", copy)
    assert process.returncode == 0, process.stderr
    text = (copy / "report.html").read_text(encoding="utf-8")
    assert page_data(text)["obs"] is None
    assert "could not be re-read" in text and 'id="heatmaps"' not in text
    assert_self_contained(text)


def test_the_evaluation_is_reported_when_there_is_one(simulated, tmp_path):
    out, _ = simulated
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    evaluation = {
        "reference_calibration": "wand.toml",
        "reference_points": "reference.trc",
        "cameras": {
            "summary": {
                "max_abs_focal_error_percent": 3.25,
                "max_centre_error": 0.0875,
                "max_orientation_error_deg": 0.625,
            },
            "cameras": [
                {
                    "name": "cam1",
                    "focal_px": 1700.0,
                    "reference_focal_px": 1650.0,
                    "focal_error_percent": 3.03,
                    "principal_point_error_px": 0.0,
                    "centre_error": 0.0875,
                    "orientation_error_deg": 0.625,
                }
            ],
        },
        "points_after_camera_transform": {
            "n_pairs": 600,
            "mean": 0.0968,
            "median": 0.0991,
            "rms": 0.1004,
            "p95": 0.1403,
        },
        "points_after_own_similarity": {
            "n_pairs": 600,
            "mean": 0.0213,
            "median": 0.0171,
            "rms": 0.0245,
            "p95": 0.0455,
        },
    }
    (copy / "evaluation.json").write_text(json.dumps(evaluation))
    process = run(tmp_path, "report", copy)
    assert process.returncode == 0, process.stderr
    text = (copy / "report.html").read_text(encoding="utf-8")
    for value in ("3.25", "0.0875", "0.625", "0.0213", "0.0455", "wand.toml"):
        assert value in text, value
    # the headline shows both 3-D errors, each saying how it was aligned (the flattering
    # one alone would hide that the cameras place the points 97 mm off)
    cards = re.findall(
        r'<div class="card[^"]*"><div class="value">(.*?)</div><div class="label">(.*?)</div>',
        text,
    )
    labelled = [html.unescape(" ".join(c)) for c in cards if "against the reference" in c[1]]
    assert len(labelled) == 2, cards
    assert "0.0968" in labelled[0] and "after the cameras' transform" in labelled[0]
    assert "0.0213" in labelled[1] and "after the points' own similarity" in labelled[1]
    assert '<td class="num">1700</td><td class="num">1650</td>' in text  # focal, reference


def test_an_incomplete_folder_is_one_line_and_no_report(simulated, tmp_path):
    out, _ = simulated
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    (copy / "report.html").unlink()
    (copy / "cameras.json").write_text('{"cameras": [}')
    process = run(tmp_path, "report", copy)
    assert_user_error(process, "cameras.json", "line 1", "mvfactor reconstruct")
    assert "report.html" not in tree(copy)
    (copy / "cameras.json").unlink()
    assert_user_error(run(tmp_path, "report", copy), "cameras.json", "not found")


def test_without_plotly_the_report_says_which_extra_to_install(monkeypatch, simulated):
    import importlib.util

    from mvfactor.errors import InputError
    from mvfactor.report import build_report

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "plotly" else real(name)
    )
    with pytest.raises(InputError, match=r"mvfactor\[report\]"):
        build_report(simulated[0])


# ------------------------------------------------------------------------------------------
# The Pose2Sim demo in headless Chromium.

BROWSER = next(
    (b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None
)
BONE = (31, 95, 191)  # the report's skeleton colour (#1f5fbf)
#: Set to 1 by .ci/run: a missing Chromium fails the browser test instead of skipping it.
REQUIRE_BROWSER = "MVFACTOR_REQUIRE_BROWSER"


def chromium(url, profile, *options, timeout=240):
    command = [
        BROWSER,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--no-first-run",
        "--disable-extensions",
        f"--user-data-dir={profile}",
        *options,
        url,
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, check=False)


@pytest.fixture(scope="module")
def pose2sim_report(shared_data, tmp_path_factory):
    if BROWSER is None:
        if os.environ.get(REQUIRE_BROWSER) == "1":  # CI: the browser test must run there
            pytest.fail(f"no Chromium on the PATH, and {REQUIRE_BROWSER}=1 (.ci/run sets it)")
        pytest.skip("no Chromium here (.ci/run installs Debian's chromium)")
    folder = tmp_path_factory.mktemp("pose2sim")
    process = run(
        folder,
        "--verbose",
        "reconstruct",
        shared_data / TRIAL / "pose-associated",
        "--min-confidence",
        "0.3",
        "--fps",
        "60",
        "-o",
        "out",
        "--report",
    )
    assert process.returncode == 0, process.stderr
    # the progress of reading 4 x 100 OpenPose files, one line per camera: by reconstruct,
    # then by the report (its observed-against-reprojected panels)
    lines = re.findall(r"^mvfactor: reading .*(cam0\d)_json: 100 files, ", process.stderr, re.M)
    assert lines == ["cam01", "cam02", "cam03", "cam04"] * 2
    return folder / "out"


def test_the_pose2sim_report_is_a_few_mb_and_self_contained(pose2sim_report):
    text = (pose2sim_report / "report.html").read_text(encoding="utf-8")
    size = len(text.encode())
    assert 4.5e6 < size < 6.5e6  # plotly.js ~4.8 MB + the data
    assert_self_contained(text)


def read_state(dom):
    match = re.search(r'<pre id="mvf-state">(.*?)</pre>', dom, re.S)
    assert match, dom[-2000:]
    text = match.group(1)
    for entity, char in (("&lt;", "<"), ("&gt;", ">"), ("&quot;", '"'), ("&amp;", "&")):
        text = text.replace(entity, char)
    return json.loads(text)


@pytest.fixture(scope="module")
def played(pose2sim_report, tmp_path_factory):
    """The page's own state after playing for a while (virtual time) in Chromium."""
    url = (pose2sim_report / "report.html").as_uri() + "#play"
    profile = tmp_path_factory.mktemp("profile")
    process = chromium(
        url, profile, "--window-size=1300,800", "--virtual-time-budget=1200", "--dump-dom"
    )
    assert "mvf-state" in process.stdout, process.stderr[-2000:]
    return read_state(process.stdout)


def test_the_pose2sim_report_runs_in_chromium_and_the_player_advances(pose2sim_report, played):
    state = played
    assert state["errors"] == [] and state["violations"] == []
    assert state["resources"] == []  # the page loaded nothing
    assert state["ready"]
    expected = {
        "player3d",
        "images2d",
        "series2d",
        "heatmaps",
        "perframe",
        "perpoint",
        "recovery",
        "singular",
        "counts",
    }
    assert set(state["drawn"]) == expected
    assert state["advanced"] >= 10  # the player played
    # what the 3-D view shows is the result at that frame
    stored = read_points3d_csv(pose2sim_report / "points3d.csv")
    frame = state["shown"]["frame"]
    assert frame > 0
    row = np.flatnonzero(stored.frames == frame)
    nose = stored.xyz[row[0], stored.points.index("Nose")] if row.size else [np.nan] * 3
    shown = np.array([np.nan if v is None else v for v in state["shown"]["first_point"]])
    np.testing.assert_allclose(shown, nose, atol=2e-3, equal_nan=True)


def test_nothing_on_the_pose2sim_report_overlaps(played):
    """Issue 22: the toolbar covered cam04's title; the log axis' labels ran into each other.

    The page measures what it drew (report.js ``overlaps``): the toolbar's box against
    every panel and axis title, and each axis' unrotated tick labels against each other.
    Before: "images2d: the toolbar covers 'cam04'", "singular: tick labels '8' and '9'
    overlap", and every keypoint row of the heatmaps.
    """
    assert played["ready"]
    assert played["overlaps"] == []


def test_the_pose2sim_report_draws_the_3d_view_and_the_charts(pose2sim_report, played, tmp_path):
    rects = played["rects"]  # where the page put each chart (same window width)
    height = int(max(top + h for _, top, _, h in rects.values())) + 50
    shot = tmp_path / "shot.png"
    process = chromium(
        (pose2sim_report / "report.html").as_uri(),
        tmp_path / "profile",
        f"--window-size=1300,{height}",
        "--virtual-time-budget=1500",
        f"--screenshot={shot}",
    )
    assert shot.is_file(), process.stderr[-2000:]
    image = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    for name, (left, top, width, h) in rects.items():
        crop = image[int(top) + 5 : int(top + h) - 5, int(left) + 5 : int(left + width) - 5]
        assert crop.size and crop.std() > 10, name  # drawn, not blank
        assert (crop.min(axis=-1) < 200).mean() > 0.005, name  # ink, not an empty frame
    left, top, width, h = rects["player3d"]
    view = image[int(top) : int(top + h), int(left) : int(left + width)]
    bones = np.linalg.norm(view - BONE, axis=-1) < 45
    assert bones.sum() > 150  # the skeleton is drawn in the 3-D view


@pytest.mark.skipif(BROWSER is not None, reason="Chromium is here: the browser test runs")
def test_in_ci_a_missing_browser_fails_the_browser_test(shared_data, tmp_path):
    """.ci/run sets MVFACTOR_REQUIRE_BROWSER=1: there the browser test cannot skip silently."""
    test = f"{__file__}::test_the_pose2sim_report_is_a_few_mb_and_self_contained"
    env = {**os.environ, REQUIRE_BROWSER: "1"}
    process = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", test],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert process.returncode == 1, process.stdout
    assert f"no Chromium on the PATH, and {REQUIRE_BROWSER}=1" in process.stdout


def test_the_world_row_says_what_was_done():
    from mvfactor.report import world_text

    said = "assumed from average adult proportions, about ±10%"
    assumed = {"up": "auto", "up_axis": "y", "scale": f"{said}: the limbs' lengths set to ..."}
    assert world_text(assumed) == (
        "levelled, Y up; metres assumed from average adult proportions, about ±10%"
    )
    kept = {"up": "none", "scale": "the calibration file's unit"}
    assert world_text(kept, "calibrated") == "the calibration file's world and unit"
    plain = {"up": "none", "scale": "arbitrary: give a known length"}
    assert world_text(plain, "weak-perspective").startswith("camera 1's axes")
    assert world_text(plain, "weak-perspective").endswith("; scale arbitrary")
