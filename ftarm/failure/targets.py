"""Tip targets: read from a CSV file, laid out on a grid over a region, or taken from a map.

A target is a goal of the tip in a task space (:func:`ftarm.arm.ik.goal_columns`): a position in
the task's linear rows (``x,y`` for ``planar``, ``x,y,z`` for ``position``), followed by
``roll,pitch,yaw`` [rad] in a task with angular rows (``pose``).

- :func:`read_targets`: a CSV whose header names those columns (any order), one target a
  line; paths (:mod:`ftarm.failure.plan`) may add a time column.
- :class:`Grid`: the centres of the cubes (squares in a planar task) of side ``cell_size``
  that tile a region from its lower corner, as ``ftarm map`` lays them out.

A map CSV written by ``ftarm map`` is read by :func:`ftarm.workmap.read_map_csv`.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.ik import ORIENTATION_COLUMNS
from ftarm.exceptions import InvalidInputError, TooManyCellsError

#: Names a time column may have (any case) in a path file [s].
TIME_COLUMNS = ("time", "t", "time_s", "timestamp")

#: Largest number of grid cells a region may have unless the caller raises it.
DEFAULT_MAX_CELLS = 20_000


def read_rows(path: str | os.PathLike[str], what: str) -> tuple[list[str], list[list[str]]]:
    """The header and the data rows of a UTF-8 CSV file, blank lines dropped.

    Raises:
        InvalidInputError: for a file that cannot be read, is not UTF-8, is empty, has no data
            rows, names a column twice or has a row of the wrong length.
    """
    file = Path(path)
    try:
        with file.open(newline="", encoding="utf-8") as handle:
            rows = [r for r in csv.reader(handle) if any(cell.strip() for cell in r)]
    except OSError as exc:
        raise InvalidInputError(f"cannot read {what} {file}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise InvalidInputError(f"{what} {file} is not UTF-8 text") from None
    except csv.Error as exc:
        raise InvalidInputError(f"{what} {file} is not a CSV file: {exc}") from None
    if not rows:
        raise InvalidInputError(f"{what} {file} is empty; it needs a header line")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        raise InvalidInputError(f"{what} {file} names a column twice")
    if len(rows) < 2:
        raise InvalidInputError(f"{what} {file} has a header but no rows")
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InvalidInputError(
                f"{what} {file}, line {line}: {len(row)} cells, the header has {len(header)}"
            )
    return header, rows[1:]


def numeric_columns(
    path: str | os.PathLike[str],
    what: str,
    header: list[str],
    rows: list[list[str]],
    columns: Sequence[str],
) -> NDArray[np.float64]:
    """The named columns as floats ``(rows, len(columns))``.

    Raises:
        InvalidInputError: for a cell that is not a number, or NaN or inf (naming the line).
    """
    out = np.empty((len(rows), len(columns)))
    for c, name in enumerate(columns):
        col = header.index(name)
        for r, row in enumerate(rows):
            try:
                value = float(row[col])
            except ValueError:
                raise InvalidInputError(
                    f"{what} {Path(path)}, line {r + 2}, column {name!r}: {row[col]!r} is not a "
                    "number"
                ) from None
            if not math.isfinite(value):
                raise InvalidInputError(
                    f"{what} {Path(path)}, line {r + 2}, column {name!r}: {row[col].strip()} is "
                    "not a finite number"
                )
            out[r, c] = value
    return out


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
    header, rows = read_rows(path, what)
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
    values = numeric_columns(path, what, header, rows, columns)
    stamps = numeric_columns(path, what, header, rows, times)[:, 0] if times else None
    return values, stamps


@dataclass(frozen=True)
class Grid:
    """Cells of side ``cell_size`` tiling a box from its lower corner (squares in 2-D).

    Attributes:
        lower: Lower corner of the region ``(k,)`` [m].
        upper: Upper corner ``(k,)`` [m].
        cell_size: Side of a cell [m].
        shape: Cells along each axis.
        centres: Cell centres ``(cells, k)`` [m], the last axis varying fastest.
    """

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    cell_size: float
    shape: tuple[int, ...]
    centres: NDArray[np.float64] = field(repr=False)

    @property
    def cell_measure(self) -> float:
        """Volume [m^3] (area [m^2] in 2-D) of one cell."""
        return float(self.cell_size ** len(self.shape))

    @classmethod
    def over(
        cls,
        lower: Sequence[float],
        upper: Sequence[float],
        cell_size: float,
        *,
        max_cells: int = DEFAULT_MAX_CELLS,
    ) -> Grid:
        """The cells of a box; an axis whose length is not a whole number of cells gets one
        more, which sticks out past the upper corner.

        Raises:
            InvalidInputError: for a lower corner not below the upper one, or a cell size that
                is not positive.
            TooManyCellsError: for more than ``max_cells`` cells (it carries the count).
        """
        lo = np.asarray(lower, dtype=float)
        hi = np.asarray(upper, dtype=float)
        if not (math.isfinite(cell_size) and cell_size > 0):
            raise InvalidInputError(
                f"the cell size must be a positive number of metres: {cell_size}"
            )
        if lo.shape != hi.shape or not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)):
            raise InvalidInputError("the region's corners must be finite numbers")
        bad = np.flatnonzero(lo >= hi)
        if bad.size:
            axis = "xyz"[int(bad[0])]
            raise InvalidInputError(
                f"the region's {axis} range {lo[bad[0]]:g}:{hi[bad[0]]:g} is empty; give LO:HI "
                "with LO < HI"
            )
        counts = np.maximum(1, np.ceil((hi - lo) / cell_size - 1e-9)).astype(int)
        total = int(np.prod(counts))
        if total > max_cells:
            shape = " x ".join(str(int(c)) for c in counts)
            raise TooManyCellsError(
                f"the region holds {total} cells of {cell_size:g} m ({shape}), over the cap of "
                f"{max_cells}; raise the cap, use larger cells or a smaller region",
                cells=total,
                cap=max_cells,
            )
        axes = [lo[i] + (np.arange(c) + 0.5) * cell_size for i, c in enumerate(counts)]
        mesh = np.meshgrid(*axes, indexing="ij")
        centres = np.stack([m.ravel() for m in mesh], axis=1)
        return cls(
            tuple(float(v) for v in lo),
            tuple(float(v) for v in hi),
            float(cell_size),
            tuple(int(c) for c in counts),
            centres,
        )


def parse_region(text: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``"x0:x1,y0:y1[,z0:z1]"`` [m] as ``(lower, upper)``.

    Raises:
        InvalidInputError: for another form, or ranges that are not numbers.
    """
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) not in (2, 3):
        raise InvalidInputError(f"a region is x0:x1,y0:y1 or x0:x1,y0:y1,z0:z1 [m], got {text!r}")
    lower, upper = [], []
    for axis, part in zip("xyz", parts, strict=False):
        lo, sep, hi = part.partition(":")
        try:
            if not sep:
                raise ValueError
            lower.append(float(lo))
            upper.append(float(hi))
        except ValueError:
            raise InvalidInputError(
                f"the region's {axis} range must be LO:HI in metres, got {part!r}"
            ) from None
    return tuple(lower), tuple(upper)
