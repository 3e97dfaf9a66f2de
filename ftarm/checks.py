"""Checks of the numbers a caller gives, in one place.

The tests (:func:`is_integer`, :func:`is_count`, :func:`is_number`) say whether a value is
what a parameter needs; each caller keeps its own one-line message, which names the parameter
and the way out. Plumbing: this module imports nothing but :mod:`ftarm.exceptions` (NumPy's
scalars are :mod:`numbers` types), so any layer may use it and ``ftarm --help`` stays light.
"""

from __future__ import annotations

import math
import numbers

from ftarm.exceptions import InvalidInputError


def is_integer(value: object) -> bool:
    """Whether ``value`` is an integer: a Python or NumPy integer, never a ``bool``."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_count(value: object, minimum: int = 1) -> bool:
    """Whether ``value`` is an integer of at least ``minimum`` (a number of samples, joints,
    workers, ...)."""
    return isinstance(value, numbers.Integral) and is_integer(value) and int(value) >= minimum


def is_number(value: object, minimum: float = -math.inf) -> bool:
    """Whether ``value`` is a finite real number (not a ``bool``) of at least ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    number = float(value)
    return math.isfinite(number) and number >= minimum


def check_seed(seed: object) -> None:
    """Refuse a seed that is not a non-negative integer (``None`` means fresh entropy).

    Raises:
        InvalidInputError: for a negative, fractional or non-integer seed.
    """
    if seed is None:
        return
    if not is_count(seed, 0):
        raise InvalidInputError(f"the seed must be a non-negative integer, got {seed!r}")
