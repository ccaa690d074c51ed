"""The README's and the docs pages' own examples, run in order as a new user would type them.

Every ``mvfactor ...`` command of their ``bash`` blocks runs in one fresh folder: the
README's first, then the pages of ``docs/`` in the order of ``mkdocs.yml``'s ``nav``
(installing and the test suite itself are not rerun; a command repeated word for word on
another page runs once). The inputs the pages assume are laid out there first as their
projects publish them: the Pose2Sim demo session's folders, the sleap-anipose mouse and the
DeepFly3D fly from ``../shared/data`` (linked, not copied), and a ``tracks.zarr`` written
from a simulation. Without the shared data the commands that need them are skipped, and
said so. Then the one Python block runs in the same folder, and its numbers must be those
the command line gave for the same data and options.

The figures the pages quote from those commands are checked against what the commands
wrote (``FIGURES``: the sentence, how the figure is computed, the tolerance), the pages'
relative links and anchors must resolve, every option of every command must be in the
command-line reference, and ``mkdocs build --strict`` must succeed where mkdocs is
installed (the ``docs`` extra, part of ``test``).
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
import unicodedata
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from conftest import SHARED_DATA

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
POSE2SIM = SHARED_DATA / "pose2sim-demo"
TRIAL = POSE2SIM / "S00_P00_SingleParticipant/S00_P00_T01_BalancingTrial"
WAND = POSE2SIM / "S00_Calibration/Calib_qualisys.toml"
#: What the pages' commands read, as its projects publish it: (link name, shared-data path).
RECORDINGS = (
    ("S00_Calibration", POSE2SIM / "S00_Calibration"),
    ("S00_P00_SingleParticipant", POSE2SIM / "S00_P00_SingleParticipant"),
    ("S00_P01_MultiParticipants", POSE2SIM / "S00_P01_MultiParticipants"),
    ("sleap-anipose-mouse", SHARED_DATA / "sleap-anipose-mouse"),
    ("deepfly3d-fly", SHARED_DATA / "deepfly3d-fly"),
)
#: Not run: installing, the tests themselves, the benchmarks, and placeholder addresses.
NOT_RUN = ("pip ", "python ", "tcp://host")
#: The suffixes of files a command reads.
INPUT_SUFFIXES = r"\.(csv|toml|zarr|npz|h5|pkl|mat|nc|trc|c3d)$"


def pages() -> list[Path]:
    """The README, then the docs pages in the order of mkdocs.yml's nav."""
    nav = re.findall(r"^\s*-\s*[^:\n]+:\s*(\S+\.md)\s*$", (ROOT / "mkdocs.yml").read_text(), re.M)
    return [README, *(DOCS / name for name in nav)]


def blocks(language: str) -> list[tuple[Path, str]]:
    found = []
    for page in pages():
        for block in re.findall(rf"^```{language}\n(.*?)^```", page.read_text(), re.M | re.S):
            found.append((page, block))
    return found


def commands() -> list[str]:
    """The pages' shell commands in order: continuations joined, comments dropped, a
    command repeated word for word kept once."""
    found: list[str] = []
    for _, block in blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            for part in line.split("#")[0].split("&&"):
                command = " ".join(part.split())
                if command and command not in found:
                    found.append(command)
    return found


def inputs_of(arguments: list[str]) -> list[str]:
    """The paths a command reads: the arguments that look like files or folders."""
    if arguments[:1] == ["convert"]:  # its last argument is written
        arguments = arguments[:-1]
    paths = []
    skip_next = False
    for argument in arguments:
        if skip_next:
            skip_next = False
            continue
        if argument in ("-o", "--out", "--output"):
            skip_next = True  # written, not read
            continue
        if argument.startswith("-"):
            continue
        if "/" in argument or re.search(INPUT_SUFFIXES, argument):
            paths.append(argument)
    return paths


def output_of(words: list[str]) -> str | None:
    for flag in ("-o", "--out"):
        if flag in words:
            return words[words.index(flag) + 1].rstrip("/")
    return None


