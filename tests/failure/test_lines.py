"""Tests of ftarm.failure.lines on a one-joint toy whose reachable lock angles are known
windows: every window a witness touches is found, with its ends to the final width."""

from __future__ import annotations

import numpy as np

from ftarm.failure.lines import LockLines
from ftarm.failure.reach import LockRange, stranded_intervals


class Windows:
    """A solver whose target g is reachable exactly at the angles of ``windows[g]``; the
    witness of a reachable angle is the one-joint pose at that angle."""

    def __init__(self, windows: dict[int, list[tuple[float, float]]]) -> None:
        self.windows = windows
        self.bounds = (np.array([-10.0]), np.array([10.0]))
        self.queries = 0

    def solve(self, goal, joint, angle, warm, cold):
        self.queries += len(angle)
        pairs = zip(goal.tolist(), np.asarray(angle).tolist(), strict=True)
        ok = np.array([any(a <= x <= b for a, b in self.windows[g]) for g, x in pairs], bool)
        return ok, np.where(ok[:, None], np.asarray(angle, float)[:, None], np.nan)


def lines_for(goals: int, grid: np.ndarray, final: float) -> LockLines:
    lines = LockLines(
        np.arange(goals, dtype=np.int64),
        np.zeros(goals, dtype=np.int64),
        np.full(goals, -1.0),
        np.full(goals, 1.0),
        np.full(goals, final),
        1,
    )
    lines.add_grid([grid] * goals)
    return lines


def intervals(lines: LockLines, line: int) -> tuple[tuple[float, float], ...]:
    angles, ok, _ = lines.points_of(line)
    return stranded_intervals(angles, ok, LockRange(0, "j", -1.0, 1.0, False))


def test_a_window_between_grid_angles_that_the_witness_shows_is_found() -> None:
    grid = np.linspace(-1, 1, 5)
    final = 0.5 / 2**6
    solver = Windows({0: [(0.30, 0.32)]})
    lines = lines_for(1, grid, final)
    lines.search(solver, np.array([[0.31]]))
    (a0, b0), (a1, b1) = intervals(lines, 0)
    assert (a0, b1) == (-1.0, 1.0)
    assert abs(b0 - 0.30) <= final / 2 and abs(a1 - 0.32) <= final / 2


def test_a_window_a_neighbouring_target_shows_is_found() -> None:
    """Target 0 reaches two windows; its own witness is in the first, target 1's healthy
    witness has the joint in the second."""
    grid = np.linspace(-1, 1, 5)
    final = 0.5 / 2**6
    solver = Windows({0: [(0.30, 0.32), (0.70, 0.72)], 1: [(0.6, 0.8)]})
    lines = lines_for(2, grid, final)
    lines.search(solver, np.array([[0.31], [0.71]]))
    found = intervals(lines, 0)
    assert len(found) == 3
    ends = [e for iv in found for e in iv][1:-1]
    np.testing.assert_allclose(ends, [0.30, 0.32, 0.70, 0.72], atol=final / 2)


def test_a_window_no_witness_touches_stays_unseen() -> None:
    """The limitation the docs state: a window between grid angles that no witness has the
    joint in is not found (a search verdict)."""
    grid = np.linspace(-1, 1, 5)
    solver = Windows({0: [(0.30, 0.32), (-0.72, -0.70)]})
    lines = lines_for(1, grid, 0.5 / 2**6)
    lines.search(solver, np.array([[0.31]]))
    assert len(intervals(lines, 0)) == 2  # the window at -0.71 is missed
