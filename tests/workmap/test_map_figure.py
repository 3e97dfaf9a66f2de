"""Tests of ftarm.workmap.figures: the map's colour scale comes from its data, the ideal is
marked on the colour bar, and no two labels overlap at any number of panels."""

from __future__ import annotations

import numpy as np
import pytest
from figure_checks import assert_filled, assert_no_overlapping_labels, colour_bars, draw

from ftarm.io.figures import MARKER_COLOR
from ftarm.workmap import WorkMap
from ftarm.workmap.figures import map_figure, map_scale
from ftarm.workmap.grid import Grid


def _map(shape: tuple[int, int, int], lo: float, hi: float, ideal: float, seed: int) -> WorkMap:
    """A map of random values in [lo, hi] over a grid of 0.1 m cells, a corner unreachable."""
    rng = np.random.default_rng(seed)
    size = 0.1
    origin = (-0.1, -0.6, 0.0)
    upper = tuple(o + size * c for o, c in zip(origin, shape, strict=True))
    grid = Grid(origin, size, shape, upper)
    cells = grid.count
    reachable = np.ones(cells, dtype=bool)
    reachable[0] = False
    value = np.where(reachable, rng.uniform(lo, hi, cells), np.nan)
    value[np.flatnonzero(reachable)[:2]] = (lo, hi)  # the data's range is exactly [lo, hi]
    return WorkMap(
        info={"robot": "synthetic", "task": "position", "joint_names": ["a", "b", "c", "d"]},
        grid=grid,
        objective="worst-case",
        failures=1,
        orientation=None,
        tolerance=0.0,
        threshold=0.05,
        ideal=ideal,
        subsets=((0,), (1,), (2,), (3,)),
        reachable=reachable,
        q=np.zeros((cells, 4)),
        value=value,
        worst_case=value,
        index=value,
        critical=np.where(reachable, 0, -1),
        converged=reachable.copy(),
        samples=10,
        seed=0,
        seconds=0.0,
        constraints={},
    )


@pytest.mark.parametrize("slices", [0, 1, 2, 3, 5, 6])
def test_the_scale_is_the_data_and_no_labels_overlap(slices: int) -> None:
    # panels = slices + 1: 1, 2, 3, 4, 6 and 7
    work = _map((10, 12, 9), 0.106, 0.159, 0.707, seed=slices)
    fig = map_figure(work, slices=slices)
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.images]
    assert len(panels) == slices + 1
    for ax in panels:
        (image,) = ax.images
        assert image.norm.vmin == 0.106 and image.norm.vmax == 0.159
    (bar,) = colour_bars(fig)
    assert (bar.norm.vmin, bar.norm.vmax) == (0.106, 0.159)
    # the ideal (0.707) is above the data: the bar's label says so, nothing is stretched
    assert "ideal 0.707: above the scale" in bar.ax.get_ylabel()
    assert_no_overlapping_labels(fig)
    assert_filled(fig)


@pytest.mark.parametrize("slices", [1, 6])
def test_an_ideal_inside_the_data_is_a_tick_and_a_line_on_the_bar(slices: int) -> None:
    work = _map((8, 8, 8), 0.2, 0.9, 0.707, seed=3)
    assert (map_scale(work).vmin, map_scale(work).vmax) == (0.2, 0.9)
    fig = map_figure(work, slices=slices)
    (bar,) = colour_bars(fig)
    assert (bar.norm.vmin, bar.norm.vmax) == (0.2, 0.9)
    draw(fig)
    labels = {t.get_text(): t for t in bar.ax.get_yticklabels()}
    assert "ideal 0.707" in labels and labels["ideal 0.707"].get_color() == MARKER_COLOR
    texts = [t.get_text() for t in bar.ax.get_yticklabels()]
    ticks = dict(zip(texts, bar.get_ticks(), strict=True))
    assert ticks["ideal 0.707"] == pytest.approx(0.707)
    lines = [ln for ln in bar.ax.lines if np.allclose(ln.get_ydata(), 0.707)]
    assert lines, "no line at the ideal on the colour bar"
    assert "above the scale" not in bar.ax.get_ylabel()
    assert_no_overlapping_labels(fig)


def test_a_flat_map_still_has_a_scale() -> None:
    work = _map((3, 3, 3), 0.3, 0.3, 0.5, seed=1)
    scale = map_scale(work)
    assert scale.vmin < 0.3 < scale.vmax and scale.vmax - scale.vmin < 1e-3
    assert_no_overlapping_labels(map_figure(work))
