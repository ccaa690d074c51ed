r"""Atomic, deterministic writing of output files.

Every file mvfactor writes goes through :func:`atomic_write`: the content is written to a
temporary file in the same folder as the target (a hidden name ``.<name>.<random>.tmp``),
flushed to disk, and only then renamed onto the target with :func:`os.replace`. A reader
therefore sees either the old file or the complete new one, never half a file, and an
interrupted run (an exception, Ctrl-C) leaves the old file as it was and no temporary file
behind.

The writers are deterministic: the same input gives byte-identical files (text is UTF-8 with
``\n`` line endings on every platform; ``.npz`` archives carry a fixed time stamp).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import secrets
import shutil
import stat
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import ArrayLike

from mvfactor.errors import InputError

__all__ = [
    "PathLike",
    "atomic_write",
    "check_output_folder",
    "staged_folder",
    "save_npz_atomic",
    "to_jsonable",
    "write_json_atomic",
    "write_text_atomic",
]

PathLike = str | os.PathLike[str]
"""A file name: a :class:`str` or a :class:`pathlib.Path`."""

_MODES = ("w", "wt", "wb")
# The earliest time stamp a zip archive can hold; used for every member, so that the same
# arrays give the same bytes whenever they are written.
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


@contextlib.contextmanager
def atomic_write(path: PathLike, mode: str = "w", newline: str | None = None) -> Iterator[IO[Any]]:
    r"""Open ``path`` for writing so that it is replaced only once the writing succeeded.

    Use as a context manager; the body writes to the yielded file object::

        with atomic_write("result.csv", newline="") as f:
            f.write("frame,point,x,y,z\n")

    The data go to a temporary file in the folder of ``path`` (named ``.<name>.<random>.tmp``),
    which is flushed, synced to disk and then moved onto ``path`` with :func:`os.replace`. If
    the body raises anything (including :class:`KeyboardInterrupt`), the temporary file is
    removed, ``path`` is left as it was and the exception propagates.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write. Its folder must exist.
    mode : {"w", "wt", "wb"}
        ``"w"``/``"wt"`` for text (always UTF-8, whatever the platform's locale), ``"wb"``
        for bytes.
    newline : str, optional
        As for :func:`open` in text mode: None translates ``"\n"`` to the platform's line
        ending; ``""`` or ``"\n"`` write exactly what is given (use ``""`` with :mod:`csv`).
        Must be None in binary mode.

    Yields
    ------
    file object
        The open temporary file.

    Raises
    ------
    InputError
        If the temporary file cannot be created (the folder does not exist or is not
        writable) or cannot be moved onto ``path`` (e.g. ``path`` is a folder).

    Notes
    -----
    When ``path`` already exists its permission bits are kept; a new file gets the usual
    permissions of the process (``0o666`` minus the umask).

    """
    if mode not in _MODES:
        raise InputError(f"Expected `mode` to be one of {', '.join(_MODES)}, got {mode!r}.")
    binary = "b" in mode
    if binary and newline is not None:
        raise InputError("Expected `newline` to be None in binary mode.")
    target = Path(path)
    folder = target.parent
    if target.is_dir():
        raise InputError(f"{path}: is a folder; expected a file name to write to.")
    if not folder.is_dir():
        raise InputError(f"{path}: cannot write, the folder {str(folder)!r} does not exist.")
    fd, tmp = _create_temporary(target)
    try:
        file: IO[Any]
        if binary:
            file = os.fdopen(fd, "wb")
        else:
            file = os.fdopen(fd, "w", encoding="utf-8", newline=newline)
    except BaseException:
        os.close(fd)
        _remove_quietly(tmp)
        raise
    try:
        with file:
            yield file
            file.flush()
            os.fsync(file.fileno())
        _copy_mode(target, tmp)
        try:
            os.replace(tmp, target)
        except OSError as exc:
            raise InputError(f"{path}: cannot write: {exc.strerror or exc}.") from exc
    except BaseException:
        _remove_quietly(tmp)
        raise
    _sync_folder(folder)


_STAGING = ".{name}.partial-{pid}"
_RETIRED = ".{name}.old-{pid}"


def final_folder(folder: PathLike) -> Path:
    """Return the name a folder being written by :func:`staged_folder` will have.

    The hidden ``.<name>.partial-<pid>`` is an internal detail: what is shown to the
    user (a report's header, "Wrote ... to") is the folder it becomes. Any other
    folder is returned as it is.
    """
    import re

    path = Path(folder)
    staged = re.fullmatch(r"\.(.+)\.partial-\d+", path.name)
    return path.with_name(staged.group(1)) if staged else path


def check_output_folder(folder: PathLike, overwrite: bool = False) -> None:
    """Refuse, before any work, an output folder that exists (unless ``overwrite``).

    Raises
    ------
    InputError
        If ``folder`` is a file, or a folder that is not empty and ``overwrite`` is False.

    """
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise InputError(f"{path}: is a file; expected an output folder.")
    if path.is_dir() and any(path.iterdir()) and not overwrite:
        raise InputError(
            f"{path}: exists and is not empty; give --overwrite to replace it, or another "
            "output folder."
        )


@contextlib.contextmanager
def staged_folder(folder: PathLike, overwrite: bool = False) -> Iterator[Path]:
    """Write a whole output folder under a temporary name, then rename it into place.

    Yields a new, empty folder ``.<name>.partial-<pid>`` beside ``folder``; when the block
    ends without error it becomes ``folder`` (an existing one, allowed by ``overwrite``,
    is renamed away first and removed after), so a reader sees the old folder or the new
    one, never half of one. On an error or an interruption (Ctrl-C) the partial folder is
    removed; a killed process leaves only the hidden partial folder, which the next run
    into the same place removes.

    Raises
    ------
    InputError
        As :func:`check_output_folder`.

    """
    path = Path(folder)
    check_output_folder(path, overwrite)
    parent = path.parent
    parent.mkdir(parents=True, exist_ok=True)
    for stale in parent.glob(_STAGING.format(name=path.name, pid="*")):
        if not _process_alive(stale.name.rsplit("-", 1)[-1]):
            shutil.rmtree(stale, ignore_errors=True)
    staging = parent / _STAGING.format(name=path.name, pid=os.getpid())
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    retired = None
    if path.exists():
        retired = parent / _RETIRED.format(name=path.name, pid=os.getpid())
        shutil.rmtree(retired, ignore_errors=True)
        os.replace(path, retired)
    os.replace(staging, path)
    _sync_folder(parent)
    if retired is not None:
        shutil.rmtree(retired, ignore_errors=True)


def _process_alive(pid: str) -> bool:
    try:
        os.kill(int(pid), 0)
    except (ValueError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return True


def write_text_atomic(path: PathLike, text: str) -> None:
    r"""Write ``text`` to ``path`` atomically, as UTF-8 with the line endings given.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    text : str
        The whole content; ``"\n"`` is written as is on every platform.

    """
    with atomic_write(path, "w", newline="\n") as file:
        file.write(text)


def to_jsonable(obj: Any) -> Any:
    """Return ``obj`` with numpy values turned into plain Python values JSON can hold.

    Numpy arrays become (nested) lists, numpy scalars Python numbers or booleans, tuples
    lists, paths strings, and every NaN or infinite float becomes None (JSON has no NaN).
    Dictionaries are converted value by value, keeping their order; numpy scalar keys
    become Python scalars. Anything else is returned unchanged.

    Parameters
    ----------
    obj : object
        A dict, list, tuple, numpy array or scalar, or a plain value, nested in any way.

    Returns
    -------
    object
        The converted value, ready for :func:`json.dumps` with ``allow_nan=False``.

    """
    if isinstance(obj, Mapping):
        return {_plain_key(key): to_jsonable(value) for key, value in obj.items()}
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, list | tuple):
        return [to_jsonable(value) for value in obj]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return obj


def write_json_atomic(path: PathLike, obj: Any) -> None:
    """Write ``obj`` as JSON to ``path`` atomically.

    The object goes through :func:`to_jsonable` first (so numpy values are accepted and NaN
    becomes ``null``), then :func:`json.dumps` with ``indent=2``, keys in their given order,
    non-ASCII characters written as is (UTF-8), and a final newline.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    obj : object
        Anything :func:`to_jsonable` turns into JSON-compatible values.

    Raises
    ------
    TypeError
        If ``obj`` holds a value JSON cannot represent (e.g. an arbitrary object).

    """
    text = json.dumps(
        to_jsonable(obj), indent=2, sort_keys=False, allow_nan=False, ensure_ascii=False
    )
    write_text_atomic(path, text + "\n")


def save_npz_atomic(path: PathLike, **arrays: ArrayLike) -> None:
    """Write arrays to a compressed ``.npz`` archive, atomically and reproducibly.

    Like :func:`numpy.savez_compressed`, but the file is written through
    :func:`atomic_write`, every archive member carries the same fixed time stamp (so the
    same arrays give byte-identical files), the members appear in the order given, and the
    name is used exactly as given (no ``.npz`` is appended). Read it back with
    :func:`numpy.load`.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    **arrays : array_like
        The arrays to store, by name. Object arrays are refused (they would need pickle).

    Raises
    ------
    ValueError
        If an array has dtype object.

    """
    with (
        atomic_write(path, "wb") as file,
        zipfile.ZipFile(file, mode="w", compression=zipfile.ZIP_DEFLATED) as archive,
    ):
        for name, values in arrays.items():
            array = np.asarray(values)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            with archive.open(info, mode="w", force_zip64=True) as member:
                np.lib.format.write_array(member, array, allow_pickle=False)


def _create_temporary(target: Path) -> tuple[int, str]:
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = str(target.parent / f".{target.name}.{secrets.token_hex(6)}.tmp")
        try:
            # 0o666: the umask applies as for any new file.
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
        except OSError as exc:
            raise InputError(f"{target}: cannot write: {exc.strerror or exc}.") from exc
    raise InputError(f"{target}: cannot write: no free temporary file name in its folder.")


def _copy_mode(target: Path, tmp: str) -> None:
    try:
        mode = stat.S_IMODE(target.stat().st_mode)
    except OSError:
        return
    with contextlib.suppress(OSError):
        os.chmod(tmp, mode)


def _sync_folder(folder: Path) -> None:
    # Make the rename itself durable where the platform allows it (POSIX).
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _remove_quietly(tmp: str) -> None:
    with contextlib.suppress(OSError):
        os.remove(tmp)


def _plain_key(key: Any) -> Any:
    return key.item() if isinstance(key, np.generic) else key
