"""The map's second stage: every cell's best pose climbs by batched random steps (compiled
tip poses and measures), each candidate counted in the cube its tip lands in.

A local search per cell (SLSQP) costs milliseconds of Python per cell; a map of the whole
reach holds tens of thousands of cells. The climb moves all the cells of a chunk at once:
each generation perturbs every cell's best pose with Gaussian steps (the step a share of
each joint's range, adapted per cell: longer after a gain, shorter after a miss), measures
all the candidates in one call of the compiled kernels, bins them by the cell their tip lands
in and keeps, per cell, the best usable one. A candidate that lands in a neighbour counts for
the neighbour, so gains spread across the map. A cell whose step shrank below
:data:`STEP_CONVERGED` has converged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ftarm.workmap.binning import _tip_poses, _top, pose_scores
from ftarm.workmap.setup import MapSetup, _prepared

#: Cells per chunk of the climb.
CLIMB_CHUNK = 2048

#: Generations of the climb, and candidates per cell and generation.
GENERATIONS = 40
CANDIDATES = 16

#: Step sizes, as shares of each joint's range: at the start, at most, and below which a
#: cell has converged (and stops proposing).
STEP_START = 0.05
STEP_MAX = 0.2
STEP_CONVERGED = 1e-4

#: Step factors after a generation that improved a cell, and after one that did not.
STEP_GAIN = 1.5
STEP_MISS = 0.6


@dataclass(frozen=True)
class ClimbTask:
    """One chunk of the climb: cells and their starts.

    Attributes:
        index: The chunk's place in the plan (it seeds the chunk's random steps).
        cells: Flat cell indices ``(c,)``, ascending.
        starts: Each cell's starts ``(c, s, n)``, best first (NaN: none) [rad or m].
        scores: Their scores ``(c, s)`` (``-inf``: none; below 0: tool outside a held
            orientation's tolerance).
    """

    index: int
    cells: NDArray[np.int64]
    starts: NDArray[np.float64]
    scores: NDArray[np.float64]

    def describe(self) -> str:
        """``"cells 12-812"``."""
        return f"cells {int(self.cells[0])}-{int(self.cells[-1])}"


@dataclass(frozen=True)
class Climbed:
    """What the climb of one chunk found: its cells' best usable poses, and poses of cells
    outside the chunk that its candidates landed in.

    Attributes:
        cells: Flat cell indices ``(u,)``, ascending.
        scores: Best score of each ``(u,)`` (unitless; below 0: no pose holds the orientation;
            ``-inf``: none usable).
        q: The poses ``(u, n)`` [rad or m].
        converged: Whether the cell's step shrank below :data:`STEP_CONVERGED` (``False``
            for cells outside the chunk).
    """

    cells: NDArray[np.int64]
    scores: NDArray[np.float64]
    q: NDArray[np.float64]
    converged: NDArray[np.bool_]


def climb_chunk(setup: MapSetup, task: ClimbTask) -> Climbed:
    """Climb the cells of one chunk: a pure function of the setup and the task (the random
    steps are seeded by the map's seed and the chunk's index)."""
    arm, active = _prepared(setup)
    lower, upper = active.lower, active.upper
    span = upper - lower
    c, n = len(task.cells), arm.n
    score = np.full(c, -np.inf)
    q = np.full((c, n), np.nan)
    for r in range(c):  # the best start that passes the clearance (bounds hold for samples)
        for s in np.flatnonzero(np.isfinite(task.scores[r])):
            if active.passes(task.starts[r, s]):
                score[r], q[r] = task.scores[r, s], task.starts[r, s]
                break
    step = np.full(c, STEP_START)
    outside: dict[int, tuple[float, NDArray[np.float64]]] = {}
    rng = np.random.default_rng([setup.seed, task.index])
    for _ in range(GENERATIONS):
        moving = np.flatnonzero(np.isfinite(score) & (step >= STEP_CONVERGED))
        if moving.size == 0:
            break
        base = np.repeat(q[moving], CANDIDATES, axis=0)
        size = np.repeat(step[moving], CANDIDATES)[:, None] * span
        Q = np.clip(base + size * rng.standard_normal(base.shape), lower, upper)
        P, R = _tip_poses(arm, Q)
        where = setup.grid.locate(P)
        keep = np.flatnonzero(where >= 0)
        gained = np.zeros(c, bool)
        if keep.size:
            scored = pose_scores(arm, setup, Q[keep], R[keep])
            cells, values, poses = _best_per_cell(where[keep], scored, Q[keep])
            rows = np.minimum(np.searchsorted(task.cells, cells), c - 1)
            mine = task.cells[rows] == cells
            for i in np.flatnonzero(mine & (values > score[rows])):
                if active.passes(poses[i]):
                    row = rows[i]
                    score[row], q[row], gained[row] = values[i], poses[i], True
            for i in np.flatnonzero(~mine):
                cell = int(cells[i])
                if values[i] > outside.get(cell, (-np.inf,))[0] and active.passes(poses[i]):
                    outside[cell] = (float(values[i]), poses[i])
        grown = np.minimum(np.maximum(step, STEP_CONVERGED) * STEP_GAIN, STEP_MAX)
        step = np.where(gained, grown, step * STEP_MISS)
    return _climbed(task.cells, score, q, step < STEP_CONVERGED, outside, n)


def _best_per_cell(
    cells: NDArray[np.int64], scores: NDArray[np.float64], Q: NDArray[np.float64]
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """The best candidate of each cell (ties: the earlier one): cells ascending, their
    scores and poses."""
    first = _top(cells, scores, 1)
    return cells[first], scores[first], Q[first]


def _climbed(
    cells: NDArray[np.int64],
    score: NDArray[np.float64],
    q: NDArray[np.float64],
    converged: NDArray[np.bool_],
    outside: dict[int, tuple[float, NDArray[np.float64]]],
    n: int,
) -> Climbed:
    """The chunk's own cells and the outside cells it reached, by ascending cell."""
    extra = sorted(outside)
    all_cells = np.concatenate((cells, np.array(extra, dtype=np.int64)))
    all_scores = np.concatenate((score, [outside[k][0] for k in extra]))
    all_q = np.concatenate((q, np.array([outside[k][1] for k in extra]).reshape(-1, n)))
    all_conv = np.concatenate((converged & np.isfinite(score), np.zeros(len(extra), bool)))
    order = np.argsort(all_cells, kind="stable")
    return Climbed(
        all_cells[order].astype(np.int64), all_scores[order], all_q[order], all_conv[order]
    )


class _Climbs:
    """The climb's best pose of every cell, merged chunk by chunk in chunk order."""

    def __init__(self, count: int, n: int) -> None:
        self.scores = np.full(count, -np.inf)
        self.q = np.full((count, n), np.nan)
        self.converged = np.zeros(count, bool)

    def merge(self, part: Climbed) -> None:
        for cell, value, pose, done in zip(
            part.cells.tolist(), part.scores, part.q, part.converged, strict=True
        ):
            if value > self.scores[cell]:
                self.scores[cell], self.q[cell] = value, pose
                self.converged[cell] = done
            elif value == self.scores[cell]:
                self.converged[cell] |= done
