r"""Where to put the work: a map of fault tolerance over the arm's workspace.

A cell designer chooses where the work piece goes, not joint angles. The map cuts a box of
the workspace into cubes of side ``cell_size`` (tiling it from its lower corner) and answers,
for each cube: can the tip be put in it (a pose within the joint limits, their margins and,
with collisions, clear of the arm itself and its cell), and what is the best value of the
objective (worst case or index) over every pose that puts the tip there: over the whole
self-motion and, unless an orientation is held, every tool orientation.

Three stages:

1. **Sampling** (compiled kernels): scrambled Sobol poses within the (narrowed) joint limits,
   their tips' cells and the objective, keeping the :data:`KEEP` best poses of each cell.
2. **Climb** (:mod:`ftarm.workmap.climb`, compiled kernels): every sampled cell, and every
   empty cell next to one, climbs from its best usable sample by batched random steps, all
   the cells of a chunk at once, each candidate counted in the cube its tip lands in.
3. **Polish**: the ``polish_cells`` best cells (every cell of a smaller map) go through the
   local stage of the pose search (:func:`ftarm.search.optimize.local_search`: the epigraph
   SLSQP with analytic gradients, the clearance constraints) with the tip kept inside the cube
   (:class:`ftarm.search.optimize.TipBox`), started from the climbed pose and each of the cell's
   best
   samples (an empty cell: from its best neighbour's). Restart passes start these cells again
   from a neighbour's pose where that neighbour ended better, around the cells the last pass
   improved.

SLSQP costs milliseconds of Python per cell, the climb microseconds per candidate: a map of
the whole reach (tens of thousands of cells) climbs everywhere and polishes where the best
values are.

The stages run in chunks (of Sobol points, of cells) through :mod:`ftarm.executor`; each
chunk is a pure function of its inputs and the results merge in chunk order, so the map is
the same in this process or on a Dask cluster.
"""

import contextlib
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftarm.arm.arm import Arm
from ftarm.arm.structure import structural_check
from ftarm.cell.constraints import Constraints, portable_constraints, resolve
from ftarm.checks import is_count
from ftarm.defaults import DEFAULT_MAX_SUBSETS, DEFAULT_THRESHOLD
from ftarm.exceptions import Allocation, InvalidInputError, TooManyCellsError
from ftarm.workmap.binning import CellSamples, SampleTask, _Best, _sobol, _tip_poses, sample_chunk
from ftarm.workmap.climb import CLIMB_CHUNK, ClimbTask, _Climbs, climb_chunk
from ftarm.workmap.grid import (
    Grid,
    check_orientation,
    check_region,
    default_region,
)
from ftarm.workmap.refine import CellResults, RefineTask, _Cells, measured, refine_chunk
from ftarm.workmap.result import MapFile, WorkMap, read_map_csv
from ftarm.workmap.setup import (
    _ACTIVE,
    CELL_CHUNK,
    DEFAULT_CELL_SIZE,
    DEFAULT_MAX_CELLS,
    DEFAULT_POLISH_CELLS,
    DEFAULT_TOLERANCE,
    KEEP,
    MAX_SAMPLES,
    MIN_SAMPLES,
    OBJECTIVES,
    PILOT,
    RESTART_GAIN,
    RESTART_PASSES,
    SAMPLE_CHUNK,
    SAMPLES_PER_CELL,
    MapSetup,
)

ProgressCallback = Callable[[str, int, int], None]


