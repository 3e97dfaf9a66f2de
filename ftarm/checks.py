"""Checks of the numbers a caller gives, in one place: each refuses with the library's one line.

Plumbing: this module imports only NumPy and :mod:`ftarm.exceptions`, so any layer may use it.
"""

from __future__ import annotations

import numpy as np

from ftarm.exceptions import InvalidInputError


def check_seed(seed: object) -> None:
    """Refuse a seed that is not a non-negative integer (``None`` means fresh entropy).

    Raises:
        InvalidInputError: for a negative, fractional or non-integer seed.
    """
    if seed is None:
        return
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError(f"the seed must be a non-negative integer, got {seed!r}")
