"""The work cell: obstacles around the arm, its collision model, and what a usable pose satisfies.

The names of the module this package replaced (``ftarm.cell``) still import from here.
"""

from __future__ import annotations

import importlib
from typing import Any


def __getattr__(name: str) -> Any:
    # The package replaced the module 'ftarm.cell.obstacles': its names still load from here.
    if name.startswith("__"):
        raise AttributeError(name)
    try:
        return getattr(importlib.import_module("ftarm.cell.obstacles"), name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
