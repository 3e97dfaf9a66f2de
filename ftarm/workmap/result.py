"""The result of a map (:class:`WorkMap`), its CSV rows, and the CSV read back
(:class:`MapFile`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.structure import Structure
from ftarm.audit.audit import Distribution
from ftarm.exceptions import InvalidInputError
from ftarm.workmap.grid import Grid
from ftarm.workmap.setup import DEFAULT_CELL_SIZE


@dataclass(frozen=True)
class WorkMap:
    """Fault tolerance over the cells of a workspace region.

    Per-cell arrays are in the grid's flat order; unreachable cells hold NaN (``q``,
    ``value``, ``worst_case``, ``index``) and -1 (``critical``).

    Attributes:
        info: Identity keys of the arm (robot, tip, task, length, joint_names).
        grid: The cells.
        objective: A name of :data:`ftarm.defaults.MAP_OBJECTIVES` (``slowed:ALPHA``
            with its share).
        failures: Joints locked at once.
        orientation: Held tool orientation (roll, pitch, yaw [rad]), or ``None`` (free).
        tolerance: Largest angle from the held orientation [rad] (unused when free).
        threshold: Objective value [``unit``] a cell must exceed to count as good.
        ideal: ``ideal_worst_case(m, n, failures)``: the bound on the index, and on the worst
            case of an arm whose largest singular value is 1.
        subsets: Locked subsets (joint indices), the meaning of ``critical``.
        reachable: Whether a usable pose puts the tip in each cell ``(cells,)``.
        q: The best pose of each cell ``(cells, n)`` [rad or m].
        value: The objective there [``unit``].
        worst_case: Its worst case (unitless).
        index: Its index (unitless).
        critical: Index into ``subsets`` of the critical subset.
        converged: Whether the search that gave ``q`` converged (SLSQP ended with status 0,
            or the climb's step shrank below its threshold).
        samples: Poses sampled in the first stage.
        seed: Seed of the Sobol scrambling.
        seconds: Wall time [s].
        constraints: What the poses satisfy: ``collisions``, ``clearance`` [m] (or ``None``),
            ``limit_margins`` [rad or m] and the collision model's description.
        structure: The structural test of the arm in its task (:mod:`ftarm.arm.structure`).
        unit: The unit of ``value`` and ``threshold``: ``unitless``, or ``m/s`` (``rad/s``)
            for ``velocity-capacity`` and ``slowed``.
    """

    info: dict[str, Any]
    grid: Grid
    objective: str
    failures: int
    orientation: tuple[float, float, float] | None
    tolerance: float
    threshold: float
    ideal: float
    subsets: tuple[tuple[int, ...], ...]
    reachable: NDArray[np.bool_] = field(repr=False)
    q: NDArray[np.float64] = field(repr=False)
    value: NDArray[np.float64] = field(repr=False)
    worst_case: NDArray[np.float64] = field(repr=False)
    index: NDArray[np.float64] = field(repr=False)
    critical: NDArray[np.int64] = field(repr=False)
    converged: NDArray[np.bool_] = field(repr=False)
    samples: int
    seed: int
    seconds: float
    constraints: dict[str, Any] = field(repr=False)
    structure: Structure | None = None
    unit: str = "unitless"

    @property
    def reachable_count(self) -> int:
        """Number of reachable cells."""
        return int(np.sum(self.reachable))

    @property
    def empty(self) -> bool:
        """Whether the arm reaches no cell of the region."""
        return self.reachable_count == 0

    @property
    def best_cell(self) -> int | None:
        """Flat index of the reachable cell with the largest value (the first of ties)."""
        if self.empty:
            return None
        return int(np.argmax(np.where(self.reachable, self.value, -np.inf)))

    @property
    def above_threshold(self) -> float:
        """Share of the reachable cells whose value exceeds the threshold, in [0, 1]."""
        if self.empty:
            return 0.0
        return float(np.mean(self.value[self.reachable] > self.threshold))

    def distribution(self, values: NDArray[np.float64]) -> Distribution | None:
        """Percentiles of per-cell ``values`` over the reachable cells (``None`` when empty)."""
        return None if self.empty else Distribution.of(values[self.reachable])

    def critical_label(self, cell: int) -> str:
        """The critical joint's name at a cell (``+``-joined for several failures), or ``""``."""
        c = int(self.critical[cell])
        if c < 0:
            return ""
        names = self.info["joint_names"]
        return "+".join(names[j] for j in self.subsets[c])

    def cell_dict(self, cell: int) -> dict[str, Any]:
        """One cell: centre [m], bounds, reachable, value, measures, critical joint, pose."""
        lo = self.grid.lower(cell)
        reachable = bool(self.reachable[cell])
        eff = float(self.index[cell] / self.ideal) if reachable and self.ideal > 0 else 0.0
        return {
            "cell": int(cell),
            "ijk": [int(v) for v in self.grid.ijk(cell)],
            "centre": (lo + 0.5 * self.grid.size).tolist(),
            "lower": lo.tolist(),
            "upper": (lo + self.grid.size).tolist(),
            "reachable": reachable,
            "value": float(self.value[cell]) if reachable else None,
            "worst_case": float(self.worst_case[cell]) if reachable else None,
            "index": float(self.index[cell]) if reachable else None,
            "efficiency": eff if reachable else None,
            "critical_joint": self.critical_label(cell) if reachable else None,
            "converged": bool(self.converged[cell]) if reachable else None,
            "q": self.q[cell].tolist() if reachable else None,
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the summary (the cells themselves go to the CSV)."""
        best = self.best_cell
        dists = {
            key: (None if d is None else d.to_dict())
            for key, d in (
                ("value", self.distribution(self.value)),
                ("worst_case", self.distribution(self.worst_case)),
                ("index", self.distribution(self.index)),
            )
        }
        reach = self.reachable_count
        return {
            **self.info,
            "m": len(self.info["task_rows"]),
            "n": len(self.info["joint_names"]),
            "objective": self.objective,
            "unit": self.unit,
            "failures": self.failures,
            "orientation": None if self.orientation is None else list(self.orientation),
            "orientation_tolerance": None if self.orientation is None else self.tolerance,
            "region": self.grid.region(),
            "cell_size": self.grid.size,
            "shape": list(self.grid.shape),
            "cells": self.grid.count,
            "reachable_cells": reach,
            "reachable_share": reach / self.grid.count,
            "converged_cells": int(np.sum(self.converged & self.reachable)),
            "unreached": {
                "cells": self.grid.count - reach,
                "verdict": "search",
                "samples": self.samples,
            },
            "empty": self.empty,
            "threshold": self.threshold,
            "above_threshold": self.above_threshold,
            "ideal": self.ideal,
            "best": None if best is None else self.cell_dict(best),
            **dists,
            "samples": self.samples,
            "seed": self.seed,
            "seconds": self.seconds,
            "constraints": self.constraints,
            **({} if self.structure is None else self.structure.to_dict()),
        }

    def csv_header(self) -> list[str]:
        """``x, y, z, reachable, worst_case, index, critical_joint``, the joints, ``value``,
        ``converged``, ``verdict`` (``reached``, or ``search`` for a cube no usable pose was
        found in: a search verdict, not a proof it cannot be reached)."""
        return [
            "x",
            "y",
            "z",
            "reachable",
            "worst_case",
            "index",
            "critical_joint",
            *self.info["joint_names"],
            "value",
            "converged",
            "verdict",
        ]

    def csv_rows(self) -> list[list[str]]:
        """One row per cell in flat order: the centre [m], then blanks where unreachable;
        values are written with ``repr`` (they read back bit for bit)."""
        rows = []
        n = len(self.info["joint_names"])
        for cell, centre in enumerate(self.grid.centres()):
            row = [f"{v:.6f}" for v in centre]
            if self.reachable[cell]:
                row += [
                    "1",
                    repr(float(self.worst_case[cell])),
                    repr(float(self.index[cell])),
                    self.critical_label(cell),
                    *(repr(float(v)) for v in self.q[cell]),
                    repr(float(self.value[cell])),
                    "1" if self.converged[cell] else "0",
                    "reached",
                ]
            else:
                row += ["0", "", "", "", *([""] * n), "", "", "search"]
            rows.append(row)
        return rows


@dataclass(frozen=True)
class MapFile:
    """A map read back from its CSV (``ROBOT_map.csv``).

    Attributes:
        centres: Cell centres ``(cells, 3)`` [m].
        reachable: ``(cells,)``.
        value: The objective per cell (unitless, NaN where unreachable).
        q: The poses ``(cells, n)`` [rad or m] (NaN where unreachable).
        critical: The critical joint's name per cell (``""`` where unreachable).
        cell_size: Side of the cells [m]: the smallest spacing of the centres.
    """

    centres: NDArray[np.float64]
    reachable: NDArray[np.bool_]
    value: NDArray[np.float64]
    q: NDArray[np.float64]
    critical: tuple[str, ...]
    cell_size: float

    @property
    def best_cell(self) -> int | None:
        """Row of the reachable cell with the largest value (the first of ties)."""
        if not np.any(self.reachable):
            return None
        return int(np.argmax(np.where(self.reachable, self.value, -np.inf)))


def read_map_csv(path: str | Any, joint_names: Sequence[str]) -> MapFile:
    """Read a map's CSV back, for an arm with these joints.

    Raises:
        InvalidInputError: for a file that cannot be read, is not a map's CSV, or names
            other joints.
    """
    where = Path(path)
    rows = _csv_rows(where)
    _check_header(where, rows, joint_names)
    body = rows[1:]
    n = len(joint_names)
    centres, reach, q, value = _parse_cells(where, body, n)
    if not body:
        raise InvalidInputError(f"the map {where} has no cells")
    return MapFile(
        centres.reshape(-1, 3),
        reach,
        value,
        q.reshape(-1, n),
        tuple(r[6] for r in body),
        _cell_size(centres),
    )


#: The first columns of a map's CSV, before the joints.
_MAP_COLUMNS = ["x", "y", "z", "reachable", "worst_case", "index", "critical_joint"]


def _csv_rows(where: Path) -> list[list[str]]:
    """The rows of a CSV file.

    Raises:
        InvalidInputError: for a file that cannot be read or is not UTF-8 text.
    """
    import csv

    try:
        with where.open(encoding="utf-8", newline="") as handle:
            return list(csv.reader(handle))
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"cannot read the map {where}: {exc}") from None


def _check_header(where: Path, rows: list[list[str]], joint_names: Sequence[str]) -> None:
    """Check that the first row is a map's header for these joints.

    Raises:
        InvalidInputError: for another header, or one that names other joints.
    """
    need = _MAP_COLUMNS
    if not rows or rows[0][: len(need)] != need:
        raise InvalidInputError(
            f"{where} is not a map's CSV (its header must start with {','.join(need)}); "
            "write one with 'ftarm map'"
        )
    header = rows[0]
    joints = header[len(need) : len(need) + len(joint_names)]
    tail = header[len(need) + len(joint_names) :]
    if list(joints) != list(joint_names) or tail[:1] != ["value"]:
        raise InvalidInputError(
            f"the map {where} is for other joints ({', '.join(header[len(need) : -2])}); this "
            f"arm has {', '.join(joint_names)}"
        )


def _parse_cells(
    where: Path, body: list[list[str]], n: int
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]]:
    """The cells of a map's rows: centres [m], reachable, poses [rad or m] and values
    (unitless), NaN where unreachable.

    Raises:
        InvalidInputError: for a row with a missing field or one that is not a number.
    """
    try:
        centres = np.array([[float(r[0]), float(r[1]), float(r[2])] for r in body])
        reach = np.array([r[3] == "1" for r in body], dtype=bool)
        q = np.array(
            [
                [float(v) for v in r[7 : 7 + n]] if ok else [np.nan] * n
                for r, ok in zip(body, reach, strict=True)
            ]
        )
        value = np.array(
            [float(r[7 + n]) if ok else np.nan for r, ok in zip(body, reach, strict=True)]
        )
    except (ValueError, IndexError):
        raise InvalidInputError(
            f"{where} has a malformed row; rewrite it with 'ftarm map'"
        ) from None
    return centres, reach, q, value


def _cell_size(centres: NDArray[np.float64]) -> float:
    """The side of the cells [m]: the smallest spacing of the centres along an axis
    (:data:`~ftarm.workmap.setup.DEFAULT_CELL_SIZE` for a single cell)."""
    gaps = [np.diff(np.unique(centres[:, a])) for a in range(3)]
    steps = np.concatenate([g[g > 1e-9] for g in gaps])
    return float(np.min(steps)) if steps.size else DEFAULT_CELL_SIZE
