"""Reading files, text and numbers, shared by every reader of :mod:`mvfactor.io`.

One place for what every format needs and for its error messages, so that a CSV, a TRC, a
DeepLabCut table or a calibration file that is wrong says so the same way: the file, the
line, the column and what was expected, in one line (an :class:`~mvfactor.errors.InputError`).

- The file: :func:`read_bytes` (a missing file, a folder, no permission), :func:`read_text`
  (UTF-8 with or without a byte order mark; UTF-16 and binary files refused; a file too
  large to parse in memory refused, pointing to the Dask backend).
- A CSV table with a header row: :func:`open_table` (columns by name, in any order, a
  misspelt one refused, ragged rows refused), and :func:`is_blank` for a blank row.
- The fields: :func:`parse_label` (any non-empty text), :func:`parse_frame` (an integer
  frame number, ``3`` or ``3.0``), :func:`parse_float` (a finite number; empty or ``nan``
  is missing, NaN), :func:`same_values` (two rows that agree, NaN equal to NaN).
- Writing: :func:`format_floats` (the shortest text that reads back to the same float64),
  :func:`check_labels` and :func:`check_frames` (what a text file could not keep).
- :func:`file_error`: a model's own check (``Expected ...``) as an error naming the file.
"""

from __future__ import annotations

import codecs
import csv
import io
import math
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mvfactor.errors import InputError
from mvfactor.io.atomic import PathLike

if TYPE_CHECKING:
    from _csv import Reader as CsvReader

__all__ = [
    "TEXT_PARSE_FACTOR",
    "check_frames",
    "check_labels",
    "file_error",
    "format_floats",
    "is_blank",
    "open_table",
    "parse_float",
    "parse_frame",
    "parse_label",
    "read_bytes",
    "read_text",
    "same_values",
]

_INT64_LIMIT = 2**63
_MISSING_TEXT = frozenset({"", "nan", "+nan", "-nan"})

#: Parsing a text file holds about this many times its size (the text, then the
#: rows as Python objects, then the arrays).
TEXT_PARSE_FACTOR = 20.0


# ---------------------------------------------------------------------------------------------
# The file


def read_bytes(path: PathLike, expected: str, size: int = -1) -> bytes:
    """Return the content of a file (its first ``size`` bytes if not -1).

    Parameters
    ----------
    path : str or os.PathLike
    expected : str
        What the file should be, for the message ("an OpenSim TRC marker file ...").
    size : int
        How many bytes to read from the start; -1 for all of them, 0 only to check that
        the file can be opened.

    Raises
    ------
    InputError
        If the path is a folder, does not exist, or cannot be read; the message names the
        file and what was expected.

    """
    name = os.fspath(path)
    file = Path(path)
    if file.is_dir():
        raise InputError(f"{name}: is a folder; expected {expected}.")
    try:
        with file.open("rb") as stream:
            return stream.read(size)
    except FileNotFoundError:
        raise InputError(f"{name}: no such file; expected {expected}.") from None
    except PermissionError:
        raise InputError(f"{name}: permission denied, cannot read the file.") from None
    except OSError as exc:
        raise InputError(f"{name}: cannot read the file: {exc.strerror or exc}.") from None