def lay_out_inputs(folder: Path) -> bool:
    """Put the files the pages assume into ``folder``; True when the real data are here."""
    from mvfactor.io.zarr_store import write_tracks_zarr
    from mvfactor.simulate import simulate

    sim = simulate("walk", n_views=3, noise_px=0.5, seed=1)
    n_views, n_frames, n_points = sim.tracks.xy.shape[:3]
    write_tracks_zarr(
        folder / "tracks.zarr",
        (n_views, n_frames, n_points),
        sim.tracks.xy,
        chunk_frames=20,
        views=sim.tracks.views,
        points=sim.tracks.points,
        fps=10.0,
    )
    if not TRIAL.is_dir():
        return False
    for name, source in RECORDINGS:
        (folder / name).symlink_to(source, target_is_directory=True)
    return True


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    pytest.importorskip("zarr")
    folder = tmp_path_factory.mktemp("readme")
    real = lay_out_inputs(folder)
    done, skipped = [], []
    for command in commands():
        words = shlex.split(command)
        if command.startswith(NOT_RUN) or " tcp://host" in command:
            continue
        assert words[0] == "mvfactor", command
        missing = [p for p in inputs_of(words[1:]) if not (folder / p).exists()]
        if missing:
            skipped.append((command, missing))
            continue
        process = subprocess.run(
            [sys.executable, "-m", "mvfactor", *words[1:]],
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=600,  # a hang guard only
            check=False,
        )
        assert process.returncode == 0, (command, process.stderr)
        done.append(command)
    return folder, real, done, skipped


def test_the_readme_has_its_examples():
    found = commands()
    assert any(c.startswith("mvfactor demo") for c in found)
    assert sum(c.startswith("mvfactor reconstruct") for c in found) >= 4
    readme = README.read_text()
    # the way in: the lab recipe is the perspective one, and the README stays short
    lab = readme.split("### A person in a lab")[1].split("###")[0]
    assert "--camera perspective" in lab
    assert len(readme.splitlines()) <= 250


def test_every_readme_command_runs_in_order(ran):
    folder, real, done, skipped = ran
    assert "mvfactor demo" in done
    assert any(c.startswith("mvfactor simulate") for c in done)
    if real:
        assert not skipped, skipped  # with the data, every command ran
    else:
        # only what reads the recordings, or the results of commands that did
        assert skipped  # the recordings' examples, and what reads their results
        recordings = tuple(name for name, _ in RECORDINGS)
        written = set()
        for command, missing in skipped:
            for path in missing:
                assert path.startswith(recordings) or path.split("/")[0] in written, command
            written.add(output_of(shlex.split(command)))


def test_the_readme_examples_write_distinct_folders():
    """Two examples writing one folder: the second would stop at 'exists and is not empty'."""
    outputs = []
    for command in commands():
        words = shlex.split(command)
        if words[0] == "mvfactor" and words[1] != "plot" and output_of(words):
            outputs.append(output_of(words))
    assert len(outputs) == len(set(outputs)), outputs


def test_the_readme_python_gives_the_command_line_numbers(ran, monkeypatch):
    folder, real, _, _ = ran
    if not real:
        pytest.skip(f"the Pose2Sim demo is not here ({TRIAL}); it is in CI")
    ((page, code),) = blocks("python")
    monkeypatch.chdir(folder)
    namespace: dict[str, object] = {}
    exec(compile(code, str(page), "exec"), namespace)  # the page's own text
    summary = json.loads((folder / "result" / "summary.json").read_text())
    cli_rms = [summary["reprojection_error_px"][v]["rms"] for v in summary["views"]]
    result = namespace["result"]
    # the same detections and options give the same fit, to rounding
    np.testing.assert_allclose(result.reprojection_rms, cli_rms, rtol=1e-6)


# --- the figures the pages quote -------------------------------------------------------


def evaluation(folder: Path, name: str) -> dict:
    return json.loads((folder / name / "evaluation.json").read_text())


def max_camera(folder: Path, name: str, key: str, factor: float = 1.0) -> float:
    return factor * max(abs(c[key]) for c in evaluation(folder, name)["cameras"]["cameras"])


def mean_3d_mm(folder: Path, name: str) -> float:
    """The 3-D error (mean, mm) after the points' own similarity, as evaluate prints it."""
    return 1000 * evaluation(folder, name)["points_after_own_similarity"]["mean"]


