"""Tests of ftarm.checks, the one set of number checks the library's parameters go through."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ftarm
from ftarm.checks import check_seed, is_count, is_integer, is_number
from ftarm.exceptions import InvalidInputError


@pytest.mark.parametrize("value", [0, 7, -3, np.int64(5), np.uint8(2), 10**30])
def test_integers(value: object) -> None:
    assert is_integer(value)


@pytest.mark.parametrize("value", [True, np.bool_(True), 1.0, "3", None, np.float64(2.0), [1]])
def test_not_integers(value: object) -> None:
    assert not is_integer(value) and not is_count(value, 0)


def test_counts_have_a_floor() -> None:
    assert is_count(1) and is_count(np.int32(3), 3) and not is_count(0) and not is_count(2, 3)


@pytest.mark.parametrize(
    ("value", "minimum", "ok"),
    [
        (0.0, 0.0, True),
        (np.float32(0.5), 0.0, True),
        (3, 0.0, True),
        (-1e-9, 0.0, False),
        (math.inf, 0.0, False),
        (math.nan, -math.inf, False),
        (True, 0.0, False),
        ("1", 0.0, False),
    ],
)
def test_numbers(value: object, minimum: float, ok: bool) -> None:
    assert is_number(value, minimum) is ok


def test_the_library_uses_them() -> None:
    """A NumPy integer is a count everywhere (it was refused by some parameters before)."""
    arm = ftarm.load_arm("planar_3r")
    assert arm.sample(np.int64(3)).shape == (3, 3)
    for bad in (True, 2.0, -1):
        with pytest.raises(InvalidInputError):
            arm.sample(bad)  # type: ignore[arg-type]
    check_seed(np.int64(4))
    with pytest.raises(InvalidInputError, match="non-negative integer"):
        check_seed(-1)
