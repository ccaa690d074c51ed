"""mvfactor.progress: a bar on a terminal, timings with --verbose, silence otherwise."""

import io
import re

import pytest

from helpers import assert_user_error, run
from mvfactor import progress, simulate
from mvfactor.io import write_csv


class Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


@pytest.fixture(autouse=True)
def restore_mode():
    before = progress.mode()
    yield
    progress.configure(before)


def test_off_and_quiet_write_nothing():
    for mode in ("off", "quiet"):
        stream = Terminal()
        progress.configure(mode, stream=stream)
        with progress.task("work", total=3, unit="files") as bar:
            for _ in range(3):
                bar.advance()
        assert bar.completed == 3
        assert stream.getvalue() == ""


def test_auto_off_a_terminal_writes_nothing(monkeypatch):
    monkeypatch.setattr(progress, "DELAY", 0.0)
    stream = io.StringIO()  # a pipe or a log file
    progress.configure("auto", stream=stream)
    with progress.task("work", total=5) as bar:
        bar.advance(5)
    assert stream.getvalue() == ""


def test_verbose_prints_one_line_per_finished_step():
    stream = io.StringIO()
    progress.configure("verbose", stream=stream)
    with progress.task("reading cam01", total=100, unit="files") as bar:
        bar.advance(100)
    with progress.task("writing the report"):
        pass
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2
    assert re.fullmatch(r"mvfactor: reading cam01: 100 files, \d+\.\d\d s", lines[0])
    assert re.fullmatch(r"mvfactor: writing the report: \d+\.\d\d s", lines[1])


def test_a_failed_step_reports_no_timing_and_the_error_propagates():
    stream = io.StringIO()
    progress.configure("verbose", stream=stream)
    with pytest.raises(KeyError), progress.task("work", total=2) as bar:
        bar.advance()
        raise KeyError("boom")
    assert stream.getvalue() == ""


def test_auto_on_a_terminal_draws_a_bar_then_removes_it(monkeypatch):
    monkeypatch.setattr(progress, "DELAY", 0.0)
    stream = Terminal()
    progress.configure("auto", stream=stream)
    with progress.task("triangulating", total=4, unit="points") as outer:
        with progress.task("reading cam02", total=2) as inner:
            inner.advance(2)
        outer.advance(4)
        assert progress._live["progress"] is not None  # one display for both
    assert progress._live["progress"] is None  # stopped with the last task
    shown = stream.getvalue()
    assert "triangulating" in shown and "reading cam02" in shown


def test_a_quick_step_on_a_terminal_draws_nothing():
    stream = Terminal()
    progress.configure("auto", stream=stream)  # the real DELAY: this ends long before
    with progress.task("quick", total=1) as bar:
        bar.advance()
    assert stream.getvalue() == ""


def test_unknown_mode_is_refused():
    with pytest.raises(ValueError, match="loud"):
        progress.configure("loud")


@pytest.fixture(scope="module")
def gappy_tracks(tmp_path_factory):
    """Simulated tracks with gaps: the robust path, which reports its steps."""
    folder = tmp_path_factory.mktemp("tracks")
    write_csv(folder / "tracks.csv", simulate("walk", n_views=3, dropout=0.1, seed=2).tracks)
    return folder / "tracks.csv"


@pytest.mark.parametrize("where", ["group", "command"])
def test_cli_verbose_prints_the_steps_timings_on_stderr(gappy_tracks, tmp_path, where):
    args = ["reconstruct", gappy_tracks, "-o", tmp_path / "out", "--up", "none"]
    args = ["--verbose", *args] if where == "group" else [*args, "-v"]
    process = run(tmp_path, *args)
    assert process.returncode == 0, process.stderr
    assert re.search(r"^mvfactor: robust Algorithm S: 2 steps, \d+\.\d\d s$", process.stderr, re.M)
    assert "Wrote" in process.stdout


def test_cli_is_quiet_in_a_pipe_and_with_quiet_prints_nothing(gappy_tracks, tmp_path):
    process = run(tmp_path, "reconstruct", gappy_tracks, "-o", tmp_path / "a", "--up", "none")
    assert process.returncode == 0, process.stderr
    assert process.stderr == ""  # no bar, no timings in a pipe
    assert "Wrote" in process.stdout
    for args in (["--quiet", "reconstruct"], ["reconstruct", "-q"]):
        out = tmp_path / args[0].strip("-")
        process = run(tmp_path, *args, gappy_tracks, "-o", out, "--up", "none")
        assert process.returncode == 0, process.stderr
        assert process.stdout == "" and process.stderr == ""
        assert (out / "points3d.csv").is_file()  # the work is done all the same


def test_cli_quiet_and_verbose_together_is_a_user_error(gappy_tracks, tmp_path):
    process = run(tmp_path, "-q", "reconstruct", gappy_tracks, "-o", tmp_path / "o", "-v")
    assert_user_error(process, "--quiet or --verbose")
    assert not (tmp_path / "o").exists()


def test_every_command_takes_quiet_and_verbose(tmp_path):
    from mvfactor.cli import cli

    assert {"reconstruct", "report", "plot"} <= set(cli.commands)
    for command in cli.commands:
        process = run(tmp_path, command, "--help")
        assert process.returncode == 0, process.stderr
        assert "--quiet" in process.stdout and "--verbose" in process.stdout, command