def scale_excess_percent(folder: Path, name: str) -> float:
    """How much larger (%) the result is than the same detections triangulated with the
    wand calibration (independent of mvfactor's self-calibration), after the best
    similarity: a check of the scale assumed from average adult proportions."""
    import mvfactor
    from mvfactor.alignment import align_similarity
    from mvfactor.io.load import read_points3d

    tracks = mvfactor.read_tracks(TRIAL / "pose-associated")
    reference = mvfactor.triangulate(tracks, mvfactor.read_calibration(WAND), min_confidence=0.3)
    points = read_points3d(folder / name / "points3d.csv")
    ours = np.full(reference.shape, np.nan)
    rows = np.searchsorted(tracks.frames, points.frames)
    for j, point in enumerate(points.points):
        ours[rows, tracks.points.index(point)] = points.xyz[:, j]
    transform = align_similarity(ours, reference, allow_reflection=True)
    return 100 * (1 / transform.scale - 1)


def report_megabytes(folder: Path, name: str) -> float:
    return (folder / name / "report.html").stat().st_size / 1e6


def uncertainty(folder: Path, name: str, key: str, factor: float = 1.0) -> float:
    """A figure of summary.json's ``points3d.uncertainty`` (``factor``: e.g. m -> mm)."""
    summary = json.loads((folder / name / "summary.json").read_text())
    return factor * summary["points3d"]["uncertainty"][key]


PEOPLE_TRIAL = POSE2SIM / "S00_P01_MultiParticipants/S00_P01_T02_Participants1-2"


def person_mean_mm(folder: Path, name: str, person: int) -> float:
    """True ``person``'s (1 or 2) mean distance (mm) from Pose2Sim's TRC of that person.

    The output people are assigned to Pose2Sim's two (an assignment on the per-pair
    error), then one similarity for everyone places both (their relative placement
    counts); no reflection: the handedness is the body's.
    """
    from scipy.optimize import linear_sum_assignment

    from mvfactor.alignment import align_similarity
    from mvfactor.io.load import read_points3d

    trcs = [
        read_points3d(next((PEOPLE_TRIAL / "pose-3d").glob(f"*_P{p}_0-100.trc"))) for p in (1, 2)
    ]
    names = trcs[0].points
    truth = np.stack([t.xyz for t in trcs], axis=1)  # (T, 2, M, 3) metres
    points = read_points3d(folder / name / "points3d.csv")
    numbers = sorted({int(label.split(":")[0]) for label in points.points})
    assert len(numbers) == 2, numbers  # no ghost
    ours = np.stack(
        [points.xyz[:, [points.points.index(f"{n}:{m}") for m in names]] for n in numbers],
        axis=1,
    )
    cost = np.zeros((2, 2))
    for i in range(2):
        for j in range(2):
            transform = align_similarity(ours[:, i], truth[:, j])
            cost[i, j] = np.nanmean(np.linalg.norm(transform(ours[:, i]) - truth[:, j], axis=-1))
    rows, cols = linear_sum_assignment(cost)
    n_frames = truth.shape[0]
    transform = align_similarity(
        ours[:, rows].reshape(n_frames, -1, 3), truth[:, cols].reshape(n_frames, -1, 3)
    )
    placed = transform(ours.reshape(n_frames, -1, 3)).reshape(ours.shape)
    i = int(rows[list(cols).index(person - 1)])
    return 1000 * float(np.nanmean(np.linalg.norm(placed[:, i] - truth[:, person - 1], axis=-1)))


@dataclass(frozen=True)
class Figure:
    """A figure a page quotes: the sentence (a regex, one group per number) and, per
    number, how it is computed from the run folder and how far it may be from the text."""

    page: str
    sentence: str
    values: tuple[tuple[Callable[[Path], float], float], ...]


