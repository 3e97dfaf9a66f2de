"""The identity of the arm a map was made for, kept beside its CSV (``ROBOT_map.json``), and
the checks that a map read back belongs to the arm it is replayed on.

A map's values hold only for the arm loaded as the map loaded it: the same tip frame, the same
tool, task and length. A map made with ``--tool`` and replayed without it prints other numbers
for the same pose (rtb-data's IRB140: 0.4583 in the map, 0.1610 replayed without the 0.15 m
tool). ``ftarm map`` writes the identity next to the CSV with a digest of the CSV, so a CSV
replaced later is not checked against a stale identity; a map without one (written before the
identity was kept) is accepted with a note that it cannot be checked.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ftarm.arm.arm import Arm
from ftarm.exceptions import InvalidInputError

#: The version of the identity's layout.
IDENTITY_FORMAT = 1

#: Relative tolerance on the task length and absolute one on the tool's values [m, rad].
_TOLERANCE = 1e-9


def identity_path(csv_path: str | Path) -> Path:
    """The identity file of a map's CSV: ``ROBOT_map.csv`` -> ``ROBOT_map.json``."""
    return Path(csv_path).with_suffix(".json")


def file_digest(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, in hex."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def map_identity(
    arm: Arm, cell_file: str | None, cell_size: float, csv_text: str
) -> dict[str, Any]:
    """The identity of ``arm`` as the map loaded it.

    Args:
        arm: The arm of the map.
        cell_file: The ``--cell`` file, or ``None`` (the default cell, or ``--no-cell``).
        cell_size: The side of the map's cubes [m].
        csv_text: The CSV as written (its digest ties the identity to it).

    Returns:
        ``format``, ``robot``, ``tip``, ``tool`` (``x, y, z[, roll, pitch, yaw]`` [m, rad] or
        ``None``), ``tool_on`` (the frame the tool is on), ``task``, ``length`` [m],
        ``joint_names``, ``cell`` (``None`` or the file's name and SHA-256), ``cell_size`` [m]
        and ``csv_sha256``.
    """
    kin = arm.kin
    cell = None
    if cell_file is not None:
        cell = {"file": Path(cell_file).name, "sha256": file_digest(cell_file)}
    return {
        "format": IDENTITY_FORMAT,
        "robot": arm.name,
        "tip": arm.tip,
        "tool": None if kin.tool is None else list(kin.tool),
        "tool_on": kin.tool_on,
        "task": arm.task.name,
        "length": arm.task.length,
        "joint_names": list(arm.joint_names),
        "cell": cell,
        "cell_size": float(cell_size),
        "csv_sha256": hashlib.sha256(csv_text.encode("utf-8")).hexdigest(),
    }


def read_identity(csv_path: str | Path) -> tuple[dict[str, Any] | None, str | None]:
    """The identity written beside a map's CSV, or why there is none to check against.

    Returns:
        ``(identity, None)``, or ``(None, note)`` for a map without an identity file, with one
        that cannot be read, or with one written for another CSV.
    """
    where = identity_path(csv_path)
    if not where.is_file():
        return None, (
            f"the map {csv_path} has no identity file ({where.name}: maps written before it was "
            "kept); it cannot be checked that this arm is loaded as the map's was (the same "
            "--tip, --tool, --task and --length)"
        )
    try:
        data = json.loads(where.read_text(encoding="utf-8"))
        if not isinstance(data, dict) or data.get("format") != IDENTITY_FORMAT:
            raise ValueError(where.name)
        digest = file_digest(csv_path)
    except (OSError, UnicodeDecodeError, ValueError):
        return None, f"{where} is not a map's identity file; the map cannot be checked"
    if data.get("csv_sha256") != digest:
        return None, (
            f"{where.name} was written for another version of {Path(csv_path).name} (the CSV "
            "changed since); the map cannot be checked"
        )
    return data, None


def load_line(identity: dict[str, Any]) -> str:
    """The options that load the arm as the map did: ``--tip T [--tool X,Y,Z] --task K
    --length L``."""
    tool = identity.get("tool")
    tip = identity.get("tool_on") if tool is not None else identity.get("tip")
    parts = [f"--tip {tip}"]
    if tool is not None:
        parts.append("--tool " + ",".join(f"{float(v):g}" for v in tool))
    parts += [f"--task {identity.get('task')}", f"--length {float(identity['length']):g}"]
    return " ".join(parts)


def identity_mismatch(identity: dict[str, Any], arm: Arm) -> str | None:
    """What differs between the map's arm and ``arm`` (tip, tool, task, length), or ``None``."""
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


def check_map_arm(csv_path: str | Path, arm: Arm) -> tuple[dict[str, Any] | None, str | None]:
    """Check that a map belongs to ``arm`` as loaded.

    Returns:
        ``(identity, None)`` for a map that belongs to the arm, ``(None, note)`` for one that
        cannot be checked (no identity file, or one written for another CSV).

    Raises:
        InvalidInputError: when the map was made for another tip, tool, task or length, naming
            the options that load the arm as the map did.
    """
    identity, note = read_identity(csv_path)
    if identity is None:
        return None, note
    differs = identity_mismatch(identity, arm)
    if differs is not None:
        raise InvalidInputError(
            f"the map {csv_path} was made for another arm: {differs}; load the arm as the map "
            f"did ({load_line(identity)})"
        )
    return identity, None


def check_pose_in_cell(
    csv_path: str | Path, arm: Arm, q: np.ndarray, centre: np.ndarray, size: float
) -> None:
    """Check that a map's pose puts this arm's tip in its cube (a map from another tool or
    tip does not: its poses put that tool point there).

    Args:
        csv_path: The map, for the message.
        arm: The arm as loaded.
        q: The cell's pose [rad or m].
        centre: The cube's centre [m].
        size: The cube's side [m].

    Raises:
        InvalidInputError: when the tip is outside the cube by more than 1 % of its side.
    """
    _, tip = arm.tip_pose(q)
    off = float(np.max(np.abs(tip - centre)) - 0.5 * size)
    if off > 0.01 * size:
        raise InvalidInputError(
            f"the best pose of the map {csv_path} puts this arm's tip {off * 1e3:.1f} mm outside "
            "its cube: the map was made for another tip or tool; load the arm as the map did "
            "(the same --tip, --tool, --task and --length)"
        )


def _same_tool(a: list[float] | None, b: list[float] | None) -> bool:
    """Whether two tools are the same (``None``: no tool; a missing rotation is zero)."""
    if a is None or b is None:
        return a is None and b is None
    pa, pb = list(a) + [0.0] * (6 - len(a)), list(b) + [0.0] * (6 - len(b))
    return all(abs(float(x) - float(y)) <= _TOLERANCE for x, y in zip(pa, pb, strict=True))


def _tool_text(tool: list[float] | None) -> str:
    """``none`` or ``x,y,z[,...]``."""
    return "none" if tool is None else ",".join(f"{float(v):g}" for v in tool)
