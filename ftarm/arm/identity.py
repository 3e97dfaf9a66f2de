"""The identity of an arm as it was loaded: its tip, tool, task and length.

An output made for one arm (a map, a plan) records it, and a command that replays the output
checks it against the arm it loaded: the same description read with another ``--tool`` or
``--task`` gives other numbers for the same joint values.
"""

from __future__ import annotations

import math
from typing import Any

from ftarm.arm.arm import Arm

#: Relative tolerance of a recorded length and absolute one of a tool's values [m, rad].
_TOLERANCE = 1e-9


def arm_identity(arm: Arm) -> dict[str, Any]:
    """``tip``, ``tool`` (``x, y, z[, roll, pitch, yaw]`` [m, rad] or ``None``), ``tool_on``
    (the description's frame the tool is on), ``task`` and ``length`` [m] of ``arm``."""
    kin = arm.kin
    return {
        "tip": arm.tip,
        "tool": None if kin.tool is None else list(kin.tool),
        "tool_on": kin.tool_on,
        "task": arm.task.name,
        "length": arm.task.length,
    }


def load_line(identity: dict[str, Any]) -> str:
    """The options that load the arm as the output recorded: ``--tip T [--tool X,Y,Z] --task K
    --length L``."""
    tool = identity.get("tool")
    tip = identity.get("tool_on") if tool is not None else identity.get("tip")
    parts = [f"--tip {tip}"]
    if tool is not None:
        parts.append("--tool " + ",".join(f"{float(v):g}" for v in tool))
    parts += [f"--task {identity.get('task')}", f"--length {float(identity['length']):g}"]
    return " ".join(parts)


def identity_mismatch(identity: dict[str, Any], arm: Arm) -> str | None:
    """What differs between the recorded arm ``identity`` and ``arm`` (tip, tool, task,
    length), or ``None``."""
    kin = arm.kin
    here_tool = None if kin.tool is None else list(kin.tool)
    there_tool = identity.get("tool")
    differs = []
    there_tip = identity.get("tool_on") or identity.get("tip")  # the description's frame
    if there_tip != kin.description_tip:
        differs.append(f"tip {there_tip!r} (here {kin.description_tip!r})")
    if not _same_tool(there_tool, here_tool):
        differs.append(f"tool {_tool_text(there_tool)} (here {_tool_text(here_tool)})")
    if identity.get("task") != arm.task.name:
        differs.append(f"task {identity.get('task')} (here {arm.task.name})")
    length = identity.get("length")
    if not isinstance(length, (int, float)) or not math.isclose(
        float(length), arm.task.length, rel_tol=_TOLERANCE
    ):
        differs.append(f"length {length} m (here {arm.task.length:g} m)")
    return "; ".join(differs) if differs else None


def _same_tool(a: list[float] | None, b: list[float] | None) -> bool:
    """Whether two tools are the same (``None``: no tool; a missing rotation is zero)."""
    if a is None or b is None:
        return a is None and b is None
    pa, pb = list(a) + [0.0] * (6 - len(a)), list(b) + [0.0] * (6 - len(b))
    return all(abs(float(x) - float(y)) <= _TOLERANCE for x, y in zip(pa, pb, strict=True))


def _tool_text(tool: list[float] | None) -> str:
    """``none`` or ``x,y,z[,...]``."""
    return "none" if tool is None else ",".join(f"{float(v):g}" for v in tool)
