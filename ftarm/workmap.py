r"""Where to put the work: a map of fault tolerance over the arm's workspace.

A cell designer chooses where the work piece goes, not joint angles. The map cuts a box of
the workspace into cubes of side ``cell_size`` (tiling it from its lower corner) and answers,
for each cube: can the tip be put in it (a pose within the joint limits, their margins and,
with collisions, clear of the arm itself and its cell), and what is the best value of the
objective (worst case or index) over every pose that puts the tip there: over the whole
self-motion and, unless an orientation is held, every tool orientation.

Two stages:

1. **Sampling** (compiled kernels): scrambled Sobol poses within the (narrowed) joint limits,
   their tips' cells and the objective, keeping the :data:`KEEP` best poses of each cell.
2. **Refinement**: for each cell with samples, and each empty cell next to one, the local
   stage of the pose search (:func:`ftarm.optimize._local`: the epigraph SLSQP with analytic
   gradients, the clearance constraints) with the tip kept inside the cube
   (:class:`ftarm.optimize.TipBox`), started from the cell's best sample and from its
   neighbours' best poses. A second pass restarts each cell from a neighbour's refined pose
   where that neighbour ended better.

Both stages run in chunks (of Sobol points, of cells) through :mod:`ftarm.executor`; each
chunk is a pure function of its inputs and the results merge in chunk order, so the map is
the same in this process or on a Dask cluster.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm import Arm
from ftarm.audit import Distribution
from ftarm.constraints import ActiveConstraints, Constraints, resolve
from ftarm.defaults import DEFAULT_MAX_SUBSETS, DEFAULT_THRESHOLD
from ftarm.exceptions import InvalidInputError

#: Default side of a cell [m].
DEFAULT_CELL_SIZE = 0.05

#: Default cap on the number of cells of a map.
DEFAULT_MAX_CELLS = 250_000

#: Default tolerance [rad] on a held tool orientation.
DEFAULT_TOLERANCE = 0.1

#: Best samples kept per cell (seeds of the refinement).
KEEP = 3

#: The default sample count aims at this many samples landing in each cell of the region.
SAMPLES_PER_CELL = 48

#: Default sample counts are kept between these.
MIN_SAMPLES = 1 << 16
MAX_SAMPLES = 1 << 23

#: Poses of the pilot run that finds the default region and the share landing in a region.
PILOT = 1 << 16

#: Sobol points per sampling chunk, and cells per refinement chunk.
SAMPLE_CHUNK = 1 << 16
CELL_CHUNK = 32

#: The refinement keeps the tip this far [m] inside the cube (and the angle this far [rad]
#: inside its tolerance), so rounding never puts it outside.
BOX_SLACK = 1e-6

#: A neighbour's refined pose restarts a cell in the second pass when it ended better by this
#: share of its value.
RESTART_GAIN = 1e-3

OBJECTIVES = ("worst-case", "index")

ProgressCallback = Callable[[str, int, int], None]


class TooManyCellsError(InvalidInputError):
    """The region holds more cells than the cap.

    Attributes:
        cells: Cells of the region.
        cap: The cap.
    """

    def __init__(self, message: str, *, cells: int, cap: int) -> None:
        super().__init__(message)
        self.cells = cells
        self.cap = cap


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


@dataclass(frozen=True)
class MapSetup:
    """What every chunk of a map shares (sent once to each worker).

    Attributes:
        arm: The arm, or its portable form for another process.
        constraints: The constraints, with the cell and the SRDF resolved on the client.
        grid: The cells.
        objective: ``"worst-case"`` or ``"index"``.
        failures: Joints locked at once.
        max_subsets: Cap on ``C(n, failures)``.
        rotation: Held tool orientation ``(3, 3)``, or ``None`` (free).
        tolerance: Largest angle from ``rotation`` [rad].
        seed: Seed of the Sobol scrambling.
    """

    arm: Any
    constraints: Constraints
    grid: Grid
    objective: str
    failures: int
    max_subsets: int
    rotation: NDArray[np.float64] | None
    tolerance: float
    seed: int


_ACTIVE: dict[int, tuple[MapSetup, Arm, ActiveConstraints]] = {}


def _prepared(setup: MapSetup) -> tuple[Arm, ActiveConstraints]:
    """The arm and its resolved constraints in this process, built once per setup (the cache
    holds the setup itself, so its ``id`` cannot be reused while it is there)."""
    hit = _ACTIVE.get(id(setup))
    if hit is None:
        arm = setup.arm if isinstance(setup.arm, Arm) else setup.arm.build()
        _ACTIVE.clear()
        hit = (setup, arm, resolve(arm, setup.constraints))
        _ACTIVE[id(setup)] = hit
    return hit[1], hit[2]


def _tip_poses(arm: Arm, Q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tip positions ``(N, 3)`` [m] and rotations ``(N, 3, 3)``: compiled for a plain chain."""
    chain = arm._chain
    if chain is not None:
        from ftarm._kernels.reach import chain_tip_poses

        P, R = chain_tip_poses(np.ascontiguousarray(Q), *chain)
        return P, R
    poses = [arm.tip_pose(q) for q in Q]
    return np.array([p for _, p in poses]), np.array([r for r, _ in poses])


