"""The map's first stage: Sobol poses binned by the cell their tip lands in, keeping the best
poses of each cell (compiled tip poses and measures)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ftarm.arm.arm import Arm
from ftarm.workmap.setup import KEEP, MapSetup, _prepared, map_objective


def _tip_poses(arm: Arm, Q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tip positions ``(N, 3)`` [m] and rotations ``(N, 3, 3)``: compiled for a plain chain."""
    chain = arm._chain
    if chain is not None:
        from ftarm._kernels.tips import chain_tip_poses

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
    from ftarm.arm.sampling import SobolPoints

    return SobolPoints(len(lower), setup.seed, start).draw(count, lower, upper)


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
    from ftarm.measures.locked import fault_tolerance

    J = arm.jacobians(Q, method="compiled")
    ft = fault_tolerance(
        J, setup.failures, max_subsets=setup.max_subsets, method="compiled", directions=False
    )
    v = np.min(map_objective(setup, arm).values_at(Q, J, ft), axis=-1)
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
