"""Tip targets: read from a CSV file, laid out on a grid over a region, or taken from a map.

A target is a goal of the tip in a task space (:func:`ftarm.arm.ik.goal_columns`): a position in
the task's linear rows (``x,y`` for ``planar``, ``x,y,z`` for ``position``), followed by
``roll,pitch,yaw`` [rad] in a task with angular rows (``pose``).

- :func:`read_targets`: a CSV whose header names those columns (any order), one target a
  line; paths (:mod:`ftarm.failure.plan`) may add a time column.
- a region's targets are the cell centres of :class:`ftarm.workmap.grid.Grid`, the grid
  ``ftarm map`` lays out.

A map CSV written by ``ftarm map`` is read by :func:`ftarm.workmap.read_map_csv`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.ik import ORIENTATION_COLUMNS
from ftarm.exceptions import InvalidInputError
from ftarm.io.csv_table import read_csv_table

#: Names a time column may have (any case) in a path file [s].
TIME_COLUMNS = ("time", "t", "time_s", "timestamp")

#: Largest number of grid cells a region may have unless the caller raises it.
DEFAULT_MAX_CELLS = 20_000


def header_task(header: Sequence[str]) -> str | None:
    """The task a targets header names: its linear columns, plus the angular rows when it has
    ``roll, pitch, yaw`` (``"x,y"``, ``"x,y,z,wx,wy,wz"``...); ``None`` if it names none."""
    lower = [h.strip().lower() for h in header]
    linear = [r for r in ("x", "y", "z") if r in lower]
    if not linear:
        return None
    angular = ["wx", "wy", "wz"] if any(r in lower for r in ORIENTATION_COLUMNS) else []
    return ",".join(linear + angular)


def read_targets(
    path: str | os.PathLike[str],
    columns: Sequence[str],
    *,
    what: str = "targets file",
    time: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Read targets from a CSV: a header naming ``columns`` (any order), one target a line.

    Args:
        path: The CSV file.
        columns: The goal columns of the task (:func:`ftarm.arm.ik.goal_columns`).
        what: What the file is, for messages.
        time: Accept one time column (:data:`TIME_COLUMNS`) [s].

    Returns:
        ``(targets (T, len(columns)) in columns order, time (T,) or None)``.

    Raises:
        InvalidInputError: for a missing or unknown column, a cell that is not a finite
            number, or a file that cannot be read.
    """
    table = read_csv_table(path, what)
    header = table.header
    times = [h for h in header if h.lower() in TIME_COLUMNS] if time else []
    if len(times) > 1:
        raise InvalidInputError(f"{what} {Path(path)} has two time columns: {', '.join(times)}")
    missing = [c for c in columns if c not in header]
    if missing:
        raise InvalidInputError(
            f"{what} {Path(path)} has no column {missing[0]!r}; in this task its header names "
            f"{', '.join(columns)}" + (" (and optionally time [s])" if time else "")
        )
    unknown = [h for h in header if h not in columns and h not in times]
    if unknown:
        extra = " and optionally a time column" if time else ""
        raise InvalidInputError(
            f"{what} {Path(path)} has unknown column {unknown[0]!r}; its columns are "
            f"{', '.join(columns)}{extra}"
        )
    values = table.numbers(columns)
    stamps = table.numbers(times)[:, 0] if times else None
    return values, stamps
