"""The one CSV reader of ftarm's inputs (trajectories, targets, paths): a header and rows of
numbers, every message naming the line of the file as an editor counts it.

The rules, the same for every input: the file is read through :func:`ftarm.io.files.read_input`
(a size cap; folders and devices refused), as UTF-8 with or without a byte-order mark, with no
NUL bytes; blank lines are skipped but still counted; the header names each column once; every
row has as many cells as the header; a number is what Python's ``float`` reads, except that
digit separators (``1_5``) are refused, and it must be finite.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ftarm.exceptions import InvalidInputError
from ftarm.io.files import read_input

#: Largest CSV input read [bytes] (a million rows of a dozen numbers).
MAX_CSV_BYTES = 256 * 2**20

#: An underscore between digits: ``float`` reads ``1_5`` as 15, which no CSV means.
_SEPARATOR = re.compile(r"\d_\d")


@dataclass(frozen=True)
class CsvTable:
    """A CSV file's header and data rows, each row with the line it starts on.

    Attributes:
        file: The file.
        what: What the file is, for messages (``"trajectory"``, ``"targets file"``).
        header: The column names, stripped.
        rows: The data rows (blank lines dropped).
        lines: The line of the file each row starts on (1 is the first line).
    """

    file: Path
    what: str
    header: list[str]
    rows: list[list[str]]
    lines: list[int]

    def where(self, row: int) -> str:
        """``"<what> <file>, line <n>"`` for data row ``row`` (0-based)."""
        return f"{self.what} {self.file}, line {self.lines[row]}"

    def numbers(self, columns: Sequence[str]) -> NDArray[np.float64]:
        """The named columns as finite floats, ``(rows, len(columns))``.

        Raises:
            InvalidInputError: for a cell that is not a number (``1_5`` and digits other than
                ASCII's, such as ``'١'``, included) or is NaN
                or inf, naming its line and column.
        """
        out = np.empty((len(self.rows), len(columns)))
        for c, name in enumerate(columns):
            col = self.header.index(name)
            for r, row in enumerate(self.rows):
                out[r, c] = self._number(r, name, row[col])
        return out

    def _number(self, r: int, name: str, cell: str) -> float:
        try:
            if not cell.isascii() or _SEPARATOR.search(cell):  # float() takes '١' and '1_5'
                raise ValueError
            value = float(cell)
        except ValueError:
            raise InvalidInputError(
                f"{self.where(r)}, column {name!r}: {cell!r} is not a number"
            ) from None
        if not math.isfinite(value):
            raise InvalidInputError(
                f"{self.where(r)}, column {name!r}: {cell.strip()} is not a finite number"
            )
        return value


def read_csv_table(
    path: str | os.PathLike[str], what: str, *, max_bytes: int = MAX_CSV_BYTES
) -> CsvTable:
    """Read a CSV input: its header and its data rows.

    Args:
        path: The file (or a pipe).
        what: What the file is, for messages.
        max_bytes: The size cap.

    Raises:
        InvalidInputError: for a file that cannot be read, is over the cap, is not UTF-8 text
            or not CSV, is empty, has no data rows, names a column twice, or has a row of
            another length than the header.
    """
    file = Path(path)
    data = read_input(file, what, max_bytes=max_bytes)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InvalidInputError(f"{what} {file} is not UTF-8 text") from None
    if "\0" in text:
        raise InvalidInputError(f"{what} {file} holds NUL bytes: it is not a CSV text file")
    rows, lines = _rows(text, file, what)
    if not rows:
        raise InvalidInputError(f"{what} {file} is empty; it needs a header line")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        raise InvalidInputError(f"{what} {file} names a column twice")
    if len(rows) < 2:
        raise InvalidInputError(f"{what} {file} has a header but no rows")
    table = CsvTable(file, what, header, rows[1:], lines[1:])
    for r, row in enumerate(table.rows):
        if len(row) != len(header):
            raise InvalidInputError(
                f"{table.where(r)}: {len(row)} cells, the header has {len(header)}"
            )
    return table


def _rows(text: str, file: Path, what: str) -> tuple[list[list[str]], list[int]]:
    """The non-blank rows of CSV text and the line each starts on."""
    reader = csv.reader(io.StringIO(text, newline=""))
    rows: list[list[str]] = []
    lines: list[int] = []
    start = 1
    try:
        for row in reader:
            if any(cell.strip() for cell in row):
                rows.append(row)
                lines.append(start)
            start = reader.line_num + 1
    except csv.Error as exc:  # a field over the csv module's limit, an unclosed quote
        raise InvalidInputError(
            f"{what} {file}, line {reader.line_num}: {exc}; is it a CSV file?"
        ) from None
    return rows, lines


__all__ = ["MAX_CSV_BYTES", "CsvTable", "read_csv_table"]