FIGURES = (
    Figure(
        "README.md",
        r"the 3-D lies (\d+) mm \(mean\) from the same detections triangulated with the wand",
        ((lambda f: mean_3d_mm(f, "balancing"), 3.0),),
    ),
    Figure(
        "docs/perspective.md",
        r"orientations within ([\d.]+) deg, centres within ([\d.]+) cm, and the 3-D (\d+) mm",
        (
            (lambda f: max_camera(f, "balancing-intrinsics", "orientation_error_deg"), 0.15),
            (lambda f: max_camera(f, "balancing-intrinsics", "centre_error", 100), 0.8),
            (lambda f: mean_3d_mm(f, "balancing-intrinsics"), 3.0),
        ),
    ),
    Figure(
        "docs/perspective.md",
        r"focal errors of at most ([\d.]+)% and centres within ([\d.]+) cm",
        (
            (lambda f: max_camera(f, "calib", "focal_error_percent"), 0.5),
            (lambda f: max_camera(f, "calib", "centre_error", 100), 1.0),
        ),
    ),
    Figure(
        "docs/perspective.md",
        r"largest focal error is ([\d.]+)% and its centres lie within ([\d.]+) cm",
        (
            (lambda f: max_camera(f, "calib-balancing", "focal_error_percent"), 1.0),
            (lambda f: max_camera(f, "calib-balancing", "centre_error", 100), 1.5),
        ),
    ),
    Figure(
        "docs/world.md",
        r"it came out (\d+)% too large with the weak-perspective model and (\d+)% too large "
        "with the perspective one",
        (
            (lambda f: scale_excess_percent(f, "result"), 2.0),
            (lambda f: scale_excess_percent(f, "balancing"), 2.0),
        ),
    ),
    Figure(
        "README.md",
        r"on this trial a median of (\d+) mm, about (\d+)% of the body's size",
        (
            (lambda f: uncertainty(f, "balancing", "median", 1000), 2.0),
            (lambda f: uncertainty(f, "balancing", "median_percent_of_size"), 0.5),
        ),
    ),
    Figure(
        "README.md",
        r"within (\d+) and (\d+) mm \(mean\) of Pose2Sim's wand-calibrated triangulation",
        (
            (lambda f: person_mean_mm(f, "everyone", 1), 2.0),
            (lambda f: person_mean_mm(f, "everyone", 2), 3.0),
        ),
    ),
    Figure(
        "docs/outputs.md",
        r"one self-contained file \(about (\d+) MB",
        ((lambda f: report_megabytes(f, "balancing"), 2.0),),
    ),
)


@pytest.mark.parametrize("figure", FIGURES, ids=lambda f: f"{f.page}:{f.sentence[:30]}")
def test_the_figures_quoted_are_what_the_commands_give(ran, figure):
    folder, real, _, _ = ran
    text = " ".join((ROOT / figure.page).read_text().split())
    found = re.findall(figure.sentence, text)
    assert len(found) == 1, f"{figure.page}: the sentence {figure.sentence!r} is not there once"
    quoted = found[0] if isinstance(found[0], tuple) else (found[0],)
    if not real:
        pytest.skip(f"the recordings are not here ({SHARED_DATA}); they are in CI")
    for number, (compute, tolerance) in zip(quoted, figure.values, strict=True):
        value = compute(folder)
        assert abs(value - float(number)) <= tolerance, (figure.page, number, value)


def test_what_the_readme_says_of_its_recipes_outputs(ran):
    """The README's words about what its recipes write, checked on what they wrote."""
    folder, real, _, _ = ran
    if not real:
        pytest.skip(f"the recordings are not here ({SHARED_DATA}); they are in CI")
    import mvfactor
    from mvfactor.io.load import read_points3d

    # "Both people are found, with no switch and no ghost"
    everyone = json.loads((folder / "everyone" / "summary.json").read_text())
    assert sorted(everyone["people"]) == ["1", "2"]
    # the fly: "Without a known length an animal keeps an arbitrary scale, so no TRC or
    # C3D is written"
    fly = json.loads((folder / "fly" / "summary.json").read_text())
    assert fly["units"].startswith("arbitrary"), fly["units"]
    assert not list((folder / "fly").glob("*.trc")) and not list((folder / "fly").glob("*.c3d"))
    # the mouse: "the points are triangulated in the file's world and unit": millimetres,
    # and the board's cameras, as the file holds them, project them onto the detections
    # (measured 1.9-10.3 px median per camera, no similarity applied)
    units = json.loads((folder / "mouse" / "summary.json").read_text())["units"]
    assert units.startswith("mm"), units
    mouse = SHARED_DATA / "sleap-anipose-mouse"
    files = [
        mouse / n / f"minimal_{n}_proofread.analysis.h5" for n in ("back", "mid", "side", "top")
    ]
    tracks = mvfactor.read_tracks(files)
    board = mvfactor.read_calibration(mouse / "calibration.toml")
    points = read_points3d(folder / "mouse" / "points3d.csv")
    assert list(points.points) == list(tracks.points)
    rows = np.searchsorted(tracks.frames, points.frames)
    for v, camera in enumerate(board):
        distance = np.linalg.norm(camera.project(points.xyz) - tracks.xy[v, rows], axis=-1)
        assert np.nanmedian(distance) < 12.0, (camera.name, np.nanmedian(distance))
    # the simulation: "sim/tracks.csv, sim/truth.csv"
    assert (folder / "sim" / "tracks.csv").is_file() and (folder / "sim" / "truth.csv").is_file()


