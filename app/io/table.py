"""CSV tables as the project reads and writes them: one header row, numbers below.

Readers report the offending row and column in their messages; they accept ``,``, ``;`` or tab
as the delimiter and any of LF, CRLF or CR line endings.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

import numpy as np

from app.errors import DemonstrationError
from app.parameters import parse_number

__all__ = [
    "MAX_FIELD_CHARS",
    "MAX_ROWS",
    "MAX_TIME_S",
    "check_times",
    "csv_text",
    "is_number",
    "numeric_table",
    "read_text",
]

MAX_ROWS = 2_000_000  # about 33 minutes at 1 kHz; larger files are refused, not loaded
MAX_TIME_S = 1e10
"""[s], the largest |t| of a sample (about 317 years, so Unix times in seconds fit). Every duration and
sample count that follows from t stays finite and representable (a spline's acceleration divides by
duration^2, its jerk by duration^3; an export's rows are duration x rate), and steps of a
millisecond stay resolvable at that magnitude."""
MAX_FIELD_CHARS = 1000  # a number never needs more; longer cells are refused with a message
_BLOCK = 20_000  # rows converted to numbers at a time


def is_number(text: str) -> bool:
    """Whether text is a number as the tables write them (strictly: "1_0" and other scripts' digits are not)."""
    try:
        parse_number(text)
    except ValueError:
        return False
    return True


def numeric_table(text: str, what: str, header_optional: bool = False) -> tuple[list[str] | None, np.ndarray]:
    """Header and numeric body of a CSV text, with messages that name the offending cell.

    Args:
        text: the file's content.
        what: what the file is, for messages ("demonstration", "sEMG").
        header_optional: a first row of numbers is data, and the header is then None.

    Returns:
        (lower-case column names or None, Shape (rows, columns) float array).
    """
    if not text.strip():
        raise DemonstrationError(f"the {what} file is empty; it needs a header row and one row per sample")
    if "\x00" in text[:4096]:
        raise DemonstrationError(f"the {what} file is binary, not CSV text")
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    sample = text[:4096]
    delimiter = ","
    if sample.count(",") == 0:
        for candidate in (";", "\t"):
            if candidate in sample:
                delimiter = candidate
                break
    reader = csv.reader(io.StringIO(text), delimiter=delimiter)
    try:
        header, body = _rows(reader, what, header_optional)
    except csv.Error as error:
        raise DemonstrationError(
            f"the {what} file is not a CSV table (line {reader.line_num}: {error}); "
            f"cells are numbers of at most {MAX_FIELD_CHARS} characters"
        ) from None
    # numpy, like float(), reads "1_0" as 10 and digits of other scripts: no number of a table has them.
    newline = text.find("\n")
    data = text if header is None else (text[newline + 1 :] if newline >= 0 else "")
    if "_" in data or not data.isascii():
        _refuse_loose_number(data, delimiter, what, header, 1 if header is None else 2)
    return header, body


def _refuse_loose_number(data: str, delimiter: str, what: str, header: list[str] | None, first: int) -> None:
    """Raise naming the first cell holding '_' or a character beyond ASCII."""
    for number, row in enumerate(csv.reader(io.StringIO(data), delimiter=delimiter), start=first):
        for k, cell in enumerate(row):
            if "_" in cell or not cell.isascii():
                name = header[k] if header is not None and k < len(header) else f"column {k + 1}"
                raise DemonstrationError(
                    f"row {number}, column {name!r} of the {what} file is {cell.strip()[:40]!r}, not a number "
                    "(numbers are written with the digits 0-9, a sign, '.' and an exponent, without '_')"
                )


def _rows(reader, what: str, header_optional: bool) -> tuple[list[str] | None, np.ndarray]:
    first = next(reader, [])
    _check_cells(first, 1, what)
    header: list[str] | None = [h.strip().lower() for h in first]
    pending: list[list[str]] = []  # rows not yet converted; kept short so the GC never walks millions of lists
    blocks: list[np.ndarray] = []
    first_number = 2  # the file's row number of pending[0]
    if header_optional and header and all(is_number(h) for h in header):
        pending.append(first)  # no header: the first row is data
        header, first_number = None, 1
    elif not header or all(not h for h in header):
        raise DemonstrationError(f"the {what} file has an empty header row")
    if header is not None:
        seen: dict[str, int] = {}
        for k, name in enumerate(header):
            if name and name in seen:
                raise DemonstrationError(
                    f"the {what} file's header names column {name[:40]!r} twice (columns {seen[name] + 1} and "
                    f"{k + 1}); every column has its own name"
                )
            seen[name] = k
    width = len(header) if header is not None else len(first)
    names = header if header is not None else [f"column {k + 1}" for k in range(width)]
    count = len(pending)
    for number, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != width:
            raise DemonstrationError(
                f"row {number} of the {what} file has {len(row)} values but the header has {width} columns"
            )
        _check_cells(row, number, what)
        if count >= MAX_ROWS:
            raise DemonstrationError(f"the {what} file has more than {MAX_ROWS} rows; split it or downsample it")
        if not pending:
            first_number = number
        pending.append(row)
        count += 1
        if len(pending) >= _BLOCK:
            blocks.append(_numbers(pending, first_number, names, what))
            pending = []
    if pending:
        blocks.append(_numbers(pending, first_number, names, what))
    if not blocks:
        raise DemonstrationError(f"the {what} file has a header but no data rows")
    return header, np.concatenate(blocks)


def _numbers(rows: list[list[str]], first_number: int, names: list[str], what: str) -> np.ndarray:
    """A block of rows as floats, or an error naming the first cell that is not a number.

    Row numbers are approximate after blank lines, which are skipped.
    """
    try:
        return np.array(rows, dtype=float)
    except ValueError:
        for offset, row in enumerate(rows):
            for name, cell in zip(names, row, strict=True):
                if not is_number(cell):
                    raise DemonstrationError(
                        f"row {first_number + offset}, column {name!r} of the {what} file is "
                        f"{cell.strip()[:40]!r}, not a number"
                    ) from None
        raise


def _check_cells(row: list[str], number: int, what: str) -> None:
    for cell in row:
        if len(cell) > MAX_FIELD_CHARS:
            raise DemonstrationError(
                f"row {number} of the {what} file has a cell of {len(cell)} characters; "
                f"cells are numbers or names of at most {MAX_FIELD_CHARS} characters"
            )


def check_times(t: np.ndarray, what: str) -> None:
    """Refuse a time column with a finite value beyond MAX_TIME_S, naming the first such sample (NaN and
    inf have their own messages where the times are checked).

    Args:
        t: Shape (n,), the file's t column [s].
        what: what the file is, for the message ("demonstration", "sEMG").
    """
    far = np.abs(np.where(np.isfinite(t), t, 0.0)) > MAX_TIME_S
    if far.any():
        j = int(np.argmax(far))
        raise DemonstrationError(
            f"sample {j} of the {what} file has t = {t[j]:g} s; times are seconds within "
            f"+-{MAX_TIME_S:g} s (about 317 years): is the t column in another unit?"
        )


def csv_text(columns: dict[str, np.ndarray], fmt: str | list[str] = "%.17g") -> str:
    """CSV text of named columns of equal length (a header row, then full-precision numbers)."""
    names = list(columns)
    matrix = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    buffer = io.StringIO()
    buffer.write(",".join(names) + "\n")
    np.savetxt(buffer, matrix, delimiter=",", fmt=fmt)
    return buffer.getvalue()


def read_text(path: str | os.PathLike, what: str) -> str:
    """A text file's content, with a clear error when it is missing or not UTF-8."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DemonstrationError(f"{path} is not UTF-8 text; {what} is a CSV or JSON file") from None
    except OSError as error:
        raise DemonstrationError(f"cannot read {path}: {error.strerror}") from None
