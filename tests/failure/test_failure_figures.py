"""Tests of ftarm.failure.figures: the reach and recovery figures keep their legends and
labels off the panels and off one another at any number of panels, and the recovery's colour
scale comes from its data with the tolerance marked."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from figure_checks import assert_filled, assert_no_overlapping_labels, colour_bars, draw

from ftarm.failure.figures import reach_figure, recovery_figure
from ftarm.failure.reach import (
    JointReach,
    LockRange,
    ReachResult,
    ReachSettings,
    TargetReach,
    WitnessCheck,
)
from ftarm.workmap.grid import Grid

NAMES = [f"panda_joint{i}" for i in range(1, 8)]


def _target(point: tuple[float, ...], kind: int) -> TargetReach:
    """A target: -2 unreachable, -1 tolerant, else stranded by joint ``kind``."""
    if kind == -2:
        return TargetReach(point, False, None, (), runs=1)
    joints = tuple(
        JointReach(j, np.zeros(1), np.ones(1, bool), np.zeros((1, 7)), ((0.0, 0.5),) * (j == kind))
        for j in range(7)
    )
    return TargetReach(point, True, np.zeros(7), joints, runs=1)


def _reach(points: np.ndarray, grid: Grid | None, seed: int) -> ReachResult:
    rng = np.random.default_rng(seed)
    kinds = rng.choice([-2, -1, -1, 3, 5], size=len(points))
    columns = ("x", "y", "z")[: points.shape[1]]
    return ReachResult(
        info={"robot": "panda", "task": "position", "joint_names": NAMES},
        columns=columns,
        targets=tuple(_target(tuple(p), int(k)) for p, k in zip(points, kinds, strict=True)),
        ranges=tuple(LockRange(j, n, -1.0, 1.0, j == 3) for j, n in enumerate(NAMES)),
        settings=ReachSettings(angles=3),
        check=WitnessCheck(0, 0.0, 0.0, 0.0, 0.0, True),
        constraints={},
        grid=grid,
        source="region" if grid is not None else "given",
    )


def _region(nz: int) -> ReachResult:
    grid = Grid.over([(0.3, 0.6), (-0.15, 0.15), (0.2, 0.2 + 0.05 * nz)], 0.05)
    return _reach(grid.centres(), grid, nz)


def _first_panel_box(fig: object) -> object:
    canvas = draw(fig)
    ax = next(a for a in fig.axes if a.get_visible())  # type: ignore[attr-defined]
    return ax.get_window_extent(canvas.get_renderer())


@pytest.mark.parametrize(
    "make, panels",
    [
        (lambda: _reach(np.random.default_rng(1).uniform(0, 1, (30, 2)), None, 1), 2),
        (lambda: _reach(np.random.default_rng(2).uniform(0, 1, (30, 3)), None, 2), 3),
        (lambda: _region(1), 3),
        (lambda: _region(2), 4),
        (lambda: _region(4), 6),
        (lambda: _region(8), 8),
    ],
)
def test_reach_legend_is_off_the_panels_and_no_labels_overlap(make: object, panels: int) -> None:
    fig = reach_figure(make())  # type: ignore[operator]
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert len(shown) == panels
    (legend,) = fig.legends
    canvas = draw(fig)
    box = legend.get_window_extent(canvas.get_renderer())
    for ax in shown:
        assert not box.overlaps(ax.get_window_extent(canvas.get_renderer()))
    assert_no_overlapping_labels(fig)
    assert_filled(fig, 0.85)


def _plan(top: float, tolerance: float) -> SimpleNamespace:
    rng = np.random.default_rng(4)
    t = np.linspace(0, 10, 11)

    def motion(scale: float) -> SimpleNamespace:
        error = rng.uniform(0, top * scale, (7, 11))
        error[0, 0] = top * scale
        error[1, :3] = 0.0  # recovered exactly: drawn at the floor
        recovery = SimpleNamespace(times=t, error=error, recoverable=error < tolerance)
        wc = rng.uniform(0, 0.1, 101)
        return SimpleNamespace(
            recovery=recovery,
            recoverable_share=float(np.mean(error < tolerance)),
            worst_case=wc,
            worst_case_min=float(wc.min()),
        )

    return SimpleNamespace(
        info={"robot": "panda", "task": "pose", "joint_names": NAMES},
        planned=motion(1.0),
        minimum_norm=motion(0.5),
        recovery_tolerance=tolerance,
        time=np.linspace(0, 10, 101),
    )


@pytest.mark.parametrize("top, inside", [(0.1, True), (5e-4, False)])
def test_recovery_scale_is_the_data_with_the_tolerance_marked(top: float, inside: bool) -> None:
    fig = recovery_figure(_plan(top, 1e-3))  # type: ignore[arg-type]
    (bar,) = colour_bars(fig)
    assert bar.norm.vmax == pytest.approx(top)
    assert bar.norm.vmin == pytest.approx(1e-5)  # the floor (tolerance / 100): errors of 0
    draw(fig)
    labels = [t.get_text() for t in bar.ax.get_yticklabels()]
    assert ("tolerance 0.001" in labels) is inside
    assert ("tolerance 0.001: above the scale" in bar.ax.get_ylabel()) is not inside
    assert_no_overlapping_labels(fig)
