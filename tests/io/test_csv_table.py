"""Tests of ftarm.io.csv_table, the one CSV reader: lines counted as an editor counts them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftarm.exceptions import InvalidInputError
from ftarm.io.csv_table import read_csv_table


def _write(tmp_path: Path, text: str | bytes) -> Path:
    path = tmp_path / "t.csv"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def test_a_bad_cell_is_named_by_its_line_in_the_file(tmp_path: Path) -> None:
    # line 1 header, 2 blank, 3 a row, 4 blank, 5 the bad cell
    path = _write(tmp_path, "x,y\n\n1,2\n\n3,oops\n")
    table = read_csv_table(path, "targets file")
    assert table.lines == [3, 5]
    with pytest.raises(InvalidInputError, match=r"line 5, column 'y': 'oops' is not a number"):
        table.numbers(["x", "y"])


def test_a_quoted_newline_keeps_the_count(tmp_path: Path) -> None:
    path = _write(tmp_path, 'x,name\n1,"two\nlines"\n2,ok\n')
    table = read_csv_table(path, "file")
    assert table.lines == [2, 4]


def test_a_byte_order_mark_is_not_part_of_the_first_column(tmp_path: Path) -> None:
    path = _write(tmp_path, b"\xef\xbb\xbfx,y\n1,2\n")
    table = read_csv_table(path, "targets file")
    assert table.header == ["x", "y"]
    assert np.array_equal(table.numbers(["x", "y"]), [[1.0, 2.0]])


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("x\n1_5\n", "'1_5' is not a number"),
        ("x\nnan\n", "nan is not a finite number"),
        ("x\n-inf\n", "-inf is not a finite number"),
    ],
)
def test_numbers_are_plain_and_finite(tmp_path: Path, text: str, words: str) -> None:
    table = read_csv_table(_write(tmp_path, text), "file")
    with pytest.raises(InvalidInputError, match="line 2") as err:
        table.numbers(["x"])
    assert words in str(err.value)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("", "is empty"),
        ("\n\n", "is empty"),
        ("x,y\n", "has a header but no rows"),
        ("x,x\n1,2\n", "names a column twice"),
        ("x,y\n1,2\n\n3\n", "line 4: 1 cells, the header has 2"),
        (b"x\n\xff\n", "is not UTF-8 text"),
        (b"x\n1\x00\n", "holds NUL bytes"),
    ],
)
def test_bad_files_are_one_line(tmp_path: Path, text: str | bytes, words: str) -> None:
    with pytest.raises(InvalidInputError) as err:
        read_csv_table(_write(tmp_path, text), "file")
    assert words in str(err.value) and "\n" not in str(err.value)


def test_the_size_cap_and_devices(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError):
        read_csv_table(_write(tmp_path, "x\n" + "1\n" * 100), "file", max_bytes=50)
    with pytest.raises(InvalidInputError):
        read_csv_table("/dev/zero", "file")
