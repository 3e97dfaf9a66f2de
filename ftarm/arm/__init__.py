"""The arm: a robot and a chain of joints with a task space; its model, registry, kinematics,
sampling and IK.

The names of the module this package replaced (``ftarm.arm``) still import from here.
"""

from __future__ import annotations

import importlib
from typing import Any


def __getattr__(name: str) -> Any:
    # The package replaced the module 'ftarm.arm.arm': its names still load from here.
    if name.startswith("__"):
        raise AttributeError(name)
    try:
        return getattr(importlib.import_module("ftarm.arm.arm"), name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