def _finite(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def check_map_inputs(
    objective: str,
    cell_size: float,
    tolerance: float,
    threshold: float,
    samples: int | None,
    polish_cells: int,
) -> None:
    if objective.partition(":")[0] not in OBJECTIVES:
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
    if samples is not None and (not is_count(samples, 1)):
        raise InvalidInputError(
            f"the number of samples must be a positive integer, got {samples!r}"
        )
    if (
        isinstance(polish_cells, bool)
        or not isinstance(polish_cells, (int, np.integer))
        or polish_cells < 0
    ):
        raise InvalidInputError(
            "`polish_cells`, the number of cells to polish, must be a whole number >= 0, "
            f"got {polish_cells!r}",
            parameter="polish_cells",
        )


def _run(
    executor: Any,
    func: Callable[[MapSetup, Any], Any],
    setup: Any,
    tasks: Sequence[Any],
    merge: Callable[[int, Any], None],
    progress: Callable[[int], None] | None,
    n: int,
) -> None:
    """Run the chunks through the executor (the embedded one by default), beside the map's
    per-cell arrays for an arm of ``n`` joints (a chunk out of memory names them)."""
    from ftarm.executor import resolve as resolve_executor

    resolve_executor(executor).run(
        func,
        setup,
        tasks,
        merge,
        describe=lambda t: t.describe(),
        progress=progress,
        held=cell_arrays(setup.grid.count, n),
    )


#: Poses the map keeps per cell while it runs: the KEEP best samples, the climb's, the result.
POSES_PER_CELL = KEEP + 2


def cell_arrays(cells: int, n: int) -> Allocation:
    """The map's per-cell arrays, the large allocation of a map.

    ``cells`` cells of an arm of ``n`` joints keep :data:`POSES_PER_CELL` poses each and their
    scores (8 bytes a number). Its :meth:`~ftarm.exceptions.Allocation.guard` turns a
    ``MemoryError`` into :class:`~ftarm.exceptions.OutOfMemoryError` naming the cells, the
    bytes and the way out (`cell_size` or `region`); a chunk that runs out of memory beside
    them names them too.
    """
    per_cell = 8 * (POSES_PER_CELL * (n + 1) + 4) + 3
    return Allocation(
        f"the map's {cells:.3g} cells x {POSES_PER_CELL} poses of {n} joints",
        float(cells) * per_cell,
        "use larger cells (`cell_size`) or a smaller `region`",
        parameter="cell_size",
        related=("region",),
    )


def cell_memory(cells: int, n: int) -> contextlib.AbstractContextManager[None]:
    """Guard an allocation of the map's per-cell arrays (:func:`cell_arrays`).

    Raises:
        OutOfMemoryError: from the block, for a ``MemoryError``.
    """
    return cell_arrays(cells, n).guard()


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
    polish_cells: int = DEFAULT_POLISH_CELLS,
    executor: Any = None,
    progress: ProgressCallback | None = None,
    announce: Callable[[int, int], None] | None = None,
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
            (``None``: the defaults; :data:`ftarm.cell.constraints.UNCONSTRAINED` for none).
        samples: Poses of the sampling stage; ``None``: about :data:`SAMPLES_PER_CELL` per
            cell of the region, within [:data:`MIN_SAMPLES`, :data:`MAX_SAMPLES`].
        seed: Seed of the Sobol scrambling; the map is deterministic for a seed.
        threshold: Value (unitless) a cell must exceed to count in ``above_threshold``.
        max_cells: Refuse regions with more cells.
        max_subsets: Cap on ``C(n, failures)``.
        polish_cells: The local search (SLSQP) polishes this many cells after the climb: every
            cell of a map with no more, else the best ones.
        executor: Where the chunks run (:mod:`ftarm.executor`); default this process.
        progress: Called as ``progress(stage, done, total)`` with stage ``"samples"`` (poses),
            ``"climb"``, ``"cells"`` or ``"restarts"`` (cells).
        announce: Called once as ``announce(cubes, samples)`` when the size of the run is
            known, before the sampling starts.

    Returns:
        The :class:`WorkMap` (possibly empty: :attr:`WorkMap.empty`).

    Raises:
        InvalidInputError: for a bad region, cell size, orientation, tolerance, threshold,
            objective, number of failures or of cells to polish.
        TooManyCellsError: when the region holds more than ``max_cells`` cells.
    """
    from ftarm.measures.locked import ideal_worst_case, locked_subsets
    from ftarm.search.objectives import get_objective

    started = time.perf_counter()
    check_map_inputs(objective, cell_size, tolerance, threshold, samples, polish_cells)
    chosen = get_objective(objective, failures, arm)  # its value, limits and inertias
    pairs = check_region(region)
    rpy = check_orientation(orientation)
    subsets = locked_subsets(arm.m, arm.n, failures, max_subsets)
    if pairs is not None:
        Grid.over(pairs, cell_size, max_cells=max_cells)
    active = resolve(arm, constraints)
    options = portable_constraints(arm, active)
    rotation = None
    if rpy is not None:
        import pinocchio as pin

        rotation = np.asarray(pin.rpy.rpyToMatrix(*rpy), dtype=float)
    pilot_setup = MapSetup(
        arm,
        options,
        Grid((0.0, 0.0, 0.0), 1.0, (1, 1, 1), (1.0, 1.0, 1.0)),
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
    grid = Grid.over(pairs, cell_size, max_cells=max_cells)
    if samples is None:
        share = max(float(np.mean(grid.locate(tips) >= 0)), 1.0 / PILOT)
        samples = int(np.clip(SAMPLES_PER_CELL * grid.count / share, MIN_SAMPLES, MAX_SAMPLES))
    if announce is not None:
        announce(grid.count, samples)
    shipped = _ship(arm, executor)
    setup = MapSetup(
        shipped,
        options,
        grid,
        objective,
        failures,
        max_subsets,
        rotation,
        float(tolerance),
        seed,
        active.margins,
    )
    if shipped is arm:
        _ACTIVE.clear()
        _ACTIVE[id(setup)] = (setup, arm, active)

    # Stage 1: sample, keep the best poses of each cell.
    with cell_memory(grid.count, arm.n):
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

    _run(executor, sample_chunk, setup, plan, lambda i, part: best.merge(part), sampled, arm.n)

    # Stage 2: every sampled cell, and every empty cell next to one, climbs.
    cells = _cells_to_climb(grid, best)
    with cell_memory(grid.count, arm.n):
        climbs = _Climbs(grid.count, arm.n)
    _climb(executor, setup, best, cells, climbs, progress)
    with cell_memory(grid.count, arm.n):
        result = _Cells(grid.count, arm.n)
    usable = np.flatnonzero(climbs.scores >= 0)
    result.merge(usable, measured(setup, arm, climbs.q[usable], climbs.converged[usable]))
    # Stage 3: the local search polishes the best cells (every cell of a small map).
    reached = set(np.flatnonzero(np.isfinite(climbs.scores)).tolist())
    polish = _polish_cells(sorted(set(cells) | reached), climbs.scores, polish_cells)
    _polish(executor, setup, _seeds(grid, best, climbs, polish), polish, result, progress)
    return WorkMap(
        info=arm.info(),
        grid=grid,
        objective=objective,
        failures=failures,
        orientation=rpy,
        tolerance=float(tolerance),
        threshold=float(threshold),
        ideal=ideal_worst_case(arm.m, arm.n, failures),
        subsets=subsets,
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
        constraints=active.describe(),
        structure=structural_check(arm),
        unit=chosen.unit,
    )


def _cells_to_climb(grid: Grid, best: _Best) -> list[int]:
    """Every cell with samples and every empty cell next to one, ascending."""
    sampled = np.isfinite(best.scores[:, 0])
    near = {
        empty
        for empty in np.flatnonzero(~sampled).tolist()
        if any(sampled[c] for c in grid.neighbours(empty))
    }
    return sorted(set(np.flatnonzero(sampled).tolist()) | near)


def _seeds(
    grid: Grid, best: _Best, climbs: _Climbs, polish: list[int]
) -> tuple[_Best, dict[int, list[NDArray[np.float64]]]]:
    """The polish's seeds: each cell's climbed pose beside its best samples, and for a cell
    with neither, its best neighbour's."""
    seeds = _Best(grid.count, best.q.shape[2])
    seeds.merge(_as_samples(best, climbs, polish))
    starts: dict[int, list[NDArray[np.float64]]] = {}
    for cell in polish:
        if not np.isfinite(seeds.scores[cell, 0]):
            near = [c for c in grid.neighbours(cell) if np.isfinite(seeds.scores[c, 0])]
            if near:
                starts[cell] = [seeds.q[max(near, key=lambda c: (seeds.scores[c, 0], -c)), 0]]
    return seeds, starts


def _polish(
    executor: Any,
    setup: MapSetup,
    seeded: tuple[_Best, dict[int, list[NDArray[np.float64]]]],
    polish: list[int],
    result: _Cells,
    progress: ProgressCallback | None,
) -> None:
    """Stage 3: SLSQP in the ``polish`` cells from their seeds, then restart passes: from a
    neighbour's pose where the neighbour ended better, then again around the cells that
    improved, up to :data:`RESTART_PASSES` times."""
    grid = setup.grid
    seeds, starts = seeded
    _refine(executor, setup, seeds, polish, starts, result, "cells", progress)
    none = _Best(grid.count, seeds.q.shape[2])
    changed = np.ones(grid.count, bool)
    among = np.zeros(grid.count, bool)
    among[polish] = True
    for _ in range(RESTART_PASSES):
        restarts = _restarts(grid, result, changed, among)
        if not restarts:
            break
        before = result.value.copy()
        _refine(executor, setup, none, sorted(restarts), restarts, result, "restarts", progress)
        changed = ~(before == result.value)  # new or better (NaN != NaN: newly reachable)
        changed &= result.reachable


def _restarts(
    grid: Grid, result: _Cells, changed: NDArray[np.bool_], among: NDArray[np.bool_]
) -> dict[int, list[NDArray[np.float64]]]:
    """Cells (``among`` those polished) to restart, each from its best neighbour's pose,
    where that neighbour changed in the last pass and ended better by more than
    :data:`RESTART_GAIN` of its value."""
    out: dict[int, list[NDArray[np.float64]]] = {}
    for cell in np.flatnonzero(among).tolist():
        near = [c for c in grid.neighbours(cell) if result.reachable[c]]
        if not near:
            continue
        pick = max(near, key=lambda c: (result.value[c], -c))
        own = result.value[cell] if result.reachable[cell] else -np.inf
        if changed[pick] and result.value[pick] > own + RESTART_GAIN * abs(result.value[pick]):
            out[cell] = [result.q[pick]]
    return out


def _climb(
    executor: Any,
    setup: MapSetup,
    best: _Best,
    cells: list[int],
    climbs: _Climbs,
    progress: ProgressCallback | None,
) -> None:
    """Stage 2: the climb of ``cells``, in chunks of :data:`CLIMB_CHUNK` cells, from their
    best samples; merged into ``climbs``."""
    tasks = []
    for i, a in enumerate(range(0, len(cells), CLIMB_CHUNK)):
        chunk = np.array(cells[a : a + CLIMB_CHUNK], dtype=np.int64)
        tasks.append(ClimbTask(i, chunk, best.q[chunk], best.scores[chunk]))
    done = [0]

    def climbed(i: int) -> None:
        done[0] += len(tasks[i].cells)
        if progress is not None:
            progress("climb", done[0], len(cells))

    if progress is not None:
        progress("climb", 0, len(cells))
    _run(
        executor,
        climb_chunk,
        setup,
        tasks,
        lambda i, part: climbs.merge(part),
        climbed,
        best.q.shape[2],
    )


def _polish_cells(cells: list[int], scores: NDArray[np.float64], count: int) -> list[int]:
    """The cells the local search polishes: all of ``cells`` when there are at most
    ``count``, else the ``count`` best climbed ones (ties: the lower cell), ascending."""
    if len(cells) <= count:
        return list(cells)
    ranked = sorted(cells, key=lambda c: (-scores[c], c))
    return sorted(ranked[:count])


def _as_samples(best: _Best, climbs: _Climbs, cells: list[int]) -> CellSamples:
    """The seeds of the polished cells: each cell's climbed pose beside its best samples
    (usable or not: the local search may still pull one into the cube)."""
    c = np.array(cells, dtype=np.int64)
    scores = np.concatenate((climbs.scores[c, None], best.scores[c]), axis=1)
    q = np.concatenate((climbs.q[c, None], best.q[c]), axis=1)
    return CellSamples(c, scores, q)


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
        n,
    )


def _ship(arm: Arm, executor: Any) -> Any:
    """The arm itself for this process, its portable form for a cluster."""
    if executor is None or getattr(executor, "in_process", True):
        return arm
    from ftarm.arm.portable import PortableArm

    return PortableArm.of(arm)


__all__ = [
    "DEFAULT_CELL_SIZE",
    "DEFAULT_MAX_CELLS",
    "DEFAULT_TOLERANCE",
    "KEEP",
    "CellResults",
    "CellSamples",
    "Grid",
    "MapFile",
    "MapSetup",
    "RefineTask",
    "SampleTask",
    "TooManyCellsError",
    "WorkMap",
    "cell_memory",
    "check_orientation",
    "check_region",
    "default_region",
    "fault_tolerance_map",
    "read_map_csv",
    "refine_chunk",
    "sample_chunk",
]
