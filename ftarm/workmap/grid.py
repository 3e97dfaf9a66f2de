"""The cells of a workspace map: cubes tiling a box from its lower corner, and the region's
checks."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.exceptions import InvalidInputError, TooManyCellsError


@dataclass(frozen=True)
class Grid:
    """Cubes of side ``size`` tiling a box from its lower corner.

    Cell ``(i, j, k)`` spans ``origin + size * [(i, j, k), (i + 1, j + 1, k + 1)]``; its flat
    index is ``(i * ny + j) * nz + k``. The last cube of a row may reach past the region's
    upper bound when the size does not divide it.

    Attributes:
        origin: Lower corner [m], base frame.
        size: Side of a cell [m].
        shape: Cells along x, y and z.
    """

    origin: tuple[float, float, float]
    size: float
    shape: tuple[int, int, int]

    @classmethod
    def over(cls, region: Sequence[Sequence[float]], size: float) -> Grid:
        """The grid of cubes of side ``size`` [m] tiling ``region`` ((x0, x1), (y0, y1),
        (z0, z1)) [m]."""
        lo = np.array([r[0] for r in region], dtype=float)
        hi = np.array([r[1] for r in region], dtype=float)
        counts = np.maximum(1, np.ceil((hi - lo) / size - 1e-9)).astype(int)
        return cls(
            (float(lo[0]), float(lo[1]), float(lo[2])),
            float(size),
            (int(counts[0]), int(counts[1]), int(counts[2])),
        )

    @property
    def count(self) -> int:
        """Number of cells."""
        return self.shape[0] * self.shape[1] * self.shape[2]

    def ijk(self, flat: ArrayLike) -> NDArray[np.int64]:
        """``(..., 3)`` integer coordinates of flat indices."""
        return np.stack(np.unravel_index(np.asarray(flat, dtype=np.int64), self.shape), axis=-1)

    def lower(self, flat: ArrayLike) -> NDArray[np.float64]:
        """Lower corners ``(..., 3)`` [m] of cells."""
        return np.asarray(self.origin) + self.size * self.ijk(flat)

    def centres(self) -> NDArray[np.float64]:
        """Centres ``(count, 3)`` [m] of every cell, in flat order."""
        return self.lower(np.arange(self.count)) + 0.5 * self.size

    def locate(self, P: NDArray[np.float64]) -> NDArray[np.int64]:
        """Flat index of the cell holding each point ``(N, 3)`` [m], ``-1`` outside."""
        ijk = np.floor((P - np.asarray(self.origin)) / self.size).astype(np.int64)
        shape = np.asarray(self.shape)
        inside = np.all((ijk >= 0) & (ijk < shape), axis=1)
        flat = (ijk[:, 0] * shape[1] + ijk[:, 1]) * shape[2] + ijk[:, 2]
        return np.where(inside, flat, -1)

    def neighbours(self, flat: int) -> list[int]:
        """Flat indices of the (up to six) cells sharing a face with cell ``flat``."""
        i, j, k = (int(v) for v in self.ijk(flat))
        out = []
        for d in ((-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1), (0, 0, 1)):
            a, b, c = i + d[0], j + d[1], k + d[2]
            if 0 <= a < self.shape[0] and 0 <= b < self.shape[1] and 0 <= c < self.shape[2]:
                out.append((a * self.shape[1] + b) * self.shape[2] + c)
        return out

    def region(self) -> list[list[float]]:
        """``[[x0, x1], [y0, y1], [z0, z1]]`` [m]: the box the cells cover."""
        return [[self.origin[a], self.origin[a] + self.size * self.shape[a]] for a in range(3)]


def check_region(region: Sequence[Sequence[float]] | None) -> list[tuple[float, float]] | None:
    """Validate a region ((x0, x1), (y0, y1), (z0, z1)) [m]: finite, each lower < upper.

    Raises:
        InvalidInputError: naming the axis at fault.
    """
    if region is None:
        return None
    try:
        pairs = [tuple(float(v) for v in pair) for pair in region]
    except (TypeError, ValueError):
        raise InvalidInputError(
            f"the region must be three (lower, upper) pairs [m], got {region!r}"
        ) from None
    if len(pairs) != 3 or any(len(p) != 2 for p in pairs):
        raise InvalidInputError(
            f"the region must be three (lower, upper) pairs [m] for x, y and z, got {region!r}"
        )
    for axis, (lo, hi) in zip("xyz", pairs, strict=True):
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise InvalidInputError(f"the region's {axis} bounds must be finite, got {lo}:{hi}")
        if lo >= hi:
            raise InvalidInputError(
                f"the region's {axis} range {lo:g}:{hi:g} is empty; give {axis}0 < {axis}1 [m]"
            )
    return [(p[0], p[1]) for p in pairs]


def check_orientation(orientation: ArrayLike | None) -> tuple[float, float, float] | None:
    """Validate a held orientation: ``None`` (free) or three finite numbers (roll, pitch, yaw
    [rad]).

    Raises:
        InvalidInputError: for anything else.
    """
    if orientation is None:
        return None
    try:
        rpy = np.asarray(orientation, dtype=float).ravel()
    except (TypeError, ValueError):
        rpy = np.empty(0)
    if rpy.shape != (3,) or not np.all(np.isfinite(rpy)):
        raise InvalidInputError(
            f"the orientation must be 'free' or three numbers roll,pitch,yaw [rad], got "
            f"{orientation!r}"
        )
    return (float(rpy[0]), float(rpy[1]), float(rpy[2]))


def check_cube_count(grid: Grid, max_cells: int) -> None:
    if grid.count > max_cells:
        nx, ny, nz = grid.shape
        raise TooManyCellsError(
            f"the region holds {grid.count} cells of {grid.size:g} m ({nx} x {ny} x {nz}), over "
            f"the cap of {max_cells}; raise max_cells (--max-cells), use larger cells or a "
            "smaller region",
            cells=grid.count,
            cap=max_cells,
        )


def default_region(tips: NDArray[np.float64], cell_size: float) -> list[tuple[float, float]]:
    """The box around sampled tip positions ``(N, 3)`` [m], padded by half a cell and
    aligned so that the base's axes run through cell centres."""
    lo = (np.floor(tips.min(axis=0) / cell_size - 0.5) + 0.5) * cell_size
    hi = (np.ceil(tips.max(axis=0) / cell_size + 0.5) - 0.5) * cell_size
    return [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)]
