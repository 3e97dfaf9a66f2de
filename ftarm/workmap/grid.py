"""The one grid of ftarm: cubes (squares in 2-D) tiling a box from its lower corner, for the
cubes of a map and the targets of ``reach --region``, and the region's parsing and checks."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.exceptions import InvalidInputError, TooManyCellsError, allocating


@dataclass(frozen=True)
class Grid:
    """Cubes (squares in 2-D) of side ``size`` tiling a box from its lower corner: the one grid
    of ftarm, for the cubes of a map and the targets of ``reach --region``.

    Cell ``(i, j, k)`` spans ``origin + size * [(i, j, k), (i + 1, j + 1, k + 1)]``; its flat
    index is ``(i * ny + j) * nz + k`` (the last axis varies fastest). The last cube of a row
    may reach past the region's upper bound when the size does not divide it.

    Attributes:
        origin: Lower corner [m], base frame.
        size: Side of a cell [m].
        shape: Cells along each axis (x, y and, in 3-D, z).
        upper: The region's upper corner as given [m] (the last cubes may reach past it).
    """

    origin: tuple[float, ...]
    size: float
    shape: tuple[int, ...]
    upper: tuple[float, ...]

    @classmethod
    def over(
        cls, region: Sequence[Sequence[float]], size: float, *, max_cells: int | None = None
    ) -> Grid:
        """The grid of cells of side ``size`` [m] tiling ``region`` ((x0, x1), (y0, y1)[,
        (z0, z1)]) [m].

        The counts are taken in Python numbers before any cast, so a tiny size or a huge
        region is refused, never wrapped around.

        Raises:
            InvalidInputError: for a size that is not a positive finite number, or bounds that
                are not finite or not increasing.
            TooManyCellsError: for more than ``max_cells`` cells (it carries the count).
        """
        pairs = _checked_pairs(region, size)
        counts = _counts(pairs, size)
        count = math.prod(counts)
        cap = max_cells if max_cells is not None else 2**62
        if count > cap:
            shape = " x ".join(str(c) if math.isfinite(c) else "more than 2^62" for c in counts)
            total = str(count) if math.isfinite(count) else "more than 2^62"
            raise TooManyCellsError(
                f"the region holds {total} cells of {size:g} m ({shape}), over the cap of "
                f"{cap}; raise max_cells (--max-cells), use larger cells or a smaller region",
                cells=int(min(count, 2**63)),
                cap=cap,
            )
        return cls(
            tuple(lo for lo, _ in pairs),
            float(size),
            tuple(int(c) for c in counts),
            tuple(hi for _, hi in pairs),
        )

    @classmethod
    def of_centres(cls, centres: ArrayLike, size: float) -> Grid:
        """The grid whose cells have these centres ``(N, k)`` [m] (a map read back)."""
        C = np.asarray(centres, dtype=float)
        lo = C.min(axis=0) - 0.5 * size
        counts = np.rint((C.max(axis=0) - C.min(axis=0)) / size).astype(int) + 1
        hi = lo + size * counts
        return cls(
            tuple(float(v) for v in lo),
            float(size),
            tuple(int(c) for c in counts),
            tuple(float(v) for v in hi),
        )

    @property
    def count(self) -> int:
        """Number of cells."""
        return math.prod(self.shape)

    @property
    def cell_measure(self) -> float:
        """Volume [m^3] (area [m^2] in 2-D) of one cell."""
        return float(self.size ** len(self.shape))

    def ijk(self, flat: ArrayLike) -> NDArray[np.int64]:
        """``(..., k)`` integer coordinates of flat indices."""
        return np.stack(np.unravel_index(np.asarray(flat, dtype=np.int64), self.shape), axis=-1)

    def lower(self, flat: ArrayLike) -> NDArray[np.float64]:
        """Lower corners ``(..., k)`` [m] of cells."""
        return np.asarray(self.origin) + self.size * self.ijk(flat)

    def centres(self) -> NDArray[np.float64]:
        """Centres ``(count, k)`` [m] of every cell, in flat order.

        Raises:
            OutOfMemoryError: if they do not fit (naming the cells, `cell_size` and `region`).
        """
        k = len(self.shape)
        with allocating(
            f"the {float(self.count):.3g} cell centres of the region",
            8.0 * self.count * (3 * k + 1),  # the indices, their coordinates, the centres
            "use larger cells (`cell_size`) or a smaller `region`",
            parameter="cell_size",
            related=("region",),
        ):
            return self.lower(np.arange(self.count)) + 0.5 * self.size

    def locate(self, P: NDArray[np.float64]) -> NDArray[np.int64]:
        """Flat index of the cell holding each point ``(N, k)`` [m], ``-1`` outside."""
        ijk = np.floor((P - np.asarray(self.origin)) / self.size).astype(np.int64)
        shape = np.asarray(self.shape)
        inside = np.all((ijk >= 0) & (ijk < shape), axis=1)
        flat = np.ravel_multi_index(tuple(np.where(inside[:, None], ijk, 0).T), self.shape)
        return np.where(inside, flat, -1)

    def neighbours(self, flat: int) -> list[int]:
        """Flat indices of the cells sharing a face with cell ``flat`` (up to six in 3-D)."""
        here = [int(v) for v in self.ijk(flat)]
        out = []
        for axis in range(len(self.shape)):
            for step in (-1, 1):
                there = list(here)
                there[axis] += step
                if 0 <= there[axis] < self.shape[axis]:
                    out.append(int(np.ravel_multi_index(tuple(there), self.shape)))
        return out

    def region(self) -> list[list[float]]:
        """``[[x0, x1], [y0, y1][, [z0, z1]]]`` [m]: the box the cells cover."""
        return [
            [self.origin[a], self.origin[a] + self.size * self.shape[a]]
            for a in range(len(self.shape))
        ]


def _checked_pairs(region: Sequence[Sequence[float]], size: float) -> list[tuple[float, float]]:
    """The region's (lower, upper) pairs [m], finite and increasing, and a positive size.

    Raises:
        InvalidInputError: naming the axis at fault, or the size.
    """
    if not (isinstance(size, (int, float)) and math.isfinite(size) and size > 0):
        raise InvalidInputError(f"the cell size must be a positive number of metres: {size}")
    pairs = [(float(lo), float(hi)) for lo, hi in region]
    for axis, (lo, hi) in zip("xyz", pairs, strict=False):
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise InvalidInputError(f"the region's {axis} bounds must be finite: {lo}:{hi}")
        if lo >= hi:
            raise InvalidInputError(
                f"the region's {axis} range {lo:g}:{hi:g} is empty; give LO:HI with LO < HI"
            )
    return pairs


def _counts(pairs: Sequence[tuple[float, float]], size: float) -> list[float]:
    """Cells along each axis, counted in Python floats (``inf`` for a count past 2^62), so
    that no cast wraps a huge count around."""
    spans = [(hi - lo) / size for lo, hi in pairs]
    return [max(1, math.ceil(v - 1e-9)) if v < 2**62 else math.inf for v in spans]


def parse_region(text: str, *, dims: Sequence[int] = (2, 3)) -> list[tuple[float, float]]:
    """``"x0:x1,y0:y1[,z0:z1]"`` [m] as ``[(x0, x1), (y0, y1)[, (z0, z1)]]``.

    Args:
        text: The region as the command line gives it.
        dims: The numbers of ranges allowed.

    Raises:
        InvalidInputError: for another form, or ranges that are not numbers (the bounds are
            checked by :meth:`Grid.over`).
    """
    forms = " or ".join(",".join(f"{a}0:{a}1" for a in "xyz"[:d]) for d in dims)
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) not in dims:
        raise InvalidInputError(f"`region` must be {forms} [m], got {text!r}", parameter="region")
    pairs = []
    for axis, part in zip("xyz", parts, strict=False):
        lo, sep, hi = part.partition(":")
        try:
            if not sep:
                raise ValueError
            pairs.append((float(lo), float(hi)))
        except ValueError:
            raise InvalidInputError(
                f"the `region`'s {axis} range must be LO:HI in metres, got {part!r}",
                parameter="region",
            ) from None
    return pairs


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


def default_region(tips: NDArray[np.float64], cell_size: float) -> list[tuple[float, float]]:
    """The box around sampled tip positions ``(N, 3)`` [m], padded by half a cell and
    aligned so that the base's axes run through cell centres."""
    lo = (np.floor(tips.min(axis=0) / cell_size - 0.5) + 0.5) * cell_size
    hi = (np.ceil(tips.max(axis=0) / cell_size + 0.5) - 0.5) * cell_size
    return [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)]
