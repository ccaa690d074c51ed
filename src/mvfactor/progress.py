"""Progress of long work: a bar on a terminal, timings with ``--verbose``, silence otherwise.

Long steps (reading thousands of OpenPose files, the robust bundle adjustment,
triangulating a long recording, drawing an animation) report their progress through
:func:`task`::

    from mvfactor import progress

    with progress.task("reading cam01 JSON", total=len(files), unit="files") as bar:
        for name in files:
            ...
            bar.advance()

What that shows depends on how the program was started, set once by :func:`configure`
(the command line does it from ``--quiet`` / ``--verbose``):

- ``"auto"`` (the command line's default): a progress bar (the ``rich`` library) on
  stderr, but only when stderr is a terminal, and only for a step that is still running
  after :data:`DELAY` seconds, so quick steps do not flicker. In a pipe, a log file or CI
  nothing is printed.
- ``"verbose"``: no bar; one line per finished step on stderr, with its duration
  (``mvfactor: reading cam01 JSON: 100 files, 0.41 s``).
- ``"quiet"`` and ``"off"`` (the default for the Python API, so that a library call
  never draws on someone's terminal): nothing.

A bar appears at the first ``advance`` after :data:`DELAY`; a task whose total is
unknown (``total=None``) is shown as a spinner with the elapsed time. Tasks may be nested
(a bar per camera inside a bar for the whole input); they are shown together and each
disappears when it ends. Nothing beyond the standard library is imported with
``import mvfactor``: ``rich`` is loaded only when a bar is actually drawn.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, TextIO

__all__ = ["DELAY", "MODES", "Task", "configure", "mode", "task"]

#: What :func:`configure` accepts.
MODES = ("off", "auto", "quiet", "verbose")

#: Seconds a task must have run before its bar appears.
DELAY = 0.5

_lock = threading.RLock()
_state: dict[str, Any] = {"mode": "off", "stream": None}
_live: dict[str, Any] = {"progress": None, "open": 0}


def configure(mode: str = "auto", *, stream: TextIO | None = None) -> None:
    """Choose what :func:`task` shows from now on.

    Parameters
    ----------
    mode : {"auto", "verbose", "quiet", "off"}
        ``"auto"``: a bar when ``stream`` is a terminal, nothing otherwise;
        ``"verbose"``: one line per finished step with its duration; ``"quiet"``/``"off"``:
        nothing.
    stream : text file, optional
        Where to write; default ``sys.stderr`` at the time of writing.

    Raises
    ------
    ValueError
        For an unknown mode.

    """
    if mode not in MODES:
        raise ValueError(f"Expected `mode` to be one of {', '.join(MODES)}, got {mode!r}.")
    with _lock:
        _state["mode"] = mode
        _state["stream"] = stream


def mode() -> str:
    """Return the current mode (see :func:`configure`)."""
    return str(_state["mode"])


def _stream() -> TextIO:
    stream = _state["stream"]
    return stream if stream is not None else sys.stderr


def _is_terminal(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or not a real file
        return False


class Task:
    """One step of work in progress; made by :func:`task`, advanced by the code doing it.

    Attributes
    ----------
    description : str
    total : float or None
        The amount of work (files, frames, points, iterations), None when unknown.
    completed : float
        How much is done.
    unit : str
        What is counted, for the ``--verbose`` line.

    """

    def __init__(self, description: str, total: float | None, unit: str, shown: str) -> None:
        self.description = description
        self.total = total
        self.completed = 0.0
        self.unit = unit
        self._shown = shown  # "bar", "verbose" or "none"
        self._start = time.perf_counter()
        self._bar_id: Any = None

    @property
    def elapsed(self) -> float:
        """Seconds since the task started."""
        return time.perf_counter() - self._start

    def advance(self, amount: float = 1.0) -> None:
        """Record ``amount`` more work done (and redraw the bar, if one is shown)."""
        self.completed += amount
        if self._shown == "bar":
            self._update()

    def update(self, *, completed: float | None = None, total: float | None = None) -> None:
        """Set how much is done, or the total, directly."""
        if completed is not None:
            self.completed = completed
        if total is not None:
            self.total = total
        if self._shown == "bar":
            self._update()

    def _update(self) -> None:
        with _lock:
            progress = _live["progress"]
            if self._bar_id is None:
                if self.elapsed < DELAY:
                    return
                progress = _start_bar()
                if progress is None:
                    self._shown = "none"
                    return
                self._bar_id = progress.add_task(
                    self.description, total=self.total, completed=self.completed
                )
            progress.update(self._bar_id, completed=self.completed, total=self.total)

    def _finish(self, failed: bool) -> None:
        if self._shown == "verbose" and not failed:
            done = self.completed
            amount = ""
            if done and self.unit:
                amount = f"{int(done) if done == int(done) else done:g} {self.unit}, "
            stream = _stream()
            stream.write(f"mvfactor: {self.description}: {amount}{self.elapsed:.2f} s\n")
            stream.flush()
        elif self._shown == "bar" and self._bar_id is not None:
            with _lock:
                progress = _live["progress"]
                if progress is not None:
                    progress.remove_task(self._bar_id)


def _start_bar() -> Any:
    """Return the shared rich Progress display, started on first use (None without rich)."""
    if _live["progress"] is not None:
        return _live["progress"]
    try:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            SpinnerColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
    except ImportError:  # rich missing: degrade to no bar
        return None
    progress = Progress(
        SpinnerColumn(),
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(file=_stream()),
        transient=True,
    )
    progress.start()
    _live["progress"] = progress
    return progress


@contextmanager
def task(description: str, total: float | None = None, *, unit: str = "") -> Iterator[Task]:
    """Report the progress of one step of work.

    Parameters
    ----------
    description : str
        What is being done, shown beside the bar (``"triangulating"``).
    total : float, optional
        How much work there is, in the units ``Task.advance`` counts; None when unknown.
    unit : str
        What is counted (``"files"``, ``"frames"``), for the ``--verbose`` line.

    Yields
    ------
    Task
        Call ``.advance(n)`` as work is done. In the ``"off"`` and ``"quiet"`` modes (and
        in ``"auto"`` mode off a terminal) it costs a few attribute updates.

    """
    current = _state["mode"]
    if current == "verbose":
        shown = "verbose"
    elif current == "auto" and _is_terminal(_stream()):
        shown = "bar"
    else:
        shown = "none"
    item = Task(description, total, unit, shown)
    with _lock:
        _live["open"] += 1
    failed = True
    try:
        yield item
        failed = False
    finally:
        item._finish(failed)
        with _lock:
            _live["open"] -= 1
            if _live["open"] == 0 and _live["progress"] is not None:
                _live["progress"].stop()
                _live["progress"] = None
