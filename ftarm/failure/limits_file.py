"""The output of ``ftarm limits --out`` read back: the artificial ranges and each target's
verdicts, for ``ftarm show --limits``."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.arm import Arm
from ftarm.arm.identity import identity_mismatch
from ftarm.exceptions import InvalidInputError


@dataclass(frozen=True)
class LimitsFile:
    """A design of ``ftarm limits``.

    Attributes:
        path: The JSON file.
        robot: The arm's name.
        limits: ``joint -> (lower, upper)``: the artificial ranges [rad or m].
        centres: The targets ``(N, 3)`` [m] (``z = 0`` for a planar design).
        healthy: Reachable inside the box ``(N,)``.
        tolerant: In FTW(C_A) ``(N,)``.
        witnesses: A healthy pose inside the box per target ``(N, n)`` [rad or m] (NaN rows
            for none; all NaN for a planar design, whose CSV has none).
        cube_size: Side of a cell [m] (0 for a targets file).
        identity: The arm's ``tip``, ``tool``, ``tool_on``, ``task`` and ``length`` [m] as the
            design loaded it (:func:`ftarm.arm.identity.arm_identity`; ``tool_on`` is missing
            from designs written before it was recorded).
    """

    path: Path
    robot: str
    limits: dict[str, tuple[float, float]]
    centres: NDArray[np.float64] = field(repr=False)
    healthy: NDArray[np.bool_] = field(repr=False)
    tolerant: NDArray[np.bool_] = field(repr=False)
    witnesses: NDArray[np.float64] = field(repr=False)
    cube_size: float
    identity: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def tolerant_count(self) -> int:
        """Targets in FTW(C_A)."""
        return int(self.tolerant.sum())

    def pose(self) -> NDArray[np.float64]:
        """A pose to draw the arm at: the witness of the tolerant target nearest the tolerant
        targets' centroid, else of the target reachable inside the box nearest theirs, else the
        middle of the box [rad or m] (:meth:`pose_label` says which)."""
        for chosen in (self.tolerant, self.healthy):
            rows = np.flatnonzero(chosen & np.all(np.isfinite(self.witnesses), axis=1))
            if rows.size:
                mid = self.centres[chosen].mean(axis=0)
                best = rows[np.argmin(np.linalg.norm(self.centres[rows] - mid, axis=1))]
                return np.asarray(self.witnesses[best], dtype=float)
        return np.array([0.5 * (lo + hi) for lo, hi in self.limits.values()])

    def pose_label(self) -> str:
        """What :meth:`pose` is, for the legend's first line."""
        witnessed = np.all(np.isfinite(self.witnesses), axis=1)
        if np.any(self.tolerant & witnessed):
            return "a failure-tolerant cell's pose"
        if np.any(self.healthy & witnessed):
            return "a stranded cell's pose (no cell is failure tolerant)"
        if not witnessed.any():  # a planar design's CSV has no poses
            return "the middle of the designed box (the design records no poses)"
        return "the middle of the designed box (no cell has a pose inside it)"

    def check_arm(self, arm: Arm) -> None:
        """Check that ``arm`` is loaded with the design's tip and tool: its witnesses put that
        tip point on the cells (the task and the length change only the legend's measures).

        Raises:
            InvalidInputError: naming what differs and the options that load the arm as the
                design did.
        """
        data = self.identity
        if "tool_on" in data:
            # the task and length are the arm's own: only the tip and the tool are compared
            mine = {**data, "task": arm.task.name, "length": arm.task.length}
            differs = identity_mismatch(mine, arm)
        else:  # a design that does not record its tool: the tip's name is all there is
            tip = data.get("tip", arm.tip)
            differs = None if tip == arm.tip else f"tip {tip!r} (here {arm.tip!r})"
        if differs is not None:
            tool = data.get("tool")
            way = f"--tip {data.get('tool_on') if tool is not None else data.get('tip')}"
            if tool is not None:
                way += " --tool " + ",".join(f"{float(v):g}" for v in tool)
            elif data.get("tip") == "ftarm_tool":
                way = "the same --tip and --tool"
            raise InvalidInputError(
                f"the limits design {self.path} was made for another tip or tool: {differs}; "
                f"load the arm as the design did ({way})"
            )


def read_limits_file(path: str | Path, joints: tuple[str, ...]) -> LimitsFile:
    """Read a limits JSON (``ftarm limits --out``) and the CSV it names.

    Args:
        path: The JSON file.
        joints: The arm's joint names, which the design must name in order.

    Raises:
        InvalidInputError: for a file that is not a limits JSON, a design for other joints, or a
            CSV that is missing.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text())
        limits = {str(j): (float(a), float(b)) for j, (a, b) in data["limits"].items()}
        table = Path(data["csv"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise InvalidInputError(
            f"{p} is not the JSON of ftarm limits --out ({type(exc).__name__}: {exc}); give the "
            "panda_limits.json-like file it wrote"
        ) from None
    if tuple(limits) != tuple(joints):
        raise InvalidInputError(
            f"{p} designs limits for joints {', '.join(limits)}, not this arm's "
            f"{', '.join(joints)}; show the robot it was made for"
        )
    rows = _rows(table, p)
    centres = np.array([[float(r.get(c) or 0.0) for c in ("x", "y", "z")] for r in rows])
    q = np.array([[float(r.get(f"q_{j}") or "nan") for j in joints] for r in rows])
    return LimitsFile(
        path=p,
        robot=str(data.get("robot", "")),
        limits=limits,
        centres=centres.reshape(-1, 3),
        healthy=np.array([r["healthy"] == "1" for r in rows], dtype=bool),
        tolerant=np.array([r["tolerant"] == "1" for r in rows], dtype=bool),
        witnesses=q.reshape(len(rows), len(joints)),
        cube_size=float(data.get("cube_size") or 0.0),
        identity={k: data[k] for k in ("tip", "tool", "tool_on", "task", "length") if k in data},
    )


def _rows(table: Path, json_path: Path) -> list[dict[str, str]]:
    """The CSV's rows (found beside the JSON when its recorded path has moved)."""
    import csv

    if not table.exists():
        table = json_path.parent / table.name
    try:
        with open(table, newline="") as f:
            return list(csv.DictReader(f))
    except OSError as exc:
        raise InvalidInputError(
            f"the CSV {table} of {json_path} cannot be read ({exc.strerror}); keep it beside the "
            "JSON"
        ) from None
