"""Audits: an arm's fault tolerance at a pose, along a trajectory, over its workspace; comparisons
and the atlas.

The names of the module this package replaced (``ftarm.audit``) still import from here.
"""

from __future__ import annotations

import importlib
from typing import Any


def __getattr__(name: str) -> Any:
    # The package replaced the module 'ftarm.audit.audit': its names still load from here.
    if name.startswith("__"):
        raise AttributeError(name)
    try:
        return getattr(importlib.import_module("ftarm.audit.audit"), name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
