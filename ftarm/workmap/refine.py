"""The map's second stage: the pose search's local stage per cell, with the tip kept inside
the cube."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.arm import Arm
from ftarm.cell.constraints import ActiveConstraints
from ftarm.workmap.setup import BOX_SLACK, MapSetup, _prepared, map_objective

if TYPE_CHECKING:
    from ftarm.search.objectives import Objective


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
    """Refine the cells of one chunk: the best usable pose of each, and its measures."""
    arm, active = _prepared(setup)
    objective = map_objective(setup, arm)
    out = _no_results(len(task.cells), arm.n)
    for r, cell in enumerate(task.cells):
        best = _refine_cell(setup, arm, active, objective, cell, task, r)
        if best is not None:
            _record(out, r, setup, arm, objective, best)
    return out


def _no_results(c: int, n: int) -> CellResults:
    """Results for ``c`` cells of an arm with ``n`` joints, every one unreachable."""
    return CellResults(
        np.zeros(c, bool),
        np.full((c, n), np.nan),
        np.full(c, np.nan),
        np.full(c, np.nan),
        np.full(c, np.nan),
        np.full(c, -1, np.int64),
        np.zeros(c, bool),
    )


def _refine_cell(
    setup: MapSetup,
    arm: Arm,
    active: ActiveConstraints,
    objective: Objective,
    cell: int,
    task: RefineTask,
    r: int,
) -> tuple[NDArray[np.float64], float, bool] | None:
    """The best usable pose of one cell: ``(q [rad or m], objective value, converged)``, or
    ``None`` when no start gives one.

    Args:
        setup: The map's setup.
        arm: The arm.
        active: Its resolved constraints.
        objective: The objective.
        cell: The flat cell index.
        task: The chunk.
        r: The cell's row in the chunk.
    """
    from ftarm.search.optimize import SearchProblem, TipBox, local_search

    grid = setup.grid
    tol = setup.tolerance
    lo = grid.lower(cell)
    hi = lo + grid.size
    cube = TipBox(lo, hi, setup.rotation, tol)
    box = TipBox(lo + BOX_SLACK, hi - BOX_SLACK, setup.rotation, max(tol - BOX_SLACK, 0.0))
    problem = SearchProblem(arm, objective, setup.failures, None, setup.max_subsets, active, box)
    best: tuple[NDArray[np.float64], float, bool] | None = None
    first = None
    for i, (q, score) in enumerate(zip(task.own[r], task.own_scores[r], strict=True)):
        if score >= 0 and _feasible(arm, active, cube, q):
            best = (q, float(np.min(problem.values(q))), False)
            first = i
            break
    for q0 in _starts(task, r, first):
        q, value, res = local_search(problem, q0)
        if _feasible(arm, active, cube, q) and (best is None or value > best[1]):
            best = (q, value, int(res.status) == 0)
    return best


def _starts(task: RefineTask, r: int, first: int | None) -> list[NDArray[np.float64]]:
    """The starts of a cell's local runs [rad or m]: its kept samples, the usable one
    ``first`` first, then its neighbours' best poses.

    Every kept sample starts a run (they often sit in different basins of the self-motion),
    the best usable one first; without a usable one, SLSQP may still pull a sample into the
    cube.
    """
    sampled = [q for q in task.own[r] if np.all(np.isfinite(q))]
    order = [] if first is None else [first]
    starts = [sampled[i] for i in order + [i for i in range(len(sampled)) if i != first]]
    starts += [q for q in task.starts[r] if np.all(np.isfinite(q))]
    return starts


def _record(
    out: CellResults,
    r: int,
    setup: MapSetup,
    arm: Arm,
    objective: Objective,
    best: tuple[NDArray[np.float64], float, bool],
) -> None:
    """Measure a cell's best pose and write it, its measures and its critical subset in row
    ``r`` of ``out``."""
    from ftarm.measures.locked import fault_tolerance

    q = best[0]
    J = arm.jacobian(q)
    ft = fault_tolerance(J, setup.failures, max_subsets=setup.max_subsets, method="direct")
    values = objective.values_at(q, J, ft)
    out.reachable[r] = True
    out.q[r] = q
    out.value[r] = float(np.min(values))
    out.worst_case[r] = float(ft.worst_case)
    out.index[r] = float(ft.index)
    out.critical[r] = int(np.argmin(values))
    out.converged[r] = best[2]


def measured(
    setup: MapSetup, arm: Arm, Q: NDArray[np.float64], converged: NDArray[np.bool_]
) -> CellResults:
    """The results of usable poses ``Q (c, n)`` [rad or m] (one per cell), measured at once
    with the compiled kernels."""
    from ftarm.measures.locked import fault_tolerance

    out = _no_results(len(Q), arm.n)
    if len(Q) == 0:
        return out
    J = arm.jacobians(Q, method="compiled")
    ft = fault_tolerance(
        J, setup.failures, max_subsets=setup.max_subsets, method="compiled", directions=False
    )
    values = map_objective(setup, arm).values_at(Q, J, ft)
    out.reachable[:] = True
    out.q[:] = Q
    out.value[:] = np.min(values, axis=-1)
    out.worst_case[:] = ft.worst_case
    out.index[:] = ft.index
    out.critical[:] = np.argmin(values, axis=-1)
    out.converged[:] = converged
    return out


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
