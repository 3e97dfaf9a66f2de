"""Synthesis: real, loadable arms whose nominal pose is an optimal fault-tolerant design.

The names of the module this package replaced (``ftarm.synthesis``) still import from here.
"""

from __future__ import annotations

import importlib
from typing import Any


def __getattr__(name: str) -> Any:
    # The package replaced the module 'ftarm.synthesis.builder': its names still load from here.
    if name.startswith("__"):
        raise AttributeError(name)
    try:
        return getattr(importlib.import_module("ftarm.synthesis.builder"), name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
