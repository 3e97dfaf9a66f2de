"""What dexterity is left when joints lock: the measures of a Jacobian, their gradients, a smoothed
max-min.

The maths works on plain arrays of shape ``(..., m, n)`` and knows nothing of robots.

The names of the module this package replaced (``ftarm.measures``) still import from here.
"""

from __future__ import annotations

import importlib
from typing import Any


def __getattr__(name: str) -> Any:
    # The package replaced the module 'ftarm.measures.locked': its names still load from here.
    if name.startswith("__"):
        raise AttributeError(name)
    try:
        return getattr(importlib.import_module("ftarm.measures.locked"), name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