# --- links, the options' reference, mkdocs ---------------------------------------------


def slugs(heading: str) -> set[str]:
    """The anchors of a heading, as mkdocs (Python-Markdown's toc) and GitHub make them."""
    text = re.sub(r"[`*_]", "", heading).strip()
    plain = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
    mkdocs = re.sub(r"[-\s]+", "-", re.sub(r"[^\w\s-]", "", plain).strip().lower())
    github = re.sub(r"[^\w\- ]", "", text.lower()).replace(" ", "-")
    return {mkdocs, github}


def anchors(page: Path) -> set[str]:
    """The anchors both mkdocs and GitHub give the page's headings."""
    text = re.sub(r"^```.*?^```", "", page.read_text(), flags=re.M | re.S)
    found = set()
    for heading in re.findall(r"^#{1,6}\s+(.+?)\s*$", text, re.M):
        both = slugs(heading)
        if len(both) == 1:  # an anchor the two disagree on is not one to link to
            found |= both
    return found


def links(page: Path) -> list[str]:
    text = re.sub(r"^```.*?^```", "", page.read_text(), flags=re.M | re.S)
    return re.findall(r"\]\(([^)\s]+)\)", text)


@pytest.mark.parametrize("page", [README, *sorted(DOCS.glob("*.md"))], ids=lambda p: p.name)
def test_the_pages_links_and_anchors_resolve(page):
    for link in links(page):
        if re.match(r"[a-z]+:", link):  # an address on the web
            continue
        target, _, anchor = link.partition("#")
        path = (page.parent / target).resolve() if target else page
        assert path.is_relative_to(ROOT), (page.name, link)
        assert path.exists(), f"{page.name}: {link} does not exist"
        if page.parent == DOCS:  # mkdocs builds docs/ alone: links stay in it
            assert path.is_relative_to(DOCS), f"{page.name}: {link} leaves docs/"
        if anchor:
            assert path.suffix == ".md", (page.name, link)
            assert anchor in anchors(path), f"{page.name}: no heading #{anchor} in {path.name}"


def test_every_docs_page_is_in_the_nav_and_the_readme():
    listed = {path.name for path in pages()[1:]}
    assert listed == {path.name for path in DOCS.glob("*.md")}
    readme_links = {link.split("#")[0] for link in links(README)}
    assert {f"docs/{name}" for name in listed} <= readme_links


def test_every_option_is_in_the_command_line_reference():
    import click

    from mvfactor.cli import cli

    reference = (DOCS / "cli.md").read_text()
    common = reference.split("\n## mvfactor ")[0]
    sections = {s.split("\n", 1)[0]: s for s in reference.split("\n## mvfactor ")[1:]}
    for option in cli.params:
        assert max(option.opts, key=len) in common, option.opts
    for name, command in cli.commands.items():
        assert name in sections, f"docs/cli.md: no section for mvfactor {name}"
        for option in command.params:
            if isinstance(option, click.Option) and option.name not in ("quiet", "verbose"):
                flag = max(option.opts, key=len)
                assert flag in sections[name], f"docs/cli.md: mvfactor {name} lacks {flag}"


def test_mkdocs_builds_the_docs_strictly(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("material")
    process = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert process.returncode == 0, process.stderr
    assert (tmp_path / "site" / "perspective" / "index.html").is_file()