def read_text(path: PathLike, expected: str) -> str:
    """Return the content of a UTF-8 text file (a leading byte order mark removed).

    Parameters
    ----------
    path : str or os.PathLike
    expected : str
        What the file should be, for the message.

    Raises
    ------
    InputError
        If the file cannot be read (:func:`read_bytes`), is UTF-16 or binary (NUL bytes),
        is not valid UTF-8 (the message gives the line of the first bad byte), or is too
        large to parse in the memory available (:data:`TEXT_PARSE_FACTOR` times its size;
        the message points to the Dask backend).

    """
    name = os.fspath(path)
    _require_memory_to_parse(path)
    data = read_bytes(path, expected)
    if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        raise InputError(f"{name}: is UTF-16 text; save it as UTF-8 ({expected}).")
    if b"\x00" in data:
        raise InputError(
            f"{name}: looks like a binary file (it holds NUL bytes); expected {expected}."
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        start = exc.start + (len(codecs.BOM_UTF8) if data.startswith(codecs.BOM_UTF8) else 0)
        line = data.count(b"\n", 0, start) + 1
        raise InputError(
            f"{name}, line {line}: cannot decode byte 0x{data[start]:02x} as UTF-8 text; "
            f"expected {expected}, saved as UTF-8."
        ) from None


def _require_memory_to_parse(path: PathLike) -> None:
    """Refuse a text file too large to parse in memory, pointing to the Dask backend."""
    from mvfactor.limits import require_memory

    try:
        size = Path(path).stat().st_size
    except OSError:
        return  # the read that follows says what is wrong
    require_memory(
        TEXT_PARSE_FACTOR * size,
        f"{os.fspath(path)}: parsing this {size / 2**20:.0f} MiB text file",
    )


# ---------------------------------------------------------------------------------------------
# A CSV table with a header row


def open_table(
    path: PathLike, required: Sequence[str], optional: Sequence[str], header_hint: str
) -> tuple[str, dict[str, int], Iterator[tuple[int, list[str]]]]:
    """Read a CSV file's header; return its name, column positions and the data rows.

    Parameters
    ----------
    path : str or os.PathLike
        A comma-separated UTF-8 file whose first non-blank row is the header.
    required, optional : sequence of str
        The column names, lower case; matched ignoring case and surrounding spaces, in any
        order. Other columns are ignored, unless a name is close to an absent expected one
        (``confidance``): that is refused, not ignored.
    header_hint : str
        The expected header, for messages (``"view, frame, point, x, y [, confidence]"``).

    Returns
    -------
    name : str
        The file's name as given, for messages.
    columns : dict of str to int
        The position of every required column and of the optional ones present.
    rows : iterator of (int, list of str)
        The data rows as ``(line number, fields)``, read lazily; blank rows are skipped, a
        row with fewer fields than the header (or more, unless the extra ones are empty)
        raises an :class:`~mvfactor.errors.InputError` naming the line.

    Raises
    ------
    InputError
        If the file cannot be read, is empty, repeats a column, misses a required one (the
        message says when the header is separated by semicolons or tabs) or has a column
        named like a misspelling of an expected one.

    """
    name = os.fspath(path)
    expected = f"a comma-separated file with the header {header_hint}"
    text = read_text(path, expected)
    reader = csv.reader(io.StringIO(text, newline=""))
    header: list[str] | None = None
    try:
        for row in reader:
            if is_blank(row):
                continue
            header = row
            break
    except csv.Error as exc:
        raise InputError(f"{name}, line {reader.line_num}: {exc}; expected {expected}.") from None
    if header is None:
        raise InputError(f"{name}: the file is empty; expected {expected}.")
    names = [field.strip().lower() for field in header]
    columns: dict[str, int] = {}
    for column in (*required, *optional):
        positions = [i for i, n in enumerate(names) if n == column]
        if len(positions) > 1:
            raise InputError(
                f"{name}: column `{column}` appears {len(positions)} times in the header; "
                f"expected {header_hint}, each once."
            )
        if positions:
            columns[column] = positions[0]
    absent = [c for c in (*required, *optional) if c not in columns]
    _refuse_near_misses(name, names, absent, header_hint)
    missing = [c for c in required if c not in columns]
    if missing:
        listed = ", ".join(f"`{c}`" for c in missing)
        message = f"{name}: missing column(s) {listed} in the header; expected {header_hint}."
        if len(header) == 1:
            for sep, what in ((";", "semicolons"), ("\t", "tabs")):
                if sep in header[0]:
                    message += f" The header is separated by {what}; use commas."
                    break
        raise InputError(message)
    return name, columns, _data_rows(name, reader, len(header))


def _refuse_near_misses(name: str, names: Sequence[str], absent: Sequence[str], hint: str) -> None:
    """Refuse a column whose name is a misspelling of an expected one that is absent.

    Other columns are ignored, so a ``confidance`` column would otherwise be dropped
    without a word (and ``--min-confidence`` do nothing).
    """
    import difflib

    for field in names:
        close = difflib.get_close_matches(field, absent, n=1, cutoff=0.8)
        if close:
            raise InputError(
                f"{name}: unknown column `{field}` in the header: did you mean "
                f"`{close[0]}`? Rename it (a column to ignore needs a name unlike {hint})."
            )


def _data_rows(name: str, reader: CsvReader, n_fields: int) -> Iterator[tuple[int, list[str]]]:
    line_num = 0
    try:
        for row in reader:
            line_num = reader.line_num
            if is_blank(row):
                continue
            if len(row) != n_fields:
                extra = row[n_fields:]
                if len(row) < n_fields or not is_blank(extra):
                    raise InputError(
                        f"{name}, line {line_num}: expected {n_fields} comma-separated fields "
                        f"as in the header, got {len(row)}."
                    )
            yield line_num, row
    except csv.Error as exc:
        line_num = reader.line_num
        raise InputError(f"{name}, line {line_num}: {exc}.") from None


def is_blank(fields: Sequence[str]) -> bool:
    """Return whether every field is empty or white space (a blank row; True for none)."""
    return all(not field.strip() for field in fields)


# ---------------------------------------------------------------------------------------------
# The fields


def parse_label(text: str, column: str, where: str) -> str:
    """Return a label (any text), surrounding spaces removed.

    ``column`` and ``where`` (``"tracks.csv, line 7"``) name the field in the message.

    Raises
    ------
    InputError
        If the field is empty.

    """
    label = text.strip()
    if not label:
        raise InputError(f"{where}: expected a label in column `{column}`, got an empty field.")
    return label


def parse_frame(text: str, column: str, where: str) -> int:
    """Return an integer frame number: ``3`` or ``3.0``, not ``3.5``, ``1_0`` or empty.

    ``column`` and ``where`` (``"tracks.csv, line 7"``) name the field in the message.

    Raises
    ------
    InputError
        If the field is empty, not a whole number, or does not fit in 64 bits.

    """
    stripped = text.strip()
    expected = f"{where}: expected an integer frame number in column `{column}`"
    if not stripped:
        raise InputError(f"{expected}, got an empty field.")
    value: int | None = None
    if "_" not in stripped:
        try:
            value = int(stripped)
        except ValueError:
            try:
                number = float(stripped)
            except ValueError:
                number = math.nan
            if math.isfinite(number) and number.is_integer():
                value = int(number)
    if value is None:
        raise InputError(f"{expected}, got {stripped!r}.")
    if not -_INT64_LIMIT <= value < _INT64_LIMIT:
        raise InputError(f"{expected} that fits in 64 bits, got {stripped!r}.")
    return value


def parse_float(text: str, column: str, where: str) -> float:
    """Return a coordinate: empty or ``nan`` (any case, signed) is missing, NaN.

    ``column`` and ``where`` (``"tracks.csv, line 7"``) name the field in the message.

    Raises
    ------
    InputError
        If the field is not a number (``1_0``, which Python's ``float`` takes, included)
        or is infinite.

    """
    stripped = text.strip()
    if stripped.lower() in _MISSING_TEXT:
        return math.nan
    try:
        if "_" in stripped:
            raise ValueError(stripped)
        value = float(stripped)
    except ValueError:
        raise InputError(
            f"{where}: expected a number in column `{column}`, got {stripped!r}."
        ) from None
    if not math.isfinite(value):
        raise InputError(
            f"{where}: expected a finite number (or an empty field for a missing value) "
            f"in column `{column}`, got {stripped!r}."
        )
    return value


def same_values(a: Sequence[float], b: Sequence[float]) -> bool:
    """Return whether two rows of numbers are equal, NaN equal to NaN (a harmless repeat)."""
    return all(u == v or (math.isnan(u) and math.isnan(v)) for u, v in zip(a, b, strict=True))


# ---------------------------------------------------------------------------------------------
# Writing


def format_floats(values: np.ndarray) -> list[str]:
    """Return each value as the shortest text that reads back to the same float64, NaN as ""."""
    return ["" if math.isnan(v) else repr(v) for v in values.astype(np.float64).tolist()]


def check_labels(labels: Sequence[str], name: str) -> None:
    """Refuse labels a text file would not keep: empty, padded with white space, or with NUL.

    ``name`` is the argument's name for the message (``"points"``).

    Raises
    ------
    InputError

    """
    for label in labels:
        if not label or label != label.strip() or "\x00" in label:
            raise InputError(
                f"Expected `{name}` labels to be non-empty, without leading or trailing "
                f"white space or NUL characters (a CSV file would not keep them), got {label!r}."
            )


def check_frames(frames: np.ndarray) -> None:
    """Refuse frame numbers that repeat (the message gives the first repeated and its count).

    Raises
    ------
    InputError

    """
    unique, counts = np.unique(frames, return_counts=True)
    repeated = np.flatnonzero(counts > 1)
    if repeated.size:
        first = repeated[0]
        raise InputError(
            "Expected `frames` to be distinct frame numbers, got frame "
            f"{int(unique[first])} {int(counts[first])} times."
        )


def file_error(name: str, exc: InputError) -> InputError:
    """Return a model's own check (``Expected `frames` to ...``) as an error naming the file.

    A reader builds a :class:`~mvfactor.tracks.Tracks` or
    :class:`~mvfactor.io.points3d.Points3D` from what the file holds; when their
    validation refuses it, the message becomes ``name: expected `frames` to ...``.
    """
    message = str(exc)
    if message.startswith("Expected"):
        message = "expected" + message[len("Expected") :]
    return InputError(f"{name}: {message}")