def _angles(rotation: NDArray[np.float64], R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation angle [rad] from ``rotation`` to each of ``R (N, 3, 3)``."""
    cos = (np.einsum("ij,nij->n", rotation, R) - 1.0) / 2.0
    return np.asarray(np.arccos(np.clip(cos, -1.0, 1.0)))


def _sobol(
    setup: MapSetup, lower: NDArray[np.float64], upper: NDArray[np.float64], start: int, count: int
) -> NDArray[np.float64]:
    """Points ``start`` to ``start + count - 1`` of the scrambled Sobol sequence of the map."""
    import warnings

    from scipy.stats import qmc

    engine = qmc.Sobol(d=len(lower), scramble=True, seed=setup.seed)
    if start:
        engine.fast_forward(start)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # balance needs powers of two; not here
        u = engine.random(count)
    return np.asarray(lower + u * (upper - lower), dtype=float)


@dataclass(frozen=True)
class SampleTask:
    """One chunk of the sampling stage: Sobol points ``[start, stop)``.

    Attributes:
        index: The chunk's place in the plan.
        start: First point.
        stop: One past the last point.
    """

    index: int
    start: int
    stop: int

    def describe(self) -> str:
        """``"poses 0-65535"``."""
        return f"poses {self.start}-{self.stop - 1}"


@dataclass(frozen=True)
class CellSamples:
    """The best sampled poses of the cells one chunk touched.

    Attributes:
        cells: Flat cell indices ``(u,)``, ascending.
        scores: Their :data:`KEEP` best scores ``(u, KEEP)``, best first, ``-inf`` padding. A
            score is the objective (unitless), or below -1 for a pose whose tool is outside the
            held orientation's tolerance.
        q: The poses ``(u, KEEP, n)`` [rad or m].
    """

    cells: NDArray[np.int64]
    scores: NDArray[np.float64]
    q: NDArray[np.float64]


def pose_scores(
    arm: Arm, setup: MapSetup, Q: NDArray[np.float64], R: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Scores of poses ``Q (N, n)`` with tip rotations ``R``: the objective, or ``-1 - angle``
    where a held orientation is missed by more than its tolerance."""
    from ftarm.measures import fault_tolerance
    from ftarm.optimize import _objective_values

    ft = fault_tolerance(
        arm.jacobians(Q, method="compiled"),
        setup.failures,
        max_subsets=setup.max_subsets,
        method="compiled",
    )
    v = np.min(_objective_values(ft, setup.objective), axis=-1)
    if setup.rotation is not None:
        angle = _angles(setup.rotation, R)
        v = np.where(angle <= setup.tolerance, v, -1.0 - angle)
    return np.asarray(v, dtype=float)


def _top(cells: NDArray[np.int64], scores: NDArray[np.float64], keep: int) -> NDArray[np.int64]:
    """Indices of the ``keep`` best scores of each cell (ties: the earlier first), grouped by
    ascending cell, best first within a cell."""
    order = np.lexsort((-scores, cells))
    c = cells[order]
    starts = np.flatnonzero(np.r_[True, c[1:] != c[:-1]])
    sizes = np.diff(np.r_[starts, len(c)])
    rank = np.arange(len(c)) - np.repeat(starts, sizes)
    return np.asarray(order[rank < keep])


def sample_chunk(setup: MapSetup, task: SampleTask) -> CellSamples:
    """Sample one chunk of poses and keep the best of each cell: a pure function."""
    arm, active = _prepared(setup)
    Q = _sobol(setup, active.lower, active.upper, task.start, task.stop - task.start)
    P, R = _tip_poses(arm, Q)
    cells = setup.grid.locate(P)
    inside = np.flatnonzero(cells >= 0)
    n = arm.n
    if inside.size == 0:
        return CellSamples(np.empty(0, np.int64), np.empty((0, KEEP)), np.empty((0, KEEP, n)))
    scores = pose_scores(arm, setup, Q[inside], R[inside])
    pick = _top(cells[inside], scores, KEEP)
    c = cells[inside][pick]
    unique, first = np.unique(c, return_index=True)
    rank = np.arange(len(c)) - np.repeat(first, np.diff(np.r_[first, len(c)]))
    row = np.repeat(np.arange(len(unique)), np.diff(np.r_[first, len(c)]))
    out_s = np.full((len(unique), KEEP), -np.inf)
    out_q = np.full((len(unique), KEEP, n), np.nan)
    out_s[row, rank] = scores[pick]
    out_q[row, rank] = Q[inside][pick]
    return CellSamples(unique.astype(np.int64), out_s, out_q)


class _Best:
    """The :data:`KEEP` best samples of every cell, merged chunk by chunk in chunk order."""

    def __init__(self, count: int, n: int) -> None:
        self.scores = np.full((count, KEEP), -np.inf)
        self.q = np.full((count, KEEP, n), np.nan)

    def merge(self, part: CellSamples) -> None:
        c = part.cells
        if c.size == 0:
            return
        s = np.concatenate((self.scores[c], part.scores), axis=1)
        q = np.concatenate((self.q[c], part.q), axis=1)
        order = np.argsort(-s, axis=1, kind="stable")[:, :KEEP]
        self.scores[c] = np.take_along_axis(s, order, axis=1)
        self.q[c] = np.take_along_axis(q, order[:, :, None], axis=1)


@dataclass(frozen=True)
class RefineTask:
    """One chunk of the refinement: cells and their starts.

    Attributes:
        index: The chunk's place in the plan.
        cells: Flat cell indices ``(c,)``.
        own: Each cell's best samples ``(c, KEEP, n)`` (NaN: none) [rad or m].
        own_scores: Their scores ``(c, KEEP)``.
        starts: Further starts, neighbours' best poses ``(c, s, n)`` (NaN: none).
    """

    index: int
    cells: NDArray[np.int64]
    own: NDArray[np.float64]
    own_scores: NDArray[np.float64]
    starts: NDArray[np.float64]

    def describe(self) -> str:
        """``"cells 12, 13, ..."``."""
        shown = ", ".join(str(int(c)) for c in self.cells[:4])
        return f"cells {shown}{', ...' if len(self.cells) > 4 else ''}"


@dataclass(frozen=True)
class CellResults:
    """What the refinement found for the cells of one chunk.

    Attributes:
        reachable: Whether a usable pose puts the tip in the cell ``(c,)``.
        q: The best such pose ``(c, n)`` (NaN where unreachable) [rad or m].
        value: The objective there (unitless, NaN where unreachable).
        worst_case: Its worst case (unitless).
        index: Its index (unitless).
        critical: Index of the critical subset (-1 where unreachable).
        converged: Whether the local run that gave ``q`` ended converged (SLSQP status 0).
    """

    reachable: NDArray[np.bool_]
    q: NDArray[np.float64]
    value: NDArray[np.float64]
    worst_case: NDArray[np.float64]
    index: NDArray[np.float64]
    critical: NDArray[np.int64]
    converged: NDArray[np.bool_]


def _feasible(arm: Arm, active: ActiveConstraints, cube: Any, q: NDArray[np.float64]) -> bool:
    """A usable pose with its tip in the cube: bounds, the cube (and angle), the clearance."""
    if np.any(q < active.lower) or np.any(q > active.upper):
        return False
    R, p = arm.tip_pose(q)
    return bool(cube.contains(R, p)) and active.passes(q)


def refine_chunk(setup: MapSetup, task: RefineTask) -> CellResults:
    """Refine the cells of one chunk (a pure function of the setup and the task).

    The compiled kernels run on one thread here: a local search measures one pose at a
    time, and starting threads for one pose costs far more than the pose (the answer is the
    same on any number of threads).
    """
    import numba

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return _refine_cells(setup, task)
    finally:
        numba.set_num_threads(threads)


def _refine_cells(setup: MapSetup, task: RefineTask) -> CellResults:
    from ftarm.measures import fault_tolerance
    from ftarm.optimize import TipBox, _local, _objective_values, _Problem

    arm, active = _prepared(setup)
    grid = setup.grid
    c = len(task.cells)
    n = arm.n
    out = CellResults(
        np.zeros(c, bool),
        np.full((c, n), np.nan),
        np.full(c, np.nan),
        np.full(c, np.nan),
        np.full(c, np.nan),
        np.full(c, -1, np.int64),
        np.zeros(c, bool),
    )
    tol = setup.tolerance
    for r, cell in enumerate(task.cells):
        lo = grid.lower(cell)
        hi = lo + grid.size
        cube = TipBox(lo, hi, setup.rotation, tol)
        box = TipBox(lo + BOX_SLACK, hi - BOX_SLACK, setup.rotation, max(tol - BOX_SLACK, 0.0))
        problem = _Problem(
            arm, setup.objective, setup.failures, None, setup.max_subsets, active, box
        )
        best: tuple[NDArray[np.float64], float, bool] | None = None
        for q, score in zip(task.own[r], task.own_scores[r], strict=True):
            if score >= 0 and _feasible(arm, active, cube, q):
                best = (q, float(np.min(problem.values(q))), False)
                break
        if best is not None:
            starts = [best[0]]
        else:  # no usable sample: start from the best one anyway (SLSQP may pull it in)
            starts = [q for q in task.own[r][:1] if np.all(np.isfinite(q))]
        starts += [q for q in task.starts[r] if np.all(np.isfinite(q))]
        for q0 in starts:
            q, value, res = _local(problem, q0)
            if _feasible(arm, active, cube, q) and (best is None or value > best[1]):
                best = (q, value, int(res.status) == 0)
        if best is None:
            continue
        q = best[0]
        ft = fault_tolerance(
            arm.jacobian(q), setup.failures, max_subsets=setup.max_subsets, method="direct"
        )
        values = _objective_values(ft, setup.objective)
        out.reachable[r] = True
        out.q[r] = q
        out.value[r] = float(np.min(values))
        out.worst_case[r] = float(ft.worst_case)
        out.index[r] = float(ft.index)
        out.critical[r] = int(np.argmin(values))
        out.converged[r] = best[2]
    return out


@dataclass(frozen=True)
class WorkMap:
    """Fault tolerance over the cells of a workspace region.

    Per-cell arrays are in the grid's flat order; unreachable cells hold NaN (``q``,
    ``value``, ``worst_case``, ``index``) and -1 (``critical``).

    Attributes:
        info: Identity keys of the arm (robot, tip, task, length, joint_names).
        grid: The cells.
        objective: ``"worst-case"`` or ``"index"``.
        failures: Joints locked at once.
        orientation: Held tool orientation (roll, pitch, yaw [rad]), or ``None`` (free).
        tolerance: Largest angle from the held orientation [rad] (unused when free).
        threshold: Objective value (unitless) a cell must exceed to count as good.
        ideal: ``ideal_worst_case(m, n, failures)``: the bound on the index, and on the worst
            case of an arm whose largest singular value is 1.
        subsets: Locked subsets (joint indices), the meaning of ``critical``.
        reachable: Whether a usable pose puts the tip in each cell ``(cells,)``.
        q: The best pose of each cell ``(cells, n)`` [rad or m].
        value: The objective there (unitless).
        worst_case: Its worst case (unitless).
        index: Its index (unitless).
        critical: Index into ``subsets`` of the critical subset.
        converged: Whether the local search that gave ``q`` converged.
        samples: Poses sampled in the first stage.
        seed: Seed of the Sobol scrambling.
        seconds: Wall time [s].
        constraints: What the poses satisfy: ``collisions``, ``clearance`` [m] (or ``None``),
            ``limit_margins`` [rad or m] and the collision model's description.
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
        }

    def csv_header(self) -> list[str]:
        """``x, y, z, reachable, worst_case, index, critical_joint``, the joints, ``value``,
        ``converged``."""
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
                ]
            else:
                row += ["0", "", "", "", *([""] * n), "", ""]
            rows.append(row)
        return rows


def _finite(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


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


def _check_inputs(
    objective: str, cell_size: float, tolerance: float, threshold: float, samples: int | None
) -> None:
    if objective not in OBJECTIVES:
        raise InvalidInputError(
            f"unknown map objective {objective!r}; choose one of {', '.join(OBJECTIVES)}"
        )
    if not _finite(cell_size) or cell_size <= 0:
        raise InvalidInputError(
            f"the cell size must be a positive number of metres, got {cell_size!r}"
        )
    if not _finite(tolerance) or tolerance <= 0:
        raise InvalidInputError(
            f"the orientation tolerance must be a positive angle [rad], got {tolerance!r}"
        )
    if not _finite(threshold):
        raise InvalidInputError(f"the threshold must be a finite number, got {threshold!r}")
    if samples is not None and (
        isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1
    ):
        raise InvalidInputError(
            f"the number of samples must be a positive integer, got {samples!r}"
        )


def _check_cells(grid: Grid, max_cells: int) -> None:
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


def _run(
    executor: Any,
    func: Callable[[MapSetup, Any], Any],
    setup: Any,
    tasks: Sequence[Any],
    merge: Callable[[int, Any], None],
    progress: Callable[[int], None] | None,
) -> None:
    """Run the chunks through the executor (the embedded one by default)."""
    try:
        from ftarm.executor import resolve as resolve_executor
    except ImportError:  # before the executor layer is merged
        for i, task in enumerate(tasks):
            merge(i, func(setup, task))
            if progress is not None:
                progress(i)
        return
    resolve_executor(executor).run(
        func,
        setup,
        tasks,
        merge,
        describe=lambda t: t.describe(),
        progress=progress,
    )


def fault_tolerance_map(
    arm: Arm,
    *,
    region: Sequence[Sequence[float]] | None = None,
    cell_size: float = DEFAULT_CELL_SIZE,
    orientation: ArrayLike | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    failures: int = 1,
    objective: str = "worst-case",
    constraints: Constraints | None = None,
    samples: int | None = None,
    seed: int = 0,
    threshold: float = DEFAULT_THRESHOLD,
    max_cells: int = DEFAULT_MAX_CELLS,
    max_subsets: int = DEFAULT_MAX_SUBSETS,
    executor: Any = None,
    progress: ProgressCallback | None = None,
) -> WorkMap:
    """Map the best fault tolerance over cubes of the workspace.

    Args:
        arm: The arm and its task space (the objective is measured in it).
        region: ``((x0, x1), (y0, y1), (z0, z1))`` [m] in the base frame; ``None``: the box
            around every tip position of :data:`PILOT` sampled poses.
        cell_size: Side of the cubes [m].
        orientation: Tool orientation to hold (roll, pitch, yaw [rad], base frame), or
            ``None``: any orientation.
        tolerance: Largest rotation angle from ``orientation`` [rad].
        failures: Joints locked at once.
        objective: ``"worst-case"`` or ``"index"``: the minimum over failures to maximise.
        constraints: What a pose must satisfy, as for :func:`ftarm.optimize_pose`
            (``None``: the defaults; :data:`ftarm.constraints.UNCONSTRAINED` for none).
        samples: Poses of the sampling stage; ``None``: about :data:`SAMPLES_PER_CELL` per
            cell of the region, within [:data:`MIN_SAMPLES`, :data:`MAX_SAMPLES`].
        seed: Seed of the Sobol scrambling; the map is deterministic for a seed.
        threshold: Value (unitless) a cell must exceed to count in ``above_threshold``.
        max_cells: Refuse regions with more cells.
        max_subsets: Cap on ``C(n, failures)``.
        executor: Where the chunks run (:mod:`ftarm.executor`); default this process.
        progress: Called as ``progress(stage, done, total)`` with stage ``"samples"`` (poses),
            ``"cells"`` or ``"restarts"`` (cells).

    Returns:
        The :class:`WorkMap` (possibly empty: :attr:`WorkMap.empty`).

    Raises:
        InvalidInputError: for a bad region, cell size, orientation, tolerance, threshold,
            objective or number of failures.
        TooManyCellsError: when the region holds more than ``max_cells`` cells.
    """
    from ftarm.measures import fault_tolerance

    started = time.perf_counter()
    _check_inputs(objective, cell_size, tolerance, threshold, samples)
    pairs = check_region(region)
    rpy = check_orientation(orientation)
    shape = fault_tolerance(np.zeros((arm.m, arm.n)), failures, max_subsets=max_subsets)
    if pairs is not None:
        _check_cells(Grid.over(pairs, cell_size), max_cells)
    active = resolve(arm, constraints)
    options = _portable_constraints(arm, active)
    rotation = None
    if rpy is not None:
        import pinocchio as pin

        rotation = np.asarray(pin.rpy.rpyToMatrix(*rpy), dtype=float)
    pilot_setup = MapSetup(
        arm,
        options,
        Grid((0.0, 0.0, 0.0), 1.0, (1, 1, 1)),
        objective,
        failures,
        max_subsets,
        rotation,
        float(tolerance),
        seed + 1,
    )
    tips, _ = _tip_poses(arm, _sobol(pilot_setup, active.lower, active.upper, 0, PILOT))
    if pairs is None:
        pairs = default_region(tips, cell_size)
    grid = Grid.over(pairs, cell_size)
    _check_cells(grid, max_cells)
    if samples is None:
        share = max(float(np.mean(grid.locate(tips) >= 0)), 1.0 / PILOT)
        samples = int(np.clip(SAMPLES_PER_CELL * grid.count / share, MIN_SAMPLES, MAX_SAMPLES))
    shipped = _ship(arm, executor)
    setup = MapSetup(
        shipped, options, grid, objective, failures, max_subsets, rotation, float(tolerance), seed
    )
    if shipped is arm:
        _ACTIVE.clear()
        _ACTIVE[id(setup)] = (setup, arm, active)

    # Stage 1: sample, keep the best poses of each cell.
    best = _Best(grid.count, arm.n)
    plan = [
        SampleTask(i, a, min(a + SAMPLE_CHUNK, samples))
        for i, a in enumerate(range(0, samples, SAMPLE_CHUNK))
    ]
    done = [0]

    def sampled(i: int) -> None:
        done[0] += plan[i].stop - plan[i].start
        if progress is not None:
            progress("samples", done[0], samples)

    _run(executor, sample_chunk, setup, plan, lambda i, part: best.merge(part), sampled)

    # Stage 2: refine every sampled cell and every empty cell next to one.
    result = _Cells(grid.count, arm.n)
    top = best.scores[:, 0]
    sampled_cells = np.isfinite(top)
    starts: dict[int, list[NDArray[np.float64]]] = {}
    for empty in np.flatnonzero(~sampled_cells).tolist():
        near = [c for c in grid.neighbours(empty) if sampled_cells[c]]
        if near:
            starts[empty] = [best.q[max(near, key=lambda c: (top[c], -c)), 0]]
    cells = sorted(set(np.flatnonzero(sampled_cells).tolist()) | set(starts))
    _refine(executor, setup, best, cells, starts, result, "cells", progress)

    # Second pass: restart from a neighbour's refined pose where the neighbour ended better.
    restarts: dict[int, list[NDArray[np.float64]]] = {}
    for cell in range(grid.count):
        near = [c for c in grid.neighbours(cell) if result.reachable[c]]
        if not near:
            continue
        pick = max(near, key=lambda c: (result.value[c], -c))
        own = result.value[cell] if result.reachable[cell] else -np.inf
        if result.value[pick] > own + RESTART_GAIN * abs(result.value[pick]):
            restarts[cell] = [result.q[pick]]
    none = _Best(grid.count, arm.n)
    _refine(executor, setup, none, sorted(restarts), restarts, result, "restarts", progress)

    return WorkMap(
        info=arm.info(),
        grid=grid,
        objective=objective,
        failures=failures,
        orientation=rpy,
        tolerance=float(tolerance),
        threshold=float(threshold),
        ideal=shape.ideal,
        subsets=shape.subsets,
        reachable=result.reachable,
        q=result.q,
        value=result.value,
        worst_case=result.worst_case,
        index=result.index,
        critical=result.critical,
        converged=result.converged,
        samples=samples,
        seed=seed,
        seconds=time.perf_counter() - started,
        constraints=_describe(active),
    )


class _Cells:
    """The per-cell results, improved pass by pass."""

    def __init__(self, count: int, n: int) -> None:
        self.reachable = np.zeros(count, bool)
        self.q = np.full((count, n), np.nan)
        self.value = np.full(count, np.nan)
        self.worst_case = np.full(count, np.nan)
        self.index = np.full(count, np.nan)
        self.critical = np.full(count, -1, np.int64)
        self.converged = np.zeros(count, bool)

    def merge(self, cells: NDArray[np.int64], part: CellResults) -> None:
        """Take each reachable result that is new or better."""
        for r, cell in enumerate(cells):
            if not part.reachable[r]:
                continue
            if self.reachable[cell] and not part.value[r] > self.value[cell]:
                continue
            self.reachable[cell] = True
            self.q[cell] = part.q[r]
            self.value[cell] = part.value[r]
            self.worst_case[cell] = part.worst_case[r]
            self.index[cell] = part.index[r]
            self.critical[cell] = part.critical[r]
            self.converged[cell] = part.converged[r]


def _refine(
    executor: Any,
    setup: MapSetup,
    best: _Best,
    cells: list[int],
    starts: dict[int, list[NDArray[np.float64]]],
    result: _Cells,
    stage: str,
    progress: ProgressCallback | None,
) -> None:
    n = best.q.shape[2]
    width = max([len(v) for v in starts.values()] + [1])
    tasks = []
    for i, a in enumerate(range(0, len(cells), CELL_CHUNK)):
        chunk = np.array(cells[a : a + CELL_CHUNK], dtype=np.int64)
        more = np.full((len(chunk), width, n), np.nan)
        for r, cell in enumerate(chunk):
            for s, q in enumerate(starts.get(int(cell), [])):
                more[r, s] = q
        tasks.append(RefineTask(i, chunk, best.q[chunk], best.scores[chunk], more))
    done = [0]

    def refined(i: int) -> None:
        done[0] += len(tasks[i].cells)
        if progress is not None:
            progress(stage, done[0], len(cells))

    if progress is not None:
        progress(stage, 0, len(cells))
    _run(
        executor,
        refine_chunk,
        setup,
        tasks,
        lambda i, part: result.merge(tasks[i].cells, part),
        refined,
    )


def _ship(arm: Arm, executor: Any) -> Any:
    """The arm itself for this process, its portable form for a cluster."""
    if executor is None or getattr(executor, "in_process", True):
        return arm
    from ftarm.portable import PortableArm

    return PortableArm.of(arm)


def _portable_constraints(arm: Arm, active: ActiveConstraints) -> Constraints:
    """The constraints with the registry's default cell and SRDF made explicit, so that a
    worker, whose rebuilt arm does not know its registry entry, resolves the same ones."""
    from dataclasses import replace

    options = active.options
    model = active.model
    if model is None:
        return options
    described = model.describe()
    srdf = options.srdf
    if srdf is None and described.get("srdf"):
        from pathlib import Path

        srdf = Path(described["srdf"])
    cell = options.cell
    if cell is None:
        from ftarm.cell import default_cell
        from ftarm.registry import registry

        spec = registry().get(arm.name)
        if spec is not None and spec.urdf == arm.kin.urdf:
            cell = default_cell(arm.name)
    return replace(options, cell=cell, srdf=srdf)


def _describe(active: ActiveConstraints) -> dict[str, Any]:
    options = active.options
    return {
        "collisions": options.collisions,
        "clearance": options.clearance if options.collisions else None,
        "limit_margins": active.margins.tolist(),
        **({} if active.model is None else active.model.describe()),
    }


__all__ = [
    "DEFAULT_CELL_SIZE",
    "DEFAULT_MAX_CELLS",
    "DEFAULT_TOLERANCE",
    "Grid",
    "MapFile",
    "TooManyCellsError",
    "WorkMap",
    "check_orientation",
    "check_region",
    "default_region",
    "fault_tolerance_map",
    "read_map_csv",
    "refine_chunk",
    "sample_chunk",
]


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
    import csv
    from pathlib import Path

    where = Path(path)
    try:
        with where.open(encoding="utf-8", newline="") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"cannot read the map {where}: {exc}") from None
    need = ["x", "y", "z", "reachable", "worst_case", "index", "critical_joint"]
    if not rows or rows[0][: len(need)] != need:
        raise InvalidInputError(
            f"{where} is not a map's CSV (its header must start with {','.join(need)}); "
            "write one with 'ftarm map'"
        )
    header = rows[0]
    joints = header[len(need) : len(need) + len(joint_names)]
    if list(joints) != list(joint_names) or header[len(need) + len(joint_names)] != "value":
        raise InvalidInputError(
            f"the map {where} is for other joints ({', '.join(header[len(need) : -2])}); this "
            f"arm has {', '.join(joint_names)}"
        )
    try:
        body = rows[1:]
        centres = np.array([[float(r[0]), float(r[1]), float(r[2])] for r in body])
        reach = np.array([r[3] == "1" for r in body], dtype=bool)
        n = len(joint_names)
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
    if not body:
        raise InvalidInputError(f"the map {where} has no cells")
    gaps = [np.diff(np.unique(centres[:, a])) for a in range(3)]
    steps = np.concatenate([g[g > 1e-9] for g in gaps])
    size = float(np.min(steps)) if steps.size else DEFAULT_CELL_SIZE
    return MapFile(
        centres.reshape(-1, 3), reach, value, q.reshape(-1, n), tuple(r[6] for r in body), size
    )
